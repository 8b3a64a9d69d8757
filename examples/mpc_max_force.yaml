# The maximum-normal-force case of softcto mpc: a sine force profile
# (5 +/- 1 N) under a 5.5 N cap, the circle, no world mismatch.
model: {kind: welded, derivatives: compiled}
task: {path: circle, force_profile: sine, force_amplitude: 1.0,
       max_normal_force: 5.5}
mpc: {period: 0.02, horizon: 25, iterations: 1, ddp_iterations: 1}
