constraints:
  wrench_force_limit: 2.8564
material:
  friction_coefficient: 0.6477
  youngs_modulus: 164918.7
solver:
  horizon: 100
task:
  desired_normal_force: 7.919
  max_normal_force: 8.919
  path: line
  size: 0.054
