constraints:
  wrench_force_limit: 4.3421
material:
  friction_coefficient: 0.536
  youngs_modulus: 240121.6
solver:
  horizon: 50
task:
  desired_normal_force: 5.936
  max_normal_force: 6.936
  path: eight
  size: 0.0637
