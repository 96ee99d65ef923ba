"""Self-describing result files: one ``.npz`` per result with its arrays and a JSON header.

Every file written by ``Solution.save``, ``SimulationResult.save``, ``RegionMap.save``
and ``MonteCarloResult.save`` holds, besides the result's arrays, an array ``header``: a
JSON string with

* ``format`` (``"dampedra-result"``) and ``format_version`` (:data:`FORMAT_VERSION`);
* ``kind``: ``"Solution"``, ``"SimulationResult"``, ``"RegionMap"`` or
  ``"MonteCarloResult"``;
* ``dampedra_version``: the package version that wrote it;
* the result's own fields: the game (layout of :func:`game_to_dict`), strategies,
  parameters (``dt``, radii, ``t_max``), the sampler and the exact integer seed (a
  decimal string, never a float), and so on.

:func:`load` reads any of them back without the objects that produced them (and the
files written before the header existed: region maps, and Monte Carlo files with their
``settings`` array). Floats go through JSON as their shortest round-trip ``repr``, so
every number comes back bitwise.
"""

from __future__ import annotations

import json
import os
from typing import Any, Union

import numpy as np

__all__ = ["FORMAT", "FORMAT_VERSION", "KINDS", "load", "game_to_dict", "game_from_dict", "write"]

#: The ``format`` entry of every header.
FORMAT = "dampedra-result"
#: Version of the file layout; :func:`load` refuses files from a newer one.
FORMAT_VERSION = 1
#: Result kinds a file can hold.
KINDS = ("Solution", "SimulationResult", "RegionMap", "MonteCarloResult")

PathLike = Union[str, "os.PathLike[str]"]


def game_to_dict(game: Any) -> dict[str, Any]:
    """A game as the state-file layout shared by the CLI's ``--state`` and the explorer::

        {"attacker": {"position": [x, y], "velocity": [vx, vy], "max_accel": u_A},
         "defender": {"position": [x, y], "velocity": [vx, vy], "max_accel": u_D},
         "mu": mu, "target": [x, y]}
    """

    def player(p: Any) -> dict[str, Any]:
        return {"position": list(p.position), "velocity": list(p.velocity), "max_accel": p.max_accel}

    return {"attacker": player(game.attacker), "defender": player(game.defender), "mu": game.damping,
            "target": list(game.target)}


def game_from_dict(d: Any) -> Any:
    """The :class:`dampedra.Game` of a :func:`game_to_dict` dict (also accepted under a
    ``"game"`` key, and with ``damping`` for ``mu``; ``mu`` defaults to 1 and ``target``
    to the origin). Errors name the missing or bad key."""
    from .game import Game, Player

    if isinstance(d, dict) and "game" in d and isinstance(d["game"], dict):
        d = d["game"]
    if not isinstance(d, dict):
        raise ValueError(f"a game must be a JSON object with attacker and defender, got {type(d).__name__}")

    def player(name: str) -> Any:
        p = d.get(name)
        if not isinstance(p, dict):
            raise ValueError(f"the game needs {name!r}: {{\"position\": [x, y], \"velocity\": [vx, vy], "
                             f"\"max_accel\": u}}")
        for key in ("position", "velocity", "max_accel"):
            if key not in p:
                raise ValueError(f"{name} needs the key {key!r}")
        try:
            return Player(p["position"], p["velocity"], p["max_accel"])
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{name}: {exc}") from None

    a, b = player("attacker"), player("defender")
    mu: Any = d.get("mu", d.get("damping", 1.0))
    try:
        return Game(a, b, mu, d.get("target", (0.0, 0.0)))
    except (TypeError, ValueError) as exc:
        raise ValueError(str(exc)) from None


def write(path: PathLike, kind: str, header: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Writes ``arrays`` and the JSON ``header`` (plus format, kind and versions) to
    ``path``, which must end in ``.npz`` (numpy would otherwise append it)."""
    from . import __version__

    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}, got {kind!r}")
    p = os.fspath(path)
    if not str(p).lower().endswith(".npz"):
        raise ValueError(f"path must end in .npz, got {p!r}")
    head = {"format": FORMAT, "format_version": FORMAT_VERSION, "kind": kind, "dampedra_version": __version__}
    head.update(header)
    text = json.dumps(head, allow_nan=True)
    if "header" in arrays:
        raise ValueError("'header' is reserved")
    np.savez_compressed(p, header=np.array(text), **arrays)  # type: ignore[arg-type]


def read(path: PathLike) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The header and arrays of a file written by :func:`write` (header ``{}`` for files
    written before headers existed)."""
    p = os.fspath(path)
    if not os.path.isfile(p):
        raise FileNotFoundError(f"no such file: {p}")
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise ValueError(f"{p} is not a dampedra result file (.npz): {exc}") from None
    if "header" not in arrays:
        return {}, arrays
    head = json.loads(str(arrays.pop("header")[()]))
    if not isinstance(head, dict) or head.get("format") != FORMAT:
        raise ValueError(f"{p} is not a dampedra result file (no {FORMAT!r} header)")
    version = head.get("format_version")
    if not isinstance(version, int) or version < 1:
        raise ValueError(f"{p}: bad format_version {version!r}")
    if version > FORMAT_VERSION:
        raise ValueError(
            f"{p} was written in result format version {version} (by dampedra "
            f"{head.get('dampedra_version', '?')}); this dampedra reads format versions up to {FORMAT_VERSION}: "
            "upgrade dampedra to read it"
        )
    return head, arrays


def load(path: PathLike) -> Any:
    """Reads a result saved by any ``save(path)`` method of the package.

    Returns a :class:`dampedra.Solution`, :class:`dampedra.SimulationResult`,
    :class:`dampedra.RegionMap` or :class:`dampedra.MonteCarloResult`, as written; files
    written by earlier versions without a header (region maps, Monte Carlo results) are
    recognised by their arrays.

    Raises
    ------
    ValueError
        When the file is not a result file, or was written in a newer format version
        (the message names both versions).
    """
    head, arrays = read(path)
    kind = head.get("kind")
    if not head:
        if "labels" in arrays and "attacker" in arrays:
            kind = "RegionMap"
        elif "settings" in arrays and "states" in arrays:
            kind = "MonteCarloResult"
        else:
            raise ValueError(f"{os.fspath(path)} is not a dampedra result file (no header)")
    if kind == "Solution":
        from .solve import Solution

        return Solution.from_dict(head)
    if kind == "SimulationResult":
        from .simulate import SimulationResult

        return SimulationResult._from_parts(head, arrays)
    if kind == "RegionMap":
        from .regions import RegionMap

        return RegionMap._from_parts(head, arrays)
    if kind == "MonteCarloResult":
        from .montecarlo import MonteCarloResult

        return MonteCarloResult._from_parts(head, arrays)
    raise ValueError(f"{os.fspath(path)}: unknown result kind {kind!r}; expected one of {KINDS}")


def require_pandas(what: str) -> Any:
    """``pandas``, or an ImportError that says how to install it."""
    try:
        import pandas
    except ImportError:
        raise ImportError(f"{what} needs pandas: pip install 'dampedra[table]' (or pip install pandas)") from None
    return pandas
