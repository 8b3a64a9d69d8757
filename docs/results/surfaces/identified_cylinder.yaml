# Identified by softcto identify; merge over the defaults.
material:
  youngs_modulus: 119701.565
  contact_model: hunt_crossley
  normal_stiffness: 1211001.75
  normal_exponent: 2.08703278
  normal_damping: 0
  friction_coefficient: 0.456597712
  damping: 0.177717636
