use thiserror::Error;

/// Bad input to a gravity kernel; every message names the parameter and its allowed range.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GravityError {
    /// Two slices that must have the same length do not.
    #[error("{what} has length {got}, expected {expected} (must match)")]
    LengthMismatch {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    /// A position component is NaN or infinite.
    #[error("{what}[{index}] is not finite (positions must be finite, m)")]
    NonFinitePosition { what: &'static str, index: usize },
    /// A mass is negative, NaN or infinite.
    #[error("sources.mass[{index}] = {value} is invalid (allowed: finite and >= 0 kg)")]
    InvalidMass { index: usize, value: f64 },
    /// A scalar parameter is out of range.
    #[error("{name} = {value} is out of range (allowed: {allowed})")]
    InvalidParameter {
        name: &'static str,
        value: f64,
        allowed: &'static str,
    },
    /// A SIMD kernel path was requested that this CPU cannot run.
    #[error("kernel path {path} is not supported by this CPU (allowed: Auto, Portable, or a path whose features the CPU has)")]
    UnsupportedKernel { path: String },
}
