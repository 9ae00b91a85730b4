# The physical character, from the supplement of Neural MoCon (CVPR 2022).
# Table "Control parameters and joint information": per joint type, geometry, link mass (kg),
# PD gains Kp, Kd and force (torque) limit; inertia coefficients are 0.001 on the diagonal.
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

inertia_diagonal: 0.001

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
