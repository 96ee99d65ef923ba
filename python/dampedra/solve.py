"""Solving a game state (docs/theory: Feasible terminal points): who wins, where, how, and the Theorem 4 check.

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

__all__ = ["Alternative", "CAVEATS", "Solution", "caveat_names", "solve", "OUTCOMES", "STRATEGIES"]

#: Outcome codes of the core (also the ``outcome`` arrays of batch results).
OUTCOMES = ("defender_wins", "attacker_wins")
#: Strategy codes of the core.
STRATEGIES = ("target", "ADR", "MRR")
#: Caveat names of the certificate, in their fixed order: bit ``i`` of a caveat mask
#: (``solve_batch``'s ``caveats``) stands for ``CAVEATS[i]``.
CAVEATS: tuple[str, ...] = tuple(_core.CAVEAT_NAMES)

#: What each caveat means, in plain words (used by ``Solution.__str__`` and the CLI).
CAVEAT_TEXT = {
    "mixed_index_pair": "the Theorem 4 residual is not zero (mixed index pair): the "
    "headings are not a saddle point of the Hamiltonian",
    "terminal_point_in_r_ii": "the terminal point lies on R_II: the defender may capture "
    "the attacker before the terminal time (the paper's open problem 2)",
    "target_in_r_ii": "the target lies in R_II: the attacker's path to it is not "
    "certified safe",
    "tie": "another terminal point is within 1e-6 (relative) of the value: closed-loop "
    "play may switch between them (the paper's open problem 3)",
    "near_t_star_jump": "a pair of internal tangencies is about to appear or vanish "
    "(within 5% of the attacker's thrust): T* and the value can jump along play",
}


def caveat_names(mask: int) -> tuple[str, ...]:
    """The caveat names of a bit mask (an entry of ``solve_batch(...).caveats``)."""
    m = int(mask)
    if m < 0 or m >> len(CAVEATS):
        raise ValueError(f"mask must be an integer in [0, {(1 << len(CAVEATS)) - 1}], got {mask!r}")
    return tuple(name for i, name in enumerate(CAVEATS) if m >> i & 1)


@dataclass(frozen=True)
class Alternative:
    """Another terminal point whose value is within 1e-6 (relative) of the reported one.

    Attributes
    ----------
    terminal_point : tuple of float
    value : float
    terminal_time : float
    index_pair : tuple of int
    strategy : str
        ``"ADR"`` or ``"MRR"``.
    """

    terminal_point: tuple[float, float]
    value: float
    terminal_time: float
    index_pair: tuple[int, int]
    strategy: str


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
    caveats : tuple of str
        Why the paper's theory does not vouch for this answer, in the fixed order of
        :data:`CAVEATS` (empty when certified): ``mixed_index_pair``,
        ``terminal_point_in_r_ii``, ``target_in_r_ii``, ``tie``, ``near_t_star_jump``.
    alternatives : tuple of Alternative
        Other terminal points within 1e-6 (relative) of the value (a tie).
    safe : bool
        Computed as the attacker's safe value (``solve(safe=True)``): the terminal point
        is reached along a path certified to stay outside the defender's reachable disk,
        so no defender strategy can capture the attacker before it arrives.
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
    caveats: tuple[str, ...] = ()
    alternatives: tuple[Alternative, ...] = ()
    safe: bool = False

    @property
    def attacker_wins(self) -> bool:
        return self.outcome == "attacker_wins"

    @property
    def certified(self) -> bool:
        """Whether the paper's theory vouches for this solution (no caveat)."""
        return not self.caveats

    def __str__(self) -> str:
        who = "attacker wins" if self.attacker_wins else "defender wins"
        x, y = self.terminal_point
        lines = [
            f"{who}: strategy {self.strategy}, value {self.value:.6f}, terminal point "
            f"({x:.6f}, {y:.6f}) at t = {self.terminal_time:.6f}, index pair {self.index_pair}"
        ]
        if self.certified:
            lines.append("certified: the paper's theory vouches for this answer")
        else:
            lines.append("NOT certified: the paper's theory does not vouch for this answer:")
            lines += [f"  - {c}: {CAVEAT_TEXT[c]}" for c in self.caveats]
        for a in self.alternatives:
            ax, ay = a.terminal_point
            lines.append(
                f"tied terminal point: ({ax:.6f}, {ay:.6f}), value {a.value:.6f}, "
                f"t = {a.terminal_time:.6f}, {a.strategy}, index pair {a.index_pair}"
            )
        return "\n".join(lines)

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
        d["caveats"] = list(self.caveats)
        d["certified"] = self.certified
        d["alternatives"] = [
            {
                "terminal_point": list(a.terminal_point),
                "value": a.value,
                "terminal_time": a.terminal_time,
                "index_pair": list(a.index_pair),
                "strategy": a.strategy,
            }
            for a in self.alternatives
        ]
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
        caveats=caveat_names(d["caveats"]),
        safe=bool(d.get("safe", False)),
        alternatives=tuple(
            Alternative(
                terminal_point=(float(p[0]), float(p[1])),
                value=float(v),
                terminal_time=float(t),
                index_pair=(int(ij[0]), int(ij[1])),
                strategy=STRATEGIES[st],
            )
            for (p, v, t, ij, st) in d.get("alternatives", ())
        ),
    )


def solve(game: "Game", include_r_iii: bool = True, safe: bool = False) -> Solution:
    """Solves ``game``; see :class:`Solution` and :meth:`dampedra.Game.solve`.

    With ``include_r_iii=False`` the attacker's winning region is the ADR alone (the
    paper's ADR-only answer, e.g. the case 2 contrast). With ``safe=True`` the answer is
    the attacker's safe value: only terminal points reached along certified-safe paths
    (the closure of R_I, and the R_III points whose MRR path stays outside the
    defender's disk), a value the attacker can guarantee against any defender; never
    below the unrestricted value.
    """
    for name, flag in (("include_r_iii", include_r_iii), ("safe", safe)):
        if not isinstance(flag, (bool, np.bool_)):
            raise TypeError(f"{name} must be a bool, got {type(flag).__name__}")
    d = _core.solve(game.attacker._core(), game.defender._core(), game.damping, game.target, bool(include_r_iii),
                    bool(safe))
    return _from_core(d)
