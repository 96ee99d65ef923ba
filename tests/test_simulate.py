"""Closed-loop simulation (docs/theory: Closed-loop simulation).

References are independent of the package: the paper's Table 1, closed-form kinematics
in mpmath (tests/reference), event times from dense sampling + mpmath bisection, and the
NumPy L trace of tests/reference/l_trace.py (to confirm value jumps the Nash check meets).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import dampedra
import reference as R
from dampedra.simulate import strategy
from conftest import assert_clean_error, game_of, make_player

M = R.M


def payoff(r):
    """Distance from the target at the end (0 when the attacker reached it)."""
    return 0.0 if r.ending == "target_reached" else r.final_distance


def first_event_mp(rel, radius, mu, t_hi, n=200001):
    """First t in (0, t_hi] with |rel(t)| = radius: dense float sampling, then mpmath
    bisection. rel(phi1, phi2) returns the relative position (2 components), for float
    arrays and for mpf alike."""
    t = np.linspace(0.0, t_hi, n)
    _, p1, p2 = R.phi_np(t, mu)
    x, y = rel(p1, p2)
    q = x * x + y * y - radius * radius
    i = int(np.argmax(q <= 0))
    assert q[i] <= 0 < q[0], "no event on the sampled range"

    def f(tt):
        _, m1, m2 = R.phi_mp(tt, mu)
        a, b = rel(m1, m2)
        return a * a + b * b - M.mpf(radius) ** 2

    return R.bisect_mp(f, t[i - 1], t[i])


# --------------------------------------------------------------------------------------
# Table 1 of the paper
# --------------------------------------------------------------------------------------

TABLE_1 = [
    (("optimal", "optimal"), 0.79),
    (("optimal", "pure_pursuit"), 0.86),
    (("pure_pursuit", "optimal"), 0.0),
    (("optimal", "optimal_pursuit"), 1.56),
    (("optimal_pursuit", "optimal"), 0.72),
]


@pytest.mark.parametrize("pair,expected", TABLE_1, ids=[f"D={d},A={a}" for (d, a), _ in TABLE_1])
def test_table_1(pair, expected):
    defender, attacker = pair
    game = dampedra.Game.paper_case(1)
    r = dampedra.simulate(game, attacker=attacker, defender=defender, dt=0.0025, capture_radius=0.005)
    assert r.ending in ("capture", "target_reached")
    if expected == 0.0:
        assert r.ending == "target_reached"
        assert r.final_distance <= 0.005 + 1e-12
    else:
        assert r.ending == "capture"
    assert abs(r.final_distance - expected) <= TABLE_1_TOLERANCE.get(pair, 0.03), (pair, r.final_distance)


#: The (theta_D*, optimal pursuit) row: 1.625 against the paper's 1.56. The re-solving
#: defender takes only feasible terminal points now; along this play from t = 0.76 on
#: the first release took points interior to W, nearer the target (1.539 in the end),
#: and the brute force of tests/test_feasible_points.py agrees with the new answers there
#: (test_table_1_optimal_pursuit_row_follows_feasible_points).
TABLE_1_TOLERANCE = {("optimal", "optimal_pursuit"): 0.07}


def test_table_1_optimal_play_keeps_the_open_loop_value(l_trace_case_1):
    """Under optimal play the closed-loop distance is the open-loop value of case 1 (the
    NumPy L trace, ~0.7789) up to the step and the capture radius."""
    r = dampedra.simulate(dampedra.Game.paper_case(1), dt=0.0025, capture_radius=0.005)
    value = l_trace_case_1[0]
    assert abs(value - 0.7789) < 1e-4
    assert abs(r.final_distance - value) < 0.01


# --------------------------------------------------------------------------------------
# Nash check
# --------------------------------------------------------------------------------------

DEVIATIONS = {
    "attacker pure_pursuit": ("pure_pursuit", "optimal"),
    "attacker optimal_pursuit": ("optimal_pursuit", "optimal"),
    "defender pure_pursuit": ("optimal", "pure_pursuit"),
    "defender optimal_pursuit": ("optimal", "optimal_pursuit"),
}
NASH_TOL = 0.02  # discretisation (dt = 0.01) and capture radius 0.005
JUMP = 0.01  # a jump of the value between two steps (typical steps: 1e-16 on optimal play, 1e-4 off it)


def nash_state(rng):
    """u_A = 1, u_D in [1.5, 3], the attacker 0.5-1.5 from the target, the defender 0.2-1
    from the attacker, random velocities, mu in [0.5, 1.5] or 0."""
    def unit():
        a = rng.uniform(0.0, 2.0 * np.pi)
        return np.array([np.cos(a), np.sin(a)])

    ud = rng.uniform(1.5, 3.0)
    mu = 0.0 if rng.uniform() < 0.15 else rng.uniform(0.5, 1.5)
    xa = rng.uniform(0.5, 1.5) * unit()
    xd = xa + rng.uniform(0.2, 1.0) * unit()
    return dampedra.Game(make_player(xa, 0.5 * rng.normal(size=2), 1.0),
                         make_player(xd, 0.7 * rng.normal(size=2), ud), mu)


def _state_at(game, r, k):
    return R.state(r.attacker_positions[k], r.attacker_velocities[k], game.attacker.max_accel,
                    r.defender_positions[k], r.defender_velocities[k], game.defender.max_accel, game.damping,
                    game.target)


def _largest_value_jump(game, r):
    """(jump, k): the largest change of the solved value between consecutive steps."""
    vals = [game_of(_state_at(game, r, k)).solve().value for k in range(len(r.times) - 1)]
    if len(vals) < 2:
        return 0.0, 0
    d = np.abs(np.diff(vals))
    k = int(np.argmax(d))
    return float(d[k]), k


def _oracle_value(st):
    """Independent value of a state: 0 in the attacker's winning region, else the nearest
    ADR / R_III point (the L trace, or the zoomed search where R_III is nearer)."""
    if int(R.slow_labels(st, st["target"][None])[0][0]) != R.CAPTURE:
        return 0.0
    v_l = R.l_value(st)[0]
    sol = game_of(st).solve()
    if sol.strategy == "MRR":
        return R.grid_value(st, 1.05 * v_l + 0.01)[0]
    return v_l


def _confirm_jump(game, r, k, jump):
    """The value jump between steps k and k + 1 is real: the independent oracle jumps by
    at least half as much."""
    a, b = (_oracle_value(_state_at(game, r, j)) for j in (k, k + 1))
    assert abs(b - a) >= 0.5 * jump, f"value jump {jump} at step {k}, the oracle's {abs(b - a)}: {game}"


def _check_nash(seed, n_states, dt, min_rate, select=None):
    """The Nash check on the first ``n_states`` states of ``seed`` (only those of index in
    ``select``, when given)."""
    rng = np.random.default_rng(seed)
    kw = dict(dt=dt, capture_radius=0.005, t_max=8.0)
    failed_states = 0
    report = []
    games = [nash_state(rng) for _ in range(n_states)]
    if select is not None:
        games = [games[k] for k in select]
        n_states = len(games)
    for game in games:
        base = dampedra.simulate(game, "optimal", "optimal", **kw)
        p0 = payoff(base)
        bad = False
        for name, (a, d) in DEVIATIONS.items():
            r = dampedra.simulate(game, a, d, **kw)
            gain = p0 - payoff(r) if name.startswith("attacker") else payoff(r) - p0
            if gain > NASH_TOL:
                bad = True
                # the paper's strategies are a saddle only where its value is continuous along
                # play: each violation must come with a jump of the (independently confirmed)
                # value along one of the two trajectories (T* jumps when a pair of internal
                # tangencies appears or vanishes)
                (j0, k0), (j1, k1) = _largest_value_jump(game, base), _largest_value_jump(game, r)
                jr, kr, rr = (j0, k0, base) if j0 >= j1 else (j1, k1, r)
                report.append(f"{name} gains {gain:.3f} (value jump {jr:.3f}) in {game}")
                assert jr >= max(JUMP, 0.5 * gain), "violation without a discontinuity of the value:\n" + report[-1]
                _confirm_jump(game, rr, kr, jr)
        failed_states += bad
    rate = 1.0 - failed_states / n_states
    assert rate >= min_rate, f"Nash rate {rate:.3f} over {n_states} states:\n" + "\n".join(report)
    return rate, report


def test_nash_in_simulation():
    """Random states, dt = 0.01: neither player improves its final distance (attacker:
    smaller, 0 when it reaches the target; defender: larger) by more than 0.02 by switching
    alone to pure pursuit or optimal pursuit. Measured on the first 50 states of seed 0: 49
    (96 of the first 100; the 400-state version at dt = 0.005 is in the slow tier); the
    default tier plays the first 30 and the one violation, state 49 (the attacker gains
    0.075 by pure pursuit). Every violation comes with a jump of the paper's value between
    two steps (at least 0.01 and half the gain) along the baseline or the deviating
    trajectory, confirmed by the independent oracles on both sides of the jump: the value
    of docs/theory: Feasible terminal points is discontinuous where T* jumps (a pair of
    internal tangencies appears or vanishes), so the strategies are no saddle there and
    the rate threshold is 0.9."""
    rate, report = _check_nash(0, 50, 0.01, 0.9, select=[*range(30), 49])
    # the violation kept in the sample was checked against the value's jump above
    assert len(report) == 1 and report[0].startswith("attacker pure_pursuit gains"), report


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="a known limit of the paper's theory: in some states the terminal point has a "
                   "mixed index pair such as (2, 0) (the attacker arrives on a leaving root), Theorem 4 fails there "
                   "(hamiltonian ~1) and the ADR headings are no saddle, so the defender gains ~0.07 by switching to "
                   "optimal_pursuit")
def test_nash_in_simulation_large():
    _check_nash(1, 400, 0.005, 0.88)


# --------------------------------------------------------------------------------------
# exact integration under a constant control
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("mu", [0.0, 1e-9, 0.7, 3.0])
def test_constant_control_matches_closed_form(mu):
    ua, ud = 0.8, 1.7
    a_acc = ua * np.array([math.cos(2.1), math.sin(2.1)])
    d_dir = np.array([3.0, -4.0])
    d_acc = ud * d_dir / 5.0
    seen = []

    def attacker(s):
        seen.append(s)
        return ua, 2.1  # angle

    def defender(s):
        return ud, tuple(d_dir)  # unnormalised 2-vector

    xa0, va0, xd0, vd0 = (0.3, -0.2), (0.4, 0.1), (5.0, 4.0), (-0.2, 0.6)
    game = dampedra.Game(make_player(xa0, va0, ua), make_player(xd0, vd0, ud), mu, (-30.0, 40.0))
    dt = 0.01
    r = dampedra.simulate(game, attacker=attacker, defender=defender, dt=dt, capture_radius=0.005, t_max=2.0)
    assert r.ending == "timeout" and r.end_time == 2.0
    n = len(r.times)
    assert n == 201
    np.testing.assert_allclose(r.times, dt * np.arange(n), rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.attacker_controls, np.broadcast_to(a_acc, (n - 1, 2)), rtol=0, atol=1e-15)
    np.testing.assert_allclose(r.defender_controls, np.broadcast_to(d_acc, (n - 1, 2)), rtol=0, atol=1e-15)
    worst = 0.0
    for k, t in enumerate(r.times):
        for x0, v0, acc, X, V in ((xa0, va0, a_acc, r.attacker_positions, r.attacker_velocities),
                                  (xd0, vd0, d_acc, r.defender_positions, r.defender_velocities)):
            x, v = R.closed_form_mp(x0, v0, acc, mu, float(t))
            err = max(abs(float(x[i]) - X[k, i]) for i in range(2))
            err = max(err, max(abs(float(v[i]) - V[k, i]) for i in range(2)))
            worst = max(worst, err)
    assert worst <= 1e-12, worst
    # the strategies saw the state of each step
    assert len(seen) == n - 1
    for k, s in enumerate(seen):
        assert s.t == r.times[k]
        assert s.attacker_position == tuple(r.attacker_positions[k])
        assert s.defender_velocity == tuple(r.defender_velocities[k])
        assert s.damping == mu and s.target == (-30.0, 40.0)
        assert s.attacker_max_accel == ua and s.defender_max_accel == ud
    g = seen[5].game()
    assert isinstance(g, dampedra.Game) and g.attacker.position == tuple(r.attacker_positions[5])


def test_t_max_not_a_multiple_of_dt_ends_at_t_max():
    game = dampedra.Game(make_player((0, 0), (0, 0), 1.0), make_player((5, 5), (0, 0), 2.0), 0.5, (-9, -9))
    zero = lambda s: (0.0, 0.0)  # noqa: E731
    r = dampedra.simulate(game, attacker=zero, defender=zero, dt=0.03, t_max=0.1)
    assert r.ending == "timeout"
    assert r.end_time == pytest.approx(0.1, abs=1e-15)
    assert r.times[-1] == pytest.approx(0.1, abs=1e-15)
    assert np.all(np.diff(r.times) > 0)


# --------------------------------------------------------------------------------------
# events inside steps
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("mu", [0.0, 0.8])
def test_capture_inside_a_step(mu):
    """The defender approaches on a curved relative path (constant thrust toward the
    attacker's start, lateral drift); capture is where |relative position| = capture
    radius for the first time (dense sampling + mpmath bisection)."""
    ua, ud, rad, dt = 1.0, 2.0, 0.1, 0.01
    xa0, va0, xd0, vd0 = np.array([0.0, 0.0]), np.array([0.05, 0.0]), np.array([0.8, 0.6]), np.array([-0.2, -0.1])
    d_acc = -ud * xd0 / np.hypot(*xd0)
    game = dampedra.Game(make_player(xa0, va0, ua), make_player(xd0, vd0, ud), mu, (50.0, -50.0))
    r = dampedra.simulate(game, attacker=lambda s: (0.0, 0.0), defender=lambda s: (ud, tuple(-xd0)), dt=dt,
                          capture_radius=rad, t_max=5.0)

    a, b, c = ([float(v) for v in w] for w in (xa0 - xd0, va0 - vd0, -d_acc))  # Python floats: mpf-safe

    def rel(p1, p2):
        return a[0] + b[0] * p1 + c[0] * p2, a[1] + b[1] * p1 + c[1] * p2

    t_exact = first_event_mp(rel, rad, mu, 3.0)
    frac = float(t_exact / dt) % 1.0
    assert 1e-3 < frac < 1 - 1e-3  # strictly inside a step
    assert r.ending == "capture"
    assert abs(r.end_time - float(t_exact)) <= 1e-9
    assert abs(r.end_time / dt - round(r.end_time / dt)) > 1e-4
    assert r.times[-1] == r.end_time
    np.testing.assert_allclose(r.times[:-1], dt * np.arange(len(r.times) - 1), rtol=0, atol=1e-12)
    dist = float(np.hypot(*(r.attacker_positions[-1] - r.defender_positions[-1])))
    assert abs(dist - rad) <= 1e-9
    xd, _ = R.closed_form_mp(xd0, vd0, d_acc, mu, t_exact)
    assert max(abs(float(xd[i]) - r.defender_positions[-1, i]) for i in range(2)) <= 1e-9
    assert r.final_distance == pytest.approx(float(np.hypot(*(r.attacker_positions[-1] - (50.0, -50.0)))), abs=1e-12)


@pytest.mark.parametrize("mu", [0.0, 1.3])
def test_target_arrival_inside_a_step(mu):
    ua, ud, rad, dt = 1.0, 2.0, 0.05, 0.01
    xa0, va0 = np.array([0.6, -0.8]), np.array([-0.11, 0.17])
    e = np.array([-0.6, 0.8])
    game = dampedra.Game(make_player(xa0, va0, ua), make_player((20.0, 20.0), (0.0, 0.0), ud), mu)
    r = dampedra.simulate(game, attacker=lambda s: (ua, tuple(e)), defender=lambda s: (0.0, 0.0), dt=dt,
                          capture_radius=0.005, target_radius=rad, t_max=5.0)

    a, b, c = ([float(v) for v in w] for w in (xa0, va0, ua * e))  # Python floats: mpf-safe

    def rel(p1, p2):
        return a[0] + b[0] * p1 + c[0] * p2, a[1] + b[1] * p1 + c[1] * p2

    t_exact = first_event_mp(rel, rad, mu, 4.0)
    frac = float(t_exact / dt) % 1.0
    assert 1e-3 < frac < 1 - 1e-3
    assert r.ending == "target_reached"
    assert abs(r.end_time - float(t_exact)) <= 1e-9
    assert abs(r.final_distance - rad) <= 1e-9
    assert abs(float(np.hypot(*r.attacker_positions[-1])) - rad) <= 1e-9


@pytest.mark.parametrize("which", ["capture", "target"])
def test_short_pass_through_the_disk_inside_a_step(which):
    """A defender (or the attacker past the target) flying by at speed 10, 0.099 from the
    centre of a disk of radius 0.1: inside it for t in [0.10459, 0.10741] (closed form:
    x = -1.06 + 10 t), a 0.0028 s window strictly inside the step [0, 0.2] and between two
    of its 1/16 sub-samples. The event happens; the simulation must report it."""
    zero = lambda s: (0.0, 0.0)  # noqa: E731
    if which == "capture":
        game = dampedra.Game(make_player((0, 0), (0, 0), 1.0), make_player((-1.06, 0.099), (10.0, 0.0), 2.0), 0.0,
                             (100.0, 100.0))
        r = dampedra.simulate(game, attacker=zero, defender=zero, dt=0.2, capture_radius=0.1, t_max=0.4)
        t_in = 1.06 / 10 - math.sqrt(0.1**2 - 0.099**2) / 10
    else:
        game = dampedra.Game(make_player((-1.06, 0.099), (10.0, 0.0), 1.0), make_player((50, 50), (0, 0), 2.0), 0.0)
        r = dampedra.simulate(game, attacker=zero, defender=zero, dt=0.2, capture_radius=0.005, target_radius=0.1,
                              t_max=0.4)
        t_in = 1.06 / 10 - math.sqrt(0.1**2 - 0.099**2) / 10
    assert r.ending == ("capture" if which == "capture" else "target_reached")
    assert abs(r.end_time - t_in) < 1e-9


# --------------------------------------------------------------------------------------
# degenerate states
# --------------------------------------------------------------------------------------

P = make_player
DEGENERATE = {
    "nearly the same point": (dampedra.Game(P((0.5, 0.2), (0, 0), 1.0), P((0.5 + 1e-9, 0.2), (0, 0), 2.0), 1.0), None),
    "attacker at the target": (dampedra.Game(P((0, 0), (0.3, 0), 1.0), P((0.5, 0.2), (0, 0.3), 2.0), 1.0),
                               "target_reached"),
    "zero velocities": (dampedra.Game(P((1, 0), (0, 0), 1.0), P((0, 1), (0, 0), 2.0), 1.0), None),
    "zero velocities, mu = 0": (dampedra.Game(P((1, 0), (0, 0), 1.0), P((0, 1), (0, 0), 2.0), 0.0), None),
    "case 1, mu = 0": (dampedra.Game(P((1, -0.1), (0, 0), 1.0), P((1.2, 0.1), (-0.5, -1), 2.0), 0.0), None),
    "defender at the target": (dampedra.Game(P((1, 0), (0, 0), 1.0), P((0, 0), (0, 0), 2.0), 1.0), None),
    "collinear at rest": (dampedra.Game(P((1, 0), (0, 0), 1.0), P((2, 0), (0, 0), 2.0), 1.0), None),
    "collinear moving, mu = 0": (dampedra.Game(P((1, 0), (-0.5, 0), 1.0), P((2, 0), (-1, 0), 2.0), 0.0), None),
}


@pytest.mark.parametrize("name", list(DEGENERATE))
@pytest.mark.parametrize("radius", [0.005, 0.0])
@pytest.mark.parametrize("attacker,defender", [("optimal", "optimal"), ("adr", "pure_pursuit"),
                                               ("optimal_pursuit", "optimal_pursuit"), ("pure_pursuit", "optimal")])
def test_degenerate_states_give_no_nan(name, radius, attacker, defender):
    game, expected = DEGENERATE[name]
    r = dampedra.simulate(game, attacker=attacker, defender=defender, dt=0.01, capture_radius=radius, t_max=3.0)
    assert r.ending in ("capture", "target_reached", "timeout")
    for arr in (r.times, r.attacker_positions, r.attacker_velocities, r.defender_positions, r.defender_velocities,
                r.attacker_controls, r.defender_controls):
        assert np.all(np.isfinite(arr))
    assert math.isfinite(r.final_distance) and math.isfinite(r.end_time)
    assert len(r.times) == len(r.attacker_positions) == len(r.attacker_controls) + 1
    if expected is not None:
        assert r.ending == expected and r.end_time == 0.0 and len(r.times) == 1
    if r.ending == "timeout":
        assert r.end_time == pytest.approx(3.0, abs=1e-12)
    assert np.all(np.hypot(*r.attacker_controls.T) <= game.attacker.max_accel * (1 + 1e-12))
    assert np.all(np.hypot(*r.defender_controls.T) <= game.defender.max_accel * (1 + 1e-12))


def test_timeout():
    game = dampedra.Game(P((0, 0), (0, 0), 1.0), P((3, 3), (0, 0), 2.0), 1.0, (-5.0, 5.0))
    zero = lambda s: (0.0, 0.0)  # noqa: E731
    r = dampedra.simulate(game, attacker=zero, defender=zero, dt=0.01, t_max=0.5)
    assert r.ending == "timeout" and r.end_time == pytest.approx(0.5, abs=1e-12)
    assert len(r.times) == 51
    assert r.final_distance == pytest.approx(math.hypot(5.0, 5.0), abs=1e-12)


# --------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("kwargs", [
    dict(dt=0), dict(dt=-0.1), dict(dt=float("nan")), dict(dt=float("inf")), dict(dt="0.1"), dict(dt=None),
    dict(capture_radius=-1.0), dict(capture_radius=float("nan")), dict(t_max=0.0), dict(t_max=float("nan")),
    dict(target_radius=-0.1), dict(attacker="foo"), dict(defender="Optimal"), dict(attacker=123),
    dict(defender=None), dict(dt=1e-9, t_max=1.0),
], ids=lambda kw: ",".join(f"{k}={v!r}" for k, v in kw.items()))
def test_bad_arguments(kwargs):
    with pytest.raises((ValueError, TypeError)) as ei:
        dampedra.simulate(dampedra.Game.paper_case(1), **kwargs)
    assert_clean_error(ei)
    name = next(iter(kwargs))
    assert ("strategy" if name in ("attacker", "defender") else name) in str(ei.value)


def test_game_must_be_a_game():
    with pytest.raises(TypeError) as ei:
        dampedra.simulate("case 1")
    assert_clean_error(ei)


BAD_OUTPUTS = [
    (1.5, 0.0), (1.0 + 1e-9, 0.0), (float("nan"), 0.0), (-1.0, 0.0), (float("inf"), 0.0),
    (1.0, "north"), (1.0, None), (1.0, (1.0, 2.0, 3.0)), (1.0, (float("nan"), 1.0)), (1.0, float("inf")),
    (1.0, [1.0, "a"]), None, 1.0, (1.0,), (1.0, 0.0, 0.0), "abc",
]


@pytest.mark.parametrize("who", ["attacker", "defender"])
@pytest.mark.parametrize("out", BAD_OUTPUTS, ids=repr)
def test_callable_returning_garbage(who, out):
    bound = 1.0 if who == "attacker" else 2.0
    if isinstance(out, tuple) and len(out) == 2 and isinstance(out[0], float) and out[0] > 1.0 and math.isfinite(out[0]):
        out = (bound * out[0], out[1])  # above this player's bound
    f = lambda s: out  # noqa: E731
    with pytest.raises((ValueError, TypeError)) as ei:
        dampedra.simulate(dampedra.Game.paper_case(1), **{who: f}, t_max=0.05)
    assert_clean_error(ei)
    assert who in str(ei.value) and "strategy" in str(ei.value)


@pytest.mark.parametrize("accel", ["abc", None, 1j], ids=repr)
def test_callable_returning_a_non_numeric_accel_names_the_strategy(accel):
    with pytest.raises((ValueError, TypeError)) as ei:
        dampedra.simulate(dampedra.Game.paper_case(1), attacker=lambda s: (accel, 0.0), t_max=0.05)
    assert_clean_error(ei)
    assert "attacker" in str(ei.value) and "strategy" in str(ei.value)


def test_callable_returning_a_non_numeric_accel_is_a_clean_error():
    for accel in ("abc", None, 1j):
        with pytest.raises((ValueError, TypeError)) as ei:
            dampedra.simulate(dampedra.Game.paper_case(1), attacker=lambda s, a=accel: (a, 0.0), t_max=0.05)
        assert_clean_error(ei)


def test_callable_accel_at_the_bound_is_accepted():
    # the bound itself (and rounding above it, 1e-12 relative) is a legal thrust
    r = dampedra.simulate(dampedra.Game.paper_case(1), attacker=lambda s: (1.0 * (1 + 1e-13), 0.0),
                          defender=lambda s: (2.0, (0.0, 1.0)), t_max=0.05)
    assert np.all(np.hypot(*r.attacker_controls.T) <= 1.0)


# --------------------------------------------------------------------------------------
# any mix of names, plans and callables
# --------------------------------------------------------------------------------------


def _wrapped(name, role):
    """A plain callable that plays the named strategy (not recognised as the name: the
    core's loop calls it at every step)."""
    f = strategy(name, role)
    return lambda s: f(s)


def _plan(horizon, segments=6, seed=3):
    rng = np.random.default_rng(seed)
    return dampedra.Plan(rng.uniform(0.6, 1.0, segments), rng.uniform(-math.pi, math.pi, segments), horizon)


@pytest.mark.parametrize("side", ["attacker", "defender"])
def test_a_plan_against_a_callable_plays_as_against_the_name(side):
    """A plan against a plain callable that reproduces ``"optimal"`` plays the game the core plays for the plan against the name: the same ending and
    steps, states within 1e-9 (the plan's heading turned into a vector by Python's and by
    the core's sine and cosine, which may differ in the last bit)."""
    g = dampedra.Game.paper_case(1)
    other = "defender" if side == "attacker" else "attacker"
    plan = _plan(1.5)
    if side == "defender":
        plan = dampedra.Plan(2.0 * plan.thrust, plan.heading, plan.horizon)
    kw = dict(dt=0.01, t_max=2.0)
    named = dampedra.simulate(g, **{side: plan, other: "optimal"}, **kw)
    played = dampedra.simulate(g, **{side: plan, other: _wrapped("optimal", other)}, **kw)
    assert played.ending == named.ending and played.times.shape == named.times.shape
    for k in ("times", "attacker_positions", "defender_positions", "attacker_velocities", "defender_velocities"):
        np.testing.assert_allclose(getattr(played, k), getattr(named, k), rtol=0, atol=1e-9, err_msg=k)
    assert abs(payoff(played) - payoff(named)) <= 1e-9
    # the plan's controls are its segments' thrust and heading
    u = played.attacker_controls if side == "attacker" else played.defender_controls
    k = np.minimum((played.times[:-1] / plan.horizon * plan.segments).astype(int), plan.segments - 1)
    np.testing.assert_allclose(u, plan.thrust[k, None] * np.stack([np.cos(plan.heading[k]), np.sin(plan.heading[k])], 1),
                               rtol=0, atol=1e-12)


def test_a_plan_against_a_plan_and_names_as_callables():
    """Two plans run in the core; the same two plans wrapped as plain callables (called
    from the core's loop) give the same play; a name's callable from :func:`dampedra.strategy`
    against a plain callable plays as the name does."""
    g = dampedra.Game.paper_case(2)
    pa, pd = _plan(1.0, 5, 1), dampedra.Plan(np.full(4, 2.0), np.linspace(-1, 2, 4), 1.0)
    core = dampedra.simulate(g, pa, pd, dt=0.01, t_max=1.5)
    py = dampedra.simulate(g, lambda s: pa(s), lambda s: pd(s), dt=0.01, t_max=1.5)
    assert core.ending == py.ending and core.times.shape == py.times.shape
    np.testing.assert_allclose(core.attacker_positions, py.attacker_positions, rtol=0, atol=1e-9)
    np.testing.assert_allclose(core.defender_positions, py.defender_positions, rtol=0, atol=1e-9)
    named = dampedra.simulate(g, "pure_pursuit", pd, dt=0.01, t_max=1.5)
    mixed = dampedra.simulate(g, strategy("pure_pursuit", "attacker"), lambda s: pd(s), dt=0.01, t_max=1.5)
    np.testing.assert_allclose(named.attacker_positions, mixed.attacker_positions, rtol=0, atol=1e-9)
