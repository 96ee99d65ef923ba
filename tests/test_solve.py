"""Solving a game state (DESIGN 6) against independent oracles.

Nothing below asks the package for the answer it is tested on. The references are
written here from DESIGN sections 2-6 with NumPy (kinematics phi1/phi2 from
tests/oracle.py, itself independent of the package):

* ``family_roots``: every root in t > 0 of F(t) = |a + b phi1|^2 - (k phi2)^2, found by
  sampling dF/dt on a dense grid (geometric near 0, uniform up to a horizon found by
  doubling), bisecting each sign change of dF/dt (the extrema of F), then bisecting F on
  every monotone piece whose ends have opposite signs. A pair of roots closer together
  than the grid step (near an MRR boundary) is therefore not missed: it shows as an
  extremum of F with the other sign. + to - is an entering root, - to + a leaving one.
* ``slow_labels``: the labels of DESIGN 5 from those roots (ADR, R_III; R_I by a dense
  path check, only where asked).
* ``l_trace``: the curve L traced in closed form as circle-circle intersections of the two
  full-thrust isochrones, dense in t from the first external tangency to T* (both from
  ``family_roots``), every local minimum of the distance to the target refined by golden
  section.
* ``grid_value``: a zooming search (rays from the target, marched and bisected, zoomed in
  angle around the best ray) for the nearest point labelled ADR or R_III by
  ``slow_labels``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import dampedra
import oracle as O
from conftest import assert_clean_error, make_player

CAPTURE, R_I, ADR, R_III = 0, 1, 2, 3  # slow labels: ADR = R_I or R_II (R_I only on request)

NT = 512  # uniform samples of a root family up to its horizon


# --------------------------------------------------------------------------------------
# kinematics and the root family
# --------------------------------------------------------------------------------------


def _phi(t, mu):
    """(exp(-mu t), phi1, phi2) in float64, elementwise: expm1 where mu t >= 0.05 (t - phi1
    then loses under two digits), the Taylor series t^2 sum (-x)^n / (n + 2)! below."""
    t = np.asarray(t, dtype=np.float64)
    if mu == 0.0:
        return np.ones_like(t), t, 0.5 * t * t
    x = mu * t
    em1 = np.expm1(-x)
    p1 = -em1 / mu
    p2 = (t - p1) / mu
    small = x < 0.05
    if np.any(small):
        xs, ts = x[small], t[small]
        s1 = np.zeros_like(xs)
        s2 = np.zeros_like(xs)
        for n in range(13, -1, -1):
            s1 = s1 * (-xs) + _INV_FACT[n + 1]
            s2 = s2 * (-xs) + _INV_FACT[n + 2]
        p1 = np.array(p1)
        p2 = np.array(p2)
        p1[small] = ts * s1
        p2[small] = ts * ts * s2
    return em1 + 1.0, p1, p2


_INV_FACT = [1.0 / math.factorial(n) for n in range(20)]


def _horizon(amax, bmax, kmin, mu):
    """T with kmin phi2(T) > amax + bmax phi1(T): every root of every row lies below it."""
    T = 1e-3 * (1.0 + amax)
    while True:
        _, p1, p2 = _phi(np.array([T]), mu)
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


def family_roots(a, b, k, mu, nt=NT, chunk=2048):
    """Roots in t > 0 of F(t) = |a + b phi1(t)|^2 - (k phi2(t))^2, per row.

    a: (n, 2); b: (2,) or (n, 2); k: scalar or (n,). Returns (times (n, 3) NaN padded,
    count (n,), entering (n, 3) bool).
    """
    a = np.asarray(a, dtype=np.float64).reshape(-1, 2)
    n = a.shape[0]
    b = np.ascontiguousarray(np.broadcast_to(np.asarray(b, dtype=np.float64), (n, 2)))
    k = np.ascontiguousarray(np.broadcast_to(np.asarray(k, dtype=np.float64), (n,)))
    times = np.full((n, 3), np.nan)
    entering = np.zeros((n, 3), dtype=bool)
    count = np.zeros(n, dtype=np.int64)
    if n == 0:
        return times, count, entering
    T = _horizon(float(np.max(np.hypot(a[:, 0], a[:, 1]))), float(np.max(np.hypot(b[:, 0], b[:, 1]))),
                 float(np.min(k)), mu)
    tg = np.unique(np.concatenate([[0.0], np.geomspace(1e-12 * T, 1e-2 * T, 48), np.linspace(0.0, T, nt + 1)]))
    em, p1, p2 = _phi(tg, mu)

    def F(idx, t):
        _, q1, q2 = _phi(t, mu)
        cx = a[idx, 0] + b[idx, 0] * q1
        cy = a[idx, 1] + b[idx, 1] * q1
        r = k[idx] * q2
        return cx * cx + cy * cy - r * r

    def dF(idx, t):  # (dF/dt) / 2
        e, q1, q2 = _phi(t, mu)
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


# --------------------------------------------------------------------------------------
# game states and the slow classifier (DESIGN 5)
# --------------------------------------------------------------------------------------


def state(xa, va, ua, xd, vd, ud, mu, target=(0.0, 0.0)):
    return dict(xa=np.array(xa, float), va=np.array(va, float), ua=float(ua), xd=np.array(xd, float),
                vd=np.array(vd, float), ud=float(ud), mu=float(mu), target=np.array(target, float))


def game_of(st):
    return dampedra.Game(make_player(st["xa"], st["va"], st["ua"]), make_player(st["xd"], st["vd"], st["ud"]),
                         st["mu"], tuple(st["target"]))


def case_state(case):
    xa, va, xd, vd = dampedra.PAPER_CASES[case]
    return state(xa, va, 1.0, xd, vd, 2.0, 1.0)


def describe(st):
    return (f"state(xa={st['xa'].tolist()}, va={st['va'].tolist()}, ua={st['ua']!r}, xd={st['xd'].tolist()}, "
            f"vd={st['vd'].tolist()}, ud={st['ud']!r}, mu={st['mu']!r}, target={st['target'].tolist()})")


def tangencies(st, kind, u=None):
    """All tangency times (ascending) of the isochrones; kind 'external' or 'internal'."""
    ua = st["ua"] if u is None else u
    k = st["ud"] + ua if kind == "external" else st["ud"] - ua
    t, c, _ = family_roots((st["xa"] - st["xd"])[None], st["va"] - st["vd"], k, st["mu"], nt=16 * NT)
    return t[0, : c[0]]


def t_star_of(st, u):
    """T*(u) for an array of attacker thrusts u."""
    u = np.atleast_1d(np.asarray(u, dtype=np.float64))
    a = np.broadcast_to(st["xa"] - st["xd"], (u.size, 2))
    t, c, _ = family_roots(a, st["va"] - st["vd"], st["ud"] - u, st["mu"])
    assert np.all(c >= 1)
    return t[:, 0]


def centre(x0, v0, mu, t):
    _, p1, _ = _phi(t, mu)
    return x0 + v0 * np.asarray(p1)[..., None]


def path_margin(st, x, t, n=20001):
    """min over tau in [0, t] of |x_A(tau) - c_D(tau)| - r_D(tau) along the attacker's
    full-thrust Normal path arriving at x at t (dense sampling), and the sample times."""
    mu = st["mu"]
    c = centre(st["xa"], st["va"], mu, np.array(t))
    d = np.asarray(x, float) - c
    e = d / np.hypot(*d)
    tau = np.linspace(0.0, t, n)
    _, p1, p2 = _phi(tau, mu)
    xa = st["xa"] + st["va"] * p1[:, None] + st["ua"] * e * p2[:, None]
    cd = st["xd"] + st["vd"] * p1[:, None]
    g = np.hypot(*(xa - cd).T) - st["ud"] * p2
    return g, tau


def slow_labels(st, pts, r_iii=True, tstar=None):
    """Slow labels (CAPTURE, ADR, R_III) of points (..., 2) per DESIGN 5.

    Also returns the attacker's and the defender's roots (for the callers' checks)."""
    pts = np.asarray(pts, dtype=np.float64)
    lead = pts.shape[:-1]
    P = pts.reshape(-1, 2)
    n = P.shape[0]
    mu = st["mu"]
    if tstar is None:
        tstar = float(t_star_of(st, st["ua"])[0])
    ta, na, ent_a = family_roots(st["xa"] - P, st["va"], st["ua"], mu)
    td, nd, _ = family_roots(st["xd"] - P, st["vd"], st["ud"], mu)
    adr = np.zeros(n, dtype=bool)
    for j in range(3):
        tj = ta[:, j]
        with np.errstate(invalid="ignore"):
            ok = tj < tstar
        idx = np.nonzero(ok)[0]
        if idx.size:
            cd = centre(st["xd"], st["vd"], mu, tj[idx])
            _, _, p2 = _phi(tj[idx], mu)
            outside = np.hypot(*(P[idx] - cd).T) > st["ud"] * p2
            adr[idx[outside]] = True
    r3 = np.zeros(n, dtype=bool)
    if r_iii:
        m = np.nonzero(~adr & (nd == 3))[0]
        if m.size:
            d1, d2 = td[m, 0], td[m, 1]
            with np.errstate(invalid="ignore"):
                ok = np.any(ent_a[m] & (ta[m] > d1[:, None]) & (ta[m] < d2[:, None]), axis=1)
            m, d2 = m[ok], d2[ok]
            if m.size:
                _, _, p2 = _phi(d2, mu)
                ca = centre(st["xa"], st["va"], mu, d2)
                uhat = np.hypot(*(P[m] - ca).T) / p2
                ok = uhat <= st["ua"]
                m, d2, uhat = m[ok], d2[ok], uhat[ok]
                if m.size:
                    r3[m[d2 < t_star_of(st, uhat)]] = True
    lab = np.full(n, CAPTURE, dtype=np.uint8)
    lab[r3] = R_III
    lab[adr] = ADR
    return lab.reshape(lead), ta.reshape(lead + (3,)), td.reshape(lead + (3,))


def earliest_safe_root(st, x, tstar):
    """(t, margin) of the earliest attacker root at x that makes x R_I, or None.

    margin: the smallest clearance of the path (dense sampling) and of x itself at t."""
    _, ta, _ = slow_labels(st, np.asarray(x, float)[None], r_iii=False, tstar=tstar)
    for t in ta[0]:
        if not (t < tstar):
            break
        g, _ = path_margin(st, x, t)
        if np.all(g[1:] > 0):
            return float(t), float(np.min(g[1:]))
    return None


# --------------------------------------------------------------------------------------
# oracle (a): the curve L
# --------------------------------------------------------------------------------------


def l_points(st, t):
    """Both branches of the isochrone intersections at times t: (2, len(t), 2); the
    branch is the side of the line from c_A to c_D (square root clipped at 0)."""
    t = np.asarray(t, dtype=np.float64)
    mu = st["mu"]
    _, p1, p2 = _phi(t, mu)
    ca = st["xa"] + st["va"] * p1[:, None]
    cd = st["xd"] + st["vd"] * p1[:, None]
    ra, rd = st["ua"] * p2, st["ud"] * p2
    d = cd - ca
    D = np.hypot(d[:, 0], d[:, 1])
    u = d / D[:, None]
    w = np.stack([-u[:, 1], u[:, 0]], axis=1)
    al = (ra * ra - rd * rd + D * D) / (2 * D)
    h = np.sqrt(np.maximum(ra * ra - al * al, 0.0))
    base = ca + al[:, None] * u
    return np.stack([base + h[:, None] * w, base - h[:, None] * w])


def _golden(f, a, b, iters=90):
    g = (math.sqrt(5.0) - 1.0) / 2.0
    c, d = b - g * (b - a), a + g * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(iters):
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - g * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + g * (b - a)
            fd = f(d)
    return (c, fc) if fc < fd else (d, fd)


def l_candidates(st, n=3000):
    """Local minima of the distance to the target along both branches of L, ascending:
    list of (distance, t, point)."""
    te = tangencies(st, "external")
    ts = float(tangencies(st, "internal")[0])
    # the circles meet on [te1, te2] and [te3, ...], cut at T*
    spans = [(float(te[0]), min(float(te[1]) if te.size > 1 else ts, ts))]
    if te.size == 3 and te[2] < ts:
        spans.append((float(te[2]), ts))
    tgt = st["target"]
    out = []
    for t0, t1 in spans:
        if not t1 > t0:
            continue
        s = 0.5 - 0.5 * np.cos(np.linspace(0.0, math.pi, n))
        tt = t0 + (t1 - t0) * s
        tt[0], tt[-1] = t0, t1
        L = l_points(st, tt)
        for br in range(2):
            dist = np.hypot(*(L[br] - tgt).T)
            for i in range(n):
                lft = dist[i - 1] if i > 0 else np.inf
                rgt = dist[i + 1] if i < n - 1 else np.inf
                if dist[i] <= lft and dist[i] <= rgt:
                    lo, hi = tt[max(i - 1, 0)], tt[min(i + 1, n - 1)]

                    def f(t, br=br):
                        return float(np.hypot(*(l_points(st, [t])[br, 0] - tgt)))

                    tb, db = _golden(f, lo, hi) if hi > lo else (tt[i], dist[i])
                    if not db <= dist[i]:
                        tb, db = tt[i], dist[i]
                    out.append((db, tb, l_points(st, [tb])[br, 0]))
    out.sort(key=lambda c: c[0])
    return out, ts


def probe_circle(x, r, m=16):
    th = 2 * np.pi * (np.arange(m) + 0.5) / m
    return np.asarray(x)[None] + r * np.stack([np.cos(th), np.sin(th)], axis=1)


def l_value(st, probe=1e-6):
    """Oracle (a): nearest point of L that borders the ADR.

    Returns (value, t, point, clear): clear is False when the choice is ambiguous at
    the probe scale (a nearer candidate shows ADR only at the larger probe radius, or the
    chosen one only at the larger radius)."""
    cands, ts = l_candidates(st)
    scale = max(1.0, float(np.hypot(*(st["xa"] - st["target"]))), float(np.hypot(*(st["xd"] - st["target"]))),
                float(np.hypot(*(st["xa"] - st["xd"]))))
    for dist, t, x in cands:
        small = slow_labels(st, probe_circle(x, probe * scale), r_iii=False, tstar=ts)[0]
        big = slow_labels(st, probe_circle(x, 100 * probe * scale), r_iii=False, tstar=ts)[0]
        s_adr, b_adr = bool((small == ADR).any()), bool((big == ADR).any())
        if s_adr:
            return dist, t, x, True
        if b_adr:
            return dist, t, x, False
    return None


# --------------------------------------------------------------------------------------
# oracle (b): zooming search for the nearest ADR or R_III point
# --------------------------------------------------------------------------------------


def _winning(st, pts, tstar):
    lab = slow_labels(st, pts, r_iii=True, tstar=tstar)[0]
    return lab


def ray_hits(st, thetas, rho_max, nr, tstar, sect=16, rounds=9):
    """For each ray from the target: the first radius in (0, rho_max] labelled ADR or
    R_III (marched at nr samples, the first hit refined by multisection), and the label
    just beyond.

    Returns (rho (m,), label (m,)); rho is inf where the ray hits nothing."""
    tgt = st["target"]
    thetas = np.asarray(thetas, dtype=np.float64)
    m = thetas.size
    dirs = np.stack([np.cos(thetas), np.sin(thetas)], axis=1)
    rs = rho_max * np.arange(1, nr + 1) / nr
    P = tgt + dirs[:, None, :] * rs[None, :, None]
    lab = _winning(st, P, tstar)
    hit = lab != CAPTURE
    has = hit.any(axis=1)
    first = np.argmax(hit, axis=1)
    rho = np.full(m, np.inf)
    out_lab = np.zeros(m, dtype=np.uint8)
    idx = np.nonzero(has)[0]
    if idx.size == 0:
        return rho, out_lab
    # refine only the rays whose first hit can still be the nearest one
    near = rs[first[idx]] <= rs[first[idx]].min() + 2.0 * rs[0]
    idx = idx[near]
    lo = np.where(first[idx] > 0, rs[np.maximum(first[idx] - 1, 0)], 0.0)
    hi = rs[first[idx]]
    hl = lab[idx, first[idx]]
    d = dirs[idx]
    frac = np.arange(1, sect) / sect
    for _ in range(rounds):  # multisection: the bracket shrinks by `sect` per round
        mid = lo[:, None] + (hi - lo)[:, None] * frac
        lm = _winning(st, tgt + d[:, None, :] * mid[:, :, None], tstar)
        w = lm != CAPTURE
        anyw = w.any(axis=1)
        f = np.argmax(w, axis=1)
        r = np.arange(idx.size)
        new_hi = np.where(anyw, mid[r, f], hi)
        new_lo = np.where(anyw, np.where(f > 0, mid[r, np.maximum(f - 1, 0)], lo), mid[:, -1])
        hl = np.where(anyw, lm[r, f], hl)
        lo, hi = new_lo, new_hi
    rho[idx] = hi
    out_lab[idx] = hl
    return rho, out_lab


def grid_value(st, rho_max, n0=144, nr0=64, levels=6, nz=33, nrz=24):
    """Oracle (b): the distance from the target to the nearest point labelled ADR or
    R_III, by rays zoomed in angle around the best one ``levels`` times (factor 8 each).

    Returns (value, label there, point)."""
    tstar = float(t_star_of(st, st["ua"])[0])
    th = 2 * np.pi * np.arange(n0) / n0
    rho, lab = ray_hits(st, th, rho_max, nr0, tstar)
    dth = 2 * np.pi / n0
    best = int(np.argmin(rho))
    b_th, b_rho, b_lab = th[best], rho[best], lab[best]
    assert np.isfinite(b_rho), "no winning point found within rho_max"
    for _ in range(levels):
        th = b_th + dth * np.linspace(-2.0, 2.0, nz)
        rho, lab = ray_hits(st, th, b_rho * (1 + 1e-3), nrz, tstar)
        dth /= 8.0
        i = int(np.argmin(rho))
        if rho[i] < b_rho:
            b_th, b_rho, b_lab = th[i], rho[i], lab[i]
    pt = st["target"] + b_rho * np.array([np.cos(b_th), np.sin(b_th)])
    return float(b_rho), int(b_lab), pt
