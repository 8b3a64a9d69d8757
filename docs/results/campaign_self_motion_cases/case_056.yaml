material:
  friction_coefficient: 0.626
  youngs_modulus: 255534.3
solver:
  horizon: 50
task:
  desired_normal_force: 8.592
  max_normal_force: 9.592
  path: eight
  size: 0.0527
