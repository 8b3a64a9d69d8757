# The welded 17-state model (drake_softcto/problem/welded_ocp.py)
model: {kind: welded}
