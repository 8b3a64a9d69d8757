material:
  friction_coefficient: 0.6368
  youngs_modulus: 168075.1
solver:
  horizon: 100
task:
  desired_normal_force: 9.323
  max_normal_force: 10.323
  path: circle
  size: 0.0736
