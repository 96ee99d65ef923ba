"""The simulation's step and event search in the core, against independent references.

* The step (`_core.advance` without events) against the closed form in mpmath (40 digits).
* The event search (`_core.first_event`) against a slow mpmath reference written here
  (kinematics and bisection from tests/reference):
  the extrema of ``q(tau) = |a + b phi1 + c phi2|^2 - R^2`` bracketed by sign changes of
  ``q'`` on a dense grid and refined in mpmath, the first crossing of ``q`` refined by
  bisection in mpmath. Agreement to 1e-12 in time.
* Against the event search that simulate used before it moved into the core (16-piece
  sub-grid plus golden-section dips, kept here as it was): the same events to 1e-12,
  except brief passes the old search missed (none is allowed the other way round).
* A game simulated by names equals, bitwise, the same game played by Python callables
  (called from the same loop of the core at every step), and the judge's batch of plans
  equals simulate replaying each plan.
"""

from __future__ import annotations

import math
import os
from typing import Callable, Optional

import numpy as np
import pytest

import dampedra as dd
from dampedra import _core
from dampedra.simulate import strategy
import reference as R

M = R.M


def mp_phis(mu, t):
    return R.phi_mp(t, mu)


def mp_r(a, b, c, mu, t):
    e, p1, p2 = mp_phis(mu, t)
    return [M.mpf(a[i]) + M.mpf(b[i]) * p1 + M.mpf(c[i]) * p2 for i in range(2)]


def mp_q(a, b, c, radius, mu, t):
    r = mp_r(a, b, c, mu, t)
    return r[0] ** 2 + r[1] ** 2 - M.mpf(radius) ** 2


def mp_dq(a, b, c, mu, t):
    e, p1, _ = mp_phis(mu, t)
    r = mp_r(a, b, c, mu, t)
    v = [M.mpf(b[i]) * e + M.mpf(c[i]) * p1 for i in range(2)]
    return 2 * (r[0] * v[0] + r[1] * v[1])


def mp_bisect(f: Callable, lo, hi):
    """A root of f on [lo, hi] (a sign change, or f(hi) = 0) to 1e-30 relative, by mpmath
    bisection."""
    if f(M.mpf(hi)) == 0:
        return M.mpf(hi)
    return R.bisect_mp(f, lo, hi)


def reference_first_event(a, b, c, radius, mu, h, n=1500) -> Optional[float]:
    """First tau in [0, h] with q <= 0, from the extrema of q (sign changes of q' on a
    dense grid, refined in mpmath) and the sign of q on the monotone pieces."""
    if mp_q(a, b, c, radius, mu, 0) <= 0:
        return 0.0
    ts = np.linspace(0.0, h, n + 1)
    dq = [mp_dq(a, b, c, mu, t) for t in ts]
    ends = [M.mpf(0)]
    for i in range(n):
        if (dq[i] > 0) != (dq[i + 1] > 0) and dq[i] != 0:
            ends.append(mp_bisect(lambda t: mp_dq(a, b, c, mu, t), ts[i], ts[i + 1]))
    ends.append(M.mpf(h))
    for lo, hi in zip(ends[:-1], ends[1:]):
        if mp_q(a, b, c, radius, mu, hi) <= 0:
            return float(mp_bisect(lambda t: mp_q(a, b, c, radius, mu, t), lo, hi))
    return None


def random_steps(seed: int, n: int):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        radius = 10 ** rng.uniform(-3, -1)
        h = 10 ** rng.uniform(-3, -0.5)
        mu = rng.choice([0.0, 0.3, 1.0, 5.0])
        b = rng.normal(size=2) * rng.choice([0.1, 1.0, 5.0])
        c = rng.normal(size=2) * rng.choice([0.5, 3.0])
        # place the start so that the path passes near the disk during the step
        tau = rng.uniform(0.1, 0.9) * h
        e, p1, p2 = (float(v) for v in mp_phis(mu, tau))
        miss = rng.normal(size=2)
        miss *= radius * rng.uniform(0.0, 2.0) / np.linalg.norm(miss)
        a = miss - b * p1 - c * p2
        out.append((tuple(a), tuple(b), tuple(c), float(radius), float(mu), float(h)))
    return out


@pytest.fixture(scope="module")
def steps():
    return random_steps(7, 60)


def test_event_search_matches_the_mpmath_reference(steps):
    found = 0
    for a, b, c, radius, mu, h in steps:
        got = _core.first_event(a, b, c, radius, mu, h)
        want = reference_first_event(a, b, c, radius, mu, h)
        assert (got is None) == (want is None), (a, b, c, radius, mu, h, got, want)
        if got is not None:
            found += 1
            assert abs(got - want) <= 1e-12 * max(1.0, h), (got, want)
            assert mp_q(a, b, c, radius, mu, got) <= M.mpf(radius) ** 2 * 1e-12
    assert 15 <= found <= len(steps) - 10  # both kinds of step are tested


def test_brief_pass_through_the_disk_is_found():
    # at mu = 0 the relative path a + b tau crosses within 2e-4 of the disk's centre: it
    # is inside for 1.9e-4 time units of a 1.0 step, between any 16-piece samples
    a, b, c = (-5.0, 1.0e-4), (10.0, 0.0), (0.0, 0.0)
    got = _core.first_event(a, b, c, 1e-3, 0.0, 1.0)
    want = 0.5 - math.sqrt(1e-6 - 1e-8) / 10.0
    assert got is not None and abs(got - want) < 1e-13
    assert _core.first_event((-5.0, 1.0001e-3), b, c, 1e-3, 0.0, 1.0) is None


def test_step_matches_the_closed_form_in_mpmath():
    rng = np.random.default_rng(3)
    for _ in range(50):
        xa, va, xd, vd = (tuple(rng.normal(size=2) * 2) for _ in range(4))
        ua, ud = rng.uniform(0.2, 1.0), rng.uniform(1.1, 3.0)
        mu = float(rng.choice([0.0, 0.5, 2.0, 40.0]))
        h = 10 ** rng.uniform(-4, 0)
        uA, uD = tuple(rng.normal(size=2) * 0.3), tuple(rng.normal(size=2) * 0.5)
        # radii 0 and a far target: no event
        (pa, wa), (pd, wd), taken, ev = _core.advance((xa, va, ua), (xd, vd, ud), mu, (1e6, 1e6), uA, uD, h, 0.0, 0.0)
        assert ev is None and taken == h
        e, p1, p2 = mp_phis(mu, h)
        for x, v, u, gx, gv in ((xa, va, uA, pa, wa), (xd, vd, uD, pd, wd)):
            for i in range(2):
                want_x = x[i] + v[i] * p1 + u[i] * p2
                want_v = v[i] * e + u[i] * p1
                assert abs(gx[i] - want_x) <= 1e-12 * (1 + abs(want_x))
                assert abs(gv[i] - want_v) <= 1e-12 * (1 + abs(want_v))


# --- the event search simulate used before it moved into the core (kept unchanged) ---

def _old_phis(mu, t):
    e, p1, p2 = _core.kinematics(np.array([t]), mu)
    return float(e[0]), float(p1[0]), float(p2[0])


def _old_first_event(a, b, c, radius, mu, dt):
    sub = np.linspace(dt / 16, dt, 16)
    _, sp1, sp2 = _core.kinematics(sub, mu)
    grid = (sub.tolist(), sp1.tolist(), sp2.tolist())

    def q(p1, p2):
        x = a[0] + b[0] * p1 + c[0] * p2
        y = a[1] + b[1] * p1 + c[1] * p2
        return x * x + y * y - radius * radius

    def q_at(tau):
        _, m1, m2 = _old_phis(mu, tau)
        return q(m1, m2)

    def bisect(lo, hi):
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if not (lo < mid < hi):
                break
            if q_at(mid) <= 0.0:
                hi = mid
            else:
                lo = mid
        return hi

    def dip(ts, i):
        lo, hi = ts[i - 1], ts[min(i + 1, len(ts) - 1)]
        g = 0.6180339887498949
        cc, d = hi - g * (hi - lo), lo + g * (hi - lo)
        fc, fd = q_at(cc), q_at(d)
        for _ in range(60):
            if fc <= 0.0:
                return cc
            if fd <= 0.0:
                return d
            if hi - lo <= 1e-15 * max(1.0, hi):
                break
            if fc < fd:
                hi, d, fd = d, cc, fc
                cc = hi - g * (hi - lo)
                fc = q_at(cc)
            else:
                lo, cc, fc = cc, d, fd
                d = lo + g * (hi - lo)
                fd = q_at(d)
        return None

    taus, p1s, p2s = grid
    ts = [0.0] + list(taus)
    qs = [q(0.0, 0.0)] + [q(p1, p2) for p1, p2 in zip(p1s, p2s)]
    for i in range(1, len(ts)):
        if qs[i] <= 0.0:
            return bisect(ts[i - 1], ts[i])
        if 1 <= i < len(ts) - 1 and qs[i] <= qs[i - 1] and qs[i] <= qs[i + 1]:
            j = dip(ts, i)
            if j is not None:
                return bisect(ts[i - 1], j)
    return None


def test_event_search_agrees_with_the_previous_python_search():
    agree = new_only = 0
    for a, b, c, radius, mu, h in random_steps(11, 400):
        new = _core.first_event(a, b, c, radius, mu, h)
        old = _old_first_event(a, b, c, radius, mu, h)
        if old is not None:
            assert new is not None, "the core missed an event the old search found"
            assert abs(new - old) <= 1e-12 * max(1.0, h)
            agree += 1
        elif new is not None:
            # a brief pass between the old sub-grid's samples: really inside the disk
            assert mp_q(a, b, c, radius, mu, new) <= 0
            new_only += 1
    assert agree > 100


CASE = dd.Game(dd.Player((-0.5, 0.5), (0.3, -0.2), 1.0), dd.Player((0.6, -0.4), (0.0, 0.3), 2.0), 1.0)


#: CASE with thrust bounds whose products with unit headings round (0.8 and 1.7)
CASE_ODD = dd.Game(dd.Player((-0.5, 0.5), (0.3, -0.2), 0.8), dd.Player((0.6, -0.4), (0.0, 0.3), 1.7), 1.0)


@pytest.mark.parametrize("game", [CASE, CASE_ODD], ids=["u=1,2", "u=0.8,1.7"])
@pytest.mark.parametrize("pair", [("optimal", "optimal"), ("optimal", "intercept"), ("adr", "robust"),
                                  ("safe", "optimal"), ("pure_pursuit", "optimal_pursuit")])
def test_named_simulation_equals_the_same_strategies_as_python_callables(pair, game):
    """One loop: plain callables that return the named strategies' controls play, in the
    core's loop, the very game of the names, to the last bit (the thrust vector a named
    strategy's callable returns is played as it is, whatever the thrust bounds)."""
    a, d = pair
    fast = dd.simulate(game, a, d, dt=0.01)
    fa, fd = strategy(a, "attacker"), strategy(d, "defender")
    slow = dd.simulate(game, lambda s: fa(s), lambda s: fd(s), dt=0.01)  # plain callables
    assert fast.ending == slow.ending
    for k in ("times", "attacker_positions", "attacker_velocities", "defender_positions", "defender_velocities",
              "attacker_controls", "defender_controls"):
        assert np.array_equal(getattr(fast, k), getattr(slow, k)), k
    assert fast.end_time == slow.end_time and fast.final_distance == slow.final_distance
    assert fast.terminal_points is not None and fast.terminal_points.shape == (len(fast.times) - 1, 2)
    # no solve is the loop's own when both sides are callables
    assert np.isnan(slow.terminal_points).all()


def test_a_callable_against_a_name_keeps_the_names_solution():
    """The core's loop records the terminal point the named side solved for at every step,
    whatever the other side is: the same points as in the game of two names."""
    fa = strategy("optimal", "attacker")
    named = dd.simulate(CASE, "optimal", "optimal", dt=0.01)
    mixed = dd.simulate(CASE, lambda s: fa(s), "optimal", dt=0.01)
    assert np.array_equal(named.attacker_positions, mixed.attacker_positions)
    assert np.array_equal(named.terminal_points, mixed.terminal_points)
    assert np.isfinite(mixed.terminal_points).all()


def test_a_callables_exception_reaches_the_caller_unchanged():
    calls = []

    class Boom(Exception):
        pass

    def attacker(s):
        calls.append(s.t)
        if len(calls) == 5:
            raise Boom("at the fifth step")
        return (1.0, 0.0)

    with pytest.raises(Boom, match="fifth step"):
        dd.simulate(CASE, attacker, "optimal", dt=0.01)
    assert len(calls) == 5 and calls[:2] == [0.0, 0.01]


def test_judge_batch_equals_replayed_plans():
    from dampedra.judge import Plan

    rng = np.random.default_rng(5)
    k, horizon = 6, 1.2
    th = rng.uniform(0, 1, (8, k))
    he = rng.uniform(-math.pi, math.pi, (8, k))
    a0 = (CASE.attacker.position, CASE.attacker.velocity, CASE.attacker.max_accel)
    d0 = (CASE.defender.position, CASE.defender.velocity, CASE.defender.max_accel)
    got = _core.simulate_plans(a0, d0, CASE.damping, CASE.target, "attacker", "optimal", th, he, horizon, 0.01, 0.005,
                               0.005, horizon, 0)
    for i in range(8):
        sim = dd.simulate(CASE, Plan(th[i], he[i], horizon), "optimal", dt=0.01, t_max=horizon)
        want = 0.0 if sim.ending == "target_reached" else sim.final_distance
        assert got[i] == want
        # and the plan played as a plain callable (Python's sine and cosine) agrees
        p = Plan(th[i], he[i], horizon)
        slow = dd.simulate(CASE, lambda s, p=p: p(s), "optimal", dt=0.01, t_max=horizon)
        assert abs((0.0 if slow.ending == "target_reached" else slow.final_distance) - want) < 1e-9


def test_bad_strategy_specs_are_refused():
    with pytest.raises(ValueError, match="defender"):
        dd.simulate(CASE, "intercept", "optimal")
    with pytest.raises(ValueError, match="unknown strategy"):
        dd.simulate(CASE, "optimal", "fastest")
    with pytest.raises(TypeError, match="attacker"):
        dd.simulate(CASE, 3, "optimal")


INTERRUPT_SCRIPT = r"""
import numpy as np
import dampedra as dd
from dampedra import _core
g = dd.Game(dd.Player((3.0, 3.0), (0.0, 0.0), 1.0), dd.Player((-3.0, -3.0), (0.0, 0.0), 2.0), 1.0)
a0 = (g.attacker.position, g.attacker.velocity, g.attacker.max_accel)
d0 = (g.defender.position, g.defender.velocity, g.defender.max_accel)
print("ready", flush=True)
# 4e7 steps of an attacker at rest chased by pure pursuit with zero radii: minutes of work
_core.simulate_plans(a0, d0, 1.0, (0.0, 0.0), "attacker", "pure_pursuit", np.zeros((1, 1)), np.zeros((1, 1)),
                     400.0, 1e-5, 0.0, 0.0, 400.0, 0)
print("finished", flush=True)
"""


@pytest.mark.skipif(os.name == "nt", reason="POSIX signals")
def test_long_simulation_stops_on_ctrl_c():
    from interrupting import interrupt_after

    elapsed, out, err = interrupt_after(INTERRUPT_SCRIPT, 1.0, timeout=30.0)
    assert "finished" not in out
    assert "KeyboardInterrupt" in err
    assert elapsed < 1.0, f"took {elapsed:.2f} s to stop"


CALLABLE_INTERRUPT_SCRIPT = r"""
import dampedra as dd
g = dd.Game(dd.Player((3.0, 3.0), (0.0, 0.0), 1.0), dd.Player((-3.0, -3.0), (0.0, 0.0), 2.0), 1.0)
print("ready", flush=True)
# an attacker at rest (a Python callable) chased by pure pursuit with zero radii: minutes
dd.simulate(g, lambda s: (0.0, 0.0), "pure_pursuit", dt=1e-5, capture_radius=0.0, t_max=400.0)
print("finished", flush=True)
"""


def test_a_game_of_a_callable_stops_on_ctrl_c():
    """The core's loop with a Python callable stops at Ctrl-C as Python code does: the
    KeyboardInterrupt is raised in the callable's next call."""
    from interrupting import interrupt_after

    elapsed, out, err = interrupt_after(CALLABLE_INTERRUPT_SCRIPT, 1.0, timeout=30.0)
    assert "finished" not in out
    assert "KeyboardInterrupt" in err
    assert elapsed < 1.0, f"took {elapsed:.2f} s to stop"
