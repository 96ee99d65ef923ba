"""Shared helpers and the session-scoped reference fixtures of the test-suite.

The reference itself is the package tests/reference (NumPy and mpmath only, it never
imports dampedra).  Its expensive results that several tests share are built here once
per test run; the tests compare the package's answers with them.
"""

from __future__ import annotations

import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))

from hypothesis import HealthCheck, settings  # noqa: E402

import reference as R  # noqa: E402

settings.register_profile(
    "dampedra",
    deadline=None,
    max_examples=40,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("dampedra")


def make_player(x0, v0, u):
    import dampedra

    return dampedra.Player(tuple(float(z) for z in x0), tuple(float(z) for z in v0), float(u))


def game_of(st):
    """The package's Game of a reference state (tests/reference/regions.py: ``state``)."""
    import dampedra

    return dampedra.Game(make_player(st["xa"], st["va"], st["ua"]), make_player(st["xd"], st["vd"], st["ud"]),
                         st["mu"], tuple(st["target"]))


def paper_case_state(case):
    """The paper's case as a reference state (u_A = 1, u_D = 2, mu = 1, target at 0)."""
    import dampedra

    xa, va, xd, vd = dampedra.PAPER_CASES[case]
    return R.state(xa, va, 1.0, xd, vd, 2.0, 1.0)


def assert_clean_error(excinfo):
    """The error is a plain ValueError/TypeError, never a Rust panic."""
    exc = excinfo.value
    assert "panicked" not in str(exc)
    assert type(exc).__name__ != "PanicException"
    assert isinstance(exc, (ValueError, TypeError))


@pytest.fixture
def rng():
    return np.random.default_rng(20240531)


# --------------------------------------------------------------------------------------
# session-scoped reference results
# --------------------------------------------------------------------------------------

def full_reference(config) -> bool:
    """The shared references at their full size: in the slow tier (``-m slow``) or with
    ``DAMPEDRA_FULL_REFERENCE=1``; the default tier uses half of each."""
    expr = config.getoption("markexpr") or ""
    return os.environ.get("DAMPEDRA_FULL_REFERENCE") == "1" or ("slow" in expr and "not slow" not in expr)


N_REACHING_PLAYERS = 120  # full size; the default tier takes half
N_REACHING_POINTS = 100


@pytest.fixture(scope="session")
def reaching_reference(request):
    """12,200 reaching-time cases (tests/test_reaching_times.py; 6,100 in the default
    tier): 122 players (62) with 100 points each, three quarters in or near the MRR, and
    their 40-digit reference roots."""
    full = full_reference(request.config)
    players, rng = R.reaching_players(seed=11, n_players=N_REACHING_PLAYERS if full else N_REACHING_PLAYERS // 2)
    pts, kinds, pid = [], [], []
    for j, pl in enumerate(players):
        p, k = R.points_near_mrr(rng, pl, N_REACHING_POINTS)
        pts.append(p)
        kinds.append(k)
        pid.append(np.full(N_REACHING_POINTS, j))
    pts = np.concatenate(pts)
    kinds = np.concatenate(kinds)
    pid = np.concatenate(pid)
    x0 = np.array([players[j]["x0"] for j in pid])
    v0 = np.array([players[j]["v0"] for j in pid])
    u = np.array([players[j]["u"] for j in pid])
    mu = np.array([players[j]["mu"] for j in pid])
    ref = R.reaching_times(x0, v0, u, mu, pts)
    return dict(players=players, pts=pts, kinds=kinds, pid=pid, x0=x0, v0=v0, u=u, mu=mu, ref=ref)


N_TANGENCY_RANDOM = 1200
N_TANGENCY_BUILT = 1200


@pytest.fixture(scope="session")
def tangency_reference(request):
    """2,400 tangency cases (tests/test_tangency.py; 1,200 in the default tier), per
    kind: the rows (xa, va, ua, xd, vd, ud, mu, kind, attacker thrust or None) and their
    40-digit reference roots."""
    half = 1 if full_reference(request.config) else 2
    rng = np.random.default_rng(23)
    rows = []
    for i in range(N_TANGENCY_RANDOM // half):
        kind = ("external", "internal")[i % 2]
        xa, va, ua, xd, vd, ud, mu = R.random_game(rng)
        accel = float(ua * rng.uniform(0.05, 1.0)) if i % 3 == 0 else None
        rows.append((xa, va, ua, xd, vd, ud, mu, kind, accel))
    for i in range(N_TANGENCY_BUILT // half):
        kind = ("external", "internal")[i % 2]
        xa, va, ua, xd, vd, ud, mu, accel = R.built_game(rng, kind, i % 3 == 0)
        rows.append((xa, va, ua, xd, vd, ud, mu, kind, accel))
    res = {}
    for kind in ("external", "internal"):
        sub = [r for r in rows if r[7] == kind]
        xa = np.array([r[0] for r in sub])
        va = np.array([r[1] for r in sub])
        xd = np.array([r[3] for r in sub])
        vd = np.array([r[4] for r in sub])
        uae = np.array([r[2] if r[8] is None else r[8] for r in sub])
        ud = np.array([r[5] for r in sub])
        mu = np.array([r[6] for r in sub])
        res[kind] = (sub, R.tangency(xa, va, uae, xd, vd, ud, mu, kind))
    return res


# the map checks of tests/test_regions.py: samples of the root families, of T*
REGION_NT = 4096
REGION_NT_TSTAR = 8 * REGION_NT


def region_slow_classify(st, pts):
    """The slow classifier with the map checks' sampling (R_I told apart from R_II)."""
    return R.slow_classify(st, pts, nt=REGION_NT, nt_tstar=REGION_NT_TSTAR)


def region_states(seed=7):
    """The random states of the map checks (around paper case 2, a fast defender behind a
    slow attacker, generic)."""
    return R.region_states(paper_case_state(2), seed)


def region_all_states():
    c2 = paper_case_state(2)
    xa = c2["xa"]
    return [
        (c2, (xa[0] - 0.4, xa[0] + 0.4, xa[1] - 0.4, xa[1] + 0.4), 40),
        (c2, (-1.0, 1.0, -1.0, 1.0), 40),
    ] + region_states()


@pytest.fixture(scope="session")
def region_reference():
    """Slow labels and root counts on the cell centres of the 54 map-check states:
    a list of dicts (st, ext, n, pts, ref, na, nd)."""
    out = []
    for st, ext, n in region_all_states():
        pts = R.cell_centres(ext, n)
        c = region_slow_classify(st, pts)
        out.append(dict(st=st, ext=ext, n=n, pts=pts, ref=c.labels, na=c.na, nd=c.nd))
    return out


@pytest.fixture(scope="session")
def l_trace_case_1():
    """The L trace's ADR value of paper case 1 (tests/test_solve.py, tests/test_simulate.py)."""
    return R.l_value(paper_case_state(1))


@pytest.fixture(scope="session")
def reproduced(tmp_path_factory):
    """``dampedra reproduce --resolution 64`` run once per test run (tests/test_cli.py):
    the folder it wrote. Run from a temporary current directory (``--out`` is created
    inside the current one)."""
    pytest.importorskip("matplotlib")
    from dampedra.cli import main

    here = tmp_path_factory.mktemp("reproduce")
    cwd = os.getcwd()
    os.chdir(here)
    try:
        assert main(["reproduce", "--out", str(here / "a"), "--resolution", "64", "-q"]) == 0
    finally:
        os.chdir(cwd)
    return here / "a"


#: fixtures that mark a test: the documentation build is part of the lint stage, a
#: browser fixture makes a browser test
LINT_FIXTURES = {"html"}
BROWSER_FIXTURES = {"browser", "offline_browser"}


def pytest_collection_modifyitems(config, items):
    """Tiers by what a test needs: ``lint`` for the type, stub and layer checks
    (tests/test_typing.py) and the documentation build, ``browser`` for the tests that
    drive Chromium (``-m lint`` runs the lint stage; ``-m "not browser"`` leaves the
    browser out)."""
    for item in items:
        fixtures = set(getattr(item, "fixturenames", ()))
        if item.path.name == "test_typing.py" or fixtures & LINT_FIXTURES:
            item.add_marker(pytest.mark.lint)
        if fixtures & BROWSER_FIXTURES:
            item.add_marker(pytest.mark.browser)
