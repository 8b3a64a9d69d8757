constraints:
  joint_limit_margin: 0.239
material:
  friction_coefficient: 0.4406
  youngs_modulus: 253383.5
solver:
  horizon: 100
task:
  desired_normal_force: 9.31
  max_normal_force: 10.31
  path: circle
  size: 0.0659
