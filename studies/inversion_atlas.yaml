# Outcome atlas (issue 12): where the full top ends, over lam x spin, for every law, held against the averaged theory.
# Run:  python -m tippe_bif.atlas studies/inversion_atlas.yaml --workers 2      (about 3 minutes on 2 cores)
# Cluster variant (documented in README): the same file with x.n: 46, y.n: 40, dry_deltas: [1.0e-6, 1.0e-3, 1.0e-2]
# and `--scheduler tcp://HOST:8786` (7360 cells; cells are cached, a killed run resumes).
name: inversion_atlas
description: lam in [0.6, 1.5] x launch spin, tilt 0.05, eps = 0.05; dry at delta = 1e-6 (Coulomb) and 1e-2 (softened)
models: [viscous, dry, contensou]
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
outcome_map:
  x: {name: lam, min: 0.6, max: 1.5, n: 10}
  y: {name: spin, min: 1.0, max: 10.0, n: 6}
  tilt: 0.05
  t_max: null
  dry_deltas: [1.0e-6, 1.0e-2]
execution: {workers: 2}
