//! Tangency times of the two players' isochrones (paper Theorem 1): roots of the family
//! with `a = x_A0 - x_D0`, `b = v_A0 - v_D0` and `k = u_A + u_D` (external) or
//! `k = u_D - u_A` (internal).

use crate::error::{check_range, num, CoreError, ErrorKind};
use crate::kinematics::{check_damping, Player};
use crate::roots::{bisect_bracket, Hint, Roots, Shape};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tangency {
    External,
    Internal,
}

impl std::str::FromStr for Tangency {
    type Err = CoreError;

    /// `"external"` or `"internal"`; any other name is an error naming `kind`.
    fn from_str(kind: &str) -> Result<Self, CoreError> {
        match kind {
            "external" => Ok(Tangency::External),
            "internal" => Ok(Tangency::Internal),
            other => Err(CoreError::invalid(
                ErrorKind::OutOfRange,
                "kind",
                "'external' or 'internal'",
                format!("{other:?}"),
            )),
        }
    }
}

/// One game state: both players and the common damping.
#[derive(Clone, Copy, Debug)]
pub struct GameState {
    pub attacker: Player,
    pub defender: Player,
    pub mu: f64,
}

impl GameState {
    /// The state as a batch row `(xA, yA, vxA, vyA, xD, yD, vxD, vyD)` (the inverse of
    /// [`crate::solve::state_row`]).
    pub fn row(&self) -> [f64; 8] {
        let (a, d) = (&self.attacker, &self.defender);
        [
            a.position.x,
            a.position.y,
            a.velocity.x,
            a.velocity.y,
            d.position.x,
            d.position.y,
            d.velocity.x,
            d.velocity.y,
        ]
    }

    /// A validated game state: both players valid (errors name `attacker.` / `defender.`
    /// fields), the damping valid, and the attacker the slower player (`u_A < u_D`).
    pub fn try_new(attacker: Player, defender: Player, mu: f64) -> Result<Self, CoreError> {
        let mu = check_damping(mu)?;
        let attacker = Player::try_new(
            [attacker.position.x, attacker.position.y],
            [attacker.velocity.x, attacker.velocity.y],
            attacker.max_accel,
        )
        .map_err(|e| e.within("attacker"))?;
        let defender = Player::try_new(
            [defender.position.x, defender.position.y],
            [defender.velocity.x, defender.velocity.y],
            defender.max_accel,
        )
        .map_err(|e| e.within("defender"))?;
        if !(attacker.max_accel < defender.max_accel) {
            return Err(CoreError::invalid(
                ErrorKind::ThrustOrder,
                "attacker.max_accel",
                format!("below defender.max_accel = {}", num(defender.max_accel)),
                num(attacker.max_accel),
            ));
        }
        Ok(GameState {
            attacker,
            defender,
            mu,
        })
    }

    /// A thrust bound of the attacker for [`GameState::tangency_times`]: finite, `> 0`
    /// and below the defender's (the radius `(u_D - u) phi2` stays representable for any
    /// positive `u`, so no lower magnitude bound applies here).
    pub fn check_attacker_accel(&self, attacker_accel: f64) -> Result<f64, CoreError> {
        check_range("attacker_accel", &[attacker_accel])?;
        if !(attacker_accel > 0.0) {
            return Err(CoreError::invalid(
                ErrorKind::OutOfRange,
                "attacker_accel",
                "> 0",
                num(attacker_accel),
            ));
        }
        if !(attacker_accel < self.defender.max_accel) {
            return Err(CoreError::invalid(
                ErrorKind::ThrustOrder,
                "attacker_accel",
                format!(
                    "below the defender's max_accel {}",
                    num(self.defender.max_accel)
                ),
                num(attacker_accel),
            ));
        }
        Ok(attacker_accel)
    }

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

/// The point where `right` turns true on `[lo, hi]` (false at `lo`, true at `hi`, one
/// change), by bisection to the rounding width: the midpoint of the final bracket of
/// [`bisect_bracket`].
fn bisect(lo: f64, hi: f64, right: impl Fn(f64) -> bool) -> f64 {
    let (lo, hi) = bisect_bracket(lo, hi, right);
    0.5 * (lo + hi)
}

/// [`bisect`] on `[lo, inf)` where `right` is false at `lo` and true for all large t:
/// the bracket is doubled until `right` holds.
fn bisect_outward(lo: f64, right: impl Fn(f64) -> bool) -> f64 {
    let (mut lo, mut hi) = (lo, 2.0 * lo);
    while !right(hi) && hi < f64::MAX / 4.0 {
        lo = hi;
        hi *= 2.0;
    }
    bisect(lo, hi, right)
}

/// Evaluations allowed to the certified scan of [`GameState::tangency_profile`].
const PROFILE_BUDGET: usize = 4000;
/// Relative width of the band of thrusts around `u_A` in which a pair of internal
/// tangencies counts as close to appearing or vanishing (caveat `near_t_star_jump`).
pub const NEAR_JUMP_MARGIN: f64 = 0.05;

/// The profile of `T*(u)` over the attacker's thrust `u`, in the form the R_III boundary
/// needs (docs/theory: Dominance regions, curves (c) and (d)).
///
/// With `rho(tau) = |c_A(tau) - c_D(tau)| / phi2(tau)`, the `u`-isochrone of the attacker
/// lies inside the defender's at `tau` exactly when `rho(tau) <= u_D - u`, so
/// `t < T*(u)` if and only if `u > G(t) = u_D - min_{tau <= t} rho(tau)`. Because every
/// level of `rho` is crossed at most three times (the tangency family of docs/theory: Reaching times and the root family), `rho`
/// falls from `+inf` to 0 with at most one bump: a local minimum at `tau_m` and a local
/// maximum after it. `G` is then `u_D - rho` except on `[tau_m, tau_r]`, where it is flat
/// at `g_m = u_D - rho(tau_m)` (`tau_r > tau_m` the later time with `rho = rho(tau_m)`):
/// that flat part is where `T*(u)` jumps from `tau_m` to `tau_r` as `u` falls through `g_m`.
/// Elsewhere the condition `u_hat > G(tD2)` fails only at the internal tangency point
/// itself (`u_hat >= u_D - rho` on the defender's isochrone), a slit inside the closure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bump {
    /// The local minimum of `rho` (where a pair of internal tangencies appears).
    pub tau_m: f64,
    /// The later time at which `rho` is back at `rho_m`: `T*(u)` jumps from `tau_m` to it.
    pub tau_r: f64,
    pub rho_m: f64,
    /// The local maximum of `rho` (where the pair vanishes) and its time.
    pub tau_big_m: f64,
    pub rho_big_m: f64,
}

impl Bump {
    /// The flat level of `G`: the thrust at which `T*(u)` jumps.
    pub fn g_m(&self, ud: f64) -> f64 {
        ud - self.rho_m
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TangencyProfile {
    /// The bump of `rho`, if the scanned range holds one.
    pub bump: Option<Bump>,
    /// Whether the scan proved its answer (a bump found by a sign, or its absence by a
    /// Lipschitz bound); false when the budget ran out or `rho'` came within rounding of 0.
    pub certified: bool,
}

impl GameState {
    /// `w = (x_A0 - x_D0) + (v_A0 - v_D0) phi1(tau)` and `p = (w.b) e^{-mu tau} phi2/phi1 - |w|^2`,
    /// which has the sign of `rho'` (`rho' = 2 phi1 p / phi2^3` up to a positive factor).
    fn rho_slope(&self, tau: f64) -> (f64, f64, f64) {
        let a = self.attacker.position - self.defender.position;
        let b = self.attacker.velocity - self.defender.velocity;
        let p = crate::kinematics::phi(self.mu, tau);
        let w = a + b * p.phi1;
        let ww = w.norm_squared();
        let r = if p.phi1 > 0.0 { p.phi2 / p.phi1 } else { 0.0 };
        let wb = w.dot(&b) * p.decay;
        (wb * r - ww, wb.abs() * r + ww, w.norm())
    }

    /// `|c_A - c_D| - rho0 phi2` at tau (the sign of `rho - rho0`).
    fn rho_minus(&self, tau: f64, rho0: f64) -> f64 {
        let a = self.attacker.position - self.defender.position;
        let b = self.attacker.velocity - self.defender.velocity;
        let p = crate::kinematics::phi(self.mu, tau);
        (a + b * p.phi1).norm() - rho0 * p.phi2
    }

    /// The profile of `T*(u)` for tangencies up to `t_end` (see [`TangencyProfile`]).
    ///
    /// The sign of `rho'` is scanned with a certified bound: on `[t0, t1]`,
    /// `|p'| <= e^{-mu t0} ((|b|^2 e^{-mu t0} + mu W |b|) r(t1) + 3 W |b|)` with
    /// `W = |a| + |b| phi1(t1)` and `r = phi2/phi1` (increasing, `0 <= r' <= 1` because
    /// `e^x - 1 - x >= 0`), so an interval with `p(t0) + p(t1) + L (t1 - t0) < 0` has no
    /// critical point. The first evaluated `p > 0` proves the bump; its two ends are then
    /// single sign changes, refined by bisection on their signs.
    pub fn tangency_profile(&self, t_end: f64) -> TangencyProfile {
        let b = self.attacker.velocity - self.defender.velocity;
        let a = self.attacker.position - self.defender.position;
        let (bn, an, mu) = (b.norm(), a.norm(), self.mu);
        let none = TangencyProfile {
            bump: None,
            certified: true,
        };
        if !(t_end > 0.0) || bn == 0.0 || an == 0.0 {
            // b = 0: rho = |a| / phi2 is strictly decreasing; a = 0: rho = |b| phi1/phi2 too
            return none;
        }
        let tol = 64.0 * f64::EPSILON;
        let mut stack: Vec<(f64, f64, f64, f64)> = Vec::with_capacity(64);
        let (p0, _, _) = self.rho_slope(0.0);
        let (p1, s1, _) = self.rho_slope(t_end);
        if p1 > tol * s1 {
            return self.bump_from(t_end);
        }
        stack.push((0.0, p0, t_end, p1));
        let mut budget = PROFILE_BUDGET;
        let mut certified = true;
        while let Some((t0, f0, t1, f1)) = stack.pop() {
            let ph1 = crate::kinematics::phi(mu, t1);
            let e0 = (-mu * t0).exp();
            let w = an + bn * ph1.phi1;
            let r1 = if ph1.phi1 > 0.0 {
                ph1.phi2 / ph1.phi1
            } else {
                0.0
            };
            let lip = e0 * ((bn * bn * e0 + mu * w * bn) * r1 + 3.0 * w * bn);
            if f0 + f1 + lip * (t1 - t0) < 0.0 {
                continue;
            }
            let tm = 0.5 * (t0 + t1);
            if budget == 0 || !(tm > t0 && tm < t1) {
                certified = false;
                continue;
            }
            budget -= 1;
            let (fm, sm, _) = self.rho_slope(tm);
            if fm > tol * sm {
                return self.bump_from(tm);
            }
            if fm >= -tol * sm {
                certified = false; // rho' zero to rounding: a bump about to appear
                continue;
            }
            // left half examined first: the stack pops the last push
            stack.push((tm, fm, t1, f1));
            stack.push((t0, f0, tm, fm));
        }
        TangencyProfile {
            bump: None,
            certified,
        }
    }

    /// The bump of `rho` given one time `tp` with `rho'(tp) > 0`: each of its ends is the
    /// only sign change of a continuous function on its bracket, refined by bisection on
    /// signs to the rounding width of t.
    fn bump_from(&self, tp: f64) -> TangencyProfile {
        let slope = |t: f64| self.rho_slope(t).0 > 0.0;
        let rho = |t: f64| self.rho_slope(t).2 / crate::kinematics::phi(self.mu, t).phi2;
        // tau_m: the only sign change of rho' on (0, tp), - to +
        let tau_m = bisect(0.0, tp, slope);
        let rho_m = rho(tau_m);
        // tau_M: the only sign change of rho' after tp, + to - (rho' < 0 for large tau)
        let tau_big_m = bisect_outward(tp, |t| !slope(t));
        // tau_r: rho > rho_m on (tau_m, tau_r), < rho_m after (rho -> 0)
        let tau_r = bisect_outward(tp, |t| self.rho_minus(t, rho_m) <= 0.0);
        TangencyProfile {
            bump: Some(Bump {
                tau_m,
                tau_r,
                rho_m,
                tau_big_m,
                rho_big_m: rho(tau_big_m),
            }),
            certified: true,
        }
    }

    /// The profile over the range that matters for thrusts up to `u_A (1 + margin)`: up to
    /// the last internal tangency with that thrust (after it the defender's disk holds the
    /// attacker's for good, and `rho` stays below every level that matters).
    pub fn full_profile(&self) -> TangencyProfile {
        let ud = self.defender.max_accel;
        let u_hi = (self.attacker.max_accel * (1.0 + NEAR_JUMP_MARGIN))
            .min(0.5 * (ud + self.attacker.max_accel));
        let r = self.tangency_times(Tangency::Internal, u_hi);
        self.tangency_profile(r.t[r.count as usize - 1])
    }

    /// Whether a pair of internal tangencies of the full-thrust isochrones exists (a brief
    /// tangency before the attacker's disk leaves the defender's again), or appears or
    /// vanishes with the attacker's thrust changed by the relative margin
    /// [`NEAR_JUMP_MARGIN`]: then T*, and with it the value, can jump along play. An
    /// uncertified profile counts as near a jump.
    pub fn near_t_star_jump(&self, profile: &TangencyProfile) -> bool {
        if !profile.certified {
            return true;
        }
        let Some(b) = profile.bump else {
            return false;
        };
        let ud = self.defender.max_accel;
        let k_lo = ud - self.attacker.max_accel * (1.0 + NEAR_JUMP_MARGIN);
        let k_hi = ud - self.attacker.max_accel * (1.0 - NEAR_JUMP_MARGIN);
        b.rho_m <= k_hi && b.rho_big_m >= k_lo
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

    /// Dense-sampling reference of `rho = |c_A - c_D| / phi2` (no code of the profile).
    fn rho_sampled(g: &GameState, t: f64) -> f64 {
        let (ca, _) = g.attacker.isochrone(g.mu, t);
        let (cd, _) = g.defender.isochrone(g.mu, t);
        (ca - cd).norm() / phi(g.mu, t).phi2
    }

    #[test]
    fn profile_bump_matches_dense_sampling() {
        let mut seed: u64 = 7;
        let mut r = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64) / ((1u64 << 53) as f64)
        };
        let (mut bumps, mut flat) = (0, 0);
        for n in 0..3000 {
            let mu = [0.0, 0.3, 1.0, 3.0][n % 4];
            let g = GameState {
                attacker: Player::new(
                    [4.0 * r() - 2.0, 4.0 * r() - 2.0],
                    [3.0 * r() - 1.5, 3.0 * r() - 1.5],
                    1.0,
                ),
                defender: Player::new(
                    [4.0 * r() - 2.0, 4.0 * r() - 2.0],
                    [3.0 * r() - 1.5, 3.0 * r() - 1.5],
                    2.0,
                ),
                mu,
            };
            let t_end = 6.0;
            let prof = g.tangency_profile(t_end);
            // local minima of rho on a fine grid of (0, t_end]
            let m = 6000;
            let ts: Vec<f64> = (1..=m).map(|i| t_end * i as f64 / m as f64).collect();
            let rho: Vec<f64> = ts.iter().map(|&t| rho_sampled(&g, t)).collect();
            let minima: Vec<usize> = (1..m - 1)
                .filter(|&i| rho[i] < rho[i - 1] && rho[i] <= rho[i + 1])
                .collect();
            assert!(
                minima.len() <= 1,
                "more than one local minimum of rho: {g:?}"
            );
            match (prof.bump, minima.first()) {
                (Some(b), Some(&i)) => {
                    bumps += 1;
                    assert!(
                        (b.tau_m - ts[i]).abs() <= 2.0 * t_end / m as f64,
                        "{g:?}: {b:?} vs {}",
                        ts[i]
                    );
                    assert!(b.rho_m <= rho[i] * (1.0 + 1e-12), "{g:?}");
                    // the sampled minimum is above the true one by at most a step's change
                    let step = (rho[i - 1] - rho[i]).abs().max((rho[i + 1] - rho[i]).abs());
                    assert!(rho[i] - b.rho_m <= step + 1e-12 * rho[i], "{g:?}");
                    assert!(
                        b.tau_big_m > b.tau_m && b.tau_r > b.tau_big_m && b.rho_big_m >= b.rho_m
                    );
                    assert!((rho_sampled(&g, b.tau_r) - b.rho_m).abs() <= 1e-9 * b.rho_m);
                }
                (None, None) => flat += 1,
                (Some(b), None) => {
                    // a bump the grid cannot see: shallower than one grid step
                    assert!(
                        b.rho_big_m - b.rho_m < 1e-6 * b.rho_m || b.tau_m < t_end / m as f64,
                        "{g:?}: {b:?}"
                    );
                }
                (None, Some(&i)) => {
                    // missed only if the scan could not certify its absence
                    assert!(
                        !prof.certified,
                        "{g:?}: sampled minimum at {} missed",
                        ts[i]
                    );
                }
            }
        }
        assert!(bumps > 50 && flat > 50, "{bumps} {flat}");
    }
}
