material:
  friction_coefficient: 0.5379
  youngs_modulus: 189569.7
solver:
  horizon: 50
task:
  desired_normal_force: 6.735
  force_amplitude: 1.258
  force_period: 1.455
  force_profile: sine
  max_normal_force: 7.498
  path: line
  size: 0.0637
