//! Errors of the core, one enum for the domain; the binding maps each kind to its own
//! Python exception (a subclass of `ValueError`), and `Interrupted` to `KeyboardInterrupt`.
//!
//! Every rule on an input lives here or in the constructor that owns it
//! ([`crate::kinematics::Player::try_new`], [`crate::tangency::GameState::try_new`],
//! [`crate::regions::Grid::try_new`]); the binding only converts.

use std::fmt;
use std::sync::atomic::{AtomicBool, Ordering};

/// Largest accepted magnitude of an input (squared lengths must stay finite).
pub const MAX_MAGNITUDE: f64 = 1e150;
/// Smallest accepted thrust bound (`1 / MIN_ACCEL` squared must stay finite too).
pub const MIN_ACCEL: f64 = 1e-150;

/// What is wrong with a rejected argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
pub enum ErrorKind {
    /// NaN or infinite.
    NotFinite = 0,
    /// Outside `[MIN_ACCEL, MAX_MAGNITUDE]` in magnitude: the units need rescaling.
    Magnitude = 1,
    /// Outside its accepted range (a sign, a bound, a choice among names).
    OutOfRange = 2,
    /// The attacker is not the slower player (`u_A < u_D` is required).
    ThrustOrder = 3,
    /// An array, extent or grid of the wrong shape or size.
    Shape = 4,
}

#[derive(Clone, Debug, PartialEq)]
pub enum CoreError {
    /// An argument outside its accepted range: its kind, its name, what is accepted and
    /// what was given.
    Invalid {
        kind: ErrorKind,
        name: String,
        expected: String,
        got: String,
    },
    /// The computation was interrupted (a [`Stop`] was requested: Ctrl-C from Python).
    Interrupted,
    /// A control source outside the core (a [`crate::sim::Feedback`], a Python callable
    /// through the binding) failed; the source keeps its own error for the caller.
    External,
}

impl CoreError {
    /// An invalid argument of the given kind.
    pub fn invalid(
        kind: ErrorKind,
        name: impl Into<String>,
        expected: impl Into<String>,
        got: impl fmt::Display,
    ) -> CoreError {
        CoreError::Invalid {
            kind,
            name: name.into(),
            expected: expected.into(),
            got: got.to_string(),
        }
    }

    /// The same error with the argument named inside `owner` (`max_accel` of the
    /// attacker becomes `attacker.max_accel`).
    pub fn within(self, owner: &str) -> CoreError {
        match self {
            CoreError::Invalid {
                kind,
                name,
                expected,
                got,
            } => CoreError::Invalid {
                kind,
                name: format!("{owner}.{name}"),
                expected,
                got,
            },
            e => e,
        }
    }
}

impl fmt::Display for CoreError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CoreError::Invalid {
                name,
                expected,
                got,
                ..
            } => write!(f, "{name} must be {expected}, got {got}"),
            CoreError::Interrupted => write!(f, "interrupted"),
            CoreError::External => write!(f, "a strategy outside the core failed"),
        }
    }
}

impl std::error::Error for CoreError {}

/// A number as a message shows it: plain decimals for ordinary magnitudes, scientific
/// notation otherwise (`1e-300`, not three hundred zeros).
pub fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e16).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Checks that every value is finite.
pub fn check_finite(name: &str, values: &[f64]) -> Result<(), CoreError> {
    match values.iter().find(|v| !v.is_finite()) {
        None => Ok(()),
        Some(v) => Err(CoreError::invalid(
            ErrorKind::NotFinite,
            name,
            "finite",
            num(*v),
        )),
    }
}

/// Checks that every value is finite and at most [`MAX_MAGNITUDE`] in magnitude.
pub fn check_range(name: &str, values: &[f64]) -> Result<(), CoreError> {
    // one vectorised pass for the usual case (NaN fails `<=`), the reasons only on failure
    if values
        .iter()
        .fold(true, |ok, v| ok & (v.abs() <= MAX_MAGNITUDE))
    {
        return Ok(());
    }
    check_finite(name, values)?;
    match values.iter().find(|v| v.abs() > MAX_MAGNITUDE) {
        None => Ok(()),
        Some(v) => Err(CoreError::invalid(
            ErrorKind::Magnitude,
            name,
            "at most 1e150 in magnitude (rescale the units)",
            num(*v),
        )),
    }
}

/// A finite value in `[0, MAX_MAGNITUDE]`.
pub fn check_nonnegative(name: &str, value: f64) -> Result<f64, CoreError> {
    check_range(name, &[value])?;
    if !(value >= 0.0) {
        return Err(CoreError::invalid(
            ErrorKind::OutOfRange,
            name,
            ">= 0",
            num(value),
        ));
    }
    Ok(value)
}

/// A thrust bound: finite, in `[MIN_ACCEL, MAX_MAGNITUDE]`.
pub fn check_accel(name: &str, value: f64) -> Result<f64, CoreError> {
    check_range(name, &[value])?;
    if !(value > 0.0) {
        return Err(CoreError::invalid(
            ErrorKind::OutOfRange,
            name,
            "> 0",
            num(value),
        ));
    }
    if value < MIN_ACCEL {
        return Err(CoreError::invalid(
            ErrorKind::Magnitude,
            name,
            "at least 1e-150 (rescale the units)",
            num(value),
        ));
    }
    Ok(value)
}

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kinds_and_names() {
        let e = check_accel("max_accel", 1e-200)
            .unwrap_err()
            .within("attacker");
        assert!(matches!(
            e,
            CoreError::Invalid {
                kind: ErrorKind::Magnitude,
                ..
            }
        ));
        assert!(e.to_string().starts_with("attacker.max_accel must be"));
        let e = check_nonnegative("damping", f64::NAN).unwrap_err();
        assert!(matches!(
            e,
            CoreError::Invalid {
                kind: ErrorKind::NotFinite,
                ..
            }
        ));
        let e = check_nonnegative("damping", -1.0).unwrap_err();
        assert!(matches!(
            e,
            CoreError::Invalid {
                kind: ErrorKind::OutOfRange,
                ..
            }
        ));
        assert_eq!(check_accel("u", 1e-150), Ok(1e-150));
        assert_eq!(num(1e-300), "1e-300");
        assert_eq!(num(0.5), "0.5");
        assert_eq!(check_nonnegative("mu", 1e150), Ok(1e150));
    }
}
