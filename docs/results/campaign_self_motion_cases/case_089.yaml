material:
  friction_coefficient: 0.282
  youngs_modulus: 222325.4
solver:
  horizon: 50
task:
  desired_normal_force: 8.012
  force_amplitude: 2.845
  force_period: 0.83
  force_profile: sine
  max_normal_force: 9.129
  path: line
  size: 0.0841
