"""Solving a game state (docs/theory: Feasible terminal points): who wins, where, how, and the Theorem 4 check.

The heavy geometry (tracing L and the defender's B_II in closed form, refining the
nearest points, the region labels around them) runs in the Rust core; this module
names the answer.
"""

from __future__ import annotations

from dataclasses import dataclass
import os
from typing import TYPE_CHECKING, Any, Optional, Union

import numpy as np

from . import _core
from .persist import Record, register

if TYPE_CHECKING:  # pragma: no cover
    from .game import Game

__all__ = ["Alternative", "CAVEATS", "Guarantees", "Solution", "caveat_names", "guarantees", "solve", "OUTCOMES", "STRATEGIES", "WINNERS",
           "WINNER_CODES"]

# The names of the core's codes come from the core (its `#[repr(u8)]` enums), indexed by
# code: this module writes none of them down again.
#: Values of :attr:`Solution.winner`, indexed by the core's outcome code (the entries of
#: the ``outcome`` arrays of batch results).
WINNERS: tuple[str, ...] = tuple(_core.WINNER_NAMES)
#: The same outcomes as ``"<winner>_wins"``, indexed by the same codes.
OUTCOMES: tuple[str, ...] = tuple(f"{w}_wins" for w in WINNERS)
#: The code of each winner (``WINNERS[WINNER_CODES[w]] == w``).
WINNER_CODES: dict[str, int] = {w: code for code, w in enumerate(WINNERS)}
#: Values of :attr:`Solution.strategy`, indexed by the core's strategy code.
STRATEGIES: tuple[str, ...] = tuple(_core.SOLUTION_STRATEGY_NAMES)
#: Caveat names of the certificate, in their fixed order: bit ``i`` of a caveat mask
#: (``solve_batch``'s ``caveats``) stands for ``CAVEATS[i]``.
CAVEATS: tuple[str, ...] = tuple(_core.CAVEAT_NAMES)

#: What each caveat means, in plain words (used by ``Solution.__str__`` and the CLI).
CAVEAT_TEXT = {
    "mixed_index_pair": "the index pair mixes an entering and a leaving reaching time, or "
    "the Theorem 4 residual is not zero: Theorem 4 does not vouch for the headings as a "
    "saddle point of the Hamiltonian",
    "terminal_point_in_r_ii": "the terminal point lies on R_II: the defender may capture "
    "the attacker before the terminal time (the paper's open problem 2)",
    "target_in_r_ii": "the target lies in R_II: the attacker's path to it is not "
    "certified safe",
    "tie": "another terminal point is within 1e-6 (relative) of the value: closed-loop "
    "play may switch between them (the paper's open problem 3)",
    "near_t_star_jump": "a pair of internal tangencies is about to appear or vanish "
    "(within 5% of the attacker's thrust): T* and the value can jump along play",
    "unresolved_event": "the event search along a curve near the answer did not resolve "
    "every event within its budget: feasibility there is not proven",
}


#: Said beside ``mixed_index_pair`` on an MRR solution, which always carries it (docs/theory:
#: The certificate and its caveats): so that "not certified" is not read as a failure.
MRR_NOTE = ("for an MRR solution such as the paper's case 2 this is expected, not a failure: the paper argues "
            "for MRR solutions by another route, the vanishing of the attacker's co-state, which the package "
            "does not check")


def caveat_text(solution: "Solution", name: str) -> str:
    """What the caveat ``name`` of ``solution`` means, in plain words: :data:`CAVEAT_TEXT`,
    with :data:`MRR_NOTE` beside ``mixed_index_pair`` on an MRR solution."""
    text = CAVEAT_TEXT.get(name, name)
    if name == "mixed_index_pair" and solution.strategy == "MRR":
        text = f"{text} ({MRR_NOTE})"
    return text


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
    winner : str
        ``"attacker"`` or ``"defender"``. The attacker wins when the target is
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
    attacker_thrust, defender_thrust : float
        The thrusts played (``u_A``, or ``u_hat`` for MRR; ``u_D``), not the bounds
        (those are ``game.attacker.max_accel`` and ``game.defender.max_accel``).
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
        ``terminal_point_in_r_ii``, ``target_in_r_ii``, ``tie``, ``near_t_star_jump``,
        ``unresolved_event``.
    alternatives : tuple of Alternative
        Other terminal points within 1e-6 (relative) of the value (a tie).
    safe : bool
        Computed as the attacker's safe value (``solve(safe=True)``): the terminal point
        is reached along a path certified to stay outside the defender's reachable disk,
        so no defender strategy can capture the attacker before it arrives.
    include_r_iii : bool
        Whether R_III was part of the attacker's winning region (``False``: the paper's
        ADR-only answer).
    game : Game or None
        The game state that was solved (None for a solution built by hand).
    """

    winner: str
    strategy: str
    terminal_point: tuple[float, float]
    value: float
    terminal_time: float
    attacker_heading: tuple[float, float]
    defender_heading: tuple[float, float]
    attacker_thrust: float
    defender_thrust: float
    index_pair: tuple[int, int]
    in_r_ii: bool
    hamiltonian: float
    caveats: tuple[str, ...] = ()
    alternatives: tuple[Alternative, ...] = ()
    safe: bool = False
    include_r_iii: bool = True
    game: Optional["Game"] = None

    @property
    def attacker_wins(self) -> bool:
        """``winner == "attacker"``."""
        return self.winner == "attacker"

    def __repr__(self) -> str:
        x, y = self.terminal_point
        return (f"Solution(winner={self.winner!r}, strategy={self.strategy!r}, value={self.value:.6g}, "
                f"terminal_point=({x:.6g}, {y:.6g}), terminal_time={self.terminal_time:.6g}, "
                f"certified={self.certified}{', safe=True' if self.safe else ''})")

    def summary(self) -> str:
        """A few lines in plain words: who wins and how, the value and terminal point, and
        whether the paper's theory vouches for the answer (each caveat explained)."""
        x, y = self.terminal_point
        head = (f"{self.winner} wins by {self.strategy}" if self.winner == "attacker"
                else f"defender wins; the attacker plays {self.strategy}")
        lines = [f"{head}: value {self.value:.6g} at ({x:.6g}, {y:.6g}), t = {self.terminal_time:.6g}"
                 + (" (safe value)" if self.safe else "")]
        if self.certified:
            lines.append("certified: the paper's theory vouches for this answer")
        else:
            lines += [f"not certified: {name}: {caveat_text(self, name)}" for name in self.caveats]
        return "\n".join(lines)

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
            lines += [f"  - {c}: {caveat_text(self, c)}" for c in self.caveats]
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
        """Plain JSON-ready dict; :meth:`from_dict` reads it back (exact round trip).

        Keys: the attributes above (tuples as lists, a NaN ``hamiltonian`` as None),
        ``certified``, and ``game`` in the state-file layout (see
        :meth:`dampedra.Game.to_dict`), None when unknown.
        """
        d: dict[str, Any] = {
            "winner": self.winner,
            "strategy": self.strategy,
            "terminal_point": list(self.terminal_point),
            "value": self.value,
            "terminal_time": self.terminal_time,
            "attacker_heading": list(self.attacker_heading),
            "defender_heading": list(self.defender_heading),
            "attacker_thrust": self.attacker_thrust,
            "defender_thrust": self.defender_thrust,
            "index_pair": list(self.index_pair),
            "in_r_ii": self.in_r_ii,
            "hamiltonian": None if self.hamiltonian != self.hamiltonian else self.hamiltonian,
            "caveats": list(self.caveats),
            "certified": self.certified,
            "alternatives": [
                {
                    "terminal_point": list(a.terminal_point),
                    "value": a.value,
                    "terminal_time": a.terminal_time,
                    "index_pair": list(a.index_pair),
                    "strategy": a.strategy,
                }
                for a in self.alternatives
            ],
            "safe": self.safe,
            "include_r_iii": self.include_r_iii,
            "game": None if self.game is None else self.game.to_dict(),
        }
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "Solution":
        """The solution of a :meth:`to_dict` dict (also the former keys ``outcome``,
        ``attacker_accel`` and ``defender_accel``)."""
        from .game import Game

        if not isinstance(d, dict):
            raise TypeError(f"a solution dict must be a dict, got {type(d).__name__}")
        try:
            if "winner" in d:
                winner = str(d["winner"])
            else:
                winner = str(d["outcome"]).replace("_wins", "")
            if winner not in WINNERS:
                raise ValueError(f"winner must be 'attacker' or 'defender', got {winner!r}")
            ham = d.get("hamiltonian")
            return cls(
                winner=winner,
                strategy=str(d["strategy"]),
                terminal_point=(float(d["terminal_point"][0]), float(d["terminal_point"][1])),
                value=float(d["value"]),
                terminal_time=float(d["terminal_time"]),
                attacker_heading=(float(d["attacker_heading"][0]), float(d["attacker_heading"][1])),
                defender_heading=(float(d["defender_heading"][0]), float(d["defender_heading"][1])),
                attacker_thrust=float(d["attacker_thrust"] if "attacker_thrust" in d else d["attacker_accel"]),
                defender_thrust=float(d["defender_thrust"] if "defender_thrust" in d else d["defender_accel"]),
                index_pair=(int(d["index_pair"][0]), int(d["index_pair"][1])),
                in_r_ii=bool(d["in_r_ii"]),
                hamiltonian=float("nan") if ham is None else float(ham),
                caveats=tuple(str(c) for c in d.get("caveats", ())),
                alternatives=tuple(
                    Alternative(
                        terminal_point=(float(a["terminal_point"][0]), float(a["terminal_point"][1])),
                        value=float(a["value"]),
                        terminal_time=float(a["terminal_time"]),
                        index_pair=(int(a["index_pair"][0]), int(a["index_pair"][1])),
                        strategy=str(a["strategy"]),
                    )
                    for a in d.get("alternatives", ())
                ),
                safe=bool(d.get("safe", False)),
                include_r_iii=bool(d.get("include_r_iii", True)),
                game=None if d.get("game") is None else Game.from_dict(d["game"]),
            )
        except KeyError as exc:
            raise ValueError(f"a solution dict needs the key {exc.args[0]!r}") from None

    def save(self, path: Union[str, "os.PathLike[str]"]) -> None:
        """Writes the solution and its game to a self-describing ``.npz`` file (read it
        with :func:`dampedra.load`)."""
        from .persist import write

        write(path, "Solution", self.to_dict(), {})


def _from_core(r: _core.SolutionRecord, game: Optional["Game"] = None, include_r_iii: bool = True) -> Solution:
    return Solution(
        winner=r.winner,
        strategy=r.strategy,
        terminal_point=r.terminal_point,
        value=r.value,
        terminal_time=r.terminal_time,
        attacker_heading=r.attacker_heading,
        defender_heading=r.defender_heading,
        attacker_thrust=r.attacker_thrust,
        defender_thrust=r.defender_thrust,
        index_pair=r.index_pair,
        in_r_ii=r.in_r_ii,
        hamiltonian=r.hamiltonian,
        caveats=tuple(r.caveats),
        safe=r.safe,
        alternatives=tuple(
            Alternative(
                terminal_point=a.terminal_point,
                value=a.value,
                terminal_time=a.terminal_time,
                index_pair=a.index_pair,
                strategy=a.strategy,
            )
            for a in r.alternatives
        ),
        include_r_iii=include_r_iii,
        game=game,
    )


def solve(game: "Game", include_r_iii: bool = True, safe: bool = False) -> Solution:
    """Solves ``game``; see :class:`Solution` and :meth:`dampedra.Game.solve`.

    With ``include_r_iii=False`` the attacker's winning region is the ADR alone (the
    paper's ADR-only answer, e.g. the case 2 contrast). With ``safe=True`` the answer is
    the attacker's safe value: only terminal points reached along certified-safe paths
    (the closure of R_I, and the R_III points whose MRR path stays outside the
    defender's disk); never below the unrestricted value. It is an infimum: the attacker
    can guarantee any distance above it against any defender, but where the restriction
    binds the path to the reported point touches the defender's disk before arrival, so
    the closed-loop ``"safe"`` strategy of :func:`dampedra.simulate` keeps a clearance of
    two capture radii (docs/theory: The safe value).
    """
    for name, flag in (("include_r_iii", include_r_iii), ("safe", safe)):
        if not isinstance(flag, (bool, np.bool_)):
            raise TypeError(f"{name} must be a bool, got {type(flag).__name__}")
    r = _core.solve(game.attacker._core(), game.defender._core(), game.damping, game.target, bool(include_r_iii),
                    bool(safe))
    return _from_core(r, game, bool(include_r_iii))


@dataclass(frozen=True)
class FeasibleRun:
    """A maximal feasible part of one of the solver's traced curves.

    See docs/theory: Events along the curves.

    ``curve`` is ``"L0"`` or ``"L1"`` (the branches of L, as :meth:`dampedra.Game.l_curve`
    numbers them), ``"B_II+"``/``"B_II-"`` (the defender's B_II) or ``"jump0"``/``"jump1"``
    (where ``T*(u_hat)`` jumps); ``t0`` and ``t1`` are its ends in the curve's parameter,
    the time; ``kind`` is ``"ADR"`` (the point bounds the ADR) or ``"MRR"`` (it is in the
    closure of R_III). A run end that is not the end of a traced piece is an event.
    """

    curve: str
    t0: float
    t1: float
    kind: str


def feasible_runs(game: "Game", include_r_iii: bool = True) -> list[FeasibleRun]:
    """The feasible runs of every curve the solver traces, in the order of the curves;
    see :class:`FeasibleRun` and :meth:`dampedra.Game.feasible_runs`."""
    if not isinstance(include_r_iii, (bool, np.bool_)):
        raise TypeError(f"include_r_iii must be a bool, got {type(include_r_iii).__name__}")
    runs, _complete = _core.feasible_runs(game.attacker._core(), game.defender._core(), game.damping, game.target,
                                          bool(include_r_iii))
    return [FeasibleRun(c, float(a), float(b), k) for c, a, b, k in runs]


# ------------------------------------------------------------------------- Isaacs residual

#: The residual's verdicts, indexed by the core's codes (docs/theory: The Isaacs residual).
RESIDUAL_NAMES: tuple = tuple(_core.RESIDUAL_NAMES)

#: Default step of the residual's central differences (the second is half of it),
#: relative to the game's length scale.
RESIDUAL_STEP: float = float(_core.RESIDUAL_STEP)

_VERDICT_TEXT = {
    "zero": "zero within its bound: V satisfies the Isaacs equation here",
    "negative": "negative: the attacker can lower V whatever the defender does, so V is not the value here",
    "positive": "positive: the defender can raise V whatever the attacker does, so V is not the value here",
    "jump": "V jumps or has a kink within the steps: not differentiable here, so no residual",
    "attacker_wins": "the attacker wins: V is not a defender's distance here",
}


@dataclass(frozen=True, eq=False)
class IsaacsResidual(Record):
    """The Isaacs residual of the value V at one state (docs/theory: The Isaacs residual).

    ``H = grad_xA V . vA + grad_xD V . vD - mu (vA . grad_vA V + vD . grad_vD V)
    - u_A |grad_vA V| + u_D |grad_vD V|``, from central differences of the exact solver
    at two steps.

    Attributes
    ----------
    verdict : str
        One of :data:`RESIDUAL_NAMES`: ``"zero"`` (``|H| <= bound``), ``"negative"``,
        ``"positive"``, ``"jump"`` (V not differentiable within the steps: no number) or
        ``"attacker_wins"``.
    value : float
        H at the smaller step (NaN for ``"jump"`` and ``"attacker_wins"``).
    bound : float
        The estimate of H's error: the difference of the two steps' H plus the rounding
        of the solver's values through the differences.
    gradient : numpy.ndarray, shape (8,)
        grad V in the order ``(xA, yA, vxA, vyA, xD, yD, vxD, vyD)``.
    """

    verdict: str
    value: float
    bound: float
    gradient: np.ndarray

    def summary(self) -> str:
        """One line: the verdict in words, with H and its bound where there is a number."""
        text = _VERDICT_TEXT[self.verdict]
        if np.isfinite(self.value):
            return f"Isaacs residual H = {self.value:.3g} (bound {self.bound:.2g}): {text}"
        return f"Isaacs residual: {text}"

    def __repr__(self) -> str:
        return f"IsaacsResidual(verdict={self.verdict!r}, value={self.value:.3g}, bound={self.bound:.2g})"


def isaacs_residual(game: "Game", include_r_iii: bool = True, step: float = RESIDUAL_STEP) -> IsaacsResidual:
    """The Isaacs residual of V at the game's state; see :class:`IsaacsResidual` and
    :meth:`dampedra.Game.isaacs_residual`. ``step`` is the larger of the two relative
    steps of the central differences (33 solves in all)."""
    from ._validate import finite_scalar

    if not isinstance(include_r_iii, (bool, np.bool_)):
        raise TypeError(f"include_r_iii must be a bool, got {type(include_r_iii).__name__}")
    h = finite_scalar(step, "step", positive=True)
    a, d = game.attacker, game.defender
    row = np.array([[*a.position, *a.velocity, *d.position, *d.velocity]], dtype=float)
    target = (float(game.target[0]), float(game.target[1]))
    v, r, b, g = _core.isaacs_residual(row, a.max_accel, d.max_accel, game.damping, target, bool(include_r_iii), h, 1)
    return IsaacsResidual(RESIDUAL_NAMES[int(v[0])], float(r[0]), float(b[0]), np.asarray(g[0]))


@dataclass(frozen=True)
class Guarantees(Record):
    """What each side can be held to at one state, as far as the library knows
    (:meth:`dampedra.Game.guarantees`;
    docs/theory: For which states the library vouches for V).

    Attributes
    ----------
    winner : str
        Who wins by the paper's value V.
    value : float
        V, the distance from the terminal point to the target (0 where the attacker wins).
    certified : bool
        Whether the paper's theory vouches for V's answer (no caveat).
    residual : str
        The Isaacs residual's verdict (:data:`RESIDUAL_NAMES`).
    safe_value : float
        The attacker's guarantee: against any defender it can end within any distance
        above it of the target (0: it reaches the target along a certified-safe path).
    safe_certified : bool
        Whether the theory vouches for the safe answer.
    checks_pass : bool
        Whether V passes every check the library makes at this state: certified, and the
        attacker wins or the Isaacs residual is zero within its bound. These checks are
        local: a play from here can still cross a jump of T* where V fails (the judge's
        exploit of the paper's case 1 does); whether a defender holds V along the whole
        play is the judge's question (:func:`dampedra.exploitability`).
    """

    winner: str
    value: float
    certified: bool
    residual: str
    safe_value: float
    safe_certified: bool
    checks_pass: bool

    def summary(self) -> str:
        """The guarantees in words, one per line."""
        v = f"V = {self.value:.6g} ({self.winner} wins, {'certified' if self.certified else 'not certified'}; " \
            f"Isaacs residual {self.residual.replace('_', ' ')})"
        lines = [v + (": V passes every check the library makes here" if self.checks_pass
                      else ": V fails a check of the library here")]
        if self.safe_value == 0.0:
            lines.append("the attacker can guarantee reaching the target (a certified-safe path)"
                         if self.safe_certified else "the attacker's safe path to the target is not certified")
        else:
            lines.append(f"the attacker can guarantee ending within any distance above {self.safe_value:.6g} of the "
                         f"target, against any defender (the safe value{'' if self.safe_certified else ', not certified'})")
        if self.winner == "defender":
            lines.append("no defender guarantee is computed (the checks are local: a play can cross a jump of T* "
                         "where V fails); judge a defender with dampedra.exploitability")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (f"Guarantees(V={self.value:.4g}, {self.winner} wins, checks_pass={self.checks_pass}, "
                f"safe_value={self.safe_value:.4g})")


def guarantees(game: "Game") -> Guarantees:
    """What each side can be held to at the game's state; see :class:`Guarantees` and
    :meth:`dampedra.Game.guarantees` (three answers of the core: the solve, the safe solve
    and the Isaacs residual)."""
    s = solve(game)
    safe = solve(game, safe=True)
    r = isaacs_residual(game)
    checks = s.certified and (s.winner == "attacker" or r.verdict == "zero")
    return Guarantees(winner=s.winner, value=float(s.value), certified=bool(s.certified), residual=r.verdict,
                      safe_value=float(safe.value), safe_certified=bool(safe.certified), checks_pass=bool(checks))


register(Solution)
