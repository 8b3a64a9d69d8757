material:
  friction_coefficient: 0.4599
  youngs_modulus: 156680.3
solver:
  horizon: 50
task:
  desired_normal_force: 9.56
  max_normal_force: 10.56
  path: eight
  size: 0.0336
