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
