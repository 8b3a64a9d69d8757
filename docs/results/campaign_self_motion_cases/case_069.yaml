material:
  friction_coefficient: 0.6106
  youngs_modulus: 149583.9
solver:
  horizon: 50
task:
  desired_normal_force: 4.888
  force_amplitude: -2.559
  force_profile: ramp
  max_normal_force: 6.0
  min_normal_force: 3.756
  path: circle
  size: 0.0394
