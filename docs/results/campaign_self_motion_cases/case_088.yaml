material:
  friction_coefficient: 0.5744
  youngs_modulus: 217182.0
solver:
  horizon: 50
task:
  desired_normal_force: 7.309
  max_normal_force: 8.309
  path: circle
  size: 0.0296
