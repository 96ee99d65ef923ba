//! One player's geometry: reaching times (paper Def. "Reaching Time"), barrier time
//! (eq. ts), cusp time `t_u`, the MRR boundary (eq. boundary) and the reaching-time
//! gradient (eq. dtdx).

use rayon::prelude::*;

use crate::error::{CoreError, Stop};
use crate::kinematics::{grow, phi, Player, Vec2};
use crate::roots::{Hint, Roots, Shape};

/// Points per warm-started block. Blocks are fixed by index, never by thread, so every
/// result is the same whatever the number of threads.
pub const BLOCK: usize = 256;

/// The reaching-time family of one player: `a = x0 - x`, `b = v0`, `k = u_max`.
#[derive(Clone, Copy, Debug)]
pub struct Reach {
    pub player: Player,
    pub mu: f64,
    pub shape: Shape,
}

impl Reach {
    pub fn new(player: Player, mu: f64) -> Reach {
        Reach {
            player,
            mu,
            shape: Shape::new(player.velocity, player.max_accel, mu),
        }
    }

    /// Reaching times of `x`: one root (j = 0) or three (j = 1, 2, 3).
    #[inline]
    pub fn times(&self, x: Vec2, hint: &mut Hint) -> Roots {
        self.shape.roots(self.player.position - x, hint)
    }

    /// Whether `x` lies strictly outside this player's disk at time t (F > 0).
    #[inline]
    pub fn outside(&self, x: &Vec2, t: f64) -> bool {
        self.shape.f(&(self.player.position - x), t) > 0.0
    }

    /// `F(t)` for the point x: `|x - c(t)|^2 - r(t)^2`.
    #[inline]
    pub fn f(&self, x: &Vec2, t: f64) -> f64 {
        self.shape.f(&(self.player.position - x), t)
    }

    /// The cusp time `t_u` of the MRR boundary, the zero of `H_ss` of this family
    /// (docs/theory: The multiple reachable region and the barrier time), never after the
    /// barrier time `t_s` (B_I is traced on `[0, t_u]`, B_II on `[t_u, t_s]`; where rounding
    /// puts the zero past `t_s`, `t_u = t_s`). The one value every caller gets.
    pub fn cusp_time(&self) -> f64 {
        self.shape.t2.min(self.barrier_time())
    }

    /// Barrier time `t_s = ln((mu |v0| + u) / u) / mu` (eq. ts), `|v0| / u` when mu = 0.
    pub fn barrier_time(&self) -> f64 {
        let v = self.player.velocity.norm();
        let u = self.player.max_accel;
        let x = self.mu * v / u;
        if x < 1e-5 {
            // ln(1 + x) / mu = (v / u) ln(1 + x) / x, by its series: no underflow of
            // mu v / u (mu = 1e-300, |v0| = 1e-30 gives 1e-30, not 0), error below x^4
            (v / u) * (1.0 - x * (0.5 - x * (1.0 / 3.0 - x * 0.25)))
        } else {
            x.ln_1p() / self.mu
        }
    }

    /// Unit heading of the Normal strategy that reaches `x` at `t`, and the arrival velocity.
    #[inline]
    pub fn heading_to(&self, x: &Vec2, t: f64) -> (Vec2, Vec2) {
        let p = phi(self.mu, t);
        let c = self.player.position + self.player.velocity * p.phi1;
        let d = x - c;
        let n = d.norm();
        let e = if n > 0.0 {
            d / n
        } else {
            // x at the centre: only possible at t = 0 or for r = 0; any heading reaches it
            let v = self.player.velocity;
            if v.norm() > 0.0 {
                v / v.norm()
            } else {
                Vec2::new(1.0, 0.0)
            }
        };
        (
            e,
            self.player.velocity * p.decay + e * (self.player.max_accel * p.phi1),
        )
    }

    /// Gradient of the reaching time t at x (eq. dtdx): `e / (v_f . e)`.
    #[inline]
    pub fn gradient(&self, x: &Vec2, t: f64) -> Vec2 {
        let (e, v) = self.heading_to(x, t);
        e / v.dot(&e)
    }

    /// Point of the MRR boundary formed at `t in [0, t_s]` on branch `sign = +-1`
    /// (eq. boundary): heading with `v_f . e = 0`.
    pub fn boundary_point(&self, t: f64, sign: f64) -> Vec2 {
        let v0 = self.player.velocity;
        let vv = v0.norm_squared();
        if vv == 0.0 {
            return self.player.position; // at rest: no MRR, every curve is the start
        }
        let q = self.player.max_accel * grow(self.mu, t);
        let m = (vv - q * q).max(0.0).sqrt();
        self.boundary_point_with(t, sign, q, m)
    }

    /// The barrier point (t = t_s, where both branches of B_II meet): heading `-v0/|v0|`.
    /// In closed form, not through `boundary_point`, whose square root is singular at t_s.
    pub fn barrier_point(&self) -> Vec2 {
        let vn = self.player.velocity.norm();
        if vn == 0.0 {
            return self.player.position;
        }
        self.boundary_point_with(self.barrier_time(), 1.0, vn, 0.0)
    }

    fn boundary_point_with(&self, t: f64, sign: f64, q: f64, m: f64) -> Vec2 {
        let v0 = self.player.velocity;
        let vv = v0.norm_squared();
        let perp = Vec2::new(-v0.y, v0.x);
        let e = (v0 * (-q) + perp * (sign * m)) / vv;
        let p = phi(self.mu, t);
        self.player.position + v0 * p.phi1 + e * (self.player.max_accel * p.phi2)
    }

    /// The MRR boundary sampled at `n` times per branch:
    /// `(times_i, b_i[2][n], times_ii, b_ii[2][n], cusps[2], barrier point)`.
    /// Empty when the player is at rest (no MRR).
    pub fn mrr_boundary(&self, n: usize) -> MrrBoundary {
        let ts = self.barrier_time();
        let tu = self.cusp_time();
        let lin = |a: f64, b: f64| -> Vec<f64> {
            if n == 1 {
                vec![a]
            } else {
                (0..n)
                    .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
                    .collect()
            }
        };
        let times_i = lin(0.0, tu);
        let times_ii = lin(tu, ts);
        let branch =
            |ts: &[f64], sign: f64| ts.iter().map(|&t| self.boundary_point(t, sign)).collect();
        let mut b_ii: [Vec<Vec2>; 2] = [branch(&times_ii, 1.0), branch(&times_ii, -1.0)];
        let barrier = self.barrier_point();
        if n > 1 && ts > tu {
            // both branches end exactly at the barrier point
            b_ii[0][n - 1] = barrier;
            b_ii[1][n - 1] = barrier;
        }
        MrrBoundary {
            b_i: [branch(&times_i, 1.0), branch(&times_i, -1.0)],
            b_ii,
            times_i,
            times_ii,
            cusps: [self.boundary_point(tu, 1.0), self.boundary_point(tu, -1.0)],
            barrier,
        }
    }
}

pub struct MrrBoundary {
    pub times_i: Vec<f64>,
    pub times_ii: Vec<f64>,
    pub b_i: [Vec<Vec2>; 2],
    pub b_ii: [Vec<Vec2>; 2],
    pub cusps: [Vec2; 2],
    pub barrier: Vec2,
}

/// Reaching times of many points (`points` flat, x/y interleaved), in parallel over
/// fixed blocks. Writes `times[3 n]` (NaN-padded) and `counts[n]`; stops with
/// [`CoreError::Interrupted`] at the next block once `stop` is requested.
pub fn reaching_times_many(
    reach: &Reach,
    points: &[f64],
    times: &mut [f64],
    counts: &mut [u8],
    stop: &Stop,
) -> Result<(), CoreError> {
    let n = counts.len();
    debug_assert_eq!(points.len(), 2 * n);
    debug_assert_eq!(times.len(), 3 * n);
    times
        .par_chunks_mut(3 * BLOCK)
        .zip(counts.par_chunks_mut(BLOCK))
        .zip(points.par_chunks(2 * BLOCK))
        .try_for_each(|((tb, cb), pb)| {
            stop.check()?;
            let mut hint = Hint::default();
            for (i, c) in cb.iter_mut().enumerate() {
                let r = reach.times(Vec2::new(pb[2 * i], pb[2 * i + 1]), &mut hint);
                tb[3 * i..3 * i + 3].copy_from_slice(&r.t);
                *c = r.count;
            }
            Ok(())
        })
}

/// One evaluation of F per point, at that point's own time `t[i]` (the cost floor the
/// benchmark compares root isolation against; only with the `bench` feature).
#[cfg(feature = "bench")]
pub fn f_many(
    reach: &Reach,
    points: &[f64],
    t: &[f64],
    out: &mut [f64],
    stop: &Stop,
) -> Result<(), CoreError> {
    out.par_chunks_mut(BLOCK)
        .zip(points.par_chunks(2 * BLOCK))
        .zip(t.par_chunks(BLOCK))
        .try_for_each(|((ob, pb), tb)| {
            stop.check()?;
            for (i, o) in ob.iter_mut().enumerate() {
                *o = reach.f(&Vec2::new(pb[2 * i], pb[2 * i + 1]), tb[i]);
            }
            Ok(())
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn player() -> Player {
        Player::new([0.3, -0.2], [1.5, 0.4], 1.0)
    }

    #[test]
    fn cusp_time_is_never_after_the_barrier_time() {
        // one value for every caller: the zero of H_ss, clamped to t_s where rounding puts
        // it past (slow and fast players, damped and undamped)
        for mu in [0.0, 1e-8, 0.5, 1.0, 7.0] {
            for speed in [1e-12, 1e-6, 1e-3, 0.3, 1.0, 40.0, 1e4] {
                let u = 1.3;
                let r = Reach::new(Player::new([0.1, 0.2], [speed, -0.5 * speed], u), mu);
                let tu = r.cusp_time();
                // t_s by the paper's formula, written out here (eq. ts; |v0| / u at mu = 0)
                let v = speed * 1.25f64.sqrt();
                let ts = if mu == 0.0 {
                    v / u
                } else {
                    (mu * v / u).ln_1p() / mu
                };
                assert!(
                    tu <= ts * (1.0 + 1e-12),
                    "mu {mu} speed {speed}: t_u {tu} > t_s {ts}"
                );
                assert!(tu >= 0.0 && tu <= r.barrier_time());
            }
        }
    }

    #[test]
    fn cusp_time_solves_paper_equation() {
        // (u/mu)(t - phi1) e^{mu t} u / M = M e^{-mu t}, M^2 = |v0|^2 - q^2 (paper, t_u)
        let r = Reach::new(player(), 1.0);
        let t = r.cusp_time();
        let p = phi(1.0, t);
        let u = 1.0;
        let q = u * grow(1.0, t);
        let m2 = r.player.velocity.norm_squared() - q * q;
        let lhs = u * p.phi2 * (1.0 / p.decay) * u;
        let rhs = m2 * p.decay;
        assert!((lhs - rhs).abs() < 1e-13, "{lhs} {rhs}");
        assert!(t < r.barrier_time());
    }

    #[test]
    fn boundary_points_carry_double_roots() {
        let r = Reach::new(player(), 1.0);
        let b = r.mrr_boundary(64);
        for (k, t) in b
            .times_i
            .iter()
            .chain(b.times_ii.iter())
            .enumerate()
            .skip(1)
        {
            if k == 63 || k == 64 || k == 127 {
                continue; // cusp and barrier points: triple/degenerate
            }
            for sign in [1.0, -1.0] {
                let x = r.boundary_point(*t, sign);
                // F and dF/dt both vanish at t: the isochrone touches x there
                let f = r.f(&x, *t);
                assert!(f.abs() < 1e-12, "t={t} f={f}");
                let (e, v) = r.heading_to(&x, *t);
                assert!(v.dot(&e).abs() < 1e-9, "t={t}");
            }
        }
    }

    #[test]
    fn barrier_time_without_underflow() {
        let r = Reach::new(Player::new([0.0, 0.0], [1e-30, 0.0], 1.0), 1e-300);
        assert!(
            (r.barrier_time() - 1e-30).abs() <= 1e-45,
            "{}",
            r.barrier_time()
        );
        let r = Reach::new(Player::new([0.0, 0.0], [3.0, 4.0], 2.0), 0.0);
        assert_eq!(r.barrier_time(), 2.5);
        // the series and ln_1p agree across the switch (x = mu |v0| / u = 1e-5)
        for v in [0.999e-5, 1.001e-5] {
            let r = Reach::new(Player::new([0.0, 0.0], [v, 0.0], 1.0), 1.0);
            let want = v.ln_1p();
            assert!((r.barrier_time() - want).abs() <= 2e-16 * want, "{v}");
        }
    }

    #[test]
    fn tiny_offsets_from_x0_keep_their_root_count() {
        // |x - x0| = 1.5e-162: |a|^2 underflows; beside the path there is one root, on
        // the path ahead three (t1 ~ t2 ~ |a| / |v0|)
        let r = Reach::new(Player::new([0.0, 0.0], [1.0, 0.0], 1.0), 1.0);
        let t3 = r.times(Vec2::new(0.0, 0.0), &mut Hint::default()).t[2];
        for eps in [1e-100, 1.5e-162, 1e-170] {
            let side = r.times(Vec2::new(eps, eps), &mut Hint::default());
            assert_eq!(side.count, 1, "eps={eps}: {side:?}");
            assert!((side.t[0] - t3).abs() <= 1e-14 * t3);
            let ahead = r.times(Vec2::new(eps, 0.0), &mut Hint::default());
            assert_eq!(ahead.count, 3, "eps={eps}: {ahead:?}");
            assert!((ahead.t[0] - eps).abs() <= 1e-12 * eps);
        }
    }

    #[test]
    fn a_requested_stop_interrupts_the_batch() {
        let r = Reach::new(player(), 0.7);
        let pts = vec![0.5; 2 * 4 * BLOCK];
        let (mut times, mut counts) = (vec![0.0; 3 * 4 * BLOCK], vec![0u8; 4 * BLOCK]);
        let stop = Stop::default();
        stop.request();
        let res = reaching_times_many(&r, &pts, &mut times, &mut counts, &stop);
        assert_eq!(res, Err(CoreError::Interrupted));
        assert!(
            counts.iter().all(|&c| c == 0),
            "no block ran after the request"
        );
    }

    #[test]
    fn many_matches_single() {
        let r = Reach::new(player(), 0.7);
        let pts: Vec<f64> = (0..1000)
            .flat_map(|i| [(i as f64) * 0.003 - 1.0, 0.1 * ((i % 7) as f64)])
            .collect();
        let mut times = vec![0.0; 3000];
        let mut counts = vec![0u8; 1000];
        reaching_times_many(&r, &pts, &mut times, &mut counts, &Stop::default()).unwrap();
        for i in 0..1000 {
            let one = r.times(Vec2::new(pts[2 * i], pts[2 * i + 1]), &mut Hint::default());
            assert_eq!(one.count, counts[i]);
            for j in 0..one.count as usize {
                assert!((one.t[j] - times[3 * i + j]).abs() <= 1e-13 * one.t[j].max(1e-300));
            }
        }
    }
}
