material:
  friction_coefficient: 0.3237
  youngs_modulus: 251590.1
solver:
  horizon: 50
task:
  desired_normal_force: 6.813
  max_normal_force: 7.813
  path: eight
  size: 0.0814
