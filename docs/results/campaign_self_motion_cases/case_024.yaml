material:
  friction_coefficient: 0.2914
  youngs_modulus: 270024.5
solver:
  horizon: 100
task:
  desired_normal_force: 9.667
  max_normal_force: 10.667
  path: line
  size: 0.0668
