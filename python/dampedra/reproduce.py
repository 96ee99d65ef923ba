"""``dampedra reproduce``: the paper's simulations and figures from scratch.

Writes into one folder:

* ``table1.csv`` / ``table1.md``: case 1, the five strategy pairs of Table 1, simulated
  final distances beside the paper's values;
* ``case2.json`` and figures: the solver's value with and without R_III, the simulation
  where both ignore R_III (the optimal terminal point moves over time), and the MRR
  versus ADR simulations;
* ``case3.json`` and a figure: the attacker aims at a terminal point on R_II and the
  ``intercept`` defender captures it early;
* region maps of all three cases, the reaching-time surfaces and R_III versus u_A (the
  named state :data:`dampedra.examples.EXAMPLES` ``"split_r_iii"``);
* one animation per case (``case1.gif``, ``case2.gif``, ``case3.gif``);
* ``report.md`` tying them together, a sentence per figure.
"""

from __future__ import annotations

import csv
import json
import os
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

__all__ = ["reproduce", "TABLE1"]

#: Table 1 of the paper: (defender strategy, attacker strategy, final distance).
TABLE1 = [
    ("optimal", "optimal", 0.79),
    ("optimal", "pure_pursuit", 0.86),
    ("pure_pursuit", "optimal", 0.0),
    ("optimal", "optimal_pursuit", 1.56),
    ("optimal_pursuit", "optimal", 0.72),
]
TABLE1_TOLERANCE = 0.03

_NAMES = {"optimal": "theta*", "pure_pursuit": "pure pursuit", "optimal_pursuit": "optimal pursuit"}
#: What each Table 1 strategy does, for the defender and for the attacker (docs/theory:
#: Strategies).
_PLAYS = {
    ("defender", "optimal"): "theta_D*: re-solves the game every step and heads for the terminal point",
    ("attacker", "optimal"): "theta_A*: re-solves the game every step and heads for the terminal point",
    ("defender", "pure_pursuit"): "pure pursuit: heads straight at the attacker",
    ("attacker", "pure_pursuit"): "pure pursuit: heads straight at the target",
    ("defender", "optimal_pursuit"): "optimal pursuit: heads for the first internal tangency point of the isochrones",
    ("attacker", "optimal_pursuit"): "optimal pursuit: heads for the first internal tangency point of the isochrones",
}
#: Why a Table 1 row can differ from the paper by more than TABLE1_TOLERANCE, where the
#: difference is understood; a row outside the tolerance without an entry says so.
_TABLE1_REASONS = {
    ("optimal", "optimal_pursuit"): "the paper's solver took terminal points interior to the ADR (a nearest-point "
    "search over the whole region); the re-solving defender here takes only feasible terminal points, where the "
    "ADR meets the capture region, so its re-solved point, and the play, differ",
}
_MATH = {"optimal": r"$\theta^*$", "pure_pursuit": "pure pursuit", "optimal_pursuit": "optimal pursuit"}


#: The animations' settings: 20 frames at 10 fps, each frame's ADR from a 160-cell map
#: (its boundary smooth at the frame's size), 840 x 560 pixels (legend text 11 px high).
ANIMATION = dict(fps=10, max_frames=20, resolution=160, dpi=100)

#: Region maps drawn at the full ``resolution`` (the maps of cases 1, 2 and 3); the other
#: figures use at most 500 cells per side.
REGION_MAPS = 3


def _open_loop(heading, accel: float) -> Callable:
    """A strategy that holds one heading and thrust (open loop)."""

    def play(_state):
        return accel, heading

    return play


def reproduce(out: os.PathLike | str, *, dt: float = 0.0025, capture_radius: float = 0.005,
              resolution: int = 1024, progress: bool = True, animations: bool = True) -> dict:
    """Runs everything and writes it to ``out``; returns a summary dict.

    Parameters
    ----------
    out : path
        Output folder (created if missing).
    dt, capture_radius : float
        Simulation step and capture radius.
    resolution : int
        Cells per side of the large region maps (the multi-panel figures use at most 320).
    progress : bool
        Show a progress bar.
    animations : bool
        Write one GIF per case.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from . import plot
    from .game import Game
    from .simulate import simulate

    outdir = Path(out)
    outdir.mkdir(parents=True, exist_ok=True)
    t_start = time.perf_counter()
    steps = 11 + (3 if animations else 0)
    small = max(48, min(resolution, 320))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=steps, desc="reproduce", unit="task")

    def tick(what: str) -> None:
        if bar is not None:
            bar.set_postfix_str(what)
            bar.update(1)

    summary: dict = {}
    figs: list[tuple[str, str]] = []

    def save(fig, name: str, caption: str) -> None:
        fig.savefig(outdir / name, dpi=110, bbox_inches="tight")
        plt.close(fig)
        figs.append((name, caption))

    try:
        # ---------------------------------------------------------------- case 1
        g1 = Game.paper_case(1)
        s1 = g1.solve()
        summary["case1"] = dict(open_loop=s1.to_dict())
        rows: list[dict] = []
        sims1 = {}
        for dname, aname, paper in TABLE1:
            sim = simulate(g1, attacker=aname, defender=dname, dt=dt, capture_radius=capture_radius)
            sims1[(dname, aname)] = sim
            rows.append(dict(defender=dname, attacker=aname, outcome=sim.ending, end_time=round(sim.end_time, 4),
                             final_distance=round(sim.final_distance, 4), paper=paper,
                             difference=round(sim.final_distance - paper, 4),
                             within_tolerance=abs(sim.final_distance - paper) <= TABLE1_TOLERANCE))
        tick("table 1")
        with open(outdir / "table1.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
        md = ["| (defender, attacker) | outcome | end time | final distance | paper | difference | "
              f"within {TABLE1_TOLERANCE} |", "|---|---|---|---|---|---|---|"]
        for row in rows:
            md.append(f"| ({_NAMES[row['defender']]}, {_NAMES[row['attacker']]}) | {row['outcome']} | "
                      f"{row['end_time']:.3f} | {row['final_distance']:.3f} | {row['paper']:.2f} | "
                      f"{row['difference']:+.3f} | {_row_verdict(row)} |")
        (outdir / "table1.md").write_text("\n".join(md) + "\n")
        summary["table1"] = rows

        m1 = g1.region_map((-0.5, 2.0, -1.0, 1.0), resolution, progress=False)
        fig = case1_figure(m1, s1, sims1[("optimal", "optimal")])
        save(fig, "case1.png", "Case 1 (paper Fig. example1): the reader should see the open-loop terminal point "
             "(green star) where the isochrone families meet on L at the edge of the yellow ADR, and the "
             "closed-loop game of Table 1's first row ending near it, as in the paper.")
        tick("case 1 figure")

        fig, ax = plt.subplots(figsize=(9.5, 6))
        for (dname, aname), sim in sims1.items():
            ax.plot(sim.attacker_positions[:, 0], sim.attacker_positions[:, 1], lw=1.2,
                    label=f"({_MATH[dname]}, {_MATH[aname]}): final distance {sim.final_distance:.2f} length")
            col = ax.lines[-1].get_color()
            ax.plot(sim.defender_positions[:, 0], sim.defender_positions[:, 1], lw=0.8, ls="--", color=col)
            ax.plot(*sim.attacker_positions[-1], "*", color=col, ms=10, mec="k", mew=0.4, zorder=6)
        plot.mark_players(ax, g1.attacker.position, g1.defender.position, g1.target)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(plot.X_LABEL)
        ax.set_ylabel(plot.Y_LABEL)
        plot.place_legend(ax)
        ax.set_title("Table 1: attacker (solid) and defender (dashed) paths; stars: the attacker's end")
        save(fig, "table1.png", "Table 1's five (defender, attacker) strategy pairs in case 1: the legend gives "
             "each pair's final distance of the attacker to the target; the reader should see the "
             "pure-pursuit defender let the attacker reach the target (distance 0) and the other pairs "
             "end near the paper's 0.79, 0.86, 1.56 and 0.72.")
        tick("table 1 figure")

        # ---------------------------------------------------------------- case 2
        g2 = Game.paper_case(2)
        s2 = g2.solve()
        s2a = g2.solve(include_r_iii=False)
        r_adr = simulate(g2, attacker="adr", defender="adr", dt=dt, capture_radius=capture_radius)
        # the paper's Fig. example4s: the attacker plays the MRR strategy (thrust u_hat toward
        # the MRR terminal point); (a) the defender heads for the same point at full thrust,
        # (b) the defender keeps playing ADR
        mrr_a = _open_loop(s2.attacker_heading, s2.attacker_thrust)
        mrr_d = _open_loop(s2.defender_heading, s2.defender_thrust)
        r_mrr = simulate(g2, attacker=mrr_a, defender=mrr_d, dt=dt, capture_radius=capture_radius)
        r_mix = simulate(g2, attacker=mrr_a, defender="adr", dt=dt, capture_radius=capture_radius)
        r_opt = simulate(g2, attacker="optimal", defender="optimal", dt=dt, capture_radius=capture_radius)
        tick("case 2 simulations")

        def _sim(r):
            return dict(outcome=r.ending, final_distance=r.final_distance, end_time=r.end_time)

        summary["case2"] = dict(
            with_r_iii=s2.to_dict(), adr_only=s2a.to_dict(),
            r_iii_better=s2.value < s2a.value,
            simulations={
                "both ignore R_III (adr, adr), closed loop": _sim(r_adr),
                "attacker MRR, defender to the same point at full thrust": _sim(r_mrr),
                "attacker MRR, defender ADR (closed loop)": _sim(r_mix),
                "both optimal, re-solving every step": _sim(r_opt),
            },
        )
        (outdir / "case2.json").write_text(json.dumps(summary["case2"], indent=2))

        fig, ax = plt.subplots(figsize=(9.5, 6.5))
        m2 = g2.region_map((-1.0, 1.0, -1.0, 1.0), resolution, progress=False)
        plot.region_map(m2, ax, title=r"case 2: $\mathcal{R}_{I}$, $\mathcal{R}_{II}$, $\mathcal{R}_{III}$ and the MRRs",
                        legend=False)
        ax.plot(*s2.terminal_point, "*", color="m", ms=13, mec="k", mew=0.5, zorder=8,
                label=r"terminal point with $\mathcal{R}_{III}$ (MRR)")
        ax.plot(*s2a.terminal_point, "*", color="0.4", ms=11, mec="k", mew=0.5, zorder=8,
                label=r"terminal point without $\mathcal{R}_{III}$ (ADR only)")
        plot.place_legend(ax, plot.region_handles(m2))
        save(fig, "case2_regions.png", "Case 2 (paper Fig. ADR): the reader should see the small pink R_III "
             "(magnified in the inset, about 0.1 % of the view) beside the yellow ADR, and its terminal point "
             "(magenta star) nearer the target than the ADR-only one (grey star), as the paper's case 2 shows.")
        tick("case 2 map")

        t4 = (0.045, 0.1075)
        fig = plot.moving_terminal_point(r_adr, t4, resolution=small, include_r_iii=False)
        tps4 = [plot.resolved_terminal_point(r_adr, plot.step_index_at(r_adr, t), False) for t in (0.0,) + t4]
        tp_adr = np.asarray(r_adr.terminal_points, dtype=float)
        jumps = int(np.count_nonzero(np.hypot(*np.diff(tp_adr, axis=0).T) > 0.05))
        summary["example4"] = dict(times=list(t4), terminal_points=[[round(float(v), 4) for v in p] for p in tps4],
                                   jumps_over_0_05=jumps, steps=len(tp_adr))
        save(fig, "example4.png", "Case 2 when both players ignore R_III (paper Fig. example4): (a) the initial "
             "states, (b) the optimal point at t = 0, (c) and (d) the re-solved states at the paper's t = 0.045 s "
             "and 0.1075 s with the previous optimal point (grey star), the new one (green star) and the ADR "
             "boundaries since the previous panel, grey to black: the reader should see the ADR boundary "
             "move with the players and the optimal point move with it. The paper shows the point jumping "
             "at those two times; here the re-solved ADR-only problem has two almost equally near minima "
             f"and the optimal point alternates between them ({jumps} jumps of more than 0.05 in "
             f"{len(tp_adr)} steps), so panels (c) and (d) show the point at those times, "
             "not a single jump.")
        tick("example4")

        fig, axes = plt.subplots(1, 2, figsize=(12, 5.5))
        plot.trajectories(r_mrr, axes[0], title=f"(a) both MRR: final distance {r_mrr.final_distance:.4f}")
        plot.trajectories(r_mix, axes[1], title=f"(b) attacker MRR, defender ADR: {r_mix.final_distance:.4f}")
        for ax in axes:
            ax.plot(*s2.terminal_point, "D", color="m", ms=6)
        fig.tight_layout()
        save(fig, "example4s.png", "Case 2 (paper Fig. example4s): the attacker plays the MRR strategy toward the "
             "R_III terminal point (magenta diamond); the reader should see (a) the defender heading for the same "
             "point at full thrust and both arriving together, and (b) a defender who keeps playing ADR letting "
             "the attacker end nearer the target, as the paper shows.")
        tick("example4s")

        # ---------------------------------------------------------------- case 3
        g3 = Game.paper_case(3)
        s3 = g3.solve()
        aim = _open_loop(s3.attacker_heading, s3.attacker_thrust)
        r3 = simulate(g3, attacker=aim, defender="pure_pursuit", dt=dt, capture_radius=capture_radius)
        r3o = simulate(g3, attacker=aim, defender="optimal", dt=dt, capture_radius=capture_radius)
        r3i = simulate(g3, attacker="optimal", defender="intercept", dt=dt, capture_radius=capture_radius)
        far = float(np.hypot(*(r3i.attacker_positions[-1] - np.asarray(s3.terminal_point))))
        summary["case3"] = dict(
            solution=s3.to_dict(),
            aim_at_r_ii_vs_pure_pursuit=dict(outcome=r3.ending, end_time=r3.end_time, final_distance=r3.final_distance),
            aim_at_r_ii_vs_optimal=dict(outcome=r3o.ending, end_time=r3o.end_time, final_distance=r3o.final_distance),
            optimal_vs_intercept=dict(outcome=r3i.ending, end_time=r3i.end_time, final_distance=r3i.final_distance,
                                      capture_point=[float(v) for v in r3i.attacker_positions[-1]],
                                      distance_to_terminal_point=far),
            captured_earlier=r3i.ending == "capture" and r3i.end_time < s3.terminal_time,
        )
        (outdir / "case3.json").write_text(json.dumps(summary["case3"], indent=2))
        tick("case 3 simulations")
        fig = plot.early_capture(r3i, resolution=small, n_boundaries=6)
        save(fig, "example5.png", "Case 3 (paper Fig. example5): the terminal point (green star) lies on R_II; the "
             "attacker plays theta_A* toward it and the intercept defender, who captures as early as possible, "
             f"captures it at t = {r3i.end_time:.3f} s (black star), {far:.2f} from the terminal point, long "
             f"before the terminal time {s3.terminal_time:.3f} s. With the ADR boundaries of the re-solved states "
             "drawn grey to black over time, the reader should see the capture happen on the way, as the paper "
             "shows.")
        m3 = g3.region_map((-3.0, 3.0, -6.0, 1.0), resolution, progress=False)
        fig, ax = plt.subplots(figsize=(9.5, 6.5))
        plot.region_map(m3, ax, title="case 3: regions", legend=False)
        ax.plot(*s3.terminal_point, "*", color="tab:green", ms=13, mec="k", mew=0.5, zorder=8,
                label=r"terminal point (on $\mathcal{R}_{II}$)")
        plot.place_legend(ax, plot.region_handles(m3))
        save(fig, "case3_regions.png", "Case 3: the reader should see the terminal point on the darker yellow "
             "R_II, where the attacker's path to it passes through the defender's reachable disk.")
        tick("example5")

        # ---------------------------------------------------------------- general figures
        fig = plt.figure(figsize=(10, 6.5))
        ax = fig.add_subplot(projection="3d")
        plot.reaching_time_surfaces(g2, (-0.9, 0.3, -0.45, 0.45), n=160, ax=ax, t_max=1.2, player="defender")
        ax.set_title("case 2: the defender's reaching times $t_{Dj}(\\mathbf{x})$")
        save(fig, "reaching_time.png", "The defender's reaching-time surfaces in case 2 (paper Fig. reaching-time): "
             "each sheet is named by its reaching time (t_D0 outside the MRR; t_D1 < t_D2 < t_D3 inside); the "
             "reader should see the surface fold into three sheets over the MRR, with the isochrones as black "
             "circles at their time on the surfaces and, grey, projected on the x-y plane with the MRR "
             "boundary, as in the paper.")
        tick("reaching-time surfaces")

        from .examples import example

        ex = example("split_r_iii")
        fig, ax = plt.subplots(figsize=(10, 6.5))
        plot.r_iii_versus_accel(ex.game, ex.accels, ex.extent, resolution=max(200, min(resolution, 500)), ax=ax)
        save(fig, "changeR3.png", "R_III of the named state split_r_iii (dampedra.examples) as the attacker's "
             "thrust bound u_A decreases (paper Fig. changeR3): the reader should see R_III split into two "
             "parts at u_A = 0.9, the smaller part P1 vanish by u_A = 0.7 while P2 contracts (arrows), and "
             "each u_A's R_III outlined by exact curves in its colour (thick L; dash-dot where an attacker "
             "root appears or vanishes on an MRR boundary); the legend gives each R_III area in length^2. The "
             "paper's figure shows the same split with its own (unpublished) state.")
        tick("R_III vs u_A")

        if animations:
            for name, sim, r3flag in (("case1.gif", sims1[("optimal", "optimal")], True), ("case2.gif", r_adr, False),
                                      ("case3.gif", r3i, True)):
                sim.animate(outdir / name, include_r_iii=r3flag, **ANIMATION)
                figs.append((name, f"Animation of {name[:5]} ({sim.ending.replace('_', ' ')} at t = "
                             f"{sim.end_time:.3f} s): the reader should see both players, their isochrones at the "
                             "re-solved terminal time meeting at the current terminal point (green star), and "
                             "the current ADR (yellow) with its boundary, moving with the game."))
                tick(name)
    finally:
        if bar is not None:
            bar.close()

    elapsed = time.perf_counter() - t_start
    summary["elapsed_seconds"] = elapsed
    (outdir / "report.md").write_text(_report(summary, figs))
    return summary


def _fmt_sol(s: dict) -> str:
    tp = s["terminal_point"]
    return (f"{s['winner']} wins, strategy {s['strategy']}, terminal point ({tp[0]:.4f}, {tp[1]:.4f}), "
            f"value {s['value']:.6f}, terminal time {s['terminal_time']:.4f}, index pair {tuple(s['index_pair'])}, "
            f"in R_II: {s['in_r_ii']}, attacker thrust {s['attacker_thrust']:.4f}, "
            f"Hamiltonian {s['hamiltonian'] if s['hamiltonian'] is None else format(s['hamiltonian'], '.3g')}")


def case1_figure(m1: Any, s1: Any, sim: Any) -> Any:
    """The figure of case 1: the region map with the open-loop terminal point (its legend
    below it, clear of the R_III inset at its right) and the closed-loop play of Table 1's
    first row, drawn to the extent of the play."""
    import matplotlib.pyplot as plt

    from . import plot

    fig, axes = plt.subplots(1, 2, figsize=(13, 6.2), gridspec_kw=dict(width_ratios=(1.0, 1.0)))
    plot.region_map(m1, axes[0], title="case 1: regions (ADR yellow)", legend=False)
    axes[0].plot(*s1.terminal_point, "*", color="tab:green", ms=13, mec="k", mew=0.5, zorder=8,
                 label="open-loop terminal point")
    plot.place_legend(axes[0], plot.region_handles(m1))
    plot.trajectories(sim, axes[1], title=r"case 1: $(\theta_D^*, \theta_A^*)$", legend=False)
    # the play spans little in y: the axes take the shape of the play, not a tall empty box
    axes[1].set_aspect("equal", adjustable="box")
    pts = np.vstack([sim.attacker_positions, sim.defender_positions, np.asarray(m1.game.target)[None, :]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = 0.12 * float(max(hi - lo))
    axes[1].set_xlim(lo[0] - pad, hi[0] + pad)
    axes[1].set_ylim(lo[1] - 3 * pad, hi[1] + 3 * pad)
    axes[1].legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize=7, framealpha=0.9)
    fig.tight_layout()
    return fig


def _row_verdict(row: dict) -> str:
    """``yes``, or ``no`` with the reason the row differs from the paper (or that none is
    known)."""
    if row["within_tolerance"]:
        return "yes"
    why = _TABLE1_REASONS.get((row["defender"], row["attacker"]), "no explanation known: a discrepancy")
    return f"no: {why}"


def _report(summary: dict, figs: list) -> str:
    """The report: deterministic (no wall time, byte-identical across runs), naming the
    package version."""
    from . import __version__

    t1 = summary["table1"]
    ok = all(r["within_tolerance"] for r in t1)
    c2, c3 = summary["case2"], summary["case3"]
    lines = [
        "# dampedra: reproduction of the paper's simulations",
        "",
        f"Generated by `dampedra reproduce` (dampedra {__version__}; u_A = 1, u_D = 2, mu = 1, target at the origin; "
        "dt = 0.0025, capture radius 0.005).",
        "",
        "## Case 1: Table 1",
        "",
        f"Open-loop solution: {_fmt_sol(summary['case1']['open_loop'])}. The paper gives a value of about 0.7789.",
        "",
        "Each row is a closed-loop simulation of case 1 with the defender's and the attacker's strategy named "
        "in its first column; the last column says whether the final distance is within "
        f"{TABLE1_TOLERANCE} of the paper's and, where not, why.",
        "",
        "\n".join(
            ["| (defender, attacker) | outcome | final distance | paper | difference | "
             f"within {TABLE1_TOLERANCE} |", "|---|---|---|---|---|---|"]
            + [f"| ({_NAMES[r['defender']]}, {_NAMES[r['attacker']]}) | {r['outcome']} | {r['final_distance']:.3f} | "
               f"{r['paper']:.2f} | {r['difference']:+.3f} | {_row_verdict(r)} |" for r in t1]),
        "",
        f"{sum(r['within_tolerance'] for r in t1)} of {len(t1)} rows are within {TABLE1_TOLERANCE} of the paper"
        + ("." if ok else "; the others say why above."),
        "",
        "The strategies:",
        "",
        *[f"- {who.capitalize()} {_PLAYS[(who, name)]}"
          for who, names in (("defender", dict.fromkeys(r["defender"] for r in t1)),
                             ("attacker", dict.fromkeys(r["attacker"] for r in t1)))
          for name in names],
        "",
        "## Case 2: R_III and the MRR strategy",
        "",
        f"- With R_III: {_fmt_sol(c2['with_r_iii'])}.",
        f"- ADR only: {_fmt_sol(c2['adr_only'])}.",
        f"- The MRR strategy is strictly better: **{c2['r_iii_better']}**. The ADR-only answer has a mixed index "
        "pair and a non-zero Hamiltonian: the ADR headings are not a saddle point there.",
        "- Against the MRR attacker, a defender who keeps playing ADR does worse than one who heads for the MRR "
        "point (open loop, both arrive together up to the capture radius). When both players re-solve "
        "every step, the MRR terminal point is not kept: after about 0.1 s the re-solved answer switches "
        "to ADR points nearer the target, and the final distance ends below the open-loop value.",
        "",
        "| simulation | outcome | final distance | end time |",
        "|---|---|---|---|",
    ]
    for name, r in c2["simulations"].items():
        lines.append(f"| {name} | {r['outcome']} | {r['final_distance']:.4f} | {r['end_time']:.3f} |")
    lines += [
        "",
        "## Case 3: a terminal point on R_II",
        "",
        f"Solution: {_fmt_sol(c3['solution'])}.",
        "",
        f"- Aiming open-loop at that point against pure pursuit: {c3['aim_at_r_ii_vs_pure_pursuit']['outcome']} at "
        f"t = {c3['aim_at_r_ii_vs_pure_pursuit']['end_time']:.3f}.",
        f"- Against the optimal defender: {c3['aim_at_r_ii_vs_optimal']['outcome']} at "
        f"t = {c3['aim_at_r_ii_vs_optimal']['end_time']:.3f}.",
        f"- The paper's case 3 defender (`intercept`, capturing as early as possible) against theta_A*: "
        f"{c3['optimal_vs_intercept']['outcome']} at t = {c3['optimal_vs_intercept']['end_time']:.3f}, at "
        f"({c3['optimal_vs_intercept']['capture_point'][0]:.3f}, {c3['optimal_vs_intercept']['capture_point'][1]:.3f}), "
        f"{c3['optimal_vs_intercept']['distance_to_terminal_point']:.3f} from the terminal point; final distance "
        f"{c3['optimal_vs_intercept']['final_distance']:.3f} against the value {c3['solution']['value']:.6f}.",
        f"- Captured before the terminal time {c3['solution']['terminal_time']:.3f}: **{c3['captured_earlier']}**.",
        "",
        "## Figures",
        "",
    ]
    for name, caption in figs:
        lines += [f"### {name}", "", caption, "", f"![{name}]({name})", ""]
    return "\n".join(lines)
