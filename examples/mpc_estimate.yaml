# The planner of softcto mpc with the pad estimated online
# (drake_softcto/control/estimation.py): the normal law's stiffness and
# the surface height, from the measured force and the tip's height.
model: {kind: welded, derivatives: compiled}
mpc: {period: 0.02, horizon: 25, iterations: 1, ddp_iterations: 1,
      estimate: stiffness_height}
