"""Reaching times on a 2048 x 2048 grid: the Rust core against a NumPy baseline.

The baseline is what one would write without the structure argument: F sampled on a
fine time grid (2,000 steps up to the closed-form horizon of docs/theory: Horizon), every sign
change refined by vectorised bisection + Newton to 1e-12, on a random subset of the
same points (its cost per point does not depend on the grid size).  Also timed: one
evaluation of F per point (at that point's first reaching time) in the same build, the
cost floor of any root finder. Beside it, a fast player (R = mu |v0| / u = 1e4) on a grid
of the same size over its own MRR: throughput and the time per point in units of one F
evaluation ("F evaluations per point"), for both cases side by side.

Run:  python benches/bench_reaching_times.py [--n 2048] [--baseline-points 8192]

The F evaluations need ``_core.f_values``, which only a build with the ``bench`` cargo
feature has (``maturin develop --features bench``, or ``cargo build --profile dist
--features bench`` and the library copied to ``python/dampedra/_core.abi3.so``); without
it those columns are left out, saying so.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import dampedra
from dampedra import _core

TARGET_MPTS = 10.0
TARGET_VS_NUMPY = 500.0
TARGET_VS_F = 10.0
#: one F evaluation per point: only in builds with the `bench` feature
F_VALUES = getattr(_core, "f_values", None)
NO_F = ("(one F evaluation per point not timed: _core.f_values needs the `bench` feature, "
        "maturin develop --features bench)")


def best_of(fn, repeat):
    best = np.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def phis(mu, t):
    e = np.exp(-mu * t)
    p1 = -np.expm1(-mu * t) / mu
    return e, p1, (t - p1) / mu


def numpy_baseline(x0, v0, u, mu, pts, steps=2000):
    """All roots of F by dense sampling plus vectorised refinement (mu > 0)."""
    a = x0[None, :] - pts
    an = np.hypot(a[:, 0], a[:, 1])
    bn = np.hypot(*v0)
    horizon = (mu / u) * (an + bn / mu) + 2.0 / mu
    s = np.linspace(0.0, 1.0, steps + 1)[None, :]
    t = horizon[:, None] * s
    _, p1, p2 = phis(mu, t)
    dx = a[:, 0:1] + v0[0] * p1
    dy = a[:, 1:2] + v0[1] * p1
    f = dx * dx + dy * dy - (u * p2) ** 2
    change = np.signbit(f[:, :-1]) != np.signbit(f[:, 1:])
    rows, cols = np.nonzero(change)
    lo = t[rows, cols]
    hi = t[rows, cols + 1]
    flo = f[rows, cols]
    ar = a[rows]
    for _ in range(60):  # bisection, then the bracket is below 1e-12 relative
        mid = 0.5 * (lo + hi)
        _, q1, q2 = phis(mu, mid)
        fm = (ar[:, 0] + v0[0] * q1) ** 2 + (ar[:, 1] + v0[1] * q1) ** 2 - (u * q2) ** 2
        left = np.signbit(fm) == np.signbit(flo)
        lo = np.where(left, mid, lo)
        flo = np.where(left, fm, flo)
        hi = np.where(left, hi, mid)
        if np.all(hi - lo <= 1e-12 * hi):
            break
    roots = 0.5 * (lo + hi)
    counts = np.bincount(rows, minlength=pts.shape[0])
    out = np.full((pts.shape[0], 3), np.nan)
    k = np.zeros(pts.shape[0], dtype=int)
    for r, z in zip(rows, roots):
        if k[r] < 3:
            out[r, k[r]] = z
        k[r] += 1
    return out, counts


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=2048, help="grid side (default 2048)")
    ap.add_argument("--baseline-points", type=int, default=8192, help="points timed in the NumPy baseline")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()

    # the paper's case 2 defender: fast, so the MRR covers part of the grid
    x0, v0, u, mu = np.array([-0.6728, -0.0455]), np.array([1.6534, 0.0907]), 2.0, 1.0
    player = dampedra.Player(tuple(x0), tuple(v0), u)
    n = args.n
    g = np.linspace(-1.0, 1.0, n)
    pts = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    pl = (tuple(x0), tuple(v0), u)

    dampedra.reaching_times(player, mu, pts[:4096])  # warm-up
    t_core, rt = best_of(lambda: _core.reaching_times(pl, mu, pts), args.repeat)
    t_first = np.ascontiguousarray(rt[0][:, 0])  # each point's first reaching time
    t_f = best_of(lambda: F_VALUES(pl, mu, pts, t_first), args.repeat)[0] if F_VALUES else float("nan")

    rng = np.random.default_rng(0)
    sub = pts[rng.choice(pts.shape[0], args.baseline_points, replace=False)]
    t_np, (bt, bc) = best_of(lambda: numpy_baseline(x0, v0, u, mu, sub), 2)
    # the baseline is a real root finder: it agrees wherever it sees every root
    ct, cc = _core.reaching_times(pl, mu, sub)
    same = bc == cc
    err = np.nanmax(np.abs(bt[same] - ct[same]) / ct[same])

    npts = pts.shape[0]
    per_core = t_core / npts
    per_np = t_np / sub.shape[0]
    per_f = t_f / npts
    threads = os.cpu_count()
    mpts = npts / t_core / 1e6
    print(f"grid {n} x {n} = {npts:,} points, {threads} cores, "
          f"{(rt[1] == 3).mean():.1%} of them in the MRR (three roots)")
    print(f"{'':34s}{'measured':>14s}{'target':>12s}")
    print(f"{'core reaching times [Mpts/s]':34s}{mpts:14.2f}{'>= ' + str(TARGET_MPTS):>12s}")
    print(f"{'NumPy baseline [kpts/s]':34s}{1 / per_np / 1e3:14.2f}")
    print(f"{'speed-up vs NumPy':34s}{per_np / per_core:14.0f}{'>= ' + str(TARGET_VS_NUMPY):>12s}")
    if F_VALUES:
        print(f"{'one F evaluation [Mpts/s]':34s}{1 / per_f / 1e6:14.2f}")
        print(f"{'time per point / one F eval':34s}{per_core / per_f:14.2f}{'<= ' + str(TARGET_VS_F):>12s}")
    else:
        print(NO_F)
    print(f"baseline agreement: {same.mean():.2%} same root count, max rel diff {err:.1e}")

    # a fast player: R = mu |v0| / u = 1e4, the grid over the bounding box of its MRR (a
    # thin cusp |v0| / mu long and a few u / mu^2 wide)
    fx0, fv0, fu, fmu = (0.0, 0.0), (1e4, 0.0), 1.0, 1.0
    fpl = (fx0, fv0, fu)
    fb = dampedra.mrr_boundary(dampedra.Player(fx0, fv0, fu), fmu, 400)
    edge = np.concatenate([fb.b_i.reshape(-1, 2), fb.b_ii.reshape(-1, 2)])
    (xlo, ylo), (xhi, yhi) = edge.min(axis=0), edge.max(axis=0)
    gx = np.linspace(xlo, xhi, n)
    gy = np.linspace(ylo, yhi, n)
    fpts = np.stack(np.meshgrid(gx, gy), axis=-1).reshape(-1, 2)
    _core.reaching_times(fpl, fmu, fpts[:4096])  # warm-up
    ft_core, frt = best_of(lambda: _core.reaching_times(fpl, fmu, fpts), args.repeat)
    ft_first = np.ascontiguousarray(frt[0][:, 0])
    ft_f = best_of(lambda: F_VALUES(fpl, fmu, fpts, ft_first), args.repeat)[0] if F_VALUES else float("nan")
    print()
    print(f"{'reaching times, same grid size':34s}{'Mpts/s':>10s}{'F evals/pt':>12s}{'in MRR':>9s}")
    r_case2 = mu * float(np.hypot(*v0)) / u
    for name, tc, tf, r in ((f"ordinary (case 2 defender, R={r_case2:.2f})", t_core, t_f, rt),
                            ("fast player (R = 1e4)", ft_core, ft_f, frt)):
        print(f"{name:34s}{npts / tc / 1e6:10.2f}{tc / tf:12.2f}{(r[1] == 3).mean():9.1%}")
    if not F_VALUES:
        print(NO_F)


if __name__ == "__main__":
    main()
