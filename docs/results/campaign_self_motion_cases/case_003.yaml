material:
  friction_coefficient: 0.5077
  youngs_modulus: 145919.4
solver:
  horizon: 100
task:
  desired_normal_force: 7.484
  force_amplitude: -4.581
  force_profile: ramp
  max_normal_force: 8.484
  min_normal_force: 5.397
  path: circle
  size: 0.0887
