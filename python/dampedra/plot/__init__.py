"""Paper-style figures (matplotlib, the optional ``[plot]`` extra, imported lazily).

* :func:`region_map`: the dominance regions over a raster, with the exact curves on top
  (isochrones, L, the MRR boundaries B_I / B_II), target, players and velocities.
* :func:`reaching_time_surfaces`: one player's reaching-time surfaces (3-D), every sheet
  named, with the isochrones on them and projected onto the x-y plane.
* :func:`r_iii_versus_accel`: R_III for several attacker thrust bounds (Fig. "changeR3").
* :func:`moving_terminal_point`: the paper's four-panel Fig. "example4".
* :func:`early_capture`: the paper's Fig. "example5" (capture before the terminal point).
* :func:`trajectories`: simulated paths; :func:`animate_simulation`: a GIF / MP4 of a
  simulated game.

The package's parts: ``_base`` (pyplot on demand, colours, units, marks, legends),
``maps`` (region maps), ``paper`` (the paper's figures), ``animation`` (paths and
animations), ``teams`` (team games) and ``montecarlo`` (Monte Carlo runs); the figure
methods of the results (``RegionMap.plot``, ``SimulationResult.plot``/``animate``,
``TeamSimulationResult.plot``/``plot_pairs``/``animate``, ``MonteCarloResult.plot_*``)
delegate here.

Conventions (the paper's captions): target green dot, attacker triangle, defender circle,
terminal positions stars, ADR yellow, R_III pink, ADR inside an MRR orange; axis labels
with units, a title by default, legends that list only what is drawn and sit outside the
axes.
"""

# ruff: noqa: F401  (the package's names, re-exported)
from __future__ import annotations

from ._base import (
    AREA_UNIT,
    COLORS,
    FILL_RESOLUTION,
    MRR_FILL,
    TIME_UNIT,
    X_LABEL,
    Y_LABEL,
    mark_players,
    place_legend,
    require_pyplot,
    resolved_terminal_point,
    step_index_at,
)
from .maps import (
    REGION_NAMES,
    adr_boundary,
    components,
    default_isochrone_times,
    region_handles,
    region_map,
    region_rgba,
)
from .paper import (
    SHEET_COLORS,
    bounding_part,
    early_capture,
    moving_terminal_point,
    r_iii_versus_accel,
    reaching_time_surfaces,
)
from .animation import (
    ANIMATION_LEGEND_FONTSIZE,
    animate_simulation,
    animation_target,
    frame_count,
    trajectories,
    write_animation,
)

#: The figures; the helpers above (colours, units, legends, marks, the animation writer)
#: are the package's own building blocks for the other figures.
__all__ = ["region_map", "reaching_time_surfaces", "r_iii_versus_accel", "trajectories", "moving_terminal_point",
           "early_capture", "adr_boundary", "animate_simulation", "components", "bounding_part", "default_isochrone_times", "COLORS"]
