# The planner of softcto mpc: the welded model with the compiled core
# (drake_softcto/control/mpc.py); mpc.* are the defaults.
model: {kind: welded, derivatives: compiled}
mpc: {period: 0.02, horizon: 25, iterations: 1, ddp_iterations: 1}
