//! What a terminal point is certified by: the ends of feasible runs, the Normal paths,
//! the Theorem 4 Hamiltonian check and the index pair
//! (docs/theory: The certificate and its caveats).

use super::*;

impl Solver {
    /// The end of a feasible run between `t_in` (status `kind`) and `t_out` (another
    /// status), by bisection on the test until the two points are within 1e-11 of the
    /// length scale (or at the rounding width of t); returns the last time known to have
    /// status `kind` (a point of the closure of the run).
    pub(super) fn transition(
        &self,
        curve: Curve,
        mut t_in: f64,
        mut t_out: f64,
        kind: Kind,
        h: &mut Hints,
    ) -> f64 {
        let tol = 1e-11 * self.scale;
        // the points at both ends, each computed once (a pure function of the time)
        let (mut pa, mut pb) = (self.point(curve, t_in), self.point(curve, t_out));
        for _ in 0..80 {
            let m = 0.5 * (t_in + t_out);
            if m == t_in || m == t_out {
                break;
            }
            if (pa - pb).norm() <= tol {
                break;
            }
            let pm = self.point(curve, m);
            if self.status_at(curve, m, pm, h).kind == kind {
                (t_in, pa) = (m, pm);
            } else {
                (t_out, pb) = (m, pm);
            }
        }
        t_in
    }

    /// Heading (unit) and arrival velocity of `p` reaching `x` at `t` with thrust `u`.
    pub(super) fn normal(&self, p: &Player, x: &Vec2, t: f64, u: f64) -> (Vec2, Vec2) {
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

    /// Theorem 4 check (docs/theory: The Theorem 4 check): H at t = 0 with the co-states guessed from the
    /// Lagrange condition at the terminal point, attacker minimising, defender maximising.
    /// Returns H and the magnitude of its terms (the rounding scale of H).
    pub(super) fn hamiltonian(&self, x: &Vec2, t: f64, ua: f64) -> (f64, f64) {
        let g = self.game();
        let (ea, va) = self.normal(&g.attacker, x, t, ua);
        let (ed, vd) = self.normal(&g.defender, x, t, g.defender.max_accel);
        // The gradients of the reaching times are g = e / (v . e); with s = v . e the
        // multipliers are written over w = e_A s_D - e_D s_A (g_A - g_D = w / (s_A s_D)),
        // which stays finite where one of the arrival speeds along the heading is zero
        // (a terminal point on an MRR boundary, where t is a double root and its gradient
        // is infinite) and has the limit of the formula there.
        let (sa, sd) = (va.dot(&ea), vd.dot(&ed));
        let nv = x - self.target;
        let nn = nv.norm();
        if !(nn > 0.0) {
            return (0.0, 0.0);
        }
        let n = nv / nn;
        let w = ea * sd - ed * sa;
        let ww = w.norm_squared();
        if !(ww > 0.0 && ww.is_finite()) {
            return (f64::NAN, 0.0);
        }
        let nw = n.dot(&w) / ww;
        // sigma = -(n . w) s_A s_D / |w|^2, lambda = g_D sigma, gamma = -g_A sigma
        let lambda = ed * (-nw * sa);
        let gamma = ea * (nw * sd);
        let mu = g.mu;
        let p1 = phi(mu, t).phi1;
        let (va0, vd0) = (g.attacker.velocity, g.defender.velocity);
        let terms = [
            lambda.dot(&vd0) * (1.0 - mu * p1),
            gamma.dot(&va0) * (1.0 - mu * p1),
            p1 * g.defender.max_accel * lambda.norm(),
            -p1 * g.attacker.max_accel * gamma.norm(),
        ];
        (terms.iter().sum(), terms.iter().map(|v| v.abs()).sum())
    }

    /// The earliest attacker root at which `x` is ADR (and R_I when `safe`).
    pub(super) fn first_adr_root(&self, x: &Vec2, ta: &Roots, safe: bool) -> Option<(usize, f64)> {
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
}
