//! The binding of the solver: one state (`SolutionRecord`), its feasible runs, batches,
//! the Isaacs residual and the pairs of a team game.

use super::*;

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
        self.s.attacker_thrust
    }
    #[getter]
    fn defender_thrust(&self) -> f64 {
        self.s.defender_thrust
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

/// Adds this part's functions to the module.
pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(solve_py, m)?)?;
    m.add_function(wrap_pyfunction!(feasible_runs_py, m)?)?;
    m.add_function(wrap_pyfunction!(solve_batch_py, m)?)?;
    m.add_function(wrap_pyfunction!(isaacs_residual_py, m)?)?;
    m.add_function(wrap_pyfunction!(solve_pairs_py, m)?)?;
    m.add_class::<SolutionRecord>()?;
    m.add_class::<AlternativeRecord>()?;
    Ok(())
}
