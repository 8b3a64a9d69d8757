# The planner of softcto mpc at 100 Hz with the pad estimated online
# (mpc.estimate) and the integral action on the normal force
# (mpc.force_offset): the sweep of docs/results/mpc.md ("Integral
# action") ran with it.
model: {kind: welded, derivatives: compiled}
mpc: {period: 0.01, horizon: 25, iterations: 1, ddp_iterations: 1,
      estimate: stiffness_height, force_offset: true,
      force_offset_time_constant: 0.1, force_offset_error: plan}
