"""Simulated paths and their animation (GIF / MP4)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Optional, Sequence

import numpy as np

from ..reach import isochrone
from ..regions import RegionLabel

if TYPE_CHECKING:  # pragma: no cover
    pass
from ._base import COLORS, TIME_UNIT, X_LABEL, Y_LABEL, square_extent, state_game, mark_players, place_legend, require_pyplot, resolved_terminal_point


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
        gi = state_game(result, min(int(i), T.size - 1))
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
        extent = square_extent(np.concatenate(pts), 0.1)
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
