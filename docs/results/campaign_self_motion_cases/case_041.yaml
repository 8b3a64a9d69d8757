material:
  friction_coefficient: 0.3957
  youngs_modulus: 68435.3
solver:
  horizon: 50
task:
  desired_normal_force: 5.39
  max_normal_force: 6.39
  path: circle
  size: 0.05
