"""Monte Carlo throughput: 1,000,000 random states locally (all cores) and through a
2-worker Dask LocalCluster (worker processes, one thread each), with the overhead ratio
of the distributed path. Both runs use the same seed and must give the same result.

Run:  python benches/bench_montecarlo.py [--n 1000000]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import dampedra

TARGET_SECONDS = 60.0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1_000_000)
    args = ap.parse_args()
    n = args.n
    dampedra.monte_carlo(20_000, progress=False)  # warm-up
    t0 = time.perf_counter()
    local = dampedra.monte_carlo(n, seed=0, progress=False)
    t_local = time.perf_counter() - t0

    from dask.distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        client.submit(lambda: dampedra.__version__).result()  # workers have imported the package
        t0 = time.perf_counter()
        dist = dampedra.monte_carlo(n, seed=0, client=client, progress=False)
        t_dist = time.perf_counter() - t0
    same = np.array_equal(local.value, dist.value, equal_nan=True) and np.array_equal(local.outcome, dist.outcome)
    print(f"{n:,} random states (BoxSampler defaults), seed 0")
    print(local.format_summary())
    print(f"{'':40s}{'measured':>12s}{'target':>12s}")
    print(f"{'local, all cores [s]':40s}{t_local:12.2f}{'<= ' + str(TARGET_SECONDS):>12s}")
    print(f"{'local [states/s]':40s}{n / t_local:12,.0f}")
    print(f"{'Dask LocalCluster, 2 workers [s]':40s}{t_dist:12.2f}")
    print(f"{'Dask [states/s]':40s}{n / t_dist:12,.0f}")
    print(f"{'distributed / local time':40s}{t_dist / t_local:12.2f}")
    print(f"distributed result equals the local one: {same}")


if __name__ == "__main__":
    main()
