material:
  friction_coefficient: 0.4377
  youngs_modulus: 82468.4
solver:
  horizon: 50
task:
  desired_normal_force: 3.949
  force_amplitude: 1.528
  force_period: 1.955
  force_profile: sine
  max_normal_force: 4.758
  path: circle
  size: 0.0467
