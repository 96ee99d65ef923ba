"""The root family of docs/theory: Reaching times and the root family, solved two ways.
Nothing here imports ``dampedra``.

Every time the package computes is a root in t > 0 of

    F(t) = |a + b phi1(t)|^2 - (k phi2(t))^2

(reaching times: a = x0 - x, b = v0, k = u; tangency: a = xA0 - xD0, b = vA0 - vD0,
k = uA + uD or uD - uA).  The package isolates the roots with the s = phi1(t)
convexity argument of docs/theory: How the roots are isolated.  Neither solver here uses
that argument; both sample densely instead and walk down the derivatives.

``solve_family`` (40-digit, slow; ``reaching_times``, ``tangency``):

1. The horizon is the unique root T of the convex function
   g(t) = k phi2(t) - |b| phi1(t) - |a| (g(0) <= 0, g'(0) <= 0, g'' >= 0).  For
   t > T, k phi2 > |a| + |b| phi1 >= |a + b phi1|, so every root of F is <= T.
   (The closed-form horizon of docs/theory: Horizon is only an upper bound of T, and
   tests/test_tangency.py checks that.)
2. F'' is sampled in float64 on a grid of about 1,700 points in [0, T] (geometric near
   0, uniform elsewhere).  Each sign change is refined in x87 extended precision
   (numpy longdouble, 64-bit mantissa) by bisection.  These are the extrema of F'.
3. On each piece between consecutive zeros of F'', F' is monotone.  Its sign at the
   piece ends (longdouble, and mpmath whenever the longdouble value is within rounding
   of zero) gives the zeros of F', i.e. the local extrema of F, with their brackets.
   A pair of zeros of F' that are closer together than the grid step therefore cannot
   be missed: it is the "near-touching" case, and it shows up as an extremum of F'
   whose value has the other sign.  Each zero is refined by longdouble bisection.
4. On each piece between consecutive extrema of F, F is monotone.  The sign of F at
   the extrema is taken in mpmath (40 digits) whenever longdouble is not conclusive.
   Every sign change brackets exactly one root; the root is bisected in longdouble and
   then polished in mpmath by a bracketed Newton iteration until the step is below
   1e-30 relative (far below the 1e-25 the tests need).

Only the roots' final digits come from mpmath; mpmath's phi2 is evaluated by its series
when mu t is small, so its cancellation costs nothing.

Distance to degeneracy.  For each case ``deg`` is the smallest of
  |F(t_c)| / S(t_c)                        over the extrema t_c of F in (0, T], and
  max(|F(t_e)|, t_e |F'(t_e)|) / S(t_e)    over the extrema t_e of F' in (0, T],
with S(t) = (|a| + |b| phi1 + k phi2)^2.  The first is the relative distance to a
double root (the MRR boundary B_I / B_II for reaching times); the second to a triple
root (the cusp points).  Near the MRR boundary deg is about (distance to the
boundary) / (size of the isochrone).  Tests excuse a different root count only when
deg < DEG_BAND.

Root tolerance.  For a root t the package's float64 value cannot be better than the
conditioning of F at t.  ``dfu`` is a first-order bound (unit roundoff 1) of the
float64 error in evaluating F at t from the original inputs,
  2 r (|p| + |q| + (|v1| + |v2|) phi1 + r),  r = k phi2(t)
(p, q the two positions that a is the difference of; v1, v2 the velocities), so the
root moves by at most min(C eps dfu / |F'|, sqrt(2 C eps dfu / |F''|)).  Tests use
max(1e-12 t, that) with a fixed C; for well-conditioned roots that is 1e-12 t.

``family_roots`` (float64, fast; the slow classifier of ``regions`` and the L trace):
dF/dt sampled on a grid (geometric near 0, ``nt`` uniform steps up to a horizon found by
doubling), each sign change bisected (the extrema of F), then F bisected on every
monotone piece whose ends have opposite signs.  A pair of roots closer together than the
grid step is therefore not missed either.  + to - is an entering root, - to + a leaving
one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .kinematics import EPS, LD, M, phi_mp, phi_np

DEG_BAND = 1e-9

# Grid on [0, 1] (scaled by the horizon): geometric near 0 to catch roots and
# extrema at tiny t, uniform elsewhere.
_GRID = np.unique(
    np.concatenate([[0.0], np.geomspace(1e-15, 2e-3, 300), np.linspace(0.0, 1.0, 1401)[1:]])
)


# --------------------------------------------------------------------------------------
# solve_family: dense sampling, longdouble brackets, 40-digit polish
# --------------------------------------------------------------------------------------


def _derivs_np(ax, ay, bx, by, k, mu, t, dtype=np.float64, order=2):
    """F, F', F'' (as requested by order) for broadcastable numpy inputs."""
    em, p1, p2 = phi_np(t, mu, dtype)
    with np.errstate(all="ignore"):
        cx = ax + bx * p1
        cy = ay + by * p1
        r = k * p2
        out = [cx * cx + cy * cy - r * r]
        if order >= 1:
            cb = cx * bx + cy * by
            out.append(2 * (cb * em - k * k * p2 * p1))
        if order >= 2:
            out.append(2 * ((bx * bx + by * by) * em * em - mu * cb * em - k * k * (p1 * p1 + p2 * em)))
    return out


def _derivs_mp(par, t, scale=True):
    """F, F', F'', S for one case at mpf t; par = (ax, ay, bx, by, k, mu) as mpf.
    S is None unless scale."""
    ax, ay, bx, by, k, mu = par
    em, p1, p2 = phi_mp(t, mu)
    cx = ax + bx * p1
    cy = ay + by * p1
    r = k * p2
    cb = cx * bx + cy * by
    f0 = cx * cx + cy * cy - r * r
    f1 = 2 * (cb * em - k * k * p2 * p1)
    f2 = 2 * ((bx * bx + by * by) * em * em - mu * cb * em - k * k * (p1 * p1 + p2 * em))
    s = (M.sqrt(ax * ax + ay * ay) + M.sqrt(bx * bx + by * by) * p1 + k * p2) ** 2 if scale else None
    return f0, f1, f2, s


def _ld_to_mp(x):
    hi = float(x)
    lo = float(LD(x) - LD(hi))
    return M.mpf(hi) + M.mpf(lo)


def _bisect_ld(fun, lo, hi, slo, iters=72):
    """Vectorised bisection: fun(t) (longdouble array) changes sign on [lo, hi];
    slo is the sign at lo.  Returns (lo, hi) of the final bracket."""
    lo = lo.astype(LD).copy()
    hi = hi.astype(LD).copy()
    for _ in range(iters):
        mid = (lo + hi) / 2
        fm = fun(mid)
        same = np.sign(fm) == slo
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    return lo, hi


@dataclass
class FamilyResult:
    """Oracle roots for n cases.

    times: (n, 3) float64, ascending, NaN padded (the nearest doubles to the mpmath roots).
    count: (n,) number of roots (1 or 3).
    roots_mp: list of lists of mpf roots.
    deg: (n,) distance to degeneracy (see module docstring).
    f1, f2, dfu: (n, 3) |F'|, |F''| and the unit-roundoff F error bound at each root.
    extrema: list of lists of (t_c, F(t_c)) at the extrema of F, as floats.
    horizon: (n,) the horizon T.
    """

    times: np.ndarray
    count: np.ndarray
    roots_mp: list
    deg: np.ndarray
    f1: np.ndarray
    f2: np.ndarray
    dfu: np.ndarray
    extrema: list
    horizon: np.ndarray

    def tolerance(self, c=256.0, rel=1e-12):
        """Absolute tolerance per root, (n, 3): max(rel t, conditioning bound)."""
        with np.errstate(all="ignore"):
            d = c * EPS * self.dfu
            lin = d / self.f1
            quad = np.sqrt(2 * d / self.f2)
            cond = np.fmin(lin, quad)
        return np.fmax(rel * self.times, cond)


def solve_family(p, q, v1, v2, k1, k2, mu, chunk=1500):
    """Roots of F for a = p - q, b = v1 - v2, k = k1 + k2, per case.

    p, q, v1, v2: (n, 2) float64; k1, k2, mu: (n,) float64 (k > 0, mu >= 0).  The
    differences and the sum are formed exactly in mpmath for the final digits.
    """
    p, q, v1, v2 = (np.asarray(z, dtype=np.float64).reshape(-1, 2) for z in (p, q, v1, v2))
    n = p.shape[0]
    k1, k2, mu = (np.broadcast_to(np.asarray(z, dtype=np.float64), (n,)) for z in (k1, k2, mu))
    parts = []
    for s in range(0, n, chunk):
        sl = slice(s, min(n, s + chunk))
        parts.append(_solve_chunk(p[sl], q[sl], v1[sl], v2[sl], k1[sl], k2[sl], mu[sl]))
    return FamilyResult(
        times=np.concatenate([x.times for x in parts]),
        count=np.concatenate([x.count for x in parts]),
        roots_mp=sum((x.roots_mp for x in parts), []),
        deg=np.concatenate([x.deg for x in parts]),
        f1=np.concatenate([x.f1 for x in parts]),
        f2=np.concatenate([x.f2 for x in parts]),
        dfu=np.concatenate([x.dfu for x in parts]),
        extrema=sum((x.extrema for x in parts), []),
        horizon=np.concatenate([x.horizon for x in parts]),
    )


def _sign_changes(vals):
    """Per row, indices i with sign(vals[i]) != sign(vals[i+1]) (zeros count as +)."""
    s = vals >= 0
    return [np.nonzero(s[i, 1:] != s[i, :-1])[0] for i in range(vals.shape[0])]


def _solve_chunk(p, q, v1, v2, k1, k2, mu):
    n = p.shape[0]
    pl, ql, v1l, v2l = (z.astype(LD) for z in (p, q, v1, v2))
    al = pl - ql
    bl = v1l - v2l
    kl = k1.astype(LD) + k2.astype(LD)
    mul = mu.astype(LD)
    a64 = al.astype(np.float64)
    b64 = bl.astype(np.float64)
    k64 = kl.astype(np.float64)
    na = np.hypot(a64[:, 0], a64[:, 1])
    nb = np.hypot(b64[:, 0], b64[:, 1])

    # 1. horizon: root of the convex g(t) = k phi2 - |b| phi1 - |a|
    def g(t):
        _, p1, p2 = phi_np(t, mu)
        return k64 * p2 - nb * p1 - na

    hi = np.maximum.reduce([np.sqrt(2 * na / k64), 2 * nb / k64, np.full(n, 1e-300)])
    for _ in range(2100):
        bad = g(hi) <= 0
        if not bad.any():
            break
        hi = np.where(bad, hi * 2, hi)
    lo = np.zeros(n)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        pos = g(mid) > 0
        hi = np.where(pos, mid, hi)
        lo = np.where(pos, lo, mid)
    horizon = hi * (1 + 1e-9)

    mp_par = []
    for i in range(n):
        ax = M.mpf(p[i, 0]) - M.mpf(q[i, 0])
        ay = M.mpf(p[i, 1]) - M.mpf(q[i, 1])
        bx = M.mpf(v1[i, 0]) - M.mpf(v2[i, 0])
        by = M.mpf(v1[i, 1]) - M.mpf(v2[i, 1])
        kk = M.mpf(k1[i]) + M.mpf(k2[i])
        mp_par.append((ax, ay, bx, by, kk, M.mpf(mu[i])))

    def fld(order, idx):
        """longdouble F^(order) for cases idx, as a function of t (same shape as idx)."""

        def f(t):
            return _derivs_np(al[idx, 0], al[idx, 1], bl[idx, 0], bl[idx, 1], kl[idx], mul[idx], t, LD, order)[order]

        return f

    def scale_ld(idx, t, order):
        """Size of the terms of F^(order) (for deciding whether longdouble is conclusive)."""
        _, p1, p2 = phi_np(t, mul[idx], LD)
        A = np.hypot(a64[idx, 0], a64[idx, 1]).astype(LD) + np.hypot(b64[idx, 0], b64[idx, 1]).astype(LD) * p1
        B = np.hypot(b64[idx, 0], b64[idx, 1]).astype(LD)
        r = kl[idx] * p2
        if order == 0:
            return (A + r) ** 2
        return 2 * (A * B + kl[idx] * kl[idx] * p2 * p1) + 2 * (B * B + mul[idx] * A * B + kl[idx] ** 2 * (p1 * p1 + p2))

    def signs_at(order, idx, t):
        """Reliable signs of F^(order) at points t for cases idx (flat arrays)."""
        v = fld(order, idx)(t)
        sc = scale_ld(idx, t, order)
        s = np.where(v >= 0, 1, -1)
        unsure = np.abs(v) <= 1e-15 * sc
        vals = v.astype(np.float64)
        for j in np.nonzero(unsure)[0]:
            d = _derivs_mp(mp_par[idx[j]], _ld_to_mp(t[j]), False)
            s[j] = 1 if d[order] >= 0 else -1
            vals[j] = float(d[order])
        return s, vals

    grid = horizon[:, None] * _GRID[None, :]
    # 2. zeros of F'' (extrema of F') on the grid, refined in longdouble
    f2g = _derivs_np(a64[:, 0:1], a64[:, 1:2], b64[:, 0:1], b64[:, 1:2], k64[:, None], mu[:, None], grid)[2]
    ch = _sign_changes(f2g)
    idx = np.concatenate([np.full(len(c), i) for i, c in enumerate(ch)]).astype(int)
    pos = np.concatenate(ch).astype(int) if idx.size else np.zeros(0, int)
    if idx.size:
        lo = grid[idx, pos]
        hi = grid[idx, pos + 1]
        slo = np.where(f2g[idx, pos] >= 0, 1, -1)
        lo, hi = _bisect_ld(fld(2, idx), lo, hi, slo)
        s2roots = (lo + hi) / 2
    else:
        s2roots = np.zeros(0, LD)
    bnd2 = [[LD(0)] for _ in range(n)]
    for i, t in zip(idx, s2roots):
        bnd2[i].append(t)
    for i in range(n):
        bnd2[i].append(LD(horizon[i]))

    # 3. zeros of F' between consecutive zeros of F''
    fi = np.concatenate([np.full(len(b), i) for i, b in enumerate(bnd2)]).astype(int)
    ft = np.concatenate([np.array(b, dtype=LD) for b in bnd2])
    s1, v1vals = signs_at(1, fi, ft)
    # F'(0) = 2 a.b exactly: use its exact sign (0 counts as +, like the grid)
    starts = np.cumsum([0] + [len(b) for b in bnd2])
    lo_l, hi_l, sl_l, ci = [], [], [], []
    ext1 = [[] for _ in range(n)]  # extrema of F': (t, F'(t)) for the cusp measure
    for i in range(n):
        sgn = s1[starts[i] : starts[i + 1]]
        ts = ft[starts[i] : starts[i + 1]]
        for j in range(1, len(ts) - 1):
            ext1[i].append(ts[j])
        for j in range(len(ts) - 1):
            if sgn[j] != sgn[j + 1]:
                lo_l.append(ts[j])
                hi_l.append(ts[j + 1])
                sl_l.append(sgn[j])
                ci.append(i)
    crit = [[] for _ in range(n)]
    if ci:
        ci = np.array(ci)
        lo, hi = _bisect_ld(fld(1, ci), np.array(lo_l, LD), np.array(hi_l, LD), np.array(sl_l))
        for i, t in zip(ci, (lo + hi) / 2):
            crit[i].append(t)

    # 4. signs of F at the extrema of F, roots between them
    bnd0 = [[LD(0)] + sorted(crit[i]) + [LD(horizon[i])] for i in range(n)]
    fi = np.concatenate([np.full(len(b), i) for i, b in enumerate(bnd0)]).astype(int)
    ft = np.concatenate([np.array(b, dtype=LD) for b in bnd0])
    s0, f0vals = signs_at(0, fi, ft)
    starts = np.cumsum([0] + [len(b) for b in bnd0])
    lo_l, hi_l, sl_l, ri = [], [], [], []
    deg = np.full(n, np.inf)
    extrema = [[] for _ in range(n)]
    for i in range(n):
        sgn = s0[starts[i] : starts[i + 1]].copy()
        ts = bnd0[i]
        sgn[0] = 1  # F(0) = |a|^2 > 0
        for j in range(1, len(ts) - 1):
            t = ts[j]
            if t <= 0 or t >= horizon[i] / (1 + 1e-9):
                continue
            f0, f1_, f2_, sc = _derivs_mp(mp_par[i], _ld_to_mp(t))
            extrema[i].append((float(t), float(f0)))
            sgn[j] = 1 if f0 >= 0 else -1
            deg[i] = min(deg[i], float(abs(f0) / sc))
        for t in ext1[i]:
            if t <= 0 or t >= horizon[i] / (1 + 1e-9):
                continue
            tm = _ld_to_mp(t)
            f0, f1_, f2_, sc = _derivs_mp(mp_par[i], tm)
            deg[i] = min(deg[i], float(max(abs(f0), tm * abs(f1_)) / sc))
        for j in range(len(ts) - 1):
            if sgn[j] != sgn[j + 1]:
                lo_l.append(ts[j])
                hi_l.append(ts[j + 1])
                sl_l.append(sgn[j])
                ri.append(i)
    ri = np.array(ri, dtype=int)
    roots_mp = [[] for _ in range(n)]
    if ri.size:
        lo0 = np.array(lo_l, LD)
        hi0 = np.array(hi_l, LD)
        sl = np.array(sl_l)
        lo, hi = _bisect_ld(fld(0, ri), lo0, hi0, sl)
        for m in range(ri.size):
            i = ri[m]
            roots_mp[i].append(
                _polish(mp_par[i], _ld_to_mp(lo0[m]), _ld_to_mp(hi0[m]), _ld_to_mp((lo[m] + hi[m]) / 2), int(sl[m]))
            )

    times = np.full((n, 3), np.nan)
    f1 = np.full((n, 3), np.nan)
    f2 = np.full((n, 3), np.nan)
    dfu = np.full((n, 3), np.nan)
    count = np.array([len(r) for r in roots_mp])
    amag = np.hypot(p[:, 0], p[:, 1]) + np.hypot(q[:, 0], q[:, 1])
    bmag = np.hypot(v1[:, 0], v1[:, 1]) + np.hypot(v2[:, 0], v2[:, 1])
    for i in range(n):
        for j, t in enumerate(sorted(roots_mp[i])[:3]):
            times[i, j] = float(t)
            f0, d1, d2, _ = _derivs_mp(mp_par[i], t, False)
            _, p1, p2 = phi_mp(t, mp_par[i][5])
            r = float(mp_par[i][4] * p2)
            f1[i, j] = abs(float(d1))
            f2[i, j] = abs(float(d2))
            dfu[i, j] = 2 * r * (amag[i] + bmag[i] * float(p1) + r)
        roots_mp[i] = sorted(roots_mp[i])
    return FamilyResult(times, count, roots_mp, deg, f1, f2, dfu, extrema, horizon)


def _polish(par, lo, hi, t, slo):
    """Bracketed Newton in mpmath: F changes sign on [lo, hi], sign slo at lo."""
    tiny = M.mpf(10) ** (-30)
    for _ in range(300):
        f0, f1, _, _ = _derivs_mp(par, t, False)
        if f0 == 0:
            return t
        if (f0 > 0) == (slo > 0):
            lo = t
        else:
            hi = t
        nt = t - f0 / f1 if f1 != 0 else None
        if nt is None or not (lo < nt < hi):
            nt = (lo + hi) / 2
        if abs(nt - t) <= tiny * abs(t) or hi - lo <= tiny * abs(hi):
            return nt
        t = nt
    raise RuntimeError("oracle: root polish did not converge")


# --------------------------------------------------------------------------------------
# convenience wrappers
# --------------------------------------------------------------------------------------


def reaching_times(x0, v0, u, mu, points):
    """Oracle reaching times of points (n, 2) for one player (or per-point players:
    x0, v0 may be (n, 2) and u, mu (n,))."""
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    n = points.shape[0]
    x0 = np.broadcast_to(np.asarray(x0, dtype=np.float64), (n, 2))
    v0 = np.broadcast_to(np.asarray(v0, dtype=np.float64), (n, 2))
    return solve_family(x0, points, v0, np.zeros((n, 2)), u, np.zeros(n), mu)


def tangency(xa, va, ua, xd, vd, ud, mu, kind):
    """Oracle tangency roots for (n,) games; kind 'external' or 'internal'."""
    xa, va, xd, vd = (np.asarray(z, dtype=np.float64).reshape(-1, 2) for z in (xa, va, xd, vd))
    n = xa.shape[0]
    ua = np.broadcast_to(np.asarray(ua, dtype=np.float64), (n,))
    ud = np.broadcast_to(np.asarray(ud, dtype=np.float64), (n,))
    if kind == "external":
        k2 = ua
    elif kind == "internal":
        k2 = -ua
    else:
        raise ValueError(kind)
    return solve_family(xa, xd, va, vd, ud, k2, mu)




# --------------------------------------------------------------------------------------
# family_roots: float64 dense sampling of dF/dt (fast, for the classifier)
# --------------------------------------------------------------------------------------

NT = 512  # default uniform samples of a root family up to its horizon


def family_horizon(amax, bmax, kmin, mu):
    """T with kmin phi2(T) > amax + bmax phi1(T): every root of every row lies below it
    (k phi2 - |b| phi1 - |a| is convex in t and <= 0 at 0, so once positive it stays so).
    Doubling from 1e-3 (1 + amax)."""
    T = 1e-3 * (1.0 + amax)
    while True:
        _, p1, p2 = phi_np(np.array([T]), mu)
        if kmin * p2[0] > amax + bmax * p1[0]:
            return T
        T *= 2.0


def _bisect(fun, lo, hi, pos_lo, iters):
    """Vectorised bisection of fun(rows-masked t) for brackets [lo, hi]; pos_lo: sign at lo."""
    lo = lo.copy()
    hi = hi.copy()
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        same = (fun(mid) > 0) == pos_lo
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    return 0.5 * (lo + hi)


def family_roots(a, b, k, mu, nt=NT, chunk=None):
    """Roots in t > 0 of F(t) = |a + b phi1(t)|^2 - (k phi2(t))^2, per row (float64).

    The horizon and the grid are shared by all rows (from the largest |a| and |b| and the
    smallest k): pass points of one scale (a map's cells, a probe circle, a ray), or a
    near point's pair of extrema may fall inside one grid step of a far point's grid.

    a: (n, 2); b: (2,) or (n, 2); k: scalar or (n,); mu a scalar.  Returns (times (n, 3)
    NaN padded, count (n,), entering (n, 3) bool).  Rows are sampled ``chunk`` at a time
    (default: about 2^20 grid values per chunk).
    """
    if chunk is None:
        chunk = max(64, 2**20 // nt)
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    n = a.shape[0]
    b = np.ascontiguousarray(np.broadcast_to(np.asarray(b, dtype=np.float64), (n, 2)))
    k = np.ascontiguousarray(np.broadcast_to(np.asarray(k, dtype=np.float64), (n,)))
    times = np.full((n, 3), np.nan)
    entering = np.zeros((n, 3), dtype=bool)
    count = np.zeros(n, dtype=np.int64)
    if n == 0:
        return times, count, entering
    T = family_horizon(float(np.max(np.hypot(a[:, 0], a[:, 1]))), float(np.max(np.hypot(b[:, 0], b[:, 1]))),
                       float(np.min(k)), mu)
    tg = np.unique(np.concatenate([[0.0], np.geomspace(1e-12 * T, 1e-2 * T, 48), np.linspace(0.0, T, nt + 1)]))
    em, p1, p2 = phi_np(tg, mu)

    def F(idx, t):
        _, q1, q2 = phi_np(t, mu)
        cx = a[idx, 0] + b[idx, 0] * q1
        cy = a[idx, 1] + b[idx, 1] * q1
        r = k[idx] * q2
        return cx * cx + cy * cy - r * r

    def dF(idx, t):  # (dF/dt) / 2
        e, q1, q2 = phi_np(t, mu)
        cx = a[idx, 0] + b[idx, 0] * q1
        cy = a[idx, 1] + b[idx, 1] * q1
        return (cx * b[idx, 0] + cy * b[idx, 1]) * e - k[idx] ** 2 * q2 * q1

    # 1. sign changes of dF/dt on the grid bracket the extrema of F
    I, J, S = [], [], []
    for s in range(0, n, chunk):
        sl = slice(s, min(n, s + chunk))
        ar, br, kr = a[sl], b[sl], k[sl]
        cx = ar[:, 0, None] + br[:, 0, None] * p1
        cy = ar[:, 1, None] + br[:, 1, None] * p1
        pos = (cx * br[:, 0, None] + cy * br[:, 1, None]) * em > (kr ** 2)[:, None] * (p2 * p1)
        i, j = np.nonzero(pos[:, 1:] != pos[:, :-1])
        I.append(i + s)
        J.append(j)
        S.append(pos[i, j])
    i, j, spos = np.concatenate(I), np.concatenate(J), np.concatenate(S)
    tc = _bisect(lambda t: dF(i, t), tg[j], tg[j + 1], spos, 32) if i.size else np.zeros(0)
    # 2. F is monotone between consecutive piece ends (0, the extrema, the horizon)
    er = np.concatenate([np.arange(n), i, np.arange(n)])
    et = np.concatenate([np.zeros(n), tc, np.full(n, T)])
    order = np.lexsort((et, er))
    er, et = er[order], et[order]
    ef = F(er, et)
    c = np.nonzero((er[1:] == er[:-1]) & ((ef[1:] > 0) != (ef[:-1] > 0)))[0]
    if c.size == 0:
        return times, count, entering
    rr = er[c]
    plo = ef[c] > 0
    root = _bisect(lambda t: F(rr, t), et[c], et[c + 1], plo, 50)
    first = np.searchsorted(rr, rr, side="left")
    rank = np.arange(rr.size) - first
    assert rank.max() < 3, "more than three roots: the reference is broken"
    times[rr, rank] = root
    entering[rr, rank] = plo
    np.add.at(count, rr, 1)
    return times, count, entering
