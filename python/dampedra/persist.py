"""Self-describing result files: one ``.npz`` per result with its arrays and a JSON header.

Every file written by a result's ``save(path)`` holds, besides the result's arrays, an
array ``header``: a JSON string with

* ``format`` (``"dampedra-result"``) and ``format_version`` (:data:`FORMAT_VERSION`);
* ``kind``: the result's class name (one of :func:`kinds`);
* ``dampedra_version``: the package version that wrote it;
* the result's own fields: the game (layout of :meth:`dampedra.Game.to_dict`), strategies,
  parameters (``dt``, radii, ``t_max``), the sampler and the exact integer seed (a
  decimal string, never a float), and so on.

Result types register themselves here (:func:`register`, or the :class:`Record` base of
the plain array results), so this module imports none of them. :func:`load` reads any
registered kind back without the objects that produced them (and the files written
before the header existed: region maps, and Monte Carlo files with their ``settings``
array). Floats go through JSON as their shortest round-trip ``repr``, so every number
comes back bitwise.
"""

from __future__ import annotations

import dataclasses
import json
import os
from typing import Any, Callable, Optional, Union

import numpy as np

__all__ = ["FORMAT", "FORMAT_VERSION", "Record", "kinds", "register", "register_lazily", "load",
           "to_json", "from_json", "write"]

#: The ``format`` entry of every header.
FORMAT = "dampedra-result"
#: Version of the file layout; :func:`load` refuses files from a newer one.
FORMAT_VERSION = 1
PathLike = Union[str, "os.PathLike[str]"]

#: kind -> (its class, the reader of a file's header and arrays); filled by :func:`register`
_KINDS: dict[str, tuple[type, Callable[[dict[str, Any], dict[str, np.ndarray]], Any]]] = {}


def register(cls: type, reader: Optional[Callable[[dict[str, Any], dict[str, np.ndarray]], Any]] = None) -> type:
    """Registers a result type under its class name: ``reader(header, arrays)`` rebuilds
    it from a file (default: ``cls.from_dict(header)``), and ``to_dict``/``from_dict``
    nest it inside other results (:func:`to_json`). Returns ``cls`` (usable as a class
    decorator)."""
    kind = cls.__name__
    if kind in _KINDS:
        old = _KINDS[kind][0]
        # the same class again (a module reloaded, a dataclass rebuilt with slots) replaces
        # itself; another class of the same name is refused
        if (old.__module__, old.__qualname__) != (cls.__module__, cls.__qualname__):
            raise ValueError(f"a result kind {kind!r} is registered already (by {old.__module__}.{old.__qualname__})")
    _KINDS[kind] = (cls, reader or (lambda head, arrays: cls.from_dict(head)))  # type: ignore[attr-defined]
    return cls


#: kind -> the module that registers it, for the kinds of modules that ``import
#: dampedra`` does not import (filled by the package)
_LAZY: dict[str, str] = {}


def register_lazily(kind: str, module: str) -> None:
    """Says that ``module`` registers ``kind`` when imported: :func:`load` and
    :func:`kinds` import it on demand."""
    _LAZY[kind] = module


def _known(kind: Any) -> bool:
    if not isinstance(kind, str):
        return False
    if kind not in _KINDS and kind in _LAZY:
        import importlib

        try:
            importlib.import_module(_LAZY[kind])
        except ImportError:  # its extra is not installed: not a kind here
            return False
    return kind in _KINDS


def kinds() -> tuple[str, ...]:
    """The result kinds a file can hold (the registered types with a ``save`` method; the
    others, such as :class:`dampedra.TeamGame`, only nest inside results), in
    registration order; those registered lazily last)."""
    for kind in list(_LAZY):
        _known(kind)
    return tuple(k for k, (cls, _) in _KINDS.items() if hasattr(cls, "save"))


_TAGS = ("__ndarray__", "__tuple__", "__items__", "__kind__")


def to_json(v: Any) -> Any:
    """A JSON-ready form of ``v`` that :func:`from_json` reads back bitwise: arrays keep
    their dtype and shape (``{"__ndarray__": dtype, "shape": ..., "data": ...}``), tuples
    stay tuples, dicts with other than string keys keep their keys, and registered
    results nest as ``{"__kind__": name, "fields": to_dict()}``. Raises TypeError for any
    other object."""
    if isinstance(v, np.ndarray):
        if v.dtype.kind not in "biuf" or (v.dtype.kind == "f" and v.dtype.itemsize > 8):
            raise TypeError(f"cannot store an array of dtype {v.dtype}")
        return {"__ndarray__": v.dtype.str, "shape": list(v.shape), "data": v.ravel().tolist()}
    if isinstance(v, np.generic):
        if v.dtype.kind not in "biuf" or (v.dtype.kind == "f" and v.dtype.itemsize > 8):
            raise TypeError(f"cannot store a number of dtype {v.dtype}")
        return v.item()
    if v is None or isinstance(v, (bool, int, float, str)):
        return v
    if isinstance(v, tuple):
        return {"__tuple__": [to_json(x) for x in v]}
    if isinstance(v, list):
        return [to_json(x) for x in v]
    if isinstance(v, dict):
        if all(isinstance(k, str) for k in v) and not any(t in v for t in _TAGS):
            return {k: to_json(x) for k, x in v.items()}
        return {"__items__": [[to_json(k), to_json(x)] for k, x in v.items()]}
    kind = type(v).__name__
    if kind in _KINDS and isinstance(v, _KINDS[kind][0]):
        return {"__kind__": kind, "fields": v.to_dict()}  # type: ignore[attr-defined]
    raise TypeError(f"cannot store a {kind} in a result file")


def from_json(v: Any) -> Any:
    """The object of a :func:`to_json` form."""
    if isinstance(v, list):
        return [from_json(x) for x in v]
    if not isinstance(v, dict):
        return v
    if "__ndarray__" in v:
        return np.array(v["data"], dtype=np.dtype(v["__ndarray__"])).reshape(v["shape"])
    if "__tuple__" in v:
        return tuple(from_json(x) for x in v["__tuple__"])
    if "__items__" in v:
        items = v["__items__"]
        if not isinstance(items, list) or not all(isinstance(kv, list) and len(kv) == 2 for kv in items):
            raise ValueError("a stored dict must be a list of [key, value] pairs")
        return {_hashable(from_json(k)): from_json(x) for k, x in items}
    if "__kind__" in v:
        kind = v["__kind__"]
        if not _known(kind):
            raise ValueError(f"unknown result kind {kind!r}; expected one of {kinds()}")
        if not isinstance(v.get("fields"), dict):
            raise ValueError(f"a stored {kind} needs a dict of fields")
        return _KINDS[kind][0].from_dict(v["fields"])  # type: ignore[attr-defined]
    return {k: from_json(x) for k, x in v.items()}


def _nested_kind(annotation: Any) -> Optional[tuple[str, str]]:
    """``(form, name)`` of a field annotation that may name a result kind: ``"X"``
    (``"one"``), ``Optional[X]`` (``"optional"``) or ``tuple[X, ...]`` (``"tuple"``)."""
    if not isinstance(annotation, str):
        annotation = getattr(annotation, "__name__", "")
    a = annotation.strip().strip("'\"")
    for prefix, form in (("Optional[", "optional"), ("tuple[", "tuple")):
        if a.startswith(prefix) and a.endswith("]"):
            inner = a[len(prefix):-1].strip()
            if form == "tuple":
                if not inner.endswith(", ..."):
                    return None
                inner = inner[:-5]
            return form, inner.strip().strip("'\"")
    return "one", a


def _check_nested(owner: str, name: str, annotation: Any, v: Any) -> None:
    """A field annotated with a registered result kind holds that kind (a hand-edited file
    gets its error here, naming the entry, not at first use)."""
    nk = _nested_kind(annotation)
    if nk is None or nk[1] not in _KINDS:
        return
    form, kind = nk
    cls = _KINDS[kind][0]
    if form == "optional" and v is None:
        return
    items = v if form == "tuple" and isinstance(v, tuple) else (v,)
    if form == "tuple" and not isinstance(v, tuple):
        raise ValueError(f"a {owner}'s entry {name!r} must be a tuple of stored {kind}s, got {type(v).__name__}")
    for x in items:
        if not isinstance(x, cls):
            raise ValueError(f"a {owner}'s entry {name!r} must hold a stored {kind}, got {type(x).__name__}")


def _hashable(k: Any) -> Any:
    return tuple(_hashable(x) for x in k) if isinstance(k, list) else k


class Record:
    """``to_dict``/``from_dict``/``save`` for a result dataclass whose fields are arrays,
    numbers, strings, tuples, lists and dicts of those, and other registered results. A
    subclass registers itself (:func:`register`), so :func:`dampedra.load` reads its
    files; its arrays are stored as ``.npz`` arrays, the rest in the JSON header."""

    def __init_subclass__(cls, **kw: Any) -> None:
        super().__init_subclass__(**kw)
        register(cls, cls._from_file)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (arrays with their dtype and shape); :meth:`from_dict` reads it
        back bitwise. A field that cannot be stored is a TypeError that names it."""
        return {f.name: self._field_json(f.name) for f in dataclasses.fields(self)  # type: ignore[arg-type]
                if f.init}

    def _field_json(self, name: str) -> Any:
        try:
            return to_json(getattr(self, name))
        except TypeError as exc:
            raise TypeError(f"{type(self).__name__}.{name}: {exc}") from None

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Any:
        """The result of a :meth:`to_dict` dict; a missing field is named."""
        if not isinstance(d, dict):
            raise TypeError(f"a {cls.__name__} dict must be a dict, got {type(d).__name__}")
        kw = {}
        for f in dataclasses.fields(cls):  # type: ignore[arg-type]
            if not f.init:
                continue
            if f.name in d:
                kw[f.name] = from_json(d[f.name])
                _check_nested(cls.__name__, f.name, f.type, kw[f.name])
            elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ValueError(f"a {cls.__name__} needs the entry {f.name!r}")
        return cls(**kw)

    def save(self, path: PathLike) -> None:
        """Writes the result to a self-describing ``.npz`` file (read it with
        :func:`dampedra.load`): its arrays bitwise, the rest in the JSON header."""
        arrays, fields = {}, {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            if not f.init:
                continue
            v = getattr(self, f.name)
            if isinstance(v, np.ndarray) and v.dtype.kind in "biuf" and v.dtype.itemsize <= 8:
                arrays[f.name] = v
            else:
                fields[f.name] = self._field_json(f.name)
        write(path, type(self).__name__, {"fields": fields}, arrays)

    @classmethod
    def _from_file(cls, head: dict[str, Any], arrays: dict[str, np.ndarray]) -> Any:
        stored = head.get("fields", {})
        if not isinstance(stored, dict):
            raise ValueError(f"a {cls.__name__} file needs a dict of fields, got {type(stored).__name__}")
        d = dict(stored)
        d.update({k: {"__ndarray__": v.dtype.str, "shape": list(v.shape), "data": v} for k, v in arrays.items()})
        return cls.from_dict(d)


def write(path: PathLike, kind: str, header: dict[str, Any], arrays: dict[str, np.ndarray]) -> None:
    """Writes ``arrays`` and the JSON ``header`` (plus format, kind and versions) to
    ``path``, which must end in ``.npz`` (numpy would otherwise append it)."""
    from . import __version__

    if not _known(kind) or not hasattr(_KINDS[kind][0], "save"):
        raise ValueError(f"kind must be one of {kinds()}, got {kind!r}")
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

    Returns the result as written (a :class:`dampedra.Solution`,
    :class:`dampedra.SimulationResult`, :class:`dampedra.RegionMap`,
    :class:`dampedra.MonteCarloResult`, or any other kind of :func:`kinds`); files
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
    # a kind a file can hold: registered with a save method (TeamGame only nests)
    if not isinstance(kind, str) or not _known(kind) or not hasattr(_KINDS[kind][0], "save"):
        raise ValueError(f"{os.fspath(path)}: unknown result kind {kind!r}; expected one of {kinds()}")
    return _KINDS[kind][1](head, arrays)


def require_pandas(what: str) -> Any:
    """``pandas``, or an ImportError that says how to install it."""
    try:
        import pandas
    except ImportError:
        raise ImportError(f"{what} needs pandas: pip install 'dampedra[table]' (or pip install pandas)") from None
    return pandas
