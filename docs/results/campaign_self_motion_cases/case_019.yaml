material:
  friction_coefficient: 0.6795
  youngs_modulus: 142351.1
solver:
  horizon: 100
task:
  desired_normal_force: 8.786
  force_amplitude: 1.516
  force_period: 1.892
  force_profile: sine
  max_normal_force: 9.274
  path: line
  size: 0.0616
