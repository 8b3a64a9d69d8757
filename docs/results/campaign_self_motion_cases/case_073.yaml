material:
  friction_coefficient: 0.4576
  youngs_modulus: 258179.5
solver:
  horizon: 100
task:
  desired_normal_force: 9.474
  force_amplitude: 2.434
  force_period: 1.401
  force_profile: sine
  max_normal_force: 10.428
  path: line
  size: 0.0374
