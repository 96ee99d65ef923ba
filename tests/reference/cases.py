"""Random cases for the reference checks: players, points in and near their MRR, game
states.  Only NumPy random generators; nothing here imports ``dampedra``.
"""

from __future__ import annotations

import numpy as np

from .kinematics import barrier_time_mp, cusp_time_mp, mrr_boundary_np, phi_np
from .regions import state

MU_CHOICES = (0.0, 1e-12, 1e-6, 1e-3)


def random_player(rng, mu=None):
    """A random player and damping over a wide range of scales.

    Length scale L in [1e-3, 1e3], time scale tau in [0.1, 10]; u ~ L / tau^2, speeds up to
    30 u tau (large velocities, large MRRs); mu from {0, 1e-12, 1e-6, 1e-3} / tau or
    log-uniform in [1e-2, 10] / tau or 50 / tau.
    """
    L = 10 ** rng.uniform(-3, 3)
    tau = 10 ** rng.uniform(-1, 1)
    u = L / tau**2 * 10 ** rng.uniform(-0.3, 0.3)
    speed = u * tau * 10 ** rng.uniform(-1.5, 1.5)
    ang = rng.uniform(0, 2 * np.pi)
    v0 = np.array([speed * np.cos(ang), speed * np.sin(ang)])
    x0 = L * rng.normal(size=2) * rng.choice([0.0, 1.0, 10.0])
    if mu is None:
        c = rng.uniform()
        if c < 0.3:
            mu = MU_CHOICES[rng.integers(len(MU_CHOICES))] / tau
        elif c < 0.9:
            mu = 10 ** rng.uniform(-2, 1) / tau
        else:
            mu = 50.0 / tau
    return dict(x0=x0, v0=v0, u=float(u), mu=float(mu), L=L, tau=tau)


def player_times(pl):
    """(t_s, t_u) of a random_player dict, as floats."""
    ts = float(barrier_time_mp(pl["v0"], pl["u"], pl["mu"]))
    tu = float(cusp_time_mp(pl["v0"], pl["u"], pl["mu"]))
    return ts, tu


def points_near_mrr(rng, pl, m):
    """m points for one player, most of them in or near its MRR.

    Returns (points (m, 2), kind (m,) with 0 generic, 1 near the boundary, 2 inside
    between the branches, 3 near a cusp point, 4 far away).
    """
    x0, v0, u, mu = pl["x0"], pl["v0"], pl["u"], pl["mu"]
    ts, tu = player_times(pl)
    size = float(np.hypot(*v0)) * ts + u * ts * ts + pl["L"] * 1e-3
    kinds = rng.choice(5, size=m, p=[0.25, 0.38, 0.25, 0.07, 0.05])
    out = np.empty((m, 2))
    for i, kd in enumerate(kinds):
        if kd == 0:
            t = rng.uniform(0, 2.5) * max(ts, pl["tau"])
            _, p1, p2 = phi_np(t, mu)
            th = rng.uniform(0, 2 * np.pi)
            out[i] = x0 + v0 * p1 + rng.uniform(0, 1.3) * u * p2 * np.array([np.cos(th), np.sin(th)])
        elif kd == 1:
            t = rng.uniform(0, 1) * ts
            pts, _ = mrr_boundary_np(x0, v0, u, mu, [t])
            d = rng.normal(size=2)
            d /= np.hypot(*d)
            out[i] = pts[rng.integers(2), 0] + d * size * 10 ** rng.uniform(-11, -1)
        elif kd == 2:
            t = rng.uniform(0, 1) * ts
            pts, _ = mrr_boundary_np(x0, v0, u, mu, [t])
            w = rng.uniform(0, 1)
            out[i] = w * pts[0, 0] + (1 - w) * pts[1, 0]
        elif kd == 3:
            pts, _ = mrr_boundary_np(x0, v0, u, mu, [tu])
            d = rng.normal(size=2)
            d /= np.hypot(*d)
            out[i] = pts[rng.integers(2), 0] + d * size * 10 ** rng.uniform(-8, -1)
        else:
            th = rng.uniform(0, 2 * np.pi)
            out[i] = x0 + size * 10 ** rng.uniform(0.5, 2) * np.array([np.cos(th), np.sin(th)])
    return out, kinds


def random_game(rng):
    """A random game (xa, va, ua, xd, vd, ud, mu) for the tangency families."""
    L = 10 ** rng.uniform(-2, 2)
    tau = 10 ** rng.uniform(-0.5, 0.5)
    ud = L / tau**2 * 10 ** rng.uniform(-0.3, 0.3)
    ua = ud * rng.uniform(0.05, 0.95)
    xa, xd = L * rng.normal(size=(2, 2))
    va, vd = L / tau * rng.normal(size=(2, 2)) * 10 ** rng.uniform(-1, 1)
    c = rng.uniform()
    mu = 0.0 if c < 0.2 else (1e-12 if c < 0.3 else 10 ** rng.uniform(-2, 1.5) / tau)
    return xa, va, ua, xd, vd, ud, mu


def built_game(rng, kind, with_accel):
    """A game whose tangency family of the given kind has, or nearly has, three roots:
    the relative state (a, b) is a point in or near the MRR of a virtual player with
    velocity b and thrust k.  Returns (xa, va, ua, xd, vd, ud, mu, attacker thrust or None)."""
    pl = random_player(rng)
    pl["x0"] = np.zeros(2)
    pts, _ = points_near_mrr(rng, pl, 1)
    a = -pts[0]  # a = x0 - x for the virtual player at the origin
    b = pl["v0"]
    k = pl["u"]
    xd = pl["L"] * rng.normal(size=2)
    vd = pl["L"] / pl["tau"] * rng.normal(size=2)
    xa, va = xd + a, vd + b
    if kind == "external":
        u = k * rng.uniform(0.05, 0.45)
        ud = k - u
    else:
        u = k * 10 ** rng.uniform(-1, 1)
        ud = u + k
    ua = rng.uniform(u, ud) if with_accel else u
    if not ua < ud:
        ua = u
    return xa, va, ua, xd, vd, ud, pl["mu"], (u if with_accel else None)


def reaching_players(seed=11, n_players=120):
    """n_players random players (a tenth undamped, a tenth nearly undamped) plus the same
    geometry at 1e-7 and 1e7 (time scale 1)."""
    rng = np.random.default_rng(seed)
    players = []
    for i in range(n_players):
        # a fixed share of undamped and nearly undamped players
        mu = None
        if i % 10 == 0:
            mu = 0.0
        elif i % 10 == 1:
            mu = "tiny"
        pl = random_player(rng, mu=None if mu == "tiny" else mu)
        if mu == "tiny":
            pl["mu"] = float(10 ** rng.uniform(-12, -6)) / pl["tau"]
        players.append(pl)
    # extreme scales: the same geometry at 1e-7 and 1e7 (time scale 1)
    for s in (1e-7, 1e7):
        players.append(dict(x0=np.array([0.3, -1.1]) * s, v0=np.array([3.0, 1.5]) * s, u=1.7 * s, mu=0.8, L=s, tau=1.0))
    return players, rng


def region_states(c2, seed=7):
    """(state, extent, resolution) triples for the region-map checks: near the state c2
    (paper case 2), a fast defender just behind a slow attacker, and generic states."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(18):  # around case 2
        st = state(c2["xa"] + 0.05 * rng.normal(size=2), c2["va"] + 0.15 * rng.normal(size=2), 1.0,
                   c2["xd"] + 0.05 * rng.normal(size=2), c2["vd"] + 0.25 * rng.normal(size=2),
                   rng.uniform(1.6, 2.6), rng.uniform(0.6, 1.6))
        h = rng.uniform(0.3, 0.6)
        out.append((st, (st["xa"][0] - h, st["xa"][0] + h, st["xa"][1] - h, st["xa"][1] + h), 32))
    for _ in range(20):  # fast defender just behind a slow attacker
        ang = rng.uniform(0, 2 * np.pi)
        n_ = np.array([np.cos(ang), np.sin(ang)])
        perp = np.array([-n_[1], n_[0]])
        xa = rng.normal(size=2)
        va = 0.1 * rng.normal(size=2)
        dist = rng.uniform(0.2, 0.5)
        xd = xa - dist * n_ + rng.choice([-1.0, 1.0]) * rng.uniform(0.06, 0.2) * perp
        vd = rng.uniform(1.0, 2.5) * n_ + 0.1 * rng.normal(size=2)
        mu = 0.0 if rng.uniform() < 0.2 else rng.uniform(0.3, 2.0)
        st = state(xa, va, 1.0, xd, vd, rng.uniform(1.5, 2.6), mu)
        h = rng.uniform(0.3, 0.6)
        out.append((st, (xa[0] - h, xa[0] + h, xa[1] - h, xa[1] + h), 32))
    for _ in range(14):  # generic
        ua = rng.uniform(0.3, 1.0)
        st = state(rng.normal(size=2), rng.normal(size=2), ua, rng.normal(size=2), rng.normal(size=2),
                   ua * rng.uniform(1.2, 3.0), 0.0 if rng.uniform() < 0.2 else rng.uniform(0.2, 2.0))
        lo = np.minimum(st["xa"], st["xd"]) - 1.0
        hi = np.maximum(st["xa"], st["xd"]) + 1.0
        out.append((st, (lo[0], hi[0], lo[1], hi[1]), 24))
    return out


def cell_centres(extent, n):
    """Centres (n, n, 2) of the cells of an n x n grid over extent (x0, x1, y0, y1)."""
    x0, x1, y0, y1 = extent
    x = x0 + (x1 - x0) * (np.arange(n) + 0.5) / n
    y = y0 + (y1 - y0) * (np.arange(n) + 0.5) / n
    X, Y = np.meshgrid(x, y)
    return np.stack([X, Y], axis=-1)


def exact_l_states(seed, n):
    """n game states for the exact L checks (tests/test_exact_l.py): u_A = 1, u_D cycling
    over {1.5, 2, 3}, mu over {0, 0.5, 1, 2}, positions N(0, 1), the defender's velocity
    N(0, 0.8^2); the attacker ordinary (velocity N(0, 0.8^2)) or fast (|v_A| log-uniform
    in [1 / mu, 15 / mu], in [1, 15] when mu = 0) in alternating blocks of twelve; the
    target uniform in [-1.5, 1.5]^2."""
    rng = np.random.default_rng(seed)
    mus, uds = (0.0, 0.5, 1.0, 2.0), (1.5, 2.0, 3.0)
    out = []
    for i in range(n):
        mu, ud = mus[i % 4], uds[(i // 4) % 3]
        xa, xd = rng.normal(size=2), rng.normal(size=2)
        if (i // 12) % 2 == 0:
            va = 0.8 * rng.normal(size=2)
        else:
            m = mu if mu > 0 else 1.0
            speed = 10 ** rng.uniform(0.0, np.log10(15.0)) / m
            ang = rng.uniform(0, 2 * np.pi)
            va = speed * np.array([np.cos(ang), np.sin(ang)])
        vd = 0.8 * rng.normal(size=2)
        out.append(state(xa, va, 1.0, xd, vd, ud, mu, target=rng.uniform(-1.5, 1.5, 2)))
    return out


def behind_states(seed, n):
    """n states rich in R_III: a fast defender just behind a slow attacker, the target
    ahead of both (the setting of the paper's case 2)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        ang = rng.uniform(0, 2 * np.pi)
        n_ = np.array([np.cos(ang), np.sin(ang)])
        perp = np.array([-n_[1], n_[0]])
        xa = -rng.uniform(0.2, 0.6) * n_ + rng.uniform(-0.1, 0.1) * perp
        va = rng.uniform(0.0, 0.15) * n_ + 0.03 * rng.normal(size=2)
        xd = xa - rng.uniform(0.2, 0.45) * n_ + rng.uniform(-0.15, 0.15) * perp
        vd = rng.uniform(1.2, 2.0) * n_ + 0.1 * rng.normal(size=2)
        out.append(state(xa, va, 1.0, xd, vd, rng.uniform(1.8, 2.4), rng.uniform(0.6, 1.4)))
    return out
