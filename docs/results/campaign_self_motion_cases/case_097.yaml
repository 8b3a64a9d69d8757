constraints:
  wrench_force_limit: 1.7779
material:
  friction_coefficient: 0.2767
  youngs_modulus: 106414.4
solver:
  horizon: 50
task:
  desired_normal_force: 7.792
  max_normal_force: 8.792
  path: line
  size: 0.0796
