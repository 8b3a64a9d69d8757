material:
  friction_coefficient: 0.5722
  youngs_modulus: 262969.0
solver:
  horizon: 50
task:
  desired_normal_force: 8.569
  max_normal_force: 9.569
  path: line
  size: 0.0693
