material:
  friction_coefficient: 0.2937
  youngs_modulus: 129055.5
solver:
  horizon: 50
task:
  desired_normal_force: 5.78
  force_amplitude: -2.638
  force_profile: ramp
  max_normal_force: 6.78
  min_normal_force: 4.09
  path: eight
  size: 0.0546
