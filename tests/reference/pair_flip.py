"""The feasible terminal points along the curve L by the exact pair-flip rule, traced
densely (docs/theory: The curve L, Feasible terminal points, items 1 and 2 on L).
Nothing here imports ``dampedra``; it is written from docs/theory and the definitions in
``regions``, not from the package's solver.

The trace
---------
L is the set of intersection points of the two full-thrust isochrones at times t from
the first external tangency to T* (both branches, ``l_trace.l_points``), on the pieces
where the circles meet: [te1, min(te2, T*)] and [te3, T*] when a third external
tangency comes before T*.  At a point x of L at time t both players reach x at t: the
attacker root nearest t and the defender root nearest t are the coinciding pair (j, k).
The side predicate (``side``) is evaluated with that one pair ordered both ways, every
other root fixed:

* ADR: some attacker root below T* with an even number of defender roots before it (x
  outside the defender's disk at that root: F_D starts positive and every root flips
  its sign);
* else R_III: the defender has three roots, some entering attacker root (the paper's
  index 0, 1 or 3) lies in (t_D1, t_D2), an odd number of attacker roots lie before
  t_D2 (x in the attacker's disk at t_D2, i.e. u_hat <= u_A) and t_D2 < T*(u_hat),
  u_hat = |x - c_A(t_D2)| / phi2(t_D2) capped at u_A (automatic where the pair is t_D2
  itself: u_hat = u_A and t_D2 = t < T* there);
* else CAPTURE.

The kind of the L point (``kinds``) is "ADR" where the two orders give ADR and CAPTURE
(the point bounds the ADR against the capture region), "MRR" where either gives R_III
(the point is in the closure of R_III), otherwise None (not a terminal point: ADR on
both sides, an interior point of W, or capture on both sides).  With
``include_r_iii=False`` R_III never counts.

``trace`` samples every piece of each branch at ``n`` cosine-spaced times, finds every
change of kind between neighbours and refines it by multisection in t to 1e-13
relative (an event; changes that the finer samples reveal inside a bracket are refined
too), splits each branch into runs of one kind, and on every feasible run minimises
the distance to the target: golden section from every local minimum of the samples,
and both run ends (corners).

The roots
---------
``structured_roots`` solves F(t) = |a + b phi1|^2 - (k phi2)^2 = 0 (docs/theory:
Reaching times and the root family) per row without sampling, from the fact proved in
docs/theory: How the roots are isolated: F has at most two critical points, at most one
on each side of the cusp time t_u (the zero of k^2 (phi1^2 + phi2) - |b|^2 e^{-2 mu t},
which increases in t).  So the critical points are found by a bracketed Newton
iteration on each side of t_u (the sign of F' at 0, t_u and the horizon tells which
exist), and each root on its own monotone piece between them.  This is not the
package's code (it iterates in t with F' and F'' in double precision, bracketed
Newton with bisection fallback, and no certified stops); ``tests/test_reference.py``
checks it against the 40-digit ``roots.solve_family`` and the dense ``family_roots``.
At every traced point the known root t must be among the roots of both players
(``Trace.worst_pair_gap`` reports the largest miss).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .kinematics import phi_np
from .l_trace import l_points
from .regions import scale_of
from .roots import family_roots

ADR_KIND, MRR_KIND = "ADR", "MRR"
SIDE_CAPTURE, SIDE_ADR, SIDE_R_III = 0, 1, 3
KIND_CODES = {0: None, 1: ADR_KIND, 2: MRR_KIND}

N_TRACE = 3000  # samples per piece of each branch
EVENT_REL = 1e-13  # events refined to this relative width in t
_SECT = 64  # multisection: intervals per bracket and round


# --------------------------------------------------------------------------------------
# roots of the family, per row, without sampling
# --------------------------------------------------------------------------------------


def _newton_bracketed(fun, idx, lo, hi, pos_lo, x0=None, rounds=1, maxit=300):
    """Zeros of fun on brackets [lo, hi] (fun(lo) > 0 where pos_lo), vectorised over rows.

    fun(idx, t) -> (f, df).  Rows without a start x0 inside their bracket first narrow
    it by ``rounds`` rounds of 15 samples.  Then a Newton step where it stays inside the
    bracket and is at most half the step before the last one, a bisection otherwise (the
    safeguard of the classic rtsafe); stops where Newton's correction is below 4e-15
    relative (the last correction is applied) or the bracket is a few ulps wide."""
    lo = np.array(lo, dtype=np.float64)
    hi = np.array(hi, dtype=np.float64)
    pos_lo = np.asarray(pos_lo, dtype=bool)
    x = 0.5 * (lo + hi)
    if x0 is not None:
        x0 = np.asarray(x0, dtype=np.float64)
        have = (x0 > lo) & (x0 < hi)
        x = np.where(have, x0, x)
    else:
        have = np.zeros(x.size, dtype=bool)
    frac = np.arange(1, 16) / 16.0
    ps = np.nonzero(~have)[0]
    for _ in range(rounds):
        if ps.size == 0:
            break
        l, h = lo[ps], hi[ps]
        tm = l[:, None] + (h - l)[:, None] * frac[None, :]
        fm = fun(np.repeat(idx[ps], frac.size), tm.reshape(-1))[0].reshape(tm.shape)
        flip = (fm > 0) != pos_lo[ps, None]  # past the zero
        first = np.where(flip.any(axis=1), np.argmax(flip, axis=1), frac.size)
        r = np.arange(ps.size)
        ext = np.concatenate([l[:, None], tm, h[:, None]], axis=1)
        lo[ps], hi[ps] = ext[r, first], ext[r, first + 1]
        x[ps] = 0.5 * (lo[ps] + hi[ps])
    dxold = hi - lo
    dx = dxold.copy()
    act = np.arange(x.size)
    for _ in range(maxit):
        if act.size == 0:
            break
        xa = x[act]
        f, df = fun(idx[act], xa)
        same = (f > 0) == pos_lo[act]
        la = np.where(same, xa, lo[act])
        ha = np.where(same, hi[act], xa)
        with np.errstate(all="ignore"):
            step = f / df
        nx = xa - step
        conv = np.abs(step) <= 4e-15 * np.abs(xa)  # Newton's own correction is below 20 ulps
        newton = (nx > la) & (nx < ha) & (np.abs(2.0 * step) <= np.abs(dxold[act]))
        nx = np.where(newton, nx, 0.5 * (la + ha))
        dxold[act] = dx[act]
        dx[act] = np.abs(nx - xa)
        done = (f == 0) | conv | (ha - la <= 4e-16 * np.abs(ha))
        nx = np.where((f == 0) | conv, np.clip(xa - np.nan_to_num(step), la, ha), nx)
        lo[act], hi[act], x[act] = la, ha, nx
        act = act[~done]
    return x


_CUSP_CACHE: dict = {}


def _cusp_time(bb, k, mu):
    """The zero t_u of k^2 (phi1^2 + phi2) - |b|^2 e^{-2 mu t} (increasing, -|b|^2 at 0),
    per row; 0 where b = 0."""
    bb = np.asarray(bb, dtype=np.float64)
    k = np.broadcast_to(np.asarray(k, dtype=np.float64), bb.shape).copy()

    def h(t):
        em, p1, p2 = phi_np(t, mu)
        return k * k * (p1 * p1 + p2) - bb * em * em

    hi = np.sqrt(bb) / np.maximum(k, 1e-300) + 1e-300
    for _ in range(4000):
        neg = h(hi) <= 0
        if not neg.any():
            break
        hi = np.where(neg, 2.0 * hi, hi)
    lo = np.zeros_like(hi)
    for _ in range(1100):
        mid = 0.5 * (lo + hi)
        if not np.any((mid > lo) & (mid < hi)):
            break
        pos = h(mid) > 0
        hi = np.where(pos, mid, hi)
        lo = np.where(pos, lo, mid)
    return np.where(bb > 0, hi, 0.0)


def structured_roots(a, b, k, mu, near=None):
    """Roots t > 0 of F(t) = |a + b phi1(t)|^2 - (k phi2(t))^2 per row.

    a: (n, 2); b: (2,) or (n, 2); k: scalar or (n,); mu a scalar >= 0; near: (n,) a
    time near one of the roots (the Newton start on its piece) or None.  Returns (times
    (n, 3) ascending NaN padded, count (n,), entering (n, 3) bool: F goes + to -)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    n = a.shape[0]
    b = np.ascontiguousarray(np.broadcast_to(np.asarray(b, dtype=np.float64), (n, 2)))
    k = np.ascontiguousarray(np.broadcast_to(np.asarray(k, dtype=np.float64), (n,)))
    mu = float(mu)
    times = np.full((n, 3), np.nan)
    entering = np.zeros((n, 3), dtype=bool)
    count = np.zeros(n, dtype=np.int64)
    if n == 0:
        return times, count, entering
    bb = b[:, 0] ** 2 + b[:, 1] ** 2
    na = np.hypot(a[:, 0], a[:, 1])
    nb = np.sqrt(bb)
    # docs/theory: Horizon (every root below it, F < 0 beyond), with a margin
    if mu > 0:
        T = (mu / k) * (na + nb / mu) + 2.0 / mu
    else:
        T = (nb + np.sqrt(bb + 2.0 * k * na)) / k
    T = T * 1.01 + 1e-300
    # t_u: one value when b and k are the same on every row
    if np.all(b == b[0]) and np.all(k == k[0]):
        key = (float(bb[0]), float(k[0]), mu)
        if key not in _CUSP_CACHE:
            if len(_CUSP_CACHE) > 4096:
                _CUSP_CACHE.clear()
            _CUSP_CACHE[key] = float(_cusp_time(bb[:1], k[:1], mu)[0])
        tu = np.full(n, _CUSP_CACHE[key])
    else:
        tu = _cusp_time(bb, k, mu)

    def g(idx, t):  # F' / 2 and F'' / 2
        em, p1, p2 = phi_np(t, mu)
        cx = a[idx, 0] + b[idx, 0] * p1
        cy = a[idx, 1] + b[idx, 1] * p1
        cb = cx * b[idx, 0] + cy * b[idx, 1]
        kk = k[idx] * k[idx]
        return cb * em - kk * p2 * p1, bb[idx] * em * em - mu * cb * em - kk * (p1 * p1 + p2 * em)

    def F(idx, t):
        em, p1, p2 = phi_np(t, mu)
        cx = a[idx, 0] + b[idx, 0] * p1
        cy = a[idx, 1] + b[idx, 1] * p1
        r = k[idx] * p2
        cb = cx * b[idx, 0] + cy * b[idx, 1]
        return cx * cx + cy * cy - r * r, 2.0 * (cb * em - k[idx] * k[idx] * p2 * p1)

    rows = np.arange(n)
    g0 = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]  # F'(0) / 2
    gu = g(rows, tu)[0]
    gT = g(rows, T)[0]
    crit = np.full((n, 2), np.nan)
    for side, (glo, ghi, lo, hi) in enumerate(((g0, gu, np.zeros(n), tu), (gu, gT, tu, T))):
        has = ((glo > 0) != (ghi > 0)) & (hi > lo)
        i = np.nonzero(has)[0]
        if i.size:
            crit[i, side] = _newton_bracketed(g, i, lo[i], hi[i], glo[i] > 0)
    # F on the piece ends 0, the critical points, T; a root on every piece with a sign change
    ends = np.concatenate([np.zeros((n, 1)), crit, T[:, None]], axis=1)  # (n, 4), NaN where none
    fe = np.full((n, 4), np.nan)
    fe[:, 0] = na * na
    for c in (1, 2, 3):
        i = np.nonzero(np.isfinite(ends[:, c]))[0]
        if i.size:
            fe[i, c] = F(i, ends[i, c])[0]
    # consecutive valid ends
    valid = np.isfinite(ends)
    order = np.argsort(~valid, axis=1, kind="stable")  # valid ends first, in their order
    E = np.take_along_axis(ends, order, axis=1)
    FE = np.take_along_axis(fe, order, axis=1)
    nv = valid.sum(axis=1)
    R, C = np.nonzero((np.arange(3)[None, :] < (nv - 1)[:, None])
                      & ((np.nan_to_num(FE[:, :-1]) > 0) != (np.nan_to_num(FE[:, 1:]) > 0)))
    if R.size == 0:
        return times, count, entering
    pos = FE[R, C] > 0
    root = _newton_bracketed(F, R, E[R, C], E[R, C + 1], pos, None if near is None else np.asarray(near)[R])
    first = np.searchsorted(R, R, side="left")
    rank = np.arange(R.size) - first
    assert rank.max() < 3, "more than three roots"
    times[R, rank] = root
    entering[R, rank] = pos
    np.add.at(count, R, 1)
    return times, count, entering


def player_roots(x0, v0, u, mu, pts, near=None):
    """Reaching times of points pts (n, 2) for one player: (times, count, entering);
    near: (n,) a time near one of the roots (points of L: their time) or None."""
    pts = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    return structured_roots(np.asarray(x0, float) - pts, np.asarray(v0, float), u, mu, near)


def tangency_roots(st, kind, u=None):
    """All tangency times of the isochrones (ascending), kind 'external' or 'internal'."""
    ua = st["ua"] if u is None else u
    k = st["ud"] + ua if kind == "external" else st["ud"] - ua
    t, c, _ = structured_roots((st["xa"] - st["xd"])[None], st["va"] - st["vd"], k, st["mu"])
    return t[0, : c[0]]


def t_star_u(st, u):
    """T*(u), the first internal tangency with the attacker's thrust u, for an array u."""
    u = np.atleast_1d(np.asarray(u, dtype=np.float64))
    a = np.broadcast_to(st["xa"] - st["xd"], (u.size, 2))
    t, c, _ = structured_roots(a, st["va"] - st["vd"], st["ud"] - u, st["mu"])
    assert np.all(c >= 1)
    return t[:, 0]


def l_pieces(st):
    """(pieces [(t0, t1), ...] where the circles meet before T*, T*)."""
    te = tangency_roots(st, "external")
    ts = float(tangency_roots(st, "internal")[0])
    pieces = [(float(te[0]), min(float(te[1]) if te.size > 1 else ts, ts))]
    if te.size == 3 and te[2] < ts:
        pieces.append((float(te[2]), ts))
    return [(a, b) for a, b in pieces if b > a], ts


# --------------------------------------------------------------------------------------
# the pair-flip rule
# --------------------------------------------------------------------------------------


class PointInfo(NamedTuple):
    """Everything the rule used at points of L (m,)."""

    kind: np.ndarray  # (m,) 0 none, 1 ADR, 2 MRR, with R_III
    kind_adr_only: np.ndarray  # (m,) 0 none, 1 ADR: R_III never counts
    side_a_first: np.ndarray  # (m,) side (with R_III) with the attacker's root of the pair first
    side_d_first: np.ndarray  # (m,) with the defender's first
    ta: np.ndarray
    na: np.ndarray
    td: np.ndarray
    nd: np.ndarray
    j: np.ndarray  # the pair: position of the attacker's root among its roots (0-based)
    k: np.ndarray
    pair_gap: np.ndarray  # max(|t_Aj - t|, |t_Dk - t|) / t as the root solver found them


def side(ta, na, ea, td, nd, t, j, k, a_first, tstar, tstar_ok_other, include_r_iii=True):
    """The side predicate (SIDE_CAPTURE / SIDE_ADR / SIDE_R_III) with the pair (j, k)
    ordered attacker first where ``a_first``; ``tstar_ok_other`` is t_D2 < T*(u_hat) for
    rows whose pair is not the defender's t_D2 (ignored elsewhere).  Every comparison
    with a root of the pair uses t itself."""
    m = t.size
    r = np.arange(m)
    A = ta.copy()
    D = td.copy()
    A[r, j] = t
    D[r, k] = t
    va = np.arange(3)[None, :] < na[:, None]
    vd = np.arange(3)[None, :] < nd[:, None]
    with np.errstate(invalid="ignore"):
        before = (D[:, None, :] < A[:, :, None]) & va[:, :, None] & vd[:, None, :]  # [i, q]: t_Dq < t_Ai
    before[r, j, k] = ~np.broadcast_to(np.asarray(a_first, dtype=bool), (m,))
    n_before = before.sum(axis=2)  # defender roots before each attacker root
    with np.errstate(invalid="ignore"):
        below = A < tstar
    below[r, j] = True  # on L, t <= T*
    adr = np.any(va & below & (n_before % 2 == 0), axis=1)
    out = np.where(adr, SIDE_ADR, SIDE_CAPTURE)
    if not include_r_iii:
        return out
    three = nd == 3
    after_d1 = before[:, :, 0]  # t_D1 < t_Ai
    before_d2 = va & ~before[:, :, 1]  # t_Ai < t_D2 (no ties but the pair's)
    between = np.any(ea & va & after_d1 & before_d2, axis=1)
    odd = before_d2.sum(axis=1) % 2 == 1
    ok_t = np.where(k == 1, True, tstar_ok_other)
    r3 = three & ~adr & between & odd & ok_t
    return np.where(r3, SIDE_R_III, out)


def _kind(s1, s2):
    lo, hi = np.minimum(s1, s2), np.maximum(s1, s2)
    kind = np.where((lo == SIDE_CAPTURE) & (hi == SIDE_ADR), 1, 0)
    return np.where(hi == SIDE_R_III, 2, kind)


def point_info(st, P, t, tstar=None, r_iii=True):
    """The pair-flip rule at points P (m, 2) of L at times t (m,), both with R_III and
    without (``r_iii=False`` skips the former: its kind is then 0)."""
    P = np.asarray(P, dtype=np.float64).reshape(-1, 2)
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    m = t.size
    mu = st["mu"]
    if tstar is None:
        tstar = float(t_star_u(st, st["ua"])[0])
    ta, na, ea, j, ga, ca = pair_roots(st["xa"], st["va"], st["ua"], mu, P, t)
    td, nd, ed, k, gd, cd = pair_roots(st["xd"], st["vd"], st["ud"], mu, P, t)
    gap = np.maximum(ga, gd)
    a1 = side(ta, na, ea, td, nd, t, j, k, True, tstar, None, False)
    a2 = side(ta, na, ea, td, nd, t, j, k, False, tstar, None, False)
    kind_adr = _kind(a1, a2)
    if not r_iii:
        z = np.zeros(m, dtype=np.int64)
        return PointInfo(z, kind_adr, a1, a2, ta, na, td, nd, j, k, gap)
    # t_D2 < T*(u_hat) where it can matter: three defender roots, the pair not t_D2, and
    # the other conditions hold with either order
    tok = np.zeros(m, dtype=bool)
    cand = (nd == 3) & (k != 1)
    if cand.any():
        yes = np.ones(m, dtype=bool)
        s1 = side(ta, na, ea, td, nd, t, j, k, True, tstar, yes)
        s2 = side(ta, na, ea, td, nd, t, j, k, False, tstar, yes)
        cand &= (s1 == SIDE_R_III) | (s2 == SIDE_R_III)
    i = np.nonzero(cand)[0]
    if i.size:
        d2 = td[i, 1]
        _, p1, p2 = phi_np(d2, mu)
        ca = st["xa"] + st["va"] * p1[:, None]
        uhat = np.minimum(np.hypot(*(P[i] - ca).T) / p2, st["ua"])
        tok[i] = d2 < t_star_u(st, uhat)
    s1 = side(ta, na, ea, td, nd, t, j, k, True, tstar, tok)
    s2 = side(ta, na, ea, td, nd, t, j, k, False, tstar, tok)
    return PointInfo(_kind(s1, s2), kind_adr, s1, s2, ta, na, td, nd, j, k, gap)


PAIR_NEAR = 1e-5  # a partner root within this (relative) of t is found from the deflated F


def _phi_signed(h, mu):
    """(phi1(h) / h, phi2(h) / h) for h of either sign (series below |mu h| = 0.05)."""
    h = np.asarray(h, dtype=np.float64)
    if mu == 0:
        return np.ones_like(h), 0.5 * h
    x = mu * h
    with np.errstate(all="ignore"):
        q1 = -np.expm1(-x) / x
        q2 = (1.0 - q1) / mu
    small = np.abs(x) < 0.05
    if np.any(small):
        xs = -x[small]
        s1 = np.zeros_like(xs)
        s2 = np.zeros_like(xs)
        for n in range(17, -1, -1):
            s1 = s1 * xs + 1.0 / math.factorial(n + 1)
            s2 = s2 * xs + 1.0 / math.factorial(n + 2)
        q1 = np.array(q1)
        q2 = np.array(q2)
        q1[small] = s1
        q2[small] = h[small] * s2
    return q1, q2


def _deflated(x0v0, u, mu, t, e, h):
    """F(t + h) / h for the point x = c(t) + u phi2(t) e of the isochrone of time t
    (F(t) = 0 exactly), from the addition formulas phi1(t + h) = phi1(t) + e^{-mu t}
    phi1(h), phi2(t + h) = phi2(t) + phi1(t) h + e^{-mu t} phi2(h): no term cancels
    against F(t).  x0v0 = (v0 (m, 2) or (2,)); t, h (m,), e (m, 2)."""
    v0 = x0v0
    em, p1, p2 = phi_np(t, mu)
    q1, q2 = _phi_signed(h, mu)
    vv = float(v0 @ v0)
    ve = e @ v0
    ph1 = q1 * h  # phi1(h)
    d2 = p1 + em * q2  # (phi2(t + h) - phi2(t)) / h
    return vv * em * em * ph1 * q1 - 2.0 * u * p2 * em * q1 * ve - u * u * d2 * (2.0 * p2 + d2 * h)


def pair_roots(x0, v0, u, mu, P, t):
    """One player's roots at points P (m, 2) of its isochrones at times t (m,), with t
    itself as one of them: (times (m, 3), count, entering, j (the position of t), gap
    (how far the solver's nearest root was from t, relative), constructed (bool)).

    At such a point F(t) = 0 exactly, and F'(t) = -2 u phi2(t) s with s = v_f . e the
    arrival speed along the heading (t is entering where s > 0).  Where s is small the
    root t has a partner near it, near t - 2 F'(t) / F''(t) (the other zero of the
    local quadratic), and since F(t) = 0 the extremum between them has the other sign,
    so the pair exists.  A root solver working on F cannot resolve such a pair once it
    is closer than about sqrt(eps) t (the extremum's value is -F'^2 / 2 F'', of the
    order of rounding), nor near the cusp where F'' is small too.  So where the
    quadratic's partner is within 1e-5 t, the partner is found as the zero of the
    deflated G(h) = F(t + h) / h (``_deflated``, no cancellation against F(t)) by
    bisection from the sign change nearest 0 on h = delta {1/4, ..., 16}, and the pair
    {t, t'} replaces the two roots the solver found nearer t (or joins the one root it
    found away from t; where the solver's only root is t itself, the third root is
    taken from the dense ``roots.family_roots``).  The role of t (entering or leaving)
    is the sign of s, which is well conditioned."""
    P = np.asarray(P, dtype=np.float64).reshape(-1, 2)
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    m = t.size
    x0 = np.asarray(x0, dtype=np.float64)
    v0 = np.asarray(v0, dtype=np.float64)
    times, count, ent = player_roots(x0, v0, u, mu, P, t)
    em, p1, p2 = phi_np(t, mu)
    d = P - (x0 + v0 * p1[:, None])
    e = d / np.hypot(d[:, 0], d[:, 1])[:, None]
    vf = v0 * em[:, None] + u * e * p1[:, None]
    s = vf[:, 0] * e[:, 0] + vf[:, 1] * e[:, 1]
    c = -u * p2[:, None] * e  # x0 - x + v0 phi1(t) on the exact isochrone
    cb = c @ v0
    f1 = -2.0 * u * p2 * s
    f2 = 2.0 * ((v0 @ v0) * em * em - mu * cb * em - u * u * (p1 * p1 + p2 * em))
    with np.errstate(divide="ignore", invalid="ignore"):
        delta = -2.0 * f1 / f2
    with np.errstate(invalid="ignore"):
        dist = np.where(np.isfinite(times), np.abs(times - t[:, None]), np.inf)
    j = np.argmin(dist, axis=1)
    r = np.arange(m)
    gap = dist[r, j] / np.maximum(t, 1e-300)
    constructed = np.zeros(m, dtype=bool)
    i = np.nonzero(np.abs(delta) < PAIR_NEAR * t)[0]
    if i.size:
        # the partner: a sign change of G between 0 and delta * f
        g0 = _deflated(v0, u, mu, t[i], e[i], np.zeros(i.size))
        fs = np.array([0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0])
        hs = delta[i, None] * fs[None, :]
        gs = _deflated(v0, u, mu, np.repeat(t[i], fs.size), np.repeat(e[i], fs.size, axis=0),
                       hs.reshape(-1)).reshape(hs.shape)
        flip = (gs > 0) != (g0[:, None] > 0)
        has = flip.any(axis=1) & (delta[i] != 0)
        first = np.argmax(flip, axis=1)
        rr = np.arange(i.size)
        lo = np.where(first > 0, hs[rr, np.maximum(first - 1, 0)], 0.0)
        hi = hs[rr, first]
        glo_pos = np.where(first > 0, gs[rr, np.maximum(first - 1, 0)], g0) > 0
        i, lo, hi, glo_pos = i[has], lo[has], hi[has], glo_pos[has]
        for _ in range(64):
            mid = 0.5 * (lo + hi)
            gm = _deflated(v0, u, mu, t[i], e[i], mid) > 0
            same = gm == glo_pos
            lo, hi = np.where(same, mid, lo), np.where(same, hi, mid)
        h = 0.5 * (lo + hi)
        tn, cn = t[i], count[i]
        # the third root: the solver's farthest from t (three found), its only one if
        # away from t, else the dense solver's farthest from t
        far = np.nanargmax(np.where(np.isfinite(times[i]), np.abs(times[i] - tn[:, None]), -1.0), axis=1)
        other = times[i, far]
        lone = (cn == 1) & (np.abs(other - tn) <= 8.0 * np.abs(h) + 1e-7 * tn)
        if lone.any():
            q = i[lone]
            td, cd, _ = family_roots(x0 - P[q], v0, u, mu, nt=4096)
            fd = np.nanargmax(np.where(np.isfinite(td), np.abs(td - t[q, None]), -1.0), axis=1)
            cand = td[np.arange(q.size), fd]
            ok = (cd == 3) & (np.abs(cand - t[q]) > 8.0 * np.abs(h[lone]) + 1e-7 * t[q])
            other[lone] = np.where(ok, cand, np.nan)
        good = np.isfinite(other)
        i, h, other, tn = i[good], h[good], other[good], tn[good]
        new = np.stack([other, tn, tn + h], axis=1)
        new.sort(axis=1)
        times[i] = new
        count[i] = 3
        ent[i] = [True, False, True]
        j[i] = np.argmin(np.abs(new - tn[:, None]), axis=1)
        constructed[i] = True
    return times, count, ent, j, gap, constructed


def l_point(st, t, branch):
    """Points (m, 2) of L's branch (0 or 1, per time or one for all) at times t (m,)."""
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    br = np.broadcast_to(np.asarray(branch), t.shape)
    L = l_points(st, t)
    return np.where((br == 0)[:, None], L[0], L[1])


def kinds_at(st, t, branch, include_r_iii=True, tstar=None):
    """Kinds (0 none, 1 ADR, 2 MRR) of the points of L's branch (0 or 1) at times t."""
    t = np.atleast_1d(np.asarray(t, dtype=np.float64))
    info = point_info(st, l_point(st, t, branch), t, tstar, r_iii=include_r_iii)
    return info.kind if include_r_iii else info.kind_adr_only


# --------------------------------------------------------------------------------------
# the dense trace
# --------------------------------------------------------------------------------------


class Run(NamedTuple):
    branch: int
    t0: float
    t1: float
    kind: str  # "ADR" or "MRR"
    start_is_event: bool  # False where t0 is a piece end
    end_is_event: bool


class Trace(NamedTuple):
    """The nearest feasible point on L and what the trace found.

    value, t, point, kind, branch: the nearest feasible point (value inf, the rest None
    where L has none); events: [(branch, t, kind before, kind after)], ascending t per
    branch; runs: the feasible runs (``Run``), ascending per branch; pieces: [(t0, t1)];
    t_star: T*; worst_pair_gap: the largest relative miss of the known root t among the
    sampled points' roots; samples: the number of points of L whose kind was computed;
    noisy: [(branch, lo, hi)], stretches where the kind flickered (each also counted as
    one event, at its middle)."""

    value: float
    t: float | None
    point: np.ndarray | None
    kind: str | None
    branch: int | None
    events: list
    runs: list
    pieces: list
    t_star: float
    worst_pair_gap: float
    samples: int
    noisy: list


def _golden(f, a, b, iters=80):
    """Golden-section minimisation of f (vectorised: arrays a, b) on [a, b]; returns
    (argmin, min) arrays."""
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = np.array(a, dtype=np.float64), np.array(b, dtype=np.float64)
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        left = fc < fd
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        nc = np.where(left, b - g * (b - a), d)
        nd = np.where(left, c, a + g * (b - a))
        fnew = f(np.where(left, nc, nd))
        fc, fd = np.where(left, fnew, fd), np.where(left, fc, fnew)
        c, d = nc, nd
    return np.where(fc < fd, c, d), np.minimum(fc, fd)


def _refine(st, brackets, tstar, rel):
    """Multisection of brackets [(variant, branch, lo, hi, k_lo, k_hi)] (variant: with
    R_III or not) with k_lo != k_hi until their width is below rel * hi; changes seen
    inside a bracket are refined as well, unless a round shows more than 8 of them in one
    bracket (the kind flickers there: such a bracket is set aside, ``noisy``).  Returns
    the final brackets, ascending per variant and branch, the number of points
    evaluated and the noisy brackets."""
    done, noisy = [], []
    frac = np.arange(1, _SECT) / _SECT
    work = list(brackets)
    evaluated = 0
    for _ in range(200):
        if not work:
            break
        var = np.array([w[0] for w in work], dtype=bool)
        br = np.array([w[1] for w in work])
        lo = np.array([w[2] for w in work])
        hi = np.array([w[3] for w in work])
        mid = lo[:, None] + (hi - lo)[:, None] * frac[None, :]
        tm = mid.reshape(-1)
        info = point_info(st, l_point(st, tm, np.repeat(br, frac.size)), tm, tstar, r_iii=bool(var.any()))
        kk = np.where(np.repeat(var, frac.size), info.kind, info.kind_adr_only).reshape(mid.shape)
        evaluated += mid.size
        nxt = []
        for w, row, ks in zip(work, mid, kk):
            tt = np.concatenate([[w[2]], row, [w[3]]])
            kv = np.concatenate([[w[4]], ks, [w[5]]])
            changes = np.nonzero(kv[1:] != kv[:-1])[0]
            if changes.size > 8:  # the kind flickers: rounding decides it here
                noisy.append(w)
                continue
            for i in changes:
                b = (w[0], w[1], float(tt[i]), float(tt[i + 1]), int(kv[i]), int(kv[i + 1]))
                if not (b[3] - b[2] > rel * max(abs(b[3]), 1e-300)):
                    done.append(b)
                else:
                    nxt.append(b)
        work = nxt
    done.extend(work)
    done.sort(key=lambda b: (not b[0], b[1], b[2]))
    return done, evaluated, noisy


def branch_samples(st, a, b, branch, n, floor=0.01):
    """n times in [a, b] for one branch: uniform in a mix of the cosine parameter (a
    quarter) and the arclength of L relative to the distance from the target (three
    quarters: d sigma = |dx| / (|x - target| + floor * scale)), so that the samples are
    dense near the target and where the branch moves fast (near the tangencies)."""
    m = 8 * n
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, math.pi, m))
    tt = a + (b - a) * s
    tt[0], tt[-1] = a, b
    P = l_point(st, tt, branch)
    dl = np.hypot(*np.diff(P, axis=0).T)
    dm = np.hypot(*(0.5 * (P[1:] + P[:-1]) - st["target"]).T)
    sig = np.concatenate([[0.0], np.cumsum(dl / (dm + floor * scale_of(st)))])
    lin = np.linspace(0.0, 1.0, m)
    w = 0.25 * lin + 0.75 * (sig / sig[-1] if sig[-1] > 0 else lin)
    out = np.interp(np.linspace(0.0, 1.0, n), w, tt)
    out[0], out[-1] = a, b
    return np.unique(out)


def trace_both(st, n=N_TRACE, rel=EVENT_REL, r_iii=True):
    """(trace with R_III, trace without) of the state (see the module docstring); the
    samples' roots and the refinement's points are shared.  With ``r_iii=False`` the
    first is None."""
    pieces, tstar = l_pieces(st)
    segs = [(p, br) for p in range(len(pieces)) for br in (0, 1)]
    seg_t = [branch_samples(st, pieces[p][0], pieces[p][1], br, n) for p, br in segs]
    T = np.concatenate(seg_t)
    B = np.concatenate([np.full(tt.size, br) for tt, (p, br) in zip(seg_t, segs)])
    info = point_info(st, l_point(st, T, B), T, tstar, r_iii=r_iii)
    worst_gap = float(np.max(info.pair_gap)) if T.size else 0.0
    cuts = np.cumsum([0] + [tt.size for tt in seg_t])
    variants = (True, False) if r_iii else (False,)
    seg = {v: ([x.copy() for x in seg_t],
               [(info.kind if v else info.kind_adr_only)[cuts[g]:cuts[g + 1]].copy() for g in range(len(segs))])
           for v in variants}
    tgt = st["target"]
    evaluated = int(T.size)

    def dist_at(br, t):
        return float(np.hypot(*(l_point(st, [t], br)[0] - tgt)))

    todo = list(variants)
    result = {}
    for _attempt in range(8):
        brackets = []
        for v in todo:
            for (p, br), tt, kk in zip(segs, *seg[v]):
                for i in np.nonzero(kk[1:] != kk[:-1])[0]:
                    brackets.append((v, br, float(tt[i]), float(tt[i + 1]), int(kk[i]), int(kk[i + 1])))
        fine, ne, noisy = _refine(st, brackets, tstar, rel) if brackets else ([], 0, [])
        evaluated += ne
        fine = sorted(fine + noisy, key=lambda b: (not b[0], b[1], b[2]))  # a flickering stretch: one change
        checks = []
        for v in todo:
            mine = [e[1:] for e in fine if e[0] == v]
            runs, cands = _runs_and_candidates(st, pieces, segs, *seg[v], mine, dist_at)
            # the interior minima nearer than the best corner must have their run's kind
            # (a stretch of another kind narrower than the sample step would hide there)
            best_corner = min([c[0] for c in cands if not c[4]], default=np.inf)
            checks += [(v, c) for c in cands if c[4] and c[0] < best_corner]
            result[v] = (runs, cands, mine, [b[1:4] for b in noisy if b[0] == v])
        bad = []
        if checks:
            tc = np.array([c[1] for _, c in checks])
            ic = point_info(st, l_point(st, tc, np.array([c[2] for _, c in checks])), tc, tstar,
                            r_iii=any(v for v, _ in checks))
            evaluated += tc.size
            kc = np.where([v for v, _ in checks], ic.kind, ic.kind_adr_only)
            bad = [(v, c) for (v, c), k in zip(checks, kc) if k != c[3]]
        if not bad:
            break
        # resample around each bad minimum: 64 more points between its neighbours
        todo = sorted({v for v, _ in bad}, reverse=True)
        for v, c in bad:
            ts_, ks_ = seg[v]
            g = next(i for i, (p, br) in enumerate(segs) if br == c[2] and pieces[p][0] <= c[1] <= pieces[p][1])
            tt = ts_[g]
            i = int(np.clip(np.searchsorted(tt, c[1]), 1, tt.size - 1))
            new = np.linspace(tt[max(i - 2, 0)], tt[min(i + 1, tt.size - 1)], 66)[1:-1]
            kn = kinds_at(st, new, c[2], v, tstar)
            evaluated += new.size
            allt, allk = np.concatenate([tt, new]), np.concatenate([ks_[g], kn])
            o = np.argsort(allt, kind="stable")
            ts_[g], ks_[g] = allt[o], allk[o]
    out = []
    for v in variants:
        runs, cands, fine, noisy_v = result[v]
        events = [(e[0], 0.5 * (e[1] + e[2]), KIND_CODES[e[3]], KIND_CODES[e[4]]) for e in fine]
        runs.sort(key=lambda r: (r.branch, r.t0))
        if cands:
            dv, tv, br, kind, _ = cands[0]
            out.append(Trace(float(dv), float(tv), l_point(st, [tv], br)[0], KIND_CODES[kind], int(br), events,
                             runs, pieces, tstar, worst_gap, evaluated, noisy_v))
        else:
            out.append(Trace(np.inf, None, None, None, None, events, runs, pieces, tstar, worst_gap, evaluated,
                             noisy_v))
    return (out[0], out[1]) if r_iii else (None, out[0])


def _runs_and_candidates(st, pieces, segs, seg_t, seg_k, fine, dist_at):
    """The feasible runs of every branch and piece, and the candidate nearest points:
    [(distance, t, branch, kind code, interior)], ascending."""
    tgt = st["target"]
    runs, cands, interior = [], [], []
    for g, (p, br) in enumerate(segs):
        a, b = pieces[p]
        tt, kk = seg_t[g], seg_k[g]
        dd = np.hypot(*(l_point(st, tt, br) - tgt).T)
        ev = [e for e in fine if e[0] == br and a <= e[1] and e[2] <= b]
        bounds = [(None, int(kk[0]))] + [(e, e[4]) for e in ev]  # (bracket that starts it, kind)
        for c_i, (e_start, kind) in enumerate(bounds):
            if kind == 0:
                continue
            e_end = bounds[c_i + 1][0] if c_i + 1 < len(bounds) else None
            t0 = a if e_start is None else e_start[2]  # the bracket ends on this run's side
            t1 = b if e_end is None else e_end[1]
            runs.append(Run(br, t0, t1, KIND_CODES[kind], e_start is not None, e_end is not None))
            cands += [(dist_at(br, t0), t0, br, kind, False), (dist_at(br, t1), t1, br, kind, False)]
            n_ = tt.size
            for i in np.nonzero((tt > t0) & (tt < t1))[0]:
                if dd[i] <= (dd[i - 1] if i > 0 else np.inf) and dd[i] <= (dd[i + 1] if i + 1 < n_ else np.inf):
                    lo, hi = max(tt[max(i - 1, 0)], t0), min(tt[min(i + 1, n_ - 1)], t1)
                    interior.append((br, lo, hi, kind, float(tt[i]), float(dd[i])))
    if interior:
        brs = np.array([c[0] for c in interior])
        tb, db = _golden(lambda t: np.hypot(*(l_point(st, t, brs) - tgt).T),
                         [c[1] for c in interior], [c[2] for c in interior])
        for (br, lo, hi, kind, ts_, ds_), t_, d_ in zip(interior, tb, db):
            if not d_ <= ds_:
                t_, d_ = ts_, ds_
            cands.append((float(d_), float(t_), br, kind, True))
    cands.sort(key=lambda c: c[0])
    return runs, cands


def trace(st, include_r_iii=True, n=N_TRACE, rel=EVENT_REL):
    """The nearest feasible point on L by the pair-flip rule (see the module docstring)."""
    full, adr = trace_both(st, n, rel, r_iii=include_r_iii)
    return full if include_r_iii else adr


def event_cause(st, branch, t, rel=1e-9, tstar=None):
    """What changes at an event of L's branch at t, from the rule's inputs at
    t (1 -/+ rel).  A dict: both sides' kinds, root counts, roots, pair positions
    (0-based), sides, t_D2, u_hat and T*(u_hat); the arrival speeds s_A, s_D along the
    headings at t; and ``causes``, a list of

    * 'attacker_b_i' / 'attacker_b_ii' (and 'defender_...'): a pair of that player's
      roots other than t appears or vanishes, the first two (B_I) or the last two
      (B_II) of its three: L crosses that branch of its MRR boundary;
    * 'attacker_b_i_at_t' / 'attacker_b_ii_at_t' (and 'defender_...'): t itself is that
      player's double root, t_1 = t_2 or t_2 = t_3 (its s changes sign: L meets that
      branch of its MRR boundary at t);
    * 't_star_jump': T*(u_hat) jumps (curve (d) of docs/theory: Dominance regions);
    * 't_star_cross': t_D2 - T*(u_hat) changes sign continuously (curve (c));
    * 'order': none of these (two other roots change order, or a root crosses T*)."""
    if tstar is None:
        tstar = float(t_star_u(st, st["ua"])[0])
    tt = np.array([t * (1 - rel), t * (1 + rel)])
    P = l_point(st, tt, branch)
    info = point_info(st, P, tt, tstar)
    x = l_point(st, [t], branch)[0]
    out = dict(t=t, branch=branch, kinds=[KIND_CODES[int(k)] for k in info.kind],
               kinds_adr_only=[KIND_CODES[int(k)] for k in info.kind_adr_only],
               na=info.na.tolist(), nd=info.nd.tolist(), j=info.j.tolist(), k=info.k.tolist(),
               ta=info.ta.tolist(), td=info.td.tolist(),
               sides=[(int(a), int(b)) for a, b in zip(info.side_a_first, info.side_d_first)])
    em, p1, _ = phi_np(np.array([t]), st["mu"])
    for name, x0, v0, u in (("s_a", st["xa"], st["va"], st["ua"]), ("s_d", st["xd"], st["vd"], st["ud"])):
        d = x - (x0 + v0 * p1[0])
        e = d / np.hypot(*d)
        out[name] = float((v0 * em[0] + u * e * p1[0]) @ e)
    # t_D2, u_hat, T*(u_hat) on both sides (NaN without three defender roots)
    d2 = np.where(info.nd == 3, info.td[:, 1], np.nan)
    uh = np.full(2, np.nan)
    tsu = np.full(2, np.nan)
    ok = np.isfinite(d2)
    if ok.any():
        _, q1, q2 = phi_np(d2[ok], st["mu"])
        ca = st["xa"] + st["va"] * q1[:, None]
        uh[ok] = np.minimum(np.hypot(*(P[ok] - ca).T) / q2, st["ua"])
        tsu[ok] = t_star_u(st, uh[ok])
    out.update(t_d2=d2.tolist(), u_hat=uh.tolist(), t_star_u_hat=tsu.tolist())
    causes = []
    for who, n_, pos, sv in (("attacker", info.na, info.j, out["s_a"]), ("defender", info.nd, info.k, out["s_d"])):
        if n_[0] != n_[1]:
            three = 0 if n_[0] == 3 else 1
            # on the three-root side, t is the lone root's continuation: the new pair is
            # the two roots other than t
            causes.append(f"{who}_b_i" if pos[three] == 2 else f"{who}_b_ii" if pos[three] == 0 else f"{who}_count")
        elif pos[0] != pos[1]:
            causes.append(f"{who}_b_i_at_t" if min(pos) == 0 else f"{who}_b_ii_at_t")
    if ok.all():
        if abs(tsu[0] - tsu[1]) > 1e-6 * max(tsu):
            causes.append("t_star_jump")
        elif (d2[0] < tsu[0]) != (d2[1] < tsu[1]):
            causes.append("t_star_cross")
    if not causes:
        causes.append("order")
    out["causes"] = causes
    return out
