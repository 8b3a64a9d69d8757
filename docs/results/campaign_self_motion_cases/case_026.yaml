material:
  friction_coefficient: 0.3978
  youngs_modulus: 277563.9
solver:
  horizon: 100
task:
  desired_normal_force: 3.553
  max_normal_force: 6.0
  path: circle
  size: 0.0605
