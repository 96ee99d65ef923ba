"""Region maps: the dominance regions over a raster with the exact curves on top
(isochrones, L, the MRR boundaries), and the ADR's boundary."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Optional, Sequence

import numpy as np

from ..reach import isochrone, mrr_boundary
from ..regions import RegionLabel, RegionMap

if TYPE_CHECKING:  # pragma: no cover
    from ..game import Game
from ._base import COLORS, MRR_FILL, TIME_UNIT, X_LABEL, Y_LABEL, draw_arrow, mark_players, place_legend, require_pyplot


def region_rgba(m: RegionMap) -> np.ndarray:
    """The RGBA image (``labels.shape + (4,)``, floats in [0, 1]) of a region map in the
    package's colours (:data:`COLORS`; the MRR shaded where the map has its masks)."""
    img = np.ones(m.labels.shape + (4,))
    adr = (m.labels == RegionLabel.R_I) | (m.labels == RegionLabel.R_II)
    mrr = np.zeros(m.labels.shape, dtype=bool)
    if m.in_mrr_attacker is not None and m.in_mrr_defender is not None:
        mrr = m.in_mrr_attacker | m.in_mrr_defender
    img[mrr] = MRR_FILL
    img[m.labels == RegionLabel.R_I] = COLORS["R_I"]
    img[m.labels == RegionLabel.R_II] = COLORS["R_II"]
    img[adr & mrr] = COLORS["overlap"]
    img[m.labels == RegionLabel.R_III] = COLORS["R_III"]
    return img

#: Legend names of the region labels (mathtext).
REGION_NAMES = {
    "R_I": r"$\mathcal{R}_{I}$ (ADR, safe)",
    "R_II": r"$\mathcal{R}_{II}$ (ADR, capture possible)",
    "R_III": r"$\mathcal{R}_{III}$",
    "MRR": r"MRR $\mathcal{M}_A \cup \mathcal{M}_D$",
    "overlap": "ADR inside an MRR",
}


def region_handles(m: RegionMap) -> list:
    """Legend patches for the region colours that the map actually shows."""
    from matplotlib.patches import Patch

    lab = m.labels
    adr = (lab == RegionLabel.R_I) | (lab == RegionLabel.R_II)
    mrr = np.zeros(lab.shape, dtype=bool)
    if m.in_mrr_attacker is not None and m.in_mrr_defender is not None:
        mrr = m.in_mrr_attacker | m.in_mrr_defender
    present = {
        "R_I": bool(np.any((lab == RegionLabel.R_I) & ~mrr)),
        "R_II": bool(np.any((lab == RegionLabel.R_II) & ~mrr)),
        "R_III": bool(np.any(lab == RegionLabel.R_III)),
        "MRR": bool(np.any(mrr & ~adr & (lab != RegionLabel.R_III))),
        "overlap": bool(np.any(adr & mrr)),
    }
    colors = dict(COLORS, MRR=MRR_FILL)
    return [Patch(color=colors[k], label=REGION_NAMES[k]) for k, v in present.items() if v]


def default_isochrone_times(game: "Game", n: int = 4) -> np.ndarray:
    """A few times up to ``T*``: ``T* k / n`` for ``k = 1 .. n`` (empty when ``T*`` is not
    finite)."""
    ts = game.first_internal_tangency()
    if not np.isfinite(ts) or ts <= 0 or n < 1:
        return np.zeros(0)
    return ts * np.arange(1, n + 1) / n


def _isochrones(ax, game: "Game", times: Sequence[float], label: bool = True) -> None:
    """Both players' isochrones at ``times``, light to dark with time (attacker reds,
    defender blues)."""
    plt = require_pyplot()
    times = [float(t) for t in times if np.isfinite(t) and t > 0]
    if not times:
        return
    th = np.linspace(0.0, 2 * np.pi, 721)
    span = ", ".join(f"{t:.3g}" for t in times) if len(times) <= 4 else f"{times[0]:.3g} … {times[-1]:.3g}"
    for p, cmap, sub in ((game.attacker, plt.cm.Reds, "A"), (game.defender, plt.cm.Blues, "D")):
        c, r = isochrone(p, game.damping, np.asarray(times, dtype=float))
        shades = cmap(np.linspace(0.45, 0.95, len(times)))
        for k, (ci, ri) in enumerate(zip(c, r)):
            lab = (rf"$\mathcal{{I}}_{sub}(t)$, $t$ = {span} {TIME_UNIT}" if label and k == len(times) - 1 else None)
            ax.plot(ci[0] + ri * np.cos(th), ci[1] + ri * np.sin(th), color=shades[k], lw=0.8, label=lab, zorder=3)


def _curves(ax, game: "Game", *, show_l: bool = True, show_mrr: bool = True, label: bool = True) -> None:
    """The exact curves: L (black) and both players' MRR boundaries (B_I solid, B_II dashed)."""
    if show_mrr:
        for p, color, sub in ((game.attacker, "tab:red", "A"), (game.defender, "tab:blue", "D")):
            if p.speed <= 0:
                continue
            b = mrr_boundary(p, game.damping, 400)
            for k in range(2):
                ax.plot(b.b_i[k, :, 0], b.b_i[k, :, 1], color=color, lw=1.1, zorder=4,
                        label=rf"$\mathcal{{B}}_{{I}}^{sub}$ (solid), $\mathcal{{B}}_{{II}}^{sub}$ (dashed)"
                        if label and k == 0 else None)
                ax.plot(b.b_ii[k, :, 0], b.b_ii[k, :, 1], color=color, lw=1.1, ls="--", zorder=4)
    if show_l:
        L = game.l_curve(600)
        for k in range(2):
            ax.plot(L.points[k, :, 0], L.points[k, :, 1], color="k", lw=1.2, zorder=4,
                    label=r"$\mathcal{L}$ (isochrone intersections)" if label and k == 0 else None)


def _velocities(ax, game: "Game", scale: float = 0.25) -> None:
    for p, color in ((game.attacker, "tab:red"), (game.defender, "tab:blue")):
        v = np.asarray(p.velocity)
        if np.hypot(*v) > 0:
            draw_arrow(ax, p.position, np.asarray(p.position) + scale * v, color)


def _r_iii_inset(ax, m: RegionMap, threshold: float = 0.01, resolution: int = 200):
    """An inset, outside the axes at the lower right, that magnifies R_III when it covers
    less than ``threshold`` of the view; None when it is empty or large enough."""
    r3 = m.labels == RegionLabel.R_III
    frac = float(np.mean(r3))
    if not (0.0 < frac < threshold):
        return None
    ys, xs = np.nonzero(r3)
    x, y = m.x, m.y
    cw = (m.extent[1] - m.extent[0]) / m.labels.shape[1]
    ch = (m.extent[3] - m.extent[2]) / m.labels.shape[0]
    x0, x1 = x[xs.min()] - cw, x[xs.max()] + cw
    y0, y1 = y[ys.min()] - ch, y[ys.max()] + ch
    side = 1.3 * max(x1 - x0, y1 - y0)
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    ext = (cx - side / 2, cx + side / 2, cy - side / 2, cy + side / 2)
    sub = m.game.region_map(ext, resolution, progress=False)
    ins = ax.inset_axes((1.05, 0.0, 0.42, 0.42))
    ins.imshow(region_rgba(sub), origin="lower", extent=ext, interpolation="nearest", aspect="equal")
    _curves(ins, m.game, label=False)
    ins.set_xlim(ext[0], ext[1])
    ins.set_ylim(ext[2], ext[3])
    ins.tick_params(labelsize=6)
    ins.locator_params(nbins=4)
    ins.set_xlabel(X_LABEL, fontsize=6)
    ins.set_ylabel(Y_LABEL, fontsize=6)
    ins.set_title(rf"$\mathcal{{R}}_{{III}}$ magnified ({100 * frac:.2g}% of the view)", fontsize=7)
    ax.indicate_inset_zoom(ins, edgecolor="0.2")
    return ins


def region_map(
    m: RegionMap,
    ax=None,
    *,
    isochrone_times: Optional[Sequence[float]] = None,
    n_isochrones: int = 4,
    show_l: bool = True,
    show_mrr: bool = True,
    legend: bool = True,
    title: Optional[str] = None,
    inset: bool = True,
    velocities: bool = True,
):
    """Draws a :class:`~dampedra.RegionMap` like the paper's region figures.

    ADR yellow (R_I light, R_II darker), R_III pink, MRR shaded, ADR inside an MRR orange;
    over the raster the exact curves: both players' MRR boundaries (B_I solid, B_II
    dashed), L (the isochrone intersections between the first external tangency and
    ``T*``), both players' isochrones at several times, the target (green dot), the
    attacker (triangle), the defender (circle) and their velocities (arrows, clipped to
    the axes).

    Parameters
    ----------
    m : RegionMap
    ax : matplotlib Axes, optional
        Drawn into a new figure when None.
    isochrone_times : sequence of float, optional
        Times of the isochrone families of both players (default:
        :func:`default_isochrone_times`, ``n_isochrones`` times up to ``T*``; pass ``[]``
        for none).
    n_isochrones : int
        Number of default isochrone times.
    show_l, show_mrr : bool
        Draw L and the MRR boundaries.
    legend : bool
        A legend outside the axes listing only what is drawn.
    title : str, optional
        Default: the regions and ``T*``; pass ``""`` for no title.
    inset : bool
        Magnify R_III in an inset (outside the axes) when it covers less than 1 % of the view.
    velocities : bool
        Draw the velocity arrows.

    Returns
    -------
    matplotlib Axes
    """
    plt = require_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(8.8, 6.0))
    g = m.game
    ax.imshow(region_rgba(m), origin="lower", extent=m.extent, interpolation="nearest", aspect="equal")
    times = [float(t) for t in (default_isochrone_times(g, n_isochrones) if isochrone_times is None
                                else isochrone_times)]
    _isochrones(ax, g, times)
    _curves(ax, g, show_l=show_l, show_mrr=show_mrr)
    mark_players(ax, g.attacker.position, g.defender.position, g.target)
    if velocities:
        _velocities(ax, g)
    ax.set_xlim(m.extent[0], m.extent[1])
    ax.set_ylim(m.extent[2], m.extent[3])
    ax.set_xlabel(X_LABEL)
    ax.set_ylabel(Y_LABEL)
    if title is None:
        title = rf"attacker's dominance regions, $T^* = {g.first_internal_tangency():.4g}$ {TIME_UNIT}"
    if title:
        ax.set_title(title)
    if inset:
        _r_iii_inset(ax, m)
    if legend:
        place_legend(ax, region_handles(m))
    return ax


def _adr_indicator(game: "Game", extent: Sequence[float], resolution: int) -> tuple:
    """Cell centres ``x``, ``y`` and the ADR indicator on a ``resolution`` grid over the
    ADR's box (its cells on a first grid over ``extent``, two cells of margin, clipped to
    ``extent``); the first grid itself where the ADR is absent or fills it."""
    ext = tuple(float(v) for v in extent)
    m = game.region_map(ext, resolution, progress=False, masks=False)
    adr = (m.labels == RegionLabel.R_I) | (m.labels == RegionLabel.R_II)
    if not adr.any() or adr.all():
        return m.x, m.y, adr
    rows, cols = np.nonzero(adr)
    cw, ch = (ext[1] - ext[0]) / adr.shape[1], (ext[3] - ext[2]) / adr.shape[0]
    box = (max(ext[0], ext[0] + (cols.min() - 2) * cw), min(ext[1], ext[0] + (cols.max() + 3) * cw),
           max(ext[2], ext[2] + (rows.min() - 2) * ch), min(ext[3], ext[2] + (rows.max() + 3) * ch))
    f = game.region_map(box, resolution, progress=False, masks=False)
    return f.x, f.y, (f.labels == RegionLabel.R_I) | (f.labels == RegionLabel.R_II)


def adr_boundary(ax, game: "Game", extent: Sequence[float], resolution: int = 200, *, color: Any = "k",
                 lw: float = 1.0, gid: Optional[str] = None):
    """Draws the boundary of the ADR (R_I u R_II) of ``game`` over ``extent``: the 0.5
    contour of the ADR indicator on a ``resolution`` grid over the ADR's own box (found on
    a first grid over ``extent``), so that a small ADR is drawn as finely as a large one.
    Returns the ContourSet, or None where the ADR fills the view or is absent."""
    x, y, adr = _adr_indicator(game, extent, resolution)
    if not adr.any() or adr.all():
        return None
    cs = ax.contour(x, y, adr.astype(float), levels=[0.5], colors=[color], linewidths=lw, zorder=4)
    if gid is not None:
        cs.set_gid(gid)
    return cs


def components(mask: np.ndarray, min_cells: int = 1) -> tuple[np.ndarray, int]:
    """Connected components (4-neighbour) of a boolean raster: ``(labels, count)`` with
    labels 1..count (0 outside), components smaller than ``min_cells`` dropped."""
    mask = np.asarray(mask, dtype=bool)
    try:
        from scipy import ndimage
    except ImportError:  # pragma: no cover - the flood fill below
        ndimage = None
    if ndimage is not None:
        lab, n = ndimage.label(mask)
        if min_cells > 1 and n:
            sizes = np.bincount(lab.ravel(), minlength=n + 1)
            keep = np.nonzero(sizes >= min_cells)[0]
            keep = keep[keep > 0]
            remap = np.zeros(n + 1, dtype=np.int32)
            remap[keep] = np.arange(1, keep.size + 1)
            lab, n = remap[lab], int(keep.size)
        return lab.astype(np.int32), int(n)
    return _flood_components(mask, min_cells)


def _flood_components(mask: np.ndarray, min_cells: int = 1) -> tuple[np.ndarray, int]:
    """:func:`components` by a flood fill (without scipy)."""
    lab = np.zeros(mask.shape, dtype=np.int32)
    count = 0
    ny, nx = mask.shape
    for start in zip(*np.nonzero(mask)):
        if lab[start]:
            continue
        count += 1
        lab[start] = count
        stack = [start]
        cells = [start]
        while stack:
            r, c = stack.pop()
            for rr, cc in ((r - 1, c), (r + 1, c), (r, c - 1), (r, c + 1)):
                if 0 <= rr < ny and 0 <= cc < nx and mask[rr, cc] and not lab[rr, cc]:
                    lab[rr, cc] = count
                    stack.append((rr, cc))
                    cells.append((rr, cc))
        if len(cells) < min_cells:
            rs, cs = zip(*cells)
            lab[list(rs), list(cs)] = 0
            count -= 1
    return lab, count
