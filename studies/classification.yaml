name: classification
description: >
  Which tops invert: the classification of tops in the (alpha, lam) plane (Ueda group, stability of the tilted
  rolling precessions), from classify at every node and the two-parameter continuation of the rolling family's
  special points (group borders, LP-BP loci, and the BP0 / BPpi / LP loci at L = 3, the Jellett constant of
  the lambda_sweep study's diagram).  Viscous and dry friction share the chart; Contensou friction has no rolling
  precessions (a note says so).  The seed's tops (alpha = 0.2, lam = 0.6, 0.9, 1.1, 1.5) are marked.
top: {alpha: 0.2, mu: 2.25, rho: 0.07}
models: [viscous, contensou]
lambdas: [0.6, 0.9, 1.1, 1.5]
compute: [parameter_chart]
parameter_chart:
  x: {name: alpha, min: 0.005, max: 0.5, n: 67}
  y: {name: lam, min: 0.6, max: 1.6, n: 81}
  L: 3.0
output: {formats: [png, html]}
