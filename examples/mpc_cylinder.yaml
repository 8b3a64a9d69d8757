# softcto mpc on the cylinder of examples/cylinder.yaml, with the pad
# estimated online (on a curved surface: the tool sphere's distance to
# the believed surface as the depth, a raised surface dh N_z nearer along
# the normal). dt = 10 ms: a 25-knot window then looks 0.25 s ahead.
surface: {kind: cylinder, radius: 0.12, axis: [1.0, 0.0, 0.0]}
solver: {dt: 0.01}
mpc: {period: 0.02, horizon: 25, iterations: 1, ddp_iterations: 1,
      estimate: stiffness_height}
