material:
  friction_coefficient: 0.5607
  youngs_modulus: 181338.6
solver:
  horizon: 50
task:
  desired_normal_force: 9.116
  max_normal_force: 10.116
  path: circle
  size: 0.054
