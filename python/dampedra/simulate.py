"""Closed-loop simulation of the game under state-feedback strategies (docs/theory: Closed-loop simulation).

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
  it (terminal points reached along certified-safe paths only), with a margin: its paths
  keep a clearance of two capture radii from the defender's disk until the last
  ``max(5 dt, 0.05)`` before arrival. The safe value is an infimum: where the restriction
  binds, its path touches the defender's disk before arrival, and a defender heading for
  that point would capture an attacker riding it with any positive capture radius.
* ``"safe_path"`` (attacker only): solve as ``"safe"`` and hold that Normal path's thrust
  and heading until its planned arrival, then solve again from there. The safe value's
  guarantee belongs to this open-loop path: re-planning it every step (``"safe"``) lets a
  defender keep moving the safe terminal point away and hold the attacker off until the
  time limit (docs/theory: The safe value).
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
from dataclasses import dataclass
from typing import Any, Callable, Optional, Union, cast

import numpy as np

from . import _core
from ._validate import check_steps, finite_scalar
from .persist import register

__all__ = ["GameState", "SimulationResult", "simulate", "STRATEGY_NAMES", "ROLE_STRATEGIES", "strategy"]

STRATEGY_NAMES: tuple[str, ...] = tuple(_core.STRATEGY_NAMES)
#: The strategy names each role may play (the core's table).
ROLE_STRATEGIES: dict = {"attacker": tuple(_core.ATTACKER_STRATEGY_NAMES),
                         "defender": tuple(_core.DEFENDER_STRATEGY_NAMES)}
#: Endings of a simulated game, by the core's code.
ENDINGS: tuple[str, ...] = tuple(_core.ENDING_NAMES)


@dataclass(frozen=True)
class GameState:
    """What a strategy sees at one step: time, both players' states, the game's constants.

    Attributes
    ----------
    t : float
    attacker_position, attacker_velocity, defender_position, defender_velocity : tuple of float
    attacker_max_accel, defender_max_accel : float
        The thrust bounds ``u_A`` and ``u_D``.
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


def _unit(dx: float, dy: float, fallback: tuple[float, float] = (1.0, 0.0)) -> tuple[float, float]:
    n = math.hypot(dx, dy)
    if n > 0.0 and math.isfinite(n):
        return dx / n, dy / n
    return fallback


def strategy(name: str, role: str, cache: Any = None, *, dt: float = 0.0, capture_radius: float = 0.0) -> Strategy:
    """The named strategy for ``role`` (``"attacker"`` or ``"defender"``) as a callable
    ``(GameState) -> (accel, heading)``.

    The strategies live in the Rust core (one implementation for both paths of
    :func:`simulate`); the callable evaluates the core's control for the state it is
    given. :func:`simulate` recognises these callables and runs the whole game in the
    core. ``cache`` is accepted for compatibility and unused. ``dt`` and
    ``capture_radius`` are the simulation's: the ``"safe"`` strategy keeps a clearance of
    two capture radii from the defender's disk (see the module docstring); with the
    default 0 it plays the safe value's own path. The ``"safe_path"`` callable holds the
    control of a solve until that solve's planned arrival, while the time it is given
    increases or the state repeats (a call at an earlier time, or at the same time in
    another state, starts a new game): it plays one game at a time, so give each game,
    and each thread, a callable of its own.
    """
    if role not in ("attacker", "defender"):
        raise ValueError(f"role must be 'attacker' or 'defender', got {role!r}")
    if not isinstance(name, str) or name not in STRATEGY_NAMES:
        raise ValueError(f"unknown strategy {name!r}; expected one of {STRATEGY_NAMES} or a callable")
    if name not in ROLE_STRATEGIES[role]:
        other = "defender" if role == "attacker" else "attacker"
        raise ValueError(f"the {name!r} strategy is the {other}'s; the {role} may play {ROLE_STRATEGIES[role]}")

    held: list = []  # safe_path: [the last state it was called with, the control, arrival time]

    def named(s: GameState):
        if held:
            last, u, until = held
            # the same state again (a second call in one step), or a later time before the
            # planned arrival: the commitment holds
            if s == last or last.t < s.t < until:
                held[0] = s
                return math.hypot(*u), u
        a, d = s._core_players()
        ux, uy, to_go = _core.strategy_control(name, role, a, d, s.damping, s.target, s.t, dt, capture_radius)
        if name == "safe_path":
            # commits until the planned arrival, as in the core's loop; a call at a time not
            # later than the last one starts a new game
            held[:] = [s, (ux, uy), s.t + to_go if to_go > 0.0 else s.t]
        return math.hypot(ux, uy), (ux, uy)

    named.__name__ = f"{name}_{role}"
    named._dampedra_name = name  # type: ignore[attr-defined]
    return named


#: Arrays of a :class:`SimulationResult` (saved and compared bitwise).
SIM_ARRAYS = ("times", "attacker_positions", "attacker_velocities", "defender_positions", "defender_velocities",
              "attacker_controls", "defender_controls")
#: Optional arrays of a :class:`SimulationResult`: what the re-solving strategies planned.
SIM_PLANNED = ("terminal_points", "terminal_times")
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
        How the game ended: ``"capture"``, ``"target_reached"`` or ``"timeout"``.
    final_distance : float
        Attacker to target at the end.
    end_time : float
    game : Game or None
        The initial state.
    attacker_strategy, defender_strategy : str
        The strategy names (a callable is recorded as ``"callable:<its __name__>"``).
    dt, capture_radius, target_radius, t_max : float or None
        The simulation's parameters (None when unknown).
    terminal_points : ndarray (n - 1, 2) or None
        The terminal point of the game solved at each step by a re-solving strategy
        (``"optimal"``, ``"adr"``, ``"safe"``, ``"safe_path"`` at the steps where it solves,
        ``"intercept"``, ``"robust"``; the last solve of the step where the players solve
        with different settings, so the defender's against ``"safe"`` or ``"safe_path"``),
        NaN at steps where no strategy solved, and throughout for games played by Python
        callables.
    terminal_times : ndarray (n - 1,) or None
        The remaining time to that terminal point, NaN likewise.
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
    terminal_points: Optional[np.ndarray] = None
    terminal_times: Optional[np.ndarray] = None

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
        from .plot.animation import trajectories

        return trajectories(self, ax=ax, **kwargs)

    def animate(self, path, fps: int = 30, duration: Optional[float] = None, **kwargs) -> str:
        """Writes an animation (GIF through Pillow; MP4 with ffmpeg on the PATH) of both
        players, their isochrones at the current terminal time, the current ADR and its
        boundary and the current terminal point; returns the path. See
        :func:`dampedra.plot.animate_simulation`."""
        from .plot.animation import animate_simulation

        return animate_simulation(self, path, fps, duration, **kwargs)

    # ------------------------------------------------------------------ persistence

    def _header(self) -> dict[str, Any]:
        return {
            "ending": self.ending, "final_distance": self.final_distance, "end_time": self.end_time,
            "game": None if self.game is None else self.game.to_dict(),
            "attacker_strategy": self.attacker_strategy, "defender_strategy": self.defender_strategy,
            "dt": self.dt, "capture_radius": self.capture_radius, "target_radius": self.target_radius,
            "t_max": self.t_max,
        }

    @classmethod
    def _from_parts(cls, head: dict[str, Any], arrays: dict[str, Any]) -> "SimulationResult":
        from .game import Game

        try:
            arrs = {k: np.asarray(arrays[k], dtype=np.float64) for k in SIM_ARRAYS}
            for k in SIM_ARRAYS[1:]:
                arrs[k] = arrs[k].reshape(-1, 2)

            def opt(key: str) -> Optional[float]:
                v = head.get(key)
                return None if v is None else float(v)

            for k in SIM_PLANNED:
                if k in arrays and arrays[k] is not None:
                    arrs[k] = np.asarray(arrays[k], dtype=np.float64)
            if "terminal_points" in arrs:
                arrs["terminal_points"] = arrs["terminal_points"].reshape(-1, 2)
            return cls(**arrs, ending=str(head["ending"] if "ending" in head else head["outcome"]),
                       final_distance=float(head["final_distance"]), end_time=float(head["end_time"]),
                       game=None if head.get("game") is None else Game.from_dict(head["game"]),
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
        d.update({k: getattr(self, k).tolist() for k in SIM_PLANNED if getattr(self, k) is not None})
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

        arrays = {k: getattr(self, k) for k in SIM_ARRAYS}
        arrays.update({k: getattr(self, k) for k in SIM_PLANNED if getattr(self, k) is not None})
        write(path, "SimulationResult", self._header(), arrays)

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
    if isinstance(getattr(s, "_dampedra_name", None), str):
        return s._dampedra_name  # a named strategy as a callable (see strategy)
    return "callable:" + str(getattr(s, "__name__", type(s).__name__))


def control_vector(out: Any, u_max: float, who: str) -> tuple[float, float]:
    """The thrust vector of a strategy's output ``(accel, heading)`` (heading an angle or
    a 2-vector), checked: accel finite, in ``[0, u_max]`` (to 1e-12 relative); errors name
    ``who``. A heading vector exactly ``accel`` long is the thrust vector itself."""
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
    asked, accel = accel, min(accel, u_max)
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
        if math.hypot(hx, hy) == asked:
            # a heading as long as the thrust asked for is the thrust vector itself (what
            # the named strategies' callables return, up to an ulp above the bound as the
            # core's own controls may be): played as it is, to the last bit
            return hx, hy
        ex, ey = _unit(hx, hy, (0.0, 0.0))
    return accel * ex, accel * ey


def strategy_spec(s: Any, role: str) -> Any:
    """What the core's simulation takes for a strategy: its name, a plan ``(thrust,
    heading, horizon)``, or None for a Python callable (which :func:`feedback` wraps)."""
    if isinstance(s, str):
        strategy(s, role)  # validates the name and the role
        return s
    name = getattr(s, "_dampedra_name", None)
    if isinstance(name, str):
        return name
    plan = getattr(s, "_core_plan", None)
    if plan is not None:
        return plan()
    if not callable(s):
        raise TypeError(f"the {role} strategy must be a name or a callable, got {type(s).__name__}")
    return None


def feedback(f: Strategy, damping: float, target: Any, role: str, who: Optional[str] = None) -> Callable:
    """The callable the core's loop calls for a Python strategy ``f`` of ``role`` in a
    game of this damping and target: ``(t, x_A, v_A, x_D, v_D, u_A, u_D) -> (u_x, u_y)``,
    the :class:`GameState` built for ``f`` and its ``(accel, heading)`` checked by
    :func:`control_vector` (errors name ``who``, the role by default)."""
    attacker = role == "attacker"
    who = role if who is None else who

    def step(t: float, xa: tuple, va: tuple, xd: tuple, vd: tuple, ua: float, ud: float) -> tuple[float, float]:
        return control_vector(f(GameState(t, xa, va, xd, vd, ua, ud, damping, target)), ua if attacker else ud, who)

    return step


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
    attacker, defender : str, Plan or callable
        Strategy names (see the module docstring), open-loop plans
        (:class:`dampedra.Plan`) or callables ``(GameState) -> (accel, heading)``, in any
        mix. The whole game runs in the core's loop; a Python callable is called from
        it at every step (with the GIL for that call only), so a callable that returns a
        named strategy's controls plays exactly that strategy's game.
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
    check_steps(t_max, dt)
    sa, sd = strategy_spec(attacker, "attacker"), strategy_spec(defender, "defender")
    a0 = (game.attacker.position, game.attacker.velocity, game.attacker.max_accel)
    d0 = (game.defender.position, game.defender.velocity, game.defender.max_accel)
    mu, target = game.damping, game.target
    params: dict = dict(attacker_strategy=_strategy_name(attacker), defender_strategy=_strategy_name(defender), dt=dt,
                        capture_radius=capture_radius, target_radius=target_radius, t_max=t_max)
    # the whole game in the core's loop, the GIL released; a Python callable is called
    # from it at every step (with the GIL for the call only)
    sa = feedback(cast(Strategy, attacker), mu, target, "attacker") if sa is None else sa
    sd = feedback(cast(Strategy, defender), mu, target, "defender") if sd is None else sd
    T_, S, C, TP, ending, final, end = _core.simulate(a0, d0, mu, target, sa, sd, dt, capture_radius,
                                                       target_radius, t_max)
    return SimulationResult(
        times=T_, attacker_positions=S[:, 0:2], attacker_velocities=S[:, 2:4],
        defender_positions=S[:, 4:6], defender_velocities=S[:, 6:8],
        attacker_controls=C[:, 0:2], defender_controls=C[:, 2:4], ending=ENDINGS[ending],
        final_distance=float(final), end_time=float(end), game=game, terminal_points=TP[:, 0:2],
        terminal_times=TP[:, 2], **params,
    )


register(SimulationResult, SimulationResult._from_parts)
