"""Runs a script in a child Python, sends it SIGINT once it is inside its work, and
measures how long it takes to stop (shared by the Ctrl-C tests)."""

from __future__ import annotations

import signal
import subprocess
import sys
import time


def default_sigint() -> None:
    """``preexec_fn`` of the children: SIGINT at its default, so that the child's Python
    installs its KeyboardInterrupt handler even when this test run was started with SIGINT
    ignored (a background job of a non-interactive shell inherits SIG_IGN, and Python then
    leaves SIGINT ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def interrupt_after(script: str, wait: float, timeout: float = 60.0) -> tuple:
    """Starts ``script`` (which prints ``ready`` before its long work and ``finished``
    after it), waits ``wait`` seconds past ``ready``, sends SIGINT and returns
    ``(seconds from the signal to the exit, stdout, stderr)``. Fails when the work ended
    before the signal."""
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=default_sigint)
    try:
        assert p.stdout is not None and p.stdout.readline().strip() == "ready"
        time.sleep(wait)
        assert p.poll() is None, "the work ended before the signal"
        t0 = time.perf_counter()
        p.send_signal(signal.SIGINT)
        p.wait(timeout=timeout)
        elapsed = time.perf_counter() - t0
    finally:
        if p.poll() is None:
            p.kill()
    out, err = p.communicate()
    return elapsed, out, err
