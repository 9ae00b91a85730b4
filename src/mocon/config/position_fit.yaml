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
shape_prior: 0.001
iterations: 150
history_size: 20
