constraints:
  joint_limit_margin: 0.4192
material:
  friction_coefficient: 0.4077
  youngs_modulus: 257451.0
solver:
  horizon: 50
task:
  desired_normal_force: 2.629
  max_normal_force: 6.0
  path: line
  size: 0.0456
