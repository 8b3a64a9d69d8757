material:
  friction_coefficient: 0.5367
  youngs_modulus: 192046.0
solver:
  horizon: 100
task:
  desired_normal_force: 3.36
  max_normal_force: 6.0
  path: eight
  size: 0.0827
