material:
  friction_coefficient: 0.2998
  youngs_modulus: 285528.3
solver:
  horizon: 50
task:
  desired_normal_force: 7.033
  force_amplitude: -3.813
  force_profile: ramp
  max_normal_force: 8.033
  min_normal_force: 4.433
  path: line
  size: 0.0274
