"""Paper-style figures (matplotlib, the optional ``[plot]`` extra, imported lazily).

* :func:`region_map`: the dominance regions over a raster, with the exact curves on top
  (isochrones, L, the MRR boundaries B_I / B_II), target, players and velocities.
* :func:`reaching_time_surfaces`: one player's reaching-time surfaces (3-D), every sheet
  named, with the isochrones on them and projected onto the x-y plane.
* :func:`r_iii_versus_accel`: R_III for several attacker thrust bounds (Fig. "changeR3").
* :func:`moving_terminal_point`: the paper's four-panel Fig. "example4".
* :func:`early_capture`: the paper's Fig. "example5" (capture before the terminal point).
* :func:`trajectories`: simulated paths; :func:`animate_simulation`: a GIF / MP4 of a
  simulated game.

Conventions (the paper's captions): target green dot, attacker triangle, defender circle,
terminal positions stars, ADR yellow, R_III pink, ADR inside an MRR orange; axis labels
with units, a title by default, legends that list only what is drawn and sit outside the
axes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Optional, Sequence

import numpy as np

from . import _core
from .reach import isochrone, mrr_boundary, reaching_times
from .regions import RegionLabel, RegionMap

if TYPE_CHECKING:  # pragma: no cover
    from .game import Game

__all__ = ["region_map", "reaching_time_surfaces", "r_iii_versus_accel", "trajectories", "moving_terminal_point",
           "early_capture", "adr_boundary", "animate_simulation", "components", "bounding_part", "default_isochrone_times", "COLORS"]

#: Fill colours of the figures (RGBA).
COLORS = {
    "R_I": (1.0, 0.9, 0.25, 1.0),  # ADR, safe part: yellow
    "R_II": (0.93, 0.75, 0.1, 1.0),  # ADR, defender may capture earlier: darker yellow
    "R_III": (1.0, 0.6, 0.75, 1.0),  # pink
    "MRR": (0.82, 0.84, 0.9, 1.0),  # shaded
    "overlap": (1.0, 0.55, 0.1, 1.0),  # ADR inside an MRR: orange
}

#: Fill of the MRRs outside the ADR and R_III.
MRR_FILL = COLORS["MRR"]


def require_pyplot():
    """``matplotlib.pyplot``, on the Agg backend where no display is set; an ImportError
    that names the ``plot`` extra where matplotlib is missing. The one way the package's
    modules get pyplot."""
    try:
        import matplotlib

        if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
            import os

            if not os.environ.get("DISPLAY") and os.name != "nt":
                matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover
        raise ImportError("figures need matplotlib: pip install 'dampedra[plot]'") from exc
    return plt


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


#: Axis labels (the paper's time unit is the second; lengths are in the game's unit).
X_LABEL, Y_LABEL = "$x$ [length]", "$y$ [length]"
TIME_UNIT = "s"
AREA_UNIT = "length$^2$"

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


def _arrow(ax, start, end, color, lw: float = 1.2, zorder: int = 5):
    """An arrow from ``start`` to ``end`` in data coordinates, clipped to the axes."""
    from matplotlib.patches import FancyArrowPatch

    a = FancyArrowPatch(tuple(start), tuple(end), arrowstyle="->", mutation_scale=10, color=color, lw=lw,
                        clip_on=True, zorder=zorder)
    ax.add_patch(a)
    return a


def mark_players(ax, attacker, defender, target, *, label: bool = True, ms: float = 8.0, alpha: float = 1.0) -> None:
    """The paper's markers: target green dot, attacker triangle, defender circle."""
    ax.plot(*target, "o", color="tab:green", ms=ms, ls="", zorder=7, label="target" if label else None)
    if attacker is not None:
        ax.plot(*attacker, "^", color="tab:red", ms=ms, ls="", zorder=7, alpha=alpha,
                label="attacker" if label else None)
    if defender is not None:
        ax.plot(*defender, "o", color="tab:blue", ms=ms - 1, ls="", zorder=7, alpha=alpha,
                label="defender" if label else None)


def _in_view(ax, h) -> bool:
    """Whether a legend handle's artist shows inside the axes' view: a line with a data
    point in the limits (proxies and other artists count as shown)."""
    from matplotlib.lines import Line2D

    if not isinstance(h, Line2D) or h.axes is not ax:
        return True
    x, y = (np.asarray(v, dtype=float).ravel() for v in h.get_data())
    if x.size == 0:
        return False
    (x0, x1), (y0, y1) = sorted(ax.get_xlim()), sorted(ax.get_ylim())  # type: ignore[union-attr]
    return bool(np.any((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1)))


def place_legend(ax, extra: Sequence[Any] = (), *, outside: bool = True, fontsize: float = 7.0):
    """A legend of the labelled artists of ``ax`` that show in the view (only what is
    drawn) and ``extra`` proxies, placed outside the axes so that it covers no data: to the
    right, or below when an inset occupies the right."""
    handles, labels = ax.get_legend_handles_labels()
    seen: set = set()
    hs = []
    for h in list(extra) + handles:
        lab = h.get_label()
        if lab in seen or not lab or lab.startswith("_") or not _in_view(ax, h):
            continue
        seen.add(lab)
        hs.append(h)
    if not hs:
        return None
    if outside and ax.child_axes:
        # an inset sits beside the axes (the R_III magnifier, at the lower right): the
        # legend hangs below the axes instead, in two columns, clear of it and its title
        return ax.legend(handles=hs, loc="upper center", bbox_to_anchor=(0.5, -0.14), borderaxespad=0.0,
                         fontsize=fontsize, framealpha=0.9, ncol=2)
    if outside:
        return ax.legend(handles=hs, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
                         fontsize=fontsize, framealpha=0.9)
    return ax.legend(handles=hs, loc="best", fontsize=fontsize, framealpha=0.9)


def _figure_legend(fig, axes: Sequence[Any], extra: Sequence[Any] = (), ncol: int = 4):
    """One legend below all panels (call after ``tight_layout``): the union of their
    labelled artists (each drawn in at
    least one panel) and ``extra`` proxies."""
    seen: set = set()
    hs = []
    pool = list(extra)
    for ax in axes:
        pool += [h for h in ax.get_legend_handles_labels()[0] if _in_view(ax, h)]
    for h in pool:
        lab = h.get_label()
        if lab in seen or not lab or lab.startswith("_"):
            continue
        seen.add(lab)
        hs.append(h)
    if hs:
        # hangs below the panels (saved with bbox_inches="tight"), so it covers no data
        return fig.legend(handles=hs, loc="upper center", ncol=ncol, fontsize=8, framealpha=0.9,
                          bbox_to_anchor=(0.5, 0.0))
    return None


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
            _arrow(ax, p.position, np.asarray(p.position) + scale * v, color)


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


def _state_game(result, i: int) -> "Game":
    """The game state of a simulation at step ``i``."""
    from .game import Game, Player

    g = result.game
    return Game(Player(tuple(result.attacker_positions[i]), tuple(result.attacker_velocities[i]), g.attacker.max_accel),
                Player(tuple(result.defender_positions[i]), tuple(result.defender_velocities[i]), g.defender.max_accel),
                g.damping, g.target)


def step_index_at(result, t: float) -> int:
    """The recorded step nearest to time ``t`` (not the final event)."""
    ts = result.times[:-1] if result.times.size > 1 else result.times
    return int(np.argmin(np.abs(ts - t)))


def resolved_terminal_point(result, i: int, include_r_iii: bool = True) -> np.ndarray:
    """The re-solved terminal point at step ``i``: the one the simulation recorded where it
    did, else solved again from the recorded state."""
    tp = getattr(result, "terminal_points", None)
    if tp is not None and i < len(tp) and np.all(np.isfinite(tp[i])):
        return np.asarray(tp[i], dtype=float)
    return np.asarray(_state_game(result, i).solve(include_r_iii=include_r_iii).terminal_point, dtype=float)


def _square_extent(points: np.ndarray, margin: float = 0.25, min_side: float = 0.05) -> tuple:
    lo, hi = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    side = max(float(np.max(hi - lo)), min_side) * (1.0 + 2.0 * margin)
    c = 0.5 * (lo + hi)
    return (float(c[0] - side / 2), float(c[0] + side / 2), float(c[1] - side / 2), float(c[1] + side / 2))


def _greys(n: int) -> list:
    """``n`` shades from light grey to black."""
    return [str(v) for v in np.linspace(0.75, 0.0, n)] if n > 1 else ["0.0"]


#: Region-map cells per side of the filled panels of the simulation figures
#: (:func:`moving_terminal_point`, :func:`early_capture`) at the least: finer than one
#: pixel of a panel at the figures' 110 dpi, so no fill shows its cells.
FILL_RESOLUTION = 720


def _fill_resolution(resolution: Any) -> tuple[int, int]:
    """The fills' cells per side: ``resolution`` (checked as a region map's), at least
    :data:`FILL_RESOLUTION` on each axis."""
    from .regions import check_resolution

    nx, ny = check_resolution(resolution)
    return max(nx, FILL_RESOLUTION), max(ny, FILL_RESOLUTION)


def _boundary_family(ax, result, t0: float, t1: float, extent, n: int, resolution: int) -> list[float]:
    """ADR boundaries of the re-solved states at ``n`` times from ``t0`` to ``t1``, grey to
    black; returns the times drawn (those of the recorded steps)."""
    idx = sorted({step_index_at(result, t) for t in np.linspace(t0, t1, n)})
    drawn = []
    for i, col in zip(idx, _greys(len(idx))):
        t = float(result.times[i])
        if adr_boundary(ax, _state_game(result, i), extent, resolution, color=col, lw=1.0,
                        gid=f"adr_boundary t={t:.6f}") is not None:
            drawn.append(t)
    return drawn


def _paths(ax, result, i: int, label: bool = True) -> None:
    xa, xd = result.attacker_positions[: i + 1], result.defender_positions[: i + 1]
    ax.plot(xa[:, 0], xa[:, 1], color="tab:red", lw=1.5, zorder=5, label="attacker's path" if label else None)
    ax.plot(xd[:, 0], xd[:, 1], color="tab:blue", lw=1.5, zorder=5, label="defender's path" if label else None)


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
        extent = _square_extent(pts, 0.12)
    fig, axes = plt.subplots(2, 2, figsize=(12.5, 12.0))
    ax = list(axes.flat)
    g0 = _state_game(result, 0)
    fill = _fill_resolution(resolution)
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
        gi = _state_game(result, i)
        mi = gi.region_map(tuple(extent), fill, progress=False)
        region_map(mi, panel, legend=False, inset=False, isochrone_times=[], show_l=False, velocities=False,
                   title=f"({'cd'[k]}) $t = {t_now:.4g}$ {TIME_UNIT}: the optimal point moves")
        _boundary_family(panel, result, t_prev, t_now, extent, n_boundaries, resolution)
        _paths(panel, result, i)
        panel.plot(*tps[k], "*", color="0.55", ms=13, mec="k", mew=0.5, zorder=8, label="previous optimal point")
        panel.plot(*tps[k + 1], "*", color="tab:green", ms=13, mec="k", mew=0.5, zorder=8, label="optimal point")
        panel.set_xlim(extent[0], extent[1])
        panel.set_ylim(extent[2], extent[3])
    extra.append(Line2D([0], [0], color="0.6", lw=1.0, label="ADR boundary at earlier times (grey to black)"))
    fig.suptitle(title if title is not None else
                 "both players re-solve every step: the optimal terminal point moves")
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 0.97))
    _figure_legend(fig, ax, [*region_handles(m0), *extra], ncol=4)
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
        extent = _square_extent(allpts, 0.08)
    if detail_extent is None:
        detail_extent = _square_extent(np.concatenate([result.attacker_positions, result.defender_positions]), 0.15)
    fig, axes = plt.subplots(1, 2, figsize=(13.0, 6.5))
    t_end = float(result.times[-1])
    shown: list = []
    fill = _fill_resolution(resolution)
    for k, (ax, ext) in enumerate(zip(axes, (extent, detail_extent))):
        m = g.region_map(tuple(ext), fill, progress=False)
        shown += region_handles(m)
        region_map(m, ax, legend=False, inset=False, isochrone_times=[], show_l=False, show_mrr=False,
                   velocities=False, title=("(a) trajectories" if k == 0 else "(b) detail around the capture"))
        _boundary_family(ax, result, 0.0, float(result.times[max(0, result.times.size - 2)]), ext, n_boundaries,
                         resolution)
        _paths(ax, result, result.times.size - 1)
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
    _figure_legend(fig, list(axes), [*shown, *extra], ncol=4)
    return fig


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

    from .game import Game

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
                _arrow(ax, start, start + 0.7 * (end - start), "0.15", lw=1.3, zorder=6)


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


def trajectories(result, ax=None, *, show_terminal: bool = True, every: int = 0, title: Optional[str] = None,
                 include_r_iii: bool = True, legend: bool = True):
    """Both players' simulated paths (attacker red, defender blue), the target (green
    dot), the initial positions (attacker triangle, defender circle) and the terminal
    positions (stars); with ``every > 0`` also the re-solved optimal terminal point every
    ``every`` steps (the paper's moving-terminal-point figure). Returns the Axes."""
    plt = require_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(8.4, 6.0))
    xa, xd = result.attacker_positions, result.defender_positions
    ax.plot(xa[:, 0], xa[:, 1], color="tab:red", lw=1.5, label="attacker's path")
    ax.plot(xd[:, 0], xd[:, 1], color="tab:blue", lw=1.5, label="defender's path")
    g = result.game
    mark_players(ax, xa[0], xd[0], g.target if g is not None else (0.0, 0.0))
    if show_terminal:
        ax.plot(*xa[-1], "*", color="tab:red", ms=12, mec="k", mew=0.5, zorder=8, label="attacker's terminal position")
        ax.plot(*xd[-1], "*", color="tab:blue", ms=12, mec="k", mew=0.5, zorder=8, label="defender's terminal position")
    if g is not None and every > 0:
        found = [resolved_terminal_point(result, i, include_r_iii) for i in range(0, len(result.times) - 1, every)]
        pts = np.array(found)
        ax.plot(pts[:, 0], pts[:, 1], ".", color="tab:green", ms=4, label="optimal terminal point (re-solved)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(X_LABEL)
    ax.set_ylabel(Y_LABEL)
    if legend:
        place_legend(ax)
    ax.set_title(title or f"{result.ending.replace('_', ' ')} at $t = {result.end_time:.3f}$ {TIME_UNIT}, "
                          f"final distance {result.final_distance:.3f}")
    return ax


def animation_target(path: Any, fps: Any) -> tuple[str, str]:
    """Checks an animation's output path (``.gif``, or ``.mp4`` with ffmpeg on the PATH,
    in a writable folder) and ``fps``; returns the path and its extension."""
    import os
    import shutil

    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower()
    if ext not in (".gif", ".mp4"):
        raise ValueError(f"path must end in .gif or .mp4, got {path!r}")
    if ext == ".mp4" and shutil.which("ffmpeg") is None:
        raise ValueError("writing .mp4 needs ffmpeg on the PATH; write a .gif instead")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder) or not os.access(folder, os.W_OK):
        raise ValueError(f"cannot write into {folder!r}")
    if isinstance(fps, bool) or not isinstance(fps, (int, np.integer)) or fps < 1:
        raise ValueError(f"fps must be a positive integer, got {fps!r}")
    return path, ext


def frame_count(span: float, fps: int, duration: Optional[float], max_frames: int) -> int:
    """Frames of an animation: ``fps`` times ``duration`` (default: the game's own span,
    slowed to at least 2 s and at most 10 s of video), between 2 and ``max_frames``."""
    if duration is not None:
        if isinstance(duration, bool) or not isinstance(duration, (int, float, np.integer, np.floating)) or not (
                np.isfinite(duration) and duration > 0):
            raise ValueError(f"duration must be a positive number of seconds, got {duration!r}")
    if isinstance(max_frames, bool) or not isinstance(max_frames, (int, np.integer)) or max_frames < 2:
        raise ValueError(f"max_frames must be an integer >= 2, got {max_frames!r}")
    seconds = float(duration) if duration is not None else min(max(span, 2.0), 10.0)
    return int(max(2, min(fps * seconds, max_frames)))


def write_animation(fig, draw: Any, n_frames: int, path: str, ext: str, fps: int, dpi: float = 80.0) -> str:
    """Renders ``draw(frame)`` for every frame, one canvas draw each, and writes the
    animation (Pillow for GIF, ffmpeg for MP4); closes the figure. Ctrl-C stops it."""
    plt = require_pyplot()
    from matplotlib import animation

    writer = animation.PillowWriter(fps=fps) if ext == ".gif" else animation.FFMpegWriter(fps=fps)
    try:
        with writer.saving(fig, path, dpi):
            for f in range(n_frames):
                draw(f)
                writer.grab_frame()
    finally:
        plt.close(fig)
    return path


#: Font size (points) of an animation's legend: at the default 80 dpi its text is 9 px
#: high, at reproduce's 100 dpi 11 px.
ANIMATION_LEGEND_FONTSIZE = 8.0


def animate_simulation(result, path: Any, fps: int = 30, duration: Optional[float] = None, *,
                       max_frames: int = 120, resolution: int = 64, include_r_iii: bool = True,
                       extent: Optional[Sequence[float]] = None, dpi: float = 80.0) -> str:
    """Writes an animation of a simulated game: both players (attacker triangle, defender
    circle) and their paths so far, the target (green dot), the current ADR (yellow,
    black boundary), each player's isochrone from the current state at the re-solved
    terminal time (they meet at the current terminal point) and that terminal point
    (green star).

    Parameters
    ----------
    result : SimulationResult
    path : str or path-like
        ``.gif`` (Pillow) or ``.mp4`` (needs ffmpeg on the PATH).
    fps : int
        Frames per second of the video.
    duration : float, optional
        Seconds of video (default: the game's span, at most 10 s).
    max_frames : int
        At most this many frames (evenly spaced over the game).
    resolution : int
        Cells per side of each frame's region map.
    include_r_iii : bool
        Re-solve with R_III where the simulation did not record its terminal points.
    extent : (xmin, xmax, ymin, ymax), optional
        The view (default: the paths, the terminal points and the target).
    dpi : float
        Pixels per inch of the frames (the figure is 8.4 x 5.6 inches).

    Returns
    -------
    str : the path written.
    """
    if result.game is None:
        raise ValueError("result has no game: simulate it with dampedra.simulate")
    path, kind = animation_target(path, fps)
    if isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer)) or resolution < 8:
        raise ValueError(f"resolution must be an integer >= 8, got {resolution!r}")
    plt = require_pyplot()
    T = result.times
    n_frames = frame_count(float(T[-1] - T[0]), fps, duration, max_frames)
    steps = np.unique(np.linspace(0, T.size - 1, n_frames).round().astype(int))
    n_frames = int(steps.size)
    g = result.game
    XA, XD = result.attacker_positions, result.defender_positions
    plans: list[tuple[Any, Optional[np.ndarray], Optional[float]]] = []
    for i in steps:
        gi = _state_game(result, min(int(i), T.size - 1))
        if i >= T.size - 1:
            plans.append((gi, None, None))
            continue
        tp = getattr(result, "terminal_points", None)
        tt = getattr(result, "terminal_times", None)
        if tp is not None and tt is not None and np.all(np.isfinite(tp[i])) and np.isfinite(tt[i]):
            plans.append((gi, np.asarray(tp[i]), float(tt[i])))
        else:
            s = gi.solve(include_r_iii=include_r_iii)
            plans.append((gi, np.asarray(s.terminal_point), float(s.terminal_time)))
    if extent is None:
        pts = [XA, XD, np.asarray(g.target)[None]] + [np.asarray(p[1])[None] for p in plans if p[1] is not None]
        extent = _square_extent(np.concatenate(pts), 0.1)
    ext = tuple(float(v) for v in extent)
    fig, ax = plt.subplots(figsize=(8.4, 5.6))
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    ax.set_aspect("equal")
    ax.set_xlabel(X_LABEL)
    ax.set_ylabel(Y_LABEL)
    img = ax.imshow(np.ones((resolution, resolution, 4)), origin="lower", extent=ext, interpolation="nearest",
                    aspect="equal", zorder=0)
    mark_players(ax, None, None, g.target)
    ta = ax.plot([], [], "-", color="tab:red", lw=1.2, label="attacker's path")[0]
    td = ax.plot([], [], "-", color="tab:blue", lw=1.2, label="defender's path")[0]
    pa = ax.plot([], [], "^", color="tab:red", ms=8, ls="", zorder=7, label="attacker")[0]
    pd = ax.plot([], [], "o", color="tab:blue", ms=7, ls="", zorder=7, label="defender")[0]
    ia = ax.plot([], [], "-", color="tab:red", lw=0.8, alpha=0.8,
                 label=r"$\mathcal{I}_A$ at the terminal time")[0]
    idf = ax.plot([], [], "-", color="tab:blue", lw=0.8, alpha=0.8,
                  label=r"$\mathcal{I}_D$ at the terminal time")[0]
    star = ax.plot([], [], "*", color="tab:green", ms=13, mec="k", mew=0.5, ls="", zorder=8,
                   label="current terminal point")[0]
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    # every artist is listed (they fill in frame by frame); the legend sits in the
    # figure's right margin, beside the axes
    target_mark = [ln for ln in ax.get_lines() if ln.get_label() == "target"]
    ax.legend(handles=[*target_mark, pa, pd, ta, td, ia, idf, star, Patch(color=COLORS["R_I"], label="current ADR"),
                       Line2D([0], [0], color="k", lw=1.0, label="current ADR boundary")],
              loc="upper left", bbox_to_anchor=(1.03, 1.0), borderaxespad=0.0, fontsize=ANIMATION_LEGEND_FONTSIZE,
              framealpha=0.9)
    fig.subplots_adjust(left=0.1, right=0.6, bottom=0.1, top=0.92)
    title = ax.set_title("")
    th = np.linspace(0.0, 2 * np.pi, 361)
    state: dict = {"cs": None}

    # the ADR again at full resolution over its own box, so a small ADR is not a few cells
    zoom = ax.imshow(np.zeros((2, 2, 4)), origin="lower", extent=ext, interpolation="nearest", aspect="equal",
                     zorder=1)

    def draw(f: int):
        i = int(steps[f])
        gi, tp, tt = plans[f]
        lab = gi.region_map(ext, resolution, progress=False, masks=False).labels
        adr = (lab == RegionLabel.R_I) | (lab == RegionLabel.R_II)
        rgba = np.ones(lab.shape + (4,))
        rgba[adr] = COLORS["R_I"]
        img.set_data(rgba)
        if state["cs"] is not None:
            state["cs"].remove()
            state["cs"] = None
        zoom.set_data(np.zeros((2, 2, 4)))
        if adr.any() and not adr.all():
            rows, cols = np.nonzero(adr)
            cw, ch = (ext[1] - ext[0]) / resolution, (ext[3] - ext[2]) / resolution
            box = (max(ext[0], ext[0] + (cols.min() - 2) * cw), min(ext[1], ext[0] + (cols.max() + 3) * cw),
                   max(ext[2], ext[2] + (rows.min() - 2) * ch), min(ext[3], ext[2] + (rows.max() + 3) * ch))
            fine = gi.region_map(box, resolution, progress=False, masks=False).labels
            adr_f = (fine == RegionLabel.R_I) | (fine == RegionLabel.R_II)
            z = np.zeros(fine.shape + (4,))
            z[adr_f] = COLORS["R_I"]
            z[~adr_f] = (1.0, 1.0, 1.0, 1.0)
            zoom.set_data(z)
            zoom.set_extent(box)
            fx = box[0] + (box[1] - box[0]) * (np.arange(resolution) + 0.5) / resolution
            fy = box[2] + (box[3] - box[2]) * (np.arange(resolution) + 0.5) / resolution
            if adr_f.any() and not adr_f.all():
                state["cs"] = ax.contour(fx, fy, adr_f.astype(float), levels=[0.5], colors=["k"], linewidths=1.0,
                                         zorder=4)
        ta.set_data(XA[: i + 1, 0], XA[: i + 1, 1])
        td.set_data(XD[: i + 1, 0], XD[: i + 1, 1])
        pa.set_data([XA[i, 0]], [XA[i, 1]])
        pd.set_data([XD[i, 0]], [XD[i, 1]])
        if tp is not None and tt is not None and tt > 0:
            for line, p in ((ia, gi.attacker), (idf, gi.defender)):
                c, r = isochrone(p, gi.damping, np.array([tt]))
                line.set_data(c[0, 0] + r[0] * np.cos(th), c[0, 1] + r[0] * np.sin(th))
            star.set_data([tp[0]], [tp[1]])
        else:
            for line in (ia, idf, star):
                line.set_data([], [])
        end = "" if i < T.size - 1 else f" ({result.ending.replace('_', ' ')})"
        title.set_text(f"$t = {T[i]:.3f}$ {TIME_UNIT}{end}")
        return [img, zoom, ta, td, pa, pd, ia, idf, star, title]

    return write_animation(fig, draw, n_frames, path, kind, fps, dpi)
