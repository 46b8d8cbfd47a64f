# Full simulations of the top compared with the averaged predictions (slow).
name: validate
description: Validation of the averaged dynamics against full simulations at the seed's lambdas.
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
models: [viscous, dry, contensou]
lambdas: [0.6, 0.9, 1.1, 1.5]
compute: [validation]
output:
  formats: [png, html]
