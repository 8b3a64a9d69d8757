material:
  friction_coefficient: 0.4161
  youngs_modulus: 178037.3
solver:
  horizon: 50
task:
  desired_normal_force: 8.947
  max_normal_force: 9.947
  path: line
  size: 0.0746
