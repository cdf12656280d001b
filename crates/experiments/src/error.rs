//! Typed errors: every message names the parameter and what is allowed.

use thiserror::Error;

/// Everything that can go wrong setting up, running or analysing an experiment.
#[derive(Debug, Error)]
pub enum ExperimentError {
    /// A parameter outside its allowed range.
    #[error("invalid parameter `{name}` = {value}: {allowed}")]
    InvalidParameter {
        /// Parameter name.
        name: String,
        /// Offending value, formatted.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// Input data an analysis cannot work with (too few points, no onset, ...).
    #[error("analysis `{what}`: {message}")]
    Analysis {
        /// Which analysis.
        what: &'static str,
        /// Why.
        message: String,
    },
    /// The DEM engine refused or failed.
    #[error("DEM engine: {0}")]
    Dem(#[from] rubble_dem::DemError),
    /// JSON (de)serialisation of a state or record.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// Saving a checkpoint failed (the caller's storage: a file it could not write, ...).
    #[error("checkpoint: {0}")]
    Checkpoint(String),
}

/// Crate result alias.
pub type Result<T> = std::result::Result<T, ExperimentError>;

pub(crate) fn invalid(name: &str, value: impl std::fmt::Display, allowed: &str) -> ExperimentError {
    ExperimentError::InvalidParameter {
        name: name.to_string(),
        value: value.to_string(),
        allowed: allowed.to_string(),
    }
}

pub(crate) fn analysis(what: &'static str, message: impl Into<String>) -> ExperimentError {
    ExperimentError::Analysis {
        what,
        message: message.into(),
    }
}
