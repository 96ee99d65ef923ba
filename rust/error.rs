//! Errors of the core, one enum for the domain; the binding maps them to Python exceptions.

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};

#[derive(Clone, Debug, PartialEq)]
pub enum CoreError {
    /// An argument outside its accepted range: `(argument, what is accepted, what was given)`.
    InvalidArgument {
        name: &'static str,
        expected: &'static str,
        got: String,
    },
    /// The computation was interrupted (Ctrl-C from Python).
    Interrupted,
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CoreError::InvalidArgument {
                name,
                expected,
                got,
            } => {
                write!(f, "{name} must be {expected}, got {got}")
            }
            CoreError::Interrupted => write!(f, "interrupted"),
        }
    }
}

impl std::error::Error for CoreError {}

/// A stop request shared between one call's caller and its work: the caller (the binding,
/// on Ctrl-C) sets it while the work runs; every parallel loop polls it once per block and
/// returns [`CoreError::Interrupted`], so a long call stops within one block's time
/// whatever its size.
#[derive(Debug, Default)]
pub struct Stop(AtomicBool);

impl Stop {
    /// Asks the work to stop at its next poll.
    pub fn request(&self) {
        self.0.store(true, Ordering::Relaxed);
    }

    /// Whether a stop was requested.
    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }

    /// `Err(Interrupted)` once a stop was requested (the poll of a block).
    #[inline]
    pub fn check(&self) -> Result<(), CoreError> {
        if self.requested() {
            Err(CoreError::Interrupted)
        } else {
            Ok(())
        }
    }
}

/// Checks that every value is finite.
pub fn check_finite(name: &'static str, values: &[f64]) -> Result<(), CoreError> {
    match values.iter().find(|v| !v.is_finite()) {
        None => Ok(()),
        Some(v) => Err(CoreError::InvalidArgument {
            name,
            expected: "finite",
            got: v.to_string(),
        }),
    }
}

/// Largest accepted magnitude of an input (squared lengths must stay finite).
pub const MAX_MAGNITUDE: f64 = 1e150;
/// Smallest accepted thrust bound.
pub const MIN_ACCEL: f64 = 1e-150;

/// Checks that every value is finite and at most [`MAX_MAGNITUDE`] in magnitude.
pub fn check_range(name: &'static str, values: &[f64]) -> Result<(), CoreError> {
    check_finite(name, values)?;
    match values.iter().find(|v| v.abs() > MAX_MAGNITUDE) {
        None => Ok(()),
        Some(v) => Err(CoreError::InvalidArgument {
            name,
            expected: "at most 1e150 in magnitude (rescale the units)",
            got: v.to_string(),
        }),
    }
}
