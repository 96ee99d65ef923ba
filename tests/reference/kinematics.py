"""Kinematics of one player, written from the paper (Lemma 1, eq. (ts), eq. (boundary),
eq. (motion)) in mpmath and NumPy.  Nothing here imports ``dampedra``.

phi1(t) = (1 - e^{-mu t}) / mu and phi2(t) = (t - phi1(t)) / mu (t and t^2 / 2 when
mu = 0).  In NumPy both come from their Taylor series t^k sum (-x)^n / (n + k)!
(x = mu t) below x = 0.05, so t - phi1 never cancels; in mpmath guard digits absorb
the cancellation (``phi_mp``).
"""

from __future__ import annotations

import math

import numpy as np
from mpmath.ctx_mp import MPContext

DPS = 40
M = MPContext()
M.dps = DPS

LD = np.longdouble
EPS = float(np.finfo(np.float64).eps)


# --------------------------------------------------------------------------------------
# phi1, phi2
# --------------------------------------------------------------------------------------


_SERIES_TERMS = 16
_INV_FACT = {
    dt: (np.array([dt(1) / dt(math.factorial(n + 1)) for n in range(_SERIES_TERMS)], dtype=dt),
         np.array([dt(1) / dt(math.factorial(n + 2)) for n in range(_SERIES_TERMS)], dtype=dt))
    for dt in (np.float64, np.longdouble)
}


def phi_np(t, mu, dtype=np.float64):
    """exp(-mu t), phi1(t), phi2(t) in numpy (float64 or longdouble), elementwise.

    Direct formulas where mu t >= 0.05 (t - phi1 then loses at most 1.6 digits) and the
    Taylor series t^2 sum (-x)^n / (n + 2)! (x = mu t) below; at x = 0.05 sixteen terms
    are below 1e-21.  mu may be a scalar or an array broadcastable against t.
    """
    t = np.asarray(t, dtype=dtype)
    if np.ndim(mu) == 0:
        mu = dtype(mu)
        if mu == 0:
            return np.ones_like(t), t.copy(), t * t / dtype(2)
        x = mu * t
        em1 = np.expm1(-x)
        em = np.exp(-x)  # not em1 + 1: that cancels to 0 for large x
        phi1 = -em1 / mu
        phi2 = (t - phi1) / mu
    else:
        t, mu = np.broadcast_arrays(t, np.asarray(mu, dtype=dtype))
        x = mu * t
        with np.errstate(all="ignore"):  # mu = 0 rows: the series below
            em1 = np.expm1(-x)
            em = np.exp(-x)
            phi1 = -em1 / mu
            phi2 = (t - phi1) / mu
    small = x < 0.05
    if np.any(small):
        f1, f2 = _INV_FACT[dtype]
        xs = -x[small]
        ts = t[small]
        s1 = np.zeros_like(xs)
        s2 = np.zeros_like(xs)
        for n in range(_SERIES_TERMS - 1, -1, -1):
            s1 = s1 * xs + f1[n]
            s2 = s2 * xs + f2[n]
        phi1 = np.array(phi1)
        phi2 = np.array(phi2)
        phi1[small] = ts * s1
        phi2[small] = ts * ts * s2
    return em, phi1, phi2


def phi_mp(t, mu):
    """(exp(-mu t), phi1, phi2) as mpf at the context's working precision (M.dps, 40
    digits unless raised with ``M.workdps``); exact inputs are floats or mpf.

    x = mu t below 1: expm1 with 10 + log10(1 / x) guard digits, which absorb the
    cancellation of t - phi1 (the series t^2 sum (-x)^n / (n + 2)! where x < 1e-100);
    x from 1 on: exp(-x) itself with 10 guard digits (1 - e^{-x} and t - phi1 then lose
    under one digit, and e^{-x} is not formed as expm1 + 1, which cancels).
    """
    t = M.mpf(t)
    mu = M.mpf(mu)
    if mu == 0:
        return M.mpf(1), t, t * t / 2
    xf = float(mu * t)
    # x = mu t is formed inside each block, at the raised precision: rounded to the working
    # precision it would cost t - phi1 all of its digits below 10^-dps / x
    if xf < 1e-100:
        with M.extradps(10):
            x = mu * t
            s1 = M.mpf(0)
            s2 = M.mpf(0)
            term = M.mpf(1)  # (-x)^n / n!
            n = 0
            tiny = M.mpf(10) ** (-M.dps - 5)
            while abs(term) >= tiny:
                s1 += term / (n + 1)
                s2 += term / ((n + 1) * (n + 2))
                n += 1
                term = term * (-x) / n
            em, p1, p2 = M.exp(-x), t * s1, t * t * s2
    elif xf < 1:
        with M.extradps(10 + int(-math.log10(xf))):
            em1 = M.expm1(-(mu * t))
            p1 = -em1 / mu
            p2 = (t - p1) / mu
            em = em1 + 1
    else:
        with M.extradps(10):
            em = M.exp(-(mu * t))
            p1 = (1 - em) / mu
            p2 = (t - p1) / mu
    return +em, +p1, +p2


def phi1_mp(t, mu):
    return phi_mp(t, mu)[1]


def phi2_mp(t, mu):
    return phi_mp(t, mu)[2]


def grow_mp(t, mu):
    """(e^{mu t} - 1) / mu (t when mu = 0): the speed lost to full braking, per unit thrust."""
    t = M.mpf(t)
    mu = M.mpf(mu)
    return t if mu == 0 else M.expm1(mu * t) / mu


# --------------------------------------------------------------------------------------
# isochrones, Normal trajectories, the root family at one point
# --------------------------------------------------------------------------------------


def isochrone_mp(x0, v0, u, mu, t):
    """Centre (2 mpf) and radius (mpf) of the isochrone at t (paper Lemma 1)."""
    _, p1, p2 = phi_mp(t, mu)
    c = [M.mpf(x0[i]) + M.mpf(v0[i]) * p1 for i in range(2)]
    return c, M.mpf(u) * p2


def centre_np(x0, v0, mu, t):
    """Isochrone centres x0 + v0 phi1(t) in float64, shape t.shape + (2,)."""
    _, p1, _ = phi_np(t, mu)
    return np.asarray(x0, float) + np.asarray(v0, float) * np.asarray(p1)[..., None]


def normal_state_mp(x0, v0, u, mu, heading, t):
    """Position and velocity (lists of mpf) under a Normal strategy (constant heading)."""
    em, p1, p2 = phi_mp(t, mu)
    th = M.mpf(heading)
    e = [M.cos(th), M.sin(th)]
    u = M.mpf(u)
    x = [M.mpf(x0[i]) + M.mpf(v0[i]) * p1 + u * e[i] * p2 for i in range(2)]
    v = [M.mpf(v0[i]) * em + u * e[i] * p1 for i in range(2)]
    return x, v


def closed_form_mp(x0, v0, acc, mu, t):
    """Position and velocity under a constant acceleration vector acc, in mpmath."""
    em, p1, p2 = phi_mp(t, mu)
    x = [M.mpf(x0[i]) + M.mpf(v0[i]) * p1 + M.mpf(acc[i]) * p2 for i in range(2)]
    v = [M.mpf(v0[i]) * em + M.mpf(acc[i]) * p1 for i in range(2)]
    return x, v


def family_mp(a, b, k, mu, t):
    """F(t) = |a + b phi1|^2 - (k phi2)^2; a, b pairs of numbers or mpf
    (docs/theory: Reaching times and the root family)."""
    _, p1, p2 = phi_mp(t, mu)
    a = [M.mpf(z) for z in a]
    b = [M.mpf(z) for z in b]
    return (a[0] + b[0] * p1) ** 2 + (a[1] + b[1] * p1) ** 2 - (M.mpf(k) * p2) ** 2


def arrival_mp(x0, v0, u, mu, x, t):
    """At a reaching time t of point x: heading e, arrival velocity v_f, v_f . e, radius."""
    em, p1, p2 = phi_mp(t, mu)
    c = [M.mpf(x0[i]) + M.mpf(v0[i]) * p1 for i in range(2)]
    r = M.mpf(u) * p2
    d = [M.mpf(x[i]) - c[i] for i in range(2)]
    nd = M.sqrt(d[0] ** 2 + d[1] ** 2)
    e = [d[0] / nd, d[1] / nd]
    vf = [M.mpf(v0[i]) * em + M.mpf(u) * e[i] * p1 for i in range(2)]
    return e, vf, vf[0] * e[0] + vf[1] * e[1], r


# --------------------------------------------------------------------------------------
# barrier time, cusp time, the MRR boundary
# --------------------------------------------------------------------------------------


def barrier_time_mp(v0, u, mu):
    """t_s of paper eq. (ts); |v0| / u when mu = 0."""
    s = M.sqrt(M.mpf(v0[0]) ** 2 + M.mpf(v0[1]) ** 2)
    u = M.mpf(u)
    mu = M.mpf(mu)
    if mu == 0:
        return s / u
    return M.log1p(mu * s / u) / mu


def cusp_time_mp(v0, u, mu):
    """t_u from the paper's equation d x / d t = 0 on the boundary, solved by bisection.

    (u / mu) (t - phi1) e^{mu t} u / M = M e^{-mu t},  M^2 = |v0|^2 - q^2,
    q = (u / mu)(e^{mu t} - 1); i.e. G(t) = u^2 phi2 e^{2 mu t} - M^2 = 0, G increasing,
    G(0) = -|v0|^2 < 0 and G(t_s) = u^2 phi2 e^{2 mu t_s} > 0.
    """
    s2 = M.mpf(v0[0]) ** 2 + M.mpf(v0[1]) ** 2
    if s2 == 0:
        return M.mpf(0)
    u = M.mpf(u)
    mu_ = M.mpf(mu)

    def G(t):
        em, p1, p2 = phi_mp(t, mu_)
        q = u * grow_mp(t, mu_)
        return u * u * p2 / (em * em) - (s2 - q * q)

    lo, hi = M.mpf(0), barrier_time_mp(v0, u, mu)
    for _ in range(400):
        mid = (lo + hi) / 2
        if G(mid) < 0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= hi * M.mpf(10) ** (-M.dps + 3):
            break
    return (lo + hi) / 2


def mrr_boundary_np(x0, v0, u, mu, t):
    """Both branches of the MRR boundary, paper eq. (boundary) + eq. (motion), float64.

    Returns (points, headings) of shape (2, len(t), 2) for t in [0, t_s]; branch 0 takes
    the upper signs (sin has +, cos has -), branch 1 the lower.
    """
    t = np.asarray(t, dtype=np.float64)
    x0 = np.asarray(x0, dtype=np.float64)
    v0 = np.asarray(v0, dtype=np.float64)
    s2 = float(v0 @ v0)
    em, p1, p2 = phi_np(t, mu)
    with np.errstate(all="ignore"):
        q = u * t if mu == 0 else u * np.expm1(mu * t) / mu
    m = np.sqrt(np.maximum(s2 - q * q, 0.0))
    pts = np.empty((2, t.size, 2))
    hdg = np.empty((2, t.size, 2))
    for br, sg in enumerate((1.0, -1.0)):
        sin = (-v0[1] * q + sg * v0[0] * m) / s2
        cos = (-v0[0] * q - sg * v0[1] * m) / s2
        hdg[br, :, 0] = cos
        hdg[br, :, 1] = sin
        pts[br, :, 0] = x0[0] + v0[0] * p1 + u * cos * p2
        pts[br, :, 1] = x0[1] + v0[1] * p1 + u * sin * p2
    return pts, hdg


def mrr_boundary_mp(x0, v0, u, mu, t, branch):
    """One boundary point (2 mpf) of branch 0 (+) or 1 (-) at parameter t."""
    s2 = M.mpf(v0[0]) ** 2 + M.mpf(v0[1]) ** 2
    u_ = M.mpf(u)
    mu_ = M.mpf(mu)
    t = M.mpf(t)
    q = u_ * grow_mp(t, mu_)
    m = M.sqrt(max(s2 - q * q, M.mpf(0)))
    sg = 1 if branch == 0 else -1
    vx, vy = M.mpf(v0[0]), M.mpf(v0[1])
    sin = (-vy * q + sg * vx * m) / s2
    cos = (-vx * q - sg * vy * m) / s2
    _, p1, p2 = phi_mp(t, mu_)
    return [M.mpf(x0[0]) + vx * p1 + u_ * cos * p2, M.mpf(x0[1]) + vy * p1 + u_ * sin * p2]


# --------------------------------------------------------------------------------------
# one-dimensional root finding in mpmath
# --------------------------------------------------------------------------------------


def bisect_mp(f, lo, hi, rel=1e-30):
    """Root of f on [lo, hi] (sign change required) by mpmath bisection."""
    lo, hi = M.mpf(lo), M.mpf(hi)
    flo = f(lo)
    if flo == 0:
        return lo
    if (flo > 0) == (f(hi) > 0):
        raise ValueError("bisect_mp: no sign change")
    while hi - lo > rel * abs(hi):
        mid = (lo + hi) / 2
        fm = f(mid)
        if fm == 0:
            return mid
        if (fm > 0) == (flo > 0):
            lo = mid
        else:
            hi = mid
    return (lo + hi) / 2
