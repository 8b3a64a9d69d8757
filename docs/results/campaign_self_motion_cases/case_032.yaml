material:
  friction_coefficient: 0.5369
  youngs_modulus: 129504.3
solver:
  horizon: 100
task:
  desired_normal_force: 6.06
  max_normal_force: 7.06
  path: line
  size: 0.0522
