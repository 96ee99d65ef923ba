"""The curve L, traced in closed form, and the value searches built on the slow labels.
Nothing here imports ``dampedra``.

* ``l_candidates``: L as circle-circle intersections of the two full-thrust isochrones,
  dense in t (3,000 samples per piece) on each piece where the circles meet, from the
  first external tangency to T* (all tangencies from ``roots.family_roots``), every
  local minimum of the distance to the target refined by golden section; ``l_value``:
  the nearest one bordering the ADR (docs/theory: Feasible terminal points, item 1).
* ``grid_value``: a zooming search (rays from the target, marched and multisected,
  zoomed in angle around the best ray) for the nearest point labelled ADR or R_III by
  ``regions.slow_labels``.
* ``hamiltonian_of``: H of docs/theory: The Theorem 4 check at a terminal point;
  ``root_index``: the paper's index of a root among a point's roots.
"""

from __future__ import annotations

import math

import numpy as np

from .kinematics import phi_np
from .regions import ADR, CAPTURE, probe_circle, scale_of, slow_labels, t_star_of, tangencies


def l_points(st, t):
    """Both branches of the isochrone intersections at times t: (2, len(t), 2); the
    branch is the side of the line from c_A to c_D (square root clipped at 0)."""
    t = np.asarray(t, dtype=np.float64)
    mu = st["mu"]
    _, p1, p2 = phi_np(t, mu)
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


def _multipliers(st, x, t):
    """(lambda, gamma, phi1(t), exp(-mu t)) at the terminal point x reached at t: the
    Lagrange multipliers of :func:`hamiltonian_of` in their limit form over w; None where
    x is the target (no constraint to price), NaN multipliers where |w| is 0."""
    mu = st["mu"]
    em, p1, _ = (float(v) for v in phi_np(np.array(t), mu))
    x = np.asarray(x, float)

    def heading_speed(x0, v0, u):
        d = x - (x0 + v0 * p1)
        e = d / np.hypot(*d)
        vf = v0 * em + u * e * p1
        return e, float(vf @ e)

    ea, sa = heading_speed(st["xa"], st["va"], st["ua"])
    ed, sd = heading_speed(st["xd"], st["vd"], st["ud"])
    nv = x - st["target"]
    nn = float(np.hypot(*nv))
    if not nn > 0.0:
        return None
    n = nv / nn
    w = ea * sd - ed * sa
    ww = float(w @ w)
    if not (ww > 0.0 and np.isfinite(ww)):
        return np.full(2, np.nan), np.full(2, np.nan), p1, em
    nw = float(n @ w) / ww
    return ed * (-nw * sa), ea * (nw * sd), p1, em


def hamiltonian_of(st, x, t):
    """H at t = 0 with the co-states guessed from the Lagrange condition at x (reached
    by both full-thrust Normal paths at t), attacker minimising, defender maximising;
    also returns a magnitude of its terms (for tolerances).

    The gradients of the reaching times are g = e / s with s = v_f . e, infinite where x
    lies on a player's MRR boundary (s = 0 there by the paper's Lemma 6). So the
    multipliers are written in their limit form over w = e_A s_D - e_D s_A, for which
    g_A - g_D = w / (s_A s_D):

        sigma = -(n . w) s_A s_D / |w|^2,  lambda = sigma g_D = -e_D (n . w) s_A / |w|^2,
        gamma = -sigma g_A = e_A (n . w) s_D / |w|^2,

    and nothing is divided by a quantity that is zero by construction (|w| = 0 only when
    both headings and both speeds vanish together). NaN where |w| is 0."""
    m = _multipliers(st, x, t)
    if m is None:
        return 0.0, 0.0  # the attacker at the target: no constraint to price
    lam, gam, p1, _ = m
    if not np.all(np.isfinite(lam)):
        return float("nan"), 0.0
    mu = st["mu"]
    va0, vd0 = st["va"], st["vd"]
    lv, gv = lam @ vd0, gam @ va0
    nl, ng = np.hypot(*lam), np.hypot(*gam)
    H = lv + gv + p1 * (-mu * lv - mu * gv + st["ud"] * nl - st["ua"] * ng)
    mag = abs(lv) + abs(gv) + p1 * (mu * abs(lv) + mu * abs(gv) + st["ud"] * nl + st["ua"] * ng)
    return float(H), float(mag)


def value_gradient(st, x, t):
    """The analytic gradient of V at an ADR terminal point ``x`` reached at ``t``, in the
    order of the state (x_A, v_A, x_D, v_D): by the envelope theorem, V's derivative
    along the state is the constraint's, priced by the Lagrange multipliers of
    :func:`hamiltonian_of` (gamma for the attacker's position, lambda for the
    defender's); a velocity enters the reaching times only through the centre
    x_0 + v_0 phi1(t), so its gradient is phi1(t) times the position's. NaN where |w| is
    0, zeros where x is the target."""
    m = _multipliers(st, x, t)
    if m is None:
        return np.zeros(8)
    lam, gam, p1, _ = m
    return np.concatenate([gam, p1 * gam, lam, p1 * lam])


def root_index(times, t):
    """The paper's index (0 for a single root, 1-3 of three) of the root nearest t, and
    the gap from that root to its neighbours (small near an MRR boundary)."""
    r = times[np.isfinite(times)]
    i = int(np.argmin(np.abs(r - t)))
    gap = min([abs(r[i] - r[j]) for j in range(r.size) if j != i] + [np.inf])
    return (0 if r.size == 1 else i + 1), gap
