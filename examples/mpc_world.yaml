# A world that disagrees with the planner (merged over its config for the
# station only): the pad 30 % softer and its surface 1.5 mm higher.
pad: {hydroelastic_modulus: 1.4e5, surface_height: 0.1015}
