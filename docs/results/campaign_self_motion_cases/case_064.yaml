constraints:
  velocity_limit_fraction: 0.0316
material:
  friction_coefficient: 0.5356
  youngs_modulus: 182804.0
solver:
  horizon: 100
task:
  desired_normal_force: 5.808
  max_normal_force: 6.808
  path: line
  size: 0.0541
