//! Damped double integrator kinematics (paper eq. "motion" and Lemma 1).
//!
//! Under a constant control `u e` (|e| = 1) a player starting at `(x0, v0)` moves as
//!
//! ```text
//! x(t) = x0 + v0 phi1(t) + u e phi2(t),     v(t) = v0 exp(-mu t) + u e phi1(t)
//! phi1(t) = (1 - exp(-mu t)) / mu           phi2(t) = (t - phi1(t)) / mu
//! ```
//!
//! `phi1` and `phi2` are evaluated without cancellation: `expm1` for `phi1` and a Taylor
//! series for `phi2` when `mu t < 1/2` (`t - phi1` loses every digit for small `mu t`);
//! beyond, one `exp(-mu t)` gives the decay and `phi1 = (1 - exp(-mu t)) / mu`, where the
//! subtraction does not cancel.
//! `mu = 0` (the undamped double integrator) is an ordinary input.

use nalgebra::Vector2;

use crate::error::{check_accel, check_nonnegative, check_range, CoreError};

pub type Vec2 = Vector2<f64>;

/// Below this `mu t` the series for `phi2` is used; at 0.5 fifteen terms reach 1e-17.
const PHI2_SERIES_LIMIT: f64 = 0.5;
/// Below this `mu t` the series for `phi1` is used (guards against subnormal `mu t`).
const PHI1_SERIES_LIMIT: f64 = 1e-5;

/// Below this `|mu h|` the short series of [`Phi::shifted`] are exact to rounding: the
/// first omitted terms are `(mu h)^4 / 24 < 2^-84` relative.
const SHIFT_SERIES_LIMIT: f64 = 1.0 / 1_048_576.0;
/// [`Phi::shifted`] steps at most this fraction of `t` (no cancellation for `h < 0`).
const SHIFT_FRACTION: f64 = 1.0 / 1024.0;

/// `exp(-mu t)`, `phi1(t)` and `phi2(t)` from one exponential.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Phi {
    /// `exp(-mu t)`
    pub decay: f64,
    pub phi1: f64,
    pub phi2: f64,
}

/// Coefficients `(-1)^n / (n + 2)!`, n = 0..15, for `phi2 / t^2`.
const PHI2_SERIES: [f64; 16] = {
    let mut c = [0.0; 16];
    let mut fact = 2.0; // (n + 2)!
    let mut n = 0;
    while n < 16 {
        c[n] = if n % 2 == 0 { 1.0 / fact } else { -1.0 / fact };
        fact *= (n + 3) as f64;
        n += 1;
    }
    c
};

#[inline]
fn phi2_series(x: f64) -> f64 {
    // Horner over the 16 coefficients: sum_n (-x)^n / (n+2)!  (x = mu t).
    let mut acc = PHI2_SERIES[15];
    let mut i = 15;
    while i > 0 {
        i -= 1;
        acc = acc * x + PHI2_SERIES[i]; // not mul_add: a libm call without FMA
    }
    acc
}

impl Phi {
    /// The kinematics at `t + h` from those at `t`, without an exponential, by the exact
    /// addition formulas
    ///
    /// ```text
    /// exp(-mu (t+h)) = exp(-mu t) exp(-mu h)
    /// phi1(t + h)    = phi1(t) + exp(-mu t) phi1(h)
    /// phi2(t + h)    = phi2(t) + phi1(t) h + exp(-mu t) phi2(h)
    /// ```
    ///
    /// with short series for the `h` terms. Every term added is at most `1/512` of the
    /// term it is added to (`phi1(t) >= t exp(-mu t)`, `phi2(t) >= t phi1(t) / 2`), so the
    /// result is as accurate as a direct evaluation. `None` where `|mu h|` or `|h| / t` is
    /// too large for that (then evaluate [`phi`] directly).
    #[inline]
    pub fn shifted(&self, mu: f64, t: f64, h: f64) -> Option<Phi> {
        let x = mu * h;
        if !(x.abs() <= SHIFT_SERIES_LIMIT && h.abs() <= SHIFT_FRACTION * t) {
            return None;
        }
        let decay_h = 1.0 - x * (1.0 - x * (0.5 - x / 6.0));
        let phi1_h = h * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x / 24.0)));
        let phi2_h = h * h * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x / 120.0)));
        Some(Phi {
            decay: self.decay * decay_h,
            phi1: self.phi1 + self.decay * phi1_h,
            phi2: self.phi2 + self.phi1 * h + self.decay * phi2_h,
        })
    }
}

#[cfg(test)]
thread_local! {
    /// Evaluations of [`phi`] on this thread (the tests count the cost of root finding).
    pub static PHI_CALLS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// Evaluates `exp(-mu t)`, `phi1(t)` and `phi2(t)` for `mu >= 0`, `t >= 0`.
#[inline]
pub fn phi(mu: f64, t: f64) -> Phi {
    #[cfg(test)]
    PHI_CALLS.with(|c| c.set(c.get() + 1));
    let x = mu * t;
    if x < PHI2_SERIES_LIMIT {
        let em1 = (-x).exp_m1();
        let phi1 = if x < PHI1_SERIES_LIMIT {
            // (1 - e^-x)/x = 1 - x/2 + x^2/6 - x^3/24 + ...
            t * (1.0 - x * (0.5 - x * (1.0 / 6.0 - x / 24.0)))
        } else {
            -em1 / mu
        };
        Phi {
            decay: 1.0 + em1,
            phi1,
            phi2: t * t * phi2_series(x),
        }
    } else {
        // exp(-x) itself: 1 + expm1(-x) has absolute error eps, i.e. relative error
        // eps e^x, and is exactly 0 past x ~ 38 (docs/theory: Dynamics and isochrones).
        // One exponential serves phi1 too: for x >= 1/2, e = exp(-x) <= 0.61 and 1 - e is
        // computed without cancellation (exact by Sterbenz's lemma while e >= 1/2), so
        // phi1 = (1 - e) / mu is within about one ulp, as -expm1(-x) / mu is.
        let decay = (-x).exp();
        let phi1 = (1.0 - decay) / mu;
        Phi {
            decay,
            phi1,
            phi2: (t - phi1) / mu,
        }
    }
}

#[inline]
pub fn phi1(mu: f64, t: f64) -> f64 {
    phi(mu, t).phi1
}

#[inline]
pub fn phi2(mu: f64, t: f64) -> f64 {
    phi(mu, t).phi2
}

/// `u phi1(t) exp(mu t) = (u / mu)(exp(mu t) - 1)`: the thrust term of the MRR boundary
/// (paper eq. "boundary"); `u t` when `mu = 0`.
#[inline]
pub fn grow(mu: f64, t: f64) -> f64 {
    let x = mu * t;
    if x < PHI1_SERIES_LIMIT {
        t * (1.0 + x * (0.5 + x * (1.0 / 6.0 + x / 24.0)))
    } else {
        x.exp_m1() / mu
    }
}

/// One player: initial position, initial velocity and thrust bound `u_max`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Player {
    pub position: Vec2,
    pub velocity: Vec2,
    pub max_accel: f64,
}

/// The damping `mu`: finite, `>= 0` and at most `MAX_MAGNITUDE` (docs/theory: Dynamics and isochrones).
pub fn check_damping(mu: f64) -> Result<f64, CoreError> {
    check_nonnegative("damping", mu)
}

impl Player {
    /// A validated player: finite position and velocity of magnitude at most
    /// `MAX_MAGNITUDE`, thrust bound in `[MIN_ACCEL, MAX_MAGNITUDE]`. Errors name the
    /// field (`position`, `velocity`, `max_accel`); see [`CoreError::within`].
    pub fn try_new(
        position: [f64; 2],
        velocity: [f64; 2],
        max_accel: f64,
    ) -> Result<Self, CoreError> {
        check_range("position", &position)?;
        check_range("velocity", &velocity)?;
        check_accel("max_accel", max_accel)?;
        Ok(Player::new(position, velocity, max_accel))
    }

    /// A player without checks (inputs the caller has validated).
    pub fn new(position: [f64; 2], velocity: [f64; 2], max_accel: f64) -> Self {
        Player {
            position: Vec2::new(position[0], position[1]),
            velocity: Vec2::new(velocity[0], velocity[1]),
            max_accel,
        }
    }

    /// Centre of the isochrone at `t` (Lemma 1): `x0 + v0 phi1(t)`.
    #[inline]
    pub fn center(&self, mu: f64, t: f64) -> Vec2 {
        self.position + self.velocity * phi1(mu, t)
    }

    /// Isochrone at `t`: centre and radius `u_max phi2(t)` (Lemma 1).
    #[inline]
    pub fn isochrone(&self, mu: f64, t: f64) -> (Vec2, f64) {
        let p = phi(mu, t);
        (
            self.position + self.velocity * p.phi1,
            self.max_accel * p.phi2,
        )
    }

    /// State at `t` under the constant control `accel * [cos heading, sin heading]`.
    #[inline]
    pub fn normal_state(&self, mu: f64, heading: f64, accel: f64, t: f64) -> (Vec2, Vec2) {
        let e = Vec2::new(heading.cos(), heading.sin());
        self.state_under(mu, &(e * accel), t)
    }

    /// State at `t` under the constant acceleration vector `control` (zero-order hold).
    #[inline]
    pub fn state_under(&self, mu: f64, control: &Vec2, t: f64) -> (Vec2, Vec2) {
        let p = phi(mu, t);
        (
            self.position + self.velocity * p.phi1 + control * p.phi2,
            self.velocity * p.decay + control * p.phi1,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn decay_keeps_its_relative_accuracy_far_out() {
        // exp(-30) and exp(-40) to 17 digits (independent: the series of e^-x is exact
        // enough through e^-1 raised to an integer power)
        let e1 = std::f64::consts::E.recip();
        for (x, want) in [(30.0, 9.357622968840175e-14), (40.0, 4.248354255291589e-18)] {
            let d = phi(1.0, x).decay;
            assert!((d - want).abs() <= 4e-15 * want, "x={x}: {d} vs {want}");
            assert!((d - e1.powi(x as i32)).abs() <= 1e-13 * want);
        }
        assert!(phi(1.0, 800.0).decay == 0.0 && phi(1.0, 700.0).decay > 0.0);
    }

    /// Reference by direct summation in extended form for small x, naive otherwise.
    fn phi2_reference(mu: f64, t: f64) -> f64 {
        let x = mu * t;
        if x < 2.0 {
            // sum_{n>=0} (-x)^n/(n+2)!  to 40 terms
            let mut term = 0.5;
            let mut sum = 0.0;
            for n in 0..40 {
                sum += term;
                term *= -x / ((n + 3) as f64);
            }
            t * t * sum
        } else {
            (t - (1.0 - (-x).exp()) / mu) / mu
        }
    }

    #[test]
    fn undamped_limit_is_exact() {
        for &t in &[0.0, 1e-300, 1e-12, 0.3, 1.0, 7.5, 1e6] {
            let p = phi(0.0, t);
            assert_eq!(p.phi1, t);
            assert_eq!(p.phi2, 0.5 * t * t);
            assert_eq!(p.decay, 1.0);
        }
    }

    #[test]
    fn series_coefficients() {
        assert_eq!(PHI2_SERIES[0], 0.5);
        assert!((PHI2_SERIES[1] + 1.0 / 6.0).abs() < 1e-18);
        assert!((PHI2_SERIES[2] - 1.0 / 24.0).abs() < 1e-18);
    }

    #[test]
    fn continuous_across_series_switch() {
        let mu = 1.0;
        let below = phi(mu, PHI2_SERIES_LIMIT * (1.0 - 1e-15));
        let above = phi(mu, PHI2_SERIES_LIMIT);
        assert!(((below.phi2 - above.phi2) / above.phi2).abs() < 1e-14);
    }

    #[test]
    fn grow_matches_definition() {
        for &(mu, t) in &[(1.0, 0.3), (2.0, 1.5), (1e-9, 2.0), (0.0, 3.0)] {
            let p = phi(mu, t);
            let g = grow(mu, t);
            assert!((g - p.phi1 / p.decay).abs() <= 1e-14 * g);
        }
    }

    proptest! {
        #[test]
        fn shifted_kinematics_agree_with_a_direct_evaluation(
            mu in prop_oneof![Just(0.0), 1e-9f64..1e-3, 1e-3f64..60.0],
            t in 1e-12f64..200.0,
            frac in -1.0f64..1.0,
            tiny in 0u8..2,
        ) {
            // steps from a rounding width (the certified stops) up to the allowed fraction
            let h = if tiny == 1 { frac * 16.0 * f64::EPSILON * t } else { frac * SHIFT_FRACTION * t };
            let p = phi(mu, t);
            if let Some(q) = p.shifted(mu, t, h) {
                let r = phi(mu, t + h);
                let close = |a: f64, b: f64| (a - b).abs() <= 8.0 * f64::EPSILON * b.abs();
                // exp(-mu t) carries the rounding of mu t: relative error eps mu t in both
                let decay_tol = 8.0 * f64::EPSILON * (1.0 + mu * t) * r.decay;
                prop_assert!((q.decay - r.decay).abs() <= decay_tol || r.decay < 1e-300,
                             "decay mu={mu} t={t} h={h}: {} {}", q.decay, r.decay);
                prop_assert!(close(q.phi1, r.phi1), "phi1 mu={mu} t={t} h={h}: {} {}", q.phi1, r.phi1);
                prop_assert!(close(q.phi2, r.phi2), "phi2 mu={mu} t={t} h={h}: {} {}", q.phi2, r.phi2);
            } else {
                prop_assert!((mu * h).abs() > SHIFT_SERIES_LIMIT);
            }
        }
    }

    proptest! {
        #[test]
        fn phi2_relative_precision(mu in 0.0f64..20.0, t in 1e-9f64..50.0) {
            let p = phi(mu, t);
            let r = phi2_reference(mu, t);
            prop_assert!(((p.phi2 - r) / r).abs() < 1e-13, "mu={mu} t={t} {} {}", p.phi2, r);
            // phi1' = decay, phi2' = phi1: a consistency check by central differences
            let h = 1e-6 * t.max(1e-3);
            let d1 = (phi1(mu, t + h) - phi1(mu, (t - h).max(0.0))) / (t + h - (t - h).max(0.0));
            prop_assert!((d1 - p.decay).abs() < 1e-5);
        }

        #[test]
        fn phi_identities(mu in 1e-3f64..10.0, t in 0.0f64..30.0) {
            let p = phi(mu, t);
            // phi1 = (1 - decay)/mu and mu phi2 = t - phi1
            prop_assert!((p.phi1 - (1.0 - p.decay) / mu).abs() <= 1e-12 * (1.0 + p.phi1));
            prop_assert!((mu * p.phi2 - (t - p.phi1)).abs() <= 1e-12 * (1.0 + t));
        }
    }
}
