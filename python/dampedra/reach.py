"""One player's geometry: isochrones, reaching times, barrier and cusp times, the multiple
reachable region (MRR) boundary, Normal-strategy trajectories and reaching-time gradients.

All heavy work runs in the Rust core, in parallel over all cores with the GIL released
(``RAYON_NUM_THREADS`` sets the number of threads).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from . import _core
from ._validate import OutOfRangeError, finite_scalar, points_array, positive_int, real, times_array
from .persist import Record
from .game import Game, Player

__all__ = [
    "ReachingTimes",
    "MRRBoundary",
    "phi1",
    "phi2",
    "isochrone",
    "reaching_times",
    "tangency_times",
    "barrier_time",
    "cusp_time",
    "mrr_boundary",
    "normal_trajectory",
    "reaching_time_gradient",
]


def _check_player(player: Any) -> Player:
    if not isinstance(player, Player):
        raise TypeError(f"player must be a dampedra.Player, got {type(player).__name__}")
    return player


def _damping(damping: Any) -> float:
    return real(damping, "damping")  # the core checks the value


def _kinematics(t: Any, damping: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    mu = _damping(damping)
    arr = times_array(t, "t")
    flat = arr.reshape(-1)
    e, p1, p2 = _core.kinematics(flat, mu)
    return e.reshape(arr.shape), p1.reshape(arr.shape), p2.reshape(arr.shape)


def phi1(t: Any, damping: float) -> np.ndarray:
    """``phi1(t) = (1 - exp(-mu t)) / mu`` (``t`` when ``mu = 0``), without cancellation.

    Parameters
    ----------
    t : array-like
        Times ``>= 0``.
    damping : float
        ``mu >= 0``.
    """
    return _kinematics(t, damping)[1]


def phi2(t: Any, damping: float) -> np.ndarray:
    """``phi2(t) = (t - phi1(t)) / mu`` (``t**2 / 2`` when ``mu = 0``), to full relative
    precision also for tiny ``mu t`` (a series is used there)."""
    return _kinematics(t, damping)[2]


def isochrone(player: Player, damping: float, t: Any) -> tuple[np.ndarray, np.ndarray]:
    """The isochrone of ``player`` at time(s) ``t`` (paper Lemma 1).

    The closed disk is exactly the set of points the player can occupy at time ``t``.

    Returns
    -------
    centers : ndarray, shape ``t.shape + (2,)``
        ``x0 + v0 phi1(t)``.
    radii : ndarray, shape ``t.shape``
        ``max_accel * phi2(t)``.
    """
    _check_player(player)
    mu = _damping(damping)
    arr = times_array(t, "t")
    c, r = _core.isochrone(player._core(), mu, arr.reshape(-1))
    return c.reshape(arr.shape + (2,)), r.reshape(arr.shape)


@dataclass(frozen=True, eq=False)
class ReachingTimes(Record):
    """Reaching times of a set of points (paper Def. "Reaching Time").

    Attributes
    ----------
    times : ndarray, shape ``points.shape[:-1] + (3,)``
        Ascending, NaN-padded. A point outside the MRR has one time, in column 0
        (``t_i0``); a point inside has three, ``t_i1 < t_i2 < t_i3``. On the MRR boundary a
        double root is reported twice (``t1 == t2`` on B_I, ``t2 == t3`` on B_II).
    count : ndarray of int8, shape ``points.shape[:-1]``
        1 or 3.
    """

    times: np.ndarray
    count: np.ndarray

    @property
    def indices(self) -> np.ndarray:
        """The paper's index ``j`` of every column: 0 for a single root, 1, 2, 3 for three,
        -1 in the padding. Shape ``times.shape``, int8."""
        idx = np.full(self.times.shape, -1, dtype=np.int8)
        one = self.count == 1
        three = self.count == 3
        idx[one, 0] = 0
        idx[three] = np.array([1, 2, 3], dtype=np.int8)
        return idx

    @property
    def in_mrr(self) -> np.ndarray:
        """Whether each point lies in the player's multiple reachable region."""
        return self.count == 3

    @property
    def first(self) -> np.ndarray:
        """The earliest reaching time of each point."""
        return self.times[..., 0]

    def summary(self) -> str:
        """One line: how many points, how many inside the MRR, the range of the earliest
        reaching times."""
        n = int(self.count.size)
        first = self.times[..., 0]
        span = (f"earliest times {float(np.nanmin(first)):.6g} .. {float(np.nanmax(first)):.6g}"
                if n and np.isfinite(first).any() else "no reaching time")
        return f"{n:,} points, {int(np.count_nonzero(self.count == 3)):,} inside the MRR; {span}"

    def __repr__(self) -> str:
        return f"ReachingTimes({self.summary()})"


def reaching_times(player: Player, damping: float, points: Any) -> ReachingTimes:
    """Every time at which ``player`` can reach each point with a Normal strategy
    (full thrust, constant heading).

    Roots are isolated by the certified structure argument of the paper's Theorem 1
    (no sampling grid) and refined to full double precision.

    Parameters
    ----------
    player : Player
    damping : float
        ``mu >= 0``.
    points : array-like, shape ``(..., 2)``

    Returns
    -------
    ReachingTimes
    """
    _check_player(player)
    mu = _damping(damping)
    pts = points_array(points)
    lead = pts.shape[:-1]
    times, counts = _core.reaching_times(player._core(), mu, pts.reshape(-1, 2))
    return ReachingTimes(times.reshape(lead + (3,)), counts.astype(np.int8).reshape(lead))


def tangency_times(game: Game, kind: str = "external", attacker_accel: Optional[float] = None) -> np.ndarray:
    """All times at which the players' isochrones are tangent (paper Theorem 1).

    Parameters
    ----------
    game : Game
    kind : {"external", "internal"}
        External: ``|c_A - c_D| = r_A + r_D``; internal: ``|c_A - c_D| = r_D - r_A``.
    attacker_accel : float, optional
        Replaces the attacker's thrust bound (``0 < u < u_D``), as needed for R_III.

    Returns
    -------
    ndarray, shape (1,) or (3,)
        Ascending; a double (touching) root is reported twice.
    """
    if not isinstance(game, Game):
        raise TypeError(f"game must be a dampedra.Game, got {type(game).__name__}")
    return game.tangency_times(kind, attacker_accel)


def barrier_time(player: Player, damping: float) -> float:
    """Barrier time ``t_s = ln((mu |v0| + u) / u) / mu`` (paper eq. ts; ``|v0| / u`` when
    ``mu = 0``): after it the isochrone disks are nested and every point has one reaching
    time left."""
    _check_player(player)
    return float(_core.barrier_time(player._core(), _damping(damping)))


def cusp_time(player: Player, damping: float) -> float:
    """Cusp time ``t_u`` of the MRR boundary: the root of
    ``u^2 e^{2 mu t} (phi1^2 + phi2) = |v0|^2``. B_I is formed on ``[0, t_u]``, B_II on
    ``[t_u, t_s]``."""
    _check_player(player)
    return float(_core.cusp_time(player._core(), _damping(damping)))


@dataclass(frozen=True, eq=False)
class MRRBoundary(Record):
    """Boundary of a player's multiple reachable region (paper eq. boundary).

    Attributes
    ----------
    times_i, times_ii : ndarray, shape (n,)
        Formation times: ``[0, t_u]`` for B_I, ``[t_u, t_s]`` for B_II.
    b_i, b_ii : ndarray, shape (2, n, 2)
        The ``+`` and ``-`` branches of B_I (where ``t1 = t2``) and B_II (``t2 = t3``).
    cusp_points : ndarray, shape (2, 2)
        ``x_u1``, ``x_u2`` (all three reaching times coincide).
    barrier_point : ndarray, shape (2,)
        ``x_s``, where both B_II branches meet at ``t_s``.
    """

    times_i: np.ndarray
    b_i: np.ndarray
    times_ii: np.ndarray
    b_ii: np.ndarray
    cusp_points: np.ndarray
    barrier_point: np.ndarray

    def closed_curve(self) -> np.ndarray:
        """The whole boundary as one closed polyline, shape (4 n, 2): B_I+, B_II+, then B_II-
        and B_I- reversed."""
        return np.concatenate([self.b_i[0], self.b_ii[0], self.b_ii[1][::-1], self.b_i[1][::-1]])

    def summary(self) -> str:
        """One line: the samples per branch, the cusp time t_u and the barrier time t_s."""
        if not self.times_i.size:
            return "no MRR (the player is at rest)"
        return (f"{self.times_i.size} samples per branch; B_I on [0, {float(self.times_i[-1]):.6g}], "
                f"B_II on [{float(self.times_ii[0]):.6g}, {float(self.times_ii[-1]):.6g}] (t_u, t_s)")

    def __repr__(self) -> str:
        return f"MRRBoundary({self.summary()})"


def mrr_boundary(player: Player, damping: float, n: int = 512) -> MRRBoundary:
    """The boundary of ``player``'s MRR sampled at ``n`` formation times per branch.

    Raises ``ValueError`` for ``n < 2``. A player at rest has no MRR: every curve collapses
    to the initial position.
    """
    _check_player(player)
    n = positive_int(n, "n", minimum=2)
    if n > 10_000_000:
        raise OutOfRangeError(f"n must be between 2 and 10_000_000, got {n}")
    ti, bi, tii, bii, cusps, barrier = _core.mrr_boundary(player._core(), _damping(damping), int(n))
    return MRRBoundary(ti, bi, tii, bii, cusps, barrier)


def normal_trajectory(
    player: Player, damping: float, heading: float, times: Any, accel: Optional[float] = None
) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities under a constant heading and thrust (paper eq. motion).

    Parameters
    ----------
    heading : float
        Radians.
    times : array-like
        Times ``>= 0``.
    accel : float, optional
        Thrust, default ``player.max_accel`` (the Normal strategy).

    Returns
    -------
    positions, velocities : ndarray, shape ``times.shape + (2,)``
    """
    _check_player(player)
    mu = _damping(damping)
    th = finite_scalar(heading, "heading")
    u = player.max_accel if accel is None else finite_scalar(accel, "accel", nonnegative=True)
    arr = times_array(times, "times")
    x, v = _core.normal_trajectory(player._core(), mu, th, arr.reshape(-1), u)
    return x.reshape(arr.shape + (2,)), v.reshape(arr.shape + (2,))


def reaching_time_gradient(player: Player, damping: float, points: Any) -> np.ndarray:
    """Gradient of every reaching time with respect to the point (paper eq. dtdx):
    ``e / (v_f . e)`` with ``e`` the heading and ``v_f`` the arrival velocity.

    Returns
    -------
    ndarray, shape ``points.shape[:-1] + (3, 2)``
        NaN-padded like :attr:`ReachingTimes.times`; infinite on the MRR boundary, where
        ``v_f . e = 0``.
    """
    _check_player(player)
    mu = _damping(damping)
    pts = points_array(points)
    g = _core.reaching_time_gradient(player._core(), mu, pts.reshape(-1, 2))
    return g.reshape(pts.shape[:-1] + (3, 2))
