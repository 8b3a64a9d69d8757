constraints:
  wrench_force_limit: 2.9564
material:
  friction_coefficient: 0.5481
  youngs_modulus: 84135.9
solver:
  horizon: 50
task:
  desired_normal_force: 9.312
  max_normal_force: 10.312
  path: line
  size: 0.0701
