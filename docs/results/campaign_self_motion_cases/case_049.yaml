material:
  friction_coefficient: 0.5565
  youngs_modulus: 229187.7
solver:
  horizon: 100
task:
  desired_normal_force: 2.59
  max_normal_force: 6.0
  path: eight
  size: 0.0628
