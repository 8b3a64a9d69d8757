material:
  friction_coefficient: 0.6634
  youngs_modulus: 154293.8
solver:
  horizon: 50
task:
  desired_normal_force: 7.313
  max_normal_force: 8.313
  path: circle
  size: 0.0628
