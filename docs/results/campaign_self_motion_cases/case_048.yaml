material:
  friction_coefficient: 0.6417
  youngs_modulus: 247311.9
solver:
  horizon: 100
task:
  desired_normal_force: 6.462
  max_normal_force: 7.462
  path: line
  size: 0.0356
