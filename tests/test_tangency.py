"""Isochrone tangency times (paper Theorem 1, docs/theory: Reaching times and the root family) against the oracle.

2,400 cases (game, kind, attacker thrust): half random game states, half built so that
the tangency equation has, or nearly has, three roots (the relative state (a, b) is a
point in or near the MRR of a virtual player with velocity b and thrust k).  Both kinds,
a third of them with attacker_accel in (0, u_A].
"""

from __future__ import annotations

import numpy as np
import pytest

import dampedra
import reference as R
from conftest import make_player

@pytest.fixture(scope="module")
def cases(tangency_reference):
    """Per kind: (rows, reference roots, the package's tangency_times of each row)."""
    res = {}
    for kind, (sub, ref) in tangency_reference.items():
        got = []
        for r in sub:
            g = dampedra.Game(make_player(r[0], r[1], r[2]), make_player(r[3], r[4], r[5]), r[6])
            got.append(np.asarray(dampedra.tangency_times(g, kind=kind, attacker_accel=r[8])))
        res[kind] = (sub, ref, got)
    return res


def _describe(row, ref, i, got):
    xa, va, ua, xd, vd, ud, mu, kind, accel = row
    return (
        f"{kind} xA={xa.tolist()!r} vA={va.tolist()!r} uA={ua!r} xD={xd.tolist()!r} vD={vd.tolist()!r} "
        f"uD={ud!r} mu={mu!r} attacker_accel={accel!r}: oracle {ref.times[i].tolist()} "
        f"(deg {ref.deg[i]:.2e}), package {np.asarray(got).tolist()}"
    )


def test_case_mix(cases, pytestconfig):
    from conftest import full_reference

    res = cases
    total = sum(len(v[0]) for v in res.values())
    k = 1.0 if full_reference(pytestconfig) else 0.5  # the default tier's reference is half the size
    assert total >= 2000 * k
    three = sum(int((v[1].count == 3).sum()) for v in res.values())
    assert three >= 300 * k, three
    assert sum(int((v[1].deg < 1e-6).sum()) for v in res.values()) >= 100 * k


@pytest.mark.parametrize("kind", ["external", "internal"])
def test_tangency_roots(kind, cases):
    sub, ref, got = cases[kind]
    tol = ref.tolerance()
    bad = []
    for i, g in enumerate(got):
        assert g.ndim == 1 and g.dtype == np.float64
        assert np.all(np.diff(g) >= 0) and np.all(g > 0)
        if len(g) != ref.count[i]:
            if ref.deg[i] >= R.DEG_BAND:
                bad.append(_describe(sub[i], ref, i, g))
            continue
        if not np.all(np.abs(g - ref.times[i, : len(g)]) <= tol[i, : len(g)]):
            bad.append(_describe(sub[i], ref, i, g) + f" tol {tol[i].tolist()}")
    assert not bad, f"{len(bad)} of {len(got)} cases differ:\n" + "\n".join(bad[:10])


@pytest.mark.parametrize("kind", ["external", "internal"])
def test_game_method_against_the_oracle(kind, cases):
    """The Game method, checked against the reference itself (not against the function)."""
    sub, ref, _ = cases[kind]
    tol = ref.tolerance()
    checked = 0
    for i, row in enumerate(sub[:300]):
        game = dampedra.Game(make_player(row[0], row[1], row[2]), make_player(row[3], row[4], row[5]), row[6])
        g = game.tangency_times(kind, row[8])
        if ref.deg[i] < R.DEG_BAND:
            continue  # a near-double pair: the count is not decided by the reference
        assert len(g) == ref.count[i], _describe(row, ref, i, g)
        assert np.all(np.abs(g - ref.times[i, : len(g)]) <= tol[i, : len(g)]), _describe(row, ref, i, g)
        checked += 1
    assert checked >= 200


def test_first_internal_tangency(cases):
    sub, ref, got = cases["internal"]
    bad = []
    for i, row in enumerate(sub):
        game = dampedra.Game(make_player(row[0], row[1], row[2]), make_player(row[3], row[4], row[5]), row[6])
        t = game.first_internal_tangency(attacker_accel=row[8])
        assert isinstance(t, float)
        want = ref.times[i, 0]
        if ref.deg[i] < R.DEG_BAND:
            # the first root may be the near-double pair or the isolated one
            ext = [e for e, _ in ref.extrema[i]]
            if min([abs(want - t)] + [abs(e - t) for e in ext]) <= 1e-4 * want or abs(t - want) <= ref.tolerance()[i, 0]:
                continue
        if not abs(t - want) <= ref.tolerance()[i, 0]:
            bad.append(_describe(row, ref, i, [t]))
    assert not bad, "\n".join(bad[:10])


def test_horizon_bound_of_design(tangency_reference):
    """The closed-form horizon of docs/theory: Horizon bounds every root (checked on the oracle's T)."""
    for kind in ("external", "internal"):
        sub, ref = tangency_reference[kind]
        for i, row in enumerate(sub):
            xa, va, ua, xd, vd, ud, mu, _, accel = row
            u = ua if accel is None else accel
            k = ud + u if kind == "external" else ud - u
            a = np.hypot(*(xa - xd))
            b = np.hypot(*(va - vd))
            T = (b + np.sqrt(b * b + 2 * k * a)) / k if mu == 0 else (mu / k) * (a + b / mu) + 2 / mu
            assert ref.horizon[i] <= T * (1 + 3e-9)  # the oracle pads its T by 1e-9
            assert np.nanmax(ref.times[i]) <= T


def test_paper_case_1():
    """Paper case 1 (u_A = 1, u_D = 2, mu = 1): external before internal tangency."""
    A = make_player((1.0, -0.1), (0.0, 0.0), 1.0)
    D = make_player((1.2, 0.1), (-0.5, -1.0), 2.0)
    g = dampedra.Game(A, D, 1.0)
    for kind, k in (("external", 3.0), ("internal", 1.0)):
        ref = R.tangency([1.0, -0.1], [0.0, 0.0], 1.0, [1.2, 0.1], [-0.5, -1.0], 2.0, 1.0, kind)
        got = dampedra.tangency_times(g, kind=kind)
        assert len(got) == ref.count[0]
        np.testing.assert_allclose(got, ref.times[0, : ref.count[0]], rtol=1e-12)
    assert dampedra.tangency_times(g, "external")[0] < g.first_internal_tangency()
