"""dampedra: reach-avoid differential games between players with damped double
integrator dynamics.

Reaching times, isochrones, barrier and cusp times, multiple reachable regions (MRR),
the attacker's dominance regions and optimal strategies, computed by a certified Rust
core that runs in parallel over all cores (``RAYON_NUM_THREADS`` sets the thread count).
"""

from ._core import (
    InvalidArgumentError,
    MagnitudeError,
    NonFiniteError,
    OutOfRangeError,
    ShapeError,
    ThrustOrderError,
    __version__,
)
from .game import PAPER_CASES, Game, Player
from .solve import CAVEATS, Alternative, FeasibleRun, Solution, caveat_names, feasible_runs, solve
from .simulate import GameState, SimulationResult, simulate
from .montecarlo import (
    BatchResult,
    BoxSampler,
    DiskSampler,
    MonteCarloError,
    MonteCarloResult,
    monte_carlo,
    solve_batch,
)
from .teams import (
    Assignment,
    Pairwise,
    TeamBoxSampler,
    TeamGame,
    TeamMonteCarloResult,
    TeamSimulationResult,
    monte_carlo_teams,
    simulate_team,
)
from .judge import BestResponse, Exploitability, Plan, best_response, exploitability, exploitability_many
from .persist import load
from .regions import LCurve, RegionLabel, RegionMap, classify, l_curve, load_region_map, region_map
from .reach import (
    MRRBoundary,
    ReachingTimes,
    barrier_time,
    cusp_time,
    isochrone,
    mrr_boundary,
    normal_trajectory,
    phi1,
    phi2,
    reaching_time_gradient,
    reaching_times,
    tangency_times,
)

__all__ = [
    "__version__",
    "InvalidArgumentError",
    "MagnitudeError",
    "NonFiniteError",
    "OutOfRangeError",
    "ShapeError",
    "ThrustOrderError",
    "Assignment",
    "BestResponse",
    "Exploitability",
    "Pairwise",
    "Plan",
    "TeamBoxSampler",
    "TeamGame",
    "TeamMonteCarloResult",
    "TeamSimulationResult",
    "best_response",
    "exploitability",
    "exploitability_many",
    "monte_carlo_teams",
    "simulate_team",
    "PAPER_CASES",
    "Alternative",
    "CAVEATS",
    "Solution",
    "FeasibleRun",
    "feasible_runs",
    "caveat_names",
    "solve",
    "BatchResult",
    "BoxSampler",
    "DiskSampler",
    "MonteCarloError",
    "MonteCarloResult",
    "monte_carlo",
    "solve_batch",
    "GameState",
    "SimulationResult",
    "simulate",
    "LCurve",
    "RegionLabel",
    "RegionMap",
    "classify",
    "l_curve",
    "load",
    "load_region_map",
    "region_map",
    "Game",
    "Player",
    "MRRBoundary",
    "ReachingTimes",
    "barrier_time",
    "cusp_time",
    "isochrone",
    "mrr_boundary",
    "normal_trajectory",
    "phi1",
    "phi2",
    "reaching_time_gradient",
    "reaching_times",
    "tangency_times",
]
