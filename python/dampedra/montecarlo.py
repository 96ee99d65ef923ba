"""Batch solving and Monte Carlo over random initial states, locally or on Dask.

* :func:`solve_batch` solves an ``(N, 8)`` array of states ``(xA, yA, vxA, vyA, xD, yD,
  vxD, vyD)`` in the Rust core, in parallel with the GIL released; each row equals
  ``Game(...).solve()`` of that row, bitwise, whatever the thread count or chunking.
* :func:`monte_carlo` draws states from a sampler and solves them chunk by chunk, on this
  machine or on the workers of a ``dask.distributed.Client``.

Reproducibility: states are drawn in fixed blocks of :data:`SAMPLE_BLOCK` rows, block
``b`` from ``numpy.random.default_rng(SeedSequence(seed, spawn_key=(b,)))``. A chunk
draws the blocks it covers, so the states (and so every result) depend only on the seed,
never on ``chunk_size`` or on which worker ran what.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass, field
from statistics import NormalDist
from typing import Any, Callable, Optional, Union

import numpy as np

from . import _core
from ._validate import (
    MAX_MAGNITUDE,
    MagnitudeError,
    NonFiniteError,
    OutOfRangeError,
    ShapeError,
    as_float_array,
    box_bounds,
    confidence_level,
    finite_scalar,
    named_error,
    nonnegative_int,
    positive_int,
    same_point_error,
    vector2,
)
from .persist import Record, register
from .solve import CAVEATS, OUTCOMES, RESIDUAL_NAMES, RESIDUAL_STEP, STRATEGIES, WINNER_CODES, WINNERS, caveat_names

__all__ = [
    "BatchResult",
    "ResidualBatch",
    "isaacs_residual_batch",
    "BoxSampler",
    "DiskSampler",
    "MonteCarloError",
    "MonteCarloResult",
    "MonteCarloRun",
    "MonteCarloStats",
    "MonteCarloSummary",
    "RUN_COLUMNS",
    "SAMPLE_BLOCK",
    "SUMMARY_QUANTILES",
    "VALUE_EDGES",
    "load_run",
    "STATE_COLUMNS",
    "BATCH_COLUMNS",
    "monte_carlo",
    "solve_batch",
]

#: Rows per independently seeded block of samples.
SAMPLE_BLOCK = 1 << 14
#: Outcome and strategy code of a row that was not solved (its chunk failed): a code
#: the core gives no outcome or strategy (the core's codes are the indices of
#: :data:`dampedra.solve.WINNERS` and :data:`dampedra.solve.STRATEGIES`).
UNSOLVED = 255
#: Default rows per chunk of work.
DEFAULT_CHUNK = 1 << 15


def _names(names: tuple[str, ...]) -> np.ndarray:
    """``names`` indexed by code, with ``"failed"`` for every other ``uint8`` code (the rows
    of failed chunks, :data:`UNSOLVED`)."""
    return np.array(names + ("failed",) * (256 - len(names)), dtype=object)


def check_game_constants(attacker_accel: Any, defender_accel: Any, damping: Any, target: Any):
    """The constants of many games ``(u_A, u_D, mu, target)``, checked (typed errors that
    name the argument; the thrust order and the bounds' limits by the core's own rule,
    :class:`dampedra.ThrustOrderError`)."""
    ua = finite_scalar(attacker_accel, "attacker_accel", positive=True)
    ud = finite_scalar(defender_accel, "defender_accel", positive=True)
    mu = finite_scalar(damping, "damping", nonnegative=True)
    tg = vector2(target, "target")
    try:  # the core's rule, told in these arguments' names
        _core.check_game(((0.0, 0.0), (0.0, 0.0), ua), ((1.0, 0.0), (0.0, 0.0), ud), mu, tg)
    except _core.ThrustOrderError:
        raise named_error(_core.ThrustOrderError(f"attacker_accel must be below defender_accel (got u_A = {ua}, "
                                                 f"u_D = {ud})"), "attacker_accel") from None
    return ua, ud, mu, tg


def _check_states(states: Any, name: str = "states", offset: int = 0) -> np.ndarray:
    """Validated C-contiguous float64 ``(N, 8)`` states; row numbers in errors are
    reported plus ``offset`` (for the rows of a chunk)."""
    arr = as_float_array(states, name)
    if arr.ndim != 2 or arr.shape[1] != 8:
        raise named_error(ShapeError(f"{name} must have shape (N, 8) = (xA, yA, vxA, vyA, xD, yD, vxD, vyD) per row, "
                                     f"got {arr.shape}"), name)
    bad = ~np.all(np.isfinite(arr), axis=1)
    if bad.any():
        rows = np.nonzero(bad)[0] + offset
        shown = ", ".join(str(int(r)) for r in rows[:10]) + (", ..." if rows.size > 10 else "")
        raise named_error(NonFiniteError(f"{name} has {rows.size} row(s) with NaN or infinite values: rows {shown}"),
                          name)
    big = np.abs(arr).max(axis=1) > MAX_MAGNITUDE if arr.size else np.zeros(0, bool)
    if big.any():
        rows = np.nonzero(big)[0] + offset
        raise named_error(MagnitudeError(f"{name} rows {', '.join(str(int(r)) for r in rows[:10])} exceed "
                                         f"{MAX_MAGNITUDE:g} in magnitude (rescale the units)"), name)
    same = np.all(arr[:, 0:2] == arr[:, 4:6], axis=1) if arr.size else np.zeros(0, bool)
    if same.any():
        row = int(np.nonzero(same)[0][0])
        raise named_error(same_point_error(tuple(arr[row, 0:2]), f" of {name} row {row + offset}"
                                           f"{f' (and {int(same.sum()) - 1} more)' if same.sum() > 1 else ''}"),
                          name)
    return arr


@dataclass(frozen=True, eq=False)
class BatchResult(Record):
    """Solutions of many states (arrays of length N).

    Attributes
    ----------
    outcome : ndarray of uint8
        1 where the attacker wins, 0 where the defender wins (names in :data:`OUTCOMES`).
    strategy : ndarray of uint8
        0 target, 1 ADR, 2 MRR (names in :data:`STRATEGIES`).
    value, terminal_time : ndarray of float64
    terminal_point : ndarray of float64, shape (N, 2)
    caveats : ndarray of uint8
        Bit mask of the certificate's caveats (bit ``i``: :data:`dampedra.CAVEATS` ``[i]``;
        0: certified). :meth:`caveat_names` turns one entry into names.
    """

    outcome: np.ndarray
    strategy: np.ndarray
    value: np.ndarray
    terminal_point: np.ndarray
    terminal_time: np.ndarray
    caveats: np.ndarray

    @property
    def certified(self) -> np.ndarray:
        """Boolean array: the paper's theory vouches for the row (no caveat)."""
        return self.caveats == 0

    @staticmethod
    def caveat_names(mask: int) -> tuple:
        """The caveat names of one entry of :attr:`caveats`."""
        return caveat_names(mask)

    def caveat_counts(self) -> dict:
        """Number of rows carrying each caveat, in the order of :data:`dampedra.CAVEATS`."""
        return {name: int(np.count_nonzero(self.caveats >> i & 1)) for i, name in enumerate(CAVEATS)}

    def __len__(self) -> int:
        return int(self.value.shape[0])

    @property
    def attacker_wins(self) -> np.ndarray:
        return self.outcome == WINNER_CODES["attacker"]

    def outcome_names(self) -> np.ndarray:
        """``"attacker_wins"`` / ``"defender_wins"`` per row."""
        return np.array(OUTCOMES, dtype=object)[self.outcome]

    def winner_names(self) -> np.ndarray:
        """``"attacker"`` / ``"defender"`` per row (``"failed"`` for rows of failed chunks),
        the values of :attr:`dampedra.Solution.winner`."""
        return _names(WINNERS)[self.outcome]

    def strategy_names(self) -> np.ndarray:
        """``"target"`` / ``"ADR"`` / ``"MRR"`` per row (``"failed"`` for failed rows)."""
        return _names(STRATEGIES)[self.strategy]

    def summary(self) -> str:
        """The win rate, the certified share and the caveats of the rows, as text."""
        counts = ", ".join(f"{k} {v}" for k, v in self.caveat_counts().items() if v) or "none"
        return f"{self!r}; caveats: {counts}"

    def __repr__(self) -> str:
        n = len(self)
        ok = self.outcome != UNSOLVED
        m = int(ok.sum())
        rate = float(np.mean(self.outcome[ok] == WINNER_CODES["attacker"])) if m else float("nan")
        cert = float(np.mean(self.caveats[ok] == 0)) if m else float("nan")
        extra = "" if m == n else f", {n - m} failed"
        return (f"{type(self).__name__}({n:,} states: attacker win rate {rate:.4f}, certified {cert:.2%}"
                f"{extra}{self._repr_extra()})")

    def _repr_extra(self) -> str:
        return ""

    def to_dataframe(self):
        """One row per state (``pandas`` needed); columns :data:`BATCH_COLUMNS`:
        ``winner`` (``"attacker"``, ``"defender"``, or ``"failed"`` for rows of failed
        chunks), ``strategy`` (``"target"``, ``"ADR"``, ``"MRR"``), ``value``,
        ``terminal_x``, ``terminal_y``, ``terminal_time``, ``certified`` (bool) and
        ``caveats`` (the names joined by ``";"``, empty when certified); a
        :class:`MonteCarloResult` starts with the eight state columns
        :data:`STATE_COLUMNS`."""
        from .persist import require_pandas

        pd = require_pandas(f"{type(self).__name__}.to_dataframe")
        return pd.DataFrame(self._columns())

    def _columns(self) -> dict[str, Any]:
        names = {int(m): ";".join(caveat_names(int(m))) for m in np.unique(self.caveats)}
        return {
            "winner": self.winner_names(),
            "strategy": self.strategy_names(),
            "value": self.value,
            "terminal_x": self.terminal_point[:, 0],
            "terminal_y": self.terminal_point[:, 1],
            "terminal_time": self.terminal_time,
            "certified": self.caveats == 0,
            "caveats": np.array([names[int(m)] for m in self.caveats], dtype=object),
        }


#: State columns of tables (``solve --csv`` input, :meth:`MonteCarloResult.to_dataframe`),
#: the order of a row of :func:`solve_batch`'s ``states``.
STATE_COLUMNS = ("attacker_x", "attacker_y", "attacker_vx", "attacker_vy",
                 "defender_x", "defender_y", "defender_vx", "defender_vy")
#: Result columns of :meth:`BatchResult.to_dataframe` (and of ``solve --csv`` output).
BATCH_COLUMNS = ("winner", "strategy", "value", "terminal_x", "terminal_y", "terminal_time", "certified", "caveats")
#: Arrays of a :class:`MonteCarloResult` file and their dtypes.
MC_ARRAYS = {"states": np.float64, "outcome": np.uint8, "strategy": np.uint8, "value": np.float64,
             "terminal_point": np.float64, "terminal_time": np.float64, "caveats": np.uint8}


def _batch_args(states: Any, attacker_accel: Any, defender_accel: Any, damping: Any, target: Any, include_r_iii: Any,
                threads: Any):
    """The checked arguments of a batch over states: ``(states, u_A, u_D, mu, target,
    include_r_iii, threads)``, threads 0 for all cores."""
    ua, ud, mu, tg = check_game_constants(attacker_accel, defender_accel, damping, target)
    if not isinstance(include_r_iii, (bool, np.bool_)):
        raise TypeError(f"include_r_iii must be a bool, got {type(include_r_iii).__name__}")
    arr = _check_states(states)
    thr = positive_int(threads, "threads", allow_none=True) or 0
    return arr, ua, ud, mu, tg, bool(include_r_iii), thr


def _solve_rows(states: np.ndarray, ua: float, ud: float, mu: float, target, include_r_iii: bool, threads: int):
    return _core.solve_batch(states, ua, ud, mu, tuple(target), include_r_iii, threads)


def solve_batch(
    states: Any,
    attacker_accel: float,
    defender_accel: float,
    damping: float,
    target: Any = (0.0, 0.0),
    *,
    include_r_iii: bool = True,
    threads: Optional[int] = None,
) -> BatchResult:
    """Solves every row of ``states`` (shape ``(N, 8)``) with the given game constants.

    Each row equals ``Game(Player(row[0:2], row[2:4], attacker_accel), Player(row[4:6],
    row[6:8], defender_accel), damping, target).solve(include_r_iii)``, bitwise.
    """
    arr, ua, ud, mu, tg, r3, thr = _batch_args(states, attacker_accel, defender_accel, damping, target, include_r_iii,
                                               threads)
    o, s, v, p, t, c = _solve_rows(arr, ua, ud, mu, tg, r3, thr)
    return BatchResult(o, s, v, p, t, c)


@dataclass(frozen=True, eq=False)
class ResidualBatch(Record):
    """The Isaacs residual of V at many states (see :class:`dampedra.IsaacsResidual`):
    ``verdict`` codes into :data:`dampedra.RESIDUAL_NAMES`, ``value`` (H), ``bound`` and
    ``gradient`` (shape ``(N, 8)``), NaN where the verdict is "jump" or "attacker_wins"."""

    verdict: np.ndarray
    value: np.ndarray
    bound: np.ndarray
    gradient: np.ndarray

    def __len__(self) -> int:
        return len(self.verdict)

    @property
    def verdicts(self) -> np.ndarray:
        """The verdicts by name."""
        return np.array(RESIDUAL_NAMES, dtype=object)[self.verdict]

    def counts(self) -> dict:
        """How many states have each verdict."""
        return {name: int(np.sum(self.verdict == k)) for k, name in enumerate(RESIDUAL_NAMES)}

    def summary(self) -> str:
        """One line: the count of each verdict."""
        return f"Isaacs residual of {len(self)} states: " + ", ".join(f"{k} {v}" for k, v in self.counts().items())

    def __repr__(self) -> str:
        return f"ResidualBatch({len(self)} states: {self.counts()})"


def isaacs_residual_batch(
    states: Any,
    attacker_accel: float,
    defender_accel: float,
    damping: float,
    target: Any = (0.0, 0.0),
    *,
    include_r_iii: bool = True,
    step: float = RESIDUAL_STEP,
    threads: Optional[int] = None,
) -> ResidualBatch:
    """The Isaacs residual of V at every row of ``states`` (shape ``(N, 8)``), in parallel
    in the core; each row as ``Game(...).isaacs_residual(include_r_iii, step)`` gives it
    (33 solves a row)."""
    arr, ua, ud, mu, tg, r3, thr = _batch_args(states, attacker_accel, defender_accel, damping, target, include_r_iii,
                                               threads)
    h = finite_scalar(step, "step", positive=True)
    v, r, b, g = _core.isaacs_residual(arr, ua, ud, mu, (float(tg[0]), float(tg[1])), r3, h, thr)
    return ResidualBatch(v, r, b, g)


# ------------------------------------------------------------------------------ samplers


@dataclass(frozen=True)
class BoxSampler:
    """Uniform initial states in boxes.

    Defaults: attacker position in ``[-2, 2]^2``, defender position in ``[-2, 2]^2``, both
    velocities in ``[-1, 1]^2``.
    """

    attacker_position: tuple = ((-2.0, 2.0), (-2.0, 2.0))
    defender_position: tuple = ((-2.0, 2.0), (-2.0, 2.0))
    attacker_velocity: tuple = ((-1.0, 1.0), (-1.0, 1.0))
    defender_velocity: tuple = ((-1.0, 1.0), (-1.0, 1.0))

    def __post_init__(self) -> None:
        for name in ("attacker_position", "defender_position", "attacker_velocity", "defender_velocity"):
            box = box_bounds(getattr(self, name), name, (2, 2))
            object.__setattr__(self, name, tuple(map(tuple, box.tolist())))
        # the boxes' bounds as arrays, in the column order of a state (drawn from often,
        # a few states at a time, by the environments' resets)
        object.__setattr__(self, "_bounds", tuple(
            (np.array([b[0] for b in getattr(self, name)]), np.array([b[1] for b in getattr(self, name)]))
            for name in ("attacker_position", "attacker_velocity", "defender_position", "defender_velocity")))
        object.__setattr__(self, "_row", tuple(np.concatenate([b[i] for b in self._bounds]) for i in (0, 1)))  # type: ignore[attr-defined]

    def __setstate__(self, state: dict) -> None:
        # a sampler pickled by an earlier version has no bounds arrays: rebuild them
        self.__dict__.update(state)
        self.__post_init__()

    def __call__(self, rng: np.random.Generator, n: int) -> np.ndarray:
        if n == 1:  # the same draws in the same order as the blocks below, in one call
            lo8, hi8 = self._row  # type: ignore[attr-defined]
            return rng.uniform(lo8, hi8, size=(1, 8))
        out = np.empty((n, 8))
        for k, (lo, hi) in enumerate(self._bounds):  # type: ignore[attr-defined]
            out[:, 2 * k : 2 * k + 2] = rng.uniform(lo, hi, size=(n, 2))
        return out


@dataclass(frozen=True)
class DiskSampler:
    """Initial positions uniform in disks around given centres, speeds uniform up to a
    bound with uniform directions.

    Defaults: attacker in the annulus ``0.5 <= |x| <= 2`` around the target at the
    origin (``attacker_radius=(0.5, 2)``), defender in the disk of radius 2, speeds up
    to 1.
    """

    attacker_center: tuple = (0.0, 0.0)
    attacker_radius: tuple = (0.5, 2.0)
    defender_center: tuple = (0.0, 0.0)
    defender_radius: tuple = (0.0, 2.0)
    attacker_max_speed: float = 1.0
    defender_max_speed: float = 1.0

    def __post_init__(self) -> None:
        for name in ("attacker_center", "defender_center"):
            object.__setattr__(self, name, vector2(getattr(self, name), name))
        for name in ("attacker_radius", "defender_radius"):
            r = box_bounds(getattr(self, name), name, (2,))
            if not r[0] >= 0.0:
                raise named_error(OutOfRangeError(f"{name} must be (r_min, r_max) with 0 <= r_min <= r_max, got "
                                                  f"{getattr(self, name)!r}"), name)
            object.__setattr__(self, name, (float(r[0]), float(r[1])))
        for name in ("attacker_max_speed", "defender_max_speed"):
            object.__setattr__(self, name, finite_scalar(getattr(self, name), name, nonnegative=True))

    @staticmethod
    def _disk(rng, n, center, radius):
        r0, r1 = radius
        r = np.sqrt(rng.uniform(r0 * r0, r1 * r1, n))
        th = rng.uniform(0.0, 2 * np.pi, n)
        return np.column_stack([center[0] + r * np.cos(th), center[1] + r * np.sin(th)])

    def __call__(self, rng: np.random.Generator, n: int) -> np.ndarray:
        out = np.empty((n, 8))
        out[:, 0:2] = self._disk(rng, n, self.attacker_center, self.attacker_radius)
        out[:, 2:4] = self._disk(rng, n, (0.0, 0.0), (0.0, self.attacker_max_speed))
        out[:, 4:6] = self._disk(rng, n, self.defender_center, self.defender_radius)
        out[:, 6:8] = self._disk(rng, n, (0.0, 0.0), (0.0, self.defender_max_speed))
        return out


def _draw(sampler: Callable, seed: int, start: int, stop: int) -> np.ndarray:
    """Rows ``start:stop`` of the sample stream of ``seed`` (block-seeded)."""
    b0, b1 = start // SAMPLE_BLOCK, (stop - 1) // SAMPLE_BLOCK
    parts = []
    for b in range(b0, b1 + 1):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(b,)))
        block = np.asarray(sampler(rng, SAMPLE_BLOCK))
        if block.shape != (SAMPLE_BLOCK, 8):
            raise ValueError(f"the sampler must return an array of shape (n, 8) = ({SAMPLE_BLOCK}, 8), got {block.shape}")
        lo = max(start, b * SAMPLE_BLOCK) - b * SAMPLE_BLOCK
        hi = min(stop, (b + 1) * SAMPLE_BLOCK) - b * SAMPLE_BLOCK
        parts.append(block[lo:hi])
    return np.concatenate(parts) if len(parts) > 1 else parts[0]


def _run_chunk(start, stop, sampler, seed, ua, ud, mu, target, include_r_iii, threads):
    """One chunk of work, rows ``start:stop`` (the task :func:`monte_carlo` runs here or
    on a Dask worker)."""
    states = _check_states(_draw(sampler, seed, start, stop), f"sampled states of rows {start}:{stop}", offset=start)
    o, s, v, p, t, c = _solve_rows(states, ua, ud, mu, target, include_r_iii, threads)
    return states, o, s, v, p, t, c


#: Fixed bin edges of the value histogram a streaming summary keeps (defender wins):
#: 0 to 20 in steps of 0.005, and one more count of the values above.
VALUE_EDGES = np.linspace(0.0, 20.0, 4001)


@dataclass
class MonteCarloStats(Record):
    """Sufficient statistics of solved rows, mergeable chunk by chunk (the memory of a
    streaming summary, whatever the number of states).

    Counts are exact integers; sums are kept as one float per chunk (the chunk's
    :func:`math.fsum`, 16 bytes a chunk) and added with :func:`math.fsum`, so a total
    does not depend on the order chunks finished in (it may differ from the sum over all
    rows at once in its last bits: each chunk's sum is rounded once before).
    """

    n: int = 0
    failed: int = 0
    attacker_wins: int = 0
    strategy_counts: np.ndarray = field(default_factory=lambda: np.zeros(len(STRATEGIES), dtype=np.int64))
    caveat_counts: np.ndarray = field(default_factory=lambda: np.zeros(len(CAVEATS), dtype=np.int64))
    certified: int = 0
    defender_wins: int = 0
    value_sums: list = field(default_factory=list)
    terminal_time_sums: list = field(default_factory=list)
    value_hist: np.ndarray = field(default_factory=lambda: np.zeros(VALUE_EDGES.size - 1, dtype=np.int64))
    value_over: int = 0

    @classmethod
    def of(cls, outcome, strategy, value, terminal_time, caveats) -> "MonteCarloStats":
        """The statistics of one set of rows (rows of failed chunks count as failed)."""
        ok = outcome != UNSOLVED
        o, s, c = outcome[ok], strategy[ok], caveats[ok]
        dv = value[ok][o == WINNER_CODES["defender"]]
        hist, _ = np.histogram(dv, bins=VALUE_EDGES)
        return cls(
            n=int(ok.sum()), failed=int(outcome.size - ok.sum()),
            attacker_wins=int(np.count_nonzero(o == WINNER_CODES["attacker"])),
            strategy_counts=np.bincount(s, minlength=len(STRATEGIES))[: len(STRATEGIES)].astype(np.int64),
            caveat_counts=np.array([np.count_nonzero(c >> i & 1) for i in range(len(CAVEATS))], dtype=np.int64),
            certified=int(np.count_nonzero(c == 0)), defender_wins=int(dv.size),
            value_sums=[math.fsum(dv.tolist())], terminal_time_sums=[math.fsum(terminal_time[ok].tolist())],
            value_hist=hist.astype(np.int64), value_over=int(np.count_nonzero(dv > VALUE_EDGES[-1])),
        )

    def __repr__(self) -> str:
        rate = self.attacker_wins / self.n if self.n else float("nan")
        return (f"MonteCarloStats({self.n:,} states, {self.failed:,} failed: attacker wins {rate:.4f}, "
                f"certified {self.certified:,})")

    def summary(self) -> str:
        """The counts, as text (:meth:`statistics` gives the intervals and quantiles)."""
        strategies = ", ".join(f"{s} {int(c):,}" for s, c in zip(STRATEGIES, self.strategy_counts))
        caveats = ", ".join(f"{s} {int(c):,}" for s, c in zip(CAVEATS, self.caveat_counts) if c) or "none"
        return f"{self!r}; strategies: {strategies}; caveats: {caveats}"

    def add(self, p: "MonteCarloStats") -> None:
        """Adds the statistics ``p`` of other rows (in place; the order of additions does
        not change the totals: counts are integers and sums go through fsum)."""
        self.n += p.n
        self.failed += p.failed
        self.attacker_wins += p.attacker_wins
        self.strategy_counts += p.strategy_counts
        self.caveat_counts += p.caveat_counts
        self.certified += p.certified
        self.defender_wins += p.defender_wins
        self.value_sums.append(math.fsum(p.value_sums))
        self.terminal_time_sums.append(math.fsum(p.terminal_time_sums))
        self.value_hist += p.value_hist
        self.value_over += p.value_over

    @classmethod
    def merged(cls, parts: list) -> "MonteCarloStats":
        """The statistics of all ``parts``."""
        out = cls()
        for p in parts:
            out.add(p)
        return out

    def histogram_quantile(self, q: float) -> float:
        """Quantile ``q`` of the defender-win values read from the fixed histogram
        (linear within a bin). Where the bins around the quantile hold many values (large
        runs) it is within the bin width 0.005 of the exact one; in a sparse sample the
        exact quantile interpolates between order statistics that may lie bins apart, and
        this one does not. NaN when it falls among the values above the top edge."""
        total = self.defender_wins
        if total == 0:
            return float("nan")
        target = q * (total - 1)
        cum = np.cumsum(self.value_hist)
        k = int(np.searchsorted(cum, target, side="right"))
        if k >= self.value_hist.size:
            return float("nan")
        before = cum[k - 1] if k else 0
        frac = (target - before + 0.5) / max(int(self.value_hist[k]), 1)
        return float(VALUE_EDGES[k] + min(max(frac, 0.0), 1.0) * (VALUE_EDGES[k + 1] - VALUE_EDGES[k]))

    def statistics(self, confidence: float, elapsed: float, rows_computed: Optional[int],
                   quantiles: Optional[dict] = None) -> dict:
        """The dict of :meth:`MonteCarloResult.statistics` from these statistics;
        ``quantiles`` (exact, from the rows) replaces the histogram's."""
        confidence = confidence_level(confidence)
        n, wins = self.n, self.attacker_wins
        z = NormalDist().inv_cdf(0.5 + confidence / 2)
        p = wins / n if n else float("nan")
        if n:
            den = 1 + z * z / n
            mid = (p + z * z / (2 * n)) / den
            half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
            ci = (mid - half, mid + half)
        else:
            ci = (float("nan"), float("nan"))
        exact = quantiles is not None
        if quantiles is None:
            quantiles = {f"q{int(q * 100):02d}": self.histogram_quantile(q) for q in SUMMARY_QUANTILES} \
                if self.defender_wins else {}
        computed = n if rows_computed is None else rows_computed
        return dict(
            n=n,
            attacker_win_rate=p,
            attacker_win_rate_ci=ci,
            confidence=confidence,
            defender_win_value_mean=math.fsum(self.value_sums) / self.defender_wins if self.defender_wins
            else float("nan"),
            defender_win_value_quantiles=quantiles,
            quantiles_exact=exact,
            strategy_mix={name: float(self.strategy_counts[k] / n) if n else float("nan")
                          for k, name in enumerate(STRATEGIES)},
            terminal_time_mean=math.fsum(self.terminal_time_sums) / n if n else float("nan"),
            certified_share=self.certified / n if n else float("nan"),
            caveat_counts={name: int(self.caveat_counts[i]) for i, name in enumerate(CAVEATS)},
            elapsed_seconds=elapsed,
            states_per_second=computed / elapsed if elapsed > 0 and computed else float("nan"),
        )


#: Quantiles of the value among defender wins in a summary.
SUMMARY_QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


def _format_summary(s: dict) -> str:
    """The lines of a statistics dict (:meth:`MonteCarloResult.summary`)."""
    lo, hi = s["attacker_win_rate_ci"]
    q = s["defender_win_value_quantiles"]
    rate = s["states_per_second"]
    timing = (f" in {s['elapsed_seconds']:.2f} s" + (f" ({rate:,.0f} states/s)" if math.isfinite(rate) else
                                                     " (read back, none computed)")
              if s["elapsed_seconds"] > 0 else "")
    lines = [
        f"{s['n']:,} states{timing}",
        f"attacker win rate {s['attacker_win_rate']:.4f}  ({int(s['confidence'] * 100)}% CI {lo:.4f} .. {hi:.4f})",
        "strategy mix      " + ", ".join(f"{k} {v:.2%}" for k, v in s["strategy_mix"].items()),
        f"certified         {s['certified_share']:.2%} of the states; caveats: "
        + (", ".join(f"{k} {v:,}" for k, v in s["caveat_counts"].items() if v) or "none"),
    ]
    if q:
        how = "quantiles" if s.get("quantiles_exact", True) else "quantiles (from the fixed histogram, approximate)"
        lines.append("value (defender wins): mean {:.4f}; {} ".format(s["defender_win_value_mean"], how)
                     + ", ".join(f"{k} {v:.4f}" for k, v in q.items()))
    return "\n".join(lines)


def _exact_quantiles(dv: np.ndarray) -> dict:
    return {f"q{int(q * 100):02d}": float(np.quantile(dv, q)) for q in SUMMARY_QUANTILES} if dv.size else {}


class MonteCarloError(RuntimeError):
    """Some chunks failed. ``failed`` maps chunk index -> (row range, error text);
    ``partial`` is the result with NaN values (outcome :data:`UNSOLVED`) in the failed rows."""

    def __init__(self, message: str, failed: dict, partial: "MonteCarloResult"):
        super().__init__(message)
        self.failed = failed
        self.partial = partial


def sampler_to_dict(sampler: Any) -> dict[str, Any]:
    """A JSON description of a sampler: ``{"type": "BoxSampler", ...its fields}`` for the
    package's samplers, ``{"type": "callable", "name": ...}`` for any other."""
    if dataclasses.is_dataclass(sampler) and not isinstance(sampler, type):
        d: dict[str, Any] = {"type": type(sampler).__name__}
        for f in dataclasses.fields(sampler):
            v = getattr(sampler, f.name)
            d[f.name] = [list(r) for r in v] if isinstance(v, tuple) and v and isinstance(v[0], tuple) else (
                list(v) if isinstance(v, tuple) else v)
        return d
    if sampler is None:
        return {"type": "BoxSampler", **sampler_to_dict(BoxSampler())}
    return {"type": "callable", "name": str(getattr(sampler, "__name__", type(sampler).__name__)),
            "repr": repr(sampler)[:200]}


def sampler_from_dict(d: Any) -> Any:
    """The sampler of a :func:`sampler_to_dict` dict (the dict itself for a callable,
    which cannot be rebuilt from its name)."""
    if not isinstance(d, dict):
        return None
    kw = {k: v for k, v in d.items() if k != "type"}
    if d.get("type") == "BoxSampler":
        return BoxSampler(**{k: tuple(tuple(r) for r in v) for k, v in kw.items()})
    if d.get("type") == "DiskSampler":
        disk: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in kw.items()}
        return DiskSampler(**disk)
    return d


@dataclass(frozen=True, eq=False, repr=False)
class MonteCarloResult(BatchResult):
    """:class:`BatchResult` of sampled states, with the states and the run's settings.

    Attributes
    ----------
    states : ndarray, shape (N, 8)
        The sampled states (columns :data:`STATE_COLUMNS`).
    attacker_max_accel, defender_max_accel : float
        The thrust bounds ``u_A`` and ``u_D`` of every state.
    damping : float
    target : tuple of float
    seed : int
        The exact seed (saved as a decimal string, so ``2**60 + 1`` comes back exactly).
    elapsed : float
        Wall time of the run in seconds.
    sampler : BoxSampler, DiskSampler, dict or None
        The sampler (a description dict for a callable read back from a file).
    include_r_iii : bool
    rows_computed : int or None
        Rows this call computed, when it resumed a run directory (the others were read
        back); None when it computed every row. The rate in :meth:`summary` counts these.
    """

    states: np.ndarray = field(default_factory=lambda: np.empty((0, 8)))
    attacker_max_accel: float = 1.0
    defender_max_accel: float = 2.0
    damping: float = 1.0
    target: tuple = (0.0, 0.0)
    seed: int = 0
    elapsed: float = 0.0
    sampler: Any = None
    include_r_iii: bool = True
    rows_computed: Optional[int] = None

    def _repr_extra(self) -> str:
        kind = sampler_to_dict(self.sampler).get("type")
        return f"; seed {self.seed}, sampler {kind}, u_A {self.attacker_max_accel:g}, u_D {self.defender_max_accel:g}"

    def _columns(self) -> dict[str, Any]:
        cols: dict[str, Any] = {name: self.states[:, k] for k, name in enumerate(STATE_COLUMNS)}
        cols.update(super()._columns())
        return cols

    def _header(self) -> dict[str, Any]:
        return {
            "attacker_max_accel": self.attacker_max_accel, "defender_max_accel": self.defender_max_accel,
            "mu": self.damping, "target": list(self.target), "seed": str(int(self.seed)),
            "elapsed": self.elapsed, "sampler": sampler_to_dict(self.sampler), "include_r_iii": self.include_r_iii,
            "n": len(self), "state_columns": list(STATE_COLUMNS),
        }

    @classmethod
    def _from_parts(cls, head: dict[str, Any], arrays: dict[str, Any]) -> "MonteCarloResult":
        try:
            arrs = {k: np.asarray(arrays[k], dtype=dt) for k, dt in MC_ARRAYS.items()}
            arrs["states"] = arrs["states"].reshape(-1, 8)
            arrs["terminal_point"] = arrs["terminal_point"].reshape(-1, 2)
            if head:
                ua, ud = float(head["attacker_max_accel"]), float(head["defender_max_accel"])
                mu, target = float(head["mu"]), (float(head["target"][0]), float(head["target"][1]))
                seed = int(str(head["seed"]))
                elapsed = float(head.get("elapsed", 0.0))
                sampler = sampler_from_dict(head.get("sampler"))
                r3 = bool(head.get("include_r_iii", True))
            else:  # files written before the header: settings = [u_A, u_D, mu, tx, ty, seed (float)]
                st = np.asarray(arrays["settings"], dtype=np.float64)
                ua, ud, mu, target = float(st[0]), float(st[1]), float(st[2]), (float(st[3]), float(st[4]))
                seed, elapsed, sampler, r3 = int(st[5]), 0.0, None, True
        except KeyError as exc:
            raise ValueError(f"a Monte Carlo result needs the entry {exc.args[0]!r}") from None
        return cls(arrs["outcome"], arrs["strategy"], arrs["value"], arrs["terminal_point"], arrs["terminal_time"],
                   arrs["caveats"], states=arrs["states"], attacker_max_accel=ua, defender_max_accel=ud, damping=mu,
                   target=target, seed=seed, elapsed=elapsed, sampler=sampler, include_r_iii=r3)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-ready dict (arrays as nested lists, the seed as a decimal string);
        :meth:`from_dict` reads it back bitwise."""
        d = self._header()
        d.update({k: getattr(self, k).tolist() for k in MC_ARRAYS})
        return d

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "MonteCarloResult":
        """The result of a :meth:`to_dict` dict."""
        if not isinstance(d, dict):
            raise TypeError(f"a Monte Carlo dict must be a dict, got {type(d).__name__}")
        return cls._from_parts(d, d)

    def stats(self) -> "MonteCarloStats":
        """The sufficient statistics of the rows (what a streaming summary keeps)."""
        return MonteCarloStats.of(self.outcome, self.strategy, self.value, self.terminal_time, self.caveats)

    def statistics(self, confidence: float = 0.95) -> dict:
        """Attacker win rate with a Wilson confidence interval, value quantiles among
        defender wins (exact), the strategy mix and the mean terminal time, as a dict."""
        ok = (self.outcome != UNSOLVED) & (self.outcome == WINNER_CODES["defender"])
        return self.stats().statistics(confidence, self.elapsed, self.rows_computed, _exact_quantiles(self.value[ok]))

    def summary(self, confidence: float = 0.95) -> str:
        """The lines of :meth:`statistics`, as text."""
        return _format_summary(self.statistics(confidence))

    def save(self, path: Union[str, "os.PathLike[str]"]) -> None:
        """Writes states, results and settings (constants, sampler, exact seed) to a
        self-describing ``.npz`` file (read it with :func:`dampedra.load`)."""
        from .persist import write

        write(path, "MonteCarloResult", self._header(), {k: getattr(self, k) for k in MC_ARRAYS})

    def plot_value_histogram(self, ax=None, bins: int = 80):
        """Histogram of the value over defender-winning states (see
        :func:`dampedra.plot.montecarlo.value_histogram`)."""
        from .plot.montecarlo import value_histogram

        return value_histogram(self, ax, bins)

    def plot_win_map(self, ax=None, bins: int = 60):
        """Attacker win probability over its initial position, binned (see
        :func:`dampedra.plot.montecarlo.win_map`)."""
        from .plot.montecarlo import win_map

        return win_map(self, ax, bins)


#: Columns of a Monte Carlo chunk file: the row index, the state, and the result codes
#: (``outcome`` / ``strategy`` as in :class:`BatchResult`, ``caveats`` the bit mask).
RUN_COLUMNS = ("row", *STATE_COLUMNS, "outcome", "strategy", "value", "terminal_x", "terminal_y", "terminal_time",
               "caveats")


def _part_to_table(part: tuple, a: int, b: int):
    import pyarrow as pa

    st, o, s, v, p, t, c = part
    cols = {"row": np.arange(a, b, dtype=np.int64)}
    cols.update({name: st[:, k] for k, name in enumerate(STATE_COLUMNS)})
    cols.update(outcome=o, strategy=s, value=v, terminal_x=p[:, 0], terminal_y=p[:, 1], terminal_time=t, caveats=c)
    return pa.table({k: np.ascontiguousarray(cols[k]) for k in RUN_COLUMNS})


def _table_to_part(table) -> tuple:
    col = lambda k: table.column(k).to_numpy()  # noqa: E731
    st = np.column_stack([col(k) for k in STATE_COLUMNS]).astype(np.float64)
    p = np.column_stack([col("terminal_x"), col("terminal_y")]).astype(np.float64)
    return (st, col("outcome").astype(np.uint8), col("strategy").astype(np.uint8), col("value").astype(np.float64), p,
            col("terminal_time").astype(np.float64), col("caveats").astype(np.uint8))


def sampler_digest(sampler: Callable, seed: int) -> str:
    """A fingerprint of a callable sampler: the SHA-256 of its first block of states for
    ``seed`` (a run directory compares it on resume, since a function cannot be compared
    by its name)."""
    import hashlib

    block = np.ascontiguousarray(_draw(sampler, seed, 0, 256), dtype=np.float64)
    return hashlib.sha256(block.tobytes()).hexdigest()


def _run_settings(sampler, ua, ud, mu, tg, seed, include_r_iii) -> dict:
    """What the rows of a run depend on (compared when a run directory is resumed)."""
    smp = sampler_to_dict(sampler)
    smp.pop("repr", None)  # a callable's repr holds its address, which differs per process
    if smp.get("type") == "callable":
        smp["digest"] = sampler_digest(sampler, seed)
    return {"attacker_max_accel": ua, "defender_max_accel": ud, "mu": mu, "target": list(tg), "seed": str(int(seed)),
            "sampler": smp, "include_r_iii": bool(include_r_iii)}


@dataclass(frozen=True, eq=False, repr=False)
class MonteCarloSummary(Record):
    """A Monte Carlo run kept as sufficient statistics only (``summary_only=True``):
    memory stays bounded whatever the number of states.

    Attributes
    ----------
    stats : MonteCarloStats
        Counts by winner, strategy and caveat, the value histogram (edges
        :data:`VALUE_EDGES`) and the sums.
    settings : dict
        The run's settings (constants, seed, sampler), as in the run manifest.
    elapsed : float
        Wall time of the call in seconds.
    rows_computed : int
        Rows this call computed (the others were read back from ``run_dir``).
    run_dir : str or None
        The run directory when the run wrote one: exact quantiles are then read from it.
    """

    stats: MonteCarloStats
    settings: dict
    elapsed: float = 0.0
    rows_computed: Optional[int] = None
    run_dir: Optional[str] = None

    def __len__(self) -> int:
        return self.stats.n + self.stats.failed

    def statistics(self, confidence: float = 0.95, exact_quantiles: bool = True) -> dict:
        """The dict of :meth:`MonteCarloResult.statistics`. Value quantiles are exact when
        the run has a directory (read from its value column) and ``exact_quantiles``;
        otherwise they come from the histogram (``quantiles_exact`` says which)."""
        q = None
        if exact_quantiles and self.run_dir is not None:
            q = load_run(self.run_dir).value_quantiles()
        return self.stats.statistics(confidence, self.elapsed, self.rows_computed, q)

    def summary(self, confidence: float = 0.95, exact_quantiles: bool = True) -> str:
        """The lines of :meth:`statistics`, as text."""
        return _format_summary(self.statistics(confidence, exact_quantiles))

    def __repr__(self) -> str:
        st = self.stats
        rate = st.attacker_wins / st.n if st.n else float("nan")
        cert = st.certified / st.n if st.n else float("nan")
        where = f", run_dir {self.run_dir!r}" if self.run_dir else ""
        return (f"MonteCarloSummary({st.n:,} states: attacker win rate {rate:.4f}, certified {cert:.2%}"
                f"{f', {st.failed} failed' if st.failed else ''}; seed {self.settings.get('seed')}{where})")


class MonteCarloRun:
    """A run directory read lazily (:func:`load_run`): the manifest, the finished chunks
    as a ``pyarrow`` dataset, and the result or its summary built chunk by chunk.

    Attributes
    ----------
    path : pathlib.Path
    manifest : dict
        Kind, settings, ``n``, ``chunk_size``, package version.
    """

    def __init__(self, path: Union[str, "os.PathLike[str]"]):
        from .runstore import chunk_bounds, read_manifest, require_pyarrow

        require_pyarrow("load_run")
        from pathlib import Path

        self.path = Path(os.fspath(path))
        self.manifest = read_manifest(self.path)
        self.bounds = chunk_bounds(int(self.manifest["n"]), int(self.manifest["chunk_size"]))

    @property
    def kind(self) -> str:
        return str(self.manifest.get("kind"))

    @property
    def settings(self) -> dict:
        return dict(self.manifest.get("settings", {}))

    def chunk_path(self, i: int):
        return self.path / f"chunk-{i:06d}.parquet"

    @property
    def finished(self) -> list:
        """Indices of the finished chunks."""
        return [i for i in range(len(self.bounds)) if self.chunk_path(i).is_file()]

    @property
    def missing(self) -> list:
        """Indices of the chunks not on disk (a resumed call computes them)."""
        done = set(self.finished)
        return [i for i in range(len(self.bounds)) if i not in done]

    @property
    def complete(self) -> bool:
        return not self.missing

    def dataset(self):
        """The finished chunks as one ``pyarrow.dataset.Dataset`` (lazy; filter and
        project before ``to_table()``)."""
        import pyarrow.dataset as ds

        return ds.dataset([str(self.chunk_path(i)) for i in self.finished], format="parquet")

    def to_pandas(self, columns: Optional[list] = None):
        """The finished rows as a ``pandas.DataFrame`` (only ``columns`` when given)."""
        return self.dataset().to_table(columns=columns).to_pandas()

    def _read(self, i: int, columns: Optional[list] = None):
        from .runstore import read_chunk

        return read_chunk(self.chunk_path(i), self.bounds[i], columns)

    def _require(self, kind: str) -> None:
        from .runstore import RunDirectoryError

        if self.kind != kind:
            raise RunDirectoryError(f"{self.path}: holds a run of {self.kind!r}, not {kind!r}", "kind")

    def stats(self) -> MonteCarloStats:
        """The sufficient statistics of the finished chunks, read one chunk at a time."""
        self._require("MonteCarloResult")
        cols = ["outcome", "strategy", "value", "terminal_time", "caveats"]
        total = MonteCarloStats()
        for i in self.finished:
            t = self._read(i, cols)
            total.add(MonteCarloStats.of(*(t.column(k).to_numpy() for k in cols)))
        return total

    def value_quantiles(self) -> dict:
        """Exact quantiles (:data:`SUMMARY_QUANTILES`) of the value among defender wins of
        the finished chunks, in bounded memory: a first pass counts the values in the
        fixed histogram bins, a second reads only the values of the bins that hold the
        order statistics needed; those are interpolated as NumPy's linear method does."""
        self._require("MonteCarloResult")
        stats = self.stats()
        n = stats.defender_wins
        if n == 0:
            return {}
        counts = np.append(stats.value_hist, stats.value_over)
        cum = np.cumsum(counts)
        plan = []
        for q in SUMMARY_QUANTILES:
            virtual = (n - 1) * q  # NumPy's virtual index of the linear method
            lo = min(max(int(math.floor(virtual)), 0), n - 1)
            hi = min(lo + 1, n - 1)
            plan.append((q, virtual, lo, hi))
        ranks = {r for _, _, lo, hi in plan for r in (lo, hi)}
        bins = {int(np.searchsorted(cum, r, side="right")) for r in ranks}
        found: dict = {b: [] for b in bins}
        last = VALUE_EDGES.size - 2
        for i in self.finished:
            t = self._read(i, ["outcome", "value"])
            o = t.column("outcome").to_numpy()
            dv = t.column("value").to_numpy()[o == WINNER_CODES["defender"]]
            # the bin of each value as np.histogram counts it (the last bin holds its right edge)
            idx = np.searchsorted(VALUE_EDGES, dv, side="right") - 1
            idx[dv == VALUE_EDGES[-1]] = last
            idx[dv > VALUE_EDGES[-1]] = last + 1
            for b in bins:
                found[b].append(dv[idx == b])
        sorted_bins = {b: np.sort(np.concatenate(v)) if v else np.empty(0) for b, v in found.items()}

        def order(r: int) -> float:
            b = int(np.searchsorted(cum, r, side="right"))
            return float(sorted_bins[b][r - (int(cum[b - 1]) if b else 0)])

        out = {}
        for q, virtual, lo, hi in plan:
            left, right = order(lo), order(hi)
            gamma = virtual - lo if virtual < n - 1 else 0.0
            d = right - left
            out[f"q{int(q * 100):02d}"] = float(right - d * (1 - gamma) if gamma >= 0.5 else left + d * gamma)
        return out

    def summarize(self) -> MonteCarloSummary:
        """The streaming summary of the finished chunks (bounded memory)."""
        return MonteCarloSummary(self.stats(), self.settings, 0.0, 0, str(self.path))

    def result(self, partial: bool = False) -> Any:
        """The whole :class:`MonteCarloResult` (every row in memory), bitwise the result
        of the call that wrote the directory. A run with missing chunks is refused unless
        ``partial`` (their rows then hold outcome :data:`UNSOLVED`). A team run gives its
        :class:`dampedra.TeamMonteCarloResult`; with ``partial``, the finished
        configurations only, their row ranges in ``settings["rows"]``."""
        from .runstore import RUN_RESULTS, RunDirectoryError

        if self.kind in RUN_RESULTS:
            return RUN_RESULTS[self.kind](self, partial)
        self._require("MonteCarloResult")
        if self.missing and not partial:
            raise RunDirectoryError(f"{self.path}: {len(self.missing)} of {len(self.bounds)} chunks are missing "
                                    "(resume the run, or pass partial=True)", "chunk")
        acc = _Rows(int(self.manifest["n"]), self.bounds)
        for i in self.finished:
            acc.store(i, _table_to_part(self._read(i)))
        st = self.settings
        return acc.result(st, elapsed=0.0, rows_computed=0)

    def __repr__(self) -> str:
        return (f"MonteCarloRun({str(self.path)!r}: {self.kind}, {len(self.finished)} of {len(self.bounds)} chunks, "
                f"n {self.manifest.get('n'):,})")


def load_run(path: Union[str, "os.PathLike[str]"]) -> MonteCarloRun:
    """The run directory ``path`` written by ``monte_carlo(..., out=path)`` (or
    ``monte_carlo_teams``), read lazily: nothing is loaded until asked for."""
    return MonteCarloRun(path)


class _Rows:
    """The row arrays of a run, filled chunk by chunk."""

    def __init__(self, n: int, bounds: list):
        self.bounds = bounds
        self.states = np.full((n, 8), np.nan)
        self.outcome = np.full(n, UNSOLVED, dtype=np.uint8)
        self.strategy = np.full(n, UNSOLVED, dtype=np.uint8)
        self.value = np.full(n, np.nan)
        self.tpoint = np.full((n, 2), np.nan)
        self.ttime = np.full(n, np.nan)
        self.caveats = np.zeros(n, dtype=np.uint8)

    def store(self, i: int, part: tuple) -> None:
        a, b = self.bounds[i]
        st, o, s, v, p, t, c = part
        self.states[a:b], self.outcome[a:b], self.strategy[a:b], self.value[a:b] = st, o, s, v
        self.tpoint[a:b], self.ttime[a:b], self.caveats[a:b] = p, t, c

    def result(self, settings: dict, elapsed: float, rows_computed: Optional[int],
               sampler: Any = None) -> "MonteCarloResult":
        return MonteCarloResult(self.outcome, self.strategy, self.value, self.tpoint, self.ttime, self.caveats,
                                states=self.states, attacker_max_accel=float(settings["attacker_max_accel"]),
                                defender_max_accel=float(settings["defender_max_accel"]),
                                damping=float(settings["mu"]),
                                target=(float(settings["target"][0]), float(settings["target"][1])),
                                seed=int(str(settings["seed"])), elapsed=elapsed,
                                sampler=sampler_from_dict(settings.get("sampler")) if sampler is None else sampler,
                                include_r_iii=bool(settings["include_r_iii"]), rows_computed=rows_computed)


def monte_carlo(
    n: int,
    sampler: Optional[Callable] = None,
    attacker_accel: float = 1.0,
    defender_accel: float = 2.0,
    damping: float = 1.0,
    target: Any = (0.0, 0.0),
    seed: int = 0,
    chunk_size: Optional[int] = None,
    client: Any = None,
    progress: bool = True,
    *,
    include_r_iii: bool = True,
    threads: Optional[int] = None,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    resume: bool = True,
    summary_only: bool = False,
    retries: int = 2,
) -> Union[MonteCarloResult, MonteCarloSummary]:
    """Solves ``n`` random initial states.

    Parameters
    ----------
    n : int
        Number of states.
    sampler : callable, optional
        ``(rng, n) -> (n, 8)`` array, e.g. :class:`BoxSampler` (the default) or
        :class:`DiskSampler`.
    attacker_accel, defender_accel, damping, target
        The game's constants.
    seed : int
        The result depends on the seed only (not on ``chunk_size`` or the workers).
    chunk_size : int, optional
        Rows per task (default 32,768 locally, under a second of work, so Ctrl-C stops
        soon; ``n / (4 workers)`` capped likewise on Dask). A run directory fixes it:
        resuming uses the one it was written with.
    client : dask.distributed.Client, optional
        Run the chunks on this cluster's workers (``pip install 'dampedra[dask]'``), as
        tasks with ``retries``; a worker that dies loses nothing (the scheduler computes
        its chunks elsewhere).
    progress : bool
        Show a progress bar (chunks done, states per second, time left).
    out : str or path-like, optional
        A run directory (``pip install 'dampedra[runs]'``): each chunk is written there
        as Parquet the moment it is finished, with a manifest of the settings. Calling
        again with the same directory resumes: finished chunks are read back, not
        computed, and the result is bitwise that of an uninterrupted run. A directory
        written with other settings is refused (:class:`dampedra.RunDirectoryError`
        names the setting). Read it with :func:`load_run`.
    resume : bool
        With ``out``: continue the run the directory holds (default); when false, a
        directory that already holds finished chunks is refused.
    summary_only : bool
        Keep only the sufficient statistics (:class:`MonteCarloSummary`), so memory
        stays bounded whatever ``n``; with ``out``, exact quantiles are read from the
        directory on demand.
    retries : int
        Retries of a failed Dask task.

    Raises
    ------
    MonteCarloError
        When chunks fail: the message names them; ``.partial`` keeps the others (with
        ``out``, the finished chunks are on disk and a later call computes the rest).
    KeyboardInterrupt
        Ctrl-C stops at the next chunk (Dask: at once); with ``out`` no finished chunk is
        lost.
    """
    n = positive_int(n, "n")
    seed = nonnegative_int(seed, "seed")
    thr = positive_int(threads, "threads", allow_none=True) or 0
    retries = nonnegative_int(retries, "retries")
    ua, ud, mu, tg = check_game_constants(attacker_accel, defender_accel, damping, target)
    sampler = BoxSampler() if sampler is None else sampler
    if not callable(sampler):
        raise TypeError(f"sampler must be callable (rng, n) -> (n, 8), got {type(sampler).__name__}")
    settings = _run_settings(sampler, ua, ud, mu, tg, seed, include_r_iii)
    store = None
    if out is not None:
        from .runstore import read_manifest, require_pyarrow

        require_pyarrow("monte_carlo(out=...)")
        if chunk_size is None and os.path.isfile(os.path.join(os.fspath(out), "manifest.json")):
            chunk_size = int(read_manifest(out)["chunk_size"])  # resuming: the run's own chunking
    if chunk_size is None:
        chunk_size = DEFAULT_CHUNK
        if client is not None:
            try:
                workers = max(1, len(client.scheduler_info()["workers"]))
            except Exception:  # pragma: no cover
                workers = 1
            chunk_size = max(SAMPLE_BLOCK, min(DEFAULT_CHUNK * 4, -(-n // (4 * workers))))
    chunk_size = positive_int(chunk_size, "chunk_size")
    from .runstore import RunStore, chunk_bounds, run_chunks

    bounds = chunk_bounds(n, chunk_size)
    if out is not None:
        store = RunStore(out, "MonteCarloResult", settings, bounds, resume=bool(resume))

    rows = None if summary_only else _Rows(n, bounds)
    total = MonteCarloStats()

    def on_part(i: int, part: tuple) -> None:
        if rows is not None:
            rows.store(i, part)
        else:
            _, o, s, v, _, t, c = part
            total.add(MonteCarloStats.of(o, s, v, t, c))

    resumed = set(store.finished()) if store is not None else set()
    t0 = time.perf_counter()
    failed = run_chunks(bounds, _run_chunk, (sampler, seed, ua, ud, mu, tg, include_r_iii, thr if client is None else 0),
                        on_part, store=store, to_table=_part_to_table, from_table=_table_to_part, client=client,
                        progress=progress, desc="monte carlo", unit="state", retries=retries,
                        key=f"dampedra-mc-{seed}-{n}")
    elapsed = time.perf_counter() - t0
    computed = sum(b - a for i, (a, b) in enumerate(bounds) if i not in resumed and i not in failed)
    rows_computed = computed if resumed else None
    if rows is None:
        total.failed += sum(r[1] - r[0] for r, _msg in failed.values())
        result: Any = MonteCarloSummary(total, settings, elapsed, computed,
                                        None if out is None else os.fspath(out))
    else:
        result = rows.result(settings, elapsed, rows_computed, sampler)
    if failed:
        lines = [f"chunk {i} (rows {r[0]}:{r[1]}): {msg}" for i, (r, msg) in sorted(failed.items())]
        raise MonteCarloError(
            f"{len(failed)} of {len(bounds)} chunks failed; the others are kept in .partial"
            + (f" and in {os.fspath(out)} (call again to compute the failed ones)" if out is not None else "")
            + ":\n" + "\n".join(lines), failed, result)
    return result


register(MonteCarloResult, MonteCarloResult._from_parts)
