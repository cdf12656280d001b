//! Typed errors for every closed-form model: each names the offending argument and its allowed range.

use thiserror::Error;

/// Error returned by any function of this crate given an input outside its physical domain.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum AnalyticError {
    /// A scalar argument lies outside its allowed range.
    #[error("invalid `{name}` = {value}: allowed range is {allowed}")]
    OutOfRange {
        /// Argument name as it appears in the API.
        name: &'static str,
        /// Value that was passed.
        value: f64,
        /// Human-readable allowed range.
        allowed: &'static str,
    },
    /// Two arguments violate a required ordering (`lesser <= greater`).
    #[error("invalid `{lesser}` = {lesser_value}: must be <= `{greater}` = {greater_value}")]
    Order {
        /// Name of the argument that must be the smaller one.
        lesser: &'static str,
        /// Its value.
        lesser_value: f64,
        /// Name of the argument that must be the larger one.
        greater: &'static str,
        /// Its value.
        greater_value: f64,
    },
    /// The inputs are individually valid but admit no solution of the requested model.
    #[error("no solution for `{name}`: {reason}")]
    NoSolution {
        /// Argument (or quantity) that cannot be satisfied.
        name: &'static str,
        /// Why.
        reason: String,
    },
}

/// Result alias used throughout the crate.
pub type Result<T> = std::result::Result<T, AnalyticError>;

/// Requires a finite, strictly positive value.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(AnalyticError::OutOfRange {
            name,
            value,
            allowed: "finite and > 0",
        })
    }
}

/// Requires a finite value >= 0.
pub(crate) fn non_negative(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(AnalyticError::OutOfRange {
            name,
            value,
            allowed: "finite and >= 0",
        })
    }
}

/// Requires any finite value.
pub(crate) fn finite(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(AnalyticError::OutOfRange {
            name,
            value,
            allowed: "finite",
        })
    }
}

/// Requires a packing (or any volume) fraction in (0, 1].
pub(crate) fn fraction(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 && value <= 1.0 {
        Ok(value)
    } else {
        Err(AnalyticError::OutOfRange {
            name,
            value,
            allowed: "(0, 1]",
        })
    }
}

/// Requires a friction angle in degrees within [0, 90]; returns its sine.
pub(crate) fn friction_sine(name: &'static str, degrees: f64) -> Result<f64> {
    if degrees.is_finite() && (0.0..=90.0).contains(&degrees) {
        Ok(degrees.to_radians().sin())
    } else {
        Err(AnalyticError::OutOfRange {
            name,
            value: degrees,
            allowed: "[0, 90] degrees",
        })
    }
}

/// Requires `lesser <= greater` (both already validated individually).
pub(crate) fn ordered(
    lesser: &'static str,
    lesser_value: f64,
    greater: &'static str,
    greater_value: f64,
) -> Result<()> {
    if lesser_value <= greater_value {
        Ok(())
    } else {
        Err(AnalyticError::Order {
            lesser,
            lesser_value,
            greater,
            greater_value,
        })
    }
}

/// Requires a sample count of at least 2 (a curve needs two end points).
pub(crate) fn point_count(name: &'static str, n: usize) -> Result<usize> {
    if n >= 2 {
        Ok(n)
    } else {
        Err(AnalyticError::OutOfRange {
            name,
            value: n as f64,
            allowed: "integer >= 2",
        })
    }
}
