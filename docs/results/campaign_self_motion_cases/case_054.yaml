material:
  friction_coefficient: 0.3162
  youngs_modulus: 237188.9
solver:
  horizon: 100
task:
  desired_normal_force: 2.662
  max_normal_force: 6.0
  path: circle
  size: 0.0708
