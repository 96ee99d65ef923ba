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

mod reach;
mod regions;
mod sim;
mod solve;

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
            // the binding's callables keep their own exception and raise that instead
            CoreError::External => PyRuntimeError::new_err(msg),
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

#[pymodule]
#[pyo3(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(check_player_py, m)?)?;
    m.add_function(wrap_pyfunction!(check_game_py, m)?)?;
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
    // the names of the codes in the uint8 arrays, indexed by code (see `crate::codes`)
    m.add("REGION_LABEL_NAMES", Label::NAMES.to_vec())?;
    m.add("WINNER_NAMES", Winner::NAMES.to_vec())?;
    m.add("SOLUTION_STRATEGY_NAMES", Strategy::NAMES.to_vec())?;
    m.add("CAVEAT_NAMES", Caveat::NAMES.to_vec())?;
    m.add("RESIDUAL_NAMES", Residual::NAMES.to_vec())?;
    m.add("RESIDUAL_STEP", RESIDUAL_STEP)?;
    reach::register(m)?;
    regions::register(m)?;
    solve::register(m)?;
    sim::register(m)?;
    Ok(())
}
