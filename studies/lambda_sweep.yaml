# lambda from 0.6 to 1.5 for all three models: continuation of the rolling family and a stability chart.
name: lambda_sweep
description: lambda-continuation of the rolling family at a few Jellett constants, and the stability chart.
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
models: [viscous, dry, contensou]
lambda_range: {min: 0.6, max: 1.5, step: 0.01}
compute: [lambda_continuation, stability_chart]
lambda_continuation:
  jellett_L: [0.5, 1.0, 2.0]
numerics:
  ds: 0.005
  ds_min: 1.0e-5
  ds_max: 0.02
  max_points: 5000
output:
  formats: [png, pdf]
