"""Environments for learning agents: Gymnasium and PettingZoo, with the exact solver as
expert and opponent (``pip install 'dampedra[env]'``).

* :class:`ReachAvoidEnv` (Gymnasium): one learner, attacker or defender, against any of
  the library's strategies or a callable.
* :class:`VectorReachAvoidEnv` (Gymnasium's vector API): many games stepped at once in the
  Rust core, in parallel.
* :class:`ReachAvoidParallelEnv` (PettingZoo's parallel API): both players learn.
* :class:`TeamReachAvoidParallelEnv` (PettingZoo's parallel API): N attackers against M
  defenders, every player a learner.
* :func:`evaluate`: a policy's win rate and final distance with confidence intervals, and
  its exploitability by the best-response judge.

Every environment steps its games exactly as :func:`dampedra.simulate` does (the same
zero-order-hold step with its certified event search, the same clock and horizon, the
opponent's strategy solved in the state at every step): an episode whose learner plays
:meth:`ReachAvoidEnv.expert_action` is ``simulate`` with ``"optimal"`` in the learner's
role, bitwise.

Observation (``float64``, shape ``(13,)``, :data:`OBSERVATION_LAYOUT`)::

    [x_A, y_A, vx_A, vy_A, x_D, y_D, vx_D, vy_D, u_A, u_D, mu, target_x, target_y]

With ``relative=True`` the two positions are given relative to the target (the last two
entries still hold the target itself).

Action: the learner's thrust vector ``(u_x, u_y)`` in a ``Box(-u_max, u_max, (2,))``. It
is mapped into the disk ``|u| <= u_max``: a vector inside is played as it is, one outside
is scaled onto the rim (``u_max / |u|``); a NaN or infinite entry or a wrong shape is an
error that names the action. With ``action="normalized"`` it is the thrust vector in units
of ``u_max`` (a ``Box(-1, 1, (2,))``, mapped into the unit disk), and with
``action="polar"`` it is ``(thrust, heading)`` in ``[0, u_max] x [-pi, pi]`` (thrust clipped
into ``[0, u_max]``). ``expert_action`` is always the thrust vector.

Reward (default; ``reward=`` takes a callable instead): the change of the attacker's
distance to the target over the step, signed for the learner (the attacker gains when it
comes nearer, the defender when it moves away), plus ``terminal_reward`` when the episode
ends in the learner's favour (the attacker reaches the target, the defender captures) and
minus it when it ends against the learner. Summed over an episode the distance part is
``d_0 - d_end`` for the attacker: the game's payoff, the distance at the end.

``terminated``: capture or target reached; ``truncated``: the horizon ``t_max``.
``info`` holds ``t``, ``ending`` and, with ``expert=True`` (the default of the single
environments), ``expert_action`` (the solver's optimal control for the learner in the new
state, for imitation learning), ``value`` (V, NaN where the attacker wins),
``attacker_wins`` and ``certified``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Optional, Union

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
    from gymnasium.utils import seeding
    from gymnasium.vector import AutoresetMode, VectorEnv
except ImportError:  # pragma: no cover - the env extra
    raise ImportError("dampedra.env needs gymnasium: pip install 'dampedra[env]'") from None

from . import _core
from ._validate import (
    MAX_MAGNITUDE,
    NonFiniteError,
    ShapeError,
    confidence_level,
    finite_scalar,
    named_error,
    nonnegative_int,
    positive_int,
    vector2,
)
from .persist import Record
from .montecarlo import BoxSampler
from .simulate import GameState, control_vector, strategy

__all__ = [
    "OBSERVATION_LAYOUT",
    "ReachAvoidEnv",
    "ReachAvoidParallelEnv",
    "TeamReachAvoidParallelEnv",
    "VectorReachAvoidEnv",
    "Evaluation",
    "evaluate",
    "default_opponent",
]

#: The entries of an observation, in order.
OBSERVATION_LAYOUT = ("attacker_x", "attacker_y", "attacker_vx", "attacker_vy", "defender_x", "defender_y",
                      "defender_vx", "defender_vy", "attacker_max_accel", "defender_max_accel", "damping",
                      "target_x", "target_y")
ROLES = ("attacker", "defender")
#: The action layouts: a thrust vector, the same in units of the player's bound, or
#: (thrust, heading).
ACTION_LAYOUTS = ("cartesian", "normalized", "polar")
RUNNING = int(_core.ENV_RUNNING)
ENDINGS = tuple(_core.ENDING_NAMES)
CAPTURE, TARGET_REACHED, TIMEOUT = (ENDINGS.index(n) for n in ("capture", "target_reached", "timeout"))


def default_opponent(role: str) -> str:
    """The opponent a learner of ``role`` meets by default: the robust defender for an
    attacker learner (the defender that holds against an adaptive attacker), the optimal
    attacker for a defender learner."""
    return "robust" if role == "attacker" else "optimal"


def _role(role: Any) -> str:
    if role not in ROLES:
        raise ValueError(f"role must be 'attacker' or 'defender', got {role!r}")
    return str(role)


def _other(role: str) -> str:
    return "defender" if role == "attacker" else "attacker"


@dataclass(frozen=True)
class _Config:
    """The checked constants and settings shared by the environments."""

    role: str
    opponent: Any  # a strategy name, or a callable (GameState) -> (accel, heading)
    ua: float
    ud: float
    mu: float
    target: tuple
    dt: float
    capture_radius: float
    target_radius: float
    t_max: float
    relative: bool
    action: str
    terminal_reward: float
    reward: Optional[Callable]
    sampler: Callable

    @classmethod
    def make(cls, role, opponent, attacker_max_accel, defender_max_accel, damping, target, dt, capture_radius,
             target_radius, t_max, relative, action, terminal_reward, reward, sampler, *, learners=1):
        role = _role(role) if learners == 1 else "attacker"
        ua = finite_scalar(attacker_max_accel, "attacker_max_accel", positive=True)
        ud = finite_scalar(defender_max_accel, "defender_max_accel", positive=True)
        mu = finite_scalar(damping, "damping", nonnegative=True)
        tg = vector2(target, "target")
        dt = finite_scalar(dt, "dt", positive=True)
        cr = finite_scalar(capture_radius, "capture_radius", nonnegative=True)
        tr = cr if target_radius is None else finite_scalar(target_radius, "target_radius", nonnegative=True)
        t_max = finite_scalar(t_max, "t_max", positive=True)
        # the core checks the thrust order, the damping and the step limit once, here
        _core.env_initial_endings(np.zeros((0, 8)), ua, ud, mu, tg, cr, tr)
        _core.env_step(np.zeros((0, 8)), np.zeros(0), np.zeros(0, np.uint64), np.zeros(0, np.uint8), None, None,
                       "pure_pursuit", "pure_pursuit", ua, ud, mu, tg, dt, cr, tr, t_max)
        if action not in ACTION_LAYOUTS:
            raise ValueError(f"action must be one of {ACTION_LAYOUTS}, got {action!r}")
        if learners == 1:
            opponent = default_opponent(role) if opponent is None else opponent
            if isinstance(opponent, str):
                if opponent == "safe_path":
                    raise ValueError("opponent: 'safe_path' commits to a path over many steps; an environment's "
                                     "opponent is solved afresh every step (use 'safe')")
                strategy(opponent, _other(role))  # the name and the role
            elif not callable(opponent):
                raise TypeError(f"opponent must be a strategy name or a callable (GameState) -> (accel, heading), "
                                f"got {type(opponent).__name__}")
        terminal_reward = finite_scalar(terminal_reward, "terminal_reward")
        if reward is not None and not callable(reward):
            raise TypeError(f"reward must be a callable or None, got {type(reward).__name__}")
        sampler = BoxSampler() if sampler is None else sampler
        if not callable(sampler):
            raise TypeError(f"sampler must be callable (rng, n) -> (n, 8), got {type(sampler).__name__}")
        return cls(role, opponent, ua, ud, mu, tg, dt, cr, tr, t_max, bool(relative), action,
                   float(terminal_reward), reward, sampler)

    def u_max(self, role: str) -> float:
        return self.ua if role == "attacker" else self.ud

    def observation_space(self) -> spaces.Box:
        # the library's own bound on magnitudes (states beyond it are refused)
        high = np.full(13, MAX_MAGNITUDE)
        low = -high
        low[8:11] = 0.0  # thrust bounds and damping
        return spaces.Box(low, high, dtype=np.float64)

    def action_space(self, role: str) -> spaces.Box:
        u = self.u_max(role)
        if self.action == "polar":
            return spaces.Box(np.array([0.0, -math.pi]), np.array([u, math.pi]), dtype=np.float64)
        if self.action == "normalized":
            return spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float64)
        return spaces.Box(-u, u, shape=(2,), dtype=np.float64)

    def observe(self, states: np.ndarray) -> np.ndarray:
        n = states.shape[0]
        obs = np.empty((n, 13))
        obs[:, :8] = states
        if self.relative:
            obs[:, [0, 4]] -= self.target[0]
            obs[:, [1, 5]] -= self.target[1]
        obs[:, 8], obs[:, 9], obs[:, 10] = self.ua, self.ud, self.mu
        obs[:, 11], obs[:, 12] = self.target
        return obs

    def actions(self, a: Any, n: int, role: str, name: str = "action") -> np.ndarray:
        """Thrust vectors ``(n, 2)`` of the learners' actions (the core maps them into
        the disk); errors name the action."""
        arr = np.asarray(a, dtype=np.float64) if not isinstance(a, np.ndarray) else a.astype(np.float64, copy=False)
        want = (n, 2) if n > 1 or arr.ndim == 2 else (2,)
        if arr.shape != want and arr.size == 2 * n:
            arr = arr.reshape(want)
        if arr.shape != want:
            raise named_error(ShapeError(f"{name} must have shape {want}, got {arr.shape}"), name)
        arr = arr.reshape(n, 2)
        if not np.all(np.isfinite(arr)):
            k = int(np.nonzero(~np.all(np.isfinite(arr), axis=1))[0][0])
            where = f" (game {k})" if n > 1 else ""
            raise named_error(NonFiniteError(f"{name} must be finite, got {arr[k].tolist()}{where}"), name)
        if self.action == "polar":
            thrust = np.clip(arr[:, 0], 0.0, self.u_max(role))
            arr = np.column_stack([thrust * np.cos(arr[:, 1]), thrust * np.sin(arr[:, 1])])
        elif self.action == "normalized":
            arr = arr * self.u_max(role)
        return np.ascontiguousarray(arr)

    def rewards(self, before: np.ndarray, after: np.ndarray, endings: np.ndarray, role: str) -> np.ndarray:
        if self.reward is not None:
            return np.array([float(self.reward(before[k], after[k], ENDINGS[e] if e != RUNNING else None, role))
                             for k, e in enumerate(endings)])
        tx, ty = self.target
        d0 = np.hypot(before[:, 0] - tx, before[:, 1] - ty)
        d1 = np.hypot(after[:, 0] - tx, after[:, 1] - ty)
        sign = 1.0 if role == "attacker" else -1.0
        r = sign * (d0 - d1)
        win = TARGET_REACHED if role == "attacker" else CAPTURE
        lose = CAPTURE if role == "attacker" else TARGET_REACHED
        r = r + self.terminal_reward * ((endings == win).astype(float) - (endings == lose).astype(float))
        return r

    def draw(self, rng: np.random.Generator) -> np.ndarray:
        """One initial state from the sampler: redrawn until the game has not ended at
        ``t = 0`` (no capture, not at the target); an error after 1,000 tries."""
        for _ in range(1000):
            s = np.asarray(self.sampler(rng, 1), dtype=np.float64).reshape(-1)
            if s.shape != (8,):
                raise ValueError(f"the sampler must return an array of shape (1, 8), got {np.shape(s)}")
            if not np.all(np.isfinite(s)):
                raise ValueError(f"the sampler returned a non-finite state {s.tolist()}")
            if (s[0], s[1]) == (s[4], s[5]):
                continue
            e = _core.env_initial_endings(s.reshape(1, 8), self.ua, self.ud, self.mu, self.target,
                                          self.capture_radius, self.target_radius)
            if e[0] == RUNNING:
                return s
        raise ValueError("the sampler gave 1,000 states in a row that start captured or at the target")

    def game_state(self, state: np.ndarray, t: float) -> GameState:
        s = [float(v) for v in state]
        return GameState(float(t), (s[0], s[1]), (s[2], s[3]), (s[4], s[5]), (s[6], s[7]), self.ua, self.ud,
                         self.mu, self.target)

    def step(self, states, times, steps, endings, attacker_u, defender_u, threads: int = 0):
        """One core step; the named strategies of the players without actions."""
        sa = self.opponent if isinstance(self.opponent, str) and attacker_u is None else "pure_pursuit"
        sd = self.opponent if isinstance(self.opponent, str) and defender_u is None else "pure_pursuit"
        return _core.env_step(states, times, steps, endings, attacker_u, defender_u, sa, sd, self.ua, self.ud,
                              self.mu, self.target, self.dt, self.capture_radius, self.target_radius, self.t_max,
                              threads)

    def opponent_actions(self, states: np.ndarray, times: np.ndarray, role: str) -> Optional[np.ndarray]:
        """A callable opponent's controls ``(n, 2)`` (None for a named one)."""
        if isinstance(self.opponent, str):
            return None
        other = _other(role)
        u = self.u_max(other)
        return np.array([control_vector(self.opponent(self.game_state(states[k], times[k])), u, other)
                         for k in range(states.shape[0])], dtype=np.float64).reshape(-1, 2)

    def expert(self, states: np.ndarray, role: str, threads: int = 0):
        return _core.env_expert(states, role, self.ua, self.ud, self.mu, self.target, threads)


def _info(cfg: _Config, t: float, ending: int, expert: Optional[tuple], k: int = 0) -> dict:
    info: dict = {"t": float(t), "ending": ENDINGS[ending] if ending != RUNNING else None}
    if expert is not None:
        ctl, value, att, cav = expert
        info.update(expert_action=ctl[k].copy(), value=float(value[k]), attacker_wins=bool(att[k]),
                    certified=bool(cav[k] == 0))
    return info


class ReachAvoidEnv(gym.Env):
    """One learner, attacker or defender, against a strategy of the library (Gymnasium).

    Parameters
    ----------
    role : {"attacker", "defender"}
        The learner's side.
    opponent : str or callable, optional
        The other side: a strategy name of :func:`dampedra.simulate` the other role may
        play (not ``"safe_path"``), or a callable ``(GameState) -> (accel, heading)``.
        Default :func:`default_opponent`: ``"robust"`` against an attacker learner,
        ``"optimal"`` against a defender learner.
    attacker_max_accel, defender_max_accel, damping, target
        The game's constants (``u_A < u_D``).
    dt, capture_radius, target_radius, t_max
        As in :func:`dampedra.simulate` (``target_radius`` None: the capture radius).
    sampler : callable, optional
        ``(rng, n) -> (n, 8)`` initial states (default :class:`dampedra.BoxSampler`);
        ``reset(seed=...)`` makes the draws reproducible.
    relative : bool
        Positions relative to the target in the observation.
    action : {"cartesian", "normalized", "polar"}
        The action's layout (see the module docstring).
    terminal_reward : float
        The bonus (and penalty) of the default reward at the end of an episode.
    reward : callable, optional
        ``(state_before (8,), state_after (8,), ending name or None, role) -> float``
        instead of the default reward.
    expert : bool
        Put ``expert_action``, ``value``, ``attacker_wins`` and ``certified`` of the new
        state into ``info`` (one solve per step).
    render_mode : {None, "rgb_array", "human"}
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 30}

    def __init__(self, role: str = "attacker", opponent: Any = None, *, attacker_max_accel: float = 1.0,
                 defender_max_accel: float = 2.0, damping: float = 1.0, target: Any = (0.0, 0.0),
                 dt: float = 0.01, capture_radius: float = 0.05, target_radius: Optional[float] = None,
                 t_max: float = 10.0, sampler: Optional[Callable] = None, relative: bool = False,
                 action: str = "cartesian", terminal_reward: float = 1.0, reward: Optional[Callable] = None,
                 expert: bool = True, render_mode: Optional[str] = None):
        self.cfg = _Config.make(role, opponent, attacker_max_accel, defender_max_accel, damping, target, dt,
                                capture_radius, target_radius, t_max, relative, action, terminal_reward, reward,
                                sampler)
        if render_mode not in (None, "rgb_array", "human"):
            raise ValueError(f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}")
        self.render_mode = render_mode
        self.role = self.cfg.role
        self.opponent = self.cfg.opponent
        self.expert = bool(expert)
        self.observation_space = self.cfg.observation_space()
        self.action_space = self.cfg.action_space(self.role)
        self._state = np.zeros((1, 8))
        self._t = np.zeros(1)
        self._steps = np.zeros(1, np.uint64)
        self._ending = np.full(1, RUNNING, np.uint8)
        self._trail: list = []
        self._times: list = []
        self._played: list = []
        self._fig = None

    # -- Gymnasium API -------------------------------------------------------------

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        """A new episode from the sampler (``options={"state": (8,)}`` starts from that
        state instead)."""
        super().reset(seed=seed)
        state = None if options is None else options.get("state")
        if state is not None:
            s = np.asarray(state, dtype=np.float64).reshape(-1)
            if s.shape != (8,):
                raise named_error(ShapeError(f"options['state'] must be 8 finite numbers, got {state!r}"),
                                  "options['state']")
            if not np.all(np.isfinite(s)):
                raise named_error(NonFiniteError(f"options['state'] must be 8 finite numbers, got {state!r}"),
                                  "options['state']")
            e = _core.env_initial_endings(s.reshape(1, 8), self.cfg.ua, self.cfg.ud, self.cfg.mu, self.cfg.target,
                                          self.cfg.capture_radius, self.cfg.target_radius)
            if e[0] != RUNNING:
                raise ValueError(f"options['state'] starts the game ended ({ENDINGS[e[0]]})")
        else:
            s = self.cfg.draw(self.np_random)
        self._state = s.reshape(1, 8).copy()
        self._t = np.zeros(1)
        self._steps = np.zeros(1, np.uint64)
        self._ending = np.full(1, RUNNING, np.uint8)
        self._trail = [self._state[0].copy()]
        self._times = [0.0]
        self._played = []
        info = _info(self.cfg, 0.0, RUNNING, self.cfg.expert(self._state, self.role) if self.expert else None)
        return self.cfg.observe(self._state)[0], info

    def step(self, action: Any):
        """One step: the learner's ``action`` and the opponent's control held for ``dt``
        (shorter where the episode ends inside it). Returns ``(observation, reward,
        terminated, truncated, info)``."""
        if self._ending[0] != RUNNING:
            raise RuntimeError("the episode has ended: call reset() first")
        u = self.cfg.actions(action, 1, self.role)
        opp = self.cfg.opponent_actions(self._state, self._t, self.role)
        ua, ud = (u, opp) if self.role == "attacker" else (opp, u)
        before = self._state
        self._state, self._t, self._steps, self._ending, self._controls = self.cfg.step(
            self._state, self._t, self._steps, self._ending, ua, ud, threads=0)
        self._trail.append(self._state[0].copy())
        self._times.append(float(self._t[0]))
        self._played.append(self._controls[0].copy())
        e = int(self._ending[0])
        reward = float(self.cfg.rewards(before, self._state, self._ending, self.role)[0])
        terminated = e in (CAPTURE, TARGET_REACHED)
        truncated = e == TIMEOUT
        expert = self.cfg.expert(self._state, self.role, 0) if self.expert and e == RUNNING else None
        info = _info(self.cfg, float(self._t[0]), e, expert)
        if self.render_mode == "human":
            self.render()
        return self.cfg.observe(self._state)[0], reward, terminated, truncated, info

    def expert_action(self, state: Any = None) -> np.ndarray:
        """The solver's optimal control for the learner's role: in the current state, or
        in ``state`` (an observation, or the 8 state numbers); what the ``optimal``
        strategy plays there, bitwise."""
        s = self._state if state is None else self._state_of(state)
        return self.cfg.expert(s, self.role, 0)[0][0].copy()

    def _state_of(self, state: Any) -> np.ndarray:
        s = np.asarray(state, dtype=np.float64).reshape(-1)
        if s.shape not in ((8,), (13,)):
            raise ValueError(f"state must be 8 state numbers or a 13-entry observation, got shape {s.shape}")
        s = s[:8].copy()
        if s.size == 8 and np.asarray(state).size == 13 and self.cfg.relative:
            s[[0, 4]] += self.cfg.target[0]
            s[[1, 5]] += self.cfg.target[1]
        return s.reshape(1, 8)

    @property
    def state(self) -> np.ndarray:
        """The current state (8 numbers, absolute positions)."""
        return self._state[0].copy()

    @property
    def t(self) -> float:
        return float(self._t[0])

    def episode(self):
        """The episode so far as a :class:`dampedra.SimulationResult` (its figures and
        animation: ``.plot()``, ``.animate(path)``); its ``ending`` is ``"timeout"``
        until the episode has ended otherwise."""
        from .game import Game, Player
        from .simulate import SimulationResult

        tr = np.array(self._trail).reshape(-1, 8)
        ctl = np.array(self._played).reshape(-1, 4)
        s0 = tr[0]
        c = self.cfg
        game = Game(Player(tuple(s0[0:2]), tuple(s0[2:4]), c.ua), Player(tuple(s0[4:6]), tuple(s0[6:8]), c.ud),
                    c.mu, c.target)
        e = int(self._ending[0])
        opp = c.opponent if isinstance(c.opponent, str) else getattr(c.opponent, "__name__", "callable")
        names = ("learner", opp) if self.role == "attacker" else (opp, "learner")
        return SimulationResult(
            times=np.array(self._times), attacker_positions=tr[:, 0:2], attacker_velocities=tr[:, 2:4],
            defender_positions=tr[:, 4:6], defender_velocities=tr[:, 6:8], attacker_controls=ctl[:, 0:2],
            defender_controls=ctl[:, 2:4], ending=ENDINGS[e] if e != RUNNING else "timeout",
            final_distance=float(np.hypot(tr[-1, 0] - c.target[0], tr[-1, 1] - c.target[1])),
            end_time=float(self._times[-1]), game=game, attacker_strategy=names[0], defender_strategy=names[1],
            dt=c.dt, capture_radius=c.capture_radius, target_radius=c.target_radius, t_max=c.t_max)

    def render(self):
        """The episode so far, drawn as the library's trajectory figure
        (:func:`dampedra.plot.trajectories`): an RGB array with
        ``render_mode="rgb_array"``, a window with ``"human"``; None without a mode."""
        if self.render_mode is None:
            return None
        from .plot import require_pyplot, trajectories

        plt = require_pyplot()
        if self._fig is None:
            self._fig, self._ax = plt.subplots(figsize=(6.4, 4.8), dpi=100)
        self._ax.clear()
        trajectories(self.episode(), ax=self._ax, legend=False,
                     title=f"t = {self.t:.2f}" + ("" if self._ending[0] == RUNNING else
                                                  f", {ENDINGS[int(self._ending[0])].replace('_', ' ')}"))
        self._fig.canvas.draw()
        if self.render_mode == "human":
            plt.pause(1e-3)
            return None
        return np.asarray(self._fig.canvas.buffer_rgba())[..., :3].copy()

    def close(self):
        if self._fig is not None:
            from .plot import require_pyplot

            require_pyplot().close(self._fig)
            self._fig = None


class VectorReachAvoidEnv(VectorEnv):
    """``num_envs`` games of :class:`ReachAvoidEnv` stepped at once in the Rust core, in
    parallel (Gymnasium's vector API, autoreset on the next step like
    ``gymnasium.vector.SyncVectorEnv``).

    Game ``k`` equals a :class:`ReachAvoidEnv` reset with seed ``seed + k`` (as
    ``SyncVectorEnv.reset(seed=seed)`` seeds its environments), bitwise. The parameters
    are those of :class:`ReachAvoidEnv`, with ``expert`` off by default (a solve per game
    and step); ``threads`` caps the core's threads (default all cores). A callable
    opponent is called once per game and step in Python.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, role: str = "attacker", opponent: Any = None, *,
                 attacker_max_accel: float = 1.0, defender_max_accel: float = 2.0, damping: float = 1.0,
                 target: Any = (0.0, 0.0), dt: float = 0.01, capture_radius: float = 0.05,
                 target_radius: Optional[float] = None, t_max: float = 10.0, sampler: Optional[Callable] = None,
                 relative: bool = False, action: str = "cartesian", terminal_reward: float = 1.0,
                 reward: Optional[Callable] = None, expert: bool = False, threads: Optional[int] = None):
        self.num_envs = positive_int(num_envs, "num_envs")
        self.cfg = _Config.make(role, opponent, attacker_max_accel, defender_max_accel, damping, target, dt,
                                capture_radius, target_radius, t_max, relative, action, terminal_reward, reward,
                                sampler)
        self.role = self.cfg.role
        self.expert = bool(expert)
        self.threads = positive_int(threads, "threads", allow_none=True) or 0
        self.single_observation_space = self.cfg.observation_space()
        self.single_action_space = self.cfg.action_space(self.role)
        n = self.num_envs
        one_obs, one_act = self.cfg.observation_space(), self.cfg.action_space(self.role)
        self.observation_space = spaces.Box(np.tile(one_obs.low, (n, 1)), np.tile(one_obs.high, (n, 1)),
                                            dtype=np.float64)  # type: ignore[arg-type]
        self.action_space = spaces.Box(np.tile(one_act.low, (n, 1)), np.tile(one_act.high, (n, 1)),
                                       dtype=np.float64)  # type: ignore[arg-type]
        self._rngs = [seeding.np_random(None)[0] for _ in range(n)]
        self._state = np.zeros((n, 8))
        self._t = np.zeros(n)
        self._steps = np.zeros(n, np.uint64)
        self._ending = np.full(n, RUNNING, np.uint8)
        self._autoreset = np.zeros(n, dtype=bool)

    def reset(self, *, seed: Optional[Union[int, list]] = None, options: Optional[dict] = None):
        """Resets every game: game ``k`` with seed ``seed + k`` (or ``seed[k]``)."""
        n = self.num_envs
        if seed is not None:
            seeds = list(seed) if isinstance(seed, (list, tuple)) else [nonnegative_int(seed, "seed") + k
                                                                        for k in range(n)]
            if len(seeds) != n:
                raise ValueError(f"seed must be an int or {n} seeds, got {len(seeds)}")
            self._rngs = [seeding.np_random(int(s))[0] for s in seeds]
        for k in range(n):
            self._reset_game(k)
        self._autoreset[:] = False
        return self.cfg.observe(self._state), self._infos(None)

    def _reset_game(self, k: int) -> None:
        self._state[k] = self.cfg.draw(self._rngs[k])
        self._t[k] = 0.0
        self._steps[k] = 0
        self._ending[k] = RUNNING

    def step(self, actions: Any):
        """One step of every game (``actions`` of shape ``(num_envs, 2)``); a game that
        ended in the previous step is reset instead. Returns the batched ``(observations,
        rewards, terminations, truncations, infos)``."""
        n = self.num_envs
        u = self.cfg.actions(actions, n, self.role, "actions") if n > 1 else \
            self.cfg.actions(np.asarray(actions, dtype=np.float64).reshape(-1), 1, self.role, "actions")
        redo = np.nonzero(self._autoreset)[0]
        for k in redo:
            self._reset_game(int(k))
        opp = self.cfg.opponent_actions(self._state, self._t, self.role)
        ua, ud = (u, opp) if self.role == "attacker" else (opp, u)
        before = self._state
        # games reset in this call only report the reset (as SyncVectorEnv does): the core
        # leaves a game alone whose ending is set, so hold them out of this step
        held = self._ending.copy()
        held[redo] = TIMEOUT
        self._state, self._t, self._steps, self._ending, _ = self.cfg.step(
            self._state, self._t, self._steps, held, ua, ud, self.threads)
        self._ending[redo] = RUNNING
        rewards = self.cfg.rewards(before, self._state, self._ending, self.role)
        terminated = (self._ending == CAPTURE) | (self._ending == TARGET_REACHED)
        truncated = self._ending == TIMEOUT
        rewards[redo] = 0.0
        terminated[redo] = False
        truncated[redo] = False
        self._autoreset = terminated | truncated
        return self.cfg.observe(self._state), rewards, terminated, truncated, self._infos(redo)

    def _infos(self, redo: Optional[np.ndarray]) -> dict:
        info: dict = {"t": self._t.copy()}
        if self.expert:
            ctl, value, att, cav = self.cfg.expert(self._state, self.role, self.threads)
            info.update(expert_action=ctl, value=value, attacker_wins=att, certified=cav == 0)
        return info

    @property
    def states(self) -> np.ndarray:
        """The games' current states ``(num_envs, 8)``."""
        return self._state.copy()


class _ParallelBase:
    pass


try:  # PettingZoo is optional within the env extra's two packages
    from pettingzoo import ParallelEnv as _PZParallel
except ImportError:  # pragma: no cover
    _PZParallel = _ParallelBase  # type: ignore[misc,assignment]


class ReachAvoidParallelEnv(_PZParallel):  # type: ignore[misc,valid-type]
    """Both players learn (PettingZoo's parallel API): agents ``"attacker"`` and
    ``"defender"``, each with the observation of :class:`ReachAvoidEnv` and its own action
    space and reward (the attacker's the default reward of an attacker learner, the
    defender's its negative distance part and its own terminal bonus). Both agents end
    together. The parameters are those of :class:`ReachAvoidEnv` without ``role`` and
    ``opponent``."""

    metadata = {"name": "dampedra_reach_avoid_v0", "render_modes": ["rgb_array"], "is_parallelizable": True}

    def __init__(self, *, attacker_max_accel: float = 1.0, defender_max_accel: float = 2.0, damping: float = 1.0,
                 target: Any = (0.0, 0.0), dt: float = 0.01, capture_radius: float = 0.05,
                 target_radius: Optional[float] = None, t_max: float = 10.0, sampler: Optional[Callable] = None,
                 relative: bool = False, action: str = "cartesian", terminal_reward: float = 1.0,
                 reward: Optional[Callable] = None, expert: bool = True, render_mode: Optional[str] = None):
        if _PZParallel is _ParallelBase:  # pragma: no cover
            raise ImportError("ReachAvoidParallelEnv needs pettingzoo: pip install 'dampedra[env]'")
        self.cfg = _Config.make("attacker", None, attacker_max_accel, defender_max_accel, damping, target, dt,
                                capture_radius, target_radius, t_max, relative, action, terminal_reward, reward,
                                sampler, learners=2)
        self.possible_agents = list(ROLES)
        self.agents: list = []
        self.expert = bool(expert)
        self.render_mode = render_mode
        self._obs_space = self.cfg.observation_space()
        self._act_spaces = {r: self.cfg.action_space(r) for r in ROLES}
        self.observation_spaces = {r: self._obs_space for r in ROLES}
        self.action_spaces = dict(self._act_spaces)
        self._rng = seeding.np_random(None)[0]
        self._state = np.zeros((1, 8))
        self._t = np.zeros(1)
        self._steps = np.zeros(1, np.uint64)
        self._ending = np.full(1, RUNNING, np.uint8)

    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_space

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_spaces[_role(agent)]

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is not None:
            self._rng = seeding.np_random(nonnegative_int(seed, "seed"))[0]
        self._state = self.cfg.draw(self._rng).reshape(1, 8)
        self._t = np.zeros(1)
        self._steps = np.zeros(1, np.uint64)
        self._ending = np.full(1, RUNNING, np.uint8)
        self.agents = list(ROLES)
        obs = self.cfg.observe(self._state)[0]
        return {r: obs.copy() for r in ROLES}, {r: self._agent_info(r, RUNNING) for r in ROLES}

    def _agent_info(self, role: str, ending: int) -> dict:
        expert = self.cfg.expert(self._state, role, 0) if self.expert and ending == RUNNING else None
        return _info(self.cfg, float(self._t[0]), ending, expert)

    def step(self, actions: dict):
        """One step with both agents' actions (``{"attacker": ..., "defender": ...}``);
        returns the dicts ``(observations, rewards, terminations, truncations, infos)``."""
        if not self.agents:
            raise RuntimeError("the episode has ended: call reset() first")
        missing = [r for r in ROLES if r not in actions]
        if missing:
            raise ValueError(f"actions needs an action for every agent; missing {missing}")
        ua = self.cfg.actions(actions["attacker"], 1, "attacker", "actions['attacker']")
        ud = self.cfg.actions(actions["defender"], 1, "defender", "actions['defender']")
        before = self._state
        self._state, self._t, self._steps, self._ending, _ = self.cfg.step(
            self._state, self._t, self._steps, self._ending, ua, ud, threads=0)
        e = int(self._ending[0])
        obs = self.cfg.observe(self._state)[0]
        rewards = {r: float(self.cfg.rewards(before, self._state, self._ending, r)[0]) for r in ROLES}
        term = e in (CAPTURE, TARGET_REACHED)
        trunc = e == TIMEOUT
        infos = {r: self._agent_info(r, e) for r in ROLES}
        out = ({r: obs.copy() for r in ROLES}, rewards, {r: term for r in ROLES}, {r: trunc for r in ROLES}, infos)
        if term or trunc:
            self.agents = []
        return out

    def state(self) -> np.ndarray:
        return self._state[0].copy()

    def render(self):
        return None

    def close(self):
        pass


class TeamReachAvoidParallelEnv(_PZParallel):  # type: ignore[misc,valid-type]
    """``n_attackers`` attackers against ``n_defenders`` defenders, every player a learner
    (PettingZoo's parallel API): agents ``"attacker_0"``, ..., ``"defender_0"``, ...

    Every step, each player in the game holds its thrust for ``dt``; the core's team step
    (the exact zero-order hold and certified event search of :func:`dampedra.simulate_team`)
    moves them and stops the step early at the first capture or arrival, in its order
    (the earliest; captures first on equal times; then the lowest indices). As in
    ``simulate_team``, a capture takes out the attacker and the defender that captured it,
    an arrival the attacker; an agent taken out is terminated and leaves ``agents``
    (``info["ending"]`` says how: ``capture`` or ``target_reached``). When no attacker is
    left the defenders still in the game are terminated too (ending
    ``no_attackers_left``); at the horizon ``t_max`` the rest are truncated (``timeout``).
    The clock follows the steps, so a step that an event ended early is as long as the
    event's time (as in ``simulate_team``). Actions for agents that have left the game are
    ignored; names of agents the environment does not have are refused.

    Observation (``float64``, the same for every agent, :meth:`observation_layout`): every
    attacker's ``(x, y, vx, vy)``, then every defender's, then one flag per player (1 in
    the game, 0 out; a player out keeps its last state), then ``u_A, u_D, mu, target_x,
    target_y``; with ``relative=True`` positions relative to the target.

    Action: as in :class:`ReachAvoidEnv` (``action=`` picks the layout); the thrust vector is
    mapped into the player's disk.

    Reward: attacker ``i`` gets the decrease of its distance to the target over
    the step, plus ``terminal_reward`` when it reaches the target and minus it when it is
    captured; defender ``j`` gets minus the sum of the attackers' distance parts, plus
    ``terminal_reward`` for the attacker it captures and minus it for each attacker that
    reaches the target. Initial states come from ``sampler`` (a
    :class:`dampedra.TeamBoxSampler` by default), redrawn until nobody is captured or at
    the target at ``t = 0``.
    """

    metadata = {"name": "dampedra_team_reach_avoid_v0", "render_modes": [], "is_parallelizable": True}

    def __init__(self, n_attackers: int = 2, n_defenders: int = 2, *, attacker_max_accel: float = 1.0,
                 defender_max_accel: float = 2.0, damping: float = 1.0, target: Any = (0.0, 0.0), dt: float = 0.01,
                 capture_radius: float = 0.05, target_radius: Optional[float] = None, t_max: float = 10.0,
                 sampler: Optional[Callable] = None, relative: bool = False, action: str = "cartesian",
                 terminal_reward: float = 1.0, render_mode: Optional[str] = None):
        if _PZParallel is _ParallelBase:  # pragma: no cover
            raise ImportError("TeamReachAvoidParallelEnv needs pettingzoo: pip install 'dampedra[env]'")
        from .teams import TeamBoxSampler

        self.n = positive_int(n_attackers, "n_attackers")
        self.m = positive_int(n_defenders, "n_defenders")
        self.cfg = _Config.make("attacker", None, attacker_max_accel, defender_max_accel, damping, target, dt,
                                capture_radius, target_radius, t_max, relative, action, terminal_reward, None,
                                None, learners=2)
        if render_mode is not None:
            raise ValueError(f"render_mode must be None for the team environment, got {render_mode!r}")
        self.render_mode = None
        self.sampler = TeamBoxSampler() if sampler is None else sampler
        if not callable(self.sampler):
            raise TypeError(f"sampler must be callable (rng, n, n_attackers, n_defenders), got "
                            f"{type(self.sampler).__name__}")
        c = self.cfg
        self._clock = _core.Clock(c.dt, c.capture_radius, c.target_radius, c.t_max)
        self.attacker_agents = [f"attacker_{i}" for i in range(self.n)]
        self.defender_agents = [f"defender_{j}" for j in range(self.m)]
        self.possible_agents = self.attacker_agents + self.defender_agents
        self.agents: list = []
        size = 5 * (self.n + self.m) + 5
        high = np.full(size, MAX_MAGNITUDE)
        low = -high
        low[4 * (self.n + self.m):] = 0.0  # the flags, the thrust bounds and the damping
        low[-2:] = -MAX_MAGNITUDE
        high[4 * (self.n + self.m):5 * (self.n + self.m)] = 1.0
        self._obs_space = spaces.Box(low, high, dtype=np.float64)
        self._act = {r: c.action_space(r) for r in ROLES}
        self.observation_spaces = {a: self._obs_space for a in self.possible_agents}
        self.action_spaces = {a: self._act[self._role_of(a)] for a in self.possible_agents}
        self._rng = seeding.np_random(None)[0]
        self._A = np.zeros((self.n, 4))
        self._D = np.zeros((self.m, 4))
        self._in_a = np.zeros(self.n, bool)
        self._in_d = np.zeros(self.m, bool)
        self._t, self._step = 0.0, 0

    def observation_layout(self) -> tuple:
        """The name of every entry of an observation."""
        names = [f"{k}_{i}" for i in range(self.n) for k in ("x_A", "y_A", "vx_A", "vy_A")]
        names += [f"{k}_{j}" for j in range(self.m) for k in ("x_D", "y_D", "vx_D", "vy_D")]
        names += [f"in_game_A_{i}" for i in range(self.n)] + [f"in_game_D_{j}" for j in range(self.m)]
        return tuple(names + ["u_A", "u_D", "mu", "target_x", "target_y"])

    def _role_of(self, agent: str) -> str:
        return "attacker" if agent.startswith("attacker_") else "defender"

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    def _observe(self) -> np.ndarray:
        c = self.cfg
        a, d = self._A.copy(), self._D.copy()
        if c.relative:
            a[:, :2] -= c.target
            d[:, :2] -= c.target
        return np.concatenate([a.ravel(), d.ravel(), self._in_a.astype(float), self._in_d.astype(float),
                               [c.ua, c.ud, c.mu, c.target[0], c.target[1]]])

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        if seed is not None:
            self._rng = seeding.np_random(nonnegative_int(seed, "seed"))[0]
        clock, tg = self._clock, self.cfg.target
        for _ in range(1000):
            att, dfn = self.sampler(self._rng, 1, self.n, self.m)
            att = np.asarray(att, dtype=np.float64).reshape(-1)
            dfn = np.asarray(dfn, dtype=np.float64).reshape(-1)
            if att.shape != (4 * self.n,) or dfn.shape != (4 * self.m,):
                raise ValueError(f"the sampler must return arrays of shapes (1, {self.n}, 4) and (1, {self.m}, 4), "
                                 f"got {np.shape(att)} and {np.shape(dfn)} elements")
            A, D = att.reshape(self.n, 4), dfn.reshape(self.m, 4)
            if not (np.all(np.isfinite(A)) and np.all(np.isfinite(D))):
                raise ValueError("the sampler returned a non-finite state")
            over = any(clock.arrives(tuple(a[:2]), tg) for a in A) or any(
                clock.captures(tuple(a[:2]), tuple(d[:2])) for a in A for d in D)
            if not over:
                break
        else:
            raise ValueError("the sampler gave no configuration that has not ended at t = 0 in 1,000 draws")
        self._A, self._D = A.copy(), D.copy()
        self._in_a, self._in_d = np.ones(self.n, bool), np.ones(self.m, bool)
        self._t, self._step = 0.0, 0
        self.agents = list(self.possible_agents)
        obs = self._observe()
        return {a: obs.copy() for a in self.agents}, {a: {"t": 0.0, "ending": None} for a in self.agents}

    def step(self, actions: dict):
        """One step with every agent's action (``{agent: action}`` for each agent in
        ``agents``); returns the dicts ``(observations, rewards, terminations,
        truncations, infos)`` of those agents."""
        if not self.agents:
            raise RuntimeError("the episode has ended: call reset() first")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"actions needs an action for every agent in the game; missing {missing}")
        unknown = [a for a in actions if a not in self.possible_agents]
        if unknown:
            raise ValueError(f"actions names agents this environment does not have: {unknown}")
        c = self.cfg
        ca = np.full((self.n, 2), np.nan)
        cd = np.full((self.m, 2), np.nan)
        for i in np.nonzero(self._in_a)[0]:
            name = self.attacker_agents[i]
            ca[i] = c.actions(actions[name], 1, "attacker", f"actions[{name!r}]")[0]
        for j in np.nonzero(self._in_d)[0]:
            name = self.defender_agents[j]
            cd[j] = c.actions(actions[name], 1, "defender", f"actions[{name!r}]")[0]
        parts_a = [-1 if k else -2 for k in self._in_a]
        parts_d = [-1 if k else -2 for k in self._in_d]
        ra = np.column_stack([self._A, np.full(self.n, c.ua)])
        rd = np.column_stack([self._D, np.full(self.m, c.ud)])
        h = self._clock.step_length(self._t)
        na, nd, _, _, h, ev = _core.team_step(ra, rd, parts_a, parts_d, c.mu, c.target, h, c.capture_radius,
                                              c.target_radius, 0, ca, cd)
        tx, ty = c.target
        before = np.hypot(self._A[:, 0] - tx, self._A[:, 1] - ty)
        self._A, self._D = np.array(na), np.array(nd)
        after = np.hypot(self._A[:, 0] - tx, self._A[:, 1] - ty)
        self._step += 1
        self._t = self._clock.after(self._t, self._step, h, ev is not None)
        gone: dict = {}  # agent -> ending
        rewards = {a: 0.0 for a in self.agents}
        progress = np.where(self._in_a, before - after, 0.0)
        for i in np.nonzero(self._in_a)[0]:
            rewards[self.attacker_agents[i]] += float(progress[i])
        for j in np.nonzero(self._in_d)[0]:
            rewards[self.defender_agents[j]] -= float(progress.sum())
        if ev is not None:
            kind, who, captor = ev
            r = c.terminal_reward
            if kind == CAPTURE and captor is not None:
                self._in_a[who] = self._in_d[captor] = False
                gone[self.attacker_agents[who]] = gone[self.defender_agents[captor]] = "capture"
                rewards[self.attacker_agents[who]] -= r
                rewards[self.defender_agents[captor]] += r
            else:
                self._in_a[who] = False
                gone[self.attacker_agents[who]] = "target_reached"
                rewards[self.attacker_agents[who]] += r
                for j in np.nonzero(self._in_d)[0]:
                    rewards[self.defender_agents[j]] -= r
        over = not self._in_a.any()
        horizon = self._clock.horizon_reached(self._t, self._step)
        obs = self._observe()
        observations = {a: obs.copy() for a in self.agents}
        terminations = {a: (a in gone) or over for a in self.agents}
        truncations = {a: horizon and not terminations[a] for a in self.agents}
        ending = {a: gone.get(a, "no_attackers_left" if over else "timeout" if truncations[a] else None)
                  for a in self.agents}
        infos = {a: {"t": self._t, "ending": ending[a]} for a in self.agents}
        self.agents = [a for a in self.agents if not (terminations[a] or truncations[a])]
        return observations, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        return self._observe()

    def render(self):
        return None

    def close(self):
        pass


# -----------------------------------------------------------------------------------
# evaluation
# -----------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Evaluation(Record):
    """A policy's results over its episodes (:func:`evaluate`).

    Attributes
    ----------
    role, opponent : str
    episodes : int
    win_rate : float
        Share of episodes the learner won (attacker: target reached; defender: capture).
    win_rate_ci : (float, float)
        Wilson interval at ``confidence``.
    final_distance_mean : float
        Mean distance of the attacker to the target at the end.
    final_distance_ci : (float, float)
        Normal interval of the mean at ``confidence``.
    endings : dict
        Episodes by ending (capture, target_reached, timeout).
    exploitability : list of dampedra.BestResponse, or None
        With ``judge=True``: the best response against the policy on each judged state.
    confidence : float
    """

    role: str
    opponent: str
    episodes: int
    win_rate: float
    win_rate_ci: tuple
    final_distance_mean: float
    final_distance_ci: tuple
    endings: dict
    exploitability: Optional[list]
    confidence: float

    def __repr__(self) -> str:
        return (f"Evaluation({self.role} against {self.opponent}: {self.episodes:,} episodes, win rate "
                f"{self.win_rate:.4f}, final distance {self.final_distance_mean:.4f})")

    def summary(self) -> str:
        lo, hi = self.win_rate_ci
        dlo, dhi = self.final_distance_ci
        lines = [f"{self.role} policy against {self.opponent}: {self.episodes:,} episodes",
                 f"win rate {self.win_rate:.4f} ({int(self.confidence * 100)}% CI {lo:.4f} .. {hi:.4f})",
                 f"final distance to the target {self.final_distance_mean:.4f} (CI {dlo:.4f} .. {dhi:.4f})",
                 "endings " + ", ".join(f"{k} {v:,}" for k, v in self.endings.items())]
        if self.exploitability:
            gains = [b.gain for b in self.exploitability]
            lines.append(f"best response against the policy on {len(gains)} states: mean gain {np.mean(gains):.4f},"
                         f" worst {max(gains):.4f}")
        return "\n".join(lines)


def _wilson(k: int, n: int, z: float) -> tuple:
    if n == 0:
        return (float("nan"), float("nan"))
    p = k / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (mid - half, mid + half)


def policy_strategy(policy: Callable, role: str, cfg: _Config) -> Callable:
    """The library strategy ``(GameState) -> (accel, heading)`` of an observation policy
    ``obs (13,) -> action``, for :func:`dampedra.simulate` and the judge."""

    def play(gs: GameState):
        s = np.array([*gs.attacker_position, *gs.attacker_velocity, *gs.defender_position, *gs.defender_velocity])
        a = cfg.actions(policy(cfg.observe(s.reshape(1, 8))[0]), 1, role)
        u = _core.clip_controls(a, cfg.u_max(role))[0]  # the control played: the disk's rule
        return float(math.hypot(u[0], u[1])), (float(u[0]), float(u[1]))

    play.__name__ = getattr(policy, "__name__", "policy")
    return play


def evaluate(policy: Callable, n_states: int = 1000, role: str = "attacker", opponent: Any = None, *,
             judge: bool = True, judge_states: int = 4, judge_evaluations: int = 400, seed: int = 0,
             confidence: float = 0.95, batched: bool = False, progress: bool = False, **env_kwargs) -> Evaluation:
    """Plays ``policy`` (``obs (13,) -> action``; with ``batched``, ``obs (n, 13) ->
    actions (n, 2)``) for ``role`` over ``n_states`` episodes from the sampler against
    ``opponent`` (default :func:`default_opponent`), in a :class:`VectorReachAvoidEnv`
    seeded with ``seed``; ``env_kwargs`` go to the environment.

    Returns the win rate with a Wilson interval and the mean final distance with a normal
    interval. With ``judge``, the best response of the other role against the policy on
    the first ``judge_states`` initial states (:func:`dampedra.best_response`, budget
    ``judge_evaluations``): how much an adaptive opponent gains over ``opponent`` against
    this policy (its exploitability).
    """
    from statistics import NormalDist

    role = _role(role)
    n = positive_int(n_states, "n_states")
    judge_states = nonnegative_int(judge_states, "judge_states")
    confidence = confidence_level(confidence)
    if not callable(policy):
        raise TypeError(f"policy must be callable obs -> action, got {type(policy).__name__}")
    venv = VectorReachAvoidEnv(n, role, opponent, **env_kwargs)
    obs, _ = venv.reset(seed=seed)
    initial = venv.states
    done = np.zeros(n, dtype=bool)
    final_d = np.full(n, np.nan)
    ending = np.full(n, -1)
    tx, ty = venv.cfg.target
    while not done.all():
        acts = np.asarray(policy(obs), dtype=np.float64) if batched else \
            np.array([np.asarray(policy(o), dtype=np.float64).reshape(-1) for o in obs])
        acts = acts.reshape(n, -1)
        acts[done] = 0.0  # finished games reset on the next step; their rows are ignored
        obs, _, term, trunc, _ = venv.step(acts)
        new = (term | trunc) & ~done
        if new.any():
            st = venv.states
            final_d[new] = np.hypot(st[new, 0] - tx, st[new, 1] - ty)
            ending[new] = venv._ending[new]
            done |= new
        if done.all():
            break
        # games already done are frozen: feed them back their reset observations, ignored
    z = NormalDist().inv_cdf(0.5 + confidence / 2)
    win = TARGET_REACHED if role == "attacker" else CAPTURE
    wins = int(np.count_nonzero(ending == win))
    mean = float(np.mean(final_d))
    half = z * float(np.std(final_d, ddof=1)) / math.sqrt(n) if n > 1 else float("nan")
    endings = {name: int(np.count_nonzero(ending == k)) for k, name in enumerate(ENDINGS)}
    opp_name = venv.cfg.opponent if isinstance(venv.cfg.opponent, str) else getattr(venv.cfg.opponent, "__name__",
                                                                                     "callable")
    judged = None
    if judge and judge_states:
        from .game import Game, Player
        from .judge import best_response

        strat = policy_strategy(policy if not batched else (lambda o: np.asarray(policy(o[None, :]))[0]), role,
                                venv.cfg)
        judged = []
        for k in range(min(judge_states, n)):
            s = initial[k]
            game = Game(Player(tuple(s[0:2]), tuple(s[2:4]), venv.cfg.ua),
                        Player(tuple(s[4:6]), tuple(s[6:8]), venv.cfg.ud), venv.cfg.mu, venv.cfg.target)
            own = venv.cfg.opponent if isinstance(venv.cfg.opponent, str) else default_opponent(role)
            judged.append(best_response(game, _other(role), opponent=strat, own=own, evaluations=judge_evaluations,
                                        dt=venv.cfg.dt, capture_radius=venv.cfg.capture_radius,
                                        target_radius=venv.cfg.target_radius, seed=seed + k, progress=progress))
    return Evaluation(role, str(opp_name), n, wins / n, _wilson(wins, n, z), mean, (mean - half, mean + half),
                      endings, judged, float(confidence))
