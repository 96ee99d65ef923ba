"""Run directories: Monte Carlo that never loses work.

A run written chunk by chunk to a directory resumes after Ctrl-C, a SIGKILL of the
process, or a Dask worker killed mid-run, and the result is bitwise the uninterrupted
one; a directory written with other settings is refused, naming the setting; the
streaming summary agrees with the summary of the whole result.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

import dampedra
from dampedra.montecarlo import SUMMARY_QUANTILES, VALUE_EDGES

pytest.importorskip("pyarrow")

ARRAYS = ("states", "outcome", "strategy", "value", "terminal_point", "terminal_time", "caveats")


def assert_same(a, b):
    for k in ARRAYS:
        x, y = getattr(a, k), getattr(b, k)
        assert x.dtype == y.dtype and x.shape == y.shape, k
        assert np.array_equal(x, y, equal_nan=True), k
    for k in ("attacker_max_accel", "defender_max_accel", "damping", "target", "seed", "include_r_iii"):
        assert getattr(a, k) == getattr(b, k), k


N, CHUNK = 6000, 500


@pytest.fixture(scope="module")
def reference():
    return dampedra.monte_carlo(N, chunk_size=CHUNK, seed=11, progress=False)


def test_a_run_directory_holds_the_result_bitwise(reference, tmp_path):
    out = tmp_path / "run"
    r = dampedra.monte_carlo(N, chunk_size=CHUNK, seed=11, progress=False, out=out)
    assert_same(r, reference)
    assert r.rows_computed is None
    files = sorted(p.name for p in out.iterdir())
    assert files == ["chunk-%06d.parquet" % i for i in range(N // CHUNK)] + ["manifest.json"]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["n"] == N and manifest["chunk_size"] == CHUNK and manifest["kind"] == "MonteCarloResult"
    assert manifest["settings"]["seed"] == "11" and manifest["dampedra_version"] == dampedra.__version__
    run = dampedra.load_run(out)
    assert run.complete and run.missing == []
    assert_same(run.result(), reference)
    df = run.to_pandas(["row", "value"])
    assert list(df.columns) == ["row", "value"] and len(df) == N
    assert np.array_equal(df["value"].to_numpy(), reference.value, equal_nan=True)
    assert run.dataset().count_rows() == N


def test_resuming_computes_only_the_missing_chunks(reference, tmp_path):
    out = tmp_path / "run"
    dampedra.monte_carlo(N, chunk_size=CHUNK, seed=11, progress=False, out=out)
    for i in (0, 5, 11):
        (out / f"chunk-{i:06d}.parquet").unlink()
    # a temporary file of a killed run is never read, and removed on resume
    (out / "chunk-000003.parquet.tmp-1-deadbeef").write_bytes(b"partial")
    assert dampedra.load_run(out).missing == [0, 5, 11]
    r = dampedra.monte_carlo(N, seed=11, progress=False, out=out)  # chunk size from the manifest
    assert_same(r, reference)
    assert r.rows_computed == 3 * CHUNK
    assert not list(out.glob("*.tmp-*"))


def test_a_damaged_chunk_is_refused_by_name(tmp_path):
    out = tmp_path / "run"
    dampedra.monte_carlo(1000, chunk_size=500, progress=False, out=out)
    (out / "chunk-000001.parquet").write_bytes(b"not parquet")
    with pytest.raises(dampedra.RunDirectoryError, match="chunk-000001.parquet"):
        dampedra.monte_carlo(1000, progress=False, out=out)
    with pytest.raises(dampedra.RunDirectoryError, match="chunk-000001.parquet"):
        dampedra.load_run(out).result()


@pytest.mark.parametrize("change, setting", [
    (dict(seed=12), "seed"),
    (dict(n=N + 1), "n"),
    (dict(chunk_size=CHUNK + 1), "chunk_size"),
    (dict(damping=0.5), "mu"),
    (dict(attacker_accel=0.9), "attacker_max_accel"),
    (dict(target=(0.5, 0.0)), "target"),
    (dict(include_r_iii=False), "include_r_iii"),
    (dict(sampler=dampedra.BoxSampler(attacker_velocity=((-2.0, 2.0), (-1.0, 1.0)))), "sampler"),
    (dict(sampler=dampedra.DiskSampler()), "sampler"),
])
def test_other_settings_are_refused_naming_the_setting(tmp_path, change, setting):
    out = tmp_path / "run"
    dampedra.monte_carlo(1000, chunk_size=CHUNK, seed=11, progress=False, out=out)
    kw = dict(n=1000, chunk_size=CHUNK, seed=11, progress=False, out=out)
    kw.update(change)
    n = kw.pop("n")
    with pytest.raises(dampedra.RunDirectoryError, match=rf"written with {setting} = ") as info:
        dampedra.monte_carlo(n, **kw)
    assert info.value.setting == setting
    assert isinstance(info.value, dampedra.InvalidArgumentError)


def test_directories_that_are_not_runs_are_refused(tmp_path):
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    with pytest.raises(dampedra.RunDirectoryError, match="not empty"):
        dampedra.monte_carlo(100, progress=False, out=tmp_path / "busy")
    (tmp_path / "file").write_text("x")
    with pytest.raises(dampedra.RunDirectoryError, match="not a directory"):
        dampedra.monte_carlo(100, progress=False, out=tmp_path / "file")
    out = tmp_path / "run"
    dampedra.monte_carlo(100, progress=False, out=out)
    with pytest.raises(dampedra.RunDirectoryError, match="resume"):
        dampedra.monte_carlo(100, progress=False, out=out, resume=False)
    with pytest.raises(dampedra.RunDirectoryError, match="not a run directory"):
        dampedra.load_run(tmp_path / "busy")


def test_the_streaming_summary_agrees_with_the_whole_result(reference, tmp_path):
    full = reference.statistics()
    for out in (None, tmp_path / "run"):
        s = dampedra.monte_carlo(N, chunk_size=CHUNK, seed=11, progress=False, summary_only=True, out=out)
        assert isinstance(s, dampedra.MonteCarloSummary) and len(s) == N
        got = s.statistics()
        for key in ("n", "attacker_win_rate", "attacker_win_rate_ci", "strategy_mix", "certified_share",
                    "caveat_counts"):
            assert got[key] == full[key], key
        for key in ("defender_win_value_mean", "terminal_time_mean"):
            assert got[key] == pytest.approx(full[key], rel=1e-12), key
        if out is None:
            assert got["quantiles_exact"] is False
            for k, v in got["defender_win_value_quantiles"].items():
                assert abs(v - full["defender_win_value_quantiles"][k]) <= VALUE_EDGES[1], k
        else:
            assert got["quantiles_exact"] is True
            assert got["defender_win_value_quantiles"] == full["defender_win_value_quantiles"]
            assert dampedra.load_run(out).summarize().statistics()["defender_win_value_quantiles"] == \
                full["defender_win_value_quantiles"]
            assert_same(dampedra.load_run(out).result(), reference)
    assert len(full["defender_win_value_quantiles"]) == len(SUMMARY_QUANTILES)


def test_histogram_quantiles_against_numpy():
    rng = np.random.default_rng(3)
    v = rng.gamma(2.0, 0.4, size=20_000)
    st = dampedra.MonteCarloStats.of(np.zeros(v.size, np.uint8), np.ones(v.size, np.uint8), v, v,
                                     np.zeros(v.size, np.uint8))
    for q in (0.01, 0.05, 0.5, 0.95, 0.99):
        assert abs(st.histogram_quantile(q) - np.quantile(v, q)) <= VALUE_EDGES[1]


# ---------------------------------------------------------------------------------------
# killed runs
# ---------------------------------------------------------------------------------------

KILL_N, KILL_CHUNK = 9000, 300


def _child(out: str) -> subprocess.Popen:
    script = textwrap.dedent(f"""
        import dampedra, sys
        print("ready", flush=True)
        dampedra.monte_carlo({KILL_N}, chunk_size={KILL_CHUNK}, seed=5, progress=False, out={out!r})
        print("finished", flush=True)
    """)
    return subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def test_sigkill_three_times_then_resume_is_bitwise(tmp_path):
    """SIGKILL of the process (no handler runs) at three random points of the run, then
    a resume: the result is the uninterrupted run's, bitwise, and every chunk on disk
    is whole."""
    out = str(tmp_path / "run")
    reference = dampedra.monte_carlo(KILL_N, chunk_size=KILL_CHUNK, seed=5, progress=False)
    rng = np.random.default_rng(2024)
    chunks = KILL_N // KILL_CHUNK
    seen = []
    for _ in range(3):
        before = len(list((tmp_path / "run").glob("chunk-*.parquet"))) if os.path.isdir(out) else 0
        p = _child(out)
        try:
            assert p.stdout.readline().strip() == "ready"
            # wait until this child has written at least one chunk of its own, then a bit more
            deadline = time.monotonic() + 60
            while (len(list((tmp_path / "run").glob("chunk-*.parquet"))) if os.path.isdir(out) else 0) <= before:
                assert p.poll() is None, p.communicate()
                assert time.monotonic() < deadline
                time.sleep(0.005)
            time.sleep(float(rng.uniform(0.0, 0.4)))
            p.send_signal(signal.SIGKILL)
            p.wait(timeout=30)
        finally:
            if p.poll() is None:
                p.kill()
            p.communicate()
        done = len(dampedra.load_run(out).finished)
        seen.append(done)
        if done == chunks:
            break
    assert seen[0] < chunks, "the first kill came after the run had finished"
    for i in dampedra.load_run(out).finished:  # every chunk under its final name is whole
        dampedra.load_run(out)._read(i)
    r = dampedra.monte_carlo(KILL_N, seed=5, progress=False, out=out)
    assert_same(r, reference)
    print("chunks on disk after each kill:", seen, "of", chunks)


def test_ctrl_c_in_the_cli_keeps_the_finished_chunks(tmp_path):
    from interrupting import default_sigint

    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "dampedra", "montecarlo", "--n", "8000", "--chunk-size", "200", "--seed", "2",
           "--out", str(out), "-q"]
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint,
                         cwd=tmp_path)
    try:
        deadline = time.monotonic() + 60
        while len(list(out.glob("chunk-*.parquet"))) < 2 if out.exists() else True:
            assert p.poll() is None, p.communicate()
            assert time.monotonic() < deadline
            time.sleep(0.01)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == 130, err
    assert "--resume" in err and "Traceback" not in err
    done = len(dampedra.load_run(out).finished)
    assert 2 <= done < 40
    # without --resume the directory is refused; with it the run completes
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2 and "--resume" in r.stderr
    r = subprocess.run(cmd[:-1] + ["--resume"], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert f"resuming {out}: {done} of 40 chunks finished" in r.stderr
    assert "8,000 states" in r.stdout
    s = subprocess.run([sys.executable, "-m", "dampedra", "montecarlo", "--summarize", str(out)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert s.returncode == 0 and "40 of 40 chunks finished" in s.stdout
    whole = dampedra.monte_carlo(8000, chunk_size=200, seed=2, progress=False)
    assert_same(dampedra.load_run(out).result(), whole)
    assert f"attacker win rate {whole.statistics()['attacker_win_rate']:.4f}" in s.stdout


def test_a_dask_worker_killed_mid_run_loses_nothing(tmp_path):
    """A LocalCluster of 3 worker processes; one is killed (SIGKILL) once the run has
    finished a few chunks. The scheduler computes that worker's chunks elsewhere and the
    result is the local one, bitwise."""
    pytest.importorskip("distributed")
    from dask.distributed import Client, LocalCluster

    n, chunk = 12_000, 300
    local = dampedra.monte_carlo(n, chunk_size=chunk, seed=9, progress=False)
    out = tmp_path / "run"
    with LocalCluster(n_workers=3, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        pids = list(client.run(os.getpid).values())
        assert len(pids) == 3
        box: dict = {}

        def work():
            try:
                box["result"] = dampedra.monte_carlo(n, chunk_size=chunk, seed=9, progress=False, client=client,
                                                     out=out)
            except BaseException as exc:  # pragma: no cover - reported below
                box["error"] = exc

        th = threading.Thread(target=work)
        th.start()
        deadline = time.monotonic() + 120
        while len(list(out.glob("chunk-*.parquet"))) < 3 if out.exists() else True:
            assert th.is_alive() and time.monotonic() < deadline
            time.sleep(0.01)
        done_at_kill = len(list(out.glob("chunk-*.parquet")))
        os.kill(pids[0], signal.SIGKILL)
        th.join(timeout=180)
        assert not th.is_alive()
    assert "error" not in box, box.get("error")
    assert done_at_kill < n // chunk, "the run finished before the kill"
    assert_same(box["result"], local)
    assert_same(dampedra.load_run(out).result(), local)


def test_team_runs_resume_bitwise(tmp_path):
    ref = dampedra.monte_carlo_teams(600, 3, 2, chunk_size=200, progress=False)
    out = tmp_path / "teams"
    dampedra.monte_carlo_teams(600, 3, 2, chunk_size=200, progress=False, out=out)
    (out / "chunk-000001.parquet").unlink()
    r = dampedra.monte_carlo_teams(600, 3, 2, chunk_size=200, progress=False, out=out)
    for got in (r, dampedra.load_run(out).result()):
        for k in ("kept_out", "through", "value_sum", "attackers", "defenders"):
            assert np.array_equal(getattr(got, k), getattr(ref, k)), k
        assert got.settings == ref.settings
    with pytest.raises(dampedra.RunDirectoryError, match="n_defenders"):
        dampedra.monte_carlo_teams(600, 3, 3, chunk_size=200, progress=False, out=out)
    # a run with a missing chunk: refused, or the finished configurations with partial
    (out / "chunk-000001.parquet").unlink()
    run = dampedra.load_run(out)
    with pytest.raises(dampedra.RunDirectoryError, match="partial=True"):
        run.result()
    part = run.result(partial=True)
    assert part.settings["rows"] == [[0, 200], [400, 600]]
    keep = np.r_[0:200, 400:600]
    for k in ("kept_out", "through", "value_sum", "attackers", "defenders"):
        assert np.array_equal(getattr(part, k), getattr(ref, k)[keep]), k
    with pytest.raises(dampedra.RunDirectoryError, match="TeamMonteCarloResult"):
        dampedra.monte_carlo(600, chunk_size=200, progress=False, out=out)


def test_team_summary_only_is_the_summary_of_the_whole_run(tmp_path):
    ref = dampedra.monte_carlo_teams(600, 3, 2, chunk_size=200, progress=False)
    s = dampedra.monte_carlo_teams(600, 3, 2, chunk_size=200, progress=False, summary_only=True)
    assert isinstance(s, dampedra.TeamMonteCarloSummary)
    assert s.statistics() == ref.statistics() and s.summary() == ref.summary()
    out = tmp_path / "teams"
    s2 = dampedra.monte_carlo_teams(600, 3, 2, chunk_size=200, progress=False, summary_only=True, out=out)
    assert s2.statistics() == ref.statistics()
    got = dampedra.load_run(out).result()
    assert np.array_equal(got.through, ref.through)


def test_callable_samplers_are_told_apart_by_their_draws(tmp_path):
    """Two callables of one name (two lambdas) are different samplers: the manifest keeps
    a digest of the first draws, and resuming with the other one is refused."""
    def f(rng, n):
        return dampedra.BoxSampler()(rng, n)

    def g(rng, n):
        return dampedra.BoxSampler()(rng, n) * 0.5

    g.__name__ = f.__name__ = "sampler"
    out = tmp_path / "run"
    dampedra.monte_carlo(100, f, chunk_size=40, progress=False, out=out)
    (out / "chunk-000001.parquet").unlink()
    with pytest.raises(dampedra.RunDirectoryError, match="sampler") as e:
        dampedra.monte_carlo(100, g, progress=False, out=out)
    assert e.value.setting == "sampler"
    r = dampedra.monte_carlo(100, f, progress=False, out=out)
    assert_same(r, dampedra.monte_carlo(100, f, chunk_size=40, progress=False))


def test_a_manifest_left_half_written_and_bad_manifests(tmp_path):
    out = tmp_path / "run"
    out.mkdir()
    (out / "manifest.json.tmp-1-ab").write_text("{")  # killed while writing its manifest
    r = dampedra.monte_carlo(100, chunk_size=50, progress=False, out=out)
    assert len(r) == 100 and not list(out.glob("*.tmp-*"))
    m = json.loads((out / "manifest.json").read_text())
    del m["chunk_size"]
    (out / "manifest.json").write_text(json.dumps(m))
    with pytest.raises(dampedra.RunDirectoryError, match="chunk_size"):
        dampedra.load_run(out)
    with pytest.raises(dampedra.RunDirectoryError, match="chunk_size"):
        dampedra.monte_carlo(100, progress=False, out=out)


def test_exact_quantiles_of_a_run_directory_are_numpys(tmp_path):
    """Read in two passes in bounded memory (the fixed histogram, then the values of the
    bins that hold the order statistics), bitwise numpy.quantile of all the values."""
    for n, chunk in ((777, 100), (50, 7), (3, 1)):
        out = tmp_path / f"run{n}"
        r = dampedra.monte_carlo(n, chunk_size=chunk, seed=3, progress=False, out=out)
        assert dampedra.load_run(out).value_quantiles() == r.statistics()["defender_win_value_quantiles"]
