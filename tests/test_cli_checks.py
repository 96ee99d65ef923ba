"""The command line fails before it works: every bad argument, output path, missing
optional dependency and oversized job is refused within a second, before any work, with
exit status 2, one line on stderr naming the flag, no traceback and no file left behind."""

from __future__ import annotations

import csv
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import dampedra
from dampedra import _clicheck as chk
from dampedra.cli import main

#: Bound on the time from the call to the refusal (the checks come before any work; the
#: work refused here takes minutes or far more memory than there is).
CHECK_SECONDS = 1.0


def refuse(argv, flag, capsys, where):
    """Runs ``argv`` in-process; asserts exit 2, one stderr line naming ``flag``, no
    traceback, under CHECK_SECONDS, and nothing written under ``where``."""
    before = sorted(os.listdir(where))
    t0 = time.perf_counter()
    with pytest.raises(SystemExit) as e:
        main(argv)
    elapsed = time.perf_counter() - t0
    err = capsys.readouterr().err
    assert e.value.code == 2, err
    lines = err.splitlines()
    assert len(lines) == 1 and err.endswith("\n"), err
    assert lines[0].startswith("dampedra") and ": error: " in lines[0], err
    assert flag in lines[0], (flag, err)
    assert "Traceback" not in err
    assert elapsed < CHECK_SECONDS, f"{argv}: refused after {elapsed:.2f} s"
    assert sorted(os.listdir(where)) == before, "a file was left behind"
    return lines[0]


@pytest.fixture
def here(tmp_path, monkeypatch):
    """Work in an empty folder, so relative output paths land there."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


# ----------------------------------------------------------------------------- numbers


def test_ua_0_and_ud_0_give_different_messages_naming_their_flag(here, capsys):
    a = refuse(["solve", "--case", "1", "--ua", "0"], "--ua", capsys, here)
    d = refuse(["solve", "--case", "1", "--ud", "0"], "--ud", capsys, here)
    assert a != d and "--ud" not in a and "--ua" not in d
    refuse(["solve", "--case", "1", "--ua", "2.5"], "--ua", capsys, here)  # u_A >= u_D
    refuse(["solve", "--case", "1", "--ud", "0.5"], "--ud", capsys, here)


@pytest.mark.parametrize("argv, flag", [
    (["map", "--case", "1", "-o", "m.png", "--dpi", "0"], "--dpi"),
    (["map", "--case", "1", "-o", "m.png", "--dpi", "-3"], "--dpi"),
    (["map", "--case", "1", "-o", "m.png", "--isochrones", "-1"], "--isochrones"),
    (["map", "--case", "1", "-o", "m.png", "--isochrones", "0.5,nan"], "--isochrones"),
    (["map", "--case", "1", "-o", "m.png", "--resolution", "0"], "--resolution"),
    (["map", "--case", "1", "-o", "m.png", "--threads", "0"], "--threads"),
    (["simulate", "--case", "1", "--capture-radius", "-0.1"], "--capture-radius"),
    (["simulate", "--case", "1", "--target-radius", "-1"], "--target-radius"),
    (["simulate", "--case", "1", "--t-max", "0"], "--t-max"),
    (["simulate", "--case", "1", "--dt", "inf"], "--dt"),
    (["montecarlo", "--n", "1.5"], "--n"),
    (["montecarlo", "--n", "0"], "--n"),
    (["montecarlo", "--n", "1e-3"], "--n"),
    (["montecarlo", "--n", "10", "--seed", "-1"], "--seed"),
    (["montecarlo", "--n", "10", "--seed", "1.5"], "--seed"),
    (["montecarlo", "--n", "10", "--connect-timeout", "0"], "--connect-timeout"),
    (["montecarlo", "--n", "10", "--ud", "0"], "--ud"),
    (["exploit", "--case", "1", "--restarts", "-1"], "--restarts"),
    (["team", "--attackers", "a.csv", "--defenders", "d.csv", "--mu", "-1"], "--mu"),
], ids=lambda v: " ".join(v) if isinstance(v, list) else v)
def test_bad_numbers_name_their_flag(argv, flag, here, capsys):
    refuse(argv, flag, capsys, here)


def test_n_accepts_scientific_and_underscored_integers_only():
    assert chk.count("1e6") == chk.count("1_000_000") == chk.count("1000000") == 10**6
    assert chk.count("2.5e3") == 2500
    for bad in ("1.5", "1e-3", "nan", "inf", "-5", "0", "ten", "1e400"):
        with pytest.raises(Exception):
            chk.count(bad)
    assert chk.seed(str(2**60 + 1)) == 2**60 + 1


def test_n_written_1e3_runs_that_many_states(here, capsys):
    assert main(["montecarlo", "--n", "2e3", "--seed", "7", "-q", "--out", "mc.npz"]) == 0
    r = dampedra.load("mc.npz")
    assert len(r) == 2000 and r.seed == 7
    ref = dampedra.monte_carlo(2000, seed=7, progress=False)
    assert np.array_equal(r.value, ref.value, equal_nan=True)


# ----------------------------------------------------------------------------- paths


@pytest.mark.parametrize("argv, flag", [
    (["map", "--case", "1", "-o", "/nonexistent/m.png"], "-o"),
    (["map", "--case", "1", "--npz", "/nonexistent/m.npz"], "--npz"),
    (["map", "--case", "1", "-o", "m.foo"], "-o"),
    (["map", "--case", "1", "--npz", "m.png"], "--npz"),
    (["map", "--case", "1", "-o", "."], "-o"),
    (["simulate", "--case", "1", "-o", "/nonexistent/s.png"], "-o"),
    (["simulate", "--case", "1", "-o", "s.foo"], "-o"),
    (["simulate", "--case", "1", "--npz", "/nonexistent/s.npz"], "--npz"),
    (["simulate", "--case", "1", "--npz", "s.txt"], "--npz"),
    (["montecarlo", "--n", "1000", "--out", "/nonexistent/mc.npz"], "--out"),
    (["montecarlo", "--n", "1000", "--out", "mc.csv"], "--out"),
    (["solve", "--case", "1", "-o", "/nonexistent/s.json"], "-o"),
    (["solve", "--case", "1", "-o", "s.txt"], "-o"),
    (["solve", "--csv", "missing.csv"], "--csv"),
    (["solve", "--case", "1", "--state", "missing.json"], "--state"),
    (["team", "--attackers", "missing.csv", "--defenders", "d.csv"], "--attackers"),
], ids=lambda v: " ".join(v) if isinstance(v, list) else v)
def test_output_and_input_paths_are_checked_first(argv, flag, here, capsys):
    refuse(argv, flag, capsys, here)


@pytest.mark.skipif(not os.path.isdir("/proc") or sys.platform != "linux", reason="needs /proc")
def test_reproduce_into_proc_is_refused(here, capsys):
    refuse(["reproduce", "--out", "/proc/x"], "--out", capsys, here)
    refuse(["montecarlo", "--n", "10", "--figures", "/proc/x"], "--figures", capsys, here)


def test_reproduce_into_a_file_is_refused(here, capsys):
    (here / "afile").write_text("x")
    refuse(["reproduce", "--out", "afile"], "--out", capsys, here)


# ----------------------------------------------------------------------------- dependencies


@pytest.mark.parametrize("module, argv, flag", [
    ("matplotlib", ["reproduce", "--out", "out"], "matplotlib"),
    ("matplotlib", ["map", "--case", "1", "-o", "m.png"], "-o"),
    ("matplotlib", ["simulate", "--case", "1", "-o", "s.png"], "-o"),
    ("matplotlib", ["montecarlo", "--n", "10", "--figures", "figs"], "--figures"),
    ("distributed", ["montecarlo", "--n", "10", "--scheduler", "tcp://127.0.0.1:8786"], "--scheduler"),
    ("cma", ["exploit", "--case", "1"], "exploit"),
    ("scipy", ["team", "--attackers", "a.csv", "--defenders", "d.csv"], "team"),
])
def test_missing_optional_dependency_is_named_before_any_work(module, argv, flag, here, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, module, None)  # find_spec then reports it missing
    line = refuse(argv, flag, capsys, here)
    assert module in line and "pip install" in line


@pytest.mark.parametrize("address", ["notaurl", "ftp://host:1", "tcp://host", "host:99999", "tcp://:8786"])
def test_scheduler_address_is_checked(address, here, capsys):
    refuse(["montecarlo", "--n", "10", "--scheduler", address], "--scheduler", capsys, here)


def test_good_scheduler_addresses_pass():
    for a in ("tcp://127.0.0.1:8786", "127.0.0.1:8786", "tls://sched.example.org:8786", "tcp://[::1]:8786",
              "inproc://10.0.0.1/1234/1"):
        assert chk.scheduler_address(a) == a


# ----------------------------------------------------------------------------- resources


def test_resolution_60000_is_refused_by_the_memory_estimate(here, capsys, monkeypatch):
    # with a figure: 60000^2 cells x (3 + 80) bytes, far above any machine's memory
    line = refuse(["map", "--case", "1", "--resolution", "60000", "-o", "m.png"], "--resolution", capsys, here)
    assert "--force" in line and "GiB" in line
    # labels and masks alone: 60000^2 x 3 bytes = 10.06 GiB, against 4 GiB available
    monkeypatch.setattr(chk, "available_memory", lambda: 4 * 2**30)
    line = refuse(["map", "--case", "1", "--resolution", "60000", "--npz", "m.npz"], "--resolution", capsys, here)
    assert f"{60000 ** 2 * 3 / 2**30:.2f} GiB" in line and "4.00 GiB" in line
    refuse(["reproduce", "--out", "out", "--resolution", "20000"], "--resolution", capsys, here)
    refuse(["montecarlo", "--n", "1e9"], "--n", capsys, here)


def test_force_overrides_the_memory_estimate(here, capsys, monkeypatch):
    monkeypatch.setattr(chk, "available_memory", lambda: 1000)
    refuse(["map", "--case", "1", "--resolution", "32", "--npz", "m.npz", "-q"], "--resolution", capsys, here)
    assert main(["map", "--case", "1", "--resolution", "32", "--npz", "m.npz", "-q", "--force"]) == 0
    assert dampedra.load("m.npz").labels.shape == (32, 32)


def test_dt_larger_than_t_max_is_refused_and_coarse_dt_warned(here, capsys):
    refuse(["simulate", "--case", "1", "--dt", "30"], "--dt", capsys, here)
    refuse(["simulate", "--case", "1", "--dt", "1e-9"], "--dt", capsys, here)
    assert main(["simulate", "--case", "1", "--dt", "10", "--json"]) == 0
    out = capsys.readouterr()
    assert "warning" in out.err and "--dt 10" in out.err and len(out.err.splitlines()) == 1
    tf = dampedra.Game.paper_case(1).solve().terminal_time
    assert f"{tf:.4g}" in out.err
    assert json.loads(out.out)["steps"] <= 2
    assert main(["simulate", "--case", "1", "--dt", "0.01", "--json"]) == 0
    assert capsys.readouterr().err == ""


# ----------------------------------------------------------------------------- game state


def test_target_radius_is_separate_from_the_capture_radius(here, capsys):
    g = dampedra.Game.paper_case(1)
    wants = []
    for extra, kw in (([], dict(capture_radius=0.005)),
                      (["--capture-radius", "0"], dict(capture_radius=0.0)),
                      (["--capture-radius", "0", "--target-radius", "0.02"], dict(capture_radius=0.0,
                                                                                  target_radius=0.02)),
                      (["--capture-radius", "0.01", "--target-radius", "0"], dict(capture_radius=0.01,
                                                                                  target_radius=0.0))):
        assert main(["simulate", "--case", "1", "--defender-strategy", "pure_pursuit", "--dt", "0.01", "--json",
                     *extra]) == 0
        got = json.loads(capsys.readouterr().out)
        want = dampedra.simulate(g, "optimal", "pure_pursuit", dt=0.01, **kw)
        assert (got["ending"], got["end_time"], got["final_distance"]) == (want.ending, want.end_time,
                                                                            want.final_distance)
        # the API's default: the target radius equals the capture radius
        assert got["target_radius"] == kw.get("target_radius", kw["capture_radius"])
        wants.append(want)
    # a capture radius of 0 no longer makes the attacker hit the target point exactly
    assert wants[0].ending == "target_reached" and wants[2].ending == "target_reached"
    assert wants[2].final_distance <= 0.02 * (1 + 1e-9) and wants[0].final_distance <= 0.005 * (1 + 1e-9)


def test_state_file_in_both_layouts(here, capsys):
    assert main(["solve", "--case", "2", "--json"]) == 0
    sol = json.loads(capsys.readouterr().out)
    (here / "solution.json").write_text(json.dumps(sol))
    (here / "state.json").write_text(json.dumps(sol["game"]))
    g = dampedra.Game.paper_case(2)
    assert sol["game"] == {"attacker": {"position": list(g.attacker.position), "velocity": list(g.attacker.velocity),
                                        "max_accel": 1.0},
                           "defender": {"position": list(g.defender.position), "velocity": list(g.defender.velocity),
                                        "max_accel": 2.0},
                           "mu": 1.0, "target": [0.0, 0.0]}
    for path in ("solution.json", "state.json"):
        assert main(["solve", "--state", path, "--json"]) == 0
        assert json.loads(capsys.readouterr().out) == sol
    # the flags override the file's constants
    assert main(["solve", "--state", "state.json", "--mu", "0", "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    want = dampedra.Game(g.attacker, g.defender, 0.0).solve()
    assert got["value"] == want.value and got["game"]["mu"] == 0.0
    assert main(["simulate", "--state", "state.json", "--dt", "0.01", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["ending"] == dampedra.simulate(g, dt=0.01).ending


@pytest.mark.parametrize("content, words", [
    ("{not json", "not a JSON file"),
    (json.dumps({"attacker": {"position": [0, 0], "velocity": [0, 0], "max_accel": 1}}), "defender"),
    (json.dumps({"attacker": {"position": [0, 0], "velocity": [0, 0]},
                 "defender": {"position": [1, 0], "velocity": [0, 0], "max_accel": 2}}), "max_accel"),
    (json.dumps({"attacker": {"position": [0, 0], "velocity": [0, 0], "max_accel": 3},
                 "defender": {"position": [1, 0], "velocity": [0, 0], "max_accel": 2}}), "below"),
])
def test_bad_state_files_name_the_flag(content, words, here, capsys):
    (here / "bad.json").write_text(content)
    line = refuse(["solve", "--state", "bad.json"], "--state", capsys, here)
    assert words in line


def test_state_and_case_together_are_refused(here, capsys):
    (here / "s.json").write_text(json.dumps(dampedra.Game.paper_case(1).solve().to_dict()))
    refuse(["solve", "--case", "1", "--state", "s.json"], "--state", capsys, here)
    refuse(["solve", "--attacker", "0,0,0,0"], "--defender", capsys, here)


# ----------------------------------------------------------------------------- CSV batch


def _write_states(path, states, ids=True):
    cols = ["attacker_x", "attacker_y", "attacker_vx", "attacker_vy", "defender_x", "defender_y", "defender_vx",
            "defender_vy"]
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow((["id"] if ids else []) + cols)
        for i, row in enumerate(states):
            w.writerow(([f"s{i}"] if ids else []) + [repr(float(v)) for v in row])


def test_solve_csv_matches_one_solve_per_row(here, capsys):
    rng = np.random.default_rng(11)
    states = np.column_stack([rng.uniform(-2, 2, (25, 2)), rng.uniform(-1, 1, (25, 2)),
                              rng.uniform(-2, 2, (25, 2)), rng.uniform(-1, 1, (25, 2))])
    states[0] = [1.0, -0.1, 0.0, 0.0, 1.2, 0.1, -0.5, -1.0]  # the paper's case 1
    _write_states(here / "states.csv", states)
    assert main(["solve", "--csv", "states.csv", "-o", "solutions.csv", "--mu", "0.5", "--ua", "0.8"]) == 0
    with open(here / "solutions.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 25
    assert list(rows[0]) == ["id", "attacker_x", "attacker_y", "attacker_vx", "attacker_vy", "defender_x",
                             "defender_y", "defender_vx", "defender_vy", "winner", "strategy", "value", "terminal_x",
                             "terminal_y", "terminal_time", "certified", "caveats"]
    for i, (row, st) in enumerate(zip(rows, states)):
        g = dampedra.Game(dampedra.Player(st[0:2], st[2:4], 0.8), dampedra.Player(st[4:6], st[6:8], 2.0), 0.5)
        s = g.solve()
        assert row["id"] == f"s{i}"
        assert row["winner"] == s.winner and row["strategy"] == s.strategy
        assert float(row["value"]) == s.value and float(row["terminal_time"]) == s.terminal_time
        assert (float(row["terminal_x"]), float(row["terminal_y"])) == s.terminal_point
        assert row["certified"] == ("true" if s.certified else "false")
        assert row["caveats"] == ";".join(s.caveats)
    # without -o the table goes to standard output
    assert main(["solve", "--csv", "states.csv", "--mu", "0.5", "--ua", "0.8"]) == 0
    assert capsys.readouterr().out == (here / "solutions.csv").read_text()


@pytest.mark.parametrize("text, words", [
    ("attacker_x,attacker_y\n1,2\n", "lacks the column"),
    ("attacker_x,attacker_y,attacker_vx,attacker_vy,defender_x,defender_y,defender_vx,defender_vy\n", "no state"),
    ("attacker_x,attacker_y,attacker_vx,attacker_vy,defender_x,defender_y,defender_vx,defender_vy\n"
     "1,0,0,0,2,0,0,0\n1,0,zero,0,2,0,0,0\n", "line 3, column attacker_vx"),
    ("attacker_x,attacker_y,attacker_vx,attacker_vy,defender_x,defender_y,defender_vx,defender_vy\n"
     "1,0,0,0,2,0,nan,0\n", "line 2, column defender_vx"),
])
def test_bad_csv_is_refused_naming_the_line(text, words, here, capsys):
    (here / "s.csv").write_text(text)
    line = refuse(["solve", "--csv", "s.csv", "-o", "out.csv"], "--csv", capsys, here)
    assert words in line


def test_csv_with_a_game_state_flag_is_refused(here, capsys):
    _write_states(here / "s.csv", np.zeros((1, 8)) + [1, 0, 0, 0, 2, 0, 0, 0])
    refuse(["solve", "--csv", "s.csv", "--case", "1"], "--csv", capsys, here)


# ----------------------------------------------------------------------------- debug


def test_unexpected_errors_are_one_line_unless_debug(here, capsys, monkeypatch):
    def boom(cls, case):
        raise RuntimeError("something unexpected\nsecond line")

    monkeypatch.setattr(dampedra.Game, "paper_case", classmethod(boom))
    line = refuse(["demo"], "RuntimeError", capsys, here)
    assert "something unexpected; second line" in line and "--debug" in line
    with pytest.raises(RuntimeError):
        main(["demo", "--debug"])
    with pytest.raises(RuntimeError):
        main(["--debug", "demo"])


def test_argparse_errors_are_one_line(here, capsys):
    refuse(["map", "--case", "7", "-o", "m.png"], "--case", capsys, here)
    refuse(["solve", "--case", "1", "--no-such-flag"], "--no-such-flag", capsys, here)
    refuse(["simulate", "--case", "1", "--attacker-strategy", "fast"], "--attacker-strategy", capsys, here)


# ----------------------------------------------------------------------------- self-describing outputs


def test_cli_outputs_are_self_describing(here, capsys):
    g = dampedra.Game.paper_case(2)
    assert main(["simulate", "--case", "2", "--dt", "0.01", "--target-radius", "0.002", "--npz", "s.npz"]) == 0
    r = dampedra.load("s.npz")
    want = dampedra.simulate(g, dt=0.01, target_radius=0.002)
    assert np.array_equal(r.attacker_positions, want.attacker_positions) and r.ending == want.ending
    assert (r.game, r.dt, r.capture_radius, r.target_radius, r.t_max) == (g, 0.01, 0.005, 0.002, 20.0)
    assert main(["solve", "--case", "2", "-o", "s2.npz"]) == 0
    assert main(["solve", "--case", "2", "-o", "s2.json"]) == 0
    assert dampedra.load("s2.npz").to_dict() == g.solve().to_dict() == json.loads((here / "s2.json").read_text())
    assert main(["map", "--state", "s2.json", "--resolution", "24", "--npz", "m.npz", "-q"]) == 0
    m = dampedra.load("m.npz")
    assert m.game == g and np.array_equal(m.labels, g.region_map(resolution=24, progress=False).labels)
    assert main(["montecarlo", "--n", "1_500", "--seed", str(2**60 + 1), "-q", "--out", "mc.npz"]) == 0
    assert dampedra.load("mc.npz").seed == 2**60 + 1


# ----------------------------------------------------------------------------- flags named, paths first


@pytest.mark.skipif(not os.path.isdir("/proc") or sys.platform != "linux", reason="needs /proc")
def test_animate_path_is_checked_before_the_simulation(here, capsys):
    # refused within CHECK_SECONDS: the simulation and its animation would take far longer
    refuse(["simulate", "--case", "1", "--animate", "/proc/x.gif"], "--animate", capsys, here)
    refuse(["simulate", "--case", "1", "--animate", "nodir/x.gif"], "--animate", capsys, here)
    refuse(["simulate", "--case", "1", "--animate", "x.png"], "--animate", capsys, here)
    os.mkdir("adir.gif")
    refuse(["simulate", "--case", "1", "--animate", "adir.gif"], "--animate", capsys, here)


@pytest.mark.parametrize("flag", ["--box", "--attacker-box", "--defender-box", "--velocity-box"])
def test_reversed_boxes_name_their_flag(flag, here, capsys):
    line = refuse(["montecarlo", "--n", "10", flag, "2,-2,2,-2"], flag, capsys, here)
    assert "minimum" in line
    refuse(["montecarlo", "--n", "10", flag, "-1,1,3,-3"], flag, capsys, here)
    assert main(["montecarlo", "--n", "10", flag, "-1,1,0,0", "-q"]) == 0  # a flat box is a box


@pytest.mark.parametrize("argv, flag", [
    (["solve", "--attacker", "1e200,0,0,0", "--defender", "1,1,0,0"], "--attacker"),
    (["solve", "--attacker", "0,0,0,-1e200", "--defender", "1,1,0,0"], "--attacker"),
    (["solve", "--attacker", "0,0,0,0", "--defender", "1e200,1,0,0"], "--defender"),
    (["solve", "--attacker", "0,0,0,0", "--defender", "1,1,nan,0"], "--defender"),
    (["solve", "--case", "1", "--target", "-1e200,0"], "--target"),
    (["solve", "--case", "1", "--ua", "1e-200"], "--ua"),
    (["map", "--case", "1", "--npz", "m.npz", "--extent", "-1e200,1,-1,1"], "--extent"),
    (["montecarlo", "--n", "10", "--box", "-1e200,1,-1,1"], "--box"),
], ids=lambda v: " ".join(v) if isinstance(v, list) else v)
def test_out_of_range_coordinates_name_their_flag(argv, flag, here, capsys):
    refuse(argv, flag, capsys, here)


# ----------------------------------------------------------------------------- directories


def test_missing_directories_are_created_only_inside_the_current_one(here, tmp_path_factory, capsys):
    elsewhere = tmp_path_factory.mktemp("elsewhere")
    outside = elsewhere / "a" / "b"
    refuse(["reproduce", "--out", str(outside)], "--out", capsys, here)
    line = refuse(["montecarlo", "--n", "10", "--figures", str(outside)], "--figures", capsys, here)
    assert "mkdir -p" in line
    refuse(["montecarlo", "--n", "10", "--figures", "../" + elsewhere.name + "/new"], "--figures", capsys, here)
    assert os.listdir(elsewhere) == []
    # a link inside the current directory that leads out of it is outside too
    os.symlink(elsewhere, "link")
    refuse(["montecarlo", "--n", "10", "--figures", "link/new"], "--figures", capsys, here)
    assert os.listdir(elsewhere) == []
    # an existing directory elsewhere is used; a missing one here is created with its parents
    assert main(["montecarlo", "--n", "20", "-q", "--figures", str(elsewhere)]) == 0
    assert sorted(os.listdir(elsewhere)) == ["value_histogram.png", "win_map.png"]
    assert main(["montecarlo", "--n", "20", "-q", "--figures", "figs/mc"]) == 0
    assert sorted(os.listdir(here / "figs" / "mc")) == ["value_histogram.png", "win_map.png"]


def test_readme_and_help_say_which_directories_are_created():
    from dampedra.cli import build_parser

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    assert "inside the current directory" in readme and "the directory must exist and be" not in readme
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for cmd, flag in (("reproduce", "--out"), ("montecarlo", "--figures")):
        action = next(a for a in sub.choices[cmd]._actions if flag in a.option_strings)
        assert "inside the current directory" in action.help, (cmd, flag)


# ----------------------------------------------------------------------------- long maps


def test_a_map_that_would_take_long_is_warned_about_before_the_work(here):
    import re
    import subprocess

    p = subprocess.Popen([sys.executable, "-m", "dampedra", "map", "--case", "1", "--resolution", "60000", "--npz",
                          "m.npz", "-q"], stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=here)
    try:
        line = p.stderr.readline()
    finally:
        p.kill()
        p.communicate()
    assert line.startswith("dampedra map: warning: --resolution: 60000 x 60000 cells take about "), line
    m = re.search(r"about ([\d.]+) (s|min|h) here \(at ([\d.e+-]+) Mcells/s", line)
    assert m, line
    seconds = float(m.group(1)) * {"s": 1, "min": 60, "h": 3600}[m.group(2)]
    # the estimate is the cells over the rate it measured (both rounded in the message)
    assert seconds == pytest.approx(60000 ** 2 / (float(m.group(3)) * 1e6), rel=0.1)
    assert not (here / "m.npz").exists()


def test_maps_that_finish_soon_get_no_warning(here, capsys):
    assert main(["map", "--case", "1", "--resolution", "256", "--npz", "m.npz", "-q"]) == 0
    assert capsys.readouterr().err == ""


def test_the_warning_threshold_is_a_time(here, capsys, monkeypatch):
    from dampedra import cli

    monkeypatch.setattr(cli, "WARN_MIN_CELLS", 0)
    monkeypatch.setattr(cli, "WARN_SECONDS", 1e-6)
    assert main(["map", "--case", "1", "--resolution", "64", "--npz", "m.npz", "-q"]) == 0
    err = capsys.readouterr().err
    assert "warning: --resolution: 64 x 64 cells take about" in err and len(err.splitlines()) == 1


# ----------------------------------------------------------------------------- same point


def test_players_at_the_same_point_are_refused_everywhere(here, capsys):
    from dampedra import OutOfRangeError

    a, d = dampedra.Player((0.5, 0.5), (0.0, 0.0), 1.0), dampedra.Player((0.5, 0.5), (1.0, 0.0), 2.0)
    with pytest.raises(OutOfRangeError, match="same point") as e:
        dampedra.Game(a, d, 1.0)
    assert e.value.argument == "defender"
    dampedra.Game(a, dampedra.Player((0.5, 0.5 + 1e-9), (1.0, 0.0), 2.0), 1.0)  # near is a game
    states = np.array([[0.0, 0.0, 0, 0, 1.0, 0.0, 0, 0], [0.2, 0.3, 0, 0, 0.2, 0.3, 1, 0]])
    with pytest.raises(OutOfRangeError, match="row 1"):
        dampedra.solve_batch(states, 1.0, 2.0, 1.0)
    for cmd in ("solve", "simulate", "map"):
        extra = ["--npz", "m.npz"] if cmd == "map" else []
        line = refuse([cmd, "--attacker", "0.5,0.5,0,0", "--defender", "0.5,0.5,1,0"] + extra, "--defender", capsys,
                      here)
        assert "same point" in line
    with open("s.csv", "w") as f:
        f.write("attacker_x,attacker_y,attacker_vx,attacker_vy,defender_x,defender_y,defender_vx,defender_vy\n"
                "0,0,0,0,1,0,0,0\n0.2,0.3,0,0,0.2,0.3,1,0\n")
    before = sorted(os.listdir(here))
    with pytest.raises(SystemExit):
        main(["solve", "--csv", "s.csv"])
    err = capsys.readouterr().err
    assert "--csv" in err and "line 3" in err and "same point" in err
    assert sorted(os.listdir(here)) == before
    # a team with a defender on an attacker; Monte Carlo boxes that are one common point
    with open("a.csv", "w") as f:
        f.write("x,y,vx,vy,max_accel\n1,0,0,0,1\n0.5,0.5,0,0,1\n")
    with open("d.csv", "w") as f:
        f.write("x,y,vx,vy,max_accel\n0.5,0.5,0,0,2\n")
    line = refuse(["team", "--attackers", "a.csv", "--defenders", "d.csv"], "--defenders", capsys, here)
    assert "attacker 1" in line and "same point" in line
    refuse(["montecarlo", "--n", "10", "--box", "0.5,0.5,0.5,0.5"], "--box", capsys, here)
    refuse(["montecarlo", "--n", "10", "--box", "0.5,0.5,0.5,0.5", "--defender-box", "0.5,0.5,0.5,0.5"],
           "--defender-box", capsys, here)
    assert main(["montecarlo", "--n", "10", "-q", "--attacker-box", "0.5,0.5,0.5,0.5"]) == 0  # the defender varies


# ----------------------------------------------------------------------------- no command


def test_no_command_prints_the_help_on_stderr_with_status_2(capsys):
    assert main([]) == 2
    out = capsys.readouterr()
    assert out.out == "" and "usage: dampedra" in out.err and "reproduce" in out.err
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    out = capsys.readouterr()
    assert e.value.code == 0 and "usage: dampedra" in out.out and out.err == ""
