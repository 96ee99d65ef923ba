"""Reaching times of fast players (R = mu |v0| / u from 1 to 1e12) and the edge cases of
the accepted input range, against the 40-digit reference of tests/reference.

Points are built on the player's own Normal trajectories at known times, in mpmath, so a
root is known by construction; each is rounded to doubles and its true root found by a
high-precision Newton step from the known time. Every root the core returns is then
certified by the reference: F changes sign across ``r (1 +- tol)`` with
``tol = 4e-15 * kappa`` (``kappa`` the root's condition number: the sensitivity of F to
relative perturbations of ``a = x0 - x``, ``b = v0`` and ``k = u``, over ``t |F'(t)|``), and
at most 1e-13 where the root is simple with ``kappa < 1e2``."""

from __future__ import annotations

import math

import numpy as np
import pytest

import dampedra
import reference as R

M = R.M


def _family(x0, v0, u, mu, x):
    a = [M.mpf(x0[i]) - M.mpf(x[i]) for i in range(2)]
    b = [M.mpf(v0[i]) for i in range(2)]
    return a, b, M.mpf(u), M.mpf(mu)


def _f(fam, t):
    """F(t) = |a + b phi1|^2 - (k phi2)^2, its t-derivative, and its sensitivity to relative
    perturbations of the data: sum |dF/dp| |p| over the components of a, b and k."""
    a, b, k, mu = fam
    em, p1, p2 = R.phi_mp(t, mu)
    d = [a[i] + b[i] * p1 for i in range(2)]
    dd = d[0] ** 2 + d[1] ** 2
    r = k * p2
    val = dd - r * r
    der = 2 * (d[0] * b[0] + d[1] * b[1]) * em - 2 * k * r * p1
    sens = sum(2 * abs(d[i]) * (abs(a[i]) + abs(b[i]) * p1) for i in range(2)) + 2 * r * r
    return val, der, sens


def _kappa(fam, t):
    _, der, scale = _f(fam, t)
    if der == 0:
        return math.inf
    return float(scale / abs(M.mpf(t) * der))


def _tol(kappa):
    tol = 4e-15 * max(kappa, 1.0)
    return min(tol, 1e-13) if kappa < 1e2 else tol


def _sign_change(fam, r, tol):
    lo, hi = M.mpf(r) * (1 - M.mpf(tol)), M.mpf(r) * (1 + M.mpf(tol))
    flo, fhi = _f(fam, lo)[0], _f(fam, hi)[0]
    return flo == 0 or fhi == 0 or (flo < 0) != (fhi < 0)


def _true_root_near(fam, t):
    """Newton in 40 digits from t; None when it wanders (a near-double root)."""
    x = M.mpf(t)
    for _ in range(60):
        v, d, _ = _f(fam, x)
        if d == 0:
            return None
        step = v / d
        x -= step
        if x <= 0:
            return None
        if abs(step) <= M.mpf(10) ** (-35) * x:
            break
    return x if abs(x - t) <= 1e-6 * t else None


def _build(rng, n, log_r=(0.0, 12.0)):
    """n players (x0 = 0, u = 1) with R log-uniform in [1, 1e12] (10^log_r) and mu in
    {0, 1e-8, 1, 50}; each with one point on its own Normal trajectory at a known time."""
    cases = []
    for _ in range(n):
        mu = float(rng.choice([0.0, 1e-8, 1.0, 50.0]))
        ratio = 10.0 ** rng.uniform(*log_r)
        speed = ratio / mu if mu > 0 else ratio  # mu = 0: R = |v0| / u with a unit time
        th0 = rng.uniform(-math.pi, math.pi)
        v0 = (speed * math.cos(th0), speed * math.sin(th0))
        u = 1.0
        ts = float(R.barrier_time_mp(v0, u, mu))
        T = ts * 10.0 ** rng.uniform(-3.0, 1.0)
        heading = rng.uniform(-math.pi, math.pi)
        x, _ = R.normal_state_mp((0.0, 0.0), v0, u, mu, heading, T)
        cases.append(((0.0, 0.0), v0, u, mu, (float(x[0]), float(x[1])), T))
    return cases


def _check(cases):
    """Returns (roots checked, known roots found) after asserting every certificate."""
    checked = found = 0
    by_player = {}
    for i, c in enumerate(cases):
        by_player.setdefault((c[1], c[2], c[3]), []).append(i)
    for (v0, u, mu), idx in by_player.items():
        p = dampedra.Player((0.0, 0.0), v0, u)
        pts = np.array([cases[i][4] for i in idx])
        rt = dampedra.reaching_times(p, mu, pts).times
        for row, i in zip(rt, idx):
            x0, _, _, _, x, T = cases[i]
            fam = _family(x0, v0, u, mu, x)
            roots = row[np.isfinite(row)]
            assert len(roots) in (1, 3), (cases[i], row)
            for r in roots:
                kappa = _kappa(fam, r)
                if not math.isfinite(kappa) or kappa > 1e12:
                    continue  # a double root: no sign change to certify
                assert _sign_change(fam, r, _tol(kappa)), (cases[i], row, r, kappa)
                checked += 1
            true = _true_root_near(fam, T)
            if true is None:
                continue
            kappa = _kappa(fam, true)
            if not math.isfinite(kappa) or kappa > 1e12:
                continue
            err = np.min(np.abs(roots - float(true))) / float(true)
            assert err <= _tol(kappa), (cases[i], row, float(true), kappa, err)
            found += 1
    return checked, found


def test_fast_players_default_tier():
    cases = _build(np.random.default_rng(7), 300)
    checked, found = _check(cases)
    assert checked >= 300 and found >= 250, (checked, found)


@pytest.mark.slow
def test_fast_players_5000():
    # R up to 1e9; beyond it see the known failures below
    cases = _build(np.random.default_rng(11), 5000, log_r=(0.0, 9.0))
    checked, found = _check(cases)
    assert checked >= 5000 and found >= 4000, (checked, found)


@pytest.mark.slow
@pytest.mark.xfail(reason="known defect: for R > 1e9 a root can be lost or wrongly paired (16 of 5000 "
                          "points over R in [1, 1e12]: 2 with R in [2e9, 7e9], 14 beyond 3e10)", strict=True)
def test_fast_players_beyond_1e9():
    cases = _build(np.random.default_rng(11), 2000, log_r=(9.0, 12.0))
    _check(cases)


@pytest.mark.xfail(reason="known defect: t1 ~ 0.056 and t2 are lost for R = 3.2e10 (the core gives one "
                          "root, 3.05e10: a wrong first reaching time)", strict=True)
def test_lost_pair_at_r_3e10():
    v0 = (22257430696.341995, -23325492191.055614)
    x = (1210571459.5195417, -1268662834.9393964)  # on the Normal path at t = 0.0559246
    t = dampedra.reaching_times(dampedra.Player((0.0, 0.0), v0, 1.0), 1.0, [x]).times[0]
    fam = _family((0.0, 0.0), v0, 1.0, 1.0, x)
    true = _true_root_near(fam, 0.05592457264452534)
    assert true is not None
    assert np.min(np.abs(t - float(true))) <= 1e-9 * float(true)


# --------------------------------------------------------------------------------------
# the issue's reproducers
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "speed, heading, t, want",
    [
        (1e10, 3 * math.pi / 4, 10.0, [9.999971965226437, 10.000000000001548, 454006.66166188247]),
        (1e6, math.pi / 2, 14.0, [14.000000000000001]),
        (1e3, math.pi, 14.0, [14.000000000000019]),
    ],
)
def test_issue_reproducers(speed, heading, t, want):
    v0 = (speed, 0.0)
    x, _ = R.normal_state_mp((0.0, 0.0), v0, 1.0, 1.0, heading, t)
    pt = (float(x[0]), float(x[1]))
    row = dampedra.reaching_times(dampedra.Player((0.0, 0.0), v0, 1.0), 1.0, [pt]).times[0]
    roots = row[np.isfinite(row)]
    fam = _family((0.0, 0.0), v0, 1.0, 1.0, pt)
    for w in want:
        true = _true_root_near(fam, w)
        assert true is not None
        err = np.min(np.abs(roots - float(true))) / float(true)
        assert err <= _tol(_kappa(fam, true)), (roots, float(true), err)


def test_cusp_time_of_a_fast_player():
    # t_u of Player((0,0),(1e10,0),1) at mu = 1: 21.492010303805434 (the issue's value)
    got = dampedra.cusp_time(dampedra.Player((0.0, 0.0), (1e10, 0.0), 1.0), 1.0)
    want = float(R.cusp_time_mp((1e10, 0.0), 1.0, 1.0))
    assert abs(want - 21.492010303805434) <= 1e-12 * want
    assert abs(got - want) <= 1e-13 * want, (got, want)


def test_decay_far_out_is_exp_minus_x():
    _, v = dampedra.normal_trajectory(dampedra.Player((0.0, 0.0), (1.0, 0.0), 1.0), 1.0, 0.0, [30.0, 40.0],
                                      accel=0.0)
    for vi, t in zip(v[:, 0], (30.0, 40.0)):
        want = float(M.exp(-t))
        assert abs(vi - want) <= 4e-16 * want, (vi, want)


def test_point_next_to_x0_has_the_root_count_of_its_side():
    p = dampedra.Player((0.0, 0.0), (1.0, 0.0), 1.0)
    at_x0 = dampedra.reaching_times(p, 1.0, [[0.0, 0.0]]).times[0]
    for eps in (1e-100, 1.5e-162):
        side = dampedra.reaching_times(p, 1.0, [[eps, eps]]).times[0]
        assert np.isnan(side[1]) and side[0] == pytest.approx(at_x0[2], rel=1e-14)
        ahead = dampedra.reaching_times(p, 1.0, [[eps, 0.0]]).times[0]
        assert np.all(np.isfinite(ahead)) and ahead[0] == pytest.approx(eps, rel=1e-12)


def test_root_beyond_the_doubles_is_inf_never_zero():
    # mu = 1e150, u = 1e-150, point (1e150, 0): the root is about 1e450
    t = dampedra.reaching_times(dampedra.Player((0.0, 0.0), (0.0, 0.0), 1e-150), 1e150, [[1e150, 0.0]]).times[0]
    assert t[0] == math.inf or np.isnan(t[0]) is False and t[0] > 1e300


def test_barrier_time_without_underflow():
    got = dampedra.barrier_time(dampedra.Player((0.0, 0.0), (1e-30, 0.0), 1.0), 1e-300)
    want = float(R.barrier_time_mp((1e-30, 0.0), 1.0, 1e-300))
    assert abs(got - want) <= 1e-15 * want, (got, want)


# --------------------------------------------------------------------------------------
# properties over the whole accepted input range
# --------------------------------------------------------------------------------------

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def _magnitude(lo, hi):
    """0 or +-10^e with e uniform in [lo, hi] (the accepted range is wide in exponent)."""
    return st.one_of(st.just(0.0), st.builds(lambda s, e: s * 10.0 ** e, st.sampled_from([-1.0, 1.0]),
                                              st.floats(lo, hi)))


_state = st.tuples(_magnitude(-150, 150), _magnitude(-150, 150), _magnitude(-150, 150), _magnitude(-150, 150),
                   st.floats(-150, 150), st.one_of(st.just(0.0), st.floats(-150, 150).map(lambda e: 10.0 ** e)),
                   _magnitude(-150, 150), _magnitude(-150, 150), st.floats(1.0001, 100.0))


def _property(s):
    vx, vy, px, py, ue, mu, qx, qy, grow = s
    u = 10.0 ** ue
    p = dampedra.Player((px, py), (vx, vy), u)
    q = [[qx, qy]]
    t = dampedra.reaching_times(p, mu, q).times[0]
    assert not np.isnan(t[0]), (s, t)  # a first reaching time always exists (maybe inf)
    roots = t[~np.isnan(t)]  # inf: a root beyond the doubles
    assert len(roots) in (1, 3) and np.all(roots >= 0.0) and np.all(roots[1:] >= roots[:-1]), (s, t)
    u2 = u * grow
    if u2 <= 1e150:
        # Lemma t-change: a larger thrust bound reaches every point no later
        t2 = dampedra.reaching_times(p.with_accel(u2), mu, q).times[0]
        assert not np.isnan(t2[0])
        assert t2[0] <= t[0] * (1 + 1e-12) or t[0] == np.inf, (s, t, t2)


@settings(max_examples=5000)
@given(_state)
def test_properties_default_tier(s):
    _property(s)


@pytest.mark.slow
@settings(max_examples=100_000)
@given(_state)
def test_properties_slow_tier(s):
    _property(s)


def test_internal_tangency_reproducer():
    # the issue's game: k = u_D - u = 1.05e-6, a condition number of 2.2e5 (the core gave
    # 17.432108442532847, 3.3e-6 off)
    xa, va = (-4.397475291019838, -2.414643122752187), (2.96765075756422, 1.072884905393522)
    xd, vd, ud = (-1.857915334070264, -1.8482198580678944), (0.4280810744585075, 0.5064473465687414), 1.0490720056823803
    u = 1.0490709566103746
    g = dampedra.Game(dampedra.Player(xa, va, 0.7112531972104778), dampedra.Player(xd, vd, ud), 1.0)
    got = g.tangency_times("internal", u)
    a = [M.mpf(xa[i]) - M.mpf(xd[i]) for i in range(2)]
    b = [M.mpf(va[i]) - M.mpf(vd[i]) for i in range(2)]
    fam = (a, b, M.mpf(ud) - M.mpf(u), M.mpf(1))
    true = _true_root_near(fam, 17.432050637745686)
    assert true is not None and abs(float(true) - 17.432050637745686) <= 1e-15 * 17.5
    err = np.min(np.abs(got - float(true))) / float(true)
    assert err <= _tol(_kappa(fam, true)), (got, float(true), err)
