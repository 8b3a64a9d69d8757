material:
  friction_coefficient: 0.5645
  youngs_modulus: 281856.0
solver:
  horizon: 100
task:
  desired_normal_force: 8.909
  max_normal_force: 9.909
  path: eight
  size: 0.021
