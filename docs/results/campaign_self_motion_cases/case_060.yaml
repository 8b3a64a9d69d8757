constraints:
  velocity_limit_fraction: 0.4545
material:
  friction_coefficient: 0.4873
  youngs_modulus: 295833.7
solver:
  horizon: 100
task:
  desired_normal_force: 9.108
  max_normal_force: 10.108
  path: circle
  size: 0.0745
