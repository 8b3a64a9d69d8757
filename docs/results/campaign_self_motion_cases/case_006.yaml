constraints:
  joint_limit_margin: 0.4222
material:
  friction_coefficient: 0.3136
  youngs_modulus: 205796.8
solver:
  horizon: 50
task:
  desired_normal_force: 8.297
  max_normal_force: 9.297
  path: line
  size: 0.0783
