"""The paper's figures: the moving terminal point (Fig. "example4"), the early capture
(Fig. "example5"), R_III against the attacker's thrust (Fig. "changeR3") and the
reaching-time surfaces."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Optional, Sequence

import numpy as np

from .. import _core
from ..reach import isochrone, mrr_boundary, reaching_times
from ..regions import RegionLabel, RegionMap

if TYPE_CHECKING:  # pragma: no cover
    from ..game import Game
from ._base import AREA_UNIT, COLORS, TIME_UNIT, X_LABEL, Y_LABEL, draw_arrow, figure_legend, fill_resolution, greys, draw_paths, square_extent, state_game, mark_players, place_legend, require_pyplot, resolved_terminal_point, step_index_at
from .maps import adr_boundary, components, region_handles, region_map


def _boundary_family(ax, result, t0: float, t1: float, extent, n: int, resolution: int) -> list[float]:
    """ADR boundaries of the re-solved states at ``n`` times from ``t0`` to ``t1``, grey to
    black; returns the times drawn (those of the recorded steps)."""
    idx = sorted({step_index_at(result, t) for t in np.linspace(t0, t1, n)})
    drawn = []
    for i, col in zip(idx, greys(len(idx))):
        t = float(result.times[i])
        if adr_boundary(ax, state_game(result, i), extent, resolution, color=col, lw=1.0,
                        gid=f"adr_boundary t={t:.6f}") is not None:
            drawn.append(t)
    return drawn


def moving_terminal_point(
    result,
    times: Sequence[float] = (0.045, 0.1075),
    *,
    extent: Optional[Sequence[float]] = None,
    overview_extent: Sequence[float] = (-1.0, 1.0, -1.0, 1.0),
    resolution: int = 256,
    n_boundaries: int = 5,
    include_r_iii: bool = False,
    title: Optional[str] = None,
):
    """The paper's Fig. "example4": how the optimal terminal point moves when both
    players re-solve every step (there: both ignore R_III).

    Four panels from the simulation's re-solved states: (a) the initial states over
    ``overview_extent``; (b) ``t = 0`` magnified, with the optimal point (green star);
    then for each of the two ``times``: the state at that time, the previous optimal point
    (grey star), the new one (green star) and the ADR boundaries of the re-solved states
    from the previous time to this one, grey to black.

    Parameters
    ----------
    result : SimulationResult
        A simulation with its game (``result.game``).
    times : two floats
        The times of panels (c) and (d) (the paper's 0.045 s and 0.1075 s).
    extent : (xmin, xmax, ymin, ymax), optional
        View of panels (b)-(d) (default: the players' paths up to the last time, the
        optimal points and the target).
    overview_extent : (xmin, xmax, ymin, ymax)
    resolution : int
        Cells per side of the grids the ADR boundaries are found on; the region fills
        take at least :data:`FILL_RESOLUTION` cells per side.
    n_boundaries : int
        ADR boundaries per panel.
    include_r_iii : bool
        Re-solve with R_III (where the simulation did not record its terminal points).

    Returns
    -------
    matplotlib Figure (four axes, in the order (a)-(d))
    """
    plt = require_pyplot()
    from matplotlib.lines import Line2D

    if result.game is None:
        raise ValueError("result has no game: simulate it with dampedra.simulate")
    times = [float(t) for t in times]
    if len(times) != 2 or not all(np.isfinite(times)) or not (0.0 < times[0] < times[1] <= result.times[-1]):
        raise ValueError(f"times must be two increasing times in (0, {result.times[-1]:.4g}], got {times}")
    idx = [0] + [step_index_at(result, t) for t in times]
    tps = [resolved_terminal_point(result, i, include_r_iii) for i in idx]
    if extent is None:
        pts = np.concatenate([result.attacker_positions[: idx[-1] + 1], result.defender_positions[: idx[-1] + 1],
                              np.array(tps), np.asarray(result.game.target)[None]])
        extent = square_extent(pts, 0.12)
    fig, axes = plt.subplots(2, 2, figsize=(12.5, 12.0))
    ax = list(axes.flat)
    g0 = state_game(result, 0)
    fill = fill_resolution(resolution)
    m0 = g0.region_map(tuple(overview_extent), fill, progress=False)
    region_map(m0, ax[0], legend=False, inset=False, isochrone_times=[], title="(a) initial states")
    ax[0].plot(*tps[0], "*", color="tab:green", ms=13, mec="k", mew=0.5, zorder=8, label="optimal point")
    from matplotlib.patches import Rectangle

    ax[0].add_patch(Rectangle((extent[0], extent[2]), extent[1] - extent[0], extent[3] - extent[2], fill=False,
                              ec="0.2", lw=0.8, ls=":", clip_on=True))
    mb = g0.region_map(tuple(extent), fill, progress=False)
    region_map(mb, ax[1], legend=False, inset=False, isochrone_times=[], velocities=False,
               title="(b) $t = 0$ " + TIME_UNIT + ": the optimal point")
    ax[1].plot(*tps[0], "*", color="tab:green", ms=13, mec="k", mew=0.5, zorder=8)
    extra = []
    for k, (panel, i) in enumerate(zip(ax[2:], idx[1:])):
        t_prev, t_now = float(result.times[idx[k]]), float(result.times[i])
        gi = state_game(result, i)
        mi = gi.region_map(tuple(extent), fill, progress=False)
        region_map(mi, panel, legend=False, inset=False, isochrone_times=[], show_l=False, velocities=False,
                   title=f"({'cd'[k]}) $t = {t_now:.4g}$ {TIME_UNIT}: the optimal point moves")
        _boundary_family(panel, result, t_prev, t_now, extent, n_boundaries, resolution)
        draw_paths(panel, result, i)
        panel.plot(*tps[k], "*", color="0.55", ms=13, mec="k", mew=0.5, zorder=8, label="previous optimal point")
        panel.plot(*tps[k + 1], "*", color="tab:green", ms=13, mec="k", mew=0.5, zorder=8, label="optimal point")
        panel.set_xlim(extent[0], extent[1])
        panel.set_ylim(extent[2], extent[3])
    extra.append(Line2D([0], [0], color="0.6", lw=1.0, label="ADR boundary at earlier times (grey to black)"))
    fig.suptitle(title if title is not None else
                 "both players re-solve every step: the optimal terminal point moves")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.97))
    figure_legend(fig, ax, [*region_handles(m0), *extra], ncol=4)
    return fig


def early_capture(
    result,
    *,
    extent: Optional[Sequence[float]] = None,
    detail_extent: Optional[Sequence[float]] = None,
    resolution: int = 256,
    n_boundaries: int = 6,
    include_r_iii: bool = True,
    title: Optional[str] = None,
):
    """The paper's Fig. "example5": the attacker aims at a terminal point on R_II and is
    captured earlier.

    Two panels: (a) the trajectories over the initial region map, the planned terminal
    point (green star) and where the game ended (black star, the capture point), with the
    ADR boundaries of the re-solved states from ``t = 0`` to the end, grey to black;
    (b) the same magnified around the capture. ``resolution`` is the cells per side of
    the grids the ADR boundaries are found on; the region fills take at least
    :data:`FILL_RESOLUTION`.

    Returns
    -------
    matplotlib Figure (two axes)
    """
    plt = require_pyplot()
    from matplotlib.lines import Line2D

    if result.game is None:
        raise ValueError("result has no game: simulate it with dampedra.simulate")
    g = result.game
    planned = resolved_terminal_point(result, 0, include_r_iii)
    end_a = result.attacker_positions[-1]
    allpts = np.concatenate([result.attacker_positions, result.defender_positions, planned[None],
                             np.asarray(g.target)[None]])
    if extent is None:
        extent = square_extent(allpts, 0.08)
    if detail_extent is None:
        detail_extent = square_extent(np.concatenate([result.attacker_positions, result.defender_positions]), 0.15)
    fig, axes = plt.subplots(1, 2, figsize=(13.0, 6.5))
    t_end = float(result.times[-1])
    shown: list = []
    fill = fill_resolution(resolution)
    for k, (ax, ext) in enumerate(zip(axes, (extent, detail_extent))):
        m = g.region_map(tuple(ext), fill, progress=False)
        shown += region_handles(m)
        region_map(m, ax, legend=False, inset=False, isochrone_times=[], show_l=False, show_mrr=False,
                   velocities=False, title=("(a) trajectories" if k == 0 else "(b) detail around the capture"))
        _boundary_family(ax, result, 0.0, float(result.times[max(0, result.times.size - 2)]), ext, n_boundaries,
                         resolution)
        draw_paths(ax, result, result.times.size - 1)
        ax.plot(*planned, "*", color="tab:green", ms=14, mec="k", mew=0.5, zorder=8, label="planned terminal point")
        ax.plot(*end_a, "*", color="k", ms=12, zorder=8,
                label=f"{result.ending.replace('_', ' ')} at $t = {t_end:.3f}$ {TIME_UNIT}")
        ax.set_xlim(ext[0], ext[1])
        ax.set_ylim(ext[2], ext[3])
    extra = [Line2D([0], [0], color="0.6", lw=1.0, label="ADR boundary over time (grey to black)")]
    fig.suptitle(title if title is not None else
                 f"the attacker aims at a point on $\\mathcal{{R}}_{{II}}$ and ends by {result.ending.replace('_', ' ')} "
                 f"at $t = {t_end:.3f}$ {TIME_UNIT}")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.95))
    figure_legend(fig, list(axes), [*shown, *extra], ncol=4)
    return fig


def r_iii_versus_accel(
    game: "Game",
    accels: Sequence[float] = (1.0, 0.9, 0.8, 0.7),
    extent=(-1.0, 1.0, -1.0, 1.0),
    resolution: int = 300,
    ax=None,
    *,
    arrows: bool = True,
    title: Optional[str] = None,
):
    """R_III for several attacker thrust bounds (paper Fig. "changeR3").

    The ADR at the largest ``u_A`` is yellow; the R_III of every ``u_A`` is pink (nested
    fills of the exact labels, darker for smaller ``u_A``). Its boundary is drawn as exact
    curves in that ``u_A``'s colour, the closure curves of docs/theory: Dominance regions
    traced in closed form by the core: L of every ``u_A`` (thin; thick where L bounds
    R_III, curve (a), where the attacker arrives exactly when the defender's disk leaves),
    the defender's B_II (black dashed; thick dashed in the ``u_A``'s colour where it bounds
    R_III, curve (b)), the curve where ``T*(u_hat)`` jumps (thick dotted where it bounds
    R_III, curve (d); ``_core.jump_curve``) and, thick dash-dot, the other MRR boundaries
    (the defender's B_I, the attacker's B_I and B_II) where R_III meets the ADR because an
    attacker root appears or vanishes there (a boundary inside the attacker's winning
    region, so no terminal point lies on it). Curve (c), ``tD2 = T*(u_hat)`` where that is
    continuous, is only a slit inside the closure (the internal tangency point itself) and
    bounds nothing. A piece of a curve bounds R_III where exactly one of the two points a
    small step off it along its normal is R_III (:func:`bounding_part`, classified
    exactly). Every boundary line carries the gid ``"r_iii_boundary:<u_A>"``. Arrows show how each
    part of R_III contracts as ``u_A`` decreases; the legend gives every ``u_A``'s R_III
    area (cell count times cell area) in length² and its number of parts.

    Returns the Axes.
    """
    plt = require_pyplot()
    from matplotlib.patches import Patch

    from ..game import Game

    if ax is None:
        _, ax = plt.subplots(figsize=(8.8, 6.0))
    us = sorted((float(u) for u in accels), reverse=True)
    colors = plt.cm.viridis(np.linspace(0.0, 0.85, len(us)))
    maps = []
    for u in us:
        g = Game(game.attacker.with_accel(u), game.defender, game.damping, game.target)
        maps.append((u, g, g.region_map(extent, resolution, progress=False, masks=False)))
    m0 = maps[0][2]
    adr = ((m0.labels == RegionLabel.R_I) | (m0.labels == RegionLabel.R_II)).astype(float)
    handles = []
    if adr.any():
        ax.contourf(m0.x, m0.y, adr, levels=[0.5, 1.5], colors=[COLORS["R_I"]], zorder=1)
        handles.append(Patch(color=COLORS["R_I"], label=f"ADR at $u_A = {us[0]:g}$"))
    any_r3 = False
    pinks = [tuple(1.0 - (1.0 - np.array(COLORS["R_III"][:3])) * f) for f in np.linspace(0.45, 1.0, len(us))]
    d = game.defender
    b_d = mrr_boundary(d, game.damping, 2000) if d.speed > 0 else None
    b_ii, b_i = (None, None) if b_d is None else (b_d.b_ii, b_d.b_i)
    eps = 1e-4 * max(extent[1] - extent[0], extent[3] - extent[2])
    for (u, g, m), col, pink in zip(maps, colors, pinks):
        r3 = m.labels == RegionLabel.R_III
        _, parts = components(r3)
        if r3.any():
            any_r3 = True
            ax.contourf(m.x, m.y, r3.astype(float), levels=[0.5, 1.5], colors=[pink], zorder=2)
        L = g.l_curve(4000)
        lab = (rf"$u_A = {u:g}$: $\mathcal{{L}}$; $\mathcal{{R}}_{{III}}$ area {m.area(RegionLabel.R_III):.3g} "
               f"{AREA_UNIT} ({parts} part{'s' if parts != 1 else ''} in view)")
        for k in range(2):
            ax.plot(L.points[k, :, 0], L.points[k, :, 1], color=col, lw=1.0, alpha=0.7, zorder=4,
                    label=lab if k == 0 else None)
            edge = bounding_part(g, L.points[k], RegionLabel.R_III, eps)
            ax.plot(edge[:, 0], edge[:, 1], color=col, lw=2.6, zorder=5, gid=f"r_iii_boundary:{u:g}",
                    label=r"thick: where $\mathcal{L}$ bounds $\mathcal{R}_{III}$ (exact)")
        # curve (b), the defender's B_II; the other MRR boundaries (where R_III meets the ADR
        # as a root of the attacker appears or vanishes); curve (d), where T*(u_hat) jumps
        jump = _core.jump_curve(g.attacker._core(), d._core(), g.damping, 1200)
        b_a = mrr_boundary(g.attacker, g.damping, 2000) if g.attacker.speed > 0 else None
        pieces = [("--", [] if b_ii is None else list(b_ii),
                   r"thick dashed: where $\mathcal{B}_{II}^D$ bounds $\mathcal{R}_{III}$ (exact)"),
                  ("-.", ([] if b_i is None else list(b_i)) + ([] if b_a is None else list(b_a.b_i) + list(b_a.b_ii)),
                   r"thick dash-dot: where $\mathcal{B}_{I}^D$, $\mathcal{B}_{I}^A$ or $\mathcal{B}_{II}^A$ bound "
                   r"$\mathcal{R}_{III}$ (exact)"),
                  (":", [] if jump is None else [jump[2][:, 0], jump[2][:, 1]],
                   r"thick dotted: where $T^*(\hat u_A)$ jumps and bounds $\mathcal{R}_{III}$ (exact)")]
        for ls, curves, label in pieces:
            for c in curves:
                edge = bounding_part(g, c, RegionLabel.R_III, eps)
                if np.isfinite(edge).any():
                    # every piece labelled: the legend lists each kind once, if in view
                    ax.plot(edge[:, 0], edge[:, 1], color=col, lw=2.6, ls=ls, zorder=5, gid=f"r_iii_boundary:{u:g}",
                            label=label)
    if any_r3:
        handles.append(Patch(color=COLORS["R_III"], label=r"$\mathcal{R}_{III}$ (lighter: larger $u_A$)"))
    if b_ii is not None:
        for k in range(2):
            ax.plot(b_ii[k, :, 0], b_ii[k, :, 1], color="k", lw=1.2, ls="--", zorder=4,
                    label=r"defender's $\mathcal{B}_{II}^D$" if k == 0 else None)
    if arrows and any_r3:
        _contraction_arrows(ax, [m.labels == RegionLabel.R_III for _, _, m in maps], m0)
    mark_players(ax, game.attacker.position, game.defender.position, game.target)
    ax.set_aspect("equal")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_xlabel(X_LABEL)
    ax.set_ylabel(Y_LABEL)
    ax.set_title(title if title is not None else r"$\mathcal{R}_{III}$ contracts as $u_A$ decreases")
    place_legend(ax, handles)
    return ax


def bounding_part(game: "Game", curve: np.ndarray, label: int, eps: float) -> np.ndarray:
    """The part of a polyline ``curve`` (shape ``(n, 2)``, NaN gaps allowed) on the boundary
    of the region ``label``: the points where exactly one of the two points ``eps`` off
    the curve along its normal has that label (classified exactly); NaN elsewhere."""
    c = np.asarray(curve, dtype=float)
    out = np.full(c.shape, np.nan)
    if c.shape[0] < 3:
        return out
    t = np.gradient(c, axis=0)
    n = np.stack([-t[:, 1], t[:, 0]], axis=1)
    norm = np.hypot(n[:, 0], n[:, 1])
    ok = np.isfinite(norm) & (norm > 0) & np.all(np.isfinite(c), axis=1)
    if not ok.any():
        return out
    n = n[ok] / norm[ok, None]
    a = game.classify(c[ok] + eps * n) == label
    b = game.classify(c[ok] - eps * n) == label
    on = a != b
    sel = np.nonzero(ok)[0][on]
    out[sel] = c[sel]
    return out


def _contraction_arrows(ax, masks: list, m: RegionMap) -> None:
    """For each part of the R_III mask with the most parts: arrows from its two cells
    farthest from where it ends up (the centroid of the last mask inside it, or its own
    centroid where that part vanishes) toward that point."""
    counted = [components(mk) for mk in masks]
    first = int(np.argmax([c[1] for c in counted]))
    lab, n = counted[first]
    masks = masks[first:]
    X, Y = np.meshgrid(m.x, m.y)
    for k in range(1, n + 1):
        part = lab == k
        end = None
        for later in masks[:0:-1]:
            inside = later & part
            if inside.any():
                end = np.array([X[inside].mean(), Y[inside].mean()])
                break
        if end is None:
            end = np.array([X[part].mean(), Y[part].mean()])
        px, py = X[part], Y[part]
        dist = np.hypot(px - end[0], py - end[1])
        order = np.argsort(dist)[::-1]
        picks = [int(order[0])]
        far = np.hypot(px - px[order[0]], py - py[order[0]])
        # the second arrow from the far cell on the other side
        cand = [j for j in order[: max(2, order.size // 5)] if far[j] > 0.5 * dist[order[0]]]
        if cand:
            picks.append(int(cand[0]))
        for j in picks:
            start = np.array([px[j], py[j]])
            if np.hypot(*(end - start)) > 0:
                draw_arrow(ax, start, start + 0.7 * (end - start), "0.15", lw=1.3, zorder=6)


#: Sheet colours of the reaching-time surfaces: t_i0 (outside the MRR), t_i1, t_i2, t_i3.
SHEET_COLORS = ("0.7", "tab:orange", "tab:purple", "tab:cyan")


def _name_sheets(ax, candidates: list, labels: list) -> None:
    """Writes each label on its sheet, at a candidate point (rows of ``(x, y, z)``) near the
    sheet's middle whose projection in the view is clear of the labels placed before, the
    smaller sheets first (they have the fewest places)."""
    from mpl_toolkits.mplot3d import proj3d

    proj = ax.get_proj()
    screen = []
    for cand in candidates:
        u, v, _ = proj3d.proj_transform(cand[:, 0], cand[:, 1], cand[:, 2], proj)
        screen.append(np.stack([u, v], axis=1))
    every = np.vstack(screen)
    clear = 0.12 * float(np.max(np.ptp(every, axis=0)))  # a gap that keeps two names apart
    done: list = []
    for k in sorted(range(len(labels)), key=lambda i: len(candidates[i])):
        pts = screen[k]
        # the point nearest the sheet's middle in the view among those clear of the names
        # placed before (the farthest one when none is clear)
        to_middle = np.linalg.norm(pts - np.median(pts, axis=0), axis=1)
        if done:
            gap = np.min(np.linalg.norm(pts[:, None, :] - np.asarray(done)[None, :, :], axis=2), axis=1)
            i = int(np.argmin(np.where(gap >= clear, to_middle, np.inf))) if np.any(gap >= clear) \
                else int(np.argmax(gap))
        else:
            i = int(np.argmin(to_middle))
        done.append(pts[i])
        x, y, z = candidates[k][i]
        ax.text(x, y, z, labels[k], color="k", fontsize=9, zorder=10)


def _clip_below(poly: np.ndarray, top: float) -> np.ndarray:
    """The part of the planar-edged polygon ``poly`` (rows x, y, z) with ``z <= top``
    (Sutherland-Hodgman against one plane): each edge that crosses the level is cut where
    it meets it, by linear interpolation."""
    out = []
    n = len(poly)
    for k in range(n):
        a, b = poly[k], poly[(k + 1) % n]
        ina, inb = a[2] <= top, b[2] <= top
        if ina:
            out.append(a)
        if ina != inb:
            w = (top - a[2]) / (b[2] - a[2])
            q = a + w * (b - a)
            q[2] = top
            out.append(q)
    return np.array(out)


def _finite_surface(ax, X: np.ndarray, Y: np.ndarray, Z: np.ndarray, color: Any, alpha: float,
                    top: Optional[float] = None) -> None:
    """The surface ``Z(X, Y)`` of a 3-D Axes from its grid cells whose four corners are
    finite only (a sheet of reaching times is NaN where it does not exist): no NaN vertex
    reaches matplotlib's projection, where the floating-point flags it raises depend on the
    BLAS and the CPU. With ``top``, the surface is cut at the level ``z = top``: a cell
    that crosses it is clipped along the level (so the edge there follows the level curve,
    not the grid), a cell above it left out."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    P = np.stack([X, Y, Z], axis=-1)
    quads = np.stack([P[:-1, :-1], P[:-1, 1:], P[1:, 1:], P[1:, :-1]], axis=2)
    quads = quads[np.all(np.isfinite(quads), axis=(2, 3))]
    if top is None:
        verts: Any = quads
    else:
        z = quads[:, :, 2]
        below = np.all(z <= top, axis=1)
        cross = ~below & np.any(z <= top, axis=1)
        # every polygon with 5 vertices (a cell cut by a plane has 3 to 5; the last one
        # repeated): one array, no ragged list for matplotlib's limits to pad
        whole = quads[below]
        cut = [_clip_below(q, top) for q in quads[cross]]
        cut = [np.concatenate([v, np.repeat(v[-1:], 5 - len(v), axis=0)]) for v in cut if len(v) >= 3]
        verts = np.concatenate([np.concatenate([whole, whole[:, -1:]], axis=1),
                                np.array(cut).reshape(-1, 5, 3)])
    if not len(verts):
        return
    from matplotlib.colors import to_rgba

    faces = np.tile(to_rgba(color, alpha), (len(verts), 1))
    try:
        coll = Poly3DCollection(verts, facecolors=faces, edgecolors=faces, linewidths=0, shade=True)
    except TypeError:  # pragma: no cover - matplotlib before 3.7 shades no collection
        coll = Poly3DCollection(verts, facecolors=faces, edgecolors=faces, linewidths=0)
    ax.add_collection3d(coll)


def reaching_time_surfaces(game: "Game", extent=(-1.0, 1.0, -1.0, 1.0), n: int = 121, ax=None,
                           t_max: Optional[float] = None, *, player: str = "defender",
                           n_isochrones: int = 5, title: Optional[str] = None):
    """One player's reaching-time surfaces over ``extent`` (paper Fig. "reaching-time").

    Every root is a sheet, in its own colour with its name: ``t_i0`` outside the MRR, and
    inside it ``t_i1 < t_i2 < t_i3`` (the MRR shows as the folded part of the surface).
    Black circles are the isochrones at ``n_isochrones`` times, drawn on the surfaces at
    their height and projected onto the x-y plane (grey) with the MRR boundary.

    Parameters
    ----------
    game : Game
    extent : (xmin, xmax, ymin, ymax)
    n : int
        Grid points per side.
    ax : 3-D Axes, optional
    t_max : float, optional
        Cut the surfaces at this time (along the level curve, not the grid).
    player : ``"defender"`` or ``"attacker"``
    n_isochrones : int
    title : str, optional

    Returns the 3-D Axes.
    """
    plt = require_pyplot()
    from matplotlib.patches import Patch

    if player not in ("attacker", "defender"):
        raise ValueError(f"player must be 'attacker' or 'defender', got {player!r}")
    if ax is None:
        fig = plt.figure(figsize=(8.0, 6.5))
        ax = fig.add_subplot(projection="3d")
    p = game.attacker if player == "attacker" else game.defender
    sub = "A" if player == "attacker" else "D"
    xs = np.linspace(extent[0], extent[1], n)
    ys = np.linspace(extent[2], extent[3], n)
    X, Y = np.meshgrid(xs, ys)
    rt = reaching_times(p, game.damping, np.stack([X, Y], axis=-1))
    three = rt.count == 3
    sheets = [np.where(~three, rt.times[..., 0], np.nan), np.where(three, rt.times[..., 0], np.nan),
              np.where(three, rt.times[..., 1], np.nan), np.where(three, rt.times[..., 2], np.nan)]
    handles = []
    zmax = 0.0
    placed: list = []
    labels: list = []
    for j, Z in enumerate(sheets):
        if np.all(np.isnan(Z)):
            continue
        if t_max is not None and not np.nanmin(Z) <= t_max:
            continue  # the whole sheet above the cut
        zmax = max(zmax, float(np.nanmax(Z)) if t_max is None else min(float(np.nanmax(Z)), t_max))
        _finite_surface(ax, X, Y, Z, SHEET_COLORS[j], 0.45 if j == 0 else 0.7, top=t_max)
        name = rf"$t_{{{sub}{j}}}$" + (" (outside the MRR)" if j == 0 else " (inside the MRR)")
        handles.append(Patch(color=SHEET_COLORS[j], label=name))
        # name the sheet on itself, clear of the other names in the view (sheets meet at
        # the cusp, where names at their medians overlapped)
        ok = np.nonzero(np.isfinite(Z) & ((Z <= t_max) if t_max is not None else True))
        pick = np.unique(np.linspace(0, len(ok[0]) - 1, min(400, len(ok[0]))).round().astype(int))
        cand = np.stack([X[ok][pick], Y[ok][pick], Z[ok][pick]], axis=1)
        placed.append(cand)
        labels.append(rf"$t_{{{sub}{j}}}$")
    _name_sheets(ax, placed, labels)
    th = np.linspace(0.0, 2 * np.pi, 721)
    times = zmax * np.arange(1, n_isochrones + 1) / (n_isochrones + 1) if zmax > 0 else np.zeros(0)
    if times.size:
        c, rad = isochrone(p, game.damping, times)
        for k, (ci, ri, t) in enumerate(zip(c, rad, times)):
            cx, cy = ci[0] + ri * np.cos(th), ci[1] + ri * np.sin(th)
            out = (cx < extent[0]) | (cx > extent[1]) | (cy < extent[2]) | (cy > extent[3])
            cx, cy = np.where(out, np.nan, cx), np.where(out, np.nan, cy)
            ax.plot(cx, cy, np.full_like(cx, t), color="k", lw=1.0,
                    label=rf"isochrones $\mathcal{{I}}_{sub}(t)$, $t$ = {times[0]:.2g} … {times[-1]:.2g} {TIME_UNIT}"
                    if k == 0 else None)
            ax.plot(cx, cy, np.zeros_like(cx), color="0.45", lw=0.8,
                    label="projection on the $x$-$y$ plane" if k == 0 else None)
    if p.speed > 0:
        b = mrr_boundary(p, game.damping, 400)
        for k in range(2):
            for pts, ls in ((b.b_i[k], "-"), (b.b_ii[k], "--")):
                inside = ((pts[:, 0] >= extent[0]) & (pts[:, 0] <= extent[1]) & (pts[:, 1] >= extent[2])
                          & (pts[:, 1] <= extent[3]))
                q = np.where(inside[:, None], pts, np.nan)
                ax.plot(q[:, 0], q[:, 1], np.zeros(len(q)), color="tab:red", lw=1.0, ls=ls,
                        label=(r"MRR boundary $\mathcal{B}_I$ (solid), $\mathcal{B}_{II}$ (dashed), projected"
                               if k == 0 and ls == "-" else None))
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_zlim(0.0, zmax if zmax > 0 else 1.0)
    ax.set_xlabel(X_LABEL)
    ax.set_ylabel(Y_LABEL)
    ax.set_zlabel(f"reaching time [{TIME_UNIT}]")
    ax.set_title(title if title is not None else f"the {player}'s reaching times $t_{{{sub}j}}(\\mathbf{{x}})$")
    h, _ = ax.get_legend_handles_labels()
    ax.legend(handles=handles + h, loc="upper left", bbox_to_anchor=(1.05, 1.0), fontsize=7)
    return ax
