//! The binding of one player's geometry: kinematics, reaching times and their gradient,
//! barrier and cusp times, the MRR boundary, Normal trajectories, isochrones and the
//! tangency times of a game.

use super::*;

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

/// Adds this part's functions to the module.
pub(super) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(kinematics_py, m)?)?;
    m.add_function(wrap_pyfunction!(reaching_times_py, m)?)?;
    m.add_function(wrap_pyfunction!(reaching_time_gradient_py, m)?)?;
    m.add_function(wrap_pyfunction!(barrier_time_py, m)?)?;
    m.add_function(wrap_pyfunction!(cusp_time_py, m)?)?;
    m.add_function(wrap_pyfunction!(mrr_boundary_py, m)?)?;
    m.add_function(wrap_pyfunction!(normal_trajectory_py, m)?)?;
    m.add_function(wrap_pyfunction!(isochrone_py, m)?)?;
    m.add_function(wrap_pyfunction!(tangency_times_py, m)?)?;
    #[cfg(feature = "bench")]
    m.add_function(wrap_pyfunction!(f_values_py, m)?)?;
    Ok(())
}
