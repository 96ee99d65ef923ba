"""Type stubs of the private native module (the Rust core). Players are passed as
``((x, y), (vx, vy), max_accel)`` tuples; every array is float64 and C-contiguous."""

from typing import List, Optional, Sequence, Tuple, Union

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
    "f_values",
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
    "solve",
    "solve_batch",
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
    "CAVEAT_NAMES",
    "STRATEGY_NAMES",
    "first_event",
    "advance",
    "strategy_control",
    "simulate",
    "simulate_plans",
]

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
def f_values(player: _Player, damping: float, points: _F64, t: _F64) -> _F64: ...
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
def solve(
    attacker: _Player, defender: _Player, damping: float, target: Tuple[float, float], include_r_iii: bool,
    safe: bool
) -> dict: ...
def solve_batch(
    states: _F64,
    attacker_accel: float,
    defender_accel: float,
    damping: float,
    target: Tuple[float, float],
    include_r_iii: bool,
    threads: int,
) -> Tuple[_U8, _U8, _F64, _F64, _F64, _U8]: ...

CAVEAT_NAMES: List[str]
def solve_pairs(
    attackers: _F64,
    defenders: _F64,
    damping: float,
    target: Tuple[float, float],
    include_r_iii: bool,
    threads: int,
) -> Tuple[_U8, _U8, _F64, _F64, _F64, _U8]: ...

STRATEGY_NAMES: List[str]
_Vec = Tuple[float, float]
_Spec = Union[str, Tuple[Sequence[float], Sequence[float], float]]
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
) -> _Vec: ...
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
