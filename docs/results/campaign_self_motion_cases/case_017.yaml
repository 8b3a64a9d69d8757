material:
  friction_coefficient: 0.3208
  youngs_modulus: 272029.6
solver:
  horizon: 50
task:
  desired_normal_force: 4.307
  max_normal_force: 6.0
  path: line
  size: 0.0287
