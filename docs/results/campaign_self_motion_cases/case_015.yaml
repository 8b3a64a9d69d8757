constraints:
  velocity_limit_fraction: 0.012
material:
  friction_coefficient: 0.2203
  youngs_modulus: 233001.5
solver:
  horizon: 100
task:
  desired_normal_force: 7.754
  max_normal_force: 8.754
  path: line
  size: 0.022
