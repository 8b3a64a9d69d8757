constraints:
  velocity_limit_fraction: 0.4836
material:
  friction_coefficient: 0.6786
  youngs_modulus: 87191.0
solver:
  horizon: 100
task:
  desired_normal_force: 8.579
  max_normal_force: 9.579
  path: circle
  size: 0.0823
