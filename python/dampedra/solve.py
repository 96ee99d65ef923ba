"""Solving a game state (DESIGN 6): who wins, where, how, and the Theorem 4 check.

The heavy geometry (tracing L and the defender's B_II in closed form, refining the
nearest points, the region labels around them) runs in the Rust core; this module
names the answer.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from . import _core

if TYPE_CHECKING:  # pragma: no cover
    from .game import Game

__all__ = ["Solution", "solve", "OUTCOMES", "STRATEGIES"]

#: Outcome codes of the core (also the ``outcome`` arrays of batch results).
OUTCOMES = ("defender_wins", "attacker_wins")
#: Strategy codes of the core.
STRATEGIES = ("target", "ADR", "MRR")


@dataclass(frozen=True)
class Solution:
    """The solution of one game state.

    Attributes
    ----------
    outcome : str
        ``"attacker_wins"`` or ``"defender_wins"``. The attacker wins when the target is
        in R_I (strategy ``"target"``: safe against any defender). It is also reported as
        winning when the target lies in R_II (strategy ``"ADR"``, ``in_r_ii`` True: the
        paper's open case, the defender may capture earlier; rare, about 6 in 100,000
        random states) or in R_III (strategy ``"MRR"``).
    strategy : str
        ``"target"`` (target in R_I: the attacker takes its earliest safe Normal path),
        ``"ADR"`` (both players full thrust, constant headings to the terminal point,
        arriving together) or ``"MRR"`` (terminal point in R_III: the defender full thrust
        arriving at ``t_D2``, the attacker with thrust ``u_hat`` at the same time).
    terminal_point : tuple of float
    value : float
        Distance from the terminal point to the target (0 when the attacker wins).
    terminal_time : float
    attacker_heading, defender_heading : tuple of float
        Unit vectors of the constant headings.
    attacker_accel, defender_accel : float
        Thrusts (``u_A``, or ``u_hat`` for MRR; ``u_D``).
    index_pair : tuple of int
        The paper's ``(j, k)``: indices of the attacker's and the defender's reaching times
        at the terminal point (0 for a single root, 1-3 inside an MRR).
    in_r_ii : bool
        The terminal point lies on R_II (the paper's open case: the defender may capture
        earlier than the terminal time).
    hamiltonian : float
        Theorem 4 check: H at t = 0 with the co-states guessed from the Lagrange condition
        and min-max headings. 0 to rounding for same-kind index pairs, non-zero for mixed
        ones; NaN when the attacker wins.
    """

    outcome: str
    strategy: str
    terminal_point: tuple[float, float]
    value: float
    terminal_time: float
    attacker_heading: tuple[float, float]
    defender_heading: tuple[float, float]
    attacker_accel: float
    defender_accel: float
    index_pair: tuple[int, int]
    in_r_ii: bool
    hamiltonian: float

    @property
    def attacker_wins(self) -> bool:
        return self.outcome == "attacker_wins"

    def attacker_heading_angle(self) -> float:
        """Attacker's heading as an angle (radians)."""
        return float(np.arctan2(self.attacker_heading[1], self.attacker_heading[0]))

    def defender_heading_angle(self) -> float:
        """Defender's heading as an angle (radians)."""
        return float(np.arctan2(self.defender_heading[1], self.defender_heading[0]))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict."""
        d = dict(self.__dict__)
        for k in ("terminal_point", "attacker_heading", "defender_heading", "index_pair"):
            d[k] = list(d[k])
        if d["hamiltonian"] != d["hamiltonian"]:
            d["hamiltonian"] = None
        return d


def _from_core(d: dict) -> Solution:
    return Solution(
        outcome=OUTCOMES[d["outcome"]],
        strategy=STRATEGIES[d["strategy"]],
        terminal_point=(float(d["terminal_point"][0]), float(d["terminal_point"][1])),
        value=float(d["value"]),
        terminal_time=float(d["terminal_time"]),
        attacker_heading=(float(d["attacker_heading"][0]), float(d["attacker_heading"][1])),
        defender_heading=(float(d["defender_heading"][0]), float(d["defender_heading"][1])),
        attacker_accel=float(d["attacker_accel"]),
        defender_accel=float(d["defender_accel"]),
        index_pair=(int(d["index_pair"][0]), int(d["index_pair"][1])),
        in_r_ii=bool(d["in_r_ii"]),
        hamiltonian=float(d["hamiltonian"]),
    )


def solve(game: "Game", include_r_iii: bool = True) -> Solution:
    """Solves ``game``; see :class:`Solution` and :meth:`dampedra.Game.solve`.

    With ``include_r_iii=False`` the attacker's winning region is the ADR alone (the
    paper's ADR-only answer, e.g. the case 2 contrast).
    """
    if not isinstance(include_r_iii, (bool, np.bool_)):
        raise TypeError(f"include_r_iii must be a bool, got {type(include_r_iii).__name__}")
    d = _core.solve(game.attacker._core(), game.defender._core(), game.damping, game.target, bool(include_r_iii))
    return _from_core(d)
