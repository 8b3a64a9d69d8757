constraints:
  joint_limit_margin: 0.4116
material:
  friction_coefficient: 0.4707
  youngs_modulus: 124928.0
solver:
  horizon: 50
task:
  desired_normal_force: 2.994
  max_normal_force: 6.0
  path: circle
  size: 0.022
