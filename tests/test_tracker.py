import numpy as np
import pytest

from mocon import config
from mocon.body import load_body_model
from mocon.control.dynamics import SimDynamics
from mocon.control.samplers import make_sampler
from mocon.control.tracker import Keypoints2D, Tracker, TrackSettings, TrialState, prepare_reference
from mocon.errors import MoconError
from mocon.formats.deepmimic import load_deepmimic
from mocon.kinematic.camera import Camera
from mocon.motion import Motion
from mocon.sim.state import Q_DIM, state_to_pose


@pytest.fixture(scope="module")
def dyn():
    d = SimDynamics.create(load_body_model("free"), nthread=2)
    yield d
    d.close()


def _standing(dyn, frames: int) -> Motion:
    """Stand still in the rest pose: PD alone topples the character within ~1.5 s."""
    poses, trans = state_to_pose(dyn.sim.standing_state(), dyn.character.rest_joints[0])
    return Motion(
        np.repeat(poses[None], frames, 0), np.repeat(trans[None], frames, 0), dyn.character.shape, 30.0
    )


def test_the_controller_matters(dyn):
    """Pure PD to the DeepMimic walk falls; the beam search with modest N, K walks the clip."""
    ref = load_deepmimic("walk", fps=30, rest=dyn.character.rest_joints)
    pd = Tracker(
        dyn, make_sampler("none"), TrackSettings.from_config(num_samples=1, num_saved=1, max_restarts=0)
    )
    r_pd = pd.track(ref)
    assert not r_pd.best.success and r_pd.best.frames_done < ref.num_frames
    st = TrackSettings.from_config(num_samples=200, num_saved=10)
    r = Tracker(dyn, make_sampler("uniform"), st).track(ref, seed=0)
    assert r.best.success and r.success_rate == 1.0
    assert r.motion.num_frames == ref.num_frames and r.motion.fps == 30.0
    assert np.isfinite(r.motion.poses).all()
    d = r.best.diagnostics
    assert {"loss", "best_loss", "L_tra_joints", "L_ban_ee", "contact_left"} <= set(d)
    assert (d["best_loss"] <= d["loss"] + 1e-12).all()


def test_a_trial_out_of_restarts_goes_on_from_the_reference_with_resets(dyn, tmp_path):
    """Pure PD to the walk falls; with resets the trial goes on from the reference's state at each
    frame that failed (as mocon capture does) to the clip's end, not counted a success; the reset frames
    are in the diagnostics and a checkpoint keeps them."""
    ref = load_deepmimic("walk", fps=30, rest=dyn.character.rest_joints)
    plain = TrackSettings.from_config(num_samples=1, num_saved=1, max_restarts=0)
    fell = Tracker(dyn, make_sampler("none"), plain).track(ref)
    st = TrackSettings.from_config(num_samples=1, num_saved=1, max_restarts=0, max_resets=20)
    tr = Tracker(dyn, make_sampler("none"), st)
    r = tr.track(ref)
    assert fell.best.frames_done < ref.num_frames and not fell.best.resets
    assert r.best.frames_done == ref.num_frames and r.motion.num_frames == ref.num_frames
    assert not r.best.success and r.success_rate == 0.0
    resets = r.best.resets
    assert resets and resets[0] == fell.best.frames_done  # the frame the plain trial could not pass
    assert r.best.diagnostics["reset"].sum() == len(resets)
    for f in resets:  # the character is put back on the reference there
        np.testing.assert_allclose(r.best.states[f, :Q_DIM], tr.ref_states[f, :Q_DIM], atol=1e-9)
    state = TrialState(seed=0, beams=[tr.initial_beam()], restarts=2, rng={"a": 1}, resets=[7, 19])
    state.save(tmp_path / "s.npz")
    assert TrialState.load(tmp_path / "s.npz").resets == [7, 19]
    with pytest.raises(MoconError, match="max_resets"):
        TrackSettings.from_config(max_resets=-1)


def test_reference_is_resampled_to_30hz_and_velocities_are_central(dyn):
    ref = _standing(dyn, 13)
    ref.fps = 60.0
    r30, _ = prepare_reference(ref, 30.0)
    assert r30.num_frames == 7 and r30.fps == 30.0
    rng = np.random.default_rng(0)
    m = Motion(rng.normal(scale=0.1, size=(5, 24, 3)), np.cumsum(np.full((5, 3), 0.1), 0), np.zeros(10), 30.0)
    s = dyn.reference_states(m)
    np.testing.assert_allclose(s[2, 57:60], [3.0, 3.0, 3.0])  # 0.1 m per frame at 30 Hz


def test_bad_inputs_give_mocon_errors(dyn, tmp_path):
    ref = _standing(dyn, 10)
    with pytest.raises(MoconError, match="not finite at frame 3"):
        poses = ref.poses.copy()
        poses[3, 4, 0] = np.nan
        Motion(poses, ref.trans, ref.shape, 30.0)
    kp = Keypoints2D(np.zeros((7, 17, 2)), np.ones((7, 17)))
    with pytest.raises(MoconError, match="7 frames but the reference"):
        prepare_reference(ref, 30.0, kp)
    tr = Tracker(dyn, make_sampler("uniform"), TrackSettings.from_config(num_samples=4, num_saved=2))
    with pytest.raises(MoconError, match="camera"):
        tr.track(ref, keypoints=Keypoints2D(np.zeros((10, 17, 2)), np.ones((10, 17))))
    with pytest.raises(MoconError, match="K"):
        TrackSettings.from_config(num_samples=2, num_saved=5)
    (tmp_path / "cam.json").write_text('{"width": 640, "height": 480, "K": [[1,0,0],[0,1,0],[0,0,1]]}')
    with pytest.raises(MoconError, match="'R', 't'"):
        Camera.load(tmp_path / "cam.json")
    np.savez(tmp_path / "kp.npz", keypoints=np.zeros((10, 12, 3)))
    with pytest.raises(MoconError, match="keypoints"):
        Keypoints2D.load(tmp_path / "kp.npz")


def test_reprojection_term_with_keypoints_and_resume(tmp_path):
    body = load_body_model("free")
    dyn = SimDynamics.create(body, nthread=2, keypoints=True)
    try:
        ref = _standing(dyn, 6)
        cam = Camera.look_at((0.0, -4.0, 1.0), (0.0, 0.0, 0.9), 640, 480)
        feats = dyn.features(dyn.reference_states(ref))
        kp = Keypoints2D(cam.project(feats.keypoints), np.ones((6, 17)))
        st = TrackSettings.from_config(num_samples=8, num_saved=2)
        tr = Tracker(dyn, make_sampler("uniform"), st, camera=cam)
        full = tr.track(ref, keypoints=kp, seed=3)
        assert full.best.success
        assert (full.best.diagnostics["L_reproj"][1:] > 0).all()
        # interrupted after 3 frames, resumed from the saved trial state: the same result
        saved = []
        tr.setup(ref, kp)
        tr.run_trial(
            3, checkpoint=lambda s: saved.append(None) or (len(s.beams) == 3 and s.save(tmp_path / "c.npz"))
        )
        resumed = tr.run_trial(3, resume=TrialState.load(tmp_path / "c.npz"))
        np.testing.assert_allclose(resumed.states, full.best.states)
    finally:
        dyn.close()


def test_traced_corrections_replay_the_path_and_survive_a_save(dyn, tmp_path):
    """The trial's corrections are the ones that produced its path: serial mj_step from each traced
    state under base_t + dq_t, ramped from base_t-1 + dq_t-1, ends in the next traced state; a saved
    and loaded trial keeps them."""
    import mujoco

    from mocon.pipeline.tracking import load_trial, save_trial
    from mocon.sim.rollout import substep_targets

    ref = load_deepmimic("walk", fps=30, body=load_body_model("free")).slice(0, 8)
    st = TrackSettings.from_config(num_samples=20, num_saved=2)
    tr = Tracker(dyn, make_sampler("uniform"), st)
    tr.setup(ref, None)
    res = tr.run_trial(0)
    assert res.corrections.shape == (res.frames_done, 51) and np.abs(res.corrections[1:]).max() > 0.01
    sim = dyn.sim
    m = sim.model
    for t in range(1, res.frames_done):
        target, start = tr.pd_targets(res.states[t - 1][None], res.corrections[t][None, None], t,
                                      res.corrections[t - 1][None])  # fmt: skip
        ctrl = substep_targets(target, start, sim.substeps)
        d = mujoco.MjData(m)
        mujoco.mj_setState(m, d, sim.full_state(res.states[t - 1]), mujoco.mjtState.mjSTATE_FULLPHYSICS)
        for step_ctrl in ctrl[0, 0]:
            d.ctrl[:] = step_ctrl
            mujoco.mj_step(m, d)
        np.testing.assert_allclose(sim.map.from_mujoco(d.qpos, d.qvel), res.states[t], atol=1e-9)
    save_trial(res, tmp_path / "trial.npz")
    np.testing.assert_array_equal(load_trial(tmp_path / "trial.npz").corrections, res.corrections)


def test_lead_targets_feed_the_reference_velocity_forward():
    """q_bar = R(q~) exp(lead w~): zero lead is the reference pose; a small lead adds ~lead * w~."""
    from mocon.control.tracker import lead_targets

    rng = np.random.default_rng(1)
    s = np.zeros((3, 114))
    s[:, 6:57] = rng.normal(scale=0.3, size=(3, 51))
    s[:, 63:] = rng.normal(scale=2.0, size=(3, 51))
    np.testing.assert_array_equal(lead_targets(s, 0.0), s[:, 6:57])
    s0 = s.copy()
    s0[:, 6:57] = 0.0  # from the identity, the lead is exactly lead * w
    np.testing.assert_allclose(lead_targets(s0, 0.1), 0.1 * s0[:, 63:], atol=1e-12)
    d = lead_targets(s, 1e-4) - s[:, 6:57]
    assert np.abs(d).max() < 1e-3 and np.abs(d).max() > 0
    with pytest.raises(MoconError):
        TrackSettings.from_config(target_lead=-1.0)


def test_reference_is_grounded_on_flat_ground(dyn):
    """The DeepMimic walk on this character sinks ~5 mm into the floor (17 mm when the retarget turned
    its feet 7.2 deg toe-down); grounding lifts it so the lowest foot point over the clip touches z = 0,
    and the tracker shifts its reference by that."""
    ref = load_deepmimic("walk", fps=30, rest=dyn.character.rest_joints)
    s = dyn.reference_states(ref)
    off = dyn.ground_offset(s)
    assert -0.05 < off < -0.002
    s2 = s.copy()
    s2[:, 2] -= off
    assert abs(dyn.ground_offset(s2)) < 1e-9
    assert abs(dyn.ground_offset(dyn.sim.standing_state()[None])) < 2e-3  # qpos0 stands on z = 0
    settings = TrackSettings.from_config(ground_reference=True, support_feet=False)
    tr = Tracker(dyn, make_sampler("none"), settings)
    tr.setup(ref, None)
    assert tr.ground_shift == pytest.approx(-off)
    np.testing.assert_allclose(tr.ref_states[:, 2], s[:, 2] - off)


def test_stance_grounding_plants_the_support_foot_and_keeps_flight(dyn):
    """With one shift for the clip the kick's stance foot hovers 3-6 cm above the ground for the whole
    kick; stance grounding puts the planted foot on z = 0 at every support frame, no foot below the
    ground anywhere, and the jump's flight phase keeps its height."""
    from mocon.control.grounding import ground_states

    kick = dyn.reference_states(load_deepmimic("kick", fps=30, body=dyn.body))
    clip, _ = ground_states(dyn, kick, "clip")
    stance, shift = ground_states(dyn, kick, "stance")
    low_clip, low_stance = dyn.foot_lows(clip).min(1), dyn.foot_lows(stance).min(1)
    assert np.mean(low_clip > 0.02) > 0.6  # the hovering reference
    assert np.mean(low_stance < 1e-3) > 0.9 and low_stance.min() > -1e-6
    # only the root height moved, and its vertical velocity with it
    np.testing.assert_allclose(stance[:, 3:57], kick[:, 3:57])
    np.testing.assert_allclose(stance[:, 2] - kick[:, 2], shift)
    np.testing.assert_allclose(stance[:, 59] - kick[:, 59], np.gradient(shift, 1 / 30.0))
    jump = dyn.reference_states(load_deepmimic("jump", fps=30, body=dyn.body))
    low = dyn.foot_lows(ground_states(dyn, jump, "stance")[0]).min(1)
    assert low.max() > 0.15 and low.min() > -1e-6  # the flight is kept, the landing not sunk
    settings = TrackSettings.from_config(ground_reference="stance", support_feet=False)
    tr = Tracker(dyn, make_sampler("none"), settings)
    tr.setup(load_deepmimic("kick", fps=30, body=dyn.body), None)
    np.testing.assert_allclose(tr.ref_states, stance)
    with pytest.raises(MoconError, match="ground_reference"):
        ground_states(dyn, kick, "floor")
    with pytest.raises(MoconError, match="ground_reference"):
        TrackSettings.from_config(ground_reference="floor")
    assert TrackSettings.from_config(ground_reference=True).ground_reference == "clip"  # YAML true


def test_support_puts_the_hovering_still_foot_down_and_leaves_the_swing(dyn):
    """The kick's back foot hovers 25-33 mm while it stands still in the wind-up; supported, both feet
    touch the ground there, by leg IK alone (the pelvis and upper body do not move, the foot keeps its
    orientation), while the kicking foot in the air and the walk's fast swing foot are left alone."""
    from mocon.control.grounding import move_ankles, support_offsets

    kick = load_deepmimic("kick", fps=30, body=dyn.body)
    tr = Tracker(dyn, make_sampler("none"), TrackSettings.from_config(support_feet=True))
    tr.setup(kick, None)
    before = dyn.foot_lows(dyn.reference_states(tr.ref_input))  # not grounded: relative heights
    after = dyn.foot_lows(tr.ref_states)
    assert (before[:6, 1] - before[:6, 0]).min() > 0.02  # the right foot hovers over the left
    assert np.abs(after[:6]).max() < 5e-3  # both feet down
    air = before[:, 1] - before[:, 0] > 0.3  # the kick
    np.testing.assert_allclose(tr.ref_feat.joints[air, 8], tr.clip_feat.joints[air, 8], atol=1e-3)
    upper = [3, 6, 9, 12, 15, 16, 17, 18, 19, 20, 21]
    rel, rel0 = (f.joints[:, upper] - f.joints[:, :1] for f in (tr.ref_feat, tr.clip_feat))
    np.testing.assert_allclose(rel, rel0, atol=1e-9)
    # re-grounding after a penetrating foot is lifted moves the root a few mm at most (6.2 mm)
    assert np.abs(tr.ref_feat.joints[:, 0] - tr.clip_feat.joints[:, 0]).max() < 8e-3
    # the offsets: a still foot 2 cm up comes down 2 cm; one 10 cm up, or moving at 1 m/s, stays
    t = 5
    lows = np.tile([[0.02, 0.0]], (t, 1))
    still = np.zeros((t, 2, 3))
    dz = support_offsets(lows, still, 30.0, (0.03, 0.06), (0.3, 0.6), sigma=0)
    np.testing.assert_allclose(dz, np.tile([[-0.02, 0.0]], (t, 1)))
    assert not support_offsets(lows * 5, still, 30.0, (0.03, 0.06), (0.3, 0.6), sigma=0).any()
    moving = still + np.arange(t)[:, None, None] * np.array([1.0 / 30, 0, 0])
    assert not support_offsets(lows, moving, 30.0, (0.03, 0.06), (0.3, 0.6), sigma=0).any()
    # lower_feet moves the ankle by the offset and keeps the foot's world orientation
    from mocon.formats.leg_ik import forward_kinematics_np

    rest = dyn.character.rest_joints
    off = np.zeros((kick.num_frames, 2, 3))
    off[..., 2] = [0.03, 0.01]  # up: always within the leg's reach
    low = move_ankles(kick, rest, off)
    p0, r0 = forward_kinematics_np(kick.poses, kick.trans, rest)
    p1, r1 = forward_kinematics_np(low.poses, low.trans, rest)
    np.testing.assert_allclose(p1[:, [7, 8]] - p0[:, [7, 8]], off, atol=1e-6)
    np.testing.assert_allclose(r1[:, [7, 8]], r0[:, [7, 8]], atol=1e-9)
    config.use_overlay({"control": {"support": {"height": [0.06, 0.03]}}})
    try:
        with pytest.raises(MoconError, match=r"support\.height"):
            TrackSettings.from_config()
    finally:
        config.use_overlay(None)


def test_planted_feet_are_the_reference_support_feet(dyn):
    """The feet the foot_slide term keeps in place: in the walk one foot supports the body in most
    frames and stays put there, in the jump's flight none is planted."""
    tr = Tracker(dyn, make_sampler("none"), TrackSettings.from_config())
    tr.setup(load_deepmimic("walk", fps=30, body=dyn.body), None)
    toes = tr.ref_feat.joints[:, [10, 11], :2]
    assert tr.planted.shape == (tr.num_frames, 2) and tr.planted.any(axis=1).mean() > 0.8
    moved = np.linalg.norm(np.gradient(toes, axis=0), axis=-1)  # m per frame
    assert moved[tr.planted].max() < 0.2 / 30 and moved[~tr.planted].max() > 0.02
    tr.setup(load_deepmimic("jump", fps=30, body=dyn.body), None)
    lows = dyn.foot_lows(tr.ref_states)
    assert not tr.planted[lows.min(axis=1) > 0.05].any() and tr.planted[:10].all()


def test_default_sampler_tracks_the_walk_closely(dyn):
    """With the default widths and costs the physical walk stays close to the clip it tracks (the
    old bound-scaled uniform box crouched and flailed: 133 mm at N=200, K=10)."""
    from mocon.eval import metrics

    ref = load_deepmimic("walk", fps=30, body=load_body_model("free")).slice(0, 24)
    st = TrackSettings.from_config(num_samples=200, num_saved=10)
    tr = Tracker(dyn, make_sampler("uniform"), st)
    r = tr.track(ref, seed=0)
    assert r.best.success
    sim_j = dyn.features(r.best.states).joints
    assert metrics.mpjpe(sim_j, tr.ref_feat.joints) < 60.0
    # upright: the pelvis within 4 cm of the reference's height in every frame (no crouch)
    assert np.abs(sim_j[:, 0, 2] - tr.ref_feat.joints[:, 0, 2]).max() < 0.04


def test_flat_ankle_targets_turn_the_planted_foot_to_the_reference_foot(dyn):
    """With the candidate's hip and knee targets and the start root, the flat ankle target puts the
    foot box (MuJoCo's forward kinematics) at the reference foot's world orientation; the other foot
    and every other joint keep their targets; ``keep`` adds the ankle's correction back."""
    import mujoco

    from mocon.control.tracker import flat_ankle_targets

    ref = dyn.reference_states(load_deepmimic("walk", fps=30, body=load_body_model("free")))
    t, rng = 6, np.random.default_rng(0)
    start = ref[t - 1 : t + 1].copy()  # two start states: another root orientation than the reference's
    start[:, 3:6] += rng.normal(0, 0.1, (2, 3))
    corr = rng.uniform(-0.3, 0.3, (2, 3, 51))
    target = ref[t, 6:57][None, None] + corr
    planted = np.array([True, False])
    flat = flat_ankle_targets(target, corr, start, ref[t], planted, keep=False)

    m, d = dyn.sim.model, mujoco.MjData(dyn.sim.model)
    foot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "left_ankle")

    def foot_rotation(state):
        d.qpos[:] = dyn.sim.map.to_mujoco(state[None])[0][0]
        mujoco.mj_kinematics(m, d)
        return d.geom_xmat[foot].reshape(3, 3).copy()

    want = foot_rotation(ref[t])
    for k in range(2):
        for j in range(3):
            s = start[k].copy()
            s[6:57] = flat[k, j]
            np.testing.assert_allclose(foot_rotation(s), want, atol=1e-9)
    changed = np.nonzero(np.abs(flat - target).max(axis=(0, 1)) > 0)[0]
    assert len(changed) == 3 and changed[0] % 3 == 0  # one joint: the left ankle
    kept = flat_ankle_targets(target, corr, start, ref[t], planted, keep=True)
    np.testing.assert_allclose(kept[..., changed], flat[..., changed] + corr[..., changed])
    with pytest.raises(MoconError, match="flat_stance_feet"):
        TrackSettings.from_config(flat_stance_feet="level").validate()


def test_initial_state_starts_the_com_at_the_reference_mean_velocity(dyn):
    """The start state's CoM moves at the reference CoM's mean horizontal velocity over the window (the
    DeepMimic walk's first frame moves sideways at ~0.1 m/s, its next frames do not), its pose and
    vertical velocity are the reference's; a window of one frame keeps the reference's own state."""
    ref = load_deepmimic("walk", fps=30, body=load_body_model("free"))
    tr = Tracker(dyn, make_sampler("uniform"), TrackSettings.from_config(initial_com_window=5 / 30))
    tr.setup(ref, None)
    cv = tr.ref_feat.com_vel
    assert np.linalg.norm(cv[:5, :2].mean(axis=0) - cv[0, :2]) > 0.05  # the clip's first frame differs
    start = dyn.features(tr.initial_beam().states[:1])
    np.testing.assert_allclose(start.com_vel[0, :2], cv[:5, :2].mean(axis=0), atol=1e-9)
    np.testing.assert_allclose(start.com_vel[0, 2], cv[0, 2], atol=1e-9)
    np.testing.assert_allclose(start.joints[0], tr.ref_feat.joints[0], atol=1e-12)
    own = Tracker(dyn, make_sampler("uniform"), TrackSettings.from_config(initial_com_window=0.0))
    own.setup(ref, None)
    np.testing.assert_array_equal(own.initial_beam().states[0], own.ref_states[0])
    with pytest.raises(MoconError, match="initial_com_window"):
        TrackSettings.from_config(initial_com_window=-1.0)


def test_a_fitted_reference_is_low_passed_by_its_own_setting():
    """`mocon capture` and the evaluation track a reference fitted to keypoints low-passed by
    smooth_fitted_reference (its jitter threw the character off); a given reference by smooth_reference."""
    c = config.load("control")
    assert c["smooth_fitted_reference"] != c["smooth_reference"]
    assert TrackSettings.from_config(fitted=True).smooth_reference == c["smooth_fitted_reference"]
    assert TrackSettings.from_config().smooth_reference == c["smooth_reference"]
    assert TrackSettings.from_config(fitted=True, smooth_reference=0.1).smooth_reference == 0.1


def test_a_fitted_reference_is_smoothed_along_the_cameras_depth(dyn):
    """A fitted walk whose root jitters 5 cm along the camera's depth every other frame (a monocular
    fit's depth): tracked with the camera, the reference's root along the depth is low-passed by
    smooth_fitted_depth and the other axes are left alone; a given reference is not touched."""
    ref = load_deepmimic("walk", fps=30, body=load_body_model("free"))
    cam = Camera.look_at((1.0, -5.0, 1.2), (1.0, 0.0, 0.9), 1280, 720)  # depth along +Y
    jitter = ref.trans.copy()
    jitter[:, 1] += 0.05 * (-1.0) ** np.arange(ref.num_frames)
    noisy = Motion(poses=ref.poses, trans=jitter, shape=ref.shape, fps=ref.fps)
    sigma = float(config.load("control")["smooth_fitted_depth"])
    assert sigma > 0.0
    tracked = {}
    for fitted in (True, False):
        st = TrackSettings.from_config(fitted=fitted, smooth_reference=0.0, ground_reference="none",
                                       support_feet=False)  # fmt: skip
        assert st.smooth_depth == (sigma if fitted else 0.0)
        tr = Tracker(dyn, make_sampler("uniform"), st, camera=cam)
        tr.setup(noisy, None)
        tracked[fitted] = tr.ref.trans
    np.testing.assert_array_equal(tracked[False], jitter)
    np.testing.assert_allclose(tracked[True][:, [0, 2]], jitter[:, [0, 2]], atol=1e-12)
    assert np.abs(tracked[True][:, 1] - ref.trans[:, 1]).mean() < 0.01  # the jitter is 0.05 m
    with pytest.raises(MoconError, match="smooth_fitted_depth"):
        TrackSettings.from_config(fitted=True, smooth_depth=-1.0)


def test_lookahead_ranks_a_state_about_to_drift_away_behind_a_steady_one(dyn):
    """Two candidates at frame 10 of the walk: the reference state 3 cm to the side (a small L_sam) and
    the reference state itself with its root thrown sideways at 3 m/s (L_sam 0 when the velocity
    terms are off). Greedy selection keeps the thrown one; rolled on 6 frames it drifts past
    ``max_root_distance`` and the lookahead keeps the steady one."""
    from mocon.control.losses import TERMS
    from mocon.control.tracker import Rollout
    from mocon.sim.state import Q_DIM

    ref = load_deepmimic("walk", fps=30, body=load_body_model("free"))
    weights = {k: 0.0 for k in TERMS} | {"tra_pose": 1.0, "tra_joints": 10.0, "tra_root": 5.0}
    t = 10
    picks = {}
    for frames in (0, 6):
        st = TrackSettings.from_config(
            num_saved=1, weights=weights, lookahead_frames=frames, lookahead_per_saved=2
        )
        tr = Tracker(dyn, make_sampler("uniform"), st)
        tr.setup(ref, None)
        steady, thrown = tr.ref_states[t].copy(), tr.ref_states[t].copy()
        steady[0] += 0.03
        thrown[Q_DIM] += 3.0
        states = np.stack([steady, thrown])
        roll = Rollout(states, dyn.features(states), np.zeros((2, 2), bool), np.zeros(2, bool))
        loss, _, failed = tr._score(t, roll, dyn.features(states).joints)
        assert not failed.any() and loss[1] < loss[0]
        picks[frames] = tr._select(t, loss, states, np.zeros((2, 51)))
    assert picks[0].tolist() == [1] and picks[6].tolist() == [0]
    with pytest.raises(MoconError, match="lookahead.per_saved"):
        TrackSettings.from_config(lookahead_per_saved=0)


def test_a_fitted_reference_is_tracked_with_the_fitted_weights_and_box():
    """control.yaml's `fitted` section: a reference fitted from keypoints gets its L_sam weights and its
    uniform box (drawn corrections no wider than the fitted scale of the widths), a given reference
    the plain ones; a key the section cannot replace is named."""
    from mocon.control.samplers import ReferenceFrame, sampling_widths

    c = config.load("control")
    over = c["fitted"]
    for name, w in over["weights"].items():
        assert TrackSettings.from_config(fitted=True).weights[name] == w != c["weights"][name]
        assert TrackSettings.from_config().weights[name] == c["weights"][name]
    ref = ReferenceFrame(index=1, pose=np.zeros(51), state=np.zeros(114), previous=None)
    rng = np.random.default_rng(0)
    spread = {}
    for fitted in (True, False):
        draws = make_sampler("uniform", fitted=fitted).propose(np.zeros((4, 114)), ref, 500, rng)
        spread[fitted] = np.abs(draws).reshape(-1, 51).max(axis=0)
    widths = sampling_widths()
    scale = over["samplers"]["uniform"]["scale"]
    assert np.all(spread[True] <= scale * widths + 1e-12)
    assert spread[False].sum() > 1.3 * spread[True].sum()  # the plain box, clipped to the bounds
    try:
        config.use_overlay({"control": {"fitted": {"weights": {"no_such_term": 1.0}}}})
        with pytest.raises(MoconError, match="no_such_term"):
            TrackSettings.from_config(fitted=True)
    finally:
        config.use_overlay(None)


def test_a_person_far_in_the_image_is_tracked_with_the_far_weights(dyn):
    """A fitted reference seen from 15 m (~100 px/m) gets control.yaml's fitted.far weights (the root
    orientation held harder); seen from 4.4 m (~330 px/m), or as a clean clip, the plain ones."""
    from mocon.kinematic import synthetic
    from mocon.kinematic.camera import fov_focal

    walk = load_deepmimic("walk", fps=30, body=dyn.body)
    joints = synthetic.pose(walk, dyn.body).joints.numpy()
    fitted = TrackSettings.from_config(fitted=True)
    far_rot = config.load("control")["fitted"]["far"]["weights"]["root_rot"]
    assert fitted.far_weights == {"root_rot": far_rot} and far_rot != fitted.weights["root_rot"]
    used, cams, focal = {}, {}, fov_focal(1280, 720)
    for distance in (15.0, 4.4):
        cam = cams[distance] = synthetic.pitched_camera(joints, distance, -60.0, 4.0, 12.0, focal)
        tr = Tracker(dyn, make_sampler("none"), TrackSettings.from_config(fitted=True), camera=cam)
        tr.setup(walk, None)
        scale = float(np.median(tr.px_per_m))
        assert (scale < fitted.far_max_scale) == (distance > 10)
        used[distance] = tr.weights["root_rot"]
    assert used == {15.0: far_rot, 4.4: fitted.weights["root_rot"]}
    clean = Tracker(dyn, make_sampler("none"), TrackSettings.from_config(), camera=cams[15.0])
    clean.setup(walk, None)
    assert clean.weights == TrackSettings.from_config().weights


def test_refinement_keeps_the_better_path_and_smooths_the_corrections(dyn):
    """A refinement pass (about the best path's low-passed corrections, in a box of refine_scale x the
    widths) replaces the first search's path only at a lower mean L_sam: on the walk it does, and its
    corrections jump less from frame to frame; an over-smoothed, too narrow pass is not taken."""
    ref = load_deepmimic("walk", fps=30, body=load_body_model("free")).slice(0, 24)

    def trial(**refine):
        st = TrackSettings.from_config(num_samples=200, num_saved=10, **refine)
        tr = Tracker(dyn, make_sampler("uniform"), st)
        tr.setup(ref, None)
        return tr, tr.run_trial(0)

    _, first = trial(refine_passes=0)
    tr, refined = trial(refine_passes=1, refine_scale=0.3, refine_sigma=1.5)
    assert first.success and first.passes == 1 and tr.sampler.name == "uniform"
    assert refined.success and refined.passes == 2 and refined.mean_loss < first.mean_loss

    def jump(r):
        return np.abs(np.diff(r.corrections[1:], axis=0)).mean()

    assert jump(refined) < 0.5 * jump(first)
    _, kept = trial(refine_passes=1, refine_scale=0.01, refine_sigma=20.0)
    assert kept.passes == 1 and np.array_equal(kept.states, first.states)


def test_pure_pd_stays_pure_pd_after_it_tracks(dyn):
    """The pure-PD baseline (sampler none) that stands a few frames is not refined: a refinement pass
    would sample corrections about it, and it would no longer be the baseline; it simulates no more than
    with refinement off."""
    rollouts = {}
    for passes in (0, 1):
        st = TrackSettings.from_config(num_samples=1, num_saved=1, max_restarts=0, refine_passes=passes)
        dyn.rollouts = 0
        r = Tracker(dyn, make_sampler("none"), st).track(_standing(dyn, 8)).best
        rollouts[passes] = dyn.rollouts
        assert r.success and r.passes == 1 and not r.corrections.any()
    assert rollouts[1] == rollouts[0] > 0
