"""Batch solving and Monte Carlo (python/dampedra/montecarlo.py), locally and on Dask.

* ``solve_batch`` is checked row by row against ``Game(...).solve()`` (bitwise), and
  against itself across thread counts, chunkings and memory layouts.
* ``monte_carlo`` is checked for reproducibility from the seed alone (chunk size, Dask
  workers), against the documented block seeding, and for its failure reporting
  (``MonteCarloError`` naming the failed chunks, ``.partial`` keeping the others).
* The samplers, ``summary()`` (Wilson interval computed here independently), ``save()``,
  argument validation and the ``montecarlo`` CLI subcommand.
"""

from __future__ import annotations

import functools
import json
import math
import statistics

import numpy as np
import pytest

import dampedra
from conftest import assert_clean_error, make_player
from dampedra import BoxSampler, DiskSampler, MonteCarloError, MonteCarloResult, monte_carlo, solve_batch
from dampedra.montecarlo import SAMPLE_BLOCK
from dampedra.solve import OUTCOMES, STRATEGIES

FIELDS = ("outcome", "strategy", "value", "terminal_point", "terminal_time")
ALL_FIELDS = ("states",) + FIELDS

# game constants: (u_A, u_D, mu, target)
CONFIGS = [
    pytest.param(1.0, 2.0, 1.0, (0.0, 0.0), id="paper"),
    pytest.param(1.0, 2.0, 0.0, (0.0, 0.0), id="undamped"),
    pytest.param(0.8, 1.5, 0.7, (0.5, -0.3), id="offset-target"),
]


# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------


def _bits(x) -> np.ndarray:
    """Bit patterns of float64 values (so NaN == NaN and 0.0 != -0.0)."""
    return np.ascontiguousarray(np.asarray(x, dtype=np.float64)).view(np.uint64)


def _assert_same(a, b, fields=FIELDS, rows=slice(None)):
    """Every field of ``a`` and ``b`` equal bitwise (same dtype and shape) on ``rows``."""
    for name in fields:
        x, y = np.asarray(getattr(a, name))[rows], np.asarray(getattr(b, name))[rows]
        assert x.dtype == y.dtype, name
        assert x.shape == y.shape, name
        if x.dtype.kind == "f":
            bad = np.nonzero((_bits(x) != _bits(y)).reshape(x.shape[0], -1).any(axis=1))[0]
        else:
            bad = np.nonzero((x != y).reshape(x.shape[0], -1).any(axis=1))[0]
        assert bad.size == 0, f"{name} differs in {bad.size} rows, first {bad[:5].tolist()}"


def _states(n: int, seed: int) -> np.ndarray:
    """Random rows from the default box plus the paper's three states (case 2 has MRR)."""
    rng = np.random.default_rng(seed)
    rows = [BoxSampler()(rng, n - 4)]
    for xa, va, xd, vd in dampedra.PAPER_CASES.values():
        rows.append(np.array([[*xa, *va, *xd, *vd]]))
    # attacker sitting still right at the origin next to a distant defender
    rows.append(np.array([[1e-3, 0.0, 0.0, 0.0, 3.0, 3.0, 0.0, 0.0]]))
    return np.concatenate(rows)


def _local(n, seed=0, **kw):
    kw.setdefault("progress", False)
    return monte_carlo(n, seed=seed, **kw)


def _failing_sampler(bad_first: float, exc_type=RuntimeError):
    """The default box sampler, raising for the one block whose first drawn number is
    ``bad_first`` (deterministic in any process: no global state). Built as a closure so
    that cloudpickle ships it by value to the Dask workers."""

    def sampler(rng, n):
        out = BoxSampler()(rng, n)
        if out[0, 0] == bad_first:
            raise exc_type(f"injected failure for the block starting with {bad_first!r}")
        return out

    return sampler


def _wilson(wins: int, n: int, confidence: float):
    z = statistics.NormalDist().inv_cdf(0.5 + confidence / 2)
    p = wins / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z / den * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return centre - half, centre + half


# --------------------------------------------------------------------------------------
# solve_batch
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("include_r_iii", [True, False], ids=["with-RIII", "ADR-only"])
@pytest.mark.parametrize("ua, ud, mu, target", CONFIGS)
def test_solve_batch_rows_equal_game_solve(ua, ud, mu, target, include_r_iii):
    states = _states(300, seed=11)
    r = solve_batch(states, ua, ud, mu, target, include_r_iii=include_r_iii)
    assert len(r) == states.shape[0]
    assert r.outcome.dtype == np.uint8 and r.strategy.dtype == np.uint8
    assert r.value.dtype == r.terminal_time.dtype == r.terminal_point.dtype == np.float64
    assert r.terminal_point.shape == (states.shape[0], 2)
    # the sample exercises both outcomes
    assert 10 <= int(r.attacker_wins.sum()) <= states.shape[0] - 10
    bad = []
    for i, row in enumerate(states):
        g = dampedra.Game(make_player(row[0:2], row[2:4], ua), make_player(row[4:6], row[6:8], ud), mu, target)
        s = g.solve(include_r_iii=include_r_iii)
        got = (OUTCOMES[r.outcome[i]], STRATEGIES[r.strategy[i]])
        if got != (f"{s.winner}_wins", s.strategy):
            bad.append((i, "codes", got, (s.winner, s.strategy)))
        if not (r.value[i] == s.value and _bits(r.value[i]) == _bits(s.value)):
            bad.append((i, "value", r.value[i], s.value))
        if not np.array_equal(_bits(r.terminal_point[i]), _bits(s.terminal_point)):
            bad.append((i, "terminal_point", tuple(r.terminal_point[i]), s.terminal_point))
        if _bits(r.terminal_time[i]) != _bits(s.terminal_time):
            bad.append((i, "terminal_time", r.terminal_time[i], s.terminal_time))
        if bool(r.attacker_wins[i]) != s.attacker_wins:
            bad.append((i, "attacker_wins", bool(r.attacker_wins[i]), s.attacker_wins))
    assert not bad, f"{len(bad)} mismatches, first {bad[:5]}"
    # the name helpers agree with the codes
    assert list(r.outcome_names()) == [OUTCOMES[k] for k in r.outcome]
    assert list(r.strategy_names()) == [STRATEGIES[k] for k in r.strategy]


def test_solve_batch_paper_case_2_is_mrr():
    xa, va, xd, vd = dampedra.PAPER_CASES[2]
    row = np.array([[*xa, *va, *xd, *vd]])
    r = solve_batch(row, 1.0, 2.0, 1.0)
    s = dampedra.Game.paper_case(2).solve()
    assert STRATEGIES[r.strategy[0]] == s.strategy == "MRR"
    assert r.value[0] == s.value
    r2 = solve_batch(row, 1.0, 2.0, 1.0, include_r_iii=False)
    assert STRATEGIES[r2.strategy[0]] == "ADR"
    assert r2.value[0] == dampedra.Game.paper_case(2).solve(include_r_iii=False).value


@pytest.mark.parametrize("ua, ud, mu, target", CONFIGS)
def test_solve_batch_independent_of_threads_chunks_and_layout(ua, ud, mu, target):
    states = _states(400, seed=12)
    ref = solve_batch(states, ua, ud, mu, target, threads=1)
    for threads in (2, None):
        _assert_same(ref, solve_batch(states, ua, ud, mu, target, threads=threads))
    # in uneven pieces (including a single row) vs whole
    cuts = [0, 1, 57, 200, 201, 400]
    pieces = [solve_batch(states[a:b], ua, ud, mu, target, threads=2) for a, b in zip(cuts[:-1], cuts[1:])]

    class Joined:
        pass

    joined = Joined()
    for name in FIELDS:
        setattr(joined, name, np.concatenate([getattr(p, name) for p in pieces]))
    _assert_same(ref, joined)
    # non-contiguous views, Fortran order, integer input
    _assert_same(solve_batch(states[::3], ua, ud, mu, target), solve_batch(states[::3].copy(), ua, ud, mu, target))
    _assert_same(ref, solve_batch(np.asfortranarray(states), ua, ud, mu, target))
    ints = np.round(states * 4).astype(np.int64)
    ints = ints[np.any(ints[:, 0:2] != ints[:, 4:6], axis=1)]  # rounding can put both players on one point
    _assert_same(solve_batch(ints, ua, ud, mu, target), solve_batch(ints.astype(float), ua, ud, mu, target))
    # a list of lists is accepted too
    _assert_same(solve_batch(states[:5].tolist(), ua, ud, mu, target), solve_batch(states[:5], ua, ud, mu, target))


def test_solve_batch_empty():
    r = solve_batch(np.empty((0, 8)), 1.0, 2.0, 1.0)
    assert len(r) == 0
    assert r.terminal_point.shape == (0, 2)
    assert r.outcome.dtype == np.uint8


# --------------------------------------------------------------------------------------
# monte_carlo: reproducibility
# --------------------------------------------------------------------------------------

N_REPRO = 2 * SAMPLE_BLOCK + 1234  # not a multiple of SAMPLE_BLOCK


@pytest.fixture(scope="module")
def mc_ref():
    """Local run with the default chunk size (a single chunk here)."""
    return _local(N_REPRO, seed=7)


# (a chunk of N_REPRO is the reference's own single chunk; 10 N_REPRO is clamped to it)
@pytest.mark.parametrize("chunk_size", [1000, 4096, SAMPLE_BLOCK, SAMPLE_BLOCK + 1, 10 * N_REPRO])
def test_monte_carlo_independent_of_chunk_size(mc_ref, chunk_size):
    r = _local(N_REPRO, seed=7, chunk_size=chunk_size)
    assert isinstance(r, MonteCarloResult)
    _assert_same(mc_ref, r, ALL_FIELDS)


def test_monte_carlo_follows_documented_block_seeding(mc_ref):
    """Block b of the stream is BoxSampler()(default_rng(SeedSequence(seed, spawn_key=(b,))), SAMPLE_BLOCK)."""
    blocks = []
    for b in range(-(-N_REPRO // SAMPLE_BLOCK)):
        rng = np.random.default_rng(np.random.SeedSequence(7, spawn_key=(b,)))
        blocks.append(BoxSampler()(rng, SAMPLE_BLOCK))
    expected = np.concatenate(blocks)[:N_REPRO]
    assert np.array_equal(_bits(mc_ref.states), _bits(expected))
    # and every result row is solve_batch of its state
    _assert_same(mc_ref, solve_batch(mc_ref.states, 1.0, 2.0, 1.0))
    # a shorter run is a prefix of a longer one
    short = _local(777, seed=7, chunk_size=100)
    assert len(short) == 777
    _assert_same(short, mc_ref, ALL_FIELDS, rows=slice(0, 777))


def test_monte_carlo_settings_recorded(mc_ref):
    assert len(mc_ref) == N_REPRO
    assert mc_ref.states.shape == (N_REPRO, 8)
    assert (mc_ref.attacker_max_accel, mc_ref.defender_max_accel, mc_ref.damping) == (1.0, 2.0, 1.0)
    assert tuple(mc_ref.target) == (0.0, 0.0)
    assert mc_ref.seed == 7
    assert mc_ref.elapsed > 0
    assert set(np.unique(mc_ref.outcome)) == {0, 1}
    assert np.all(mc_ref.strategy <= 2)
    r = _local(3000, seed=3, attacker_accel=0.5, defender_accel=1.25, damping=0.0, target=(0.25, -1.0))
    assert (r.attacker_max_accel, r.defender_max_accel, r.damping, tuple(r.target), r.seed) == (0.5, 1.25, 0.0, (0.25, -1.0), 3)
    _assert_same(r, solve_batch(r.states, 0.5, 1.25, 0.0, (0.25, -1.0)))
    _assert_same(r, _local(3000, seed=3, attacker_accel=0.5, defender_accel=1.25, damping=0.0, target=(0.25, -1.0),
                           chunk_size=1000, threads=1), ALL_FIELDS)


def test_monte_carlo_include_r_iii_passed_through():
    r = _local(2000, seed=5, include_r_iii=False)
    _assert_same(r, solve_batch(r.states, 1.0, 2.0, 1.0, include_r_iii=False))


def test_monte_carlo_with_progress_bar_same_result():
    _assert_same(_local(3000, seed=9), monte_carlo(3000, seed=9, chunk_size=1000), ALL_FIELDS)


def test_monte_carlo_different_seeds_differ():
    a, b = _local(5000, seed=0), _local(5000, seed=1)
    assert not np.array_equal(a.states, b.states)
    # no row in common at all
    assert not np.any(np.all(a.states == b.states, axis=1))
    assert not np.array_equal(a.value, b.value)
    # the default seed is 0
    _assert_same(a, monte_carlo(5000, progress=False), ALL_FIELDS)


# --------------------------------------------------------------------------------------
# samplers
# --------------------------------------------------------------------------------------


def test_box_sampler_defaults_and_columns():
    s = BoxSampler()
    x = s(np.random.default_rng(0), 20000)
    assert x.shape == (20000, 8) and x.dtype == np.float64
    lo = np.array([-2, -2, -1, -1, -2, -2, -1, -1], float)
    hi = -lo
    assert np.all(x >= lo) and np.all(x <= hi)
    # the boxes are filled (uniform): extremes near the bounds, means near 0
    assert np.all(x.min(axis=0) < lo + 0.01 * (hi - lo))
    assert np.all(x.max(axis=0) > hi - 0.01 * (hi - lo))
    assert np.all(np.abs(x.mean(axis=0)) < 0.05)
    # each box goes to its own columns (xA, yA, vxA, vyA, xD, yD, vxD, vyD)
    s = BoxSampler(attacker_position=((10, 11), (20, 21)), attacker_velocity=((30, 31), (40, 41)),
                   defender_position=((50, 51), (60, 61)), defender_velocity=((70, 71), (80, 81)))
    x = s(np.random.default_rng(1), 1000)
    base = np.array([10, 20, 30, 40, 50, 60, 70, 80], float)
    assert np.all(x >= base) and np.all(x <= base + 1)
    # a degenerate box (min == max) is allowed and gives that coordinate
    x = BoxSampler(attacker_velocity=((0, 0), (0.5, 0.5)))(np.random.default_rng(2), 100)
    assert np.all(x[:, 2] == 0.0) and np.all(x[:, 3] == 0.5)


@pytest.mark.parametrize("box", [((1, 0), (0, 1)), ((0, 1),), ((0, 1), (0, float("nan"))), ((0, 1), (0, 1), (0, 1))])
def test_box_sampler_rejects_bad_boxes(box):
    with pytest.raises(ValueError, match="defender_position") as e:
        BoxSampler(defender_position=box)
    assert_clean_error(e)


def test_disk_sampler_defaults():
    x = DiskSampler()(np.random.default_rng(0), 20000)
    assert x.shape == (20000, 8)
    ra, sa = np.hypot(x[:, 0], x[:, 1]), np.hypot(x[:, 2], x[:, 3])
    rd, sd = np.hypot(x[:, 4], x[:, 5]), np.hypot(x[:, 6], x[:, 7])
    eps = 1e-12
    assert np.all(ra >= 0.5 - eps) and np.all(ra <= 2 + eps)
    assert np.all(rd <= 2 + eps) and np.all(sa <= 1 + eps) and np.all(sd <= 1 + eps)
    # the regions are filled: near their bounds, uniform by area (median radius of the disk
    # of radius 2 is sqrt(2))
    assert ra.min() < 0.52 and ra.max() > 1.98 and rd.min() < 0.05 and rd.max() > 1.98
    assert abs(np.median(rd) - math.sqrt(2)) < 0.03
    assert abs(np.median(ra) - math.sqrt((0.25 + 4) / 2)) < 0.03
    # all directions
    assert np.all(np.abs(x.mean(axis=0)) < 0.05)


def test_disk_sampler_custom():
    s = DiskSampler(attacker_center=(5.0, -3.0), attacker_radius=(1.0, 1.5), defender_center=(-2.0, 1.0),
                    defender_radius=(0.25, 0.5), attacker_max_speed=0.3, defender_max_speed=0.0)
    x = s(np.random.default_rng(3), 5000)
    ra = np.hypot(x[:, 0] - 5.0, x[:, 1] + 3.0)
    rd = np.hypot(x[:, 4] + 2.0, x[:, 5] - 1.0)
    eps = 1e-12
    assert np.all((ra >= 1.0 - eps) & (ra <= 1.5 + eps))
    assert np.all((rd >= 0.25 - eps) & (rd <= 0.5 + eps))
    assert np.all(np.hypot(x[:, 2], x[:, 3]) <= 0.3 + eps)
    assert np.all(x[:, 6:8] == 0.0)
    for kw in (dict(attacker_radius=(2.0, 1.0)), dict(defender_radius=(-1.0, 1.0)), dict(attacker_max_speed=-1.0),
               dict(defender_center=(0.0,)), dict(attacker_radius=(0.0, float("inf")))):
        with pytest.raises((ValueError, TypeError), match=next(iter(kw))) as e:
            DiskSampler(**kw)
        assert_clean_error(e)


@pytest.mark.parametrize("sampler", [BoxSampler(), DiskSampler()], ids=["box", "disk"])
def test_monte_carlo_with_samplers(sampler):
    r = _local(SAMPLE_BLOCK + 100, seed=4, sampler=sampler, chunk_size=5000)
    rng = np.random.default_rng(np.random.SeedSequence(4, spawn_key=(1,)))
    assert np.array_equal(_bits(r.states[SAMPLE_BLOCK:]), _bits(sampler(rng, SAMPLE_BLOCK)[:100]))
    _assert_same(r, solve_batch(r.states, 1.0, 2.0, 1.0))
    _assert_same(r, _local(SAMPLE_BLOCK + 100, seed=4, sampler=sampler), ALL_FIELDS)


class _LineSampler:
    """A user sampler object: attacker on a line, defender fixed, list output."""

    def __call__(self, rng, n):
        xa = rng.uniform(-1.0, 1.0, n)
        return [[float(v), 0.5, 0.0, 0.0, 0.0, -0.5, 0.0, 0.0] for v in xa]


def _user_function(rng, n, scale=1.0):
    return scale * rng.standard_normal((n, 8))


@pytest.mark.parametrize(
    "sampler",
    [_user_function, functools.partial(_user_function, scale=0.5), _LineSampler(),
     lambda rng, n: rng.uniform(-1, 1, (n, 8)).astype(np.float32)],
    ids=["function", "partial", "object-list", "lambda-float32"],
)
def test_monte_carlo_user_sampler(sampler):
    calls = []

    def recording(rng, n):
        calls.append((type(rng), n))
        return sampler(rng, n)

    r = _local(3000, seed=2, sampler=recording, chunk_size=1000)
    assert calls and all(t is np.random.Generator and n == SAMPLE_BLOCK for t, n in calls)
    assert r.states.shape == (3000, 8) and r.states.dtype == np.float64
    _assert_same(r, solve_batch(r.states, 1.0, 2.0, 1.0))
    _assert_same(r, _local(3000, seed=2, sampler=sampler), ALL_FIELDS)
    rng = np.random.default_rng(np.random.SeedSequence(2, spawn_key=(0,)))
    assert np.array_equal(r.states, np.asarray(sampler(rng, SAMPLE_BLOCK), dtype=np.float64)[:3000])


@pytest.mark.parametrize(
    "bad, shown",
    [(lambda rng, n: np.zeros((n, 7)), "(16384, 7)"),
     (lambda rng, n: np.zeros((n - 1, 8)), "(16383, 8)"),
     (lambda rng, n: np.zeros(8 * n), "(131072,)"),
     (lambda rng, n: None, "()")],
    ids=["7-columns", "too-few-rows", "flat", "none"],
)
def test_monte_carlo_sampler_wrong_shape(bad, shown):
    with pytest.raises((ValueError, MonteCarloError)) as e:
        _local(100, sampler=bad)
    msg = str(e.value)
    assert "panicked" not in msg
    assert "sampler" in msg and "(n, 8)" in msg and shown in msg


def test_monte_carlo_sampler_returning_nan_names_the_row():
    def sampler(rng, n):
        out = BoxSampler()(rng, n)
        out[123, 2] = np.nan
        return out

    with pytest.raises(MonteCarloError) as e:
        _local(1000, sampler=sampler)
    assert "rows 123" in str(e.value) and "NaN" in str(e.value)


def test_monte_carlo_sampler_nan_row_index_is_absolute():
    def sampler(rng, n):
        out = BoxSampler()(rng, n)
        out[7000, 2] = np.nan
        return out

    with pytest.raises(MonteCarloError) as e:
        _local(12000, sampler=sampler, chunk_size=5000)
    assert set(e.value.failed) == {1}
    assert "rows 7000" in e.value.failed[1][1]


# --------------------------------------------------------------------------------------
# failing chunks (locally)
# --------------------------------------------------------------------------------------


N_FAIL = 30_000
CHUNK_FAIL = 5000


@pytest.fixture(scope="module")
def fail_ref():
    return _local(N_FAIL, seed=21)


def _check_failure(exc: MonteCarloError, ref, failed_chunks, chunk_size, n):
    bounds = [(a, min(n, a + chunk_size)) for a in range(0, n, chunk_size)]
    assert set(exc.failed) == set(failed_chunks)
    msg = str(exc)
    assert f"{len(failed_chunks)} of {len(bounds)} chunks failed" in msg
    for i, (a, b) in enumerate(bounds):
        named = f"chunk {i} (rows {a}:{b})" in msg
        assert named == (i in failed_chunks), (i, msg)
    for i in failed_chunks:
        rows, text = exc.failed[i]
        assert tuple(rows) == bounds[i]
        assert "injected failure" in text
    p = exc.partial
    assert isinstance(p, MonteCarloResult) and len(p) == n
    bad = np.zeros(n, bool)
    for i in failed_chunks:
        bad[slice(*bounds[i])] = True
    _assert_same(p, ref, ALL_FIELDS, rows=~bad)
    assert np.all(p.outcome[bad] == 255) and np.all(p.strategy[bad] == 255)
    assert np.all(np.isnan(p.value[bad])) and np.all(np.isnan(p.states[bad]))
    assert np.all(np.isnan(p.terminal_point[bad])) and np.all(np.isnan(p.terminal_time[bad]))
    # summary of the partial result counts only the solved rows
    s = p.statistics()
    assert s["n"] == int((~bad).sum())
    assert s["attacker_win_rate"] == pytest.approx(np.mean(ref.outcome[~bad] == 1), abs=1e-12)


def test_monte_carlo_failing_block_local(fail_ref):
    # block 1 (rows 16384:30000) fails: exactly the chunks that cover it fail
    sampler = _failing_sampler(fail_ref.states[SAMPLE_BLOCK, 0])
    with pytest.raises(MonteCarloError) as e:
        _local(N_FAIL, seed=21, sampler=sampler, chunk_size=CHUNK_FAIL)
    _check_failure(e.value, fail_ref, {3, 4, 5}, CHUNK_FAIL, N_FAIL)


def test_monte_carlo_single_failing_chunk_local(fail_ref):
    # chunks aligned with blocks: only the middle chunk fails
    n = SAMPLE_BLOCK * 2 + 500
    ref = _local(n, seed=21)
    _assert_same(ref, fail_ref, ALL_FIELDS, rows=slice(0, N_FAIL))
    sampler = _failing_sampler(ref.states[SAMPLE_BLOCK, 0])
    with pytest.raises(MonteCarloError) as e:
        _local(n, seed=21, sampler=sampler, chunk_size=SAMPLE_BLOCK)
    _check_failure(e.value, ref, {1}, SAMPLE_BLOCK, n)


def test_monte_carlo_failing_chunk_any_exception_local(fail_ref):
    class SamplerFailure(Exception):
        pass

    sampler = _failing_sampler(fail_ref.states[SAMPLE_BLOCK, 0], SamplerFailure)
    with pytest.raises(MonteCarloError) as e:
        _local(N_FAIL, seed=21, sampler=sampler, chunk_size=CHUNK_FAIL)
    _check_failure(e.value, fail_ref, {3, 4, 5}, CHUNK_FAIL, N_FAIL)


# --------------------------------------------------------------------------------------
# Dask
# --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster:
        with distributed.Client(cluster) as client:
            yield client


def test_monte_carlo_dask_equals_local(dask_client, fail_ref):
    r = monte_carlo(N_FAIL, seed=21, client=dask_client, chunk_size=CHUNK_FAIL, progress=False)
    _assert_same(r, fail_ref, ALL_FIELDS)
    assert r.seed == 21
    # default chunking on the cluster, with the progress bar
    _assert_same(monte_carlo(N_FAIL, seed=21, client=dask_client), fail_ref, ALL_FIELDS)
    # another sampler and game
    kw = dict(sampler=DiskSampler(), attacker_accel=0.75, damping=0.0, target=(0.3, 0.2), seed=5, progress=False)
    _assert_same(monte_carlo(20_000, client=dask_client, chunk_size=3000, **kw),
                 monte_carlo(20_000, **kw), ALL_FIELDS)


def test_monte_carlo_dask_failing_chunk(dask_client, fail_ref):
    sampler = _failing_sampler(fail_ref.states[SAMPLE_BLOCK, 0])
    with pytest.raises(MonteCarloError) as e:
        monte_carlo(N_FAIL, sampler, seed=21, client=dask_client, chunk_size=CHUNK_FAIL, progress=False)
    _check_failure(e.value, fail_ref, {3, 4, 5}, CHUNK_FAIL, N_FAIL)
    # blocks aligned with chunks: a single failing chunk
    with pytest.raises(MonteCarloError) as e:
        monte_carlo(N_FAIL, sampler, seed=21, client=dask_client, chunk_size=SAMPLE_BLOCK, progress=False)
    _check_failure(e.value, fail_ref, {1}, SAMPLE_BLOCK, N_FAIL)
    # the cluster is still usable afterwards
    _assert_same(monte_carlo(5000, seed=21, client=dask_client, chunk_size=2000, progress=False), fail_ref,
                 ALL_FIELDS, rows=slice(0, 5000))


def test_monte_carlo_dask_failing_chunk_any_exception(dask_client, fail_ref):
    class SamplerFailure(Exception):
        pass

    sampler = _failing_sampler(fail_ref.states[SAMPLE_BLOCK, 0], SamplerFailure)
    with pytest.raises(MonteCarloError) as e:
        monte_carlo(N_FAIL, sampler, seed=21, client=dask_client, chunk_size=CHUNK_FAIL, progress=False)
    _check_failure(e.value, fail_ref, {3, 4, 5}, CHUNK_FAIL, N_FAIL)


# --------------------------------------------------------------------------------------
# summary and save
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("confidence", [0.95, 0.9, 0.99, 0.5])
def test_summary(fail_ref, confidence):
    r = fail_ref
    s = r.statistics() if confidence == 0.95 else r.statistics(confidence)
    n = len(r)
    wins = int(np.sum(r.outcome == 1))
    assert s["n"] == n
    assert s["confidence"] == confidence
    assert s["attacker_win_rate"] == wins / n
    lo, hi = s["attacker_win_rate_ci"]
    elo, ehi = _wilson(wins, n, confidence)
    assert lo == pytest.approx(elo, rel=1e-8, abs=1e-12)
    assert hi == pytest.approx(ehi, rel=1e-8, abs=1e-12)
    assert lo < wins / n < hi
    dv = r.value[r.outcome == 0]
    q = s["defender_win_value_quantiles"]
    assert set(q) == {"q05", "q25", "q50", "q75", "q95"}
    for key, p in (("q05", 0.05), ("q25", 0.25), ("q50", 0.5), ("q75", 0.75), ("q95", 0.95)):
        assert q[key] == pytest.approx(float(np.quantile(dv, p)), rel=1e-12, abs=1e-15)
    assert s["defender_win_value_mean"] == pytest.approx(float(dv.mean()), rel=1e-12)
    mix = s["strategy_mix"]
    assert set(mix) == set(STRATEGIES)
    assert sum(mix.values()) == pytest.approx(1.0, abs=1e-12)
    for k, name in enumerate(STRATEGIES):
        assert mix[name] == pytest.approx(np.mean(r.strategy == k), abs=1e-15)
    assert s["terminal_time_mean"] == pytest.approx(float(np.mean(r.terminal_time)), rel=1e-12)
    assert s["elapsed_seconds"] == r.elapsed
    assert s["states_per_second"] == pytest.approx(n / r.elapsed)
    text = r.summary()
    assert "attacker win rate" in text and f"{n:,} states" in text


def test_summary_wider_interval_for_higher_confidence(fail_ref):
    widths = [np.diff(fail_ref.statistics(c)["attacker_win_rate_ci"])[0] for c in (0.5, 0.9, 0.95, 0.99)]
    assert all(w > 0 for w in widths) and widths == sorted(widths)


@pytest.mark.parametrize("confidence", [1.0, 1.5, float("nan")])
def test_summary_rejects_bad_confidence(fail_ref, confidence):
    with pytest.raises(ValueError, match="confidence") as e:
        fail_ref.statistics(confidence)
    assert_clean_error(e)


@pytest.mark.parametrize("confidence", [0.0, -0.5])
def test_summary_rejects_nonpositive_confidence(fail_ref, confidence):
    with pytest.raises(ValueError, match="confidence"):
        fail_ref.statistics(confidence)


def test_save(tmp_path):
    r = _local(5000, seed=8, target=(0.5, 0.25), damping=0.5)
    path = tmp_path / "mc.npz"
    r.save(path)
    with np.load(path) as z:
        assert {"states", "header", *FIELDS} <= set(z.files)
        for name in ALL_FIELDS:
            a = getattr(r, name)
            assert z[name].dtype == a.dtype and z[name].shape == a.shape, name
            assert np.array_equal(_bits(z[name]) if a.dtype.kind == "f" else z[name],
                                  _bits(a) if a.dtype.kind == "f" else a), name
        head = json.loads(str(z["header"][()]))
    assert head["kind"] == "MonteCarloResult" and head["seed"] == "8"
    assert (head["attacker_max_accel"], head["defender_max_accel"], head["mu"], head["target"]) == (1.0, 2.0, 0.5,
                                                                                                [0.5, 0.25])


# --------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------


GOOD = np.zeros((4, 8))
GOOD[:, 0] = 1.0


@pytest.mark.parametrize(
    "states, exc",
    [(np.zeros((5, 7)), ValueError), (np.zeros(8), ValueError), (np.zeros((2, 4, 8)), ValueError),
     (np.zeros((5, 9)), ValueError), (np.zeros(()), ValueError), (np.zeros((3, 8), dtype=object), TypeError),
     (np.full((3, 8), "1.0"), TypeError), ("states", TypeError), (np.zeros((3, 8), dtype=bool), TypeError),
     (np.zeros((3, 8), dtype=complex), TypeError)],
    ids=["N7", "1d", "3d", "N9", "0d", "object", "str-array", "str", "bool", "complex"],
)
def test_solve_batch_bad_states(states, exc):
    with pytest.raises(exc, match="states") as e:
        solve_batch(states, 1.0, 2.0, 1.0)
    assert_clean_error(e)


def test_solve_batch_nan_rows_listed():
    st = np.tile(GOOD[:1], (10, 1))
    st[3, 1] = np.nan
    st[7, 5] = np.inf
    with pytest.raises(ValueError, match="states") as e:
        solve_batch(st, 1.0, 2.0, 1.0)
    assert_clean_error(e)
    assert "rows 3, 7" in str(e.value)
    assert "2 row" in str(e.value)
    # many bad rows: the list is cut short
    st = np.full((30, 8), np.nan)
    with pytest.raises(ValueError, match="rows 0, 1, 2") as e:
        solve_batch(st, 1.0, 2.0, 1.0)
    assert_clean_error(e)
    assert "30 row" in str(e.value) and "..." in str(e.value)
    # huge magnitudes
    st = np.tile(GOOD[:1], (5, 1))
    st[2, 3] = 1e200
    with pytest.raises(ValueError, match="states") as e:
        solve_batch(st, 1.0, 2.0, 1.0)
    assert_clean_error(e)
    assert "2" in str(e.value)


@pytest.mark.parametrize(
    "args, kw, name",
    [((2.0, 2.0, 1.0), {}, "attacker_accel"), ((3.0, 2.0, 1.0), {}, "attacker_accel"),
     ((1.0, 2.0, -0.1), {}, "damping"), ((1.0, 2.0, float("nan")), {}, "damping"),
     ((0.0, 2.0, 1.0), {}, "attacker_accel"), ((1.0, float("inf"), 1.0), {}, "defender_accel"),
     ((-1.0, 2.0, 1.0), {}, "attacker_accel"), (("1", 2.0, 1.0), {}, "attacker_accel"),
     ((1.0, 2.0, 1.0, (0.0,)), {}, "target"), ((1.0, 2.0, 1.0, (0.0, float("nan"))), {}, "target"),
     ((1.0, 2.0, 1.0), {"threads": 0}, "threads"), ((1.0, 2.0, 1.0), {"threads": -2}, "threads"),
     ((1.0, 2.0, 1.0), {"threads": 1.5}, "threads"), ((1.0, 2.0, 1.0), {"threads": True}, "threads")],
)
def test_solve_batch_bad_constants(args, kw, name):
    with pytest.raises((ValueError, TypeError), match=name) as e:
        solve_batch(GOOD, *args, **kw)
    assert_clean_error(e)


@pytest.mark.parametrize(
    "kw, name",
    [(dict(n=0), "^n "), (dict(n=-5), "^n "), (dict(n=2.5), "^n "), (dict(n="10"), "^n "), (dict(n=True), "^n "),
     (dict(n=None), "^n "), (dict(seed=-1), "seed"), (dict(seed=1.5), "seed"), (dict(seed="1"), "seed"),
     (dict(chunk_size=0), "chunk_size"), (dict(chunk_size=-100), "chunk_size"), (dict(chunk_size=2.5), "chunk_size"),
     (dict(chunk_size=True), "chunk_size"), (dict(attacker_accel=2.0), "attacker_accel"),
     (dict(attacker_accel=2.5), "attacker_accel"), (dict(damping=-1.0), "damping"), (dict(target=(1, 2, 3)), "target"),
     (dict(sampler=42), "sampler"), (dict(sampler="box"), "sampler")],
    ids=lambda v: repr(v) if not isinstance(v, dict) else None,
)
def test_monte_carlo_bad_arguments(kw, name):
    kw = {"n": 1000, "progress": False, **kw}
    with pytest.raises((ValueError, TypeError), match=name if name.startswith("^") else rf"\b{name}\b") as e:
        monte_carlo(**kw)
    assert_clean_error(e)


def test_monte_carlo_accepts_numpy_integers():
    _assert_same(_local(np.int64(1500), seed=np.uint32(3), chunk_size=np.int32(700)), _local(1500, seed=3),
                 ALL_FIELDS)


# --------------------------------------------------------------------------------------
# CLI
# --------------------------------------------------------------------------------------


def test_cli_montecarlo_writes_npz(tmp_path, capsys):
    from dampedra.cli import main

    out = tmp_path / "mc.npz"
    assert main(["montecarlo", "--n", "20000", "--seed", "1", "--out", str(out), "-q"]) == 0
    assert capsys.readouterr().out == ""
    ref = monte_carlo(20000, BoxSampler(), seed=1, progress=False)
    with np.load(out) as z:
        for name in ALL_FIELDS:
            assert np.array_equal(z[name], getattr(ref, name)), name
            assert z[name].dtype == getattr(ref, name).dtype
    r = dampedra.load(out)
    assert (r.attacker_max_accel, r.defender_max_accel, r.damping, tuple(r.target), r.seed) == (1.0, 2.0, 1.0,
                                                                                                 (0.0, 0.0), 1)
    assert r.sampler == BoxSampler()
    # the chunk size does not change the result; the summary is printed without -q
    out2 = tmp_path / "mc2.npz"
    assert main(["montecarlo", "--n", "20000", "--seed", "1", "--out", str(out2), "--chunk-size", "3000"]) == 0
    printed = capsys.readouterr().out
    assert "attacker win rate" in printed and "20,000 states" in printed and str(out2) in printed
    with np.load(out) as a, np.load(out2) as b:
        for name in ALL_FIELDS:
            assert np.array_equal(a[name], b[name]), name


def test_cli_montecarlo_options(tmp_path):
    from dampedra.cli import main

    out = tmp_path / "mc.npz"
    # (a value starting with "-" needs the --opt=value form: argparse takes "-1,1,0,2" for an option)
    argv = ["montecarlo", "--n", "3000", "--seed", "4", "--box=-1,1,0,2", "--velocity-box", "0,0.5,-0.5,0",
            "--ua", "0.5", "--ud", "1.5", "--mu", "0", "--target", "0.5,0.5", "--out", str(out), "-q"]
    assert main(argv) == 0
    sampler = BoxSampler(((-1, 1), (0, 2)), ((-1, 1), (0, 2)), ((0, 0.5), (-0.5, 0)), ((0, 0.5), (-0.5, 0)))
    ref = monte_carlo(3000, sampler, 0.5, 1.5, 0.0, (0.5, 0.5), seed=4, progress=False)
    with np.load(out) as z:
        for name in ALL_FIELDS:
            assert np.array_equal(z[name], getattr(ref, name)), name


@pytest.mark.parametrize(
    "extra, words",
    [(["--box", "1,0,0,1"], ["--box", "minimum"]), (["--velocity-box", "0,1,1,0"], ["--velocity-box", "minimum"]),
     (["--seed", "-1"], ["--seed"]), (["--ua", "3"], ["--ua", "u_D"]), (["--mu", "-1"], ["--mu", ">= 0"]),
     (["--n", "0"], ["--n", "positive"]), (["--chunk-size", "0"], ["--chunk-size", "positive integer"]),
     (["--box", "1,2,3"], ["--box", "4"]), (["--n", "many"], ["--n"])],
    ids=["box", "velocity-box", "seed", "ua", "mu", "n0", "chunk0", "box-3", "n-text"],
)
def test_cli_montecarlo_bad_values_exit_2(tmp_path, capsys, extra, words):
    from dampedra.cli import main

    out = tmp_path / "mc.npz"
    with pytest.raises(SystemExit) as e:
        main(["montecarlo", "--n", "100", "--out", str(out), "-q", *extra])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err and "panicked" not in err
    for w in words:
        assert w in err, (w, err)
    assert not out.exists()
