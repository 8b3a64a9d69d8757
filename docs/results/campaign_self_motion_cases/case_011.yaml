constraints:
  wrench_force_limit: 3.7435
material:
  friction_coefficient: 0.4647
  youngs_modulus: 246446.4
solver:
  horizon: 50
task:
  desired_normal_force: 8.04
  max_normal_force: 9.04
  path: line
  size: 0.0714
