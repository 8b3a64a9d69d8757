# Identified by softcto identify; merge over the defaults.
material:
  youngs_modulus: 113411.549
  contact_model: hunt_crossley
  normal_stiffness: 1965437.72
  normal_exponent: 2.1797482
  normal_damping: 0
  friction_coefficient: 0.455168859
  damping: 0.247754552
