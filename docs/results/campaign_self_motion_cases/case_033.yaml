material:
  friction_coefficient: 0.2464
  youngs_modulus: 194689.6
solver:
  horizon: 50
task:
  desired_normal_force: 5.911
  force_amplitude: -2.725
  force_profile: ramp
  max_normal_force: 6.911
  min_normal_force: 4.044
  path: line
  size: 0.0766
