"""The reference of tests/reference, checked on its own: it never imports the package, and
its numbers agree with closed forms that share nothing with it (the undamped quartic,
the mu -> 0 limit, t_s, the undamped t_u, the isochrone radius, Apollonius circles).

Nothing here calls ``dampedra``: these checks hold whatever the package does.
"""

from __future__ import annotations

import ast
import math
import os
import subprocess
import sys

import numpy as np
import pytest

import reference as R

M = R.M
HERE = os.path.dirname(os.path.abspath(__file__))
REF_DIR = os.path.join(HERE, "reference")


# --------------------------------------------------------------------------------------
# independence
# --------------------------------------------------------------------------------------


def test_importing_the_reference_does_not_import_the_package():
    """A fresh interpreter with the package importable: importing ``reference`` (and each
    of its modules) leaves no ``dampedra`` module in ``sys.modules``."""
    code = (
        "import sys\n"
        f"sys.path.insert(0, {HERE!r})\n"
        "import reference, reference.kinematics, reference.roots, reference.regions, "
        "reference.l_trace, reference.cases, reference.pair_flip\n"
        "bad = sorted(m for m in sys.modules if m == 'dampedra' or m.startswith('dampedra.'))\n"
        "print('modules:', bad)\n"
        "import dampedra  # the package is importable here, so the check above can fail\n"
        "print('package:', 'dampedra' in sys.modules)\n"
    )
    env = dict(os.environ)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    assert "modules: []" in out.stdout, out.stdout
    assert "package: True" in out.stdout, out.stdout


def test_reference_sources_name_no_package_module():
    """No import statement of tests/reference names dampedra (or a test module)."""
    files = sorted(f for f in os.listdir(REF_DIR) if f.endswith(".py"))
    assert {"__init__.py", "kinematics.py", "roots.py", "regions.py", "l_trace.py", "pair_flip.py"} <= set(files)
    for f in files:
        with open(os.path.join(REF_DIR, f), encoding="utf-8") as fh:
            tree = ast.parse(fh.read())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module or ""]
            for n in names:
                top = n.split(".")[0]
                assert top in {"numpy", "mpmath", "math", "dataclasses", "typing", "__future__"}, (f, n)


# --------------------------------------------------------------------------------------
# kinematics
# --------------------------------------------------------------------------------------

PHI_CASES = [(mu, x / mu if mu else x) for mu in (0.0, 1e-300, 1e-9, 0.3, 4.0, 1e6)
             for x in (1e-150, 1e-101, 1e-99, 1e-12, 1e-3, 0.1, 0.999, 1.0, 1.001, 5.0, 60.0, 700.0)]


def test_phi_mp_against_the_direct_formulas_at_high_precision():
    """All three branches (series, expm1 with guard digits, exp) against (1 - e^{-x}) / mu
    and (t - phi1) / mu evaluated with enough digits to absorb the cancellation."""
    n = 0
    for mu, t in PHI_CASES:
        if not 1e-150 <= t <= 1e150:
            continue
        em, p1, p2 = R.phi_mp(t, mu)
        with M.workdps(2 * R.DPS + 400):
            T, U = M.mpf(t), M.mpf(mu)
            if U == 0:
                w = (M.mpf(1), T, T * T / 2)
            else:
                e = M.exp(-U * T)
                w1 = (1 - e) / U
                w = (e, w1, (T - w1) / U)
        for got, want in zip((em, p1, p2), w):
            assert abs(got - want) <= M.mpf(10) ** (-R.DPS + 2) * abs(want), (mu, t)
        n += 1
    assert n > 40


def test_phi_np_against_phi_mp():
    # the direct formula for phi2 loses up to 1.6 digits just above mu t = 0.05
    for dtype in (np.float64, np.longdouble):
        rel = 64 * float(np.finfo(dtype).eps)
        for mu in (0.0, 1e-12, 0.3, 4.0):
            t = np.concatenate([[0.0], np.geomspace(1e-9, 50.0, 60)])
            em, p1, p2 = R.phi_np(t.astype(dtype), mu, dtype)
            assert p1.dtype == dtype
            for i in range(1, t.size):
                w = R.phi_mp(t[i], mu)
                for got, want in zip((em[i], p1[i], p2[i]), w):
                    assert abs(float(got) - float(want)) <= rel * float(want) + (rel if want == 1 else 0), (mu, t[i])
            assert p1[0] == 0 and p2[0] == 0 and em[0] == 1


def test_small_damping_tends_to_the_undamped_closed_forms():
    """mu -> 0: phi1 -> t, phi2 -> t^2 / 2, t_s -> |v0| / u, t_u -> |v0| / (u sqrt(3/2))."""
    v0, u = (3.0, -4.0), 1.7  # |v0| = 5 exactly
    for t in (1e-3, 0.5, 3.0):
        em, p1, p2 = R.phi_mp(t, 1e-30)
        assert abs(p1 - t) <= 1e-28 * t and abs(p2 - M.mpf(t) ** 2 / 2) <= 1e-28 * t * t
    assert abs(R.barrier_time_mp(v0, u, 1e-30) - 5 / M.mpf(u)) <= 1e-25
    assert R.barrier_time_mp(v0, u, 0.0) == 5 / M.mpf(u)
    want_tu = 5 / (M.mpf(u) * M.sqrt(M.mpf(1.5)))
    assert abs(R.cusp_time_mp(v0, u, 0.0) - want_tu) <= 1e-35 * want_tu
    assert abs(R.cusp_time_mp(v0, u, 1e-30) - want_tu) <= 1e-28 * want_tu  # first order in mu t


@pytest.mark.parametrize("mu", [0.0, 0.4, 3.0])
def test_barrier_time_stops_the_player_and_cusp_time_lies_before(mu):
    """At t_s full braking has cancelled the initial speed: |v0| e^{-mu t_s} = u phi1(t_s)
    (paper eq. ts); 0 < t_u < t_s."""
    v0, u = (1.3, 0.4), 0.9
    ts = R.barrier_time_mp(v0, u, mu)
    em, p1, _ = R.phi_mp(ts, mu)
    spd = M.sqrt(M.mpf(v0[0]) ** 2 + M.mpf(v0[1]) ** 2)
    assert abs(spd * em - u * p1) <= M.mpf(10) ** -35 * spd
    tu = R.cusp_time_mp(v0, u, mu)
    assert 0 < tu < ts


@pytest.mark.parametrize("mu", [0.0, 0.7])
def test_normal_state_solves_the_dynamics(mu):
    """x' = v and v' = -mu v + u e by central differences of the closed form, x(0) = x0,
    v(0) = v0, and the position lies on the isochrone of radius u phi2(t) (Lemma 1;
    u t^2 / 2 undamped)."""
    x0, v0, u, th = (0.3, -1.0), (2.0, 0.5), 1.3, 2.1
    e = (M.cos(th), M.sin(th))
    x, v = R.normal_state_mp(x0, v0, u, mu, th, 0.0)
    assert x == [M.mpf(z) for z in x0] and v == [M.mpf(z) for z in v0]
    for t in (0.01, 0.8, 4.0):
        h = M.mpf(t) * M.mpf(10) ** -12
        xp, vp = R.normal_state_mp(x0, v0, u, mu, th, t + h)
        xm, vm = R.normal_state_mp(x0, v0, u, mu, th, t - h)
        x, v = R.normal_state_mp(x0, v0, u, mu, th, t)
        for i in range(2):
            assert abs((xp[i] - xm[i]) / (2 * h) - v[i]) <= 1e-18 * (1 + abs(v[i]))
            acc = (vp[i] - vm[i]) / (2 * h)
            assert abs(acc - (-mu * v[i] + u * e[i])) <= 1e-18 * (1 + abs(acc))
        c, r = R.isochrone_mp(x0, v0, u, mu, t)
        assert abs(M.sqrt((x[0] - c[0]) ** 2 + (x[1] - c[1]) ** 2) - r) <= 1e-35 * r
        if mu == 0:
            assert abs(r - M.mpf(u) * M.mpf(t) ** 2 / 2) <= 1e-35 * r


@pytest.mark.parametrize("mu", [0.0, 0.8])
def test_mrr_boundary_points_carry_a_double_root(mu):
    """A point of the boundary of eq. (boundary) at parameter t: F(t) = 0 and F'(t) = 0 there
    (central differences of the mpmath F), i.e. t is a double root."""
    x0, v0, u = (0.2, 0.1), (2.0, -1.0), 1.0
    ts = R.barrier_time_mp(v0, u, mu)
    for f in (0.15, 0.5, 0.85):
        t = f * ts
        for br in (0, 1):
            x = R.mrr_boundary_mp(x0, v0, u, mu, t, br)
            a = [M.mpf(x0[i]) - x[i] for i in range(2)]
            h = t * M.mpf(10) ** -15
            F0 = R.family_mp(a, v0, u, mu, t)
            dF = (R.family_mp(a, v0, u, mu, t + h) - R.family_mp(a, v0, u, mu, t - h)) / (2 * h)
            scale = (M.sqrt(x0[0] ** 2 + x0[1] ** 2) + 3 + u * R.phi2_mp(t, mu)) ** 2
            assert abs(F0) <= 1e-35 * scale and abs(dF) <= 1e-12 * scale, (f, br, float(F0), float(dF))
    pts, hdg = R.mrr_boundary_np(x0, v0, u, mu, [float(0.5 * ts)])
    for br in (0, 1):
        want = R.mrr_boundary_mp(x0, v0, u, mu, float(0.5 * ts), br)
        assert np.allclose(pts[br, 0], [float(w) for w in want], rtol=0, atol=1e-14)
        assert abs(np.hypot(*hdg[br, 0]) - 1) < 1e-14


# --------------------------------------------------------------------------------------
# the root family
# --------------------------------------------------------------------------------------


def _quartic_roots(a, b, k):
    """Positive real roots of |a + b t|^2 = (k t^2 / 2)^2 (the undamped family), from the
    polynomial's companion matrix, each polished by Newton in mpmath."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    coef = [k * k / 4, 0.0, -(b @ b), -2 * (a @ b), -(a @ a)]
    out = []
    for z in np.roots(coef):
        if abs(z.imag) > 1e-6 * (1 + abs(z)) or z.real <= 0:
            continue
        t = M.mpf(z.real)
        for _ in range(100):
            f = (a[0] + b[0] * t) ** 2 + (a[1] + b[1] * t) ** 2 - (k * t * t / 2) ** 2
            d = 2 * ((a[0] + b[0] * t) * b[0] + (a[1] + b[1] * t) * b[1]) - k * k * t ** 3
            t -= f / d
        out.append(float(t))
    return sorted(out)


@pytest.mark.parametrize("n", [60, pytest.param(600, marks=pytest.mark.slow)])
def test_solve_family_against_the_undamped_quartic(n):
    """mu = 0: the reference roots are the positive roots of a quartic, to 1e-13 relative,
    with the same count, away from double roots (deg >= 1e-6)."""
    rng = np.random.default_rng(1 if n == 60 else 2)
    x0 = rng.normal(size=(n, 2))
    v0 = 2 * rng.normal(size=(n, 2))
    u = rng.uniform(0.3, 2.0, n)
    pts = x0 + v0 * rng.uniform(0, 2, (n, 1)) + rng.normal(size=(n, 2))
    ref = R.reaching_times(x0, v0, u, np.zeros(n), pts)
    checked = three = 0
    for i in range(n):
        if ref.deg[i] < 1e-6:
            continue
        want = _quartic_roots(x0[i] - pts[i], v0[i], u[i])
        assert ref.count[i] == len(want), (i, ref.times[i], want)
        np.testing.assert_allclose(ref.times[i, : len(want)], want, rtol=1e-13)
        checked += 1
        three += len(want) == 3
    assert checked >= 0.75 * n and three >= 0.1 * n, (checked, three)


def test_tangency_at_rest_is_the_closed_form():
    """Both players at rest: external tangency at |xA - xD| = (uA + uD) phi2(t), internal at
    (uD - uA) phi2(t); mu = 0: t = sqrt(2 d / k)."""
    xa, xd = np.array([[0.3, 0.2]]), np.array([[1.5, -0.4]])
    z = np.zeros((1, 2))
    d = float(np.hypot(*(xa - xd)[0]))
    for mu in (0.0, 0.9):
        for kind, k in (("external", 3.0), ("internal", 1.0)):
            ref = R.tangency(xa, z, 1.0, xd, z, 2.0, mu, kind)
            assert ref.count[0] == 1
            want = R.bisect_mp(lambda t: k * R.phi2_mp(t, mu) - d, 0, 100)
            assert abs(ref.times[0, 0] - float(want)) <= 1e-15 * float(want)
            if mu == 0:
                assert math.isclose(ref.times[0, 0], math.sqrt(2 * d / k), rel_tol=1e-15)


@pytest.mark.parametrize("players,n_points", [(5, 24), pytest.param(40, 40, marks=pytest.mark.slow)])
def test_the_two_root_solvers_agree(players, n_points):
    """The float64 ``family_roots`` against the 40-digit ``solve_family`` on the states its
    callers use (players of unit scale: |x0| ~ 1, |v0| ~ 0.7, u in [0.3, 3], mu = 0 or in
    [0.2, 2]), points in and near the MRR: the same counts outside the 1e-9 band, roots
    to 1e-9, the entering pattern of docs/theory (enter, leave, enter).

    One point per call: ``family_roots`` shares its horizon and grid among the rows of a
    call (its callers pass points of one scale), and the far points of ``points_near_mrr``
    would stretch the grid of the near ones.  (Its grid is uniform up to the horizon:
    for thrusts far below the speeds, with the horizon far beyond the roots, two
    extrema can share a grid step; the 40-digit solver samples F'' and has no such limit.)"""
    rng = np.random.default_rng(5 if players == 5 else 6)
    checked = three = 0
    for j in range(players):
        pl = dict(x0=rng.normal(size=2), v0=0.7 * rng.normal(size=2), u=float(rng.uniform(0.3, 3.0)),
                  mu=0.0 if j % 4 == 0 else float(rng.uniform(0.2, 2.0)), L=1.0, tau=1.0)
        pts, _ = R.points_near_mrr(rng, pl, n_points)
        ref = R.reaching_times(pl["x0"], pl["v0"], pl["u"], pl["mu"], pts)
        for i in range(len(pts)):
            if ref.deg[i] < R.DEG_BAND:
                continue
            t, c, ent = R.family_roots((pl["x0"] - pts[i])[None], pl["v0"], pl["u"], pl["mu"], nt=R.NT)
            assert c[0] == ref.count[i], (pl, pts[i], t[0], ref.times[i], ref.deg[i])
            np.testing.assert_allclose(t[0, : c[0]], ref.times[i, : c[0]], rtol=1e-9)
            assert ent[0, : c[0]].tolist() == ([True] if c[0] == 1 else [True, False, True])
            checked += 1
            three += int(c[0] == 3)
    assert checked >= 0.75 * players * n_points and three >= 0.1 * players * n_points, (checked, three)


def test_horizon_bounds_every_root():
    """Every root lies below ``family_horizon`` and below the closed form of docs/theory:
    Horizon, (mu / k)(|a| + |b| / mu) + 2 / mu."""
    rng = np.random.default_rng(9)
    for _ in range(40):
        a, b = rng.normal(size=2) * 3, rng.normal(size=2) * 3
        k, mu = rng.uniform(0.2, 3.0), rng.uniform(0.05, 3.0)
        t, c, _ = R.family_roots(a[None], b, k, mu)
        T = R.family_horizon(float(np.hypot(*a)), float(np.hypot(*b)), k, mu)
        closed = (mu / k) * (np.hypot(*a) + np.hypot(*b) / mu) + 2 / mu
        assert np.nanmax(t) < T <= 2 * closed


# --------------------------------------------------------------------------------------
# the slow classifier and the L trace
# --------------------------------------------------------------------------------------


def _apollonius(xa, xd, ka):
    """Centre and radius of {x : |x - xA| = ka |x - xD|} (ka < 1): the boundary of the
    attacker's dominance region when both players are at rest and mu = 0."""
    c = (xa - ka * ka * xd) / (1 - ka * ka)
    r = ka * np.hypot(*(xa - xd)) / (1 - ka * ka)
    return c, r


def test_slow_labels_of_players_at_rest_are_the_apollonius_disk():
    """Both at rest, mu = 0: the attacker reaches x at sqrt(2 |x - xA| / uA) and the
    defender at sqrt(2 |x - xD| / uD), so the ADR is the Apollonius disk, all of it R_I
    (straight paths that the defender's disks never reach before), and no R_III."""
    st = R.state((0.0, 0.0), (0.0, 0.0), 1.0, (2.0, 0.5), (0.0, 0.0), 2.0, 0.0)
    c, r = _apollonius(st["xa"], st["xd"], 0.5)
    rng = np.random.default_rng(3)
    pts = c + rng.uniform(-2, 2, (400, 2)) * r
    d = np.hypot(*(pts - c).T)
    keep = np.abs(d - r) > 1e-6 * r
    got = R.slow_classify(st, pts[keep])
    want = np.where(d[keep] < r, R.R_I, R.CAPTURE)
    np.testing.assert_array_equal(got.labels, want)
    assert (want == R.R_I).sum() > 50 and (want == R.CAPTURE).sum() > 50
    assert np.all(got.na == 1) and np.all(got.nd == 1)
    np.testing.assert_allclose(got.ta[:, 0], np.sqrt(2 * np.hypot(*(pts[keep] - st["xa"]).T)), rtol=1e-12)


def test_l_trace_of_players_at_rest_is_the_apollonius_circle():
    """Same state: L (isochrones meeting between the first external tangency and T*) lies
    on the Apollonius circle, and the ADR value of a target outside it is the distance
    from the target to the circle."""
    st = R.state((0.0, 0.0), (0.0, 0.0), 1.0, (2.0, 0.5), (0.0, 0.0), 2.0, 0.0, target=(-7.0, 1.0))
    ka = 0.5  # u_A / u_D: equal times sqrt(2 d_A / u_A) = sqrt(2 d_D / u_D)
    c, r = _apollonius(st["xa"], st["xd"], ka)
    te = R.tangencies(st, "external")
    ts = R.tangencies(st, "internal")
    dist = np.hypot(*(st["xa"] - st["xd"]))
    np.testing.assert_allclose(te, [math.sqrt(2 * dist / 3.0)], rtol=1e-12)
    np.testing.assert_allclose(ts, [math.sqrt(2 * dist / 1.0)], rtol=1e-12)
    L = R.l_points(st, np.linspace(te[0], ts[0], 50)[1:-1])
    for br in range(2):
        np.testing.assert_allclose(np.hypot(*(L[br] - c).T), r, rtol=1e-9)
    value, t, x, clear, _, _ = R.l_value(st)
    assert clear
    want = np.hypot(*(st["target"] - c)) - r
    assert abs(value - want) <= 1e-9 * r, (value, want)
    assert abs(np.hypot(*(x - c)) - r) <= 1e-9 * r
    assert math.isclose(t, math.sqrt(2 * np.hypot(*(x - st["xa"]))), rel_tol=1e-9)


# --------------------------------------------------------------------------------------
# the Theorem 4 Hamiltonian
# --------------------------------------------------------------------------------------


def _hamiltonian_gradient_form_mp(st, x, t):
    """H of docs/theory: The Theorem 4 check over the gradients g = e / (v_f . e), in
    mpmath (the form that divides by the arrival speeds)."""
    mu = M.mpf(st["mu"])
    em, p1, _ = R.phi_mp(t, mu)
    x = [M.mpf(float(c)) for c in x]

    def grad(x0, v0, u):
        d = [x[i] - (M.mpf(x0[i]) + M.mpf(v0[i]) * p1) for i in range(2)]
        nd = M.sqrt(d[0] ** 2 + d[1] ** 2)
        e = [d[0] / nd, d[1] / nd]
        vf = [M.mpf(v0[i]) * em + M.mpf(u) * e[i] * p1 for i in range(2)]
        s = vf[0] * e[0] + vf[1] * e[1]
        return [e[0] / s, e[1] / s]

    ga = grad(st["xa"], st["va"], st["ua"])
    gd = grad(st["xd"], st["vd"], st["ud"])
    nv = [x[i] - M.mpf(st["target"][i]) for i in range(2)]
    nn = M.sqrt(nv[0] ** 2 + nv[1] ** 2)
    n = [nv[0] / nn, nv[1] / nn]
    diff = [ga[i] - gd[i] for i in range(2)]
    sigma = -(n[0] * diff[0] + n[1] * diff[1]) / (diff[0] ** 2 + diff[1] ** 2)
    lam = [sigma * gd[i] for i in range(2)]
    gam = [-sigma * ga[i] for i in range(2)]
    lv = lam[0] * st["vd"][0] + lam[1] * st["vd"][1]
    gv = gam[0] * st["va"][0] + gam[1] * st["va"][1]
    nl, ng = M.sqrt(lam[0] ** 2 + lam[1] ** 2), M.sqrt(gam[0] ** 2 + gam[1] ** 2)
    return float(lv + gv + p1 * (-mu * lv - mu * gv + st["ud"] * nl - st["ua"] * ng))


def test_hamiltonian_limit_form_matches_the_gradient_form():
    """``hamiltonian_of`` (written over w = e_A s_D - e_D s_A) equals the gradient form at
    points of L of random states, to 1e-12 of its magnitude."""
    rng = np.random.default_rng(41)
    checked = 0
    for _ in range(12):
        st = R.state(rng.normal(size=2), rng.normal(size=2), 1.0, rng.normal(size=2), rng.normal(size=2),
                     rng.uniform(1.3, 3.0), float(rng.choice([0.0, 0.5, 1.5])), target=rng.normal(size=2))
        cands, _ = R.l_candidates(st, n=200)
        for _, t, x in cands[:3]:
            H, mag = R.hamiltonian_of(st, x, t)
            want = _hamiltonian_gradient_form_mp(st, x, t)
            assert abs(H - want) <= 1e-12 * (1.0 + mag), (H, want, mag)
            checked += 1
    assert checked >= 12


def test_hamiltonian_is_finite_where_an_arrival_speed_is_exactly_zero():
    """mu = 0, the defender at the origin with velocity (-1, 0) and thrust 1 reaches
    x = (-0.5, 0) at t = 1 heading (1, 0) with velocity exactly 0 (a point of its MRR
    boundary, where its reaching time is a double root and its gradient infinite); the
    attacker at rest at (-0.5, 0.25) with thrust 1/2 reaches x at t = 1 too.  The
    reference divides by nothing that is zero there (every floating-point error raises
    here), and its value is the limit of the gradient form as the defender's speed
    along the heading tends to 0."""
    st = R.state((-0.5, 0.25), (0.0, 0.0), 0.5, (0.0, 0.0), (-1.0, 0.0), 1.0, 0.0, target=(0.3, -0.7))
    x = np.array([-0.5, 0.0])
    with np.errstate(all="raise"):
        H, mag = R.hamiltonian_of(st, x, 1.0)
    assert np.isfinite(H) and mag > 0
    errs = []
    for eps in (1e-5, 1e-7, 1e-9):
        near = dict(st, vd=np.array([-1.0 + eps, 0.0]))
        errs.append(abs(_hamiltonian_gradient_form_mp(near, x, 1.0) - H))
    assert errs[-1] <= 1e-8 * (1.0 + mag) and errs[0] > errs[-1], errs


# --------------------------------------------------------------------------------------
# the exact pair-flip trace of L (reference/pair_flip.py)
# --------------------------------------------------------------------------------------

PF = R.pair_flip


def test_structured_roots_against_solve_family():
    """The roots per row of ``pair_flip.structured_roots`` (critical points on both
    sides of t_u, a root on each monotone piece) against the 40-digit ``solve_family``
    at points in and near the MRR of ordinary and fast players (mu = 0 or in [0.2, 2]):
    the same counts outside the 1e-9 band, every root within the reference's
    conditioning tolerance, the entering pattern of docs/theory."""
    rng = np.random.default_rng(5)
    checked = three = 0
    for j in range(12):
        pl = dict(x0=rng.normal(size=2), v0=0.7 * rng.normal(size=2) * (8.0 if j % 3 == 0 else 1.0),
                  u=float(rng.uniform(0.3, 3.0)), mu=0.0 if j % 4 == 0 else float(rng.uniform(0.2, 2.0)), L=1.0,
                  tau=1.0)
        pts, _ = R.points_near_mrr(rng, pl, 40)
        ref = R.reaching_times(pl["x0"], pl["v0"], pl["u"], pl["mu"], pts)
        tol = ref.tolerance()
        t, c, ent = PF.player_roots(pl["x0"], pl["v0"], pl["u"], pl["mu"], pts)
        for i in range(len(pts)):
            if ref.deg[i] < R.DEG_BAND:
                continue
            assert c[i] == ref.count[i], (pl, pts[i], t[i], ref.times[i])
            assert np.all(np.abs(t[i, : c[i]] - ref.times[i, : c[i]]) <= tol[i, : c[i]]), (t[i], ref.times[i])
            assert ent[i, : c[i]].tolist() == ([True] if c[i] == 1 else [True, False, True])
            checked += 1
            three += int(c[i] == 3)
    assert checked >= 300 and three >= 60, (checked, three)


def test_structured_tangencies_against_the_40_digit_tangency():
    """Tangency times (both kinds, all of them) and T*(u) of random games against
    ``roots.tangency``: the same counts outside the 1e-9 band, within its tolerance."""
    rng = np.random.default_rng(12)
    checked = 0
    for _ in range(30):
        xa, va, ua, xd, vd, ud, mu = R.random_game(rng)
        st = R.state(xa, va, ua, xd, vd, ud, mu)
        for kind in ("external", "internal"):
            ref = R.tangency(xa, va, ua, xd, vd, ud, mu, kind)
            if ref.deg[0] < R.DEG_BAND:
                continue
            got = PF.tangency_roots(st, kind)
            assert got.size == ref.count[0], (kind, got, ref.times[0])
            assert np.all(np.abs(got - ref.times[0, : got.size]) <= ref.tolerance()[0, : got.size]), (got, ref.times)
            if kind == "internal":
                assert PF.t_star_u(st, [ua])[0] == got[0]
            checked += 1
    assert checked >= 50


def test_the_near_pair_at_a_point_of_its_own_isochrone():
    """A point x on the isochrone of time t just beside the MRR boundary point of the
    same heading: t is a root with a partner near it.  ``pair_roots`` places the
    partner from F'(t), F''(t) when it is nearer than 1e-7 t and takes the solver's
    otherwise; either way three roots, t among them with the role of the sign of
    s = v_f . e, and the 40-digit roots of x within 1e-7 t (x carries the isochrone
    only to rounding, which moves a pair this close by ~1e-9 t, and decides the
    reference's pair below a distance 1e-17 to the double root); t itself is exact
    where the pair was placed, within 1e-9 t where the solver found it."""
    x0, v0, u = np.array([0.2, 0.1]), np.array([2.0, -1.0]), 1.0
    placed = found = 0
    for mu in (0.0, 0.8):
        ts = float(R.barrier_time_mp(v0, u, mu))
        for f in (0.2, 0.5, 0.8):
            tb = f * ts
            pts, hdg = R.mrr_boundary_np(x0, v0, u, mu, [tb])
            for br in (0, 1):
                for h in (1e-4, 3e-6, -3e-6, 3e-7, -3e-7):
                    t = tb * (1 + h)
                    em, p1, p2 = (float(v[0]) for v in R.phi_np(np.array([t]), mu))
                    e = hdg[br, 0]
                    x = x0 + v0 * p1 + u * p2 * e
                    times, count, ent, j, _, made = PF.pair_roots(x0, v0, u, mu, x[None], np.array([t]))
                    ref = R.reaching_times(x0, v0, u, mu, x[None])
                    assert count[0] == 3
                    if ref.deg[0] < 1e-17:
                        continue  # the rounding of x decides the reference's pair
                    assert ref.count[0] == 3, (mu, f, br, h, times, ref.times)
                    assert np.all(np.abs(times[0] - ref.times[0]) <= 1e-7 * t), (times, ref.times)
                    assert times[0, j[0]] == t if made[0] else abs(times[0, j[0]] - t) <= 1e-9 * t
                    s = (v0 * em + u * e * p1) @ e
                    assert ent[0, j[0]] == (s > 0)
                    placed += int(made[0])
                    found += int(not made[0])
    assert placed >= 6 and found >= 6, (placed, found)


def test_pair_flip_trace_of_players_at_rest_is_the_apollonius_circle():
    """Both at rest, mu = 0 (test_l_trace_of_players_at_rest_is_the_apollonius_circle):
    every point of L bounds the ADR, so both traces give the distance from the target
    to the Apollonius circle, with no events."""
    st = R.state((0.0, 0.0), (0.0, 0.0), 1.0, (2.0, 0.5), (0.0, 0.0), 2.0, 0.0, target=(-7.0, 1.0))
    c, r = _apollonius(st["xa"], st["xd"], 0.5)
    full, adr = PF.trace_both(st, n=400)
    want = np.hypot(*(st["target"] - c)) - r
    for tr in (full, adr):
        assert abs(tr.value - want) <= 1e-12 * r and tr.kind == "ADR" and not tr.events
        assert len(tr.runs) == 2 and all(not (ru.start_is_event or ru.end_is_event) for ru in tr.runs)


def test_pair_flip_trace_against_the_l_value_oracle():
    """On random states (tests/test_exact_l.py's generator) where ``l_trace.l_value`` (local
    minima of the distance along L, ADR on one side of a probe circle) is clear, the
    ADR-only trace is never farther, equal to 1e-12 where its nearest point is not a run
    end, and its nearer corners lie on the ADR's boundary by the slow labels."""
    same = corners = 0
    for st in R.exact_l_states(8, 24):
        lv = R.l_value(st)
        tr = PF.trace(st, include_r_iii=False, n=1000)
        if lv is None or not lv[3]:
            continue
        value = lv[0]
        assert tr.value <= value + 1e-12 * R.scale_of(st), (R.describe(st), tr.value, value)
        corner = any(tr.t in (ru.t0, ru.t1) and ru.branch == tr.branch for ru in tr.runs)
        if not corner:
            assert abs(tr.value - value) <= 1e-12 * R.scale_of(st), (R.describe(st), tr.value, value)
            same += 1
        else:
            assert R.on_adr_boundary(st, tr.point), R.describe(st)
            corners += 1
    assert same >= 10 and corners >= 1, (same, corners)


def _probe_agreement(states, n_points=40):
    """Kinds of the pair-flip rule at points of L against the slow labels on a probe
    circle around each: counts of (kind ADR-only, kind, agrees), points within 1e-5
    (relative) of an event skipped.  The radius is min(1e-7, 1e-3 d^2) times the scale,
    d the point's relative distance to the nearest event: where L meets an MRR boundary
    at its own double root it touches that boundary to second order, and a larger
    circle would straddle the boundary instead of L."""
    out = {}
    for st in states:
        full, adr = PF.trace_both(st, n=400)
        sc = R.scale_of(st)
        for a, b in full.pieces:
            for br in (0, 1):
                evs = [e[1] for e in full.events + adr.events if e[0] == br]
                tt = np.array([x for x in np.linspace(a, b, n_points + 2)[1:-1] if all(abs(x - e) > 1e-5 * x for e in evs)])
                if tt.size == 0:
                    continue
                info = PF.point_info(st, PF.l_point(st, tt, br), tt, full.t_star)
                d = np.array([min([abs(x - e) / x for e in evs], default=1.0) for x in tt])
                rad = np.minimum(1e-7, 1e-3 * d * d) * sc
                circ = np.stack([R.probe_circle(p, r) for p, r in zip(PF.l_point(st, tt, br), rad)])
                lab_a = R.slow_labels(st, circ, r_iii=False, tstar=full.t_star)[0]
                lab_f = R.slow_labels(st, circ, r_iii=True, tstar=full.t_star)[0]
                for q in range(tt.size):
                    ka, kf = int(info.kind_adr_only[q]), int(info.kind[q])
                    mixed = 0 < (lab_a[q] == R.ADR).sum() < lab_a[q].size
                    has3 = bool((lab_f[q] == R.R_III).any())
                    bounds = bool((lab_f[q] == R.ADR).any() and (lab_f[q] == R.CAPTURE).any())
                    ok = ((ka == 1) == mixed) and ((kf == 2) == has3) and ((kf == 1) == (bounds and not has3))
                    out[(ka, kf, ok)] = out.get((ka, kf, ok), 0) + 1
    return out


def test_pair_flip_kinds_match_the_probe_labels():
    """At points of L away from events, the kind of the pair-flip rule is what the slow
    classifier sees on a small circle around the point: ADR (ADR-only rule) exactly
    where the circle holds ADR and non-ADR points; MRR exactly where it holds R_III;
    ADR (full rule) where it holds ADR and capture and no R_III.  On generic states and
    on states rich in R_III (a fast defender behind a slow attacker)."""
    got = _probe_agreement(R.exact_l_states(3, 8) + R.behind_states(4, 8))
    assert all(ok for (_, _, ok) in got), got
    assert got.get((1, 1, True), 0) > 100 and got.get((1, 2, True), 0) > 50, got
