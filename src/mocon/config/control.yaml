# Sampling-based motion control (Neural MoCon, "Motion capture with neural motion control" and
# supplement "Sampling details", "CMA-ES", "Success rate"). Loaded by mocon.control.

# Search: N candidates per frame in all (spread evenly over the K saved start states: N/K each),
# the K best end states are saved as start states of the next frame (Liu et al. 2010's beam).
num_samples: 1000        # N
num_saved: 20            # K
# The K saved states are the K best of the frame, whatever their parents. At most 5 / 2 per parent
# (diversity, so that the beam does not collapse onto one lineage): run 5/10 67.9 mm / 2/10 65.0 mm,
# against 6/10 58.8 mm (uniform, N=1000, K=20, 10 trials): not kept.
sampling_hz: 30          # reference resampled to this rate; one target pose per frame
max_resampling: 100      # redraws of candidates whose rollout is invalid (exploded), per round

# PD target of frame t: q_bar = R(q~_t) exp(target_lead * w~_t) (+) dq, i.e. the reference pose fed
# forward by its own velocity. The paper's PD tau = Kp (q_bar - q) - Kd w lags a moving reference by
# (Kd/Kp) w = 0.1 s * w for every joint of its table: with q_bar = q~ the hips/knees lag 0.12/0.13 rad
# on average (max 0.21/0.41) on the DeepMimic walk with the root held; with target_lead = Kd/Kp = 0.1 s
# 0.03/0.03 (experiments/diagnose_tracking.py). 0 = the paper's q_bar = q~ + dq. The corrections dq
# (what samplers and the prior produce) are relative to this lead target.
target_lead: 0.1         # s
# The PD target within a frame: held (false: the paper's piecewise-constant target, a step every 33
# ms) or ramped linearly over the frame's 8 control steps from the previous frame's target (true;
# mocon.sim.rollout.substep_targets). Uniform, N=1000, K=20, 2 trials (bench/fidelity.py), held ->
# ramped: walk 25.5 -> 23.2 mm, e_S 8.5 -> 8.1; jump 57 -> 47; kick 89 -> 70; punch 32.7 -> 31.2 mm,
# e_S 11.4 -> 9.8; seeds 2-5 as well: run 3/6 -> 2/6 (a toss-up), kick 0/6 both (seeds 2-5: 72 -> 59
# mm); make demo (seed 0 / 1): 71.2 / 73.6 -> 66.5 / 76.6 mm, e_S 14.1 / 15.3 -> 12.7 / 13.1.
ramp_targets: true
# (Keeping each sampled correction for 3 frames, as the public SamCon samples at 10 Hz, each saved
# state rolled on with its correction in between: walk 67.8 mm, run 0/2 (16 of 25 frames), uniform,
# N=1000, K=20, 2 trials: not kept.)
# Planted feet's ankle PD targets (mocon.control.tracker.flat_ankle_targets): "none" (the reference's
# ankle + correction), "keep" (the ankle that turns the foot to the reference foot's world orientation
# given the candidate's hip and knee targets, + correction) or "replace" (that ankle, no correction).
# The tracked walk's stance feet stand on an edge or a corner (1-2 box corners within 5 mm of the
# floor), sliding 0.46-0.51 m/s. Uniform, N=1000, K=20, 2 trials (walk / run / jump / kick / punch;
# frames reached where 0/2; skating): none 22.7 mm 0.91 / 2/2 59.6 / 32 of 54 / 37 of 47 / 2/2 29.3;
# keep 19.7 mm 0.83 / 1/2 60.8 / 26 / 28 / 2/2 31.8 (skating 0.97-1.00 on the others); replace
# 36.8 mm 0.79 / 0/2 (16 of 25). Only the walk gains.
flat_stance_feet: "none"
# Shift the reference vertically onto flat ground (mocon.control.grounding): none; clip (one shift: the
# lowest foot point over the clip on z = 0; DeepMimic walk on FreeBody sinks 17.5 mm); stance (per
# frame: the planted foot on z = 0, interpolated through flight). With clip, the kick's stance foot
# hovers 3-6 cm for the whole kick (the run's 6 cm) and the tracker hops, drifts and falls.
ground_reference: stance
grounding:
  max_height: 0.08       # m: the lower foot is planted when at most this high after the clip shift ...
  max_speed: 0.6         # m/s: ... and its ankle slower than this
# Feet the grounded reference holds just above the ground while they barely move are put on it by leg
# IK (mocon.control.grounding.support_offsets, move_ankles): the kick's back foot hovers 25-33 mm in its
# wind-up, so the character stood on one leg and drifted 145 mm from the reference in 10 frames (33
# mm supported). Uniform, N=1000, K=20, 2 trials (bench/fidelity.py), false -> true: walk 23.2 -> 22.7
# mm; run 0/2 (72.8 mm) -> 2/2 (59.6); jump 0/2 both (30 -> 33 of 54 frames); kick 0/2 -> 1/2; punch
# 31.2 -> 30.5 mm; make demo (earlier fit) 72.5 -> 69.3 mm, e_S 13.1 -> 11.4, 1 -> 2 of 2 trials.
# Also measured (2 trials, walk / run): levelling the planted reference feet on their boxes (the walk
# stands on the toe edge through its stance, 4-16 deg toe-down; the ankle turned by the least rotation
# that makes the sole level while the foot is near the ground, slow and tilted < 15-30 deg) 30.7 mm,
# skating 0.94 / 0/2 (20 of 25 frames): not taken. Retargeting the feet by orientation (the clip's
# level feet, mocon.formats.deepmimic), walk / run / jump / kick / punch, 2 trials: 26.2 mm, skating
# 0.96 / 1/2 75.4 mm / 30 of 54 / 28 of 47 / 2/2 30.3 mm (against 22.7, 0.91 / 2/2 59.6 / 32 / 37 /
# 29.3): not taken either. Since then the retarget itself keeps the clip's level feet (the toe base at
# the target's foot angle, mocon.formats.deepmimic.target_toe_drop: a correction of the retarget, the
# references change with it). With the lookahead, 10 trials walk / run, 5 jump / kick / punch (success,
# MPJPE / W-MPJPE / e_S mm, skating (clip's); frames reached where 0/5), toe-down -> level: walk 10/10
# 22.3 / 72.2 / 7.59, 0.92 (0.03) -> 10/10 22.8 / 75.1 / 7.49, 0.94 (0.03); run 6/10 47.9 / 178.1 / 14.93,
# 0.82 (0.75) -> 9/10 50.7 / 191.5 / 15.41, 1.00 (0.80) (the 6 trials both finish: 47.9 -> 50.7); jump
# 35 -> 33 of 54; kick 39 -> 33 of 47; punch 5/5 29.1 / 170.1 / 10.29, 0.94 (0.64) -> 5/5 29.8 / 178.1 /
# 9.99, 0.94 (0.62). make demo (6 seeds, against its truth, level now too): 55.9 -> 53.3 mm.
support_feet: true
support:
  height: [0.03, 0.06]   # m: a foot's lowest point this close to the ground is moved fully / not at all
  speed: [0.3, 0.6]      # m/s: its ankle this slow horizontally: fully / not at all
  sigma: 1.0             # frames: Gaussian smoothing of the offsets over time
# (Footskate cleanup of a fitted reference, Kovar et al. 2002, measured, not kept: each stance foot -- the
# lower foot, lowest point < 5 cm, ball of the foot < 1.5 m/s -- held at its mean position over the
# stance by leg IK, offsets smoothed by 1.5 frames. make demo's fit glides (its lower toe 0.66 m/s, root
# 0.97); locked 0.40. `mocon demo --trials 1 --seed S`, S = 0-3, means (MPJPE / PA-MPJPE / e_S / e_fz
# mm, skating): 48.46 / 40.00 / 7.07 / 16.97, 0.83 -> 49.31 / 39.48 / 6.41 / 16.08, 0.81. vtest.avi's
# fit (no keypoints in the tracker, prior, seeds 0-2; 0-1 locking the ankle): 30 / 24 / 20 -> 22 / 21 / 27
# of 52 frames.)
planted:                 # a reference foot the foot_slide term keeps in place (after grounding)
  max_height: 0.02       # m: its lowest point at most this high ...
  max_speed: 0.2         # m/s: ... and its ankle and toes slower than this horizontally
# Gaussian low-pass of the reference (seconds) before it is tracked (mocon.motion.Motion.smoothed):
# none for a given reference (mocap: sigma 0.067 s took the run from 2/2 to 0/2 at N=1000, K=20); a
# reference fitted from 2D keypoints by `mocon capture` gets smooth_fitted_reference: a fitted reference
# jitters (its first frame's finite-difference velocity threw the character sideways at 0.8 m/s).
# make demo (the fit of the motion model trained on the real captures too, supported feet; MPJPE /
# e_S / e_fz mm against the truth; fit 52.3 / 10.2 / 46.8): sigma 0 fell at frame 13; 0.02 60.3 /
# 10.5 / 31.1; 0.033 51.8 / 9.4 / 33.5; 0.05 54.8 / 10.6 / 33.3; 0.067 58.7 / 11.3 / 35.4; 0.1 60.9 /
# 10.4 / 33.5 (2 of 2 trials each). With the earlier, jerkier fit (e_S 16) 0 / 0.033 / 0.067 / 0.1
# tracked 19 / 30 / 39 / 39 of 39 frames.
smooth_reference: 0.0
smooth_fitted_reference: 0.033
# A fitted reference's root along the camera's ground axis (the depth a monocular view cannot see;
# mocon.kinematic.camera.Camera.ground_axis) gets a further Gaussian low-pass of this many seconds
# (mocon.motion.Motion.smoothed_along: about its straight-line trend, so a walk towards the camera
# keeps its speed) when the tracker has the camera. make demo's fitted walk crosses the view; its
# root's depth velocity swings -0.8..+0.85 m/s (the truth's -0.16..0.15), 0.29 m/s in the first frame
# after smooth_fitted_reference: the character kept that sideways momentum and ended 27 cm deeper than
# the truth (seed 0). `mocon demo --trials 1 --seed S`, S = 0-7, means (MPJPE / PA-MPJPE / e_S / e_fz
# mm against the truth, skating): 0 54.9 / 43.0 / 9.97 / 32.4, 0.96 (50.6-64.5); 0.4 54.0 / 42.7 /
# 9.23 / 29.1, 0.94 (51.8-57.2). Padded by the end frames instead of about the trend (seeds 0-7): 0.1
# (seeds 0-3) 54.4 / 42.7 / 9.46 / 27.1; 0.2 54.8 / 42.3 / 10.13 / 26.7; 0.4 54.2 / 42.4 / 9.46 / 29.9.
smooth_fitted_depth: 0.4
# A reference fitted from 2D keypoints (tracked with L_reproj: `mocon capture`, `mocon track --fitted`,
# the evaluation's fitted references) is tracked with these in place of `weights` and `samplers` below:
# a joint-velocity term 10x stronger and the uniform box at half its widths. make demo (`mocon demo
# --trials 1 --seed S`, S = 0-7, means; MPJPE / PA-MPJPE / e_S / e_fz mm against the truth, foot
# skating; fit 50.82 / 41.61 / 8.69 / 25.26, 1.00; 8 of 8 tracked in every row):
#   weights and box as below                    54.15 / 43.82 / 9.30 / 25.29, 0.97 (per seed 49.5-60.4)
#   uniform scale 0.5                           53.95 / 41.42 / 8.80 / 22.05, 0.87
#   dyn_joints 0.1                              51.76 / 42.09 / 7.78 / 28.63, 0.93
#   both (these)                                51.53 / 39.93 / 6.51 / 23.23, 0.86 (46.3-61.8); the trial
#     of least mean L_sam of 2 (make demo's 2 trials): 49.13 expected over the 28 pairs (correlation of
#     a trial's mean L_sam with its MPJPE 0.87)
#   both, with condim 3 (character.yaml)        50.01 / 40.95 / 8.72 / 15.67, 0.94 (condim 3 with the
#     half box: the clean punch falls, 0/2 at frame 20 of 65; see character.yaml's condim)
# (Motion.smoothed's end padding: the first row by the end frames, the scale-0.5 row by point
# reflection, the others by the line through the end frames, as now.) Not for a clean clip
# (bench/fidelity.py, uniform, N=1000, K=20, 2 trials, both: walk 20.3 -> 28.9 mm, e_S 7.48 -> 5.78,
# skating 0.91 -> 0.73; run 2/2 50.1 mm -> 0/2, 14 of 25 frames): without keypoints the search needs
# the whole box.
# The sampler of such a reference when none is asked for (mocon capture, make demo): the neural prior
# (at prior.yaml's sampler.fitted_sigma_scale and fitted_explore). make demo's eight seeds (`mocon demo
# --trials 1 --seed S`, S = 0-7; MPJPE / PA-MPJPE / e_S / e_fz mm, skating, per-seed MPJPE): uniform
# 49.35 / 40.24 / 6.87 / 23.28, 0.87 (46.6-51.6); prior 49.87 / 40.45 / 6.53 / 16.78, 0.76 (46.8-55.3;
# `make demo`'s seeds 0 and 1 its two worst, 52.7 mm against the fit's 50.6); prior with a quarter of
# the draws from the uniform box 49.40 / 40.29 / 6.50 / 16.05, 0.83 (47.8-50.8).
# The root orientation term root_rot 3x stronger (60 against 20) for a fitted reference of a person far
# from the camera (fitted.far): there the tracked character leaned back 4-5 deg and rolled 5 deg
# against a reference that did not (MPJPE well above its PA-MPJPE). The capture's default sampler (the
# prior), MPJPE / PA-MPJPE / e_S / e_fz mm against the truth, skating (root_rot 20 -> 60):
#   the walk 15 m away (experiments/far_camera_capture.py OUT --seeds 0 .. 7; fit 51.88 / 41.52 / 19.48 /
#     45.73): 59.12 / 40.96 / 7.58 / 26.81, 0.85 -> 51.59 / 40.47 / 7.67 / 24.70, 0.89 (every seed
#     better; seeds 0-3 at 40: 52.84, at 150: 55.89 / 44.74 against 56.68 at 20 and 50.10 at 60)
#   the walk 21 m away (--distance 21 --height 6 --pitch 19, seeds 0-7; fit 58.37 / 44.65 / 23.01 / 35.70):
#     68.62 / 44.70 / 8.70 / 21.19, 0.86 -> 62.84 / 44.57 / 8.36 / 20.15, 0.88
#   make demo (`mocon demo --trials 1 --seed S`, S = 0-3; fit 50.64 / 41.44 / 8.48 / 25.49): 49.33 /
#     40.22 / 6.40 / 16.12, 0.85 -> 48.65 / 40.78 / 6.54 / 18.30, 0.98; `make demo` (2 trials) 48.5 /
#     38.8 / 5.9 / 13.9, 0.77 -> 48.2 / 41.2 / 6.7 / 18.9, 0.97: near the camera (333 px/m) it costs
#     all but MPJPE, so it is for a person smaller than far.max_scale only
#   the walk 9 m from a camera 3 m up (--distance 9 --height 3, 159 px/m, seeds 0-3; fit 50.46 / 40.29 /
#     12.64 / 41.67): 54.08 / 40.42 / 6.74 / 23.13, 0.82 -> 51.94 / 40.80 / 7.77 / 25.44, 0.91: MPJPE for
#     e_S, e_fz and skating, a trade, so the step lies between it and the 15 m view
# On the clean clips (all weights, uniform, N=1000, K=20, 6 trials): walk 6/6 22.1 / 64.4 / 7.39 (10
# trials at 20: 22.8 / 75.1 / 7.49), run 3/6 51.8 against 5/6 50.5 at 20: only for fitted references.
fitted:
  default_sampler: prior
  weights:
    dyn_joints: 0.1
  far:                   # a person smaller in the image than max_scale (median px/m at the reference root)
    max_scale: 120.0     # between the walk 15 m away (96 px/m: a gain) and 9 m away (159 px/m: a trade)
    weights:
      root_rot: 60.0
  samplers:
    uniform:
      scale: 0.5
# The character starts in the reference's first state (supplement "Sampling details"), its velocities
# finite differences of the reference, with the root's horizontal velocity offset so that the CoM moves
# at the reference CoM's mean velocity over the first initial_com_window seconds
# (mocon.control.tracker.initial_state; 0: the reference's own). The DeepMimic walk's first frame moves
# sideways at 0.11 m/s (0 at frame 4) and the run's limbs carry its CoM sideways at 0.15 m/s while its
# root never moves sideways: momentum the body keeps, and both tracks drifted to that side.
# Uniform, N=1000, K=20 (bench/fidelity.py --per-trial; success, MPJPE / W-MPJPE / e_S / e_fz mm,
# skating), 0 -> 0.167 s (5 frames): walk (10 trials) 10/10 24.0 / 102.2 / 7.93 / 11.3, 0.92 -> 10/10
# 23.9 / 79.1 / 7.68 / 10.7, 0.93; run (10) 6/10 58.8 / 188.8 / 16.60 / 35.2 -> 8/10 68.9 / 163.4 /
# 17.33 / 47.5 (the 4 trials both settings finish: 53.7 -> 61.0 mm); jump (5) 0/5 both, 31 -> 32 of
# 54 frames, 52.9 -> 56.1 mm; kick (5) 0/5 -> 1/5, 34 -> 37 of 47 frames; punch (5) 5/5 30.4 / 178.0
# -> 4/5 33.7 / 224.8. Less drift on the walk and the run, a worse run pose and a worse punch: off.
# The sideways component alone: walk 26.9 / 81.6 / 8.67, run 8/10 67.7 / 171.9, skating 0.98.
# make demo (fitted walk, MPJPE / e_S / e_fz against the truth): 51.8 / 9.4 / 33.5 -> 53.6 / 9.1 / 32.6.
initial_com_window: 0.0
# Selection (mocon.control.tracker.Tracker._select): the paper keeps the K lowest L_sam of the frame
# (greedy, frames: 0). With lookahead, the per_saved * K lowest are rolled on `frames` more frames with
# their correction held and the K kept are the lowest of L_sam_t + weight * (their summed L_sam over
# those frames); those that fall or drift within them come last. (The paper's limitations: "the
# cumulative error of an undesirable sample may result in failure".)
# Uniform, N=1000, K=20, bench/fidelity.py --per-trial (success, MPJPE / W-MPJPE / e_S / e_fz mm,
# skating, s/frame), greedy -> frames 6, per_saved 3 (60 candidates), weight 1:
# walk (10 trials) 10/10 24.0 / 102.2 / 7.93 / 11.3, 0.92, 0.38 s -> 10/10 22.3 / 72.2 / 7.59 / 11.0,
# 0.92, 0.70 s; run (10) 6/10 58.8 / 188.8 / 16.60 / 35.2, 0.83 -> 6/10 47.9 / 178.1 / 14.93 / 36.9,
# 0.82 (the 4 trials both finish: 57.0 -> 47.6 mm); jump (5) 0/5 both, 31 -> 35 of 54 frames; kick (5)
# 0/5 both, 34 -> 39 of 47 frames; punch (5) 5/5 30.4 / 178.0 / 10.31 / 18.4, 1.2 restarts -> 5/5 29.1
# / 170.1 / 10.29 / 17.5, 0 restarts. frames 3: run 8/10 59.0 / 189.0 (pose as greedy); frames 10:
# run 2 of the first 8 trials (a correction held 0.33 s predicts the next frames poorly). Greedy at
# twice the samples (N=2000) instead: walk 22.7 / 89.2 / 7.66, 0.97 s/frame; run 4/10 66.4 / 197.0 /
# 17.81, 1.42 s/frame (against the lookahead's 0.70 and 0.87 s/frame): more samples, greedier, worse.
# make demo (the fitted walk with its keypoints, MPJPE / PA-MPJPE / e_S / e_fz mm against the truth,
# `mocon demo --trials 1 --seed S`, seeds 0-5, mean): greedy 56.1 / 44.3 / 9.90 / 34.4, lookahead 59.0
# / 44.5 / 9.93 / 34.2 (per seed 62.1 55.7 55.1 61.8 65.9 53.3 against 54.1 51.8 60.1 60.2 57.1 53.3).
# bench/eval_embedded.py --methods kinematic,uniform (the 9 fitted cases, 1 trial; MPJPE / PA-MPJPE /
# e_S / e_fz, success): greedy 88.6 / 65.3 / 16.4 / 38.7, 22% -> 87.6 / 66.3 / 15.4 / 42.0, 33% (run/az-90
# now finishes); the two walks 67.8 -> 64.8 and 62.6 -> 51.9 mm (their fits 62 and 54). On: better
# on every clean clip and on the fitted walks of the eval, within the seeds' spread on make demo's.
lookahead:
  frames: 6
  per_saved: 3          # the frame's per_saved * K lowest candidates are rolled on
  weight: 1.0
# Refinement (ours; mocon.control.tracker.Tracker._refined): a trial that tracked the whole reference is
# searched again `passes` times, each around the best path's corrections low-passed over time (Gaussian,
# `sigma` frames), in a box of `scale` x the sampling widths; a pass's path replaces the best only at a
# lower mean L_sam (the search's own objective). The first search kicks each PD target by a fresh draw
# of the whole box 30 times a second (the tracked walk's stance feet jitter at 0.4-0.5 m/s, turning
# 1-1.5 rad/s about the vertical against the clip's 0.2). Uniform, N=1000, K=20, per seed (MPJPE /
# W-MPJPE / e_S / e_fz mm against the clip, skating; a scratch two-pass script):
#   walk seeds 0 / 1 / 2, first search        20.3 / 67.9 / 8.10 / 9.9, 0.88; 20.4 / 78.8 / 6.86 / 9.9,
#                                             0.94; 22.3 / 52.9 / 6.62 / 12.8, 0.89
#   scale 0.3, sigma 1.5 (these)              15.3 / 86.6 / 5.31 / 7.6, 0.79; 16.2 / 91.5 / 5.23 / 7.2,
#                                             0.79; 16.7 / 91.6 / 5.21 / 10.4, 0.52
#   a second pass of these                    seeds 1 / 2: 15.5 / 73.9 / 5.86, 0.90; 13.7 / 89.3 / 4.46, 0.71
#   scale 0.15, sigma 1.5                     seeds 1 / 2: 21.8 / 111.2 / 5.61, 0.64; 31.8 / 91.7 / 6.62, 0.61
#   scale 0.3, sigma 0 (not low-passed)       23.9 / 76.5 / 8.17; 21.0 / 65.3 / 6.59; 32.3 / 98.3 / 7.56
#   run seeds 0 / 1: the first search 55.7 / 44.5 mm; these fail (frame 19 of 25, L_sam higher: not taken,
#   the run keeps its first path); sigma 0: 44.2 / 48.6.
# bench/fidelity.py --clips walk run --samplers uniform --trials 2, passes 0 -> 1: walk 2/2 20.3 / 73.3 /
# 7.48 / 9.9, 0.91 -> 2/2 17.3 / 82.5 / 5.82 / 9.2, 0.81; run 2/2 50.1 / 205.5 / 14.84 / 34.2, 1.00 the
# same (no pass taken); walk, 6 trials (seeds 0-5): 6/6 21.8 / 80.3 / 7.31 / 10.8, 0.94 -> 6/6 18.6 / 78.1 /
# 5.95 / 9.3, 0.82 at 0.39 -> 0.80 s per frame. make demo (`mocon demo --trials 1 --seed S`, the prior, S = 0-3; MPJPE / PA-MPJPE
# / e_S / e_fz against the truth, skating): 49.34 / 40.22 / 6.40 / 16.12, 0.85 -> 49.57 / 39.80 / 6.02 /
# 15.54, 0.75 (seeds 0 and 2 refined: 48.46 -> 48.15, 50.78 -> 52.04 mm; 1 and 3 kept their first path).
# A pass costs about one more search (the walk 13 -> 27 s). The world error of the refined walk is
# larger (73 -> 83 mm W-MPJPE): the narrow box corrects a drift less. The punch (2 trials): 2/2 30.2 /
# 164.4 / 9.71 / 18.3, 0.95 -> 2/2 26.9 / 114.1 / 7.31 / 18.7, 0.76.
# Two passes: walk 14.5 / 62.1 / 4.68 / 8.9, 0.70; punch 26.2 / 123.4 / 7.01 / 19.5, 0.77; make demo
# seeds 0-3 48.48 / 40.10 / 5.70 / 16.92, 0.80 (better MPJPE and e_S than one pass, worse PA-MPJPE,
# e_fz and skating), and `make demo`'s pick of least mean loss is then its seed 0 at 50.58 / 41.49 mm,
# no better than its fit (one pass: 48.15 / 39.34): one pass. Without the restart cap the run's
# passes failed after 10 restarts each, 2.6x its time per frame for the same path.
refine:
  passes: 1
  scale: 0.3
  sigma: 1.5            # frames
  max_restarts: 2       # a pass that needs more is dropped (a run's passes failed after 10, 2.6x the time)
# A restart that fails again without passing the furthest frame reached goes back restart_back more
# frames each time (a fall shows frames after the balance was lost).
escalate_restarts: true

# Weights of L_sam = L_tra + L_dyn + L_ban + L_reproj (paper: all 1; per-term weights make the units
# comparable: rad^2, m^2, (rad/s)^2, (m/s)^2, px^2). Each term is a sum over joints of squared norms.
weights:
  tra_pose: 1.0          # ||q - q~||^2, geodesic angle per joint (root orientation + 17 movable), rad^2
  tra_joints: 10.0       # sum_j ||(j - r) - (j~ - r~)||^2 over the 24 joints, root-relative, m^2
  # The velocity terms are down-weighted: at 0.01 / 0.1 the (noisy, per-sample) joint angular
  # velocities of the sampled arms and spine dominated L_sam on the walk (raw L_dyn_pose 300-12000
  # (rad/s)^2, i.e. 3-120 weighted against 1-37 for tra_joints) and the search tracked velocities, not
  # the pose: MPJPE 211 mm, 9-10 restarts per trial (uniform, N=200, K=10) against 126-169 mm, 0-7.
  dyn_pose: 0.001        # ||qdot - qdot~||^2, joint angular velocities, (rad/s)^2
  dyn_joints: 0.01       # ||jdot - jdot~||^2, joint linear velocities, (m/s)^2
  ban_ee: 10.0           # sum_m ||d^m - d~^m||^2, planar end-effector-to-CoM vectors, m^2
  # (30, to place the feet under a drifting CoM as the reference does: run 1/10, 56.4 mm, W-MPJPE 178,
  # 9 restarts per trial; walk 10/10 26.9 mm, W-MPJPE 100.4, skating 0.93; uniform, N=1000, K=20, 10
  # trials, against 6/10 58.8 / 189 and 24.0 / 102 / 0.92: not kept.)
  ban_com_vel: 1.0       # ||jdot^CoM - jdot~^CoM||^2, (m/s)^2
  # (5, as public SamCon weighs its CoM velocity against its position: walk 29.8 mm, W-MPJPE 74.5,
  # skating 0.95; run 5/10, 91.5 mm, W-MPJPE 168; 10 trials, against 24.0 / 102 / 0.92 and 6/10, 58.8
  # / 189: less drift for a worse pose; not kept. The sideways component alone, ((jdot^CoM -
  # jdot~^CoM) . u)^2 with u the reference's right-to-left hip direction, at 5: walk 32.6 mm, W-MPJPE
  # 85.7, e_S 9.6, 10 trials: the same trade.)
  # sigma ||Pi(j) - p||^2 / s^2, m^2 (only with 2D keypoints and a camera): s = f / depth of the
  # reference root, the image scale at the person in px/m (mocon.control.losses), so the weight holds
  # for a person of any size in the image. It was 3e-4 per px^2 (tuned on make demo, its person at 333
  # px/m: 3e-4 * 333^2 = 33 per m^2), which left a person 25 m from a street camera (vtest.avi, 48 px/m)
  # with 1/48 of that pull. Per m^2 (33) against per px^2 (3e-4), 4 seeds each (mean MPJPE / PA-MPJPE /
  # e_S / e_fz mm against the truth, skating): the walk 15 m from a camera 4 m up (98 px/m,
  # experiments/far_camera_capture.py --seeds 0 1 2 3) 73.8 / 60.0 / 9.63 / 22.8, 0.96 -> 70.9 / 56.7 /
  # 9.30 / 21.6, 0.96 (its fit 73.7 / 58.9 / 13.05 / 24.7: the physical motion now better on all four);
  # make demo (the same weight there; seeds 0-7) 53.49 / 43.31 / 9.40 / 23.04, 0.94 -> 54.15 / 43.82 /
  # 9.30 / 25.29, 0.97, within the seeds' spread. Earlier, in px^2 on make demo (uniform, N=1000, K=20): 1e-4 / 3e-4 / 1e-3:
  # MPJPE 84.2 / 84.5 / 76.2 (fell at frame 35 of 39), e_S 14.4 / 12.9 / 14.8, e_fz 58.9 / 43.2 / 45.0
  # mm against the ground truth.
  reproj: 33.0
  # Ours (mocon.control.losses): the root orientation alone, rad^2 (uniform, N=200, K=10, 3 trials:
  # 0 / 5 / 20: walk 48 / 56 / 43 mm, run 103 / 94 / 82 mm: in tra_pose it is one rotation of 18 and
  # the run's trunk tilted 20-40 deg)
  root_rot: 20.0
  # ||r - r~||^2, the root (pelvis) position, m^2. The paper's world ||j - j~||^2 weighs it ~24x the
  # joint weight (240 here): a character that lags drags its stance foot forward to catch up. Uniform,
  # N=1000, K=20, 2 trials (bench/fidelity.py), world term (w 10) -> split (10 / tra_root 5): walk
  # 2/2 33.3 -> 2/2 25.5 mm, e_S 9.5 -> 8.5; run 0/2 78 -> 2/2 78; jump 0/2 56 -> 0/2 57; kick 0/2
  # 103 -> 0/2 89; punch 2/2 55 -> 2/2 33 mm.
  # The tracked walk and run drift sideways (mostly to the left) with their feet: root-relative MPJPE
  # 24.0 / 58.8 mm but world MPJPE 102 / 189 mm (10 trials; the run fails on max_joint_error, upright,
  # its root 33-37 cm from the reference's). tra_root 20: walk 23.4 mm, W-MPJPE 80.4 (2 trials); run
  # 1/10, 56.0 mm, W-MPJPE 191.9 (10 trials). A world term on the reference-planted feet, sum of
  # ||(j - j~)|_xy||^2 over their ankle and toes, at 10: walk 25.9 mm, W-MPJPE 99.2, skating 0.90; run
  # 4/10, 56.9 mm, W-MPJPE 186, skating 0.67 (10 trials); at 30 / 100 the walk fell to 31.4 / 36.6 mm
  # (2 trials): it drags a foot that landed off the reference's footprint onto it. Neither kept.
  tra_root: 5.0
  # sum over reference-planted feet of ||dj_xy||^2, ankle and toes, over the frame (m^2; ours).
  # Uniform, N=1000, K=20, 2 trials (walk / run): 0: 22.7 mm, skating 0.91 / 2/2 59.6 mm; 300: 27.6,
  # 0.86 / 0/2 (16 of 25 frames); 3000: 42.0, 0.67 / 1/2 77 mm: less sliding only for a worse pose.
  # (A root angular-velocity term ||w_0 - w~_0||^2 at 0.1 / 1: jump 34 / 31 of 54 frames, kick 36 / 28
  # of 47, against 32 and 37 without: not added.)
  # (A foot-height term, public SamCon's end-effector height on the feet: sum over ankles and toes of
  # (z - z~)^2, world, m^2. make demo, `mocon demo --trials 1 --seed S`, S = 0-7, means (MPJPE /
  # PA-MPJPE / e_S / e_fz mm against the truth, skating): 0 53.49 / 43.31 / 9.40 / 23.04, 0.94; 100
  # 52.35 / 42.26 / 9.52 / 22.77, 0.91 (per seed 50.5-55.0); 300 (seeds 0-3) 54.59 / 45.25 / 10.25 /
  # 24.88. Within the seeds' spread: not added. Rolling friction 0.03 instead of 0.3 (the MuJoCo
  # elliptic cone shares it with sliding): seeds 0-7 53.67 / 42.66 / 9.33 / 23.07 (seeds 0-3 51.1,
  # 4-7 56.2); 0.01 / 0.1 / condim 3 (seeds 0-3) 53.2 / 53.0 / 53.7 against 54.0: no change.)
  foot_slide: 0.0
  # ||h - h~||^2, h = L / M the centroidal angular momentum per kg, (m^2/s)^2 (ours, mocon.control.losses).
  # The tracked jump (0 of 2, 32 of 54 frames) leaves the ground spinning forward, h_y = +0.12 m^2/s
  # against the reference's -0.07..-0.18, and tumbles in its flight; its push-off is also weak (the
  # ankles never extend: -0.21 rad at take-off against the reference's +0.20; knees 0.1-0.17 rad more
  # bent), so the centre of mass peaks 10 cm low, lands 4 frames early with the legs not yet brought
  # forward, and cannot brake its 1.3 m/s. Uniform, N=1000, K=20, 2 trials (bench/fidelity.py; success,
  # frames reached where 0/2, MPJPE / W-MPJPE / e_S mm, skating):
  #   0      walk 2/2 20.3 / 73.3 / 7.48, 0.91; run 2/2 50.1 / 205.5 / 14.84; jump 32 of 54; kick 28 of 47;
  #          punch 2/2 30.2
  #   200    walk 2/2 25.8 / 76.8 / 8.65, 0.83; run 1/2 61.9; jump 50 of 54; kick 1/2 70.7; punch 2/2 30.5
  #   1000   walk 2/2 27.2 / 129.0 / 10.32, 0.88; run 1/2 65.1; jump 50 of 54 (h_y in flight 0.01 against
  #          0.12: no tumble; it fails braking after the landing); kick 28 of 47; punch 2/2 36.5
  # Counted only in the reference's flight (its lowest point above 1.5 cm): 200 jump 36 of 54, run 1/2
  # 64.0; 1000 jump 43, run 5/6 61.4 mm against 5/6 50.5 (seeds 0-5), spinkick 0/2 (29 of 39). Further
  # through the jump, worse on the walk and the run in every form: off.
  ban_ang_mom: 0.0

# Samplers. Corrections are added to the reference's 51-D axis-angle joint pose (17 movable joints,
# skeleton.MOVABLE_SMPL order); bounds per joint are in character.yaml (supplement, Table "bounds").
# `mocon track`, `capture`, `demo`. Walk, N=1000, K=20, 1 trial, these weights and ramped targets
# (bench/fidelity.py): uniform 39/39 frames 24.9 mm, e_S 7.6, 0.27 s/frame; Gaussian 39/39 37.4 mm,
# 0.32 s; CMA-ES (30 generations) fell at frame 36 at 69.3 mm, 2.7 s/frame.
default_sampler: uniform
samplers:
  # Per-joint half widths w (rad, joint axes x y z; symmetric about zero, 0 = not sampled) of the
  # sampling distributions. Legs and upper back after the public SamCon implementation by a co-author
  # of the paper (liangpan99/SamCon, samcon/cfg/walk.yml); ours: lower back and chest 0.1, shoulders
  # and elbows 0.2 (uniform, N=1000, K=20, 2 trials, bench/fidelity.py, legs-only -> these: walk
  # MPJPE 40.1 -> 32.7 mm, punch 1/2 66 mm -> 2/2 44 mm, kick 112 -> 86 mm). The old widths (half
  # the CMA-ES bounds: +-0.78 rad on every arm and spine axis, knees bent +0.32 rad on average)
  # tracked the walk at 133 mm (N=200, K=10).
  # Narrower leg widths do not stop the stance feet sliding (walk / run, 2 trials): these 22.7 mm, run
  # 2/2 59.6, skating 0.91 / 0.85; ankles half (0.3 0.2 0.1) 26.1, run 0/2, 0.93 / 0.82; ankles a
  # quarter 28.6, run 0/2, 0.90 / 0.68; hip abduction half (z 0.3) 24.4, run 0/2, 0.92 / 0.88.
  # Knees 0.4 (the jump's and run's push-off fall short: root 12 cm below the jump's apex): walk 21.9,
  # run 2/2 59.9, jump 0/2 (34 of 54 frames): no gain.
  widths:
    left_hip:       [0.8, 0.2, 0.6]
    left_knee:      [0.2, 0.0, 0.0]
    left_ankle:     [0.6, 0.4, 0.2]
    right_hip:      [0.8, 0.2, 0.6]
    right_knee:     [0.2, 0.0, 0.0]
    right_ankle:    [0.6, 0.4, 0.2]
    lower_back:     [0.1, 0.1, 0.1]
    upper_back:     [0.1, 0.1, 0.1]
    chest:          [0.1, 0.1, 0.1]
    lower_neck:     [0.0, 0.0, 0.0]
    upper_neck:     [0.0, 0.0, 0.0]
    left_clavicle:  [0.0, 0.0, 0.0]
    left_shoulder:  [0.2, 0.2, 0.2]
    left_elbow:     [0.2, 0.2, 0.2]
    right_clavicle: [0.0, 0.0, 0.0]
    right_shoulder: [0.2, 0.2, 0.2]
    right_elbow:    [0.2, 0.2, 0.2]
  uniform:                # Liu et al. 2010: dq ~ U(-scale w, scale w), clipped to the bounds
    scale: 1.0
    follow: false         # centred on the correction that produced the start state (random walk;
                          # N=200, K=10, 1 trial: walk / jump lag grows 2x faster than with false)
    # rho: dq_t = rho dq_t-1 + sqrt(1 - rho^2) U(-w, w) along each path (AR(1): the box's spread, a
    # smaller change per frame). The tracked walk's stance feet slide at the friction cone (|f_t| / mu f_n
    # = 1.00 at the median loaded contact, sliding and rolling together), mostly on one box corner, kicked
    # by each frame's new random target; rho 0.9 halves that slip (walk seeds 0 / 1: 0.15 / 0.16 m/s
    # against 0.38 / 0.32). Uniform, N=1000, K=20, 2 trials (bench/fidelity.py; success, MPJPE / W-MPJPE
    # / e_S mm, skating; frames reached where 0/2), 0 -> 0.9: walk 2/2 20.3 / 73.3 / 7.48, 0.91 -> 2/2
    # 25.0 / 61.4 / 5.72, 0.77; run 2/2 50.1 / 205.5 / 14.84 -> 0/2 (16 of 25); punch 2/2 30.2 -> 1/2
    # 34.5; kick 0/2 (28 of 47) -> 1/2 88.5; jump 32 -> 36 of 54. Smoother feet, less room to recover: 0.
    correlation: 0.0
  gaussian:               # fixed Gaussian, sigma = scale * w, clipped to the bounds
    scale: 0.5
    follow: true          # centred on the correction that produced the start state (random walk)
    correlation: 0.0      # (excludes follow)
  cmaes:                  # Liu et al. 2015 / paper: (mu_w, lambda)-CMA-ES per frame and start state
    popsize: 6
    generations: 30
    # Initial step size, as a fraction of each coordinate's bound width. Kick, N=200-equivalent K=10,
    # 10 generations, 3 trials each (stance grounding): 0.02 0/3, 0.05 0/3, 0.1 0/3, 0.2 3/3 (restarts
    # 1, 9, 0), 0.3 3/3 (8, 1, 5): a narrow start collapses the beam onto one lineage that later falls.
    sigma0: 0.2
    spread: bounds        # initial per-coordinate std sigma0 * (bound width | widths above)
    warm_start: true      # start the next frame's mean at the previous frame's best correction

# Failure handling (supplement, "Success rate"): a frame fails when the best candidate falls or drifts;
# the search restarts `restart_back` frames earlier with fresh samples, at most `max_restarts` times per
# trial; `trials` independent runs (seeds seed, seed+1, ...) give the success rate.
fall:
  root_height_ratio: 0.6 # fallen when the root (pelvis) height is below this fraction of the reference's
  head_height_ratio: 0.6 # ... or the head height below this fraction of the reference head height
  max_joint_error: 0.35  # m, or the mean joint position error to the reference is above this
  # (world error, so with max_root_distance it also bounds drift. Root-relative instead, leaving drift
  # to max_root_distance: run 10/10 but 84.5 mm, W-MPJPE 241, against 6/10 58.8 / 189 (uniform, N=1000,
  # K=20, 10 trials): the tracks that drift away also lose the pose. Not kept.)
drift:
  max_root_distance: 0.5 # m, horizontal distance of the root to the reference root
restart_back: 5          # frames
max_restarts: 10         # per trial (30: the jump still 0/2, 28 of 54 frames, 44.1 mm)
# A trial out of restarts has failed (the paper's success rate: bench/, mocon track, mocon eval). With
# resets left it goes on from the reference's state at the frame that failed (mocon.control.tracker
# Tracker.reset_beam, as a trial starts; each stretch between resets gets max_restarts) and is not a
# success: `mocon capture` uses capture_max_resets, so that a video whose track fails at 1 s still gets
# a physical motion, and an overlay, to its end (metrics.json's `resets` lists the frames).
max_resets: 0
capture_max_resets: 10
trials: 1
checkpoint_every: 5      # frames between beam checkpoints of `mocon track`
