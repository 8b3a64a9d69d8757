constraints:
  joint_limit_margin: 0.2339
material:
  friction_coefficient: 0.3909
  youngs_modulus: 131386.4
solver:
  horizon: 100
task:
  desired_normal_force: 5.884
  max_normal_force: 6.884
  path: eight
  size: 0.0747
