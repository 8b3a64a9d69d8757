material:
  friction_coefficient: 0.261
  youngs_modulus: 69109.8
solver:
  horizon: 100
task:
  desired_normal_force: 8.457
  max_normal_force: 9.457
  path: eight
  size: 0.0316
