constraints:
  wrench_force_limit: 2.4148
material:
  friction_coefficient: 0.6494
  youngs_modulus: 71503.1
solver:
  horizon: 100
task:
  desired_normal_force: 4.108
  max_normal_force: 6.0
  path: line
  size: 0.043
