constraints:
  wrench_force_limit: 2.2224
material:
  friction_coefficient: 0.2576
  youngs_modulus: 217300.9
solver:
  horizon: 50
task:
  desired_normal_force: 6.377
  max_normal_force: 7.377
  path: eight
  size: 0.0328
