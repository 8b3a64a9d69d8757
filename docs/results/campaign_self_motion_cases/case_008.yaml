material:
  friction_coefficient: 0.4023
  youngs_modulus: 99628.3
solver:
  horizon: 50
task:
  desired_normal_force: 4.39
  max_normal_force: 6.0
  path: eight
  size: 0.0606
