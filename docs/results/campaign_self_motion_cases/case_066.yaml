constraints:
  wrench_force_limit: 4.7136
material:
  friction_coefficient: 0.6683
  youngs_modulus: 146918.6
solver:
  horizon: 50
task:
  desired_normal_force: 9.244
  max_normal_force: 10.244
  path: circle
  size: 0.0814
