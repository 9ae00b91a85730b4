# mocon.kinematic.camera_estimate: the camera (height, pitch, roll, focal length) estimated from the 2D
# keypoints when no camera file is given (`mocon fit` / `mocon capture` without --camera).
# Model: per frame the person is a vertical stack of levels above a ground point; each level is the mean
# of its COCO-17 keypoints, at the height the body model's standing pose gives it above the soles.
# The first level is the one on the ground (its height plus ground_level_lift_m). A list, so that an
# overlay (MOCON_CONFIG) replaces it whole.
levels:
  - {name: ankles, keypoints: [15, 16]}
  - {name: hips, keypoints: [11, 12]}
  - {name: shoulders, keypoints: [5, 6]}
  - {name: head, keypoints: [3, 4]}   # the ears: over the spine in every view (the nose is in front)
# Added to the first level's standing height: a walk lifts the mean of the two ankles above the
# standing pose's (DeepMimic walk: 5.5 cm; standing: 0). (Taking the ankle lowest in the image instead,
# at lift 0, measured alike: experiments/camera_estimate_synthetic.py, max height error 38% vs 34%.)
ground_level_lift_m: 0.055
# A level counts in a frame when all its keypoints have at least this confidence (fit.yaml's
# data.min_confidence); a frame counts when its ground level and min_levels levels in all count.
min_confidence: 0.05
min_levels: 3
# Fewer counting frames than this: no estimate (the default camera, with a warning).
min_frames: 8
# More counting frames than this are subsampled evenly.
max_frames: 300
# Robust (soft-L1) scale of the data residuals in pixels: the stack is not exactly vertical (a walk
# leans, the feet are apart), which is larger than detector noise.
pixel_sigma: 10.0
# The levels above the ground one stand over a point offset from the ground level's by delta_t per
# frame (Gaussian prior, metres): in a walk the hips are 6 +- 5 cm ahead of the ankles' midpoint.
body_offset_sigma_m: 0.1
# Gaussian priors (each a residual (value - mean) / sigma beside the data): the focal length around the
# image-size guess (camera.py: f = image diagonal), in log; pitch (degrees, + looking down); roll;
# camera height (metres, in log). They decide what the keypoints cannot: the focal length of a level
# camera (module docstring), the height and horizon of a person who keeps one distance to the camera.
prior:
  focal_log_sigma: 0.2
  pitch_deg: 8.0
  pitch_sigma_deg: 10.0
  roll_sigma_deg: 3.0
  height_m: 1.4
  height_log_sigma: 0.3
# A camera parameter whose posterior std exceeds its bound here is not determined by the keypoints:
# held at its prior mean (above; the focal length at the image-size guess) and the rest solved again.
# The std is the Gauss-Newton one: (J^T J)^-1 at the solution with all four free, J the Jacobian of
# all residuals above incl. the priors, the ground points marginalised. focal and height in log (0.1: 10%), pitch and roll in degrees.
# Measured (experiments/camera_estimate_synthetic.py, 3 px noise): height 0.03-0.09 on walks towards
# or away from the camera, 0.15-0.25 across the view at one distance.
max_posterior_std:
  focal_log: 0.1
  pitch_deg: 5.0
  roll_deg: 2.0
  height_log: 0.1
# Starting pitches of the solver (the lowest cost wins).
init_pitch_deg: [0.0, 20.0]
bounds:
  focal_scale: [0.4, 2.5]   # times the image-size guess
  pitch_deg: [-30.0, 50.0]
  roll_deg: [-30.0, 30.0]
  height_m: [0.1, 20.0]
# A held height set by the person's walking speed instead (mocon.kinematic.camera_estimate, module
# docstring): the height at which the ground point's speed (median over windows of window_s of a
# straight-line fit) is speed_mps, among the heights of the profile (log-spaced: lowest, highest m,
# count) whose chi^2 is within max_delta_chi2 of the best (4: two sigmas of one parameter), where
# |d log speed / d log height| >= min_sensitivity. 1.35 m/s: the comfortable walking speed of adults (Bohannon 1997: 1.27-1.46).
walking_speed:
  speed_mps: 1.35
  window_s: 1.0
  heights: [0.5, 15.0, 12]
  max_delta_chi2: 4.0
  min_sensitivity: 0.3
