material:
  friction_coefficient: 0.5557
  youngs_modulus: 192256.5
solver:
  horizon: 100
task:
  desired_normal_force: 8.506
  max_normal_force: 9.506
  path: line
  size: 0.0573
