material:
  friction_coefficient: 0.5513
  youngs_modulus: 285950.4
solver:
  horizon: 50
task:
  desired_normal_force: 2.476
  max_normal_force: 6.0
  path: eight
  size: 0.0805
