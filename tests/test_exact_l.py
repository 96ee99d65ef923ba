"""The package's feasible terminal points along L against the exact pair-flip trace of
tests/reference/pair_flip.py (issue 20: ``Solution.certified`` was sometimes wrong
because the solver decided feasibility along L on 48 samples).

The trace samples both branches of L densely, evaluates the pair-flip rule of
docs/theory: Feasible terminal points at every sample (the coinciding pair of roots
ordered both ways), refines every change of kind to 1e-13 relative in t (the events),
and minimises the distance to the target on every feasible run and at its ends.  It is
independent of the package (NumPy only; tests/test_reference.py checks it against the
40-digit roots, the l_value oracle and the slow classifier's probe labels).

1. the two reproducers of the issue: the package's value is the trace's, and the slow
   labels around the package's terminal point hold a winning label and CAPTURE;
2. random states (ordinary and fast attackers): a certified defender-win solution is
   never farther than the trace's nearest feasible point of L (the package minimises
   over a superset of L's feasible points, so a certified value above it is wrong);
3. the events along L that the package lists (``Game.feasible_runs``) against the
   trace's, on states where L crosses the attacker's B_I, the defender's B_II and the
   T*(u_hat) jump curve.
"""

from __future__ import annotations

import functools
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from conftest import game_of
from reference import ADR, CAPTURE, R_III, describe, probe_circle, reaching_times, scale_of, slow_labels, state
from reference import pair_flip as PF
from reference.cases import behind_states, exact_l_states

# --------------------------------------------------------------------------------------
# 1. the reproducers of issue 20
# --------------------------------------------------------------------------------------

# the old package: 1.5521403509 (t = 2.150512, certified); the nearer feasible point is
# the corner at 1.5507204807 (t = 2.1326788) where L (branch 0) meets the attacker's
# B_I: the L points of t in (2.13079, 2.13268) lie in a pocket of the attacker's MRR
# (early roots near t = 0.076, ADR on both sides)
R1 = state([0.9932341178471713, 1.418409333220926], [0.6640257613867857, 1.3965446283237273], 1.0,
           [0.14336036459018953, 1.3891946256779457], [-0.8529767369834422, -0.8633341022022379], 1.5, 1.0,
           target=[0.07224070431362839, 0.3096270348357497])
R1_VALUE, R1_T = 1.5507204807253772, 2.1326787645639618

# the old package: 1.000670 (certified); the nearest feasible point is the corner at
# 0.8132735350 (branch 0, t = 6.8645924), next to a stretch of L interior to W,
# t in (6.8645924, 6.8665905) (the issue quoted (6.86432, 6.86656); the slow labels on
# circles of radius 1e-6 x scale around L's points confirm the trace's ends: mixed ADR/capture
# at 6.86458 and 6.8666, all ADR at 6.8646 and 6.86656), where L crosses the attacker's
# B_I twice (an early pair of its roots near t = 0.0585)
R2 = state([-0.6081893480642423, 0.8530132662108162], [-6.348256524760433, 2.2746771182725087], 1.0,
           [0.004361643205490545, -1.9831735138615385], [1.2873019878123868, -1.6006259007869155],
           1.0594677288494976, 1.4733041570086507, target=[-0.3592026680016537, 0.4362925430086529])
R2_VALUE, R2_T = 0.8132735350290266, 6.864592386646618

REPRODUCERS = {"R1": (R1, R1_VALUE, R1_T), "R2": (R2, R2_VALUE, R2_T)}


@functools.lru_cache(maxsize=None)
def _trace(name, n=PF.N_TRACE):
    """Both traces (with R_III, without) of a named state, once per run."""
    st = REPRODUCERS[name][0] if name in REPRODUCERS else EVENT_STATES[name]
    return PF.trace_both(st, n=n)


@pytest.mark.parametrize("name", sorted(REPRODUCERS))
def test_reproducer_trace_is_the_corner(name):
    """The trace's nearest feasible point of each reproducer: the corner above, the same
    with and without R_III (no R_III bounds L here), and at a run's end."""
    st, value, t = REPRODUCERS[name]
    full, adr = _trace(name)
    for tr in (full, adr):
        assert abs(tr.value - value) <= 1e-9 and abs(tr.t - t) <= 1e-9 * t, (tr.value, tr.t)
        assert tr.kind == "ADR" and tr.branch == 0 and not tr.noisy
        assert any(r.branch == 0 and tr.t in (r.t0, r.t1) for r in tr.runs)


@pytest.mark.parametrize("r_iii", [True, False], ids=["with_r_iii", "adr_only"])
@pytest.mark.parametrize("name", sorted(REPRODUCERS))
def test_reproducer_value_and_terminal_point(name, r_iii):
    """The package's value is the trace's (1e-7), and its terminal point lies on the
    boundary of the winning region: the slow labels on a circle of radius 1e-6 (times
    the state's scale) around it hold a winning label (ADR or R_III) and CAPTURE.  The
    old package failed both (1.55214 and 1.00067, both certified)."""
    st, _, _ = REPRODUCERS[name]
    full, adr = _trace(name)
    tr = full if r_iii else adr
    sol = game_of(st).solve(include_r_iii=r_iii)
    assert sol.winner == "defender"
    assert abs(sol.value - tr.value) <= 1e-7, (sol.value, tr.value, sol.certified, sol.caveats)
    lab = slow_labels(st, probe_circle(np.array(sol.terminal_point), 1e-6 * scale_of(st), 32), r_iii=r_iii)[0]
    assert (lab != CAPTURE).any() and (lab == CAPTURE).any(), np.bincount(lab, minlength=4)


# --------------------------------------------------------------------------------------
# 2. random states: a certified value is never above the trace
# --------------------------------------------------------------------------------------

N_RANDOM = 250
N_RANDOM_SLOW = 5000
N_TRACE_RANDOM = 1500  # samples per piece of each branch in the default tier


def _compare(args):
    """Both solves of one state against both traces (runs in a worker)."""
    st, n = args
    game = game_of(st)
    sols = {r_iii: game.solve(include_r_iii=r_iii) for r_iii in (True, False)}
    if not any(s.winner == "defender" and s.certified for s in sols.values()):
        return []  # nothing to compare: the trace is skipped
    full, adr = PF.trace_both(st, n=n)
    rows = []
    for r_iii, tr in ((True, full), (False, adr)):
        sol = sols[r_iii]
        rows.append(dict(r_iii=r_iii, winner=sol.winner, certified=bool(sol.certified), value=float(sol.value),
                         trace=tr.value, t=tr.t, noisy=bool(tr.noisy), caveats=sol.caveats, state=describe(st)))
    return rows


def _run(states, n):
    workers = min(2, os.cpu_count() or 1)
    with ProcessPoolExecutor(workers) as ex:
        return [r for rows in ex.map(_compare, [(st, n) for st in states], chunksize=8) for r in rows]


def _check_random(states, n, min_compared):
    rows = _run(states, n)
    report, failures = {}, []
    for r_iii in (True, False):
        sel = [r for r in rows if r["r_iii"] == r_iii and r["winner"] == "defender" and r["certified"]
               and not r["noisy"]]
        above = [r for r in sel if r["value"] > r["trace"] + 1e-7]
        # the converse, not a failure: the package nearer than the trace's nearest point of
        # L (R_III bounded elsewhere, or a feasible stretch of L the trace's samples missed)
        below = [r for r in sel if r["value"] < r["trace"] - 1e-6]
        worst = max((r["value"] - r["trace"] for r in sel if np.isfinite(r["trace"])), default=-np.inf)
        noisy = sum(r["noisy"] for r in rows if r["r_iii"] == r_iii)
        report["with_r_iii" if r_iii else "adr_only"] = dict(compared=len(sel), worst_above=worst, above=len(above),
                                                             below=len(below), noisy_traces=noisy)
        failures += [(r_iii, r) for r in above]
        assert len(sel) >= min_compared, (r_iii, len(sel))
    print("exact L comparison:", report)
    assert not failures, "certified values above the exact trace of L:\n" + "\n".join(
        f"{r['state']} (include_r_iii={r_iii}): package {r['value']!r}, trace {r['trace']!r} (t = {r['t']})"
        for r_iii, r in failures[:10])
    return report


N_BEHIND = 25  # states rich in R_III (a fast defender behind a slow attacker) in the default tier


def test_certified_values_are_not_above_the_exact_trace():
    """250 states of ``exact_l_states(0, 250)`` (ordinary and fast attackers, u_D in
    {1.5, 2, 3}, mu in {0, 0.5, 1, 2}) and 25 rich in R_III (199 certified defender wins
    compared): every certified defender-win value, with R_III and without, is within 1e-7
    of the trace's nearest feasible point of L or nearer.  (The old package failed here:
    state 36 of this seed, certified at 1.108918 where the trace has 1.108136; 3 of the
    first 1000 states of the seed, 0.4 % of the certified defender wins.) The 5,000-state
    version is in the slow tier."""
    _check_random(exact_l_states(0, N_RANDOM) + behind_states(1, N_BEHIND), N_TRACE_RANDOM, min_compared=180)


@pytest.mark.slow
def test_certified_values_are_not_above_the_exact_trace_large():
    _check_random(exact_l_states(1, N_RANDOM_SLOW) + behind_states(2, N_RANDOM_SLOW // 10), 3000,
                  min_compared=3000)


# states of exact_l_states(0, 1000) (36, 781, 782) where the old package certified a value
# above the trace's (1.1089175401 against 1.1081355028, 36.5135867612 against
# 36.5102353352, 2.2883590432 against 2.2879984413): each nearest point is a corner where
# L (branch 0) meets the attacker's B_I, as in the reproducers
OLD_ERRORS = {
    "seed0_36": state([0.2187859889352313, 0.8448887803757161], [-1.2776741023099587, 0.3966803403537584], 1.0,
                      [0.9933362044496503, -1.3752024000527405], [-0.303360849610521, -0.6549278812171327], 1.5, 0.0,
                      target=[0.7462671750118051, 0.43111428624093096]),
    "seed0_781": state([-0.8163761393407574, -0.3280412487546607], [-9.13341824711248, -27.743635929717364], 1.0,
                       [0.06329329167683125, -0.7175353211580985], [1.3047013747713248, 0.09940083371739479], 1.5,
                       0.5, target=[-0.12560802778476976, 1.4797947746239366]),
    "seed0_782": state([0.09249744420967496, -0.18306205102042603], [1.993648554576817, -2.766197589110973], 1.0,
                       [2.3431441836756624, 1.633025028431028], [0.9616523959144216, -0.8962889191968553], 1.5, 1.0,
                       target=[0.6114639669674693, 1.1619837150811798]),
}
OLD_ERROR_TRACE = {"seed0_36": 1.1081355027825688, "seed0_781": 36.51023533521762, "seed0_782": 2.2879984413147634}


# a state of the slow tier (exact_l_states(1, 5000)) with a fast attacker (|v_A| = 21.4,
# mu = 0.5): the nearest feasible point is the corner 7.6e-6 after the start of L's only
# piece (the external tangency at t = 9.1892088095), where the branch moves like the
# square root of the time from the tangency, so the value changes 150 times faster than
# t there.  The corner is where an early pair of the attacker's roots (t = 2.1718,
# 2.1719) vanishes (L crosses its B_I), at t = 9.1892164320767: the 40-digit reference
# has three attacker roots at t (1 - 1e-12) and one at t (1 + 1e-12).  (A solver whose
# event lies 1.5e-9 later, 1.7e-10 relative, is 2.4e-7 farther from the target.)
NEAR_TANGENCY = state([0.6382443992780076, 2.360999491452696], [21.387347052536352, -0.48150668794523716], 1.0,
                      [0.39541835965380134, -1.0002513335594003], [-0.2482051850813158, -0.7743543645102613], 2.0,
                      0.5, target=[-1.1342384927138678, -0.27712309665547963])


def test_corner_next_to_a_tangency():
    """NEAR_TANGENCY: the trace's corner (value 29.7606348176, t = 9.1892164320768) is
    confirmed by the 40-digit roots on both sides, and the package's value, certified or
    not, is within 1e-7 of it."""
    st = NEAR_TANGENCY
    full, adr = PF.trace_both(st)
    t = full.t
    assert abs(full.value - 29.760634817634937) <= 1e-9 and abs(t - 9.189216432076984) <= 1e-12 * t
    assert adr.value == full.value and full.pieces[0][0] < t < full.pieces[0][0] * (1 + 1e-6)
    counts = []
    for tt in (t * (1 - 1e-12), t * (1 + 1e-12)):
        x = PF.l_point(st, [tt], 0)[0]
        counts.append(int(reaching_times(st["xa"], st["va"], st["ua"], st["mu"], x[None]).count[0]))
    assert counts == [3, 1], counts
    for r_iii in (True, False):
        sol = game_of(st).solve(include_r_iii=r_iii)
        assert abs(sol.value - full.value) <= 1e-7, (r_iii, sol.value, full.value, sol.terminal_time)


@pytest.mark.parametrize("name", sorted(OLD_ERRORS))
def test_states_the_old_package_certified_wrongly(name):
    """The three states above: the trace's value (a corner at the attacker's B_I), and
    the package's, with R_III and without, within 1e-7 of it (the old package was
    3.6e-4 to 3.4e-3 farther, certified)."""
    st = OLD_ERRORS[name]
    full, adr = PF.trace_both(st)
    assert abs(adr.value - OLD_ERROR_TRACE[name]) <= 1e-9 * OLD_ERROR_TRACE[name]
    for r_iii, tr in ((True, full), (False, adr)):
        assert tr.value == adr.value
        sol = game_of(st).solve(include_r_iii=r_iii)
        assert sol.winner == "defender" and abs(sol.value - tr.value) <= 1e-7, (r_iii, sol.value, tr.value)


# --------------------------------------------------------------------------------------
# 3. events along L against Game.feasible_runs
# --------------------------------------------------------------------------------------

# States whose L crosses the curves that bound feasible runs, found by tracing 400
# states of reference.cases.exact_l_states(100, 400) and 600 of behind_states(101, 300),
# behind_states(202, 300) (n = 1500) and labelling each event with
# pair_flip.event_cause (what changes between t (1 - 1e-9) and t (1 + 1e-9)).  Their
# events with R_III, (branch, t, kind before -> after, cause), at n = 3000:
EVENT_STATES = {
    # exact_l_states(100, 400)[63]:
    #   (0, 0.445812060, ADR -> MRR, defender_b_ii: a pair (t_D2, t_D3) appears),
    #   (0, 0.648565873, MRR -> ADR, defender_b_ii_at_t: t = t_D2 = t_D3),
    #   (1, 0.608771758, ADR -> None, attacker_b_i), (1, 0.787858221, None -> ADR, attacker_b_i)
    "generic_63": state([1.0451148362708278, -0.04258066475005974], [0.7760636327395105, 0.25375032137231135], 1.0,
                        [1.1473610981616815, 0.6671108841855916], [0.7224583319073683, -1.930023786048495], 1.5, 2.0,
                        target=[1.0091526672696407, 0.07161250179801337]),
    # exact_l_states(100, 400)[246]:
    #   (0, 0.578606734, MRR -> ADR, defender_b_ii_at_t), (0, 0.707080860, ADR -> None, attacker_b_i_at_t),
    #   (1, 0.584543070, MRR -> ADR, defender_b_ii_at_t), (1, 0.922994600, ADR -> None, attacker_b_i_at_t)
    "generic_246": state([-2.0815803181435197, 0.2423939635933781], [-0.5053878604183256, 2.4634634081207487], 1.0,
                         [-2.1089695783388955, 1.101515904016014], [-0.9152817724079049, 1.3147212251464366], 2.0,
                         1.0, target=[-1.4608563182021155, -0.3236062688641048]),
    # behind_states(101, 300)[65]:
    #   (0, 0.197451624, MRR -> None, attacker_b_i), (0, 0.199032413, None -> MRR, attacker_b_i),
    #   (0, 0.440233772, MRR -> ADR, defender_b_ii_at_t), (1, 0.183171506, MRR -> ADR, t_star_jump),
    #   (1, 0.241731033, ADR -> MRR, t_star_jump), (1, 0.355652793, MRR -> ADR, defender_b_ii)
    "behind_65": state([-0.03552274957311002, 0.3077587505191119], [-0.006421645916644131, -0.1171581969551427], 1.0,
                       [0.039220525190729286, 0.532151163856362], [-0.1890707443469332, -1.3233459287925342],
                       2.3013541543727847, 1.0919120920423704),
    # behind_states(202, 300)[196]:
    #   (0, 0.231448526, ADR -> None, attacker_b_i), (0, 0.233953814, None -> ADR, attacker_b_i),
    #   (0, 0.259430957, ADR -> MRR, t_star_jump), (0, 0.560739011, MRR -> ADR, defender_b_ii_at_t),
    #   (1, 0.330345747, ADR -> MRR, t_star_jump), (1, 0.460746783, MRR -> ADR, defender_b_ii)
    "behind_196": state([0.29960231070633947, -0.1652039724332018], [-0.1360791889229783, 0.08217679170877695], 1.0,
                        [0.575375834721457, -0.38436033005253073], [-1.3315010622909718, 0.7854156398967302],
                        2.1459669948361606, 0.7040704725198532),
    # behind_states(202, 300)[143]: the attacker's B_I four times on branch 0 (an early
    # pocket, MRR -> None -> MRR twice, t in (0.16626, 0.17009), (0.19248, 0.19434)), and
    #   (1, 0.164019394, MRR -> ADR, t_star_jump), (1, 0.189718992, ADR -> MRR, t_star_jump)
    "behind_143": state([-0.09399502958936073, -0.21973595213573763], [0.006740118773938954, 0.1384027758860792],
                        1.0, [-0.19405400896240602, -0.5061852194428871], [0.4508208552842705, 1.8086358482440876],
                        2.189467654920027, 0.6672008316174962),
    # the first reproducer: (0, 2.130794867, ADR -> None, attacker_b_i),
    # (0, 2.132678765, None -> ADR, attacker_b_i)
    "R1": R1,
}

EVENT_CAUSES = {
    "generic_63": ["defender_b_ii", "defender_b_ii_at_t", "attacker_b_i", "attacker_b_i"],
    "generic_246": ["defender_b_ii_at_t", "attacker_b_i_at_t", "defender_b_ii_at_t", "attacker_b_i_at_t"],
    "behind_65": ["attacker_b_i", "attacker_b_i", "defender_b_ii_at_t", "t_star_jump", "t_star_jump",
                  "defender_b_ii"],
    "behind_196": ["attacker_b_i", "attacker_b_i", "t_star_jump", "defender_b_ii_at_t", "t_star_jump",
                   "defender_b_ii"],
    "behind_143": ["attacker_b_i"] * 4 + ["t_star_jump"] * 2,
    "R1": ["attacker_b_i", "attacker_b_i"],
}


@pytest.mark.parametrize("name", sorted(EVENT_STATES))
def test_event_states_are_what_the_comments_say(name):
    """The trace's events of each event state and their causes (reference only), and
    their kinds on both sides by the slow classifier: at t (1 -/+ d), d = 1e-4, the
    slow labels on a circle of radius 1e-3 d^2 times the scale around the point of L
    hold R_III where the kind is MRR, ADR and CAPTURE without R_III where it is ADR,
    neither where it is None.  (The radius is below d^2: where L meets an MRR boundary
    at its own double root it touches that boundary to second order, and a larger
    circle straddles the boundary instead of L.)"""
    st = EVENT_STATES[name]
    full, _ = _trace(name)
    assert not full.noisy
    causes = [PF.event_cause(st, e[0], e[1], tstar=full.t_star)["causes"] for e in full.events]
    assert [c[0] for c in causes] == EVENT_CAUSES[name], causes
    assert all(len(c) == 1 for c in causes), causes
    code = {None: 0, "ADR": 1, "MRR": 2}
    sc = scale_of(st)
    d = 1e-4
    for br, t, before, after in full.events:
        P = PF.l_point(st, np.array([t * (1 - d), t * (1 + d)]), br)
        circ = np.stack([probe_circle(p, 1e-3 * d * d * sc, 32) for p in P])
        lab = slow_labels(st, circ, r_iii=True, tstar=full.t_star)[0]
        seen = [2 if (lb == R_III).any() else 1 if (lb == ADR).any() and (lb == CAPTURE).any() else 0 for lb in lab]
        assert seen == [code[before], code[after]], (name, br, t, before, after, seen)


def _package_l_events(runs, pieces, tol=1e-9):
    """(branch, t) of the run ends on L that are not ends of L's pieces."""
    ends = [a for a, b in pieces] + [b for a, b in pieces]
    out = []
    for r in runs:
        if r.curve not in ("L0", "L1"):
            continue
        for t in (r.t0, r.t1):
            if not any(abs(t - e) <= tol * max(1.0, abs(e)) for e in ends):
                out.append((int(r.curve[1]), float(t)))
    return out


def test_branch_numbering_matches_l_curve():
    """The package's L0 / L1 are the reference's branches 0 / 1 (left and right of the
    line from the attacker's isochrone centre to the defender's)."""
    st = R1
    L = game_of(st).l_curve(64)
    ok = np.all(np.isfinite(L.points), axis=(0, 2))
    for br in (0, 1):
        want = PF.l_point(st, L.times[ok], br)
        assert np.allclose(L.points[br, ok], want, rtol=0, atol=1e-12 * scale_of(st))


@pytest.mark.parametrize("name", sorted(EVENT_STATES))
def test_l_events_match_the_trace(name):
    """Every L event that the package lists (a feasible run's end that is not an end of
    a piece of L) is a change of kind in the trace, within 1e-8 relative in t, and the
    trace finds no change of kind that the package does not list; the runs agree in
    kind and in both ends."""
    st = EVENT_STATES[name]
    full, _ = _trace(name)
    runs = game_of(st).feasible_runs(include_r_iii=True)
    pkg = _package_l_events(runs, full.pieces)
    mine = [(e[0], e[1]) for e in full.events]
    # a package event the trace does not list must still be a change of kind by the
    # reference's own test on both sides: the trace's samples can step over a stretch
    # shorter than their spacing (behind_65: an interior stretch of L0 on
    # t in (0.2233661, 0.2233766), 1.1e-5 long, labelled R_I inside by the classifier)
    missed = []
    for br, t in pkg:
        k = PF.kinds_at(st, [t * (1 - 1e-8), t * (1 + 1e-8)], br, True, full.t_star)
        assert k[0] != k[1], (name, br, t, k)
        if not any(b == br and abs(te - t) <= 1e-8 * t for b, te in mine):
            missed.append((br, t))
    assert len(missed) <= 2, (name, missed, mine)
    for br, t in mine:
        assert any(b == br and abs(tp - t) <= 1e-8 * t for b, tp in pkg), (name, br, t, pkg)
    if missed:
        return
    l_runs = sorted((int(r.curve[1]), r.t0, r.t1, r.kind) for r in runs if r.curve in ("L0", "L1"))
    want = sorted((r.branch, r.t0, r.t1, r.kind) for r in full.runs)
    assert len(l_runs) == len(want), (l_runs, want)
    for (b1, a1, c1, k1), (b2, a2, c2, k2) in zip(l_runs, want):
        assert b1 == b2 and k1 == k2, (l_runs, want)
        assert abs(a1 - a2) <= 1e-8 * a2 and abs(c1 - c2) <= 1e-8 * c2, (l_runs, want)
