constraints:
  wrench_force_limit: 2.222
material:
  friction_coefficient: 0.2613
  youngs_modulus: 283442.2
solver:
  horizon: 100
task:
  desired_normal_force: 9.353
  max_normal_force: 10.353
  path: line
  size: 0.0777
