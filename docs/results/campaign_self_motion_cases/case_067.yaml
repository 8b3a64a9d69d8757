material:
  friction_coefficient: 0.5181
  youngs_modulus: 247211.3
solver:
  horizon: 100
task:
  desired_normal_force: 2.941
  max_normal_force: 6.0
  path: line
  size: 0.0334
