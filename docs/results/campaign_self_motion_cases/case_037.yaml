material:
  friction_coefficient: 0.3812
  youngs_modulus: 154362.0
solver:
  horizon: 100
task:
  desired_normal_force: 5.256
  max_normal_force: 6.256
  path: circle
  size: 0.0279
