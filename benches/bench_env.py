"""Environment steps per second: VectorReachAvoidEnv (games stepped in parallel in the
core) beside Gymnasium's SyncVectorEnv of the single ReachAvoidEnv, in the same run,
against the pure_pursuit defender (no solve) and the robust defender (a solve per game
and step). Random actions, an attacker learner, autoreset included.

Targets (2 cores): >= 2,000,000 steps/s against pure_pursuit, >= 40,000 against robust.

Run:  python benches/bench_env.py [--num-envs 4096] [--seconds 3]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

TARGETS = {"pure_pursuit": 2_000_000.0, "robust": 40_000.0}


def rate(env, n: int, seconds: float, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    acts = rng.uniform(-1.0, 1.0, size=(64, n, 2))
    steps, k = 0, 0
    t0 = time.perf_counter()
    while True:
        env.step(acts[k % 64])
        k += 1
        steps += n
        dt = time.perf_counter() - t0
        if dt >= seconds:
            return steps / dt


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--num-envs", type=int, default=4096)
    ap.add_argument("--sync-envs", type=int, default=16, help="environments of the SyncVectorEnv baseline")
    ap.add_argument("--seconds", type=float, default=3.0)
    args = ap.parse_args()
    import gymnasium as gym

    from dampedra.env import ReachAvoidEnv, VectorReachAvoidEnv

    kw = dict(dt=0.01, capture_radius=0.05, t_max=10.0)
    print(f"{os.cpu_count()} cores; vector env of {args.num_envs} games, SyncVectorEnv of {args.sync_envs}")
    print(f"{'opponent':14s}{'vector [steps/s]':>18s}{'sync [steps/s]':>16s}{'ratio':>8s}{'target':>14s}")
    for opp, target in TARGETS.items():
        n = args.num_envs if opp == "pure_pursuit" else max(256, args.num_envs // 8)
        vec = VectorReachAvoidEnv(n, "attacker", opp, **kw)
        sync = gym.vector.SyncVectorEnv([lambda: ReachAvoidEnv("attacker", opp, expert=False, **kw)
                                         for _ in range(args.sync_envs)])
        rate(vec, n, 0.3)  # warm-up
        v = rate(vec, n, args.seconds)
        s = rate(sync, args.sync_envs, args.seconds)
        print(f"{opp:14s}{v:18,.0f}{s:16,.0f}{v / s:8.1f}{'>= ' + format(target, ',.0f'):>14s}")


if __name__ == "__main__":
    main()
