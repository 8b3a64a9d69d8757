material:
  friction_coefficient: 0.6648
  youngs_modulus: 99911.3
solver:
  horizon: 100
task:
  desired_normal_force: 8.868
  max_normal_force: 9.868
  path: eight
  size: 0.0618
