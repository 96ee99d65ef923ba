"""The paper's figures and the animations (issue 11): the figure functions return
matplotlib objects whose artists are checked against independent computations."""

from __future__ import annotations

import numpy as np
import pytest

import dampedra

pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    yield plt
    plt.close("all")


@pytest.fixture(scope="module")
def case2_adr():
    return dampedra.simulate(dampedra.Game.paper_case(2), attacker="adr", defender="adr")


def _state(r, i):
    g = r.game
    return dampedra.Game(dampedra.Player(tuple(r.attacker_positions[i]), tuple(r.attacker_velocities[i]), 1.0),
                         dampedra.Player(tuple(r.defender_positions[i]), tuple(r.defender_velocities[i]), 2.0),
                         g.damping, g.target)


def _image_colors(fig) -> set:
    """Every RGBA colour (rounded) that some image of the figure shows."""
    from matplotlib.image import AxesImage

    out: set = set()
    for ax in fig.axes:
        for im in ax.get_children():
            if isinstance(im, AxesImage):
                a = np.asarray(im.get_array())
                if a.ndim == 3:
                    out |= {tuple(np.round(c, 3)) for c in a.reshape(-1, a.shape[-1])}
    return out


def _in_view(a) -> bool:
    from matplotlib.lines import Line2D

    if not isinstance(a, Line2D):
        return True
    x, y = (np.asarray(v, dtype=float) for v in a.get_data())
    (x0, x1), (y0, y1) = sorted(a.axes.get_xlim()), sorted(a.axes.get_ylim())
    return bool(np.any((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)))


def _check_legends(fig) -> None:
    """Every legend entry names something drawn: a labelled line or collection of some
    axes with data in its view, or a region patch whose colour an image of the figure
    shows (or a proxy for contour lines that the figure holds)."""
    from matplotlib.collections import Collection
    from matplotlib.contour import ContourSet
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)
    assert legends, "no legend"
    drawn = {}
    for ax in fig.axes:
        for a in ax.get_children():
            lab = a.get_label()
            if isinstance(a, (Line2D, Collection)) and lab and not lab.startswith("_"):
                drawn.setdefault(lab, []).append(a)
    colors = _image_colors(fig)
    for ax in fig.axes:  # and the fills of filled contours
        for a in ax.get_children():
            if isinstance(a, ContourSet) and a.filled:
                colors |= {tuple(np.round(c, 3)) for c in a.get_facecolor()}
    n_contours = sum(isinstance(a, ContourSet) for ax in fig.axes for a in ax.get_children())
    for leg in legends:
        for h, t in zip(leg.legend_handles, leg.get_texts()):
            text = t.get_text()
            if text in drawn:
                assert any(_in_view(a) for a in drawn[text]), f"{text!r} is out of view"
                continue
            if isinstance(h, Patch) and text.startswith(("$\\mathcal{R}", "MRR", "ADR")):
                assert tuple(np.round(h.get_facecolor(), 3)) in colors, f"{text!r} is not shown"
                continue
            if "boundary" in text:
                assert n_contours > 0, text
                continue
            raise AssertionError(f"legend entry {text!r} names nothing drawn")


def _check_axes_labels(fig) -> None:
    for ax in fig.axes + [c for a in fig.axes for c in a.child_axes]:
        assert "[" in ax.get_xlabel() and "[" in ax.get_ylabel(), (ax.get_xlabel(), ax.get_ylabel())
        if hasattr(ax, "get_zlabel"):
            assert "[" in ax.get_zlabel()


def test_example4_four_panels_with_the_adr_boundaries_at_the_paper_times(plt, case2_adr):
    from matplotlib.contour import ContourSet

    import dampedra.plot as P

    r = case2_adr
    fig = P.moving_terminal_point(r, (0.045, 0.1075), resolution=64, n_boundaries=4)
    axes = fig.axes
    assert len(axes) == 4
    _check_axes_labels(fig)
    _check_legends(fig)
    assert fig._suptitle is not None and all(ax.get_title() for ax in axes)
    for panel, (t0, t1) in zip(axes[2:], ((0.0, 0.045), (0.045, 0.1075))):
        sets = [a for a in panel.get_children() if isinstance(a, ContourSet) and (a.get_gid() or "").startswith("adr")]
        times = [float(a.get_gid().split("=")[1]) for a in sets]
        assert times[0] == pytest.approx(t0, abs=1e-9) and times[-1] == pytest.approx(t1, abs=1e-9)
        assert times == sorted(times)
        # grey to black
        greys = [float(np.mean(a.get_edgecolor()[0][:3])) for a in sets]
        assert greys == sorted(greys, reverse=True) and greys[-1] == 0.0
        # the last boundary is the ADR boundary of the simulated state at t1: its vertices
        # lie between cells of different ADR label (labels from classify, not the map)
        i = int(np.argmin(np.abs(r.times - t1)))
        assert r.times[i] == pytest.approx(t1, abs=1e-12)
        g = _state(r, i)
        x0, x1 = panel.get_xlim()
        h = (x1 - x0) / 64
        verts = np.concatenate([p.vertices for p in sets[-1].get_paths()])
        sides = []
        for dx, dy in ((-h, 0), (h, 0), (0, -h), (0, h)):
            lab = g.classify(verts + np.array([dx, dy]))
            sides.append((lab == 1) | (lab == 2))
        sides = np.array(sides)
        mixed = sides.any(axis=0) & ~sides.all(axis=0)
        assert mixed.mean() > 0.95
        # the green star is the re-solved ADR-only terminal point of that state
        stars = [ln for ln in panel.get_lines() if ln.get_marker() == "*" and ln.get_label() == "optimal point"]
        assert len(stars) == 1
        want = g.solve(include_r_iii=False).terminal_point
        np.testing.assert_allclose(np.ravel(stars[0].get_data()), want, atol=1e-12)
    _check_fills_finer_than_pixels(fig)


def test_recorded_terminal_points_are_the_re_solved_ones(case2_adr):
    r = case2_adr
    assert r.terminal_points.shape == (len(r.times) - 1, 2)
    for i in (0, 18, 43, len(r.times) - 2):
        s = _state(r, i).solve(include_r_iii=False)
        np.testing.assert_allclose(r.terminal_points[i], s.terminal_point, atol=1e-12)
        assert r.terminal_times[i] == pytest.approx(s.terminal_time, abs=1e-12)
    # a strategy that does not solve records nothing
    rp = dampedra.simulate(dampedra.Game.paper_case(1), attacker="pure_pursuit", defender="pure_pursuit", t_max=0.05)
    assert np.isnan(rp.terminal_points).all()


def test_example5_early_capture(plt):
    import dampedra.plot as P

    g = dampedra.Game.paper_case(3)
    r = dampedra.simulate(g, attacker="optimal", defender="intercept")
    fig = P.early_capture(r, resolution=48, n_boundaries=3)
    assert len(fig.axes) == 2
    _check_axes_labels(fig)
    _check_legends(fig)
    ax = fig.axes[0]
    planned = [ln for ln in ax.get_lines() if ln.get_label() == "planned terminal point"][0]
    np.testing.assert_allclose(np.ravel(planned.get_data()), g.solve().terminal_point, atol=1e-12)
    end = [ln for ln in ax.get_lines() if ln.get_label().startswith("capture at")][0]
    np.testing.assert_allclose(np.ravel(end.get_data()), r.attacker_positions[-1])
    assert r.ending == "capture" and r.end_time < 0.5
    _check_fills_finer_than_pixels(fig)


def _check_fills_finer_than_pixels(fig, dpi: float = 110.0) -> None:
    """Every region fill of the figure has more cells across than its panel has pixels
    at the figures' dpi (``dampedra reproduce`` saves at 110), so no cell shows."""
    from matplotlib.image import AxesImage

    fig.set_dpi(dpi)
    fig.canvas.draw()
    checked = 0
    for ax in fig.axes:
        box = ax.get_window_extent()
        for im in (a for a in ax.get_children() if isinstance(a, AxesImage)):
            rows, cols = im.get_array().shape[:2]
            x0, x1, y0, y1 = im.get_extent()
            vx0, vx1 = ax.get_xlim()
            vy0, vy1 = ax.get_ylim()
            # pixels per cell along each side, in the panel's view
            px = box.width / abs(vx1 - vx0) * abs(x1 - x0) / cols
            py = box.height / abs(vy1 - vy0) * abs(y1 - y0) / rows
            assert max(px, py) <= 1.0, (ax.get_title(), px, py)
            checked += 1
    assert checked >= 2


def _components_scipy(mask, min_cells):
    from scipy import ndimage

    lab, n = ndimage.label(mask)
    sizes = ndimage.sum(mask, lab, range(1, n + 1)) if n else []
    return sum(1 for s in sizes if s >= min_cells)


@pytest.mark.parametrize("resolution", [300, 500])
def test_split_r_iii_example_has_two_parts_at_0_9_and_one_at_0_7(resolution):
    pytest.importorskip("scipy")
    from dampedra.examples import example
    from dampedra.plot.maps import _flood_components, components

    ex = example("split_r_iii")
    counts = {}
    for u in (0.9, 0.7):
        g = dampedra.Game(ex.game.attacker.with_accel(u), ex.game.defender, ex.game.damping, ex.game.target)
        r3 = g.region_map(ex.extent, resolution, progress=False, masks=False).labels == dampedra.RegionLabel.R_III
        # no cell of R_III at the view's edge: the parts are whole in the view
        assert not (r3[0].any() or r3[-1].any() or r3[:, 0].any() or r3[:, -1].any())
        counts[u] = _components_scipy(r3, 1)
        assert components(r3)[1] == counts[u]
        assert _flood_components(r3)[1] == counts[u]  # the fallback without scipy
    assert counts == {0.9: 2, 0.7: 1}


def test_change_r3_figure_legend_areas(plt):
    from dampedra.examples import example
    import dampedra.plot as P

    ex = example("split_r_iii")
    ax = P.r_iii_versus_accel(ex.game, ex.accels, ex.extent, resolution=120)
    fig = ax.figure
    _check_axes_labels(fig)
    _check_legends(fig)
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    for u in ex.accels:
        g = dampedra.Game(ex.game.attacker.with_accel(u), ex.game.defender, ex.game.damping, ex.game.target)
        lab = g.region_map(ex.extent, 120, progress=False, masks=False).labels
        area = np.count_nonzero(lab == 3) * (ex.extent[1] - ex.extent[0]) * (ex.extent[3] - ex.extent[2]) / lab.size
        entry = [t for t in texts if t.startswith(f"$u_A = {u:g}$")]
        assert len(entry) == 1 and f"{area:.3g} length$^2$" in entry[0]
    # the thick parts of L bound R_III: next to R_III cells of an independent fine map, and
    # on L itself (the closed-form isochrone intersections)
    g9 = dampedra.Game(ex.game.attacker.with_accel(0.9), ex.game.defender, ex.game.damping, ex.game.target)
    L = g9.l_curve(1600)
    edge = P.bounding_part(g9, L.points[0], dampedra.RegionLabel.R_III, 1e-5)
    pts = edge[np.all(np.isfinite(edge), axis=1)]
    assert len(pts) > 20
    fine = g9.region_map(ex.extent, 400, progress=False, masks=False)
    X, Y = np.meshgrid(fine.x, fine.y)
    cells = np.stack([X[fine.labels == 3], Y[fine.labels == 3]], axis=1)
    h = (ex.extent[1] - ex.extent[0]) / 400
    d = np.min(np.hypot(pts[:, None, 0] - cells[None, :, 0], pts[:, None, 1] - cells[None, :, 1]), axis=1)
    assert np.all(d < 3 * h)
    # contraction arrows, clipped to the axes
    from matplotlib.patches import FancyArrowPatch

    arrows = [p for p in ax.patches if isinstance(p, FancyArrowPatch)]
    assert arrows and all(a.get_clip_on() for a in arrows)


def test_change_r3_boundaries_are_exact_curves_on_the_r_iii_boundary(plt):
    """The R_III outlines of the changeR3 figure are the core's exact curves, not label
    contours: every drawn boundary line lies on the boundary of R_III of its u_A (at
    sampled points the classifier gives R_III on exactly one side, a step of 2e-5 of the
    view off the line along its normal, five times closer than the drawing's test), lies
    on one of the closed-form curves (L, an MRR boundary, the jump curve), and together
    they leave no R_III boundary cell of an independent 300-cell label map uncovered."""
    cKDTree = pytest.importorskip("scipy.spatial").cKDTree
    from dampedra.examples import example
    from dampedra.reach import mrr_boundary
    import dampedra.plot as P

    ex = example("split_r_iii")
    ax = P.r_iii_versus_accel(ex.game, ex.accels, ex.extent, resolution=120)
    from matplotlib.contour import ContourSet

    assert not any(isinstance(c, ContourSet) and not c.filled for c in ax.collections)  # no label contour lines
    W = max(ex.extent[1] - ex.extent[0], ex.extent[3] - ex.extent[2])
    step = 2e-5 * W
    for u in ex.accels:
        g = dampedra.Game(ex.game.attacker.with_accel(u), ex.game.defender, ex.game.damping, ex.game.target)
        lines = [ln for ln in ax.get_lines() if ln.get_gid() == f"r_iii_boundary:{u:g}"]
        assert lines
        drawn = []
        for ln in lines:
            xy = np.column_stack([np.asarray(v, float) for v in ln.get_data()])
            drawn.append(xy[np.all(np.isfinite(xy), axis=1)])
            ok = np.nonzero(np.all(np.isfinite(xy[:-2]), axis=1) & np.all(np.isfinite(xy[2:]), axis=1)
                            & np.all(np.isfinite(xy[1:-1]), axis=1))[0]
            for i in ok[:: max(1, len(ok) // 15)]:
                tan = xy[i + 2] - xy[i]
                nrm = np.array([-tan[1], tan[0]]) / np.hypot(*tan)
                p = xy[i + 1]
                sides = g.classify(np.stack([p + step * nrm, p - step * nrm])) == dampedra.RegionLabel.R_III
                assert sides[0] != sides[1], (u, p)
        pts = np.concatenate(drawn)
        # on the closed-form curves: L (isochrone intersections) or an MRR boundary, or
        # the jump curve (none in this example)
        assert _core_jump(g) is None
        L = g.l_curve(4000).points.reshape(-1, 2)
        curves = [L]
        for pl in (g.attacker, g.defender):
            b = mrr_boundary(pl, g.damping, 2000)
            curves += [b.b_i.reshape(-1, 2), b.b_ii.reshape(-1, 2)]
        ref = np.concatenate(curves)
        ref = ref[np.all(np.isfinite(ref), axis=1)]
        d_ref, _ = cKDTree(ref).query(pts)
        assert np.all(d_ref == 0.0)  # the drawn points are points of those curves
        # complete: every R_III boundary cell of an independent label map is near a drawn curve
        m = g.region_map(ex.extent, 300, progress=False, masks=False)
        r3 = m.labels == dampedra.RegionLabel.R_III
        inner = r3.copy()
        inner[1:-1, 1:-1] = r3[1:-1, 1:-1] & r3[:-2, 1:-1] & r3[2:, 1:-1] & r3[1:-1, :-2] & r3[1:-1, 2:]
        X, Y = np.meshgrid(m.x, m.y)
        edge = r3 & ~inner
        cells = np.stack([X[edge], Y[edge]], axis=1)
        d, _ = cKDTree(pts).query(cells)
        assert d.max() < 3 * W / 300, (u, d.max() / (W / 300))


def _core_jump(g):
    from dampedra import _core

    return _core.jump_curve(g.attacker._core(), g.defender._core(), g.damping, 16)


def test_region_map_conventions_isochrone_families_and_inset(plt):
    import dampedra.plot as P

    g = dampedra.Game.paper_case(2)
    m = g.region_map((-1.0, 1.0, -1.0, 1.0), 200, progress=False)
    assert 0 < m.fractions()["R_III"] < 0.01
    ax = P.region_map(m)
    fig = ax.figure
    assert ax.get_title()
    _check_axes_labels(fig)
    _check_legends(fig)
    assert len(ax.child_axes) == 1  # the R_III inset
    ins = ax.child_axes[0]
    x0, x1 = ins.get_xlim()
    assert (x1 - x0) < 0.2
    # isochrone families: both players at the default times up to T*
    ts = g.first_internal_tangency()
    np.testing.assert_allclose(P.default_isochrone_times(g, 4), ts * np.arange(1, 5) / 4)
    c, r = dampedra.isochrone(g.defender, g.damping, np.array([ts]))
    th = np.linspace(0.0, 2 * np.pi, 721)
    want = np.stack([c[0, 0] + r[0] * np.cos(th), c[0, 1] + r[0] * np.sin(th)], axis=1)
    assert any(ln.get_xydata().shape == want.shape and np.allclose(ln.get_xydata(), want) for ln in ax.get_lines())
    marks = {ln.get_label(): ln for ln in ax.get_lines()}
    assert marks["target"].get_marker() == "o" and marks["attacker"].get_marker() == "^"
    assert marks["defender"].get_marker() == "o"


def test_reaching_time_sheets_named_with_isochrones(plt):
    import dampedra.plot as P

    ax = P.reaching_time_surfaces(dampedra.Game.paper_case(2), (-0.9, 0.3, -0.45, 0.45), n=30, t_max=1.2)
    _check_axes_labels(ax.figure)
    texts = [t.get_text() for t in ax.get_legend().get_texts()]
    for j in range(4):
        assert any(t.startswith(f"$t_{{D{j}}}$") for t in texts)
    assert any("isochrones" in t for t in texts) and any("projection" in t for t in texts)
    with pytest.raises(ValueError, match="player"):
        P.reaching_time_surfaces(dampedra.Game.paper_case(2), n=5, player="both")


def test_reaching_time_surfaces_are_cut_along_the_level_not_the_grid(plt, monkeypatch):
    """With ``t_max`` the outer sheet is cut at the level t = t_max: no vertex above it,
    and along the cut the vertices lie between grid points, on the level, where the
    reaching time of the point (solved afresh) is t_max; a cut by cells would leave a
    staircase of grid vertices below the level instead."""
    from mpl_toolkits.mplot3d import art3d

    import dampedra.plot as P

    drawn: list = []

    class Recording(art3d.Poly3DCollection):
        def __init__(self, verts, *args, **kwargs):
            drawn.extend(np.asarray(v, dtype=float) for v in verts)
            super().__init__(verts, *args, **kwargs)

    monkeypatch.setattr(art3d, "Poly3DCollection", Recording)
    g = dampedra.Game.paper_case(2)
    ext, n, top = (-0.9, 0.3, -0.45, 0.45), 30, 1.2
    P.reaching_time_surfaces(g, ext, n=n, t_max=top)
    verts = np.concatenate(drawn)
    assert verts[:, 2].max() <= top + 1e-12
    xs, ys = np.linspace(ext[0], ext[1], n), np.linspace(ext[2], ext[3], n)
    on_level = verts[np.abs(verts[:, 2] - top) <= 1e-12]
    off_grid = on_level[~(np.isin(on_level[:, 0], xs) & np.isin(on_level[:, 1], ys))]
    assert len(off_grid) > 20, len(off_grid)
    # those vertices interpolate the sheet linearly along a cell edge: their reaching
    # time is t_max to the interpolation error of a cell (here below 2 %)
    t = dampedra.reaching_times(g.defender, g.damping, np.unique(off_grid[:, :2], axis=0))
    assert np.allclose(t.times[:, 0], top, rtol=0.02), (t.times[:, 0].min(), t.times[:, 0].max())


def test_animation_gif_frames(tmp_path, plt):
    from PIL import Image

    r = dampedra.simulate(dampedra.Game.paper_case(3), attacker="optimal", defender="intercept")
    out = r.animate(tmp_path / "case3.gif", fps=10, max_frames=12, resolution=24)
    with Image.open(out) as im:
        assert im.format == "GIF"
        # at least 2 s of video at 10 fps, capped at 12 frames
        assert im.n_frames == 12
    out2 = r.animate(tmp_path / "short.gif", fps=2, resolution=16)
    with Image.open(out2) as im:
        assert im.n_frames == 4  # 2 fps times the 2 s floor
    with pytest.raises(ValueError, match=".gif or .mp4"):
        r.animate(tmp_path / "x.avi")
    with pytest.raises(ValueError, match="fps"):
        r.animate(tmp_path / "x.gif", fps=0)
    with pytest.raises(ValueError, match="cannot write"):
        r.animate(tmp_path / "missing" / "x.gif")


def test_cli_simulate_animate(tmp_path, capsys):
    from PIL import Image

    from dampedra.cli import main

    out = tmp_path / "a.gif"
    assert main(["simulate", "--case", "3", "--defender-strategy", "intercept", "--t-max", "0.05",
                 "--animate", str(out)]) == 0
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames >= 2
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--case", "3", "--animate", str(tmp_path / "a.avi")])
    assert e.value.code == 2
    assert "--animate" in capsys.readouterr().err


def test_jump_curve_against_an_independent_profile():
    """`_core.jump_curve`: rho(tau) = |c_A - c_D| / phi2 (numpy, here) has its local
    minimum rho_m at the first time and stays above it up to the last, which is the
    earliest of the time tau_r it is back at rho_m (bisection here), T* and the defender's
    barrier time (the formula): the domain the solver traces. g_m = u_D - rho_m; every
    point lies on the attacker's g_m-isochrone and the defender's full-thrust one
    (1e-12)."""
    from dampedra import _core

    xa, va, xd, vd = (-0.7920470714728687, -1.5243497534165193), (-0.8264075942407763, 0.5865970608104638), \
        (-1.9209368655684318, -1.7746269662630638), (2.673126394313586, 1.6929010902466644)
    gm, t, p = _core.jump_curve((xa, va, 1.0), (xd, vd, 2.0), 1.0, 400)

    def rho(tau):
        e = np.exp(-tau)
        p1, p2 = 1 - e, tau - (1 - e)
        ca = np.add(xa, np.multiply.outer(p1, va))
        cd = np.add(xd, np.multiply.outer(p1, vd))
        return np.hypot(*(ca - cd).T) / p2, ca, cd, p2

    tm, t1 = t[0], t[-1]
    r_m = rho(np.array([tm]))[0][0]
    assert abs(gm - (2.0 - r_m)) < 1e-12
    assert rho(np.array([tm - 1e-4, tm + 1e-4]))[0].min() > r_m  # a local minimum
    # tau_r: rho back at r_m after its local maximum (bisection on a bracket found by a scan)
    grid = np.linspace(tm + 1e-6, tm + 20.0, 200_001)
    above = rho(grid)[0] > r_m
    k = int(np.argmin(above[1:] >= above[:-1]) if not above[0] else np.nonzero(~above)[0][0])
    lo, hi = grid[k - 1], grid[k]
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if rho(np.array([mid]))[0][0] > r_m else (lo, mid)
    tau_r = 0.5 * (lo + hi)
    t_star = float(dampedra.Game(dampedra.Player(xa, va, 1.0), dampedra.Player(xd, vd, 2.0), 1.0)
                   .tangency_times("internal")[0])
    t_sd = float(np.log((np.hypot(*vd) + 2.0) / 2.0))  # ln((mu |v_D| + u_D) / u_D) / mu, mu = 1
    assert t1 == pytest.approx(min(tau_r, t_star, t_sd), rel=1e-9, abs=1e-12)
    assert min(tau_r, t_star, t_sd) < tau_r  # this state's domain is cut short of tau_r
    assert np.all(rho(np.linspace(tm, t1, 2000)[1:])[0] > r_m - 1e-12)
    _, ca, cd, p2 = rho(t)
    for k in range(2):
        q = p[:, k]
        ok = np.all(np.isfinite(q), axis=1)
        assert ok.sum() >= 40  # the circles meet on part of the domain (50 of 400 times here)
        dist = np.hypot(*(ca - cd).T)
        meet = (dist <= (2.0 + gm) * p2 * (1 + 1e-9)) & (dist >= (2.0 - gm) * p2 * (1 - 1e-9))
        assert np.all(ok <= meet) and np.count_nonzero(meet & ~ok) <= 2  # NaN where the circles do not meet
        np.testing.assert_allclose(np.hypot(*(q - ca).T)[ok], gm * p2[ok], rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.hypot(*(q - cd).T)[ok], 2.0 * p2[ok], rtol=0, atol=1e-12)
    assert _core.jump_curve(((0.0, 0.0), (0.0, 0.0), 1.0), ((1.0, 0.0), (0.0, 0.0), 2.0), 1.0, 8) is None
    with pytest.raises(ValueError, match="n"):
        _core.jump_curve((xa, va, 1.0), (xd, vd, 2.0), 1.0, 1)


def _check_legend_placement(fig) -> None:
    """No legend box lies over an axes (a panel or an inset, with its title) that it does
    not belong to, and a legend inside its own axes covers none of that axes' drawn data
    points; legends do not overlap each other."""
    from matplotlib.collections import PathCollection
    from matplotlib.lines import Line2D

    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    panels = fig.axes + [c for a in fig.axes for c in a.child_axes]
    legends = [(ax, ax.get_legend()) for ax in panels if ax.get_legend() is not None]
    legends += [(None, leg) for leg in fig.legends]
    assert legends, "no legend"
    boxes = []
    for owner, leg in legends:
        lb = leg.get_window_extent(r)
        boxes.append(lb)
        for ax in panels:
            if getattr(ax, "name", "") == "3d":
                continue  # a 3-d panel's box is its whole cell, legends included
            area = ax.get_tightbbox(r) if ax is not owner else ax.get_window_extent(r)
            if ax is owner:
                # inside its own axes: clear of every drawn data point
                if not lb.overlaps(area):
                    continue
                pts = []
                for a in ax.get_children():
                    if isinstance(a, Line2D) and a.get_visible():
                        pts.append(ax.transData.transform(np.asarray(a.get_xydata(), float)))
                    elif isinstance(a, PathCollection) and a.get_visible():
                        pts.append(ax.transData.transform(np.asarray(a.get_offsets(), float)))
                pts = np.vstack([p for p in pts if p.size]) if pts else np.zeros((0, 2))
                inside = ((pts[:, 0] > lb.x0) & (pts[:, 0] < lb.x1) & (pts[:, 1] > lb.y0) & (pts[:, 1] < lb.y1))
                assert not inside.any(), f"the legend of {ax.get_title()!r} covers {int(inside.sum())} data points"
            else:
                assert not lb.overlaps(area), f"a legend lies over the axes {ax.get_title()!r}"
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert not a.overlaps(b), "two legends overlap"


def test_legends_cover_no_inset_and_no_data(plt):
    """The region maps (with the R_III inset), the case 1 figure of reproduce, a
    trajectory figure and the reaching-time surfaces: each legend clear of the panels and
    insets it does not belong to, and of its own axes' data."""
    import dampedra.plot as P
    from dampedra.reproduce import case1_figure

    g1, g2 = dampedra.Game.paper_case(1), dampedra.Game.paper_case(2)
    m1 = g1.region_map((-0.5, 2.0, -1.0, 1.0), 160, progress=False)
    m2 = g2.region_map((-1.0, 1.0, -1.0, 1.0), 160, progress=False)
    assert 0 < m1.fractions()["R_III"] < 0.01 and 0 < m2.fractions()["R_III"] < 0.01  # both draw the inset
    sim = dampedra.simulate(g1, attacker="optimal", defender="optimal", dt=0.01)
    figs = [P.region_map(m1).figure, P.region_map(m2).figure, case1_figure(m1, g1.solve(), sim),
            P.trajectories(sim).figure]
    assert len(figs[2].axes[0].child_axes) == 1
    for fig in figs:
        _check_legend_placement(fig)
        plt.close(fig)


@pytest.mark.parametrize("player, n", [("defender", 90), ("defender", 121), ("attacker", 60)])
def test_sheet_names_of_the_reaching_time_surfaces_do_not_overlap(plt, player, n):
    """(reproduce draws the defender's at n = 90, where names at the sheets' medians met)"""
    import dampedra.plot as P

    ax = P.reaching_time_surfaces(dampedra.Game.paper_case(2), (-0.9, 0.3, -0.45, 0.45), n=n, t_max=1.2,
                                  player=player)
    fig = ax.figure
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    names = [t for t in ax.texts if t.get_text().startswith("$t_")]
    assert len(names) == len(ax.get_legend().get_texts()) - 3 >= 1  # one per sheet drawn
    from matplotlib.transforms import Bbox
    from mpl_toolkits.mplot3d import proj3d

    boxes = []
    for t in names:
        # where the 3-d text is drawn: its point projected, with the size of its text
        x, y, z = t.get_position_3d()
        u, v, _ = proj3d.proj_transform(x, y, z, ax.get_proj())
        px, py = ax.transData.transform((u, v))
        size = t.get_window_extent(r)
        boxes.append(Bbox.from_bounds(px, py, size.width, size.height))
    frame = ax.get_window_extent(r)
    for i, a in enumerate(boxes):
        assert frame.contains(a.x0, a.y0) and frame.contains(a.x1, a.y1), names[i].get_text()
        for b in boxes[i + 1:]:
            assert not a.overlaps(b), (names[i].get_text(), [t.get_text() for t in names])
    plt.close(fig)


def test_reproduce_animations_are_large_enough_to_read(tmp_path, plt):
    """reproduce's GIFs: frames at least 800 px wide, legend text at least 10 px high, and
    each frame's ADR boundary drawn from a grid fine enough that a cell is at most 1.5 px
    of the frame."""
    from PIL import Image

    import dampedra.plot as P
    from dampedra.reproduce import ANIMATION

    from matplotlib.axes import Axes

    drawn = []
    contour = Axes.contour

    def recording(ax, x, y, *args, **kw):
        # the ADR boundary's grid: its cell in pixels of the frame
        span = ax.get_xlim()[1] - ax.get_xlim()[0]
        width_px = ax.get_position().width * ax.figure.get_figwidth() * ANIMATION["dpi"]
        drawn.append((x[1] - x[0]) / span * width_px)
        return contour(ax, x, y, *args, **kw)

    r = dampedra.simulate(dampedra.Game.paper_case(1), attacker="optimal", defender="optimal", dt=0.01)
    Axes.contour = recording
    try:
        out = r.animate(tmp_path / "a.gif", **dict(ANIMATION, max_frames=3))
    finally:
        Axes.contour = contour
    with Image.open(out) as im:
        width, height = im.size
    assert width >= 800, im.size
    assert P.ANIMATION_LEGEND_FONTSIZE * ANIMATION["dpi"] / 72 >= 10
    # the ADR boundary of every frame from a grid of at most 1.5 px per cell (no stairs)
    assert drawn and max(drawn) <= 1.5, drawn


def test_adr_boundaries_are_drawn_at_the_adr_s_own_scale(plt):
    """A small ADR in a wide view (the case 3 state of example5's panel (a)): every vertex
    of its drawn boundary lies within a fine cell (the ADR's box over the resolution) of a
    change between ADR and not-ADR, as classified afresh; a boundary traced on the view's
    own grid would stray by up to a cell of the view, many fine cells."""
    import dampedra.plot as P
    from dampedra import RegionLabel

    g = dampedra.Game.paper_case(1)
    ext = (-3.0, 3.0, -3.0, 3.0)
    res = 64
    fig, ax = plt.subplots()
    cs = P.adr_boundary(ax, g, ext, res)
    assert cs is not None
    verts = np.vstack([p.vertices for p in cs.get_paths() if len(p.vertices)])
    span = max(np.ptp(verts[:, 0]), np.ptp(verts[:, 1]))
    assert span < 0.25 * (ext[1] - ext[0])  # the ADR is small in this view
    h = 1.5 * (span * 1.2) / res  # a fine cell and a half
    pick = verts[:: max(1, len(verts) // 120)]
    offsets = np.array([[0, 0], [h, 0], [-h, 0], [0, h], [0, -h], [h, h], [-h, -h], [h, -h], [-h, h]])
    pts = pick[:, None, :] + offsets[None, :, :]
    lab = g.classify(pts.reshape(-1, 2)).reshape(len(pick), len(offsets))
    adr = (lab == RegionLabel.R_I) | (lab == RegionLabel.R_II)
    straddles = adr.any(axis=1) & ~adr.all(axis=1)
    assert straddles.mean() == 1.0, f"{int((~straddles).sum())} of {len(pick)} vertices off the boundary"
    plt.close(fig)
