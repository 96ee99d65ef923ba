//! Certified isolation of the roots of the one root family the paper needs
//! (docs/theory: How the roots are isolated):
//!
//! ```text
//! F(t) = |a + b phi1(t)|^2 - (k phi2(t))^2,    t >= 0
//! ```
//!
//! Reaching times (a = x0 - x, b = v0, k = u), external tangency (k = u_A + u_D) and
//! internal tangency (k = u_D - u_A) are all roots of F.
//!
//! # The structure argument
//! Write `H = -F` and change variable to `s = phi1(t)` (increasing in t). `|a + b s|^2` is
//! quadratic in s and `phi2 = psi(s)` with `psi', psi'', psi''' >= 0`, so
//! `H_ss / 2 = k^2 e^{2 mu t}(phi1^2 + phi2) - |b|^2` is increasing in t, starting at
//! `-|b|^2`. Hence
//! 1. `H_ss` has exactly one zero `t2` (the root of the monotone [`Shape::g2`]);
//! 2. `H_s` decreases on `[0, t2]` and increases after, starting at `-2 a.b`: H has at most
//!    two critical points `c1 < t2 < c2`, and none before `t2` when `a.b >= 0`;
//! 3. H is monotone between consecutive critical points, `H(0) = -|a|^2 <= 0`, and H > 0
//!    beyond the closed-form horizon of [`Shape::horizon`]: at most three roots, each
//!    bracketed alone in its own monotone piece.
//!
//! Each bracketed root is refined by a safeguarded Newton iteration to full double
//! precision. Where H is zero to rounding at a critical point, the double root is reported
//! twice, so near-double roots come in pairs or not at all: the decision that a pair exists
//! is one sign test at one critical point, never two independent searches.
//!
//! Only the signs of `H_s` and `H_ss` matter; they are evaluated in overflow-free forms
//! ([`Shape::g1`], [`Shape::g2`]) in the variable t (s crowds against `1/mu`).

use crate::error::MAX_MAGNITUDE;
use crate::kinematics::{phi, Phi, Vec2};

const EPS: f64 = f64::EPSILON;
/// Relative width under which `H` at a critical point counts as zero (a double root).
const DOUBLE_ROOT_TOL: f64 = 16.0 * EPS;
const MAX_ITER: usize = 200;
/// Halvings after [`MAX_ITER`]: more than any bracket of doubles needs (2046 exponents and
/// 53 mantissa bits).
const BISECTION_LIMIT: usize = 2200;
/// Below this, `|a|`, `|b| t` and `k t^2` (each at most 1e150 in the accepted range, or
/// this) keep `F` and its squares far from overflow (see [`Shape::evaluable`]).
const OVERFLOW_FREE: f64 = 1e153;
/// Offsets `|x - x0|` below this are solved on a rescaled family (see [`Shape::roots`]).
const TINY_OFFSET: f64 = 1e-140;
/// A first Newton step of the warm start below this fraction of t has its certified stop
/// tried at once (the Newton error after it, about `C d^2`, is then near rounding).
const QUICK_TRY: f64 = 1.0 / 134_217_728.0; // 2^-27

/// The part of a root family shared by many values of `a` (one player, many points).
#[derive(Clone, Copy, Debug)]
pub struct Shape {
    pub b: Vec2,
    pub k: f64,
    pub mu: f64,
    bb: f64,
    bn: f64,
    /// The zero of `H_ss` (the cusp time `t_u` when the family is a reaching-time family).
    pub t2: f64,
    p_t2: Phi,
}

/// Roots of one family member, ascending; unused slots are NaN. `count` is 1 or 3.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Roots {
    pub t: [f64; 3],
    pub count: u8,
}

impl Roots {
    fn one(t: f64) -> Self {
        Roots {
            t: [t, f64::NAN, f64::NAN],
            count: 1,
        }
    }

    fn three(t1: f64, t2: f64, t3: f64) -> Self {
        Roots {
            t: [t1, t2, t3],
            count: 3,
        }
    }

    pub fn as_slice(&self) -> &[f64] {
        &self.t[..self.count as usize]
    }

    /// The paper's index j of root `i` (0 for a single root, 1, 2, 3 for three).
    pub fn index(&self, i: usize) -> u8 {
        if self.count == 1 {
            0
        } else {
            i as u8 + 1
        }
    }

    /// Whether root `i` is an entering root (F goes + to -: j in {0, 1, 3}).
    pub fn is_entering(&self, i: usize) -> bool {
        self.index(i) != 2
    }
}

/// Warm-start hints carried from one point to its neighbour (initial guesses only: every
/// answer is still bracketed and certified).
#[derive(Clone, Copy, Debug)]
pub struct Hint {
    single: f64,
    /// the single root before `single` (for a linear prediction along a row of points)
    single_prev: f64,
    /// the one before `single_prev` (a quadratic prediction)
    single_prev2: f64,
    crit: [f64; 2],
    triple: [f64; 3],
}

impl Default for Hint {
    fn default() -> Self {
        Hint {
            single: f64::NAN,
            single_prev: f64::NAN,
            single_prev2: f64::NAN,
            crit: [f64::NAN; 2],
            triple: [f64::NAN; 3],
        }
    }
}

impl Hint {
    /// Guess of the next single root (neighbouring points of a grid row): the quadratic
    /// extrapolation of the last three where it agrees with the linear one of the last two
    /// to 1 %, else the linear one, else the last root. Only a starting point: every root
    /// is still bracketed and certified, so a poor guess costs evaluations, never
    /// correctness.
    #[inline]
    fn guess_single(&self) -> f64 {
        let near =
            |p: f64| p.is_finite() && p > 0.0 && (p - self.single).abs() <= 0.25 * self.single;
        let linear = 2.0 * self.single - self.single_prev;
        let quadratic = 3.0 * (self.single - self.single_prev) + self.single_prev2;
        if near(quadratic) && near(linear) && (quadratic - linear).abs() <= 0.01 * self.single {
            quadratic
        } else if near(linear) {
            linear
        } else {
            self.single
        }
    }

    #[inline]
    fn set_single(&mut self, t: f64) {
        self.single_prev2 = self.single_prev;
        self.single_prev = self.single;
        self.single = t;
    }
}

/// One evaluation of the family member at t.
#[derive(Clone, Copy, Debug)]
struct Eval {
    /// `H = (k phi2)^2 - |d|^2` with `d = a + b phi1`
    h: f64,
    /// rounding scale of `h`: the squares, and the cancellation in `d = a + b phi1`
    /// (its rounding is about `eps (|a| + |b| phi1)`, which for fast players is far above
    /// `eps |d|`; docs/theory: What double precision can decide)
    scale: f64,
}

/// The final bracket `[lo, hi]` of the point where `right` turns true (false at `lo`, true
/// at `hi`, one change), halved until its midpoint is no double strictly inside: the
/// crate's one plain bisection (the in-step event times of the simulation, the turning
/// points of the `T*` profile). The caller takes the end it needs (`hi`: `right` holds
/// there) or the midpoint.
pub fn bisect_bracket(mut lo: f64, mut hi: f64, right: impl Fn(f64) -> bool) -> (f64, f64) {
    loop {
        let m = 0.5 * (lo + hi);
        if !(m > lo && m < hi) {
            return (lo, hi);
        }
        if right(m) {
            hi = m;
        } else {
            lo = m;
        }
    }
}

/// Safeguarded Newton on a function with exactly one sign change in `[lo, hi]`.
/// `f` returns `(value, derivative)` from the kinematics at t (of damping `mu`); `s_lo`
/// is the sign of the value on the left.
/// A Newton step that leaves the bracket is replaced by the secant of the bracket ends
/// (an end whose value is unknown is evaluated first); every third step after the sixth
/// is a bisection, so the bracket always shrinks geometrically.
///
/// Stops when the bracket or the step reaches rounding, or (with `early`, for simple
/// roots of monotone pieces far from a double root) when two consecutive Newton steps
/// `d_old`, `d` show quadratic convergence and the predicted error of the last one,
/// `d^3 / d_old^2` (from `d ~ C d_old^2`), is below a quarter of an ulp of the result.
/// Every stop but a narrow bracket is then checked by [`sign_change_around`].
#[inline]
fn refine(
    mu: f64,
    f: impl Fn(&Phi) -> (f64, f64),
    lo: f64,
    hi: f64,
    s_lo: f64,
    guess: f64,
    early: bool,
) -> f64 {
    refine_known(mu, f, (lo, f64::NAN), (hi, f64::NAN), s_lo, guess, early)
}

/// Whether `f` changes sign around `x` (docs/theory: Certified stops): the sign `s_lo`
/// (or zero) a rounding width `4 eps |x|` to the left of `x` and the other sign (or zero)
/// as far to its right. `(t, p)` is an evaluated point and its kinematics: the two
/// neighbours are evaluated from `p` by [`Phi::shifted`] (the exact addition formulas,
/// no exponential) where `x` is close to `t`, directly otherwise. With `t_left` (the
/// value at t had the sign `s_lo`) and `t` within the width left of `x`, `t` itself is the
/// left end.
#[inline]
fn sign_change_around(
    mu: f64,
    sign: &impl Fn(&Phi) -> f64,
    x: f64,
    (t, p): (f64, &Phi),
    s_lo: f64,
    t_left: bool,
) -> bool {
    let d = 4.0 * EPS * x.abs().max(f64::MIN_POSITIVE);
    let at = |y: f64| match p.shifted(mu, t, y - t) {
        Some(q) => sign(&q),
        None => sign(&phi(mu, y)),
    };
    // a NaN sign (an evaluation beyond the doubles) certifies nothing
    let left = |v: f64| !v.is_nan() && (v == 0.0 || (v > 0.0) == (s_lo > 0.0));
    let right = |v: f64| !v.is_nan() && (v == 0.0 || (v > 0.0) != (s_lo > 0.0));
    let left_ok = (t_left && t <= x && t >= x - d) || left(at(x - d));
    left_ok && right(at(x + d))
}

/// [`refine`] with the function values at the bracket ends where known (NaN if not),
/// so that the secant fallback is available from the first step.
#[inline]
fn refine_known(
    mu: f64,
    f: impl Fn(&Phi) -> (f64, f64),
    (mut lo, mut f_lo): (f64, f64),
    (mut hi, mut f_hi): (f64, f64),
    s_lo: f64,
    guess: f64,
    mut early: bool,
) -> f64 {
    // A stop is accepted only when it is certified (docs/theory: Certified stops): a bracket of verified
    // signs at the rounding width, or a Newton result whose neighbours a few ulps away
    // show the sign change. A Newton result that fails the check sends the iteration
    // on, without the early stop.
    let left = |v: f64| (v > 0.0) == (s_lo > 0.0);
    let mut t = if guess >= lo && guess <= hi {
        guess
    } else {
        0.5 * (lo + hi)
    };
    let mut d_old = f64::INFINITY;
    for iter in 0..MAX_ITER {
        let p = phi(mu, t);
        let (v, dv) = f(&p);
        if v == 0.0 {
            return t;
        }
        let t_left = left(v);
        if t_left {
            lo = t;
            f_lo = v;
        } else {
            hi = t;
            f_hi = v;
        }
        if hi - lo <= 4.0 * EPS * hi.abs() {
            return t; // an end of a bracket of verified signs at the rounding width
        }
        let verified = |x: f64| sign_change_around(mu, &|q: &Phi| f(q).0, x, (t, &p), s_lo, t_left);
        let newton = t - v / dv;
        if (newton - t).abs() <= 2.0 * EPS * t.abs() {
            // the Newton correction is below rounding: t is the root to full precision
            let x = if newton >= lo && newton <= hi {
                newton
            } else {
                t
            };
            if verified(x) {
                return x;
            }
            early = false;
        }
        let (next, is_newton) = if iter >= 6 && iter % 3 == 0 {
            (0.5 * (lo + hi), false)
        } else if newton > lo && newton < hi {
            (newton, true)
        } else if f_lo.is_nan() {
            (lo, false) // learn the end value: the secant needs it
        } else if f_hi.is_nan() {
            (hi, false)
        } else {
            let secant = lo - f_lo * (hi - lo) / (f_hi - f_lo);
            (
                if secant > lo && secant < hi {
                    secant
                } else {
                    0.5 * (lo + hi)
                },
                false,
            )
        };
        let d = (next - t).abs();
        if is_newton && d <= 4.0 * EPS * next.abs() {
            if verified(next) {
                return next;
            }
            early = false;
        }
        if early && is_newton {
            if d_old.is_finite()
                && d < 1e-3 * d_old
                && d * d * d <= 0.25 * EPS * next.abs() * d_old * d_old
            {
                if verified(next) {
                    return next;
                }
                early = false;
            }
            d_old = d;
        } else {
            d_old = f64::INFINITY;
        }
        t = next;
    }
    // Out of MAX_ITER: never an unverified value. Plain bisection on the verified bracket
    // ends in at most ~2100 halvings for any bracket of doubles (exponent range plus
    // mantissa), at the rounding width or at adjacent doubles.
    for _ in 0..BISECTION_LIMIT {
        let mid = 0.5 * (lo + hi);
        if hi - lo <= 4.0 * EPS * hi.abs() || mid <= lo || mid >= hi {
            return mid;
        }
        let v = f(&phi(mu, mid)).0;
        if v == 0.0 {
            return mid;
        }
        if left(v) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    f64::NAN // unreachable: the halvings above always reach adjacent doubles
}

impl Shape {
    /// Prepares the family `|a + b phi1|^2 - (k phi2)^2` for many `a`. Requires finite
    /// `b`, `k > 0` and `mu >= 0` (checked by the callers).
    pub fn new(b: Vec2, k: f64, mu: f64) -> Shape {
        let bb = b.norm_squared();
        let mut s = Shape {
            b,
            k,
            mu,
            bb,
            bn: bb.sqrt(),
            t2: 0.0,
            p_t2: phi(mu, 0.0),
        };
        s.t2 = s.solve_t2();
        s.p_t2 = phi(mu, s.t2);
        s
    }

    /// `k^2 (phi1^2 + phi2) - |b|^2 e^{-2 mu t}`: the sign of `H_ss`, increasing in t,
    /// with its t-derivative.
    #[inline]
    fn g2(&self, p: &Phi) -> (f64, f64) {
        let kk = self.k * self.k;
        let ee = p.decay * p.decay;
        (
            kk * (p.phi1 * p.phi1 + p.phi2) - self.bb * ee,
            kk * p.phi1 * (2.0 * p.decay + 1.0) + 2.0 * self.mu * self.bb * ee,
        )
    }

    fn solve_t2(&self) -> f64 {
        if self.bb == 0.0 {
            return 0.0;
        }
        // mu = 0: k^2 (3/2) t^2 = |b|^2 exactly.
        let t0 = self.bn / (self.k * 1.5f64.sqrt());
        if self.mu == 0.0 {
            return t0;
        }
        let mut hi = t0;
        while self.g2(&phi(self.mu, hi)).0 <= 0.0 {
            hi *= 2.0;
        }
        refine(self.mu, |p| self.g2(p), 0.0, hi, -1.0, t0, false)
    }

    /// A time after which H > 0 for good: the certificate `k phi2 - |b| phi1 - |a| > 0`
    /// (once positive it stays positive: its derivative `k phi1 - |b| e^{-mu t}` increases).
    /// Starts from the exact undamped bound and doubles, never beyond the closed form
    /// `(mu/k)(|a| + |b|/mu) + 2/mu` (docs/theory: Horizon).
    fn horizon(&self, an: f64) -> f64 {
        let k = self.k;
        let t0 = (self.bn + (self.bb + 2.0 * k * an).sqrt()) / k;
        let cap = if self.mu > 0.0 {
            (self.mu / k) * (an + self.bn / self.mu) + 2.0 / self.mu
        } else {
            f64::INFINITY
        };
        let mut t = (t0 * 1.01).max(f64::MIN_POSITIVE);
        while t < cap {
            let p = phi(self.mu, t);
            if k * p.phi2 - self.bn * p.phi1 - an > 0.0 {
                return t;
            }
            t *= 2.0;
        }
        cap
    }

    #[inline]
    fn eval(&self, a: &Vec2, t: f64) -> Eval {
        let p = phi(self.mu, t);
        let d = a + self.b * p.phi1;
        let r = self.k * p.phi2;
        let dd = d.norm_squared();
        let cancel = 2.0 * dd.sqrt() * (a.norm() + self.bn * p.phi1);
        Eval {
            h: r * r - dd,
            scale: r * r + dd + cancel,
        }
    }

    /// `g = k phi2 - |d|` (the sign of H) and its t-derivative, for Newton, from the
    /// kinematics `p` at t.
    #[inline]
    fn g_at(&self, a: &Vec2, p: &Phi) -> (f64, f64) {
        let d = a + self.b * p.phi1;
        let dn = d.norm();
        let ddot = if dn > 0.0 {
            d.dot(&self.b) / dn
        } else {
            -self.bn
        };
        (self.k * p.phi2 - dn, self.k * p.phi1 - ddot * p.decay)
    }

    /// `(k phi2)^2 - |d|^2`: H itself, with the sign of [`Shape::g_at`] and no square root
    /// (for the sign checks of the certified stops).
    #[inline]
    fn h_sign(&self, a: &Vec2, p: &Phi) -> f64 {
        let d = a + self.b * p.phi1;
        let r = self.k * p.phi2;
        r * r - d.norm_squared()
    }

    /// `k^2 phi1 phi2 - e^{-mu t} (a + b phi1) . b`: the sign of `H_s`, and its
    /// t-derivative, from the kinematics `p` at t.
    #[inline]
    fn g1_at(&self, ab: f64, p: &Phi) -> (f64, f64) {
        let kk = self.k * self.k;
        let inner = ab + self.bb * p.phi1;
        (
            kk * p.phi1 * p.phi2 - p.decay * inner,
            kk * (p.decay * p.phi2 + p.phi1 * p.phi1) + self.mu * p.decay * inner
                - p.decay * p.decay * self.bb,
        )
    }

    /// Sign of `H_s` at `t2` from the cached kinematics (no exponential).
    #[inline]
    fn g1_at_t2(&self, ab: f64) -> f64 {
        let p = &self.p_t2;
        self.k * self.k * p.phi1 * p.phi2 - p.decay * (ab + self.bb * p.phi1)
    }

    /// The single root when H has one sign change on `[lo, inf)` with `H(lo) <= 0`.
    fn single(&self, a: &Vec2, lo: f64, guess: f64) -> f64 {
        let guess = if guess.is_finite() {
            guess
        } else {
            self.cold_guess(a, lo)
        };
        self.last_crossing(
            |p| self.g_at(a, p),
            |p| self.h_sign(a, p),
            lo,
            guess,
            a.norm(),
            true,
        )
    }

    /// A starting point for the last root of H after `lo` when no hint is known, from the
    /// structure of the motion (only a guess: the root is still bracketed and certified).
    /// A fast player (`R = mu |v0| / u` large) reaches the points near its coasting path
    /// when the disk centre `x0 + v0 phi1` passes them, at `phi1 = -a.b / |b|^2`; far
    /// points, after the centre has come to rest at `x0 + v0 / mu`, at the terminal-speed
    /// asymptote `mu |a + b / mu| / k + 1 / mu`; `(|b| + sqrt(|b|^2 + 2 k |a|)) / k` bounds
    /// the root of the undamped player. The midpoint of `[lo, horizon]` is about `R / mu`,
    /// far from roots near `ln(R) / mu`.
    fn cold_guess(&self, a: &Vec2, lo: f64) -> f64 {
        let undamped = (self.bn + (self.bb + 2.0 * self.k * a.norm()).sqrt()) / self.k;
        let mut guess = undamped;
        if self.mu > 0.0 {
            let far = self.mu * (a + self.b / self.mu).norm() / self.k + 1.0 / self.mu;
            guess = guess.min(far);
        }
        let coast = self.coast_time(a.dot(&self.b));
        if coast > lo {
            guess = guess.min(coast);
        }
        if guess.is_finite() && guess > lo {
            guess
        } else {
            f64::NAN
        }
    }

    /// `sqrt(2 H(c) / |H''(c)|)`: the half distance between the two roots around a local
    /// maximum `c` of H where `H(c) = h > 0`, from the quadratic model of H there (a guess).
    fn half_width(&self, a: &Vec2, c: f64, h: f64) -> f64 {
        let p = phi(self.mu, c);
        let d = a + self.b * p.phi1;
        let kk = self.k * self.k;
        let h2 = 2.0 * kk * (p.phi1 * p.phi1 + p.phi2 * p.decay)
            - 2.0 * self.bb * p.decay * p.decay
            + 2.0 * self.mu * p.decay * d.dot(&self.b);
        (2.0 * h / h2.abs()).sqrt()
    }

    /// When the coasting centre `x0 + v0 phi1(t)` passes nearest the point (`phi1 =
    /// -a.b / |b|^2`), NaN if never: near the local maximum `c1` of H for a fast player.
    fn coast_time(&self, ab: f64) -> f64 {
        let s = -ab / self.bb;
        if !(s > 0.0) {
            return f64::NAN;
        }
        if self.mu == 0.0 {
            return s;
        }
        if self.mu * s < 1.0 {
            -(-self.mu * s).ln_1p() / self.mu
        } else {
            f64::NAN
        }
    }

    /// A guess of the local minimum `c2 > t2` of H: the zero of `H_s` with `phi1` at its
    /// limit `1 / mu`, `e^{mu t} (mu t - 1) = mu^3 (a.b + |b|^2 / mu) / k^2`, solved by
    /// the asymptotic expansion of Lambert's W (for mu = 0, the cubic `k^2 t^3 / 2 =
    /// a.b + |b|^2 t` by fixed-point steps). NaN where it is not after `t2`.
    fn minimum_guess(&self, ab: f64) -> f64 {
        let kk = self.k * self.k;
        let t = if self.mu == 0.0 {
            let mut t = self.t2;
            for _ in 0..4 {
                t = (2.0 * (ab + self.bb * t) / kk).max(0.0).cbrt();
            }
            t
        } else {
            let z = self.mu * self.mu * (self.mu * ab + self.bb) / (std::f64::consts::E * kk);
            let w = if z > std::f64::consts::E {
                let (l1, l2) = (z.ln(), z.ln().ln());
                l1 - l2 + l2 / l1
            } else if z > 0.0 {
                z / (1.0 + z)
            } else {
                f64::NAN
            };
            (1.0 + w) / self.mu
        };
        if t.is_finite() && t > self.t2 {
            t
        } else {
            f64::NAN
        }
    }

    /// The zero of `f` on `[lo, inf)` where `f` has exactly one sign change, from - to +,
    /// and tends to +inf; positive beyond `horizon(an)` when `past_horizon` (H itself),
    /// otherwise (H_s) the bracket is doubled from the horizon until `f > 0`. Any `hi > lo`
    /// with `f(hi) > 0` brackets the zero, so a few Newton steps from the left of a warm
    /// guess usually find the bracket without the horizon (a few evaluations of its own).
    fn last_crossing(
        &self,
        f_at: impl Fn(&Phi) -> (f64, f64),
        sign_at: impl Fn(&Phi) -> f64,
        mut lo: f64,
        guess: f64,
        an: f64,
        past_horizon: bool,
    ) -> f64 {
        let f = |t: f64| f_at(&phi(self.mu, t));
        let mut f_lo = f64::NAN;
        let mut early = past_horizon;
        if guess.is_finite() && guess > lo {
            let mut t = guess;
            let mut d_old = f64::INFINITY;
            for _ in 0..3 {
                let p = phi(self.mu, t);
                let (v, dv) = f_at(&p);
                if v == 0.0 {
                    return t;
                }
                if !(v.is_finite() && dv.is_finite()) {
                    break; // overflow far from the root: the certified bracket below
                }
                // the a-posteriori stop of `refine` (quadratic convergence, predicted
                // error below a quarter ulp), for simple roots of H only; accepted only
                // on a verified narrow bracket around it (docs/theory: Certified stops)
                let d = (v / dv).abs();
                let next = t - v / dv;
                let quadratic = d_old.is_finite()
                    && d < 1e-3 * d_old
                    && d * d * d <= 0.25 * EPS * next * d_old * d_old;
                // a first step already below QUICK_TRY: a warm guess this close to a simple
                // root leaves a Newton error near rounding, so the check is tried at once
                // (a failed try costs two evaluations without exponentials, and goes on)
                let quick = d_old.is_infinite() && next.is_finite() && d <= QUICK_TRY * next;
                if early && next > lo && (quadratic || quick) {
                    if sign_change_around(self.mu, &sign_at, next, (t, &p), -1.0, v < 0.0) {
                        return next;
                    }
                    // a failed quadratic test ends the early stops; a failed quick try only
                    // skips itself (the later steps may still stop early, each checked)
                    early = quick;
                }
                d_old = d;
                if v > 0.0 {
                    return refine_known(
                        self.mu,
                        &f_at,
                        (lo, f_lo),
                        (t, v),
                        -1.0,
                        t - v / dv,
                        early,
                    );
                }
                lo = t;
                f_lo = v;
                if next - t <= 2.0 * EPS * t {
                    // converged from the left: f(t) < 0 is verified, the right side is
                    // checked a rounding width away (or g not increasing here: fall back)
                    if next >= t && sign_change_around(self.mu, &sign_at, t, (t, &p), -1.0, true) {
                        return t;
                    }
                    break;
                }
                if !(next > t) {
                    break;
                }
                t = next;
            }
        }
        let mut hi = self.horizon(an).max(lo);
        if !past_horizon {
            while f(hi).0 <= 0.0 && hi < f64::MAX / 4.0 {
                lo = hi;
                hi *= 2.0;
                f_lo = f64::NAN;
            }
        }
        // Cold start from the middle of the certified bracket.
        refine_known(
            self.mu,
            &f_at,
            (lo, f_lo),
            (hi, f64::NAN),
            -1.0,
            0.5 * (lo + hi),
            early,
        )
    }

    fn is_zero(e: &Eval) -> bool {
        e.h.abs() <= DOUBLE_ROOT_TOL * e.scale
    }

    /// All roots in `t >= 0` of `|a + b phi1|^2 - (k phi2)^2`, certified.
    pub fn roots(&self, a: Vec2, hint: &mut Hint) -> Roots {
        let mut r = self.roots_in_range(a, hint);
        for i in 0..r.count as usize {
            if !self.evaluable(&a, r.t[i]) {
                r.t[i] = f64::INFINITY;
            }
        }
        r
    }

    /// Whether F is evaluated without overflow at the root t (`k phi2 = |a + b phi1|` and
    /// their squares finite), so that its signs certify t. Beyond that range (roots above
    /// about 1e154 time units for the slowest players of the accepted range) a root is
    /// reported as inf, like a root beyond the doubles, never as a number the evaluation
    /// could not check. Two multiplications for every ordinary root.
    #[inline]
    fn evaluable(&self, a: &Vec2, t: f64) -> bool {
        if t.is_infinite()
            || (t <= OVERFLOW_FREE
                && self.bn * t <= OVERFLOW_FREE
                && self.k * t * t <= OVERFLOW_FREE)
        {
            return true;
        }
        let p = phi(self.mu, t);
        let e = self.eval(a, t);
        e.scale.is_finite() && p.phi2.is_finite()
    }

    /// [`Shape::roots`] before the check of [`Shape::evaluable`].
    fn roots_in_range(&self, a: Vec2, hint: &mut Hint) -> Roots {
        // exactly x = x0 (not `|a|^2 == 0`, which underflows for |a| < 1.5e-162)
        if a.x == 0.0 && a.y == 0.0 {
            if self.bb == 0.0 {
                return Roots::one(0.0);
            }
            // x = x0 of a moving player: t1 = t2 = 0 (on B_I), t3 the positive root.
            // g < 0 just after 0 (|b| t beats k t^2 / 2), so the bracket starts at 0+.
            let t3 = self.single(&a, 0.0, hint.triple[2]);
            hint.triple = [0.0, 0.0, t3];
            return Roots::three(0.0, 0.0, t3);
        }
        let an = a.amax();
        if an < TINY_OFFSET {
            // |a|^2 would lose digits to underflow. H is homogeneous of degree 2 in
            // (a, b, k) at fixed t, so the family scaled by a power of two (exact) has the
            // same roots; t2 depends on |b| / k only. The scale keeps |b| and k below
            // MAX_MAGNITUDE (at most 2^997: k >= MIN_ACCEL).
            let big = self.bn.max(self.k);
            let e = (1.0 / an)
                .log2()
                .floor()
                .min((MAX_MAGNITUDE / big).log2().floor());
            if e >= 1.0 {
                let s = 2f64.powi(e as i32);
                let scaled = Shape {
                    b: self.b * s,
                    k: self.k * s,
                    bb: self.bb * s * s,
                    bn: self.bn * s,
                    ..*self
                };
                return scaled.roots_off_x0(a * s, hint);
            }
        }
        self.roots_off_x0(a, hint)
    }

    /// [`Shape::roots`] for `a != 0`.
    fn roots_off_x0(&self, a: Vec2, hint: &mut Hint) -> Roots {
        let ab = a.dot(&self.b);
        if ab >= 0.0 || self.g1_at_t2(ab) >= 0.0 {
            // One critical point (a minimum) or none: exactly one root.
            let t = self.single(&a, 0.0, hint.guess_single());
            hint.set_single(t);
            return Roots::one(t);
        }
        // a.b < 0 and H_s(t2) < 0: a local maximum c1 in (0, t2), a local minimum c2 > t2.
        // Cheap certificate that H < 0 on all of [0, t2] (no exponential): there
        // k phi2 <= k phi2(t2), and |a + b s| over s in [0, phi1(t2)] is at least the distance
        // from -a to that segment. Then H < 0 up to c2 and the only root follows t2.
        let s_min = (-ab / self.bb).max(0.0).min(self.p_t2.phi1); // NaN-safe, unlike clamp
        let d_min = (a + self.b * s_min).norm_squared();
        let r_max = self.k * self.p_t2.phi2;
        let noise = 8.0 * EPS * (d_min + 2.0 * d_min.sqrt() * (a.norm() + self.bn * s_min));
        if r_max * r_max < d_min - noise {
            let t = self.single(&a, self.t2, hint.guess_single());
            hint.set_single(t);
            return Roots::one(t);
        }
        let c1_guess = if hint.crit[0].is_finite() {
            hint.crit[0]
        } else {
            self.coast_time(ab)
        };
        let c1 = refine(
            self.mu,
            |p| self.g1_at(ab, p),
            0.0,
            self.t2,
            1.0,
            c1_guess,
            false,
        );
        hint.crit[0] = c1;
        let e1 = self.eval(&a, c1);
        if e1.h < 0.0 && !Self::is_zero(&e1) {
            // H < 0 on [0, c2]: the only root follows the minimum.
            let t = self.single(&a, c1, hint.guess_single());
            hint.set_single(t);
            return Roots::one(t);
        }
        // H_s is increasing on [t2, inf) and tends to +inf: the minimum c2 always exists.
        // When c2 lies past the horizon, H(c2) > 0 and only t1 is a root.
        let c2_guess = if hint.crit[1].is_finite() {
            hint.crit[1]
        } else {
            self.minimum_guess(ab)
        };
        let c2 = self.last_crossing(
            |p| self.g1_at(ab, p),
            |p| self.g1_at(ab, p).0,
            self.t2,
            c2_guess,
            a.norm(),
            false,
        );
        let g_at = |p: &Phi| self.g_at(&a, p);
        let h_sign = |p: &Phi| self.h_sign(&a, p);
        hint.crit[1] = c2;
        let t3_guess = if hint.triple[2].is_finite() {
            hint.triple[2]
        } else {
            self.cold_guess(&a, c2)
        };
        let e2 = self.eval(&a, c2);
        let zero1 = Self::is_zero(&e1);
        let zero2 = Self::is_zero(&e2);
        let roots = match (zero1, zero2) {
            (true, true) => Roots::three(c1, 0.5 * (c1 + c2), c2),
            (true, false) => {
                // e2.h < e1.h ~ 0, so H(c2) < 0
                let t3 = self.last_crossing(g_at, h_sign, c2, t3_guess, a.norm(), true);
                Roots::three(c1, c1, t3)
            }
            (false, _) => {
                // H(c1) > 0 here. Cold guesses: the pair around the maximum of H, from its
                // curvature there (a tight pair for fast players).
                let (t1_guess, t2_guess) = if hint.triple[0].is_finite() {
                    (hint.triple[0], hint.triple[1])
                } else {
                    let half = self.half_width(&a, c1, e1.h);
                    (c1 - half, c1 + half)
                };
                let t1 = refine(self.mu, g_at, 0.0, c1, -1.0, t1_guess, false);
                if zero2 {
                    Roots::three(t1, c2, c2)
                } else if e2.h > 0.0 {
                    Roots::one(t1)
                } else {
                    let t2 = refine(self.mu, g_at, c1, c2, 1.0, t2_guess, false);
                    let t3 = self.last_crossing(g_at, h_sign, c2, t3_guess, a.norm(), true);
                    Roots::three(t1, t2, t3)
                }
            }
        };
        if roots.count == 3 {
            hint.triple = roots.t;
        } else {
            hint.set_single(roots.t[0]);
        }
        roots
    }

    /// F itself (positive outside the disk), for callers that need the value.
    pub fn f(&self, a: &Vec2, t: f64) -> f64 {
        -self.eval(a, t).h
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn out_of_iterations_still_gives_a_verified_root() {
        // a derivative that misleads Newton (steps of 1e-300) on a bracket of 1e300: the
        // interleaved halvings of MAX_ITER cannot reach the root, the bisection tail does
        let r = 1.2345;
        // mu = 0: phi1(t) = t exactly
        let f = |p: &Phi| ((p.phi1 - r).cbrt(), 1e300);
        let t = refine_known(0.0, f, (0.0, f64::NAN), (1e300, f64::NAN), -1.0, 5.0, false);
        assert!((t - r).abs() <= 8.0 * EPS * r, "{t}");
    }

    /// `(e^{-mu t}, phi1, phi2)` written here from the paper's definitions (Lemma 1), so
    /// that the sampling oracle shares nothing with the kinematics under test: `exp` and
    /// `expm1` where `mu t >= 0.05`, the Taylor series `t^k sum (-x)^n / (n + k)!` below
    /// (sixteen terms: below 1e-21 at x = 0.05).
    fn oracle_phi(mu: f64, t: f64) -> (f64, f64, f64) {
        let x = mu * t;
        if x < 0.05 {
            let (mut s1, mut s2) = (0.0, 0.0);
            for n in (0..16).rev() {
                let f1: f64 = (1..=n + 1).map(|i| i as f64).product();
                let f2 = f1 * (n + 2) as f64;
                s1 = s1 * -x + 1.0 / f1;
                s2 = s2 * -x + 1.0 / f2;
            }
            ((-x).exp(), t * s1, t * t * s2)
        } else {
            let p1 = -(-x).exp_m1() / mu;
            ((-x).exp(), p1, (t - p1) / mu)
        }
    }

    /// Dense-sampling reference: sign changes of F on a fine grid up to the horizon, each
    /// refined by bisection. Misses nearly-double pairs, so tests avoid the near-boundary band.
    /// `k phi2 - |a + b phi1|` and its t-derivative, written here from the paper's
    /// definitions (Lemma 1) so that the sampling oracle shares nothing with `Shape`.
    fn distance_gap(s: &Shape, a: &Vec2, t: f64) -> (f64, f64) {
        let (decay, phi1, phi2) = oracle_phi(s.mu, t);
        let d = a + s.b * phi1;
        let dn = d.norm();
        // d/dt |d| = (d . b) e^{-mu t} / |d|; d/dt k phi2 = k phi1
        let dd = if dn > 0.0 { d.dot(&s.b) / dn } else { 0.0 };
        (s.k * phi2 - dn, s.k * phi1 - dd * decay)
    }

    /// A time past every root: doubling from the undamped reaching time until the
    /// certificate `k phi2 - |b| phi1 - |a| > 0` of docs/theory: Horizon holds (it is
    /// convex in t and <= 0 at 0, so it stays positive). The doubled time is at most
    /// twice the closed-form bound of docs/theory: Horizon, which is checked here too.
    fn oracle_horizon(s: &Shape, an: f64) -> f64 {
        let bn = s.b.norm();
        let closed = if s.mu > 0.0 {
            (s.mu / s.k) * (an + bn / s.mu) + 2.0 / s.mu
        } else {
            (bn + (bn * bn + 2.0 * s.k * an).sqrt()) / s.k
        };
        let mut t = ((bn + (bn * bn + 2.0 * s.k * an).sqrt()) / s.k).max(1e-300);
        loop {
            let (_, phi1, phi2) = oracle_phi(s.mu, t);
            if s.k * phi2 - bn * phi1 - an > 0.0 {
                assert!(
                    t <= 2.0 * closed * (1.0 + 1e-12),
                    "horizon {t} beyond twice {closed}"
                );
                return t;
            }
            t *= 2.0;
        }
    }

    fn sampled_roots(s: &Shape, a: Vec2, n: usize) -> (Vec<f64>, f64) {
        let horizon = oracle_horizon(s, a.norm());
        let mut out = vec![];
        let f = |t: f64| distance_gap(s, &a, t).0;
        let mut tp = 0.0;
        let mut fp = -a.norm();
        let mut min_abs_ext = f64::INFINITY;
        let mut prev_slope = 0.0;
        for i in 1..=n {
            let t = horizon * i as f64 / n as f64;
            let ft = f(t);
            let slope = ft - fp;
            if i > 1 && slope * prev_slope < 0.0 {
                min_abs_ext = min_abs_ext.min(fp.abs() / (1.0 + s.k * oracle_phi(s.mu, tp).2));
            }
            prev_slope = slope;
            if (fp < 0.0 && ft >= 0.0) || (fp > 0.0 && ft <= 0.0) {
                let (mut lo, mut hi) = (tp, t);
                for _ in 0..200 {
                    let m = 0.5 * (lo + hi);
                    if (f(m) < 0.0) == (fp < 0.0) {
                        lo = m
                    } else {
                        hi = m
                    }
                }
                out.push(0.5 * (lo + hi));
            }
            tp = t;
            fp = ft;
        }
        (out, min_abs_ext)
    }

    #[test]
    fn single_root_at_rest() {
        // v0 = 0: |a| = k phi2(t)
        let s = Shape::new(Vec2::new(0.0, 0.0), 2.0, 1.0);
        let a = Vec2::new(0.6, -0.8);
        let r = s.roots(a, &mut Hint::default());
        assert_eq!(r.count, 1);
        assert!((2.0 * phi(1.0, r.t[0]).phi2 - 1.0).abs() < 1e-15);
    }

    #[test]
    fn undamped_three_roots_against_quartic() {
        // mu = 0, b along x, point behind: |a + b t| = k t^2/2 has three roots
        let s = Shape::new(Vec2::new(3.0, 0.0), 1.0, 0.0);
        let a = Vec2::new(-1.0, 0.05);
        let r = s.roots(a, &mut Hint::default());
        assert_eq!(r.count, 3, "{r:?}");
        for &t in r.as_slice() {
            let lhs = (a + s.b * t).norm();
            assert!((lhs - 0.5 * t * t).abs() < 1e-13 * (1.0 + lhs), "t={t}");
        }
        assert!(r.t[0] < r.t[1] && r.t[1] < r.t[2]);
    }

    #[test]
    fn double_root_is_reported_twice() {
        // The point at the player's own position: t1 = t2 = 0.
        let s = Shape::new(Vec2::new(1.0, 0.5), 1.0, 1.0);
        let r = s.roots(Vec2::zeros(), &mut Hint::default());
        assert_eq!(r.count, 3);
        assert_eq!(r.t[0], 0.0);
        assert_eq!(r.t[1], 0.0);
        assert!(r.t[2] > 0.0);
    }

    /// Evaluations of the kinematics per root of a cold root finding (no hint) for a fast
    /// player, on points of three kinds: near the coasting path, around the MRR (on the
    /// path before 2 t2, within the disk radius), far away.
    fn cold_cost(r: f64) -> f64 {
        use crate::kinematics::PHI_CALLS;
        let mu = 1.0;
        let s = Shape::new(Vec2::new(r, 0.0), 1.0, mu);
        let mut rng = 0x9e3779b97f4a7c15u64;
        let mut uniform = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            (rng >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut calls, mut n) = (0u64, 0u64);
        for i in 0..600 {
            let x = match i % 3 {
                0 => Vec2::new(r * uniform(), (uniform() - 0.5) * 2.0 * s.t2),
                1 => {
                    let p = phi(mu, s.t2 * 2.0 * uniform());
                    Vec2::new(r * p.phi1, (uniform() - 0.5) * 2.0 * p.phi2)
                }
                _ => Vec2::new((uniform() - 0.5) * 4.0 * r, (uniform() - 0.5) * 4.0 * r),
            };
            PHI_CALLS.with(|c| c.set(0));
            let roots = s.roots(-x, &mut Hint::default());
            calls += PHI_CALLS.with(|c| c.get());
            n += roots.count as u64;
        }
        calls as f64 / n as f64
    }

    /// Cold starts from the structure of the motion (coasting time, terminal-speed
    /// asymptote, the curvature at c1, Lambert's W for c2), not at the midpoint of
    /// `[lo, horizon]` (about R / mu away from roots near ln(R) / mu). Measured: 5.3, 7.5,
    /// 10.3, 13.0, 16.2, 18.8 evaluations per root for R = 1e2 ... 1e12 (34.4 at 1e12 from
    /// midpoints). What remains grows with log R: for fast players the roots near the
    /// MRR are conditioned by |a| eps, and the bracket is narrowed through that band.
    #[test]
    fn cold_starts_of_fast_players_are_near_the_root() {
        for r in [1e2, 1e4, 1e6, 1e8, 1e10, 1e12] {
            let cost = cold_cost(r);
            let bound = 4.0 + 1.5 * r.log10();
            assert!(
                cost <= bound,
                "R = {r:e}: {cost:.1} evaluations per root (bound {bound})"
            );
        }
    }

    /// Warm starts along grid rows (blocks of 256 points, as the parallel loops hand them
    /// out): the quadratic prediction from the last three single roots puts the first Newton
    /// step near rounding, so most points cost one exponential and the two certificate
    /// evaluations. Measured on the benchmark grid (the paper's case 2 defender, every 16th
    /// row of 2048 x 2048 over [-1, 1]^2): 1.57 exponentials per point (2.66 with the linear
    /// prediction only); every root agrees with a cold solve within the certified width of both.
    #[test]
    fn warm_starts_along_rows_cost_under_two_exponentials() {
        use crate::kinematics::PHI_CALLS;
        let s = Shape::new(Vec2::new(1.6534, 0.0907), 2.0, 1.0);
        let x0 = Vec2::new(-0.6728, -0.0455);
        let n = 2048;
        let (mut calls, mut points) = (0u64, 0u64);
        for j in (0..n).step_by(16) {
            let mut hint = Hint::default();
            for i in 0..n {
                if i % 256 == 0 {
                    hint = Hint::default();
                }
                let grid = |k: usize| -1.0 + 2.0 * k as f64 / (n - 1) as f64;
                let a = x0 - Vec2::new(grid(i), grid(j));
                PHI_CALLS.with(|c| c.set(0));
                let warm = s.roots(a, &mut hint);
                calls += PHI_CALLS.with(|c| c.get());
                points += 1;
                if i % 61 == 0 {
                    let cold = s.roots(a, &mut Hint::default());
                    assert_eq!(warm.count, cold.count, "point {i}, {j}");
                    for k in 0..warm.count as usize {
                        // each within 4e-15 cond of the root (the width where the computed
                        // sign of g = k phi2 - |a + b phi1| is decided, cond its condition)
                        let (w, c) = (warm.t[k], cold.t[k]);
                        let p = phi(1.0, c);
                        let scale = a.norm() + s.bn * p.phi1 + s.k * p.phi2;
                        let cond = scale / (c * s.g_at(&a, &p).1.abs());
                        let tol = 8e-15 * cond.max(1.0) * c;
                        assert!((w - c).abs() <= tol, "point {i}, {j}: {w} vs {c}");
                    }
                }
            }
        }
        let per_point = calls as f64 / points as f64;
        assert!(per_point < 2.0, "{per_point:.3} exponentials per point");
    }

    /// A Newton step that overflows (g' = 0 at a warm guess) gives x = inf, where the
    /// neighbours' width is inf and x - width is NaN: a NaN sign certifies nothing (before,
    /// it counted as the left sign, and inf passed as a certified root).
    #[test]
    fn a_stop_at_infinity_is_not_certified() {
        let s = Shape::new(Vec2::new(1.0, 0.0), 1.0, 1.0);
        let a = Vec2::new(-0.5, 0.3);
        let p = phi(1.0, 1.0);
        let sign = |q: &Phi| s.h_sign(&a, q);
        assert!(!sign_change_around(
            1.0,
            &sign,
            f64::INFINITY,
            (1.0, &p),
            -1.0,
            true
        ));
        assert!(!sign_change_around(
            1.0,
            &sign,
            f64::NAN,
            (1.0, &p),
            -1.0,
            true
        ));
    }

    #[test]
    fn t2_solves_its_equation() {
        for &(mu, k) in &[(1.0, 1.0), (0.3, 2.0), (5.0, 0.5), (1e-9, 1.0)] {
            let s = Shape::new(Vec2::new(0.7, -1.3), k, mu);
            let (v, _) = s.g2(&phi(mu, s.t2));
            assert!(v.abs() < 1e-14 * s.bb, "mu={mu} v={v}");
        }
    }

    proptest! {
        /// t2 is certified by the signs of H_ss on both sides: the pair decision of every
        /// point rests on it (docs/theory: Certified stops).
        #[test]
        fn t2_has_verified_signs_on_both_sides(
            bx in -1e6f64..1e6, by in -1e6f64..1e6, k in 1e-3f64..1e3,
            mu in prop_oneof![Just(0.0), 1e-8f64..1e-2, 1e-2f64..50.0],
        ) {
            let s = Shape::new(Vec2::new(bx, by), k, mu);
            prop_assume!(s.bb > 0.0);
            let w = 8.0 * EPS * s.t2;
            prop_assert!(s.g2(&phi(mu, s.t2 - w)).0 <= 0.0, "left of t2 = {}", s.t2);
            prop_assert!(s.g2(&phi(mu, s.t2 + w)).0 >= 0.0, "right of t2 = {}", s.t2);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(3000))]
        #[test]
        fn agrees_with_dense_sampling(
            bx in -3.0f64..3.0, by in -3.0f64..3.0,
            ax in -2.0f64..2.0, ay in -2.0f64..2.0,
            k in 0.2f64..3.0, mu in prop_oneof![Just(0.0), 0.0f64..3.0],
        ) {
            let s = Shape::new(Vec2::new(bx, by), k, mu);
            let a = Vec2::new(ax, ay);
            let r = s.roots(a, &mut Hint::default());
            let (sampled, near) = sampled_roots(&s, a, 20000);
            prop_assume!(near > 1e-6); // outside the near-double band
            prop_assert_eq!(r.count as usize, sampled.len(), "{:?} vs {:?}", r, sampled);
            for (x, y) in r.as_slice().iter().zip(&sampled) {
                // relative 1e-12, widened by the float64 conditioning of the root: the
                // rounding of g = k phi2 - |a + b phi1| over its slope, relative to t
                let (_, phi1, phi2) = oracle_phi(s.mu, *y);
                let d = (a + s.b * phi1).norm();
                let (_, dg) = distance_gap(&s, &a, *y);
                let kappa = (s.k * phi2 + d) / (dg.abs() * y).max(1e-300);
                let tol = y * (1e-12 + 64.0 * f64::EPSILON * kappa);
                prop_assert!((x - y).abs() <= tol + 1e-300, "{} vs {} (condition {})", x, y, kappa);
            }
        }

        #[test]
        fn warm_start_gives_the_same_roots(
            bx in -3.0f64..3.0, by in -3.0f64..3.0,
            ax in -2.0f64..2.0, ay in -2.0f64..2.0, dx in -0.01f64..0.01,
            k in 0.2f64..3.0, mu in 0.0f64..3.0,
        ) {
            let s = Shape::new(Vec2::new(bx, by), k, mu);
            let mut hint = Hint::default();
            s.roots(Vec2::new(ax + dx, ay), &mut hint);
            let warm = s.roots(Vec2::new(ax, ay), &mut hint);
            let cold = s.roots(Vec2::new(ax, ay), &mut Hint::default());
            prop_assert_eq!(warm.count, cold.count);
            for (x, y) in warm.as_slice().iter().zip(cold.as_slice()) {
                prop_assert!((x - y).abs() <= 1e-13 * y.abs().max(1e-300));
            }
        }

        #[test]
        fn pairs_never_split(
            bx in 0.5f64..3.0, k in 0.2f64..3.0, mu in 0.0f64..3.0, tb in 0.01f64..1.0,
            side in 0.0f64..1.0, eps in -1e-7f64..1e-7,
        ) {
            // Points on and next to the MRR boundary (paper eq. "boundary"): the count is
            // 1 or 3, never 2, and roots ascend.
            let b = Vec2::new(bx, 0.0);
            let s = Shape::new(b, k, mu);
            let ts = (mu * bx / k).ln_1p() / if mu > 0.0 { mu } else { 1.0 };
            let ts = if mu > 0.0 { ts } else { bx / k };
            let t = tb * ts;
            let q = crate::kinematics::grow(mu, t) * k;
            let m = (bx * bx - q * q).max(0.0).sqrt();
            let sign = if side < 0.5 { 1.0 } else { -1.0 };
            let e = (b * (-q) + Vec2::new(0.0, bx) * (sign * m)) / (bx * bx);
            let p = phi(mu, t);
            let x = b * p.phi1 + e * (k * p.phi2) + Vec2::new(eps, eps);
            let r = s.roots(-x, &mut Hint::default());
            prop_assert!(r.count == 1 || r.count == 3);
            let sl = r.as_slice();
            for w in sl.windows(2) { prop_assert!(w[0] <= w[1]); }
        }
    }
}
