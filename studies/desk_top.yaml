# Which launches of a desk tippe top turn it over, and which contact model says so (issue 18).
# The top of real_top.yaml (25 mm plastic ball, 12 g, a = 2.2 mm, friction coefficient 0.3), every cell a full run
# from the launch (spin about the symmetry axis, tilted, centre of mass at rest), under three contact models:
#   dry              Coulomb's law exactly (stick-slip with located events), k = 0.3
#   contensou_exact  the Coulomb-Contensou disc, k = 0.3, its radius from Hertz (ABS on hardwood: E = 2.3 and
#                    10 GPa, nu = 0.35 and 0.3, load m g) -- about 0.08 mm
#   viscous          the seed's viscous law, e = 0.4 s/m
# Axes in the top's own units (rpm, degrees); the table has the times in seconds as well.
#   tippe-bif run studies/desk_top.yaml --workers 2        (about 10 minutes on 2 busy cores)
name: desk_top
description: A desk tippe top in SI units under exact Coulomb friction, the Hertz-disc Contensou law and viscous friction
top:
  physical:
    radius: 0.0125
    com_offset: 0.0022
    mass: 0.012
    A: 6.8e-7
    C: 6.1e-7
    friction_coefficient: 0.3
    viscous_coefficient: 0.4
    youngs_modulus: 2.3e+9
    poisson_ratio: 0.35
    table_youngs_modulus: 1.0e+10
    table_poisson_ratio: 0.3
models: [dry, contensou_exact, viscous]
compute: [outcome_map]
outcome_map:
  x: {name: spin_rpm, min: 400.0, max: 2000.0, n: 5}
  y: {name: tilt_deg, min: 3.0, max: 30.0, n: 3}
  t_max: null
  dry_deltas: [null]
output: {formats: [png, html]}
execution: {workers: 2}
