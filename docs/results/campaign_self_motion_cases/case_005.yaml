constraints:
  velocity_limit_fraction: 0.0373
material:
  friction_coefficient: 0.3789
  youngs_modulus: 192882.5
solver:
  horizon: 50
task:
  desired_normal_force: 4.703
  max_normal_force: 6.0
  path: line
  size: 0.0616
