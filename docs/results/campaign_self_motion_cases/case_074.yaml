material:
  friction_coefficient: 0.4872
  youngs_modulus: 85750.5
solver:
  horizon: 50
task:
  desired_normal_force: 8.098
  max_normal_force: 9.098
  path: circle
  size: 0.0504
