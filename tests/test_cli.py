"""The command line: every subcommand runs, writes what it says, and rejects bad values
with exit status 2 and a message (never a traceback)."""

from __future__ import annotations

import csv
import json
import re

import numpy as np
import pytest

import dampedra
from dampedra.cli import main


def test_no_command_prints_help(capsys):
    assert main([]) == 2
    assert "reproduce" in capsys.readouterr().err  # a usage error: the help on stderr


@pytest.mark.parametrize("cmd", ["reproduce", "solve", "simulate", "map", "montecarlo", "demo"])
def test_help_explains_every_command(cmd, capsys):
    with pytest.raises(SystemExit) as e:
        main([cmd, "--help"])
    assert e.value.code == 0
    assert "usage: dampedra " + cmd in capsys.readouterr().out


def test_solve_json_matches_the_api(capsys):
    assert main(["solve", "--case", "2", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    want = dampedra.Game.paper_case(2).solve().to_dict()
    assert got["value"] == want["value"] and got["strategy"] == want["strategy"] == "MRR"
    assert main(["solve", "--case", "2", "--adr-only", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["value"] > got["value"]


def test_solve_says_when_the_answer_is_not_vouched_for(capsys):
    assert main(["solve", "--case", "3"]) == 0
    out = capsys.readouterr().out
    assert "certified        NO" in out and "terminal_point_in_r_ii" in out
    assert main(["solve", "--case", "1"]) == 0
    assert "certified        yes" in capsys.readouterr().out
    assert main(["solve", "--case", "3", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["certified"] is False and "terminal_point_in_r_ii" in got["caveats"]


def test_team_prints_the_assignment_and_the_closed_loop(tmp_path, capsys):
    a = tmp_path / "a.csv"
    a.write_text("x,y,vx,vy,max_accel\n1.0,-0.1,0,0,1\n-1.5,0.5,0,0,1\n")
    d = tmp_path / "d.json"
    d.write_text(json.dumps([{"x": 1.2, "y": 0.1, "vx": -0.5, "vy": -1.0, "max_accel": 2.0},
                             {"position": [-1.0, 0.0], "velocity": [0.0, 0.0], "max_accel": 2.0}]))
    assert main(["team", "--attackers", str(a), "--defenders", str(d), "--simulate", "--dt", "0.01", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    tg = dampedra.TeamGame([dampedra.Player((1.0, -0.1), (0, 0), 1.0), dampedra.Player((-1.5, 0.5), (0, 0), 1.0)],
                           [dampedra.Player((1.2, 0.1), (-0.5, -1.0), 2.0), dampedra.Player((-1.0, 0.0), (0, 0), 2.0)],
                           1.0)
    want = tg.assign()
    assert got["kept_out"] == list(want.kept_out) and got["score"] == list(want.score)
    sim = dampedra.simulate_team(tg, dt=0.01)
    assert got["simulation"]["kept_out"] == sim.kept_out
    assert main(["team", "--attackers", str(a), "--defenders", str(d)]) == 0
    assert "kept out pairwise" in capsys.readouterr().out
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n")
    with pytest.raises(SystemExit) as ei:
        main(["team", "--attackers", str(bad), "--defenders", str(d)])
    assert ei.value.code == 2
    assert "--attackers" in capsys.readouterr().err
    with pytest.raises(SystemExit) as ei:
        main(["team", "--attackers", str(tmp_path / "missing.csv"), "--defenders", str(d)])
    assert ei.value.code == 2


def test_exploit_prints_both_gains(capsys):
    args = ["exploit", "--case", "1", "--evaluations", "40", "--restarts", "0", "--json"]
    assert main(args) == 0
    got = json.loads(capsys.readouterr().out)
    ex = dampedra.exploitability(dampedra.Game.paper_case(1), evaluations=40, restarts=0, progress=False)
    assert got["attacker_gain"] == ex.attacker.gain and got["defender_gain"] == ex.defender.gain
    assert got["discretisation"] == ex.discretisation and "certified" in got["solution"]
    assert main(["exploit", "--case", "3", "--evaluations", "30", "--restarts", "0"]) == 0
    out = capsys.readouterr().out
    assert "Nash gap" in out and "NOT certified" in out
    with pytest.raises(SystemExit) as ei:
        main(["exploit", "--case", "1", "--evaluations", "0"])
    assert ei.value.code == 2


def test_version_and_module_entry_point(capsys):
    import subprocess
    import sys

    with pytest.raises(SystemExit) as ei:
        main(["--version"])
    assert ei.value.code == 0 and capsys.readouterr().out.strip() == f"dampedra {dampedra.__version__}"
    r = subprocess.run([sys.executable, "-m", "dampedra", "--version"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == f"dampedra {dampedra.__version__}"


def test_solve_with_negative_coordinates(capsys):
    args = ["solve", "--attacker", "-0.3457,0.0517,0.0862,0.0338", "--defender", "-0.6728,-0.0455,1.6534,0.0907",
            "--ua", "1", "--ud", "2", "--mu", "1", "--json"]
    assert main(args) == 0
    assert json.loads(capsys.readouterr().out)["value"] == dampedra.Game.paper_case(2).solve().value


def test_simulate_writes_figure_and_arrays(tmp_path, capsys):
    png, npz = tmp_path / "s.png", tmp_path / "s.npz"
    assert main(["simulate", "--case", "1", "--defender-strategy", "pure_pursuit", "-o", str(png), "--npz", str(npz),
                 "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    r = dampedra.simulate(dampedra.Game.paper_case(1), attacker="optimal", defender="pure_pursuit")
    assert info["ending"] == r.ending == "target_reached"
    assert png.stat().st_size > 1000
    with np.load(npz) as z:
        np.testing.assert_array_equal(z["attacker_positions"], r.attacker_positions)


def test_map_writes_png_and_npz(tmp_path):
    png, npz = tmp_path / "m.png", tmp_path / "m.npz"
    assert main(["map", "--case", "2", "--resolution", "64", "-o", str(png), "--npz", str(npz), "-q"]) == 0
    m = dampedra.load_region_map(npz)
    want = dampedra.Game.paper_case(2).region_map((-1, 1, -1, 1), 64, progress=False)
    np.testing.assert_array_equal(m.labels, want.labels)
    assert png.stat().st_size > 1000


def test_reproduce_writes_table_report_and_figures(reproduced):
    out = reproduced
    with open(out / "table1.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 5
    for row in rows:
        # the optimal-pursuit row is 1.625 against 1.56: see tests/test_simulate.py
        tol = 0.07 if float(row["paper"]) == 1.56 else 0.03
        assert abs(float(row["final_distance"]) - float(row["paper"])) <= tol
    for name in ("table1.md", "report.md", "case2.json", "case3.json", "example4.png", "example4s.png",
                 "example5.png", "reaching_time.png", "changeR3.png", "case1.gif", "case2.gif", "case3.gif"):
        assert (out / name).stat().st_size > 0, name
    c2 = json.loads((out / "case2.json").read_text())
    assert c2["r_iii_better"] and c2["with_r_iii"]["strategy"] == "MRR"
    # case 3: the intercept defender captures early, far from the terminal point
    c3 = json.loads((out / "case3.json").read_text())
    early = c3["optimal_vs_intercept"]
    assert c3["captured_earlier"] and early["end_time"] < 0.5 and early["distance_to_terminal_point"] > 0.5
    assert early["final_distance"] > c3["solution"]["value"]
    # every figure and animation is explained in the report
    report = (out / "report.md").read_text()
    for name in ("example4.png", "example5.png", "changeR3.png", "reaching_time.png", "table1.png", "case1.gif"):
        assert f"### {name}" in report and "the reader should see" in report.split(f"### {name}")[1].split("###")[0]
    _check_table1_verdicts(report, (out / "table1.md").read_text(), rows)


def _check_table1_verdicts(report, table_md, rows):
    """Every Table 1 row of the report and of table1.md says whether it is within the
    tolerance of the paper, as its numbers in table1.csv say, and why where it is not; the
    report says what each strategy of the table does."""
    from dampedra.reproduce import TABLE1_TOLERANCE

    case1 = report.split("## Case 1")[1].split("## Case 2")[0]
    for text in (case1, table_md):
        lines = [line for line in text.splitlines() if line.startswith("| (") and "| outcome |" not in line]
        assert len(lines) == len(rows)
        for line, row in zip(lines, rows):
            verdict = line.rstrip(" |").split(" | ")[-1]
            within = abs(float(row["final_distance"]) - float(row["paper"])) <= TABLE1_TOLERANCE + 5e-5
            if within:
                assert verdict == "yes", line
            else:
                assert verdict.startswith("no: ") and len(verdict) > 40, line
    n = sum(abs(float(r["final_distance"]) - float(r["paper"])) <= TABLE1_TOLERANCE + 5e-5 for r in rows)
    assert f"{n} of {len(rows)} rows are within {TABLE1_TOLERANCE} of the paper" in case1
    for who in ("defender", "attacker"):
        for name in {r[who] for r in rows}:
            shown = {"optimal": "theta_" + who[0].upper() + "*", "pure_pursuit": "pure pursuit",
                     "optimal_pursuit": "optimal pursuit"}[name]
            assert f"- {who.capitalize()} {shown}: " in case1, (who, name)


def test_table1_rows_outside_the_tolerance_without_a_known_reason_say_so():
    from dampedra.reproduce import _row_verdict

    row = dict(defender="pure_pursuit", attacker="optimal", within_tolerance=False)
    assert _row_verdict(row).startswith("no: no explanation known")
    assert _row_verdict(dict(row, within_tolerance=True)) == "yes"


@pytest.mark.parametrize("args, text", [
    (["solve", "--case", "2", "--ua", "3"], "--ua: the defender's thrust bound u_D = 2 must be above"),
    (["solve"], "needs --case"),
    (["solve", "--case", "1", "--attacker", "0,0,0,0"], "give one of --case, --state or --attacker"),
    (["map", "--case", "2"], "nothing to write"),
    (["map", "--case", "2", "--extent", "1,0,0,1", "-o", "x.png"], "XMIN < XMAX"),
    (["map", "--attacker", "1,2", "--defender", "0,0,0,0", "-o", "x.png"], "4 comma-separated numbers"),
    (["map", "--case", "2", "--resolution", "0", "-o", "x.png"], "positive integer"),
    (["simulate", "--case", "1", "--dt", "-1"], "--dt: must be > 0"),
    (["solve", "--case", "2", "--mu", "nan"], "--mu: expected a finite number"),
])
def test_bad_values_exit_2_with_a_message(args, text, capsys):
    with pytest.raises(SystemExit) as e:
        main(args)
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert text in err and "Traceback" not in err


def test_reproduce_is_deterministic(reproduced, tmp_path):
    """A second run gives byte-identical table1.csv and table1.md, and the same report.md
    (no wall time in them); the report names the package version. The second run leaves
    out the animations (half of its time): its report is the first one's without the
    sections of the three GIFs, which come last."""
    from dampedra.reproduce import reproduce

    outs = [reproduced, tmp_path / "b"]
    reproduce(outs[1], resolution=64, progress=False, animations=False)
    for name in ("table1.csv", "table1.md"):
        assert (outs[0] / name).read_bytes() == (outs[1] / name).read_bytes(), name
    full, short = ((o / "report.md").read_text() for o in outs)
    assert full.startswith(short.rstrip("\n")), "the reports differ before the animations"
    rest = full[len(short.rstrip("\n")):]
    assert re.findall(r"^### (.+)$", rest, flags=re.M) == ["case1.gif", "case2.gif", "case3.gif"], rest
    assert f"dampedra {dampedra.__version__}" in full


def test_an_mrr_solution_says_why_it_is_not_certified_where_the_caveat_is_printed(capsys):
    """Beside ``mixed_index_pair`` of an MRR solution (the paper's case 2), the CLI, the
    solution's text and the explorer's panel say in one sentence that this is expected:
    the paper's argument for MRR solutions is one the package does not check."""
    from dampedra.solve import MRR_NOTE

    for case in (1, 2, 3):
        s = dampedra.Game.paper_case(case).solve()
        mrr = s.strategy == "MRR" and "mixed_index_pair" in s.caveats
        assert main(["solve", "--case", str(case)]) == 0
        lines = capsys.readouterr().out.splitlines()
        caveat = [line for line in lines if "- mixed_index_pair:" in line]
        noted = [line for line in lines if MRR_NOTE in line]
        assert noted == (caveat if mrr else []), (case, lines)
        assert (MRR_NOTE in str(s)) == mrr
        if case == 2:
            assert mrr, "the paper's case 2 is an MRR solution with a mixed index pair"
    assert MRR_NOTE.count(".") <= 1 and "case 2" in MRR_NOTE
    pytest.importorskip("bokeh")
    import html

    from dampedra.explore.app import solution_html

    assert html.escape(MRR_NOTE) in solution_html(dampedra.Game.paper_case(2).solve())
    assert html.escape(MRR_NOTE) not in solution_html(dampedra.Game.paper_case(1).solve())
