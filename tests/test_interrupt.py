"""Long work stops soon after Ctrl-C (SIGINT), however the work is chunked: every parallel
loop of the core polls a stop flag per block while the calling thread watches Python's
signal handlers, so one call into the core (a whole region map, a whole Monte Carlo batch)
ends within a fraction of a second of the signal.

The child process reports the monotonic time at which KeyboardInterrupt reached Python;
the parent compares it with the time it sent the signal (CLOCK_MONOTONIC is shared by the
processes of one machine). Each job is sized to take far longer than the test waits, and
the child says so if it ever finishes."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from interrupting import default_sigint

SCRIPT = r"""
import sys, time
import numpy as np
import dampedra as d
job = sys.argv[1]
g = d.Game.paper_case(2)
if job == "solve_batch":
    states = d.BoxSampler()(np.random.default_rng(0), 1_000_000)
print("ready", flush=True)
try:
    if job == "map_chunks":
        g.region_map((-1, 1, -1, 1), 16384, masks=False, progress=False)
    elif job == "map_one_call":
        # the whole grid in one call into the core
        d.region_map(g, (-1, 1, -1, 1), 6000, masks=False, progress=False, chunk_cells=6000 * 6000)
    elif job == "montecarlo_one_chunk":
        d.monte_carlo(1_000_000, chunk_size=1_000_000, progress=False)
    elif job == "solve_batch":
        d.solve_batch(states, 1.0, 2.0, 1.0)
    else:
        raise SystemExit("unknown job " + job)
except KeyboardInterrupt:
    print("interrupted", time.monotonic(), flush=True)
    raise
print("finished", flush=True)
"""

#: The goal is 0.2 s; the bound leaves room for a machine loaded by other work.
BOUND_S = 1.0


@pytest.mark.skipif(os.name == "nt", reason="POSIX signals")
@pytest.mark.parametrize("job", ["map_chunks", "map_one_call", "montecarlo_one_chunk", "solve_batch"])
def test_ctrl_c_stops_soon_whatever_the_chunking(job):
    env = dict(os.environ, RAYON_NUM_THREADS="2")
    p = subprocess.Popen([sys.executable, "-c", SCRIPT, job], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, env=env, preexec_fn=default_sigint)
    try:
        assert p.stdout is not None
        assert p.stdout.readline().strip() == "ready"
        time.sleep(1.0)  # inside the work: each job takes many seconds
        assert p.poll() is None, "the job ended before the signal"
        t0 = time.monotonic()
        p.send_signal(signal.SIGINT)
        p.wait(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
        out, err = p.communicate()
    assert "finished" not in out, "the work ended before the signal: make it longer"
    assert "KeyboardInterrupt" in err
    line = [ln for ln in out.splitlines() if ln.startswith("interrupted")]
    assert line, out + err
    elapsed = float(line[0].split()[1]) - t0
    assert 0.0 <= elapsed < BOUND_S, f"took {elapsed:.3f} s from the signal to KeyboardInterrupt"
