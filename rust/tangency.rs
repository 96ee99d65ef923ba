//! Tangency times of the two players' isochrones (paper Theorem 1): roots of the family
//! with `a = x_A0 - x_D0`, `b = v_A0 - v_D0` and `k = u_A + u_D` (external) or
//! `k = u_D - u_A` (internal).

use crate::kinematics::Player;
use crate::roots::{Hint, Roots, Shape};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tangency {
    External,
    Internal,
}

/// One game state: both players and the common damping.
#[derive(Clone, Copy, Debug)]
pub struct GameState {
    pub attacker: Player,
    pub defender: Player,
    pub mu: f64,
}

impl GameState {
    /// All tangency times (1 or 3; a double root twice) with the attacker's thrust bound
    /// replaced by `attacker_accel`.
    pub fn tangency_times(&self, kind: Tangency, attacker_accel: f64) -> Roots {
        let k = match kind {
            Tangency::External => self.defender.max_accel + attacker_accel,
            Tangency::Internal => self.defender.max_accel - attacker_accel,
        };
        let b = self.attacker.velocity - self.defender.velocity;
        let a = self.attacker.position - self.defender.position;
        Shape::new(b, k, self.mu).roots(a, &mut Hint::default())
    }

    /// `T*(u)`: the first internal tangency with attacker thrust `u`. After it the
    /// defender's disk holds the attacker's: capture is certain.
    pub fn first_internal_tangency(&self, attacker_accel: f64) -> f64 {
        self.tangency_times(Tangency::Internal, attacker_accel).t[0]
    }

    /// `T*` with the attacker's own thrust bound.
    pub fn t_star(&self) -> f64 {
        self.first_internal_tangency(self.attacker.max_accel)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::phi;

    #[test]
    fn tangency_is_tangency() {
        let g = GameState {
            attacker: Player::new([1.0, -0.1], [0.0, 0.0], 1.0),
            defender: Player::new([1.2, 0.1], [-0.5, -1.0], 2.0),
            mu: 1.0,
        };
        for kind in [Tangency::External, Tangency::Internal] {
            let r = g.tangency_times(kind, 1.0);
            assert!(r.count >= 1);
            for &t in r.as_slice() {
                let (ca, ra) = g.attacker.isochrone(1.0, t);
                let (cd, rd) = g.defender.isochrone(1.0, t);
                let dist = (ca - cd).norm();
                let want = if kind == Tangency::External {
                    ra + rd
                } else {
                    rd - ra
                };
                assert!((dist - want).abs() < 1e-12 * (1.0 + dist), "{kind:?} t={t}");
            }
        }
        // internal tangency comes after external; with a slower attacker it comes earlier
        let ts = g.t_star();
        assert!(ts > g.tangency_times(Tangency::External, 1.0).t[0]);
        assert!(g.first_internal_tangency(0.5) < ts);
        assert!(phi(1.0, ts).phi2 > 0.0);
    }
}
