"""Figures of team games: the trajectories with the assignment, each pair's region map
under the team's paths, and the animation of the game."""

from __future__ import annotations

from typing import TYPE_CHECKING, Optional

import numpy as np

from ._base import require_pyplot
from .animation import animation_target, frame_count, write_animation
from .maps import region_map as draw_map

if TYPE_CHECKING:  # pragma: no cover
    from ..teams import TeamSimulationResult


def team_trajectories(result: "TeamSimulationResult", ax=None):
    """Team trajectories with the initial assignment lines; returns the axes."""
    plt = require_pyplot()
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 6.0))
    for i in range(result.attacker_positions.shape[1]):
        p = result.attacker_positions[:, i]
        ax.plot(p[:, 0], p[:, 1], "-", color="tab:red", lw=1.2, label="attackers" if i == 0 else None)
        ax.plot(*p[0], "^", color="tab:red", ms=8)
        f = result.fates[i]
        ax.plot(*f.point, "*", color="k" if f.status == "captured" else "tab:green", ms=10)
    for j in range(result.defender_positions.shape[1]):
        p = result.defender_positions[:, j]
        ax.plot(p[:, 0], p[:, 1], "-", color="tab:blue", lw=1.2, label="defenders" if j == 0 else None)
        ax.plot(*p[0], "o", color="tab:blue", ms=7)
    if result.assignments:
        for j, i in result.assignments[0][1].items():
            if i is not None:
                a, d = result.attacker_positions[0, i], result.defender_positions[0, j]
                ax.plot([a[0], d[0]], [a[1], d[1]], ":", color="0.4", lw=1)
    tg = result.team_game.target
    ax.plot(*tg, "o", color="tab:green", ms=9, label="target")
    ax.set_xlabel("x [length]")
    ax.set_ylabel("y [length]")
    ax.set_aspect("equal")
    ax.set_title(f"team game: {result.kept_out} kept out, {result.through} through")
    ax.legend(loc="best", fontsize=8)
    return ax


def _extent_of(points: np.ndarray, margin: float = 0.15) -> tuple:
    lo, hi = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    pad = margin * float(max(hi[0] - lo[0], hi[1] - lo[1], 1e-3))
    return (float(lo[0] - pad), float(hi[0] + pad), float(lo[1] - pad), float(hi[1] + pad))


def team_pairs(result: "TeamSimulationResult", resolution: int = 256, extent: Optional[tuple] = None):
    """One panel per pair of the initial assignment (every attacker, against its assigned
    defender or, unguarded, the nearest one): the pair's region map at t = 0 with the
    team's trajectories over it, the pair's own in bold."""
    plt = require_pyplot()
    tg = result.team_game
    n = result.attacker_positions.shape[1]
    d2a = result.assignments[0][1] if result.assignments else {}
    a2d = {i: j for j, i in d2a.items() if i is not None}
    x0 = np.concatenate([result.attacker_positions[0], result.defender_positions[0]])
    pairs = []
    for i in range(n):
        j = a2d.get(i)
        if j is None:
            j = int(np.argmin(np.hypot(*(result.defender_positions[0] - result.attacker_positions[0, i]).T)))
        pairs.append((i, j))
    cols = min(3, len(pairs))
    rows = -(-len(pairs) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 4.4 * rows), squeeze=False)
    allpts = np.concatenate([result.attacker_positions.reshape(-1, 2), result.defender_positions.reshape(-1, 2),
                             np.asarray(tg.target)[None], x0])
    ext = extent or _extent_of(allpts)
    for ax, (i, j) in zip(axes.flat, pairs):
        m = tg.game(i, j).region_map(ext, resolution, progress=False)
        draw_map(m, ax=ax, legend=False, show_mrr=False, inset=False,
                 title=f"attacker {i} vs defender {j}" + ("" if a2d.get(i) == j else " (unguarded)"))
        for k in range(n):
            p = result.attacker_positions[:, k]
            ax.plot(p[:, 0], p[:, 1], "-", color="tab:red", lw=2.0 if k == i else 0.6, alpha=1.0 if k == i else 0.5)
        for k in range(result.defender_positions.shape[1]):
            p = result.defender_positions[:, k]
            ax.plot(p[:, 0], p[:, 1], "-", color="tab:blue", lw=2.0 if k == j else 0.6, alpha=1.0 if k == j else 0.5)
        f = result.fates[i]
        ax.plot(*f.point, "*", color="k" if f.status == "captured" else "tab:green", ms=12, zorder=7)
        ax.set_xlabel("x [length]")
        ax.set_ylabel("y [length]")
    for ax in list(axes.flat)[len(pairs):]:
        ax.set_visible(False)
    fig.suptitle(f"team game: {result.kept_out} kept out, {result.through} through")
    fig.tight_layout()
    return fig


def animate_team(result: "TeamSimulationResult", path, fps: int = 30, duration: Optional[float] = None) -> str:
    """Writes an animation of the team game: both teams' positions and trails, the
    assignment in force (dotted lines) and the fates as they happen; GIF through Pillow,
    MP4 where the path ends in .mp4 and ffmpeg is on the PATH."""
    plt = require_pyplot()
    path, kind = animation_target(path, fps)
    T = result.times
    span = float(T[-1] - T[0]) or 1.0
    n_frames = frame_count(span, fps, duration, 600)
    frame_t = np.linspace(T[0], T[-1], n_frames)
    idx = np.minimum(np.searchsorted(T, frame_t), T.size - 1)
    XA, XD = result.attacker_positions, result.defender_positions
    tg = result.team_game
    allpts = np.concatenate([XA.reshape(-1, 2), XD.reshape(-1, 2), np.asarray(tg.target)[None]])
    e = _extent_of(allpts)
    fig, ax = plt.subplots(figsize=(6.0, 6.0))
    ax.set_xlim(e[0], e[1])
    ax.set_ylim(e[2], e[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x [length]")
    ax.set_ylabel("y [length]")
    ax.plot(*tg.target, "o", color="tab:green", ms=10, label="target")
    ta = [ax.plot([], [], "-", color="tab:red", lw=1)[0] for _ in range(XA.shape[1])]
    td = [ax.plot([], [], "-", color="tab:blue", lw=1)[0] for _ in range(XD.shape[1])]
    pa = ax.plot([], [], "^", color="tab:red", ms=8, ls="", label="attackers")[0]
    pd = ax.plot([], [], "o", color="tab:blue", ms=7, ls="", label="defenders")[0]
    links = [ax.plot([], [], ":", color="0.4", lw=1)[0] for _ in range(XD.shape[1])]
    title = ax.set_title("")
    ax.legend(loc="upper right", fontsize=8)
    starts = [a[0] for a in result.assignments]

    def draw(f):
        k = idx[f]
        for i, ln in enumerate(ta):
            ln.set_data(XA[: k + 1, i, 0], XA[: k + 1, i, 1])
        for j, ln in enumerate(td):
            ln.set_data(XD[: k + 1, j, 0], XD[: k + 1, j, 1])
        pa.set_data(XA[k, :, 0], XA[k, :, 1])
        pd.set_data(XD[k, :, 0], XD[k, :, 1])
        cur = result.assignments[max(0, int(np.searchsorted(starts, T[k], side="right")) - 1)][1]
        for j, ln in enumerate(links):
            i = cur.get(j)
            out = i is None or any(ff.status != "timeout" and ff.time <= T[k] and (q == i or ff.captor == j)
                                   for q, ff in enumerate(result.fates))
            ln.set_data(([] if out else [XA[k, i, 0], XD[k, j, 0]]), ([] if out else [XA[k, i, 1], XD[k, j, 1]]))
        title.set_text(f"t = {T[k]:.3f}")
        return ta + td + [pa, pd, title] + links

    return write_animation(fig, draw, n_frames, path, kind, fps)
