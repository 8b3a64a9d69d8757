# The paper's 29-state model (drake_softcto/paper/problem.py): arm, free tool
# held by a coupling constraint, contact force; inputs W_u and the joint
# torques. The default is the welded 17-state model.
model: {kind: paper}
