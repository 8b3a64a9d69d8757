material:
  friction_coefficient: 0.4177
  youngs_modulus: 295691.0
solver:
  horizon: 50
task:
  desired_normal_force: 2.116
  force_amplitude: -0.692
  force_profile: ramp
  max_normal_force: 6.0
  min_normal_force: 1.771
  path: circle
  size: 0.0786
