"""Solver and simulation speed.

* solves per second on random states, on one core: the Rust batch path
  (``solve_batch(threads=1)``) and single ``Game.solve()`` calls from Python; the share
  of certified states and the caveat mix on the same random set;
* the paper's case 1 closed-loop simulation (both optimal) at the default step;
* ``dampedra reproduce`` end to end (optional, ``--reproduce``).

Run:  python benches/bench_solve.py [--n 20000] [--reproduce]
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np

import dampedra

TARGET_SOLVES = 20_000
TARGET_SIM = 0.1
TARGET_REPRODUCE = 120.0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=20_000)
    ap.add_argument("--reproduce", action="store_true", help="also time dampedra reproduce")
    args = ap.parse_args()
    rng = np.random.default_rng(1)
    states = dampedra.BoxSampler()(rng, args.n)

    dampedra.solve_batch(states[:200], 1.0, 2.0, 1.0, threads=1)
    t0 = time.perf_counter()
    res = dampedra.solve_batch(states, 1.0, 2.0, 1.0, threads=1)
    t_batch = time.perf_counter() - t0

    m = min(args.n, 5000)
    games = [
        dampedra.Game(dampedra.Player(tuple(s[:2]), tuple(s[2:4]), 1.0), dampedra.Player(tuple(s[4:6]), tuple(s[6:]), 2.0), 1.0)
        for s in states[:m]
    ]
    t0 = time.perf_counter()
    sols = [g.solve() for g in games]
    t_py = time.perf_counter() - t0
    assert np.array_equal(np.array([s.value for s in sols]), res.value[:m]), "batch and single solves differ"
    assert all(dampedra.caveat_names(c) == s.caveats for c, s in zip(res.caveats[:m], sols)), "caveats differ"

    g1 = dampedra.Game.paper_case(1)
    dampedra.simulate(g1)
    sims = []
    for _ in range(5):
        t0 = time.perf_counter()
        r = dampedra.simulate(g1)
        sims.append(time.perf_counter() - t0)
    t_sim = min(sims)

    print(f"random states (BoxSampler defaults), u_A = 1, u_D = 2, mu = 1: "
          f"attacker wins {res.attacker_wins.mean():.1%}")
    print(f"{'':44s}{'measured':>12s}{'target':>12s}")
    print(f"{'solves/s, one core, Rust batch':44s}{args.n / t_batch:12,.0f}{'>= ' + format(TARGET_SOLVES, ','):>12s}")
    print(f"{'solves/s, one core, Game.solve() from Python':44s}{m / t_py:12,.0f}{'>= ' + format(TARGET_SOLVES, ','):>12s}")
    counts = res.caveat_counts()
    print(f"certified: {res.certified.mean():.1%} of all states, "
          f"{res.certified[~res.attacker_wins].mean():.1%} of the defender wins; caveats "
          + ", ".join(f"{k} {v / len(res):.2%}" for k, v in counts.items()))
    print(f"{'case 1 closed loop, dt = 0.0025 [s]':44s}{t_sim:12.4f}{'< ' + str(TARGET_SIM):>12s}"
          f"   ({len(r.times) - 1} steps, final distance {r.final_distance:.4f})")
    if args.reproduce:
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            from dampedra.reproduce import reproduce

            reproduce(d, progress=False)
            t_rep = time.perf_counter() - t0
        print(f"{'dampedra reproduce [s]':44s}{t_rep:12.1f}{'< ' + str(TARGET_REPRODUCE):>12s}")


if __name__ == "__main__":
    main()
