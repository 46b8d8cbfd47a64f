# Outcome atlas (issue 12): where the full top ends over lam x launch spin, for every law, against the averaged
# theory.  tippe-bif run studies/inversion_atlas.yaml --workers 2      (about 5 minutes on 2 cores)
# Cluster variant (README, "Where the full top ends"): x.n: 46, y.n: 40, dry_deltas: [null, 1.0e-3, 1.0e-2]
# (7360 cells) with `--scheduler tcp://HOST:8786`; cells are cached as they finish, a killed run resumes.
name: inversion_atlas
description: lam in [0.6, 1.5] x launch spin 1-10, tilt 0.05, eps 0.05; dry exactly (Coulomb stick-slip) and at delta = 1e-2 (softened)
models: [viscous, dry, contensou]
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
compute: [outcome_map]
outcome_map:
  x: {name: lam, min: 0.6, max: 1.5, n: 10}
  y: {name: spin, min: 1.0, max: 10.0, n: 6}
  tilt: 0.05
  t_max: null
  dry_deltas: [null, 1.0e-2]       # null: Coulomb's law exactly (stick-slip with located events)
output: {formats: [png, html]}
execution: {workers: 2}
