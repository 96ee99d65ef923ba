"""The intercept defender (docs/theory: Strategies) and the paper's case 3."""

from __future__ import annotations

import numpy as np
import pytest

import dampedra
from dampedra import _core


def test_case_3_early_capture():
    """The paper's case 3: the terminal point lies on R_II; a defender who captures as
    early as possible does so at about t = 0.28, far from the terminal point, and the
    attacker ends farther from the target than the value."""
    g = dampedra.Game.paper_case(3)
    s = g.solve()
    assert s.in_r_ii and abs(s.value - 4.314913) < 1e-6
    r = dampedra.simulate(g, attacker="optimal", defender="intercept")
    assert r.ending == "capture" and r.end_time < 0.5
    assert np.hypot(*(r.attacker_positions[-1] - np.array(s.terminal_point))) > 0.5
    assert r.final_distance > s.value
    ro = dampedra.simulate(g, attacker="optimal", defender="optimal")
    assert ro.ending == "capture" and ro.end_time > 1.5  # at the terminal point, up to the capture radius


def test_intercept_is_the_defenders():
    with pytest.raises(ValueError, match="defender"):
        dampedra.simulate(dampedra.Game.paper_case(3), attacker="intercept")


# ---------------------------------------------------------------------------------------
# Is `intercept` ever later than `optimal`? (issue 11 claimed never, on random R_II states)
#
# Measured on 50 random states whose terminal point lies on R_II (BoxSampler defaults,
# seed 0, u_A = 1, u_D = 2, mu = 1, target at the origin; 4 of the 50 are attacker wins
# with the target in R_II): against the re-solving `optimal` attacker, `intercept`
# captures earlier in 48 and later in 2 (one capture at 1.634 against 1.304, and one
# attacker that reaches the target where `optimal` captures it at 1.288); against an
# attacker that holds its t = 0 plan open loop it is later in 28 of 50. The defender is
# what docs/theory: Strategies says (its heading at t = 0 is the independent prediction's, below): the
# claim fails because the prediction is the attacker's plan *re-solved from the current
# state*, and the defender's own deviation from `optimal` changes that plan. Closed loop,
# the attacker's re-planning takes the predicted early point away (the terminal point
# leaves R_II, or the value drops to 0) before the predicted time, and the defender falls
# back to `optimal` from a worse state; against a held plan the prediction is not the
# attacker's path at all (0.18 rad off after 0.1 s in the first state of the slow test).


def _game(st):
    return dampedra.Game(dampedra.Player(st[0:2], st[2:4], 1.0), dampedra.Player(st[4:6], st[6:8], 2.0), 1.0,
                         (0.0, 0.0))


def _phis(t, mu=1.0):
    e = np.exp(-mu * t)
    p1 = (1.0 - e) / mu
    return e, p1, (t - p1) / mu


def predicted_hit(g, s):
    """Independent of the core: the first entering root of |x_A(t) - c_D(t)| = u_D phi2(t)
    on (0, 0.99 t_f) along the attacker's plan (constant heading and thrust of the
    solution), by 200,000 samples and bisection; (time, point) or None."""
    ua = np.asarray(s.attacker_heading) * s.attacker_thrust
    a = np.subtract(g.attacker.position, g.defender.position)
    b = np.subtract(g.attacker.velocity, g.defender.velocity)

    def gap(t):
        _, p1, p2 = _phis(t)
        r = a[:, None] + b[:, None] * p1 + ua[:, None] * p2
        return np.hypot(*r) - g.defender.max_accel * p2

    ts = np.linspace(0.0, 0.99 * s.terminal_time, 200_001)[1:]
    gs = gap(ts)
    k = int(np.argmax(gs <= 0))
    if gs[k] > 0:
        return None
    lo, hi = (ts[k - 1] if k else 0.0), ts[k]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if gap(np.array([mid]))[0] <= 0 else (mid, hi)
    _, p1, p2 = _phis(hi)
    return hi, np.asarray(g.attacker.position) + np.asarray(g.attacker.velocity) * p1 + ua * p2


def test_intercept_heads_for_the_first_entering_point():
    """docs/theory: Strategies: full thrust toward the first point of the attacker's planned path inside
    the defender's isochrone disk (heading to 1e-12 against the independent search)."""
    from dampedra.montecarlo import BoxSampler

    rng = np.random.default_rng(1)
    checked = 0
    while checked < 6:
        g = _game(BoxSampler()(rng, 1)[0])
        s = g.solve()
        if not s.in_r_ii:
            continue
        hit = predicted_hit(g, s)
        assert hit is not None  # on R_II the planned path enters the disk early
        t_hit, p = hit
        assert t_hit < s.terminal_time
        c_d = np.asarray(g.defender.position) + np.asarray(g.defender.velocity) * _phis(t_hit)[1]
        want = 2.0 * (p - c_d) / np.hypot(*(p - c_d))
        a, d = (g.attacker.position, g.attacker.velocity, 1.0), (g.defender.position, g.defender.velocity, 2.0)
        *got, to_go = _core.strategy_control("intercept", "defender", a, d, 1.0, (0.0, 0.0), 0.0)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
        assert to_go == s.terminal_time  # the solution it planned from
        checked += 1


# two of the 50 states of the study (BoxSampler, seed 0) where `intercept` is not earlier
LATE_CAPTURE = (1.2017362149949968, -0.8946548940982044, -0.1490725402294688, 0.7822841505593929,
                0.948905620228278, -0.29025317000750084, 0.7823524454423696, -0.6154877237676017)
ATTACKER_THROUGH = (0.9191452470674686, -1.5616568258424683, -0.4330133161769998, 0.779649816362658,
                    0.9198875549303125, -0.9440138570678056, -0.08673302255750803, -0.7780057247134609)


def _resolved(r, k):
    return _game(np.concatenate([r.attacker_positions[k], r.attacker_velocities[k], r.defender_positions[k],
                                 r.defender_velocities[k]])).solve()


def test_intercept_can_capture_later_than_optimal():
    """The re-solving attacker answers the defender's deviation: the terminal point leaves
    R_II before the predicted capture time, `intercept` falls back to `optimal` from there,
    and captures at that later state's terminal time, after `optimal` would have."""
    g = _game(np.array(LATE_CAPTURE))
    s = g.solve()
    assert s.in_r_ii and s.winner == "defender"
    t_hit, _ = predicted_hit(g, s)
    ro = dampedra.simulate(g, "optimal", "optimal")
    assert ro.ending == "capture" and abs(ro.end_time - s.terminal_time) < 0.02  # at the terminal point
    ri = dampedra.simulate(g, "optimal", "intercept")
    assert ri.ending == "capture" and ri.end_time > ro.end_time + 0.2
    # the first recorded state (every 0.025 s) whose terminal point is off R_II
    k = next(k for k in range(0, ri.times.size - 1, 10) if not _resolved(ri, k).in_r_ii)
    assert ri.times[k] < t_hit
    later = _resolved(ri, k)
    assert later.winner == "defender" and predicted_hit(_game(np.concatenate(
        [ri.attacker_positions[k], ri.attacker_velocities[k], ri.defender_positions[k],
         ri.defender_velocities[k]])), later) is None
    assert abs(ri.times[k] + later.terminal_time - ri.end_time) < 0.02  # captured at the new terminal point


def test_intercept_can_let_the_attacker_through():
    """The defender's deviation lowers the value to 0 before the predicted capture time:
    the attacker, re-solving, wins and reaches the target; `optimal` captures it."""
    g = _game(np.array(ATTACKER_THROUGH))
    s = g.solve()
    assert s.in_r_ii and s.winner == "defender" and s.value > 0.5
    t_hit, _ = predicted_hit(g, s)
    ro = dampedra.simulate(g, "optimal", "optimal")
    assert ro.ending == "capture" and abs(ro.end_time - s.terminal_time) < 0.02
    ri = dampedra.simulate(g, "optimal", "intercept")
    assert ri.ending == "target_reached"
    k = next(k for k in range(0, ri.times.size - 1, 10) if _resolved(ri, k).winner == "attacker")
    assert ri.times[k] < t_hit
    # the closest approach stays outside the capture radius
    gap = np.hypot(*(ri.attacker_positions - ri.defender_positions).T)
    assert 0.005 < gap.min() < 0.05


def _study(seed=0, n=50):
    from dampedra.judge import Plan
    from dampedra.montecarlo import BoxSampler

    rng = np.random.default_rng(seed)
    rows = []
    while len(rows) < n:
        st = BoxSampler()(rng, 1)[0]
        g = _game(st)
        s = g.solve()
        if not s.in_r_ii:
            continue
        plan = Plan(np.array([s.attacker_thrust]), np.array([np.arctan2(*s.attacker_heading[::-1])]),
                    s.terminal_time)
        rows.append(dict(state=st, solution=s, t_hit=predicted_hit(g, s)[0],
                         oo=dampedra.simulate(g, "optimal", "optimal"), oi=dampedra.simulate(g, "optimal", "intercept"),
                         po=dampedra.simulate(g, plan, "optimal"), pi=dampedra.simulate(g, plan, "intercept")))
    return rows


def _later(x, y):
    """x ends the game later than y: y captures and x captures later or not at all."""
    return y.ending == "capture" and (x.ending != "capture" or x.end_time > y.end_time)


@pytest.mark.slow
def test_intercept_against_optimal_on_50_random_r_ii_states():
    rows = _study()
    late = [r for r in rows if _later(r["oi"], r["oo"])]
    late_open = [r for r in rows if _later(r["pi"], r["po"])]
    print(f"\nclosed loop: intercept later in {len(late)} of 50; open-loop attacker: {len(late_open)} of 50")
    assert {tuple(r["state"]) for r in late} == {LATE_CAPTURE, ATTACKER_THROUGH}
    assert 20 <= len(late_open) <= 35  # measured 28
    # against a held plan the intercept's prediction (the re-solved plan) leaves the
    # attacker's actual heading
    r = late_open[0]
    k = int(np.searchsorted(r["pi"].times, 0.1))
    held = np.arctan2(*r["solution"].attacker_heading[::-1])
    now = np.arctan2(*_resolved(r["pi"], k).attacker_heading[::-1])
    assert abs((held - now + np.pi) % (2 * np.pi) - np.pi) > 0.05
