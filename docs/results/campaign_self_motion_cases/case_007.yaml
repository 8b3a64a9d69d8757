constraints:
  joint_limit_margin: 0.2928
material:
  friction_coefficient: 0.2293
  youngs_modulus: 134029.3
solver:
  horizon: 50
task:
  desired_normal_force: 8.371
  max_normal_force: 9.371
  path: circle
  size: 0.0515
