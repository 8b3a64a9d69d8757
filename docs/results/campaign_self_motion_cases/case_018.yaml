constraints:
  wrench_force_limit: 2.6281
material:
  friction_coefficient: 0.477
  youngs_modulus: 252427.7
solver:
  horizon: 100
task:
  desired_normal_force: 6.001
  max_normal_force: 7.001
  path: line
  size: 0.0402
