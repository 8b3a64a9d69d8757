material:
  friction_coefficient: 0.6109
  youngs_modulus: 196245.7
solver:
  horizon: 50
task:
  desired_normal_force: 2.581
  max_normal_force: 6.0
  path: eight
  size: 0.0379
