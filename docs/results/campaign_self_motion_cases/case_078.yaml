material:
  friction_coefficient: 0.4841
  youngs_modulus: 274986.4
solver:
  horizon: 50
task:
  desired_normal_force: 4.452
  force_amplitude: 2.127
  force_period: 1.118
  force_profile: sine
  max_normal_force: 6.007
  path: eight
  size: 0.0485
