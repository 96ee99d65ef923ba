"""The two value types of a game state: :class:`Player` and :class:`Game`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Optional, Union

import numpy as np

from . import _core
from ._validate import InvalidArgumentError, OutOfRangeError, named_error, pair, real, same_point_error

if TYPE_CHECKING:  # the result types live in modules that import this one
    from .regions import LCurve, RegionMap
    from .solve import FeasibleRun, Guarantees, IsaacsResidual, Solution

__all__ = ["Player", "Game"]


@dataclass(frozen=True)
class Player:
    """One player with damped double integrator dynamics.

    ``x' = v``, ``v' = -mu v + u [cos th, sin th]`` with ``0 <= u <= max_accel``; the
    damping ``mu`` is a property of the game, shared by both players.

    Parameters
    ----------
    position : array-like, shape (2,)
        Initial position ``x0``.
    velocity : array-like, shape (2,)
        Initial velocity ``v0``.
    max_accel : float
        Thrust bound ``u_max > 0``.
    """

    position: tuple[float, float]
    velocity: tuple[float, float]
    max_accel: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", pair(self.position, "position"))
        object.__setattr__(self, "velocity", pair(self.velocity, "velocity"))
        object.__setattr__(self, "max_accel", real(self.max_accel, "max_accel"))
        _core.check_player(self._core())  # the value rules live in the core (Player::try_new)

    @property
    def speed(self) -> float:
        """``|v0|``."""
        return float(np.hypot(*self.velocity))

    def with_accel(self, max_accel: float) -> "Player":
        """The same player with another thrust bound."""
        return Player(self.position, self.velocity, max_accel)

    def _core(self) -> tuple[tuple[float, float], tuple[float, float], float]:
        return (self.position, self.velocity, self.max_accel)


def _player(value: Any, name: str) -> Player:
    if isinstance(value, Player):
        return value
    raise TypeError(f"{name} must be a dampedra.Player, got {type(value).__name__}")


@dataclass(frozen=True)
class Game:
    """A reach-avoid game state: attacker, defender, common damping and target point.

    Parameters
    ----------
    attacker, defender : Player
        The players; the attacker must be the slower one
        (``attacker.max_accel < defender.max_accel``).
    damping : float
        The damping ``mu >= 0`` (``0`` is the undamped double integrator).
    target : array-like, shape (2,)
        The point the attacker tries to reach, default the origin.
    """

    attacker: Player
    defender: Player
    damping: float
    target: tuple[float, float] = field(default=(0.0, 0.0))

    def __post_init__(self) -> None:
        _player(self.attacker, "attacker")
        _player(self.defender, "defender")
        object.__setattr__(self, "damping", real(self.damping, "damping"))
        object.__setattr__(self, "target", pair(self.target, "target"))
        # the value rules (damping, u_A < u_D, target) live in the core (GameState::try_new)
        _core.check_game(self.attacker._core(), self.defender._core(), self.damping, self.target)
        if self.attacker.position == self.defender.position:
            # x_A = x_D is the capture set itself: the game ended before it started, and the
            # solution's isochrones, terminal point and Hamiltonian are undefined there
            raise same_point_error(self.attacker.position)

    def _attacker_accel(self, attacker_accel: Optional[float]) -> float:
        if attacker_accel is None:
            return self.attacker.max_accel
        return real(attacker_accel, "attacker_accel")  # checked by the core

    def tangency_times(self, kind: str = "external", attacker_accel: Optional[float] = None) -> np.ndarray:
        """All times at which the isochrones are tangent; see :func:`dampedra.tangency_times`."""
        if not isinstance(kind, str):  # the core names the accepted choices
            raise OutOfRangeError(f"kind must be 'external' or 'internal', got {kind!r}")
        u = self._attacker_accel(attacker_accel)
        return _core.tangency_times(self.attacker._core(), self.defender._core(), self.damping, kind, u)

    def first_internal_tangency(self, attacker_accel: Optional[float] = None) -> float:
        """``T*`` (or ``T*(u)`` with the attacker's thrust bound replaced by ``u``): the first
        time the defender's isochrone disk holds the attacker's. Capture is certain after it.
        """
        return float(self.tangency_times("internal", attacker_accel)[0])

    def first_external_tangency(self, attacker_accel: Optional[float] = None) -> float:
        """The first time the two isochrones touch from outside (start of the curve L)."""
        return float(self.tangency_times("external", attacker_accel)[0])

    def classify(
        self, points: Any, *, masks: bool = False, threads: Optional[int] = None
    ) -> Union[np.ndarray, tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """Region labels of ``points``; see :func:`dampedra.classify`."""
        from .regions import classify

        return classify(self, points, masks=masks, threads=threads)

    def region_map(
        self,
        extent: Any = (-1.0, 1.0, -1.0, 1.0),
        resolution: Any = 512,
        *,
        masks: bool = True,
        progress: bool = True,
        threads: Optional[int] = None,
    ) -> "RegionMap":
        """Region map on a grid; see :func:`dampedra.region_map`."""
        from .regions import region_map

        return region_map(self, extent, resolution, masks=masks, progress=progress, threads=threads)

    def l_curve(self, n: int = 512) -> "LCurve":
        """The curve L of isochrone intersections; see :func:`dampedra.l_curve`."""
        from .regions import l_curve

        return l_curve(self, n)

    def solve(self, include_r_iii: bool = True, safe: bool = False) -> "Solution":
        """Solves the game state: who wins, the terminal point, the value and the strategy.

        See :class:`dampedra.Solution`. ``include_r_iii=False`` gives the paper's ADR-only
        answer (the attacker's winning region without R_III); ``safe=True`` the
        attacker's safe value (terminal points reached along certified-safe paths only).
        """
        from .solve import solve

        return solve(self, include_r_iii, safe)

    def feasible_runs(self, include_r_iii: bool = True) -> "list[FeasibleRun]":
        """The feasible parts of the curves the solver traces (L, the defender's B_II, the
        jump curve of T*), found between certified events: a list of
        :class:`dampedra.FeasibleRun` (docs/theory: Events along the curves)."""
        from .solve import feasible_runs

        return feasible_runs(self, include_r_iii)

    def guarantees(self) -> "Guarantees":
        """What each side can be held to here, as far as the library knows: V with its
        certificate and Isaacs residual, whether V passes every check the library makes
        at this state, and the attacker's safe value (its guarantee against any
        defender). See :class:`dampedra.Guarantees`."""
        from .solve import guarantees

        return guarantees(self)

    def isaacs_residual(self, include_r_iii: bool = True, step: Optional[float] = None) -> "IsaacsResidual":
        """The Isaacs residual of the value V here, from central differences of the exact
        solver at two steps: whether V satisfies the Isaacs equation (``"zero"``), the
        attacker or the defender can do better (``"negative"`` / ``"positive"``), or V is
        not differentiable here (``"jump"``). See :class:`dampedra.IsaacsResidual`
        (docs/theory: The Isaacs residual)."""
        from .solve import RESIDUAL_STEP, isaacs_residual

        return isaacs_residual(self, include_r_iii, RESIDUAL_STEP if step is None else step)

    def to_dict(self) -> dict[str, Any]:
        """The JSON state format (the CLI's ``--state`` files, the explorer's state, the
        game inside every saved result)::

            {"attacker": {"position": [x, y], "velocity": [vx, vy], "max_accel": u_A},
             "defender": {"position": [x, y], "velocity": [vx, vy], "max_accel": u_D},
             "mu": mu, "target": [x, y]}
        """
        def player(p: Player) -> dict[str, Any]:
            return {"position": list(p.position), "velocity": list(p.velocity), "max_accel": p.max_accel}

        return {"attacker": player(self.attacker), "defender": player(self.defender), "mu": self.damping,
                "target": list(self.target)}

    @classmethod
    def from_dict(cls, obj: Any) -> "Game":
        """The game of a state in the format of :meth:`to_dict`: the package's one parser
        of state files.

        ``obj`` is the dict or its JSON text, at top level or under a ``"game"`` key (so a
        file that also holds a solution is accepted); ``mu`` (also read as ``damping``)
        defaults to 1 and ``target`` to the origin. Raises ValueError naming the missing
        or bad key.
        """
        import json

        if isinstance(obj, (str, bytes)):
            try:
                obj = json.loads(obj)
            except json.JSONDecodeError as exc:
                raise ValueError(f"the state is not valid JSON: {exc}") from None
        if not isinstance(obj, dict):
            raise ValueError(f"the state must be a JSON object, got {type(obj).__name__}")
        if "attacker" not in obj and isinstance(obj.get("game"), dict):
            obj = obj["game"]
        for key in ("attacker", "defender"):
            if key not in obj:
                raise ValueError(f"the state has no {key!r} key (expected attacker, defender, mu, target)")
        unknown = sorted(str(k) for k in obj if k not in STATE_KEYS)
        if unknown:
            raise ValueError(f"the state has unknown keys {unknown} (expected {', '.join(STATE_KEYS[:-1])})")
        if "mu" in obj and "damping" in obj:
            raise ValueError("the state gives both 'mu' and 'damping'; give one")

        def failed(exc: Exception, where: str, argument: str) -> Exception:
            # the core's typed errors keep their class and name the key; the rest are ValueErrors
            if isinstance(exc, InvalidArgumentError):
                return named_error(type(exc)(f"{where}: {exc}"), argument)
            return ValueError(f"{where}: {exc}")

        def player(d: Any, who: str) -> Player:
            if not isinstance(d, dict):
                raise ValueError(f"state[{who!r}] must be an object with position, velocity and max_accel")
            for k in ("position", "velocity", "max_accel"):
                if k not in d:
                    raise ValueError(f"state[{who!r}] has no {k!r}")
            extra = sorted(str(k) for k in d if k not in PLAYER_KEYS)
            if extra:
                raise ValueError(f"state[{who!r}] has unknown keys {extra} (expected position, velocity, max_accel)")
            try:
                return Player(d["position"], d["velocity"], d["max_accel"])
            except (TypeError, ValueError, OverflowError) as exc:
                raise failed(exc, f"state[{who!r}]", who) from None

        a, d = player(obj["attacker"], "attacker"), player(obj["defender"], "defender")
        mu_key = "damping" if "damping" in obj else "mu"
        try:
            mu = real(obj.get(mu_key, 1.0), f"state[{mu_key!r}]")
        except TypeError as exc:
            raise ValueError(str(exc)) from None
        except OverflowError as exc:
            raise ValueError(f"state[{mu_key!r}]: {exc}") from None
        try:
            game = cls(a, d, mu)
        except (TypeError, ValueError, OverflowError) as exc:
            if getattr(exc, "argument", None) == "damping":
                raise failed(exc, f"state[{mu_key!r}]", mu_key) from None
            raise failed(exc, "state", getattr(exc, "argument", "state")) from None
        try:
            return cls(a, d, mu, obj["target"]) if "target" in obj else game
        except (TypeError, ValueError, OverflowError) as exc:
            raise failed(exc, "state['target']", "target") from None

    @classmethod
    def paper_case(cls, case: int) -> "Game":
        """The paper's game states (u_A = 1, u_D = 2, mu = 1, target at the origin):
        case 1 (Table 1), case 2 (R_III non-empty), case 3 (terminal point in R_II)."""
        if case not in PAPER_CASES:
            raise ValueError(f"case must be 1, 2 or 3, got {case!r}")
        xa, va, xd, vd = PAPER_CASES[case]
        return cls(Player(xa, va, 1.0), Player(xd, vd, 2.0), 1.0)


#: The keys of the JSON state format (:meth:`Game.to_dict`; ``damping`` is read as ``mu``)
STATE_KEYS = ("attacker", "defender", "mu", "target", "damping")
#: The keys of a player in it
PLAYER_KEYS = ("position", "velocity", "max_accel")

#: Initial states ``(x_A0, v_A0, x_D0, v_D0)`` of the paper's three cases (docs/theory: The paper's cases).
PAPER_CASES = {
    1: ((1.0, -0.1), (0.0, 0.0), (1.2, 0.1), (-0.5, -1.0)),
    2: ((-0.3457, 0.0517), (0.0862, 0.0338), (-0.6728, -0.0455), (1.6534, 0.0907)),
    3: ((0.0, -5.0), (0.0, 0.0), (-0.5, -4.9), (2.0, 0.0)),
}
