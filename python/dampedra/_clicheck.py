"""Checks the command line makes before any work: argument types, output paths, optional
dependencies and resource estimates. Every failure is a :class:`CliError` (or an
``argparse.ArgumentTypeError``) whose one-line message names the flag."""

from __future__ import annotations

import argparse
import decimal
import importlib.util
import math
import os
import re
import tempfile
from typing import Optional, Sequence

__all__ = [
    "CliError", "FIGURE_FORMATS", "available_memory", "check_memory", "finite_float", "input_file",
    "nonnegative_float", "nonnegative_int", "output_dir", "output_file", "positive_float", "positive_int", "count",
    "require", "scheduler_address", "seed", "dpi", "positive_times",
]

#: File extensions matplotlib writes with its default backends.
FIGURE_FORMATS = ("png", "pdf", "svg", "svgz", "eps", "ps", "jpg", "jpeg", "tif", "tiff", "webp", "pgf", "raw",
                  "rgba")

#: Largest accepted ``--n``.
MAX_COUNT = 10**12


class CliError(Exception):
    """A bad command-line value: printed as ``dampedra <command>: error: ...`` with exit status 2."""


# ----------------------------------------------------------------------------- argument types


def finite_float(text: str) -> float:
    """A finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    if abs(v) > 1e150:
        raise argparse.ArgumentTypeError(f"must be at most 1e150 in magnitude (rescale the units), got {text!r}")
    return v


def positive_float(text: str) -> float:
    """A finite number > 0."""
    v = finite_float(text)
    if not v > 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return v


def nonnegative_float(text: str) -> float:
    """A finite number >= 0."""
    v = finite_float(text)
    if not v >= 0.0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return v


def _integer(text: str) -> int:
    try:
        return int(text.strip())
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None


def positive_int(text: str) -> int:
    """An integer >= 1."""
    v = _integer(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def nonnegative_int(text: str) -> int:
    """An integer >= 0."""
    v = _integer(text)
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return v


def seed(text: str) -> int:
    """A non-negative integer of any size (``1_000`` allowed), kept exact."""
    return nonnegative_int(text)


def count(text: str) -> int:
    """A positive whole number, also written ``1e6`` or ``1_000_000`` (``1.5`` rejected)."""
    t = text.strip().replace("_", "")
    try:
        d = decimal.Decimal(t)
    except decimal.InvalidOperation:
        raise argparse.ArgumentTypeError(f"expected a whole number such as 1000000, 1_000_000 or 1e6, got {text!r}") \
            from None
    if not d.is_finite() or d != d.to_integral_value():
        raise argparse.ArgumentTypeError(f"expected a whole number (integers only), got {text!r}")
    if d < 1:
        raise argparse.ArgumentTypeError(f"expected a positive whole number, got {text!r}")
    if d > MAX_COUNT:
        raise argparse.ArgumentTypeError(f"at most {MAX_COUNT:.0e} states, got {text!r}")
    return int(d)


def dpi(text: str) -> int:
    """Figure resolution in dots per inch, 1 to 2400."""
    v = _integer(text)
    if not 1 <= v <= 2400:
        raise argparse.ArgumentTypeError(f"expected dots per inch between 1 and 2400, got {text!r}")
    return v


def positive_times(text: str) -> list:
    """Comma-separated finite times > 0."""
    out = []
    for part in text.split(","):
        if not part.strip():
            continue
        try:
            v = float(part)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected comma-separated times, got {text!r}") from None
        if not (math.isfinite(v) and v > 0.0):
            raise argparse.ArgumentTypeError(f"times must be finite and > 0, got {part.strip()!r}")
        out.append(v)
    if not out:
        raise argparse.ArgumentTypeError(f"expected at least one time, got {text!r}")
    return out


# ----------------------------------------------------------------------------- paths


def _probe_writable(directory: str) -> Optional[str]:
    """None when a file can be created in ``directory`` (tried and removed), else why not."""
    try:
        fd, name = tempfile.mkstemp(prefix=".dampedra-probe-", dir=directory)
    except OSError as exc:
        return exc.strerror or str(exc)
    os.close(fd)
    try:
        os.unlink(name)
    except OSError:  # pragma: no cover
        pass
    return None


def output_file(path: str, flag: str, extensions: Sequence[str], what: str = "file") -> str:
    """``path`` ends with one of ``extensions``, is not a directory, and its directory
    exists and is writable."""
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    if ext not in extensions:
        shown = ", ".join("." + e for e in extensions)
        raise CliError(f"{flag}: cannot write a {what} as {path!r}: the extension must be one of {shown}")
    if os.path.isdir(path):
        raise CliError(f"{flag}: {path!r} is a directory, expected a {what} path")
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise CliError(f"{flag}: {path!r} exists and cannot be overwritten")
    directory = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(directory):
        raise CliError(f"{flag}: the directory {os.path.dirname(path) or '.'!r} of {path!r} does not exist")
    why = _probe_writable(directory)
    if why is not None:
        raise CliError(f"{flag}: cannot write into the directory of {path!r}: {why}")
    return path


def output_dir(path: str, flag: str) -> str:
    """``path`` is a writable directory, or a missing one inside the current directory
    whose nearest existing parent is a writable directory (the command creates it, with its
    missing parents). A missing directory outside the current one is refused: it is never
    created unasked (``mkdir -p`` it first)."""
    p = os.path.abspath(path)
    if os.path.exists(p) and not os.path.isdir(p):
        raise CliError(f"{flag}: {path!r} exists and is not a directory")
    probe = p
    while not os.path.exists(probe):
        parent = os.path.dirname(probe)
        if parent == probe:  # pragma: no cover
            break
        probe = parent
    if not os.path.isdir(probe):
        raise CliError(f"{flag}: cannot create {path!r}: {probe!r} is not a directory")
    if probe != p:
        here = os.path.realpath(os.getcwd())
        # the missing part as it will be created: below the real path of its existing parent
        will_be = os.path.join(os.path.realpath(probe), os.path.relpath(p, probe))
        if os.path.commonpath([here, will_be]) != here:
            raise CliError(f"{flag}: the directory {path!r} does not exist; only directories inside the current "
                           f"one are created (create it first: mkdir -p {path})")
    why = _probe_writable(probe)
    if why is not None:
        raise CliError(f"{flag}: cannot write into {path!r} ({probe}: {why})")
    return path


def input_file(path: str, flag: str) -> str:
    """``path`` is a readable file."""
    if not os.path.isfile(path):
        raise CliError(f"{flag}: no such file: {path!r}")
    if not os.access(path, os.R_OK):
        raise CliError(f"{flag}: cannot read {path!r}")
    return path


# ----------------------------------------------------------------------------- dependencies and resources

#: Optional dependency -> the extra that installs it.
EXTRAS = {"matplotlib": "plot", "dask": "dask", "distributed": "dask", "cma": "analysis", "scipy": "teams",
          "pandas": "table", "pyarrow": "runs"}


def require(module: str, who: str) -> None:
    """``module`` is importable, or a CliError saying that ``who`` needs it and how to
    install it."""
    try:
        found = importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):  # pragma: no cover
        found = False
    if not found:
        extra = EXTRAS.get(module)
        how = f"pip install 'dampedra[{extra}]'" if extra else f"pip install {module}"
        raise CliError(f"{who} needs {module}, which is not installed: {how}")


def available_memory() -> Optional[int]:
    """Bytes of memory available to a new allocation (``MemAvailable`` of /proc/meminfo,
    else physical memory), or None when unknown."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):  # pragma: no cover
        return None


def _gib(n: float) -> str:
    return f"{n / 2**30:.2f} GiB"


def check_memory(need: float, flag: str, force: bool, what: str) -> None:
    """``need`` bytes fit in the available memory, or a CliError naming ``flag`` (unless
    ``force``)."""
    have = available_memory()
    if force or have is None or need <= have:
        return
    raise CliError(f"{flag}: {what} needs about {_gib(need)} of memory, more than the {_gib(have)} available "
                   "(lower it, or pass --force to try anyway)")


_SCHEMES = ("tcp", "tls", "inproc", "ucx", "ws", "wss")


def scheduler_address(text: str) -> str:
    """A Dask scheduler address: ``[scheme://]host:port`` (scheme tcp, tls, ucx, ws, wss)
    or ``inproc://...``."""
    t = text.strip()
    rest = t
    if "://" in t:
        scheme, rest = t.split("://", 1)
        if scheme not in _SCHEMES:
            raise CliError(f"--scheduler: unknown protocol {scheme!r} in {text!r} (expected one of "
                           f"{', '.join(s + '://' for s in _SCHEMES)})")
        if scheme == "inproc":
            return t
    m = re.fullmatch(r"(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.\-]+):(\d{1,5})", rest)
    if m is None or not 1 <= int(m.group(2)) <= 65535:
        raise CliError(f"--scheduler: {text!r} is not a scheduler address; expected HOST:PORT or "
                       "tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786")
    return t
