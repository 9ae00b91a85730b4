# Kinematic fit of a reference motion to 2D keypoints (Neural MoCon, section "Reference motion
# estimation", eqs. 1-4; supplement Table "The loss weights of kinematic optimization in each stage").
# The four stages differ only in their weights; each runs `iterations` L-BFGS iterations on all
# variables (per-frame body pose, global rotation and translation; one shape for the sequence).
# The paper's "latent prior" weight (pose_prior below) multiplies ||z_t||^2 of the motion VAE's latent
# when prior.motion_prior is set, else ||theta_t||^2 of the body-joint axis-angles: see prior.
# residual (stage 4 only; latent prior only): weight of ||delta||^2 of a per-frame rotation residual of
# the leg joints (prior.residual_joints) composed onto the decoded pose; see prior.residual_joints.
# penetration (ours, not in the paper): weight of sum_t sum_p max(0, -SDF(y_tp))^2 over the 24 joints,
# 4 sole points and the 8 bottom corners of the foot boxes (metres^2; mocon.kinematic.fit.sole_corners),
# a one-sided squared hinge, so the deepest points are pushed out hardest. The corners since: make demo's
# fitted stance heel stood 3.5 cm under the floor (the motion model pitches planted feet ~18 deg
# heel-down); fit 49.8 / 40.1 / 8.5 / 18.0 -> 50.8 / 41.6 / 9.1 / 16.9 (MPJPE / PA-MPJPE / e_S / e_fz),
# its physical motion over 8 seeds 54.0 / 42.7 / 9.2 / 29.1 -> 52.5 / 42.8 / 9.1 / 24.0, bench/fit_real.py
# 72.0 / 108.0 / 22.1 / 29.9 / 20.3 -> 71.7 / 102.8 / 22.8 / 37.7 / 10.6 (PA / MPJPE / e_S / e_fz / pen);
# stage 4 at 1e6: demo fit 53.8 / 44.4 / 9.3 / 22.6. Before the corners
# (experiments/fit_synthetic.py --frames 54 --noise 3 --sdf-resolution 64, walk/run/jump; mean
# MPJPE / e_fz / deepest sole point below the ground, mm; motion prior, pose-space prior):
#   off (0 0 0 0)            75.0 / 45.4 / 57.1 (jump 162.8)    87.8 / 66.0 / 40.2 (jump 115.1)
#   1e4 1e4 1e4 1e4          72.6 / 40.5 / 10.0 (jump 16.7)     82.0 / 39.6 /  2.6
#   1e4 1e4 1e4 1e5 shipped  72.9 / 43.5 /  5.2 (jump 5.6)      82.6 / 39.3 /  2.3
#   1e5 1e5 1e5 1e5          73.0 / 41.4 /  3.3                 85.4 / 43.3 /  2.1
# (off in stage 1, 1e4 after: jump 44.2 mm deep with the motion prior; stages 3-4 only: 67.4.)
# skate (ours, stage 4): weight of sum_t sum_f c_tf ||(x_t+1,f - x_tf)_xy||^2 (m^2), the horizontal step of
# each sole point weighted by how close it is to the surface at both frames (c = 1 - height /
# contact_height, >= 0; held constant in the gradient). Without it the fitted stance foot jitters with the
# body's monocular depth (demo walk: 4-10 cm per frame along the camera axis; where the true foot is
# planted the fit's moves at 1.25 m/s). Measured 0 / 1e4 / 1e5 (1e6 lifts the feet off the floor to
# escape the term: e_fz 20 -> 47 mm):
#   make demo fit (MPJPE / PA-MPJPE / e_S mm, skating, planted-foot speed m/s): 52.3 / 41.4 / 10.0, 1.00,
#     1.25 | 52.0 / 40.9 / 8.1, 0.79, 0.60 | 52.1 / 42.0 / 8.5, 0.87, 0.44 (also in stage 3: no change)
#   its physical result against the truth (`mocon demo --trials 1 --seed S`, seeds 0-5, mean MPJPE /
#     PA-MPJPE / e_S / e_fz): 59.0 / 44.5 / 9.92 / 34.1 | 55.9 / 44.1 / 9.81 / 33.7 | 59.1 / 45.9 / 9.65 / 33.8
#   bench/fit_real.py (MPJPE / PA-MPJPE / e_S / e_fz / pen mm, skating %; the source's 21.7%):
#     109.5 / 72.4 / 25.5 / 30.1 / 23.4, 98.5 | 108.0 / 72.0 / 22.1 / 29.9 / 20.3, 97.0 |
#     109.2 / 71.9 / 22.2 / 30.5 / 21.7, 91.4
#   With image_scale (below): make demo's fitted stance foot still slides 0.55 m/s (median of the
#   lower foot; the truth's 0.01), mostly along the camera's depth (0.47 against 0.26 m/s across),
#   while its ankle keypoint moves 4.7 px per frame planted and 19 moving. Measured, not kept: the
#   weight c_tf = max(c_tf, exp(-(a_t v / 8 px)^2)), v the ankle keypoint's image step, with 1e5: the
#   fit 50.6 / 41.4 / 8.48 / 25.5 -> 49.8 / 40.8 / 6.71 / 24.2 (MPJPE / PA / e_S / e_fz), foot 0.29
#   m/s, skating 1.00 -> 0.87; physical, eight seeds 49.35 / 40.24 / 6.87 / 23.28 -> 49.03 / 39.79 /
#   6.28 / 21.10; fit_real 71.7 -> 71.5 PA-MPJPE, skating 96.6 -> 91.5%; but the walk at 15 m
#   (experiments/far_camera_capture.py, 4 seeds) 53.72 -> 64.61 mm physical (57-72 per seed).
# floor (ours, the last stage; mocon.kinematic.fit): only a per-frame turn u of each foot about its ankle
# (foot_turn: weight of ||u||^2, rad^2) and the root translation are free, with the penetration weight
# 100x stage 4's: the deepest point under the floor, with and without the stage (real CMU 01_01 walk,
# bench/fit_real.py, 4 views, motion model; MPJPE / PA-MPJPE / e_S / e_fz / pen mm): 102.8 / 71.7 / 22.8
# / 37.7 / 36.7 -> 102.8 / 71.7 / 20.0 / 37.2 / 6.2 (pose-space prior pen 60.8 -> 14.4); the DeepMimic
# jump test's box corners 31.9 -> 2.8 mm under. smooth 200 (stage 4's) lets the body jump up per frame:
# make demo's fit e_S 9.3 -> 11.7; 2000 8.7; 20000 8.0 but its corners 3.9 mm under. The feet turned
# alone (translation held) clear only 36.7 -> 30.9 mm on the real walk: the ankle itself is too low.
# make demo against its truth: fit 50.8 / 41.6 / 9.06 / 17.0 -> 50.8 / 41.6 / 8.69 / 25.3 (the truth's
# own box corners, placed on the ground by its sole points, go 16 mm under the floor: e_fz rewards a
# fit that sinks with them); physical, 8 seeds 52.5 / 42.8 / 9.09 / 23.9 -> 53.5 / 43.3 / 9.40 / 23.0.
# support (ours, every stage; mocon.kinematic.fit.support_term): weight of sum_t max(0, m_t)^2, m_t the
# lowest height of the body's sole points over the frames within interaction.support_window / 2 of t
# (m^2): the body touches the surface at least once in every window. Not robust, so a floating body is
# pulled hardest; a flight shorter than the window is free. A walk 21 m from a camera 6 m up, 19 deg
# down, f 960 px (vtest.avi's street view, the person ~65 px high, 3 px noise, 5% drop-outs, the true
# camera; lower toe joint median height m (truth 0.027) / world MPJPE / MPJPE mm / stature m (truth
# 1.642)): without it 0.333 / 1033 / 80.3 / 1.635 (the body ~1 m nearer along the rays, 0.3-0.5 m up
# and gliding; the contact term's Geman-McClure lets go a few sigma up). With it (window; weights):
#   1.0 s; 1e5 in stages 3, 4, floor   0.281 /  800 / 79.3 / 1.653 (0.5 m up for 0.7 s mid-walk)
#   0.5 s; 1e5 in every stage          0.104 /  461 / 80.4 / 1.681 (0.43 m up for 0.3 s)
#   0.4 s; 1e5 in every stage          0.069 /  300 / 78.0 / 1.689
#   0.4 s; 1e4 in every stage          0.124 /  550 / 81.0 / 1.668
#   0.3 s; 1e5 in every stage          0.057 /  209 / 76.7 / 1.696
#   0.3 s; 1e4 in every stage          0.102 /  414 / 79.7 / 1.678
#   0.3 s; 1e5 in stages 3, 4, floor   0.065 /  346 / 82.0 / 1.696
# 1e5 grounds the far fit best but costs the physical motion of a nearer one: the walk 15 m from a
# camera 4 m up (experiments/far_camera_capture.py --seeds 0 1 2 3, 0.4 s; physical MPJPE / PA-MPJPE /
# e_S / e_fz mm, skating | its fit): without 56.68 / 41.34 / 7.68 / 25.05, 0.88 | 51.88 / 41.52 / 19.48 /
# 45.73; 1e5 64.64 / 41.17 / 7.92 / 25.13, 0.92 (worse on every seed, 57.5-81.0) | 51.82 / 41.17 / 18.28
# / 37.21; 1e5 in stages 3, 4, floor 61.83 / 41.01 / 7.99 / 25.83, 0.94; 1e4 55.46 / 40.75 / 8.45 /
# 24.60, 0.77 | 51.78 / 41.41 / 19.75 / 44.47. make demo (2 trials, against its truth; physical MPJPE /
# PA-MPJPE / e_S / e_fz | fit MPJPE): without 48.46 / 38.82 / 5.91 / 13.94 | 50.64; 1e5 48.73 / 41.48 /
# 6.88 / 15.75 | 50.11; 1e4 51.15 / 40.88 / 7.21 / 13.36 | 50.42 (physical worse than its fit).
# The physical motion gains nowhere measurably (vtest.avi's track fails either way), so the term is off
# (no stage has a support weight); add `support: 1.0e+5` to every stage for a street camera's fit that
# should stand on the ground (world placement, e_fz).
# The same, nearer views (experiments/fit_synthetic.py, walk / run / jump MPJPE mm, mean PA-MPJPE /
# e_fz): without 40.6 / 103.5 / 59.1, 56.8 / 29.1; 0.4 s 1e4 40.7 / 105.4 / 60.5, 57.2 / 29.9; 0.4 s 1e5
# 40.4 / 106.1 / 59.8, 57.5 / 29.1; 0.3 s 1e5 40.5 / 105.3 / 62.6, 57.6 / 28.9 (DeepMimic's jump is 0.43
# s in the air). bench/fit_real.py (real CMU jumps and turns, 4 views; MPJPE / PA-MPJPE / e_S / e_fz /
# pen mm): without 102.5 / 71.7 / 19.7 / 36.8 / 6.5; 0.4 s 1e4 103.2 / 72.1 / 20.1 / 35.3 / 6.4; 1e5
# 103.8 / 72.3 / 20.6 / 30.9 / 6.4; 0.3 s 1e5 105.5 / 72.4 / 21.0 / 26.7 / 8.6.
# plant (ours, every stage; mocon.kinematic.fit.plant_term, mocon.kinematic.stance): weight of
# sum_f [sum ||a_t+1,f - a_tf||^2 + sum SDF(x_tf)^2] over the frames in which foot f's ankle keypoint
# stands still in the image (interaction.plant_*): its ankle joint a still and its lower sole point x
# on the surface, not gated by height (a foot cannot hover out of it). Measured 1e5 in every stage
# (off -> on):
#   fit only, the DeepMimic walk seen by street cameras, 3 px noise unless said (experiments: the views
#     of experiments/far_camera_capture.py; world MPJPE / MPJPE / PA-MPJPE mm, the fitted ankle's speed
#     where the true one stands, m/s): 21 m, 6 m up, 19 deg, 1 px noise 189 / 52.3 / 42.0, 1.49 ->
#     68 / 54.6 / 42.7, 0.65 (1e4: 93 / 52.2 / 42.0, 0.90; 1e6: 101 / 69.8 / 55.1, 0.42); the same with
#     3 px 1028 / 79.9 / 57.6 -> 509 / 77.4 / 55.1; 15 m, 4 m up, 12 deg, 2 px 111 / 51.7 / 41.2, 0.82
#     -> 79 / 54.3 / 43.0, 0.67; 4.4 m (make demo's) 66 / 49.7 / 40.4, 0.47 -> 62 / 49.1 / 39.5, 0.32.
#   bench/fit_real.py --motion-prior default (MPJPE / PA-MPJPE / e_S / e_fz / pen mm, skating %):
#     102.5 / 71.7 / 19.7 / 36.8 / 6.5, 96.6 -> 105.4 / 72.6 / 18.7 / 27.1 / 7.4, 95.6.
#   Physical (MPJPE / PA-MPJPE / e_S / e_fz mm, skating; every trial tracked to the end): the walk at
#     15 m (experiments/far_camera_capture.py --seeds 0..7) 59.12 / 40.96 / 7.58 / 26.81, 0.85 ->
#     63.95 / 40.89 / 7.53 / 17.79, 0.88 (seeds 0-3 56.68 -> 65.17; with control support_feet off
#     65.01: not the tracker's leg IK; 1e4: seeds 0-3 63.74); make demo (mocon demo --trials 1 --seed
#     S, S = 0-3) 49.33 / 40.22 / 6.40 / 16.12, 0.85 -> 49.22 / 40.04 / 6.61 / 16.52, 0.76 (fit 50.64 /
#     41.44 / 8.48 / 25.49 -> 50.17 / 41.25 / 8.87 / 23.70).
#   vtest.avi (mocon capture of its 25-frame keypoints, 1 trial): tracked 16 -> 31 of 52 frames (1e6:
#     36), the fitted slower toe gliding 0.71 -> 0.46 m/s (1e6: 0.43).
#   The walk 21 m from a camera 6 m up, 19 deg down (far_camera_capture.py --distance 21 --height 6
#     --pitch 19, 70 px/m, seeds 0-3): 71.83 / 44.61 / 9.65 / 33.32, 0.93 -> 69.00 / 45.03 / 8.84 /
#     21.62, 0.87 (fit 55.49 / 43.30 / 36.07 / 73.25 -> 58.37 / 44.65 / 23.01 / 35.70).
#   With control.yaml's smooth_fitted_depth 0 as well (the tracker's low-pass of the root along the
#     depth moves the whole body, planted feet with it), seeds 0-3: the walk at 15 m 51.85 / 41.74 /
#     9.24 / 19.24, 0.87 (49.9-54.4; smooth_fitted_depth 0 without the plant term 68.17); at 21 m 0 of 4
#     tracked (102.2 mm); make demo 57.17 / 41.56 / 8.88 / 13.85. No one setting wins at every distance.
# Like support it grounds the body (e_fz, world placement); where the person is seen larger it costs
# MPJPE (the physical walk at 15 m, 98 px/m, leans back and rolls more: 4-5 deg in its worst seeds),
# where smaller (21 m, 70 px/m; vtest.avi, 48 px/m) it gains on every measure but PA-MPJPE (+0.4). So
# it is on (1e5 in every stage) only for a person smaller in the image than interaction.plant_max_scale
# px/m (80, between those two views; at the initial pelvis): make demo (333 px/m), the walk at 15 m
# and bench/fit_real.py (~490 px/m) fit as before. vtest.avi with it (and capture's resets): one reset
# at frame 28 of 52 (16 without), the overlay on the walker in every video frame (0-17, viewed zoomed).
stages:
  - {name: stage1, data: 1.0, pose_prior: 4040.0, shape_prior: 100.0, smooth: 1000.0, interaction: 0.0, iterations: 30, penetration: 10000.0, plant: 1.0e+5}
  - {name: stage2, data: 1.0, pose_prior: 404.0,  shape_prior: 50.0,  smooth: 500.0,  interaction: 0.0, iterations: 30, penetration: 10000.0, plant: 1.0e+5}
  - {name: stage3, data: 1.0, pose_prior: 57.4,   shape_prior: 10.0,  smooth: 250.0,  interaction: 0.0, iterations: 30, penetration: 10000.0, plant: 1.0e+5}
  - {name: stage4, data: 1.0, pose_prior: 1.78,   shape_prior: 5.0,   smooth: 200.0,  interaction: 4500.0, iterations: 40, residual: 100.0, penetration: 100000.0, skate: 10000.0, plant: 1.0e+5}
  - {name: floor,  data: 1.0, pose_prior: 1.78,   shape_prior: 5.0,   smooth: 2000.0, interaction: 0.0,    iterations: 20, residual: 100.0, penetration: 1.0e+7, skate: 10000.0, floor: true, foot_turn: 1.0, plant: 1.0e+5}

optimizer:
  history_size: 20        # L-BFGS memory
  chunk: 5                # iterations per optimizer.step (progress-bar granularity)
  dtype: float64

data:
  # Residuals in pixels, robustified as in SMPLify: rho(r) = s^2 r^2 / (s^2 + r^2), s = gmof_sigma_px
  # (~r^2 for small residuals, bounded for outliers). Keypoints below min_confidence count as missing.
  gmof_sigma_px: 100.0
  # A person smaller in the image than image_scale (px per metre at the person) has the data term's
  # residuals scaled by image_scale / s_t, s_t = f / depth of the fitted pelvis (mocon.kinematic.fit):
  # their keypoints weigh as if seen at that scale. 325 = make demo's person (4.4 m from its camera),
  # where the weights were tuned; 0 = raw pixels (the paper's), in which a distant person's keypoints
  # weigh (s_t / 325)^2 as much against the smoothness, contact and prior terms and the fit walked
  # crouched: the DeepMimic walk 15 m from a camera 4 m up, 12 deg down (98 px/m; 2 px noise) was
  # fitted with the knees at 0.75 rad against the truth's 0.50 (tests/test_kinematic_fit.py).
  # Residuals rescaled to a fixed scale for every person (near ones down-weighted too), fit MPJPE /
  # PA-MPJPE mm at 0 / 325 / 490 / 700 / 1000: make demo 50.8 / 41.6, 50.3 / 40.9, 47.1 / 37.9, 50.8 /
  # 41.4, 57.9 / 48.5; the walk at 15 m 72.9 / 58.9, 51.7 / 41.2, 51.3 / 40.9, 56.2 / 44.5, 65.4 /
  # 52.9; at 8 m 66.7, 59.7, 54.7, 57.1, 61.2 (MPJPE). The physical capture of the walk at 15 m
  # (experiments/far_camera_capture.py, seeds 0-3; MPJPE / PA / e_S / e_fz mm, skating): 0: 69.66 /
  # 56.42 / 8.08 / 23.47, 0.94 (fit 73.67 / 58.90 / 13.05 / 24.70); 325: 53.72 / 41.12 / 7.68 / 31.06,
  # 0.89 (fit 51.88 / 41.52 / 19.48 / 45.73); 490: 64.13 / 43.52 / 9.92 / 25.02, 0.97 (fit 51.14 /
  # 40.90 / 20.01 / 47.76): its jerkier reference is tracked worse. bench/fit_real.py (the held-apart
  # CMU capture at 4.5 m, 490 px/m, 3 px noise; MPJPE / PA / e_S / e_fz / pen mm): 0: 102.8 / 71.7 /
  # 20.0 / 37.2 / 6.2; 325 for everyone: 103.4 / 73.6 / 18.4 / 41.9 / 3.5; 490: 99.4 / 70.9 / 19.5 /
  # 37.1 / 7.1; only the smaller scaled (this): 102.5 / 71.7 / 19.7 / 36.8 / 6.5. At 15 m (147 px/m)
  # 0: 131.0 / 80.3 / 39.7 / 17.8 / 2.6; 325: 125.2 / 77.0 / 43.2 / 28.3 / 10.7; 490: 138.7 / 81.0 /
  # 63.6 / 37.7 / 21.9. The price, with noise of a fixed number of pixels: a distant fit follows it
  # more (e_S, e_fz up), where a detector's error is rather a fraction of the person's size.
  image_scale: 325.0
  min_confidence: 0.05
  # `mocon capture` fits the longest stretch of frames in which the person is seen (at least
  # min_seen_keypoints confident keypoints), across gaps of at most max_unseen_gap seconds: vtest.avi's
  # walker is hidden behind a sign for 2.3 s, where the fit would only guess.
  min_seen_keypoints: 6
  max_unseen_gap: 1.0     # s

prior:
  # pose_prior weight multiplies sum_t ||theta_t||^2 over the 23 body joints (radians).
  # smooth weight multiplies sum_t ||second difference||^2 of the body axis-angles, the global
  # rotation vector and the translation times trans_scale (1/m: 10 puts 0.1 m on a par with 1 rad).
  trans_scale: 10.0
  # Multiplies every stage's pose_prior weight: the table's weights were tuned for a 32-D motion-VAE
  # latent; on 69 raw axis-angles the problem is under-determined (34 observations per frame) and the
  # late stages over-fit pixel noise with the table's weights alone (measured: experiments/fit_synthetic.py).
  pose_prior_scale: 1.0
  # Multiplies every stage's shape_prior weight. With the table's 100..5 against squared-pixel data,
  # FreeBody's shape drifts (limb proportions absorb 2D error; walk, 3x iterations: MPJPE 167 mm with
  # 1, 46 mm with 1000), so the shape is held near the mean unless the data insist.
  shape_prior_scale: 1000.0
  # Latent motion prior (mocon.kinematic.motion_prior): "default" = the shipped weights
  # (kinematic/data/motion_prior.pt, trained by scripts/train_motion_prior.sh on the DeepMimic clips and
  # the real captures except CMU subject 01), a path to other weights, or "none" for the pose-space prior.
  # With it the fit optimises the per-frame latent z (initialised by encoding the initial poses); the
  # stages' pose_prior weight times latent_prior_scale multiplies sum_t ||z_t||^2 and the smooth weight
  # the second difference of z. Measured on the held-apart real capture (bench/fit_real.py: CMU 01_01,
  # 300 frames, 4 azimuths, 3 px noise, 5% drop-outs; mean PA-MPJPE / MPJPE / e_S / e_fz / deepest sole
  # point below the ground, mm):
  #   pose-space prior (none)          111.1 / 181.7 / 38.6 / 36.5 / 33.6
  #   previous weights (DeepMimic only), scale 0.1   78.8 / 116.4 / 29.1 / 31.8 / 41.1;  0.3: 82.7 / 121.1
  #   shipped weights, scale 0.03      74.5 / 115.2 / 29.0 / 32.4 / 43.2
  #                          0.1       74.4 / 115.4 / 28.7 / 32.2 / 45.5
  #                          0.2       73.4 / 113.6 / 27.4 / 31.6 / 41.8
  #                          0.3       73.3 / 111.4 / 25.2 / 30.2 / 23.9   <- shipped
  #                          1.0       80.4 / 117.3 / 24.0 / 28.7 / 26.6
  # (0.3 with stage 4's pose_prior a tenth, 0.178: 73.3 / 111.4 / 25.2 / 30.2 / 23.8, no change. DeepMimic
  # walk/run/jump, experiments/fit_synthetic.py, MPJPE / PA-MPJPE: 68.9 / 57.2 shipped, 73.6 / 62.0 the
  # previous weights at 0.1, 84.2 / 69.5 pose-space prior.)
  # (The previous weights were best at 0.1 on the DeepMimic walk/run/jump too: experiments/fit_synthetic.py,
  # 45 frames, MPJPE / PA-MPJPE 87.9 / 71.0 with 0.1 and 91.3 / 68.6 with 1.0 before the penetration term.)
  latent_prior_scale: 0.3
  # SMPL joints given a per-frame rotation residual on top of the decoded pose in stages with a
  # `residual` weight (stage 4): hips, knees, ankles, feet. Why: the decoder couples both legs (and
  # frames), so with z alone the interaction term lowered the stance foot by changing z, which dragged
  # the swing foot down too (stairs test, latent prior, 30 frames: stance / swing contact-height error
  # +17.9 / -6.1 mm without the term, -7.3 / -34.9 with it; e_fz 18.7 -> 25.2). With the residual
  # (weight 100) the swing foot stays put (-> +1.6 mm) and the term lowers e_fz / penetration 23.6 / 2.1
  # -> 21.5 / 1.0 (seed 1: 21.7 / 2.1 -> 19.5 / 0.7). Weights 10..1000 behave alike; 1e4 and up give the
  # coupled behaviour back (seed 1: 16.9 -> 20.4 at 1e4). Flat ground (experiments/fit_synthetic.py
  # --motion-prior default, MPJPE / PA-MPJPE / e_fz mm): 76.1 / 62.2 / 48.3 with it, 80.5 / 65.1 / 71.2
  # with --residual 0.
  residual_joints: [1, 2, 4, 5, 7, 8, 10, 11]

interaction:
  # Geman-McClure rho(d) = d^2 / (d^2 + sigma^2) on the scene SDF at the sole points (metres).
  sigma: 0.02
  # Multiplies stage 4's interaction weight (the table's 4500). Measured (experiments/fit_synthetic.py,
  # walk/run/jump, ground plane; MPJPE / PA-MPJPE / e_fz mm): latent prior 80.5 / 65.1 / 71.2 with 0.1,
  # 87.9 / 71.0 / 87.3 with 1; pose-space prior 87.5 / 69.3 / 62.9 with 0.1, 98.8 / 73.9 / 71.9 with 1.
  # At 1 the term still drags airborne feet (run, jump) down: its gradient at 10 cm outweighs the data.
  interaction_scale: 0.1
  # True: per foot and frame only the lower of its heel and toe sole points enters the term (the
  # foot's contact point), so a heel lifted at toe-off or a toe at heel strike is not pulled down.
  lowest_point_per_foot: true
  # True: per frame only the lower foot's contact point enters the term, so the swing foot of a walk is
  # left free (Geman-McClure alone still pulled it down). Stairs test (tests/test_kinematic_fit.py: walk
  # on a 0.45 m tread, pose-space prior, e_fz / penetration mm): no term 25.4 / 14.7; both feet (scale 1)
  # 27.3 / 0.8; lower foot only 17.0 / 0.2 (scale 1), 16.0 / 0.3 (scale 0.1, shipped). With the latent
  # motion prior and no leg residual the fit has no penetration without the term (18.7 / 0.1) and the
  # term made it worse (25.2 / 2.4): fixed by the stage-4 leg residual (prior.residual_joints).
  lowest_foot_only: true
  contact_height: 0.03    # m: skate (stage 4): a sole point this high above the surface is free
  support_window: 0.4     # s: support: the body's lowest sole point touches the surface in every window
  # plant (mocon.kinematic.stance): a foot is planted where its ankle keypoint moves slower than
  # plant_speed torso lengths per second (shoulder to hip midpoint, ~0.5 m), over plant_window s, for at
  # least plant_min_duration s.
  plant_speed: 1.0
  plant_window: 0.33
  plant_min_duration: 0.1
  plant_max_scale: 80.0   # px/m at the person: the plant term acts on a person smaller in the image
  sdf_resolution: 256     # grid points per axis (paper: 256^3)
  sdf_margin: 0.6         # the SDF box is the stage-3 feet's bounding box grown by this (metres)
  # Sole points when the body model gives no link boxes: offsets in the ankle / foot joint frames.
  ankle_sole_offset: [0.0, -0.07, -0.02]
  foot_sole_offset: [0.0, -0.03, 0.03]

init:
  # Standing pose (arms lowered by arm_down rad), upright, placed at the depth f * L / l_px where L is
  # the body's rest torso length and l_px the observed one; yaw from the best of yaw_candidates on the
  # torso and face keypoints, then rigid_iterations of a rigid (rotation + translation) fit.
  arm_down: 1.2
  yaw_candidates: 8
  depth_median_window: 9
  rigid_iterations: 20
