"""Results describe themselves: save / dampedra.load and to_dict / from_dict round trips
(bitwise for arrays, exact for the seed), files from older and newer formats, short
reprs, table export, and one name per concept."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import dampedra
from dampedra import persist


def bits(a):
    """Arrays compared bit for bit (NaN payloads and signed zeros included)."""
    a = np.ascontiguousarray(a)
    return a.view(np.uint64) if a.dtype == np.float64 else a


def same_arrays(a, b):
    return a.dtype == b.dtype and a.shape == b.shape and np.array_equal(bits(a), bits(b))


@pytest.fixture(scope="module")
def game2():
    return dampedra.Game.paper_case(2)


@pytest.fixture(scope="module")
def sim(game2):
    return dampedra.simulate(game2, "optimal", "pure_pursuit", dt=0.01, capture_radius=0.004, target_radius=0.003,
                             t_max=5.0)


@pytest.fixture(scope="module")
def rmap(game2):
    return game2.region_map((-1.0, 0.5, -0.75, 1.0), (48, 40), progress=False)


@pytest.fixture(scope="module")
def mc():
    return dampedra.monte_carlo(3000, dampedra.DiskSampler(attacker_max_speed=0.5), 0.75, 1.5, 0.25, (0.1, -0.2),
                                seed=2**60 + 1, progress=False)


SIM_ARRAYS = ("times", "attacker_positions", "attacker_velocities", "defender_positions", "defender_velocities",
              "attacker_controls", "defender_controls")
MC_ARRAYS = ("states", "outcome", "strategy", "value", "terminal_point", "terminal_time", "caveats")


def assert_same_sim(a, b):
    for k in SIM_ARRAYS:
        assert same_arrays(getattr(a, k), getattr(b, k)), k
    for k in ("ending", "final_distance", "end_time", "game", "attacker_strategy", "defender_strategy", "dt",
              "capture_radius", "target_radius", "t_max"):
        assert getattr(a, k) == getattr(b, k), k


def assert_same_map(a, b):
    for k in ("labels", "in_mrr_attacker", "in_mrr_defender"):
        x, y = getattr(a, k), getattr(b, k)
        assert (x is None and y is None) or same_arrays(x, y), k
    assert a.extent == b.extent and a.game == b.game


def assert_same_mc(a, b):
    for k in MC_ARRAYS:
        assert same_arrays(getattr(a, k), getattr(b, k)), k
    for k in ("attacker_max_accel", "defender_max_accel", "damping", "seed", "elapsed", "sampler", "include_r_iii"):
        assert getattr(a, k) == getattr(b, k), k
    assert tuple(a.target) == tuple(b.target)
    assert type(a.seed) is int


# ----------------------------------------------------------------------------- round trips


@pytest.mark.parametrize("case, kw", [(1, {}), (2, {}), (2, dict(include_r_iii=False)), (3, {}), (1, dict(safe=True))])
def test_solution_round_trips(case, kw, tmp_path):
    s = dampedra.Game.paper_case(case).solve(**kw)
    d = s.to_dict()
    back = dampedra.Solution.from_dict(json.loads(json.dumps(d)))
    assert back.to_dict() == d and back.game == s.game
    assert back.include_r_iii == s.include_r_iii and back.safe == s.safe
    s.save(tmp_path / "s.npz")
    loaded = dampedra.load(tmp_path / "s.npz")
    assert isinstance(loaded, dampedra.Solution) and loaded.to_dict() == d and str(loaded) == str(s)
    # every float bitwise
    for k in ("value", "terminal_time", "attacker_thrust", "defender_thrust"):
        assert np.float64(getattr(loaded, k)).tobytes() == np.float64(getattr(s, k)).tobytes()


def test_solution_from_dict_reads_the_former_keys():
    d = dampedra.Game.paper_case(2).solve().to_dict()
    old = dict(d)
    old["outcome"] = f"{old.pop('winner')}_wins"
    old["attacker_accel"], old["defender_accel"] = old.pop("attacker_thrust"), old.pop("defender_thrust")
    assert dampedra.Solution.from_dict(old).to_dict() == d
    with pytest.raises(ValueError, match="value"):
        dampedra.Solution.from_dict({k: v for k, v in d.items() if k != "value"})


def test_simulation_round_trips(sim, tmp_path):
    assert sim.steps > 10 and sim.ending in ("capture", "target_reached", "timeout")
    sim.save(tmp_path / "sim.npz")
    loaded = dampedra.load(tmp_path / "sim.npz")
    assert isinstance(loaded, dampedra.SimulationResult)
    assert_same_sim(loaded, sim)
    assert_same_sim(dampedra.SimulationResult.from_dict(json.loads(json.dumps(sim.to_dict()))), sim)
    assert (loaded.dt, loaded.capture_radius, loaded.target_radius, loaded.t_max) == (0.01, 0.004, 0.003, 5.0)
    assert (loaded.attacker_strategy, loaded.defender_strategy) == ("optimal", "pure_pursuit")


def test_simulation_with_a_callable_strategy_records_its_name(game2):
    def straight_up(state):
        return state.attacker_max_accel, (0.0, 1.0)

    r = dampedra.simulate(game2, straight_up, "pure_pursuit", dt=0.02, t_max=0.5)
    assert r.attacker_strategy == "callable:straight_up"


def test_region_map_round_trips(rmap, game2, tmp_path):
    rmap.save(tmp_path / "m.npz")
    for loaded in (dampedra.load(tmp_path / "m.npz"), dampedra.load_region_map(tmp_path / "m.npz")):
        assert isinstance(loaded, dampedra.RegionMap)
        assert_same_map(loaded, rmap)
    assert_same_map(dampedra.RegionMap.from_dict(json.loads(json.dumps(rmap.to_dict()))), rmap)
    bare = game2.region_map((-1, 1, -1, 1), 16, masks=False, progress=False)
    bare.save(tmp_path / "bare.npz")
    assert_same_map(dampedra.load(tmp_path / "bare.npz"), bare)


def test_region_map_files_without_a_header_still_load(rmap, tmp_path):
    g = rmap.game
    np.savez_compressed(tmp_path / "old.npz", labels=rmap.labels, extent=np.array(rmap.extent),
                        attacker=np.array([*g.attacker.position, *g.attacker.velocity, g.attacker.max_accel]),
                        defender=np.array([*g.defender.position, *g.defender.velocity, g.defender.max_accel]),
                        damping=np.array(g.damping), target=np.array(g.target),
                        in_mrr_attacker=rmap.in_mrr_attacker, in_mrr_defender=rmap.in_mrr_defender)
    assert_same_map(dampedra.load_region_map(tmp_path / "old.npz"), rmap)
    assert_same_map(dampedra.load(tmp_path / "old.npz"), rmap)


def test_monte_carlo_round_trips_with_the_exact_seed(mc, tmp_path):
    assert mc.seed == 2**60 + 1 and float(mc.seed) != mc.seed  # a float64 would change it
    mc.save(tmp_path / "mc.npz")
    loaded = dampedra.load(tmp_path / "mc.npz")
    assert isinstance(loaded, dampedra.MonteCarloResult)
    assert_same_mc(loaded, mc)
    assert loaded.sampler == dampedra.DiskSampler(attacker_max_speed=0.5)
    with np.load(tmp_path / "mc.npz") as z:
        head = json.loads(str(z["header"][()]))
    assert head["seed"] == str(2**60 + 1)
    assert_same_mc(dampedra.MonteCarloResult.from_dict(json.loads(json.dumps(mc.to_dict()))), mc)
    # the same seed draws the same states again
    again = dampedra.monte_carlo(3000, loaded.sampler, loaded.attacker_max_accel, loaded.defender_max_accel,
                                 loaded.damping, loaded.target, seed=loaded.seed, progress=False)
    assert same_arrays(again.states, mc.states) and same_arrays(again.value, mc.value)


def test_monte_carlo_box_sampler_round_trips(tmp_path):
    s = dampedra.BoxSampler(attacker_position=((-1, 1), (0, 2)), defender_velocity=((0, 0.5), (-0.5, 0)))
    r = dampedra.monte_carlo(500, s, seed=3, progress=False)
    r.save(tmp_path / "b.npz")
    assert dampedra.load(tmp_path / "b.npz").sampler == s


def test_monte_carlo_files_with_the_former_settings_array_load(mc, tmp_path):
    np.savez_compressed(tmp_path / "old.npz", states=mc.states, outcome=mc.outcome, strategy=mc.strategy,
                        value=mc.value, terminal_point=mc.terminal_point, terminal_time=mc.terminal_time,
                        caveats=mc.caveats, settings=np.array([0.75, 1.5, 0.25, 0.1, -0.2, 5.0]))
    r = dampedra.load(tmp_path / "old.npz")
    assert same_arrays(r.value, mc.value) and r.seed == 5 and (r.attacker_max_accel, r.damping) == (0.75, 0.25)


def test_a_newer_format_version_is_refused_naming_both(sim, tmp_path):
    path = tmp_path / "new.npz"
    head = json.loads(json.dumps(sim._header()))
    head.update(format=persist.FORMAT, format_version=persist.FORMAT_VERSION + 98, kind="SimulationResult",
                dampedra_version="9.9.9")
    np.savez_compressed(path, header=np.array(json.dumps(head)), **{k: getattr(sim, k) for k in SIM_ARRAYS})
    with pytest.raises(ValueError) as e:
        dampedra.load(path)
    msg = str(e.value)
    assert f"version {persist.FORMAT_VERSION + 98}" in msg and f"up to {persist.FORMAT_VERSION}" in msg
    assert "9.9.9" in msg


def test_not_a_result_file(tmp_path):
    np.savez(tmp_path / "other.npz", x=np.arange(3))
    with pytest.raises(ValueError, match="not a dampedra result"):
        dampedra.load(tmp_path / "other.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(ValueError, match="not a dampedra result"):
        dampedra.load(tmp_path / "text.npz")
    with pytest.raises(FileNotFoundError):
        dampedra.load(tmp_path / "missing.npz")
    with pytest.raises(ValueError, match=".npz"):
        dampedra.Game.paper_case(1).solve().save(tmp_path / "s.json")


def test_a_fresh_process_reproduces_the_summaries(sim, rmap, mc, tmp_path):
    """Files opened by dampedra.load alone, without the objects that wrote them."""
    sol = dampedra.Game.paper_case(3).solve()
    items = {"sol": sol, "sim": sim, "map": rmap, "mc": mc}
    want = []
    for name, obj in items.items():
        obj.save(tmp_path / f"{name}.npz")
        text = str(obj) if name == "sol" else obj.summary()
        want.append(repr(obj) + "\n" + text)
    code = ("import sys, dampedra\n"
            "for name in ('sol', 'sim', 'map', 'mc'):\n"
            "    r = dampedra.load(sys.argv[1] + '/' + name + '.npz')\n"
            "    text = str(r) if name == 'sol' else r.summary()\n"
            "    print(repr(r) + '\\n' + text)\n"
            "    print('<<end>>')\n")
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, timeout=120,
                         check=True).stdout
    got = [part.strip("\n") for part in out.split("<<end>>")[:-1]]
    assert got == want


# ----------------------------------------------------------------------------- reprs


def test_reprs_are_short_and_carry_the_key_numbers(sim, rmap, mc):
    sol = dampedra.Game.paper_case(2).solve()
    for obj in (sol, sim, rmap, mc, dampedra.solve_batch(mc.states[:50], 0.75, 1.5, 0.25, (0.1, -0.2))):
        assert len(repr(obj)) < 400, repr(obj)
    assert f"value={sol.value:.6g}" in repr(sol) and "winner='defender'" in repr(sol)
    assert f"steps={sim.steps}" in repr(sim) and repr(sim.ending) in repr(sim)
    assert "48 x 40 cells" in repr(rmap)
    assert "3,000 states" in repr(mc) and str(2**60 + 1) in repr(mc)
    rate = float(np.mean(mc.outcome == 1))
    assert f"{rate:.4f}" in repr(mc)


# ----------------------------------------------------------------------------- tables


def test_simulation_dataframe_has_one_row_per_time(sim):
    pd = pytest.importorskip("pandas")
    df = sim.to_dataframe()
    assert isinstance(df, pd.DataFrame) and len(df) == len(sim.times)
    assert list(df.columns) == ["t", "attacker_x", "attacker_y", "attacker_vx", "attacker_vy", "defender_x",
                                "defender_y", "defender_vx", "defender_vy", "attacker_ux", "attacker_uy",
                                "defender_ux", "defender_uy", "separation", "attacker_to_target"]
    assert same_arrays(df["t"].to_numpy(), sim.times)
    assert same_arrays(df["defender_vy"].to_numpy(), sim.defender_velocities[:, 1])
    assert same_arrays(df["attacker_ux"].to_numpy()[:-1], sim.attacker_controls[:, 0])
    assert np.isnan(df["attacker_ux"].iloc[-1]) and np.isnan(df["defender_uy"].iloc[-1])
    i = len(df) // 2
    xa, xd = sim.attacker_positions[i], sim.defender_positions[i]
    assert df["separation"].iloc[i] == pytest.approx(np.linalg.norm(xa - xd), rel=1e-15)
    assert df["attacker_to_target"].iloc[-1] == pytest.approx(sim.final_distance, rel=1e-15)


def test_monte_carlo_and_batch_dataframes_have_one_row_per_state(mc):
    pytest.importorskip("pandas")
    df = mc.to_dataframe()
    assert len(df) == len(mc)
    assert list(df.columns[:8]) == ["attacker_x", "attacker_y", "attacker_vx", "attacker_vy", "defender_x",
                                    "defender_y", "defender_vx", "defender_vy"]
    assert same_arrays(df["defender_vx"].to_numpy(), mc.states[:, 6])
    for i in (0, 1, 2, 100, 2999):
        g = dampedra.Game(dampedra.Player(mc.states[i, 0:2], mc.states[i, 2:4], 0.75),
                          dampedra.Player(mc.states[i, 4:6], mc.states[i, 6:8], 1.5), 0.25, (0.1, -0.2))
        s = g.solve()
        row = df.iloc[i]
        assert (row["winner"], row["strategy"], row["value"], row["terminal_time"]) == (
            s.winner, s.strategy, s.value, s.terminal_time)
        assert (row["terminal_x"], row["terminal_y"]) == s.terminal_point
        assert bool(row["certified"]) == s.certified and row["caveats"] == ";".join(s.caveats)
    b = dampedra.solve_batch(mc.states[:20], 0.75, 1.5, 0.25, (0.1, -0.2)).to_dataframe()
    assert list(b.columns) == ["winner", "strategy", "value", "terminal_x", "terminal_y", "terminal_time",
                               "certified", "caveats"]
    assert len(b) == 20 and list(b["value"]) == list(df["value"][:20])


def test_dataframe_without_pandas_says_how_to_install(sim, mc, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)
    for obj in (sim, mc):
        with pytest.raises(ImportError, match="pip install"):
            obj.to_dataframe()


# ----------------------------------------------------------------------------- names


def test_one_name_per_concept_and_old_solution_files_still_load(sim, mc):
    """The package was never released, so its former names are gone (one name each:
    ``winner``, ``*_thrust`` for the thrust played, ``*_max_accel`` for the bounds,
    ``ending``), while a solution saved with the former keys still loads."""
    sol = dampedra.Game.paper_case(2).solve()
    assert sol.winner == "defender" and sol.attacker_thrust < 1.0 and sol.defender_thrust == 2.0
    gone = [(sol, "outcome"), (sol, "attacker_accel"), (sol, "defender_accel"), (sim, "outcome"),
            (mc, "attacker_accel"), (mc, "defender_accel")]
    for obj, name in gone:
        assert not hasattr(obj, name), (type(obj).__name__, name)
    seen = []

    def strategy(state):
        seen.append((hasattr(state, "attacker_accel"), hasattr(state, "defender_accel"), state.attacker_max_accel))
        return state.attacker_max_accel, 0.0

    dampedra.simulate(dampedra.Game.paper_case(1), strategy, "pure_pursuit", dt=0.05, t_max=0.1)
    assert seen and all(s == (False, False, 1.0) for s in seen)
    old = sol.to_dict()
    old["outcome"] = f"{old.pop('winner')}_wins"
    old["attacker_accel"], old["defender_accel"] = old.pop("attacker_thrust"), old.pop("defender_thrust")
    back = dampedra.Solution.from_dict(old)
    assert (back.winner, back.attacker_thrust, back.defender_thrust) == (sol.winner, sol.attacker_thrust,
                                                                         sol.defender_thrust)


def test_value_types_have_a_short_repr_and_a_text_summary():
    """Reaching times, MRR boundaries, L, solutions and team simulations: a one-line
    repr of at most 200 characters (no array dump) and ``summary()`` as text that
    states the numbers the object holds."""
    g = dampedra.Game.paper_case(2)
    rt = dampedra.reaching_times(g.defender, g.damping, np.array([[0.0, 0.0], [-0.3, 0.0], [0.1, 0.1]]))
    b = dampedra.mrr_boundary(g.defender, g.damping, 50)
    lc = g.l_curve(40)
    sol = g.solve()
    ts = dampedra.simulate_team(dampedra.TeamGame([g.attacker], [g.defender], g.damping, g.target), t_max=0.3)
    for obj in (rt, b, lc, sol, ts):
        r = repr(obj)
        assert "\n" not in r and len(r) <= 200 and "array(" not in r, r
        s = obj.summary()
        assert isinstance(s, str) and s, type(obj).__name__
    assert f"{int(np.count_nonzero(rt.count == 3))} inside the MRR" in rt.summary()
    assert f"{b.times_ii[-1]:.6g}" in b.summary() and f"{dampedra.barrier_time(g.defender, g.damping):.6g}" in b.summary()
    assert f"{lc.t_star:.6g}" in lc.summary()
    assert "not certified: mixed_index_pair" in sol.summary() and f"{sol.value:.6g}" in sol.summary()
    assert "certified: the paper's theory vouches" in dampedra.Game.paper_case(1).solve().summary()
    assert ts.summary().splitlines()[1].startswith("attacker 0: ")


def _canonical(obj):
    """A result as the JSON text of its dict (arrays with dtype and shape): equal texts
    are equal results, float for float (JSON writes each float's round-trip repr)."""
    return json.dumps(obj.to_dict(), allow_nan=True, sort_keys=True)


def test_every_result_kind_round_trips_through_its_dict_and_its_file(sim, rmap, mc, tmp_path):
    """One result protocol: every registered kind (:func:`dampedra.persist.kinds`) has
    ``to_dict``/``from_dict``, ``save`` and :func:`dampedra.load`, and both come back
    bitwise (the arrays of the file compared bit for bit); a kind registered without an
    instance here fails the test."""
    from dampedra.env import evaluate

    g = dampedra.Game.paper_case(1)
    tg = dampedra.TeamGame([g.attacker, dampedra.Player((0.4, 1.1), (0.0, 0.2), 1.0)], [g.defender], g.damping,
                           g.target)
    br = dampedra.best_response(g, "attacker", "optimal", evaluations=30, restarts=1, progress=False)
    ev = evaluate(lambda obs: (0.0, 0.0), n_states=4, judge=False)
    objs = [
        dampedra.reaching_times(g.defender, g.damping, np.array([[0.0, 0.0], [-0.3, 0.0], [0.1, 0.1]])),
        dampedra.mrr_boundary(g.defender, g.damping, 20), g.l_curve(20), g.solve(), g.isaacs_residual(),
        g.guarantees(), sim, rmap,
        mc, dampedra.monte_carlo(300, seed=1, progress=False, summary_only=True), mc.stats(),
        dampedra.solve_batch(mc.states[:20], 1.0, 2.0, 1.0), dampedra.isaacs_residual_batch(mc.states[:3], 1.0, 2.0, 1.0),
        tg.pairwise(), tg.assign(), dampedra.simulate_team(tg, t_max=0.3), tg,
        dampedra.simulate_team(tg, t_max=0.3).fates[0],
        dampedra.monte_carlo_teams(40, 2, 2, progress=False),
        dampedra.monte_carlo_teams(40, 2, 2, progress=False, summary_only=True),
        br.plan, br, dampedra.Exploitability(br, br, 0.0, 0.0), ev,
    ]
    for k, obj in enumerate(objs):
        name = type(obj).__name__
        text = _canonical(obj)
        assert _canonical(type(obj).from_dict(json.loads(text))) == text, name
        path = tmp_path / f"{k}.npz"
        if hasattr(obj, "save"):
            obj.save(path)
            back = dampedra.load(path)
            assert type(back) is type(obj) and _canonical(back) == text, name
            for field, arr in np.load(path).items():
                if isinstance(getattr(back, field, None), np.ndarray):
                    assert same_arrays(getattr(back, field), arr), (name, field)
        if hasattr(obj, "save"):  # a result (a TeamGame only nests inside them)
            r = repr(obj)
            assert "\n" not in r and len(r) <= 200 and "array(" not in r, (name, r)
            assert isinstance(obj.summary(), str) and obj.summary(), name
    covered = {type(o).__name__ for o in objs if hasattr(o, "save")}
    assert set(persist.kinds()) <= covered, set(persist.kinds()) - covered


def test_result_files_refuse_what_they_cannot_hold_and_load_every_kind_anywhere(tmp_path):
    """A field that cannot be stored is a TypeError naming it, raised before any file is
    written; a header with a kind that is not a name, or fields that are not a dict, is a
    ValueError that says so; an Evaluation (the env extra's result) loads in a process
    that imported only ``dampedra``."""
    import dataclasses

    lc = dampedra.Game.paper_case(1).l_curve(10)
    for bad, what in ((lambda: 0, "function"), (np.complex128(1j), "complex128")):
        path = tmp_path / "bad.npz"
        with pytest.raises(TypeError, match=f"LCurve.t_star: cannot store a .*{what}"):
            dataclasses.replace(lc, t_star=bad).save(path)
        assert not path.exists()
    for head, match in (({"kind": ["LCurve"]}, "unknown result kind"), ({"kind": "LCurve", "fields": "abc"},
                                                                         "needs a dict of fields")):
        path = tmp_path / "head.npz"
        np.savez(path, header=np.array(json.dumps(dict(head, format=persist.FORMAT, format_version=1))))
        with pytest.raises(ValueError, match=match):
            dampedra.load(path)
    pytest.importorskip("gymnasium")
    from dampedra.env import evaluate

    evaluate(lambda obs: (0.0, 0.0), n_states=2, judge=False).save(tmp_path / "ev.npz")
    out = subprocess.run([sys.executable, "-c", "import sys, dampedra; print(type(dampedra.load(sys.argv[1])).__name__, "
                          "'Evaluation' in dampedra.persist.kinds())", str(tmp_path / "ev.npz")],
                         capture_output=True, text=True, timeout=120, check=True).stdout
    assert out.split() == ["Evaluation", "True"]


def test_a_file_of_a_kind_that_only_nests_is_refused(tmp_path):
    """TeamGame is registered to nest inside a team simulation, not to be a file of its
    own: a file written with that kind by hand is refused, naming the kinds a file holds."""
    g = dampedra.Game.paper_case(1)
    tg = dampedra.TeamGame([g.attacker], [g.defender], 1.0)
    assert "TeamGame" not in persist.kinds()
    p = tmp_path / "team_game.npz"
    with pytest.raises(ValueError, match="kind must be one of"):
        persist.write(p, "TeamGame", {"fields": tg.to_dict()}, {})
    head = {"format": persist.FORMAT, "format_version": 1, "kind": "TeamGame", "fields": tg.to_dict()}
    np.savez_compressed(p, header=np.array(json.dumps(head)))  # as a hand-written file would be
    with pytest.raises(ValueError, match="unknown result kind 'TeamGame'"):
        dampedra.load(p)


def test_nested_results_of_the_wrong_kind_are_refused_naming_the_entry():
    """A hand-edited dict whose nested entries are not the kinds the fields hold fails in
    from_dict, naming the entry (not later, at first use)."""
    from dampedra.judge import BestResponse
    from dampedra.teams import TeamSimulationResult

    g = dampedra.Game.paper_case(1)
    r = dampedra.simulate_team(dampedra.TeamGame([g.attacker], [g.defender], 1.0), dt=0.05)
    d = r.to_dict()
    assert TeamSimulationResult.from_dict(d).fates == r.fates
    for key, wrong, match in (("team_game", {"__tuple__": [1, 2]}, "'team_game' must hold a stored TeamGame"),
                              ("fates", {"__tuple__": [1]}, "'fates' must hold a stored AttackerFate"),
                              ("fates", [r.fates[0].to_dict()], "'fates' must be a tuple")):
        with pytest.raises(ValueError, match=match):
            TeamSimulationResult.from_dict({**d, key: wrong})
    br = dampedra.best_response(g, "attacker", "optimal", evaluations=20, seed=0)
    bd = br.to_dict()
    with pytest.raises(ValueError, match="'simulation' must hold a stored SimulationResult"):
        BestResponse.from_dict({**bd, "simulation": bd["plan"]})
