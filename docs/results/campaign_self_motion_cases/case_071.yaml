material:
  friction_coefficient: 0.3914
  youngs_modulus: 191443.5
solver:
  horizon: 100
task:
  desired_normal_force: 8.744
  force_amplitude: 2.688
  force_period: 1.93
  force_profile: sine
  max_normal_force: 9.902
  path: circle
  size: 0.05
