"""Feasible terminal points and the certificate (docs/theory: Feasible terminal points), against an independent brute
force.

The brute force never calls the solver: it marches rays from the target through the slow
NumPy classifier of tests/reference (docs/theory: Dominance regions, written out again, with its own root
finder), multisects the first point of the attacker's winning region W along each ray,
and zooms in angle around the best ray. From a target in the capture region C, the first
point of W along a ray is a point where C meets the ADR or a point of the closure of
R_III: exactly the feasible terminal points of docs/theory: Feasible terminal points (interior points of W, where L
crosses the ADR, are never first), except the edges of the ADR pockets bounded by the
attacker's B_I, which the attacker passes through but cannot stay in. Every disagreement
is explained by a named, measured cause.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

import dampedra
from conftest import game_of
from reference import (
    ADR,
    CAPTURE,
    R_III,
    describe,
    hamiltonian_of,
    l_value,
    probe_circle,
    scale_of,
    slow_labels,
    state,
    t_star_of,
)
from test_solve import behind_state, near_case_2

# --------------------------------------------------------------------------------------
# the brute force: rays from the target over the slow labels
# --------------------------------------------------------------------------------------


def _labels(st, pts, r_iii, tstar):
    return slow_labels(st, pts, r_iii=r_iii, tstar=tstar)[0]


def _first_hits(st, thetas, rho_max, nr, r_iii, tstar, rounds=10, sect=12, start=None):
    """First radius of W along each ray after ``start`` (marched at nr steps, multisected),
    inf if none; a hit where the ADR meets C across the attacker's MRR boundary (the
    attacker's root count changes: the edge of a pocket, docs/theory: Feasible terminal points) is stepped over and the
    march goes on behind it."""
    tgt = st["target"]
    m = thetas.size
    dirs = np.stack([np.cos(thetas), np.sin(thetas)], axis=1)
    r0 = np.zeros(m) if start is None else np.asarray(start, dtype=float)
    rho = np.full(m, np.inf)
    todo = np.arange(m)
    for _ in range(6):  # a ray crosses few pockets
        if todo.size == 0:
            break
        steps = np.arange(1, nr + 1) / nr
        rs = r0[todo, None] + (rho_max - r0[todo, None]) * steps[None, :]
        d = dirs[todo]
        lab = _labels(st, tgt + d[:, None, :] * rs[:, :, None], r_iii, tstar)
        hit = lab != CAPTURE
        # behind a pocket the march starts inside it: only hits after a capture sample
        seen_c = np.cumsum(~hit, axis=1) > 0
        hit &= seen_c if start is not None or r0[todo].any() else True
        has = hit.any(axis=1)
        todo, rs, d, hit = todo[has], rs[has], d[has], hit[has]
        if todo.size == 0:
            break
        first = np.argmax(hit, axis=1)
        r = np.arange(todo.size)
        lo = np.where(first > 0, rs[r, np.maximum(first - 1, 0)], r0[todo])
        hi = rs[r, first]
        frac = np.arange(1, sect) / sect
        for _ in range(rounds):
            mid = lo[:, None] + (hi - lo)[:, None] * frac
            w = _labels(st, tgt + d[:, None, :] * mid[:, :, None], r_iii, tstar) != CAPTURE
            anyw = w.any(axis=1)
            f = np.argmax(w, axis=1)
            lo, hi = (np.where(anyw, np.where(f > 0, mid[r, np.maximum(f - 1, 0)], lo), mid[:, -1]),
                      np.where(anyw, mid[r, f], hi))
        # the two sides of the hit (next to a corner of L and the attacker's B_I the
        # near-double roots may not resolve there: see near_b_i_corner)
        pa, pb = tgt + d * lo[:, None], tgt + d * hi[:, None]
        la, ta, _ = slow_labels(st, pa, r_iii=r_iii, tstar=tstar)
        lb, tb, _ = slow_labels(st, pb, r_iii=r_iii, tstar=tstar)
        na, nb = np.isfinite(ta).sum(axis=1), np.isfinite(tb).sum(axis=1)
        pocket = (lb == ADR) & (na != nb)
        ok = ~pocket
        rho[todo[ok]] = hi[ok]
        # behind a pocket edge: march on from just past the pocket's C side
        todo = todo[pocket]
        r0[todo] = hi[pocket]
    return rho


def brute_force(st, rho_max, r_iii=True, n0=128, nr0=48, levels=10, nz=25, nrz=16):
    """(value, point): the distance from the target to the nearest point of W."""
    tstar = float(t_star_of(st, st["ua"])[0])
    th = 2 * np.pi * np.arange(n0) / n0
    rho = _first_hits(st, th, rho_max, nr0, r_iii, tstar)
    dth = 2 * np.pi / n0
    i = int(np.argmin(rho))
    b_th, b_rho = th[i], rho[i]
    if not np.isfinite(b_rho):
        return math.inf, None
    for _ in range(levels):
        th = b_th + dth * np.linspace(-2.0, 2.0, nz)
        rho = _first_hits(st, th, b_rho * (1 + 1e-3), nrz, r_iii, tstar)
        dth /= 6.0
        i = int(np.argmin(rho))
        if rho[i] < b_rho:
            b_th, b_rho = th[i], rho[i]
    return float(b_rho), st["target"] + b_rho * np.array([np.cos(b_th), np.sin(b_th)])


def near_b_i_corner(st, x):
    """Whether x is where L meets the attacker's MRR boundary: on a small circle around
    it the attacker has one root at some points and three at others, and the ADR meets
    C. The brute force cannot tell the ADR-C crossings of L there from the pocket edges
    next to them (both within the probe radius)."""
    lab, ta, _ = slow_labels(st, probe_circle(x, 1e-6 * scale_of(st), m=24))
    n = np.isfinite(ta).sum(axis=1)
    return bool((n == 1).any() and (n == 3).any() and (lab == ADR).any() and (lab == CAPTURE).any())


def feasible_by_probe(st, x, r_iii):
    """Whether x is a feasible terminal point by the slow labels on a small circle: W and
    C meet there, or R_III is there."""
    lab = slow_labels(st, probe_circle(x, 1e-7 * scale_of(st), m=24), r_iii=r_iii)[0]
    return bool((r_iii and (lab == R_III).any()) or ((lab == ADR).any() and (lab == CAPTURE).any()))


# --------------------------------------------------------------------------------------
# the three reproducers of the first release's faults
# --------------------------------------------------------------------------------------

FAULT_1 = state([-0.07701199, 0.1449797], [0.67622112, 1.43072689], 1.0,
                [0.65050269, 1.25722512], [0.1989315, -0.27554028], 2.0, 1.0)
FAULT_2 = state([0.71641, 1.407403], [1.025151, 1.065507], 1.0,
                [0.602807, 1.100218], [0.727107, 1.466516], 2.0, 1.0)
FAULT_3 = state([0.155456, -0.007992], [-0.957724, 1.01793], 1.0,
                [0.398377, -0.252807], [-2.053692, 1.85417], 2.0, 0.0, target=(-0.782329, 1.019057))


def test_fault_1_interior_point_of_l_is_not_terminal():
    """The first release chose an L point interior to W (value 0.739985, index pair
    (2, 0)); the nearest point that bounds the ADR is near 0.7745 (the issue's reference)."""
    sol = game_of(FAULT_1).solve()
    ref, pt = brute_force(FAULT_1, 1.0)
    assert abs(sol.value - ref) <= 1e-6, (sol.value, ref, pt)
    assert 0.77 < sol.value < 0.78 and sol.strategy == "ADR"
    assert game_of(FAULT_1).solve(include_r_iii=False).value == sol.value
    # the old point: W on both sides along the line to the target
    old = np.array([0.2319, 0.7027])
    assert np.all(dampedra.classify(game_of(FAULT_1), probe_circle(old, 1e-3)) != 0)


def test_fault_2_b_ii_point_inside_r_i_is_not_terminal():
    """The first release accepted a B_II point of the defender inside R_I as an ADR point
    (value 1.69518); its ADR-only answer 2.019177 was an interior point of L. Both answers
    are the L point near 2.114 that bounds the ADR."""
    sol = game_of(FAULT_2).solve()
    adr = game_of(FAULT_2).solve(include_r_iii=False)
    ref, pt = brute_force(FAULT_2, 2.3)
    ref_adr, _ = brute_force(FAULT_2, 2.3, r_iii=False)
    assert abs(sol.value - ref) <= 1e-6 and abs(adr.value - ref_adr) <= 1e-6, (sol.value, ref, adr.value, ref_adr)
    assert abs(sol.value - 2.114) < 1e-3 and sol.strategy == "ADR"
    assert sol.certified, sol.caveats
    H, mag = hamiltonian_of(FAULT_2, np.array(sol.terminal_point), sol.terminal_time)
    assert abs(H) <= 1e-9 * (1 + mag)


# a random state of test_random_states_against_the_brute_force whose terminal point lies on
# the defender's MRR boundary (its tD2 = tD3, the pair (0, 2)), where the defender's arrival
# speed along its heading is 0 and the gradient of its time infinite
ON_DEFENDER_MRR = state([-0.3157817765703875, 0.061980106481634836], [0.11911397524653694, 0.061953214162684345],
                        1.0, [-0.6584186900441206, -0.06975954593283898], [1.6665929124364587, 0.12000469225541052],
                        1.9319802457384574, 1.019154894147042)


def test_theorem_4_residual_is_finite_on_the_defenders_mrr_boundary():
    """The residual is written over ``e_A s_D - e_D s_A`` (docs/theory: The Theorem 4 check),
    whose limit is finite where ``s_D = v_D . e_D`` is 0; over the gradients ``e / s`` it
    was NaN here. It matches the test's own formula."""
    sol = game_of(ON_DEFENDER_MRR).solve()
    assert sol.index_pair == (0, 2) and sol.strategy == "MRR"
    assert np.isfinite(sol.hamiltonian)
    H, mag = hamiltonian_of(ON_DEFENDER_MRR, np.array(sol.terminal_point), sol.terminal_time)
    assert abs(sol.hamiltonian - H) <= 1e-9 * (1 + mag), (sol.hamiltonian, H)


def test_fault_3_r_iii_bounded_by_the_t_star_jump():
    """R_III bounded by neither L nor B_II: the value is the distance to the nearest point
    of R_III's closure (about 0.104), which ends where T*(u_hat) jumps."""
    sol = game_of(FAULT_3).solve()
    ref, pt = brute_force(FAULT_3, 0.2)
    assert abs(sol.value - ref) <= 1e-6, (sol.value, ref, pt)
    assert sol.strategy == "MRR" and abs(sol.value - 0.104) < 1e-3
    lab = slow_labels(FAULT_3, probe_circle(np.array(sol.terminal_point), 1e-6, m=32))[0]
    assert (lab == R_III).any()
    # the ADR-only answer is unchanged and farther
    adr = game_of(FAULT_3).solve(include_r_iii=False)
    ref_adr, _ = brute_force(FAULT_3, 0.3, r_iii=False)
    assert abs(adr.value - ref_adr) <= 1e-6 and adr.value > sol.value + 0.05


# --------------------------------------------------------------------------------------
# random states against the brute force
# --------------------------------------------------------------------------------------


def random_states(seed, n_box, n_rich):
    """``n_box`` states with positions in [-2, 2]^2, velocities in [-1.5, 1.5]^2, u_A = 1,
    u_D = 2, mu cycling over {0, 0.3, 1, 3} and the target in [-1, 1]^2; plus ``n_rich``
    states rich in R_III: near the paper's case 2, or a fast defender just behind a slow
    attacker with the target ahead."""
    rng = np.random.default_rng(seed)
    out = []
    mus = (0.0, 0.3, 1.0, 3.0)
    while len(out) < n_box:
        mu = mus[len(out) % 4]
        st = state(rng.uniform(-2, 2, 2), rng.uniform(-1.5, 1.5, 2), 1.0, rng.uniform(-2, 2, 2),
                   rng.uniform(-1.5, 1.5, 2), 2.0, mu, target=rng.uniform(-1, 1, 2))
        out.append(st)
    while len(out) < n_box + n_rich:
        out.append(near_case_2(rng) if len(out) % 2 else behind_state(rng))
    # more box states, judged only where the first release took an interior point of L
    for _ in range(n_box // 2):
        st = state(rng.uniform(-2, 2, 2), rng.uniform(-1.5, 1.5, 2), 1.0, rng.uniform(-2, 2, 2),
                   rng.uniform(-1.5, 1.5, 2), 2.0, mus[len(out) % 4], target=rng.uniform(-1, 1, 2))
        st["only_old_interior"] = True
        out.append(st)
    return out


def _judge(st):
    """Everything the random-state test needs about one state (runs in a worker). States
    marked ``only_old_interior`` are judged only when a nearer minimum of L is interior
    to the ADR (the first release's answer)."""
    game = game_of(st)
    only_old = st.pop("only_old_interior", False)
    if only_old:
        old = l_value(st)
        if not (old is not None and old[5]):
            return None
    tstar = float(t_star_of(st, st["ua"])[0])
    if int(slow_labels(st, st["target"][None], tstar=tstar)[0][0]) != CAPTURE:
        return None
    sol = game.solve()
    rho_max = 1.05 * sol.value + 0.05 * scale_of(st)
    ref, pt = brute_force(st, rho_max)
    tp = np.array(sol.terminal_point)
    H, mag = hamiltonian_of(st, tp, sol.terminal_time)
    old = old if only_old else l_value(st)
    # R_III near the answer: on a polar grid of the disk searched by the brute force
    th = 2 * np.pi * np.arange(96) / 96
    rr = rho_max * (np.arange(1, 33) / 32)
    grid = st["target"] + rr[None, :, None] * np.stack([np.cos(th), np.sin(th)], axis=1)[:, None, :]
    has_r3 = bool((_labels(st, grid, True, tstar) == R_III).any())
    cause = None
    if not abs(sol.value - ref) <= 1e-6 * scale_of(st):
        if near_b_i_corner(st, tp) and (pt is None or abs(ref - sol.value) <= 1e-3 * scale_of(st)):
            cause = "b_i_corner"  # where L runs into the attacker's B_I (pocket edges meet it)
        elif (pt is None or ref > sol.value) and feasible_by_probe(st, tp, True):
            cause = "thin"  # the solver's point is feasible; the rays stepped over it
        else:
            cause = "unexplained"
    capture_near = bool((dampedra.classify(game, probe_circle(tp, 1e-6 * scale_of(st), m=32)) == 0).any())
    r3_against_adr = False
    if not capture_near:
        lab = slow_labels(st, probe_circle(tp, 1e-6 * scale_of(st), m=32))[0]
        r3_against_adr = bool((lab == R_III).any() and (lab == ADR).any() and not (lab == CAPTURE).any())
    return dict(st=st, value=sol.value, ref=ref, pt=pt, cause=cause, strategy=sol.strategy,
                caveats=sol.caveats, certified=sol.certified, H=abs(sol.hamiltonian) / (1 + mag),
                mixed_kind=(sol.index_pair[0] == 2) != (sol.index_pair[1] == 2), H_oracle=H, mag=mag,
                hamiltonian=sol.hamiltonian, capture_near=capture_near, r3_against_adr=r3_against_adr,
                old_interior=bool(old is not None and old[5]), rich=bool(has_r3 or sol.strategy == "MRR"),
                mrr=sol.strategy == "MRR")


def _run(states):
    workers = min(2, os.cpu_count() or 1)
    with ProcessPoolExecutor(workers) as ex:
        return [r for r in ex.map(_judge, states, chunksize=4) if r is not None]


def _check_random(seed, n_box, n_rich, min_states, min_rich, min_old):
    res = _run(random_states(seed, n_box, n_rich))
    assert len(res) >= min_states, len(res)
    causes = {}
    for r in res:
        if r["cause"]:
            causes.setdefault(r["cause"], []).append(r)
    assert "unexplained" not in causes, "\n".join(
        f"{describe(r['st'])}: solver {r['value']!r} ({r['strategy']}), brute force {r['ref']!r} at {r['pt']}"
        for r in causes["unexplained"][:8])
    explained = sum(len(v) for v in causes.values())
    assert explained <= 0.05 * len(res), {k: len(v) for k, v in causes.items()}
    # every terminal point is on the boundary of W (C in its 1e-6 neighbourhood), except
    # the infimum of an R_III edge that borders the ADR (W on every side, R_III and ADR)
    for r in res:
        assert r["capture_near"] or r["r3_against_adr"], f"{describe(r['st'])}: no capture point near the terminal point"
    # certified answers: Theorem 4 holds (residual 0 to rounding, same-kind index pair)
    for r in res:
        # the package's residual is the one recomputed from docs/theory: The Theorem 4 check by the test
        assert abs(r["hamiltonian"] - r["H_oracle"]) <= 1e-9 * (1 + r["mag"]), describe(r["st"])
        if r["certified"]:
            assert r["H"] <= 1e-9 and not r["mixed_kind"], describe(r["st"])
    share = np.mean([r["certified"] for r in res])
    counts = {c: sum(c in r["caveats"] for r in res) for c in dampedra.CAVEATS}
    print(f"\n{len(res)} defender-win states; certified {share:.1%}; caveats {counts}; "
          f"explained disagreements { {k: len(v) for k, v in causes.items()} }; "
          f"worst agreement {max(abs(r['value'] - r['ref']) for r in res if not r['cause']):.2e}; "
          f"R_III-rich {sum(r['rich'] for r in res)}, MRR answers {sum(r['mrr'] for r in res)}, "
          f"nearer L minimum interior to the ADR {sum(r['old_interior'] for r in res)}")
    assert share >= 0.8, (share, counts)
    assert sum(r["rich"] for r in res) >= min_rich
    assert sum(r["old_interior"] for r in res) >= min_old
    assert sum(r["mrr"] for r in res) >= min_rich // 5


def test_random_states_against_the_brute_force():
    """The check of :func:`test_random_states_against_the_brute_force_full` on a smaller
    sample for the default tier (the brute force costs seconds of CPU a state): 16 random
    states plus 8 rich in R_III (seed 31: 23 defender-win states judged, 82.6 % certified,
    4 R_III-rich, 1 MRR answer, 1 with a nearer L minimum interior to the ADR, 1
    disagreement explained as thinner than the rays). The 410- and 1,400-state versions
    are in the slow tier."""
    _check_random(31, 16, 8, 20, 3, 1)


@pytest.mark.slow
def test_random_states_against_the_brute_force_full():
    """300 random states (four dampings, targets off the origin) plus 110 rich in R_III
    (near the paper's case 2, or a fast defender just behind a slow attacker): the value agrees with the brute force to 1e-6 of the length scale wherever the
    brute force resolves the state; at least 50 states are answered by R_III (MRR) and at
    least 30 are states where a nearer minimum of L is interior to the ADR (the first
    release's answer, with index pairs (2, k) and (3, k)). Disagreements are features
    thinner than the brute force's rays (the solver's point is then shown feasible by the slow
    labels around it), or corners where L runs into the attacker's B_I (pocket edges
    within 1e-6 of the corner); together at most 5 %."""
    _check_random(31, 300, 110, 300, 50, 30)


@pytest.mark.slow
def test_random_states_against_the_brute_force_large():
    _check_random(32, 1200, 200, 1000, 150, 100)


def test_table_1_optimal_pursuit_row_follows_feasible_points():
    """Table 1's (theta_D*, optimal pursuit) row ends at 1.625 (the paper: 1.56; the
    first release: 1.539). Along that play the re-solved values are those of the brute
    force (the first release's were lower: interior points of W)."""
    g = dampedra.Game.paper_case(1)
    r = dampedra.simulate(g, attacker="optimal_pursuit", defender="optimal", dt=0.0025)
    assert r.ending == "capture" and 1.56 < r.final_distance < 1.65
    for i in (320, 400):
        s = np.concatenate([r.attacker_positions[i], r.attacker_velocities[i], r.defender_positions[i],
                            r.defender_velocities[i]])
        st = state(s[0:2], s[2:4], 1.0, s[4:6], s[6:8], 2.0, 1.0)
        sol = game_of(st).solve()
        ref, _ = brute_force(st, 1.5)
        assert abs(sol.value - ref) <= 1e-6, (i, sol.value, ref)


# --------------------------------------------------------------------------------------
# the batch path and the caveat masks
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("mu", [0.0, 0.3, 1.0, 3.0])
def test_solve_batch_equals_solve_with_caveats(mu):
    rng = np.random.default_rng(int(mu * 10) + 5)
    n = 400
    states = np.concatenate([rng.uniform(-2, 2, (n, 2)), rng.uniform(-1.5, 1.5, (n, 2)), rng.uniform(-2, 2, (n, 2)),
                             rng.uniform(-1.5, 1.5, (n, 2))], axis=1)
    target = (0.3, -0.2)
    b = dampedra.solve_batch(states, 1.0, 2.0, mu, target)
    names = set()
    for i, row in enumerate(states):
        g = dampedra.Game(dampedra.Player(row[0:2], row[2:4], 1.0), dampedra.Player(row[4:6], row[6:8], 2.0), mu,
                          target=target)
        s = g.solve()
        assert b.value[i] == s.value and tuple(b.terminal_point[i]) == s.terminal_point
        assert b.terminal_time[i] == s.terminal_time
        assert dampedra.caveat_names(b.caveats[i]) == s.caveats and bool(b.certified[i]) == s.certified
        assert ("tie" in s.caveats) == bool(s.alternatives)
        for a in s.alternatives:  # a tie: within 1e-6 (relative), at another point
            assert abs(a.value - s.value) <= 1e-6 * s.value and a.terminal_point != s.terminal_point
        names.update(s.caveats)
    assert names, "no caveat met in 400 states"
    counts = b.caveat_counts()
    assert list(counts) == list(dampedra.CAVEATS) and sum(counts.values()) >= int((~b.certified).sum())


def test_caveat_names_and_masks():
    assert dampedra.CAVEATS == ("mixed_index_pair", "terminal_point_in_r_ii", "target_in_r_ii", "tie",
                                "near_t_star_jump", "unresolved_event")
    assert dampedra.caveat_names(0) == ()
    assert dampedra.caveat_names(0b10101) == ("mixed_index_pair", "target_in_r_ii", "near_t_star_jump")
    for bad in (-1, 64, 1 << 10):
        with pytest.raises(ValueError, match="mask"):
            dampedra.caveat_names(bad)


def test_str_says_when_not_vouched_for():
    s3 = dampedra.Game.paper_case(3).solve()
    assert "terminal_point_in_r_ii" in s3.caveats and not s3.certified
    text = str(s3)
    assert "NOT certified" in text and "terminal_point_in_r_ii" in text and "open problem 2" in text
    s1 = dampedra.Game.paper_case(1).solve()
    assert s1.certified and "certified" in str(s1) and "NOT" not in str(s1)
    d = s3.to_dict()
    assert d["certified"] is False and d["caveats"] == list(s3.caveats)


def test_monte_carlo_summary_counts_caveats():
    mc = dampedra.monte_carlo(20_000, seed=3, progress=False)
    s = mc.statistics()
    assert 0.0 < s["certified_share"] <= 1.0
    assert s["caveat_counts"] == mc.caveat_counts()
    assert abs(s["certified_share"] - float(np.mean(mc.caveats == 0))) < 1e-12
    assert "certified" in mc.summary()
