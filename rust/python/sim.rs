//! Binding of the closed-loop simulation ([`crate::sim`]): the step with its event search,
//! the named strategies' controls, whole simulations and batches of open-loop plans.

use numpy::ndarray::{Array1, Array2};
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use rayon::prelude::*;
use std::sync::Mutex;

use super::{batch_rows, contiguous, game, interruptible, shape_error, PlayerArg};
use crate::env::{env_step_many, expert, initial_ending, EnvConstants, EnvGame, Source, RUNNING};
use crate::error::{check_nonnegative, check_range, num, CoreError, ErrorKind, Stop};
use crate::kinematics::{check_damping, Player, Vec2};
use crate::regions::with_threads;
use crate::sim::{
    advance, check_plan, clip_given, control, first_event, play_team, simulate, simulate_plans,
    team_step, Control, Ending, Feedback, Named, Reassign, Role, Settings, SolveCache, State,
    TeamHost, TeamPart, MAX_STEPS,
};
use crate::tangency::GameState;

fn vec2(name: &'static str, v: [f64; 2]) -> Result<Vec2, CoreError> {
    check_range(name, &v)?;
    Ok(Vec2::new(v[0], v[1]))
}

fn nonneg(name: &'static str, v: f64) -> Result<f64, CoreError> {
    check_nonnegative(name, v)
}

fn positive(name: &'static str, v: f64) -> Result<f64, CoreError> {
    check_range(name, &[v])?;
    if !(v > 0.0) {
        return Err(CoreError::invalid(
            ErrorKind::OutOfRange,
            name,
            "> 0",
            num(v),
        ));
    }
    Ok(v)
}

fn out_of_range(name: &str, expected: impl Into<String>, got: impl std::fmt::Display) -> PyErr {
    CoreError::invalid(ErrorKind::OutOfRange, name, expected, got).into()
}

fn parse_role(r: &str) -> PyResult<Role> {
    match r {
        "attacker" => Ok(Role::Attacker),
        "defender" => Ok(Role::Defender),
        other => Err(out_of_range(
            "role",
            "'attacker' or 'defender'",
            format!("{other:?}"),
        )),
    }
}

fn named(name: &str, r: Role) -> PyResult<Named> {
    let n = Named::from_name(name).ok_or_else(|| {
        out_of_range(
            "strategy",
            format!("one of {:?}", Named::NAMES),
            format!("{name:?}"),
        )
    })?;
    if !n.allowed(r) {
        let who = if r == Role::Attacker {
            "attacker"
        } else {
            "defender"
        };
        return Err(out_of_range(
            "strategy",
            format!("a strategy the {who} may play"),
            format!("{name:?}"),
        ));
    }
    Ok(n)
}

fn settings(dt: f64, capture_radius: f64, target_radius: f64, t_max: f64) -> PyResult<Settings> {
    Ok(Settings::try_new(dt, capture_radius, target_radius, t_max)?)
}

/// The clock of a simulation and its ending at the start ([`Settings`]' rules), for the
/// Python loops (callables, teams): the settings are checked once, on construction.
#[pyclass(frozen, name = "Clock", module = "dampedra._core")]
pub struct PyClock {
    st: Settings,
}

impl PyClock {
    /// A clock time: finite, in `[0, t_max]`.
    fn clock_time(&self, t: f64) -> PyResult<f64> {
        let t = nonneg("t", t)?;
        if t > self.st.t_max {
            return Err(out_of_range(
                "t",
                format!("<= t_max ({})", self.st.t_max),
                num(t),
            ));
        }
        Ok(t)
    }
}

#[pymethods]
impl PyClock {
    #[new]
    fn new(dt: f64, capture_radius: f64, target_radius: f64, t_max: f64) -> PyResult<Self> {
        Ok(PyClock {
            st: settings(dt, capture_radius, target_radius, t_max)?,
        })
    }

    /// Steps to the horizon.
    fn step_count(&self) -> usize {
        self.st.step_count()
    }

    /// The length of the step from time `t` (in `[0, t_max]`).
    fn step_length(&self, t: f64) -> PyResult<f64> {
        Ok(self.st.step_length(self.clock_time(t)?))
    }

    /// The clock after step number `step` (from 1) of length `h` from `t`.
    fn after(&self, t: f64, step: i64, h: f64, event: bool) -> PyResult<f64> {
        let t = self.clock_time(t)?;
        if step < 1 {
            return Err(out_of_range("step", ">= 1", step));
        }
        let h = nonneg("h", h)?;
        Ok(self.st.clock_after(t, step as usize, h, event))
    }

    /// Whether the horizon is reached at clock `t` after `step` steps.
    fn horizon_reached(&self, t: f64, step: i64) -> PyResult<bool> {
        let t = self.clock_time(t)?;
        if step < 0 {
            return Err(out_of_range("step", ">= 0", step));
        }
        Ok(self.st.horizon_reached(t, step as usize))
    }

    /// The ending code (`ENDING_NAMES`) of an attacker at `attacker` and a defender at
    /// `defender` before any step (capture wins a tie), or None.
    fn ending_at_start(
        &self,
        attacker: [f64; 2],
        defender: [f64; 2],
        target: [f64; 2],
    ) -> PyResult<Option<u8>> {
        let (a, d, t) = (
            vec2("attacker", attacker)?,
            vec2("defender", defender)?,
            vec2("target", target)?,
        );
        Ok(self.st.ending_at_start(&a, &d, &t).map(Ending::code))
    }

    /// Whether a defender at `defender` holds an attacker at `attacker` captured.
    fn captures(&self, attacker: [f64; 2], defender: [f64; 2]) -> PyResult<bool> {
        Ok(self
            .st
            .captures(&vec2("attacker", attacker)?, &vec2("defender", defender)?))
    }

    /// Whether an attacker at `attacker` has reached the target.
    fn arrives(&self, attacker: [f64; 2], target: [f64; 2]) -> PyResult<bool> {
        Ok(self
            .st
            .arrives(&vec2("attacker", attacker)?, &vec2("target", target)?))
    }
}

/// First `tau` in `[0, h]` with `|a + b phi1(tau) + c phi2(tau)| <= radius`, or None.
#[pyfunction(name = "first_event")]
fn first_event_py(
    py: Python<'_>,
    a: [f64; 2],
    b: [f64; 2],
    c: [f64; 2],
    radius: f64,
    damping: f64,
    h: f64,
) -> PyResult<Option<f64>> {
    let (a, b, c) = (vec2("a", a)?, vec2("b", b)?, vec2("c", c)?);
    let radius = nonneg("radius", radius)?;
    let mu = check_damping(damping)?;
    let h = nonneg("h", h)?;
    Ok(py.detach(|| first_event(a, b, c, radius, mu, h)))
}

type PlayerOut = ((f64, f64), (f64, f64));

fn out(p: &Player) -> PlayerOut {
    ((p.position.x, p.position.y), (p.velocity.x, p.velocity.y))
}

/// One zero-order-hold step of both players under constant controls, stopped at the first
/// capture or target arrival inside it: `(attacker (x, v), defender (x, v), h taken,
/// event)` with event None or the code of an ending (`ENDING_NAMES`: capture or
/// target reached).
#[pyfunction(name = "advance")]
#[allow(clippy::too_many_arguments)]
fn advance_py(
    attacker: PlayerArg,
    defender: PlayerArg,
    damping: f64,
    target: [f64; 2],
    attacker_control: [f64; 2],
    defender_control: [f64; 2],
    h: f64,
    capture_radius: f64,
    target_radius: f64,
) -> PyResult<(PlayerOut, PlayerOut, f64, Option<u8>)> {
    let g = game(attacker, defender, damping)?;
    let t = vec2("target", target)?;
    let ua = vec2("attacker_control", attacker_control)?;
    let ud = vec2("defender_control", defender_control)?;
    let adv = advance(
        &g.attacker,
        &g.defender,
        ua,
        ud,
        g.mu,
        nonneg("h", h)?,
        t,
        nonneg("capture_radius", capture_radius)?,
        nonneg("target_radius", target_radius)?,
    );
    Ok((
        out(&adv.attacker),
        out(&adv.defender),
        adv.h,
        adv.event.map(Ending::code),
    ))
}

/// The control vector of a named strategy for `role` in one state, and the time to go to
/// the terminal point it planned (NaN where it solved nothing); `dt` and `capture_radius`
/// are the simulation's (the `safe` strategy's clearance; 0: none).
#[pyfunction(name = "strategy_control")]
#[pyo3(signature = (name, role, attacker, defender, damping, target, t, dt = 0.0, capture_radius = 0.0))]
#[allow(clippy::too_many_arguments)]
fn strategy_control_py(
    py: Python<'_>,
    name: &str,
    role: &str,
    attacker: PlayerArg,
    defender: PlayerArg,
    damping: f64,
    target: [f64; 2],
    t: f64,
    dt: f64,
    capture_radius: f64,
) -> PyResult<(f64, f64, f64)> {
    let mut cache = SolveCache::for_settings(&Settings {
        dt: nonneg("dt", dt)?,
        capture_radius: nonneg("capture_radius", capture_radius)?,
        target_radius: 0.0,
        t_max: 0.0,
    });
    let r = parse_role(role)?;
    let n = named(name, r)?;
    let g = game(attacker, defender, damping)?;
    let s = State {
        t,
        game: g,
        target: vec2("target", target)?,
    };
    let u = py.detach(|| control(&Control::Named(n), r, &s, &mut cache))?;
    let to_go = cache.planned().map_or(f64::NAN, |p| p[2]);
    Ok((u.x, u.y, to_go))
}

/// A strategy argument: a name, a plan `(thrust (k,), heading (k,), horizon)`, or a
/// Python callable `(t, x_A, v_A, x_D, v_D, u_A, u_D) -> (u_x, u_y)` giving the thrust
/// vector.
#[derive(FromPyObject)]
enum Spec {
    Name(String),
    Plan(Vec<f64>, Vec<f64>, f64),
    Callable(Py<PyAny>),
}

/// A Python callable as a [`Feedback`] of the core's loop: called with the GIL taken for
/// the call only; its exception is kept here, and the loop stops with
/// [`CoreError::External`].
struct PyFeedback {
    f: Py<PyAny>,
    err: Mutex<Option<PyErr>>,
}

impl Feedback for PyFeedback {
    fn control(&self, _role: Role, s: &State) -> Result<Vec2, CoreError> {
        let g = &s.game;
        let p = |v: Vec2| (v.x, v.y);
        let args = (
            s.t,
            p(g.attacker.position),
            p(g.attacker.velocity),
            p(g.defender.position),
            p(g.defender.velocity),
            g.attacker.max_accel,
            g.defender.max_accel,
        );
        Python::attach(|py| {
            match self
                .f
                .call1(py, args)
                .and_then(|o| o.bind(py).extract::<(f64, f64)>())
            {
                Ok((x, y)) => Ok(Vec2::new(x, y)),
                Err(e) => {
                    *self.err.lock().unwrap_or_else(|e| e.into_inner()) = Some(e);
                    Err(CoreError::External)
                }
            }
        })
    }
}

impl PyFeedback {
    /// The callable's own exception in place of [`CoreError::External`].
    fn raised(fb: &[&Option<PyFeedback>], e: CoreError) -> PyErr {
        if e == CoreError::External {
            for f in fb.iter().filter_map(|f| f.as_ref()) {
                if let Some(err) = f.take() {
                    return err;
                }
            }
        }
        e.into()
    }

    fn take(&self) -> Option<PyErr> {
        self.err.lock().unwrap_or_else(|e| e.into_inner()).take()
    }
}

/// The feedback of a callable spec (checked callable), else None.
fn feedback(py: Python<'_>, spec: &Spec, name: &str) -> PyResult<Option<PyFeedback>> {
    match spec {
        Spec::Callable(f) if f.bind(py).is_callable() => Ok(Some(PyFeedback {
            f: f.clone_ref(py),
            err: Mutex::new(None),
        })),
        Spec::Callable(f) => Err(PyTypeError::new_err(format!(
            "{name} must be a strategy name, a plan or a callable, got {}",
            f.bind(py).get_type().name()?
        ))),
        _ => Ok(None),
    }
}

/// The control of a strategy argument; a plan's errors are named inside `owner` (the
/// player of a team game) where one is given.
fn to_control<'a>(
    spec: &'a Spec,
    fb: &'a Option<PyFeedback>,
    r: Role,
    u_max: f64,
    owner: Option<&str>,
) -> PyResult<Control<'a>> {
    Ok(match (spec, fb) {
        (_, Some(f)) => Control::Feedback(f),
        (Spec::Name(n), _) => Control::Named(named(n, r)?),
        (Spec::Plan(th, he, horizon), _) => {
            check_plan(th, he, *horizon, u_max).map_err(|e| match owner {
                Some(o) => e.within(o),
                None => e,
            })?;
            Control::Plan {
                thrust: th,
                heading: he,
                horizon: *horizon,
            }
        }
        (Spec::Callable(_), None) => unreachable!("a callable spec has its feedback"),
    })
}

type SimOut<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    u8,
    f64,
    f64,
);

/// Simulates the closed-loop game: `(times (n,), states (n, 8), controls (n-1, 4),
/// planned (n-1, 3): terminal point and time to go of each step's solve, ending,
/// final_distance, end_time)`.
#[pyfunction(name = "simulate")]
#[allow(clippy::too_many_arguments)]
fn simulate_py<'py>(
    py: Python<'py>,
    attacker: PlayerArg,
    defender: PlayerArg,
    damping: f64,
    target: [f64; 2],
    attacker_strategy: Spec,
    defender_strategy: Spec,
    dt: f64,
    capture_radius: f64,
    target_radius: f64,
    t_max: f64,
) -> PyResult<SimOut<'py>> {
    let g = game(attacker, defender, damping)?;
    let t = vec2("target", target)?;
    let st = settings(dt, capture_radius, target_radius, t_max)?;
    let fa = feedback(py, &attacker_strategy, "attacker_strategy")?;
    let fd = feedback(py, &defender_strategy, "defender_strategy")?;
    let ca = to_control(
        &attacker_strategy,
        &fa,
        Role::Attacker,
        g.attacker.max_accel,
        None,
    )?;
    let cd = to_control(
        &defender_strategy,
        &fd,
        Role::Defender,
        g.defender.max_accel,
        None,
    )?;
    let tr = if fa.is_some() || fd.is_some() {
        // on this thread, the GIL released between the callables' calls (a Ctrl-C is
        // raised inside a callable, as Python raises it)
        py.detach(|| simulate(g, t, &ca, &cd, &st, true, &Stop::default()))
            .map_err(|e| PyFeedback::raised(&[&fa, &fd], e))?
    } else {
        let units = st.step_count().min(1 << 20) * 64;
        interruptible(py, units, |stop| simulate(g, t, &ca, &cd, &st, true, stop))?
    };
    let n = tr.times.len();
    let states = Array2::from_shape_vec((n, 8), tr.states.concat()).expect("shape");
    let controls = Array2::from_shape_vec((n - 1, 4), tr.controls.concat()).expect("shape");
    let planned = Array2::from_shape_vec((n - 1, 3), tr.planned.concat()).expect("shape");
    Ok((
        Array1::from(tr.times).into_pyarray(py),
        states.into_pyarray(py),
        controls.into_pyarray(py),
        planned.into_pyarray(py),
        tr.ending.code(),
        tr.final_distance,
        tr.end_time,
    ))
}

/// The judge's objective for many open-loop plans of `role` against the named `opponent`:
/// rows of `thrust` and `heading` `(n, k)`, the final distance to the target of each play
/// (0 where the target was reached), simulated in parallel.
#[pyfunction(name = "simulate_plans")]
#[allow(clippy::too_many_arguments)]
fn simulate_plans_py<'py>(
    py: Python<'py>,
    attacker: PlayerArg,
    defender: PlayerArg,
    damping: f64,
    target: [f64; 2],
    role: &str,
    opponent: &str,
    thrust: PyReadonlyArray2<'py, f64>,
    heading: PyReadonlyArray2<'py, f64>,
    horizon: f64,
    dt: f64,
    capture_radius: f64,
    target_radius: f64,
    t_max: f64,
    threads: usize,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let g: GameState = game(attacker, defender, damping)?;
    let t = vec2("target", target)?;
    let st = settings(dt, capture_radius, target_radius, t_max)?;
    let r = parse_role(role)?;
    let other = if r == Role::Attacker {
        Role::Defender
    } else {
        Role::Attacker
    };
    let opp = named(opponent, other)?;
    if thrust.shape() != heading.shape() || thrust.shape()[1] == 0 {
        return Err(CoreError::invalid(
            ErrorKind::Shape,
            "heading",
            "of the shape of thrust, (n, k) with k >= 1",
            format!("{:?} and {:?}", heading.shape(), thrust.shape()),
        )
        .into());
    }
    let k = thrust.shape()[1];
    let th = super::contiguous("thrust", &thrust)?;
    let he = super::contiguous("heading", &heading)?;
    let units = (th.len() / k) * st.step_count().min(1 << 16) * 64;
    let res: Vec<f64> = interruptible(py, units, |stop| {
        with_threads(threads, || {
            simulate_plans(g, t, r, opp, th, he, k, horizon, &st, stop)
        })
    })?;
    Ok(res.into_pyarray(py))
}

type TeamOut<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<f64>>,
    f64,
    Option<(u8, usize, Option<usize>)>,
);

/// Rows `(x, y, vx, vy, max_accel)` of one team, checked, as players.
fn team_rows(name: &str, rows: &PyReadonlyArray2<'_, f64>) -> PyResult<Vec<Player>> {
    if rows.shape()[1] != 5 {
        return Err(CoreError::invalid(
            ErrorKind::Shape,
            name,
            "of shape (n, 5) = (x, y, vx, vy, max_accel) per row",
            format!("{:?}", rows.shape()),
        )
        .into());
    }
    super::contiguous(name, rows)?
        .chunks(5)
        .enumerate()
        .map(|(k, r)| {
            Player::try_new([r[0], r[1]], [r[2], r[3]], r[4])
                .map_err(|e| e.within(&format!("{name}[{k}]")).into())
        })
        .collect()
}

/// Parts `>= 0` (the opponent's index, below `n_other`), -1 (free) or -2 (out).
fn team_parts(name: &str, parts: &[i64], n: usize, n_other: usize) -> PyResult<Vec<TeamPart>> {
    if parts.len() != n {
        return Err(CoreError::invalid(
            ErrorKind::Shape,
            name,
            format!("one entry per player ({n})"),
            parts.len(),
        )
        .into());
    }
    parts
        .iter()
        .enumerate()
        .map(|(k, &p)| match p {
            -2 => Ok(TeamPart::Out),
            -1 => Ok(TeamPart::Free),
            p if p >= 0 && (p as usize) < n_other => Ok(TeamPart::Against(p as usize)),
            p => Err(out_of_range(
                &format!("{name}[{k}]"),
                format!("an opponent index in [0, {n_other}), -1 (free) or -2 (out)"),
                p,
            )),
        })
        .collect()
}

/// The given controls of a team step (see `team_step`): per player None (a row of NaNs,
/// or a player out of the game) or its control, finite, mapped into the disk of its
/// thrust bound as the environments' actions are (`clip_to_disk`).
fn given_controls(
    name: &str,
    controls: Option<&PyReadonlyArray2<'_, f64>>,
    players: &[Player],
    parts: &[TeamPart],
) -> PyResult<Vec<Option<Vec2>>> {
    let Some(c) = controls else {
        return Ok(vec![None; players.len()]);
    };
    if c.shape() != [players.len(), 2] {
        return Err(shape_error(
            name,
            &format!("of shape ({}, 2)", players.len()),
            format!("{:?}", c.shape()),
        ));
    }
    let c = c.as_array();
    (0..players.len())
        .map(|k| {
            let u = Vec2::new(c[[k, 0]], c[[k, 1]]);
            if parts[k] == TeamPart::Out || (u.x.is_nan() && u.y.is_nan()) {
                return Ok(None);
            }
            // into the disk as the environments' actions are; NaN or infinite refused
            clipped(name, k, u, players[k].max_accel).map(Some)
        })
        .collect()
}

/// A control row mapped into the disk `|u| <= u_max` ([`clip_given`]), its error naming
/// the row `name[k]` (team steps, environments, `clip_controls`).
fn clipped(name: &str, k: usize, u: Vec2, u_max: f64) -> PyResult<Vec2> {
    Ok(clip_given(|| format!("{name}[{k}]"), u, u_max)?)
}

/// One zero-order-hold step of a team game: every named pair solved once (in parallel),
/// its players' optimal controls, and all players in the game advanced by `h`, stopped at
/// the first capture or target arrival inside the step. `attacker_parts[i]` /
/// `defender_parts[j]` is the opponent's index, -1 (free: an attacker heads for the
/// target at full thrust, a defender drifts) or -2 (out of the game: not moved, in no
/// event). `attacker_controls` / `defender_controls` (optional, (N, 2) / (M, 2)): a
/// finite row is that player's control (mapped into its disk), held over the step, in place of its part (which
/// may still name the opponent whose optimal control is solved); a row of NaNs leaves the
/// part; rows of players out of the game are ignored. Returns `(attackers (N, 4),
/// defenders (M, 4), attacker controls (N, 2), defender controls (M, 2), h taken,
/// event)`, the event None, `(0, i, j)` (defender j captured attacker i) or `(1, i,
/// None)` (attacker i reached the target).
#[pyfunction(name = "team_step")]
#[pyo3(signature = (attackers, defenders, attacker_parts, defender_parts, damping, target, h,
                    capture_radius, target_radius, threads, attacker_controls = None,
                    defender_controls = None))]
#[allow(clippy::too_many_arguments)]
fn team_step_py<'py>(
    py: Python<'py>,
    attackers: PyReadonlyArray2<'py, f64>,
    defenders: PyReadonlyArray2<'py, f64>,
    attacker_parts: Vec<i64>,
    defender_parts: Vec<i64>,
    damping: f64,
    target: [f64; 2],
    h: f64,
    capture_radius: f64,
    target_radius: f64,
    threads: usize,
    attacker_controls: Option<PyReadonlyArray2<'py, f64>>,
    defender_controls: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<TeamOut<'py>> {
    let a = team_rows("attackers", &attackers)?;
    let d = team_rows("defenders", &defenders)?;
    let pa = team_parts("attacker_parts", &attacker_parts, a.len(), d.len())?;
    let pd = team_parts("defender_parts", &defender_parts, d.len(), a.len())?;
    // the opponents' checks below read the parts as given; the controls replace them after
    let ga = given_controls("attacker_controls", attacker_controls.as_ref(), &a, &pa)?;
    let gd = given_controls("defender_controls", defender_controls.as_ref(), &d, &pd)?;
    let mu = check_damping(damping)?;
    let t = vec2("target", target)?;
    let h = nonneg("h", h)?;
    let (cr, tr) = (
        nonneg("capture_radius", capture_radius)?,
        nonneg("target_radius", target_radius)?,
    );
    for (i, p) in pa.iter().enumerate() {
        if let TeamPart::Against(j) = *p {
            if pd[j] == TeamPart::Out {
                return Err(out_of_range(
                    &format!("attacker_parts[{i}]"),
                    "a defender in the game",
                    format!("defender {j}, out"),
                ));
            }
            game(out5(&a[i]), out5(&d[j]), mu)
                .map_err(|e| e.within(&format!("pair (attacker {i}, defender {j})")))?;
        }
    }
    for (j, p) in pd.iter().enumerate() {
        if let TeamPart::Against(i) = *p {
            if pa[i] == TeamPart::Out {
                return Err(out_of_range(
                    &format!("defender_parts[{j}]"),
                    "an attacker in the game",
                    format!("attacker {i}, out"),
                ));
            }
            game(out5(&a[i]), out5(&d[j]), mu)
                .map_err(|e| e.within(&format!("pair (attacker {i}, defender {j})")))?;
        }
    }
    let given = |parts: &[TeamPart], us: &[Option<Vec2>]| -> Vec<TeamPart> {
        parts
            .iter()
            .zip(us)
            .map(|(p, u)| match (*p, *u) {
                (TeamPart::Out, _) | (_, None) => *p,
                (_, Some(u)) => TeamPart::Given(u),
            })
            .collect()
    };
    let (pa, pd) = (given(&pa, &ga), given(&pd, &gd));
    let st = py.detach(|| with_threads(threads, || team_step(&a, &d, &pa, &pd, mu, t, h, cr, tr)));
    let rows = |ps: &[Player]| {
        let flat: Vec<f64> = ps
            .iter()
            .flat_map(|p| [p.position.x, p.position.y, p.velocity.x, p.velocity.y])
            .collect();
        Array2::from_shape_vec((ps.len(), 4), flat).expect("shape")
    };
    let ctl = |us: &[Vec2]| {
        let flat: Vec<f64> = us.iter().flat_map(|u| [u.x, u.y]).collect();
        Array2::from_shape_vec((us.len(), 2), flat).expect("shape")
    };
    Ok((
        rows(&st.attackers).into_pyarray(py),
        rows(&st.defenders).into_pyarray(py),
        ctl(&st.attacker_controls).into_pyarray(py),
        ctl(&st.defender_controls).into_pyarray(py),
        st.h,
        st.event.map(|(e, i, j)| (e.code(), i, j)),
    ))
}

/// The team loop's host in Python: the assignment callable, called with the pairwise
/// `value` and `defender_wins` arrays `(n, m)` and returning the attacker row (or None)
/// of each defender column, and a check of Python's signal handlers before every step;
/// the GIL is taken for these calls only, and their exception is kept here.
struct PyTeamHost {
    assign: Py<PyAny>,
    err: Mutex<Option<PyErr>>,
}

impl PyTeamHost {
    fn keep<T>(&self, r: PyResult<T>) -> Result<T, CoreError> {
        r.map_err(|e| {
            *self.err.lock().unwrap_or_else(|e| e.into_inner()) = Some(e);
            CoreError::External
        })
    }
}

impl TeamHost for PyTeamHost {
    fn assign(
        &self,
        value: &[f64],
        defender_wins: &[bool],
        n: usize,
        m: usize,
    ) -> Result<Vec<Option<usize>>, CoreError> {
        self.keep(Python::attach(|py| {
            let v = Array2::from_shape_vec((n, m), value.to_vec()).expect("shape");
            let w = Array2::from_shape_vec((n, m), defender_wins.to_vec()).expect("shape");
            let cols: Vec<Option<usize>> = self
                .assign
                .call1(py, (v.into_pyarray(py), w.into_pyarray(py)))?
                .bind(py)
                .extract()?;
            if cols.len() != m || cols.iter().flatten().any(|&i| i >= n) {
                return Err(pyo3::exceptions::PyValueError::new_err(format!(
                    "the assignment must give one attacker row below {n} (or None) per defender column ({m}), got {cols:?}"
                )));
            }
            Ok(cols)
        }))
    }

    fn poll(&self) -> Result<(), CoreError> {
        self.keep(Python::attach(|py| py.check_signals()))
    }
}

/// One side's controls of a team game: None for the optimal strategy of the pair.
fn team_controls<'a>(
    specs: &'a [Option<Spec>],
    fbs: &'a [Option<PyFeedback>],
    ps: &[Player],
    r: Role,
) -> PyResult<Vec<Option<Control<'a>>>> {
    specs
        .iter()
        .zip(fbs)
        .zip(ps)
        .enumerate()
        .map(|(k, ((s, f), p))| match s {
            Some(s) => {
                let who = match r {
                    Role::Attacker => format!("attacker {k}"),
                    Role::Defender => format!("defender {k}"),
                };
                to_control(s, f, r, p.max_accel, Some(&who)).map(Some)
            }
            None => Ok(None),
        })
        .collect()
}

type PlayTeamOut<'py> = (
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray3<f64>>,
    Vec<(u8, f64, (f64, f64), Option<usize>)>,
    Vec<(f64, Vec<(usize, Option<usize>)>)>,
    Bound<'py, PyArray1<u64>>,
);

/// The closed-loop team game in the core's loop (`sim::play_team`): rows `(x, y, vx, vy,
/// max_accel)` of each team, one strategy per player (None: the optimal strategy of its
/// pair; else a name, a plan or a callable as in `simulate`), the simulation's settings,
/// the reassignment rule and `assign`, the assignment callable. Returns `(times (T,),
/// attackers (T, N, 4), defenders (T, M, 4), fates [(ending code, t, position, captor)],
/// assignments [(t, [(defender, attacker or None)])], switches (M,))`.
#[pyfunction(name = "play_team")]
#[allow(clippy::too_many_arguments)]
fn play_team_py<'py>(
    py: Python<'py>,
    attackers: PyReadonlyArray2<'py, f64>,
    defenders: PyReadonlyArray2<'py, f64>,
    damping: f64,
    target: [f64; 2],
    attacker_strategies: Vec<Option<Spec>>,
    defender_strategies: Vec<Option<Spec>>,
    dt: f64,
    capture_radius: f64,
    target_radius: f64,
    t_max: f64,
    reassign_every: usize,
    hysteresis: f64,
    assign: Py<PyAny>,
) -> PyResult<PlayTeamOut<'py>> {
    let a = team_rows("attackers", &attackers)?;
    let d = team_rows("defenders", &defenders)?;
    let mu = check_damping(damping)?;
    let t = vec2("target", target)?;
    let st = settings(dt, capture_radius, target_radius, t_max)?;
    if reassign_every == 0 {
        return Err(out_of_range("reassign_every", ">= 1", 0));
    }
    let hysteresis = nonneg("hysteresis", hysteresis)?;
    for (name, specs, count) in [
        ("attacker_strategies", &attacker_strategies, a.len()),
        ("defender_strategies", &defender_strategies, d.len()),
    ] {
        if specs.len() != count {
            return Err(shape_error(
                name,
                &format!("one entry per player ({count})"),
                specs.len(),
            ));
        }
    }
    let fb = |specs: &[Option<Spec>], name: &str| -> PyResult<Vec<Option<PyFeedback>>> {
        specs
            .iter()
            .enumerate()
            .map(|(k, s)| match s {
                Some(s) => feedback(py, s, &format!("{name}[{k}]")),
                None => Ok(None),
            })
            .collect()
    };
    let (fa, fd) = (
        fb(&attacker_strategies, "attacker_strategies")?,
        fb(&defender_strategies, "defender_strategies")?,
    );
    let ca = team_controls(&attacker_strategies, &fa, &a, Role::Attacker)?;
    let cd = team_controls(&defender_strategies, &fd, &d, Role::Defender)?;
    let host = PyTeamHost {
        assign,
        err: Mutex::new(None),
    };
    let re = Reassign {
        every: reassign_every,
        hysteresis,
    };
    let played = py
        .detach(|| play_team(&a, &d, mu, t, &ca, &cd, &st, re, &host))
        .map_err(|e| {
            if e == CoreError::External {
                if let Some(err) = host
                    .err
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .take()
                    .or_else(|| fa.iter().chain(&fd).flatten().find_map(PyFeedback::take))
                {
                    return err;
                }
            }
            PyErr::from(e)
        })?;
    let nt = played.times.len();
    let states = |rows: &[[f64; 4]], k: usize| {
        numpy::ndarray::Array3::from_shape_vec((nt, k, 4), rows.concat()).expect("shape")
    };
    Ok((
        Array1::from(played.times.clone()).into_pyarray(py),
        states(&played.attackers, a.len()).into_pyarray(py),
        states(&played.defenders, d.len()).into_pyarray(py),
        played
            .fates
            .iter()
            .map(|f| (f.ending.code(), f.t, (f.position.x, f.position.y), f.captor))
            .collect(),
        played.assignments,
        Array1::from(played.switches).into_pyarray(py),
    ))
}

fn out5(p: &Player) -> PlayerArg {
    (
        [p.position.x, p.position.y],
        [p.velocity.x, p.velocity.y],
        p.max_accel,
    )
}

/// The constants of an environment, checked (the thrust order and damping through the
/// game constructor, the settings as `simulate`'s).
#[allow(clippy::too_many_arguments)]
fn env_constants(
    attacker_accel: f64,
    defender_accel: f64,
    damping: f64,
    target: [f64; 2],
    dt: f64,
    capture_radius: f64,
    target_radius: f64,
    t_max: f64,
) -> PyResult<EnvConstants> {
    let g = game(
        ([0.0, 0.0], [0.0, 0.0], attacker_accel),
        ([0.0, 0.0], [0.0, 0.0], defender_accel),
        damping,
    )?;
    Ok(EnvConstants {
        ua: g.attacker.max_accel,
        ud: g.defender.max_accel,
        mu: g.mu,
        target: vec2("target", target)?,
        settings: settings(dt, capture_radius, target_radius, t_max)?,
    })
}

/// A strategy an environment may play for `role`: a name the role may play, except
/// `safe_path` (its commitment outlives a step, and an environment's step starts afresh).
fn env_strategy(name: &str, r: Role) -> PyResult<Named> {
    let n = named(name, r)?;
    if n == Named::SafePath {
        return Err(out_of_range(
            "strategy",
            "a strategy other than 'safe_path' (it commits to a path over many steps)",
            format!("{name:?}"),
        ));
    }
    Ok(n)
}

/// `controls` `(n, 2)` mapped into the disk `|u| <= u_max` by the environments' rule
/// (`clip_to_disk`: unchanged inside, with its slack; scaled onto the rim outside); an
/// error names the first row with a NaN or infinite entry.
#[pyfunction(name = "clip_controls")]
fn clip_controls_py<'py>(
    py: Python<'py>,
    controls: PyReadonlyArray2<'py, f64>,
    u_max: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let u_max = positive("u_max", u_max)?;
    let n = controls.shape()[0];
    let us = env_controls("controls", &controls, n, u_max)?;
    let flat: Vec<f64> = us.iter().flat_map(|u| [u.x, u.y]).collect();
    Ok(Array2::from_shape_vec((n, 2), flat)
        .expect("shape")
        .into_pyarray(py))
}

/// The learners' controls `(n, 2)` of one role, mapped into the disk (`clip_to_disk`);
/// an error names the first row with a NaN or infinite entry.
fn env_controls(
    name: &str,
    a: &PyReadonlyArray2<'_, f64>,
    n: usize,
    u_max: f64,
) -> PyResult<Vec<Vec2>> {
    if a.shape() != [n, 2] {
        return Err(shape_error(
            name,
            &format!("of shape ({n}, 2)"),
            format!("{:?}", a.shape()),
        ));
    }
    let s = contiguous(name, a)?;
    s.chunks_exact(2)
        .enumerate()
        .map(|(k, u)| clipped(name, k, Vec2::new(u[0], u[1]), u_max))
        .collect()
}

type EnvOut<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<u64>>,
    Bound<'py, PyArray1<u8>>,
    Bound<'py, PyArray2<f64>>,
);

/// One step of `n` games of a learning environment ([`crate::env`]): `states (n, 8)` at
/// `times`, after `steps` steps, with `endings` (`ENV_RUNNING` or an `ENDING_NAMES`
/// code; ended games are left as they are). Each player is moved by its row of
/// `attacker_actions` / `defender_actions` `(n, 2)` (thrust vectors, mapped into the
/// disk), or, where that is None, by the named strategy. Returns the new `(states,
/// times, steps, endings, controls played (n, 4))`, each game exactly as `simulate`
/// steps it.
#[pyfunction(name = "env_step")]
#[pyo3(signature = (states, times, steps, endings, attacker_actions, defender_actions, attacker_strategy,
                    defender_strategy, attacker_accel, defender_accel, damping, target, dt, capture_radius,
                    target_radius, t_max, threads = 0))]
#[allow(clippy::too_many_arguments)]
fn env_step_py<'py>(
    py: Python<'py>,
    states: PyReadonlyArray2<'py, f64>,
    times: PyReadonlyArray1<'py, f64>,
    steps: PyReadonlyArray1<'py, u64>,
    endings: PyReadonlyArray1<'py, u8>,
    attacker_actions: Option<PyReadonlyArray2<'py, f64>>,
    defender_actions: Option<PyReadonlyArray2<'py, f64>>,
    attacker_strategy: &str,
    defender_strategy: &str,
    attacker_accel: f64,
    defender_accel: f64,
    damping: f64,
    target: [f64; 2],
    dt: f64,
    capture_radius: f64,
    target_radius: f64,
    t_max: f64,
    threads: usize,
) -> PyResult<EnvOut<'py>> {
    let c = env_constants(
        attacker_accel,
        defender_accel,
        damping,
        target,
        dt,
        capture_radius,
        target_radius,
        t_max,
    )?;
    let s = batch_rows(&states, attacker_accel, defender_accel, damping, &target)?;
    let n = s.len() / 8;
    for (name, len) in [
        ("times", times.len()),
        ("steps", steps.len()),
        ("endings", endings.len()),
    ] {
        if len != n {
            return Err(shape_error(
                name,
                &format!("of length {n} (one per state)"),
                len,
            ));
        }
    }
    let (tm, sp, en) = (
        contiguous("times", &times)?,
        contiguous("steps", &steps)?,
        contiguous("endings", &endings)?,
    );
    check_range("times", tm)?;
    // a game's clock within its horizon, its steps within the step count, a known ending
    let most = c.settings.step_count() as u64;
    for k in 0..n {
        let bad = if !(tm[k] >= 0.0 && tm[k] <= c.settings.t_max) {
            Some((
                "times",
                format!("in [0, t_max = {}]", num(c.settings.t_max)),
                num(tm[k]),
            ))
        } else if sp[k] > most {
            Some((
                "steps",
                format!("at most {most} (t_max / dt)"),
                sp[k].to_string(),
            ))
        } else if en[k] != RUNNING && Ending::from_code(en[k]).is_none() {
            Some((
                "endings",
                format!("ENV_RUNNING or a code of {:?}", Ending::NAMES),
                en[k].to_string(),
            ))
        } else if en[k] == RUNNING && (tm[k] >= c.settings.t_max || sp[k] >= most) {
            Some((
                "times",
                "below t_max for a game that goes on".to_string(),
                num(tm[k]),
            ))
        } else {
            None
        };
        if let Some((name, expected, got)) = bad {
            return Err(out_of_range(&format!("{name}[{k}]"), expected, got));
        }
    }
    let ua = match &attacker_actions {
        Some(a) => Some(env_controls("attacker_actions", a, n, c.ua)?),
        None => None,
    };
    let ud = match &defender_actions {
        Some(a) => Some(env_controls("defender_actions", a, n, c.ud)?),
        None => None,
    };
    let sa = env_strategy(attacker_strategy, Role::Attacker)?;
    let sd = env_strategy(defender_strategy, Role::Defender)?;
    let mut games: Vec<EnvGame> = (0..n)
        .map(|k| EnvGame {
            state: std::array::from_fn(|j| s[8 * k + j]),
            t: tm[k],
            steps: sp[k],
            ending: en[k],
        })
        .collect();
    let mut controls = vec![[Vec2::zeros(); 2]; n];
    let solving = |src: &Option<Vec<Vec2>>, nm: Named| src.is_none() && nm != Named::PurePursuit;
    let units = n * if solving(&ua, sa) || solving(&ud, sd) {
        1 << 12
    } else {
        8
    };
    interruptible(py, units, |stop| {
        let sources = |k: usize| {
            (
                ua.as_ref()
                    .map_or(Source::Strategy(sa), |u| Source::Given(u[k])),
                ud.as_ref()
                    .map_or(Source::Strategy(sd), |u| Source::Given(u[k])),
            )
        };
        with_threads(threads, || {
            env_step_many(&mut games, &mut controls, &sources, &c, stop)
        })
    })?;
    let st = Array2::from_shape_vec((n, 8), games.iter().flat_map(|g| g.state).collect())
        .expect("shape");
    let ctl = Array2::from_shape_vec(
        (n, 4),
        controls
            .iter()
            .flat_map(|u| [u[0].x, u[0].y, u[1].x, u[1].y])
            .collect(),
    )
    .expect("shape");
    Ok((
        st.into_pyarray(py),
        Array1::from_iter(games.iter().map(|g| g.t)).into_pyarray(py),
        Array1::from_iter(games.iter().map(|g| g.steps)).into_pyarray(py),
        Array1::from_iter(games.iter().map(|g| g.ending)).into_pyarray(py),
        ctl.into_pyarray(py),
    ))
}

/// The endings of `n` states before any step (`ENV_RUNNING`, capture or target
/// reached), as `simulate` checks them at `t = 0`.
#[pyfunction(name = "env_initial_endings")]
#[allow(clippy::too_many_arguments)]
fn env_initial_endings_py<'py>(
    py: Python<'py>,
    states: PyReadonlyArray2<'py, f64>,
    attacker_accel: f64,
    defender_accel: f64,
    damping: f64,
    target: [f64; 2],
    capture_radius: f64,
    target_radius: f64,
) -> PyResult<Bound<'py, PyArray1<u8>>> {
    let c = env_constants(
        attacker_accel,
        defender_accel,
        damping,
        target,
        1.0,
        capture_radius,
        target_radius,
        1.0,
    )?;
    let s = batch_rows(&states, attacker_accel, defender_accel, damping, &target)?;
    let e: Vec<u8> = s
        .chunks_exact(8)
        .map(|r| initial_ending(&std::array::from_fn(|j| r[j]), &c))
        .collect();
    Ok(Array1::from(e).into_pyarray(py))
}

type ExpertOut<'py> = (
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<bool>>,
    Bound<'py, PyArray1<u8>>,
);

/// What the solver says about `n` states for a learner of `role`: `(optimal control
/// (n, 2), value, attacker wins, caveat mask)`; the control is what the `optimal`
/// strategy plays in that state, bitwise.
#[pyfunction(name = "env_expert")]
#[pyo3(signature = (states, role, attacker_accel, defender_accel, damping, target, threads = 0))]
#[allow(clippy::too_many_arguments)]
fn env_expert_py<'py>(
    py: Python<'py>,
    states: PyReadonlyArray2<'py, f64>,
    role: &str,
    attacker_accel: f64,
    defender_accel: f64,
    damping: f64,
    target: [f64; 2],
    threads: usize,
) -> PyResult<ExpertOut<'py>> {
    let r = parse_role(role)?;
    let c = env_constants(
        attacker_accel,
        defender_accel,
        damping,
        target,
        1.0,
        0.0,
        0.0,
        1.0,
    )?;
    let s = batch_rows(&states, attacker_accel, defender_accel, damping, &target)?;
    let n = s.len() / 8;
    let out = interruptible(py, n * (1 << 12), |stop| {
        with_threads(threads, || {
            s.par_chunks(8 * 64)
                .map(|block| {
                    stop.check()?;
                    Ok(block
                        .chunks_exact(8)
                        .map(|row| expert(&std::array::from_fn(|j| row[j]), r, &c))
                        .collect::<Vec<_>>())
                })
                .collect::<Result<Vec<_>, CoreError>>()
        })
    })?;
    let all: Vec<_> = out.into_iter().flatten().collect();
    let ctl = Array2::from_shape_vec(
        (n, 2),
        all.iter()
            .flat_map(|e| [e.control.x, e.control.y])
            .collect(),
    )
    .expect("shape");
    Ok((
        ctl.into_pyarray(py),
        Array1::from_iter(all.iter().map(|e| e.value)).into_pyarray(py),
        Array1::from_iter(all.iter().map(|e| e.attacker_wins)).into_pyarray(py),
        Array1::from_iter(all.iter().map(|e| e.caveats)).into_pyarray(py),
    ))
}

pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(first_event_py, m)?)?;
    m.add_function(wrap_pyfunction!(advance_py, m)?)?;
    m.add_function(wrap_pyfunction!(strategy_control_py, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_py, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_plans_py, m)?)?;
    m.add_function(wrap_pyfunction!(team_step_py, m)?)?;
    m.add_function(wrap_pyfunction!(play_team_py, m)?)?;
    m.add_class::<PyClock>()?;
    m.add_function(wrap_pyfunction!(clip_controls_py, m)?)?;
    m.add("STRATEGY_NAMES", Named::NAMES.to_vec())?;
    m.add("ENDING_NAMES", Ending::NAMES.to_vec())?;
    m.add_function(wrap_pyfunction!(env_step_py, m)?)?;
    m.add_function(wrap_pyfunction!(env_initial_endings_py, m)?)?;
    m.add_function(wrap_pyfunction!(env_expert_py, m)?)?;
    m.add("ENV_RUNNING", RUNNING)?;
    m.add("MAX_STEPS", MAX_STEPS)?;
    // the names each role may play (`Named::allowed`), the one table of the package
    for (key, role) in [
        ("ATTACKER_STRATEGY_NAMES", Role::Attacker),
        ("DEFENDER_STRATEGY_NAMES", Role::Defender),
    ] {
        let names: Vec<&str> = Named::ALL
            .iter()
            .filter(|n| n.allowed(role))
            .map(|n| n.name())
            .collect();
        m.add(key, names)?;
    }
    m.add("ENV_CLIP_SLACK", crate::env::CLIP_SLACK)?;
    Ok(())
}
