"""Paper-style figures (matplotlib, the optional ``[plot]`` extra, imported lazily).

* :func:`region_map`: the dominance regions over a raster, with the exact curves on top
  (isochrones, L, the MRR boundaries B_I / B_II), target, players and velocities.
* :func:`reaching_time_surfaces`: the reaching-time surfaces of both players (3-D).
* :func:`r_iii_versus_accel`: R_III for several attacker thrust bounds.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Optional, Sequence

import numpy as np

from .reach import isochrone, mrr_boundary, reaching_times
from .regions import RegionLabel, RegionMap

if TYPE_CHECKING:  # pragma: no cover
    from .game import Game

__all__ = ["region_map", "reaching_time_surfaces", "r_iii_versus_accel", "trajectories", "COLORS"]

#: Fill colours of the figures (RGBA).
COLORS = {
    "R_I": (1.0, 0.9, 0.25, 1.0),  # ADR, safe part: yellow
    "R_II": (0.93, 0.75, 0.1, 1.0),  # ADR, defender may capture earlier: darker yellow
    "R_III": (1.0, 0.6, 0.75, 1.0),  # pink
    "MRR": (0.55, 0.6, 0.75, 0.35),  # shaded
    "overlap": (1.0, 0.55, 0.1, 1.0),  # ADR inside an MRR: orange
}


def _plt():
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


def _rgba(m: RegionMap) -> np.ndarray:
    img = np.ones(m.labels.shape + (4,))
    adr = (m.labels == RegionLabel.R_I) | (m.labels == RegionLabel.R_II)
    mrr = np.zeros(m.labels.shape, dtype=bool)
    if m.in_mrr_attacker is not None and m.in_mrr_defender is not None:
        mrr = m.in_mrr_attacker | m.in_mrr_defender
    img[mrr] = (0.82, 0.84, 0.9, 1.0)
    img[m.labels == RegionLabel.R_I] = COLORS["R_I"]
    img[m.labels == RegionLabel.R_II] = COLORS["R_II"]
    img[adr & mrr] = COLORS["overlap"]
    img[m.labels == RegionLabel.R_III] = COLORS["R_III"]
    return img


def region_map(
    m: RegionMap,
    ax=None,
    *,
    isochrone_times: Optional[Sequence[float]] = None,
    show_l: bool = True,
    show_mrr: bool = True,
    legend: bool = True,
    title: Optional[str] = None,
):
    """Draws a :class:`~dampedra.RegionMap` like the paper's region figures.

    ADR yellow (R_I light, R_II darker), R_III pink, MRR shaded, ADR inside an MRR orange;
    over the raster the exact curves: both players' MRR boundaries (B_I solid, B_II
    dashed), L (the isochrone intersections between the first external tangency and
    ``T*``), isochrones at ``isochrone_times`` (default: the first external tangency and
    ``T*``), the target, the players and their velocities.

    Returns the matplotlib Axes.
    """
    plt = _plt()
    from matplotlib.patches import Patch

    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 6.0))
    g = m.game
    ax.imshow(_rgba(m), origin="lower", extent=m.extent, interpolation="nearest", aspect="equal")
    te, ts = g.first_external_tangency(), g.first_internal_tangency()
    times = [te, ts] if isochrone_times is None else list(isochrone_times)
    th = np.linspace(0.0, 2 * np.pi, 721)
    for p, color, name in ((g.attacker, "tab:red", "A"), (g.defender, "tab:blue", "D")):
        c, r = isochrone(p, g.damping, np.asarray(times, dtype=float))
        for ci, ri in zip(c, r):
            ax.plot(ci[0] + ri * np.cos(th), ci[1] + ri * np.sin(th), color=color, lw=0.7, alpha=0.8)
        if show_mrr and p.speed > 0:
            b = mrr_boundary(p, g.damping, 400)
            for k in range(2):
                ax.plot(b.b_i[k, :, 0], b.b_i[k, :, 1], color=color, lw=1.1)
                ax.plot(b.b_ii[k, :, 0], b.b_ii[k, :, 1], color=color, lw=1.1, ls="--")
        ax.plot(*p.position, "o", color=color, ms=5, zorder=5)
        v = np.asarray(p.velocity)
        if np.hypot(*v) > 0:
            ax.annotate("", xy=tuple(np.asarray(p.position) + 0.25 * v), xytext=p.position,
                        arrowprops=dict(arrowstyle="->", color=color, lw=1.2), zorder=5)
        ax.annotate(name, p.position, textcoords="offset points", xytext=(5, 5), color=color)
    if show_l:
        L = g.l_curve(600)
        for k in range(2):
            ax.plot(L.points[k, :, 0], L.points[k, :, 1], color="k", lw=1.2)
    ax.plot(*g.target, "*", color="k", ms=11, zorder=6)
    ax.set_xlim(m.extent[0], m.extent[1])
    ax.set_ylim(m.extent[2], m.extent[3])
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    if title:
        ax.set_title(title)
    if legend:
        handles = [
            Patch(color=COLORS["R_I"], label="R_I (ADR, safe)"),
            Patch(color=COLORS["R_II"], label="R_II (ADR)"),
            Patch(color=COLORS["R_III"], label="R_III"),
            Patch(color=(0.82, 0.84, 0.9), label="MRR"),
            Patch(color=COLORS["overlap"], label="ADR in MRR"),
        ]
        ax.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.9)
    return ax


def reaching_time_surfaces(game: "Game", extent=(-1.0, 1.0, -1.0, 1.0), n: int = 121, ax=None, t_max: Optional[float] = None):
    """Both players' reaching-time surfaces over ``extent`` (paper Fig. "reaching-time"):
    every root, so the MRR shows as the folded part of the surface. Returns the 3-D Axes."""
    plt = _plt()
    if ax is None:
        fig = plt.figure(figsize=(7.5, 6.0))
        ax = fig.add_subplot(projection="3d")
    xs = np.linspace(extent[0], extent[1], n)
    ys = np.linspace(extent[2], extent[3], n)
    X, Y = np.meshgrid(xs, ys)
    pts = np.stack([X, Y], axis=-1)
    for p, cmap, name in ((game.attacker, "Reds", "attacker"), (game.defender, "Blues", "defender")):
        rt = reaching_times(p, game.damping, pts)
        for j in range(3):
            Z = rt.times[..., j]
            if t_max is not None:
                Z = np.where(Z <= t_max, Z, np.nan)
            if np.all(np.isnan(Z)):
                continue
            ax.plot_surface(X, Y, Z, cmap=cmap, alpha=0.55 if j == 0 else 0.8, linewidth=0, antialiased=False,
                            rstride=1, cstride=1, label=name if j == 0 else None)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("reaching time")
    return ax


def r_iii_versus_accel(
    game: "Game",
    accels: Sequence[float] = (0.6, 0.8, 1.0, 1.2),
    extent=(-1.0, 1.0, -1.0, 1.0),
    resolution: int = 300,
    ax=None,
):
    """R_III (and the ADR outline) for several attacker thrust bounds (paper Fig.
    "changeR3"): one contour per ``u_A``. Returns the Axes."""
    plt = _plt()
    from matplotlib.lines import Line2D

    from .game import Game

    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 6.0))
    colors = plt.cm.viridis(np.linspace(0.0, 0.9, len(accels)))
    handles = []
    for u, col in zip(accels, colors):
        g = Game(game.attacker.with_accel(float(u)), game.defender, game.damping, game.target)
        m = g.region_map(extent, resolution, progress=False)
        r3 = (m.labels == RegionLabel.R_III).astype(float)
        adr = ((m.labels == RegionLabel.R_I) | (m.labels == RegionLabel.R_II)).astype(float)
        if r3.any():
            ax.contourf(m.x, m.y, r3, levels=[0.5, 1.5], colors=[col], alpha=0.45)
            ax.contour(m.x, m.y, r3, levels=[0.5], colors=[col], linewidths=1.2)
        if adr.any():
            ax.contour(m.x, m.y, adr, levels=[0.5], colors=[col], linewidths=0.8, linestyles="--")
        handles.append(Line2D([0], [0], color=col, lw=3, label=f"u_A = {u:g}: R_III {m.area(RegionLabel.R_III):.4f}"))
    ax.plot(*game.attacker.position, "o", color="tab:red")
    ax.plot(*game.defender.position, "o", color="tab:blue")
    ax.plot(*game.target, "*", color="k", ms=10)
    ax.set_aspect("equal")
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.legend(handles=handles, fontsize=7, loc="upper right", title="filled: R_III, dashed: ADR", title_fontsize=7)
    return ax


def trajectories(result, ax=None, *, show_terminal: bool = True, every: int = 0, title: Optional[str] = None):
    """Both players' simulated paths (attacker red, defender blue), the target, the start
    and end points; with ``every > 0`` also the re-solved optimal terminal point every
    ``every`` steps (the paper's moving-terminal-point figure). Returns the Axes."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 6.0))
    xa, xd = result.attacker_positions, result.defender_positions
    ax.plot(xa[:, 0], xa[:, 1], color="tab:red", lw=1.5, label="attacker")
    ax.plot(xd[:, 0], xd[:, 1], color="tab:blue", lw=1.5, label="defender")
    ax.plot(*xa[0], "o", color="tab:red")
    ax.plot(*xd[0], "o", color="tab:blue")
    ax.plot(*xa[-1], "x", color="tab:red", ms=8)
    ax.plot(*xd[-1], "x", color="tab:blue", ms=8)
    g = result.game
    if g is not None:
        ax.plot(*g.target, "*", color="k", ms=11, label="target")
        if every > 0:
            from .game import Game, Player

            found = []
            for i in range(0, len(result.times) - 1, every):
                gi = Game(Player(tuple(xa[i]), tuple(result.attacker_velocities[i]), g.attacker.max_accel),
                          Player(tuple(xd[i]), tuple(result.defender_velocities[i]), g.defender.max_accel),
                          g.damping, g.target)
                found.append(gi.solve(include_r_iii=False).terminal_point)
            pts = np.array(found)
            ax.plot(pts[:, 0], pts[:, 1], ".", color="tab:green", ms=4, label="terminal point (re-solved)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.legend(fontsize=8, loc="best")
    ax.set_title(title or f"{result.ending} at t = {result.end_time:.3f}, final distance {result.final_distance:.3f}")
    return ax
