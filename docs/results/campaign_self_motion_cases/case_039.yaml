constraints:
  velocity_limit_fraction: 0.0584
material:
  friction_coefficient: 0.6219
  youngs_modulus: 156026.6
solver:
  horizon: 100
task:
  desired_normal_force: 6.029
  max_normal_force: 7.029
  path: line
  size: 0.0882
