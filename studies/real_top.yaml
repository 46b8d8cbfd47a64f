# A desk tippe top in SI units.  The numbers are ILLUSTRATIVE, of the size of a commercial plastic tippe top
# (25 mm ball, 12 g, centre of mass 2.2 mm below the ball's centre), not measurements of a particular top:
#   radius R = 12.5 mm, com_offset a = 2.2 mm, mass m = 12 g,
#   A = 6.8e-7 kg m^2 and C = 6.1e-7 kg m^2 about the centre of mass (a solid plastic ball of that size has
#   2/5 m R^2 = 7.5e-7 about its centre; the stem and the cut-off cap shift the moments a little),
#   Coulomb friction coefficient 0.3 (plastic on a wooden table), a viscous coefficient 0.4 s/m for the
#   viscous law (eps = e R / T), and a contact disc of 0.3 mm radius for the Contensou law.
# Derived (run.json records both forms): alpha = 0.176, mu = 2.76, lam = C/A = 0.897, rho = 0.024,
# T = sqrt(A/(m g a)) = 51 ms, eps = 0.3 (dry, Contensou) and 0.098 (viscous).
name: real_top
description: A desk tippe top given in SI units; its phase portraits, its place in the stability chart, and its full motion.
top:
  physical:
    radius: 0.0125
    com_offset: 0.0022
    mass: 0.012
    A: 6.8e-7
    C: 6.1e-7
    friction_coefficient: 0.3
    viscous_coefficient: 0.4
    contact_radius: 0.0003
models: [viscous, dry, contensou]
lambda_range: {min: 0.6, max: 1.5, step: 0.02}
compute: [phase_portraits, equilibria, comparison, stability_chart, validation]
output:
  formats: [png, html]
  dpi: 150
