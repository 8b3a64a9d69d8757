material:
  friction_coefficient: 0.5631
  youngs_modulus: 120020.6
solver:
  horizon: 50
task:
  desired_normal_force: 6.515
  max_normal_force: 7.515
  path: eight
  size: 0.0804
