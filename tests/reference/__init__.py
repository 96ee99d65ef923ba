"""The tests' independent reference: slow, written from the paper and docs/theory.md with
NumPy and mpmath only.  It never imports ``dampedra`` (tests/test_reference.py checks
that in a fresh interpreter), and its own numbers are checked there against closed forms.

Modules:

* ``kinematics``: phi1, phi2, isochrones, Normal trajectories, t_s, t_u and the MRR
  boundary, in mpmath (40 digits) and NumPy;
* ``roots``: the root family F(t) = |a + b phi1|^2 - (k phi2)^2, by ``solve_family``
  (dense sampling, 40-digit polish; ``reaching_times``, ``tangency``) and by the fast
  float64 ``family_roots``;
* ``regions``: the slow classifier of docs/theory: Dominance regions;
* ``l_trace``: the curve L traced in closed form, the ADR-only value from it, the
  zooming search for the full value, the Theorem 4 Hamiltonian;
* ``pair_flip``: the feasible terminal points along L by the exact pair-flip rule,
  traced densely with every change of kind refined (the events), and the roots of the
  family per row from the structure of docs/theory: How the roots are isolated;
* ``cases``: random players, points and game states.

The expensive results shared by several tests are built once per run by the
session-scoped fixtures of tests/conftest.py.
"""

from .kinematics import (
    DPS,
    EPS,
    LD,
    M,
    arrival_mp,
    barrier_time_mp,
    bisect_mp,
    centre_np,
    closed_form_mp,
    cusp_time_mp,
    family_mp,
    grow_mp,
    isochrone_mp,
    mrr_boundary_mp,
    mrr_boundary_np,
    normal_state_mp,
    phi1_mp,
    phi2_mp,
    phi_mp,
    phi_np,
)
from .roots import (
    DEG_BAND,
    NT,
    FamilyResult,
    family_horizon,
    family_roots,
    reaching_times,
    solve_family,
    tangency,
)
from .regions import (
    ADR,
    CAPTURE,
    NPATH,
    R_I,
    R_II,
    R_III,
    Classified,
    describe,
    earliest_safe_root,
    path_margin,
    path_safe,
    probe_circle,
    scale_of,
    slow_classify,
    slow_labels,
    state,
    t_star_of,
    tangencies,
)
from .l_trace import (
    grid_value,
    hamiltonian_of,
    l_candidates,
    l_points,
    l_value,
    on_adr_boundary,
    ray_hits,
    root_index,
)
from . import pair_flip
from .cases import (
    MU_CHOICES,
    behind_states,
    built_game,
    cell_centres,
    exact_l_states,
    player_times,
    points_near_mrr,
    random_game,
    random_player,
    reaching_players,
    region_states,
)

__all__ = [
    "DPS", "EPS", "LD", "M", "arrival_mp", "barrier_time_mp", "bisect_mp", "centre_np", "closed_form_mp",
    "cusp_time_mp", "family_mp", "grow_mp", "isochrone_mp", "mrr_boundary_mp", "mrr_boundary_np",
    "normal_state_mp", "phi1_mp", "phi2_mp", "phi_mp", "phi_np",
    "DEG_BAND", "NT", "FamilyResult", "family_horizon", "family_roots", "reaching_times", "solve_family",
    "tangency",
    "ADR", "CAPTURE", "NPATH", "R_I", "R_II", "R_III", "Classified", "describe", "earliest_safe_root",
    "path_margin", "path_safe", "probe_circle", "scale_of", "slow_classify", "slow_labels", "state",
    "t_star_of", "tangencies",
    "grid_value", "hamiltonian_of", "l_candidates", "l_points", "l_value", "on_adr_boundary", "ray_hits",
    "root_index",
    "MU_CHOICES", "behind_states", "built_game", "cell_centres", "exact_l_states", "player_times", "points_near_mrr", "random_game",
    "random_player", "reaching_players", "region_states", "pair_flip",
]
