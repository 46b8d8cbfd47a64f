# The big outcome atlas (issue 20): the shipped inversion atlas (lam in [0.6, 1.5] x launch spin 1-10, every law,
# dry at delta = 1e-6 and 1e-2) refined adaptively 3 levels deep, i.e. at the resolution of a 73 x 41 grid per
# map (4 x 2993 = 11972 fine cells), computing only the cells along the class boundaries.  Run on a local Dask
# cluster (README, "Where the full top ends"):
#   dask scheduler --host 127.0.0.1 --port 8786 &
#   dask worker tcp://127.0.0.1:8786 --nworkers 1 --nthreads 1 &     (twice: two worker processes)
#   tippe-bif run studies/big_atlas.yaml --scheduler tcp://127.0.0.1:8786
# Cells are cached as they finish (results/.big_atlas.cache); a killed run resumes, level by level.
name: big_atlas
description: the inversion atlas refined 3 levels along its class boundaries (finest grid 73 x 41 per map)
models: [viscous, dry, contensou]
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
compute: [outcome_map]
outcome_map:
  x: {name: lam, min: 0.6, max: 1.5, n: 10}
  y: {name: spin, min: 1.0, max: 10.0, n: 6}
  tilt: 0.05
  t_max: null
  dry_deltas: [1.0e-6, 1.0e-2]
  refine: {levels: 3}
output: {formats: [png, html]}
