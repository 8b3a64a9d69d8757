material:
  friction_coefficient: 0.6185
  youngs_modulus: 239399.1
solver:
  horizon: 100
task:
  desired_normal_force: 8.582
  force_amplitude: 2.371
  force_period: 0.904
  force_profile: sine
  max_normal_force: 9.798
  path: eight
  size: 0.0839
