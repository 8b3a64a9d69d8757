material:
  friction_coefficient: 0.4135
  youngs_modulus: 205904.3
solver:
  horizon: 50
task:
  desired_normal_force: 3.847
  max_normal_force: 6.0
  path: eight
  size: 0.0696
