"""Team game speed (docs/theory: Teams).

* 100 x 100 pairwise solve (one parallel core call) plus the assignment, against the same
  10,000 pairs solved one by one through ``Game.solve()`` (the baseline, timed on a
  sample and scaled);
* a 10 x 10 closed-loop team simulation of 5 s of game time at dt = 0.0025 (the core's
  team loop), against the same number of steps driven from Python, one core team step a
  call with the pairs of the initial assignment held (the baseline: a Python driver's
  floor, without its reassignments).

Run:  python benches/bench_teams.py
"""

from __future__ import annotations

import time

import numpy as np

import dampedra

TARGET_PAIRWISE = 1.0
TARGET_SIM = 10.0


def team(rng, n, m, box=2.0):
    att = [dampedra.Player(rng.uniform(-box, box, 2), rng.uniform(-1, 1, 2), 1.0) for _ in range(n)]
    dfn = [dampedra.Player(rng.uniform(-box, box, 2), rng.uniform(-1, 1, 2), 2.0) for _ in range(m)]
    return dampedra.TeamGame(att, dfn, 1.0)


def main():
    rng = np.random.default_rng(3)
    tg = team(rng, 100, 100)
    tg.pairwise()  # warm up
    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        a = tg.assign()
        times.append(time.perf_counter() - t0)
    t_pair = min(times)
    sample = [(i, j) for i in range(0, 100, 10) for j in range(0, 100, 10)]
    t0 = time.perf_counter()
    for i, j in sample:
        tg.game(i, j).solve()
    t_base = (time.perf_counter() - t0) * 10_000 / len(sample)

    # attackers on a ring of radius 16 around the target, defenders within 1.5 of it: the
    # game lasts past 5 s (terminal speed 1 for the attackers)
    r4 = np.random.default_rng(4)
    ang = r4.uniform(0, 2 * np.pi, 10)
    att = [dampedra.Player((16 * np.cos(a), 16 * np.sin(a)), (0.0, 0.0), 1.0) for a in ang]
    dfn = [dampedra.Player(r4.uniform(-1.5, 1.5, 2), (0.0, 0.0), 2.0) for _ in range(10)]
    small = dampedra.TeamGame(att, dfn, 1.0)
    t0 = time.perf_counter()
    r = dampedra.simulate_team(small, dt=0.0025, t_max=5.0)
    t_sim = time.perf_counter() - t0
    t_drv, n_drv = python_driver(small, r, dt=0.0025)

    print(f"{'':52s}{'measured':>12s}{'target':>12s}")
    print(f"{'100 x 100 pairwise solve + assignment [s]':52s}{t_pair:12.3f}{'<= ' + str(TARGET_PAIRWISE):>12s}"
          f"   ({a.score[0]} kept out)")
    print(f"{'  baseline: 10,000 Game.solve() calls [s]':52s}{t_base:12.3f}{'':>12s}   (ratio {t_base / t_pair:.1f})")
    print(f"{'10 x 10 closed loop, 5 s of game, dt 0.0025 [s]':52s}{t_sim:12.2f}{'<= ' + str(TARGET_SIM):>12s}"
          f"   ({r.times.size - 1} steps to t = {r.times[-1]:.2f}; {r.kept_out} kept out, {r.through} through)")
    print(f"{'  baseline: the steps driven from Python [s]':52s}{t_drv:12.2f}{'':>12s}   ({n_drv} steps; "
          f"ratio {t_drv / t_sim:.2f})")


def python_driver(tg, r, dt):
    """The steps of ``r`` driven from Python: one ``_core.team_step`` a call, the initial
    assignment's pairs held (free defenders chase attacker 0), no events, no
    reassignment; returns (seconds, steps)."""
    from dampedra import _core

    d2a = r.assignments[0][1]
    a2d = {i: j for j, i in d2a.items() if i is not None}
    n, m = len(tg.attackers), len(tg.defenders)
    ra = np.array([[*p.position, *p.velocity, p.max_accel] for p in tg.attackers])
    rd = np.array([[*p.position, *p.velocity, p.max_accel] for p in tg.defenders])
    parts_a = [a2d.get(i, -1) for i in range(n)]
    parts_d = [d2a.get(j) if d2a.get(j) is not None else 0 for j in range(m)]
    steps = r.times.size - 1
    t0 = time.perf_counter()
    for _ in range(steps):
        na, nd, _, _, h, ev = _core.team_step(ra, rd, parts_a, parts_d, tg.damping, tuple(tg.target), dt, 0.005,
                                               0.005, 0)
        ra[:, :4], rd[:, :4] = na, nd
    return time.perf_counter() - t0, steps


if __name__ == "__main__":
    main()
