# Smallest useful run: one model, one lambda, coarse grid.  Finishes in seconds.
name: smoke
description: Quick end-to-end check of the pipeline (dry friction, lambda = 0.9).
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
models: [dry]
lambdas: [0.9]
compute: [phase_portraits, equilibria]
numerics:
  grid: [21, 21]
output:
  formats: [png, html]
  dpi: 80
