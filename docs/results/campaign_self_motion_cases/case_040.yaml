constraints:
  velocity_limit_fraction: 0.0257
material:
  friction_coefficient: 0.4381
  youngs_modulus: 265946.6
solver:
  horizon: 100
task:
  desired_normal_force: 8.141
  max_normal_force: 9.141
  path: line
  size: 0.0406
