constraints:
  joint_limit_margin: 0.4193
material:
  friction_coefficient: 0.2378
  youngs_modulus: 52347.6
solver:
  horizon: 50
task:
  desired_normal_force: 9.764
  max_normal_force: 10.764
  path: line
  size: 0.0481
