"""Reaching times of fast players (R = mu |v0| / u from 1 to 1e12) and the edge cases of
the accepted input range, against the 40-digit reference of tests/reference.

Points are built on the player's own Normal trajectories at known times, in mpmath, so a
root is known by construction; each is rounded to doubles and its true root found by a
high-precision Newton step from the known time. Every root the core returns is then
certified by the reference: F changes sign across ``r (1 +- tol)`` with
``tol = 4e-15 * kappa`` (``kappa`` the root's condition number: the sensitivity of F to
relative perturbations of ``a = x0 - x``, ``b = v0`` and ``k = u``, over ``t |F'(t)|``), and
at most 1e-13 where the root is simple with ``kappa < 1e2``.

Outside a band of relative width 1e-9 around the MRR boundary (``_band``: the relative
move of the point that makes a critical value of F vanish) the root counts must agree
with the reference. Inside it, the pair of near-double roots next to that critical point
is exempt: it is decided by digits the input does not carry (the one-ulp neighbours of
such a point have different true root counts, see ``test_pair_decided_below_the_input_rounding``),
and near a double root the roots move like the square root of a perturbation, which the
linear condition number ``kappa`` does not see. Near-double roots still come in pairs or
not at all, and every other root must meet its tolerance."""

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


BAND = 1e-9
_EXEMPT: list[float] = []  # band distances of the exempted roots, for the report


def _critical_points(fam):
    """The critical points of F in (0, inf) (none or two: c1 < t2 < c2, docs/theory), by
    bisection on the signs of H_s and H_ss in the reference precision."""
    a, b, k, mu = fam
    ab = a[0] * b[0] + a[1] * b[1]
    bb = b[0] ** 2 + b[1] ** 2

    def h_s(t):
        em, p1, p2 = R.phi_mp(t, mu)
        return k * k * p1 * p2 - em * (ab + bb * p1)

    def h_ss(t):
        em, p1, p2 = R.phi_mp(t, mu)
        return k * k * (p1 * p1 + p2) - bb * em * em

    if bb == 0:
        return []
    hi = M.mpf(1)
    while h_ss(hi) < 0:
        hi *= 2
    t2 = R.bisect_mp(h_ss, 0, hi)
    if not (ab < 0 and h_s(t2) < 0):
        return []
    hi = 2 * t2
    while h_s(hi) < 0:
        hi *= 2
    return [R.bisect_mp(h_s, 0, t2), R.bisect_mp(h_s, t2, hi)]


def _band(fam):
    """(relative distance of the point from the MRR boundary, the critical point nearest to
    a double root): min over the critical points c of |F(c)| / (2 |d(c)| |a|), the relative
    move of x = x0 - a that makes F(c) vanish. inf without critical points."""
    a, b, k, mu = fam
    an = M.sqrt(a[0] ** 2 + a[1] ** 2)
    best = (math.inf, None)
    for c in _critical_points(fam):
        _, p1, p2 = R.phi_mp(c, mu)
        d = [a[i] + b[i] * p1 for i in range(2)]
        dn = M.sqrt(d[0] ** 2 + d[1] ** 2)
        val = d[0] ** 2 + d[1] ** 2 - (k * p2) ** 2
        rel = float(abs(val) / (2 * dn * an)) if dn > 0 else 0.0
        best = min(best, (rel, c), key=lambda z: z[0])
    return best


def _exempt(fam, t, band):
    """Whether time t belongs to the near-double pair of a point in the boundary band."""
    rel, c = band
    return rel < BAND and c is not None and abs(M.mpf(t) - c) <= 1e-6 * c


def _check(cases):
    """Returns (roots checked, known roots found) after asserting every certificate."""
    checked = found = 0
    exempt = _EXEMPT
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
            band = None  # computed only where a check fails
            for r in roots:
                kappa = _kappa(fam, r)
                if not math.isfinite(kappa) or kappa > 1e12:
                    continue  # a double root: no sign change to certify
                if not _sign_change(fam, r, _tol(kappa)):
                    band = band or _band(fam)
                    assert _exempt(fam, r, band), (cases[i], row, r, kappa, band)
                    exempt.append(band[0])
                    continue
                checked += 1
            true = _true_root_near(fam, T)
            if true is None:
                continue
            kappa = _kappa(fam, true)
            if not math.isfinite(kappa) or kappa > 1e12:
                continue
            err = np.min(np.abs(roots - float(true))) / float(true)
            if err > _tol(kappa):
                band = band or _band(fam)
                assert _exempt(fam, true, band), (cases[i], row, float(true), kappa, err, band)
                exempt.append(band[0])
                continue
            found += 1
    return checked, found


def test_fast_players_default_tier():
    cases = _build(np.random.default_rng(7), 300)
    checked, found = _check(cases)
    assert checked >= 300 and found >= 250, (checked, found)


@pytest.mark.slow
def test_fast_players_5000():
    # R log-uniform over [1, 1e12]
    _EXEMPT.clear()
    cases = _build(np.random.default_rng(11), 5000, log_r=(0.0, 12.0))
    checked, found = _check(cases)
    assert checked >= 5000 and found >= 4000, (checked, found)
    # the exempted pairs lie far inside the band, within a few ulps of the boundary
    assert all(e < 1e-13 for e in _EXEMPT), sorted(_EXEMPT)[-5:]


@pytest.mark.slow
def test_fast_players_beyond_1e9():
    _EXEMPT.clear()
    cases = _build(np.random.default_rng(11), 2000, log_r=(9.0, 12.0))
    checked, found = _check(cases)
    assert checked >= 2000 and found >= 1600, (checked, found)
    assert all(e < 1e-13 for e in _EXEMPT), sorted(_EXEMPT)[-5:]


def test_pair_decided_below_the_input_rounding():
    # R = 3.2e10: the point lies on the Normal path at t = 0.0559246, 1.6e-17 (relative)
    # from the MRR boundary. Its true roots are t1 < t2 within 1e-14 of each other and
    # t3 = 3.05e10; among its one-ulp neighbours some have three roots and some one, so
    # the pair is decided by digits below the rounding of the input.
    v0 = (22257430696.341995, -23325492191.055614)
    x = (1210571459.5195417, -1268662834.9393964)
    fam = _family((0.0, 0.0), v0, 1.0, 1.0, x)
    rel, c = _band(fam)
    assert rel < 1e-16 and abs(float(c) - 0.05592457264452534) < 1e-12
    counts = set()
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            xx = tuple(float(np.nextafter(x[i], math.copysign(math.inf, s))) if s else x[i]
                       for i, s in enumerate((dx, dy)))
            f_c = _f(_family((0.0, 0.0), v0, 1.0, 1.0, xx), c)[0]
            counts.add(3 if f_c < 0 else 1)
    assert counts == {1, 3}
    # the core answers for a point of the band: the pair or nothing, and t3 to its tolerance
    t = dampedra.reaching_times(dampedra.Player((0.0, 0.0), v0, 1.0), 1.0, [x]).times[0]
    roots = t[np.isfinite(t)]
    assert len(roots) in (1, 3)
    t3 = _true_root_near(fam, roots[-1])
    assert t3 is not None and float(t3) > 3e10
    assert abs(roots[-1] - float(t3)) <= _tol(_kappa(fam, t3)) * float(t3)
    if len(roots) == 3:
        assert abs(roots[0] - float(c)) <= 1e-13 * float(c) and abs(roots[1] - float(c)) <= 1e-13 * float(c)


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


def test_root_beyond_the_evaluable_range_is_inf():
    # mu = 0, u = 1e-86, |v0| = 1.8e74: the root is about 2 |v0| / u = 3.6e160 time units,
    # where phi2 = t^2 / 2 overflows: inf (as for a root beyond the doubles), never a
    # number that F could not check (it was 1% off, and 1e234 for u = 3e-86)
    v0 = (-1.7782794100389228e74, -1.0)
    for u in (1e-86, 3e-86):
        t = dampedra.reaching_times(dampedra.Player((0.0, 0.0), v0, u), 0.0, [[0.0, -1.0]]).times[0]
        assert t[0] == math.inf and np.isnan(t[1]), (u, t)
    # just inside the range the root is a checked number: 2 |v0| / u to rounding
    t = dampedra.reaching_times(dampedra.Player((0.0, 0.0), (-1.0, 0.0), 1e-150), 0.0, [[0.0, -1.0]]).times[0]
    assert t[0] == pytest.approx(2e150, rel=1e-12), t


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
        # checked where the input determines both times: the rounding of the disk centre
        # x0 + v0 phi1 (about eps (|x0 - x| + |v0| phi1)) small beside the radius u phi2
        # at the root. Fast players far out along their path (R = 1e26, the point on the
        # path) have centres rounded by more than the radius; their roots are decided by
        # digits the input does not carry (docs/theory: What double precision can decide).
        if t[0] < np.inf and _determined(p, mu, q[0], u, t[0]) and _determined(p, mu, q[0], u2, t2[0]):
            assert t2[0] <= t[0] * (1 + 1e-12), (s, t, t2)


def _determined(p, mu, x, u, t):
    """Whether the disk centre at the root t is rounded by at most 1e-6 of the disk radius."""
    t, mu, u = float(t), float(mu), float(u)  # Python floats: overflow to inf, no warning
    if not math.isfinite(t) or t == 0.0:
        return True
    p1 = t if mu * t < 1e-12 else -math.expm1(-mu * t) / mu
    p2 = t * t / 2 if mu * t < 1e-6 else (t - p1) / mu
    a = math.hypot(float(p.position[0]) - float(x[0]), float(p.position[1]) - float(x[1]))
    centre_rounding = 4e-16 * (a + math.hypot(float(p.velocity[0]), float(p.velocity[1])) * p1)
    return centre_rounding <= 1e-6 * u * p2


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
