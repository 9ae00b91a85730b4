# mocon.kinematic.position_fit: SMPL-tree poses (FreeBody) fitted to 3D joint positions of a capture that
# records positions only (scripts/fetch_real_motion.py: the holosoma-retargeting climbing captures).
# Loss: sum_t sum_j w_j ||FK_j - p_tj||^2 (metres^2) + pose_prior ||theta_body||^2 (rad^2)
#       + smooth ||second difference of theta_body||^2 + shape_prior ||beta||^2.
# Joints the target skeleton places differently from SMPL (the spine, the collars) or lacks (the SMPL
# hands) get weight 0 and follow from the others and the pose prior.
weights:
  pelvis: 1.0
  left_hip: 1.0
  right_hip: 1.0
  left_knee: 1.0
  right_knee: 1.0
  left_ankle: 1.0
  right_ankle: 1.0
  left_foot: 1.0
  right_foot: 1.0
  neck: 1.0
  head: 1.0
  left_shoulder: 1.0
  right_shoulder: 1.0
  left_elbow: 1.0
  right_elbow: 1.0
  left_wrist: 1.0
  right_wrist: 1.0
pose_prior: 0.00001
smooth: 0.0001
# shape_prior: with 0.001 the shape took 5-13 (std units) per beta to absorb where the captures' skeletons
# place their joints (CMU 01_01: mean joint error 25.6 mm, head only 0.38 m above the pelvis); 0.1 keeps
# every beta within ~0.5 for 29.5 mm (01_01, 400 frames; 10: all ~0, 30.1 mm): a body of FreeBody's
# shape space, so the fit (bench/fit_real.py, shape held near the mean) is not measured against an
# implausible body.
shape_prior: 0.1
iterations: 150
history_size: 20
