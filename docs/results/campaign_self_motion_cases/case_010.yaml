constraints:
  wrench_force_limit: 5.197
material:
  friction_coefficient: 0.4126
  youngs_modulus: 205053.4
solver:
  horizon: 100
task:
  desired_normal_force: 6.4
  max_normal_force: 7.4
  path: circle
  size: 0.0864
