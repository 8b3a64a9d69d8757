material:
  friction_coefficient: 0.6316
  youngs_modulus: 270326.8
solver:
  horizon: 100
task:
  desired_normal_force: 9.959
  max_normal_force: 10.959
  path: line
  size: 0.0441
