"""The attacker's safe value (docs/theory: The safe value) and the best-response judge (docs/theory: The best-response judge)."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest

import dampedra
from dampedra.judge import Plan, best_response, exploitability, exploitability_many
from dampedra.simulate import GameState, strategy

from conftest import game_of
from reference import centre_np as centre
from reference import state


def _box_states(seed, n):
    rng = np.random.default_rng(seed)
    mus = (0.0, 0.3, 1.0, 3.0)
    return [state(rng.uniform(-2, 2, 2), rng.uniform(-1.5, 1.5, 2), 1.0, rng.uniform(-2, 2, 2),
                  rng.uniform(-1.5, 1.5, 2), 2.0, mus[i % 4], target=rng.uniform(-1, 1, 2)) for i in range(n)]


def _path_clear(st, sol, n=4000):
    """Smallest clearance (distance minus the defender's reach) along the attacker's
    Normal path of ``sol`` on (0, 0.999 t_f], by dense sampling: positive means no
    defender strategy can be at the attacker's position then (the defender's reachable
    set at tau is its isochrone disk, Lemma 1)."""
    mu, tf = st["mu"], sol.terminal_time
    tau = tf * np.linspace(1e-3, 0.999, n)
    e = np.exp(-mu * tau)
    p1 = tau if mu == 0 else (1 - e) / mu
    p2 = tau * tau / 2 if mu == 0 else (tau - p1) / mu
    u = np.array(sol.attacker_heading) * sol.attacker_thrust
    xa = st["xa"] + st["va"] * p1[:, None] + u * p2[:, None]
    cd = centre(st["xd"], st["vd"], mu, tau)
    return float(np.min(np.hypot(*(xa - cd).T) - st["ud"] * p2))


def test_safe_value_is_never_below_the_value_and_is_safe():
    """300 random states: ``solve(safe=True).value >= solve().value``, equal where the
    terminal point is in the closure of R_I (ADR, not on R_II); every safe terminal point
    is reached along a path that never enters the defender's reachable disk (dense
    sampling, independent of the certified check; at the infimum it may touch it)."""
    equal = larger = 0
    for st in _box_states(41, 300):
        g = game_of(st)
        s, safe = g.solve(), g.solve(safe=True)
        assert safe.safe and not s.safe
        assert safe.value >= s.value - 1e-12, (s, safe)
        if s.winner == "defender" and s.strategy == "ADR" and not s.in_r_ii:
            assert safe.value == s.value
            equal += 1
        elif safe.value > s.value:
            larger += 1
        if safe.winner == "defender" and safe.terminal_time > 0:
            # the safe value is an infimum: its path may touch the disk (clearance 0, to
            # the rounding of the reported heading), never enter it
            assert _path_clear(st, safe) > -1e-7, (st, safe)
        if safe.winner == "attacker":
            assert safe.strategy in ("target", "MRR")
    assert equal > 100 and larger > 0, (equal, larger)


def test_case_3_safe_value_is_larger():
    """Case 3's terminal point is on R_II (the defender may capture earlier): the safe
    value is strictly larger than 4.314913 and its path is clear of the defender's disk."""
    g = dampedra.Game.paper_case(3)
    s, safe = g.solve(), g.solve(safe=True)
    assert s.in_r_ii and abs(s.value - 4.314913) < 1e-6
    assert safe.value > 4.314913 + 1e-3 and not safe.in_r_ii
    st = state((0.0, -5.0), (0.0, 0.0), 1.0, (-0.5, -4.9), (2.0, 0.0), 2.0, 1.0)
    assert _path_clear(st, safe, n=20000) > -1e-7  # it touches the disk at most (an infimum)
    assert _path_clear(st, s) < -1e-3  # the unrestricted path enters the disk


def _mp_clearance(g, thrust_vector, tau):
    """|x_A(tau) - c_D(tau)| - r_D(tau) for the attacker's constant thrust vector, in
    mpmath at 30 digits (mu > 0): an independent check of the core's kinematics."""
    import mpmath as mp

    mp.mp.dps = 30
    mu, tau = mp.mpf(g.damping), mp.mpf(tau)
    p1 = (1 - mp.exp(-mu * tau)) / mu
    p2 = (tau - p1) / mu
    A, D = g.attacker, g.defender
    x = [A.position[k] + A.velocity[k] * p1 + mp.mpf(thrust_vector[k]) * p2 for k in range(2)]
    c = [D.position[k] + D.velocity[k] * p1 for k in range(2)]
    return mp.sqrt((x[0] - c[0]) ** 2 + (x[1] - c[1]) ** 2) - D.max_accel * p2, x, c


def _safe_window(dt):
    """The last part of the closed-loop safe attacker's path exempt from its clearance
    (the simulation module's docstring: max(5 dt, 0.05))."""
    return max(5 * dt, 0.05)


def _replayed_safe_value(s):
    """The plain safe value's control, re-solved in Python every step (no clearance)."""
    g = dampedra.Game(dampedra.Player(s.attacker_position, s.attacker_velocity, s.attacker_max_accel),
                      dampedra.Player(s.defender_position, s.defender_velocity, s.defender_max_accel), s.damping,
                      target=s.target)
    so = g.solve(safe=True)
    return so.attacker_thrust, tuple(so.attacker_heading)


def test_safe_value_is_an_infimum_and_the_safe_strategy_keeps_a_clearance():
    """Case 3: the safe value's path touches the defender's disk long before arrival
    (clearance 0 to 1e-7 at an interior time tau*, computed in mpmath), so a defender
    heading at full thrust for the touching point captures an attacker that re-solves
    ``solve(safe=True)`` every step at tau*, even with a capture radius of 1e-6. The
    ``"safe"`` strategy keeps a clearance of two capture radii: the same defender does
    not capture it before the last window of its planned path."""
    import mpmath as mp

    g = dampedra.Game.paper_case(3)
    safe = g.solve(safe=True)
    u = np.array(safe.attacker_heading) * safe.attacker_thrust
    # the clearance has two shallow minima 1e-3 apart near tau = 0.29: a dense scan first
    taus = np.linspace(0.01, 0.99, 3000) * safe.terminal_time
    k = int(np.argmin([float(_mp_clearance(g, u, t)[0]) for t in taus]))
    tau = mp.findroot(lambda t: mp.diff(lambda x: _mp_clearance(g, u, x)[0], t), taus[k])
    gap, x, c = _mp_clearance(g, u, tau)
    assert abs(gap) < 1e-7 and 0.1 < tau < safe.terminal_time - 0.5, (gap, tau, safe.terminal_time)
    heading = (float(x[0] - c[0]), float(x[1] - c[1]))

    def touch(s):
        return g.defender.max_accel, heading

    for radius in (0.005, 1e-6):
        kw = dict(dt=0.01, capture_radius=radius, t_max=2 * safe.terminal_time)
        plain = dampedra.simulate(g, attacker=_replayed_safe_value, defender=touch, **kw)
        assert plain.ending == "capture" and abs(plain.end_time - float(tau)) < 0.02, plain
        r = dampedra.simulate(g, attacker="safe", defender=touch, **kw)
        assert r.ending != "capture" or r.end_time > safe.terminal_time - _safe_window(0.01), r


def _check_not_captured_early(g, br):
    """The judge's check of the safe attacker: a capture by the defender's best response
    comes only in the last window of the attacker's planned path (the time to go of the
    plan re-solved at the capture step), and the final distance is at most the value the
    strategy planned at t = 0 (plus what the attacker travels in that window)."""
    sim, dt = br.simulation, br.settings["dt"]
    planned = float(np.hypot(*(sim.terminal_points[0] - np.array(g.target))))
    assert planned >= g.solve(safe=True).value - 1e-9  # the clearance costs, never gains
    if sim.ending == "capture":
        arrival = sim.times[-2] + sim.terminal_times[-1]
        assert sim.end_time >= arrival - _safe_window(dt) - dt, (sim.end_time, arrival)
    window = _safe_window(dt) + dt
    assert br.best <= planned + g.attacker.max_accel * window * (window + 2 * np.hypot(*g.attacker.velocity)), (
        br.best, planned)


@pytest.mark.parametrize("case", [2, 3])
def test_defender_best_response_does_not_capture_the_safe_attacker_early(case):
    """Cases 2 and 3 (where, without the clearance, the defender's best response captured
    the safe attacker at t = 0.27 and 0.28, long before its terminal time, and ended
    0.30 and 4.97 from the target against safe values 0.224 and 4.336)."""
    g = dampedra.Game.paper_case(case)
    br = best_response(g, "defender", "safe", evaluations=80, restarts=1, progress=False)
    _check_not_captured_early(g, br)


@pytest.mark.slow
@pytest.mark.parametrize("case", [2, 3])
@pytest.mark.parametrize("radius", [0.005, 1e-6])
def test_defender_best_response_does_not_capture_the_safe_attacker_early_default_budget(case, radius):
    g = dampedra.Game.paper_case(case)
    br = best_response(g, "defender", "safe", capture_radius=radius, progress=False)
    _check_not_captured_early(g, br)


# random 15 of the judge's study (benches/bench_exploitability.py, seed 7): a defender
# can hold the re-planning "safe" attacker off its safe terminal point
HELD_OFF = dampedra.Game(
    dampedra.Player((-1.2499866625761338, 0.2682232735415826), (-1.3830424769008638, 0.27116360350455526), 1.0),
    dampedra.Player((-1.3359553878111319, 0.7114948342692378), (-1.4367739366683268, -0.5682894088404153), 2.0),
    1.0, target=(0.8766825737292279, 0.07679275975448929))


def _distance_at_first_arrival(g, sim):
    """The attacker's distance to the target at the arrival its t = 0 plan planned."""
    k = int(np.searchsorted(sim.times, sim.terminal_times[0]))
    assert k < len(sim.times), "the play ended before the planned arrival"
    return float(np.hypot(*(sim.attacker_positions[k] - np.asarray(g.target))))


def test_safe_path_reaches_its_safe_value_whatever_the_defender_does():
    """The safe value's guarantee belongs to the open-loop path. Against the defender's
    best response, ``"safe_path"`` (held until its planned arrival) is at its safe
    terminal point when it planned to be (within a step's travel of the safe value),
    while ``"safe"``, re-planned every step, is pushed off it (measured at 200
    evaluations, dt = 0.01: 2.604 against 2.666, safe value 2.598; at 2,000: 2.604
    against 2.691; at 120 the search does not yet push it off). The final distances are both
    larger: the best response declines the capture and the attacker's momentum carries
    it away from the target after its terminal point."""
    g = HELD_OFF
    safe = g.solve(safe=True)
    dt = 0.01
    br = best_response(g, "defender", "safe_path", own="optimal", evaluations=200, restarts=1, dt=dt,
                       progress=False)
    sim = br.simulation  # the planned arrival is read from the attacker's own solve (the defender's is a plan)
    speed = np.hypot(*sim.attacker_velocities.T).max()
    held = _distance_at_first_arrival(g, sim)
    assert abs(held - safe.value) <= speed * dt + 0.01, (held, safe.value)
    # the committed control is held until the planned arrival
    k = int(np.searchsorted(sim.times, sim.terminal_times[0] - 1e-12))
    assert np.array_equal(sim.attacker_controls[:k], np.repeat(sim.attacker_controls[:1], k, axis=0))
    replanned = best_response(g, "defender", "safe", own="optimal", evaluations=200, restarts=1, dt=dt,
                              progress=False)
    pushed = _distance_at_first_arrival(g, replanned.simulation)
    assert pushed > held + 0.03, (pushed, held)


def test_safe_path_callable_commits_like_the_core():
    """The Python callable of ``"safe_path"`` holds its control as the core's loop does
    (against a Python callable defender, which the core's loop calls every step), past the
    first planned arrival (1.95 in case 3) where both solve again; one callable object
    holds through repeated calls in one state and starts over in a new game."""
    g = dampedra.Game.paper_case(3)
    kw = dict(dt=0.01, capture_radius=0.005, t_max=2.5)
    core = dampedra.simulate(g, attacker="safe_path", defender="optimal", **kw)
    opt = strategy("optimal", "defender")
    python = dampedra.simulate(g, attacker="safe_path", defender=lambda s: opt(s), **kw)
    np.testing.assert_array_equal(core.attacker_controls, python.attacker_controls)
    assert len(np.unique(core.attacker_controls, axis=0)) > 1  # a second solve, at the arrival (captured at 1.97)
    sp = strategy("safe_path", "attacker", dt=0.01, capture_radius=0.005)
    first = GameState(0.0, g.attacker.position, g.attacker.velocity, g.defender.position, g.defender.velocity,
                      1.0, 2.0, 1.0, g.target)
    u0 = sp(first)
    assert sp(first) == u0  # the same state again: held
    moved = dataclasses.replace(first, t=0.5, defender_position=(9.0, 9.0))
    assert sp(moved) == u0  # later, before the arrival: held whatever the state
    other = dampedra.Game.paper_case(2)
    second = GameState(0.0, other.attacker.position, other.attacker.velocity, other.defender.position,
                       other.defender.velocity, 1.0, 2.0, 1.0, other.target)
    assert sp(second) == strategy("safe_path", "attacker", dt=0.01, capture_radius=0.005)(second) != u0


def test_safe_strategy_in_simulate():
    g = dampedra.Game.paper_case(3)
    r = dampedra.simulate(g, attacker="safe", defender="optimal", dt=0.01)
    assert r.ending in ("capture", "target_reached")
    with pytest.raises(ValueError, match="attacker"):
        dampedra.simulate(g, attacker="optimal", defender="safe")


# --------------------------------------------------------------------------------------
# the judge
# --------------------------------------------------------------------------------------


def _distance(sim):
    return 0.0 if sim.ending == "target_reached" else sim.final_distance


def test_best_response_replays_exactly():
    """The plan replays exactly at both steps of the judge (dt and dt / refine), the
    baselines are the plain simulations at both, and the gain is the smaller gain."""
    g = dampedra.Game.paper_case(1)
    br = best_response(g, "attacker", "optimal", evaluations=80, restarts=1, searches=2, progress=False)
    kw = {k: br.settings[k] for k in ("dt", "capture_radius", "target_radius", "t_max")}
    assert br.settings["refine"] == 4 and br.settings["searches"] == 2
    r = dampedra.simulate(g, attacker=br.plan, defender="optimal", **kw)
    assert _distance(r) == br.best
    fine = dict(kw, dt=kw["dt"] / 4)
    assert _distance(dampedra.simulate(g, attacker=br.plan, defender="optimal", **fine)) == br.best_fine
    assert _distance(dampedra.simulate(g, "optimal", "optimal", **fine)) == br.baseline_fine
    assert _distance(dampedra.simulate(g, "optimal", "optimal", **kw)) == br.baseline
    want = max(0.0, min(br.baseline - br.best, br.baseline_fine - br.best_fine))
    assert br.gain == (want if want > 1e-9 * (1 + max(br.baseline, br.baseline_fine)) else 0.0)
    assert br.gain >= 0.0 and br.evaluations <= 80
    assert len(br.searches) <= 2 and max(br.searches) == br.gain and br.spread == max(br.searches) - min(br.searches)
    assert isinstance(br.plan, Plan) and br.plan.segments == 24
    assert "BestResponse(" in repr(br) and len(repr(br)) < 300
    assert "gain" in br.summary() and "\n" not in br.summary()


def _wrapped(name, role):
    """A plain callable that plays the named strategy: not recognised as the name, so
    every play against it calls it from the core's loop, one plan at a time."""
    f = strategy(name, role)
    return lambda s: f(s)


@pytest.mark.parametrize("role", ["attacker", "defender"])
def test_best_response_against_a_callable_opponent_is_the_named_one(role):
    """A plain callable that reproduces the optimal opponent is judged as the name is
    (its plays stepped one at a time in Python, the name's in parallel in the core): the
    same baselines, the same search (CMA-ES ranks the same losses) and so the same plan
    and gain within 1e-9 (the plan's headings turned into vectors by Python's and by the
    core's sine and cosine; measured: bitwise). The pure-pursuit attacker's response
    gains from it; a plan as the opponent works as well."""
    g = dampedra.Game.paper_case(1)
    other = "defender" if role == "attacker" else "attacker"
    kw = dict(own="pure_pursuit", evaluations=60, restarts=0, segments=6, dt=0.02, searches=1, progress=False)
    named = best_response(g, role, "optimal", **kw)
    played = best_response(g, role, _wrapped("optimal", other), **kw)
    for k in ("baseline", "baseline_fine", "best", "best_fine", "gain"):
        assert abs(getattr(played, k) - getattr(named, k)) <= 1e-9, (k, getattr(played, k), getattr(named, k))
    np.testing.assert_allclose(played.plan.thrust, named.plan.thrust, rtol=0, atol=1e-9)
    np.testing.assert_allclose(played.plan.heading, named.plan.heading, rtol=0, atol=1e-9)
    assert played.evaluations == named.evaluations
    if role == "attacker":
        assert named.gain > 0.01, named  # pure pursuit is exploitable (Table 1: 0.86 against 0.79)
    # an open-loop plan as the opponent: every play runs in the core, one at a time
    vs_plan = best_response(g, other, named.plan, own="optimal", evaluations=20, restarts=0, segments=4, dt=0.02,
                            searches=1, progress=False)
    assert vs_plan.baseline == _distance(dampedra.simulate(g, **{role: named.plan, other: "optimal"}, dt=0.02,
                                                           t_max=vs_plan.settings["t_max"]))


def test_pure_pursuit_attacker_is_exploitable_by_its_best_response():
    """Table 1 row 2: the attacker's pure pursuit against the optimal defender ends at
    0.853; its best response (started from its own pure-pursuit controls) gains at least
    0.05 (constant headings alone reach the optimal pair's 0.785; measured: 0.065 at 150
    evaluations, the same at 200)."""
    g = dampedra.Game.paper_case(1)
    br = best_response(g, "attacker", "optimal", own="pure_pursuit", evaluations=150, restarts=0, dt=0.0025,
                       progress=False)
    assert abs(br.baseline - 0.853) < 0.01
    assert br.gain >= 0.05, br


def test_gains_are_zero_where_nobody_can_change_the_outcome():
    """The attacker starts next to the target, the defender far away: the attacker
    reaches the target whatever anyone does, so both gains are exactly 0."""
    A = dampedra.Player((0.05, 0.0), (0.0, 0.0), 1.0)
    D = dampedra.Player((8.0, 8.0), (0.0, 0.0), 2.0)
    ex = exploitability(dampedra.Game(A, D, 1.0), evaluations=40, restarts=1, progress=False)
    assert ex.attacker.gain == 0.0 and ex.defender.gain == 0.0 and ex.nash_gap == 0.0
    assert ex.attacker.baseline == 0.0 and ex.discretisation == 0.0
    # nothing beats reaching the target: the attacker's search stops at its own play
    # (judged at both steps: 1 + refine plays at dt), the defender's uses its budget
    assert ex.attacker.evaluations == 1 + 4 and ex.defender.evaluations > 5


def test_bad_arguments():
    g = dampedra.Game.paper_case(1)
    for kw, match in ((dict(role="both"), "role"), (dict(role="attacker", segments=0), "segments"),
                      (dict(role="attacker", evaluations=2.5), "evaluations"),
                      (dict(role="attacker", restarts=-1), "restarts"), (dict(role="attacker", seed=-3), "seed"),
                      (dict(role="attacker", refine=0), "refine"), (dict(role="attacker", refine=2.0), "refine"),
                      (dict(role="attacker", searches=0), "searches"),
                      (dict(role="attacker", opponent="safe"), "opponent"),
                      (dict(role="attacker", own="robust"), "own"),
                      (dict(role="attacker", opponent="fastest"), "opponent")):
        with pytest.raises(ValueError, match=match):
            best_response(g, progress=False, **kw)
    for kw, match in ((dict(opponent=3), "opponent"), (dict(own=None), "own"), (dict(transfer=3), "transfer"),
                      (dict(transfer=[Plan(np.ones(2), np.zeros(2), 1.0), "optimal"]), r"transfer\[1\]")):
        with pytest.raises(TypeError, match=match):
            best_response(g, "attacker", progress=False, **kw)
    with pytest.raises(TypeError, match="game"):
        best_response("case 1", "attacker")


def test_missing_cma_says_how_to_install(monkeypatch):
    import builtins

    real = builtins.__import__

    def fake(name, *a, **k):
        if name == "cma":
            raise ImportError("no cma")
        return real(name, *a, **k)

    monkeypatch.setattr(builtins, "__import__", fake)
    with pytest.raises(ImportError, match=r"dampedra\[analysis\]"):
        best_response(dampedra.Game.paper_case(1), "attacker", progress=False)


def _resolved_values(sim):
    S = np.concatenate([sim.attacker_positions, sim.attacker_velocities, sim.defender_positions,
                        sim.defender_velocities], axis=1)
    g = sim.game
    return dampedra.solve_batch(S, g.attacker.max_accel, g.defender.max_accel, g.damping, g.target)


@pytest.mark.slow  # the judge at its default budget: minutes of CPU
def test_case_1_pilot_the_attacker_exploits_a_jump_of_t_star():
    """The pilot finding: in case 1 the attacker's best response against the re-solving
    optimal defender gains at the default budget given to one search, at dt and at dt/4
    (the default: measured 0.033 for seed 0; two searches of half the budget each
    found 0, 0.027 and 0.034 for seeds 0-2); replaying its plan at dt = 0.001, a step the judge never
    saw, keeps at least half of the gain (not a step-size artefact); along the play the
    re-solved value drops in one step where the first internal tangency jumps ahead,
    and the certificate flagged near_t_star_jump just before."""
    g = dampedra.Game.paper_case(1)
    br = best_response(g, "attacker", "optimal", progress=False)
    assert br.gain >= 0.01, br
    kw = br.settings
    assert _gain_at(g, br.plan, "optimal", 0.001, kw["t_max"]) >= 0.5 * br.gain
    b = _resolved_values(br.simulation)
    dv = np.diff(b.value)
    k = int(np.argmin(dv))
    assert dv[k] < -0.05, dv[k]
    sim = br.simulation
    ts = [dampedra.Game(dampedra.Player(sim.attacker_positions[i], sim.attacker_velocities[i], 1.0),
                        dampedra.Player(sim.defender_positions[i], sim.defender_velocities[i], 2.0),
                        1.0).first_internal_tangency() for i in (k, k + 1)]
    assert ts[1] > ts[0] + 0.2, ts  # T* ahead jumps
    assert "near_t_star_jump" in dampedra.caveat_names(b.caveats[k])


@pytest.mark.slow  # the judge at its default budget: minutes of CPU
def test_robust_defender_holds_where_the_paper_defender_is_exploited():
    """Against the robust defender the same best response gains at most 0.02 in case 1
    (the paper's defender: at least 0.03, above), and the optimal attacker against it
    ends within 0.01 of the optimal pair."""
    g = dampedra.Game.paper_case(1)
    br = best_response(g, "attacker", "robust", progress=False)
    assert br.gain <= 0.02, br
    pair = dampedra.simulate(g, attacker="optimal", defender="robust")
    ref = dampedra.simulate(g, attacker="optimal", defender="optimal")
    assert pair.ending == "capture" and abs(pair.final_distance - ref.final_distance) < 0.01
    with pytest.raises(ValueError, match="defender"):
        dampedra.simulate(g, attacker="robust")


# A certified state of the judge's study (u_A = 1, u_D = 2, mu = 1, target at the
# origin; V = 0.1778) where a judge that searched at dt = 0.01 and replayed its plan at
# dt/4 wrote a real exploit of the robust defender off: its plan gained 0.049 at
# dt = 0.01 and nothing at dt/4, while a search at dt = 0.0025 finds plans that gain at
# every step (ending 0.1451 against robust's 0.1764, 0.1464 at dt = 0.0005).
WRITTEN_OFF = dampedra.Game(
    dampedra.Player((-0.2815294358959082, 0.08553981229896612), (0.17319075720837485, -0.8110227535869812), 1.0),
    dampedra.Player((-0.7352452339554567, -0.9315852478531927), (1.3197244480966854, 0.7413142495524689), 2.0), 1.0)
# Two attacker plans of 8 segments over the judge's horizon there (1.5 T*), stored as
# found: the dt = 0.01 judge's best response (seed 0, 2,000 evaluations), which exploits
# that step, and a best response searched at dt = 0.0025 (1,200 evaluations, seed 3).
WRITTEN_OFF_HORIZON = 1.1801820346757317
STEP_EXPLOIT = Plan(
    np.array([0.9999988330499452, 0.99721119489841, 0.9712972861898486, 0.9972000497726201, 0.9976118072726543,
              0.27182693641471767, 0.0005458439590449814, 0.6411550814737162]),
    np.array([1.6738913135202682, 1.380098619555884, 1.1534702632254663, 1.0956966612845211, 1.169847766627521,
              6.683909093951129, 5.645384718989196, 1.1597771732740534]), WRITTEN_OFF_HORIZON)
REAL_EXPLOIT = Plan(
    np.array([0.9911069416133628, 0.9896814556382748, 0.9850749044138679, 0.9849695238490676, 0.9969327934887002,
              0.5731053613800613, 0.38085101520321263, 0.9969733291574158]),
    np.array([1.8365613780903665, 1.109416900320262, 1.117453700632069, 1.1269195217913934, 1.0636814610628478,
              0.7224204783079105, 0.7260671716285263, -0.5913709757046585]), WRITTEN_OFF_HORIZON)


def _gain_at(g, plan, opponent, dt, t_max):
    """The attacker's gain of ``plan`` over the optimal attacker against ``opponent`` at ``dt``."""
    base = _distance(dampedra.simulate(g, "optimal", opponent, dt=dt, t_max=t_max))
    return base - _distance(dampedra.simulate(g, plan, opponent, dt=dt, t_max=t_max))


def test_a_step_exploit_gains_nothing_and_a_real_exploit_counts():
    """The judge's objective is the worse of the plays at dt and dt/4: of the two stored
    plans tried as ``transfer`` against ``"robust"``, the one that only exploits
    dt = 0.01 gains nothing (judged at dt alone, ``refine=1``, it gains more than the
    other), the real exploit keeps its gain, and that gain holds at dt = 0.001 (a step
    the judge never saw). No search is run (the budget covers the baselines' and the
    transfers' plays only)."""
    g = WRITTEN_OFF
    kw = dict(evaluations=15, restarts=0, searches=1, progress=False, transfer=[STEP_EXPLOIT, REAL_EXPLOIT])
    br = best_response(g, "attacker", "robust", **kw)
    assert br.evaluations == 15  # own play and two transfers, at dt and dt/4
    step, real = br.transfers
    assert step == 0.0, br.transfers
    assert real >= 0.01 and br.gain == real, (br.transfers, br)
    assert np.array_equal(br.plan.heading[::3], REAL_EXPLOIT.heading)  # resampled to 24 segments
    t_max = br.settings["t_max"]
    assert _gain_at(g, br.plan, "robust", 0.001, t_max) >= 0.01
    old = best_response(g, "attacker", "robust", **dict(kw, evaluations=3), refine=1)
    assert old.transfers[0] > old.transfers[1] >= 0.01, old.transfers  # at dt alone the step exploit looks better
    assert _gain_at(g, STEP_EXPLOIT, "robust", 0.0025, t_max) <= 0.0


def test_transfer_takes_best_responses_of_the_same_role():
    g = dampedra.Game.paper_case(1)
    br = best_response(g, "defender", "optimal", evaluations=5, restarts=0, searches=1, segments=4, progress=False)
    with pytest.raises(ValueError, match="transfer"):
        best_response(g, "attacker", "robust", transfer=br, progress=False)
    again = best_response(g, "defender", "pure_pursuit", evaluations=10, restarts=0, searches=1, segments=4,
                          transfer=[br], progress=False)
    assert len(again.transfers) == 1 and again.transfers[0] >= 0.0


@pytest.mark.slow
def test_the_judge_finds_the_exploit_a_single_step_judge_wrote_off():
    """From scratch at the default budget in two searches the judge reports a gain
    against ``"robust"`` in the state above (measured: 0.030 for seed 0, holding at
    0.028 at dt = 0.001; 0.018 to 0.035 for seeds 0-3), and the plan's gain holds at
    dt = 0.001. (One search of the whole budget found 0.041 for seed 0, a plan that
    exploits dt/4 in turn: 0.2001 from the target at dt = 0.001.)"""
    g = WRITTEN_OFF
    br = best_response(g, "attacker", "robust", searches=2, progress=False)
    assert br.gain >= 0.01, br
    assert _gain_at(g, br.plan, "robust", 0.001, br.settings["t_max"]) >= 0.01


def test_exploitability_many_in_processes():
    games = [dampedra.Game.paper_case(1), dampedra.Game(dampedra.Player((0.05, 0.0), (0, 0), 1.0),
                                                        dampedra.Player((8.0, 8.0), (0, 0), 2.0), 1.0)]
    out = dampedra.exploitability_many(games, processes=2, evaluations=40, restarts=0, progress=False)
    assert len(out) == 2 and out[1].nash_gap == 0.0
    one = exploitability(games[0], evaluations=40, restarts=0, progress=False)
    assert out[0].attacker.best == one.attacker.best and out[0].defender.best == one.defender.best


MANY_SCRIPT = r"""
import dampedra as d
from dampedra.judge import exploitability_many
games = [d.Game.paper_case(1)] * 6
print("ready", flush=True)
exploitability_many(games, processes=2, evaluations=4000, progress=False)
print("finished", flush=True)
"""


@pytest.mark.skipif(os.name == "nt", reason="POSIX signals")
def test_exploitability_many_stops_on_ctrl_c():
    """Ctrl-C in the parent stops the worker pool at once, not after the running states."""
    from interrupting import interrupt_after

    # the workers are started and inside their first states (each takes far longer)
    elapsed, out, err = interrupt_after(MANY_SCRIPT, 4.0)
    assert "finished" not in out
    assert "KeyboardInterrupt" in err
    # one state takes tens of seconds; stopping the pool takes well under that even on a
    # loaded machine
    assert elapsed < 8.0, f"took {elapsed:.2f} s to stop"


def test_exploitability_many_checks_processes():
    with pytest.raises(ValueError, match="processes"):
        exploitability_many([dampedra.Game.paper_case(1)], processes=0, evaluations=10)


def _check_study_targets(rows):
    """The targets of the judge's study (benches/bench_exploitability.py) on its rows."""
    q = lambda v, p: float(np.quantile(v, p))  # noqa: E731
    opt = [r["att_vs_optimal"]["gain_dt4"] for r in rows]
    rob = [r["att_vs_robust"]["gain_dt4"] for r in rows]
    reached_opt = sum(r["att_vs_optimal"]["reached"] for r in rows)
    reached_rob = sum(r["att_vs_robust"]["reached"] for r in rows)
    assert reached_rob <= reached_opt / 4, (reached_rob, reached_opt)
    assert q(rob, 0.5) < q(opt, 0.5) and q(rob, 0.9) < q(opt, 0.9), (q(rob, 0.5), q(opt, 0.5), q(rob, 0.9), q(opt, 0.9))
    case_1 = next(r for r in rows if r["name"] == "case 1")
    assert case_1["att_vs_robust"]["gain"] <= 0.02, case_1
    # neither safe attacker is captured before the last window of its planned path, and
    # the committed one arrives where it planned
    assert not any(r["def_vs_safe"]["early_capture"] or r["def_vs_safe_path"]["early_capture"] for r in rows)
    off = [r["def_vs_safe_path"]["at_arrival"][0] - r["def_vs_safe_path"]["at_arrival"][1] for r in rows]
    assert max(off) <= 0.01, max(off)
    pair = [r["seconds"] / 2 for r in rows]
    assert np.median(pair) <= 10.0, np.median(pair)


@pytest.mark.slow
def test_the_judges_study_meets_its_targets():
    """The full study: the three cases and 100 random defender-win states at the default
    budget (about 35 minutes on 2 quiet cores; the seconds per state are the target's, so
    run it on a machine with nothing else running)."""
    import sys  # noqa: PLC0415

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "benches"))
    import bench_exploitability as study  # noqa: PLC0415

    rows = [study.study(item, 2000) for item in study.states(100, 7)]
    assert len(rows) == 103
    _check_study_targets(rows)


def test_a_plan_takes_sequences_and_refuses_other_shapes_by_name():
    p = Plan([1.0, 0.5], (0.0, 1), 2.0)
    assert p.thrust.dtype == np.float64 and p.segments == 2 and "segments=2" in repr(p)
    for thrust, heading, match in (([[1.0, 1.0], [1.0, 1.0]], [[0.0, 0.0], [0.0, 0.0]], "plan.thrust must be a 1-D"),
                                   (1.0, 0.0, "plan.thrust must be a 1-D"), ([], [], "plan.thrust must be a 1-D"),
                                   ([1.0, 1.0], [0.0], "plan.heading must have one entry per segment"),
                                   ([[1.0], [2.0, 3.0]], [0.0], "plan.thrust must be a rectangular")):
        with pytest.raises(dampedra.ShapeError, match=match):
            Plan(thrust, heading, 1.0)
