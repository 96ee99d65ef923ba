"""Long work stops soon after Ctrl-C (SIGINT): region maps and Monte Carlo run in short
chunks with the GIL released between them."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

SCRIPT = r"""
import sys, time
import dampedra as d
print("ready", flush=True)
if sys.argv[1] == "map":
    d.Game.paper_case(2).region_map((-1, 1, -1, 1), 16384, masks=False, progress=False)
else:
    d.monte_carlo(5_000_000, progress=False)
print("finished", flush=True)
"""


@pytest.mark.skipif(os.name == "nt", reason="POSIX signals")
@pytest.mark.parametrize("job", ["map", "montecarlo"])
def test_ctrl_c_stops_within_a_second(job):
    p = subprocess.Popen([sys.executable, "-c", SCRIPT, job], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert p.stdout.readline().strip() == "ready"
        time.sleep(1.0)  # well inside the work (16384^2 cells / 5M states take far longer)
        assert p.poll() is None, "the job ended before the signal"
        t0 = time.perf_counter()
        p.send_signal(signal.SIGINT)
        p.wait(timeout=10)
        elapsed = time.perf_counter() - t0
    finally:
        if p.poll() is None:
            p.kill()
    out, err = p.communicate()
    assert "finished" not in out
    assert "KeyboardInterrupt" in err
    assert elapsed < 1.0, f"took {elapsed:.2f} s to stop"
