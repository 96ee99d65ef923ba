"""What every figure shares: pyplot on demand, the colours and units, the players' marks,
legends, and the state of a simulation at a step."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Sequence

import numpy as np


if TYPE_CHECKING:  # pragma: no cover
    from ..game import Game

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


#: Axis labels (the paper's time unit is the second; lengths are in the game's unit).
X_LABEL, Y_LABEL = "$x$ [length]", "$y$ [length]"
TIME_UNIT = "s"
AREA_UNIT = "length$^2$"


def draw_arrow(ax, start, end, color, lw: float = 1.2, zorder: int = 5):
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


def figure_legend(fig, axes: Sequence[Any], extra: Sequence[Any] = (), ncol: int = 4):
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


def state_game(result, i: int) -> "Game":
    """The game state of a simulation at step ``i``."""
    from ..game import Game, Player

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
    return np.asarray(state_game(result, i).solve(include_r_iii=include_r_iii).terminal_point, dtype=float)


def square_extent(points: np.ndarray, margin: float = 0.25, min_side: float = 0.05) -> tuple:
    lo, hi = np.nanmin(points, axis=0), np.nanmax(points, axis=0)
    side = max(float(np.max(hi - lo)), min_side) * (1.0 + 2.0 * margin)
    c = 0.5 * (lo + hi)
    return (float(c[0] - side / 2), float(c[0] + side / 2), float(c[1] - side / 2), float(c[1] + side / 2))


def greys(n: int) -> list:
    """``n`` shades from light grey to black."""
    return [str(v) for v in np.linspace(0.75, 0.0, n)] if n > 1 else ["0.0"]


#: Region-map cells per side of the filled panels of the simulation figures
#: (:func:`moving_terminal_point`, :func:`early_capture`) at the least: finer than one
#: pixel of a panel at the figures' 110 dpi, so no fill shows its cells.
FILL_RESOLUTION = 720


def fill_resolution(resolution: Any) -> tuple[int, int]:
    """The fills' cells per side: ``resolution`` (checked as a region map's), at least
    :data:`FILL_RESOLUTION` on each axis."""
    from ..regions import check_resolution

    nx, ny = check_resolution(resolution)
    return max(nx, FILL_RESOLUTION), max(ny, FILL_RESOLUTION)


def draw_paths(ax, result, i: int, label: bool = True) -> None:
    xa, xd = result.attacker_positions[: i + 1], result.defender_positions[: i + 1]
    ax.plot(xa[:, 0], xa[:, 1], color="tab:red", lw=1.5, zorder=5, label="attacker's path" if label else None)
    ax.plot(xd[:, 0], xd[:, 1], color="tab:blue", lw=1.5, zorder=5, label="defender's path" if label else None)
