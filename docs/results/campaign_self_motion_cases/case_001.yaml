constraints:
  velocity_limit_fraction: 0.1216
material:
  friction_coefficient: 0.6079
  youngs_modulus: 50684.6
solver:
  horizon: 100
task:
  desired_normal_force: 7.837
  max_normal_force: 8.837
  path: circle
  size: 0.0224
