"""Type stubs of the private native module (the Rust core). Players are passed as
``((x, y), (vx, vy), max_accel)`` tuples; every array is float64 and C-contiguous."""

from typing import Callable, List, Optional, Sequence, Tuple, Union, final

import numpy as np
import numpy.typing as npt

__version__: str
MAX_MAGNITUDE: float
MIN_ACCEL: float
# the names the binding registers, in its order (stubtest compares them)
__all__ = [
    "check_player",
    "check_game",
    "kinematics",
    "reaching_times",
    "reaching_time_gradient",
    "barrier_time",
    "cusp_time",
    "mrr_boundary",
    "normal_trajectory",
    "isochrone",
    "tangency_times",
    "classify_points",
    "classify_grid",
    "l_points",
    "jump_curve",
    "solve",
    "feasible_runs",
    "solve_batch",
    "isaacs_residual",
    "solve_pairs",
    "InvalidArgumentError",
    "NonFiniteError",
    "MagnitudeError",
    "OutOfRangeError",
    "ThrustOrderError",
    "ShapeError",
    "MAX_MAGNITUDE",
    "MIN_ACCEL",
    "__version__",
    "SolutionRecord",
    "AlternativeRecord",
    "REGION_LABEL_NAMES",
    "WINNER_NAMES",
    "SOLUTION_STRATEGY_NAMES",
    "CAVEAT_NAMES",
    "RESIDUAL_NAMES",
    "RESIDUAL_STEP",
    "first_event",
    "advance",
    "strategy_control",
    "simulate",
    "simulate_plans",
    "team_step",
    "play_team",
    "Clock",
    "clip_controls",
    "STRATEGY_NAMES",
    "ENDING_NAMES",
    "env_step",
    "env_initial_endings",
    "env_expert",
    "ENV_RUNNING",
    "ENV_CLIP_SLACK",
    "MAX_STEPS",
    "ATTACKER_STRATEGY_NAMES",
    "DEFENDER_STRATEGY_NAMES",
]
# (`f_values` exists only in builds with the `bench` cargo feature, for the benchmarks)

_Player = Tuple[Tuple[float, float], Tuple[float, float], float]
_F64 = npt.NDArray[np.float64]
_U8 = npt.NDArray[np.uint8]
_Bool = npt.NDArray[np.bool_]

class InvalidArgumentError(ValueError): ...
class NonFiniteError(InvalidArgumentError): ...
class MagnitudeError(InvalidArgumentError): ...
class OutOfRangeError(InvalidArgumentError): ...
class ThrustOrderError(InvalidArgumentError): ...
class ShapeError(InvalidArgumentError): ...

def check_player(player: _Player) -> None: ...
def check_game(attacker: _Player, defender: _Player, damping: float, target: Tuple[float, float]) -> None: ...
def kinematics(t: _F64, damping: float) -> Tuple[_F64, _F64, _F64]: ...
def reaching_times(player: _Player, damping: float, points: _F64) -> Tuple[_F64, _U8]: ...
def reaching_time_gradient(player: _Player, damping: float, points: _F64) -> _F64: ...
def barrier_time(player: _Player, damping: float) -> float: ...
def cusp_time(player: _Player, damping: float) -> float: ...
def mrr_boundary(player: _Player, damping: float, n: int) -> Tuple[_F64, _F64, _F64, _F64, _F64, _F64]: ...
def normal_trajectory(
    player: _Player, damping: float, heading: float, times: _F64, accel: float
) -> Tuple[_F64, _F64]: ...
def isochrone(player: _Player, damping: float, times: _F64) -> Tuple[_F64, _F64]: ...
def tangency_times(
    attacker: _Player, defender: _Player, damping: float, kind: str, attacker_accel: float
) -> _F64: ...
def classify_points(
    attacker: _Player, defender: _Player, damping: float, points: _F64, threads: int
) -> Tuple[_U8, _Bool, _Bool]: ...
def classify_grid(
    attacker: _Player,
    defender: _Player,
    damping: float,
    extent: Tuple[float, float, float, float],
    nx: int,
    ny: int,
    row0: int,
    row1: int,
    threads: int,
) -> Tuple[_U8, _Bool, _Bool]: ...
def l_points(attacker: _Player, defender: _Player, damping: float, times: _F64) -> _F64: ...
def jump_curve(
    attacker: _Player, defender: _Player, damping: float, n: int
) -> Optional[Tuple[float, _F64, _F64]]: ...
def solve(
    attacker: _Player, defender: _Player, damping: float, target: Tuple[float, float], include_r_iii: bool,
    safe: bool
) -> SolutionRecord: ...
def feasible_runs(
    attacker: _Player, defender: _Player, damping: float, target: Tuple[float, float], include_r_iii: bool
) -> Tuple[List[Tuple[str, float, float, str]], bool]: ...
def solve_batch(
    states: _F64,
    attacker_accel: float,
    defender_accel: float,
    damping: float,
    target: Tuple[float, float],
    include_r_iii: bool,
    threads: int,
) -> Tuple[_U8, _U8, _F64, _F64, _F64, _U8]: ...

def isaacs_residual(
    states: _F64,
    attacker_accel: float,
    defender_accel: float,
    damping: float,
    target: Tuple[float, float],
    include_r_iii: bool,
    step: float,
    threads: int,
) -> Tuple[_U8, _F64, _F64, _F64]: ...

def solve_pairs(
    attackers: _F64,
    defenders: _F64,
    damping: float,
    target: Tuple[float, float],
    include_r_iii: bool,
    threads: int,
) -> Tuple[_U8, _U8, _F64, _F64, _F64, _U8]: ...

# the names of the codes in the uint8 arrays and records, indexed by code
REGION_LABEL_NAMES: List[str]
WINNER_NAMES: List[str]
SOLUTION_STRATEGY_NAMES: List[str]
CAVEAT_NAMES: List[str]
RESIDUAL_NAMES: List[str]
RESIDUAL_STEP: float
STRATEGY_NAMES: List[str]
ENDING_NAMES: List[str]
# environments: the ending code of a game that goes on, the slack of the disk's clip
ENV_RUNNING: int
ENV_CLIP_SLACK: float
# most steps one simulation may take
MAX_STEPS: float
# the strategy names each role may play
ATTACKER_STRATEGY_NAMES: List[str]
DEFENDER_STRATEGY_NAMES: List[str]

@final
class SolutionRecord:
    """One solved game state (read-only; ``dampedra.Solution`` is built from it)."""

    @property
    def winner(self) -> str: ...
    @property
    def strategy(self) -> str: ...
    @property
    def terminal_point(self) -> Tuple[float, float]: ...
    @property
    def value(self) -> float: ...
    @property
    def terminal_time(self) -> float: ...
    @property
    def attacker_heading(self) -> Tuple[float, float]: ...
    @property
    def defender_heading(self) -> Tuple[float, float]: ...
    @property
    def attacker_thrust(self) -> float: ...
    @property
    def defender_thrust(self) -> float: ...
    @property
    def index_pair(self) -> Tuple[int, int]: ...
    @property
    def in_r_ii(self) -> bool: ...
    @property
    def hamiltonian(self) -> float: ...
    @property
    def caveats(self) -> List[str]: ...
    @property
    def caveat_mask(self) -> int: ...
    @property
    def safe(self) -> bool: ...
    @property
    def alternatives(self) -> List[AlternativeRecord]: ...

@final
class AlternativeRecord:
    """Another terminal point tied with the reported one (read-only)."""

    @property
    def terminal_point(self) -> Tuple[float, float]: ...
    @property
    def value(self) -> float: ...
    @property
    def terminal_time(self) -> float: ...
    @property
    def index_pair(self) -> Tuple[int, int]: ...
    @property
    def strategy(self) -> str: ...

_Vec = Tuple[float, float]
# a name, a plan (thrust, heading, horizon) or a callable (t, x_A, v_A, x_D, v_D, u_A, u_D) -> thrust vector
_Spec = Union[str, Tuple[Sequence[float], Sequence[float], float],
              Callable[[float, _Vec, _Vec, _Vec, _Vec, float, float], _Vec]]
def first_event(a: _Vec, b: _Vec, c: _Vec, radius: float, damping: float, h: float) -> Optional[float]: ...
def advance(
    attacker: _Player,
    defender: _Player,
    damping: float,
    target: _Vec,
    attacker_control: _Vec,
    defender_control: _Vec,
    h: float,
    capture_radius: float,
    target_radius: float,
) -> Tuple[Tuple[_Vec, _Vec], Tuple[_Vec, _Vec], float, Optional[int]]: ...
def strategy_control(
    name: str,
    role: str,
    attacker: _Player,
    defender: _Player,
    damping: float,
    target: _Vec,
    t: float,
    dt: float = 0.0,
    capture_radius: float = 0.0,
) -> Tuple[float, float, float]: ...
def simulate(
    attacker: _Player,
    defender: _Player,
    damping: float,
    target: _Vec,
    attacker_strategy: _Spec,
    defender_strategy: _Spec,
    dt: float,
    capture_radius: float,
    target_radius: float,
    t_max: float,
) -> Tuple[_F64, _F64, _F64, _F64, int, float, float]: ...
def simulate_plans(
    attacker: _Player,
    defender: _Player,
    damping: float,
    target: _Vec,
    role: str,
    opponent: str,
    thrust: _F64,
    heading: _F64,
    horizon: float,
    dt: float,
    capture_radius: float,
    target_radius: float,
    t_max: float,
    threads: int,
) -> _F64: ...
def team_step(
    attackers: _F64,
    defenders: _F64,
    attacker_parts: Sequence[int],
    defender_parts: Sequence[int],
    damping: float,
    target: _Vec,
    h: float,
    capture_radius: float,
    target_radius: float,
    threads: int,
    attacker_controls: Optional[_F64] = None,
    defender_controls: Optional[_F64] = None,
) -> Tuple[_F64, _F64, _F64, _F64, float, Optional[Tuple[int, int, Optional[int]]]]: ...
def play_team(
    attackers: _F64,
    defenders: _F64,
    damping: float,
    target: _Vec,
    attacker_strategies: Sequence[Optional[_Spec]],
    defender_strategies: Sequence[Optional[_Spec]],
    dt: float,
    capture_radius: float,
    target_radius: float,
    t_max: float,
    reassign_every: int,
    hysteresis: float,
    assign: Callable[[_F64, npt.NDArray[np.bool_]], List[Optional[int]]],
) -> Tuple[
    _F64,
    _F64,
    _F64,
    List[Tuple[int, float, _Vec, Optional[int]]],
    List[Tuple[float, List[Tuple[int, Optional[int]]]]],
    npt.NDArray[np.uint64],
]: ...
def clip_controls(controls: _F64, u_max: float) -> _F64: ...
@final
class Clock:
    """The clock of a simulation and its ending at the start (the core's rules)."""

    def __new__(cls, dt: float, capture_radius: float, target_radius: float, t_max: float) -> "Clock": ...
    def step_count(self) -> int: ...
    def step_length(self, t: float) -> float: ...
    def after(self, t: float, step: int, h: float, event: bool) -> float: ...
    def horizon_reached(self, t: float, step: int) -> bool: ...
    def ending_at_start(self, attacker: _Vec, defender: _Vec, target: _Vec) -> Optional[int]: ...
    def captures(self, attacker: _Vec, defender: _Vec) -> bool: ...
    def arrives(self, attacker: _Vec, target: _Vec) -> bool: ...
_U64 = npt.NDArray[np.uint64]
def env_step(
    states: _F64,
    times: _F64,
    steps: _U64,
    endings: _U8,
    attacker_actions: Optional[_F64],
    defender_actions: Optional[_F64],
    attacker_strategy: str,
    defender_strategy: str,
    attacker_accel: float,
    defender_accel: float,
    damping: float,
    target: _Vec,
    dt: float,
    capture_radius: float,
    target_radius: float,
    t_max: float,
    threads: int = 0,
) -> Tuple[_F64, _F64, _U64, _U8, _F64]: ...
def env_initial_endings(
    states: _F64,
    attacker_accel: float,
    defender_accel: float,
    damping: float,
    target: _Vec,
    capture_radius: float,
    target_radius: float,
) -> _U8: ...
def env_expert(
    states: _F64,
    role: str,
    attacker_accel: float,
    defender_accel: float,
    damping: float,
    target: _Vec,
    threads: int = 0,
) -> Tuple[_F64, _F64, _Bool, _U8]: ...
