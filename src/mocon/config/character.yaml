# The physical character, from the supplement of Neural MoCon (CVPR 2022).
# Table "Control parameters and joint information": per joint type, geometry, link mass (kg),
# PD gains Kp, Kd and force (torque) limit; its inertia coefficients (0.001 on the diagonal) are a URDF
# placeholder: PyBullet's loadURDF recomputes each link's inertia from its collision shape unless
# URDF_USE_INERTIA_FROM_FILE is passed (pybullet 3.2.7: a 5 kg 0.17 x 0.43 x 0.19 m box reports
# (0.092, 0.027, 0.089) kg m^2 by default), and the public SamCon code with this table loads without it.
# Table "Properties of the physical character and the physics simulator".
# Table "The limitations of joint rotations for CMA-ES" (radians, per axis -x +x -y +y -z +z).
properties:
  total_mass: 53.5
  lateral_friction: 0.9
  rolling_friction: 0.3
  restitution: 0.0
  gravity: 9.81
  control_hz: 240
  sampling_hz: 30
  substeps: 8            # control steps per sampling frame (240 / 30)
  pybullet_solver_iterations: 10
  pybullet_num_substeps: 2

# root: not in the paper's table; it carries the remaining mass so the total is 53.5 kg.
# In the tracked jump's push-off the ankles' flexion motors are at their 100 N m limit in 40-45% of the
# control steps (knees at ~37% of theirs); 150 N m ankles reached 34 of 54 frames against 32 (2 trials):
# the table's limits stay. With 1.5-2x the legs' limits (hips 600, knees 400, ankles 200 N m, a
# diagnosis, not the table) the jump gets through its flight to frame 42 of 54 (2 trials, 79.9 mm).
# The ankle's lever is long: the foot box (heel to toe tips, FreeBody) ends 19.5 cm in front of the
# ankle, DeepMimic's 13.4 cm; a box ending at the ball of the foot (the SMPL foot joint, 13.6 cm):
# walk 22.6 mm (e_fz 6.5 against 10.0), run 1/2 48.9 mm, jump 0/2 (28 of 54 frames), 2 trials: not
# kept.
joints:
  root:          {type: free,     geometry: sphere,  mass: 5.0, kp: null, kd: null, force_limit: null}
  lower_neck:    {type: revolute, geometry: capsule, mass: 0.5, kp: 200, kd: 20, force_limit: 100}
  upper_neck:    {type: revolute, geometry: capsule, mass: 3.0, kp: 200, kd: 20, force_limit: 100}
  chest:         {type: revolute, geometry: sphere,  mass: 8.0, kp: 500, kd: 50, force_limit: 300}
  lower_back:    {type: revolute, geometry: sphere,  mass: 5.0, kp: 500, kd: 50, force_limit: 300}
  upper_back:    {type: revolute, geometry: sphere,  mass: 5.0, kp: 500, kd: 50, force_limit: 300}
  left_clavicle: {type: revolute, geometry: capsule, mass: 1.0, kp: 400, kd: 40, force_limit: 200}
  right_clavicle: {type: revolute, geometry: capsule, mass: 1.0, kp: 400, kd: 40, force_limit: 200}
  left_shoulder: {type: revolute, geometry: box,     mass: 2.0, kp: 400, kd: 40, force_limit: 200}
  right_shoulder: {type: revolute, geometry: box,    mass: 2.0, kp: 400, kd: 40, force_limit: 200}
  left_elbow:    {type: revolute, geometry: box,     mass: 1.0, kp: 300, kd: 30, force_limit: 150}
  right_elbow:   {type: revolute, geometry: box,     mass: 1.0, kp: 300, kd: 30, force_limit: 150}
  left_wrist:    {type: fixed,    geometry: sphere,  mass: 0.5, kp: null, kd: null, force_limit: null}
  right_wrist:   {type: fixed,    geometry: sphere,  mass: 0.5, kp: null, kd: null, force_limit: null}
  left_hip:      {type: revolute, geometry: capsule, mass: 5.0, kp: 500, kd: 50, force_limit: 300}
  right_hip:     {type: revolute, geometry: capsule, mass: 5.0, kp: 500, kd: 50, force_limit: 300}
  left_knee:     {type: revolute, geometry: capsule, mass: 3.0, kp: 400, kd: 40, force_limit: 200}
  right_knee:    {type: revolute, geometry: capsule, mass: 3.0, kp: 400, kd: 40, force_limit: 200}
  left_ankle:    {type: revolute, geometry: box,     mass: 1.0, kp: 300, kd: 30, force_limit: 100}
  right_ankle:   {type: revolute, geometry: box,     mass: 1.0, kp: 300, kd: 30, force_limit: 100}

# Link inertia: "shape" = the solid link shape with the table's mass (mocon.character.builder.shape_inertia),
# what the paper's PyBullet character had; a number = that diagonal on every link (0.001: the placeholder).
inertia: shape

# Correction bounds for sampling (CMA-ES), radians: [-x, +x, -y, +y, -z, +z] in the joint's frame.
bounds:
  left_hip:       [-2.0, 2.0, -0.57, 0.57, -0.27, 0.27]
  left_knee:      [-0.3, 1.57, -0.27, 0.27, -0.0, 0.0]
  left_ankle:     [-0.57, 0.57, -0.57, 1.2, -0.57, 0.57]
  right_hip:      [-2.0, 2.0, -0.57, 0.57, -0.27, 0.27]
  right_knee:     [-0.3, 1.57, -0.27, 0.27, -0.0, 0.0]
  right_ankle:    [-0.57, 0.57, -1.2, 0.57, -0.57, 0.57]
  lower_back:     [-1.57, 1.57, -1.57, 1.57, -1.57, 1.57]
  upper_back:     [-1.57, 1.57, -1.57, 1.57, -1.57, 1.57]
  chest:          [-1.57, 1.57, -1.57, 1.57, -1.57, 1.57]
  lower_neck:     [-0.57, 0.57, 0.0, 0.0, 0.0, 0.0]
  upper_neck:     [-0.57, 0.57, -0.57, 0.57, 0.0, 0.0]
  left_clavicle:  [-1.57, 1.57, -1.57, 1.57, -1.57, 1.57]
  left_shoulder:  [-1.57, 1.57, -1.57, 1.57, -1.57, 1.57]
  left_elbow:     [-1.57, 1.57, -1.57, 1.57, -1.57, 1.57]
  right_clavicle: [-1.57, 1.57, -1.57, 1.57, -1.57, 1.57]
  right_shoulder: [-1.57, 1.57, -1.57, 1.57, -1.57, 1.57]
  right_elbow:    [-1.57, 1.57, -1.57, 1.57, -1.57, 1.57]

# --- Not in the paper: how the character is realised in MuJoCo (see mocon.sim.mjcf). ---
mujoco:
  # Rigid-body frames: SMPL's canonical rest frame (+Y up, facing +Z, left +X) is carried into the
  # Z-up world by a rotation of +90 deg about X (up -> +Z, facing -> -Y, left -> +X), as in AMASS.
  integrator: implicitfast  # actuator damping (kv = Kd) integrated implicitly
  jacobian: sparse
  solver: Newton
  iterations: 10            # the paper's PyBullet solver iterations
  ls_iterations: 10
  # Joint armature (kg m^2, added rotor inertia on every ball-joint DOF). With the table's placeholder
  # 0.001 kg m^2 links the paper's Kp/Kd diverge at 240 Hz without it (tests/test_character.py); with
  # the shapes' inertia free fall is stable at 0, but contact-rich tracking still explodes candidates:
  # walk + kick, uniform, N=200, K=10, 3 trials: armature 0.001 0.91 / 0.34 s per frame (invalid
  # rollouts redrawn), 0.003 0.21 s, 0.01 0.09 s and the best MPJPE (walk 48 mm against 58 / 53).
  armature: 0.01
  # Share of each joint's Kd given to the joint as passive damping (MuJoCo's dof damping, always
  # implicit) instead of the position actuator's kv. MuJoCo drops a clamped actuator's velocity
  # derivative from the implicit step, so once Kd w alone exceeds the force limit the damping is
  # explicit: at Kd dt / I > 2 (ankle: 30 / 240 / 0.022 kg m^2 = 5.7) a foot in the air keeps
  # flipping between +10 and -9.3 rad/s every step for ever. Unclamped the PD is the paper's
  # (tau = Kp e - Kd w); clamped, tau = clamp(Kp e - (1 - s) Kd w) - s Kd w.
  # 0.5 (the cycle cannot exist at any link inertia): the tracked walk's stance feet chatter 4.3 ->
  # 1.2 rad/s (mean |w_k - w_k-1| per step, the same states re-simulated), skating unchanged. Uniform,
  # N=1000, K=20 (bench/fidelity.py; success, MPJPE / W-MPJPE / e_S mm, skating; frames reached where
  # 0/2), 0 -> 0.5: walk (3 trials) 3/3 21.0 / 66.5 / 7.19, 0.90 -> 3/3 20.7 / 71.8 / 7.29, 0.94; run (3)
  # 2/3 50.1 / 205.5 / 14.84, 5.3 restarts -> 3/3 52.4 / 174.3 / 16.99, 1.0; jump (2) 32 -> 38 of 54
  # frames; kick (2) 28 -> 44 of 47; punch (2) 2/2 30.2 / 164.4 / 9.71 -> 2/2 31.3 / 182.0 / 11.20;
  # make demo, seeds 0-3 (MPJPE / e_S / e_fz against the truth) 53.9 / 10.10 / 32.3 -> 56.3 / 10.02 /
  # 28.3, and with smooth_fitted_depth 0.2 53.1 / 9.52 / 26.2 -> 54.4 / 9.97 / 28.6. The clips get
  # further, the poses are no closer: 0 stays.
  damping_share: 0.0
  # The PD error of the ball joints' position actuators (mocon.sim.rollout.geodesic_ctrl): "rotvec"
  # (MuJoCo's: target rotation vector minus the joint's) or "geodesic" (the local rotation to the
  # target at the frame's start, as a spherical-joint PD means). On the tracked run the rotvec error
  # points 25-50 deg away from the local one at the shoulders (|theta| 1-1.7 rad). Uniform, N=1000,
  # K=20, 2 trials (walk / run / jump / kick / punch; frames reached where 0/2): rotvec 22.7 mm / 2/2
  # 59.6 / 32 of 54 / 37 of 47 / 2/2 29.3; geodesic 24.1 / 1/2 82.4 / 30 / 38 / 2/2 27.9 (0 restarts
  # against 1.5); 10 trials, walk / run: rotvec 10/10 24.0 mm / 6/10 58.8 mm, geodesic 10/10 22.9 /
  # 6/10 66.1: no gain with the widths and weights tuned on rotvec, so rotvec stays.
  pd_error: rotvec
  # Contacts. Restitution 0 = critically damped soft contact (dampratio 1, no bounce); time constant
  # 0.02 s = ~5 control steps (MuJoCo needs >= 2 dt). solimp is MuJoCo's default.
  # solref 0.01 (stiffer; the tracked walk's stance foot bounces between 0 and 2.2 body weights of
  # normal force every ~3 frames): walk 29.7 mm, skating 0.92, run 2/2 66.6 mm, skating 0.75 (uniform,
  # N=1000, K=20, 2 trials; 0.02: 22.7 / 0.91, 59.6 / 0.85). PyBullet (the paper's simulator, the same
  # tracker, 1 trial) skates as well: walk 32.4 mm, skating 0.76: the sliding comes from the control.
  solref: [0.02, 1.0]
  # solimp [0.99, 0.999, ...] (10x less soft-contact slip for a pushed box): walk 49.5 mm, skating
  # 0.92, run 2/2 62.8 mm at 3.5 s per frame (2 trials); noslip_iterations 5: walk 36.4 mm, skating
  # 0.83 (1 trial). The stance feet's sliding is not the contact's softness.
  solimp: [0.9, 0.95, 0.001, 0.5, 2.0]
  # condim 6: sliding + torsional + rolling friction. In MuJoCo's elliptic cone the rolling torque
  # shares the cone with sliding: on the tracked walk a stance foot carried 1056 N m of rolling
  # torque at 3898 N normal, using the whole cone, and slid 0.4 m/s. condim 3 (sliding only), uniform,
  # N=1000, K=20, 2 trials: walk 23.2 -> 20.1 mm, run 0/2 -> 1/2 (72.8 -> 42.7), jump 0/2 both, kick
  # 0/2 both (36 -> 28 of 47 frames), punch e_S 9.8 -> 14.4; make demo 1 of 2 -> 0 of 2 trials (29/39
  # frames), so 6 stays. Torsional friction 0.05 (with support_feet): walk 22.7 -> 27.2 mm, run 2/2
  # -> 1/2, jump 59.0 -> 68.9 mm: 0 stays.
  # Again with support_feet and ramped targets (walk / run / jump / kick / punch, 2 trials; frames reached
  # where 0/2): condim 6 (rolling 0.3) 22.7 mm / 2/2 59.6 / 32 of 54 / 37 of 47 / 2/2 29.3 mm; condim 3
  # 19.8 / 2/2 44.6 / 43 / 28 / 0/2 (40 of 65); condim 6 with rolling 0.03 22.8 / 2/2 48.4 / 42 / 30 /
  # 2/2 29.9: no setting wins on every clip, and foot skating stayed 0.82-0.95 in all three.
  # PyBullet's rolling friction is a separate limit (btMultiBodyConstraintSolver: two torsional rows
  # per contact point, |tau| <= 0.3 m x that point's normal impulse, outside the lateral friction).
  # Realised in MuJoCo by a second, rolling-only contact per foot (condim 3 feet at 2 x 0.9 - 0.3
  # sliding plus an explicit condim-6 pair of a collision-less copy of the box, sliding 0.3, rolling
  # 2 x 0.3; the solver splits the normal force about evenly): walk 25.8 mm (W-MPJPE 47.7), run 2/2
  # 59.9 mm, jump 0/2 (30 of 54 frames), uniform, N=1000, K=20, 2 trials; make demo's ground truth
  # tracked 26.8 / 31.8 mm (seeds 0 / 1) against 29.8 / 32.5 here and 20.1 / 20.8 with condim 3. The
  # resistance to the heel-to-toe roll, not the shared cone, is what slows the stance: not kept.
  condim: 6
  # Friction: elliptic cone, impratio > 1 (MuJoCo's advice against soft-contact slip). Walk, uniform,
  # N=200, K=10, 3 trials (bench/fidelity.py): pyramidal / 1: MPJPE 88.6 mm, 2/3; elliptic / 10: 48.0,
  # 3/3; N=1000, K=20, 2 trials: elliptic / 1: 39.7, elliptic / 3: 28.2 mm. At 10 the PD stand of
  # tests/test_character.py blows up (QACC warnings) where 1 and 3 hold it 5 s.
  cone: elliptic            # friction cone: pyramidal | elliptic
  impratio: 3.0             # friction-to-normal impedance ratio (> 1: harder friction, less creep)
  torsional_friction: 0.0   # PyBullet's default spinning friction
  # Feet: a foot is in contact when its touch sensor (a box 1 cm larger than the foot) reads force.
  touch_margin: 0.01
  touch_threshold: 1.0e-6   # newtons
  # Candidates whose state leaves these bounds (or turns NaN) during a frame are flagged invalid.
  max_root_speed: 20.0      # m/s
  max_joint_speed: 200.0    # rad/s (root angular velocity and every joint's)
