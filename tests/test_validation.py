"""Bad input gives a clear ValueError / TypeError that names the argument, never a crash
or a Rust panic; edge-case input that is valid (empty arrays, extreme but finite
magnitudes) gives a sensible result."""

from __future__ import annotations

import json

import numpy as np
import pytest

import dampedra
from conftest import assert_clean_error, make_player

NAN = float("nan")
INF = float("inf")

P = make_player((0.3, -0.2), (2.0, 1.0), 1.3)
D = make_player((1.3, -0.2), (0.0, 1.0), 2.3)
G = dampedra.Game(P, D, 0.5)


def raises_clean(exc_type, fn, *names):
    """fn() raises exc_type, cleanly (no panic), with every name in the message."""
    with pytest.raises(exc_type) as excinfo:
        fn()
    assert_clean_error(excinfo)
    for name in names:
        assert name in str(excinfo.value), (name, str(excinfo.value))
    return excinfo.value


def returns_or_raises_clean(fn):
    """Never a crash: either a result or a clean ValueError/TypeError (a PanicException is
    a BaseException, so catch that too)."""
    try:
        return fn()
    except BaseException as exc:  # noqa: BLE001
        assert type(exc).__name__ != "PanicException", f"Rust panic: {exc}"
        assert "panicked" not in str(exc)
        assert isinstance(exc, (ValueError, TypeError)), repr(exc)
        return None


# --------------------------------------------------------------------------------------
# Player
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("field", ["position", "velocity"])
@pytest.mark.parametrize("bad", [(NAN, 0.0), (0.0, INF), (-INF, 1.0), (NAN, NAN)])
def test_player_nonfinite_vectors(field, bad):
    kw = dict(position=(0.0, 0.0), velocity=(0.0, 0.0), max_accel=1.0)
    kw[field] = bad
    raises_clean(ValueError, lambda: dampedra.Player(**kw), field, "finite")


@pytest.mark.parametrize("field", ["position", "velocity"])
@pytest.mark.parametrize("bad", [(1.0, 2.0, 3.0), [[0.0, 0.0]], np.zeros((2, 2)), 1.0, (), np.zeros((2, 3))])
def test_player_wrong_shapes(field, bad):
    kw = dict(position=(0.0, 0.0), velocity=(0.0, 0.0), max_accel=1.0)
    kw[field] = bad
    raises_clean(ValueError, lambda: dampedra.Player(**kw), field, "shape")


@pytest.mark.parametrize("field", ["position", "velocity"])
@pytest.mark.parametrize(
    "bad",
    ["ab", b"ab", ("a", "b"), np.array([1.0, None], dtype=object), np.array([1 + 1j, 0j]),
     (True, False), None, {1: 2}],
)
def test_player_wrong_dtypes(field, bad):
    kw = dict(position=(0.0, 0.0), velocity=(0.0, 0.0), max_accel=1.0)
    kw[field] = bad
    raises_clean(TypeError, lambda: dampedra.Player(**kw), field)


@pytest.mark.parametrize("field", ["position", "velocity"])
def test_player_ragged(field):
    kw = dict(position=(0.0, 0.0), velocity=(0.0, 0.0), max_accel=1.0)
    kw[field] = [1.0, [2.0, 3.0]]
    raises_clean(ValueError, lambda: dampedra.Player(**kw), field)


@pytest.mark.parametrize("bad, exc", [(NAN, ValueError), (INF, ValueError), (-INF, ValueError), (0.0, ValueError),
                                      (-0.0, ValueError), (-1.0, ValueError), (-1e-300, ValueError),
                                      ("1", TypeError), (1 + 0j, TypeError), (None, TypeError), (True, TypeError),
                                      (np.array([1.0]), TypeError), ([1.0], TypeError)])
def test_player_bad_accel(bad, exc):
    raises_clean(exc, lambda: dampedra.Player((0.0, 0.0), (0.0, 0.0), bad), "max_accel")


def test_player_accepts_numeric_kinds():
    for pos, vel, u in [((1, 2), (0, 0), 1), (np.array([1.0, 2.0], dtype=np.float32), np.zeros(2, np.int64), np.float32(2.0)),
                        ([0.5, -0.5], np.array([1, 1], dtype=np.uint8), np.int64(3))]:
        p = dampedra.Player(pos, vel, u)
        assert all(type(z) is float for z in p.position + p.velocity) and type(p.max_accel) is float
    assert dampedra.Player((0, 0), (3.0, 4.0), 1.0).speed == 5.0
    raises_clean(ValueError, lambda: P.with_accel(0.0), "max_accel")


# --------------------------------------------------------------------------------------
# Game
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("ua", [2.3, 2.3000000000000003, 3.0, 1e300])
def test_game_attacker_not_slower(ua):
    raises_clean(ValueError, lambda: dampedra.Game(P.with_accel(ua), D, 0.5), "max_accel")


@pytest.mark.parametrize("mu, exc", [(NAN, ValueError), (INF, ValueError), (-INF, ValueError), (-0.1, ValueError),
                                     (-1e-300, ValueError), ("0.5", TypeError), (None, TypeError), (True, TypeError),
                                     (0.5 + 0j, TypeError), (np.array([0.5]), TypeError)])
def test_game_bad_damping(mu, exc):
    raises_clean(exc, lambda: dampedra.Game(P, D, mu), "damping")


@pytest.mark.parametrize("target, exc", [((NAN, 0.0), ValueError), ((0.0, INF), ValueError), ((0.0, 0.0, 0.0), ValueError),
                                         (0.0, ValueError), ("xy", TypeError), ((1j, 0), TypeError)])
def test_game_bad_target(target, exc):
    raises_clean(exc, lambda: dampedra.Game(P, D, 0.5, target), "target")


@pytest.mark.parametrize("which", ["attacker", "defender"])
@pytest.mark.parametrize("bad", [None, ((0.0, 0.0), (0.0, 0.0), 1.0), "player", 1.0])
def test_game_players_must_be_players(which, bad):
    kw = dict(attacker=P, defender=D, damping=0.5)
    kw[which] = bad
    raises_clean(TypeError, lambda: dampedra.Game(**kw), which)


def test_game_zero_damping_and_negative_zero_accepted():
    for mu in (0, 0.0, -0.0, np.float32(0.0), np.int64(0)):
        g = dampedra.Game(P, D, mu)
        assert g.damping == 0.0 and type(g.damping) is float
        assert np.all(np.isfinite(g.tangency_times("internal")))


@pytest.mark.parametrize("kind", ["", "foo", "External", "INTERNAL", " internal", None, 0, ["external"], b"external"])
def test_tangency_bad_kind(kind):
    raises_clean(ValueError, lambda: G.tangency_times(kind), "kind")
    raises_clean(ValueError, lambda: dampedra.tangency_times(G, kind=kind), "kind")


def test_tangency_function_needs_game():
    raises_clean(TypeError, lambda: dampedra.tangency_times(P, "external"), "game")
    raises_clean(TypeError, lambda: dampedra.tangency_times(None), "game")


@pytest.mark.parametrize("accel, exc", [(0.0, ValueError), (-1.0, ValueError), (2.3, ValueError), (2.3000001, ValueError),
                                        (1e9, ValueError), (NAN, ValueError), (INF, ValueError), ("1", TypeError),
                                        (True, TypeError), (1j, TypeError)])
def test_attacker_accel_out_of_range(accel, exc):
    raises_clean(exc, lambda: G.tangency_times("internal", accel), "attacker_accel")
    raises_clean(exc, lambda: dampedra.tangency_times(G, "external", accel), "attacker_accel")
    raises_clean(exc, lambda: G.first_internal_tangency(accel), "attacker_accel")


def test_attacker_accel_in_range():
    for accel in (1e-300, 0.5, 1.3, 2.0, np.float32(1.0), 2):
        t = G.tangency_times("internal", accel)
        assert t.ndim == 1 and len(t) in (1, 3) and np.all(np.isfinite(t)) and np.all(t > 0)
        assert isinstance(G.first_internal_tangency(accel), float)


# --------------------------------------------------------------------------------------
# functions taking a player, a damping and points / times
# --------------------------------------------------------------------------------------

POINT_FUNCS = {
    "reaching_times": lambda pts, mu=0.5, p=P: dampedra.reaching_times(p, mu, pts),
    "reaching_time_gradient": lambda pts, mu=0.5, p=P: dampedra.reaching_time_gradient(p, mu, pts),
}
TIME_FUNCS = {
    "phi1": (lambda t, mu=0.5: dampedra.phi1(t, mu), "t"),
    "phi2": (lambda t, mu=0.5: dampedra.phi2(t, mu), "t"),
    "isochrone": (lambda t, mu=0.5: dampedra.isochrone(P, mu, t), "t"),
    "normal_trajectory": (lambda t, mu=0.5: dampedra.normal_trajectory(P, mu, 0.3, t), "times"),
}
PLAYER_FUNCS = {
    "reaching_times": lambda p, mu: dampedra.reaching_times(p, mu, [[1.0, 1.0]]),
    "reaching_time_gradient": lambda p, mu: dampedra.reaching_time_gradient(p, mu, [[1.0, 1.0]]),
    "isochrone": lambda p, mu: dampedra.isochrone(p, mu, [1.0]),
    "normal_trajectory": lambda p, mu: dampedra.normal_trajectory(p, mu, 0.0, [1.0]),
    "barrier_time": lambda p, mu: dampedra.barrier_time(p, mu),
    "cusp_time": lambda p, mu: dampedra.cusp_time(p, mu),
    "mrr_boundary": lambda p, mu: dampedra.mrr_boundary(p, mu, 4),
}


@pytest.mark.parametrize("fn", list(POINT_FUNCS.values()), ids=list(POINT_FUNCS))
@pytest.mark.parametrize("bad", [[[0.0, 0.0], [NAN, 1.0]], [[1.0, INF]], [-INF, 0.0], np.full((2, 3, 2), NAN)])
def test_points_nonfinite(fn, bad):
    raises_clean(ValueError, lambda: fn(bad), "points", "finite")


@pytest.mark.parametrize("fn", list(POINT_FUNCS.values()), ids=list(POINT_FUNCS))
@pytest.mark.parametrize("bad", [[0.0, 0.0, 1.0], np.zeros((4, 3)), np.zeros((4, 1)), 1.0, np.float64(2.0), [], np.zeros((2, 0))])
def test_points_wrong_shape(fn, bad):
    raises_clean(ValueError, lambda: fn(bad), "points", "shape")


@pytest.mark.parametrize("fn", list(POINT_FUNCS.values()), ids=list(POINT_FUNCS))
@pytest.mark.parametrize("bad", ["ab", b"ab", [["a", "b"]], np.array([[1.0, None]], dtype=object), np.zeros((3, 2), complex),
                                 np.array([[True, False]]), None])
def test_points_wrong_dtype(fn, bad):
    raises_clean(TypeError, lambda: fn(bad), "points")


@pytest.mark.parametrize("fn", list(POINT_FUNCS.values()), ids=list(POINT_FUNCS))
def test_points_ragged(fn):
    raises_clean(ValueError, lambda: fn([[1.0, 2.0], [3.0]]), "points")


def test_points_empty_give_empty_results():
    for shape in ((0, 2), (3, 0, 2), (0, 0, 2)):
        rt = dampedra.reaching_times(P, 0.5, np.zeros(shape))
        lead = shape[:-1]
        assert rt.times.shape == lead + (3,) and rt.times.dtype == np.float64
        assert rt.count.shape == lead and rt.indices.shape == lead + (3,)
        assert rt.in_mrr.shape == lead and rt.first.shape == lead
        g = dampedra.reaching_time_gradient(P, 0.5, np.zeros(shape))
        assert g.shape == lead + (3, 2) and g.dtype == np.float64


def test_points_accepted_layouts_and_dtypes():
    base = np.array([[1.0, 2.0], [-0.5, 0.25], [3.0, -1.0]])
    want = dampedra.reaching_times(P, 0.5, base).times
    for pts in (base.astype(np.float32), base.astype(np.longdouble), np.asfortranarray(base), np.repeat(base, 2, axis=0)[::2],
                base.tolist(), [tuple(r) for r in base]):
        np.testing.assert_array_equal(dampedra.reaching_times(P, 0.5, pts).times, want)
    ints = np.array([[1, 2], [3, -1]], dtype=np.int64)
    np.testing.assert_array_equal(dampedra.reaching_times(P, 0.5, ints).times,
                                  dampedra.reaching_times(P, 0.5, ints.astype(float)).times)
    g = dampedra.reaching_time_gradient(P, 0.5, np.asfortranarray(base))
    np.testing.assert_array_equal(g, dampedra.reaching_time_gradient(P, 0.5, base))


@pytest.mark.parametrize("name", list(TIME_FUNCS))
@pytest.mark.parametrize("bad", [[0.0, NAN], [INF], [-INF], np.full((2, 2), NAN)])
def test_times_nonfinite(name, bad):
    fn, arg = TIME_FUNCS[name]
    raises_clean(ValueError, lambda: fn(bad), arg, "finite")


@pytest.mark.parametrize("name", list(TIME_FUNCS))
@pytest.mark.parametrize("bad", [[1.0, -1e-300], -1.0, [[0.0, -2.0]]])
def test_times_negative(name, bad):
    fn, arg = TIME_FUNCS[name]
    raises_clean(ValueError, lambda: fn(bad), arg, ">= 0")


@pytest.mark.parametrize("name", list(TIME_FUNCS))
@pytest.mark.parametrize("bad", ["1", b"1", ["1"], np.array([1.0, None], dtype=object), np.array([1.0 + 0j]),
                                 [True], None])
def test_times_wrong_dtype(name, bad):
    fn, arg = TIME_FUNCS[name]
    raises_clean(TypeError, lambda: fn(bad), arg)


@pytest.mark.parametrize("name", list(TIME_FUNCS))
def test_times_empty_give_empty_results(name):
    fn, _ = TIME_FUNCS[name]
    for shape in ((0,), (2, 0)):
        out = fn(np.zeros(shape))
        outs = out if isinstance(out, tuple) else (out,)
        if name == "isochrone":
            assert outs[0].shape == shape + (2,) and outs[1].shape == shape
        elif name == "normal_trajectory":
            assert outs[0].shape == shape + (2,) and outs[1].shape == shape + (2,)
        else:
            assert outs[0].shape == shape


@pytest.mark.parametrize("name", list(TIME_FUNCS))
def test_times_shapes_preserved(name):
    fn, _ = TIME_FUNCS[name]
    t = np.linspace(0, 2, 6).reshape(2, 3)
    out = fn(t)
    outs = out if isinstance(out, tuple) else (out,)
    for o in outs:
        assert o.shape[:2] == (2, 3) and o.dtype == np.float64
    # -0.0 is a valid time
    out = fn([-0.0])
    for o in out if isinstance(out, tuple) else (out,):
        assert np.all(np.isfinite(o))


def test_scalar_time_keeps_scalar_shape():
    c, r = dampedra.isochrone(P, 0.5, 1.0)
    x, v = dampedra.normal_trajectory(P, 0.5, 0.3, 1.0)
    assert c.shape == (2,) and r.shape == ()
    assert x.shape == (2,) and v.shape == (2,)
    assert dampedra.phi1(1.0, 0.5).shape == () and dampedra.phi2(np.float64(1.0), 0.5).shape == ()


@pytest.mark.parametrize("name", list(PLAYER_FUNCS))
@pytest.mark.parametrize("mu, exc", [(NAN, ValueError), (INF, ValueError), (-INF, ValueError), (-1.0, ValueError),
                                     (-1e-300, ValueError), ("0.5", TypeError), (None, TypeError), (True, TypeError),
                                     (0.5j, TypeError), (np.array(0.5), TypeError)])
def test_bad_damping_everywhere(name, mu, exc):
    raises_clean(exc, lambda: PLAYER_FUNCS[name](P, mu), "damping")


@pytest.mark.parametrize("name", list(PLAYER_FUNCS))
@pytest.mark.parametrize("bad", [None, ((0.0, 0.0), (1.0, 0.0), 1.0), G, "player"])
def test_player_argument_must_be_player(name, bad):
    raises_clean(TypeError, lambda: PLAYER_FUNCS[name](bad, 0.5), "player")


@pytest.mark.parametrize("name", list(TIME_FUNCS))
def test_bad_damping_time_funcs(name):
    fn, _ = TIME_FUNCS[name]
    for mu, exc in ((NAN, ValueError), (-1.0, ValueError), (INF, ValueError), ("x", TypeError)):
        raises_clean(exc, lambda: fn([1.0], mu), "damping")


# --------------------------------------------------------------------------------------
# normal_trajectory, mrr_boundary arguments
# --------------------------------------------------------------------------------------


@pytest.mark.parametrize("heading, exc", [(NAN, ValueError), (INF, ValueError), (-INF, ValueError), ("0", TypeError),
                                          (None, TypeError), (np.array([0.1]), TypeError), (1j, TypeError)])
def test_normal_trajectory_bad_heading(heading, exc):
    raises_clean(exc, lambda: dampedra.normal_trajectory(P, 0.5, heading, [1.0]), "heading")


@pytest.mark.parametrize("accel, exc", [(NAN, ValueError), (INF, ValueError), (-1.0, ValueError), (-1e-300, ValueError),
                                        ("1", TypeError), (True, TypeError), (1j, TypeError)])
def test_normal_trajectory_bad_accel(accel, exc):
    raises_clean(exc, lambda: dampedra.normal_trajectory(P, 0.5, 0.1, [1.0], accel=accel), "accel")


def test_normal_trajectory_zero_accel_is_coasting():
    x, v = dampedra.normal_trajectory(P, 0.5, 0.1, [0.0, 1.0], accel=0.0)
    c, _ = dampedra.isochrone(P, 0.5, [0.0, 1.0])
    np.testing.assert_allclose(x, c, rtol=1e-15)
    np.testing.assert_allclose(v[1], np.array(P.velocity) * np.exp(-0.5), rtol=1e-15)


@pytest.mark.parametrize("n", [1, 0, -1, -(2**70), 10_000_001, 2**70])
def test_mrr_boundary_n_out_of_range(n):
    raises_clean(ValueError, lambda: dampedra.mrr_boundary(P, 0.5, n), "n")


@pytest.mark.parametrize("n", [2.0, 2.5, "3", None, True, np.float64(3.0), [3]])
def test_mrr_boundary_n_not_integer(n):
    raises_clean(TypeError, lambda: dampedra.mrr_boundary(P, 0.5, n), "n")


def test_mrr_boundary_n_minimal_and_numpy_int():
    for n in (2, np.int64(2), np.int32(5), np.uint16(3)):
        b = dampedra.mrr_boundary(P, 0.5, n)
        m = int(n)
        assert b.times_i.shape == (m,) and b.b_i.shape == (2, m, 2) and b.b_ii.shape == (2, m, 2)
        assert np.all(np.isfinite(b.b_i)) and np.all(np.isfinite(b.b_ii))


# --------------------------------------------------------------------------------------
# extreme but finite magnitudes: never a crash
# --------------------------------------------------------------------------------------

EXTREME_PLAYERS = [
    ((1e150, -1e150), (0.0, 0.0), 1.0),
    ((0.0, 0.0), (1e150, 1e150), 1.0),
    ((0.0, 0.0), (1.0, 1.0), 1e-150),
    ((0.0, 0.0), (1.0, 1.0), 5e149),
    ((1e-300, 0.0), (1e-300, 1e-300), 1e-150),
]


@pytest.mark.parametrize("mu", [0.7, 1e-300, 1e150])
@pytest.mark.parametrize("pl", EXTREME_PLAYERS)
def test_extreme_magnitudes_never_crash(pl, mu):
    """No crash for finite extremes (the numbers themselves are not checked here: see
    test_geometry.test_scale_invariance for the overflow of squared lengths)."""
    p = make_player(*pl)
    pts = np.array([[1.0, 1.0], [1e150, -1e150], [-1e150, 1e150], [1e-300, 0.0]])
    rt = returns_or_raises_clean(lambda: dampedra.reaching_times(p, mu, pts))
    if rt is not None:
        assert rt.times.shape == (4, 3) and set(np.unique(rt.count)) <= {1, 3}
        assert not np.any(rt.times < 0)
    returns_or_raises_clean(lambda: dampedra.reaching_time_gradient(p, mu, pts))
    for name in ("isochrone", "normal_trajectory", "barrier_time", "cusp_time", "mrr_boundary"):
        returns_or_raises_clean(lambda: PLAYER_FUNCS[name](p, mu))
    d = make_player((1.0, 1.0), (0.0, 0.0), 2.0 * pl[2])
    g = dampedra.Game(p, d, mu)
    for kind in ("external", "internal"):
        returns_or_raises_clean(lambda: g.tangency_times(kind))


PANIC_CASES = {
    # (player, damping): the undamped player with a huge velocity, and huge everything
    "undamped-huge-velocity": (((0.0, 0.0), (1e160, 0.0), 1.0), 0.0),
    "huge-thrust-and-state": (((1.7e308, 0.0), (-1.7e308, 0.0), 1.7e308), 0.7),
}


@pytest.mark.parametrize("case", list(PANIC_CASES))
def test_huge_magnitudes_are_rejected_cleanly(case):
    """Inputs whose squared lengths would overflow are refused, naming the argument."""
    pl, mu = PANIC_CASES[case]
    with pytest.raises(ValueError, match="(velocity|position|max_accel).*rescale the units") as ei:
        make_player(*pl)
    assert_clean_error(ei)
    with pytest.raises(ValueError, match="points.*rescale") as ei:
        dampedra.reaching_times(P, 0.5, [[1e200, 0.0]])
    assert_clean_error(ei)
    with pytest.raises(ValueError, match="max_accel") as ei:
        make_player((0.0, 0.0), (1.0, 0.0), 1e-200)
    assert_clean_error(ei)
    with pytest.raises(ValueError, match="damping") as ei:
        dampedra.reaching_times(P, 1e200, [[1.0, 0.0]])
    assert_clean_error(ei)



# --------------------------------------------------------------------------------------
# typed errors: one exception class per kind, raised by the core's constructors
# --------------------------------------------------------------------------------------

ERROR_KINDS = ["NonFiniteError", "MagnitudeError", "OutOfRangeError", "ThrustOrderError", "ShapeError"]


@pytest.mark.parametrize("kind", ERROR_KINDS)
def test_error_kinds_are_distinct_value_errors(kind):
    cls = getattr(dampedra, kind)
    assert kind in dampedra.__all__
    assert issubclass(cls, dampedra.InvalidArgumentError) and issubclass(cls, ValueError)
    others = [getattr(dampedra, k) for k in ERROR_KINDS if k != kind]
    assert not any(issubclass(cls, o) for o in others)


TYPED_CASES = {
    "nan position": (lambda: dampedra.Player((NAN, 0.0), (0.0, 0.0), 1.0), "NonFiniteError", "position"),
    "huge velocity": (lambda: dampedra.Player((0.0, 0.0), (1e200, 0.0), 1.0), "MagnitudeError", "velocity"),
    "tiny thrust": (lambda: dampedra.Player((0.0, 0.0), (0.0, 0.0), 1e-200), "MagnitudeError", "max_accel"),
    "zero thrust": (lambda: dampedra.Player((0.0, 0.0), (0.0, 0.0), 0.0), "OutOfRangeError", "max_accel"),
    "negative damping": (lambda: dampedra.Game(P, D, -0.5), "OutOfRangeError", "damping"),
    "inf damping": (lambda: dampedra.reaching_times(P, INF, [[0.0, 0.0]]), "NonFiniteError", "damping"),
    "attacker faster": (lambda: dampedra.Game(D, P, 0.5), "ThrustOrderError", "attacker.max_accel"),
    "equal thrusts": (lambda: dampedra.Game(P, P, 0.5), "ThrustOrderError", "attacker.max_accel"),
    "tangency thrust": (lambda: G.tangency_times("internal", 5.0), "ThrustOrderError", "attacker_accel"),
    "tangency kind": (lambda: G.tangency_times("sideways"), "OutOfRangeError", "kind"),
    "target": (lambda: dampedra.Game(P, D, 0.5, (0.0, NAN)), "NonFiniteError", "target"),
    "target shape": (lambda: dampedra.Game(P, D, 0.5, (0.0, 1.0, 2.0)), "ShapeError", "target"),
    "points shape": (lambda: dampedra.reaching_times(P, 0.5, [[0.0, 1.0, 2.0]]), "ShapeError", "points"),
    "extent order": (lambda: G.region_map((1.0, -1.0, -1.0, 1.0), 4, progress=False), "ShapeError", "extent"),
    "threads -1": (lambda: dampedra.monte_carlo(8, threads=-1, progress=False), "OutOfRangeError", "threads"),
    "threads 2.7": (lambda: dampedra.monte_carlo(8, threads=2.7, progress=False), "OutOfRangeError", "threads"),
    "solve_batch threads": (lambda: dampedra.solve_batch(np.eye(2, 8), 1.0, 2.0, 1.0, threads=2.7),
                            "OutOfRangeError", "threads"),
    "region threads": (lambda: G.region_map((-1, 1, -1, 1), 4, progress=False, threads=-1), "OutOfRangeError",
                       "threads"),
    "chunk_size": (lambda: dampedra.monte_carlo(8, chunk_size=2.0, progress=False), "OutOfRangeError", "chunk_size"),
    "solve_batch shape": (lambda: dampedra.solve_batch(np.zeros((3, 7)), 1.0, 2.0, 1.0), "ShapeError", "states"),
    "solve_batch nan row": (lambda: dampedra.solve_batch(np.full((2, 8), NAN), 1.0, 2.0, 1.0), "NonFiniteError",
                            "states"),
    "solve_batch huge row": (lambda: dampedra.solve_batch(np.full((2, 8), 1e200), 1.0, 2.0, 1.0), "MagnitudeError",
                             "states"),
    "residual batch shape": (lambda: dampedra.isaacs_residual_batch(np.zeros((3, 9)), 1.0, 2.0, 1.0), "ShapeError",
                             "states"),
    "team without attackers": (lambda: dampedra.TeamGame([], [D], 1.0), "ShapeError", "attackers"),
    "team thrust order": (lambda: dampedra.TeamGame([D], [P], 1.0), "ThrustOrderError", "defenders[0]"),
    "team damping": (lambda: dampedra.TeamGame([P], [D], NAN), "NonFiniteError", "damping"),
    "team monte carlo thrust": (lambda: dampedra.monte_carlo_teams(8, 2, 2, attacker_accel=3.0, progress=False),
                                "ThrustOrderError", "attacker_accel"),
    "region resolution": (lambda: G.region_map((-1, 1, -1, 1), 0, progress=False), "OutOfRangeError", "resolution"),
    "extent length": (lambda: G.region_map((-1, 1, -1), 4, progress=False), "ShapeError", "extent"),
    "ragged states": (lambda: dampedra.solve_batch([[0.0] * 8, [0.0] * 7], 1.0, 2.0, 1.0), "ShapeError", "states"),
    "box order": (lambda: dampedra.BoxSampler(attacker_position=((2, -2), (0, 1))), "OutOfRangeError",
                  "attacker_position"),
    "box nan": (lambda: dampedra.BoxSampler(defender_velocity=((0, NAN), (0, 1))), "NonFiniteError",
                "defender_velocity"),
    "box shape": (lambda: dampedra.BoxSampler(attacker_velocity=(0, 1)), "ShapeError", "attacker_velocity"),
    "disk radius": (lambda: dampedra.DiskSampler(attacker_radius=(-1.0, 2.0)), "OutOfRangeError", "attacker_radius"),
    "disk nan": (lambda: dampedra.DiskSampler(defender_radius=(0.0, NAN)), "NonFiniteError", "defender_radius"),
    "confidence": (lambda: dampedra.monte_carlo(50, progress=False).statistics(1.5), "OutOfRangeError", "confidence"),
    "confidence nan": (lambda: dampedra.monte_carlo(50, progress=False).statistics(NAN), "NonFiniteError",
                       "confidence"),
}


@pytest.mark.parametrize("case", list(TYPED_CASES))
def test_typed_error_names_the_argument(case):
    fn, kind, name = TYPED_CASES[case]
    with pytest.raises(getattr(dampedra, kind)) as ei:
        fn()
    assert_clean_error(ei)
    assert name in str(ei.value)
    assert getattr(ei.value, "argument", name) == name



def test_state_files_name_the_bad_key_and_keep_the_typed_class():
    """``Game.from_dict``, the one parser of state files: unknown keys and ``mu`` beside
    ``damping`` are refused; the core's typed errors keep their class and name the key;
    everything else is a ValueError naming the key (never an OverflowError or a
    silently ignored typo)."""
    d = dampedra.Game.paper_case(1).to_dict()
    cases = [
        (dict(d, Mu=0.5), ValueError, "unknown keys \\['Mu'\\]", None),
        (dict(d, damping=0.5), ValueError, "both 'mu' and 'damping'", None),
        (dict(d, attacker=dict(d["attacker"], mass=1)), ValueError, "unknown keys \\['mass'\\]", None),
        (dict(d, mu=NAN), dampedra.NonFiniteError, "state\\['mu'\\]", "mu"),
        (dict(d, mu=-1.0), dampedra.OutOfRangeError, "state\\['mu'\\]", "mu"),
        (dict(d, mu=10**400), ValueError, "state\\['mu'\\]", None),
        (dict(d, mu="1"), ValueError, "state\\['mu'\\] must be a real number", None),
        (dict(d, attacker=dict(d["attacker"], position=5)), dampedra.ShapeError, "state\\['attacker'\\]", "attacker"),
        (dict(d, attacker=dict(d["attacker"], max_accel=10**400)), ValueError, "state\\['attacker'\\]", None),
        (dict(d, target=[1, 2, 3]), dampedra.ShapeError, "state\\['target'\\]", "target"),
        (dict(d, attacker=dict(d["attacker"], max_accel=3.0)), dampedra.ThrustOrderError, "max_accel",
         "attacker.max_accel"),
    ]
    for state, cls, match, argument in cases:
        with pytest.raises(cls, match=match) as e:
            dampedra.Game.from_dict(state)
        assert isinstance(e.value, ValueError)
        if argument is not None:
            assert e.value.argument == argument, (state, e.value.argument)
    assert dampedra.Game.from_dict(json.dumps(d)) == dampedra.Game.paper_case(1)
    g = dampedra.Game.from_dict(dict({k: v for k, v in d.items() if k != "mu"}, damping=0.5))
    assert g.damping == 0.5


def test_team_games_and_batches_name_the_bad_entry():
    for bad, match in (({"attackers": [{}], "defenders": [], "mu": 1}, r"attackers\[0\] must be an object"),
                       ({"attackers": "ab", "defenders": [], "mu": 1}, "'attackers' must be a list"),
                       ({"attackers": [], "mu": 1}, "'defenders'")):
        with pytest.raises(ValueError, match=match):
            dampedra.TeamGame.from_dict(bad)
    with pytest.raises(dampedra.OutOfRangeError) as e:
        dampedra.solve_batch(np.zeros((1, 8)), 1.0, 2.0, 1.0)  # both players at one point
    assert e.value.argument == "states" and "row 0" in str(e.value)
