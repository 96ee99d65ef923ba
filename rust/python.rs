// Tuples of NumPy arrays are the natural return types of this binding.
#![allow(clippy::type_complexity)]

//! The Python binding (`dampedra._core`): converts arrays and errors, releases the GIL
//! around every heavy call, and holds no numerical logic of its own.
//!
//! Arrays arrive C-contiguous float64 (the Python layer normalises them once); players
//! arrive as `(position, velocity, max_accel)`.

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use std::sync::{Condvar, Mutex};
use std::time::Duration;

use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::error::{check_range, CoreError, ErrorKind, Stop, MAX_MAGNITUDE, MIN_ACCEL};
use crate::kinematics::{check_damping, phi, Player, Vec2};
#[cfg(feature = "bench")]
use crate::reach::f_many;
use crate::reach::{reaching_times_many, Reach};
use crate::regions::Label;
use crate::regions::{classify_many, classify_rows, with_threads, Classifier, Grid};
use crate::residual::{isaacs_residual_many, Residual, RESIDUAL_STEP};
use crate::solve::{
    jump_curve_domain, solve_many, solve_pairs, Alternative, Caveat, Solution, Solver, Strategy,
    Winner,
};
use crate::tangency::{GameState, Tangency};

mod sim;

pyo3::create_exception!(
    dampedra,
    InvalidArgumentError,
    PyValueError,
    "An argument the core does not accept; ``argument`` names it (base of the kinds below)."
);
pyo3::create_exception!(
    dampedra,
    NonFiniteError,
    InvalidArgumentError,
    "An argument that is NaN or infinite."
);
pyo3::create_exception!(
    dampedra,
    MagnitudeError,
    InvalidArgumentError,
    "An argument beyond 1e150 (or a thrust bound below 1e-150) in magnitude: rescale the units."
);
pyo3::create_exception!(
    dampedra,
    OutOfRangeError,
    InvalidArgumentError,
    "An argument outside its accepted range (a sign, a bound, a choice among names)."
);
pyo3::create_exception!(
    dampedra,
    ThrustOrderError,
    InvalidArgumentError,
    "The attacker is not the slower player (u_A < u_D is required)."
);
pyo3::create_exception!(
    dampedra,
    ShapeError,
    InvalidArgumentError,
    "An array, extent or grid of the wrong shape or size."
);

impl From<CoreError> for PyErr {
    fn from(e: CoreError) -> PyErr {
        let msg = e.to_string();
        match e {
            CoreError::Interrupted => PyKeyboardInterrupt::new_err(msg),
            CoreError::Invalid { kind, name, .. } => {
                let err = match kind {
                    ErrorKind::NotFinite => NonFiniteError::new_err(msg),
                    ErrorKind::Magnitude => MagnitudeError::new_err(msg),
                    ErrorKind::OutOfRange => OutOfRangeError::new_err(msg),
                    ErrorKind::ThrustOrder => ThrustOrderError::new_err(msg),
                    ErrorKind::Shape => ShapeError::new_err(msg),
                };
                Python::attach(|py| {
                    // best effort: the message names the argument anyway
                    let _ = err.value(py).setattr("argument", name);
                });
                err
            }
        }
    }
}

fn shape_error(name: &str, expected: &str, got: impl std::fmt::Display) -> PyErr {
    CoreError::invalid(ErrorKind::Shape, name, expected, got).into()
}

/// How often a waiting call looks at Python's signal handlers (Ctrl-C).
const SIGNAL_POLL: Duration = Duration::from_millis(20);
/// Below this many units of work (points, states) a call runs on the calling thread: it
/// ends sooner than a Ctrl-C could be noticed, and a helper thread would cost more.
const INLINE_WORK: usize = 2048;
/// Work units of one solved state (a solve costs about a hundred point evaluations).
const SOLVE_UNITS: usize = 64;

/// Runs `work` with the GIL released and Ctrl-C honoured: on a helper thread while the
/// calling thread checks Python's signal handlers every [`SIGNAL_POLL`]; when a handler
/// raises (KeyboardInterrupt), the stop flag is set, the work returns at its next block
/// and the handler's exception is raised. Small work (`units < INLINE_WORK`) runs inline.
fn interruptible<T: Send>(
    py: Python<'_>,
    units: usize,
    work: impl FnOnce(&Stop) -> Result<T, CoreError> + Send,
) -> PyResult<T> {
    let stop = Stop::default();
    if units < INLINE_WORK {
        return py.detach(|| work(&stop)).map_err(PyErr::from);
    }
    let done = (Mutex::new(false), Condvar::new());
    std::thread::scope(|s| {
        let handle = s.spawn(|| {
            let r = work(&stop);
            *done.0.lock().unwrap_or_else(|e| e.into_inner()) = true;
            done.1.notify_all();
            r
        });
        let mut raised = None;
        loop {
            let finished = py.detach(|| {
                let guard = done.0.lock().unwrap_or_else(|e| e.into_inner());
                let (guard, _) = done
                    .1
                    .wait_timeout_while(guard, SIGNAL_POLL, |d| !*d)
                    .unwrap_or_else(|e| e.into_inner());
                *guard
            });
            if finished || handle.is_finished() {
                break;
            }
            if let Err(e) = py.check_signals() {
                stop.request();
                raised = Some(e);
                break;
            }
        }
        let result = py.detach(|| handle.join());
        match (raised, result) {
            (Some(e), _) => Err(e),
            (None, Ok(r)) => r.map_err(PyErr::from),
            (None, Err(_)) => Err(PyRuntimeError::new_err(
                "internal error in the core (panic)",
            )),
        }
    })
}

type PlayerArg = ([f64; 2], [f64; 2], f64);

fn to_player(name: &str, p: PlayerArg) -> Result<Player, CoreError> {
    Player::try_new(p.0, p.1, p.2).map_err(|e| e.within(name))
}

fn reach(p: PlayerArg, mu: f64) -> Result<Reach, CoreError> {
    let mu = check_damping(mu)?;
    Ok(Reach::new(to_player("player", p)?, mu))
}

fn contiguous<'a, T: numpy::Element, D: numpy::ndarray::Dimension>(
    name: &str,
    a: &'a numpy::PyReadonlyArray<'_, T, D>,
) -> PyResult<&'a [T]> {
    a.as_slice()
        .map_err(|_| shape_error(name, "a C-contiguous array", "a strided view"))
}

fn points_slice<'a>(points: &'a PyReadonlyArray2<'_, f64>) -> PyResult<&'a [f64]> {
    if points.shape()[1] != 2 {
        return Err(shape_error(
            "points",
            "of shape (n, 2)",
            format!("{:?}", points.shape()),
        ));
    }
    let s = contiguous("points", points)?;
    check_range("points", s)?;
    Ok(s)
}

fn game(attacker: PlayerArg, defender: PlayerArg, mu: f64) -> Result<GameState, CoreError> {
    GameState::try_new(
        Player::new(attacker.0, attacker.1, attacker.2),
        Player::new(defender.0, defender.1, defender.2),
        mu,
    )
}

/// Checks one player (`Player::try_new`): raises the core's error naming the field.
#[pyfunction(name = "check_player")]
fn check_player_py(player: PlayerArg) -> PyResult<()> {
    Player::try_new(player.0, player.1, player.2)?;
    Ok(())
}

/// Checks a game state (`GameState::try_new`) and its target.
#[pyfunction(name = "check_game")]
fn check_game_py(
    attacker: PlayerArg,
    defender: PlayerArg,
    damping: f64,
    target: [f64; 2],
) -> PyResult<()> {
    game(attacker, defender, damping)?;
    check_range("target", &target)?;
    Ok(())
}

/// `(exp(-mu t), phi1(t), phi2(t))` for an array of times.
#[pyfunction(name = "kinematics")]
fn kinematics_py<'py>(
    py: Python<'py>,
    t: PyReadonlyArray1<'py, f64>,
    damping: f64,
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
)> {
    let mu = check_damping(damping)?;
    let t = contiguous("t", &t)?;
    let n = t.len();
    let (mut e, mut p1, mut p2) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    for &ti in t {
        let p = phi(mu, ti);
        e.push(p.decay);
        p1.push(p.phi1);
        p2.push(p.phi2);
    }
    Ok((e.into_pyarray(py), p1.into_pyarray(py), p2.into_pyarray(py)))
}

/// Reaching times of `points (n, 2)`: `(times (n, 3) NaN-padded, counts (n,) uint8)`.
#[pyfunction(name = "reaching_times")]
fn reaching_times_py<'py>(
    py: Python<'py>,
    player: PlayerArg,
    damping: f64,
    points: PyReadonlyArray2<'py, f64>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<u8>>)> {
    let r = reach(player, damping)?;
    let pts = points_slice(&points)?;
    let n = pts.len() / 2;
    let (times, counts) = interruptible(py, n, |stop| {
        let mut times = vec![0.0; 3 * n];
        let mut counts = vec![0u8; n];
        reaching_times_many(&r, pts, &mut times, &mut counts, stop)?;
        Ok((times, counts))
    })?;
    let times = Array2::from_shape_vec((n, 3), times).expect("shape");
    Ok((times.into_pyarray(py), counts.into_pyarray(py)))
}

/// `F(t_i)` at each point (one evaluation per point: the cost floor of root isolation,
/// for `benches/bench_reaching_times.py` only; built with the `bench` feature). `t` has
/// one time per point.
#[cfg(feature = "bench")]
#[pyfunction(name = "f_values")]
fn f_values_py<'py>(
    py: Python<'py>,
    player: PlayerArg,
    damping: f64,
    points: PyReadonlyArray2<'py, f64>,
    t: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let r = reach(player, damping)?;
    let pts = points_slice(&points)?;
    let n = pts.len() / 2;
    let ts = contiguous("t", &t)?;
    if ts.len() != n {
        return Err(shape_error(
            "t",
            &format!("one time per point ({n})"),
            ts.len(),
        ));
    }
    let out = interruptible(py, n, |stop| {
        let mut out = vec![0.0; n];
        f_many(&r, pts, ts, &mut out, stop)?;
        Ok(out)
    })?;
    Ok(out.into_pyarray(py))
}

/// Gradients of the reaching times (eq. dtdx), shape (n, 3, 2), NaN-padded.
#[pyfunction(name = "reaching_time_gradient")]
fn reaching_time_gradient_py<'py>(
    py: Python<'py>,
    player: PlayerArg,
    damping: f64,
    points: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let r = reach(player, damping)?;
    let pts = points_slice(&points)?;
    let n = pts.len() / 2;
    let out = interruptible(py, n, |stop| {
        let mut times = vec![0.0; 3 * n];
        let mut counts = vec![0u8; n];
        reaching_times_many(&r, pts, &mut times, &mut counts, stop)?;
        let mut out = vec![f64::NAN; 6 * n];
        for i in 0..n {
            let x = Vec2::new(pts[2 * i], pts[2 * i + 1]);
            for j in 0..counts[i] as usize {
                let g = r.gradient(&x, times[3 * i + j]);
                out[6 * i + 2 * j] = g.x;
                out[6 * i + 2 * j + 1] = g.y;
            }
        }
        Ok(out)
    })?;
    Ok(Array3::from_shape_vec((n, 3, 2), out)
        .expect("shape")
        .into_pyarray(py))
}

#[pyfunction(name = "barrier_time")]
fn barrier_time_py(player: PlayerArg, damping: f64) -> PyResult<f64> {
    Ok(reach(player, damping)?.barrier_time())
}

#[pyfunction(name = "cusp_time")]
fn cusp_time_py(player: PlayerArg, damping: f64) -> PyResult<f64> {
    Ok(reach(player, damping)?.cusp_time())
}

type Boundary<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
);

fn stack(branches: &[Vec<Vec2>; 2]) -> Array3<f64> {
    let n = branches[0].len();
    Array3::from_shape_fn((2, n, 2), |(b, i, c)| branches[b][i][c])
}

/// MRR boundary: `(times_i, b_i (2, n, 2), times_ii, b_ii (2, n, 2), cusps (2, 2), barrier (2,))`.
#[pyfunction(name = "mrr_boundary")]
fn mrr_boundary_py(
    py: Python<'_>,
    player: PlayerArg,
    damping: f64,
    n: usize,
) -> PyResult<Boundary<'_>> {
    let r = reach(player, damping)?;
    if n < 2 {
        return Err(shape_error("n", "at least 2", n));
    }
    let b = py.detach(|| r.mrr_boundary(n));
    let cusps = Array2::from_shape_fn((2, 2), |(i, c)| b.cusps[i][c]);
    Ok((
        b.times_i.into_pyarray(py),
        stack(&b.b_i).into_pyarray(py),
        b.times_ii.into_pyarray(py),
        stack(&b.b_ii).into_pyarray(py),
        cusps.into_pyarray(py),
        Array1::from_vec(vec![b.barrier.x, b.barrier.y]).into_pyarray(py),
    ))
}

/// States along the Normal strategy (or any constant heading and thrust).
#[pyfunction(name = "normal_trajectory")]
fn normal_trajectory_py<'py>(
    py: Python<'py>,
    player: PlayerArg,
    damping: f64,
    heading: f64,
    times: PyReadonlyArray1<'py, f64>,
    accel: f64,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>)> {
    let r = reach(player, damping)?;
    let ts = contiguous("times", &times)?;
    let n = ts.len();
    let mut pos = Array2::zeros((n, 2));
    let mut vel = Array2::zeros((n, 2));
    for (i, &t) in ts.iter().enumerate() {
        let (x, v) = r.player.normal_state(r.mu, heading, accel, t);
        pos[[i, 0]] = x.x;
        pos[[i, 1]] = x.y;
        vel[[i, 0]] = v.x;
        vel[[i, 1]] = v.y;
    }
    Ok((pos.into_pyarray(py), vel.into_pyarray(py)))
}

/// Isochrones at many times: `(centers (n, 2), radii (n,))`.
#[pyfunction(name = "isochrone")]
fn isochrone_py<'py>(
    py: Python<'py>,
    player: PlayerArg,
    damping: f64,
    times: PyReadonlyArray1<'py, f64>,
) -> PyResult<(Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>)> {
    let r = reach(player, damping)?;
    let ts = contiguous("times", &times)?;
    let mut c = Array2::zeros((ts.len(), 2));
    let mut rad = Array1::zeros(ts.len());
    for (i, &t) in ts.iter().enumerate() {
        let (ci, ri) = r.player.isochrone(r.mu, t);
        c[[i, 0]] = ci.x;
        c[[i, 1]] = ci.y;
        rad[i] = ri;
    }
    Ok((c.into_pyarray(py), rad.into_pyarray(py)))
}

/// All tangency times (ascending; a double root twice).
#[pyfunction(name = "tangency_times")]
fn tangency_times_py<'py>(
    py: Python<'py>,
    attacker: PlayerArg,
    defender: PlayerArg,
    damping: f64,
    kind: &str,
    attacker_accel: f64,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let g = game(attacker, defender, damping)?;
    let kind: Tangency = kind.parse()?;
    let attacker_accel = g.check_attacker_accel(attacker_accel)?;
    Ok(g.tangency_times(kind, attacker_accel)
        .as_slice()
        .to_vec()
        .into_pyarray(py))
}

type Masks<'py> = (
    Bound<'py, PyArray1<u8>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<bool>>,
);

/// Region labels and MRR masks of `points (n, 2)`: `(labels u8, in_mrr_attacker,
/// in_mrr_defender)`, each (n,). `threads = 0` uses all cores.
#[pyfunction(name = "classify_points")]
fn classify_points_py<'py>(
    py: Python<'py>,
    attacker: PlayerArg,
    defender: PlayerArg,
    damping: f64,
    points: PyReadonlyArray2<'py, f64>,
    threads: usize,
) -> PyResult<Masks<'py>> {
    let cl = Classifier::new(game(attacker, defender, damping)?);
    let pts = points_slice(&points)?;
    let n = pts.len() / 2;
    let (l, a, d) = interruptible(py, n, |stop| {
        let (mut l, mut a, mut d) = (vec![0u8; n], vec![false; n], vec![false; n]);
        with_threads(threads, || {
            classify_many(&cl, pts, &mut l, &mut a, &mut d, stop)
        })?;
        Ok((l, a, d))
    })?;
    Ok((l.into_pyarray(py), a.into_pyarray(py), d.into_pyarray(py)))
}

/// Rows `row0 .. row1` of the region map on the cell centres of an `nx` x `ny` grid over
/// `extent = (xmin, xmax, ymin, ymax)`, row 0 at ymin: flat arrays of `(row1 - row0) nx`.
#[pyfunction(name = "classify_grid")]
#[allow(clippy::too_many_arguments)]
fn classify_grid_py<'py>(
    py: Python<'py>,
    attacker: PlayerArg,
    defender: PlayerArg,
    damping: f64,
    extent: [f64; 4],
    nx: usize,
    ny: usize,
    row0: usize,
    row1: usize,
    threads: usize,
) -> PyResult<Masks<'py>> {
    let cl = Classifier::new(game(attacker, defender, damping)?);
    let grid = Grid::try_new(extent, nx, ny)?;
    grid.check_rows(row0, row1)?;
    let n = (row1 - row0) * nx;
    let (l, a, d) = interruptible(py, n, |stop| {
        let (mut l, mut a, mut d) = (vec![0u8; n], vec![false; n], vec![false; n]);
        with_threads(threads, || {
            classify_rows(&cl, &grid, row0, &mut l, &mut a, &mut d, stop)
        })?;
        Ok((l, a, d))
    })?;
    Ok((l.into_pyarray(py), a.into_pyarray(py), d.into_pyarray(py)))
}

/// Intersection points of the two isochrones at `times`: (n, 2, 2), branch on axis 1,
/// NaN where the circles do not meet.
#[pyfunction(name = "l_points")]
fn l_points_py<'py>(
    py: Python<'py>,
    attacker: PlayerArg,
    defender: PlayerArg,
    damping: f64,
    times: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyArray3<f64>>> {
    let cl = Classifier::new(game(attacker, defender, damping)?);
    let ts = contiguous("times", &times)?;
    check_range("times", ts)?;
    let mut out = Array3::<f64>::zeros((ts.len(), 2, 2));
    for (i, &t) in ts.iter().enumerate() {
        for (k, p) in cl.l_points(t).iter().enumerate() {
            out[[i, k, 0]] = p.x;
            out[[i, k, 1]] = p.y;
        }
    }
    Ok(out.into_pyarray(py))
}

/// Curve (d) of the closure of R_III (docs/theory: Dominance regions), where `T*(u_hat)`
/// jumps, at `n` times spread over the domain of `solve::jump_curve_domain` (the one the
/// solver traces): `(g_m, times (n,), points (n, 2, 2))`, NaN where the circles do not
/// meet, or None where the curve cannot bound R_III.
#[pyfunction(name = "jump_curve")]
fn jump_curve_py<'py>(
    py: Python<'py>,
    attacker: PlayerArg,
    defender: PlayerArg,
    damping: f64,
    n: usize,
) -> PyResult<JumpOut<'py>> {
    let g = game(attacker, defender, damping)?;
    if n < 2 {
        return Err(CoreError::invalid(ErrorKind::OutOfRange, "n", ">= 2", n).into());
    }
    let cl = Classifier::new(g);
    let Some((gm, t0, t1)) = jump_curve_domain(&cl, &g.full_profile()) else {
        return Ok(None);
    };
    let times: Vec<f64> = (0..n)
        .map(|i| t0 + (t1 - t0) * i as f64 / (n - 1) as f64)
        .collect();
    let mut out = Array3::<f64>::zeros((n, 2, 2));
    for (i, &t) in times.iter().enumerate() {
        for (k, p) in cl.l_points_with(t, gm).iter().enumerate() {
            out[[i, k, 0]] = p.x;
            out[[i, k, 1]] = p.y;
        }
    }
    Ok(Some((
        gm,
        Array1::from(times).into_pyarray(py),
        out.into_pyarray(py),
    )))
}

type JumpOut<'py> = Option<(f64, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray3<f64>>)>;

/// One solved game state, as the core computed it (`dampedra.Solution` is built from it):
/// typed read-only fields, the winner and strategy by name, the caveats as names in their
/// fixed order.
#[pyclass(frozen, name = "SolutionRecord", module = "dampedra._core")]
struct SolutionRecord {
    s: Solution,
    alternatives: Vec<Alternative>,
}

/// Another terminal point tied with the reported one (see `SolutionRecord.alternatives`).
#[pyclass(frozen, name = "AlternativeRecord", module = "dampedra._core")]
struct AlternativeRecord {
    a: Alternative,
}

fn pair(v: &Vec2) -> (f64, f64) {
    (v.x, v.y)
}

#[pymethods]
impl SolutionRecord {
    /// `WINNER_NAMES[code]`: "attacker" or "defender".
    #[getter]
    fn winner(&self) -> &'static str {
        self.s.winner.name()
    }
    /// `SOLUTION_STRATEGY_NAMES[code]`: "target", "ADR" or "MRR".
    #[getter]
    fn strategy(&self) -> &'static str {
        self.s.strategy.name()
    }
    #[getter]
    fn terminal_point(&self) -> (f64, f64) {
        pair(&self.s.terminal_point)
    }
    #[getter]
    fn value(&self) -> f64 {
        self.s.value
    }
    #[getter]
    fn terminal_time(&self) -> f64 {
        self.s.terminal_time
    }
    #[getter]
    fn attacker_heading(&self) -> (f64, f64) {
        pair(&self.s.attacker_heading)
    }
    #[getter]
    fn defender_heading(&self) -> (f64, f64) {
        pair(&self.s.defender_heading)
    }
    #[getter]
    fn attacker_thrust(&self) -> f64 {
        self.s.attacker_accel
    }
    #[getter]
    fn defender_thrust(&self) -> f64 {
        self.s.defender_accel
    }
    #[getter]
    fn index_pair(&self) -> (u8, u8) {
        self.s.index_pair
    }
    #[getter]
    fn in_r_ii(&self) -> bool {
        self.s.in_r_ii
    }
    #[getter]
    fn hamiltonian(&self) -> f64 {
        self.s.hamiltonian
    }
    /// The caveats' names, in the order of `CAVEAT_NAMES` (empty when certified).
    #[getter]
    fn caveats(&self) -> Vec<&'static str> {
        self.s.caveats.iter().map(Caveat::name).collect()
    }
    /// The caveats as a bit mask (bit `i`: `CAVEAT_NAMES[i]`), as in `solve_batch`.
    #[getter]
    fn caveat_mask(&self) -> u8 {
        self.s.caveats.bits()
    }
    #[getter]
    fn safe(&self) -> bool {
        self.s.safe
    }
    #[getter]
    fn alternatives(&self) -> Vec<AlternativeRecord> {
        self.alternatives
            .iter()
            .map(|&a| AlternativeRecord { a })
            .collect()
    }
    fn __repr__(&self) -> String {
        format!(
            "SolutionRecord(winner='{}', strategy='{}', value={}, terminal_time={})",
            self.winner(),
            self.strategy(),
            self.s.value,
            self.s.terminal_time
        )
    }
}

#[pymethods]
impl AlternativeRecord {
    #[getter]
    fn terminal_point(&self) -> (f64, f64) {
        pair(&self.a.terminal_point)
    }
    #[getter]
    fn value(&self) -> f64 {
        self.a.value
    }
    #[getter]
    fn terminal_time(&self) -> f64 {
        self.a.terminal_time
    }
    #[getter]
    fn index_pair(&self) -> (u8, u8) {
        self.a.index_pair
    }
    #[getter]
    fn strategy(&self) -> &'static str {
        self.a.strategy.name()
    }
    fn __repr__(&self) -> String {
        format!(
            "AlternativeRecord(strategy='{}', value={}, terminal_time={})",
            self.strategy(),
            self.a.value,
            self.a.terminal_time
        )
    }
}

/// Solves one game state (docs/theory: Feasible terminal points): a `SolutionRecord`.
#[pyfunction(name = "solve")]
fn solve_py(
    py: Python<'_>,
    attacker: PlayerArg,
    defender: PlayerArg,
    damping: f64,
    target: [f64; 2],
    include_r_iii: bool,
    safe: bool,
) -> PyResult<SolutionRecord> {
    let g = game(attacker, defender, damping)?;
    check_range("target", &target)?;
    let t = Vec2::new(target[0], target[1]);
    let (s, alternatives) = py.detach(|| {
        if safe {
            Solver::new_safe(g, t, include_r_iii)
        } else {
            Solver::new(g, t, include_r_iii)
        }
        .solve_with_alternatives()
    });
    Ok(SolutionRecord { s, alternatives })
}

/// The feasible runs of every traced curve (docs/theory: Events along the curves):
/// `(runs, complete)`, each run `(curve, t0, t1, kind)` with curve one of "L0", "L1",
/// "B_II+", "B_II-", "jump0", "jump1" and kind "ADR" or "MRR"; `complete` says whether
/// every event search resolved its zones.
#[pyfunction(name = "feasible_runs")]
fn feasible_runs_py(
    py: Python<'_>,
    attacker: PlayerArg,
    defender: PlayerArg,
    damping: f64,
    target: [f64; 2],
    include_r_iii: bool,
) -> PyResult<FeasibleRuns> {
    let g = game(attacker, defender, damping)?;
    check_range("target", &target)?;
    let t = Vec2::new(target[0], target[1]);
    let (runs, complete) = py.detach(|| Solver::new(g, t, include_r_iii).feasible_runs());
    let runs = runs
        .into_iter()
        .map(|(c, a, b, k)| (c.name(), a, b, k.name()))
        .collect();
    Ok((runs, complete))
}

type FeasibleRuns = (Vec<(&'static str, f64, f64, &'static str)>, bool);

type Batch<'py> = (
    Bound<'py, PyArray1<u8>>,
    Bound<'py, PyArray1<u8>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<u8>>,
);

/// Solves many states `(n, 8)`: `(outcome u8, strategy u8, value, terminal_point (n, 2),
/// terminal_time, caveats u8)`, each row exactly as `solve`; the codes are those of
/// `WINNER_NAMES` and `SOLUTION_STRATEGY_NAMES`, the caveats bit masks of `CAVEAT_NAMES`.
#[pyfunction(name = "solve_batch")]
#[allow(clippy::too_many_arguments)]
fn solve_batch_py<'py>(
    py: Python<'py>,
    states: PyReadonlyArray2<'py, f64>,
    attacker_accel: f64,
    defender_accel: f64,
    damping: f64,
    target: [f64; 2],
    include_r_iii: bool,
    threads: usize,
) -> PyResult<Batch<'py>> {
    let s = batch_rows(&states, attacker_accel, defender_accel, damping, &target)?;
    let n = s.len() / 8;
    // a state costs far more than a point: a few dozen already deserve the signal watch
    let sols = interruptible(py, n * SOLVE_UNITS, |stop| {
        let mut out = vec![Solution::default(); n];
        let t = Vec2::new(target[0], target[1]);
        with_threads(threads, || {
            solve_many(
                s,
                attacker_accel,
                defender_accel,
                damping,
                t,
                include_r_iii,
                &mut out,
                stop,
            )
        })?;
        Ok(out)
    })?;
    Ok(batch_arrays(py, &sols))
}

/// The rows of a batch of states `(n, 8)`, with the game constants and the target checked
/// before any work (the thrusts and damping through the single-state constructor).
fn batch_rows<'a>(
    states: &'a PyReadonlyArray2<'_, f64>,
    attacker_accel: f64,
    defender_accel: f64,
    damping: f64,
    target: &[f64; 2],
) -> PyResult<&'a [f64]> {
    if states.shape()[1] != 8 {
        return Err(shape_error(
            "states",
            "of shape (n, 8)",
            format!("{:?}", states.shape()),
        ));
    }
    let s = contiguous("states", states)?;
    check_range("states", s)?;
    check_range("target", target)?;
    game(
        ([0.0, 0.0], [0.0, 0.0], attacker_accel),
        ([0.0, 0.0], [0.0, 0.0], defender_accel),
        damping,
    )?;
    Ok(s)
}

type Residuals<'py> = (
    Bound<'py, PyArray1<u8>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
);

/// The Isaacs residual of V at many states `(n, 8)` (docs/theory: The Isaacs residual):
/// `(verdict u8, residual, bound, gradient (n, 8))`, verdicts by `RESIDUAL_NAMES`; the
/// residual, bound and gradient are NaN where the verdict is "jump" or "attacker_wins".
#[pyfunction(name = "isaacs_residual")]
#[allow(clippy::too_many_arguments)]
fn isaacs_residual_py<'py>(
    py: Python<'py>,
    states: PyReadonlyArray2<'py, f64>,
    attacker_accel: f64,
    defender_accel: f64,
    damping: f64,
    target: [f64; 2],
    include_r_iii: bool,
    step: f64,
    threads: usize,
) -> PyResult<Residuals<'py>> {
    let s = batch_rows(&states, attacker_accel, defender_accel, damping, &target)?;
    if !(step > 0.0 && step <= 0.1) {
        return Err(CoreError::invalid(ErrorKind::OutOfRange, "step", "in (0, 0.1]", step).into());
    }
    let n = s.len() / 8;
    // 33 solves a state
    let res = interruptible(py, n * 33 * SOLVE_UNITS, |stop| {
        let mut out = vec![Residual::AttackerWins; n];
        let t = Vec2::new(target[0], target[1]);
        with_threads(threads, || {
            isaacs_residual_many(
                s,
                attacker_accel,
                defender_accel,
                damping,
                t,
                include_r_iii,
                step,
                &mut out,
                stop,
            )
        })?;
        Ok(out)
    })?;
    let verdict: Vec<u8> = res.iter().map(|r| r.code()).collect();
    let mut h = vec![f64::NAN; n];
    let mut bound = vec![f64::NAN; n];
    let mut grad = Array2::<f64>::from_elem((n, 8), f64::NAN);
    for (i, r) in res.iter().enumerate() {
        if let Residual::Value {
            h: hv,
            bound: b,
            gradient,
        } = r
        {
            h[i] = *hv;
            bound[i] = *b;
            for k in 0..8 {
                grad[[i, k]] = gradient[k];
            }
        }
    }
    Ok((
        verdict.into_pyarray(py),
        h.into_pyarray(py),
        bound.into_pyarray(py),
        grad.into_pyarray(py),
    ))
}

/// The batch arrays of many solutions (see `solve_batch`).
fn batch_arrays<'py>(py: Python<'py>, sols: &[Solution]) -> Batch<'py> {
    let n = sols.len();
    let outcome: Vec<u8> = sols.iter().map(|x| x.winner.code()).collect();
    let strategy: Vec<u8> = sols.iter().map(|x| x.strategy.code()).collect();
    let value: Vec<f64> = sols.iter().map(|x| x.value).collect();
    let time: Vec<f64> = sols.iter().map(|x| x.terminal_time).collect();
    let caveats: Vec<u8> = sols.iter().map(|x| x.caveats.bits()).collect();
    let mut tp = Array2::<f64>::zeros((n, 2));
    for (i, x) in sols.iter().enumerate() {
        tp[[i, 0]] = x.terminal_point.x;
        tp[[i, 1]] = x.terminal_point.y;
    }
    (
        outcome.into_pyarray(py),
        strategy.into_pyarray(py),
        value.into_pyarray(py),
        tp.into_pyarray(py),
        time.into_pyarray(py),
        caveats.into_pyarray(py),
    )
}

/// Solves every pair of a team game: attackers `(N, 5)` and defenders `(M, 5)` rows of
/// `(x, y, vx, vy, max_accel)`; the arrays of `solve_batch` for the `N * M` pairs, row
/// `i * M + j` for attacker i against defender j. Every pair is validated before any work.
#[pyfunction(name = "solve_pairs")]
fn solve_pairs_py<'py>(
    py: Python<'py>,
    attackers: PyReadonlyArray2<'py, f64>,
    defenders: PyReadonlyArray2<'py, f64>,
    damping: f64,
    target: [f64; 2],
    include_r_iii: bool,
    threads: usize,
) -> PyResult<Batch<'py>> {
    for (name, arr) in [("attackers", &attackers), ("defenders", &defenders)] {
        if arr.shape()[1] != 5 {
            return Err(shape_error(
                name,
                "of shape (n, 5) = (x, y, vx, vy, max_accel) per row",
                format!("{:?}", arr.shape()),
            ));
        }
    }
    let a = contiguous("attackers", &attackers)?;
    let d = contiguous("defenders", &defenders)?;
    check_range("target", &target)?;
    let row = |r: &[f64]| -> PlayerArg { ([r[0], r[1]], [r[2], r[3]], r[4]) };
    for (i, ra) in a.chunks(5).enumerate() {
        for (j, rd) in d.chunks(5).enumerate() {
            game(row(ra), row(rd), damping)
                .map_err(|e| e.within(&format!("pair (attacker {i}, defender {j})")))?;
        }
    }
    let n = (a.len() / 5) * (d.len() / 5);
    let sols = interruptible(py, n * SOLVE_UNITS, |stop| {
        let mut out = vec![Solution::default(); n];
        let t = Vec2::new(target[0], target[1]);
        with_threads(threads, || {
            solve_pairs(a, d, damping, t, include_r_iii, &mut out, stop)
        })?;
        Ok(out)
    })?;
    Ok(batch_arrays(py, &sols))
}

#[pymodule]
#[pyo3(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(check_player_py, m)?)?;
    m.add_function(wrap_pyfunction!(check_game_py, m)?)?;
    m.add_function(wrap_pyfunction!(kinematics_py, m)?)?;
    m.add_function(wrap_pyfunction!(reaching_times_py, m)?)?;
    #[cfg(feature = "bench")]
    m.add_function(wrap_pyfunction!(f_values_py, m)?)?;
    m.add_function(wrap_pyfunction!(reaching_time_gradient_py, m)?)?;
    m.add_function(wrap_pyfunction!(barrier_time_py, m)?)?;
    m.add_function(wrap_pyfunction!(cusp_time_py, m)?)?;
    m.add_function(wrap_pyfunction!(mrr_boundary_py, m)?)?;
    m.add_function(wrap_pyfunction!(normal_trajectory_py, m)?)?;
    m.add_function(wrap_pyfunction!(isochrone_py, m)?)?;
    m.add_function(wrap_pyfunction!(tangency_times_py, m)?)?;
    m.add_function(wrap_pyfunction!(classify_points_py, m)?)?;
    m.add_function(wrap_pyfunction!(classify_grid_py, m)?)?;
    m.add_function(wrap_pyfunction!(l_points_py, m)?)?;
    m.add_function(wrap_pyfunction!(jump_curve_py, m)?)?;
    m.add_function(wrap_pyfunction!(solve_py, m)?)?;
    m.add_function(wrap_pyfunction!(feasible_runs_py, m)?)?;
    m.add_function(wrap_pyfunction!(solve_batch_py, m)?)?;
    m.add_function(wrap_pyfunction!(isaacs_residual_py, m)?)?;
    m.add_function(wrap_pyfunction!(solve_pairs_py, m)?)?;
    let py = m.py();
    m.add(
        "InvalidArgumentError",
        py.get_type::<InvalidArgumentError>(),
    )?;
    m.add("NonFiniteError", py.get_type::<NonFiniteError>())?;
    m.add("MagnitudeError", py.get_type::<MagnitudeError>())?;
    m.add("OutOfRangeError", py.get_type::<OutOfRangeError>())?;
    m.add("ThrustOrderError", py.get_type::<ThrustOrderError>())?;
    m.add("ShapeError", py.get_type::<ShapeError>())?;
    m.add("MAX_MAGNITUDE", MAX_MAGNITUDE)?;
    m.add("MIN_ACCEL", MIN_ACCEL)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<SolutionRecord>()?;
    m.add_class::<AlternativeRecord>()?;
    // the names of the codes in the uint8 arrays, indexed by code (see `crate::codes`)
    m.add("REGION_LABEL_NAMES", Label::NAMES.to_vec())?;
    m.add("WINNER_NAMES", Winner::NAMES.to_vec())?;
    m.add("SOLUTION_STRATEGY_NAMES", Strategy::NAMES.to_vec())?;
    m.add("CAVEAT_NAMES", Caveat::NAMES.to_vec())?;
    m.add("RESIDUAL_NAMES", Residual::NAMES.to_vec())?;
    m.add("RESIDUAL_STEP", RESIDUAL_STEP)?;
    sim::register(m)?;
    Ok(())
}
