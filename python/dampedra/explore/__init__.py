"""``dampedra explore``: an interactive explorer of one game state in the browser.

A local Bokeh server application (the optional ``[explore]`` extra, imported lazily):
the region map of the current state (R_I, R_II, R_III and both MRRs in the colours of
:mod:`dampedra.plot`), the players as draggable markers with draggable velocity arrows,
sliders for ``u_A``, ``u_D``, ``mu``, the target and the isochrone time, the curve L,
the terminal point and its tied alternatives, the :class:`~dampedra.Solution` in plain
words, a closed-loop play (:func:`dampedra.simulate`) and an export of the state, the
figure and the solution.

This module holds everything that does not need Bokeh: the JSON state format
(:func:`state_to_json`, :func:`state_from_json`), the validation of a state edited on the
page (:func:`checked_game`), the computation behind one page update
(:func:`compute_frame`) and the command line (:func:`add_explore_parser`). The page
itself lives in :mod:`dampedra.explore.app`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
from dataclasses import dataclass
from typing import Any, Optional, Union

import numpy as np

from ..game import Game, Player
from ..reach import MRRBoundary, isochrone, mrr_boundary
from ..regions import LCurve, RegionMap, region_map
from ..solve import Solution

__all__ = [
    "DRAG_RESOLUTION",
    "FINE_RESOLUTION",
    "Frame",
    "add_explore_parser",
    "checked_game",
    "cmd_explore",
    "compute_frame",
    "default_extent",
    "load_state",
    "rgba_image",
    "save_state",
    "state_from_json",
    "state_to_json",
]

#: Cells along the longer side of the map while the user drags or slides (one update,
#: map + solve + curves, stays well under 100 ms; ``benches/bench_explore.py``).
DRAG_RESOLUTION = 160
#: Cells along the longer side of the map once the state stops changing.
FINE_RESOLUTION = 512
#: A player closer to the target (or to the other player) than this share of the view's
#: larger side is taken as dropped onto it: the page rejects such a state.
ON_TARGET_SHARE = 1e-3


# ----------------------------------------------------------------------------- state


def state_to_json(game: Game) -> dict[str, Any]:
    """The JSON state format of a game state (:meth:`dampedra.Game.to_dict`), ready for
    :func:`json.dump`."""
    if not isinstance(game, Game):
        raise TypeError(f"game must be a dampedra.Game, got {type(game).__name__}")
    return game.to_dict()


def state_from_json(obj: Any) -> Game:
    """The game state of a JSON state, dict or text (:meth:`dampedra.Game.from_dict`, the
    package's one parser of state files); raises ValueError naming the missing or bad key."""
    return Game.from_dict(obj)


def save_state(game: Game, path: Union[str, os.PathLike]) -> None:
    """Writes :func:`state_to_json` of ``game`` to ``path``."""
    with open(path, "w", encoding="utf-8") as f:
        json.dump(state_to_json(game), f, indent=2)
        f.write("\n")


def load_state(path: Union[str, os.PathLike]) -> Game:
    """Reads a state file (see :func:`state_from_json`)."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    return state_from_json(text)


def default_extent(game: Game) -> tuple[float, float, float, float]:
    """A square view holding both players and the target with a margin: ``(-1, 1, -1, 1)``
    when they fit in it (the paper's cases 1 and 2)."""
    pts = np.array([game.attacker.position, game.defender.position, game.target])
    if np.all(np.abs(pts) <= 0.9):
        return (-1.0, 1.0, -1.0, 1.0)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c = 0.5 * (lo + hi)
    half = 0.5 * float(max(hi - lo)) * 1.3 + 0.5
    return (float(c[0] - half), float(c[0] + half), float(c[1] - half), float(c[1] + half))


def checked_game(
    attacker: tuple[tuple[float, float], tuple[float, float], float],
    defender: tuple[tuple[float, float], tuple[float, float], float],
    mu: float,
    target: tuple[float, float],
    extent: Optional[tuple[float, float, float, float]] = None,
) -> Game:
    """The game state edited on the page, or a ``ValueError`` in plain words.

    Besides the checks of :class:`~dampedra.Game` (``u_A < u_D``, finite values,
    ``mu >= 0``), a player dropped onto the target or onto the other player (closer than
    :data:`ON_TARGET_SHARE` of the view's larger side) is rejected.

    Parameters
    ----------
    attacker, defender : ((x, y), (vx, vy), max_accel)
    mu : float
    target : (x, y)
    extent : (xmin, xmax, ymin, ymax), optional
        The view, for the tolerance (default: a view of side 2).
    """
    try:
        a = Player(*attacker)
        d = Player(*defender)
    except (TypeError, ValueError) as exc:
        raise ValueError(str(exc)) from None
    if not a.max_accel < d.max_accel:
        raise ValueError(
            f"the attacker must be the slower player: u_A = {a.max_accel:g} must be below u_D = {d.max_accel:g}"
        )
    try:
        game = Game(a, d, mu, target)
    except (TypeError, ValueError) as exc:
        raise ValueError(str(exc)) from None
    side = 2.0 if extent is None else max(extent[1] - extent[0], extent[3] - extent[2])
    tol = ON_TARGET_SHARE * side
    for p, who in ((a, "attacker"), (d, "defender")):
        if math.dist(p.position, game.target) <= tol:
            raise ValueError(f"the {who} is on the target: move it away from ({game.target[0]:g}, {game.target[1]:g})")
    if math.dist(a.position, d.position) <= tol:
        raise ValueError("the players are on top of each other: move one of them away")
    return game


# ----------------------------------------------------------------------------- one update


@dataclass(frozen=True, eq=False)
class Frame:
    """Everything one page update draws, computed from one game state.

    Attributes
    ----------
    game : Game
    map : RegionMap
        Labels and MRR masks on the view.
    image : ndarray of uint32, shape ``(ny, nx)``
        The map as packed RGBA (little-endian ``R, G, B, A`` bytes, as Bokeh's
        ``image_rgba`` takes it), in the colours of :func:`dampedra.plot.region_map`.
    solution : Solution
    l_curve : LCurve or None
        None where it cannot be traced (reported in ``notes``).
    mrr : dict
        ``"attacker"`` / ``"defender"``: the :class:`MRRBoundary`, or None for a player at
        rest (no MRR).
    iso_time : float
        The time of the isochrones drawn.
    iso_centers : ndarray, shape (2, 2)
        Attacker's and defender's isochrone centres at ``iso_time``.
    iso_radii : ndarray, shape (2,)
    t_external, t_star : float
        The first external tangency and ``T*``.
    notes : tuple of str
        What could not be drawn, in words.
    """

    game: Game
    map: RegionMap
    image: np.ndarray
    solution: Solution
    l_curve: Optional[LCurve]
    mrr: dict
    iso_time: float
    iso_centers: np.ndarray
    iso_radii: np.ndarray
    t_external: float
    t_star: float
    notes: tuple[str, ...] = ()


def rgba_image(m: RegionMap) -> np.ndarray:
    """The map ``m`` as packed RGBA uint32, shape ``m.shape``, in the colours of
    :func:`dampedra.plot.region_map` (ADR yellow, R_III pink, MRR shaded, ADR inside an
    MRR orange, white elsewhere)."""
    from ..plot import region_rgba

    rgba = np.ascontiguousarray(np.round(region_rgba(m) * 255.0).astype(np.uint8))
    return rgba.view(np.uint32).reshape(m.labels.shape)


def grid_shape(extent: tuple[float, float, float, float], resolution: int) -> tuple[int, int]:
    """``(nx, ny)`` with ``resolution`` cells along the longer side and square cells."""
    w, h = extent[1] - extent[0], extent[3] - extent[2]
    if w >= h:
        return resolution, max(1, int(round(resolution * h / w)))
    return max(1, int(round(resolution * w / h))), resolution


def compute_frame(
    game: Game,
    extent: tuple[float, float, float, float],
    resolution: int = DRAG_RESOLUTION,
    iso_time: Optional[float] = None,
    curve_points: int = 400,
) -> Frame:
    """The data of one page update: region map, solution, L, MRR boundaries, isochrones.

    Parameters
    ----------
    game : Game
    extent : (xmin, xmax, ymin, ymax)
        The view.
    resolution : int
        Cells along the longer side (square cells).
    iso_time : float, optional
        Time of the isochrones (default: the solution's terminal time, or ``T*`` when it
        is 0).
    curve_points : int
        Samples of L and of each MRR boundary branch.
    """
    nx, ny = grid_shape(extent, resolution)
    m = region_map(game, extent, (nx, ny), masks=True, progress=False)
    sol = game.solve()
    notes: list[str] = []
    te = game.first_external_tangency()
    ts = game.first_internal_tangency()
    try:
        lc: Optional[LCurve] = game.l_curve(curve_points)
    except ValueError as exc:
        lc = None
        notes.append(f"the curve L is not drawn: {exc}")
    mrr: dict[str, Optional[MRRBoundary]] = {}
    for p, who in ((game.attacker, "attacker"), (game.defender, "defender")):
        mrr[who] = mrr_boundary(p, game.damping, curve_points // 2) if p.speed > 0 else None
    if iso_time is None:
        iso_time = sol.terminal_time if sol.terminal_time > 0 else ts
    t = max(0.0, float(iso_time))
    centers = np.empty((2, 2))
    radii = np.empty(2)
    for i, p in enumerate((game.attacker, game.defender)):
        c, r = isochrone(p, game.damping, t)
        centers[i], radii[i] = c, r
    return Frame(game, m, rgba_image(m), sol, lc, mrr, t, centers, radii, te, ts, tuple(notes))


# ----------------------------------------------------------------------------- CLI


def add_explore_parser(sub: Any) -> argparse.ArgumentParser:
    """Registers ``dampedra explore`` on the CLI's subparsers ``sub``."""
    e = sub.add_parser(
        "explore",
        help="interactive explorer in the browser: drag the players, watch the regions and the play",
        description="Starts a local Bokeh server with the explorer of one game state: the region map, "
                    "draggable players and velocity arrows, sliders for u_A, u_D, mu, the target and the "
                    "isochrone time, the curve L, the terminal point, the solution, a closed-loop play and "
                    "an export of state, figure and solution. Needs the [explore] extra "
                    "(pip install 'dampedra[explore]'). Stop it with Ctrl-C.",
    )
    e.add_argument("--case", type=int, choices=(1, 2, 3), default=None,
                   help="start from one of the paper's states (default 1)")
    e.add_argument("--state", default=None, metavar="JSON",
                   help="start from a state file (the JSON state format: attacker, defender, mu, target)")
    e.add_argument("--port", type=int, default=5006, help="port (default 5006; 0 picks a free one)")
    e.add_argument("--host", default=None,
                   help="address to listen on (default 127.0.0.1, this machine only); give one explicitly to "
                        "serve other machines")
    e.add_argument("--no-browser", action="store_true", help="do not open a browser tab")
    e.add_argument("--export-dir", default=".", metavar="DIR",
                   help="where 'export' writes state, figure and solution (default: the current directory)")
    e.set_defaults(func=cmd_explore)
    return e


def _initial_game(args: argparse.Namespace) -> Game:
    from .._clicheck import CliError

    if args.case is not None and args.state is not None:
        raise CliError("give either --case or --state, not both")
    if args.state is not None:
        if not os.path.isfile(args.state):
            raise CliError(f"--state: no such file: {args.state}")
        try:
            return load_state(args.state)
        except (OSError, ValueError) as exc:
            raise CliError(f"--state: {args.state}: {exc}") from None
    return Game.paper_case(1 if args.case is None else args.case)


def cmd_explore(args: argparse.Namespace) -> int:
    """``dampedra explore``: serve the explorer until Ctrl-C."""
    from .._clicheck import CliError

    game = _initial_game(args)
    if not 0 <= args.port <= 65535:
        raise CliError(f"--port must be between 0 and 65535, got {args.port}")
    if not os.path.isdir(args.export_dir):
        raise CliError(f"--export-dir: no such directory: {args.export_dir}")
    try:
        from .app import ExplorerServer
    except ImportError as exc:
        raise CliError(str(exc)) from None
    host = "127.0.0.1" if args.host is None else args.host
    try:
        server = ExplorerServer(game, port=args.port, host=host, export_dir=args.export_dir)
    except OSError as exc:
        raise CliError(f"cannot listen on {host}:{args.port}: {exc}") from None
    print(f"dampedra explore: serving {server.url} (Ctrl-C stops)", flush=True)
    server.run(open_browser=not args.no_browser)
    return 0
