# Identified by softcto identify; merge over the defaults.
material:
  youngs_modulus: 128079.114
  contact_model: hunt_crossley
  normal_stiffness: 1249752.76
  normal_exponent: 2.06476497
  normal_damping: 0
  friction_coefficient: 0.457705805
  damping: 0.149770837
