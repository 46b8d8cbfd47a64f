name: classification_atlas
description: >
  The full motion over the classification's (alpha, lam) plane: one viscous Newton-Euler run per cell, launched at
  spin 5 and tilt 0.05 (eps = 0.3, so that the runs settle within t = 60/eps), classified upright / tilted /
  inverted and held against the sliding theory's forecast, with the parameter chart's curves (group borders, LP-BP)
  from the two-parameter continuation drawn over the cells (studies/classification.yaml has the chart itself).
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.3}
models: [viscous]
compute: [outcome_map]
outcome_map:
  x: {name: alpha, min: 0.05, max: 0.45, n: 7}
  y: {name: lam, min: 0.7, max: 1.5, n: 9}
  spin: 5.0
  tilt: 0.05
output: {formats: [png, html]}
