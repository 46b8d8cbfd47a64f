# lambda from 0.6 to 1.5: continuation of the rolling family at fixed Jellett constant L, and the (lambda, L)
# stability chart with the vertical-state thresholds of all three models.
# boundary_topology: where the nutation boundaries dc/dtau = 0 change topology as lambda varies (saddles of the
# growth rate on its zero level) and the lobe tips continued in lambda (docs/theory.md).
#
# Choice of jellett_L (alpha = 0.2).  The rolling family at fixed L meets upright spinning where
#   L = L_BP0(lam)  = (1 - alpha)(W0 - 1/W0),   W0  = 1/sqrt(1 - lam + lam alpha)
# (increasing from 0.533 at lam = 0.6 to infinity at lam = 1/(1 - alpha) = 1.25), and inverted spinning where
#   L = L_BPpi(lam) = (1 + alpha)(Wpi + 1/Wpi), Wpi = 1/sqrt(lam (1 + alpha) - 1)
# (decreasing from infinity at lam = 1/(1 + alpha) = 0.833 to 2.415 at lam = 1.5).  The fold (LP) locus of
# the stability chart spans 1.896 <= L <= 2.146 for lam in [1.09, 1.5]; it starts on BP0 at the
# codimension-2 point (lam, L) = (1.092, 1.964).  Hence:
#   L = 1.0  meets only one vertical state: upright at lam = 0.866 (L < 2.415: never inverted); no fold.
#   L = 2.1  a family with two folds (LP at lam = 1.12 and 1.25), still meeting only upright (lam = 1.108).
#   L = 2.6  meets both vertical states, inverted at lam = 1.204 and upright at lam = 1.150: the branch
#            from inverted spinning and the branch from upright spinning overlap for 1.150 < lam < 1.204.
#   L = 3.0  meets both, inverted at lam = 1.042 and upright at lam = 1.172, with a gap: for
#            1.042 < lam < 1.172 there is no rolling precession with this L, only the vertical states
#            (upright unstable, inverted stable): the top turns over without an intermediate equilibrium.
# (BP0 and BPpi cross at lam = 1.155, L = 2.677, which separates the overlap case from the gap case.)
# At no L does a single branch run from Theta = 0 to Theta = pi: L_BP0 increases and L_BPpi decreases
# with lam, so the level set L = const that ends on Theta = pi starts at lam = 0.6 and the one that
# starts on Theta = 0 runs to lam = 1.5.
name: lambda_sweep
description: lambda-continuation of the rolling family at a few Jellett constants, and the stability chart.
top: {alpha: 0.2, mu: 2.25, rho: 0.07, eps: 0.05}
models: [viscous, dry, contensou]
lambda_range: {min: 0.6, max: 1.5, step: 0.01}
compute: [lambda_continuation, stability_chart, boundary_topology]
lambda_continuation:
  jellett_L: [1.0, 2.1, 2.6, 3.0]
output:
  formats: [png, pdf, html]
  dpi: 150
