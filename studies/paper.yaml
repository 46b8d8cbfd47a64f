# The seed paper's parameter set: phase portraits for each friction model and their comparison.
name: paper
description: Phase portraits of the averaged (W, theta) dynamics and a comparison of the three friction laws.
top:
  alpha: 0.2
  mu: 2.25
  rho: 0.07
  eps: 0.05
models: [viscous, dry, contensou]
lambdas: [0.6, 0.9, 1.1, 1.5]
# W up to 5: the rolling curves of the inverting tops (lam = 0.9, 1.1) are seen from Theta = 0 to pi, and the
# lam = 1.5 curve as far as the seed draws it (W = 4.1); it runs to infinity at Theta = 0.93, so no window holds it all
window: {W_min: -5.0, W_max: 5.0, theta_min: 0.05, theta_max: 3.0916}
compute: [phase_portraits, equilibria, comparison]
numerics:
  grid: [81, 81]
  amplitude: paper
output:
  formats: [png, pdf, html]
  dpi: 150
