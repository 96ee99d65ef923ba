//! Solving one game state (DESIGN 6): who wins, the terminal point, the value, the
//! strategy kind, both headings and thrusts, the paper's index pair and the Theorem 4
//! Hamiltonian check.
//!
//! The terminal point is the point of the closure of the attacker's winning region
//! (ADR, plus R_III unless excluded) nearest to the target. Its candidates are traced in
//! closed form: the curve L (both branches of the isochrone intersections for t between
//! the first external tangency and T*) and the defender's B_II (both branches); each
//! branch is sampled, every local minimum of the distance to the target is refined by
//! golden-section search to the rounding level of t (the value to ~1e-12), and a candidate
//! counts when a point of the winning region lies within a tiny offset of it (labels of
//! [`Classifier`]). The nearest such candidate is the terminal point.

use rayon::prelude::*;

use crate::kinematics::{phi, Player, Vec2};
use crate::regions::{Classifier, Hints, R_I, R_II, R_III};
use crate::roots::Roots;
use crate::tangency::{GameState, Tangency};

pub const DEFENDER_WINS: u8 = 0;
pub const ATTACKER_WINS: u8 = 1;

pub const TARGET: u8 = 0;
pub const ADR: u8 = 1;
pub const MRR: u8 = 2;

/// Samples per branch of L and of B_II before refinement.
const L_SAMPLES: usize = 64;
const B_SAMPLES: usize = 48;
/// Offsets (relative to the local length scale) at which winning labels are looked for.
const PROBE: f64 = 1e-7;
const PROBE_DIRECTIONS: usize = 8;

#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Solution {
    pub outcome: u8,
    pub strategy: u8,
    pub terminal_point: Vec2,
    pub value: f64,
    pub terminal_time: f64,
    pub attacker_heading: Vec2,
    pub defender_heading: Vec2,
    pub attacker_accel: f64,
    pub defender_accel: f64,
    /// The paper's (j, k) at the terminal point (attacker's, defender's root index).
    pub index_pair: (u8, u8),
    pub in_r_ii: bool,
    pub hamiltonian: f64,
}

/// A terminal-point candidate on one of the traced curves.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    point: Vec2,
    time: f64,
    dist: f64,
    /// 0: L, 1: defender's B_II
    curve: u8,
}

pub struct Solver {
    pub cl: Classifier,
    pub target: Vec2,
    pub include_r_iii: bool,
    scale: f64,
}

impl Solver {
    pub fn new(game: GameState, target: Vec2, include_r_iii: bool) -> Solver {
        let cl = Classifier::new(game);
        let a = &game.attacker;
        let d = &game.defender;
        let scale = 1.0_f64
            .max((a.position - target).norm())
            .max((d.position - target).norm())
            .max((a.position - d.position).norm());
        Solver {
            cl,
            target,
            include_r_iii,
            scale,
        }
    }

    fn game(&self) -> &GameState {
        &self.cl.game
    }

    /// Label of a point, R_III demoted to CAPTURE when excluded.
    fn label(&self, x: &Vec2) -> u8 {
        let mut h = Hints::default();
        let c = self.cl.classify(*x, &mut h);
        if c.label == R_III && !self.include_r_iii {
            0
        } else {
            c.label
        }
    }

    /// Labels found on a small circle around x: (ADR seen, R_I seen, R_III seen).
    fn probe(&self, x: &Vec2) -> (bool, bool, bool) {
        let r = PROBE * (self.scale + x.norm());
        let (mut adr, mut r3) = (false, false);
        for k in 0..PROBE_DIRECTIONS {
            let th = std::f64::consts::TAU * (k as f64 + 0.5) / PROBE_DIRECTIONS as f64;
            let y = x + Vec2::new(th.cos(), th.sin()) * r;
            match self.label(&y) {
                R_I => return (true, true, r3),
                R_II => adr = true,
                R_III => r3 = true,
                _ => {}
            }
        }
        (adr, false, r3)
    }

    /// Golden-section minimum of `f` on [a, b] (to 1e-10 relative in t; the end points
    /// themselves are kept by the caller when they are lower).
    fn golden(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> (f64, f64) {
        const R: f64 = 0.618_033_988_749_894_8;
        let mut c = b - R * (b - a);
        let mut d = a + R * (b - a);
        let (mut fc, mut fd) = (f(c), f(d));
        for _ in 0..200 {
            // t to 1e-10 relative: the value (smooth in t, minimal inside) to ~1e-20
            if (b - a) <= 1e-10 * b.abs().max(1e-300) {
                break;
            }
            if fc < fd || fd.is_nan() {
                b = d;
                d = c;
                fd = fc;
                c = b - R * (b - a);
                fc = f(c);
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + R * (b - a);
                fd = f(d);
            }
        }
        if fc < fd {
            (c, fc)
        } else {
            (d, fd)
        }
    }

    /// Local minima of the distance to the target along `curve(t)` for t in [t0, t1],
    /// each refined; pushed into `out`.
    fn minima(
        &self,
        curve: impl Fn(f64) -> Vec2,
        t0: f64,
        t1: f64,
        n: usize,
        id: u8,
        out: &mut Vec<Candidate>,
    ) {
        if !(t1 > t0) {
            return;
        }
        let dist = |t: f64| {
            let p = curve(t);
            let d = (p - self.target).norm();
            if d.is_nan() {
                f64::INFINITY
            } else {
                d
            }
        };
        let ts: Vec<f64> = (0..n)
            .map(|i| {
                let s = 0.5 - 0.5 * (std::f64::consts::PI * i as f64 / (n - 1) as f64).cos();
                if i == 0 {
                    t0
                } else if i == n - 1 {
                    t1
                } else {
                    t0 + (t1 - t0) * s
                }
            })
            .collect();
        let ds: Vec<f64> = ts.iter().map(|&t| dist(t)).collect();
        for i in 0..n {
            if !ds[i].is_finite() {
                continue;
            }
            let left = if i > 0 { ds[i - 1] } else { f64::INFINITY };
            let right = if i + 1 < n { ds[i + 1] } else { f64::INFINITY };
            if ds[i] <= left && ds[i] <= right {
                let a = if i > 0 { ts[i - 1] } else { ts[0] };
                let b = if i + 1 < n { ts[i + 1] } else { ts[n - 1] };
                let (t, d) = if b > a {
                    Self::golden(dist, a, b)
                } else {
                    (ts[i], ds[i])
                };
                let (t, d) = if d <= ds[i] { (t, d) } else { (ts[i], ds[i]) };
                out.push(Candidate {
                    point: curve(t),
                    time: t,
                    dist: d,
                    curve: id,
                });
            }
        }
    }

    /// Heading (unit) and arrival velocity of `p` reaching `x` at `t` with thrust `u`.
    fn normal(&self, p: &Player, x: &Vec2, t: f64, u: f64) -> (Vec2, Vec2) {
        let mu = self.game().mu;
        let ph = phi(mu, t);
        let c = p.position + p.velocity * ph.phi1;
        let d = x - c;
        let n = d.norm();
        let e = if n > 0.0 {
            d / n
        } else if p.velocity.norm() > 0.0 {
            p.velocity / p.velocity.norm()
        } else {
            Vec2::new(1.0, 0.0)
        };
        (e, p.velocity * ph.decay + e * (u * ph.phi1))
    }

    /// Index (0, or 1..3) of the root of `roots` nearest to t.
    fn index_near(roots: &Roots, t: f64) -> u8 {
        let mut best = 0;
        let mut bd = f64::INFINITY;
        for (i, &r) in roots.as_slice().iter().enumerate() {
            let d = (r - t).abs();
            if d < bd {
                bd = d;
                best = i;
            }
        }
        roots.index(best)
    }

    /// Theorem 4 check (DESIGN 6): H at t = 0 with the co-states guessed from the
    /// Lagrange condition at the terminal point, attacker minimising, defender maximising.
    fn hamiltonian(&self, x: &Vec2, t: f64, ua: f64) -> f64 {
        let g = self.game();
        let (ea, va) = self.normal(&g.attacker, x, t, ua);
        let (ed, vd) = self.normal(&g.defender, x, t, g.defender.max_accel);
        let ga = ea / va.dot(&ea);
        let gd = ed / vd.dot(&ed);
        let nv = x - self.target;
        let nn = nv.norm();
        if !(nn > 0.0) {
            return 0.0;
        }
        let n = nv / nn;
        let diff = ga - gd;
        let dd = diff.norm_squared();
        if !(dd > 0.0 && dd.is_finite()) {
            return f64::NAN;
        }
        let sigma = -n.dot(&diff) / dd;
        let lambda = gd * sigma;
        let gamma = ga * (-sigma);
        let mu = g.mu;
        let p1 = phi(mu, t).phi1;
        let (va0, vd0) = (g.attacker.velocity, g.defender.velocity);
        lambda.dot(&vd0)
            + gamma.dot(&va0)
            + p1 * (-mu * lambda.dot(&vd0) - mu * gamma.dot(&va0)
                + g.defender.max_accel * lambda.norm()
                - g.attacker.max_accel * gamma.norm())
    }

    /// The earliest attacker root at which `x` is ADR (and R_I when `safe`).
    fn first_adr_root(&self, x: &Vec2, ta: &Roots, safe: bool) -> Option<(usize, f64)> {
        for (i, &t) in ta.as_slice().iter().enumerate() {
            if !(t < self.cl.t_star) {
                break;
            }
            if self.cl.defender.outside(x, t) && (!safe || self.cl.path_safe(x, t)) {
                return Some((i, t));
            }
        }
        None
    }

    /// The attacker wins at the target: Normal paths to it.
    fn attacker_wins(&self, label: u8) -> Solution {
        let g = *self.game();
        let x = self.target;
        let mut h = Hints::default();
        let ta = self.cl.attacker.times(x, &mut h.attacker);
        let td = self.cl.defender.times(x, &mut h.defender);
        let (strategy, t, ua, j, in_r_ii) = match label {
            R_III => {
                let t = td.t[1];
                let u = self.cl.u_hat(&x, t).unwrap_or(g.attacker.max_accel);
                let j = (0..ta.count as usize)
                    .find(|&i| ta.is_entering(i) && ta.t[i] > td.t[0] && ta.t[i] < t)
                    .map(|i| ta.index(i))
                    .unwrap_or(0);
                (MRR, t, u, j, false)
            }
            _ => {
                let (i, t) = self
                    .first_adr_root(&x, &ta, label == R_I)
                    .or_else(|| self.first_adr_root(&x, &ta, false))
                    .unwrap_or((0, ta.t[0]));
                (
                    if label == R_I { TARGET } else { ADR },
                    t,
                    g.attacker.max_accel,
                    ta.index(i),
                    label == R_II,
                )
            }
        };
        let (ea, _) = self.normal(&g.attacker, &x, t, ua);
        let tdf = td.t[0];
        let (ed, _) = self.normal(&g.defender, &x, tdf, g.defender.max_accel);
        Solution {
            outcome: ATTACKER_WINS,
            strategy,
            terminal_point: x,
            value: 0.0,
            terminal_time: t,
            attacker_heading: ea,
            defender_heading: ed,
            attacker_accel: ua,
            defender_accel: g.defender.max_accel,
            index_pair: (j, td.index(0)),
            in_r_ii,
            hamiltonian: f64::NAN,
        }
    }

    pub fn solve(&self) -> Solution {
        let label = self.label(&self.target);
        if label == R_I || label == R_II || (label == R_III && self.include_r_iii) {
            return self.attacker_wins(label);
        }
        let g = *self.game();
        let mut cands: Vec<Candidate> = Vec::with_capacity(16);
        // L lives where the circles meet: from the first external tangency to T*, except
        // between a second and a third external tangency (the circles part and meet
        // again). Each piece is sampled on its own, so a short piece is never skipped.
        let ext = g.tangency_times(Tangency::External, g.attacker.max_accel);
        let ts = self.cl.t_star;
        let pieces: [(f64, f64); 2] = if ext.count == 3 {
            [(ext.t[0], ext.t[1].min(ts)), (ext.t[2], ts)]
        } else {
            [(ext.t[0], ts), (f64::NAN, f64::NAN)]
        };
        for (t0, t1) in pieces {
            for branch in 0..2 {
                self.minima(
                    |t| self.cl.l_points(t)[branch],
                    t0,
                    t1,
                    L_SAMPLES,
                    0,
                    &mut cands,
                );
            }
        }
        if self.include_r_iii && g.defender.velocity.norm() > 0.0 {
            let d = &self.cl.defender;
            let (tu, tsd) = (d.cusp_time(), d.barrier_time());
            for sign in [1.0, -1.0] {
                self.minima(
                    |t| d.boundary_point(t, sign),
                    tu.min(tsd),
                    tsd,
                    B_SAMPLES,
                    1,
                    &mut cands,
                );
            }
        }
        cands.sort_by(|a, b| a.dist.total_cmp(&b.dist));
        let mut chosen: Option<(Candidate, bool, bool, bool)> = None;
        for c in &cands {
            let (adr, r1, r3) = self.probe(&c.point);
            if adr || r3 {
                chosen = Some((*c, adr, r1, r3));
                break;
            }
        }
        let (c, adr, r1, _r3) = match chosen {
            Some(v) => v,
            // nothing certified nearby (degenerate state): the nearest point of L
            None => match cands.iter().find(|c| c.curve == 0) {
                Some(c) => (*c, true, false, false),
                None => return self.degenerate(),
            },
        };
        let x = c.point;
        let mut h = Hints::default();
        let ta = self.cl.attacker.times(x, &mut h.attacker);
        let td = self.cl.defender.times(x, &mut h.defender);
        let ud = g.defender.max_accel;
        let (strategy, t, ua, j, k) = if adr {
            let t = c.time;
            (
                ADR,
                t,
                g.attacker.max_accel,
                Self::index_near(&ta, t),
                Self::index_near(&td, t),
            )
        } else {
            // MRR: the defender arrives at tD2, the attacker with u_hat at the same time
            let t = if td.count == 3 { td.t[1] } else { c.time };
            let u = self
                .cl
                .u_hat(&x, t)
                .unwrap_or(g.attacker.max_accel)
                .min(g.attacker.max_accel);
            let j = (0..ta.count as usize)
                .filter(|&i| ta.is_entering(i))
                .min_by(|&a, &b| (ta.t[a] - t).abs().total_cmp(&(ta.t[b] - t).abs()))
                .map(|i| ta.index(i))
                .unwrap_or(0);
            (MRR, t, u, j, if td.count == 3 { 2 } else { td.index(0) })
        };
        let (ea, _) = self.normal(&g.attacker, &x, t, ua);
        let (ed, _) = self.normal(&g.defender, &x, t, ud);
        Solution {
            outcome: DEFENDER_WINS,
            strategy,
            terminal_point: x,
            value: c.dist,
            terminal_time: t,
            attacker_heading: ea,
            defender_heading: ed,
            attacker_accel: ua,
            defender_accel: ud,
            index_pair: (j, k),
            in_r_ii: adr && !r1,
            hamiltonian: self.hamiltonian(&x, t, g.attacker.max_accel),
        }
    }

    /// No candidate at all (e.g. coincident players): capture at once where they are.
    fn degenerate(&self) -> Solution {
        let g = self.game();
        let x = g.attacker.position;
        Solution {
            outcome: DEFENDER_WINS,
            strategy: ADR,
            terminal_point: x,
            value: (x - self.target).norm(),
            terminal_time: 0.0,
            attacker_heading: Vec2::new(1.0, 0.0),
            defender_heading: Vec2::new(1.0, 0.0),
            attacker_accel: g.attacker.max_accel,
            defender_accel: g.defender.max_accel,
            index_pair: (0, 0),
            in_r_ii: false,
            hamiltonian: f64::NAN,
        }
    }
}

/// Solves one state.
pub fn solve(game: GameState, target: Vec2, include_r_iii: bool) -> Solution {
    Solver::new(game, target, include_r_iii).solve()
}

/// Solves many states `(xA, yA, vxA, vyA, xD, yD, vxD, vyD)` (flat, 8 per row) in
/// parallel; each row exactly as [`solve`] would.
pub fn solve_many(
    states: &[f64],
    ua: f64,
    ud: f64,
    mu: f64,
    target: Vec2,
    include_r_iii: bool,
    out: &mut [Solution],
) {
    out.par_iter_mut().enumerate().for_each(|(i, o)| {
        let s = &states[8 * i..8 * i + 8];
        let game = GameState {
            attacker: Player::new([s[0], s[1]], [s[2], s[3]], ua),
            defender: Player::new([s[4], s[5]], [s[6], s[7]], ud),
            mu,
        };
        *o = solve(game, target, include_r_iii);
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case(n: u8) -> GameState {
        let (xa, va, xd, vd) = match n {
            1 => ([1.0, -0.1], [0.0, 0.0], [1.2, 0.1], [-0.5, -1.0]),
            2 => (
                [-0.3457, 0.0517],
                [0.0862, 0.0338],
                [-0.6728, -0.0455],
                [1.6534, 0.0907],
            ),
            _ => ([0.0, -5.0], [0.0, 0.0], [-0.5, -4.9], [2.0, 0.0]),
        };
        GameState {
            attacker: Player::new(xa, va, 1.0),
            defender: Player::new(xd, vd, 2.0),
            mu: 1.0,
        }
    }

    #[test]
    fn case1_open_loop_value() {
        let s = solve(case(1), Vec2::zeros(), true);
        assert_eq!(s.outcome, DEFENDER_WINS);
        assert_eq!(s.strategy, ADR);
        assert!((s.value - 0.7789).abs() < 1e-4, "{}", s.value);
        assert!(s.hamiltonian.abs() < 1e-9, "{}", s.hamiltonian);
    }

    #[test]
    fn case2_mrr_beats_adr() {
        let with = solve(case(2), Vec2::zeros(), true);
        let without = solve(case(2), Vec2::zeros(), false);
        assert_eq!(with.strategy, MRR, "{with:?}");
        assert_eq!(without.strategy, ADR);
        assert!(
            with.value < without.value,
            "{} {}",
            with.value,
            without.value
        );
    }
}
