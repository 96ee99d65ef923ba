"""Full region map (labels and both MRR masks) of the paper's case 2 on a 4096 x 4096
grid over (-1, 1, -1, 1): points per second on all cores and on one, the parallel
speed-up, and the cost relative to the core's reaching-time throughput (one player's
reaching times on the same grid).

Run:  python benches/bench_region_map.py [--n 4096]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import dampedra
from dampedra import _core

TARGET_SECONDS = 10.0
TARGET_SPEEDUP = 1.8


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=4096, help="grid side (default 4096)")
    args = ap.parse_args()
    n = args.n
    game = dampedra.Game.paper_case(2)
    extent = (-1.0, 1.0, -1.0, 1.0)
    cores = os.cpu_count() or 1

    game.region_map(extent, 256, progress=False)  # warm-up
    t_all, m = timed(lambda: game.region_map(extent, n, progress=False))
    t_one, m1 = timed(lambda: game.region_map(extent, n, progress=False, threads=1))
    assert np.array_equal(m.labels, m1.labels), "labels depend on the thread count"

    # reaching times of the defender on the same cell centres, all cores
    xs = m.x
    pts = np.empty((n, n, 2))
    pts[..., 0] = xs[None, :]
    pts[..., 1] = m.y[:, None]
    pts = pts.reshape(-1, 2)
    t_rt, _ = timed(lambda: _core.reaching_times(game.defender._core(), game.damping, pts))

    cells = n * n
    print(f"region map of case 2, {n} x {n} = {cells:,} cells, {cores} cores")
    print("labels: " + ", ".join(f"{k} {v:.3%}" for k, v in m.fractions().items()))
    print(f"{'':36s}{'measured':>12s}{'target':>12s}")
    print(f"{'whole map, all cores [s]':36s}{t_all:12.2f}{'<= ' + str(TARGET_SECONDS):>12s}")
    print(f"{'throughput, all cores [Mpts/s]':36s}{cells / t_all / 1e6:12.2f}")
    print(f"{'whole map, 1 thread [s]':36s}{t_one:12.2f}")
    print(f"{'parallel speed-up (1 -> ' + str(cores) + ')':36s}{t_one / t_all:12.2f}{'>= ' + str(TARGET_SPEEDUP):>12s}")
    print(f"{'reaching times, one player [Mpts/s]':36s}{cells / t_rt / 1e6:12.2f}")
    print(f"{'map time / reaching-time time':36s}{t_all / t_rt:12.2f}")


if __name__ == "__main__":
    main()
