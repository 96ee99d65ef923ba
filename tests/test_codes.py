"""The codes of the core's uint8 arrays and their names.

The core defines each mapping once (a ``#[repr(u8)]`` enum and its names, exported as
``_core.*_NAMES``) and the Python tables are derived from those names. These tests check
that the two ways a value crosses the binding agree: by name (the solution record, whose
names the core writes) and by code (the batch and label arrays, named through the Python
tables), on states whose answer is known from the regions
(docs/theory: Dominance regions): a target in R_I is won along Normal paths ("target"),
one in R_II with the ADR strategy, one in R_III with the MRR strategy.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import dampedra
from dampedra import Game, Player, RegionLabel, _core
from dampedra.montecarlo import UNSOLVED, solve_batch
from dampedra.simulate import ENDINGS, STRATEGY_NAMES
from dampedra.solve import CAVEATS, OUTCOMES, STRATEGIES, WINNER_CODES, WINNERS, caveat_names

CASE2 = Game.paper_case(2)


def _row(game):
    a, d = game.attacker, game.defender
    return [*a.position, *a.velocity, *d.position, *d.velocity]


def _batch(game):
    """The batch arrays of one state: (outcome, strategy, caveats) codes."""
    b = solve_batch(np.array([_row(game)]), game.attacker.max_accel, game.defender.max_accel,
                    game.damping, game.target)
    return int(b.outcome[0]), int(b.strategy[0]), int(b.caveats[0])


def _record(game):
    return _core.solve(game.attacker._core(), game.defender._core(), game.damping, game.target, True, False)


@pytest.fixture(scope="module")
def labelled_points():
    """One cell centre of each label of a coarse case 2 map: {RegionLabel: (x, y)}."""
    m = CASE2.region_map((-1.0, 1.0, -1.0, 1.0), 48, progress=False, masks=False)
    ny, nx = m.labels.shape
    out = {}
    for lab in RegionLabel:
        cells = np.argwhere(m.labels == lab)
        assert cells.size, f"case 2 has {lab.name} cells"
        j, i = cells[len(cells) // 2]
        out[lab] = (-1.0 + (i + 0.5) * 2.0 / nx, -1.0 + (j + 0.5) * 2.0 / ny)
    return out


def test_tables_are_the_cores_names_in_code_order():
    assert [lab.name for lab in RegionLabel] == list(_core.REGION_LABEL_NAMES)
    assert [int(lab) for lab in RegionLabel] == list(range(len(_core.REGION_LABEL_NAMES)))
    assert WINNERS == tuple(_core.WINNER_NAMES) and set(WINNERS) == {"attacker", "defender"}
    assert OUTCOMES == tuple(w + "_wins" for w in _core.WINNER_NAMES)
    assert all(WINNERS[c] == w for w, c in WINNER_CODES.items()) and len(WINNER_CODES) == len(WINNERS)
    assert STRATEGIES == tuple(_core.SOLUTION_STRATEGY_NAMES) and set(STRATEGIES) == {"target", "ADR", "MRR"}
    assert CAVEATS == tuple(_core.CAVEAT_NAMES) and len(CAVEATS) == len(set(CAVEATS)) <= 8
    assert ENDINGS == tuple(_core.ENDING_NAMES) and set(ENDINGS) == {"capture", "target_reached", "timeout"}
    assert STRATEGY_NAMES == tuple(_core.STRATEGY_NAMES) and "optimal" in STRATEGY_NAMES
    # the code of a failed Monte Carlo row names no outcome and no strategy
    assert UNSOLVED >= max(len(WINNERS), len(STRATEGIES)) and UNSOLVED <= 255


@pytest.mark.parametrize("label, winner, strategy", [
    (RegionLabel.R_I, "attacker", "target"),
    (RegionLabel.R_II, "attacker", "ADR"),
    (RegionLabel.R_III, "attacker", "MRR"),
])
def test_the_targets_label_gives_the_answer_by_name_and_by_code(labelled_points, label, winner, strategy):
    game = Game(CASE2.attacker, CASE2.defender, CASE2.damping, labelled_points[label])
    # the label code of the target, named through RegionLabel
    assert RegionLabel(int(dampedra.classify(game, [game.target])[0])) is label
    rec = _record(game)
    assert (rec.winner, rec.strategy) == (winner, strategy)
    o, s, c = _batch(game)
    assert (WINNERS[o], STRATEGIES[s]) == (winner, strategy)
    assert OUTCOMES[o] == winner + "_wins"
    assert c == rec.caveat_mask and caveat_names(c) == tuple(rec.caveats)
    # R_I is certified; a target in R_II carries that caveat
    # (docs/theory: The certificate and its caveats)
    assert ("target_in_r_ii" in rec.caveats) == (label is RegionLabel.R_II)
    assert c == 0 or label is not RegionLabel.R_I


@pytest.mark.parametrize("case, strategy", [(1, "ADR"), (2, "MRR")])
def test_defender_wins_by_name_and_by_code(case, strategy):
    game = Game.paper_case(case)
    rec = _record(game)
    assert (rec.winner, rec.strategy) == ("defender", strategy)
    o, s, c = _batch(game)
    assert (o, s) == (WINNER_CODES["defender"], STRATEGIES.index(strategy))
    assert c == rec.caveat_mask == sum(1 << CAVEATS.index(n) for n in rec.caveats)
    sol = game.solve()
    assert (sol.winner, sol.strategy, sol.caveats) == (rec.winner, rec.strategy, tuple(rec.caveats))
    assert sol.value == rec.value and sol.terminal_point == rec.terminal_point


def test_a_tie_is_named_and_its_alternatives_are_records():
    # a state symmetric about the y axis (both players on it, moving along it, the target
    # on it) whose nearest feasible points lie off the axis: a mirror pair
    game = Game(Player((0.0, -1.0), (0.0, -0.5), 1.0), Player((0.0, -2.0), (0.0, 1.5), 2.0), 1.0)
    rec = _record(game)
    assert rec.winner == "defender" and "tie" in rec.caveats
    assert rec.caveat_mask >> CAVEATS.index("tie") & 1
    assert len(rec.alternatives) >= 1
    alt = rec.alternatives[0]
    assert alt.strategy == rec.strategy == "ADR"
    # the mirror image of the terminal point, at the same value
    assert abs(rec.terminal_point[0]) > 1e-3
    assert alt.terminal_point[0] == pytest.approx(-rec.terminal_point[0], abs=1e-9)
    assert alt.terminal_point[1] == pytest.approx(rec.terminal_point[1], abs=1e-9)
    assert alt.value == pytest.approx(rec.value, rel=1e-9)
    assert alt.index_pair == rec.index_pair
    sol = game.solve()
    assert [a.terminal_point for a in sol.alternatives] == [a.terminal_point for a in rec.alternatives]


def test_endings_by_code():
    still = ((0.0, 0.0), (0.0, 0.0), 1.0)
    # the defender sits on the attacker: captured at once
    *_, ev = _core.advance(still, ((0.05, 0.0), (0.0, 0.0), 2.0), 1.0, (5.0, 0.0), (0.0, 0.0), (0.0, 0.0),
                           0.1, 0.1, 0.01)
    assert ENDINGS[ev] == "capture"
    # the attacker sits on the target, the defender far away
    *_, ev = _core.advance(still, ((9.0, 9.0), (0.0, 0.0), 2.0), 1.0, (0.0, 0.005), (0.0, 0.0), (0.0, 0.0),
                           0.1, 0.1, 0.01)
    assert ENDINGS[ev] == "target_reached"
    *_, ev = _core.advance(still, ((9.0, 9.0), (0.0, 0.0), 2.0), 1.0, (5.0, 0.0), (0.0, 0.0), (0.0, 0.0),
                           0.1, 0.1, 0.01)
    assert ev is None


def test_the_record_is_a_frozen_value():
    rec = _record(CASE2)
    with pytest.raises(AttributeError):
        rec.winner = "attacker"  # type: ignore[misc]
    with pytest.raises(TypeError):
        _core.SolutionRecord()  # type: ignore[call-arg]
    assert repr(rec).startswith("SolutionRecord(winner='defender', strategy='MRR'")


def test_the_step_limit_is_the_cores_and_written_nowhere_else():
    """The most steps of a simulation is the core's ``MAX_STEPS``: no module of the
    package writes the number again (simulate, simulate_team and the CLI read it)."""
    import re
    from pathlib import Path

    import dampedra
    from dampedra import _core

    assert _core.MAX_STEPS == 5e7
    root = Path(dampedra.__file__).parent
    hits = [f"{p.relative_to(root)}:{i}" for p in sorted(root.rglob("*.py"))
            for i, line in enumerate(p.read_text().splitlines(), 1) if re.search(r"\b5e7\b|50_?000_?000", line)]
    assert not hits, hits
    game = dampedra.Game.paper_case(1)
    with pytest.raises(dampedra.OutOfRangeError, match="steps is too many"):
        dampedra.simulate(game, dt=1e-7, t_max=10.0)


def test_which_role_plays_which_strategy_is_the_cores_table():
    """The strategies each role may play come from the core (``Named::allowed``): the
    CLI's choices, the explorer's menus and ``strategy()`` use that table, and no module
    lists a role's strategies again."""
    import re
    from pathlib import Path

    from dampedra.explore.app import ATTACKER_STRATEGIES, DEFENDER_STRATEGIES
    from dampedra.simulate import ROLE_STRATEGIES, strategy

    assert ROLE_STRATEGIES["attacker"] == tuple(_core.ATTACKER_STRATEGY_NAMES) == ATTACKER_STRATEGIES
    assert ROLE_STRATEGIES["defender"] == tuple(_core.DEFENDER_STRATEGY_NAMES) == DEFENDER_STRATEGIES
    assert set(ROLE_STRATEGIES["attacker"]) | set(ROLE_STRATEGIES["defender"]) == set(STRATEGY_NAMES)
    for role, names in ROLE_STRATEGIES.items():
        other = "defender" if role == "attacker" else "attacker"
        for name in STRATEGY_NAMES:
            if name in names:
                strategy(name, role)
            else:
                with pytest.raises(ValueError, match=f"is the {other}'s"):
                    strategy(name, role)
    root = Path(dampedra.__file__).parent
    listed = re.compile(r"""["'](safe|robust|intercept)["']\s*,\s*["'](safe_path|intercept|robust|pure_pursuit)["']""")
    hits = [f"{p.relative_to(root)}:{i}" for p in sorted(root.rglob("*.py"))
            for i, line in enumerate(p.read_text().splitlines(), 1) if listed.search(line)]
    assert not hits, hits


def test_the_clock_and_the_start_are_the_cores_rules():
    """Every loop plays by the core's ``Settings`` (``_core.Clock`` in Python): the step
    count, the last short step, the clock ``step dt`` after full steps and the ending at
    ``t = 0``. No Python module writes them again, and a game of a callable strategy
    (called from the core's loop) and one of names agree on a game that is over at the start, on a horizon
    that is not a multiple of the step and on the clock after a thousand steps."""
    import re
    from pathlib import Path

    import numpy as np

    import dampedra

    root = Path(dampedra.__file__).parent
    # the names with any prefix (self.cfg.capture_radius, self._step * c.dt, ...)
    rules = re.compile(r"ceil\(\s*[\w.]*t_max\s*/\s*[\w.]*dt\b|min\(\s*[\w.]*dt\s*,\s*[\w.]*t_max\s*-"
                       r"|\b[\w.]*step\s*\*\s*[\w.]*dt\b|<=\s*[\w.]*(capture|target)_radius\b")
    hits = [f"{p.relative_to(root)}:{i}" for p in sorted(root.rglob("*.py"))
            for i, line in enumerate(p.read_text().splitlines(), 1) if rules.search(line)]
    assert not hits, hits
    clock = _core.Clock(0.01, 0.005, 0.005, 1.005)
    assert clock.step_count() == 101 and clock.step_length(1.0) == pytest.approx(0.005)
    assert clock.after(0.99, 100, 0.01, False) == 1.0  # 100 * 0.01, not the sum
    assert clock.after(0.5, 51, 0.003, True) == 0.503
    # capture wins a tie at t = 0
    assert _core.ENDING_NAMES[clock.ending_at_start((0.0, 0.0), (0.004, 0.0), (0.0, 0.001))] == "capture"
    assert _core.ENDING_NAMES[clock.ending_at_start((0.0, 0.0), (1.0, 0.0), (0.0, 0.001))] == "target_reached"
    assert clock.ending_at_start((0.0, 0.0), (1.0, 0.0), (0.0, 1.0)) is None
    with pytest.raises(dampedra.OutOfRangeError, match="dt"):
        _core.Clock(0.0, 0.005, 0.005, 1.0)
    for call, name in ((lambda: clock.step_length(-0.1), "t"), (lambda: clock.step_length(2.0), "t"),
                       (lambda: clock.step_length(math.nan), "t"), (lambda: clock.after(0.0, 0, 0.01, False), "step"),
                       (lambda: clock.after(0.0, 1, -0.01, False), "h"), (lambda: clock.horizon_reached(0.0, -1), "step")):
        with pytest.raises(dampedra.InvalidArgumentError, match=rf"^{name}\b"):
            call()
    assert not clock.horizon_reached(0.0, 0) and clock.horizon_reached(1.005, 101)
    assert clock.horizon_reached(1.005 - 1e-12, 57)  # off the grid, at t_max to 1e-9 dt

    def pure_pursuit_defender(s):
        return s.defender_max_accel, math.atan2(s.attacker_position[1] - s.defender_position[1],
                                            s.attacker_position[0] - s.defender_position[0])

    game = dampedra.Game.paper_case(1)
    for kw in (dict(dt=0.01, t_max=0.0537), dict(dt=0.001, t_max=1.0)):
        core = dampedra.simulate(game, "pure_pursuit", "pure_pursuit", **kw)
        loop = dampedra.simulate(game, "pure_pursuit", pure_pursuit_defender, **kw)
        # the same clock; the last time is an event's, found from states that differ in
        # the last bits (a heading from atan2 against the core's unit vector)
        assert core.times.size == loop.times.size and np.array_equal(core.times[:-1], loop.times[:-1]), kw
        assert core.times[-1] == pytest.approx(loop.times[-1], abs=1e-9) and core.ending == loop.ending
    at_target = dampedra.Game(dampedra.Player((0.0, 0.001), (0.0, 0.0), 1.0), game.defender, game.damping, (0.0, 0.0))
    for d in ("pure_pursuit", pure_pursuit_defender):
        r = dampedra.simulate(at_target, "pure_pursuit", d)
        assert r.ending == "target_reached" and r.times.tolist() == [0.0]


def test_no_module_imports_another_modules_private_names():
    """Modules use each other through public names only (issue of one owner per rule):
    no ``from .module import _name`` and no ``module._name`` of another package module,
    whether the import is at the top or inside a function. The private binding
    ``_core``, ``_validate`` and the CLI's ``_clicheck`` are modules of their own and
    may be imported; their names are public to the package."""
    import ast
    from pathlib import Path

    import dampedra

    root = Path(dampedra.__file__).parent
    allowed_modules = {"_core", "_validate", "_clicheck", "__version__"}
    modules = {p.stem for p in root.rglob("*.py")} | {p.name for p in root.iterdir() if p.is_dir()}

    def private(name: str) -> bool:
        return name.startswith("_") and not name.startswith("__") and name not in allowed_modules

    bad = []
    for p in sorted(root.rglob("*.py")):
        tree = ast.parse(p.read_text(), str(p))
        aliases = set()  # names bound to a module of the package
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level > 0:
                for alias in node.names:
                    if private(alias.name):
                        bad.append(f"{p.relative_to(root)}:{node.lineno}: from {'.' * node.level}"
                                   f"{node.module or ''} import {alias.name}")
                    if node.module is None and alias.name in modules:
                        aliases.add(alias.asname or alias.name)
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                    and node.value.id not in allowed_modules and private(node.attr)):
                bad.append(f"{p.relative_to(root)}:{node.lineno}: {node.value.id}.{node.attr}")
    assert not bad, bad
