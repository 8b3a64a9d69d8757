constraints:
  joint_limit_margin: 0.2717
material:
  friction_coefficient: 0.3329
  youngs_modulus: 51544.2
solver:
  horizon: 100
task:
  desired_normal_force: 7.255
  max_normal_force: 8.255
  path: circle
  size: 0.0674
