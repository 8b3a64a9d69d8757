material:
  friction_coefficient: 0.49
  youngs_modulus: 97777.6
solver:
  horizon: 100
task:
  desired_normal_force: 5.617
  max_normal_force: 6.617
  path: circle
  size: 0.0275
