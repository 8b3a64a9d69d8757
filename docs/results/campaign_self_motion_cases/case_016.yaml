material:
  friction_coefficient: 0.4564
  youngs_modulus: 282276.1
solver:
  horizon: 50
task:
  desired_normal_force: 2.534
  force_amplitude: 0.945
  force_period: 1.959
  force_profile: sine
  max_normal_force: 3.083
  path: line
  size: 0.0789
