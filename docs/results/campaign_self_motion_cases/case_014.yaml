material:
  friction_coefficient: 0.6009
  youngs_modulus: 280882.5
solver:
  horizon: 50
task:
  desired_normal_force: 5.542
  max_normal_force: 6.542
  path: eight
  size: 0.0577
