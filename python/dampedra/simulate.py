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
from dataclasses import dataclass
from typing import Any, Callable, Optional, Union

import numpy as np

from . import _core
from ._validate import finite_scalar

__all__ = ["GameState", "SimulationResult", "simulate", "STRATEGY_NAMES", "strategy"]

STRATEGY_NAMES = ("optimal", "adr", "safe", "intercept", "robust", "pure_pursuit", "optimal_pursuit")
#: Endings of a simulated game, by the core's code.
ENDINGS = ("capture", "target_reached", "timeout")


@dataclass(frozen=True)
class GameState:
    """What a strategy sees at one step: time, both players' states, the game's constants."""

    t: float
    attacker_position: tuple[float, float]
    attacker_velocity: tuple[float, float]
    defender_position: tuple[float, float]
    defender_velocity: tuple[float, float]
    attacker_accel: float
    defender_accel: float
    damping: float
    target: tuple[float, float]

    def game(self):
        """This state as a :class:`dampedra.Game`."""
        from .game import Game, Player

        return Game(
            Player(self.attacker_position, self.attacker_velocity, self.attacker_accel),
            Player(self.defender_position, self.defender_velocity, self.defender_accel),
            self.damping,
            self.target,
        )

    def _core_players(self):
        return (
            (self.attacker_position, self.attacker_velocity, self.attacker_accel),
            (self.defender_position, self.defender_velocity, self.defender_accel),
        )


Strategy = Callable[[GameState], tuple]


def _unit(dx: float, dy: float, fallback: tuple[float, float] = (1.0, 0.0)) -> tuple[float, float]:
    n = math.hypot(dx, dy)
    if n > 0.0 and math.isfinite(n):
        return dx / n, dy / n
    return fallback


def strategy(name: str, role: str, cache: Any = None) -> Strategy:
    """The named strategy for ``role`` (``"attacker"`` or ``"defender"``) as a callable
    ``(GameState) -> (accel, heading)``.

    The strategies live in the Rust core (one implementation for both paths of
    :func:`simulate`); the callable evaluates the core's control for the state it is
    given. :func:`simulate` recognises these callables and runs the whole game in the
    core. ``cache`` is accepted for compatibility and unused.
    """
    if role not in ("attacker", "defender"):
        raise ValueError(f"role must be 'attacker' or 'defender', got {role!r}")
    if not isinstance(name, str) or name not in STRATEGY_NAMES:
        raise ValueError(f"unknown strategy {name!r}; expected one of {STRATEGY_NAMES} or a callable")
    if name == "safe" and role != "attacker":
        raise ValueError("the 'safe' strategy is the attacker's (its guaranteed value); the defender has none")
    if name in ("robust", "intercept") and role != "defender":
        raise ValueError(f"the {name!r} strategy is the defender's")

    def named(s: GameState):
        a, d = s._core_players()
        ux, uy = _core.strategy_control(name, role, a, d, s.damping, s.target, s.t)
        return math.hypot(ux, uy), (ux, uy)

    named.__name__ = f"{name}_{role}"
    named._dampedra_name = name  # type: ignore[attr-defined]
    return named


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
    outcome : str
        ``"capture"``, ``"target_reached"`` or ``"timeout"``.
    final_distance : float
        Attacker to target at the end.
    end_time : float
    game : Game
        The initial state.
    terminal_points : ndarray (n - 1, 2)
        The terminal point of the game solved at each step by a re-solving strategy
        (``"optimal"``, ``"adr"``, ``"safe"``, ``"intercept"``, ``"robust"``; the last solve
        of the step where the players solve with different settings), NaN at steps where
        no strategy solved, and throughout for games played by Python callables.
    terminal_times : ndarray (n - 1,)
        The remaining time to that terminal point, NaN likewise.
    """

    times: np.ndarray
    attacker_positions: np.ndarray
    attacker_velocities: np.ndarray
    defender_positions: np.ndarray
    defender_velocities: np.ndarray
    attacker_controls: np.ndarray
    defender_controls: np.ndarray
    outcome: str
    final_distance: float
    end_time: float
    game: Any = None
    terminal_points: Optional[np.ndarray] = None
    terminal_times: Optional[np.ndarray] = None

    def plot(self, ax=None, **kwargs):
        """Both trajectories; see :func:`dampedra.plot.trajectories`."""
        from .plot import trajectories

        return trajectories(self, ax=ax, **kwargs)

    def animate(self, path, fps: int = 30, duration: Optional[float] = None, **kwargs) -> str:
        """Writes an animation (GIF through Pillow; MP4 with ffmpeg on the PATH) of both
        players, their isochrones at the current terminal time, the current ADR and its
        boundary and the current terminal point; returns the path. See
        :func:`dampedra.plot.animate_simulation`."""
        from .plot import animate_simulation

        return animate_simulation(self, path, fps, duration, **kwargs)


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


def _spec(s: Any, role: str) -> Any:
    """What the core's simulation takes for a strategy: its name, a plan ``(thrust,
    heading, horizon)``, or None for a Python callable (simulated step by step)."""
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
        The attacker reaches the target within this distance (default: ``capture_radius``).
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
    sa, sd = _spec(attacker, "attacker"), _spec(defender, "defender")
    a0 = (game.attacker.position, game.attacker.velocity, game.attacker.max_accel)
    d0 = (game.defender.position, game.defender.velocity, game.defender.max_accel)
    mu, target = game.damping, game.target
    if sa is not None and sd is not None:
        # the whole game in the core, the GIL released
        T_, S, C, TP, ending, final, end = _core.simulate(a0, d0, mu, target, sa, sd, dt, capture_radius,
                                                           target_radius, t_max)
        return SimulationResult(
            times=T_, attacker_positions=S[:, 0:2], attacker_velocities=S[:, 2:4],
            defender_positions=S[:, 4:6], defender_velocities=S[:, 6:8],
            attacker_controls=C[:, 0:2], defender_controls=C[:, 2:4], outcome=ENDINGS[ending],
            final_distance=float(final), end_time=float(end), game=game, terminal_points=TP[:, 0:2],
            terminal_times=TP[:, 2],
        )
    fa: Strategy = attacker if sa is None else strategy(sa, "attacker")  # type: ignore[assignment]
    fd: Strategy = defender if sd is None else strategy(sd, "defender")  # type: ignore[assignment]
    ua, ud = game.attacker.max_accel, game.defender.max_accel
    xa, va = game.attacker.position, game.attacker.velocity
    xd, vd = game.defender.position, game.defender.velocity
    T, XA, VA, XD, VD, CA, CD = [0.0], [xa], [va], [xd], [vd], [], []
    outcome = "timeout"
    t = 0.0
    # already over at t = 0?
    if math.hypot(xa[0] - xd[0], xa[1] - xd[1]) <= capture_radius:
        outcome = "capture"
    elif math.hypot(xa[0] - target[0], xa[1] - target[1]) <= target_radius:
        outcome = "target_reached"
    nsteps = int(math.ceil(t_max / dt - 1e-9))
    step = 0
    while outcome == "timeout" and step < nsteps:
        s = GameState(t, xa, va, xd, vd, ua, ud, mu, target)
        uA = _control(fa(s), ua, "attacker")
        uD = _control(fd(s), ud, "defender")
        h = min(dt, t_max - t)
        # the step and its events (capture, target arrival) in the core
        (xa, va), (xd, vd), h, ev = _core.advance((xa, va, ua), (xd, vd, ud), mu, target, uA, uD, h,
                                                  capture_radius, target_radius)
        if ev is not None:
            outcome = ENDINGS[ev]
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
        outcome=outcome,
        final_distance=float(math.hypot(xa[0] - target[0], xa[1] - target[1])),
        end_time=float(t),
        game=game,
        terminal_points=np.full((len(CA), 2), np.nan),
        terminal_times=np.full(len(CA), np.nan),
    )
