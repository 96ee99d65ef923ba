"""Teams (docs/theory: Teams): pairwise games, the lexicographic assignment, closed loop, Monte Carlo."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import dampedra
import reference as R
from dampedra import _core
from dampedra.teams import TeamGame, assign, monte_carlo_teams, simulate_team


def brute_force_assignment(value, wins):
    """Best (kept, value sum) over every injective map of defenders to attackers or None."""
    n, m = value.shape
    best = (0, 0.0)
    for k in range(0, min(n, m) + 1):
        for ds in itertools.combinations(range(m), k):
            for att in itertools.permutations(range(n), k):
                kept = [(i, j) for i, j in zip(att, ds) if wins[i, j]]
                sc = (len(kept), sum(value[i, j] for i, j in kept))
                if sc[0] > best[0] or (sc[0] == best[0] and sc[1] > best[1] + 1e-12):
                    best = sc
    return best


def test_assignment_is_optimal_against_brute_force():
    rng = np.random.default_rng(5)
    for case in range(220):
        n, m = rng.integers(1, 7, size=2)
        value = rng.uniform(0.0, 3.0, (n, m))
        if case % 3 == 0:
            value = np.round(value, 1)  # ties
        wins = rng.uniform(size=(n, m)) < rng.uniform(0.2, 0.9)
        a = assign(value, wins)
        kept, total = brute_force_assignment(value, wins)
        assert a.score[0] == kept and abs(a.score[1] - total) <= 1e-9, (case, a.score, (kept, total))
        # consistency of the fields
        assigned = [i for i in a.defender_to_attacker.values() if i is not None]
        assert len(set(assigned)) == len(assigned) == len(a.kept_out)
        assert set(a.kept_out) | set(a.through) == set(range(n)) and not set(a.kept_out) & set(a.through)
        for j, i in a.defender_to_attacker.items():
            assert i is None or wins[i, j]
        assert a == assign(value, wins)  # deterministic


def _team(rng, n, m, mu=1.0, box=2.0):
    att = [dampedra.Player(rng.uniform(-box, box, 2), rng.uniform(-1, 1, 2), 1.0) for _ in range(n)]
    dfn = [dampedra.Player(rng.uniform(-box, box, 2), rng.uniform(-1, 1, 2), 2.0) for _ in range(m)]
    return TeamGame(att, dfn, mu, target=rng.uniform(-0.5, 0.5, 2))


def test_pairwise_equals_two_player_solves_bitwise():
    rng = np.random.default_rng(6)
    tg = _team(rng, 5, 4, mu=0.3)
    p = tg.pairwise()
    assert p.value.shape == (5, 4) and p.terminal_point.shape == (5, 4, 2)
    for i in range(5):
        for j in range(4):
            s = tg.game(i, j).solve()
            assert p.value[i, j] == s.value and tuple(p.terminal_point[i, j]) == s.terminal_point
            assert p.outcome_names()[i, j] == f"{s.winner}_wins" and bool(p.certified[i, j]) == s.certified
            assert p.caveat_names(i, j) == s.caveats and p.terminal_time[i, j] == s.terminal_time


def test_one_by_one_equals_the_two_player_game():
    for case in (1, 2, 3):
        g = dampedra.Game.paper_case(case)
        tg = TeamGame([g.attacker], [g.defender], g.damping, g.target)
        s = g.solve()
        a = tg.assign()
        assert (a.kept_out == (0,)) == (s.winner == "defender")
        if s.winner == "defender":
            assert a.score == (1, s.value)
        r = simulate_team(tg, dt=0.005)
        r2 = dampedra.simulate(g, dt=0.005)
        # both step in the core with the same controls (one solve of the pair per step)
        assert r.times.shape == r2.times.shape
        np.testing.assert_allclose(r.times, r2.times, rtol=0, atol=1e-12)
        assert abs(r.fates[0].time - r2.end_time) <= 1e-12
        np.testing.assert_allclose(r.attacker_positions[:, 0], r2.attacker_positions, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r.defender_positions[:, 0], r2.defender_positions, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r.attacker_velocities[:, 0], r2.attacker_velocities, rtol=0, atol=1e-12)
        status = {"capture": "captured", "target_reached": "target_reached", "timeout": "timeout"}[r2.ending]
        assert r.fates[0].status == status


def _mp_state(row, u, mu, t):
    """Closed form in mpmath (tests/oracle.py) of a player's state after t under the
    constant thrust vector u."""
    x, v = R.normal_state_mp(row[:2], row[2:4], math.hypot(*u), mu, math.atan2(u[1], u[0]), t)
    return [float(c) for c in x + v]


def _mp_gap(p, q, up, uq, radius, mu, t):
    """|x_p(t) - x_q(t)| - radius in mpmath (q None: the fixed point in p's slot of uq)."""
    xp = R.normal_state_mp(p[:2], p[2:4], math.hypot(*up), mu, math.atan2(up[1], up[0]), t)[0]
    if q is None:
        xq = [R.M.mpf(uq[0]), R.M.mpf(uq[1])]
    else:
        xq = R.normal_state_mp(q[:2], q[2:4], math.hypot(*uq), mu, math.atan2(uq[1], uq[0]), t)[0]
    return R.M.sqrt((xp[0] - xq[0]) ** 2 + (xp[1] - xq[1]) ** 2) - radius


def test_team_step_matches_the_mpmath_closed_form():
    """`_core.team_step` against the closed form in mpmath: every player in the game moves
    as the constant-control formula says (1e-12), held at the pair's optimal controls (the
    two-player solve's), a free attacker thrusts fully at the target, a free defender
    drifts, a player out of the game stays put; the step ends at the first capture, whose
    time is a zero of the gap in mpmath with no earlier event (dense mpmath samples)."""
    mu, target, R = 0.7, (0.3, -0.2), 0.05
    A = np.array([[2.0, 1.0, -0.3, 0.2, 1.0], [-1.5, 2.0, 0.4, -0.1, 0.8], [0.5, -2.5, 0.0, 0.6, 1.0]])
    D = np.array([[1.5, 0.8, 0.5, 0.3, 2.0], [0.0, 0.0, 0.1, 0.1, 1.5], [-3.0, -3.0, 0.0, 0.0, 2.0]])
    parts_a, parts_d = [0, -1, -2], [0, -1, -2]
    for h in (0.01, 0.5):
        na, nd, ca, cd, h_taken, ev = _core.team_step(A, D, parts_a, parts_d, mu, target, h, R, R, 1)
        # the controls
        g = dampedra.Game(dampedra.Player(A[0, :2], A[0, 2:4], 1.0), dampedra.Player(D[0, :2], D[0, 2:4], 2.0),
                          mu, target)
        s = g.solve()
        ha, hd = np.asarray(s.attacker_heading), np.asarray(s.defender_heading)
        np.testing.assert_allclose(ca[0], s.attacker_thrust * ha / np.hypot(*ha), rtol=0, atol=1e-15)
        np.testing.assert_allclose(cd[0], s.defender_thrust * hd / np.hypot(*hd), rtol=0, atol=1e-15)
        to_t = np.subtract(target, A[1, :2])
        np.testing.assert_allclose(ca[1], 0.8 * to_t / np.hypot(*to_t), rtol=0, atol=1e-15)
        assert np.all(cd[1] == 0.0) and np.all(ca[2] == 0.0) and np.all(cd[2] == 0.0)
        # the states
        for rows, new, ctl in ((A, na, ca), (D, nd, cd)):
            for k in range(2):
                np.testing.assert_allclose(new[k], _mp_state(rows[k], ctl[k], mu, h_taken), rtol=0, atol=1e-12)
            assert np.array_equal(new[2], rows[2, :4])  # out of the game
        if h == 0.01:
            assert ev is None and h_taken == h
            continue
        # attacker 0 starts 0.54 from defender 0, which closes in: captured inside the step
        assert ev == (0, 0, 0) and 0.0 < h_taken < h
        gap = _mp_gap(A[0], D[0], ca[0], cd[0], R, mu, h_taken)
        speed = np.hypot(*(nd[0, 2:] - na[0, 2:]))
        assert abs(float(gap)) <= 1e-12 * speed + 1e-15
        pairs = [(A[i], D[j], ca[i], cd[j]) for i in range(2) for j in range(2)]
        pairs += [(A[i], None, ca[i], target) for i in range(2)]
        for tau in np.linspace(0.0, h_taken, 200)[:-1]:
            assert all(_mp_gap(p, q, up, uq, R, mu, tau) > 0 for p, q, up, uq in pairs), tau
    with pytest.raises(ValueError, match=r"attacker_parts\[0\]"):
        _core.team_step(A, D, [2, -1, -2], parts_d, mu, target, 0.01, R, R, 1)
    with pytest.raises(ValueError, match=r"defender_parts"):
        _core.team_step(A, D, parts_a, [0, -1], mu, target, 0.01, R, R, 1)
    with pytest.raises(ValueError, match=r"defenders"):
        _core.team_step(A, D[:, :4], parts_a, parts_d, mu, target, 0.01, R, R, 1)


def test_faster_defenders_are_required():
    A = dampedra.Player((0, 0), (0, 0), 1.0)
    with pytest.raises(ValueError, match=r"defenders\[1\] .* attackers\[0\]"):
        TeamGame([A], [dampedra.Player((1, 1), (0, 0), 2.0), dampedra.Player((1, 1), (0, 0), 1.0)], 1.0)
    with pytest.raises(ValueError, match="at least one"):
        TeamGame([], [dampedra.Player((1, 1), (0, 0), 2.0)], 1.0)
    with pytest.raises(TypeError, match=r"attackers\[0\]"):
        TeamGame([(0, 0)], [dampedra.Player((1, 1), (0, 0), 2.0)], 1.0)


def test_the_core_loop_asks_the_assignment_rule_at_every_reassignment(monkeypatch):
    """The team loop runs in the core and asks the assignment rule (:func:`assign`, from
    the pairwise values of the players left) at the start and every ``reassign_every``
    steps; what it is given is what :func:`assign` sees for those players. (The
    hysteresis rule itself is a Rust test: ``hysteresis_limits_switches_on_near_ties``.)"""
    import dampedra.teams as teams

    seen = []
    real = teams._assign_columns

    def counting(value, wins):
        seen.append((value.copy(), wins.copy()))
        return real(value, wins)

    monkeypatch.setattr(teams, "_assign_columns", counting)
    att = [dampedra.Player((3.0, 2.0), (0.0, 0.0), 1.0), dampedra.Player((3.0, -2.0), (0.0, 0.0), 1.0)]
    dfn = [dampedra.Player((3.5, 0.0), (0.0, 0.0), 2.0)]
    tg = TeamGame(att, dfn, 1.0)
    r = simulate_team(tg, dt=0.01, t_max=0.5, reassign_every=5, hysteresis=0.05)
    assert len(seen) == 1 + 9  # the start, then steps 5, 10, ..., 45
    p0 = tg.pairwise()
    assert np.array_equal(seen[0][0], p0.value) and np.array_equal(seen[0][1], p0.defender_wins)
    assert all(v.shape == (2, 1) for v, _ in seen)
    assert r.assignments[0] == (0.0, {0: teams.assign(p0.value, p0.defender_wins).defender_to_attacker[0]})


def test_captured_attackers_stay_captured():
    rng = np.random.default_rng(8)
    tg = _team(rng, 3, 3)
    r = simulate_team(tg, dt=0.01)
    for i, f in enumerate(r.fates):
        if f.status == "captured":
            k = int(np.searchsorted(r.times, f.time))
            assert np.all(r.attacker_positions[k:, i] == r.attacker_positions[k, i])
            assert np.all(r.defender_positions[k:, f.captor] == r.defender_positions[k, f.captor])


def _closed_loop(seed, n_states):
    rng = np.random.default_rng(seed)
    done = held = 0
    causes: dict = {}
    while done < n_states:
        tg = _team(rng, 3, 3, mu=1.0, box=2.0)
        p = tg.pairwise()
        a = assign(p.value, p.defender_wins)
        if a.score[0] != 3:
            continue
        done += 1
        r = simulate_team(tg, dt=0.01)
        if r.through == 0:
            held += 1
            continue
        # an attacker got through although the pairwise analysis kept it out: name why
        i = next(k for k, f in enumerate(r.fates) if f.status == "target_reached")
        j = a.attacker_to_defender[i]
        if not p.certified[i, j]:
            causes.setdefault("uncertified pair", []).append(i)
        elif any(f.status == "captured" and f.captor != a.attacker_to_defender.get(k) for k, f in enumerate(r.fates)):
            causes.setdefault("a defender captured another attacker on its way", []).append(i)
        else:
            causes.setdefault("interaction", []).append(i)
    return held, done, causes


def test_pairwise_keep_out_holds_in_closed_loop():
    """100 random 3 x 3 states whose assignment keeps every attacker out pairwise: the
    closed loop keeps them out in at least 90 %; each exception is counted by cause."""
    held, done, causes = _closed_loop(9, 100)
    counts = {k: len(v) for k, v in causes.items()}
    print(f"\nheld {held} of {done}; exceptions {counts}")
    assert held >= 0.9 * done, (held, done, {k: len(v) for k, v in causes.items()})


def test_monte_carlo_teams_is_reproducible_and_matches_assignments():
    mc = monte_carlo_teams(3000, 3, 2, seed=4, chunk_size=700, progress=False)
    mc2 = monte_carlo_teams(3000, 3, 2, seed=4, chunk_size=3000, progress=False)
    assert np.array_equal(mc.through, mc2.through) and np.array_equal(mc.attackers, mc2.attackers)
    assert np.array_equal(mc.value_sum, mc2.value_sum)
    for c in (0, 17, 2999):
        att = [dampedra.Player(r[:2], r[2:], 1.0) for r in mc.attackers[c]]
        dfn = [dampedra.Player(r[:2], r[2:], 2.0) for r in mc.defenders[c]]
        a = TeamGame(att, dfn, 1.0).assign()
        assert a.score == (mc.kept_out[c], mc.value_sum[c])
    s = mc.statistics()
    assert s["n"] == 3000 and 0 <= s["mean_through"] <= 3 and "configurations" in mc.summary()


def test_monte_carlo_teams_on_dask_is_bitwise_equal():
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as c, \
            distributed.Client(c) as client:
        mc = monte_carlo_teams(1500, 2, 2, seed=2, chunk_size=500, client=client, progress=False)
    ref = monte_carlo_teams(1500, 2, 2, seed=2, progress=False)
    assert np.array_equal(mc.through, ref.through) and np.array_equal(mc.value_sum, ref.value_sum)


def test_team_figures_and_animation(tmp_path):
    pytest.importorskip("matplotlib")
    from PIL import Image

    rng = np.random.default_rng(12)
    tg = _team(rng, 2, 2)
    r = simulate_team(tg, dt=0.01)
    fig = r.plot_pairs(resolution=48)
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert len(panels) == 2 and all(ax.images for ax in panels)
    assert all(ax.get_xlabel() and ax.get_ylabel() for ax in panels)
    ax = r.plot()
    assert ax.get_title().startswith("team game")
    out = r.animate(tmp_path / "team.gif", fps=10, duration=1.0)
    with Image.open(out) as im:
        assert im.n_frames >= 5
    with pytest.raises(ValueError, match="gif"):
        r.animate(tmp_path / "team.avi")
    with pytest.raises(ValueError, match="cannot write"):
        r.animate(tmp_path / "missing" / "team.gif")


def _wrapped(name, role):
    """A plain callable that plays the named strategy (the core's team loop calls it at
    every step)."""
    from dampedra.simulate import strategy

    f = strategy(name, role)
    return lambda s: f(s)


def _same_play(r, r2):
    """The same team game to the last bit."""
    assert r.times.shape == r2.times.shape
    for k in ("times", "attacker_positions", "attacker_velocities", "defender_positions", "defender_velocities"):
        assert np.array_equal(getattr(r2, k), getattr(r, k)), k
    assert [f.time for f in r.fates] == [f.time for f in r2.fates]
    assert [f.status for f in r.fates] == [f.status for f in r2.fates]
    assert [f.captor for f in r.fates] == [f.captor for f in r2.fates]
    assert r.assignments == r2.assignments and np.array_equal(r.switches, r2.switches)


def test_callables_in_the_team_loop_play_as_the_named_strategy():
    """Plain callables that reproduce the optimal strategies (every control then comes
    from Python, called from the core's team loop) play the same team game as the
    default, bitwise, through captures, reassignments and an attacker left free once its
    defender is gone; so does a mix (a callable for one attacker, a list with names for
    the defenders)."""
    rng = np.random.default_rng(8)
    tg = _team(rng, 3, 2)
    kw = dict(dt=0.01, t_max=3.0)
    r = simulate_team(tg, **kw)
    assert sum(f.status == "captured" for f in r.fates) == 2  # both defenders leave the game
    r2 = simulate_team(tg, attacker=_wrapped("optimal", "attacker"), defender=_wrapped("optimal", "defender"), **kw)
    _same_play(r, r2)
    r3 = simulate_team(tg, attacker=[_wrapped("optimal", "attacker"), "optimal", "optimal"],
                       defender=["optimal", _wrapped("optimal", "defender")], **kw)
    _same_play(r, r3)


def test_a_named_strategy_in_the_team_loop_is_the_two_player_game():
    """One attacker against one defender: the team game with a named strategy, a plan or
    a callable for either side plays, bitwise, as :func:`dampedra.simulate` does for the
    same pair."""
    g = dampedra.Game.paper_case(1)
    plan = dampedra.Plan(np.full(5, 1.0), np.linspace(2.0, 3.5, 5), 1.5)
    odd = dampedra.Game(dampedra.Player(g.attacker.position, g.attacker.velocity, 0.8),
                        dampedra.Player(g.defender.position, g.defender.velocity, 1.7), g.damping, g.target)
    cases = [(g, a, d) for a, d in (("pure_pursuit", "optimal"), ("optimal", "pure_pursuit"), (plan, "optimal"),
                                    (plan, _wrapped("robust", "defender")))]
    # thrust bounds whose products with unit headings round: names and their callables alike
    cases += [(odd, "pure_pursuit", _wrapped("robust", "defender")), (odd, _wrapped("optimal", "attacker"), "robust")]
    for g, a, d in cases:
        tg = TeamGame([g.attacker], [g.defender], g.damping, g.target)
        r = simulate_team(tg, dt=0.01, t_max=2.0, attacker=a, defender=d)
        s = dampedra.simulate(g, a, d, dt=0.01, t_max=2.0)
        assert r.times.shape == s.times.shape, (a, d)
        # one loop for both: the same play to the last bit
        assert np.array_equal(r.times, s.times), (a, d)
        assert np.array_equal(r.attacker_positions[:, 0], s.attacker_positions), (a, d)
        assert np.array_equal(r.defender_positions[:, 0], s.defender_positions), (a, d)
        status = {"capture": "captured", "target_reached": "target_reached", "timeout": "timeout"}[s.ending]
        assert r.fates[0].status == status and r.fates[0].time == s.end_time


def test_team_strategies_are_checked_before_play():
    rng = np.random.default_rng(8)
    tg = _team(rng, 2, 2)
    for kw, err, match in ((dict(attacker="robust"), ValueError, "attacker"),
                           (dict(defender="safe"), ValueError, "defender"),
                           (dict(attacker=["optimal"]), ValueError, "attacker"),
                           (dict(defender=3), TypeError, "defender"),
                           (dict(attacker=["optimal", 3]), TypeError, r"attacker\[1\]"),
                           (dict(defender="fastest"), ValueError, "unknown strategy")):
        with pytest.raises(err, match=match):
            simulate_team(tg, dt=0.01, t_max=0.1, **kw)


def test_team_game_refuses_pairs_the_core_refuses_and_pairs_at_one_point():
    """Every attacker-defender pair is a game: a slower defender is a ThrustOrderError,
    a defender on an attacker's point an OutOfRangeError, each naming the pair."""
    P = dampedra.Player
    with pytest.raises(dampedra.ThrustOrderError, match=r"defenders\[0\] against attackers\[1\]") as e:
        dampedra.TeamGame([P((0, 0), (0, 0), 1.0), P((3, 0), (0, 0), 2.5)], [P((1, 0), (0, 0), 2.0)], 1.0)
    assert e.value.argument == "defenders[0]"
    with pytest.raises(dampedra.OutOfRangeError, match=r"defenders\[1\] .attackers\[0\].") as e:
        dampedra.TeamGame([P((0, 0), (0, 0), 1.0)], [P((1, 0), (0, 0), 2.0), P((0, 0), (1, 0), 2.0)], 1.0)
    assert e.value.argument == "defenders[1]"


def test_team_step_with_given_controls_is_the_two_player_step():
    """``_core.team_step`` with a given control per player (a learner's action or a Python
    strategy's) moves each player as ``_core.advance`` does and finds the same event; a
    row of NaNs leaves the player's part; bad controls are refused by name."""
    from dampedra import _core

    a, d = ((0.3, -0.2), (0.5, 0.1), 1.0), ((-0.1, 0.4), (-0.2, 0.3), 2.0)
    ua, ud = (0.6, -0.8), (1.2, 1.6)
    ra, rd = np.array([[*a[0], *a[1], a[2]]]), np.array([[*d[0], *d[1], d[2]]])
    for h, radius in ((0.01, 0.005), (0.5, 0.3)):
        want = _core.advance(a, d, 1.0, (0.0, 0.0), ua, ud, h, radius, 0.005)
        na, nd, ca, cd, h_taken, ev = _core.team_step(ra, rd, [0], [0], 1.0, (0.0, 0.0), h, radius, 0.005, 0,
                                                      np.array([ua]), np.array([ud]))
        assert tuple(na[0]) == (*want[0][0], *want[0][1]) and tuple(nd[0]) == (*want[1][0], *want[1][1])
        assert (tuple(ca[0]), tuple(cd[0])) == (ua, ud) and h_taken == want[2]
        assert (ev is None) == (want[3] is None) and (ev is None or ev[0] == want[3])
    # a NaN row: the part plays (here the pair's optimal control, as without controls)
    free = _core.team_step(ra, rd, [0], [0], 1.0, (0.0, 0.0), 0.01, 0.005, 0.005, 0)
    mixed = _core.team_step(ra, rd, [0], [0], 1.0, (0.0, 0.0), 0.01, 0.005, 0.005, 0,
                            np.full((1, 2), np.nan), np.array([ud]))
    assert np.array_equal(free[2], mixed[2]) and tuple(mixed[3][0]) == ud
    with pytest.raises(dampedra.ShapeError, match="attacker_controls"):
        _core.team_step(ra, rd, [0], [0], 1.0, (0.0, 0.0), 0.01, 0.005, 0.005, 0, np.zeros((1, 3)))
    for bad in ((np.nan, 0.0), (np.inf, 0.0)):
        # the error of every control a caller gives (team steps, environments, clip_controls)
        with pytest.raises(dampedra.NonFiniteError, match=r"attacker_controls\[0\]"):
            _core.team_step(ra, rd, [0], [0], 1.0, (0.0, 0.0), 0.01, 0.005, 0.005, 0, np.array([bad]))
    # outside the disk: scaled onto its rim, as the environments' actions are
    out = _core.team_step(ra, rd, [0], [0], 1.0, (0.0, 0.0), 0.01, 0.005, 0.005, 0, np.array([(3.0, 4.0)]))
    assert np.allclose(out[2][0], (0.6, 0.8), rtol=0, atol=1e-15)


def test_the_team_clock_goes_on_from_an_event_and_stops_at_the_horizon():
    """An arrival ends a step early; the game goes on from the arrival's time with full
    steps (not back on the grid of step dt, which would skip time) and stops at t_max,
    in simulate_team and in the team environment alike."""
    P = dampedra.Player
    # attacker 0 next to the target and heading for it; attacker 1 far off; defenders away
    tg = TeamGame([P((0.0, 0.06), (0.0, -1.0), 1.0), P((3.0, 3.0), (0.0, 0.0), 1.0)],
                  [P((-3.0, -3.0), (0.0, 0.0), 2.0), P((3.0, -3.0), (0.0, 0.0), 2.0)], 1.0, (0.0, 0.0))
    dt, t_max = 0.1, 1.05
    r = simulate_team(tg, dt=dt, t_max=t_max, capture_radius=0.01, attacker="pure_pursuit",
                      defender="pure_pursuit")
    arrived = r.fates[0]
    assert arrived.status == "target_reached" and 0.0 < arrived.time < dt
    k = int(np.nonzero(r.times == arrived.time)[0][0])
    steps = np.diff(r.times[k:])
    assert np.allclose(steps[:-1], dt, rtol=0, atol=1e-12), steps  # full steps after the event
    assert 0.0 < steps[-1] <= dt + 1e-12 and abs(r.times[-1] - t_max) <= 1e-9 * dt, r.times[-3:]
    gym = pytest.importorskip("gymnasium")  # noqa: F841
    pytest.importorskip("pettingzoo")
    from dampedra.env import TeamReachAvoidParallelEnv

    rows = [(tuple(p.position) + tuple(p.velocity)) for p in tg.attackers], \
        [(tuple(p.position) + tuple(p.velocity)) for p in tg.defenders]
    env = TeamReachAvoidParallelEnv(2, 2, dt=dt, t_max=t_max, capture_radius=0.01,
                                    sampler=lambda rng, n, na, nd: (np.array([rows[0]]), np.array([rows[1]])))
    env.reset(seed=0)
    times, endings = [], {}
    while env.agents:
        out = env.step({a: np.zeros(2) for a in env.agents})
        info = out[4]
        times.append(next(iter(info.values()))["t"])
        endings.update({a: i["ending"] for a, i in info.items() if i["ending"]})
    assert endings["attacker_0"] == "target_reached" and endings["attacker_1"] == "timeout"
    assert abs(times[-1] - t_max) <= 1e-9 * dt and np.allclose(np.diff(times)[:-1], dt, rtol=0, atol=1e-12)


TEAM_INTERRUPT_SCRIPT = r"""
import dampedra as dd
far = [dd.Player((30.0, 30.0), (0.0, 0.0), 1.0), dd.Player((-30.0, 30.0), (0.0, 0.0), 1.0)]
tg = dd.TeamGame(far, [dd.Player((0.0, -30.0), (0.0, 0.0), 2.0)], 1.0)
print("ready", flush=True)
# attackers at rest (a plan: no Python call in the loop) far away, zero radii, a tiny step
dd.simulate_team(tg, attacker=dd.Plan([0.0], [0.0], 400.0), dt=1e-5, capture_radius=0.0, t_max=400.0, reassign_every=10**6)
print("finished", flush=True)
"""


def test_a_team_game_stops_on_ctrl_c():
    """The core's team loop checks Python's signal handlers before every step."""
    from interrupting import interrupt_after

    elapsed, out, err = interrupt_after(TEAM_INTERRUPT_SCRIPT, 1.0, timeout=30.0)
    assert "finished" not in out
    assert "KeyboardInterrupt" in err
    assert elapsed < 1.0, f"took {elapsed:.2f} s to stop"


def test_a_bad_plan_or_setting_of_a_team_game_names_it():
    """A plan out of its bounds names the player that plays it; a result without its team
    game is refused when built; a reassignment period past any horizon means never."""
    rng = np.random.default_rng(8)
    tg = _team(rng, 2, 2)
    bad = dampedra.Plan(np.array([3.0]), np.array([0.0]), 1.0)
    with pytest.raises(dampedra.OutOfRangeError, match=r"attacker 1\.plan\.thrust"):
        simulate_team(tg, attacker=["optimal", bad], dt=0.01, t_max=0.1)
    with pytest.raises(dampedra.OutOfRangeError, match=r"defender 0\.plan\.thrust"):
        simulate_team(tg, defender=[dampedra.Plan([5.0], [0.0], 1.0), "optimal"], dt=0.01, t_max=0.1)
    r = simulate_team(tg, dt=0.01, t_max=0.1, reassign_every=2**64)
    assert len(r.assignments) >= 1 and r.times[-1] == pytest.approx(0.1)
    import dataclasses

    with pytest.raises(TypeError, match="team_game"):
        dataclasses.replace(r, team_game=None)
