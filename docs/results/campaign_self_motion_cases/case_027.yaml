constraints:
  wrench_force_limit: 3.416
material:
  friction_coefficient: 0.4617
  youngs_modulus: 72233.9
solver:
  horizon: 100
task:
  desired_normal_force: 3.265
  max_normal_force: 6.0
  path: circle
  size: 0.06
