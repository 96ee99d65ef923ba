"""Environments for learning agents (dampedra.env): Gymnasium's and PettingZoo's own
checkers, episodes equal to simulate bitwise, the vector env equal to the single env per
game bitwise, reproducible resets, bad actions."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

gym = pytest.importorskip("gymnasium")

import dampedra  # noqa: E402
from dampedra.env import (  # noqa: E402
    OBSERVATION_LAYOUT,
    ReachAvoidEnv,
    ReachAvoidParallelEnv,
    VectorReachAvoidEnv,
    evaluate,
)

KW = dict(dt=0.01, capture_radius=0.05, t_max=4.0)


@pytest.mark.parametrize("role, action", [("attacker", "cartesian"), ("attacker", "normalized"),
                                          ("defender", "normalized"), ("attacker", "polar"),
                                          ("defender", "cartesian")])
def test_gymnasium_env_checker(role, action):
    from gymnasium.utils.env_checker import check_env

    env = ReachAvoidEnv(role, action=action, **KW)
    with warnings.catch_warnings():
        # Gymnasium recommends a [-1, 1] action box; the thrust layouts of a player whose
        # bound is not 1 are documented choices ("normalized" is the recommended one)
        warnings.filterwarnings("ignore", message=".*symmetric and normalized space.*")
        check_env(env, skip_render_check=True)
    assert env.observation_space.shape == (len(OBSERVATION_LAYOUT),)


def test_pettingzoo_parallel_api():
    pz = pytest.importorskip("pettingzoo.test")
    pz.parallel_api_test(ReachAvoidParallelEnv(action="normalized", expert=False, **KW), num_cycles=300)


def _game(state, ua=1.0, ud=2.0, mu=1.0, target=(0.0, 0.0)):
    return dampedra.Game(dampedra.Player(tuple(state[0:2]), tuple(state[2:4]), ua),
                         dampedra.Player(tuple(state[4:6]), tuple(state[6:8]), ud), mu, target)


@pytest.mark.parametrize("role, opponent", [("attacker", "robust"), ("defender", "optimal"),
                                            ("attacker", "pure_pursuit"), ("defender", "safe")])
def test_an_expert_episode_is_simulate_bitwise(role, opponent):
    """The learner plays ``info["expert_action"]`` every step: the episode is
    ``simulate`` with ``"optimal"`` in the learner's role, state by state, bitwise."""
    env = ReachAvoidEnv(role, opponent, **KW)
    for seed in (0, 1, 2):
        obs, info = env.reset(seed=seed)
        game = _game(env.state)
        states = [env.state]
        done = False
        while not done:
            assert np.array_equal(info["expert_action"], env.expert_action())
            obs, reward, term, trunc, info = env.step(info["expert_action"] if "expert_action" in info else
                                                      np.zeros(2))
            states.append(env.state)
            done = term or trunc
        sides = ("optimal", opponent) if role == "attacker" else (opponent, "optimal")
        sim = dampedra.simulate(game, *sides, dt=KW["dt"], capture_radius=KW["capture_radius"], t_max=KW["t_max"])
        ref = np.column_stack([sim.attacker_positions, sim.attacker_velocities, sim.defender_positions,
                               sim.defender_velocities])
        assert np.array_equal(np.array(states), ref), (role, opponent, seed)
        assert info["ending"] == sim.ending and info["t"] == sim.end_time


def test_expert_info_is_the_solution():
    env = ReachAvoidEnv("defender", **KW)
    env.reset(seed=4)
    for _ in range(5):
        _, _, term, trunc, info = env.step(env.action_space.sample() * 0.5)
        if term or trunc:
            break
        sol = _game(env.state).solve()
        assert info["value"] == pytest.approx(sol.value, abs=0) or (np.isnan(info["value"]) and np.isnan(sol.value))
        assert info["certified"] == sol.certified and info["attacker_wins"] == (sol.winner == "attacker")


def test_resets_are_reproducible_and_episodes_too():
    def episode(seed):
        env = ReachAvoidEnv("attacker", "robust", **KW)
        env.action_space.seed(seed)
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for _ in range(40):
            obs, r, term, trunc, _ = env.step(env.action_space.sample())
            out.append(np.append(obs, r))
            if term or trunc:
                break
        return out

    a, b, c = episode(3), episode(3), episode(4)
    assert len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))
    assert not np.array_equal(a[0], c[0])


def test_the_vector_env_equals_the_single_env_per_game():
    n, seed = 6, 10
    venv = VectorReachAvoidEnv(n, "attacker", "robust", **KW)
    sync = gym.vector.SyncVectorEnv([lambda: ReachAvoidEnv("attacker", "robust", expert=False, **KW)
                                     for _ in range(n)])
    o1, _ = venv.reset(seed=seed)
    o2, _ = sync.reset(seed=seed)
    assert np.array_equal(o1, o2)
    rng = np.random.default_rng(0)
    resets = 0
    for _ in range(500):
        a = rng.uniform(-1.5, 1.5, size=(n, 2))  # some outside the disk: the same clip in both
        r1 = venv.step(a)
        r2 = sync.step(a)
        for x, y in zip(r1[:4], r2[:4]):
            assert np.array_equal(x, y)
        resets += int(np.count_nonzero(r1[2] | r1[3]))
    assert resets >= n  # autoresets were exercised


def test_actions_outside_the_disk_are_scaled_and_bad_ones_refused():
    env = ReachAvoidEnv("attacker", "pure_pursuit", expert=False, **KW)
    env.reset(seed=0)
    s0 = env.state
    env.step(np.array([3.0, 4.0]))  # |u| = 5 > u_A = 1: played as (0.6, 0.8)
    s1 = env.state
    env.reset(seed=0)
    env.step(np.array([0.6, 0.8]))
    assert np.allclose(env.state, s1, rtol=0, atol=1e-15) and not np.array_equal(s0, s1)
    for bad, cls, text in (([np.nan, 0.0], dampedra.NonFiniteError, "finite"),
                           ([1.0, 2.0, 3.0], dampedra.ShapeError, "shape"),
                           ([np.inf, 0.0], dampedra.NonFiniteError, "finite")):
        with pytest.raises(cls, match=text) as e:
            env.step(np.array(bad))
        assert e.value.argument == "action"
    with pytest.raises(ValueError, match="role"):
        ReachAvoidEnv("referee")
    with pytest.raises(ValueError, match="safe_path"):
        ReachAvoidEnv("attacker", "safe_path")
    with pytest.raises(ValueError, match="strategy"):
        ReachAvoidEnv("attacker", "safe")  # the attacker's strategy is no defender's
    with pytest.raises(dampedra.ThrustOrderError):
        ReachAvoidEnv("attacker", attacker_max_accel=3.0)
    venv = VectorReachAvoidEnv(3, "defender", **KW)
    venv.reset(seed=1)
    with pytest.raises(ValueError, match=r"game 1"):
        venv.step(np.array([[0.0, 0.0], [np.nan, 1.0], [0.0, 0.0]]))


def test_a_callable_opponent_plays_like_its_name():
    """A callable that returns pure pursuit's control gives the named opponent's episode."""
    def chase(gs):
        d = np.subtract(gs.attacker_position, gs.defender_position)
        return gs.defender_max_accel, d

    episodes = []
    for opp in ("pure_pursuit", chase):
        env = ReachAvoidEnv("attacker", opp, expert=False, **KW)
        env.reset(seed=7)
        seq = []
        for _ in range(100):
            _, _, term, trunc, _ = env.step(np.array([0.3, -0.9]))
            seq.append(env.state)
            if term or trunc:
                break
        episodes.append(np.array(seq))
    assert episodes[0].shape == episodes[1].shape
    assert np.allclose(episodes[0], episodes[1], rtol=0, atol=1e-12)


def test_evaluate_the_expert_policy():
    """The expert policy as an attacker against the robust defender: its win rate is the
    solver's share of attacker wins on these initial states, up to the discretisation."""
    kw = dict(KW, t_max=3.0)
    env = ReachAvoidEnv("attacker", "robust", **kw)
    ev = evaluate(lambda obs: env.expert_action(obs), 24, "attacker", "robust", judge=False, seed=5, **kw)
    lo, hi = ev.win_rate_ci
    assert lo <= ev.win_rate <= hi and sum(ev.endings.values()) == 24 and ev.exploitability is None
    venv = VectorReachAvoidEnv(24, "attacker", "robust", **kw)
    venv.reset(seed=5)
    share = float(np.mean(dampedra.solve_batch(venv.states, 1.0, 2.0, 1.0).outcome == 1))
    assert abs(ev.win_rate - share) <= 2 / 24, (ev.win_rate, share)
    assert "win rate" in ev.summary()


def test_evaluate_judges_the_policy_with_a_best_response():
    """A naive attacker (full thrust at the target) judged by the defender's best
    response: the judge's baseline (robust against the policy, played by simulate through
    the policy's strategy) is the final distance of the same episode in the vector env."""
    kw = dict(KW, t_max=2.0)

    def straight(obs):
        d = -obs[0:2]
        return d / np.linalg.norm(d)

    ev = evaluate(straight, 6, "attacker", "robust", judge=True, judge_states=1, judge_evaluations=40, seed=2, **kw)
    (br,) = ev.exploitability
    assert br.role == "defender" and br.gain >= 0
    venv = VectorReachAvoidEnv(6, "attacker", "robust", **kw)
    obs, _ = venv.reset(seed=2)
    game = _game(venv.states[0])
    from dampedra.env import _Config, policy_strategy

    cfg = venv.cfg
    assert isinstance(cfg, _Config)
    sim = dampedra.simulate(game, policy_strategy(straight, "attacker", cfg), "robust", dt=kw["dt"],
                            capture_radius=kw["capture_radius"], t_max=kw["t_max"])
    want = sim.final_distance if sim.ending != "target_reached" else 0.0
    assert br.baseline == pytest.approx(want, abs=1e-12)
    while True:  # the same episode in the vector env
        obs, _, term, trunc, _ = venv.step(np.array([straight(o) for o in obs]))
        if term[0] or trunc[0]:
            break
    got = float(np.hypot(*venv.states[0, 0:2])) if not (term[0] and venv._ending[0] == 1) else 0.0
    assert got == pytest.approx(want, abs=1e-12)


def test_render_and_the_episode_as_a_simulation_result():
    """``episode()`` of an expert episode is simulate's result (states, controls, times);
    ``render()`` draws it as an RGB array."""
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    env = ReachAvoidEnv("defender", "optimal", render_mode="rgb_array", **KW)
    obs, info = env.reset(seed=1)
    game = _game(env.state)
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(info["expert_action"])
        done = term or trunc
    ep = env.episode()
    sim = dampedra.simulate(game, "optimal", "optimal", dt=KW["dt"], capture_radius=KW["capture_radius"],
                            t_max=KW["t_max"])
    for k in ("times", "attacker_positions", "defender_velocities", "attacker_controls", "defender_controls"):
        assert np.array_equal(getattr(ep, k), getattr(sim, k)), k
    assert ep.ending == sim.ending and ep.final_distance == sim.final_distance
    img = env.render()
    assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3 and img.std() > 0
    env.close()


def test_the_core_step_refuses_clocks_outside_the_horizon():
    from dampedra import _core

    s = np.array([[1.0, 1.0, 0.0, 0.0, -1.0, -1.0, 0.0, 0.0]])
    args = (None, None, "pure_pursuit", "pure_pursuit", 1.0, 2.0, 1.0, (0.0, 0.0), 0.01, 0.05, 0.05, 1.0)
    running = np.full(1, _core.ENV_RUNNING, np.uint8)
    for times, steps, endings, name in ((5.0, 0, running, "times"), (-1.0, 0, running, "times"),
                                        (1.0, 100, running, "times"), (0.0, 101, running, "steps"),
                                        (0.0, 0, np.full(1, 7, np.uint8), "endings")):
        with pytest.raises(dampedra.OutOfRangeError, match=rf"{name}\[0\]"):
            _core.env_step(s, np.array([times]), np.array([steps], np.uint64), endings, *args)
    env = ReachAvoidEnv("attacker", "pure_pursuit", expert=False, **KW)
    env.reset(seed=0)
    env.step(np.array([1.7e308, 1.7e308]))  # finite, its length overflows: scaled onto the rim
    env2 = ReachAvoidEnv("attacker", "pure_pursuit", expert=False, **KW)
    env2.reset(seed=0)
    env2.step(np.array([1.0, 1.0]) / np.sqrt(2.0))
    assert np.allclose(env.state, env2.state, rtol=0, atol=1e-14)


# ----------------------------------------------------------------------------- teams


def test_team_env_passes_pettingzoo_and_one_on_one_is_the_two_player_env():
    """N vs M (PettingZoo's parallel API test for 2 vs 2 and 3 vs 2); with one attacker and
    one defender, the same initial state and the same actions, the team environment plays
    ReachAvoidParallelEnv's game bitwise (states, rewards, endings and times)."""
    pz = pytest.importorskip("pettingzoo.test")
    from dampedra.env import TeamReachAvoidParallelEnv

    for n, m in ((2, 2), (3, 2)):
        pz.parallel_api_test(TeamReachAvoidParallelEnv(n, m, action="normalized", **KW), num_cycles=300)
    s0 = np.array([0.6, -0.4, 0.2, 0.5, -0.5, 0.3, 0.4, -0.2])
    team = TeamReachAvoidParallelEnv(1, 1, sampler=lambda rng, k, n, m: (s0[:4].reshape(1, 1, 4),
                                                                         s0[4:].reshape(1, 1, 4)), **KW)
    pair = ReachAvoidParallelEnv(sampler=lambda rng, k: s0.reshape(1, 8), expert=False, **KW)
    to, _ = team.reset(seed=0)
    po, _ = pair.reset(seed=0)
    rng = np.random.default_rng(4)
    steps = 0
    while pair.agents:
        ua, ud = rng.uniform(-1, 1, 2), rng.uniform(-2, 2, 2)
        po, pr, pt, ptr, pi = pair.step({"attacker": ua, "defender": ud})
        to, tr, tt, ttr, ti = team.step({"attacker_0": ua, "defender_0": ud})
        steps += 1
        assert np.array_equal(to["attacker_0"][:8], po["attacker"][:8]), steps
        assert tr["attacker_0"] == pr["attacker"] and tr["defender_0"] == pr["defender"], steps
        assert (tt["attacker_0"], ttr["attacker_0"]) == (pt["attacker"], ptr["attacker"])
        assert ti["attacker_0"]["t"] == pi["attacker"]["t"]
    assert not team.agents and steps > 5
    assert ti["attacker_0"]["ending"] == pi["attacker"]["ending"]


def test_team_env_captures_take_both_players_out():
    """2 vs 2, defenders flying at their nearest attacker, attackers at the target: each
    capture takes out the attacker and its captor (terminated, flags 0 in every
    observation, out of ``agents``); the episode ends with the last attacker; resets with
    a seed repeat; bad actions are refused by name."""
    from dampedra.env import TeamReachAvoidParallelEnv

    env = TeamReachAvoidParallelEnv(2, 2, capture_radius=0.1, t_max=6.0, action="cartesian")
    n, m = 2, 2
    first, _ = env.reset(seed=11)
    again, _ = env.reset(seed=11)
    assert all(np.array_equal(first[a], again[a]) for a in first)
    layout = env.observation_layout()
    assert len(layout) == env.observation_space("attacker_0").shape[0] == 5 * (n + m) + 5
    with pytest.raises(ValueError, match="defender_1"):
        env.step({a: np.zeros(2) for a in env.agents if a != "defender_1"})
    with pytest.raises(ValueError, match=r"actions\['attacker_0'\] must be finite"):
        env.step({**{a: np.zeros(2) for a in env.agents}, "attacker_0": np.array([np.nan, 0.0])})
    obs = first["attacker_0"]
    captures, done = [], {}
    while env.agents:
        A = obs[:4 * n].reshape(n, 4)
        D = obs[4 * n:4 * (n + m)].reshape(m, 4)
        flags = obs[4 * (n + m):5 * (n + m)]
        acts = {}
        for a in env.agents:
            k = int(a.split("_")[1])
            if a.startswith("attacker"):
                aim = -A[k, :2]
                acts[a] = aim / np.hypot(*aim)
            else:
                live = [i for i in range(n) if flags[i]]
                i = min(live, key=lambda i: np.hypot(*(A[i, :2] - D[k, :2])))
                aim = A[i, :2] + 0.3 * A[i, 2:] - D[k, :2]
                acts[a] = 2.0 * aim / np.hypot(*aim)
        out, rew, term, trunc, info = env.step(acts)
        obs = next(iter(out.values()))
        for a in out:
            if term[a] or trunc[a]:
                done[a] = info[a]["ending"]
        caps = sorted(a for a in out if info[a]["ending"] == "capture")
        if caps:
            captures.append(caps)
            assert len(caps) == 2 and caps[0].startswith("attacker") and caps[1].startswith("defender")
            i, j = int(caps[0][-1]), int(caps[1][-1])
            assert obs[4 * (n + m) + i] == 0.0 and obs[4 * (n + m) + n + j] == 0.0
            assert rew[caps[1]] > 0.0 and caps[0] not in env.agents and caps[1] not in env.agents
    assert captures, "no capture in this episode"
    assert set(done) == set(env.possible_agents)
