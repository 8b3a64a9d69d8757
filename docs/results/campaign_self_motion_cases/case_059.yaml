constraints:
  velocity_limit_fraction: 0.3775
material:
  friction_coefficient: 0.3323
  youngs_modulus: 257673.6
solver:
  horizon: 50
task:
  desired_normal_force: 9.667
  max_normal_force: 10.667
  path: circle
  size: 0.061
