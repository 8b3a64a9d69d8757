material:
  friction_coefficient: 0.6812
  youngs_modulus: 68066.3
solver:
  horizon: 50
task:
  desired_normal_force: 3.418
  force_amplitude: 0.621
  force_period: 1.671
  force_profile: sine
  max_normal_force: 3.631
  path: circle
  size: 0.0721
