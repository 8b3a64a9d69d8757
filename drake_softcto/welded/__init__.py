"""The welded 17-state model (``model.kind: welded``, the default): the
tool welded to the flange, the contact force a state; its layout
(:mod:`.layout`), the arm's terms on Drake (:mod:`.arm`) and on
Pinocchio (:mod:`.arm_pinocchio`), the step and its Jacobians
(:mod:`.dynamics`; compiled with numba in :mod:`.compiled` and
:mod:`.kernels`) and the planning problem (:mod:`.problem`). The shared
parts live in :mod:`drake_softcto.robot` and :mod:`drake_softcto.
problem`, as for :mod:`drake_softcto.paper`."""
