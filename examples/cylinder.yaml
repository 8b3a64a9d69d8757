# A convex cylinder of radius 0.12 m (forearm-like), axis horizontal along
# x (away from the robot): the line path (along y) crosses the axis. Paths
# are unrolled onto it (an isometry); the tool's axis follows the normal.
# dt = 5 ms: the circle rolls the tool about the axis by +-24 deg at up to
# 1 rad/s, and 10 ms leaves the executed force 6 % of F_d off the plan
# with the identified material (5 ms: 3.6 %; docs/results/surfaces.md).
surface: {kind: cylinder, radius: 0.12, axis: [1.0, 0.0, 0.0]}
solver: {dt: 0.005}
