"""The slow classifier: the region labels of docs/theory: Dominance regions, from the
float64 root family of ``roots.family_roots`` and dense path sampling.  Nothing here
imports ``dampedra``.

A game state is a dict ``state(xa, va, ua, xd, vd, ud, mu, target)`` of NumPy arrays and
floats.

* reaching times of both players and T*, T*(u) (the first internal tangency) from
  ``family_roots``;
* ADR: an attacker root t < T* with x strictly outside the defender's disk at t;
* R_I: an ADR root whose full-thrust Normal path stays strictly outside the defender's
  disks on [0, t) (``path_safe``: 2048 samples of [0, t), the smallest refined by golden
  section between its neighbours, so a dip narrower than the sample step is still seen);
* R_III exactly as docs/theory: Dominance regions, with u_hat = |x - c_A(tD2)| / phi2(tD2).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .kinematics import centre_np, phi_np
from .roots import NT, family_roots

CAPTURE, R_I, R_II, R_III = 0, 1, 2, 3
ADR = R_II  # the label of the ADR when R_I is not told apart (``r_i=False``)

NPATH = 2048  # samples of the attacker's path in the R_I check


def state(xa, va, ua, xd, vd, ud, mu, target=(0.0, 0.0)):
    """A game state as a dict of float arrays and floats."""
    return dict(xa=np.array(xa, float), va=np.array(va, float), ua=float(ua), xd=np.array(xd, float),
                vd=np.array(vd, float), ud=float(ud), mu=float(mu), target=np.array(target, float))


def describe(st):
    """The state as a line that pastes back into ``state(...)``."""
    return (f"state(xa={st['xa'].tolist()}, va={st['va'].tolist()}, ua={st['ua']!r}, xd={st['xd'].tolist()}, "
            f"vd={st['vd'].tolist()}, ud={st['ud']!r}, mu={st['mu']!r}, target={st['target'].tolist()})")


def scale_of(st):
    """A length scale of the state: max(1, the distances between players and target)."""
    return max(1.0, float(np.hypot(*(st["xa"] - st["target"]))), float(np.hypot(*(st["xd"] - st["target"]))),
               float(np.hypot(*(st["xa"] - st["xd"]))))


def probe_circle(x, r, m=16):
    """m points on the circle of radius r around x."""
    th = 2 * np.pi * (np.arange(m) + 0.5) / m
    return np.asarray(x)[None] + r * np.stack([np.cos(th), np.sin(th)], axis=1)


def tangencies(st, kind, u=None, nt=16 * NT):
    """All tangency times (ascending) of the isochrones; kind 'external' or 'internal'."""
    ua = st["ua"] if u is None else u
    k = st["ud"] + ua if kind == "external" else st["ud"] - ua
    t, c, _ = family_roots((st["xa"] - st["xd"])[None], st["va"] - st["vd"], k, st["mu"], nt=nt)
    return t[0, : c[0]]


def t_star_of(st, u, nt=NT):
    """T*(u) (first internal tangency) for an array of attacker thrusts u."""
    u = np.atleast_1d(np.asarray(u, dtype=np.float64))
    a = np.broadcast_to(st["xa"] - st["xd"], (u.size, 2))
    t, c, _ = family_roots(a, st["va"] - st["vd"], st["ud"] - u, st["mu"], nt=nt)
    assert np.all(c >= 1)
    return t[:, 0]


def path_safe(st, pts, t, npath=NPATH, chunk=256):
    """Dense-sampling R_I path check for points pts (m, 2) reached at times t (m,)."""
    mu, ua, ud = st["mu"], st["ua"], st["ud"]
    out = np.zeros(t.size, dtype=bool)
    s = np.arange(npath) / npath  # [0, 1)
    a_ = st["xa"] - st["xd"]
    b_ = st["va"] - st["vd"]
    for c0 in range(0, t.size, chunk):
        sl = slice(c0, min(t.size, c0 + chunk))
        tt = t[sl]
        d = pts[sl] - centre_np(st["xa"], st["va"], mu, tt)
        e = d / np.hypot(d[:, 0], d[:, 1])[:, None]
        tau = tt[:, None] * s
        _, p1, p2 = phi_np(tau, mu)
        wx = a_[0] + b_[0] * p1 + ua * e[:, 0, None] * p2
        wy = a_[1] + b_[1] * p1 + ua * e[:, 1, None] * p2
        g = np.hypot(wx, wy) - ud * p2
        safe = np.all(g > 0, axis=1)
        # refine the sampled minimum (golden section between its neighbours), so a dip
        # narrower than the sample step is still seen
        k = np.argmin(g, axis=1)
        lo = tt * np.maximum(k - 1, 0) / npath
        hi = tt * np.minimum(k + 1, npath) / npath

        def gval(tau, e=e):
            _, q1, q2 = phi_np(tau, mu)
            w = a_ + b_ * q1[:, None] + ua * e * q2[:, None]
            return np.hypot(w[:, 0], w[:, 1]) - ud * q2

        r = (math.sqrt(5) - 1) / 2
        for _ in range(40):
            m1 = hi - r * (hi - lo)
            m2 = lo + r * (hi - lo)
            left = gval(m1) < gval(m2)
            hi = np.where(left, m2, hi)
            lo = np.where(left, lo, m1)
        out[sl] = safe & (gval(0.5 * (lo + hi)) > 0)
    return out


def path_margin(st, x, t, n=20001):
    """|x_A(tau) - c_D(tau)| - r_D(tau) at n samples of tau in [0, t] along the attacker's
    full-thrust Normal path arriving at x at t, and the sample times."""
    mu = st["mu"]
    c = centre_np(st["xa"], st["va"], mu, np.array(t))
    d = np.asarray(x, float) - c
    e = d / np.hypot(*d)
    tau = np.linspace(0.0, t, n)
    _, p1, p2 = phi_np(tau, mu)
    xa = st["xa"] + st["va"] * p1[:, None] + st["ua"] * e * p2[:, None]
    cd = st["xd"] + st["vd"] * p1[:, None]
    g = np.hypot(*(xa - cd).T) - st["ud"] * p2
    return g, tau


class Classified(NamedTuple):
    """Slow labels of points (...,), their attacker and defender roots (..., 3) (NaN
    padded, ascending) and root counts (...,)."""

    labels: np.ndarray
    ta: np.ndarray
    td: np.ndarray
    na: np.ndarray
    nd: np.ndarray


def slow_classify(st, pts, r_iii=True, tstar=None, r_i=True, nt=NT, nt_tstar=None):
    """Labels of pts (..., 2): CAPTURE, R_I, R_II, R_III (R_I and R_II both ADR = R_II
    when ``r_i`` is false: no path check).

    nt: uniform samples of the players' root families; nt_tstar: of the tangency family
    for T* and T*(u) (default nt); tstar: T* if already known."""
    pts = np.asarray(pts, dtype=np.float64)
    lead = pts.shape[:-1]
    P = pts.reshape(-1, 2)
    n = P.shape[0]
    mu = st["mu"]
    nt_tstar = nt if nt_tstar is None else nt_tstar
    if tstar is None:
        tstar = float(t_star_of(st, st["ua"], nt=nt_tstar)[0])
    ta, na, ent_a = family_roots(st["xa"] - P, st["va"], st["ua"], mu, nt=nt)
    td, nd, _ = family_roots(st["xd"] - P, st["vd"], st["ud"], mu, nt=nt)

    # ADR / R_I candidates: attacker roots before T* with x strictly outside D's disk
    with np.errstate(invalid="ignore"):
        cand = ta < tstar
    ii, jj = np.nonzero(cand)
    tc = ta[ii, jj]
    cdx = centre_np(st["xd"], st["vd"], mu, tc)
    _, _, p2 = phi_np(tc, mu)
    outside = np.hypot(*(P[ii] - cdx).T) > st["ud"] * p2
    ii, tc = ii[outside], tc[outside]
    adr = np.zeros(n, dtype=bool)
    adr[ii] = True
    r1 = np.zeros(n, dtype=bool)
    if r_i and ii.size:
        r1[ii[path_safe(st, P[ii], tc)]] = True

    # R_III
    r3 = np.zeros(n, dtype=bool)
    m = np.nonzero(~adr & (nd == 3))[0] if r_iii else np.zeros(0, dtype=int)
    if m.size:
        d1, d2 = td[m, 0], td[m, 1]
        with np.errstate(invalid="ignore"):
            ok = np.any(ent_a[m] & (ta[m] > d1[:, None]) & (ta[m] < d2[:, None]), axis=1)
        m, d2 = m[ok], d2[ok]
        if m.size:
            _, _, p2 = phi_np(d2, mu)
            ca = centre_np(st["xa"], st["va"], mu, d2)
            uhat = np.hypot(*(P[m] - ca).T) / p2
            ok = uhat <= st["ua"]
            m, d2, uhat = m[ok], d2[ok], uhat[ok]
            if m.size:
                r3[m[d2 < t_star_of(st, uhat, nt=nt_tstar)]] = True

    lab = np.full(n, CAPTURE, dtype=np.uint8)
    lab[r3] = R_III
    lab[adr] = R_II
    lab[r1] = R_I
    return Classified(lab.reshape(lead), ta.reshape(lead + (3,)), td.reshape(lead + (3,)),
                      na.reshape(lead), nd.reshape(lead))


def slow_labels(st, pts, r_iii=True, tstar=None):
    """(labels CAPTURE / ADR / R_III, attacker roots, defender roots) of pts (..., 2) with
    the solver checks' sampling (NT steps, T* from NT steps too)."""
    c = slow_classify(st, pts, r_iii=r_iii, tstar=tstar, r_i=False, nt=NT, nt_tstar=NT)
    return c.labels, c.ta, c.td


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
