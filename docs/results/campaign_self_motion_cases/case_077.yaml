material:
  friction_coefficient: 0.454
  youngs_modulus: 198593.7
solver:
  horizon: 100
task:
  desired_normal_force: 4.247
  max_normal_force: 6.0
  path: circle
  size: 0.0303
