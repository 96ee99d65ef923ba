"""Teams: N attackers against M defenders (docs/theory: Teams).

Every attacker-defender pair is one game with the common target, solved exactly by the
core (one parallel call, GIL released); the pairs are combined by an assignment of
defenders to attackers that maximises, in order, the number of attackers kept from the
target (attackers whose assigned defender beats them), then the sum of their values
(``scipy.optimize.linear_sum_assignment``; ``pip install 'dampedra[teams]'``). In closed
loop (:func:`simulate_team`) every step each assigned pair plays its optimal strategies,
unguarded attackers head for the target, captured attackers and their captors leave the
game, and the assignment is recomputed with a hysteresis.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional, Sequence

import numpy as np

from . import _core
from ._validate import InvalidArgumentError, ShapeError, check_steps, finite_scalar, named_error, nonnegative_int, positive_int, same_point_error, vector2
from .persist import Record, register
from .game import Game, Player
from .solve import OUTCOMES, WINNER_CODES, caveat_names

__all__ = [
    "Assignment",
    "Pairwise",
    "TeamBoxSampler",
    "TeamGame",
    "TeamMonteCarloResult",
    "TeamMonteCarloSummary",
    "TeamSimulationResult",
    "assign",
    "monte_carlo_teams",
    "simulate_team",
]


def _lsa():
    try:
        from scipy.optimize import linear_sum_assignment  # noqa: PLC0415
    except ImportError:
        raise ImportError(
            "team assignments need scipy (linear_sum_assignment); install it with pip install 'dampedra[teams]'"
        ) from None
    return linear_sum_assignment


def _rows(players: Sequence[Player]) -> np.ndarray:
    return np.array([[*p.position, *p.velocity, p.max_accel] for p in players], dtype=np.float64).reshape(-1, 5)


@dataclass(frozen=True, eq=False)
class Pairwise(Record):
    """Every pair's game: ``N x M`` arrays, row i the attacker, column j the defender.

    ``value`` (0 where the attacker wins), ``outcome`` (1 attacker wins, 0 defender wins;
    names in :data:`dampedra.solve.OUTCOMES`), ``certified``, ``caveats`` (bit masks),
    ``strategy``, ``terminal_time`` and ``terminal_point`` (``N x M x 2``).
    """

    value: np.ndarray
    outcome: np.ndarray
    certified: np.ndarray
    caveats: np.ndarray
    strategy: np.ndarray
    terminal_time: np.ndarray
    terminal_point: np.ndarray

    @property
    def defender_wins(self) -> np.ndarray:
        return self.outcome == WINNER_CODES["defender"]

    def outcome_names(self) -> np.ndarray:
        return np.array(OUTCOMES, dtype=object)[self.outcome]

    def caveat_names(self, i: int, j: int) -> tuple:
        return caveat_names(self.caveats[i, j])

    def __repr__(self) -> str:
        n, m = self.value.shape
        return f"Pairwise({n} x {m}, defender wins {int(self.defender_wins.sum())} of {n * m} pairs)"

    def summary(self) -> str:
        """The pairs won by the defenders, the certified ones, and each attacker's best
        defender, as text."""
        n, m = self.value.shape
        wins = self.defender_wins
        lines = [f"{n} attackers x {m} defenders: the defender wins {int(wins.sum())} of {n * m} pairs, "
                 f"{int(np.count_nonzero(self.certified))} certified"]
        for i in range(n):
            js = np.nonzero(wins[i])[0]
            best = f"defender {int(js[np.argmax(self.value[i, js])])} (value {float(self.value[i, js].max()):.6g})" \
                if js.size else "no defender wins"
            lines.append(f"attacker {i}: beaten by {js.size} of {m}; best {best}")
        return "\n".join(lines)


@dataclass(frozen=True)
class Assignment(Record):
    """Defenders assigned to attackers (at most one attacker per defender).

    Attributes
    ----------
    defender_to_attacker : dict
        Defender index -> attacker index, or None for an unassigned defender.
    kept_out : tuple of int
        Attackers whose assigned defender beats them (pairwise), ascending.
    through : tuple of int
        The other attackers (unguarded, or guarded by a defender they beat).
    score : tuple
        ``(number kept out, sum of their values)``: the lexicographic objective.
    """

    defender_to_attacker: dict
    kept_out: tuple
    through: tuple
    score: tuple

    def summary(self) -> str:
        """Who guards whom and who gets through, as text."""
        pairs = ", ".join(f"defender {d} -> attacker {a}" for d, a in sorted(self.defender_to_attacker.items())
                          if a is not None) or "none"
        return (f"kept out: {list(self.kept_out)}; through: {list(self.through)}; score {self.score[0]} kept out, "
                f"values {self.score[1]:.6g}; {pairs}")

    @property
    def attacker_to_defender(self) -> dict:
        return {a: d for d, a in self.defender_to_attacker.items() if a is not None}


def assign(value: Any, defender_wins: Any) -> Assignment:
    """The lexicographic assignment of docs/theory: Teams, from pairwise ``value`` and
    ``defender_wins`` (``N x M``): most attackers kept out, then the largest sum of their
    values. Only pairs the defender wins are assigned (a defender whom no attacker it can
    beat is left is unassigned). Ties are broken deterministically (lowest indices first,
    by a tiny index-ordered perturbation far below the values' resolution)."""
    v = np.asarray(value, dtype=np.float64)
    w = np.asarray(defender_wins, dtype=bool)
    if v.ndim != 2 or v.shape != w.shape:
        raise ValueError(f"value and defender_wins must be N x M arrays of one shape, got {v.shape} and {w.shape}")
    n, m = v.shape
    if n == 0 or m == 0:
        return Assignment({j: None for j in range(m)}, (), tuple(range(n)), (0, 0.0))
    if not np.all(np.isfinite(v[w])):
        raise ValueError("value must be finite where the defender wins")
    # lexicographic weights: one kept attacker outweighs any sum of values
    big = 1.0 + 2.0 * float(np.abs(v[w]).sum()) if w.any() else 1.0
    weight = np.where(w, big + v, 0.0)
    # deterministic tie-break: prefer low (attacker, defender) indices, far below rounding
    # of the values (at most 1e-9 of the smallest positive gap that matters)
    weight = weight + np.where(w, -1e-12 * big * (np.arange(n)[:, None] * m + np.arange(m)[None, :]) / (n * m), 0.0)
    rows, cols = _lsa()(weight, maximize=True)
    d2a: dict = {j: None for j in range(m)}
    kept = []
    total = 0.0
    for i, j in zip(rows.tolist(), cols.tolist()):
        if w[i, j]:
            d2a[j] = i
            kept.append(i)
            total += float(v[i, j])
    kept.sort()
    through = tuple(i for i in range(n) if i not in set(kept))
    return Assignment(d2a, tuple(kept), through, (len(kept), total))


class TeamGame:
    """N attackers against M defenders with the common damping and target.

    Every defender must be faster (larger ``max_accel``) than every attacker; the error
    names the first pair that is not.
    """

    def __init__(self, attackers: Sequence[Player], defenders: Sequence[Player], damping: float,
                 target: Any = (0.0, 0.0)):
        attackers, defenders = list(attackers), list(defenders)
        for name, ps in (("attackers", attackers), ("defenders", defenders)):
            if not ps:
                raise named_error(ShapeError(f"{name} must hold at least one Player"), name)
            for k, p in enumerate(ps):
                if not isinstance(p, Player):
                    raise TypeError(f"{name}[{k}] must be a dampedra.Player, got {type(p).__name__}")
        self.damping = finite_scalar(damping, "damping", nonnegative=True)
        self.target = vector2(target, "target")
        for i, a in enumerate(attackers):
            for j, d in enumerate(defenders):
                # every pair is a game: the core's rules (thrust order, ...) and no pair at one point
                try:
                    _core.check_game((a.position, a.velocity, a.max_accel), (d.position, d.velocity, d.max_accel),
                                     self.damping, self.target)
                except _core.InvalidArgumentError as exc:
                    raise named_error(type(exc)(f"defenders[{j}] against attackers[{i}]: {exc}"),
                                 f"defenders[{j}]") from None
                if tuple(a.position) == tuple(d.position):
                    raise named_error(same_point_error(a.position, f" of defenders[{j}] (attackers[{i}])"), f"defenders[{j}]")
        self.attackers = tuple(attackers)
        self.defenders = tuple(defenders)

    def __repr__(self) -> str:
        return f"TeamGame({len(self.attackers)} attackers, {len(self.defenders)} defenders, damping={self.damping})"

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict: the players in the layout of
        :meth:`dampedra.Game.to_dict`, ``mu`` and ``target``."""
        def player(p: Player) -> dict[str, Any]:
            return {"position": list(p.position), "velocity": list(p.velocity), "max_accel": p.max_accel}

        return {"attackers": [player(p) for p in self.attackers], "defenders": [player(p) for p in self.defenders],
                "mu": self.damping, "target": list(self.target)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "TeamGame":
        """The team game of a :meth:`to_dict` dict; errors name the missing key."""
        if not isinstance(d, dict):
            raise TypeError(f"a TeamGame dict must be a dict, got {type(d).__name__}")
        for key in ("attackers", "defenders", "mu"):
            if key not in d:
                raise ValueError(f"a TeamGame needs the entry {key!r}")
        players: dict = {}
        for side in ("attackers", "defenders"):
            if not isinstance(d[side], list):
                raise ValueError(f"a TeamGame's {side!r} must be a list of players, got {type(d[side]).__name__}")
            players[side] = []
            for k, p in enumerate(d[side]):
                where = f"{side}[{k}]"
                if not isinstance(p, dict) or any(key not in p for key in ("position", "velocity", "max_accel")):
                    raise ValueError(f"{where} must be an object with position, velocity and max_accel")
                try:
                    players[side].append(Player(p["position"], p["velocity"], p["max_accel"]))
                except InvalidArgumentError as exc:
                    raise named_error(type(exc)(f"{where}: {exc}"), where) from None
                except (TypeError, ValueError) as exc:
                    raise ValueError(f"{where}: {exc}") from None
        return cls(players["attackers"], players["defenders"], d["mu"], d.get("target", (0.0, 0.0)))

    def game(self, i: int, j: int) -> Game:
        """The two-player game of attacker i against defender j."""
        return Game(self.attackers[i], self.defenders[j], self.damping, self.target)

    def pairwise(self, include_r_iii: bool = True, threads: Optional[int] = None) -> Pairwise:
        """Every pair solved in one parallel core call; entry (i, j) equals
        ``self.game(i, j).solve()`` bitwise."""
        return _pairwise(_rows(self.attackers), _rows(self.defenders), self.damping, self.target, include_r_iii,
                         threads)

    def assign(self, objective: str = "keep_out_then_value") -> Assignment:
        """The defenders' assignment (see :func:`assign`)."""
        if objective != "keep_out_then_value":
            raise ValueError(f"objective must be 'keep_out_then_value', got {objective!r}")
        p = self.pairwise()
        return assign(p.value, p.defender_wins)


def _pairwise(a_rows, d_rows, mu, target, include_r_iii=True, threads=None) -> Pairwise:
    n, m = a_rows.shape[0], d_rows.shape[0]
    o, s, v, p, t, c = _core.solve_pairs(np.ascontiguousarray(a_rows), np.ascontiguousarray(d_rows), mu,
                                         tuple(target), bool(include_r_iii),
                                         positive_int(threads, "threads", allow_none=True) or 0)
    return Pairwise(value=v.reshape(n, m), outcome=o.reshape(n, m), certified=(c == 0).reshape(n, m),
                    caveats=c.reshape(n, m), strategy=s.reshape(n, m), terminal_time=t.reshape(n, m),
                    terminal_point=p.reshape(n, m, 2))


# ------------------------------------------------------------------------------ closed loop


@dataclass(frozen=True)
class AttackerFate(Record):
    """What became of one attacker: ``status`` is ``"captured"`` (by ``captor`` at
    ``time``, ``point``), ``"target_reached"`` or ``"timeout"`` (still out at the end)."""

    status: str
    time: float
    point: tuple
    captor: Optional[int] = None

    def summary(self) -> str:
        """The fate in words."""
        by = f" by defender {self.captor}" if self.captor is not None else ""
        return f"{self.status.replace('_', ' ')}{by} at t = {self.time:.6g}, ({self.point[0]:.6g}, {self.point[1]:.6g})"


@dataclass(frozen=True, eq=False)
class TeamSimulationResult(Record):
    """A simulated team game.

    Attributes
    ----------
    times : ndarray (n,)
    attacker_positions, attacker_velocities : ndarray (n, N, 2)
        After an attacker leaves the game its last state is repeated.
    defender_positions, defender_velocities : ndarray (n, M, 2)
    fates : tuple of AttackerFate
    assignments : list of (time, dict)
        Every assignment in force (defender -> attacker or None), with the time it began.
    switches : ndarray (M,)
        How often each defender changed its attacker.
    team_game : TeamGame
        The game played.
    """

    times: np.ndarray
    attacker_positions: np.ndarray
    attacker_velocities: np.ndarray
    defender_positions: np.ndarray
    defender_velocities: np.ndarray
    fates: tuple[AttackerFate, ...]
    assignments: list
    switches: np.ndarray
    team_game: "TeamGame"

    def __post_init__(self) -> None:
        if not isinstance(self.team_game, TeamGame):
            raise TypeError(f"team_game must be the dampedra.TeamGame played, got {type(self.team_game).__name__}")

    @property
    def kept_out(self) -> int:
        """Attackers that did not reach the target."""
        return sum(f.status != "target_reached" for f in self.fates)

    @property
    def through(self) -> int:
        return sum(f.status == "target_reached" for f in self.fates)

    def summary(self) -> str:
        """One line per attacker: how and when its game ended (and by which defender)."""
        lines = [f"{len(self.fates)} attackers: kept out {self.kept_out}, through {self.through}; "
                 f"{self.times.size - 1} steps to t = {self.times[-1]:.4g}"]
        for i, f in enumerate(self.fates):
            by = f" by defender {f.captor}" if f.captor is not None else ""
            lines.append(f"attacker {i}: {f.status.replace('_', ' ')}{by} at t = {f.time:.4g}")
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (f"TeamSimulationResult({len(self.fates)} attackers: kept out {self.kept_out}, through {self.through}; "
                f"{self.times.size} steps to t = {self.times[-1]:.4g})")

    def plot_pairs(self, resolution: int = 256, extent: Optional[tuple] = None):
        """The team's trajectories over the region map of each pair (one panel per
        attacker, against its initially assigned defender); returns the Figure (see
        :func:`dampedra.plot.teams.team_pairs`)."""
        from .plot.teams import team_pairs

        return team_pairs(self, resolution, extent)

    def animate(self, path, fps: int = 30, duration: Optional[float] = None) -> str:
        """Writes an animation (GIF through Pillow; MP4 with ffmpeg on the PATH) of both
        teams, their trails, the assignment in force and the fates; returns the path
        (see :func:`dampedra.plot.teams.animate_team`)."""
        from .plot.teams import animate_team

        return animate_team(self, path, fps, duration)

    def plot(self, ax=None):
        """Team trajectories with the initial assignment lines (see
        :func:`dampedra.plot.teams.team_trajectories`)."""
        from .plot.teams import team_trajectories

        return team_trajectories(self, ax)


def _team_strategies(value: Any, count: int, role: str, name: str, mu: float, target: Any) -> list:
    """One strategy per player of a side, as the core's team loop takes them: ``value`` is
    a strategy (name, Plan or callable) for all of them or a sequence of ``count``
    strategies. ``None`` marks the default (the pair's optimal strategy, solved in the
    step); a name or a plan is the core's; a Python callable is wrapped to be called from
    the core's loop (:func:`dampedra.simulate.feedback`), its errors naming the player."""
    from .simulate import feedback, strategy_spec

    items = [value] * count if isinstance(value, str) or callable(value) else None
    if items is None:
        if not isinstance(value, Sequence):
            raise TypeError(f"{name} must be a strategy (a name, a Plan or a callable) or a sequence of {count}, "
                            f"got {type(value).__name__}")
        items = list(value)
        if len(items) != count:
            raise ValueError(f"{name} must hold one strategy per {role} ({count}), got {len(items)}")
    out: list = []
    for k, item in enumerate(items):
        who = f"{name}[{k}]" if not (isinstance(value, str) or callable(value)) else name
        try:
            spec = strategy_spec(item, role)  # checks the name for the role, or the type
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"{who}: {exc}") from None
        if spec is None:
            out.append(feedback(item, mu, target, role, f"{role} {k}"))
        else:
            out.append(None if spec == "optimal" else spec)
    return out


def _assign_columns(value: np.ndarray, defender_wins: np.ndarray) -> list:
    """The team loop's assignment rule (:func:`assign`): the attacker row of each defender
    column, or None."""
    a = assign(value, defender_wins)
    return [a.defender_to_attacker[j] for j in range(value.shape[1])]


def simulate_team(team_game: TeamGame, dt: float = 0.0025, capture_radius: float = 0.005, t_max: float = 20.0,
                  target_radius: Optional[float] = None, reassign_every: int = 20,
                  hysteresis: float = 0.05, attacker: Any = "optimal", defender: Any = "optimal") -> TeamSimulationResult:
    """Simulates a team game in closed loop (docs/theory: Teams).

    Each step every assigned defender re-solves its pair and plays the defender's part,
    every guarded attacker plays the attacker's part of its pair against its defender, an
    unassigned defender plays its pair against the nearest attacker still in the game
    (who then plays that pair too, unless it is guarded), and an attacker nobody plays
    against heads straight for the target at full thrust. Each step is one call of the
    core (the pairs solved in parallel, the step and its event search as in
    :func:`dampedra.simulate`). Integration
    is exact (zero-order hold) and captures (any defender within ``capture_radius`` of
    any attacker) and target arrivals are events inside the step; a captured attacker and
    its captor leave the game. Every ``reassign_every`` steps, and at once after an
    event, the assignment is recomputed over the players left; a defender changes its
    attacker only when the new assignment keeps more attackers out, or the same number
    with a sum of values larger by more than ``hysteresis`` (relative), or its pair is
    gone.

    Parameters
    ----------
    team_game : TeamGame
    dt, capture_radius, t_max, target_radius
        As in :func:`dampedra.simulate`.
    reassign_every : int
        Steps between reassignments.
    hysteresis : float
        Relative gain in the sum of values a reassignment needs.
    attacker, defender : str, Plan, callable or sequence of them
        What each player plays in its pair instead of the optimal strategy: one strategy
        for the whole side, or one per player. A strategy is any name of
        :func:`dampedra.simulate` for the role, an open-loop :class:`dampedra.Plan` (its
        time is the team game's) or a callable ``(GameState) -> (accel, heading)``; it
        sees the :class:`dampedra.GameState` of its pair this step (its own state, its
        opponent's, and the team game's damping and target) at the team game's time.
        Pairing and reassignment are the same whatever the strategies; an attacker that
        nobody plays against heads for the target at full thrust whatever its strategy.
        The whole game runs in the core's team loop, which calls the assignment rule
        (:func:`assign`) and any Python callable with the GIL for those calls only. Every
        step it takes each other strategy's control in its pair, solves the optimal
        players' pairs, finds the step's events in its order (captures first on equal
        times, then the lowest indices) and moves everyone. After an event ends a step
        early the game goes on with the clock at the event's time; it stops at the
        horizon ``t_max``. Ctrl-C stops it between two steps.
    """
    if not isinstance(team_game, TeamGame):
        raise TypeError(f"team_game must be a dampedra.TeamGame, got {type(team_game).__name__}")
    dt = finite_scalar(dt, "dt", positive=True)
    capture_radius = finite_scalar(capture_radius, "capture_radius", nonnegative=True)
    t_max = finite_scalar(t_max, "t_max", positive=True)
    target_radius = capture_radius if target_radius is None else finite_scalar(target_radius, "target_radius",
                                                                                 nonnegative=True)
    hysteresis = finite_scalar(hysteresis, "hysteresis", nonnegative=True)
    # any count past the horizon's steps means never (the core counts in 64 bits)
    reassign_every = min(positive_int(reassign_every, "reassign_every"), 2**62)
    check_steps(t_max, dt)
    tg = team_game
    mu, target = tg.damping, tg.target
    strat_a = _team_strategies(attacker, len(tg.attackers), "attacker", "attacker", mu, target)
    strat_d = _team_strategies(defender, len(tg.defenders), "defender", "defender", mu, target)
    # the whole game in the core's loop; the assignment and Python strategies are called
    # from it (with the GIL for those calls only)
    T, SA, SD, fates, changes, switches = _core.play_team(
        _rows(tg.attackers), _rows(tg.defenders), mu, (float(target[0]), float(target[1])), strat_a, strat_d, dt,
        capture_radius, target_radius, t_max, reassign_every, hysteresis, _assign_columns)
    kinds = {"capture": "captured", "target_reached": "target_reached", "timeout": "timeout"}
    return TeamSimulationResult(
        times=T, attacker_positions=SA[:, :, 0:2], attacker_velocities=SA[:, :, 2:4],
        defender_positions=SD[:, :, 0:2], defender_velocities=SD[:, :, 2:4],
        fates=tuple(AttackerFate(kinds[_core.ENDING_NAMES[k]], t, pos, captor) for k, t, pos, captor in fates),
        assignments=[(t, dict(m)) for t, m in changes], switches=switches.astype(np.int64), team_game=tg)


# ------------------------------------------------------------------------------ Monte Carlo

#: Configurations per independently seeded block of samples.
TEAM_BLOCK = 1 << 10


@dataclass(frozen=True)
class TeamBoxSampler:
    """Uniform team configurations: every player's position in ``position`` (a box
    ``((xmin, xmax), (ymin, ymax))``) and velocity in ``velocity``. Called as
    ``(rng, n, n_attackers, n_defenders) -> (attackers (n, N, 4), defenders (n, M, 4))``."""

    position: tuple = ((-2.0, 2.0), (-2.0, 2.0))
    velocity: tuple = ((-1.0, 1.0), (-1.0, 1.0))

    def __call__(self, rng: np.random.Generator, n: int, n_attackers: int, n_defenders: int):
        def draw(k):
            out = np.empty((n, k, 4))
            for c, box in ((0, self.position[0]), (1, self.position[1]), (2, self.velocity[0]), (3, self.velocity[1])):
                out[:, :, c] = rng.uniform(box[0], box[1], (n, k))
            return out

        return draw(n_attackers), draw(n_defenders)


@dataclass(frozen=True, eq=False)
class TeamMonteCarloResult(Record):
    """Per configuration: attackers kept out and through (pairwise assignment), and the
    sum of the kept attackers' values; the sampled states and the run's settings."""

    kept_out: np.ndarray
    through: np.ndarray
    value_sum: np.ndarray
    attackers: np.ndarray
    defenders: np.ndarray
    settings: dict = field(default_factory=dict)
    elapsed: float = 0.0

    def statistics(self) -> dict:
        """The configurations counted by attackers through: ``n``, ``mean_through``,
        ``all_kept_out`` (the share with none through) and ``through_distribution``."""
        n_att = self.attackers.shape[1]
        return _team_summary(np.bincount(self.through, minlength=n_att + 1))

    def __repr__(self) -> str:
        return (f"TeamMonteCarloResult({self.through.size:,} configurations of {self.attackers.shape[1]} attackers "
                f"and {self.defenders.shape[1]} defenders: mean through {float(np.mean(self.through)):.3f})")

    def summary(self) -> str:
        """The line of :meth:`statistics`, as text."""
        return _format_team_summary(self.statistics())


def _format_team_summary(s: dict) -> str:
    return (f"{s['n']:,} configurations: mean attackers through {s['mean_through']:.3f}; every attacker kept "
            f"out in {s['all_kept_out']:.1%}; distribution of attackers through {s['through_distribution']}")


def _team_summary(counts: np.ndarray) -> dict:
    """The summary of configurations counted by attackers through (``counts[k]``: the
    configurations with ``k`` through)."""
    n = int(counts.sum())
    k = np.arange(counts.size)
    return dict(n=n, mean_through=float((k * counts).sum() / n) if n else float("nan"),
                all_kept_out=float(counts[0] / n) if n else float("nan"),
                through_distribution={int(i): int(c) for i, c in enumerate(counts)})


@dataclass(frozen=True, eq=False)
class TeamMonteCarloSummary(Record):
    """A team Monte Carlo run kept as counts only (``summary_only=True``): how many
    configurations let ``k`` attackers through, for every ``k``; memory bounded whatever
    the number of configurations. :meth:`statistics` is :meth:`TeamMonteCarloResult.statistics`
    of the same run."""

    counts: np.ndarray
    settings: dict = field(default_factory=dict)
    elapsed: float = 0.0

    def statistics(self) -> dict:
        """The dict of :meth:`TeamMonteCarloResult.statistics`."""
        return _team_summary(self.counts)

    def summary(self) -> str:
        """The line of :meth:`statistics`, as text."""
        return _format_team_summary(self.statistics())

    def __repr__(self) -> str:
        s = self.statistics()
        return f"TeamMonteCarloSummary({s['n']:,} configurations: mean through {s['mean_through']:.3f})"


def _team_chunk(sampler, seed, start, stop, na, nd, ua, ud, mu, target):
    b0, b1 = start // TEAM_BLOCK, (stop - 1) // TEAM_BLOCK
    As, Ds = [], []
    for b in range(b0, b1 + 1):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(b,)))
        a, d = sampler(rng, TEAM_BLOCK, na, nd)
        lo, hi = max(start, b * TEAM_BLOCK) - b * TEAM_BLOCK, min(stop, (b + 1) * TEAM_BLOCK) - b * TEAM_BLOCK
        As.append(np.asarray(a, float)[lo:hi])
        Ds.append(np.asarray(d, float)[lo:hi])
    a, d = np.concatenate(As), np.concatenate(Ds)
    k = a.shape[0]
    states = np.concatenate([np.repeat(a, nd, axis=1), np.tile(d, (1, na, 1))], axis=2).reshape(-1, 8)
    if not np.all(np.isfinite(states)):
        raise ValueError("the sampler returned NaN or infinite values")
    o, _, v, _, _, _ = _core.solve_batch(np.ascontiguousarray(states), ua, ud, mu, tuple(target), True, 0)
    o, v = o.reshape(k, na, nd), v.reshape(k, na, nd)
    kept = np.empty(k, dtype=np.int64)
    vs = np.empty(k)
    for c in range(k):
        r = assign(v[c], o[c] == 0)
        kept[c], vs[c] = r.score
    return a, d, kept, vs


TEAM_RUN_COLUMNS = ("row", "attackers", "defenders", "kept_out", "value_sum")


def _team_part_to_table(part: tuple, a: int, b: int):
    import pyarrow as pa

    att, dfn, kept, vs = part
    lists = {name: pa.FixedSizeListArray.from_arrays(np.ascontiguousarray(arr.reshape(-1)), arr.shape[1] * 4)
             for name, arr in (("attackers", att), ("defenders", dfn))}
    return pa.table({"row": np.arange(a, b, dtype=np.int64), "attackers": lists["attackers"],
                     "defenders": lists["defenders"], "kept_out": kept.astype(np.int64), "value_sum": vs})


def _team_table_to_part(table) -> tuple:
    k = table.num_rows
    att = table.column("attackers").combine_chunks().flatten().to_numpy().reshape(k, -1, 4)
    dfn = table.column("defenders").combine_chunks().flatten().to_numpy().reshape(k, -1, 4)
    return (att.astype(np.float64), dfn.astype(np.float64), table.column("kept_out").to_numpy().astype(np.int64),
            table.column("value_sum").to_numpy().astype(np.float64))


def _team_chunk_ab(a, b, sampler, seed, na, nd, ua, ud, mu, target):
    return _team_chunk(sampler, seed, a, b, na, nd, ua, ud, mu, target)


def monte_carlo_teams(n: int, n_attackers: int, n_defenders: int, sampler: Optional[Callable] = None,
                      attacker_accel: float = 1.0, defender_accel: float = 2.0, damping: float = 1.0,
                      target: Any = (0.0, 0.0), seed: int = 0, chunk_size: int = 4 * TEAM_BLOCK, client: Any = None,
                      progress: bool = True, *, out: Any = None, resume: bool = True,
                      retries: int = 2, summary_only: bool = False) -> Any:
    """How many attackers get through, over ``n`` random team configurations (pairwise
    games and the assignment, no simulation), locally or on a Dask ``client``.

    Reproducible like :func:`dampedra.monte_carlo`: configurations are drawn in blocks of
    :data:`TEAM_BLOCK`, block ``b`` from ``SeedSequence(seed, spawn_key=(b,))``, so the
    result depends on the seed only, never on ``chunk_size`` or the workers.

    With ``out`` (a run directory, as in :func:`dampedra.monte_carlo`), each chunk is
    written as Parquet when finished and a later call with the same directory resumes,
    bitwise; Dask tasks are retried ``retries`` times and a lost worker's chunks are
    computed elsewhere. :func:`dampedra.load_run` reads the directory back. With
    ``summary_only`` only the counts by attackers through are kept
    (:class:`TeamMonteCarloSummary`), so memory stays bounded whatever ``n``.
    """
    for name, val in (("n", n), ("n_attackers", n_attackers), ("n_defenders", n_defenders),
                      ("chunk_size", chunk_size)):
        positive_int(val, name)
    nonnegative_int(seed, "seed")
    retries = nonnegative_int(retries, "retries")
    from .montecarlo import check_game_constants, sampler_to_dict

    ua, ud, mu, tgt = check_game_constants(attacker_accel, defender_accel, damping, target)
    sampler = sampler or TeamBoxSampler()
    _lsa()
    from .runstore import RunStore, chunk_bounds, run_chunks

    settings = dict(n_attackers=n_attackers, n_defenders=n_defenders, attacker_accel=ua, defender_accel=ud,
                    damping=mu, target=tgt, seed=int(seed))
    bounds = chunk_bounds(n, chunk_size)
    store = None
    if out is not None:
        smp = sampler_to_dict(sampler)
        smp.pop("repr", None)
        store = RunStore(out, "TeamMonteCarloResult", dict(settings, target=list(tgt), seed=str(int(seed)),
                                                           sampler=smp), bounds, resume=bool(resume))
    parts: list = [None] * len(bounds)
    counts = np.zeros(n_attackers + 1, dtype=np.int64)

    def on_part(k: int, part: tuple) -> None:
        if summary_only:
            counts[:] += np.bincount(n_attackers - part[2], minlength=n_attackers + 1)
        else:
            parts[k] = part

    t0 = time.perf_counter()
    failed = run_chunks(bounds, _team_chunk_ab, (sampler, int(seed), n_attackers, n_defenders, ua, ud, mu, tgt),
                        on_part, store=store, to_table=_team_part_to_table, from_table=_team_table_to_part,
                        client=client, progress=progress, desc="team monte carlo", unit="config", retries=retries,
                        key=f"dampedra-team-mc-{seed}-{n}", stop_on_error=True)
    if failed:
        lines = [f"chunk {i} (configurations {r[0]}:{r[1]}): {msg}" for i, (r, msg) in sorted(failed.items())]
        raise RuntimeError(f"{len(failed)} of {len(bounds)} chunks failed"
                           + (f"; the others are in {out} (call again to compute the failed ones)" if out else "")
                           + ":\n" + "\n".join(lines))
    if summary_only:
        return TeamMonteCarloSummary(counts, settings, time.perf_counter() - t0)
    return _team_result(parts, n_attackers, settings, time.perf_counter() - t0)


def _team_result(parts: list, n_attackers: int, settings: dict, elapsed: float) -> TeamMonteCarloResult:
    att = np.concatenate([p[0] for p in parts])
    dfn = np.concatenate([p[1] for p in parts])
    kept = np.concatenate([p[2] for p in parts])
    vs = np.concatenate([p[3] for p in parts])
    return TeamMonteCarloResult(kept_out=kept, through=n_attackers - kept, value_sum=vs, attackers=att, defenders=dfn,
                                settings=settings, elapsed=elapsed)


def _team_run_result(run: Any, partial: bool = False) -> TeamMonteCarloResult:
    """The :class:`TeamMonteCarloResult` of a team run directory. A run with missing
    chunks is refused unless ``partial``: the result then holds the finished chunks'
    configurations only, in row order, and ``settings["rows"]`` lists their row ranges
    ``[start, stop)`` (a team result has no placeholder for an unsolved configuration)."""
    from .runstore import RunDirectoryError

    if run.missing and not partial:
        raise RunDirectoryError(f"{run.path}: {len(run.missing)} of {len(run.bounds)} chunks are missing (resume "
                                "the run, or pass partial=True)", "chunk")
    st = dict(run.settings)
    settings = dict(n_attackers=int(st["n_attackers"]), n_defenders=int(st["n_defenders"]),
                    attacker_accel=float(st["attacker_accel"]), defender_accel=float(st["defender_accel"]),
                    damping=float(st["damping"]), target=(float(st["target"][0]), float(st["target"][1])),
                    seed=int(str(st["seed"])))
    done = sorted(run.finished)
    if run.missing:
        rows: list = []
        for i in done:
            a, b = (int(v) for v in run.bounds[i])
            if rows and rows[-1][1] == a:
                rows[-1][1] = b
            else:
                rows.append([a, b])
        settings["rows"] = rows
    na, nd = int(st["n_attackers"]), int(st["n_defenders"])
    parts = [_team_table_to_part(run._read(i)) for i in done] or [
        (np.empty((0, na, 4)), np.empty((0, nd, 4)), np.empty(0, np.int64), np.empty(0))]
    return _team_result(parts, na, settings, 0.0)


def _register() -> None:
    from .runstore import RUN_RESULTS

    RUN_RESULTS["TeamMonteCarloResult"] = _team_run_result


_register()


register(TeamGame)
