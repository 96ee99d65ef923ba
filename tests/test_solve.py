"""Solving a game state (docs/theory: Feasible terminal points) against independent oracles.

Nothing below asks the package for the answer it is tested on. The references come from
tests/reference (NumPy and mpmath, written from docs/theory.md up to the certificate;
it never imports the package):

* ``slow_labels`` (reference/regions.py): the labels of docs/theory: Dominance regions
  (ADR = R_I or R_II, and R_III) from the float64 root family ``family_roots``, which
  samples dF/dt densely, so a pair of roots closer together than the grid step is not
  missed; R_I by a dense path check (``earliest_safe_root``) where needed.
* ``l_value`` (reference/l_trace.py): the curve L traced in closed form as circle-circle
  intersections of the two full-thrust isochrones, every local minimum of the distance
  to the target refined by golden section; the nearest one bordering the ADR.
* ``grid_value`` (reference/l_trace.py): a zooming search (rays from the target, marched
  and multisected, zoomed in angle around the best ray) for the nearest point labelled
  ADR or R_III by ``slow_labels``.
* ``hamiltonian_of``: the Theorem 4 check recomputed from docs/theory: The Theorem 4 check.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import dampedra
from conftest import assert_clean_error, game_of
from conftest import paper_case_state as case_state
from reference import (
    ADR,
    CAPTURE,
    R_III,
    describe,
    earliest_safe_root,
    grid_value,
    hamiltonian_of,
    l_points,
    l_value,
    on_adr_boundary,
    pair_flip,
    path_margin,
    phi_np,
    probe_circle,
    root_index,
    scale_of,
    slow_labels,
    state,
    t_star_of,
    tangencies,
)

# --------------------------------------------------------------------------------------
# random game states
# --------------------------------------------------------------------------------------


def _unit_vec(rng):
    a = rng.uniform(0.0, 2.0 * np.pi)
    return np.array([np.cos(a), np.sin(a)])


def generic_state(rng):
    """Generic states: both players anywhere, random target near the origin."""
    ua = rng.uniform(0.3, 1.0)
    return state(rng.normal(size=2), 0.7 * rng.normal(size=2), ua, rng.normal(size=2), 0.7 * rng.normal(size=2),
                 ua * rng.uniform(1.2, 3.0), 0.0 if rng.uniform() < 0.2 else rng.uniform(0.2, 2.0),
                 0.5 * rng.normal(size=2))


def near_case_2(rng, s=0.5):
    """Paper case 2 perturbed: a fast defender just behind a slow attacker, target ahead."""
    c2 = case_state(2)
    return state(c2["xa"] + s * 0.03 * rng.normal(size=2), c2["va"] + s * 0.05 * rng.normal(size=2), 1.0,
                 c2["xd"] + s * 0.03 * rng.normal(size=2), c2["vd"] + s * 0.1 * rng.normal(size=2),
                 2.0 + s * rng.uniform(-0.2, 0.3), 1.0 + s * rng.uniform(-0.2, 0.2))


def behind_state(rng):
    """A fast defender just behind a slow attacker, the target ahead of both (any direction)."""
    n_ = _unit_vec(rng)
    perp = np.array([-n_[1], n_[0]])
    xa = -rng.uniform(0.2, 0.6) * n_ + rng.uniform(-0.1, 0.1) * perp
    va = rng.uniform(0.0, 0.15) * n_ + 0.03 * rng.normal(size=2)
    xd = xa - rng.uniform(0.2, 0.45) * n_ + rng.uniform(-0.15, 0.15) * perp
    vd = rng.uniform(1.2, 2.0) * n_ + 0.1 * rng.normal(size=2)
    return state(xa, va, 1.0, xd, vd, rng.uniform(1.8, 2.4), rng.uniform(0.6, 1.4))


def attacker_near_state(rng):
    """The attacker near the target, the defender farther away: the target often in R_I."""
    ua = rng.uniform(0.5, 1.0)
    return state(rng.uniform(0.2, 1.0) * _unit_vec(rng), rng.uniform(0.0, 1.5) * _unit_vec(rng), ua,
                 rng.uniform(0.4, 2.0) * _unit_vec(rng), rng.uniform(0.0, 1.5) * _unit_vec(rng),
                 ua * rng.uniform(1.2, 2.5), 0.0 if rng.uniform() < 0.2 else rng.uniform(0.2, 2.0))


def target_label_is_clear(st, label, r_iii):
    """Every point of a small circle around the target has the same slow label."""
    pr = probe_circle(st["target"], 1e-6 * scale_of(st))
    return bool(np.all(slow_labels(st, pr, r_iii=r_iii)[0] == label))


# --------------------------------------------------------------------------------------
# (a) the ADR-only value against the NumPy trace of L
# --------------------------------------------------------------------------------------


def _check_l_trace(seed, n_states):
    rng = np.random.default_rng(seed)
    errs, ambiguous, attacker_side, mismatched = [], 0, 0, []
    same_kind_h, mixed, interior, corners = [], 0, 0, 0
    while len(errs) < n_states:
        st = generic_state(rng)
        sol = game_of(st).solve(include_r_iii=False)
        lab = int(slow_labels(st, st["target"][None], r_iii=False)[0][0])
        if lab == ADR or sol.winner == "attacker":
            # not a defender-winning state; both must say so unless the target is on a boundary
            attacker_side += 1
            if (lab == ADR) != (sol.winner == "attacker") and target_label_is_clear(st, lab, False):
                mismatched.append(f"{describe(st)}: slow label {lab}, package {sol.winner}")
            continue
        ref = l_value(st)
        assert ref is not None, f"{describe(st)}: no point of L borders the ADR"
        value, t, x, clear, nxt, skipped = ref
        interior += skipped
        if not clear:
            ambiguous += 1
            continue
        assert sol.winner == "defender" and sol.strategy == "ADR", describe(st)
        tp = np.array(sol.terminal_point)
        if sol.value < value - 1e-6 and on_adr_boundary(st, tp):
            # a corner: the end of a part of L that bounds the ADR, nearer than every
            # bounding local minimum (the oracle looks at local minima only)
            corners += 1
            continue
        err = abs(sol.value - value)
        errs.append(err)
        assert err <= 1e-6, f"{describe(st)}: package value {sol.value!r}, L trace {value!r} (t = {t})"
        if nxt > value + 1e-6:  # a unique nearest point: the same point, the same time
            assert np.hypot(*(tp - x)) <= 1e-6 * scale_of(st), f"{describe(st)}: {tp} vs {x}"
            assert abs(sol.terminal_time - t) <= 1e-6 * (1.0 + t), describe(st)
        # index pair at the oracle's terminal point, where the roots are separated
        _, ta, td = slow_labels(st, x[None], r_iii=False)
        ja, ga = root_index(ta[0], t)
        jd, gd = root_index(td[0], t)
        if min(ga, gd) > 1e-6:
            assert sol.index_pair == (ja, jd), f"{describe(st)}: index pair {sol.index_pair}, expected {(ja, jd)}"
        # Theorem 4 check recomputed from docs/theory: The Theorem 4 check at the solution's own terminal point
        H, mag = hamiltonian_of(st, tp, sol.terminal_time)
        assert abs(sol.hamiltonian - H) <= 1e-9 * (1.0 + mag), f"{describe(st)}: H {sol.hamiltonian!r}, expected {H!r}"
        if (ja == 2) == (jd == 2):
            same_kind_h.append(abs(sol.hamiltonian) / (1.0 + mag))
        else:
            mixed += 1
    assert not mismatched, "outcome differs from the slow classifier:\n" + "\n".join(mismatched[:10])
    assert ambiguous <= 0.05 * n_states, f"{ambiguous} ambiguous states"
    assert attacker_side > 0
    assert max(same_kind_h) < 1e-9, max(same_kind_h)
    # the first release's rule is wrong in a measurable share of states, corners are rare
    assert interior >= 0.02 * n_states, interior
    assert corners <= 0.25 * n_states, corners
    return max(errs), interior


def test_adr_value_matches_l_trace():
    """200 random defender-winning states (random target): ``solve(include_r_iii=False)``
    against the NumPy trace of L, value within 1e-6 (measured: ~1e-15).

    The oracle's terminal point is the nearest local minimum of the distance along L
    whose 1e-7 probe circle (relative to the state's scale) holds both ADR and capture
    points by the slow classifier (docs/theory: Feasible terminal points, item 1). States where that choice is
    ambiguous (ADR only on a 1e-5 circle) are skipped and counted. Nearer minima whose
    circle is all ADR (interior points, the first release's answer in about one state in
    ten) are skipped by the oracle; where the solver is nearer than every bounding
    minimum, its point must itself bound the ADR (a corner of the bounding part of L). The terminal
    point and time (where the nearest minimum is unique), the index pairs (where the
    roots are separated) and the Theorem 4 Hamiltonian (recomputed from docs/theory: The Theorem 4 check at the
    solution's terminal point; below 1e-9 for same-kind pairs) are checked too; the
    states met on the way whose target is in the ADR must be attacker wins."""
    assert _check_l_trace(11, 200)[0] <= 1e-6


# a state of test_adr_value_matches_l_trace_large where the attacker's B_I (its first two
# roots merge) seemed to bound the ADR next to L: within 1e-7 of L's points on
# t in (0.73641, 0.73660) the labels show capture across B_I, and the l_value oracle's
# minimum lay there, 9.6e-8 nearer than the solver's corner.  That was an artefact of the
# probe oracle (issue 20): L touches the attacker's MRR boundary to second order at the
# corner (t = 0.7366018192, where t itself is the attacker's double root: an event
# 'attacker_b_i_at_t' of reference.pair_flip), so a probe circle of radius r around L's
# points straddles B_I over a stretch of L that shrinks with r.  Measured with the slow
# labels (16 points) along branch 1: the nearest point of L whose probe circle is mixed is
# 9.56e-8, 6.54e-8 and 2.46e-8 nearer than the solver's at radii 2e-7, 2e-8 and 2e-9.  The
# exact pair-flip trace has no such stretch: its nearest feasible point is the corner,
# 1.2553193860154097 (t = 0.7366018191886, branch 1), 3.0e-13 from the first release's
# ADR-only value (1.2553193860157128; its value with R_III, 1.25543378, was farther).
B_I_BOUNDS_ADR = state([0.1465549724619132, -0.4319477701495798], [-1.4010714334815604, 0.3169968189154452],
                       0.6171778369607205, [-0.3491938766353314, -0.36104563798453765],
                       [-0.9141816582113772, 0.5335076610520102], 1.1744357632378108, 0.4357353998226424,
                       target=[0.19650311418342792, 0.8184473205886216])


@pytest.mark.parametrize("r_iii", [False, True], ids=["adr_only", "with_r_iii"])
def test_terminal_point_where_the_attackers_b_i_bounds_the_adr(r_iii):
    """The package against the exact pair-flip trace of L (reference.pair_flip) on
    B_I_BOUNDS_ADR: the value within 1e-9, the terminal point within 1e-9 of the
    state's scale (the trace's corner where L meets the attacker's B_I)."""
    st = B_I_BOUNDS_ADR
    full, adr = pair_flip.trace_both(st)
    tr = full if r_iii else adr
    assert abs(tr.value - 1.2553193860154097) <= 1e-12 and tr.branch == 1 and tr.kind == "ADR"
    sol = game_of(st).solve(include_r_iii=r_iii)
    assert abs(sol.value - tr.value) <= 1e-9, (sol.value, tr.value)
    assert np.hypot(*(np.array(sol.terminal_point) - tr.point)) <= 1e-9 * scale_of(st)


@pytest.mark.slow
def test_adr_value_matches_l_trace_large():
    assert _check_l_trace(12, 1500)[0] <= 1e-6


# --------------------------------------------------------------------------------------
# (b) the full value (R_III included) against a zooming search over the slow labels
# --------------------------------------------------------------------------------------


def _grid_states(seed, n_near, n_behind):
    rng = np.random.default_rng(seed)
    out = [case_state(2)] if seed == 21 else []
    while len(out) < n_near + (1 if seed == 21 else 0):
        out.append(near_case_2(rng))
    while len(out) < n_near + n_behind + (1 if seed == 21 else 0):
        out.append(behind_state(rng))
    return out


def _check_grid(states, min_states, min_mrr):
    done = mrr = 0
    worst = 0.0
    for st in states:
        game = game_of(st)
        if int(slow_labels(st, st["target"][None])[0][0]) != CAPTURE:
            continue
        sol = game.solve()
        adr_only = game.solve(include_r_iii=False)
        ref = l_value(st)
        assert ref is not None
        v_l = ref[0]
        v, lab, pt = grid_value(st, 1.05 * v_l + 0.01)
        done += 1
        worst = max(worst, abs(sol.value - v))
        assert sol.winner == "defender", describe(st)
        assert abs(sol.value - v) <= 1e-5, (
            f"{describe(st)}: package value {sol.value!r} ({sol.strategy}), zoomed search {v!r} (label {lab} at {pt})")
        assert abs(adr_only.value - v_l) <= 1e-6, describe(st)
        assert sol.value <= adr_only.value + 1e-12
        if lab == R_III and v < v_l - 1e-7:
            mrr += 1
            assert sol.strategy == "MRR", f"{describe(st)}: expected MRR (R_III at {pt}, value {v} < {v_l})"
            assert sol.attacker_thrust <= st["ua"]
        elif lab == ADR:
            assert sol.strategy == "ADR", f"{describe(st)}: expected ADR ({pt}), got {sol.strategy}"
    assert done >= min_states and mrr >= min_mrr, (done, mrr)
    return worst


def test_value_matches_zoomed_search_with_r_iii():
    """Paper case 2 and 13 states near it (a fast defender just behind a slow attacker,
    target ahead; 14 judged, 4 answered by R_III; the 100-state version is in the slow
    tier): the value is the distance from the target to the nearest point
    labelled ADR or R_III by the slow classifier (rays from the target, marched and
    multisected, zoomed 6 times by 8 in angle around the best), within 1e-5 (measured:
    ~1e-13), and the strategy kind agrees (MRR where the nearest point is R_III and
    nearer than L)."""
    _check_grid(_grid_states(21, 10, 3), 12, 3)


@pytest.mark.slow
def test_value_matches_zoomed_search_with_r_iii_large():
    _check_grid(_grid_states(22, 60, 40), 90, 20)


# --------------------------------------------------------------------------------------
# (c) attacker wins: the safe path to the target, integrated
# --------------------------------------------------------------------------------------


def _check_attacker_wins(seed, n_states):
    rng = np.random.default_rng(seed)
    done = 0
    worst_arrival = 0.0
    while done < n_states:
        st = attacker_near_state(rng)
        tstar = float(t_star_of(st, st["ua"])[0])
        ref = earliest_safe_root(st, st["target"], tstar)
        if ref is None or ref[1] < 1e-3:  # not R_I, or too close to call by sampling
            continue
        t_ref, _ = ref
        done += 1
        sol = game_of(st).solve()
        assert sol.winner == "attacker" and sol.strategy == "target", f"{describe(st)}: {sol}"
        assert sol.value == 0.0 and sol.terminal_point == tuple(st["target"])
        assert abs(sol.terminal_time - t_ref) <= 1e-9 * t_ref, f"{describe(st)}: {sol.terminal_time} vs {t_ref}"
        assert sol.attacker_thrust == st["ua"]
        e = np.array(sol.attacker_heading)
        assert abs(np.hypot(*e) - 1.0) < 1e-12
        # integrate (closed form, dense) the attacker's Normal path and the defender's disk
        tau = np.linspace(0.0, sol.terminal_time, 40001)
        _, p1, p2 = phi_np(tau, st["mu"])
        xa = st["xa"] + st["va"] * p1[:, None] + sol.attacker_thrust * e * p2[:, None]
        cd = st["xd"] + st["vd"] * p1[:, None]
        clearance = np.hypot(*(xa - cd).T) - st["ud"] * p2
        assert np.all(clearance > 0), f"{describe(st)}: path enters the defender's disk at tau = {tau[np.argmin(clearance)]}"
        arrival = float(np.hypot(*(xa[-1] - st["target"])))
        worst_arrival = max(worst_arrival, arrival)
        assert arrival <= 1e-9 * scale_of(st), f"{describe(st)}: misses the target by {arrival}"
    return worst_arrival


def test_attacker_wins_with_a_safe_path():
    """80 states whose target is in R_I by the slow classifier (dense path check with a
    clearance of at least 1e-3): outcome attacker_wins, strategy "target", the earliest
    safe root as terminal time, and the attacker's Normal path (the solution's heading
    and thrust, until terminal_time, 40,001 samples) stays strictly outside the defender's
    reachable disk and ends at the target."""
    _check_attacker_wins(31, 80)


@pytest.mark.slow
def test_attacker_wins_with_a_safe_path_large():
    _check_attacker_wins(32, 1000)


# --------------------------------------------------------------------------------------
# the paper's cases
# --------------------------------------------------------------------------------------


def test_paper_case_1_value(l_trace_case_1):
    game = dampedra.Game.paper_case(1)
    sol = game.solve()
    assert sol.winner == "defender" and sol.strategy == "ADR"
    assert abs(sol.value - 0.7789) < 1e-4
    assert abs(sol.value - l_trace_case_1[0]) < 1e-9
    # same-kind pair: the ADR headings are the saddle of H
    assert sol.index_pair == (0, 0)
    assert abs(sol.hamiltonian) < 1e-9


def test_paper_case_2_mrr_beats_adr():
    game = dampedra.Game.paper_case(2)
    sol = game.solve()
    adr = game.solve(include_r_iii=False)
    assert sol.strategy == "MRR" and adr.strategy == "ADR"
    assert sol.value < adr.value - 1e-4
    assert sol.attacker_thrust < 1.0 and sol.defender_thrust == 2.0
    # the ADR-only answer has a mixed pair (attacker entering, defender leaving: t_A = t_D2)
    ja, jd = adr.index_pair
    assert (ja == 2) != (jd == 2), adr.index_pair
    assert abs(adr.hamiltonian) > 1e-3
    H, _ = hamiltonian_of(case_state(2), np.array(adr.terminal_point), adr.terminal_time)
    assert abs(adr.hamiltonian - H) < 1e-9


def test_paper_case_3_terminal_point_in_r_ii():
    st = case_state(3)
    sol = game_of(st).solve()
    assert sol.winner == "defender" and sol.strategy == "ADR"
    assert sol.in_r_ii is True
    # independently: the ADR points next to the terminal point are not R_I (the attacker's
    # path to them crosses the defender's disk)
    x = np.array(sol.terminal_point)
    pr = probe_circle(x, 1e-6 * scale_of(st))
    tstar = float(t_star_of(st, st["ua"])[0])
    lab, ta, _ = slow_labels(st, pr, r_iii=False, tstar=tstar)
    assert (lab == ADR).any()
    for p, times in zip(pr[lab == ADR], ta[lab == ADR]):
        for t in times[np.isfinite(times)]:
            if t < tstar:
                g, _ = path_margin(st, p, t)
                assert g[1:].min() < 0


def test_case_1_is_not_in_r_ii():
    sol = dampedra.Game.paper_case(1).solve()
    assert sol.in_r_ii is False


# --------------------------------------------------------------------------------------
# Solution fields
# --------------------------------------------------------------------------------------


def _field_states():
    rng = np.random.default_rng(41)
    out = [case_state(1), case_state(2), case_state(3)]
    st = state((1.0, -0.1), (0.0, 0.0), 1.0, (1.2, 0.1), (-0.5, -1.0), 2.0, 0.0)  # case 1 undamped
    out.append(st)
    while len(out) < 8:
        st = attacker_near_state(rng)
        if game_of(st).solve().winner == "attacker":
            out.append(st)
    while len(out) < 14:
        out.append(generic_state(rng))
    return out


def same_solution(a, b):
    """Field-wise equality, NaN equal to NaN (the attacker-wins Hamiltonian)."""
    da, db = a.to_dict(), b.to_dict()
    return da == db


def _arrive(x0, v0, u, e, mu, t):
    _, p1, p2 = (float(v) for v in phi_np(np.array(t), mu))
    return np.asarray(x0) + np.asarray(v0) * p1 + u * np.asarray(e) * p2


@pytest.mark.parametrize("k", range(14))
@pytest.mark.parametrize("r3", [True, False])
def test_solution_fields(k, r3):
    st = _field_states()[k]
    game = game_of(st)
    sol = game.solve(include_r_iii=r3)
    assert same_solution(sol, dampedra.solve(game, r3))
    assert isinstance(sol, dampedra.Solution)
    assert sol.winner in ("defender", "attacker")
    assert sol.strategy in ("target", "ADR", "MRR")
    assert sol.attacker_wins is (sol.winner == "attacker")
    for name in ("value", "terminal_time", "attacker_thrust", "defender_thrust", "hamiltonian"):
        assert type(getattr(sol, name)) is float, name
    for name in ("terminal_point", "attacker_heading", "defender_heading"):
        v = getattr(sol, name)
        assert isinstance(v, tuple) and len(v) == 2 and all(type(c) is float for c in v), name
        assert all(math.isfinite(c) for c in v)
    assert isinstance(sol.index_pair, tuple) and all(type(j) is int for j in sol.index_pair)
    assert all(j in (0, 1, 2, 3) for j in sol.index_pair)
    assert type(sol.in_r_ii) is bool
    for h in (sol.attacker_heading, sol.defender_heading):
        assert abs(math.hypot(*h) - 1.0) < 1e-12
    assert abs(sol.attacker_heading_angle() - math.atan2(sol.attacker_heading[1], sol.attacker_heading[0])) < 1e-15
    assert abs(sol.defender_heading_angle() - math.atan2(sol.defender_heading[1], sol.defender_heading[0])) < 1e-15
    assert 0.0 < sol.attacker_thrust <= st["ua"] and sol.defender_thrust == st["ud"]
    tp = np.array(sol.terminal_point)
    assert sol.value == pytest.approx(float(np.hypot(*(tp - st["target"]))), rel=0, abs=1e-12)
    tol = 1e-9 * scale_of(st)
    # the attacker's Normal path (its thrust, its heading) reaches the terminal point at terminal_time
    xa = _arrive(st["xa"], st["va"], sol.attacker_thrust, sol.attacker_heading, st["mu"], sol.terminal_time)
    assert np.hypot(*(xa - tp)) <= tol
    if sol.winner == "attacker":
        assert sol.value == 0.0 and np.all(tp == st["target"])
        assert math.isnan(sol.hamiltonian)
    else:
        assert sol.strategy != "target"
        assert sol.terminal_time > 0.0
        xd = _arrive(st["xd"], st["vd"], sol.defender_thrust, sol.defender_heading, st["mu"], sol.terminal_time)
        assert np.hypot(*(xd - tp)) <= tol
        if sol.strategy == "ADR":
            assert sol.attacker_thrust == st["ua"]
            assert sol.terminal_time < float(t_star_of(st, st["ua"])[0]) + 1e-12
        else:
            assert r3 and sol.attacker_thrust < st["ua"]
            # the defender's disk leaves x_f at terminal_time: a root of its family, after tD1
            _, _, td = slow_labels(st, tp[None])
            assert sol.terminal_time > td[0, 0]
    d = sol.to_dict()
    s = json.dumps(d, allow_nan=False)
    back = json.loads(s)
    assert set(back) == set(sol.__dataclass_fields__) | {"certified"}
    assert back["certified"] == sol.certified and tuple(back["caveats"]) == sol.caveats
    assert back["value"] == sol.value and tuple(back["terminal_point"]) == sol.terminal_point
    assert tuple(back["index_pair"]) == sol.index_pair and back["in_r_ii"] == sol.in_r_ii
    assert back["winner"] == sol.winner and back["strategy"] == sol.strategy
    if math.isnan(sol.hamiltonian):
        assert back["hamiltonian"] is None
    else:
        assert back["hamiltonian"] == sol.hamiltonian


def test_field_states_cover_every_strategy():
    kinds = set()
    for st in _field_states():
        for r3 in (True, False):
            kinds.add(game_of(st).solve(include_r_iii=r3).strategy)
    assert kinds == {"target", "ADR", "MRR"}


# --------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("flag", [1, 0, 1.0, "yes", None, np.int64(1), [True]])
def test_include_r_iii_must_be_bool(flag):
    game = dampedra.Game.paper_case(1)
    with pytest.raises(TypeError) as ei:
        game.solve(include_r_iii=flag)
    assert_clean_error(ei)
    with pytest.raises(TypeError) as ei:
        dampedra.solve(game, flag)
    assert_clean_error(ei)


def test_include_r_iii_accepts_numpy_bool():
    game = dampedra.Game.paper_case(2)
    assert same_solution(game.solve(include_r_iii=np.bool_(False)), game.solve(include_r_iii=False))
    assert game.solve(include_r_iii=np.bool_(True)).strategy == "MRR"


# two consecutive states (dt = 0.005) of the closed-loop game of tests/test_simulate.py's
# large Nash tier (seed 1), players 0.014 and 0.007 apart, mu = 0
SHORT_PIECE = [
    state([1.168772834034114, 0.2097495433346163], [0.5790557148797625, 0.06519854069792115], 1.0,
          [1.182398408128013, 0.2078626447509235], [-0.7220477337735567, 0.22918685799939306], 2.7810780840756655, 0.0),
    state([1.1716738760859877, 0.21006444404426375], [0.5813611058698119, 0.06076174316107106], 1.0,
          [1.1787721407201575, 0.2090394267117176], [-0.7284592293686281, 0.24152592631825445], 2.7810780840756655,
          0.0),
]


@pytest.mark.parametrize("k", [0, 1])
def test_nearest_point_on_a_short_piece_of_l(k):
    """The isochrones touch at te1, cross until te2 = te1 + 1e-4 or so, separate and meet
    again from te3 ~ 0.7 to T*. The nearest L point bounding the ADR is on the short
    piece [te1, te2]: the answer is a point that bounds the ADR (probe circle part ADR,
    part not) and is at most the distance of any such L sample of the piece (to within
    1e-6 of the length scale: the bounding parts there are ~1e-8 long)."""
    st = SHORT_PIECE[k]
    te = tangencies(st, "external")
    assert te.size == 3 and te[1] - te[0] < 1e-3 * (te[2] - te[0])
    ts = float(tangencies(st, "internal")[0])
    tt = np.linspace(te[0], te[1], 201)
    L = l_points(st, tt)
    ub = np.inf
    r = 1e-8 * scale_of(st)
    for br in range(2):
        for x in L[br]:
            lab = slow_labels(st, probe_circle(x, r), r_iii=False, tstar=ts)[0]
            if 0 < (lab == ADR).sum() < lab.size:
                ub = min(ub, float(np.hypot(*(x - st["target"]))))
    assert ub < np.inf
    for r3 in (False, True):
        sol = game_of(st).solve(include_r_iii=r3)
        assert sol.winner == "defender"
        tp = np.array(sol.terminal_point)
        lab = slow_labels(st, probe_circle(tp, r), r_iii=False, tstar=ts)[0]
        assert 0 < (lab == ADR).sum() < lab.size, f"{tp} does not bound the ADR"
        # the bounding parts of the piece are shorter than 1e-6 of it: the solver's samples
        # meet them to within 1e-6 of the length scale
        assert sol.value <= ub + 1e-6 * scale_of(st), (
            f"include_r_iii={r3}: value {sol.value!r}; boundary points of the short piece as near as {ub!r}")
