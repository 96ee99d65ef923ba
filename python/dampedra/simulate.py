"""Closed-loop simulation of the game under state-feedback strategies (DESIGN 7).

Every step each player's strategy maps the current state to a thrust and a heading,
held constant over the step (zero-order hold). The step is integrated exactly with the
closed-form solution of the damped double integrator, and capture and target arrival
are events located inside the step, not only checked at its ends.

Strategies (for either role, by name or as any callable ``(state) -> (accel, heading)``,
with ``heading`` an angle in radians or a 2-vector):

* ``"optimal"``: re-solve the game each step and play its answer (ADR or MRR; the
  attacker heads for the target as soon as the target is in R_I).
* ``"adr"``: as ``"optimal"`` but ignoring R_III.
* ``"safe"`` (attacker only): re-solve for the attacker's safe value each step and play
  it (terminal points reached along certified-safe paths only).
* ``"intercept"`` (defender only): the paper's case 3 defender, who captures as early as
  possible: it predicts the attacker's path under the attacker's current open-loop plan
  (the solution's heading and thrust) and heads at full thrust for the earliest point of
  that path inside its own isochrone disk; where there is none before the terminal time,
  it plays ``"optimal"``.
* ``"robust"`` (defender only): ``"optimal"``, except while a brief internal tangency
  (three internal tangency times with full thrust) is ahead: then it
  heads for the touching point at T*, where the attacker's disk lies inside its own, and
  turns that tangency into a capture before a jump of T* can take it away (the exploit
  the best-response judge finds against ``"optimal"``).
* ``"pure_pursuit"``: attacker heads straight at the target, defender at the attacker.
* ``"optimal_pursuit"``: both head, at full thrust, toward the point where the
  isochrones first become internally tangent (at ``T*``).
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass
from typing import Any, Callable, Optional, Union

import numpy as np

from . import _core
from ._validate import finite_scalar

__all__ = ["GameState", "SimulationResult", "simulate", "STRATEGY_NAMES", "strategy"]

STRATEGY_NAMES = ("optimal", "adr", "safe", "intercept", "robust", "pure_pursuit", "optimal_pursuit")


@dataclass(frozen=True)
class GameState:
    """What a strategy sees at one step: time, both players' states, the game's constants.

    Attributes
    ----------
    t : float
    attacker_position, attacker_velocity, defender_position, defender_velocity : tuple of float
    attacker_max_accel, defender_max_accel : float
        The thrust bounds ``u_A`` and ``u_D`` (deprecated aliases ``attacker_accel`` and
        ``defender_accel``).
    damping : float
    target : tuple of float
    """

    t: float
    attacker_position: tuple[float, float]
    attacker_velocity: tuple[float, float]
    defender_position: tuple[float, float]
    defender_velocity: tuple[float, float]
    attacker_max_accel: float
    defender_max_accel: float
    damping: float
    target: tuple[float, float]

    @property
    def attacker_accel(self) -> float:
        """Deprecated alias of :attr:`attacker_max_accel` (the bound)."""
        warnings.warn("GameState.attacker_accel is deprecated; use GameState.attacker_max_accel",
                      DeprecationWarning, stacklevel=2)
        return self.attacker_max_accel

    @property
    def defender_accel(self) -> float:
        """Deprecated alias of :attr:`defender_max_accel` (the bound)."""
        warnings.warn("GameState.defender_accel is deprecated; use GameState.defender_max_accel",
                      DeprecationWarning, stacklevel=2)
        return self.defender_max_accel

    def game(self):
        """This state as a :class:`dampedra.Game`."""
        from .game import Game, Player

        return Game(
            Player(self.attacker_position, self.attacker_velocity, self.attacker_max_accel),
            Player(self.defender_position, self.defender_velocity, self.defender_max_accel),
            self.damping,
            self.target,
        )

    def _core_players(self):
        return (
            (self.attacker_position, self.attacker_velocity, self.attacker_max_accel),
            (self.defender_position, self.defender_velocity, self.defender_max_accel),
        )


Strategy = Callable[[GameState], tuple]


class _Solved:
    """One core solve per state and flag, shared by both players' strategies."""

    def __init__(self) -> None:
        self.key: Any = None
        self.value: Optional[dict] = None

    def get(self, s: GameState, include_r_iii: bool, safe: bool = False) -> dict:
        key = (s.t, s.attacker_position, s.attacker_velocity, s.defender_position, s.defender_velocity, include_r_iii,
               safe)
        if key != self.key:
            a, d = s._core_players()
            self.value = _core.solve(a, d, s.damping, s.target, include_r_iii, safe)
            self.key = key
        assert self.value is not None
        return self.value


def _unit(dx: float, dy: float, fallback: tuple[float, float] = (1.0, 0.0)) -> tuple[float, float]:
    n = math.hypot(dx, dy)
    if n > 0.0 and math.isfinite(n):
        return dx / n, dy / n
    return fallback


def strategy(name: str, role: str, cache: Optional[_Solved] = None) -> Strategy:
    """The named strategy for ``role`` (``"attacker"`` or ``"defender"``) as a callable."""
    if role not in ("attacker", "defender"):
        raise ValueError(f"role must be 'attacker' or 'defender', got {role!r}")
    cache = cache or _Solved()
    if name == "safe" and role != "attacker":
        raise ValueError("the 'safe' strategy is the attacker's (its guaranteed value); the defender has none")
    if name in ("optimal", "adr", "safe"):
        r3 = name != "adr"
        safe = name == "safe"

        def solved(s: GameState):
            d = cache.get(s, r3, safe)
            if role == "attacker":
                return d["attacker_accel"], d["attacker_heading"]
            return d["defender_accel"], d["defender_heading"]

        solved.__name__ = f"{name}_{role}"
        return solved
    if name == "robust":
        if role != "defender":
            raise ValueError("the 'robust' strategy is the defender's")
        pursue = strategy("optimal_pursuit", "defender", cache)

        def robust(s: GameState):
            d = cache.get(s, True)
            a, dp = s._core_players()
            tt = _core.tangency_times(a, dp, s.damping, "internal", s.attacker_max_accel)
            if d["outcome"] == 0 and np.isfinite(tt).sum() == 3:
                # a brief internal tangency comes first: the attacker's disk lies inside the
                # defender's at T* and leaves it again; capture there instead of heading
                # for the far terminal point, which a jump of T* would take away
                return pursue(s)
            return d["defender_accel"], d["defender_heading"]

        return robust
    if name == "intercept":
        if role != "defender":
            raise ValueError("the 'intercept' strategy is the defender's")

        def intercept(s: GameState):
            d = cache.get(s, True)
            tf = float(d["terminal_time"])
            ea = d["attacker_heading"]
            ua_ = float(d["attacker_accel"])
            t_hit = _first_inside(s, (ua_ * ea[0], ua_ * ea[1]), tf) if tf > 0 else None
            if t_hit is None:
                return d["defender_accel"], d["defender_heading"]
            _, p1, p2 = _phis(s.damping, t_hit)
            xa = (s.attacker_position[0] + s.attacker_velocity[0] * p1 + ua_ * ea[0] * p2,
                  s.attacker_position[1] + s.attacker_velocity[1] * p1 + ua_ * ea[1] * p2)
            cd = (s.defender_position[0] + s.defender_velocity[0] * p1, s.defender_position[1] + s.defender_velocity[1] * p1)
            return s.defender_max_accel, _unit(xa[0] - cd[0], xa[1] - cd[1], d["defender_heading"])

        return intercept
    if name == "pure_pursuit":
        if role == "attacker":
            def pure_a(s: GameState):
                return s.attacker_max_accel, _unit(s.target[0] - s.attacker_position[0], s.target[1] - s.attacker_position[1])

            return pure_a

        def pure_d(s: GameState):
            return s.defender_max_accel, _unit(
                s.attacker_position[0] - s.defender_position[0], s.attacker_position[1] - s.defender_position[1]
            )

        return pure_d
    if name == "optimal_pursuit":

        def pursuit(s: GameState):
            a, d = s._core_players()
            tt = _core.tangency_times(a, d, s.damping, "internal", s.attacker_max_accel)[0]
            e, p1, _ = _core.kinematics(np.array([tt]), s.damping)
            ca = (s.attacker_position[0] + s.attacker_velocity[0] * p1[0], s.attacker_position[1] + s.attacker_velocity[1] * p1[0])
            cd = (s.defender_position[0] + s.defender_velocity[0] * p1[0], s.defender_position[1] + s.defender_velocity[1] * p1[0])
            # at the internal tangency the touching point lies on the ray from c_D through
            # c_A: both Normal headings toward it are this unit vector
            u = _unit(ca[0] - cd[0], ca[1] - cd[1], _unit(s.attacker_position[0] - s.defender_position[0],
                                                            s.attacker_position[1] - s.defender_position[1]))
            return (s.attacker_max_accel if role == "attacker" else s.defender_max_accel), u

        return pursuit
    raise ValueError(f"unknown strategy {name!r}; expected one of {STRATEGY_NAMES} or a callable")


#: Arrays of a :class:`SimulationResult` (saved and compared bitwise).
SIM_ARRAYS = ("times", "attacker_positions", "attacker_velocities", "defender_positions", "defender_velocities",
              "attacker_controls", "defender_controls")
#: Columns of :meth:`SimulationResult.to_dataframe`.
SIM_COLUMNS = ("t", "attacker_x", "attacker_y", "attacker_vx", "attacker_vy", "defender_x", "defender_y",
               "defender_vx", "defender_vy", "attacker_ux", "attacker_uy", "defender_ux", "defender_uy",
               "separation", "attacker_to_target")


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A simulated game.

    Attributes
    ----------
    times : ndarray (n,)
        Time stamps; the last one is the event time when the game ended by an event.
    attacker_positions, attacker_velocities, defender_positions, defender_velocities : ndarray (n, 2)
    attacker_controls, defender_controls : ndarray (n - 1, 2)
        Acceleration vectors held over each step.
    ending : str
        How the game ended: ``"capture"``, ``"target_reached"`` or ``"timeout"``
        (deprecated alias ``outcome``).
    final_distance : float
        Attacker to target at the end.
    end_time : float
    game : Game or None
        The initial state.
    attacker_strategy, defender_strategy : str
        The strategy names (a callable is recorded as ``"callable:<its __name__>"``).
    dt, capture_radius, target_radius, t_max : float or None
        The simulation's parameters (None when unknown).
    """

    times: np.ndarray
    attacker_positions: np.ndarray
    attacker_velocities: np.ndarray
    defender_positions: np.ndarray
    defender_velocities: np.ndarray
    attacker_controls: np.ndarray
    defender_controls: np.ndarray
    ending: str
    final_distance: float
    end_time: float
    game: Any = None
    attacker_strategy: str = ""
    defender_strategy: str = ""
    dt: Optional[float] = None
    capture_radius: Optional[float] = None
    target_radius: Optional[float] = None
    t_max: Optional[float] = None

    @property
    def outcome(self) -> str:
        """Deprecated alias of :attr:`ending`."""
        warnings.warn("SimulationResult.outcome is deprecated; use SimulationResult.ending", DeprecationWarning,
                      stacklevel=2)
        return self.ending

    @property
    def steps(self) -> int:
        """Number of steps played (``len(times) - 1``)."""
        return int(self.times.shape[0]) - 1

    def __repr__(self) -> str:
        return (f"SimulationResult(ending={self.ending!r}, steps={self.steps}, end_time={self.end_time:.6g}, "
                f"final_distance={self.final_distance:.6g}, strategies=({self.attacker_strategy!r}, "
                f"{self.defender_strategy!r}), dt={self.dt!r})")

    def summary(self) -> str:
        """One line: how the game ended, when, after how many steps, how far from the target."""
        return (f"{self.ending} at t = {self.end_time:.4f} after {self.steps} steps; "
                f"attacker ends {self.final_distance:.4f} from the target")

    def __str__(self) -> str:
        return self.summary()

    def plot(self, ax=None, **kwargs):
        """Both trajectories; see :func:`dampedra.plot.trajectories`."""
        from .plot import trajectories

        return trajectories(self, ax=ax, **kwargs)

    # ------------------------------------------------------------------ persistence

    def _header(self) -> dict[str, Any]:
        from .persist import game_to_dict

        return {
            "ending": self.ending, "final_distance": self.final_distance, "end_time": self.end_time,
            "game": None if self.game is None else game_to_dict(self.game),
            "attacker_strategy": self.attacker_strategy, "defender_strategy": self.defender_strategy,
            "dt": self.dt, "capture_radius": self.capture_radius, "target_radius": self.target_radius,
            "t_max": self.t_max,
        }

    @classmethod
    def _from_parts(cls, head: dict[str, Any], arrays: dict[str, Any]) -> "SimulationResult":
        from .persist import game_from_dict

        try:
            arrs = {k: np.asarray(arrays[k], dtype=np.float64) for k in SIM_ARRAYS}
            for k in SIM_ARRAYS[1:]:
                arrs[k] = arrs[k].reshape(-1, 2)

            def opt(key: str) -> Optional[float]:
                v = head.get(key)
                return None if v is None else float(v)

            return cls(**arrs, ending=str(head["ending"] if "ending" in head else head["outcome"]),
                       final_distance=float(head["final_distance"]), end_time=float(head["end_time"]),
                       game=None if head.get("game") is None else game_from_dict(head["game"]),
                       attacker_strategy=str(head.get("attacker_strategy", "")),
                       defender_strategy=str(head.get("defender_strategy", "")),
                       dt=opt("dt"), capture_radius=opt("capture_radius"), target_radius=opt("target_radius"),
                       t_max=opt("t_max"))
        except KeyError as exc:
            raise ValueError(f"a simulation result needs the entry {exc.args[0]!r}") from None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict (arrays as nested lists); :meth:`from_dict` reads it back
        bitwise."""
        d = self._header()
        d.update({k: getattr(self, k).tolist() for k in SIM_ARRAYS})
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "SimulationResult":
        """The result of a :meth:`to_dict` dict."""
        if not isinstance(d, dict):
            raise TypeError(f"a simulation dict must be a dict, got {type(d).__name__}")
        return cls._from_parts(d, d)

    def save(self, path: Union[str, "os.PathLike[str]"]) -> None:
        """Writes the trajectories, controls, game, strategies and parameters to a
        self-describing ``.npz`` file (read it with :func:`dampedra.load`)."""
        from .persist import write

        write(path, "SimulationResult", self._header(), {k: getattr(self, k) for k in SIM_ARRAYS})

    def to_dataframe(self):
        """One row per time stamp (``pandas`` needed).

        Columns (:data:`SIM_COLUMNS`): ``t``; ``attacker_x, attacker_y, attacker_vx,
        attacker_vy`` and the same for the defender; ``attacker_ux, attacker_uy,
        defender_ux, defender_uy``: the acceleration vectors held from this row's time to
        the next (NaN in the last row, where play stopped); ``separation``: distance
        between the players; ``attacker_to_target``: the attacker's distance to the
        target (NaN when the game is unknown).
        """
        from .persist import require_pandas

        pd = require_pandas("SimulationResult.to_dataframe")
        n = self.times.shape[0]

        def held(c: np.ndarray) -> np.ndarray:
            out = np.full((n, 2), np.nan)
            out[: c.shape[0]] = c
            return out

        ua, ud = held(self.attacker_controls), held(self.defender_controls)
        xa, xd = self.attacker_positions, self.defender_positions
        if self.game is not None:
            to_target = np.hypot(xa[:, 0] - self.game.target[0], xa[:, 1] - self.game.target[1])
        else:
            to_target = np.full(n, np.nan)
        cols = [self.times, xa[:, 0], xa[:, 1], self.attacker_velocities[:, 0], self.attacker_velocities[:, 1],
                xd[:, 0], xd[:, 1], self.defender_velocities[:, 0], self.defender_velocities[:, 1],
                ua[:, 0], ua[:, 1], ud[:, 0], ud[:, 1], np.hypot(xa[:, 0] - xd[:, 0], xa[:, 1] - xd[:, 1]), to_target]
        return pd.DataFrame(dict(zip(SIM_COLUMNS, cols)))


def _strategy_name(s: Any) -> str:
    if isinstance(s, str):
        return s
    return "callable:" + str(getattr(s, "__name__", type(s).__name__))


def _first_inside(s: GameState, ua_vec: tuple, t_end: float, n: int = 256) -> Optional[float]:
    """The first time in (0, t_end) at which the attacker's path under the constant thrust
    vector ``ua_vec`` is inside the defender's isochrone disk (the first entering root of
    ``|x_A(t) - c_D(t)| = u_D phi2(t)``), or None: samples of ``g = |x_A - c_D| - u_D
    phi2`` on a grid denser near 0, the first sign change refined by bisection."""
    ts = t_end * (np.arange(1, n + 1) / n) ** 2
    e, p1, p2 = _core.kinematics(ts, s.damping)
    ax, ay = s.attacker_position[0] - s.defender_position[0], s.attacker_position[1] - s.defender_position[1]
    bx, by = s.attacker_velocity[0] - s.defender_velocity[0], s.attacker_velocity[1] - s.defender_velocity[1]

    def g(p1v, p2v):
        return np.hypot(ax + bx * p1v + ua_vec[0] * p2v, ay + by * p1v + ua_vec[1] * p2v) - s.defender_max_accel * p2v

    gs = g(p1, p2)
    # the last 1 % of the plan is where both arrive at the terminal point anyway
    inside = np.nonzero((gs <= 0.0) & (ts < 0.99 * t_end))[0]
    if inside.size == 0:
        return None
    k = int(inside[0])
    lo, hi = (ts[k - 1] if k > 0 else 0.0), ts[k]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        _, m1, m2 = _phis(s.damping, mid)
        if g(m1, m2) <= 0.0:
            hi = mid
        else:
            lo = mid
    return float(hi)


def _control(out: Any, u_max: float, who: str) -> tuple[float, float]:
    try:
        accel, heading = out
    except (TypeError, ValueError):
        raise TypeError(f"the {who} strategy must return (accel, heading), got {out!r}") from None
    if isinstance(accel, (bool, np.bool_)) or not isinstance(accel, (int, float, np.integer, np.floating)):
        raise TypeError(f"the {who} strategy returned accel {accel!r}; expected a real number")
    accel = float(accel)
    if not (math.isfinite(accel) and accel >= 0.0):
        raise ValueError(f"the {who} strategy returned accel {accel}; expected a finite value >= 0")
    if accel > u_max * (1.0 + 1e-12):
        raise ValueError(f"the {who} strategy returned accel {accel} above its bound {u_max}")
    accel = min(accel, u_max)
    if isinstance(heading, (int, float, np.floating, np.integer)):
        h = float(heading)
        if not math.isfinite(h):
            raise ValueError(f"the {who} strategy returned a non-finite heading {heading!r}")
        ex, ey = math.cos(h), math.sin(h)
    else:
        try:
            hx, hy = (float(v) for v in heading)
        except (TypeError, ValueError):
            raise TypeError(f"the {who} strategy returned heading {heading!r}; expected an angle or a 2-vector") from None
        if not (math.isfinite(hx) and math.isfinite(hy)):
            raise ValueError(f"the {who} strategy returned a non-finite heading {heading!r}")
        ex, ey = _unit(hx, hy, (0.0, 0.0))
    return accel * ex, accel * ey


def _phis(mu: float, t: float) -> tuple[float, float, float]:
    e, p1, p2 = _core.kinematics(np.array([t]), mu)
    return float(e[0]), float(p1[0]), float(p2[0])


def _step_kinematics(mu: float, h: float) -> tuple:
    """``(exp(-mu h), phi1(h), phi2(h), grid)`` of one zero-order-hold step of length h,
    with the step's event sub-grid of 16 pieces ``(taus, phi1s, phi2s)``."""
    e, p1, p2 = _phis(mu, h)
    sub = np.linspace(h / 16, h, 16)
    _, sp1, sp2 = _core.kinematics(sub, mu)
    return e, p1, p2, (sub.tolist(), sp1.tolist(), sp2.tolist())


def _first_event(a: tuple, b: tuple, c: tuple, radius: float, mu: float, dt: float, grid: tuple) -> Optional[float]:
    """First tau in (0, dt] with |a + b phi1(tau) + c phi2(tau)| <= radius, or None.

    The relative position under constant controls is exactly this curve. ``q = |r|^2 -
    radius^2`` is sampled on the step's sub-grid (16 pieces); a sample with ``q <= 0``
    brackets the crossing, and so does a local minimum of the samples whose refined
    minimum (golden section inside its two neighbouring pieces) has ``q <= 0``: a brief
    pass through the disk between two samples is not missed. The crossing is then
    refined by bisection to rounding.
    """

    def q(p1: float, p2: float) -> float:
        x = a[0] + b[0] * p1 + c[0] * p2
        y = a[1] + b[1] * p1 + c[1] * p2
        return x * x + y * y - radius * radius

    def q_at(tau: float) -> float:
        _, m1, m2 = _phis(mu, tau)
        return q(m1, m2)

    def bisect(lo: float, hi: float) -> float:
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if not (lo < mid < hi):
                break
            if q_at(mid) <= 0.0:
                hi = mid
            else:
                lo = mid
        return hi

    taus, p1s, p2s = grid
    ts = [0.0] + list(taus)
    qs = [q(0.0, 0.0)] + [q(p1, p2) for p1, p2 in zip(p1s, p2s)]
    for i in range(1, len(ts)):
        if qs[i] <= 0.0:
            return bisect(ts[i - 1], ts[i])
        if 1 <= i < len(ts) - 1 and qs[i] <= qs[i - 1] and qs[i] <= qs[i + 1]:
            j = _dip(q_at, ts, qs, i)
            if j is not None:
                return bisect(ts[i - 1], j)
    return None


def _dip(q_at: Callable[[float], float], ts: list, qs: list, i: int) -> Optional[float]:
    """A time in (ts[i-1], ts[i+1]) where q <= 0, from a golden-section search for the
    minimum of q there, or None."""
    lo, hi = ts[i - 1], ts[min(i + 1, len(ts) - 1)]
    g = 0.6180339887498949
    c, d = hi - g * (hi - lo), lo + g * (hi - lo)
    fc, fd = q_at(c), q_at(d)
    for _ in range(60):
        if fc <= 0.0:
            return c
        if fd <= 0.0:
            return d
        if hi - lo <= 1e-15 * max(1.0, hi):
            break
        if fc < fd:
            hi, d, fd = d, c, fc
            c = hi - g * (hi - lo)
            fc = q_at(c)
        else:
            lo, c, fc = c, d, fd
            d = lo + g * (hi - lo)
            fd = q_at(d)
    return None


def simulate(
    game,
    attacker: Union[str, Strategy] = "optimal",
    defender: Union[str, Strategy] = "optimal",
    dt: float = 0.0025,
    capture_radius: float = 0.005,
    t_max: float = 20.0,
    target_radius: Optional[float] = None,
) -> SimulationResult:
    """Simulates ``game`` in closed loop.

    Parameters
    ----------
    game : Game
        Initial state.
    attacker, defender : str or callable
        Strategy names (see the module docstring) or callables ``(GameState) ->
        (accel, heading)``.
    dt : float
        Step of the zero-order hold.
    capture_radius : float
        The defender captures when the players are this close.
    t_max : float
        Give up (``"timeout"``) at this time.
    target_radius : float, optional
        The attacker reaches the target when it comes within this distance of it. When
        None (the default) it equals ``capture_radius``; pass ``0`` for arrival at the
        target point itself.
    """
    from .game import Game

    if not isinstance(game, Game):
        raise TypeError(f"game must be a dampedra.Game, got {type(game).__name__}")
    dt = finite_scalar(dt, "dt", positive=True)
    capture_radius = finite_scalar(capture_radius, "capture_radius", nonnegative=True)
    t_max = finite_scalar(t_max, "t_max", positive=True)
    target_radius = capture_radius if target_radius is None else finite_scalar(target_radius, "target_radius", nonnegative=True)
    if t_max / dt > 5e7:
        raise ValueError(f"t_max / dt = {t_max / dt:.3g} steps is too many (at most 5e7)")
    cache = _Solved()
    fa = attacker if callable(attacker) else strategy(attacker, "attacker", cache)
    fd = defender if callable(defender) else strategy(defender, "defender", cache)
    mu = game.damping
    ua, ud = game.attacker.max_accel, game.defender.max_accel
    target = game.target
    xa, va = game.attacker.position, game.attacker.velocity
    xd, vd = game.defender.position, game.defender.velocity
    e_dt, p1_dt, p2_dt, grid = _step_kinematics(mu, dt)

    T, XA, VA, XD, VD, CA, CD = [0.0], [xa], [va], [xd], [vd], [], []
    ending = "timeout"
    t = 0.0
    # already over at t = 0?
    if math.hypot(xa[0] - xd[0], xa[1] - xd[1]) <= capture_radius:
        ending = "capture"
    elif math.hypot(xa[0] - target[0], xa[1] - target[1]) <= target_radius:
        ending = "target_reached"
    nsteps = int(math.ceil(t_max / dt - 1e-9))
    step = 0
    while ending == "timeout" and step < nsteps:
        s = GameState(t, xa, va, xd, vd, ua, ud, mu, target)
        uA = _control(fa(s), ua, "attacker")
        uD = _control(fd(s), ud, "defender")
        h = min(dt, t_max - t)
        e_h, p1_h, p2_h, sgrid = _step_kinematics(mu, h) if h < dt else (e_dt, p1_dt, p2_dt, grid)
        # events inside the step: capture (relative position) and target arrival
        rel = ((xa[0] - xd[0], xa[1] - xd[1]), (va[0] - vd[0], va[1] - vd[1]), (uA[0] - uD[0], uA[1] - uD[1]))
        tc = _first_event(*rel, capture_radius, mu, h, sgrid)
        tg = _first_event((xa[0] - target[0], xa[1] - target[1]), va, uA, target_radius, mu, h, sgrid)
        ev = None
        if tc is not None and (tg is None or tc <= tg):
            ev, ending = tc, "capture"
        elif tg is not None:
            ev, ending = tg, "target_reached"
        if ev is not None:
            e_h, p1_h, p2_h = _phis(mu, ev)
            h = ev
        xa, va = (
            (xa[0] + va[0] * p1_h + uA[0] * p2_h, xa[1] + va[1] * p1_h + uA[1] * p2_h),
            (va[0] * e_h + uA[0] * p1_h, va[1] * e_h + uA[1] * p1_h),
        )
        xd, vd = (
            (xd[0] + vd[0] * p1_h + uD[0] * p2_h, xd[1] + vd[1] * p1_h + uD[1] * p2_h),
            (vd[0] * e_h + uD[0] * p1_h, vd[1] * e_h + uD[1] * p1_h),
        )
        step += 1
        t = step * dt if ev is None and h == dt else t + h
        T.append(t)
        XA.append(xa)
        VA.append(va)
        XD.append(xd)
        VD.append(vd)
        CA.append(uA)
        CD.append(uD)
    return SimulationResult(
        times=np.array(T),
        attacker_positions=np.array(XA),
        attacker_velocities=np.array(VA),
        defender_positions=np.array(XD),
        defender_velocities=np.array(VD),
        attacker_controls=np.array(CA).reshape(-1, 2),
        defender_controls=np.array(CD).reshape(-1, 2),
        ending=ending,
        final_distance=float(math.hypot(xa[0] - target[0], xa[1] - target[1])),
        end_time=float(t),
        game=game,
        attacker_strategy=_strategy_name(attacker),
        defender_strategy=_strategy_name(defender),
        dt=dt,
        capture_radius=capture_radius,
        target_radius=target_radius,
        t_max=t_max,
    )
