//! The certified in-step event search: the first time two points under constant
//! controls come within a radius (see the module docs of [`crate::sim`]).

use super::*;
use crate::roots::bisect_bracket;

/// Relative rounding slack of the event search's bounds (the computed `r` and `r'` carry
/// a few ulp of the size of their terms).
pub(super) const EVENT_SLACK: f64 = 1e-14;

/// The first `tau` in `[0, h]` at which `|a + b phi1(tau) + c phi2(tau)| <= radius`, or
/// `None` when there is none.
///
/// Certified by interval bounds, not by sampling. On a piece `[lo, lo + s]`, with `r0`,
/// `v0` the value and derivative at `lo` and `W = |c - mu b| e^{-mu lo}` the bound of
/// `|r''|` there:
/// * `|r(lo + sigma)| >= |r0 + v0 sigma| - W s^2 / 2`: when the minimum over the segment
///   minus that bound exceeds the radius, the piece holds no event;
/// * `(r . r')' = |r'|^2 + r . r''` lies in `[-Rm W, Vm^2 + Rm W]` with `Rm = |r0| + |v0| s
///   + W s^2 / 2` and `Vm = |v0| + W s`, so `q = |r|^2 - radius^2` is monotone on the piece
///   when `r0 . v0` plus the upper (lower) bound times `s` stays below (above) zero.
///
/// Pieces are examined left to right, split in halves until one of the two certificates
/// holds; `q > 0` holds at the left end of every piece examined (it held on everything
/// before), so a decreasing piece with `q(hi) <= 0` holds exactly one crossing, found by
/// bisection to the rounding width (the returned time has `q <= 0`). A piece over which
/// `|r|` varies by less than the rounding slack is not split further: it counts as its
/// right end (so a graze, or a pass through a zero radius, whose depth is below rounding
/// is decided by the sign of `q` there, and the search never splits rounding noise).
pub fn first_event(a: Vec2, b: Vec2, c: Vec2, radius: f64, mu: f64, h: f64) -> Option<f64> {
    let r2 = radius * radius;
    let q = |tau: f64| -> f64 {
        let p = phi(mu, tau);
        (a + b * p.phi1 + c * p.phi2).norm_squared() - r2
    };
    if a.norm_squared() <= r2 {
        return Some(0.0);
    }
    if !(h > 0.0) {
        return None;
    }
    let w = (c - b * mu).norm();
    let ph = phi(mu, h);
    let scale = a.norm() + b.norm() * ph.phi1 + c.norm() * ph.phi2 + radius;
    let slack = EVENT_SLACK * scale;
    // the pieces still to examine, the leftmost last; most searches end on the whole
    // step (no event near), so the stack is allocated only when a piece is split
    let mut stack: Vec<(f64, f64)> = Vec::new();
    let mut next = Some((0.0, h));
    while let Some((lo, hi)) = next.take().or_else(|| stack.pop()) {
        let p = phi(mu, lo);
        let r0 = a + b * p.phi1 + c * p.phi2;
        let v0 = b * p.decay + c * p.phi1;
        let s = hi - lo;
        let ww = w * p.decay;
        let curve = 0.5 * ww * s * s;
        let vv = v0.norm_squared();
        let sigma = if vv > 0.0 {
            (-r0.dot(&v0) / vv).clamp(0.0, s)
        } else {
            0.0
        };
        let closest = (r0 + v0 * sigma).norm();
        if closest - curve - slack > radius {
            continue; // no event on the piece
        }
        if v0.norm() * s + curve <= slack {
            // |r| varies by less than the rounding slack over the piece: its sign
            // pattern inside is rounding noise; the piece counts as its right end
            if q(hi) <= 0.0 {
                return Some(hi);
            }
            continue;
        }
        let rm = r0.norm() + v0.norm() * s + curve;
        let vm = v0.norm() + ww * s;
        let d0 = r0.dot(&v0);
        let dslack = EVENT_SLACK * (scale * vm + rm * vm);
        if d0 + (vm * vm + rm * ww) * s < -dslack {
            // q decreasing on the piece: one crossing at most
            if q(hi) <= 0.0 {
                return Some(bisect_crossing(lo, hi, &q));
            }
            continue;
        }
        if d0 - rm * ww * s > dslack {
            continue; // q increasing from q(lo) > 0
        }
        let mid = 0.5 * (lo + hi);
        if !(mid > lo && mid < hi) {
            if q(hi) <= 0.0 {
                return Some(hi);
            }
            continue;
        }
        stack.push((mid, hi));
        next = Some((lo, mid));
    }
    None
}

/// The crossing of `q` on `[lo, hi]` (`q(lo) > 0 >= q(hi)`, one crossing), by bisection to
/// the rounding width ([`bisect_bracket`]); the returned time has `q <= 0`.
pub(super) fn bisect_crossing(lo: f64, hi: f64, q: &impl Fn(f64) -> f64) -> f64 {
    bisect_bracket(lo, hi, |t| q(t) <= 0.0).1
}
