"""The ``dampedra`` command line.

Subcommands::

    dampedra reproduce --out DIR       the paper's simulations, Table 1 and figures
    dampedra solve ...                 who wins one game state, where and how (--json)
    dampedra team --attackers F --defenders F   N attackers against M defenders
    dampedra exploit --case 1          best responses against a strategy pair (the judge)
    dampedra simulate ...              the closed-loop game of one state
    dampedra map ...                   a region map (PNG and/or NPZ) for one game state
    dampedra montecarlo ...            many random initial states, locally or on Dask
    dampedra demo                      reaching times and tangency times of the paper's cases

Run ``dampedra <command> --help`` for the options of each.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Optional, Sequence

__all__ = ["main"]


#: Default map extents of the paper's cases (case 3 lies far from the target).
DEFAULT_EXTENTS = {3: (-3.0, 3.0, -6.0, 1.0)}


class CliError(Exception):
    """A bad command-line value: printed as ``dampedra: error: ...`` with exit status 2."""


def _floats(text: str, n: int, what: str) -> tuple[float, ...]:
    parts = [p for p in text.replace(" ", "").split(",") if p != ""]
    if len(parts) != n:
        raise argparse.ArgumentTypeError(f"{what} needs {n} comma-separated numbers, got {text!r}")
    try:
        vals = tuple(float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} needs numbers, got {text!r}") from None
    if not all(abs(v) < float("inf") and v == v for v in vals):
        raise argparse.ArgumentTypeError(f"{what} must be finite, got {text!r}")
    return vals


def _state(text: str) -> tuple[float, ...]:
    return _floats(text, 4, "a player state X,Y,VX,VY")


def _extent(text: str) -> tuple[float, ...]:
    return _floats(text, 4, "--extent XMIN,XMAX,YMIN,YMAX")


def _point(text: str) -> tuple[float, ...]:
    return _floats(text, 2, "a point X,Y")


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {v}")
    return v


def _resolution(text: str):
    if "x" in text.lower():
        a, b = text.lower().split("x", 1)
        return (_positive_int(a), _positive_int(b))
    return _positive_int(text)


def add_game_options(p: argparse.ArgumentParser) -> None:
    """Options that define one game state (shared by map, solve and simulate)."""
    g = p.add_argument_group("game state (either --case or --attacker and --defender)")
    g.add_argument("--case", type=int, choices=(1, 2, 3),
                   help="one of the paper's states (u_A=1, u_D=2, mu=1, target at the origin); "
                        "--ua/--ud/--mu/--target override its values when given")
    g.add_argument("--attacker", type=_state, metavar="X,Y,VX,VY", help="attacker's initial position and velocity")
    g.add_argument("--defender", type=_state, metavar="X,Y,VX,VY", help="defender's initial position and velocity")
    g.add_argument("--ua", type=float, default=None, help="attacker's thrust bound u_A (default 1)")
    g.add_argument("--ud", type=float, default=None, help="defender's thrust bound u_D > u_A (default 2)")
    g.add_argument("--mu", type=float, default=None, help="damping mu >= 0 (default 1; 0 = undamped)")
    g.add_argument("--target", type=_point, default=None, metavar="X,Y", help="target point (default 0,0)")


def game_from_args(args: argparse.Namespace):
    from .game import PAPER_CASES, Game, Player

    if args.case is not None:
        if args.attacker is not None or args.defender is not None:
            raise CliError("give either --case or --attacker/--defender, not both")
        xa, va, xd, vd = PAPER_CASES[args.case]
    else:
        if args.attacker is None or args.defender is None:
            raise CliError("a game state needs --case N, or both --attacker X,Y,VX,VY and --defender X,Y,VX,VY")
        xa, va = args.attacker[:2], args.attacker[2:]
        xd, vd = args.defender[:2], args.defender[2:]
    ua = 1.0 if args.ua is None else args.ua
    ud = 2.0 if args.ud is None else args.ud
    mu = 1.0 if args.mu is None else args.mu
    target = (0.0, 0.0) if args.target is None else args.target
    try:
        return Game(Player(xa, va, ua), Player(xd, vd, ud), mu, target)
    except (TypeError, ValueError) as exc:
        raise CliError(str(exc)) from None


# ----------------------------------------------------------------------------- demo


def cmd_demo(args: argparse.Namespace) -> int:
    """Reaching times of a few points and the tangency times of the paper's cases."""
    import numpy as np

    from .game import Game
    from .reach import barrier_time, cusp_time, reaching_times

    for case in (1, 2, 3):
        g = Game.paper_case(case)
        print(f"case {case}: attacker {g.attacker.position} v {g.attacker.velocity}, "
              f"defender {g.defender.position} v {g.defender.velocity}")
        te = g.tangency_times("external")
        print(f"  external tangency times {np.array2string(te, precision=6)}, "
              f"T* = {g.first_internal_tangency():.6f}")
        d = g.defender
        print(f"  defender: barrier time t_s = {barrier_time(d, g.damping):.6f}, "
              f"cusp time t_u = {cusp_time(d, g.damping):.6f}")
        pts = np.array([g.target, g.attacker.position, np.asarray(d.position) + 0.6 * np.asarray(d.velocity)])
        for name, p in (("attacker", g.attacker), ("defender", d)):
            rt = reaching_times(p, g.damping, pts)
            for x, t, c in zip(pts, rt.times, rt.count):
                ts = ", ".join(f"{v:.9f}" for v in t[:c])
                print(f"  {name} reaches ({x[0]:+.4f}, {x[1]:+.4f}) at t = {ts}"
                      f"{'   (in its MRR: three Normal strategies)' if c == 3 else ''}")
    return 0


# ----------------------------------------------------------------------------- map


def cmd_map(args: argparse.Namespace) -> int:
    game = game_from_args(args)
    extent = args.extent
    if extent is None:
        extent = DEFAULT_EXTENTS.get(args.case, (-1.0, 1.0, -1.0, 1.0))
    if not (extent[0] < extent[1] and extent[2] < extent[3]):
        raise CliError(f"--extent must have XMIN < XMAX and YMIN < YMAX, got {extent}")
    if args.output is None and args.npz is None:
        raise CliError("nothing to write: give -o map.png and/or --npz map.npz")
    t0 = time.perf_counter()
    try:
        m = game.region_map(extent, args.resolution, progress=not args.quiet, masks=True, threads=args.threads)
    except (TypeError, ValueError) as exc:
        raise CliError(str(exc)) from None
    dt = time.perf_counter() - t0
    ny, nx = m.labels.shape
    if not args.quiet:
        fr = m.fractions()
        print(f"{nx} x {ny} cells in {dt:.2f} s ({nx * ny / dt / 1e6:.2f} Mcells/s): "
              + ", ".join(f"{k} {v:.2%}" for k, v in fr.items()))
    if args.npz:
        m.save(args.npz)
        if not args.quiet:
            print(f"wrote {args.npz}")
    if args.output:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        from .plot import region_map as plot_map

        fig, ax = plt.subplots(figsize=(7, 7))
        times = args.isochrones
        plot_map(m, ax, isochrone_times=times, title=args.title)
        fig.savefig(args.output, dpi=args.dpi, bbox_inches="tight")
        plt.close(fig)
        if not args.quiet:
            print(f"wrote {args.output}")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce

    t0 = time.perf_counter()
    summary = reproduce(args.out, resolution=args.resolution, progress=not args.quiet)
    if not args.quiet:
        print(f"wrote {args.out}/ in {time.perf_counter() - t0:.1f} s: table1.csv, table1.md, report.md, figures")
        for r in summary["table1"]:
            print(f"  Table 1 ({r['defender']}, {r['attacker']}): final distance {r['final_distance']:.3f} "
                  f"(paper {r['paper']:.2f}, difference {r['difference']:+.3f})")
        c2 = summary["case2"]
        print(f"  case 2: value {c2['with_r_iii']['value']:.6f} ({c2['with_r_iii']['strategy']}) vs ADR only "
              f"{c2['adr_only']['value']:.6f}")
        c3 = summary["case3"]
        print(f"  case 3: terminal point in R_II: {c3['solution']['in_r_ii']}, captured earlier: {c3['captured_earlier']}")
    return 0


def cmd_solve(args: argparse.Namespace) -> int:
    import json

    game = game_from_args(args)
    s = game.solve(include_r_iii=not args.adr_only)
    if args.json:
        print(json.dumps(s.to_dict(), indent=2))
        return 0
    print(f"{s.outcome} ({s.strategy} strategy)")
    print(f"  terminal point   ({s.terminal_point[0]:.9f}, {s.terminal_point[1]:.9f})")
    print(f"  value            {s.value:.9f}  (distance from the terminal point to the target)")
    print(f"  terminal time    {s.terminal_time:.9f}")
    print(f"  attacker         heading {s.attacker_heading_angle():+.6f} rad, thrust {s.attacker_accel:.6f}")
    print(f"  defender         heading {s.defender_heading_angle():+.6f} rad, thrust {s.defender_accel:.6f}")
    print(f"  index pair (j,k) {s.index_pair}   terminal point on R_II: {s.in_r_ii}")
    print(f"  Hamiltonian      {s.hamiltonian:.3e}  (Theorem 4: 0 for same-kind index pairs)")
    if s.certified:
        print("  certified        yes: the paper's theory vouches for this answer")
    else:
        from .solve import CAVEAT_TEXT

        print("  certified        NO: the paper's theory does not vouch for this answer:")
        for c in s.caveats:
            print(f"    - {c}: {CAVEAT_TEXT[c]}")
    for a in s.alternatives:
        print(f"  tied point       ({a.terminal_point[0]:.9f}, {a.terminal_point[1]:.9f}), value {a.value:.9f}, "
              f"{a.strategy}, index pair {a.index_pair}")
    return 0


def _read_players(path: str, flag: str) -> list:
    """Players from a CSV (header with x, y, vx, vy, max_accel) or a JSON list of objects
    with those keys (or of ``{"position": [x, y], "velocity": [vx, vy], "max_accel": u}``)."""
    import csv
    import json
    import os

    from .game import Player

    if not os.path.isfile(path):
        raise CliError(f"{flag}: no such file: {path}")
    rows: list = []
    try:
        if path.lower().endswith(".json"):
            with open(path) as f:
                data = json.load(f)
            if not isinstance(data, list):
                raise CliError(f"{flag}: {path} must hold a JSON list of players")
            for d in data:
                if "position" in d:
                    rows.append((*d["position"], *d["velocity"], d["max_accel"]))
                else:
                    rows.append((d["x"], d["y"], d["vx"], d["vy"], d["max_accel"]))
        else:
            with open(path, newline="") as f:
                for d in csv.DictReader(f):
                    rows.append((d["x"], d["y"], d["vx"], d["vy"], d["max_accel"]))
        players = [Player((float(r[0]), float(r[1])), (float(r[2]), float(r[3])), float(r[4])) for r in rows]
    except CliError:
        raise
    except (KeyError, TypeError, ValueError) as exc:
        raise CliError(f"{flag}: {path}: each player needs x, y, vx, vy and max_accel ({type(exc).__name__}: {exc})") \
            from None
    if not players:
        raise CliError(f"{flag}: {path} holds no player")
    return players


def cmd_team(args: argparse.Namespace) -> int:
    import json

    from .teams import TeamGame, simulate_team

    att = _read_players(args.attackers, "--attackers")
    dfn = _read_players(args.defenders, "--defenders")
    try:
        tg = TeamGame(att, dfn, 1.0 if args.mu is None else args.mu, (0.0, 0.0) if args.target is None else args.target)
    except (TypeError, ValueError) as exc:
        raise CliError(str(exc)) from None
    try:
        pw = tg.pairwise()
        from .teams import assign

        a = assign(pw.value, pw.defender_wins)
    except ImportError as exc:
        raise CliError(str(exc)) from None
    info: dict = dict(
        assignment={str(j): i for j, i in a.defender_to_attacker.items()}, kept_out=list(a.kept_out),
        through=list(a.through), score=list(a.score),
        pairwise_value=pw.value.tolist(), pairwise_outcome=pw.outcome_names().tolist(),
        pairwise_certified=pw.certified.tolist())
    if args.simulate:
        r = simulate_team(tg, dt=args.dt, capture_radius=args.capture_radius, t_max=args.t_max)
        info["simulation"] = dict(kept_out=r.kept_out, through=r.through, end_time=float(r.times[-1]),
                                  fates=[dict(status=f.status, time=f.time, point=list(f.point), captor=f.captor)
                                         for f in r.fates], switches=r.switches.tolist())
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"{len(att)} attackers, {len(dfn)} defenders: {len(a.kept_out)} kept out pairwise, "
          f"{len(a.through)} through (value sum of the kept {a.score[1]:.6f})")
    for j, i in a.defender_to_attacker.items():
        if i is None:
            print(f"  defender {j}: unassigned")
        else:
            cert = "" if pw.certified[i, j] else "  (not certified: " + ", ".join(pw.caveat_names(i, j)) + ")"
            print(f"  defender {j} -> attacker {i}: value {pw.value[i, j]:.6f}{cert}")
    for i in a.through:
        print(f"  attacker {i}: through")
    if args.simulate:
        sim = info["simulation"]
        print(f"closed loop: {sim['kept_out']} kept out, {sim['through']} through, ended at t = {sim['end_time']:.4f}")
        for i, f in enumerate(sim["fates"]):
            by = f" by defender {f['captor']}" if f["captor"] is not None else ""
            print(f"  attacker {i}: {f['status']}{by} at t = {f['time']:.4f}, ({f['point'][0]:.4f}, {f['point'][1]:.4f})")
    return 0


def cmd_exploit(args: argparse.Namespace) -> int:
    import json

    from .judge import exploitability

    game = game_from_args(args)
    try:
        ex = exploitability(game, attacker=args.attacker_strategy, defender=args.defender_strategy,
                            segments=args.segments, evaluations=args.evaluations, restarts=args.restarts,
                            dt=args.dt, seed=args.seed, progress=not args.json)
    except ImportError as exc:
        raise CliError(str(exc)) from None
    except (TypeError, ValueError) as exc:
        raise CliError(str(exc)) from None
    sol = game.solve()
    info = dict(
        attacker_gain=ex.attacker.gain, defender_gain=ex.defender.gain, nash_gap=ex.nash_gap,
        discretisation=ex.discretisation, baseline=ex.attacker.baseline,
        attacker_best=ex.attacker.best, defender_best=ex.defender.best,
        attacker_plan=dict(thrust=ex.attacker.plan.thrust.tolist(), heading=ex.attacker.plan.heading.tolist(),
                           horizon=ex.attacker.plan.horizon),
        defender_plan=dict(thrust=ex.defender.plan.thrust.tolist(), heading=ex.defender.plan.heading.tolist(),
                           horizon=ex.defender.plan.horizon),
        solution=sol.to_dict())
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"pair ({args.attacker_strategy} attacker, {args.defender_strategy} defender): final distance "
          f"{ex.attacker.baseline:.6f} (dt {args.dt})")
    print(f"  attacker's best response  {ex.attacker.best:.6f}   gain {ex.attacker.gain:.6f}")
    print(f"  defender's best response  {ex.defender.best:.6f}   gain {ex.defender.gain:.6f}")
    print(f"  Nash gap {ex.nash_gap:.6f}; discretisation effect (dt and capture radius halved) "
          f"{ex.discretisation:.6f}")
    verdict = "within the discretisation effect" if ex.nash_gap <= ex.discretisation else "EXPLOITABLE"
    print(f"  verdict: {verdict}")
    print("  certificate of the solution at t = 0: " + ("certified" if sol.certified else
                                                        "NOT certified (" + ", ".join(sol.caveats) + ")"))
    return 0


def cmd_simulate(args: argparse.Namespace) -> int:
    import json

    from .simulate import simulate

    game = game_from_args(args)
    if args.animate:
        from .plot import _animation_target

        try:
            _animation_target(args.animate, 30)
        except ValueError as exc:
            raise CliError(f"--animate: {exc}") from None
    try:
        r = simulate(game, attacker=args.attacker_strategy, defender=args.defender_strategy, dt=args.dt,
                     capture_radius=args.capture_radius, t_max=args.t_max)
    except (TypeError, ValueError) as exc:
        raise CliError(str(exc)) from None
    info = dict(outcome=r.outcome, final_distance=r.final_distance, end_time=r.end_time, steps=len(r.times) - 1,
                attacker_final=list(r.attacker_positions[-1]), defender_final=list(r.defender_positions[-1]))
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        print(f"{r.outcome} at t = {r.end_time:.4f} after {len(r.times) - 1} steps; "
              f"attacker ends {r.final_distance:.4f} from the target")
    if args.output:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.5, 6))
        r.plot(ax)
        fig.savefig(args.output, dpi=140, bbox_inches="tight")
        plt.close(fig)
    if args.npz:
        import numpy as np

        np.savez_compressed(args.npz, times=r.times, attacker_positions=r.attacker_positions,
                            attacker_velocities=r.attacker_velocities, defender_positions=r.defender_positions,
                            defender_velocities=r.defender_velocities, attacker_controls=r.attacker_controls,
                            defender_controls=r.defender_controls)
    if args.animate:
        r.animate(args.animate)
    return 0


def cmd_montecarlo(args: argparse.Namespace) -> int:
    from .montecarlo import BoxSampler, MonteCarloError, monte_carlo

    def box(v):
        return ((v[0], v[1]), (v[2], v[3]))

    pos = args.box if args.box is not None else (-2.0, 2.0, -2.0, 2.0)
    try:
        sampler = BoxSampler(
            attacker_position=box(args.attacker_box or pos),
            defender_position=box(args.defender_box or pos),
            attacker_velocity=box(args.velocity_box or (-1.0, 1.0, -1.0, 1.0)),
            defender_velocity=box(args.velocity_box or (-1.0, 1.0, -1.0, 1.0)),
        )
    except ValueError as exc:
        raise CliError(str(exc)) from None
    client = None
    if args.scheduler:
        try:
            from dask.distributed import Client
        except ImportError:
            raise CliError("--scheduler needs dask: pip install 'dampedra[dask]'") from None
        try:
            client = Client(args.scheduler, timeout=args.connect_timeout)
        except OSError as exc:
            raise CliError(f"cannot reach the scheduler {args.scheduler}: {exc}") from None
    ua = 1.0 if args.ua is None else args.ua
    ud = 2.0 if args.ud is None else args.ud
    mu = 1.0 if args.mu is None else args.mu
    try:
        r = monte_carlo(args.n, sampler, ua, ud, mu, args.target or (0.0, 0.0), seed=args.seed,
                        chunk_size=args.chunk_size, client=client, progress=not args.quiet,
                        include_r_iii=not args.adr_only)
    except MonteCarloError as exc:
        if args.out:
            exc.partial.save(args.out)
        print(str(exc), file=sys.stderr)
        return 1
    except (TypeError, ValueError) as exc:
        raise CliError(str(exc)) from None
    finally:
        if client is not None:
            client.close()
    if args.out:
        r.save(args.out)
    if not args.quiet:
        print(r.format_summary())
        if args.out:
            print(f"wrote {args.out}")
    if args.figures:
        import os

        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        os.makedirs(args.figures, exist_ok=True)
        for name, fn in (("value_histogram.png", r.plot_value_histogram), ("win_map.png", r.plot_win_map)):
            fig, ax = plt.subplots(figsize=(6.4, 5.2))
            fn(ax)
            fig.savefig(os.path.join(args.figures, name), dpi=130, bbox_inches="tight")
            plt.close(fig)
    return 0


def _times(text: str) -> list:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated times, got {text!r}") from None


# ----------------------------------------------------------------------------- parser


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="dampedra",
        description="Reach-avoid games between players with damped double integrator dynamics.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Run 'dampedra <command> --help' for the options of a command.",
    )
    from . import __version__

    p.add_argument("--version", action="version", version=f"dampedra {__version__}")
    sub = p.add_subparsers(dest="command", metavar="<command>")

    r = sub.add_parser(
        "reproduce",
        help="reproduce the paper: Table 1, cases 2 and 3, figures and a report",
        description="Runs the paper's three cases (docs/theory: The paper's cases; the paper, section 4): Table 1 of case 1 (five strategy pairs, simulated "
                    "final distances beside the paper's), case 2 (the value with and without R_III, the moving "
                    "terminal point, MRR versus ADR), case 3 (the attacker aiming at a point of R_II is captured "
                    "earlier), region maps, the reaching-time surfaces and R_III versus u_A. Writes CSV, "
                    "Markdown, JSON and PNG files and a report.md into --out.",
    )
    r.add_argument("--out", required=True, metavar="DIR", help="output folder (created if missing)")
    r.add_argument("--resolution", type=_positive_int, default=1024, help="region-map cells per side (default 1024)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    r.set_defaults(func=cmd_reproduce)

    so = sub.add_parser("solve", help="solve one game state: outcome, terminal point, value, strategy",
                        description="Solves one game state (docs/theory: Feasible terminal points): who wins, the terminal point nearest to the "
                                    "target, the value, the strategy (target / ADR / MRR), headings, thrusts, the "
                                    "index pair and the Theorem 4 Hamiltonian check.")
    add_game_options(so)
    so.add_argument("--adr-only", action="store_true", help="ignore R_III (the paper's ADR-only answer)")
    so.add_argument("--json", action="store_true", help="print the solution as JSON")
    so.set_defaults(func=cmd_solve)

    si = sub.add_parser("simulate", help="simulate the closed-loop game of one state",
                        description="Closed-loop simulation: each step both strategies act on the current state; "
                                    "exact zero-order-hold integration, capture and target arrival located inside "
                                    "the step.")
    add_game_options(si)
    names = ("optimal", "adr", "pure_pursuit", "optimal_pursuit")
    si.add_argument("--attacker-strategy", choices=names + ("safe",), default="optimal",
                    help="attacker's strategy (default optimal; safe: its guaranteed value)")
    si.add_argument("--defender-strategy", choices=names + ("robust", "intercept"), default="optimal",
                    help="defender's strategy (default optimal)")
    si.add_argument("--dt", type=float, default=0.0025, help="step (default 0.0025)")
    si.add_argument("--capture-radius", type=float, default=0.005, help="capture radius (default 0.005)")
    si.add_argument("--t-max", type=float, default=20.0, help="give up at this time (default 20)")
    si.add_argument("-o", "--output", default=None, metavar="PNG", help="write a trajectory figure here")
    si.add_argument("--npz", default=None, metavar="NPZ", help="write the trajectories here")
    si.add_argument("--animate", default=None, metavar="GIF",
                    help="write an animation here (.gif through Pillow, or .mp4 with ffmpeg on the PATH)")
    si.add_argument("--json", action="store_true", help="print the result as JSON")
    si.set_defaults(func=cmd_simulate)

    mc = sub.add_parser(
        "montecarlo",
        help="solve many random initial states (locally or on a Dask cluster)",
        description="Monte Carlo over random initial states drawn uniformly from boxes: positions from --box "
                    "(or --attacker-box / --defender-box), velocities from --velocity-box. The result depends "
                    "only on --seed, not on --chunk-size or the workers. With --scheduler the chunks run on "
                    "that Dask cluster.",
    )
    mc.add_argument("--n", type=_positive_int, default=1_000_000, help="number of states (default 1,000,000)")
    mc.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    mc.add_argument("--box", type=_extent, default=None, metavar="XMIN,XMAX,YMIN,YMAX",
                    help="initial positions of both players (default -2,2,-2,2)")
    mc.add_argument("--attacker-box", type=_extent, default=None, metavar="XMIN,XMAX,YMIN,YMAX",
                    help="attacker's initial positions (overrides --box)")
    mc.add_argument("--defender-box", type=_extent, default=None, metavar="XMIN,XMAX,YMIN,YMAX",
                    help="defender's initial positions (overrides --box)")
    mc.add_argument("--velocity-box", type=_extent, default=None, metavar="VXMIN,VXMAX,VYMIN,VYMAX",
                    help="initial velocities of both players (default -1,1,-1,1)")
    mc.add_argument("--ua", type=float, default=None, help="attacker's thrust bound (default 1)")
    mc.add_argument("--ud", type=float, default=None, help="defender's thrust bound (default 2)")
    mc.add_argument("--mu", type=float, default=None, help="damping (default 1)")
    mc.add_argument("--target", type=_point, default=None, metavar="X,Y", help="target (default 0,0)")
    mc.add_argument("--adr-only", action="store_true", help="ignore R_III")
    mc.add_argument("--chunk-size", type=_positive_int, default=None, help="states per task (default 32768)")
    mc.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run on the Dask cluster of this scheduler, e.g. tcp://host:8786")
    mc.add_argument("--connect-timeout", type=float, default=10.0, help="seconds to wait for the scheduler (default 10)")
    mc.add_argument("--out", default=None, metavar="NPZ", help="write states and results here")
    mc.add_argument("--figures", default=None, metavar="DIR", help="write the value histogram and win map here")
    mc.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    mc.set_defaults(func=cmd_montecarlo)

    te = sub.add_parser(
        "team",
        help="N attackers against M defenders: pairwise games, assignment, closed loop",
        description="Team game: every attacker-defender pair solved exactly, defenders assigned to attackers "
                    "to keep the most attackers from the target (then the largest sum of their values), and with "
                    "--simulate the closed-loop game. Player files are CSV with the header x,y,vx,vy,max_accel, "
                    "or JSON lists of objects with those keys.",
    )
    te.add_argument("--attackers", required=True, metavar="FILE", help="attackers (CSV or JSON)")
    te.add_argument("--defenders", required=True, metavar="FILE", help="defenders (CSV or JSON)")
    te.add_argument("--mu", type=float, default=None, help="damping (default 1)")
    te.add_argument("--target", type=_point, default=None, metavar="X,Y", help="target (default 0,0)")
    te.add_argument("--simulate", action="store_true", help="also simulate the closed-loop team game")
    te.add_argument("--dt", type=float, default=0.0025, help="simulation step (default 0.0025)")
    te.add_argument("--capture-radius", type=float, default=0.005, help="capture radius (default 0.005)")
    te.add_argument("--t-max", type=float, default=20.0, help="give up at this time (default 20)")
    te.add_argument("--json", action="store_true", help="print the result as JSON")
    te.set_defaults(func=cmd_team)

    ex = sub.add_parser(
        "exploit",
        help="judge a strategy pair by best responses (CMA-ES; needs dampedra[analysis])",
        description="Both players' best open-loop responses against the other's feedback strategy, optimised "
                    "by CMA-ES on the closed-loop final distance: the gains are lower bounds on how much each "
                    "side can gain by deviating, compared with the discretisation effect (dt and the capture "
                    "radius halved). Prints the certificate of the solution at t = 0 beside them.",
    )
    add_game_options(ex)
    ex.add_argument("--attacker-strategy", choices=("optimal", "adr", "safe", "pure_pursuit", "optimal_pursuit"),
                    default="optimal", help="the attacker's strategy (default optimal)")
    ex.add_argument("--defender-strategy",
                    choices=("optimal", "adr", "robust", "intercept", "pure_pursuit", "optimal_pursuit"),
                    default="optimal", help="the defender's strategy (default optimal)")
    ex.add_argument("--evaluations", type=_positive_int, default=2000, help="simulations per best response (2000)")
    ex.add_argument("--segments", type=_positive_int, default=24, help="plan segments (default 24)")
    ex.add_argument("--restarts", type=int, default=4, help="random restarts of CMA-ES (default 4)")
    ex.add_argument("--dt", type=float, default=0.01, help="simulation step (default 0.01)")
    ex.add_argument("--seed", type=int, default=0, help="seed of the optimiser (default 0)")
    ex.add_argument("--json", action="store_true", help="print the result as JSON")
    ex.set_defaults(func=cmd_exploit)

    d = sub.add_parser("demo", help="print reaching and tangency times of the paper's cases",
                       description=cmd_demo.__doc__)
    d.set_defaults(func=cmd_demo)

    m = sub.add_parser(
        "map",
        help="compute and draw a region map (R_I, R_II, R_III, both MRRs)",
        description="Region map of one game state on a grid of cell centres: labels CAPTURE / R_I / R_II / "
                    "R_III and both players' MRR masks, computed in parallel in the Rust core. Writes a "
                    "paper-style PNG (-o) and/or the raw arrays (--npz, read back with "
                    "dampedra.load_region_map).",
    )
    add_game_options(m)
    m.add_argument("--extent", type=_extent, default=None, metavar="XMIN,XMAX,YMIN,YMAX",
                   help="region of the plane (default -1,1,-1,1; case 3: -3,3,-6,1)")
    m.add_argument("--resolution", type=_resolution, default=1024, metavar="N or NXxNY",
                   help="cells per side (default 1024), or NXxNY")
    m.add_argument("-o", "--output", default=None, metavar="PNG", help="write the figure here")
    m.add_argument("--npz", default=None, metavar="NPZ", help="write labels, masks and the game state here")
    m.add_argument("--isochrones", type=_times, default=None, metavar="T1,T2,...",
                   help="draw both isochrones at these times (default: first external tangency and T*)")
    m.add_argument("--title", default=None, help="figure title")
    m.add_argument("--dpi", type=int, default=150, help="figure resolution (default 150)")
    m.add_argument("--threads", type=_positive_int, default=None, help="threads (default: all cores)")
    m.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    m.set_defaults(func=cmd_map)

    from .explore import add_explore_parser

    add_explore_parser(sub)

    return p


#: Options whose value is a comma-separated list that may start with a minus sign.
LIST_OPTIONS = {"--attacker", "--defender", "--target", "--extent", "--box", "--attacker-box", "--defender-box",
                "--velocity-box", "--isochrones"}


def _join_negative_lists(argv: Sequence[str]) -> list:
    """``--box -2,2,-2,2`` -> ``--box=-2,2,-2,2`` (argparse would read ``-2,2,...`` as an
    option), so negative coordinates can be written naturally."""
    out: list = []
    i = 0
    argv = list(argv)
    while i < len(argv):
        tok = argv[i]
        if tok in LIST_OPTIONS and i + 1 < len(argv) and argv[i + 1].startswith("-") and len(argv[i + 1]) > 1 \
                and (argv[i + 1][1].isdigit() or argv[i + 1][1] == "."):
            out.append(f"{tok}={argv[i + 1]}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_join_negative_lists(sys.argv[1:] if argv is None else argv))
    if not getattr(args, "command", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except CliError as exc:
        parser.exit(2, f"dampedra {args.command}: error: {exc}\n")
    except KeyboardInterrupt:
        print("\ninterrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `dampedra solve --json | head`
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
