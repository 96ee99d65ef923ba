"""Run directories: long batch runs written chunk by chunk as Apache Parquet, so that a
run that stops (Ctrl-C, a killed process, a lost machine or Dask worker) resumes where
it stopped and loses nothing it had finished.

Layout of a run directory::

    run-dir/
      manifest.json          the run's kind and settings, written once before any chunk
      chunk-000000.parquet   the rows of chunk 0, complete
      chunk-000001.parquet
      ...

A chunk is written to a temporary name in the same directory, flushed to disk and
renamed (an atomic replace on POSIX and Windows): a file under its final name is always
whole, and a partial file is never read. Temporary files left by a killed run are
removed when the run resumes. The manifest holds everything the results depend on
(settings, seed, sampler, chunk size, package version); resuming with anything else is
refused with a :class:`RunDirectoryError` that names the setting.

:func:`run_chunks` is the one driver of chunked work for :func:`dampedra.monte_carlo`
and :func:`dampedra.monte_carlo_teams`: it skips the chunks a run directory already
holds, computes the others here or as Dask tasks (with retries; a worker that dies is
replaced by the scheduler, and its chunks are computed again elsewhere), writes each
finished chunk at once, and shows chunks done, states per second and the time left.
"""

from __future__ import annotations

import json
import os
import uuid
from pathlib import Path
from typing import Any, Callable, Optional, Union

from . import _core

__all__ = ["RUN_FORMAT", "RUN_FORMAT_VERSION", "RunDirectoryError", "RunStore", "run_chunks", "require_pyarrow"]

#: The ``format`` entry of a run manifest.
RUN_FORMAT = "dampedra-run"
#: Version of the run-directory layout; a newer one is refused.
RUN_FORMAT_VERSION = 1
MANIFEST = "manifest.json"
#: Readers of the whole result of a run directory, by kind, registered by the modules
#: that write them: ``reader(run, partial) -> result``.
RUN_RESULTS: dict = {}

PathLike = Union[str, "os.PathLike[str]"]


class RunDirectoryError(_core.InvalidArgumentError):
    """A run directory that cannot be used for this call: written by a run with other
    settings (``setting`` names the first that differs), not a run directory, or holding
    a damaged chunk."""

    def __init__(self, message: str, setting: Optional[str] = None):
        super().__init__(message)
        self.setting = setting


def require_pyarrow(what: str):
    """``pyarrow`` (and ``pyarrow.parquet``), or an ImportError that says how to get it."""
    try:
        import pyarrow
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        raise ImportError(f"{what} writes Apache Parquet and needs pyarrow: pip install 'dampedra[runs]'") from None
    return pyarrow


def _jsonable(value: Any) -> Any:
    """``value`` as it reads back from JSON (tuples become lists), for comparisons."""
    return json.loads(json.dumps(value))


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory handles
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


class RunStore:
    """One run directory: its manifest and its finished chunks.

    Parameters
    ----------
    path : str or path-like
        The directory (created when missing).
    kind : str
        What the run computes (``"MonteCarloResult"``, ``"TeamMonteCarloResult"``).
    settings : dict
        Everything the rows depend on, JSON-ready; compared key by key on resume.
    bounds : list of (start, stop)
        The chunks' row ranges.
    resume : bool
        Continue a run the directory already holds (with the same settings); when false,
        a directory that holds a run is refused.
    """

    def __init__(self, path: PathLike, kind: str, settings: dict, bounds: list, *, resume: bool = True):
        require_pyarrow("a run directory")
        self.path = Path(os.fspath(path))
        self.kind = kind
        self.bounds = list(bounds)
        self.settings = _jsonable(settings)
        n = self.bounds[-1][1] if self.bounds else 0
        chunk = self.bounds[0][1] - self.bounds[0][0] if self.bounds else 0
        self.manifest = {
            "format": RUN_FORMAT, "format_version": RUN_FORMAT_VERSION, "kind": kind,
            "dampedra_version": _package_version(), "n": n, "chunk_size": chunk, "chunks": len(self.bounds),
            "settings": self.settings,
        }
        if self.path.exists() and not self.path.is_dir():
            raise RunDirectoryError(f"out: {self.path} exists and is not a directory", "out")
        mpath = self.path / MANIFEST
        if mpath.exists():
            old = read_manifest(self.path)
            self._check_same(old)
            self.resumed = True
            if not resume and self.finished():
                raise RunDirectoryError(
                    f"out: {self.path} already holds {len(self.finished())} finished chunks of this run; resume it "
                    "(resume=True, or --resume) or choose another directory", "resume")
        else:
            if self.path.exists() and any(".tmp-" not in p.name for p in self.path.iterdir()):
                raise RunDirectoryError(f"out: {self.path} is not empty and holds no {MANIFEST}; "
                                        "a run directory must be new or one written by a run", "out")
            self.path.mkdir(parents=True, exist_ok=True)
            _atomic_write_text(mpath, json.dumps(self.manifest, indent=1))
            self.resumed = False
        for stale in self.path.glob("*.tmp-*"):  # left by a killed run: never read, removed
            try:
                stale.unlink()
            except OSError:  # pragma: no cover - another process's file being renamed
                pass

    def _check_same(self, old: dict) -> None:
        if old.get("kind") != self.kind:
            raise RunDirectoryError(f"out: {self.path} holds a run of {old.get('kind')!r}, not {self.kind!r}", "kind")
        for key in ("n", "chunk_size", "dampedra_version"):
            if old.get(key) != self.manifest[key]:
                raise RunDirectoryError(
                    f"out: {self.path} was written with {key} = {old.get(key)!r}; this call has {key} = "
                    f"{self.manifest[key]!r} (use the same {key}, or another directory)", key)
        before = old.get("settings", {})
        for key in sorted(set(before) | set(self.settings)):
            if before.get(key) != self.settings.get(key):
                raise RunDirectoryError(
                    f"out: {self.path} was written with {key} = {before.get(key)!r}; this call has {key} = "
                    f"{self.settings.get(key)!r} (use the same {key}, or another directory)", key)

    def chunk_path(self, i: int) -> Path:
        return self.path / f"chunk-{i:06d}.parquet"

    def has(self, i: int) -> bool:
        return self.chunk_path(i).is_file()

    def finished(self) -> list:
        """Indices of the chunks on disk."""
        return [i for i in range(len(self.bounds)) if self.has(i)]

    def write(self, i: int, table: Any) -> None:
        """Writes chunk ``i`` (a ``pyarrow.Table`` with a ``row`` column) atomically."""
        import pyarrow.parquet as pq

        final = self.chunk_path(i)
        tmp = final.with_name(f"{final.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}")
        try:
            pq.write_table(table, tmp)
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, final)
        finally:
            if tmp.exists():
                tmp.unlink()
        _fsync_dir(self.path)

    def read(self, i: int, columns: Optional[list] = None) -> Any:
        """Chunk ``i`` as a ``pyarrow.Table``, checked against its row range."""
        return read_chunk(self.chunk_path(i), self.bounds[i], columns)


def read_chunk(path: Path, bounds: tuple, columns: Optional[list] = None) -> Any:
    import pyarrow.parquet as pq

    a, b = bounds
    try:
        cols = None if columns is None else list(dict.fromkeys(["row", *columns]))
        table = pq.read_table(path, columns=cols)
    except Exception as exc:
        raise RunDirectoryError(f"{path}: not a readable chunk ({type(exc).__name__}: {exc}); delete it and resume "
                                "to compute it again", "chunk") from None
    rows = table.column("row")
    if table.num_rows != b - a or (b > a and (rows[0].as_py() != a or rows[-1].as_py() != b - 1)):
        raise RunDirectoryError(f"{path}: holds {table.num_rows} rows, not rows {a}:{b}; delete it and resume",
                                "chunk")
    return table


def read_manifest(path: PathLike) -> dict:
    """The manifest of the run directory ``path``, checked."""
    mpath = Path(os.fspath(path)) / MANIFEST
    try:
        manifest = json.loads(mpath.read_text())
    except FileNotFoundError:
        raise RunDirectoryError(f"{path}: not a run directory (no {MANIFEST})", "out") from None
    except (OSError, ValueError) as exc:
        raise RunDirectoryError(f"{mpath}: unreadable manifest ({exc})", "out") from None
    if not isinstance(manifest, dict) or manifest.get("format") != RUN_FORMAT:
        raise RunDirectoryError(f"{mpath}: not a dampedra run manifest", "out")
    for key in ("format_version", "n", "chunk_size", "chunks"):
        v = manifest.get(key)
        if isinstance(v, bool) or not isinstance(v, int) or v < (0 if key == "n" else 1):
            raise RunDirectoryError(f"{mpath}: the manifest's {key!r} must be a positive integer, got {v!r}", key)
    if manifest["format_version"] > RUN_FORMAT_VERSION:
        raise RunDirectoryError(f"{mpath}: written by a newer dampedra (run format "
                                f"{manifest.get('format_version')}); upgrade to read it", "format_version")
    if not isinstance(manifest.get("settings"), dict) or not isinstance(manifest.get("kind"), str):
        raise RunDirectoryError(f"{mpath}: the manifest needs 'kind' and 'settings'", "out")
    return manifest


def chunk_bounds(n: int, chunk_size: int) -> list:
    """The row ranges of ``n`` rows in chunks of ``chunk_size``."""
    return [(s, min(n, s + chunk_size)) for s in range(0, n, chunk_size)]


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _package_version() -> str:
    from . import __version__

    return str(__version__)


def run_chunks(bounds: list, task: Callable, args: tuple, on_part: Callable[[int, Any], None], *,
               store: Optional[RunStore] = None, to_table: Optional[Callable] = None,
               from_table: Optional[Callable] = None, client: Any = None, progress: bool = True,
               desc: str = "chunks", unit: str = "state", retries: int = 2, key: str = "dampedra",
               stop_on_error: bool = False) -> dict:
    """Runs ``task(a, b, *args)`` for every chunk ``(a, b)`` of ``bounds`` and hands each
    part to ``on_part(i, part)`` (in completion order; the caller places it).

    With a ``store``, chunks already on disk are read back (``from_table``) instead of
    computed, and each computed part is written (``to_table(part, a, b)``) before it is
    handed on, so an interruption at any point loses no finished chunk. With a Dask
    ``client`` the missing chunks are tasks with ``retries``; results come back to this
    process, which writes them (no shared file system needed).

    Returns ``{chunk index: ((a, b), error text)}`` of the chunks whose task raised; the
    others are finished. With ``stop_on_error`` the first error is raised instead (the
    chunks finished before it are kept in the store). KeyboardInterrupt propagates after cancelling the pending tasks.
    """
    todo = []
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=bounds[-1][1] if bounds else 0, unit=unit, unit_scale=True, desc=desc, leave=False)
    done = 0

    def advance(i: int) -> None:
        nonlocal done
        done += 1
        if bar is not None:
            bar.update(bounds[i][1] - bounds[i][0])
            bar.set_postfix_str(f"chunk {done}/{len(bounds)}", refresh=False)

    failed: dict = {}
    try:
        for i, (a, b) in enumerate(bounds):
            if store is not None and store.has(i):
                assert from_table is not None
                on_part(i, from_table(store.read(i)))
                if bar is not None:  # resumed rows are not counted in the rate
                    bar.n += b - a
                    bar.last_print_n = bar.n
                done += 1
            else:
                todo.append(i)
        if bar is not None and done:
            bar.set_postfix_str(f"chunk {done}/{len(bounds)} (resumed)", refresh=True)

        def finish(i: int, part: Any) -> None:
            if store is not None:
                assert to_table is not None
                store.write(i, to_table(part, *bounds[i]))
            on_part(i, part)
            advance(i)

        if client is None:
            for i in todo:
                try:
                    part = task(*bounds[i], *args)
                except Exception as exc:  # a failing chunk must not lose the others
                    if stop_on_error:
                        raise
                    failed[i] = (bounds[i], f"{type(exc).__name__}: {exc}")
                    continue
                finish(i, part)
        elif todo:
            from dask.distributed import as_completed

            stamp = uuid.uuid4().hex[:12]
            futures = {client.submit(task, *bounds[i], *args, key=f"{key}-{stamp}-{i}", pure=False,
                                     retries=retries): i for i in todo}
            try:
                for f in as_completed(list(futures)):
                    i = futures[f]
                    try:
                        part = f.result()
                    except Exception as exc:  # errors travel back from the workers
                        if stop_on_error:
                            raise
                        failed[i] = (bounds[i], f"{type(exc).__name__}: {exc}")
                        continue
                    finally:
                        f.release()
                    finish(i, part)
            except BaseException:
                client.cancel(list(futures))
                raise
    finally:
        if bar is not None:
            bar.close()
    return failed
