//! dampedra core: reach-avoid games between players with damped double integrator
//! dynamics. Pure Rust (no Python types); the binding lives in `python/` behind the
//! `python` feature.

// `!(x > y)` is deliberate throughout: it is true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod codes;
pub mod env;
pub mod error;
pub mod events;
pub mod kinematics;
pub mod reach;
pub mod regions;
pub mod residual;
pub mod roots;
pub mod sim;
pub mod solve;
pub mod tangency;

#[cfg(feature = "python")]
mod python;

/// Helpers of the unit tests.
#[cfg(test)]
pub(crate) mod testing {
    /// A reproducible uniform generator on `[lo, hi)` (a 64-bit LCG, top 53 bits).
    pub(crate) fn uniform(mut seed: u64) -> impl FnMut(f64, f64) -> f64 {
        move |lo, hi| {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((seed >> 11) as f64 / (1u64 << 53) as f64)
        }
    }
}
