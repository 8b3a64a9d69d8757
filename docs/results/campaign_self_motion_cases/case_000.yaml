material:
  friction_coefficient: 0.3349
  youngs_modulus: 60243.4
solver:
  horizon: 50
task:
  desired_normal_force: 9.302
  force_amplitude: -5.968
  force_profile: ramp
  max_normal_force: 10.302
  min_normal_force: 6.214
  path: line
  size: 0.0769
