material:
  friction_coefficient: 0.4149
  youngs_modulus: 172212.4
solver:
  horizon: 100
task:
  desired_normal_force: 4.471
  max_normal_force: 6.0
  path: circle
  size: 0.0743
