"""Monte Carlo throughput: 1,000,000 random states locally (all cores) and through a
2-worker Dask LocalCluster (worker processes, one thread each), with the overhead ratio
of the distributed path. Both runs use the same seed and must give the same result.

``--memory N`` measures the streaming summary instead: ``N`` states (the target is for
2e7) with ``summary_only=True``, and with a run directory, each in a child process whose
peak resident memory is read from the kernel (``getrusage``), beside the full in-memory
run of ``--n`` states in the same invocation. Targets: under 500 MB resident whatever N,
at no less than 90 % of the full run's states per second.

Run:  python benches/bench_montecarlo.py [--n 1000000]
      python benches/bench_montecarlo.py --memory 20000000 --n 1000000
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time

import numpy as np

import dampedra

TARGET_SECONDS = 60.0
TARGET_RSS_MB = 500.0
TARGET_RATE_RATIO = 0.9

CHILD = """
import json, resource, sys, time, dampedra
n, mode, out = int(sys.argv[1]), sys.argv[2], sys.argv[3]
dampedra.monte_carlo(20_000, progress=False)  # warm-up, as in the parent
t0 = time.perf_counter()
r = dampedra.monte_carlo(n, seed=0, progress=False, summary_only=(mode != "full"),
                         out=(out if mode == "dir" else None))
dt = time.perf_counter() - t0
s = r.statistics(exact_quantiles=False) if mode != "full" else r.statistics()
print(json.dumps(dict(seconds=dt, rss_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                      win_rate=s["attacker_win_rate"], n=s["n"])))
"""


def child(n: int, mode: str, out: str = "-") -> dict:
    p = subprocess.run([sys.executable, "-c", CHILD, str(n), mode, out], capture_output=True, text=True, check=True)
    return json.loads(p.stdout.strip().splitlines()[-1])


def memory(n_stream: int, n_full: int) -> None:
    full = child(n_full, "full")
    stream = child(n_stream, "summary")
    with tempfile.TemporaryDirectory() as tmp:
        stored = child(n_stream, "dir", tmp + "/run")
    rate = lambda r: r["n"] / r["seconds"]  # noqa: E731
    print(f"streaming summary: {n_stream:,} states; baseline: the full in-memory run of {n_full:,}")
    print(f"{'':46s}{'measured':>12s}{'target':>12s}")
    print(f"{'full run, peak RSS [MB]':46s}{full['rss_mb']:12.0f}")
    print(f"{'full run [states/s]':46s}{rate(full):12,.0f}")
    for name, r in (("summary_only", stream), ("summary_only + run directory", stored)):
        print(f"{name + ', peak RSS [MB]':46s}{r['rss_mb']:12.0f}{'< ' + str(int(TARGET_RSS_MB)):>12s}")
        print(f"{name + ' [states/s]':46s}{rate(r):12,.0f}")
        print(f"{name + ' rate / full rate':46s}{rate(r) / rate(full):12.2f}{'>= ' + str(TARGET_RATE_RATIO):>12s}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=lambda v: int(float(v)), default=1_000_000)
    ap.add_argument("--memory", type=float, default=None, metavar="N",
                    help="measure the streaming summary on N states instead (e.g. 2e7)")
    args = ap.parse_args()
    n = args.n
    if args.memory is not None:
        memory(int(args.memory), n)
        return
    dampedra.monte_carlo(20_000, progress=False)  # warm-up
    t0 = time.perf_counter()
    local = dampedra.monte_carlo(n, seed=0, progress=False)
    t_local = time.perf_counter() - t0

    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as client:
        client.submit(lambda: dampedra.__version__).result()  # workers have imported the package
        t0 = time.perf_counter()
        dist = dampedra.monte_carlo(n, seed=0, client=client, progress=False)
        t_dist = time.perf_counter() - t0
    same = np.array_equal(local.value, dist.value, equal_nan=True) and np.array_equal(local.outcome, dist.outcome)
    print(f"{n:,} random states (BoxSampler defaults), seed 0")
    print(local.summary())
    print(f"{'':40s}{'measured':>12s}{'target':>12s}")
    print(f"{'local, all cores [s]':40s}{t_local:12.2f}{'<= ' + str(TARGET_SECONDS):>12s}")
    print(f"{'local [states/s]':40s}{n / t_local:12,.0f}")
    print(f"{'Dask LocalCluster, 2 workers [s]':40s}{t_dist:12.2f}")
    print(f"{'Dask [states/s]':40s}{n / t_dist:12,.0f}")
    print(f"{'distributed / local time':40s}{t_dist / t_local:12.2f}")
    print(f"distributed result equals the local one: {same}")


if __name__ == "__main__":
    main()
