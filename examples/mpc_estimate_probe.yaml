# The pad estimated online with a probe: for the task's first second the
# MPC plans toward the force profile plus 0.5 N sin(2 pi t / 0.5 s), so
# that the estimator sees the normal law's slope, not one point of it
# (stiffness and height trade off at a constant force). The belief is
# the law softcto identify fitted to the nominal pad
# (docs/results/identified.yaml: Hunt-Crossley, n = 2.06).
material:
  youngs_modulus: 128079.114
  contact_model: hunt_crossley
  normal_stiffness: 1249752.76
  normal_exponent: 2.06476497
  normal_damping: 0
  friction_coefficient: 0.457705805
  damping: 0.149770837
model: {kind: welded, derivatives: compiled}
mpc: {period: 0.02, horizon: 25, iterations: 1, ddp_iterations: 1,
      estimate: stiffness_height, probe_amplitude: 0.5, probe_period: 0.5,
      probe_duration: 1.0}
