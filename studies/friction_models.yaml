# The four friction laws side by side at the seed's lambda, and what the Pade approximation of the Contensou law
# changes: "contensou" is the seed's Pade form, "contensou_exact" the Coulomb-Contensou law of a Hertz contact disc
# (docs/theory.md, "The exact Contensou law").  friction_models compares the two Contensou laws over the window:
# the averaged drift (speed ratio and angle), the nutation boundaries, the spin decay on the no-slip curve at zero
# and finite nutation amplitude, and whether a fast top inverts; plus f, m of both laws against s.
name: friction_models
description: viscous, dry, Pade-Contensou and exact Contensou friction; Pade against exact
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
models: [viscous, dry, contensou, contensou_exact]
lambdas: [0.6, 0.9, 1.1, 1.5]
compute: [phase_portraits, comparison, friction_models]
numerics:
  grid: [121, 81]
output:
  formats: [png, html]
  dpi: 150
