"""A small outcome map from the API: where the full top ends over a (λ, launch spin) grid, and what the sliding
theory forecasts there.

`outcome_grid` runs `tippe_bif.outcome` in each cell (serially, in this process, with a progress bar in Jupyter;
a study's ``outcome_map`` runs the same cells through the execution layer and adds the sticking criterion and
the theory lines) and returns an `OutcomeGrid`: its rows are ``Outcome.as_row()`` plus ``predicted_final`` (the
end state that conservation of Jellett's L allows, `predicted_final`; empty for a law with pivot torque, which
has no such forecast) and ``agrees``.  In a notebook it shows its map (the study's outcome-map figure) and
``.to_frame()`` gives the table with the columns of ``outcome_map.csv``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from tippe_bif.analysis.errors import AnalysisError
from tippe_bif.analysis.outcome import Outcome, outcome, predicted_final
from tippe_bif.defaults import SEED_TOP
from tippe_bif.display import figure_html, pandas
from tippe_bif.progress import progress_bar


@dataclass(frozen=True)
class OutcomeGrid:
    """The outcomes of a (λ, spin) grid (λ fastest), each with the sliding theory's forecast (None: none)."""

    model: str
    lam: tuple[float, ...]
    spin: tuple[float, ...]
    outcomes: tuple[Outcome, ...]
    forecasts: tuple[str | None, ...]

    def __repr__(self) -> str:
        counts = {k: sum(o.final == k for o in self.outcomes) for k in ("upright", "tilted", "inverted")}
        return (
            f"OutcomeGrid({self.model!r}, {len(self.lam)} lam x {len(self.spin)} spin: "
            + ", ".join(f"{v} {k}" for k, v in counts.items())
            + f"; theory agrees in {self.agreement():.0%})"
        )

    def rows(self) -> list[dict[str, Any]]:
        out = []
        for o, f in zip(self.outcomes, self.forecasts):
            row = o.as_row()
            row["predicted_final"] = f
            row["agrees"] = f is None or f == o.final
            out.append(row)
        return out

    def agreement(self) -> float:
        """The fraction of cells whose end state the theory forecasts (cells without a forecast count as agreeing)."""
        rows = self.rows()
        return float(np.mean([r["agrees"] for r in rows])) if rows else float("nan")

    def to_frame(self) -> Any:
        return pandas().DataFrame(self.rows())

    def plot(self, ax=None) -> Any:
        """The categorical map (the study's outcome-map figure; it makes its own Figure, so `ax` must be None)."""
        if ax is not None:
            raise AnalysisError("OutcomeGrid.plot draws its own figure (with its legend); call it with ax=None", "ax")
        from tippe_bif.plots.outcome_map import outcome_map as draw

        return draw(self.rows(), "lam", "spin", title=f"{self.model}: full motion (API grid)")

    def _repr_html_(self) -> str:
        return f"<div><p>{repr(self).replace('<', '&lt;')}</p>{figure_html(self.plot())}</div>"


def outcome_grid(
    model,
    *,
    lam: Sequence[float],
    spin: Sequence[float],
    tilt=0.05,
    alpha=SEED_TOP["alpha"],
    mu=SEED_TOP["mu"],
    rho=SEED_TOP["rho"],
    eps=SEED_TOP["eps"],
    t_max=None,
    delta=None,
    progress=None,
) -> OutcomeGrid:
    """`outcome` in every cell of lam x spin (see the module docstring); progress: a bar over the cells (True,
    False; None: only in Jupyter)."""
    lams = tuple(float(v) for v in np.atleast_1d(np.asarray(lam, dtype=float)))
    spins = tuple(float(v) for v in np.atleast_1d(np.asarray(spin, dtype=float)))
    if not lams or not spins:
        raise AnalysisError("lam and spin must each have at least one value")
    outcomes, forecasts = [], []
    with progress_bar(len(lams) * len(spins), f"outcome grid ({model})", progress, unit="cell") as bar:
        for n in spins:
            for x in lams:
                o = outcome(
                    model, lam=x, spin=n, tilt=tilt, alpha=alpha, mu=mu, rho=rho, eps=eps, t_max=t_max, delta=delta,
                    progress=False,
                )  # fmt: skip
                f = predicted_final(o.model, lam=x, spin=n, tilt=tilt, alpha=alpha, mu=mu)
                outcomes.append(o)
                forecasts.append(None if f is None else f.final)
                bar.update(1)
    return OutcomeGrid(str(outcomes[0].model), lams, spins, tuple(outcomes), tuple(forecasts))
