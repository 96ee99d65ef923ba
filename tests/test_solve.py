"""Solving a game state (docs/theory: Feasible terminal points) against independent oracles.

Nothing below asks the package for the answer it is tested on. The references are
written here from docs/theory.md (its sections up to the certificate) with NumPy (own phi1/phi2: expm1 and a series):

* ``family_roots``: every root in t > 0 of F(t) = |a + b phi1|^2 - (k phi2)^2, found by
  sampling dF/dt on a dense grid (geometric near 0, uniform up to a horizon found by
  doubling), bisecting each sign change of dF/dt (the extrema of F), then bisecting F on
  every monotone piece whose ends have opposite signs. A pair of roots closer together
  than the grid step (near an MRR boundary) is therefore not missed: it shows as an
  extremum of F with the other sign. + to - is an entering root, - to + a leaving one.
* ``slow_labels``: the labels of docs/theory: Dominance regions from those roots (ADR = R_I or R_II, and
  R_III); R_I by a dense path check (``earliest_safe_root``) where needed.
* ``l_candidates``: the curve L traced in closed form as circle-circle intersections of the two
  full-thrust isochrones, dense in t (3,000 samples per piece) on each piece where the
  circles meet, from the first external tangency to T* (all tangencies from
  ``family_roots``), every local minimum of the distance to the target refined by golden
  section; the nearest one bordering the ADR (``l_value``).
* ``grid_value``: a zooming search (rays from the target, marched and multisected, zoomed in
  angle around the best ray) for the nearest point labelled ADR or R_III by
  ``slow_labels``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import dampedra
from conftest import assert_clean_error, make_player

CAPTURE, ADR, R_III = 0, 2, 3  # slow labels (ADR = R_I or R_II)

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
# game states and the slow classifier (docs/theory: Dominance regions)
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
    """Slow labels (CAPTURE, ADR, R_III) of points (..., 2) per docs/theory: Dominance regions.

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


def l_value(st, probe=1e-7):
    """Oracle (a): the nearest local minimum of the distance along L that bounds the ADR
    against the capture region (docs/theory: Feasible terminal points, item 1): its probe circle (radius ``probe``
    times the state's scale, 16 points) holds both ADR and capture points by the slow
    classifier. Minima whose circle is all ADR are interior to the ADR (the attacker
    reached the point earlier, at another root) and are skipped; a minimum with no ADR
    point on that circle but some on a 100 times larger one makes the answer ambiguous
    (clear = False).

    Returns (value, t, point, clear, next, skipped_interior) or None: next is the
    distance of the next candidate (to tell whether the point is unique);
    skipped_interior tells whether a nearer minimum of L was interior to the ADR (the
    choice of the first release, which took any minimum with ADR nearby)."""
    cands, ts = l_candidates(st)
    scale = scale_of(st)
    skipped = False
    for i, (dist, t, x) in enumerate(cands):
        small = slow_labels(st, probe_circle(x, probe * scale), r_iii=False, tstar=ts)[0]
        n_adr = int((small == ADR).sum())
        nxt = cands[i + 1][0] if i + 1 < len(cands) else np.inf
        if 0 < n_adr < small.size:
            return dist, t, x, True, nxt, skipped
        if n_adr == small.size:
            skipped = True
            continue
        big = slow_labels(st, probe_circle(x, 100 * probe * scale), r_iii=False, tstar=ts)[0]
        if (big == ADR).any():
            return dist, t, x, False, nxt, skipped
    return None


def on_adr_boundary(st, x, probe=1e-7):
    """Whether the probe circle around x holds both ADR and non-ADR points (slow labels)."""
    small = slow_labels(st, probe_circle(x, probe * scale_of(st)), r_iii=False)[0]
    return bool(0 < (small == ADR).sum() < small.size)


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


# --------------------------------------------------------------------------------------
# Theorem 4 check, recomputed from docs/theory: The Theorem 4 check
# --------------------------------------------------------------------------------------


def hamiltonian_of(st, x, t):
    """H at t = 0 with the co-states guessed from the Lagrange condition at x (reached
    by both full-thrust Normal paths at t), attacker minimising, defender maximising;
    also returns a magnitude of its terms (for tolerances)."""
    mu = st["mu"]
    em, p1, _ = (float(v) for v in _phi(np.array(t), mu))
    x = np.asarray(x, float)

    def grad(x0, v0, u):
        d = x - (x0 + v0 * p1)
        e = d / np.hypot(*d)
        vf = v0 * em + u * e * p1
        return e / (vf @ e)

    ga = grad(st["xa"], st["va"], st["ua"])
    gd = grad(st["xd"], st["vd"], st["ud"])
    nv = x - st["target"]
    n = nv / np.hypot(*nv)
    diff = ga - gd
    sigma = -(n @ diff) / (diff @ diff)
    lam = sigma * gd
    gam = -sigma * ga
    va0, vd0 = st["va"], st["vd"]
    lv, gv = lam @ vd0, gam @ va0
    nl, ng = np.hypot(*lam), np.hypot(*gam)
    H = lv + gv + p1 * (-mu * lv - mu * gv + st["ud"] * nl - st["ua"] * ng)
    mag = abs(lv) + abs(gv) + p1 * (mu * abs(lv) + mu * abs(gv) + st["ud"] * nl + st["ua"] * ng)
    return float(H), float(mag)


def root_index(times, t):
    """The paper's index (0 for a single root, 1-3 of three) of the root nearest t, and
    the gap from that root to its neighbours (small near an MRR boundary)."""
    r = times[np.isfinite(times)]
    i = int(np.argmin(np.abs(r - t)))
    gap = min([abs(r[i] - r[j]) for j in range(r.size) if j != i] + [np.inf])
    return (0 if r.size == 1 else i + 1), gap


# --------------------------------------------------------------------------------------
# random game states
# --------------------------------------------------------------------------------------


def _unit_vec(rng):
    a = rng.uniform(0.0, 2.0 * np.pi)
    return np.array([np.cos(a), np.sin(a)])


def generic_state(rng):
    """Generic states: both players anywhere, random target near the origin."""
    ua = rng.uniform(0.3, 1.0)
    return state(rng.normal(size=2), 0.7 * rng.normal(size=2), ua, rng.normal(size=2), 0.7 * rng.normal(size=2),
                 ua * rng.uniform(1.2, 3.0), 0.0 if rng.uniform() < 0.2 else rng.uniform(0.2, 2.0),
                 0.5 * rng.normal(size=2))


def near_case_2(rng, s=0.5):
    """Paper case 2 perturbed: a fast defender just behind a slow attacker, target ahead."""
    c2 = case_state(2)
    return state(c2["xa"] + s * 0.03 * rng.normal(size=2), c2["va"] + s * 0.05 * rng.normal(size=2), 1.0,
                 c2["xd"] + s * 0.03 * rng.normal(size=2), c2["vd"] + s * 0.1 * rng.normal(size=2),
                 2.0 + s * rng.uniform(-0.2, 0.3), 1.0 + s * rng.uniform(-0.2, 0.2))


def behind_state(rng):
    """A fast defender just behind a slow attacker, the target ahead of both (any direction)."""
    n_ = _unit_vec(rng)
    perp = np.array([-n_[1], n_[0]])
    xa = -rng.uniform(0.2, 0.6) * n_ + rng.uniform(-0.1, 0.1) * perp
    va = rng.uniform(0.0, 0.15) * n_ + 0.03 * rng.normal(size=2)
    xd = xa - rng.uniform(0.2, 0.45) * n_ + rng.uniform(-0.15, 0.15) * perp
    vd = rng.uniform(1.2, 2.0) * n_ + 0.1 * rng.normal(size=2)
    return state(xa, va, 1.0, xd, vd, rng.uniform(1.8, 2.4), rng.uniform(0.6, 1.4))


def attacker_near_state(rng):
    """The attacker near the target, the defender farther away: the target often in R_I."""
    ua = rng.uniform(0.5, 1.0)
    return state(rng.uniform(0.2, 1.0) * _unit_vec(rng), rng.uniform(0.0, 1.5) * _unit_vec(rng), ua,
                 rng.uniform(0.4, 2.0) * _unit_vec(rng), rng.uniform(0.0, 1.5) * _unit_vec(rng),
                 ua * rng.uniform(1.2, 2.5), 0.0 if rng.uniform() < 0.2 else rng.uniform(0.2, 2.0))


def scale_of(st):
    return max(1.0, float(np.hypot(*(st["xa"] - st["target"]))), float(np.hypot(*(st["xd"] - st["target"]))),
               float(np.hypot(*(st["xa"] - st["xd"]))))


def target_label_is_clear(st, label, r_iii):
    """Every point of a small circle around the target has the same slow label."""
    pr = probe_circle(st["target"], 1e-6 * scale_of(st))
    return bool(np.all(slow_labels(st, pr, r_iii=r_iii)[0] == label))


# --------------------------------------------------------------------------------------
# (a) the ADR-only value against the NumPy trace of L
# --------------------------------------------------------------------------------------


def _check_l_trace(seed, n_states):
    rng = np.random.default_rng(seed)
    errs, ambiguous, attacker_side, mismatched = [], 0, 0, []
    same_kind_h, mixed, interior, corners = [], 0, 0, 0
    while len(errs) < n_states:
        st = generic_state(rng)
        sol = game_of(st).solve(include_r_iii=False)
        lab = int(slow_labels(st, st["target"][None], r_iii=False)[0][0])
        if lab == ADR or sol.winner == "attacker":
            # not a defender-winning state; both must say so unless the target is on a boundary
            attacker_side += 1
            if (lab == ADR) != (sol.winner == "attacker") and target_label_is_clear(st, lab, False):
                mismatched.append(f"{describe(st)}: slow label {lab}, package {sol.winner}")
            continue
        ref = l_value(st)
        assert ref is not None, f"{describe(st)}: no point of L borders the ADR"
        value, t, x, clear, nxt, skipped = ref
        interior += skipped
        if not clear:
            ambiguous += 1
            continue
        assert sol.winner == "defender" and sol.strategy == "ADR", describe(st)
        tp = np.array(sol.terminal_point)
        if sol.value < value - 1e-6 and on_adr_boundary(st, tp):
            # a corner: the end of a part of L that bounds the ADR, nearer than every
            # bounding local minimum (the oracle looks at local minima only)
            corners += 1
            continue
        err = abs(sol.value - value)
        errs.append(err)
        assert err <= 1e-6, f"{describe(st)}: package value {sol.value!r}, L trace {value!r} (t = {t})"
        if nxt > value + 1e-6:  # a unique nearest point: the same point, the same time
            assert np.hypot(*(tp - x)) <= 1e-6 * scale_of(st), f"{describe(st)}: {tp} vs {x}"
            assert abs(sol.terminal_time - t) <= 1e-6 * (1.0 + t), describe(st)
        # index pair at the oracle's terminal point, where the roots are separated
        _, ta, td = slow_labels(st, x[None], r_iii=False)
        ja, ga = root_index(ta[0], t)
        jd, gd = root_index(td[0], t)
        if min(ga, gd) > 1e-6:
            assert sol.index_pair == (ja, jd), f"{describe(st)}: index pair {sol.index_pair}, expected {(ja, jd)}"
        # Theorem 4 check recomputed from docs/theory: The Theorem 4 check at the solution's own terminal point
        H, mag = hamiltonian_of(st, tp, sol.terminal_time)
        assert abs(sol.hamiltonian - H) <= 1e-9 * (1.0 + mag), f"{describe(st)}: H {sol.hamiltonian!r}, expected {H!r}"
        if (ja == 2) == (jd == 2):
            same_kind_h.append(abs(sol.hamiltonian) / (1.0 + mag))
        else:
            mixed += 1
    assert not mismatched, "outcome differs from the slow classifier:\n" + "\n".join(mismatched[:10])
    assert ambiguous <= 0.05 * n_states, f"{ambiguous} ambiguous states"
    assert attacker_side > 0
    assert max(same_kind_h) < 1e-9, max(same_kind_h)
    # the first release's rule is wrong in a measurable share of states, corners are rare
    assert interior >= 0.02 * n_states, interior
    assert corners <= 0.25 * n_states, corners
    return max(errs), interior


def test_adr_value_matches_l_trace():
    """200 random defender-winning states (random target): ``solve(include_r_iii=False)``
    against the NumPy trace of L, value within 1e-6 (measured: ~1e-15).

    The oracle's terminal point is the nearest local minimum of the distance along L
    whose 1e-7 probe circle (relative to the state's scale) holds both ADR and capture
    points by the slow classifier (docs/theory: Feasible terminal points, item 1). States where that choice is
    ambiguous (ADR only on a 1e-5 circle) are skipped and counted. Nearer minima whose
    circle is all ADR (interior points, the first release's answer in about one state in
    ten) are skipped by the oracle; where the solver is nearer than every bounding
    minimum, its point must itself bound the ADR (a corner of the bounding part of L). The terminal
    point and time (where the nearest minimum is unique), the index pairs (where the
    roots are separated) and the Theorem 4 Hamiltonian (recomputed from docs/theory: The Theorem 4 check at the
    solution's terminal point; below 1e-9 for same-kind pairs) are checked too; the
    states met on the way whose target is in the ADR must be attacker wins."""
    assert _check_l_trace(11, 200)[0] <= 1e-6


@pytest.mark.slow
def test_adr_value_matches_l_trace_large():
    assert _check_l_trace(12, 1500)[0] <= 1e-6


# --------------------------------------------------------------------------------------
# (b) the full value (R_III included) against a zooming search over the slow labels
# --------------------------------------------------------------------------------------


def _grid_states(seed, n_near, n_behind):
    rng = np.random.default_rng(seed)
    out = [case_state(2)] if seed == 21 else []
    while len(out) < n_near + (1 if seed == 21 else 0):
        out.append(near_case_2(rng))
    while len(out) < n_near + n_behind + (1 if seed == 21 else 0):
        out.append(behind_state(rng))
    return out


def _check_grid(states, min_states, min_mrr):
    done = mrr = 0
    worst = 0.0
    for st in states:
        game = game_of(st)
        if int(slow_labels(st, st["target"][None])[0][0]) != CAPTURE:
            continue
        sol = game.solve()
        adr_only = game.solve(include_r_iii=False)
        ref = l_value(st)
        assert ref is not None
        v_l = ref[0]
        v, lab, pt = grid_value(st, 1.05 * v_l + 0.01)
        done += 1
        worst = max(worst, abs(sol.value - v))
        assert sol.winner == "defender", describe(st)
        assert abs(sol.value - v) <= 1e-5, (
            f"{describe(st)}: package value {sol.value!r} ({sol.strategy}), zoomed search {v!r} (label {lab} at {pt})")
        assert abs(adr_only.value - v_l) <= 1e-6, describe(st)
        assert sol.value <= adr_only.value + 1e-12
        if lab == R_III and v < v_l - 1e-7:
            mrr += 1
            assert sol.strategy == "MRR", f"{describe(st)}: expected MRR (R_III at {pt}, value {v} < {v_l})"
            assert sol.attacker_thrust <= st["ua"]
        elif lab == ADR:
            assert sol.strategy == "ADR", f"{describe(st)}: expected ADR ({pt}), got {sol.strategy}"
    assert done >= min_states and mrr >= min_mrr, (done, mrr)
    return worst


def test_value_matches_zoomed_search_with_r_iii():
    """Paper case 2 and 23 states near it (a fast defender just behind a slow attacker,
    target ahead): the value is the distance from the target to the nearest point
    labelled ADR or R_III by the slow classifier (rays from the target, marched and
    multisected, zoomed 6 times by 8 in angle around the best), within 1e-5 (measured:
    ~1e-13), and the strategy kind agrees (MRR where the nearest point is R_III and
    nearer than L)."""
    _check_grid(_grid_states(21, 19, 4), 20, 5)


@pytest.mark.slow
def test_value_matches_zoomed_search_with_r_iii_large():
    _check_grid(_grid_states(22, 60, 40), 90, 20)


# --------------------------------------------------------------------------------------
# (c) attacker wins: the safe path to the target, integrated
# --------------------------------------------------------------------------------------


def _check_attacker_wins(seed, n_states):
    rng = np.random.default_rng(seed)
    done = 0
    worst_arrival = 0.0
    while done < n_states:
        st = attacker_near_state(rng)
        tstar = float(t_star_of(st, st["ua"])[0])
        ref = earliest_safe_root(st, st["target"], tstar)
        if ref is None or ref[1] < 1e-3:  # not R_I, or too close to call by sampling
            continue
        t_ref, _ = ref
        done += 1
        sol = game_of(st).solve()
        assert sol.winner == "attacker" and sol.strategy == "target", f"{describe(st)}: {sol}"
        assert sol.value == 0.0 and sol.terminal_point == tuple(st["target"])
        assert abs(sol.terminal_time - t_ref) <= 1e-9 * t_ref, f"{describe(st)}: {sol.terminal_time} vs {t_ref}"
        assert sol.attacker_thrust == st["ua"]
        e = np.array(sol.attacker_heading)
        assert abs(np.hypot(*e) - 1.0) < 1e-12
        # integrate (closed form, dense) the attacker's Normal path and the defender's disk
        tau = np.linspace(0.0, sol.terminal_time, 40001)
        _, p1, p2 = _phi(tau, st["mu"])
        xa = st["xa"] + st["va"] * p1[:, None] + sol.attacker_thrust * e * p2[:, None]
        cd = st["xd"] + st["vd"] * p1[:, None]
        clearance = np.hypot(*(xa - cd).T) - st["ud"] * p2
        assert np.all(clearance > 0), f"{describe(st)}: path enters the defender's disk at tau = {tau[np.argmin(clearance)]}"
        arrival = float(np.hypot(*(xa[-1] - st["target"])))
        worst_arrival = max(worst_arrival, arrival)
        assert arrival <= 1e-9 * scale_of(st), f"{describe(st)}: misses the target by {arrival}"
    return worst_arrival


def test_attacker_wins_with_a_safe_path():
    """80 states whose target is in R_I by the slow classifier (dense path check with a
    clearance of at least 1e-3): outcome attacker_wins, strategy "target", the earliest
    safe root as terminal time, and the attacker's Normal path (the solution's heading
    and thrust, until terminal_time, 40,001 samples) stays strictly outside the defender's
    reachable disk and ends at the target."""
    _check_attacker_wins(31, 80)


@pytest.mark.slow
def test_attacker_wins_with_a_safe_path_large():
    _check_attacker_wins(32, 1000)


# --------------------------------------------------------------------------------------
# the paper's cases
# --------------------------------------------------------------------------------------


def test_paper_case_1_value():
    game = dampedra.Game.paper_case(1)
    sol = game.solve()
    assert sol.winner == "defender" and sol.strategy == "ADR"
    assert abs(sol.value - 0.7789) < 1e-4
    assert abs(sol.value - l_value(case_state(1))[0]) < 1e-9
    # same-kind pair: the ADR headings are the saddle of H
    assert sol.index_pair == (0, 0)
    assert abs(sol.hamiltonian) < 1e-9


def test_paper_case_2_mrr_beats_adr():
    game = dampedra.Game.paper_case(2)
    sol = game.solve()
    adr = game.solve(include_r_iii=False)
    assert sol.strategy == "MRR" and adr.strategy == "ADR"
    assert sol.value < adr.value - 1e-4
    assert sol.attacker_thrust < 1.0 and sol.defender_thrust == 2.0
    # the ADR-only answer has a mixed pair (attacker entering, defender leaving: t_A = t_D2)
    ja, jd = adr.index_pair
    assert (ja == 2) != (jd == 2), adr.index_pair
    assert abs(adr.hamiltonian) > 1e-3
    H, _ = hamiltonian_of(case_state(2), np.array(adr.terminal_point), adr.terminal_time)
    assert abs(adr.hamiltonian - H) < 1e-9


def test_paper_case_3_terminal_point_in_r_ii():
    st = case_state(3)
    sol = game_of(st).solve()
    assert sol.winner == "defender" and sol.strategy == "ADR"
    assert sol.in_r_ii is True
    # independently: the ADR points next to the terminal point are not R_I (the attacker's
    # path to them crosses the defender's disk)
    x = np.array(sol.terminal_point)
    pr = probe_circle(x, 1e-6 * scale_of(st))
    tstar = float(t_star_of(st, st["ua"])[0])
    lab, ta, _ = slow_labels(st, pr, r_iii=False, tstar=tstar)
    assert (lab == ADR).any()
    for p, times in zip(pr[lab == ADR], ta[lab == ADR]):
        for t in times[np.isfinite(times)]:
            if t < tstar:
                g, _ = path_margin(st, p, t)
                assert g[1:].min() < 0


def test_case_1_is_not_in_r_ii():
    sol = dampedra.Game.paper_case(1).solve()
    assert sol.in_r_ii is False


# --------------------------------------------------------------------------------------
# Solution fields
# --------------------------------------------------------------------------------------


def _field_states():
    rng = np.random.default_rng(41)
    out = [case_state(1), case_state(2), case_state(3)]
    st = state((1.0, -0.1), (0.0, 0.0), 1.0, (1.2, 0.1), (-0.5, -1.0), 2.0, 0.0)  # case 1 undamped
    out.append(st)
    while len(out) < 8:
        st = attacker_near_state(rng)
        if game_of(st).solve().winner == "attacker":
            out.append(st)
    while len(out) < 14:
        out.append(generic_state(rng))
    return out


def same_solution(a, b):
    """Field-wise equality, NaN equal to NaN (the attacker-wins Hamiltonian)."""
    da, db = a.to_dict(), b.to_dict()
    return da == db


def _arrive(x0, v0, u, e, mu, t):
    _, p1, p2 = (float(v) for v in _phi(np.array(t), mu))
    return np.asarray(x0) + np.asarray(v0) * p1 + u * np.asarray(e) * p2


@pytest.mark.parametrize("k", range(14))
@pytest.mark.parametrize("r3", [True, False])
def test_solution_fields(k, r3):
    st = _field_states()[k]
    game = game_of(st)
    sol = game.solve(include_r_iii=r3)
    assert same_solution(sol, dampedra.solve(game, r3))
    assert isinstance(sol, dampedra.Solution)
    assert sol.winner in ("defender", "attacker")
    assert sol.strategy in ("target", "ADR", "MRR")
    assert sol.attacker_wins is (sol.winner == "attacker")
    for name in ("value", "terminal_time", "attacker_thrust", "defender_thrust", "hamiltonian"):
        assert type(getattr(sol, name)) is float, name
    for name in ("terminal_point", "attacker_heading", "defender_heading"):
        v = getattr(sol, name)
        assert isinstance(v, tuple) and len(v) == 2 and all(type(c) is float for c in v), name
        assert all(math.isfinite(c) for c in v)
    assert isinstance(sol.index_pair, tuple) and all(type(j) is int for j in sol.index_pair)
    assert all(j in (0, 1, 2, 3) for j in sol.index_pair)
    assert type(sol.in_r_ii) is bool
    for h in (sol.attacker_heading, sol.defender_heading):
        assert abs(math.hypot(*h) - 1.0) < 1e-12
    assert abs(sol.attacker_heading_angle() - math.atan2(sol.attacker_heading[1], sol.attacker_heading[0])) < 1e-15
    assert abs(sol.defender_heading_angle() - math.atan2(sol.defender_heading[1], sol.defender_heading[0])) < 1e-15
    assert 0.0 < sol.attacker_thrust <= st["ua"] and sol.defender_thrust == st["ud"]
    tp = np.array(sol.terminal_point)
    assert sol.value == pytest.approx(float(np.hypot(*(tp - st["target"]))), rel=0, abs=1e-12)
    tol = 1e-9 * scale_of(st)
    # the attacker's Normal path (its thrust, its heading) reaches the terminal point at terminal_time
    xa = _arrive(st["xa"], st["va"], sol.attacker_thrust, sol.attacker_heading, st["mu"], sol.terminal_time)
    assert np.hypot(*(xa - tp)) <= tol
    if sol.winner == "attacker":
        assert sol.value == 0.0 and np.all(tp == st["target"])
        assert math.isnan(sol.hamiltonian)
    else:
        assert sol.strategy != "target"
        assert sol.terminal_time > 0.0
        xd = _arrive(st["xd"], st["vd"], sol.defender_thrust, sol.defender_heading, st["mu"], sol.terminal_time)
        assert np.hypot(*(xd - tp)) <= tol
        if sol.strategy == "ADR":
            assert sol.attacker_thrust == st["ua"]
            assert sol.terminal_time < float(t_star_of(st, st["ua"])[0]) + 1e-12
        else:
            assert r3 and sol.attacker_thrust < st["ua"]
            # the defender's disk leaves x_f at terminal_time: a root of its family, after tD1
            _, _, td = slow_labels(st, tp[None])
            assert sol.terminal_time > td[0, 0]
    d = sol.to_dict()
    s = json.dumps(d, allow_nan=False)
    back = json.loads(s)
    assert set(back) == set(sol.__dataclass_fields__) | {"certified"}
    assert back["certified"] == sol.certified and tuple(back["caveats"]) == sol.caveats
    assert back["value"] == sol.value and tuple(back["terminal_point"]) == sol.terminal_point
    assert tuple(back["index_pair"]) == sol.index_pair and back["in_r_ii"] == sol.in_r_ii
    assert back["winner"] == sol.winner and back["strategy"] == sol.strategy
    if math.isnan(sol.hamiltonian):
        assert back["hamiltonian"] is None
    else:
        assert back["hamiltonian"] == sol.hamiltonian


def test_field_states_cover_every_strategy():
    kinds = set()
    for st in _field_states():
        for r3 in (True, False):
            kinds.add(game_of(st).solve(include_r_iii=r3).strategy)
    assert kinds == {"target", "ADR", "MRR"}


# --------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("flag", [1, 0, 1.0, "yes", None, np.int64(1), [True]])
def test_include_r_iii_must_be_bool(flag):
    game = dampedra.Game.paper_case(1)
    with pytest.raises(TypeError) as ei:
        game.solve(include_r_iii=flag)
    assert_clean_error(ei)
    with pytest.raises(TypeError) as ei:
        dampedra.solve(game, flag)
    assert_clean_error(ei)


def test_include_r_iii_accepts_numpy_bool():
    game = dampedra.Game.paper_case(2)
    assert same_solution(game.solve(include_r_iii=np.bool_(False)), game.solve(include_r_iii=False))
    assert game.solve(include_r_iii=np.bool_(True)).strategy == "MRR"


# two consecutive states (dt = 0.005) of the closed-loop game of tests/test_simulate.py's
# large Nash tier (seed 1), players 0.014 and 0.007 apart, mu = 0
SHORT_PIECE = [
    state([1.168772834034114, 0.2097495433346163], [0.5790557148797625, 0.06519854069792115], 1.0,
          [1.182398408128013, 0.2078626447509235], [-0.7220477337735567, 0.22918685799939306], 2.7810780840756655, 0.0),
    state([1.1716738760859877, 0.21006444404426375], [0.5813611058698119, 0.06076174316107106], 1.0,
          [1.1787721407201575, 0.2090394267117176], [-0.7284592293686281, 0.24152592631825445], 2.7810780840756655,
          0.0),
]


@pytest.mark.parametrize("k", [0, 1])
def test_nearest_point_on_a_short_piece_of_l(k):
    """The isochrones touch at te1, cross until te2 = te1 + 1e-4 or so, separate and meet
    again from te3 ~ 0.7 to T*. The nearest L point bounding the ADR is on the short
    piece [te1, te2]: the answer is a point that bounds the ADR (probe circle part ADR,
    part not) and is at most the distance of any such L sample of the piece (to within
    1e-6 of the length scale: the bounding parts there are ~1e-8 long)."""
    st = SHORT_PIECE[k]
    te = tangencies(st, "external")
    assert te.size == 3 and te[1] - te[0] < 1e-3 * (te[2] - te[0])
    ts = float(tangencies(st, "internal")[0])
    tt = np.linspace(te[0], te[1], 201)
    L = l_points(st, tt)
    ub = np.inf
    r = 1e-8 * scale_of(st)
    for br in range(2):
        for x in L[br]:
            lab = slow_labels(st, probe_circle(x, r), r_iii=False, tstar=ts)[0]
            if 0 < (lab == ADR).sum() < lab.size:
                ub = min(ub, float(np.hypot(*(x - st["target"]))))
    assert ub < np.inf
    for r3 in (False, True):
        sol = game_of(st).solve(include_r_iii=r3)
        assert sol.winner == "defender"
        tp = np.array(sol.terminal_point)
        lab = slow_labels(st, probe_circle(tp, r), r_iii=False, tstar=ts)[0]
        assert 0 < (lab == ADR).sum() < lab.size, f"{tp} does not bound the ADR"
        # the bounding parts of the piece are shorter than 1e-6 of it: the solver's samples
        # meet them to within 1e-6 of the length scale
        assert sol.value <= ub + 1e-6 * scale_of(st), (
            f"include_r_iii={r3}: value {sol.value!r}; boundary points of the short piece as near as {ub!r}")
