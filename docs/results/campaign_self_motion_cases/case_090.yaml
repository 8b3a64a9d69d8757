material:
  friction_coefficient: 0.566
  youngs_modulus: 181542.0
solver:
  horizon: 50
task:
  desired_normal_force: 8.052
  max_normal_force: 9.052
  path: eight
  size: 0.0356
