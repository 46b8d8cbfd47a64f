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
compute: [phase_portraits, equilibria, comparison]
numerics:
  grid: [81, 81]
  amplitude: paper
output:
  formats: [png, pdf]
  dpi: 150
