constraints:
  joint_limit_margin: 0.4219
material:
  friction_coefficient: 0.2434
  youngs_modulus: 227104.7
solver:
  horizon: 100
task:
  desired_normal_force: 4.578
  max_normal_force: 6.0
  path: line
  size: 0.0759
