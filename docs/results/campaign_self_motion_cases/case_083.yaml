material:
  friction_coefficient: 0.2424
  youngs_modulus: 195475.6
solver:
  horizon: 100
task:
  desired_normal_force: 6.708
  force_amplitude: 0.709
  force_period: 1.188
  force_profile: sine
  max_normal_force: 7.25
  path: eight
  size: 0.0757
