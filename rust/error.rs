//! Errors of the core, one enum for the domain; the binding maps them to Python exceptions.

use std::fmt;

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
