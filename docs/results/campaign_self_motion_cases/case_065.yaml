material:
  friction_coefficient: 0.5558
  youngs_modulus: 261027.7
solver:
  horizon: 100
task:
  desired_normal_force: 6.606
  max_normal_force: 7.606
  path: line
  size: 0.0458
