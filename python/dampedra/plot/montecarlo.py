"""Figures of Monte Carlo runs: the value's histogram and the attacker's win
probability over its initial position."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ..montecarlo import UNSOLVED
from ..solve import WINNER_CODES
from ._base import require_pyplot

if TYPE_CHECKING:  # pragma: no cover
    from ..montecarlo import MonteCarloResult

def value_histogram(result: "MonteCarloResult", ax=None, bins: int = 80):
    """Histogram of the value over defender-winning states."""
    plt = require_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 4.2))
    v = result.value[result.outcome == WINNER_CODES["defender"]]
    ax.hist(v, bins=bins, color="tab:blue", alpha=0.8)
    ax.set_xlabel("value (distance from the terminal point to the target)")
    ax.set_ylabel("states")
    ax.set_title(f"defender wins: {v.size:,} of {len(result.value):,} states")
    return ax

def win_map(result: "MonteCarloResult", ax=None, bins: int = 60):
    """Attacker win probability over its initial position (binned)."""
    plt = require_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 5.6))
    x, y = result.states[:, 0], result.states[:, 1]
    ok = result.outcome != UNSOLVED
    H, xe, ye = np.histogram2d(x[ok], y[ok], bins=bins)
    W, _, _ = np.histogram2d(x[ok], y[ok], bins=[xe, ye], weights=(result.outcome[ok] == 1).astype(float))
    with np.errstate(invalid="ignore", divide="ignore"):
        P = W / H
    im = ax.imshow(P.T, origin="lower", extent=(xe[0], xe[-1], ye[0], ye[-1]), vmin=0, vmax=1, cmap="magma",
                   aspect="equal")
    plt.colorbar(im, ax=ax, label="attacker win probability")
    ax.plot(*result.target, "*", color="w", ms=10)
    ax.set_xlabel("attacker x0")
    ax.set_ylabel("attacker y0")
    return ax
