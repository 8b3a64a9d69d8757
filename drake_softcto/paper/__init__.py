"""The paper's 29-state model (``model.kind: paper``): the arm and the
free tool coupled by constraints (paper Sec. IV), its state layout
(:mod:`.layout`, also the layout every plan is reported and exported
in), the Drake diagram (:mod:`.diagram`), the discrete step and its
Jacobians (:mod:`.dynamics`) and the planning problem (:mod:`.problem`).
The parts both models share live beside it: :mod:`drake_softcto.robot`
(plants, tool, kinematics, the contact step), :mod:`drake_softcto.
problem` (config, task references and sets, costs, constraints)."""
