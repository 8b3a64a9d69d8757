constraints:
  velocity_limit_fraction: 0.0462
material:
  friction_coefficient: 0.3753
  youngs_modulus: 92755.4
solver:
  horizon: 50
task:
  desired_normal_force: 5.514
  max_normal_force: 6.514
  path: line
  size: 0.0727
