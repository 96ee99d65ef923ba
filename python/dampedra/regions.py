"""The attacker's dominance regions of one game state: per-point labels, high-resolution
region maps, and the closed-form curve L of isochrone intersections.

Labels (docs/theory: Dominance regions; :class:`RegionLabel`):

* ``R_I``: the attacker reaches the point before ``T*`` while it is outside the defender's
  disk, along a full-thrust Normal path that never enters the defender's reachable disk:
  safe against any defender (certified by a Lipschitz bound, never by sampling).
* ``R_II``: the attacker reaches it first (ADR) but its path passes through the defender's
  reachable disk: the defender may capture earlier.
* ``R_III``: not in the ADR, but inside the defender's multiple reachable region the
  attacker, with reduced thrust ``u_hat``, arrives exactly when the defender's disk leaves
  the point (``t_D2``) and before ``T*(u_hat)``.
* ``CAPTURE``: everything else.
"""

from __future__ import annotations

import enum
import math
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Optional, Sequence, Union

import numpy as np

from . import _core
from ._validate import OutOfRangeError, ShapeError, named_error, points_array, positive_int, real
from .persist import Record, register

if TYPE_CHECKING:  # pragma: no cover
    from .game import Game

__all__ = ["RegionLabel", "RegionMap", "LCurve", "classify", "region_map", "load_region_map", "l_curve"]

#: Largest accepted number of cells of one map (the labels of 65536 x 65536 are 4 GiB).
MAX_CELLS = 1 << 32


class RegionLabel(enum.IntEnum):
    """Region label of a point (values as stored in :attr:`RegionMap.labels`).

    The values are the core's codes, looked up by name in ``_core.REGION_LABEL_NAMES``
    (the names of the core's label enum, indexed by code)."""

    CAPTURE = _core.REGION_LABEL_NAMES.index("CAPTURE")
    R_I = _core.REGION_LABEL_NAMES.index("R_I")
    R_II = _core.REGION_LABEL_NAMES.index("R_II")
    R_III = _core.REGION_LABEL_NAMES.index("R_III")


def _threads(threads: Optional[int]) -> int:
    t = positive_int(threads, "threads", allow_none=True)
    return 0 if t is None else int(t)


def classify(game: "Game", points: Any, *, masks: bool = False, threads: Optional[int] = None):
    """Region labels of ``points`` for ``game`` (see :class:`RegionLabel`).

    Parameters
    ----------
    game : Game
    points : array-like, shape ``(..., 2)``
    masks : bool
        Also return the MRR masks.
    threads : int, optional
        Number of threads (default: all cores). Results do not depend on it.

    Returns
    -------
    labels : ndarray of uint8, shape ``points.shape[:-1]``
    in_mrr_attacker, in_mrr_defender : ndarray of bool (only with ``masks=True``)
    """
    pts = points_array(points, "points")
    lead = pts.shape[:-1]
    lab, ma, md = _core.classify_points(
        game.attacker._core(), game.defender._core(), game.damping, pts.reshape(-1, 2), _threads(threads)
    )
    if masks:
        return lab.reshape(lead), ma.reshape(lead), md.reshape(lead)
    return lab.reshape(lead)


def _extent(extent: Any) -> tuple[float, float, float, float]:
    if isinstance(extent, (str, bytes)) or not hasattr(extent, "__len__") or len(extent) != 4:
        raise named_error(ShapeError(f"extent must be (xmin, xmax, ymin, ymax), got {extent!r}"), "extent")
    # the values (finite, ordered) are checked by the core (Grid::try_new)
    e = tuple(real(v, f"extent[{i}]") for i, v in enumerate(extent))
    return e  # type: ignore[return-value]


def check_resolution(resolution: Any) -> tuple[int, int]:
    """``(nx, ny)`` of a region map's ``resolution`` (an int N or a pair of ints), with
    the typed errors that name it; at most :data:`MAX_CELLS` cells."""
    if isinstance(resolution, (int, np.integer)) and not isinstance(resolution, bool):
        nx = ny = int(resolution)
    elif isinstance(resolution, Sequence) and len(resolution) == 2 and all(
        isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in resolution
    ):
        nx, ny = int(resolution[0]), int(resolution[1])
    else:
        raise TypeError(f"resolution must be an int N or a pair (nx, ny) of ints, got {resolution!r}")
    if nx < 1 or ny < 1:
        raise named_error(OutOfRangeError(f"resolution must be at least 1 cell per side, got ({nx}, {ny})"),
                          "resolution")
    if nx * ny > MAX_CELLS:
        raise named_error(OutOfRangeError(f"resolution {nx} x {ny} exceeds the maximum of {MAX_CELLS} cells"),
                          "resolution")
    return nx, ny


@dataclass(frozen=True, eq=False)
class RegionMap:
    """A region map on the cell centres of a regular grid.

    Attributes
    ----------
    labels : ndarray of uint8, shape ``(ny, nx)``
        :class:`RegionLabel` values; row 0 at ``ymin``, column 0 at ``xmin``.
    in_mrr_attacker, in_mrr_defender : ndarray of bool, shape ``(ny, nx)``, or None
        MRR masks (None when the map was computed with ``masks=False``).
    extent : tuple
        ``(xmin, xmax, ymin, ymax)`` of the whole grid (cell edges).
    game : Game
        The game state it was computed for.
    """

    labels: np.ndarray
    in_mrr_attacker: Optional[np.ndarray]
    in_mrr_defender: Optional[np.ndarray]
    extent: tuple[float, float, float, float]
    game: "Game"

    @property
    def shape(self) -> tuple[int, int]:
        return self.labels.shape  # type: ignore[return-value]

    @property
    def x(self) -> np.ndarray:
        """Cell-centre abscissae, shape (nx,)."""
        x0, x1 = self.extent[:2]
        nx = self.labels.shape[1]
        return x0 + (x1 - x0) * (np.arange(nx) + 0.5) / nx

    @property
    def y(self) -> np.ndarray:
        """Cell-centre ordinates, shape (ny,)."""
        y0, y1 = self.extent[2:]
        ny = self.labels.shape[0]
        return y0 + (y1 - y0) * (np.arange(ny) + 0.5) / ny

    @property
    def cell_area(self) -> float:
        x0, x1, y0, y1 = self.extent
        return (x1 - x0) * (y1 - y0) / self.labels.size

    def fractions(self) -> dict[str, float]:
        """Share of cells per label."""
        counts = np.bincount(self.labels.reshape(-1), minlength=4)
        return {RegionLabel(i).name: float(c) / self.labels.size for i, c in enumerate(counts)}

    def area(self, label: Union[RegionLabel, int]) -> float:
        """Area covered by ``label`` (cells times cell area)."""
        return float(np.count_nonzero(self.labels == int(label))) * self.cell_area

    def __repr__(self) -> str:
        ny, nx = self.labels.shape
        fr = ", ".join(f"{k} {v:.2%}" for k, v in self.fractions().items())
        return (f"RegionMap({nx} x {ny} cells over extent {tuple(self.extent)}: {fr}; "
                f"masks {'yes' if self.in_mrr_attacker is not None else 'no'})")

    def summary(self) -> str:
        """One line: grid size, extent and the share of cells per label."""
        ny, nx = self.labels.shape
        return (f"{nx} x {ny} cells over {tuple(self.extent)}: "
                + ", ".join(f"{k} {v:.2%}" for k, v in self.fractions().items()))

    def _arrays(self) -> dict[str, np.ndarray]:
        g = self.game
        arrays: dict[str, np.ndarray] = dict(
            labels=self.labels,
            extent=np.array(self.extent, dtype=np.float64),
            attacker=np.array([*g.attacker.position, *g.attacker.velocity, g.attacker.max_accel]),
            defender=np.array([*g.defender.position, *g.defender.velocity, g.defender.max_accel]),
            damping=np.array(g.damping),
            target=np.array(g.target),
        )
        if self.in_mrr_attacker is not None and self.in_mrr_defender is not None:
            arrays["in_mrr_attacker"] = self.in_mrr_attacker
            arrays["in_mrr_defender"] = self.in_mrr_defender
        return arrays

    def _header(self) -> dict[str, Any]:
        ny, nx = self.labels.shape
        return {"game": self.game.to_dict(), "extent": list(self.extent), "resolution": [nx, ny],
                "masks": self.in_mrr_attacker is not None,
                "label_names": {lab.name: int(lab) for lab in RegionLabel}}

    @classmethod
    def _from_parts(cls, head: dict[str, Any], arrays: dict[str, Any]) -> "RegionMap":
        from .game import Game, Player

        try:
            if head.get("game") is not None:
                game = Game.from_dict(head["game"])
            else:  # files written before the header: the game as arrays
                a, d = np.asarray(arrays["attacker"], float), np.asarray(arrays["defender"], float)
                game = Game(Player((a[0], a[1]), (a[2], a[3]), a[4]), Player((d[0], d[1]), (d[2], d[3]), d[4]),
                            float(np.asarray(arrays["damping"])), tuple(np.asarray(arrays["target"], float)))
            labels = np.asarray(arrays["labels"], dtype=np.uint8)
            has = "in_mrr_attacker" in arrays and arrays["in_mrr_attacker"] is not None
            extent = head["extent"] if "extent" in head else arrays["extent"]
            if labels.ndim != 2:
                labels = labels.reshape(int(head["resolution"][1]), int(head["resolution"][0]))
            return cls(
                labels=labels,
                in_mrr_attacker=np.asarray(arrays["in_mrr_attacker"], dtype=bool).reshape(labels.shape) if has else None,
                in_mrr_defender=np.asarray(arrays["in_mrr_defender"], dtype=bool).reshape(labels.shape) if has else None,
                extent=tuple(float(v) for v in extent),  # type: ignore[arg-type]
                game=game,
            )
        except KeyError as exc:
            raise ValueError(f"a region map needs the entry {exc.args[0]!r}") from None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict (labels and masks as nested lists); :meth:`from_dict`
        reads it back exactly."""
        d = self._header()
        d["labels"] = self.labels.tolist()
        d["in_mrr_attacker"] = None if self.in_mrr_attacker is None else self.in_mrr_attacker.tolist()
        d["in_mrr_defender"] = None if self.in_mrr_defender is None else self.in_mrr_defender.tolist()
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "RegionMap":
        """The map of a :meth:`to_dict` dict."""
        if not isinstance(d, dict):
            raise TypeError(f"a region map dict must be a dict, got {type(d).__name__}")
        return cls._from_parts(d, d)

    def save(self, path: Union[str, os.PathLike]) -> None:
        """Writes the map and its game state to a self-describing ``.npz`` file (exact
        round trip; read it with :func:`dampedra.load` or :func:`load_region_map`)."""
        from .persist import write

        write(path, "RegionMap", self._header(), self._arrays())

    def plot(self, ax=None, **kwargs):
        """Paper-style figure of the map; see :func:`dampedra.plot.region_map`."""
        from .plot.maps import region_map as _plot

        return _plot(self, ax=ax, **kwargs)


def load_region_map(path: Union[str, os.PathLike]) -> RegionMap:
    """Reads a map written by :meth:`RegionMap.save` (with or without the header of
    :mod:`dampedra.persist`); see also :func:`dampedra.load`."""
    from .persist import read

    head, arrays = read(path)
    if head and head.get("kind") != "RegionMap":
        raise ValueError(f"{os.fspath(path)} holds a {head.get('kind')}, not a RegionMap")
    return RegionMap._from_parts(head, arrays)


def region_map(
    game: "Game",
    extent: Any = (-1.0, 1.0, -1.0, 1.0),
    resolution: Any = 512,
    *,
    masks: bool = True,
    progress: bool = True,
    threads: Optional[int] = None,
    chunk_cells: int = 1 << 18,
) -> RegionMap:
    """Region map of ``game`` on an ``nx`` x ``ny`` grid of cell centres over ``extent``.

    The grid is computed in chunks of rows (about ``chunk_cells`` cells, a fraction of a
    second each) in the Rust core, in parallel over all cores with the GIL released, so
    a progress bar advances and Ctrl-C stops the work within a second. Memory is the
    output only: ``nx ny`` bytes of labels, twice that again for the masks (pass
    ``masks=False`` to keep only the labels, e.g. for 16384 x 16384).

    Parameters
    ----------
    game : Game
    extent : (xmin, xmax, ymin, ymax)
    resolution : int or (nx, ny)
    masks : bool
        Keep the MRR masks.
    progress : bool
        Show a tqdm progress bar.
    threads : int, optional
        Number of threads (default all cores); the result does not depend on it.
    chunk_cells : int
        Cells per call into the core.
    """
    ext = _extent(extent)
    nx, ny = check_resolution(resolution)
    nthreads = _threads(threads)
    rows = max(1, positive_int(chunk_cells, "chunk_cells") // nx)
    labels = np.empty((ny, nx), dtype=np.uint8)
    ma = np.empty((ny, nx), dtype=bool) if masks else None
    md = np.empty((ny, nx), dtype=bool) if masks else None
    a, d = game.attacker._core(), game.defender._core()
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=ny, unit="row", desc=f"region map {nx}x{ny}", leave=False)
    try:
        for r0 in range(0, ny, rows):
            r1 = min(ny, r0 + rows)
            lab, m1, m2 = _core.classify_grid(a, d, game.damping, ext, nx, ny, r0, r1, nthreads)
            labels[r0:r1] = lab.reshape(r1 - r0, nx)
            if ma is not None and md is not None:
                ma[r0:r1] = m1.reshape(r1 - r0, nx)
                md[r0:r1] = m2.reshape(r1 - r0, nx)
            if bar is not None:
                bar.update(r1 - r0)
    finally:
        if bar is not None:
            bar.close()
    return RegionMap(labels, ma, md, ext, game)


@dataclass(frozen=True, eq=False)
class LCurve(Record):
    """The curve L: intersections of the two full-thrust isochrones for ``t`` from the
    first external tangency to ``T*`` (both branches).

    Attributes
    ----------
    times : ndarray, shape (n,)
    points : ndarray, shape (2, n, 2)
        Branch on axis 0 (left and right of the line from the attacker's isochrone centre
        to the defender's); NaN where the circles do not meet (between a second and third
        external tangency).
    t_external, t_star : float
        The end times.
    """

    times: np.ndarray
    points: np.ndarray
    t_external: float
    t_star: float

    def summary(self) -> str:
        """One line: the samples and the time span of L."""
        met = int(np.count_nonzero(np.all(np.isfinite(self.points[0]), axis=1)))
        return (f"{self.times.size} times from the external tangency {self.t_external:.6g} to T* "
                f"{self.t_star:.6g}; the circles meet at {met}")

    def __repr__(self) -> str:
        return f"LCurve({self.summary()})"


def l_curve(game: "Game", n: int = 512) -> LCurve:
    """The curve L of ``game`` sampled at ``n`` times (see :class:`LCurve`).

    Each piece on which the circles meet (between consecutive external tangencies before
    ``T*``) is sampled densely near both of its ends, where the branches meet at the
    tangency points and move fastest; one sample inside each gap between pieces is NaN, so
    a polyline of a branch breaks there."""
    n = positive_int(n, "n", minimum=2)
    ext = [float(t) for t in game.tangency_times("external")]
    te = ext[0]
    ts = game.first_internal_tangency()
    # the circles meet on [e0, e1], [e2, e3], ... (the last piece ends at T*)
    cuts = [t for t in ext if te <= t < ts] + [ts]
    pieces = [(cuts[k], cuts[k + 1]) for k in range(0, len(cuts) - 1, 2)]
    if len(cuts) % 2:  # an odd count: the last meeting piece starts at the last external time
        pieces = [(cuts[k], cuts[k + 1]) for k in range(0, len(cuts) - 2, 2)] + [(cuts[-2], ts)]
    gaps = len(pieces) - 1
    if n < 2 * len(pieces) + gaps:
        pieces, gaps = [(te, ts)], 0
    span = sum(b - a for a, b in pieces) or 1.0
    sizes = [max(2, int(round((n - gaps) * (b - a) / span))) for a, b in pieces]
    sizes[int(np.argmax(sizes))] += (n - gaps) - sum(sizes)
    parts = []
    for k, ((a, b), m) in enumerate(zip(pieces, sizes)):
        # denser near both ends, where the branches meet at the tangency points
        s = 0.5 - 0.5 * np.cos(np.linspace(0.0, math.pi, m))
        piece = a + (b - a) * s
        piece[0], piece[-1] = a, b
        parts.append(piece)
        if k < gaps:
            parts.append(np.array([0.5 * (b + pieces[k + 1][0])]))
    times = np.concatenate(parts)
    times[0], times[-1] = te, ts
    pts = _core.l_points(game.attacker._core(), game.defender._core(), game.damping, np.ascontiguousarray(times))
    return LCurve(times, np.ascontiguousarray(pts.transpose(1, 0, 2)), te, ts)


register(RegionMap, RegionMap._from_parts)
