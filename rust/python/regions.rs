//! The binding of the dominance regions: labels and masks of points and grids, the
//! points of L and the jump curve of `T*`.

use super::*;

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

/// Adds this part's functions to the module.
pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(classify_points_py, m)?)?;
    m.add_function(wrap_pyfunction!(classify_grid_py, m)?)?;
    m.add_function(wrap_pyfunction!(l_points_py, m)?)?;
    m.add_function(wrap_pyfunction!(jump_curve_py, m)?)?;
    Ok(())
}
