material:
  friction_coefficient: 0.4872
  youngs_modulus: 148546.7
solver:
  horizon: 100
task:
  desired_normal_force: 3.216
  max_normal_force: 6.0
  path: circle
  size: 0.0847
