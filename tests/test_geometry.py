"""One player's geometry (paper section 3.2, docs/theory: Dynamics and isochrones to The multiple reachable region and the barrier time) against computations written here.

Every expected value is computed independently of the package, here or in tests/reference:
exact zero-order-hold integration and RK4 in NumPy, closed forms (tests/reference/kinematics.py)
and finite differences in mpmath.  Nothing is a hard-coded expected output.

- Lemma 1: the end point of any admissible control lies in the disk of
  ``dampedra.isochrone``; full-thrust constant-heading controls land on its circle.
- Lemma t-crit and docs/theory: Reaching times and the root family: sign of ``v_f . e`` at every reaching time, ``dF/dt`` at the
  roots by finite differences, the critical points of F and the inflection of H(s) at t_u.
- eq. dtdx: ``reaching_time_gradient`` against central differences of ``reaching_times``.
- Barrier time: isochrone disks nested after t_s, not before.
- MRR boundary: double roots on B_I / B_II, three roots just inside, one just outside,
  cusp and barrier points.
- mu -> 0 continuity, phi1/phi2 against mpmath, scale invariance.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest

import dampedra
import reference as R
from conftest import make_player

DPS = R.DPS
EPS = np.finfo(float).eps
M = R.M


# --------------------------------------------------------------------------------------
# random players (the reference itself is tests/reference/kinematics.py)
# --------------------------------------------------------------------------------------


def random_player(rng, mu_kind):
    """A player with length scale L and time scale tau, and a damping of the given kind."""
    L = 10 ** rng.uniform(-1.5, 1.5)
    tau = 10 ** rng.uniform(-0.7, 0.7)
    u = L / tau**2 * 10 ** rng.uniform(-0.3, 0.3)
    v0 = L / tau * rng.normal(size=2) * 10 ** rng.uniform(-0.5, 0.7)
    x0 = L * rng.normal(size=2)
    mu = {"zero": 0.0, "tiny": 1e-11 / tau, "moderate": 10 ** rng.uniform(-1.5, 0.5) / tau,
          "large": 10 ** rng.uniform(0.5, 1.5) / tau}[mu_kind]
    return x0, v0, float(u), float(mu)


MU_KINDS = ["zero", "tiny", "moderate", "large"]


def sample_points(player, mu, rng, m):
    """Points c(t) + f r(t) (cos a, sin a) for t in [0, 1.3 t_s]: many inside the MRR."""
    ts = dampedra.barrier_time(player, mu)
    t = rng.uniform(0.0, 1.3 * ts, m)
    ang = rng.uniform(0, 2 * np.pi, m)
    f = rng.uniform(0.0, 1.15, m)
    c, r = dampedra.isochrone(player, mu, t)
    return c + (f * r)[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)


# --------------------------------------------------------------------------------------
# Lemma 1: the reachable set is the isochrone disk
# --------------------------------------------------------------------------------------


def zoh_integrate(x0, v0, mu, durations, controls):
    """Exact integration of x'' = w - mu x' under piecewise-constant controls w (N, K, 2)."""
    n = durations.shape[0]
    x = np.tile(np.asarray(x0, float), (n, 1))
    v = np.tile(np.asarray(v0, float), (n, 1))
    for k in range(durations.shape[1]):
        em, p1, p2 = R.phi_np(durations[:, k], mu)
        w = controls[:, k]
        x = x + v * p1[:, None] + w * p2[:, None]
        v = v * em[:, None] + w * p1[:, None]
    return x, v


def rk4_integrate(x0, v0, mu, seg, controls, sub):
    """Classical RK4 with `sub` steps per segment of equal length `seg`."""
    n = controls.shape[0]
    x = np.tile(np.asarray(x0, float), (n, 1))
    v = np.tile(np.asarray(v0, float), (n, 1))
    h = seg / sub
    for k in range(controls.shape[1]):
        w = controls[:, k]

        def f(xx, vv):
            return vv, w - mu * vv

        for _ in range(sub):
            k1x, k1v = f(x, v)
            k2x, k2v = f(x + h / 2 * k1x, v + h / 2 * k1v)
            k3x, k3v = f(x + h / 2 * k2x, v + h / 2 * k2v)
            k4x, k4v = f(x + h * k3x, v + h * k3v)
            x = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
            v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return x, v


def random_controls(rng, u, n, k):
    """Magnitudes: a third full thrust, a sixth zero, the rest uniform; random headings."""
    mag = u * rng.uniform(0, 1, (n, k))
    pick = rng.uniform(size=(n, k))
    mag[pick < 1 / 3] = u
    mag[(pick >= 1 / 3) & (pick < 0.5)] = 0.0
    th = rng.uniform(0, 2 * np.pi, (n, k))
    return np.stack([mag * np.cos(th), mag * np.sin(th)], axis=-1)


@pytest.mark.parametrize("mu_kind", MU_KINDS)
def test_lemma1_admissible_controls_end_in_disk(mu_kind):
    rng = np.random.default_rng(101 + MU_KINDS.index(mu_kind))
    for _ in range(4):
        x0, v0, u, mu = random_player(rng, mu_kind)
        p = make_player(x0, v0, u)
        T = dampedra.barrier_time(p, mu) * rng.uniform(0.2, 2.5)
        n, k = 1500, 16
        cuts = np.sort(rng.uniform(0, T, (n, k - 1)), axis=1)
        edges = np.concatenate([np.zeros((n, 1)), cuts, np.full((n, 1), T)], axis=1)
        dur = np.diff(edges, axis=1)
        w = random_controls(rng, u, n, k)
        x, _ = zoh_integrate(x0, v0, mu, dur, w)
        c, r = dampedra.isochrone(p, mu, np.array([T]))
        dist = np.hypot(*(x - c[0]).T)
        scale = np.hypot(*x0) + np.hypot(*c[0]) + r[0]
        assert np.all(dist <= r[0] + 64 * EPS * scale), (dist - r[0]).max() / scale
        # not vacuous: the controls spread over the disk, some near its edge
        assert dist.max() > 0.5 * r[0]


@pytest.mark.parametrize("mu_kind", MU_KINDS)
def test_lemma1_integrator_matches_rk4(mu_kind):
    """The exact ZOH integrator used above agrees with a fine RK4 integration."""
    rng = np.random.default_rng(202 + MU_KINDS.index(mu_kind))
    x0, v0, u, mu = random_player(rng, mu_kind)
    T = dampedra.barrier_time(make_player(x0, v0, u), mu) * 1.5
    n, k = 100, 6
    w = random_controls(rng, u, n, k)
    sub = int(max(40, 40 * mu * T / k))
    xr, vr = rk4_integrate(x0, v0, mu, T / k, w, sub)
    xe, ve = zoh_integrate(x0, v0, mu, np.full((n, k), T / k), w)
    scale = np.abs(xe).max() + np.abs(ve).max() * T
    np.testing.assert_allclose(xe, xr, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(ve, vr, rtol=0, atol=1e-9 * scale / T)


@pytest.mark.parametrize("mu_kind", MU_KINDS)
def test_lemma1_normal_strategy_lands_on_circle(mu_kind):
    rng = np.random.default_rng(303 + MU_KINDS.index(mu_kind))
    for _ in range(4):
        x0, v0, u, mu = random_player(rng, mu_kind)
        p = make_player(x0, v0, u)
        T = dampedra.barrier_time(p, mu) * rng.uniform(0.1, 3.0)
        n, k = 300, 5
        th = rng.uniform(0, 2 * np.pi, n)
        w = np.repeat((u * np.stack([np.cos(th), np.sin(th)], axis=1))[:, None, :], k, axis=1)
        cuts = np.sort(rng.uniform(0, T, (n, k - 1)), axis=1)
        dur = np.diff(np.concatenate([np.zeros((n, 1)), cuts, np.full((n, 1), T)], axis=1), axis=1)
        x, v = zoh_integrate(x0, v0, mu, dur, w)
        c, r = dampedra.isochrone(p, mu, np.array([T]))
        scale = np.hypot(*x0) + np.hypot(*c[0]) + r[0]
        dist = np.hypot(*(x - c[0]).T)
        np.testing.assert_allclose(dist, r[0], rtol=0, atol=64 * EPS * scale)
        # the package's Normal trajectory at T is the same point, with the same velocity
        for i in range(0, n, 60):
            xp, vp = dampedra.normal_trajectory(p, mu, float(th[i]), np.array([T]))
            np.testing.assert_allclose(xp[0], x[i], rtol=0, atol=64 * EPS * scale)
            np.testing.assert_allclose(vp[0], v[i], rtol=0, atol=64 * EPS * (np.abs(v[i]).max() + u * T))


@pytest.mark.parametrize("mu_kind", MU_KINDS)
def test_lemma1_every_disk_point_is_reachable(mu_kind):
    """The converse half of Lemma 1: a point x of the disk at T is reached at T by the
    constant heading of x - c(T) with thrust |x - c(T)| / phi2(T) <= u_max."""
    rng = np.random.default_rng(350 + MU_KINDS.index(mu_kind))
    for _ in range(3):
        x0, v0, u, mu = random_player(rng, mu_kind)
        p = make_player(x0, v0, u)
        T = dampedra.barrier_time(p, mu) * rng.uniform(0.1, 3.0)
        c, r = dampedra.isochrone(p, mu, np.array([T]))
        _, _, p2 = R.phi_np(np.array([T]), mu)
        m = 60
        rad = r[0] * np.sqrt(rng.uniform(0, 1, m))
        ang = rng.uniform(0, 2 * np.pi, m)
        x = c[0] + rad[:, None] * np.stack([np.cos(ang), np.sin(ang)], axis=1)
        scale = np.hypot(*x0) + np.hypot(*c[0]) + r[0]
        for i in range(m):
            acc = float(rad[i] / p2[0])
            assert acc <= u * (1 + 1e-12)
            xp, _ = dampedra.normal_trajectory(p, mu, float(ang[i]), np.array([T]), accel=min(acc, u))
            np.testing.assert_allclose(xp[0], x[i], rtol=0, atol=64 * EPS * scale)
            w = np.broadcast_to(min(acc, u) * np.array([np.cos(ang[i]), np.sin(ang[i])]), (1, 1, 2))
            xz, _ = zoh_integrate(x0, v0, mu, np.array([[T]]), w)
            np.testing.assert_allclose(xz[0], x[i], rtol=0, atol=64 * EPS * scale)


@pytest.mark.parametrize("mu_kind", MU_KINDS)
def test_isochrone_and_normal_trajectory_against_mpmath(mu_kind):
    rng = np.random.default_rng(404 + MU_KINDS.index(mu_kind))
    with M.workdps(DPS):
        for _ in range(3):
            x0, v0, u, mu = random_player(rng, mu_kind)
            p = make_player(x0, v0, u)
            ts = dampedra.barrier_time(p, mu)
            times = np.concatenate([[0.0], ts * 10 ** rng.uniform(-6, 1, 12)])
            c, r = dampedra.isochrone(p, mu, times)
            th = float(rng.uniform(-4, 4))
            accel = float(u * rng.uniform(0.2, 1.0))
            xs, vs = dampedra.normal_trajectory(p, mu, th, times, accel=accel)
            xn, vn = dampedra.normal_trajectory(p, mu, th, times)
            for i, t in enumerate(times):
                em, p1, p2 = R.phi_mp(t, mu)
                cm = [M.mpf(x0[j]) + M.mpf(v0[j]) * p1 for j in range(2)]
                sc = float(abs(cm[0]) + abs(cm[1]) + u * p2)
                assert abs(r[i] - float(u * p2)) <= 4 * EPS * float(u * p2)
                for j in range(2):
                    assert abs(c[i, j] - float(cm[j])) <= 8 * EPS * sc
                for acc, xx, vv in ((accel, xs, vs), (u, xn, vn)):
                    e = [M.cos(th), M.sin(th)]
                    xm = [cm[j] + acc * e[j] * p2 for j in range(2)]
                    vm = [M.mpf(v0[j]) * em + acc * e[j] * p1 for j in range(2)]
                    vsc = float(abs(v0[0]) + abs(v0[1]) + acc * p1)
                    for j in range(2):
                        assert abs(xx[i, j] - float(xm[j])) <= 8 * EPS * (sc + acc * float(p2))
                        assert abs(vv[i, j] - float(vm[j])) <= 8 * EPS * vsc


# --------------------------------------------------------------------------------------
# Lemma t-crit, docs/theory: How the roots are isolated (finite differences)
# --------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=None)
def root_cases():
    """Random players (all damping kinds) and sampled points with well-separated roots."""
    rng = np.random.default_rng(505)
    out = []
    for i in range(16):
        x0, v0, u, mu = random_player(rng, MU_KINDS[i % 4])
        p = make_player(x0, v0, u)
        pts = sample_points(p, mu, rng, 400)
        rt = dampedra.reaching_times(p, mu, pts)
        tmax = np.nanmax(rt.times, axis=1)
        gaps = np.nanmin(np.where(rt.count[:, None] == 3, np.diff(rt.times, axis=1), np.inf), axis=1)
        sep = (rt.count == 1) | (gaps > 0.02 * tmax)
        out.append((x0, v0, u, mu, p, pts[sep], rt.times[sep], rt.count[sep]))
    return out


def test_root_cases_mix():
    n1 = sum(int((c[7] == 1).sum()) for c in root_cases())
    n3 = sum(int((c[7] == 3).sum()) for c in root_cases())
    assert n1 > 1000 and n3 > 300, (n1, n3)


def test_lemma_tcrit_signs_and_dFdt():
    """At every reaching time, v_f . e > 0 for j in {0, 1, 3} and < 0 for j = 2 (Lemma
    t-crit), and dF/dt by central differences equals -2 r (v_f . e): F goes + to - at an
    entering root and - to + at the leaving root t2 (the sign convention of docs/theory: Reaching times and the root family)."""
    checked = {0: 0, 1: 0, 2: 0, 3: 0}
    with M.workdps(DPS):
        for x0, v0, u, mu, p, pts, times, count in root_cases():
            a0 = [M.mpf(z) for z in x0]
            b = [M.mpf(z) for z in v0]
            for i in range(0, len(pts), 5):
                x = pts[i]
                a = [a0[0] - M.mpf(x[0]), a0[1] - M.mpf(x[1])]
                js = [0] if count[i] == 1 else [1, 2, 3]
                for col, j in enumerate(js):
                    t = times[i, col]
                    e, vf, s, r = R.arrival_mp(x0, v0, u, mu, x, t)
                    assert (s > 0) if j != 2 else (s < 0), (x0, v0, u, mu, x, j, t, float(s))
                    h = M.mpf(t) * M.mpf(10) ** -12
                    dF = (R.family_mp(a, b, u, mu, M.mpf(t) + h) - R.family_mp(a, b, u, mu, M.mpf(t) - h)) / (2 * h)
                    want = -2 * r * s
                    assert abs(dF - want) <= 1e-6 * abs(want), (j, float(dF), float(want))
                    assert (dF < 0) if j != 2 else (dF > 0)
                    checked[j] += 1
    assert min(checked.values()) >= 40, checked


def test_reaching_time_ordering_against_tu_ts():
    """Paper section 3.2 (classification of j): t1 < t_u < t3 and the leaving root
    t2 < t_s (after t_s the disks are nested, so a point can no longer leave)."""
    for x0, v0, u, mu, p, pts, times, count in root_cases():
        tu = dampedra.cusp_time(p, mu)
        ts = dampedra.barrier_time(p, mu)
        three = times[count == 3]
        assert np.all(three[:, 0] < tu)
        assert np.all(three[:, 2] > tu)
        assert np.all(three[:, 1] < ts)


def test_lemma_unreachable_between_t2_and_t3():
    """Paper Lemma (unreachable): a point of the MRR is inside the isochrone disk on
    (t1, t2) and after t3, outside it on (t2, t3) and before t1."""
    rng = np.random.default_rng(525)
    n = 0
    for x0, v0, u, mu, p, pts, times, count in root_cases():
        for i in np.nonzero(count == 3)[0][::4]:
            t1, t2, t3 = times[i]
            f = rng.uniform(0.05, 0.95, 8)
            for lo, hi, inside in ((0.0, t1, False), (t1, t2, True), (t2, t3, False), (t3, 1.5 * t3, True)):
                tt = lo + f * (hi - lo)
                c, r = dampedra.isochrone(p, mu, tt)
                dist = np.hypot(*(pts[i] - c).T)
                assert np.all((dist < r) if inside else (dist > r)), (x0, v0, u, mu, pts[i], lo, hi)
            n += 1
    assert n >= 50


def test_lemma_t_change_thrust_monotonicity():
    """Paper Lemma (t-change): with a smaller thrust bound t2 decreases and t0, t1, t3
    increase."""
    n = 0
    for x0, v0, u, mu, p, pts, times, count in root_cases():
        q = p.with_accel(0.97 * u)
        rt = dampedra.reaching_times(q, mu, pts)
        one = (count == 1) & (rt.count == 1)
        assert np.all(rt.times[one, 0] > times[one, 0])
        three = (count == 3) & (rt.count == 3)
        assert np.all(rt.times[three, 0] > times[three, 0])
        assert np.all(rt.times[three, 1] < times[three, 1])
        assert np.all(rt.times[three, 2] > times[three, 2])
        n += int(three.sum())
    assert n >= 100


def _critical_points(a, b, k, mu, T, n=20001):
    """Sign changes of the forward differences of F(t) on a grid of [0, T] (float64)."""
    t = np.linspace(0, T, n)
    _, p1, p2 = R.phi_np(t, mu)
    F = (a[0] + b[0] * p1) ** 2 + (a[1] + b[1] * p1) ** 2 - (k * p2) ** 2
    dF = np.diff(F)
    noise = 1e-12 * (np.abs(F).max())
    keep = np.abs(dF) > noise
    tm = 0.5 * (t[1:] + t[:-1])[keep]
    sg = np.sign(dF[keep])
    ch = np.nonzero(sg[1:] != sg[:-1])[0]
    return [(0.5 * (tm[c] + tm[c + 1]), sg[c]) for c in ch]


def test_design3_critical_points_of_F():
    """docs/theory: How the roots are isolated: at most two critical points of F; with three roots, a minimum c1 in
    (t1, t2) and a maximum c2 in (t2, t3) with c1 < t_u < c2; with a.b >= 0 (a = x0 - x)
    exactly one, a maximum after t_u and before the root."""
    n_three = n_ab = 0
    rng = np.random.default_rng(515)
    for x0, v0, u, mu, p, pts, times, count in root_cases():
        tu = dampedra.cusp_time(p, mu)
        ts = dampedra.barrier_time(p, mu)
        # add points behind the player (a = x0 - x = alpha v0 + beta v0_perp, alpha > 0)
        al = rng.uniform(0, 2 * ts, 25)
        be = rng.uniform(-2 * ts, 2 * ts, 25)
        back = x0 - al[:, None] * v0 - be[:, None] * np.array([-v0[1], v0[0]])
        rb = dampedra.reaching_times(p, mu, back)
        pts = np.concatenate([pts[::7], back])
        times = np.concatenate([times[::7], rb.times])
        count = np.concatenate([count[::7], rb.count])
        for i in range(len(pts)):
            a = x0 - pts[i]
            T = 1.3 * np.nanmax(times[i])
            cps = _critical_points(a, v0, u, mu, T)
            dt = T / 20000
            assert len(cps) <= 2
            if count[i] == 3:
                t1, t2, t3 = times[i]
                assert len(cps) == 2, (x0, v0, u, mu, pts[i], cps)
                (c1, s1), (c2, s2) = cps
                assert s1 < 0 and s2 > 0  # F decreasing then increasing: a minimum first
                assert t1 - dt < c1 < t2 + dt and t2 - dt < c2 < t3 + dt
                assert c1 - dt < tu < c2 + dt
                n_three += 1
            elif np.dot(a, v0) >= 0:
                assert len(cps) == 1, (x0, v0, u, mu, pts[i], cps)
                (c, s), = cps
                assert s > 0  # F increasing, then decreasing: a maximum
                assert tu - dt < c < times[i, 0] + dt
                n_ab += 1
            elif len(cps) == 2:
                assert cps[0][0] - dt < tu < cps[1][0] + dt
    assert n_three >= 30 and n_ab >= 30, (n_three, n_ab)


def test_design3_cusp_time_is_inflection_of_H_in_s():
    """docs/theory: The multiple reachable region and the barrier time: d^2 H / ds^2 (s = phi1(t), H = -F) is negative before t_u = cusp_time and
    positive after it, for any point (a = x0 - x drops out).  Second central differences
    in s, in mpmath."""
    rng = np.random.default_rng(606)
    with M.workdps(DPS):
        for i in range(12):
            x0, v0, u, mu = random_player(rng, MU_KINDS[i % 4])
            p = make_player(x0, v0, u)
            tu = dampedra.cusp_time(p, mu)
            tu_mp = R.cusp_time_mp(v0, u, mu)
            assert abs(tu - float(tu_mp)) <= 1e-12 * float(tu_mp)
            b = [M.mpf(z) for z in v0]
            mu_m = M.mpf(mu)

            def t_of_s(s):
                return s if mu == 0 else -M.log1p(-mu_m * s) / mu_m

            for x in sample_points(p, mu, rng, 3):
                a = [M.mpf(x0[0] - x[0]), M.mpf(x0[1] - x[1])]
                for f in (0.3, 0.7, 0.95, 1.05, 1.4, 2.5):
                    s = R.phi_mp(f * tu_mp, mu)[1]
                    h = s * M.mpf(10) ** -9
                    H = [-R.family_mp(a, b, u, mu, t_of_s(s + d * h)) for d in (-1, 0, 1)]
                    d2 = (H[0] - 2 * H[1] + H[2]) / (h * h)
                    assert (d2 < 0) if f < 1 else (d2 > 0), (x0, v0, u, mu, f, float(d2))


# --------------------------------------------------------------------------------------
# eq. dtdx
# --------------------------------------------------------------------------------------


def test_gradient_matches_central_differences():
    checked = {0: 0, 1: 0, 2: 0, 3: 0}
    with M.workdps(DPS):
        for x0, v0, u, mu, p, pts, times, count in root_cases():
            sel = np.arange(0, len(pts), 9)
            P = pts[sel]
            g = dampedra.reaching_time_gradient(p, mu, P)
            assert g.shape == (len(sel), 3, 2)
            L = np.hypot(*x0) + np.hypot(*v0) * dampedra.barrier_time(p, mu) + np.abs(P).max()
            h = 1e-8 * L  # truncation error ~ h^2 dominates above this, rounding below
            for m, i in enumerate(sel):
                js = [0] if count[i] == 1 else [1, 2, 3]
                assert np.all(np.isnan(g[m, len(js):]))
                # the independent formula e / (v_f . e) at the package's roots, and a
                # guard against near-tangent arrivals where differences are ill-conditioned
                ok = True
                for col in range(len(js)):
                    e, vf, s, r = R.arrival_mp(x0, v0, u, mu, pts[i], times[i, col])
                    want = [float(e[0] / s), float(e[1] / s)]
                    np.testing.assert_allclose(g[m, col], want, rtol=1e-9, atol=1e-9 * np.hypot(*want))
                    if abs(s) < 0.05 * float(M.sqrt(vf[0] ** 2 + vf[1] ** 2) + u * times[i, col]):
                        ok = False
                if not ok:
                    continue
                fd = np.empty((len(js), 2))
                same = True
                for d in range(2):
                    dx = np.zeros(2)
                    dx[d] = h
                    rp = dampedra.reaching_times(p, mu, pts[i] + dx)
                    rm = dampedra.reaching_times(p, mu, pts[i] - dx)
                    if rp.count != count[i] or rm.count != count[i]:
                        same = False
                        break
                    fd[:, d] = (rp.times[: len(js)] - rm.times[: len(js)]) / (2 * h)
                if not same:
                    continue
                for col, j in enumerate(js):
                    np.testing.assert_allclose(g[m, col], fd[col], rtol=0, atol=2e-6 * np.hypot(*fd[col]))
                    checked[j] += 1
    assert min(checked.values()) >= 10, checked


# --------------------------------------------------------------------------------------
# barrier time: nested isochrones
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("mu_kind", MU_KINDS)
def test_isochrones_nested_after_barrier_time(mu_kind):
    rng = np.random.default_rng(707 + MU_KINDS.index(mu_kind))
    with M.workdps(DPS):
        for _ in range(6):
            x0, v0, u, mu = random_player(rng, mu_kind)
            p = make_player(x0, v0, u)
            ts = dampedra.barrier_time(p, mu)
            ts_mp = R.barrier_time_mp(v0, u, mu)
            assert abs(ts - float(ts_mp)) <= 4 * EPS * float(ts_mp)
            # at t_s the centre speed |v0| e^{-mu t} equals the radius growth u phi1
            em, p1, _ = R.phi_mp(ts_mp, mu)
            spd = M.sqrt(M.mpf(v0[0]) ** 2 + M.mpf(v0[1]) ** 2)
            assert abs(spd * em - u * p1) <= M.mpf(10) ** -30 * spd
            # after t_s: every pair nested, |c2 - c1| <= r2 - r1
            t1 = ts * (1 + np.concatenate([[0.0], 10 ** rng.uniform(-8, 0.7, 60)]))
            t2 = t1 + ts * 10 ** rng.uniform(-8, 0.7, t1.size)
            c1, r1 = dampedra.isochrone(p, mu, t1)
            c2, r2 = dampedra.isochrone(p, mu, t2)
            sc = np.hypot(*x0) + np.hypot(*c2.T) + r2
            assert np.all(np.hypot(*(c2 - c1).T) <= (r2 - r1) + 16 * EPS * sc)
            # before t_s (moving player): short steps are not nested
            t1 = ts * rng.uniform(0, 0.9, 60)
            t2 = t1 + ts * 1e-3
            c1, r1 = dampedra.isochrone(p, mu, t1)
            c2, r2 = dampedra.isochrone(p, mu, t2)
            assert np.all(np.hypot(*(c2 - c1).T) > r2 - r1)
            # from t = 0, the disk at t_s does not hold the disk at t_s / 2
            c, r = dampedra.isochrone(p, mu, np.array([0.5 * ts, ts]))
            assert np.hypot(*(c[1] - c[0])) > r[1] - r[0]


def test_barrier_and_cusp_at_rest():
    p = make_player((0.4, -0.3), (0.0, 0.0), 1.7)
    for mu in (0.0, 1e-12, 0.8):
        assert dampedra.barrier_time(p, mu) == 0.0
        assert dampedra.cusp_time(p, mu) == 0.0
        # nested from the start
        t = np.linspace(0, 3, 40)
        c, r = dampedra.isochrone(p, mu, t)
        assert np.all(np.hypot(*np.diff(c, axis=0).T) <= np.diff(r) + 1e-15)


# --------------------------------------------------------------------------------------
# MRR boundary
# --------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=None)
def boundary_cases():
    """Players with x0 of the order of the MRR size (so that point rounding does not swamp
    the region), all damping kinds."""
    rng = np.random.default_rng(808)
    out = []
    for i in range(12):
        _, v0, u, mu = random_player(rng, MU_KINDS[i % 4])
        p0 = make_player((0.0, 0.0), v0, u)
        ts = dampedra.barrier_time(p0, mu)
        L = np.hypot(*v0) * ts
        x0 = L * rng.normal(size=2)
        p = make_player(x0, v0, u)
        out.append((x0, v0, u, mu, p, L, dampedra.mrr_boundary(p, mu, 40)))
    return out


def test_mrr_boundary_layout_cusp_and_barrier():
    with M.workdps(DPS):
        for x0, v0, u, mu, p, L, b in boundary_cases():
            n = 40
            ts = dampedra.barrier_time(p, mu)
            tu = dampedra.cusp_time(p, mu)
            assert 0 < tu < ts
            assert b.times_i.shape == (n,) and b.times_ii.shape == (n,)
            assert b.b_i.shape == (2, n, 2) and b.b_ii.shape == (2, n, 2)
            assert b.cusp_points.shape == (2, 2) and b.barrier_point.shape == (2,)
            assert b.closed_curve().shape == (4 * n, 2)
            assert b.times_i[0] == 0.0 and np.all(np.diff(b.times_i) > 0) and np.all(np.diff(b.times_ii) > 0)
            np.testing.assert_allclose([b.times_i[-1], b.times_ii[0]], tu, rtol=1e-14)
            np.testing.assert_allclose(b.times_ii[-1], ts, rtol=1e-14)
            # B_I starts at x0; the cusp points end B_I and start B_II; x_s ends both B_II
            tol = 1e-12 * (L + np.abs(x0).max())
            np.testing.assert_allclose(b.b_i[:, 0], [x0, x0], rtol=0, atol=tol)
            np.testing.assert_allclose(b.b_i[:, -1], b.cusp_points, rtol=0, atol=tol)
            np.testing.assert_allclose(b.b_ii[:, 0], b.cusp_points, rtol=0, atol=tol)
            # (at t_s the branch formula has a square-root singularity, M = 0: the end points
            # are only sqrt(eps)-conditioned in t; test_barrier_point_accuracy is strict)
            np.testing.assert_allclose(b.b_ii[:, -1], [b.barrier_point, b.barrier_point], rtol=0, atol=1e-6 * L)
            # every point against paper eq. (boundary) + (motion), in mpmath
            for T, B in ((b.times_i, b.b_i), (b.times_ii, b.b_ii)):
                for k in range(0, n - 1, 3):
                    for br in range(2):
                        want = R.mrr_boundary_mp(x0, v0, u, mu, T[k], br)
                        np.testing.assert_allclose(B[br, k], [float(w) for w in want], rtol=0, atol=1e-11 * (L + np.abs(x0).max()))
            want = R.mrr_boundary_mp(x0, v0, u, mu, R.barrier_time_mp(v0, u, mu), 0)
            np.testing.assert_allclose(b.barrier_point, [float(w) for w in want], rtol=0, atol=1e-6 * L)
            # reaching times at the cusp points (triple root ~ t_u, cube-root conditioned)
            # and at the barrier point (t2 = t3 = t_s, t1 < t_u)
            for cp in b.cusp_points:
                rt = dampedra.reaching_times(p, mu, cp)
                got = rt.times[~np.isnan(rt.times)]
                assert np.all(np.abs(got - tu) <= 2e-4 * tu), (got, tu)
            rt = dampedra.reaching_times(p, mu, b.barrier_point)
            if rt.count == 3:
                np.testing.assert_allclose(rt.times[1:], ts, rtol=1e-6)
                assert rt.times[0] < tu
            else:
                assert rt.times[0] < tu


def test_mrr_boundary_carries_double_roots():
    """On B_I (t1 = t2) and B_II (t2 = t3) the double root is the formation time, to the
    sqrt(eps) conditioning of a double root; where rounding puts the point just outside
    (one root), a push inward by 1e-9 of the region's size recovers the pair."""
    sqrt_eps = math.sqrt(EPS)
    n_pairs = n_total = 0
    for x0, v0, u, mu, p, L, b in boundary_cases():
        n = 40
        for T, B, pair, other, inward in ((b.times_i, b.b_i, (0, 1), 2, -1.0), (b.times_ii, b.b_ii, (1, 2), 0, 1.0)):
            sel = np.arange(3, n - 3)
            for br in range(2):
                X = B[br, sel]
                tf = T[sel]
                rt = dampedra.reaching_times(p, mu, X)
                c, r = dampedra.isochrone(p, mu, tf)
                e = (X - c) / r[:, None]
                three = rt.count == 3
                n_total += len(sel)
                n_pairs += int(three.sum())
                t = rt.times[three]
                gap = np.abs(t[:, pair[1]] - t[:, pair[0]])
                assert np.all(gap <= 100 * sqrt_eps * tf[three]), gap / tf[three]
                assert np.all(np.abs(t[:, pair[0]] - tf[three]) <= 100 * sqrt_eps * tf[three])
                # the third root is a distinct, simple one on the right side of t_u
                tu = b.times_ii[0]
                assert np.all((t[:, other] > tu) if other == 2 else (t[:, other] < tu))
                if np.any(~three):
                    Y = X[~three] + inward * 1e-9 * L * e[~three]
                    r2 = dampedra.reaching_times(p, mu, Y)
                    assert np.all(r2.count == 3)
                    mid = 0.5 * (r2.times[:, pair[0]] + r2.times[:, pair[1]])
                    assert np.all(np.abs(mid - tf[~three]) <= 1e-3 * tf[~three])
    assert n_pairs >= 0.6 * n_total, (n_pairs, n_total)


def test_mrr_boundary_sides():
    """Points pushed off the boundary along the arrival heading e: 3 roots on the inside
    (towards the isochrone centre on B_I, away from it on B_II), 1 root on the outside."""
    for x0, v0, u, mu, p, L, b in boundary_cases():
        n = 40
        for T, B, inward in ((b.times_i, b.b_i, -1.0), (b.times_ii, b.b_ii, 1.0)):
            sel = np.arange(6, n - 6)
            for br in range(2):
                X = B[br, sel]
                c, r = dampedra.isochrone(p, mu, T[sel])
                e = (X - c) / r[:, None]
                for delta in (1e-9, 1e-7):  # the region is thin next to the cusp
                    ins = dampedra.reaching_times(p, mu, X + inward * delta * L * e)
                    out = dampedra.reaching_times(p, mu, X - inward * delta * L * e)
                    assert np.all(ins.count == 3), (x0, v0, u, mu, delta, ins.count)
                    assert np.all(out.count == 1), (x0, v0, u, mu, delta, out.count)


def test_barrier_point_accuracy():
    """x_s = x0 + v0 phi1(t_s) - u phi2(t_s) v0 / |v0| (eq. boundary with M = 0) has no
    cancellation; both B_II branches end there (MRRBoundary docstring)."""
    bad = []
    with M.workdps(DPS):
        for x0, v0, u, mu, p, L, b in boundary_cases():
            ts = R.barrier_time_mp(v0, u, mu)
            _, p1, p2 = R.phi_mp(ts, mu)
            s = M.sqrt(M.mpf(v0[0]) ** 2 + M.mpf(v0[1]) ** 2)
            want = np.array([float(M.mpf(x0[j]) + M.mpf(v0[j]) * (p1 - u * p2 / s)) for j in range(2)])
            sc = L + np.abs(x0).max()
            for got in (b.barrier_point, b.b_ii[0, -1], b.b_ii[1, -1]):
                err = np.abs(got - want).max() / sc
                if err > 1e-13:
                    bad.append((mu, err))
    assert not bad, bad


@pytest.mark.parametrize("mu", [0.0, 0.5])
def test_mrr_boundary_player_at_rest(mu):
    x0 = np.array([0.5, -1.0])
    b = dampedra.mrr_boundary(make_player(x0, (0.0, 0.0), 1.0), mu, 3)
    for arr in (b.b_i, b.b_ii, b.cusp_points, b.barrier_point):
        np.testing.assert_array_equal(arr.reshape(-1, 2), np.broadcast_to(x0, arr.reshape(-1, 2).shape))


# --------------------------------------------------------------------------------------
# mu -> 0 continuity
# --------------------------------------------------------------------------------------


def test_tiny_damping_matches_undamped():
    rng = np.random.default_rng(909)
    n_games = 0
    for _ in range(10):
        x0, v0, u, _ = random_player(rng, "zero")
        # time scale ~1 so that mu t ~ 1e-12
        p = make_player(x0, v0, u)
        ts0 = dampedra.barrier_time(p, 0.0)
        ts1 = dampedra.barrier_time(p, 1e-12)
        assert abs(ts1 - ts0) <= 1e-9 * ts0
        assert abs(dampedra.cusp_time(p, 1e-12) - dampedra.cusp_time(p, 0.0)) <= 1e-9 * ts0
        t = ts0 * np.linspace(0, 3, 31)
        c0, r0 = dampedra.isochrone(p, 0.0, t)
        c1, r1 = dampedra.isochrone(p, 1e-12, t)
        np.testing.assert_allclose(r1, r0, rtol=1e-9)
        np.testing.assert_allclose(c1, c0, rtol=0, atol=1e-9 * (np.abs(c0).max() + r0.max()))
        pts = sample_points(p, 0.0, rng, 300)
        a = dampedra.reaching_times(p, 0.0, pts)
        b = dampedra.reaching_times(p, 1e-12, pts)
        tmax = np.nanmax(a.times, axis=1)
        gaps = np.nanmin(np.where(a.count[:, None] == 3, np.diff(a.times, axis=1), np.inf), axis=1)
        ok = (a.count == 1) | (gaps > 1e-3 * tmax)
        assert ok.sum() > 250
        np.testing.assert_array_equal(a.count[ok], b.count[ok])
        np.testing.assert_allclose(b.times[ok], a.times[ok], rtol=1e-9)
        ga = dampedra.reaching_time_gradient(p, 0.0, pts[ok][:50])
        gb = dampedra.reaching_time_gradient(p, 1e-12, pts[ok][:50])
        np.testing.assert_allclose(gb, ga, rtol=1e-6)
        ba = dampedra.mrr_boundary(p, 0.0, 16)
        bb = dampedra.mrr_boundary(p, 1e-12, 16)
        sc = np.abs(x0).max() + np.hypot(*v0) * ts0
        np.testing.assert_allclose(bb.b_i, ba.b_i, rtol=0, atol=1e-9 * sc)
        np.testing.assert_allclose(bb.b_ii[:, :-1], ba.b_ii[:, :-1], rtol=0, atol=1e-9 * sc)
        np.testing.assert_allclose(bb.barrier_point, ba.barrier_point, rtol=0, atol=1e-6 * sc)  # sqrt(eps) at t_s
        # tangency times of a game with this player as the attacker
        xd = x0 + np.hypot(*v0) * ts0 * rng.normal(size=2)
        vd = v0 + rng.normal(size=2) * np.hypot(*v0)
        D = make_player(xd, vd, u * rng.uniform(1.2, 3.0))
        for kind in ("external", "internal"):
            g0 = dampedra.Game(p, D, 0.0).tangency_times(kind)
            g1 = dampedra.Game(p, D, 1e-12).tangency_times(kind)
            if len(g0) == 3 and np.min(np.diff(g0)) < 1e-3 * g0[-1]:
                continue  # a near-double root: counts may legitimately differ
            assert len(g0) == len(g1)
            np.testing.assert_allclose(g1, g0, rtol=1e-9)
            n_games += 1
    assert n_games >= 15


# --------------------------------------------------------------------------------------
# phi1, phi2
# --------------------------------------------------------------------------------------


def _phi_grid():
    rows = []
    for mu in (0.0, 1e-300, 1e-12, 1e-3, 0.7, 3.0, 1e3, 1e8):
        for x in (1e-150, 1e-20, 1e-12, 1e-9, 1e-8, 1e-6, 1e-4, 1e-3, 0.01, 0.04, 0.05, 0.06,
                  0.1, 0.25, 0.5, 1.0, 2.0, 10.0, 30.0, 100.0, 700.0, 745.0, 800.0, 1e4, 1e6):
            t = x / mu if mu > 0 else x
            if 1e-150 <= t <= 1e150:  # phi2 ~ t^2 / 2 stays a normal float
                rows.append((mu, t))
    return rows


def test_phi_against_mpmath():
    rows = _phi_grid()
    assert len(rows) > 120
    with M.workdps(60):
        for mu in sorted({r[0] for r in rows}):
            t = np.array([r[1] for r in rows if r[0] == mu])
            p1 = dampedra.phi1(t, mu)
            p2 = dampedra.phi2(t, mu)
            assert p1.shape == t.shape and p2.shape == t.shape
            for i, ti in enumerate(t):
                _, w1, w2 = R.phi_mp(ti, mu)
                assert abs(p1[i] - float(w1)) <= 1e-15 * float(w1), (mu, ti, p1[i], w1)
                assert abs(p2[i] - float(w2)) <= 1e-15 * float(w2), (mu, ti, p2[i], w2)
    # mu = 0 exactly: t and t^2 / 2
    t = np.array([0.0, 1e-100, 0.3, 1.0, 7.5, 1e100])
    np.testing.assert_array_equal(dampedra.phi1(t, 0.0), t)
    np.testing.assert_allclose(dampedra.phi2(t, 0.0), t * t / 2, rtol=EPS)
    # t = 0 for any damping, array shapes preserved
    for mu in (0.0, 1e-12, 2.0):
        assert dampedra.phi1(np.zeros((2, 3)), mu).shape == (2, 3)
        assert np.all(dampedra.phi2(np.zeros((2, 3)), mu) == 0.0)


def test_phi_identities_vectorised():
    """phi2' = phi1, phi1' = exp(-mu t) (central differences, float64) and the
    monotonicity of both (what the root structure of docs/theory: How the roots are isolated relies on)."""
    for mu in (0.0, 1e-12, 0.4, 5.0):
        t = np.linspace(0.01, 4.0, 400)
        h = 1e-5
        d2 = (dampedra.phi2(t + h, mu) - dampedra.phi2(t - h, mu)) / (2 * h)
        d1 = (dampedra.phi1(t + h, mu) - dampedra.phi1(t - h, mu)) / (2 * h)
        np.testing.assert_allclose(d2, dampedra.phi1(t, mu), rtol=1e-8)
        np.testing.assert_allclose(d1, np.exp(-mu * t), rtol=1e-7, atol=1e-10)
        assert np.all(np.diff(dampedra.phi1(t, mu)) > 0) and np.all(np.diff(dampedra.phi2(t, mu)) > 0)


# --------------------------------------------------------------------------------------
# scale invariance: (x, v, u) -> s (x, v, u) leaves every time unchanged
# --------------------------------------------------------------------------------------


def _scaled_times(s, mu):
    p = make_player(np.array([0.3, -0.2]) * s, np.array([2.0, 1.0]) * s, 1.3 * s)
    pts = np.array([[1.0, 1.0], [1.2, 0.6], [0.4, -0.1], [0.3, -0.2]]) * s
    rt = dampedra.reaching_times(p, mu, pts)
    return rt.count, rt.times, dampedra.barrier_time(p, mu), dampedra.cusp_time(p, mu)


SCALES = [1e-100, 1e-7, 1e-3, 1e3, 1e7, 1e100]


@pytest.mark.parametrize("s", [1e160, 1e-170])
def test_scales_beyond_the_accepted_range_are_rejected(s):
    """Beyond 1e150 (or a thrust below 1e-150) squared lengths overflow or underflow:
    the package refuses such input with a clear message instead of wrong times."""
    with pytest.raises(ValueError, match="rescale the units"):
        _scaled_times(s, 0.7)


@pytest.mark.parametrize("s", SCALES)
@pytest.mark.parametrize("mu", [0.0, 0.7])
def test_scale_invariance(s, mu):
    c1, t1, ts1, tu1 = _scaled_times(1.0, mu)
    cs, tS, tss, tus = _scaled_times(s, mu)
    np.testing.assert_array_equal(cs, c1)
    np.testing.assert_allclose(tS, t1, rtol=1e-7)
    assert abs(tss - ts1) <= 1e-12 * ts1
    assert abs(tus - tu1) <= 1e-12 * tu1
