material:
  friction_coefficient: 0.4641
  youngs_modulus: 106625.1
solver:
  horizon: 100
task:
  desired_normal_force: 6.618
  max_normal_force: 7.618
  path: line
  size: 0.0319
