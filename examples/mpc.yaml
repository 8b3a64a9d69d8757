# The planner of softcto mpc: the welded model with Pinocchio derivatives
# (drake_softcto/control/mpc.py); mpc.* are the defaults.
model: {kind: welded, derivatives: pinocchio}
mpc: {period: 0.02, horizon: 25, iterations: 1, ddp_iterations: 1}
