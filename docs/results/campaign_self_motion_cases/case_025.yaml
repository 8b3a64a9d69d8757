constraints:
  velocity_limit_fraction: 0.1245
material:
  friction_coefficient: 0.5741
  youngs_modulus: 265175.4
solver:
  horizon: 50
task:
  desired_normal_force: 7.36
  max_normal_force: 8.36
  path: eight
  size: 0.0299
