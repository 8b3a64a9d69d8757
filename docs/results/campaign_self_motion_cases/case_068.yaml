constraints:
  wrench_force_limit: 3.4116
material:
  friction_coefficient: 0.6078
  youngs_modulus: 104266.8
solver:
  horizon: 50
task:
  desired_normal_force: 4.285
  max_normal_force: 6.0
  path: circle
  size: 0.0586
