constraints:
  velocity_limit_fraction: 0.3985
material:
  friction_coefficient: 0.2153
  youngs_modulus: 66527.6
solver:
  horizon: 50
task:
  desired_normal_force: 3.762
  max_normal_force: 6.0
  path: circle
  size: 0.0666
