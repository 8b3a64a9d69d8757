material:
  friction_coefficient: 0.3621
  youngs_modulus: 229310.2
solver:
  horizon: 50
task:
  desired_normal_force: 8.208
  force_amplitude: -4.165
  force_profile: ramp
  max_normal_force: 9.208
  min_normal_force: 6.705
  path: circle
  size: 0.09
