# A world whose surface is 2 mm lower than the planner believes (merged
# over its config for the station only; on a curved surface with the
# default centre the whole body moves down).
pad: {surface_height: 0.098}
