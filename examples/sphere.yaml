# A convex sphere of radius 0.3 m (torso-like) whose top is where the flat
# pad's is (surface.center null: 0.3 m below the pad's centre). Paths are
# drawn about the top and projected along the sphere's radius; the tool's
# axis follows the normal. dt = 10 ms: rolling the tool about the normal's
# tilt drives the wrist at up to 1.5 rad/s, and at 40 ms the discrete arm
# departs from the continuous one by millimetres (docs/results/surfaces.md).
surface: {kind: sphere, radius: 0.3}
solver: {dt: 0.01}
