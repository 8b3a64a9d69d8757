material:
  friction_coefficient: 0.3649
  youngs_modulus: 285919.4
solver:
  horizon: 50
task:
  desired_normal_force: 2.192
  max_normal_force: 6.0
  path: circle
  size: 0.0559
