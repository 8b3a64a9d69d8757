"""The robot parts both models share: loading the iiwa14, the tool and
the pad into a MultibodyPlant (:mod:`.models`), the tool
(:mod:`.tool`, :mod:`.tool_dynamics`), the arm block
(:mod:`.arm_dynamics`), kinematics and IK (:mod:`.kinematics`,
:mod:`.frame_kinematics`) and the contact step (:mod:`.tool_contact_step`,
:mod:`.linearly_implicit_contact`). Each model is a package of its own:
:mod:`drake_softcto.paper`, :mod:`drake_softcto.welded`."""
