material:
  friction_coefficient: 0.4415
  youngs_modulus: 95678.1
solver:
  horizon: 100
task:
  desired_normal_force: 9.685
  max_normal_force: 10.685
  path: eight
  size: 0.0828
