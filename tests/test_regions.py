"""Region labels (docs/theory: Dominance regions), region maps, the curve L and the figures.

The reference is the slow classifier of tests/reference/regions.py, written from
docs/theory.md (up to Dominance regions) with plain NumPy and dense sampling; it never
calls the package:

* reaching times of both players: the float64 root family of tests/reference/roots.py
  (``family_roots``: dF/dt sampled on 4096 uniform steps up to a horizon found by
  doubling, every extremum and root refined by bisection); + to - is an entering root,
  - to + a leaving one;
* T* and T*(u): the first root of the internal-tangency family
  |a + b phi1|^2 - ((u_D - u) phi2)^2 (a = x_A0 - x_D0, b = v_A0 - v_D0), 32768 steps;
* the R_I path check: |x_A(tau) - c_D(tau)| - r_D(tau) at 2048 samples of [0, t) along
  the attacker's full-thrust Normal path to x arriving at the root t (the smallest
  sample then refined by golden section between its neighbours);
* R_III exactly as docs/theory: Dominance regions, with u_hat = |x - c_A(tD2)| / phi2(tD2).

The slow labels of the 54 map-check states are built once per run (the session fixture
``region_reference`` of tests/conftest.py); the 40-digit reference (``solve_family``)
checks R_III and the L curve.
"""

from __future__ import annotations

import enum
import math

import numpy as np
import pytest

import dampedra
import reference as R
from conftest import (
    REGION_NT,
    assert_clean_error,
    game_of,
    make_player,
    paper_case_state,
    region_slow_classify,
    region_states,
)

CAPTURE, R_I, R_II, R_III = R.CAPTURE, R.R_I, R.R_II, R.R_III
NT = REGION_NT  # samples of the players' root families in the slow classifier


# --------------------------------------------------------------------------------------
# the package against the slow classifier, on the states of conftest.region_all_states
# --------------------------------------------------------------------------------------


def _touches_boundary(lab):
    """Cells with an 8-neighbour of a different label."""
    ny, nx = lab.shape
    p = np.pad(lab, 1, mode="edge")
    out = np.zeros(lab.shape, dtype=bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            out |= p[1 + di : 1 + di + ny, 1 + dj : 1 + dj + nx] != lab
    return out


def _boundary_nearby(st, game, x, h, m=7):
    """Whether either classifier changes label within one cell (h = (hx, hy)) of x."""
    sx = x[0] + h[0] * np.linspace(-1.0, 1.0, m)
    sy = x[1] + h[1] * np.linspace(-1.0, 1.0, m)
    P = np.stack(np.meshgrid(sx, sy), axis=-1)
    a = region_slow_classify(st, P).labels
    b = game.classify(P)
    return np.unique(a).size > 1 or np.unique(b).size > 1


@pytest.fixture(scope="module")
def comparisons(region_reference):
    """Package and slow labels on every state of region_all_states (tests 1-3 share it)."""
    return _compare([(r["st"], r["ext"], r["n"]) for r in region_reference], region_reference)


def _compare(states, reference=None):
    """Even states go through region_map, odd ones through classify(points, masks=True) on
    the same cell centres; the slow labels from ``reference`` (the session's) when given."""
    rows = []
    for k, (st, ext, n) in enumerate(states):
        game = game_of(st)
        pts = R.cell_centres(ext, n)
        if k % 2 == 0:
            m = game.region_map(ext, n, progress=False)
            np.testing.assert_allclose(m.x, pts[0, :, 0], rtol=0, atol=1e-15)
            np.testing.assert_allclose(m.y, pts[:, 0, 1], rtol=0, atol=1e-15)
            lab, ma, md = m.labels, m.in_mrr_attacker, m.in_mrr_defender
        else:
            lab, ma, md = game.classify(pts, masks=True)
        if reference is None:
            c = region_slow_classify(st, pts)
            ref, na, nd = c.labels, c.na, c.nd
        else:
            ref, na, nd = reference[k]["ref"], reference[k]["na"], reference[k]["nd"]
        rows.append(dict(st=st, ext=ext, n=n, game=game, pts=pts, lab=lab, ma=ma, md=md, ref=ref, na=na, nd=nd))
    return rows


def _describe_state(st):
    return (f"xA={st['xa'].tolist()} vA={st['va'].tolist()} uA={st['ua']!r} xD={st['xd'].tolist()} "
            f"vD={st['vd'].tolist()} uD={st['ud']!r} mu={st['mu']!r}")


# --------------------------------------------------------------------------------------
# 1. labels against the slow classifier
# --------------------------------------------------------------------------------------


def _agreement(rows):
    """(agreement rate, differing cells, cells, disagreements not explained by a boundary)."""
    total = differ = 0
    unexplained = []
    for r in rows:
        lab, ref = r["lab"], r["ref"]
        assert lab.dtype == np.uint8 and lab.shape == ref.shape
        assert set(np.unique(lab).tolist()) <= {0, 1, 2, 3}
        bad = lab != ref
        total += lab.size
        differ += int(bad.sum())
        near = _touches_boundary(lab) | _touches_boundary(ref)
        x0, x1, y0, y1 = r["ext"]
        h = ((x1 - x0) / r["n"], (y1 - y0) / r["n"])
        for i, j in zip(*np.nonzero(bad & ~near)):
            x = r["pts"][i, j]
            if not _boundary_nearby(r["st"], r["game"], x, h):
                unexplained.append(f"{_describe_state(r['st'])} x={x.tolist()}: package {lab[i, j]}, slow {ref[i, j]}")
    return 1.0 - differ / total, differ, total, unexplained


def _check_agreement(rows, min_states):
    assert len(rows) >= min_states
    rate, differ, total, unexplained = _agreement(rows)
    # the mix must exercise every label
    ref_all = [r["ref"] for r in rows]
    assert sum(bool((x == R_II).any()) for x in ref_all) >= 8
    assert sum(bool((x == R_III).any()) for x in ref_all) >= 8
    assert sum(int((x == R_III).sum()) for x in ref_all) >= 50
    assert rate >= 0.999, f"agreement {rate:.6f} ({differ} of {total} cells differ)"
    assert not unexplained, (
        f"agreement {rate:.6f} ({differ} of {total} cells differ); disagreements away from any label "
        "boundary:\n" + "\n".join(unexplained[:10])
    )


def test_labels_match_slow_classifier(comparisons):
    """54 game states (52 random), 24x24 to 40x40 cells each, against the slow classifier."""
    _check_agreement(comparisons, 50)


@pytest.mark.slow
def test_labels_match_slow_classifier_large():
    """A larger tier: 156 more random states at 40x40 and case 2 at 128x128."""
    c2 = paper_case_state(2)
    xa = c2["xa"]
    states = [(c2, (xa[0] - 0.4, xa[0] + 0.4, xa[1] - 0.4, xa[1] + 0.4), 128)]
    for seed in (11, 12, 13):
        states += [(st, ext, 40) for st, ext, _ in region_states(seed)]
    _check_agreement(_compare(states), 150)


def test_mrr_masks_match_slow_root_counts(comparisons):
    total = differ = 0
    unexplained = []
    for r in comparisons:
        for mask, count, who in ((r["ma"], r["na"], "attacker"), (r["md"], r["nd"], "defender")):
            assert mask.dtype == np.bool_
            assert set(np.unique(count).tolist()) <= {1, 3}
            ref = count == 3
            bad = mask != ref
            total += mask.size
            differ += int(bad.sum())
            near = _touches_boundary(mask) | _touches_boundary(ref)
            for i, j in zip(*np.nonzero(bad & ~near)):
                unexplained.append(f"{who} {_describe_state(r['st'])} x={r['pts'][i, j].tolist()}: package {mask[i, j]}")
    assert 1.0 - differ / total >= 0.999, (differ, total)
    assert not unexplained, "\n".join(unexplained[:10])


# --------------------------------------------------------------------------------------
# 2. R_I points: the attacker's path, integrated independently, avoids the defender's disk
# --------------------------------------------------------------------------------------


def _rk4_paths(st, pts, t, e, nsteps=2000):
    """Integrates x' = v, v' = -mu v + u_A e (RK4, nsteps steps on [0, t]) for each row.

    Returns positions (nsteps + 1, m, 2) and the sample times (nsteps + 1, m)."""
    mu, ua = st["mu"], st["ua"]
    m = t.size
    h = (t / nsteps)[:, None]
    x = np.broadcast_to(st["xa"], (m, 2)).copy()
    v = np.broadcast_to(st["va"], (m, 2)).copy()
    acc = ua * e

    def f(x, v):
        return v, -mu * v + acc

    xs = [x.copy()]
    for _ in range(nsteps):
        k1x, k1v = f(x, v)
        k2x, k2v = f(x + 0.5 * h * k1x, v + 0.5 * h * k1v)
        k3x, k3v = f(x + 0.5 * h * k2x, v + 0.5 * h * k2v)
        k4x, k4v = f(x + h * k3x, v + h * k3v)
        x = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        v = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        xs.append(x.copy())
    taus = np.arange(nsteps + 1)[:, None] * (t / nsteps)[None, :]
    return np.array(xs), taus


def _rk4_safe_arrival(st, pts, tstar):
    """For each point: whether some oracle root t < T* of the attacker has its RK4 path
    strictly outside the defender's disk at every step before t, arrives at the point,
    and the point is strictly outside the disk at t."""
    rt = R.reaching_times(st["xa"], st["va"], st["ua"], st["mu"], pts)
    ii, jj = np.nonzero(np.isfinite(rt.times))
    t = rt.times[ii, jj]
    P = pts[ii]
    # heading: towards x from the attacker's isochrone centre at t
    _, p1, _ = R.phi_np(t, st["mu"])
    d = P - (st["xa"] + st["va"] * p1[:, None])
    e = d / np.hypot(d[:, 0], d[:, 1])[:, None]
    xs, taus = _rk4_paths(st, P, t, e)
    _, q1, q2 = R.phi_np(taus, st["mu"])
    cd = st["xd"] + st["vd"] * q1[..., None]
    g = np.hypot(*(xs - cd).transpose(2, 0, 1)) - st["ud"] * q2
    arrive = np.hypot(*(xs[-1] - P).T)
    ok = (np.all(g[:-1] > 0, axis=0) & (g[-1] > 0) & (arrive < 1e-9 * (1 + np.hypot(*P.T))) & (t < tstar))
    out = np.zeros(pts.shape[0], dtype=bool)
    out[ii[ok]] = True
    return out, rt


def test_r_i_points_are_safe_by_integration(comparisons):
    rng = np.random.default_rng(5)
    rows = comparisons
    chosen = [rows[0]] + [r for r in rows[2:] if (r["lab"] == R_I).sum() >= 20 and (r["lab"] == R_II).any()][:3]
    assert len(chosen) == 4
    checked = 0
    for r in chosen:
        st = r["st"]
        idx = np.argwhere(r["lab"] == R_I)
        idx = idx[rng.choice(len(idx), size=min(len(idx), 60), replace=False)]
        pts = r["pts"][idx[:, 0], idx[:, 1]]
        tstar = float(R.tangency(st["xa"], st["va"], st["ua"], st["xd"], st["vd"], st["ud"], st["mu"], "internal").times[0, 0])
        ok, _ = _rk4_safe_arrival(st, pts, tstar)
        bad = pts[~ok]
        assert bad.size == 0, f"{_describe_state(st)}: R_I points not safe by integration: {bad[:5].tolist()}"
        checked += len(pts)
    assert checked >= 200


# --------------------------------------------------------------------------------------
# 3. R_III lies in the defender's MRR
# --------------------------------------------------------------------------------------


def test_r_iii_points_are_in_defender_mrr(comparisons):
    c2 = paper_case_state(2)
    xa = c2["xa"]
    game = game_of(c2)
    ext = (xa[0] - 0.3, xa[0] + 0.3, xa[1] - 0.3, xa[1] + 0.3)
    m = game.region_map(ext, 64, progress=False)
    sets = [(c2, m.labels, m.in_mrr_defender, R.cell_centres(ext, 64))]
    sets += [(r["st"], r["lab"], r["md"], r["pts"]) for r in comparisons if (r["lab"] == R_III).any()]
    assert len(sets) >= 8
    n3 = 0
    for st, lab, md, pts in sets:
        sel = lab == R_III
        P = pts[sel]
        assert md[sel].all(), f"{_describe_state(st)}: R_III outside the defender's MRR mask"
        lab2, ma2, md2 = game_of(st).classify(P, masks=True)
        assert (lab2 == R_III).all() and md2.all()
        ref = R.reaching_times(st["xd"], st["vd"], st["ud"], st["mu"], P)
        assert (ref.count == 3).all(), f"{_describe_state(st)}: oracle root counts {ref.count.tolist()} at {P.tolist()}"
        # the rest of the R_III conditions with the mpmath oracle: an entering attacker
        # root in (tD1, tD2), u_hat <= u_A, tD2 < T*(u_hat)
        ra = R.reaching_times(st["xa"], st["va"], st["ua"], st["mu"], P)
        enter = np.where(ra.count[:, None] == 1, [True, False, False], [True, False, True])
        d1, d2 = ref.times[:, 0], ref.times[:, 1]
        with np.errstate(invalid="ignore"):
            between = enter & (ra.times > d1[:, None]) & (ra.times < d2[:, None])
        assert between.any(axis=1).all(), _describe_state(st)
        _, p1, p2 = R.phi_np(d2, st["mu"])
        uhat = np.hypot(*(P - st["xa"] - st["va"] * p1[:, None]).T) / p2
        assert np.all(uhat <= st["ua"]), _describe_state(st)
        n = len(P)
        tu = R.tangency(np.tile(st["xa"], (n, 1)), np.tile(st["va"], (n, 1)), uhat, np.tile(st["xd"], (n, 1)),
                        np.tile(st["vd"], (n, 1)), np.full(n, st["ud"]), np.full(n, st["mu"]), "internal")
        assert np.all(d2 < tu.times[:, 0]), _describe_state(st)
        n3 += int(sel.sum())
    assert n3 >= 60


# --------------------------------------------------------------------------------------
# 4. invariance to threads and chunking
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("which", ["case2", "random"])
def test_labels_invariant_to_threads_and_chunks(which):
    if which == "case2":
        game, ext = dampedra.Game.paper_case(2), (-1.0, 1.0, -1.0, 1.0)
    else:
        st, ext, _ = region_states()[16]
        game = game_of(st)
    res = (97, 83)
    ref = game.region_map(ext, res, progress=False)
    assert ref.labels.shape == (83, 97)
    variants = [
        game.region_map(ext, res, progress=False, threads=1),
        game.region_map(ext, res, progress=False, threads=2),
        game.region_map(ext, res, progress=False, threads=None),
        dampedra.region_map(game, ext, res, progress=False, chunk_cells=1000),
        dampedra.region_map(game, ext, res, progress=False, chunk_cells=1, threads=2),
        dampedra.region_map(game, ext, res, progress=False, chunk_cells=97 * 7 + 3, threads=1),
    ]
    for v in variants:
        for name in ("labels", "in_mrr_attacker", "in_mrr_defender"):
            a, b = getattr(ref, name), getattr(v, name)
            assert a.dtype == b.dtype and a.shape == b.shape
            assert np.array_equal(a, b), name
    pts = np.stack(np.meshgrid(ref.x, ref.y), axis=-1)
    c = [game.classify(pts, masks=True, threads=t) for t in (1, 2, None)]
    for other in c[1:]:
        for a, b in zip(c[0], other):
            assert a.dtype == b.dtype and np.array_equal(a, b)
    # the same labels and masks as the grid
    assert np.array_equal(c[0][0], ref.labels)
    assert np.array_equal(c[0][1], ref.in_mrr_attacker) and np.array_equal(c[0][2], ref.in_mrr_defender)
    # reordered points: a point's label does not depend on its neighbours
    perm = np.random.default_rng(0).permutation(pts.reshape(-1, 2).shape[0])
    shuffled = game.classify(pts.reshape(-1, 2)[perm], threads=2)
    assert np.array_equal(shuffled, c[0][0].reshape(-1)[perm])


# --------------------------------------------------------------------------------------
# 5. the paper's cases
# --------------------------------------------------------------------------------------


def test_paper_case_2_has_all_regions_near_attacker():
    game = dampedra.Game.paper_case(2)
    m = game.region_map((-1.0, 1.0, -1.0, 1.0), 256, progress=False)
    X, Y = np.meshgrid(m.x, m.y)
    xa = np.array(dampedra.PAPER_CASES[2][0])
    near = np.hypot(X - xa[0], Y - xa[1]) <= 0.3
    for label in (dampedra.RegionLabel.R_I, dampedra.RegionLabel.R_II, dampedra.RegionLabel.R_III):
        assert np.any(near & (m.labels == label)), label.name
    fr = m.fractions()
    assert set(fr) == {"CAPTURE", "R_I", "R_II", "R_III"} and math.isclose(sum(fr.values()), 1.0)
    assert math.isclose(m.area(dampedra.RegionLabel.R_III), fr["R_III"] * 4.0)


def _mrr_box(x0, v0, u, mu, pad=0.2):
    ts = float(R.barrier_time_mp(v0, u, mu))
    pts, _ = R.mrr_boundary_np(x0, v0, u, mu, np.linspace(0.0, ts, 2001))
    lo, hi = pts.reshape(-1, 2).min(0), pts.reshape(-1, 2).max(0)
    w = pad * (hi - lo).max()
    return (lo[0] - w, hi[0] + w, lo[1] - w, hi[1] + w)


def test_paper_case_1_r_iii():
    """Case 1: the issue asked for an empty R_III, but by docs/theory: Dominance regions (checked here with the
    slow classifier, and with the mpmath oracle in the report) case 1 has a thin R_III
    sliver just beyond L, where t_D1 < t_A < t_D2 with t_D2 - t_A ~ 0.01, u_hat ~ 0.96 and
    t_D2 ~ 0.43 far below T*(u_hat) ~ 1.2.  So this checks the sliver instead: it is tiny,
    it borders the ADR, and the slow classifier labels every one of its cells R_III; no
    other R_III exists on a wide grid.
    """
    st = paper_case_state(1)
    game = dampedra.Game.paper_case(1)
    # R_III lies in the defender's MRR: a fine grid over it, and a wide one around the game
    box = _mrr_box(st["xd"], st["vd"], st["ud"], st["mu"])
    fine = game.region_map(box, 512, progress=False)
    assert fine.in_mrr_defender.sum() > 1000  # the MRR is really on the grid
    r3 = fine.labels == R_III
    assert fine.area(R_III) < 1e-3
    assert np.all(fine.in_mrr_defender[r3])
    pts = R.cell_centres(box, 512)
    c = region_slow_classify(st, pts[r3])
    ref, nd = c.labels, c.nd
    assert np.all(ref == R_III) and np.all(nd == 3)
    # it borders the ADR: some R_III cell has an R_I / R_II 8-neighbour
    adr = ((fine.labels == R_I) | (fine.labels == R_II)).astype(np.uint8)
    assert np.any(_touches_boundary(adr)[r3])
    # the slow classifier on a coarse grid over the MRR: R_III only where the package has it
    coarse = R.cell_centres(box, 48)
    c = region_slow_classify(st, coarse)
    ref, nd = c.labels, c.nd
    assert (nd == 3).sum() > 50
    assert np.array_equal(ref == R_III, game.classify(coarse) == R_III)
    # nothing else: a wide grid has R_III only inside the sliver's bounding box
    wide = game.region_map((-1.0, 3.0, -2.0, 2.0), 512, progress=False, masks=False)
    X, Y = np.meshgrid(wide.x, wide.y)
    Xf, Yf = np.meshgrid(fine.x, fine.y)
    w = wide.labels == R_III
    h = 4.0 / 512
    assert np.all((X[w] >= Xf[r3].min() - h) & (X[w] <= Xf[r3].max() + h))
    assert np.all((Y[w] >= Yf[r3].min() - h) & (Y[w] <= Yf[r3].max() + h))
    assert np.any(wide.labels == R_I)


# --------------------------------------------------------------------------------------
# 6. save / load, label enum, classify shapes, the curve L
# --------------------------------------------------------------------------------------


def test_save_load_round_trip(tmp_path):
    A = make_player((-0.3457123456789, 0.0517), (0.0862, 0.0338 + 1e-13), 1.0 / 3.0)
    D = make_player((-0.6728, -0.0455), (1.6534, 0.0907), 2.0 + 1e-12)
    game = dampedra.Game(A, D, 0.9876543210123, target=(0.1 / 3.0, -2.0 / 7.0))
    ext = (-1.0 / 3.0 - 0.5, 0.2 + 1e-9, -0.7, 0.45)
    m = game.region_map(ext, (37, 29), progress=False)
    p = tmp_path / "map.npz"
    m.save(p)
    assert p.stat().st_size > 0
    back = dampedra.load_region_map(p)
    assert isinstance(back, dampedra.RegionMap)
    for name in ("labels", "in_mrr_attacker", "in_mrr_defender"):
        a, b = getattr(m, name), getattr(back, name)
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b), name
    assert back.extent == m.extent and all(type(v) is float for v in back.extent)
    assert back.game == game
    assert back.game.target == game.target and back.game.damping == game.damping
    np.testing.assert_array_equal(back.x, m.x)
    np.testing.assert_array_equal(back.y, m.y)

    lo = game.region_map(ext, (37, 29), progress=False, masks=False)
    assert lo.in_mrr_attacker is None and lo.in_mrr_defender is None
    assert np.array_equal(lo.labels, m.labels)
    q = tmp_path / "labels_only.npz"
    lo.save(q)
    with np.load(q) as z:
        assert "in_mrr_attacker" not in z.files and "in_mrr_defender" not in z.files
    back2 = dampedra.load_region_map(q)
    assert back2.in_mrr_attacker is None and back2.in_mrr_defender is None
    assert np.array_equal(back2.labels, m.labels) and back2.extent == m.extent and back2.game == game


def test_region_label_enum():
    L = dampedra.RegionLabel
    assert issubclass(L, enum.IntEnum)
    assert [(x.name, int(x)) for x in L] == [("CAPTURE", 0), ("R_I", 1), ("R_II", 2), ("R_III", 3)]
    assert L(3) is L.R_III and L.R_I == 1


@pytest.mark.parametrize("shape", [(2,), (1, 2), (5, 2), (3, 4, 2), (0, 2), (2, 0, 2), (1, 1, 1, 2)])
def test_classify_shape(shape):
    game = dampedra.Game.paper_case(2)
    pts = np.random.default_rng(1).uniform(-1, 1, size=shape)
    lab = game.classify(pts)
    assert isinstance(lab, np.ndarray) and lab.dtype == np.uint8 and lab.shape == shape[:-1]
    lab2, ma, md = dampedra.classify(game, pts.tolist() if pts.size else pts, masks=True)
    assert lab2.shape == ma.shape == md.shape == shape[:-1]
    assert ma.dtype == md.dtype == np.bool_
    assert np.array_equal(lab, lab2)
    if pts.size:
        flat = game.classify(pts.reshape(-1, 2))
        assert np.array_equal(flat, lab.reshape(-1))


def _l_states():
    return [paper_case_state(1), paper_case_state(2)] + [s for s, _, _ in region_states()[::9]]


@pytest.mark.parametrize("k", range(len(_l_states())))
def test_l_curve(k):
    st = _l_states()[k]
    game = game_of(st)
    L = game.l_curve(301)
    assert isinstance(L, dampedra.LCurve)
    assert L.times.shape == (301,) and L.points.shape == (2, 301, 2)
    te = R.family_roots(st["xa"][None] - st["xd"], st["va"] - st["vd"], st["ud"] + st["ua"], st["mu"], nt=8 * NT)[0][0, 0]
    ts = R.t_star_of(st, st["ua"], nt=8 * NT)[0]
    assert te < ts
    assert math.isclose(L.t_external, te, rel_tol=1e-9) and math.isclose(L.t_star, ts, rel_tol=1e-9)
    assert L.times[0] == L.t_external and L.times[-1] == L.t_star
    assert np.all(np.diff(L.times) >= 0)
    # independently computed isochrones at the sample times
    t = L.times
    _, p1, p2 = R.phi_np(t, st["mu"])
    ca = st["xa"] + st["va"] * p1[:, None]
    cd = st["xd"] + st["vd"] * p1[:, None]
    ra, rd = st["ua"] * p2, st["ud"] * p2
    d = np.hypot(*(cd - ca).T)
    scale = 1.0 + np.hypot(*ca.T) + np.hypot(*cd.T) + rd
    tol = 1e-9 * scale
    finite = np.all(np.isfinite(L.points), axis=-1)  # (2, n)
    assert np.array_equal(finite[0], finite[1])
    meet = (d <= ra + rd + tol) & (d >= rd - ra - tol)
    assert np.all(meet[finite[0]])
    assert np.all(~meet[~finite[0]] | (np.abs(d - ra - rd) < 1e-6 * scale)[~finite[0]])
    assert finite[0, 0] and finite[0, -1]  # both tangency points exist
    assert finite[0].mean() > 0.5
    for b in range(2):
        p = L.points[b][finite[b]]
        assert np.all(np.abs(np.hypot(*(p - ca[finite[b]]).T) - ra[finite[b]]) <= tol[finite[b]])
        assert np.all(np.abs(np.hypot(*(p - cd[finite[b]]).T) - rd[finite[b]]) <= tol[finite[b]])
    # branch 0 left of the line from c_A to c_D, branch 1 right
    u = cd - ca
    for b, sign in ((0, 1.0), (1, -1.0)):
        w = L.points[b] - ca
        cross = u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0]
        assert np.all(sign * cross[finite[b]] >= -1e-9 * scale[finite[b]] ** 2)


# --------------------------------------------------------------------------------------
# 7. bad input
# --------------------------------------------------------------------------------------


def _raises(fn, names, *args, **kwargs):
    with pytest.raises((ValueError, TypeError)) as ei:
        fn(*args, **kwargs)
    assert_clean_error(ei)
    for name in names:
        assert name in str(ei.value), (name, str(ei.value))
    return ei.value


NAN = float("nan")


@pytest.mark.parametrize(
    "extent, names",
    [
        ((1.0, 0.0, -1.0, 1.0), ["extent", "xmin"]),
        ((0.0, 0.0, -1.0, 1.0), ["extent", "xmin"]),
        ((-1.0, 1.0, 1.0, -1.0), ["extent", "ymin"]),
        ((-1.0, 1.0, 0.5, 0.5), ["extent", "ymin"]),
        ((NAN, 1.0, -1.0, 1.0), ["extent[0]"]),
        ((-1.0, NAN, -1.0, 1.0), ["extent[1]"]),
        ((-1.0, 1.0, -1.0, float("inf")), ["extent[3]"]),
        ((-1.0, 1.0, -1.0), ["extent"]),
        ((-1.0, 1.0, -1.0, 1.0, 2.0), ["extent"]),
        ("abcd", ["extent"]),
        (None, ["extent"]),
        ((-1.0, "x", -1.0, 1.0), ["extent[1]"]),
    ],
)
def test_bad_extent(extent, names):
    game = dampedra.Game.paper_case(2)
    _raises(game.region_map, names, extent, 8, progress=False)


@pytest.mark.parametrize(
    "resolution",
    [0, -1, -100, (0, 5), (5, -1), 2.5, 8.0, "16", None, True, (4, 4.0), (4,), (4, 4, 4), 70000, (2**17, 2**16), (2**33, 1)],
)
def test_bad_resolution(resolution):
    game = dampedra.Game.paper_case(2)
    _raises(game.region_map, ["resolution"], (-1.0, 1.0, -1.0, 1.0), resolution, progress=False)


def test_resolution_over_2_32_cells_refused():
    # more than 2**32 cells is refused before anything is allocated (2**32 itself is the
    # documented maximum; not computed here)
    game = dampedra.Game.paper_case(2)
    _raises(game.region_map, ["resolution"], (-1.0, 1.0, -1.0, 1.0), (2**16 + 1, 2**16), progress=False)
    _raises(game.region_map, ["resolution"], (-1.0, 1.0, -1.0, 1.0), (2**32 + 1, 1), progress=False)


@pytest.mark.parametrize("threads", [0, -1, 1.5, "2", True])
def test_bad_threads(threads):
    game = dampedra.Game.paper_case(2)
    _raises(game.region_map, ["threads"], (-1.0, 1.0, -1.0, 1.0), 8, progress=False, threads=threads)
    _raises(game.classify, ["threads"], [[0.0, 0.0]], threads=threads)
    _raises(dampedra.classify, ["threads"], game, [[0.0, 0.0]], masks=True, threads=threads)


@pytest.mark.parametrize("chunk", [0, -5, 2.5, None])
def test_bad_chunk_cells(chunk):
    game = dampedra.Game.paper_case(2)
    _raises(dampedra.region_map, ["chunk_cells"], game, (-1.0, 1.0, -1.0, 1.0), 8, progress=False, chunk_cells=chunk)


@pytest.mark.parametrize(
    "points",
    [
        [0.0, 0.0, 0.0],
        [[0.0, 0.0, 0.0]],
        np.zeros((4, 3)),
        np.zeros((2, 1)),
        np.zeros((3,)),
        np.zeros(()),
        1.0,
        [[0.0, 1.0], [2.0]],
        [[0.0, NAN]],
        [[0.0, float("inf")]],
        "ab",
        [["a", "b"]],
        np.array([[True, False]]),
        np.array([[1 + 2j, 0]]),
    ],
)
def test_bad_points(points):
    game = dampedra.Game.paper_case(2)
    _raises(game.classify, ["points"], points)
    _raises(dampedra.classify, ["points"], game, points, masks=True)


def test_bad_l_curve_n():
    game = dampedra.Game.paper_case(2)
    for n in (0, 1, -3, 2.5, "10", True, None):
        _raises(game.l_curve, ["n must"], n)


# --------------------------------------------------------------------------------------
# 8. the figures
# --------------------------------------------------------------------------------------


@pytest.fixture
def agg():
    mpl = pytest.importorskip("matplotlib")
    mpl.use("Agg")
    import matplotlib.pyplot as plt

    plt.close("all")
    yield plt
    plt.close("all")


def _save_png(ax, path):
    fig = ax.figure
    fig.savefig(path, dpi=60)
    data = path.read_bytes()
    assert len(data) > 1000 and data[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_region_map(agg, tmp_path):
    from matplotlib.axes import Axes

    import dampedra.plot as P

    game = dampedra.Game.paper_case(2)
    m = game.region_map((-1.0, 1.0, -1.0, 1.0), 48, progress=False)
    ax = P.region_map(m, title="case 2")
    assert isinstance(ax, Axes)
    _save_png(ax, tmp_path / "map.png")
    # into a given Axes, and via the method; a labels-only map draws too
    fig, axs = agg.subplots(1, 2)
    assert m.plot(ax=axs[0], legend=False, show_l=False, show_mrr=False) is axs[0]
    lo = game.region_map((-1.0, 1.0, -1.0, 1.0), 32, progress=False, masks=False)
    assert P.region_map(lo, ax=axs[1], isochrone_times=[0.5, 1.0]) is axs[1]
    _save_png(axs[0], tmp_path / "two.png")


def test_plot_reaching_time_surfaces(agg, tmp_path):
    from matplotlib.axes import Axes

    import dampedra.plot as P

    ax = P.reaching_time_surfaces(dampedra.Game.paper_case(2), n=21)
    assert isinstance(ax, Axes)
    _save_png(ax, tmp_path / "surfaces.png")
    ax2 = P.reaching_time_surfaces(dampedra.Game.paper_case(2), n=15, t_max=1.0)
    assert isinstance(ax2, Axes)
    _save_png(ax2, tmp_path / "surfaces_tmax.png")


def test_plot_r_iii_versus_accel(agg, tmp_path):
    from matplotlib.axes import Axes

    import dampedra.plot as P

    ax = P.r_iii_versus_accel(dampedra.Game.paper_case(2), resolution=40)
    assert isinstance(ax, Axes)
    _save_png(ax, tmp_path / "r3.png")
