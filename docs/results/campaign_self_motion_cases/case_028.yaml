constraints:
  velocity_limit_fraction: 0.2741
material:
  friction_coefficient: 0.4949
  youngs_modulus: 129920.4
solver:
  horizon: 50
task:
  desired_normal_force: 3.561
  max_normal_force: 6.0
  path: eight
  size: 0.0671
