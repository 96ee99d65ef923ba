"""The intercept defender (docs/theory: Strategies) and the paper's case 3."""

from __future__ import annotations

import numpy as np
import pytest

import dampedra


def test_case_3_early_capture():
    """The paper's case 3: the terminal point lies on R_II; a defender who captures as
    early as possible does so at about t = 0.28, far from the terminal point, and the
    attacker ends farther from the target than the value."""
    g = dampedra.Game.paper_case(3)
    s = g.solve()
    assert s.in_r_ii and abs(s.value - 4.314913) < 1e-6
    r = dampedra.simulate(g, attacker="optimal", defender="intercept")
    assert r.ending == "capture" and r.end_time < 0.5
    assert np.hypot(*(r.attacker_positions[-1] - np.array(s.terminal_point))) > 0.5
    assert r.final_distance > s.value
    ro = dampedra.simulate(g, attacker="optimal", defender="optimal")
    assert ro.ending == "capture" and ro.end_time > 1.5  # at the terminal point, up to the capture radius


def test_intercept_is_the_defenders():
    with pytest.raises(ValueError, match="defender"):
        dampedra.simulate(dampedra.Game.paper_case(3), attacker="intercept")
