"""Reaching times (paper Definition 3, docs/theory: Reaching times and the root family) against the independent oracle.

12,000 cases: 120 random players (mu = 0, tiny, moderate and large damping; speeds up to
30 u tau; length scales 1e-3 to 1e3, plus two players at 1e-7 and 1e7) with 100 points
each.  Three quarters of the points are put in or near the multiple reachable region on
purpose: on the MRR boundary of the paper's eq. (boundary) displaced by 1e-11 to 1e-1
of the region's size, between the two branches, and around the cusp points.

The reference (tests/reference, ``solve_family``) finds every root by dense sampling plus derivative
bracketing and polishes it in 40-digit mpmath.  Root counts must agree except within
reference.DEG_BAND (1e-9, relative) of a double or triple root.  Each root must agree to
1e-12 relative, or to the float64 conditioning bound of the oracle (C = 256 unit
roundoffs in F) where that is larger, i.e. next to a double root or when the point is
tiny compared with the coordinates.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import dampedra
import reference as R
from conftest import make_player

@pytest.fixture(scope="module")
def c(reaching_reference):
    """The session's reference cases with the package's answers, one vectorised call per
    player."""
    r = reaching_reference
    pts, pid = r["pts"], r["pid"]
    times = np.empty((pts.shape[0], 3))
    count = np.empty(pts.shape[0], dtype=int)
    indices = np.empty((pts.shape[0], 3), dtype=int)
    for j, pl in enumerate(r["players"]):
        sel = pid == j
        rt = dampedra.reaching_times(make_player(pl["x0"], pl["v0"], pl["u"]), pl["mu"], pts[sel])
        times[sel] = rt.times
        count[sel] = rt.count
        indices[sel] = rt.indices
    return dict(r, times=times, count=count, indices=indices)


def _describe(c, i):
    ref = c["ref"]
    return (
        f"case {i}: x0={c['x0'][i].tolist()!r} v0={c['v0'][i].tolist()!r} u={c['u'][i]!r} mu={c['mu'][i]!r} "
        f"point={c['pts'][i].tolist()!r} (kind {c['kinds'][i]}): oracle {ref.times[i].tolist()} "
        f"(deg {ref.deg[i]:.2e}), package {c['times'][i].tolist()}"
    )


def test_case_mix(c, pytestconfig):
    from conftest import full_reference

    ref = c["ref"]
    n = ref.count.size
    k = 1.0 if full_reference(pytestconfig) else 0.5  # the default tier's reference is half the size
    assert n >= 10_000 * k
    assert set(np.unique(ref.count)) == {1, 3}
    assert (ref.count == 3).mean() > 0.25, "too few points inside the MRR"
    assert (ref.deg < 1e-6).sum() > 1000 * k, "too few points near the MRR boundary"
    assert (c["mu"] == 0).sum() >= 1000 * k
    assert ((c["mu"] > 0) & (c["mu"] < 1e-5)).sum() >= 1000 * k


def test_root_counts(c):
    ref = c["ref"]
    bad = np.nonzero((c["count"] != ref.count) & (ref.deg >= R.DEG_BAND))[0]
    msg = "\n".join(_describe(c, i) for i in bad[:10])
    assert bad.size == 0, f"{bad.size} root counts differ outside the degenerate band:\n{msg}"


def test_root_values(c):
    ref = c["ref"]
    same = c["count"] == ref.count
    tol = ref.tolerance()
    err = np.abs(c["times"] - ref.times)
    valid = same[:, None] & ~np.isnan(ref.times)
    over = valid & ~(err <= tol)
    bad = np.nonzero(over.any(axis=1))[0]
    worst = np.nanmax(np.where(valid, err / np.where(valid, ref.times, 1.0), np.nan))
    msg = "\n".join(_describe(c, i) + f" tol {tol[i].tolist()}" for i in bad[:10])
    assert bad.size == 0, f"{bad.size} cases with a root off (worst rel err {worst:.3e}):\n{msg}"
    # where float64 conditioning allows it (bound below 1e-12 t, which excludes roots
    # next to a near-double extremum), the plain 1e-12 relative bound holds
    cond = ref.tolerance(rel=0.0)
    clean = valid & (cond <= 1e-12 * ref.times)
    assert clean.sum() > 0.4 * valid.sum()
    rel = err[clean] / ref.times[clean]
    assert rel.max() <= 1e-12, f"worst relative error on well-conditioned roots {rel.max():.3e}"


def test_band_cases_consistent(c):
    """Where the counts differ (only next to a double/triple root), the package's roots
    are still roots: each lies near an oracle root or near the oracle's near-double
    extremum, and the oracle's isolated root is found."""
    ref = c["ref"]
    diff = np.nonzero(c["count"] != ref.count)[0]
    for i in diff:
        got = c["times"][i][~np.isnan(c["times"][i])]
        want = ref.times[i][~np.isnan(ref.times[i])]
        ext = np.array([t for t, _ in ref.extrema[i]] or [np.nan])
        cand = np.concatenate([want, ext])
        for t in got:
            assert np.nanmin(np.abs(cand - t)) <= 1e-4 * t, _describe(c, i)
        # the oracle's roots that are not next to an extremum must all be present
        for t in want:
            if np.nanmin(np.abs(ext - t)) > 1e-3 * t:
                assert np.min(np.abs(got - t)) <= 1e-9 * t, _describe(c, i)


def test_layout_and_indices(c):
    t = c["times"]
    cnt = c["count"]
    assert set(np.unique(cnt)) <= {1, 3}
    one = cnt == 1
    assert np.all(np.isnan(t[one, 1:])) and np.all(np.isfinite(t[one, 0]))
    assert np.all(np.isfinite(t[~one]))
    assert np.all(np.diff(t[~one], axis=1) >= 0)
    assert np.all(t[np.isfinite(t)] > 0)
    idx = c["indices"]
    assert np.all(idx[one] == [0, -1, -1])
    assert np.all(idx[~one] == [1, 2, 3])


def test_result_types_and_shapes():
    p = make_player((0.5, -0.2), (2.0, 1.0), 1.0)
    pts = np.random.default_rng(3).normal(size=(4, 5, 2))
    rt = dampedra.reaching_times(p, 0.7, pts)
    assert rt.times.shape == (4, 5, 3) and rt.times.dtype == np.float64
    assert rt.count.shape == (4, 5) and np.issubdtype(rt.count.dtype, np.integer)
    assert rt.indices.shape == (4, 5, 3) and rt.indices.dtype == np.int8
    flat = dampedra.reaching_times(p, 0.7, pts.reshape(-1, 2))
    np.testing.assert_array_equal(flat.times.reshape(4, 5, 3), rt.times)
    single = dampedra.reaching_times(p, 0.7, [1.0, 2.0])
    assert single.times.shape == (3,) and single.count.shape == ()
    lst = dampedra.reaching_times(p, 0.7, [[1.0, 2.0], (3, 4)])
    assert lst.times.shape == (2, 3)
    np.testing.assert_array_equal(lst.times[0], single.times)
    empty = dampedra.reaching_times(p, 0.7, np.zeros((0, 2)))
    assert empty.times.shape == (0, 3) and empty.count.shape == (0,) and empty.indices.shape == (0, 3)


@pytest.mark.parametrize("mu", [0.0, 1e-12, 0.3, 4.0])
def test_at_rest_closed_form(mu):
    """v0 = 0: one root, |x0 - x| = u phi2(t) (mu = 0: t = sqrt(2 d / u))."""
    rng = np.random.default_rng(4)
    x0 = np.array([1.0, -2.0])
    pts = x0 + rng.normal(size=(200, 2)) * 10 ** rng.uniform(-4, 2, size=(200, 1))
    rt = dampedra.reaching_times(make_player(x0, (0.0, 0.0), 1.5), mu, pts)
    assert np.all(rt.count == 1)
    d = np.hypot(*(pts - x0).T)
    for i in range(0, 200, 7):
        dm = R.M.sqrt(sum((R.M.mpf(x0[j]) - R.M.mpf(pts[i, j])) ** 2 for j in range(2)))
        want = R.bisect_mp(lambda t: 1.5 * R.phi2_mp(t, mu) - dm, 0, 1e7, rel=1e-20)
        assert abs(rt.times[i, 0] - float(want)) <= 1e-12 * float(want)
    if mu == 0:
        np.testing.assert_allclose(rt.times[:, 0], np.sqrt(2 * d / 1.5), rtol=1e-13)


@given(
    st.floats(-5, 5), st.floats(-5, 5), st.floats(-8, 8), st.floats(-8, 8),
    st.floats(0.05, 5), st.sampled_from([0.0, 1e-9, 0.1, 1.0, 7.0]),
    st.floats(-20, 20), st.floats(-20, 20),
)
def test_hypothesis_points(x, y, vx, vy, u, mu, px, py):
    if np.hypot(px - x, py - y) < 1e-9:
        return
    ref = R.reaching_times([x, y], [vx, vy], u, mu, [[px, py]])
    rt = dampedra.reaching_times(make_player((x, y), (vx, vy), u), mu, [px, py])
    if ref.deg[0] < R.DEG_BAND:
        return
    assert int(rt.count) == ref.count[0]
    tol = ref.tolerance()[0]
    ok = ~np.isnan(ref.times[0])
    assert np.all(np.abs(rt.times[ok] - ref.times[0, ok]) <= tol[ok])


def test_array_results_compare_by_identity_and_hash():
    """Results that hold arrays compare by identity (element-wise == of arrays has no truth
    value), so == and hash work and sets and dict keys can hold them."""
    p = dampedra.Player((0.2, -0.1), (0.8, 0.3), 1.0)
    a = dampedra.reaching_times(p, 1.0, [[0.5, 0.5], [1.0, -1.0]])
    b = dampedra.reaching_times(p, 1.0, [[0.5, 0.5], [1.0, -1.0]])
    m = dampedra.mrr_boundary(p, 1.0, n=64)
    assert a == a and a != b and m == m
    assert len({a, b, m}) == 3
