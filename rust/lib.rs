//! dampedra core: reach-avoid games between players with damped double integrator
//! dynamics. Pure Rust (no Python types); the binding lives in `python.rs` behind the
//! `python` feature.

// `!(x > y)` is deliberate throughout: it is true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod codes;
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
