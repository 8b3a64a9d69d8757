material:
  friction_coefficient: 0.4927
  youngs_modulus: 233221.5
solver:
  horizon: 100
task:
  desired_normal_force: 4.294
  force_amplitude: 2.238
  force_period: 1.635
  force_profile: sine
  max_normal_force: 5.184
  path: eight
  size: 0.0524
