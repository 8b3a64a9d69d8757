material:
  friction_coefficient: 0.3873
  youngs_modulus: 168301.0
solver:
  horizon: 50
task:
  desired_normal_force: 3.782
  max_normal_force: 6.0
  path: line
  size: 0.0449
