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

Every argument, output path, optional dependency and memory estimate is checked before
any work; an error prints one line naming the flag and exits with status 2 (``--debug``
shows the traceback of an unexpected error instead).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Any, Optional, Sequence

from . import _clicheck as chk
from ._clicheck import CliError
from ._validate import MAX_STEPS

__all__ = ["main", "CliError"]


#: Default map extents of the paper's cases (case 3 lies far from the target).
DEFAULT_EXTENTS = {3: (-3.0, 3.0, -6.0, 1.0)}


#: Bytes per region-map cell: labels and both MRR masks, plus the figure's RGBA image and
#: matplotlib's resampled copy when a figure is drawn.
MAP_BYTES_PER_CELL = 3
FIGURE_BYTES_PER_CELL = 80
#: Bytes per Monte Carlo state (states, results, and the chunk being solved).
MC_BYTES_PER_STATE = 110
#: Bytes per simulated step (the trajectory lists and their arrays).
SIM_BYTES_PER_STEP = 800
#: Most steps :func:`dampedra.simulate` accepts (the core's).
SIM_MAX_STEPS = MAX_STEPS
#: Region maps estimated to take longer than this many seconds are warned about.
WARN_SECONDS = 120.0
#: Cells per side of the trial map that times the estimate, and the fewest cells for
#: which the trial is made (smaller maps finish within seconds on any machine).
TRIAL_CELLS = 128
WARN_MIN_CELLS = 4e6


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage block) with exit status 2."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _floats(text: str, n: int, what: str) -> tuple[float, ...]:
    parts = [p for p in text.replace(" ", "").split(",") if p != ""]
    if len(parts) != n:
        raise argparse.ArgumentTypeError(f"{what} needs {n} comma-separated numbers, got {text!r}")
    try:
        return tuple(chk.finite_float(p) for p in parts)
    except argparse.ArgumentTypeError as exc:
        raise argparse.ArgumentTypeError(f"{what}: {exc}") from None


def _state(text: str) -> tuple[float, ...]:
    return _floats(text, 4, "a player state X,Y,VX,VY")


def _extent(text: str) -> tuple[float, ...]:
    return _floats(text, 4, "--extent XMIN,XMAX,YMIN,YMAX")


def _point(text: str) -> tuple[float, ...]:
    return _floats(text, 2, "a point X,Y")


def _box(what: str):
    """The argument type of a sampling box ``MIN,MAX,MIN,MAX`` (each minimum at most its
    maximum); argparse names the flag."""

    def box(text: str) -> tuple[float, ...]:
        v = _floats(text, 4, what)
        if not (v[0] <= v[1] and v[2] <= v[3]):
            raise argparse.ArgumentTypeError(f"{what} needs each minimum at most its maximum, got {text!r}")
        return v

    box.__name__ = "box"
    return box


_positive_int = chk.positive_int


def _resolution(text: str):
    if "x" in text.lower():
        a, b = text.lower().split("x", 1)
        return (_positive_int(a), _positive_int(b))
    return _positive_int(text)


def add_game_options(p: argparse.ArgumentParser) -> None:
    """Options that define one game state (shared by map, solve and simulate)."""
    g = p.add_argument_group("game state (--case, --state, or --attacker and --defender)")
    g.add_argument("--case", type=int, choices=(1, 2, 3),
                   help="one of the paper's states (u_A=1, u_D=2, mu=1, target at the origin); "
                        "--ua/--ud/--mu/--target override its values when given")
    g.add_argument("--state", default=None, metavar="JSON",
                   help="a game state file: {\"attacker\": {\"position\": [x, y], \"velocity\": [vx, vy], "
                        "\"max_accel\": u}, \"defender\": {...}, \"mu\": mu, \"target\": [x, y]}, at the top or "
                        "under a \"game\" key (so the output of 'solve --json' works); --ua/--ud/--mu/--target "
                        "override its values when given")
    g.add_argument("--attacker", type=_state, metavar="X,Y,VX,VY", help="attacker's initial position and velocity")
    g.add_argument("--defender", type=_state, metavar="X,Y,VX,VY", help="defender's initial position and velocity")
    add_constant_options(g)


def add_constant_options(g: Any) -> None:
    """--ua, --ud, --mu and --target."""
    g.add_argument("--ua", type=chk.positive_float, default=None, help="attacker's thrust bound u_A > 0 (default 1)")
    g.add_argument("--ud", type=chk.positive_float, default=None,
                   help="defender's thrust bound u_D > u_A (default 2)")
    g.add_argument("--mu", type=chk.nonnegative_float, default=None, help="damping mu >= 0 (default 1; 0 = undamped)")
    g.add_argument("--target", type=_point, default=None, metavar="X,Y", help="target point (default 0,0)")


def _constants(args: argparse.Namespace, ua: float = 1.0, ud: float = 2.0, mu: float = 1.0,
               target: Any = (0.0, 0.0)) -> tuple:
    """u_A, u_D, mu and the target: the flags where given, else the defaults passed in;
    u_D must exceed u_A."""
    ua = ua if args.ua is None else args.ua
    ud = ud if args.ud is None else args.ud
    mu = mu if args.mu is None else args.mu
    target = target if args.target is None else args.target
    if not ua < ud:
        which = "--ud" if args.ud is not None else "--ua" if args.ua is not None else "--state"
        raise CliError(f"{which}: the defender's thrust bound u_D = {ud:g} must be above the attacker's "
                       f"u_A = {ua:g} (the defender is the faster player)")
    return ua, ud, mu, target


def _read_state(path: str):
    """The game of a --state JSON file."""
    import json

    from .game import Game

    chk.input_file(path, "--state")
    try:
        with open(path) as f:
            data = json.load(f)
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CliError(f"--state: {path} is not a JSON file: {exc}") from None
    try:
        return Game.from_dict(data)
    except (TypeError, ValueError) as exc:
        raise CliError(f"--state: {path}: {exc}") from None


def game_from_args(args: argparse.Namespace):
    from .game import PAPER_CASES, Game, Player

    given = [flag for flag, v in (("--case", args.case), ("--state", args.state)) if v is not None]
    if args.attacker is not None or args.defender is not None:
        given.append("--attacker/--defender")
    if len(given) > 1:
        raise CliError(f"{given[1].split('/')[0]}: give one of --case, --state or --attacker/--defender, "
                       f"not {' and '.join(given)}")
    defaults: tuple = (1.0, 2.0, 1.0, (0.0, 0.0))
    if args.case is not None:
        xa, va, xd, vd = PAPER_CASES[args.case]
    elif args.state is not None:
        g = _read_state(args.state)
        xa, va, xd, vd = g.attacker.position, g.attacker.velocity, g.defender.position, g.defender.velocity
        defaults = (g.attacker.max_accel, g.defender.max_accel, g.damping, g.target)
    else:
        if args.attacker is None or args.defender is None:
            missing = "--defender" if args.defender is None and args.attacker is not None else "--attacker"
            raise CliError(f"{missing}: a game state needs --case N, --state FILE, or both --attacker X,Y,VX,VY "
                           "and --defender X,Y,VX,VY")
        xa, va = args.attacker[:2], args.attacker[2:]
        xd, vd = args.defender[:2], args.defender[2:]
    ua, ud, mu, target = _constants(args, *defaults)
    source = given[0].split("/")[0] if given else "--attacker"

    def flag(argument: str, player: str = "") -> str:
        """The flag that gave the value an error names."""
        if argument == "max_accel":
            own = "--ua" if player == "attacker" else "--ud"
            return own if getattr(args, own[2:]) is not None else source
        if argument in ("target", "damping"):
            own = "--target" if argument == "target" else "--mu"
            return own if getattr(args, own[2:]) is not None else source
        if source == "--attacker":
            return "--defender" if (player or argument) == "defender" else "--attacker"
        return source

    players = []
    for who, x, v, u in (("attacker", xa, va, ua), ("defender", xd, vd, ud)):
        try:
            players.append(Player(x, v, u))
        except (TypeError, ValueError) as exc:
            raise CliError(f"{flag(getattr(exc, 'argument', ''), who)}: {who} {exc}") from None
    try:
        return Game(players[0], players[1], mu, target)
    except (TypeError, ValueError) as exc:
        raise CliError(f"{flag(getattr(exc, 'argument', ''))}: {exc}") from None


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


def _figure_output(path: Optional[str], flag: str, who: str) -> None:
    """A figure path: matplotlib installed, an extension it writes, a writable directory."""
    if path is not None:
        chk.require("matplotlib", f"{who} {flag}")
        chk.output_file(path, flag, chk.FIGURE_FORMATS, "figure")


def _map_cells(resolution: Any) -> tuple:
    nx, ny = (resolution, resolution) if isinstance(resolution, int) else resolution
    return nx, ny


def check_map(args: argparse.Namespace) -> None:
    """Everything ``map`` needs, before any work."""
    extent = args.extent
    if extent is not None and not (extent[0] < extent[1] and extent[2] < extent[3]):
        raise CliError(f"--extent must have XMIN < XMAX and YMIN < YMAX, got {','.join(f'{v:g}' for v in extent)}")
    if args.output is None and args.npz is None:
        raise CliError("-o: nothing to write: give -o map.png and/or --npz map.npz")
    _figure_output(args.output, "-o", "map")
    if args.npz is not None:
        chk.output_file(args.npz, "--npz", ("npz",), "region map")
    nx, ny = _map_cells(args.resolution)
    from .regions import MAX_CELLS

    if nx * ny > MAX_CELLS:
        raise CliError(f"--resolution: {nx} x {ny} cells exceed the maximum of {MAX_CELLS} cells")
    per_cell = MAP_BYTES_PER_CELL + (FIGURE_BYTES_PER_CELL if args.output else 0)
    chk.check_memory(nx * ny * per_cell, "--resolution", args.force,
                     f"a {nx} x {ny} map{' and its figure' if args.output else ''}")


def warn_map_time(game: Any, extent: Any, cells: float, maps: int, threads: Optional[int], command: str,
                  what: str) -> None:
    """Warns (stderr) when ``maps`` region maps of ``cells`` cells each would take more
    than :data:`WARN_SECONDS`, as estimated from a trial map of the same state and extent
    on this machine (:data:`TRIAL_CELLS` per side), before the work starts."""
    if cells * maps < WARN_MIN_CELLS:
        return
    t0 = time.perf_counter()
    game.region_map(extent, TRIAL_CELLS, progress=False, masks=True, threads=threads)
    rate = TRIAL_CELLS ** 2 / max(time.perf_counter() - t0, 1e-9)
    seconds = cells * maps / rate
    if seconds > WARN_SECONDS:
        print(f"dampedra {command}: warning: --resolution: {what} take about "
              f"{_duration(seconds)} here (at {rate / 1e6:.2g} Mcells/s, measured on a {TRIAL_CELLS} x {TRIAL_CELLS} "
              "trial map); lower --resolution to finish sooner, Ctrl-C stops it", file=sys.stderr)


def _duration(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def cmd_map(args: argparse.Namespace) -> int:
    check_map(args)
    game = game_from_args(args)
    extent = args.extent
    if extent is None:
        extent = DEFAULT_EXTENTS.get(args.case, (-1.0, 1.0, -1.0, 1.0))
    nx, ny = _map_cells(args.resolution)
    warn_map_time(game, extent, nx * ny, 1, args.threads, "map", f"{nx} x {ny} cells")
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
    chk.require("matplotlib", "reproduce")
    chk.output_dir(args.out, "--out")
    n = args.resolution
    chk.check_memory(n * n * (MAP_BYTES_PER_CELL + FIGURE_BYTES_PER_CELL), "--resolution", args.force,
                     f"the {n} x {n} region maps and their figures")
    from .game import Game
    from .reproduce import REGION_MAPS, reproduce

    warn_map_time(Game.paper_case(1), (-0.5, 2.0, -1.0, 1.0), n * n, REGION_MAPS, None, "reproduce",
                  f"{REGION_MAPS} region maps of {n} x {n} cells")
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


def _read_states_csv(path: str) -> tuple:
    """The header, the rows (as text) and the ``(N, 8)`` states of a ``solve --csv`` file;
    errors name the line and column."""
    import csv

    import numpy as np

    from .montecarlo import STATE_COLUMNS

    chk.input_file(path, "--csv")
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            header = [h.strip() for h in (reader.fieldnames or [])]
            missing = [c for c in STATE_COLUMNS if c not in header]
            if missing:
                raise CliError(f"--csv: {path} lacks the column(s) {', '.join(missing)} (the header must name "
                               f"{','.join(STATE_COLUMNS)}; other columns are copied to the output)")
            reader.fieldnames = header
            rows = list(reader)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise CliError(f"--csv: cannot read {path}: {exc}") from None
    if not rows:
        raise CliError(f"--csv: {path} holds no state (only a header)")
    states = np.empty((len(rows), 8))
    for i, row in enumerate(rows):
        for k, c in enumerate(STATE_COLUMNS):
            text = (row.get(c) or "").strip()
            try:
                v = float(text)
            except ValueError:
                v = float("nan")
            if not (np.isfinite(v) and abs(v) <= 1e150):
                raise CliError(f"--csv: {path} line {i + 2}, column {c}: expected a finite number, got {text!r}")
            states[i, k] = v
        if states[i, 0] == states[i, 4] and states[i, 1] == states[i, 5]:
            raise CliError(f"--csv: {path} line {i + 2}: the players start at the same point "
                           f"({states[i, 0]:g}, {states[i, 1]:g}), where the game is already over (capture at t = 0)")
    return header, rows, states


def cmd_solve_csv(args: argparse.Namespace) -> int:
    """``solve --csv``: every row of a table, one output row each."""
    import csv

    from .montecarlo import BATCH_COLUMNS, solve_batch

    if args.case is not None or args.state is not None or args.attacker is not None or args.defender is not None:
        raise CliError("--csv: the states come from the file; give the game's constants with --ua/--ud/--mu/--target, "
                       "not --case, --state, --attacker or --defender")
    if args.json:
        raise CliError("--json: with --csv the output is a CSV table (-o FILE or standard output)")
    if args.output is not None:
        chk.output_file(args.output, "-o", ("csv",), "CSV table")
    ua, ud, mu, target = _constants(args)
    header, rows, states = _read_states_csv(args.csv)
    try:
        r = solve_batch(states, ua, ud, mu, target, include_r_iii=not args.adr_only)
    except (TypeError, ValueError) as exc:
        raise CliError(f"--csv: {exc}") from None
    keep = [h for h in header if h not in BATCH_COLUMNS]
    cols = r._columns()
    out = open(args.output, "w", newline="") if args.output else sys.stdout
    try:
        w = csv.writer(out, lineterminator="\n")
        w.writerow(keep + list(BATCH_COLUMNS))
        for i, row in enumerate(rows):
            vals = []
            for c in BATCH_COLUMNS:
                v = cols[c][i]
                vals.append(repr(float(v)) if c in ("value", "terminal_x", "terminal_y", "terminal_time")
                            else str(bool(v)).lower() if c == "certified" else str(v))
            w.writerow([row.get(h, "") for h in keep] + vals)
    finally:
        if out is not sys.stdout:
            out.close()
    if args.output:
        print(f"solved {len(rows)} states ({int(r.attacker_wins.sum())} attacker wins, "
              f"{int(r.certified.sum())} certified); wrote {args.output}", file=sys.stderr)
    return 0


def cmd_solve(args: argparse.Namespace) -> int:
    import json

    if args.csv is not None:
        return cmd_solve_csv(args)
    if args.output is not None:
        chk.output_file(args.output, "-o", ("npz", "json"), "solution")
    game = game_from_args(args)
    s = game.solve(include_r_iii=not args.adr_only)
    if args.output is not None:
        if args.output.lower().endswith(".npz"):
            s.save(args.output)
        else:
            with open(args.output, "w") as f:
                json.dump(s.to_dict(), f, indent=2)
                f.write("\n")
    if args.json:
        print(json.dumps(s.to_dict(), indent=2))
        return 0
    print(f"{s.winner} wins ({s.strategy} strategy)")
    print(f"  terminal point   ({s.terminal_point[0]:.9f}, {s.terminal_point[1]:.9f})")
    print(f"  value            {s.value:.9f}  (distance from the terminal point to the target)")
    print(f"  terminal time    {s.terminal_time:.9f}")
    print(f"  attacker         heading {s.attacker_heading_angle():+.6f} rad, thrust {s.attacker_thrust:.6f}")
    print(f"  defender         heading {s.defender_heading_angle():+.6f} rad, thrust {s.defender_thrust:.6f}")
    print(f"  index pair (j,k) {s.index_pair}   terminal point on R_II: {s.in_r_ii}")
    print(f"  Hamiltonian      {s.hamiltonian:.3e}  (Theorem 4: 0 for same-kind index pairs)")
    if s.certified:
        print("  certified        yes: the paper's theory vouches for this answer")
    else:
        from .solve import caveat_text

        print("  certified        NO: the paper's theory does not vouch for this answer:")
        for c in s.caveats:
            print(f"    - {c}: {caveat_text(s, c)}")
    for a in s.alternatives:
        print(f"  tied point       ({a.terminal_point[0]:.9f}, {a.terminal_point[1]:.9f}), value {a.value:.9f}, "
              f"{a.strategy}, index pair {a.index_pair}")
    if args.output:
        print(f"wrote {args.output}")
    return 0


def _read_players(path: str, flag: str) -> list:
    """Players from a CSV (header with x, y, vx, vy, max_accel) or a JSON list of objects
    with those keys (or of ``{"position": [x, y], "velocity": [vx, vy], "max_accel": u}``)."""
    import csv
    import json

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

    chk.require("scipy", "team")
    att = _read_players(args.attackers, "--attackers")
    dfn = _read_players(args.defenders, "--defenders")
    for j, d in enumerate(dfn):
        for i, a in enumerate(att):
            if a.position == d.position:
                raise CliError(f"--defenders: defender {j} starts at the same point as attacker {i} "
                               f"({a.position[0]:g}, {a.position[1]:g}), where their game is already over "
                               "(capture at t = 0)")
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

    chk.require("cma", "exploit")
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
    if "mixed_index_pair" in sol.caveats and sol.strategy == "MRR":
        from .solve import MRR_NOTE

        print(f"  ({MRR_NOTE})")
    return 0


def check_simulate(args: argparse.Namespace, game: Any) -> None:
    """Everything ``simulate`` needs, before any work; warns (stderr) when --dt is coarse."""
    _figure_output(args.output, "-o", "simulate")
    if args.animate is not None:
        chk.require("matplotlib", "simulate --animate")
        chk.output_file(args.animate, "--animate", ("gif", "mp4"), "animation")
        from .plot import animation_target

        try:
            animation_target(args.animate, 30)
        except ValueError as exc:
            raise CliError(f"--animate: {exc}") from None
    if args.npz is not None:
        chk.output_file(args.npz, "--npz", ("npz",), "simulation result")
    if not args.dt < args.t_max:
        raise CliError(f"--dt: the step {args.dt:g} must be smaller than --t-max {args.t_max:g}")
    steps = args.t_max / args.dt
    if steps > SIM_MAX_STEPS:
        raise CliError(f"--dt: --t-max / --dt = {steps:.3g} steps, more than the {SIM_MAX_STEPS:.0e} a simulation "
                       "may take (raise --dt or lower --t-max)")
    chk.check_memory(steps * SIM_BYTES_PER_STEP, "--dt", args.force, f"{steps:.3g} steps")
    tf = game.solve().terminal_time
    if tf > 0 and args.dt > 0.1 * tf:
        print(f"dampedra simulate: warning: --dt {args.dt:g} is more than a tenth of the game's terminal time "
              f"{tf:.4g} (the solution at t = 0): the strategies act only a few times, at a coarse step; "
              "use a smaller --dt", file=sys.stderr)


def cmd_simulate(args: argparse.Namespace) -> int:
    import json

    from .simulate import simulate

    game = game_from_args(args)
    check_simulate(args, game)
    try:
        r = simulate(game, attacker=args.attacker_strategy, defender=args.defender_strategy, dt=args.dt,
                     capture_radius=args.capture_radius, t_max=args.t_max, target_radius=args.target_radius)
    except (TypeError, ValueError) as exc:
        raise CliError(str(exc)) from None
    info = dict(ending=r.ending, final_distance=r.final_distance, end_time=r.end_time, steps=r.steps,
                attacker_final=list(r.attacker_positions[-1]), defender_final=list(r.defender_positions[-1]),
                dt=r.dt, capture_radius=r.capture_radius, target_radius=r.target_radius, t_max=r.t_max)
    if args.json:
        print(json.dumps(info, indent=2))
    else:
        print(r.summary())
    if args.output:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(6.5, 6))
        r.plot(ax)
        fig.savefig(args.output, dpi=140, bbox_inches="tight")
        plt.close(fig)
    if args.npz:
        r.save(args.npz)
    if args.animate:
        r.animate(args.animate)
    return 0


def check_montecarlo(args: argparse.Namespace) -> None:
    """Everything ``montecarlo`` needs, before any work."""
    if args.scheduler is not None:
        chk.require("distributed", "--scheduler")
        chk.scheduler_address(args.scheduler)
    run_dir = _is_run_dir(args.out)
    if args.out is not None:
        ext = os.path.splitext(args.out.rstrip("/"))[1].lower()
        if run_dir and ext and not os.path.isdir(args.out):
            raise CliError(f"--out: {args.out!r} ends in {ext}: give a .npz file, or a directory name without an "
                           "extension for a run directory")
        if run_dir:
            chk.require("pyarrow", "montecarlo --out DIR (a run directory)")
            chk.output_dir(args.out, "--out")
            manifest = os.path.join(args.out, "manifest.json")
            if os.path.isfile(manifest) and not args.resume:
                raise CliError(f"--out: {args.out!r} holds a run already; pass --resume to continue it, or choose "
                               "another directory")
        else:
            chk.output_file(args.out, "--out", ("npz",), "Monte Carlo result")
    if args.resume and not run_dir:
        raise CliError("--resume: needs --out DIR, the run directory to continue")
    if args.summary_only and args.out is not None and not run_dir:
        raise CliError("--summary-only keeps no rows to save as .npz; give --out a run directory instead")
    if args.summary_only and args.figures is not None:
        raise CliError("--figures needs the rows; leave out --summary-only")
    if args.figures is not None:
        chk.require("matplotlib", "montecarlo --figures")
        chk.output_dir(args.figures, "--figures")
    if not args.summary_only:
        chk.check_memory(args.n * MC_BYTES_PER_STATE, "--n", args.force, f"{args.n:,} states")


def _is_run_dir(out: Optional[str]) -> bool:
    """``montecarlo --out``: a run directory unless the name ends in .npz."""
    return out is not None and not out.lower().endswith(".npz")


def summarize_run(path: str) -> int:
    """``montecarlo --summarize DIR``: the summary of a run directory, read chunk by chunk."""
    from .montecarlo import load_run
    from .runstore import RunDirectoryError

    chk.require("pyarrow", "montecarlo --summarize")
    if not os.path.isdir(path):
        raise CliError(f"--summarize: {path!r} is not a directory")
    try:
        run = load_run(path)
        if run.kind != "MonteCarloResult":
            raise CliError(f"--summarize: {path!r} holds a run of {run.kind}; read it with dampedra.load_run")
        s = run.summarize()
        print(f"{path}: {len(run.finished)} of {len(run.bounds)} chunks finished"
              + (f"; {len(run.missing)} missing (resume with --out {path} --resume)" if run.missing else ""))
        print(s.summary())
    except RunDirectoryError as exc:
        raise CliError(f"--summarize: {exc}") from None
    return 0


def cmd_montecarlo(args: argparse.Namespace) -> int:
    from .montecarlo import BoxSampler, MonteCarloError, MonteCarloResult, monte_carlo
    from .runstore import RunDirectoryError

    if args.summarize is not None:
        return summarize_run(args.summarize)
    check_montecarlo(args)
    run_dir = _is_run_dir(args.out)

    def box(v):
        return ((v[0], v[1]), (v[2], v[3]))

    pos = args.box if args.box is not None else (-2.0, 2.0, -2.0, 2.0)
    a_box, d_box = args.attacker_box or pos, args.defender_box or pos
    if a_box[0] == a_box[1] and a_box[2] == a_box[3] and tuple(a_box) == tuple(d_box):
        flag = "--box" if args.attacker_box is None and args.defender_box is None else \
            "--defender-box" if args.defender_box is not None else "--attacker-box"
        raise CliError(f"{flag}: both players' positions are the single point ({a_box[0]:g}, {a_box[2]:g}): "
                       "every state starts with the players at the same point (capture at t = 0)")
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
        except (OSError, ValueError, TypeError) as exc:
            raise CliError(f"--scheduler: cannot reach the scheduler {args.scheduler}: {exc}") from None
    try:
        ua, ud, mu, target = _constants(args)
    except CliError:
        if client is not None:
            client.close()
        raise
    if run_dir and os.path.isfile(os.path.join(args.out, "manifest.json")) and not args.quiet:
        from .montecarlo import load_run

        try:
            run = load_run(args.out)
            print(f"resuming {args.out}: {len(run.finished)} of {len(run.bounds)} chunks finished, "
                  f"{len(run.missing)} to compute", file=sys.stderr)
        except RunDirectoryError as exc:
            raise CliError(f"--out: {exc}") from None
    try:
        r = monte_carlo(args.n, sampler, ua, ud, mu, target, seed=args.seed,
                        chunk_size=args.chunk_size, client=client, progress=not args.quiet,
                        include_r_iii=not args.adr_only, out=args.out if run_dir else None,
                        resume=bool(args.resume), summary_only=bool(args.summary_only))
    except MonteCarloError as exc:
        if args.out and not run_dir:
            exc.partial.save(args.out)
        print(str(exc), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        if run_dir:
            print(f"interrupted; the finished chunks are in {args.out}: continue with the same command and "
                  "--resume", file=sys.stderr)
        else:
            print("interrupted", file=sys.stderr)
        return 130
    except RunDirectoryError as exc:
        msg = str(exc)
        raise CliError("--out: " + (msg[len("out: "):] if msg.startswith("out: ") else msg)) from None
    except (TypeError, ValueError) as exc:
        raise CliError(str(exc)) from None
    finally:
        if client is not None:
            client.close()
    if args.out and not run_dir:
        assert isinstance(r, MonteCarloResult)  # --summary-only with an .npz is refused above
        r.save(args.out)
    if not args.quiet:
        print(r.summary())
        if args.out:
            print(f"wrote {args.out}")
    if args.figures:
        assert isinstance(r, MonteCarloResult)  # --figures with --summary-only is refused above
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


_times = chk.positive_times


def _add_force(p: argparse.ArgumentParser) -> None:
    p.add_argument("--force", action="store_true",
                   help="run even when the memory estimate exceeds the available memory")


# ----------------------------------------------------------------------------- parser


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="dampedra",
        description="Reach-avoid games between players with damped double integrator dynamics.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Run 'dampedra <command> --help' for the options of a command. Errors print one line naming "
               "the flag and exit with status 2.",
    )
    from . import __version__

    p.add_argument("--version", action="version", version=f"dampedra {__version__}")
    p.add_argument("--debug", action="store_true",
                   help="show the Python traceback of an unexpected error (may be given anywhere on the line)")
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
    r.add_argument("--out", required=True, metavar="DIR",
                   help="output folder; created if missing when it lies inside the current directory, "
                        "else it must exist")
    r.add_argument("--resolution", type=_positive_int, default=1024, help="region-map cells per side (default 1024)")
    r.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    _add_force(r)
    r.set_defaults(func=cmd_reproduce)

    so = sub.add_parser("solve", help="solve one game state: outcome, terminal point, value, strategy",
                        description="Solves one game state (docs/theory: Feasible terminal points): who wins, the terminal point nearest to the "
                                    "target, the value, the strategy (target / ADR / MRR), headings, thrusts, the "
                                    "index pair and the Theorem 4 Hamiltonian check.")
    add_game_options(so)
    so.add_argument("--adr-only", action="store_true", help="ignore R_III (the paper's ADR-only answer)")
    so.add_argument("--json", action="store_true",
                    help="print the solution as JSON (Solution.to_dict(); its \"game\" entry is a --state file)")
    so.add_argument("--csv", default=None, metavar="CSV",
                    help="solve every row of this table instead of one state: a header naming attacker_x, "
                         "attacker_y, attacker_vx, attacker_vy, defender_x, defender_y, defender_vx, defender_vy "
                         "(other columns are copied through); the constants from --ua/--ud/--mu/--target. The "
                         "output (-o FILE.csv, else standard output) adds the columns winner (attacker/defender), "
                         "strategy (target/ADR/MRR), value, terminal_x, terminal_y, terminal_time, certified "
                         "(true/false) and caveats (names joined by ';')")
    so.add_argument("-o", "--output", default=None, metavar="FILE",
                    help="with --csv: the output table (.csv); otherwise save the solution as .npz (read back with "
                         "dampedra.load) or .json")
    so.set_defaults(func=cmd_solve)

    si = sub.add_parser("simulate", help="simulate the closed-loop game of one state",
                        description="Closed-loop simulation: each step both strategies act on the current state; "
                                    "exact zero-order-hold integration, capture and target arrival located inside "
                                    "the step.")
    add_game_options(si)
    from .simulate import ROLE_STRATEGIES

    si.add_argument("--attacker-strategy", choices=ROLE_STRATEGIES["attacker"], default="optimal",
                    help="attacker's strategy (default optimal; safe: its safe value re-solved each step, with a "
                         "clearance of two capture radii; safe_path: that path solved once and held)")
    si.add_argument("--defender-strategy", choices=ROLE_STRATEGIES["defender"], default="optimal",
                    help="defender's strategy (default optimal)")
    si.add_argument("--dt", type=chk.positive_float, default=0.0025,
                    help="step (default 0.0025); must be below --t-max; a warning when above a tenth of the "
                         "game's terminal time")
    si.add_argument("--capture-radius", type=chk.nonnegative_float, default=0.005,
                    help="the defender captures within this distance of the attacker (default 0.005)")
    si.add_argument("--target-radius", type=chk.nonnegative_float, default=None,
                    help="the attacker reaches the target within this distance of it (default: the capture "
                         "radius, as in dampedra.simulate; 0 for the target point itself)")
    si.add_argument("--t-max", type=chk.positive_float, default=20.0, help="give up at this time (default 20)")
    si.add_argument("-o", "--output", default=None, metavar="PNG",
                    help="write a trajectory figure here (png, pdf, svg, ...; needs matplotlib)")
    si.add_argument("--npz", default=None, metavar="NPZ",
                    help="save the result (trajectories, controls, game, strategies, parameters) as a "
                         "self-describing .npz, read back with dampedra.load")
    si.add_argument("--animate", default=None, metavar="GIF",
                    help="write an animation here (.gif through Pillow, or .mp4 with ffmpeg on the PATH)")
    si.add_argument("--json", action="store_true", help="print the result as JSON")
    _add_force(si)
    si.set_defaults(func=cmd_simulate)

    mc = sub.add_parser(
        "montecarlo",
        help="solve many random initial states (locally or on a Dask cluster)",
        description="Monte Carlo over random initial states drawn uniformly from boxes: positions from --box "
                    "(or --attacker-box / --defender-box), velocities from --velocity-box. The result depends "
                    "only on --seed, not on --chunk-size or the workers. With --scheduler the chunks run on "
                    "that Dask cluster.",
    )
    mc.add_argument("--n", type=chk.count, default=1_000_000,
                    help="number of states (default 1,000,000; 1e6 and 1_000_000 are accepted)")
    mc.add_argument("--seed", type=chk.seed, default=0, help="random seed, an integer >= 0 of any size (default 0)")
    mc.add_argument("--box", type=_box("--box XMIN,XMAX,YMIN,YMAX"), default=None, metavar="XMIN,XMAX,YMIN,YMAX",
                    help="initial positions of both players (default -2,2,-2,2)")
    mc.add_argument("--attacker-box", type=_box("--attacker-box XMIN,XMAX,YMIN,YMAX"), default=None, metavar="XMIN,XMAX,YMIN,YMAX",
                    help="attacker's initial positions (overrides --box)")
    mc.add_argument("--defender-box", type=_box("--defender-box XMIN,XMAX,YMIN,YMAX"), default=None, metavar="XMIN,XMAX,YMIN,YMAX",
                    help="defender's initial positions (overrides --box)")
    mc.add_argument("--velocity-box", type=_box("--velocity-box VXMIN,VXMAX,VYMIN,VYMAX"), default=None, metavar="VXMIN,VXMAX,VYMIN,VYMAX",
                    help="initial velocities of both players (default -1,1,-1,1)")
    add_constant_options(mc)
    mc.add_argument("--adr-only", action="store_true", help="ignore R_III")
    mc.add_argument("--chunk-size", type=_positive_int, default=None, help="states per task (default 32768)")
    mc.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run on the Dask cluster of this scheduler, e.g. tcp://host:8786")
    mc.add_argument("--connect-timeout", type=chk.positive_float, default=10.0,
                    help="seconds to wait for the scheduler (default 10)")
    mc.add_argument("--out", default=None, metavar="NPZ|DIR",
                    help="a name ending in .npz: save states, results and settings (constants, sampler, exact "
                         "seed) as a self-describing .npz, read back with dampedra.load; any other name: a run "
                         "directory, written chunk by chunk as Parquet as the run goes (needs pyarrow), so an "
                         "interrupted run loses nothing and continues with --resume; read it with "
                         "dampedra.load_run")
    mc.add_argument("--resume", action="store_true",
                    help="continue the run in the --out directory (same settings; finished chunks are kept)")
    mc.add_argument("--summary-only", action="store_true",
                    help="keep only counts, sums and a value histogram in memory (bounded whatever --n); the "
                         "rows go to the --out directory when one is given")
    mc.add_argument("--summarize", default=None, metavar="DIR",
                    help="print the summary of a run directory (read chunk by chunk) and exit; no other option "
                         "is used")
    mc.add_argument("--figures", default=None, metavar="DIR",
                    help="write the value histogram and win map into this folder (needs matplotlib); created "
                         "if missing when it lies inside the current directory, else it must exist")
    mc.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    _add_force(mc)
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
    te.add_argument("--mu", type=chk.nonnegative_float, default=None, help="damping (default 1)")
    te.add_argument("--target", type=_point, default=None, metavar="X,Y", help="target (default 0,0)")
    te.add_argument("--simulate", action="store_true", help="also simulate the closed-loop team game")
    te.add_argument("--dt", type=chk.positive_float, default=0.0025, help="simulation step (default 0.0025)")
    te.add_argument("--capture-radius", type=chk.nonnegative_float, default=0.005,
                    help="capture radius (default 0.005)")
    te.add_argument("--t-max", type=chk.positive_float, default=20.0, help="give up at this time (default 20)")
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
    ex.add_argument("--attacker-strategy", choices=ROLE_STRATEGIES["attacker"],
                    default="optimal", help="the attacker's strategy (default optimal)")
    ex.add_argument("--defender-strategy", choices=ROLE_STRATEGIES["defender"],
                    default="optimal", help="the defender's strategy (default optimal)")
    ex.add_argument("--evaluations", type=_positive_int, default=2000, help="simulations per best response (2000)")
    ex.add_argument("--segments", type=_positive_int, default=24, help="plan segments (default 24)")
    ex.add_argument("--restarts", type=chk.nonnegative_int, default=4, help="random restarts of CMA-ES (default 4)")
    ex.add_argument("--dt", type=chk.positive_float, default=0.01, help="simulation step (default 0.01)")
    ex.add_argument("--seed", type=chk.seed, default=0, help="seed of the optimiser (default 0)")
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
    m.add_argument("-o", "--output", default=None, metavar="PNG",
                   help="write the figure here (png, pdf, svg, ...; needs matplotlib)")
    m.add_argument("--npz", default=None, metavar="NPZ",
                   help="save labels, masks and the game state as a self-describing .npz, read back with "
                        "dampedra.load or dampedra.load_region_map")
    m.add_argument("--isochrones", type=_times, default=None, metavar="T1,T2,...",
                   help="draw both isochrones at these times (default: first external tangency and T*)")
    m.add_argument("--title", default=None, help="figure title")
    m.add_argument("--dpi", type=chk.dpi, default=150, help="figure resolution, 1 to 2400 (default 150)")
    m.add_argument("--threads", type=_positive_int, default=None, help="threads (default: all cores)")
    m.add_argument("-q", "--quiet", action="store_true", help="no progress bar or summary")
    _add_force(m)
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


def _one_line(text: str) -> str:
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Runs the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    raw = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in raw
    raw = [a for a in raw if a != "--debug"]
    parser = build_parser()
    args = parser.parse_args(_join_negative_lists(raw))
    if not getattr(args, "command", None):
        # a usage error (exit 2): the help goes to stderr; `dampedra --help` prints it on
        # stdout with exit 0
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(args.func(args) or 0)
    except CliError as exc:
        if debug:
            raise
        parser.exit(2, f"dampedra {args.command}: error: {_one_line(str(exc))}\n")
    except KeyboardInterrupt:
        print("\ninterrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `dampedra solve --json | head`

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except Exception as exc:  # anything unexpected: one line, the traceback only with --debug
        if debug:
            raise
        parser.exit(2, f"dampedra {args.command}: error: {type(exc).__name__}: {_one_line(str(exc))} "
                       "(run again with --debug for the traceback)\n")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
