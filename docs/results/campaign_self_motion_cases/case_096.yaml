material:
  friction_coefficient: 0.3659
  youngs_modulus: 111419.4
solver:
  horizon: 100
task:
  desired_normal_force: 3.194
  force_amplitude: 1.749
  force_period: 1.832
  force_profile: sine
  max_normal_force: 4.497
  path: line
  size: 0.0533
