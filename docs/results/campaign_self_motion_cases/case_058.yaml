material:
  friction_coefficient: 0.3011
  youngs_modulus: 284476.3
solver:
  horizon: 50
task:
  desired_normal_force: 4.583
  max_normal_force: 6.0
  path: eight
  size: 0.0203
