"""The Isaacs residual of V (docs/theory: The Isaacs residual), against independent
computations: a five-point difference of Game.solve in Python, the Hamiltonian written out
here, and states where V changes winner (a jump)."""

from __future__ import annotations

import numpy as np
import pytest

import dampedra

STATE = ((0.3, -0.2), (0.6, 0.4), (-0.5, 0.1), (1.1, -0.7))


def game_of(z, ua=1.0, ud=2.0, mu=1.0, target=(0.0, 0.0)):
    return dampedra.Game(dampedra.Player(tuple(z[0:2]), tuple(z[2:4]), ua),
                         dampedra.Player(tuple(z[4:6]), tuple(z[6:8]), ud), mu, target)


def z_of(state):
    return np.array([c for v in state for c in v], dtype=float)


def hamiltonian(g, z, ua=1.0, ud=2.0, mu=1.0):
    va, vd = z[2:4], z[6:8]
    return (g[0:2] @ va + g[4:6] @ vd - mu * (va @ g[2:4] + vd @ g[6:8])
            - ua * np.hypot(*g[2:4]) + ud * np.hypot(*g[6:8]))


def test_gradient_and_residual_match_a_five_point_difference_of_solve():
    z = z_of(STATE)
    r = game_of(z).isaacs_residual()
    assert r.verdict in dampedra.RESIDUAL_NAMES and r.verdict != "jump"
    h = 2e-4
    g = np.empty(8)
    for k in range(8):
        def v(d):
            w = z.copy()
            w[k] += d
            return game_of(w).solve().value
        g[k] = (-v(2 * h) + 8 * v(h) - 8 * v(-h) + v(-2 * h)) / (12 * h)
    np.testing.assert_allclose(r.gradient, g, rtol=1e-5, atol=1e-6)
    assert abs(r.value - hamiltonian(g, z)) <= 1e-5
    assert r.bound > 0 and abs(r.value) <= r.bound and r.verdict == "zero"


@pytest.mark.parametrize("case", [1, 2, 3])
def test_the_papers_cases_satisfy_the_isaacs_equation(case):
    r = dampedra.Game.paper_case(case).isaacs_residual()
    assert r.verdict == "zero" and abs(r.value) < 1e-4, r
    assert "satisfies the Isaacs equation" in r.summary()


def test_a_winner_change_within_the_steps_is_a_jump_not_a_number():
    # along a line from a defender win to an attacker win, bisect to the change of winner
    z0 = z_of(STATE)
    z1 = z0.copy()
    z1[0:4] = (0.005, 0.0, 0.0, 0.0)  # the attacker at rest next to the target
    wins = lambda s: game_of(z0 + s * (z1 - z0)).solve().winner == "attacker"  # noqa: E731
    assert not wins(0.0) and wins(1.0)
    lo, hi = 0.0, 1.0
    for _ in range(60):
        m = 0.5 * (lo + hi)
        lo, hi = (lo, m) if wins(m) else (m, hi)
    r = game_of(z0 + lo * (z1 - z0)).isaacs_residual()
    assert r.verdict == "jump" and np.isnan(r.value), r
    assert "not differentiable" in r.summary()
    assert game_of(z1).isaacs_residual().verdict == "attacker_wins"


@pytest.fixture(scope="module")
def random_residuals():
    """1,000 random states (BoxSampler, seed 5): their solutions and Isaacs residuals."""
    states = dampedra.BoxSampler()(np.random.default_rng(5), 1000)
    return states, dampedra.solve_batch(states, 1.0, 2.0, 1.0), dampedra.isaacs_residual_batch(states, 1.0, 2.0, 1.0)


def test_the_residual_is_zero_in_nearly_every_certified_state(random_residuals):
    """On 1,000 random states (830 certified defender wins; measured: 823 zero, 5
    negative, 1 positive, 1 jump) V satisfies the Isaacs equation within its bound in at
    least 98 % of the certified defender wins; a non-zero verdict is a number beyond its
    bound with the verdict's sign, a jump is no number, and attacker wins are named."""
    states, b, rb = random_residuals
    verdicts = np.array(rb.verdicts)
    cert = (b.caveats == 0) & (b.outcome == 0)
    assert cert.sum() >= 700
    assert np.mean(verdicts[cert] == "zero") >= 0.98
    zero = verdicts == "zero"
    assert np.all(np.abs(rb.value[zero]) <= rb.bound[zero])
    neg, pos, jump = verdicts == "negative", verdicts == "positive", verdicts == "jump"
    assert np.all(rb.value[neg] < -rb.bound[neg]) and np.all(rb.value[pos] > rb.bound[pos])
    assert np.all(np.isnan(rb.value[jump]))
    assert np.all(verdicts[b.outcome == 1] == "attacker_wins")


def test_the_gradient_is_the_envelope_gradient_at_adr_states(random_residuals):
    """Where the terminal point bounds the ADR and the residual is zero, the gradient of V
    from the solver's differences is the analytic one of the envelope theorem (the
    Lagrange multipliers of the constraint t_A = t_D at the terminal point, written in
    tests/reference/l_trace.py independently of the core): within 1e-6 relative
    (measured: at most 2.2e-7, median 3.5e-9, over 823 states)."""
    from reference.l_trace import value_gradient

    states, b, rb = random_residuals
    checked = 0
    for i, z in enumerate(states):
        if not (b.caveats[i] == 0 and b.outcome[i] == 0 and b.strategy[i] == 1 and rb.verdicts[i] == "zero"):
            continue
        st = dict(xa=z[0:2], va=z[2:4], ua=1.0, xd=z[4:6], vd=z[6:8], ud=2.0, mu=1.0, target=np.zeros(2))
        g = value_gradient(st, b.terminal_point[i], b.terminal_time[i])
        assert np.abs(g - rb.gradient[i]).max() <= 1e-6 * (1.0 + np.abs(g).max()), (i, g, rb.gradient[i])
        checked += 1
    assert checked >= 700


def test_bad_step_is_refused_by_name():
    g = game_of(z_of(STATE))
    with pytest.raises(dampedra.OutOfRangeError, match="step"):
        g.isaacs_residual(step=-1.0)
    with pytest.raises(dampedra.OutOfRangeError, match="step"):
        g.isaacs_residual(step=0.5)
    with pytest.raises(TypeError):
        g.isaacs_residual(include_r_iii="yes")


def test_the_batch_equals_the_single_states():
    states = dampedra.BoxSampler()(np.random.default_rng(3), 12)
    states[0] = z_of(STATE)
    rb = dampedra.isaacs_residual_batch(states, 1.0, 2.0, 1.0, threads=2)
    assert len(rb) == 12 and sum(rb.counts().values()) == 12 and "attacker_wins" in rb.counts()
    for i, z in enumerate(states):
        r = game_of(z).isaacs_residual()
        assert rb.verdicts[i] == r.verdict
        np.testing.assert_array_equal(rb.value[i], r.value)
        np.testing.assert_array_equal(rb.gradient[i], r.gradient)
    with pytest.raises(dampedra.OutOfRangeError, match="step"):
        dampedra.isaacs_residual_batch(states, 1.0, 2.0, 1.0, step=0.0)
    with pytest.raises(ValueError, match="states"):
        dampedra.isaacs_residual_batch(states[:, :7], 1.0, 2.0, 1.0)


#: Two consecutive states (t = 0.75 and 0.76, dt = 0.01) of the paper's case 1 played by
#: the attacker's best response against the optimal defender (seed 1): the exploit that
#: steers the play into a jump of T*, where the re-solved value falls from 0.802 to 0.653.
CASE_1_EXPLOIT_STEP = (
    [0.8348018694729226, 0.03870008747818231, -0.3882182843788783, 0.22917715989106438,
     0.8395729888682472, 0.006385802672658221, -0.47960856830472387, 0.5533569108086206],
    [0.8309491911052744, 0.040945922186681645, -0.38232720759568856, 0.22000506860214022,
     0.8348028757394148, 0.011991441892614323, -0.47442270056025454, 0.5677469498242127],
)


def test_at_the_t_star_jump_the_judge_exploits_the_residual_reports_the_jump():
    """Bisected along the step where the exploit of case 1 crosses the jump of T*, V
    jumps by more than 0.1 with the defender winning on both sides; there the residual
    says the value is not differentiable (no number), while at the step before it is
    zero within its bound."""
    z0, z1 = (np.array(z) for z in CASE_1_EXPLOIT_STEP)
    solve = lambda s: game_of(z0 + s * (z1 - z0)).solve()  # noqa: E731
    v0, v1 = solve(0.0).value, solve(1.0).value
    assert v0 - v1 > 0.1
    lo, hi = 0.0, 1.0
    for _ in range(55):
        m = 0.5 * (lo + hi)
        lo, hi = (m, hi) if solve(m).value > 0.5 * (v0 + v1) else (lo, m)
    a, b = solve(lo), solve(hi)
    assert a.winner == b.winner == "defender" and a.value - b.value > 0.1, (a.value, b.value)
    r = game_of(z0 + lo * (z1 - z0)).isaacs_residual()
    assert r.verdict == "jump" and np.isnan(r.value), r
    before = game_of(z0).isaacs_residual()
    assert before.verdict == "zero" and abs(before.value) <= before.bound, before


def test_guarantees_state_what_each_side_is_held_to(random_residuals):
    """Game.guarantees() on random states: V and its certificate are the solve's, the
    residual's verdict is the residual's, the attacker's safe value is never below V (it
    restricts the terminal points), and V passes the checks exactly where it is certified
    and the attacker wins or the residual is zero; the summary says so in words."""
    states, b, rb = random_residuals
    for i in range(0, 1000, 25):
        z = states[i]
        gr = game_of(z).guarantees()
        assert gr.value == b.value[i] and gr.residual == rb.verdicts[i]
        assert gr.certified == (b.caveats[i] == 0)
        assert gr.safe_value >= gr.value - 1e-12 * (1.0 + gr.value)
        assert gr.checks_pass == (gr.certified and (gr.winner == "attacker" or gr.residual == "zero"))
        text = gr.summary()
        assert ("passes every check" in text) == gr.checks_pass
        assert ("no defender guarantee" in text) == (gr.winner == "defender")
    c1 = dampedra.Game.paper_case(1).guarantees()
    assert c1.checks_pass and c1.safe_value == pytest.approx(c1.value, abs=1e-9)
    c2 = dampedra.Game.paper_case(2).guarantees()
    assert not c2.certified and not c2.checks_pass and "fails a check" in c2.summary()
