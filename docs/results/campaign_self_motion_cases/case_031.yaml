material:
  friction_coefficient: 0.2368
  youngs_modulus: 67581.6
solver:
  horizon: 100
task:
  desired_normal_force: 5.973
  max_normal_force: 6.973
  path: line
  size: 0.0644
