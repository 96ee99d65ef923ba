//! The attacker's dominance regions of one game state (docs/theory: Dominance regions): per-point labels
//! CAPTURE / R_I / R_II / R_III and the two MRR masks, on point sets and on grids.
//!
//! * ADR: some attacker root `t < T*` with the point strictly outside the defender's
//!   disk at `t`.
//! * R_I: such a root whose full-thrust Normal path stays strictly outside the defender's
//!   disk on all of `[0, t)`. The path check is certified by a Lipschitz bound (see
//!   [`Classifier::path_safe`]); a path it cannot certify within its budget is not R_I,
//!   so R_I is always safe (at worst a point next to the R_I/R_II border is called R_II).
//! * R_II: ADR but not R_I.
//! * R_III: not ADR, in the defender's MRR, an entering attacker root in `(tD1, tD2)`,
//!   and `u_hat = |x - c_A(tD2)| / phi2(tD2) <= u_A` with `tD2 < T*(u_hat)`.

use rayon::prelude::*;

use crate::codes::coded_enum;
use crate::error::{check_range, CoreError, ErrorKind, Stop};
use crate::kinematics::{phi, Vec2};
use crate::reach::{Reach, BLOCK};
use crate::roots::{Hint, Roots};
use crate::tangency::GameState;

coded_enum! {
    /// The region label of a point (docs/theory: Dominance regions); the code is the entry
    /// of the label arrays (`dampedra.RegionLabel`).
    pub enum Label {
        /// everything else: the defender captures the attacker before it gets there
        Capture = 0 => "CAPTURE",
        /// ADR, reached along a path certified safe
        RI = 1 => "R_I",
        /// ADR but not R_I
        RII = 2 => "R_II",
        /// reached through the defender's MRR (the conditions above)
        RIII = 3 => "R_III",
    }
}

/// Evaluations of the path distance allowed per root in the R_I check.
const PATH_BUDGET: usize = 400;
const EPS: f64 = f64::EPSILON;

/// Label and masks of one point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cell {
    pub label: Label,
    pub in_mrr_attacker: bool,
    pub in_mrr_defender: bool,
}

/// Everything shared by all points of one game state.
#[derive(Clone, Copy, Debug)]
pub struct Classifier {
    pub game: GameState,
    pub attacker: Reach,
    pub defender: Reach,
    /// First internal tangency time with full thrust.
    pub t_star: f64,
    /// Clearance the path check demands beyond the disk (0: strictly outside; see
    /// [`Classifier::with_clearance`]).
    pub clearance: f64,
    /// The last part of a path (time before arrival) exempt from `clearance`.
    pub clearance_window: f64,
}

/// Warm-start hints of both players (see [`Hint`]).
#[derive(Clone, Copy, Debug, Default)]
pub struct Hints {
    pub attacker: Hint,
    pub defender: Hint,
}

impl Classifier {
    pub fn new(game: GameState) -> Classifier {
        Classifier {
            game,
            attacker: Reach::new(game.attacker, game.mu),
            defender: Reach::new(game.defender, game.mu),
            t_star: game.t_star(),
            clearance: 0.0,
            clearance_window: 0.0,
        }
    }

    /// A classifier whose path check (R_I, and the safe solver's paths) also demands
    /// `|x_A(tau) - c_D(tau)| - r_D(tau) > clearance` for `tau <= t - window` on a path
    /// arriving at t (the closed-loop safe attacker's margin: with a capture radius below
    /// `clearance`, no defender can capture it before the last `window` of its path).
    pub fn with_clearance(game: GameState, clearance: f64, window: f64) -> Classifier {
        Classifier {
            clearance,
            clearance_window: window,
            ..Classifier::new(game)
        }
    }

    /// Label and masks of the point `x`.
    pub fn classify(&self, x: Vec2, hints: &mut Hints) -> Cell {
        let ta = self.attacker.times(x, &mut hints.attacker);
        let td = self.defender.times(x, &mut hints.defender);
        Cell {
            label: self.label_from_roots(&x, &ta, &td),
            in_mrr_attacker: ta.count == 3,
            in_mrr_defender: td.count == 3,
        }
    }

    /// The label of `x` given both players' reaching times there.
    pub fn label_from_roots(&self, x: &Vec2, ta: &Roots, td: &Roots) -> Label {
        let mut adr = false;
        for &t in ta.as_slice() {
            if !(t < self.t_star) {
                break; // ascending
            }
            if self.defender.outside(x, t) {
                adr = true;
                if self.path_safe(x, t) {
                    return Label::RI;
                }
            }
        }
        if adr {
            return Label::RII;
        }
        if self.in_r_iii(x, ta, td) {
            Label::RIII
        } else {
            Label::Capture
        }
    }

    /// The R_III conditions for a point that is not in the ADR.
    fn in_r_iii(&self, x: &Vec2, ta: &Roots, td: &Roots) -> bool {
        if td.count != 3 {
            return false;
        }
        let (d1, d2) = (td.t[0], td.t[1]);
        let entering =
            (0..ta.count as usize).any(|i| ta.is_entering(i) && ta.t[i] > d1 && ta.t[i] < d2);
        if !entering {
            return false;
        }
        match self.u_hat(x, d2) {
            Some(u) => d2 < self.game.first_internal_tangency(u),
            None => false,
        }
    }

    /// `u_hat = |x - c_A(t)| / phi2(t)`: the attacker thrust whose Normal path arrives at x
    /// exactly at t; `None` unless `0 <= u_hat <= u_A` and t > 0.
    pub fn u_hat(&self, x: &Vec2, t: f64) -> Option<f64> {
        let u = self.u_hat_unclamped(x, t);
        (u <= self.game.attacker.max_accel).then_some(u)
    }

    /// `|x - c_A(t)| / phi2(t)` whatever its size (NaN at t = 0).
    pub fn u_hat_unclamped(&self, x: &Vec2, t: f64) -> f64 {
        let p = phi(self.game.mu, t);
        if !(p.phi2 > 0.0) {
            return f64::NAN;
        }
        let c = self.game.attacker.position + self.game.attacker.velocity * p.phi1;
        (x - c).norm() / p.phi2
    }

    /// Whether the attacker's full-thrust Normal path to x, arriving at t (a root of the
    /// attacker's F), stays strictly outside the defender's disk on `[0, t)`.
    ///
    /// With `w(tau) = x_A(tau) - c_D(tau) = a + b phi1 + u_A e phi2` (a = x_A0 - x_D0,
    /// b = v_A0 - v_D0) the signed distance to the disk is `g = |w| - u_D phi2`, and on
    /// `[t0, t1]` `|g'| <= |b| e^{-mu t0} + (u_A + u_D) phi1(t1) = L`, so
    /// `g >= (g(t0) + g(t1) - L (t1 - t0)) / 2` there; and around the midpoint the
    /// second-order bound `g >= g(tm) - |g'(tm)| r - M r^2 / 2` with a bound M of `|g''|`
    /// (see the code), which certifies small clearances near a minimum of g in a few
    /// halvings. Intervals are halved until one of the bounds is positive (beyond a
    /// rounding margin) everywhere, or an evaluated `g <= margin` shows the path touching
    /// the disk. Not certified within the budget: not safe.
    pub fn path_safe(&self, x: &Vec2, t: f64) -> bool {
        self.path_safe_with(x, t, self.game.attacker.max_accel, t)
    }

    /// [`Classifier::path_safe`] for the Normal path with thrust `ua` that arrives at x at
    /// t (a thrust with `|x - c_A(t)| = ua phi2(t)`), checked on `[0, t_stop]`
    /// (`t_stop <= t`; the end point included).
    /// With a `clearance`, the path must also keep it on `[0, min(t_stop, t - window)]`.
    pub fn path_safe_with(&self, x: &Vec2, t: f64, ua: f64, t_stop: f64) -> bool {
        if !self.path_clear(x, t, ua, t_stop, 0.0) {
            return false;
        }
        let t_margin = t_stop.min(t - self.clearance_window);
        !(self.clearance > 0.0 && t_margin > 0.0)
            || self.path_clear(x, t, ua, t_margin, self.clearance)
    }

    /// Whether `g = |x_A - c_D| - r_D > extra` on `[0, t_stop]` (certified; see
    /// [`Classifier::path_safe`]).
    fn path_clear(&self, x: &Vec2, t: f64, ua: f64, t_stop: f64, extra: f64) -> bool {
        let gs = &self.game;
        let mu = gs.mu;
        let ud = gs.defender.max_accel;
        let pt = phi(mu, t);
        let ca = gs.attacker.position + gs.attacker.velocity * pt.phi1;
        let d = x - ca;
        let dn = d.norm();
        let e = if dn > 0.0 { d / dn } else { Vec2::zeros() };
        let a = gs.attacker.position - gs.defender.position;
        let b = gs.attacker.velocity - gs.defender.velocity;
        let c = e * ua;
        let bn = b.norm();
        let scale = a.norm() + bn * pt.phi1 + (ua + ud) * pt.phi2;
        let margin = 64.0 * EPS * scale + extra;
        // (g, decay, phi1, |w|, g') at tau
        let eval = |tau: f64| -> (f64, f64, f64, f64, f64) {
            let p = phi(mu, tau);
            let w = a + b * p.phi1 + c * p.phi2;
            let wn = w.norm();
            let dw = b * p.decay + c * p.phi1;
            let dg = if wn > 0.0 {
                w.dot(&dw) / wn
            } else {
                -dw.norm()
            } - ud * p.phi1;
            (wn - ud * p.phi2, p.decay, p.phi1, wn, dg)
        };
        let (g0, e0, _, _, _) = eval(0.0);
        let (g1, _, p1, _, _) = eval(t_stop);
        if !(g0 > margin && g1 > margin) {
            return false;
        }
        // depth-first over intervals (t0, g0, decay(t0), t1, g1, phi1(t1))
        let mut stack: [(f64, f64, f64, f64, f64, f64); 64] = [(0.0, 0.0, 0.0, 0.0, 0.0, 0.0); 64];
        let mut top = 0;
        stack[top] = (0.0, g0, e0, t_stop, g1, p1);
        top += 1;
        let mut budget = PATH_BUDGET;
        while top > 0 {
            top -= 1;
            let (t0, ga, da, t1, gb, pb) = stack[top];
            // first order: |g'| <= L on [t0, t1]
            let w1 = bn * da + ua * pb;
            let lip = w1 + ud * pb;
            if ga + gb - lip * (t1 - t0) > 2.0 * margin {
                continue;
            }
            if budget == 0 || top + 2 > stack.len() {
                return false;
            }
            budget -= 1;
            let tm = 0.5 * (t0 + t1);
            if !(tm > t0 && tm < t1) {
                return false; // interval at rounding width and still not certified
            }
            let (gm, dm, pm, wm, dgm) = eval(tm);
            if !(gm > margin) {
                return false;
            }
            // second order around the midpoint: g >= g(tm) - |g'(tm)| r - M r^2 / 2 with
            // |g''| <= |w'|^2 / |w| + |w''| + u_D e^{-mu t0} <= M, |w'| <= w1,
            // |w''| <= (mu |b| + u_A) e^{-mu t0}, |w| >= |w(tm)| - w1 r
            let r = 0.5 * (t1 - t0);
            let w_min = wm - w1 * r;
            if w_min > 0.0 {
                let m2 = w1 * w1 / w_min + (mu * bn + ua + ud) * da;
                if gm - dgm.abs() * r - 0.5 * m2 * r * r > margin {
                    continue;
                }
            }
            // the right half first on the stack, so the left half is examined next
            stack[top] = (tm, gm, dm, t1, gb, pb);
            stack[top + 1] = (t0, ga, da, tm, gm, pm);
            top += 2;
        }
        true
    }

    /// The two intersection points of the isochrones at t (branch +1 / -1: left / right
    /// of the line from the attacker's centre to the defender's), or NaN where the
    /// circles do not meet.
    pub fn l_points(&self, t: f64) -> [Vec2; 2] {
        self.l_points_with(t, self.game.attacker.max_accel)
    }

    /// [`Classifier::l_points`] with the attacker's thrust `u` in place of its bound.
    pub fn l_points_with(&self, t: f64, u: f64) -> [Vec2; 2] {
        // both isochrones from one evaluation of the kinematics (the same t and mu)
        let p = phi(self.game.mu, t);
        let (a, dp) = (&self.game.attacker, &self.game.defender);
        let (ca, ra) = (a.position + a.velocity * p.phi1, u * p.phi2);
        let (cd, rd) = (dp.position + dp.velocity * p.phi1, dp.max_accel * p.phi2);
        let dv = cd - ca;
        let d = dv.norm();
        let nan = Vec2::new(f64::NAN, f64::NAN);
        if !(d > 0.0) {
            return [nan, nan];
        }
        let along = (ra * ra - rd * rd + d * d) / (2.0 * d);
        let h2 = ra * ra - along * along;
        if h2 < -1e-12 * ra * ra.max(d) {
            return [nan, nan];
        }
        let h = h2.max(0.0).sqrt();
        let u = dv / d;
        let perp = Vec2::new(-u.y, u.x);
        let base = ca + u * along;
        [base + perp * h, base - perp * h]
    }
}

/// Most threads a pool of [`with_threads`] gets (a larger request is capped).
pub const MAX_THREADS: usize = 256;

/// Runs `f` on a pool of `threads` threads (0: rayon's global pool, all cores). Pools are
/// built once per thread count and kept (a pool per call costs more than a small call's
/// work); requests above [`MAX_THREADS`] get that many.
pub fn with_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    use std::collections::HashMap;
    use std::sync::{Arc, Mutex, OnceLock};
    static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();
    if threads == 0 {
        return f();
    }
    let n = threads.min(MAX_THREADS);
    let pool = {
        let mut pools = POOLS
            .get_or_init(|| Mutex::new(HashMap::new()))
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        match pools.get(&n) {
            Some(p) => Some(p.clone()),
            None => match rayon::ThreadPoolBuilder::new().num_threads(n).build() {
                Ok(p) => {
                    let p = Arc::new(p);
                    pools.insert(n, p.clone());
                    Some(p)
                }
                Err(_) => None,
            },
        }
    };
    match pool {
        Some(p) => p.install(f),
        None => f(),
    }
}

/// Labels and masks of many points (`points` flat, x/y interleaved), in parallel over
/// fixed blocks; stops with [`CoreError::Interrupted`] at the next block once `stop` is
/// requested.
pub fn classify_many(
    cl: &Classifier,
    points: &[f64],
    labels: &mut [u8],
    mrr_a: &mut [bool],
    mrr_d: &mut [bool],
    stop: &Stop,
) -> Result<(), CoreError> {
    labels
        .par_chunks_mut(BLOCK)
        .zip(mrr_a.par_chunks_mut(BLOCK))
        .zip(mrr_d.par_chunks_mut(BLOCK))
        .zip(points.par_chunks(2 * BLOCK))
        .try_for_each(|(((lb, ab), db), pb)| {
            stop.check()?;
            let mut hints = Hints::default();
            for i in 0..lb.len() {
                let c = cl.classify(Vec2::new(pb[2 * i], pb[2 * i + 1]), &mut hints);
                lb[i] = c.label.code();
                ab[i] = c.in_mrr_attacker;
                db[i] = c.in_mrr_defender;
            }
            Ok(())
        })
}

/// A regular grid of cell centres: `nx` columns over `[xmin, xmax]`, `ny` rows over
/// `[ymin, ymax]`, row 0 at `ymin`.
#[derive(Clone, Copy, Debug)]
pub struct Grid {
    pub extent: [f64; 4],
    pub nx: usize,
    pub ny: usize,
}

impl Grid {
    /// A validated grid: a finite extent of magnitude at most `MAX_MAGNITUDE` with
    /// `xmin < xmax` and `ymin < ymax`, and `nx, ny >= 1`.
    pub fn try_new(extent: [f64; 4], nx: usize, ny: usize) -> Result<Self, CoreError> {
        for (i, v) in extent.iter().enumerate() {
            check_range(&format!("extent[{i}]"), &[*v])?;
        }
        if !(extent[0] < extent[1] && extent[2] < extent[3]) {
            return Err(CoreError::invalid(
                ErrorKind::Shape,
                "extent",
                "(xmin, xmax, ymin, ymax) with xmin < xmax and ymin < ymax",
                format!("{extent:?}"),
            ));
        }
        if nx == 0 || ny == 0 {
            return Err(CoreError::invalid(
                ErrorKind::Shape,
                "resolution",
                "at least 1 cell per side",
                format!("{nx} x {ny}"),
            ));
        }
        Ok(Grid { extent, nx, ny })
    }

    /// Checks that rows `row0..row1` lie in the grid.
    pub fn check_rows(&self, row0: usize, row1: usize) -> Result<(), CoreError> {
        if row0 > row1 || row1 > self.ny {
            return Err(CoreError::invalid(
                ErrorKind::Shape,
                "rows",
                format!("row0 <= row1 <= ny = {}", self.ny),
                format!("{row0}..{row1}"),
            ));
        }
        Ok(())
    }

    #[inline]
    pub fn x(&self, j: usize) -> f64 {
        let [x0, x1, _, _] = self.extent;
        x0 + (x1 - x0) * (j as f64 + 0.5) / self.nx as f64
    }

    #[inline]
    pub fn y(&self, i: usize) -> f64 {
        let [_, _, y0, y1] = self.extent;
        y0 + (y1 - y0) * (i as f64 + 0.5) / self.ny as f64
    }
}

/// Labels and masks of grid rows `row0..row0 + labels.len() / nx`, in parallel over rows
/// and over blocks of [`BLOCK`] columns; warm starts restart at every block, so results do
/// not depend on the thread count or on how the rows are chunked. Stops with
/// [`CoreError::Interrupted`] at the next block once `stop` is requested.
pub fn classify_rows(
    cl: &Classifier,
    grid: &Grid,
    row0: usize,
    labels: &mut [u8],
    mrr_a: &mut [bool],
    mrr_d: &mut [bool],
    stop: &Stop,
) -> Result<(), CoreError> {
    let nx = grid.nx;
    labels
        .par_chunks_mut(nx)
        .zip(mrr_a.par_chunks_mut(nx))
        .zip(mrr_d.par_chunks_mut(nx))
        .enumerate()
        .try_for_each(|(r, ((lb, ab), db))| {
            let y = grid.y(row0 + r);
            // blocks of a row in parallel too (fine-grained work for the pool)
            lb.par_chunks_mut(BLOCK)
                .zip(ab.par_chunks_mut(BLOCK))
                .zip(db.par_chunks_mut(BLOCK))
                .enumerate()
                .try_for_each(|(k, ((lbk, abk), dbk))| {
                    stop.check()?;
                    let mut hints = Hints::default();
                    for i in 0..lbk.len() {
                        let j = k * BLOCK + i;
                        let c = cl.classify(Vec2::new(grid.x(j), y), &mut hints);
                        lbk[i] = c.label.code();
                        abk[i] = c.in_mrr_attacker;
                        dbk[i] = c.in_mrr_defender;
                    }
                    Ok(())
                })
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Player;

    fn case2() -> Classifier {
        Classifier::new(GameState {
            attacker: Player::new([-0.3457, 0.0517], [0.0862, 0.0338], 1.0),
            defender: Player::new([-0.6728, -0.0455], [1.6534, 0.0907], 2.0),
            mu: 1.0,
        })
    }

    /// Dense-sampling reference of the path check.
    fn path_safe_sampled(cl: &Classifier, x: &Vec2, t: f64, n: usize) -> bool {
        let gs = &cl.game;
        let ca = gs.attacker.center(gs.mu, t);
        let e = (x - ca).normalize();
        (0..n).all(|i| {
            let tau = t * i as f64 / n as f64;
            let (xa, _) = gs
                .attacker
                .state_under(gs.mu, &(e * gs.attacker.max_accel), tau);
            let (cd, rd) = gs.defender.isochrone(gs.mu, tau);
            (xa - cd).norm() > rd
        })
    }

    #[test]
    fn path_check_with_clearance_keeps_it_on_dense_samples() {
        // case 2 with a clearance of 0.02 until 0.05 before arrival: certified paths keep
        // the clearance at every sample before the window, and some safe paths lose it
        let plain = case2();
        let (clearance, window) = (0.02, 0.05);
        let cl = Classifier::with_clearance(plain.game, clearance, window);
        let gs = &cl.game;
        let mut hints = Hints::default();
        let (mut kept, mut lost) = (0, 0);
        for i in 0..40 {
            for j in 0..40 {
                let x = Vec2::new(
                    -1.0 + 2.0 * (i as f64 + 0.5) / 40.0,
                    -1.0 + 2.0 * (j as f64 + 0.5) / 40.0,
                );
                let ta = cl.attacker.times(x, &mut hints.attacker);
                for &t in ta.as_slice() {
                    if !(t < cl.t_star && cl.defender.outside(&x, t) && plain.path_safe(&x, t)) {
                        continue;
                    }
                    let e = (x - gs.attacker.center(gs.mu, t)).normalize();
                    let n = 4000;
                    let worst = (0..=n)
                        .map(|k| (t - window) * k as f64 / n as f64)
                        .filter(|&tau| tau >= 0.0)
                        .map(|tau| {
                            let (xa, _) = gs.attacker.state_under(gs.mu, &(e * 1.0), tau);
                            let (cd, rd) = gs.defender.isochrone(gs.mu, tau);
                            (xa - cd).norm() - rd
                        })
                        .fold(f64::INFINITY, f64::min);
                    if cl.path_safe(&x, t) {
                        assert!(worst > clearance, "x={x:?} t={t} worst={worst}");
                        kept += 1;
                    } else {
                        lost += 1;
                    }
                }
            }
        }
        assert!(kept > 100 && lost > 10, "{kept} {lost}");
    }

    #[test]
    fn path_check_agrees_with_dense_sampling() {
        let cl = case2();
        let mut hints = Hints::default();
        let mut checked = 0;
        for i in 0..60 {
            for j in 0..60 {
                let x = Vec2::new(
                    -1.0 + 2.0 * (i as f64 + 0.5) / 60.0,
                    -1.0 + 2.0 * (j as f64 + 0.5) / 60.0,
                );
                let ta = cl.attacker.times(x, &mut hints.attacker);
                for &t in ta.as_slice() {
                    if t < cl.t_star && cl.defender.outside(&x, t) {
                        let fast = cl.path_safe(&x, t);
                        let slow = path_safe_sampled(&cl, &x, t, 20_000);
                        // certified safe implies safe at every sample
                        if fast {
                            assert!(slow, "x={x:?} t={t}");
                        }
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 500);
    }

    #[test]
    fn case2_has_all_three_regions() {
        let cl = case2();
        let grid = Grid {
            extent: [-1.0, 1.0, -1.0, 1.0],
            nx: 128,
            ny: 128,
        };
        let n = 128 * 128;
        let (mut l, mut a, mut d) = (vec![0u8; n], vec![false; n], vec![false; n]);
        let go = Stop::default();
        classify_rows(&cl, &grid, 0, &mut l, &mut a, &mut d, &go).unwrap();
        for label in Label::ALL {
            assert!(l.contains(&label.code()), "label {label:?} missing");
        }
        // thread count does not change anything
        let (mut l1, mut a1, mut d1) = (vec![0u8; n], vec![false; n], vec![false; n]);
        with_threads(1, || {
            classify_rows(&cl, &grid, 0, &mut l1, &mut a1, &mut d1, &go)
        })
        .unwrap();
        assert_eq!(l, l1);
        assert_eq!(a, a1);
        assert_eq!(d, d1);
        // chunked rows give the same labels
        let (mut l2, mut a2, mut d2) = (vec![0u8; n], vec![false; n], vec![false; n]);
        for r0 in (0..128).step_by(40) {
            let r1 = (r0 + 40).min(128);
            classify_rows(
                &cl,
                &grid,
                r0,
                &mut l2[r0 * 128..r1 * 128],
                &mut a2[r0 * 128..r1 * 128],
                &mut d2[r0 * 128..r1 * 128],
                &go,
            )
            .unwrap();
        }
        assert_eq!(l, l2);
    }

    #[test]
    fn l_points_lie_on_both_isochrones() {
        let cl = case2();
        let te = cl
            .game
            .tangency_times(crate::tangency::Tangency::External, 1.0)
            .t[0];
        for k in 1..50 {
            let t = te + (cl.t_star - te) * k as f64 / 50.0;
            for p in cl.l_points(t) {
                if p.x.is_nan() {
                    continue;
                }
                let (ca, ra) = cl.game.attacker.isochrone(1.0, t);
                let (cd, rd) = cl.game.defender.isochrone(1.0, t);
                assert!(((p - ca).norm() - ra).abs() < 1e-12);
                assert!(((p - cd).norm() - rd).abs() < 1e-12);
            }
        }
    }
}
