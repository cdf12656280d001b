//! What the `protocol` stage writes to `values.json`, written and read through these types.

use crate::bridges::values::RunStats;
use serde::{Deserialize, Serialize};

/// `protocol`: per reading of the bridges' unstated set-up, its pulls over the seeds.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ProtocolValues {
    pub system: String,
    pub seeds: Vec<u64>,
    pub ramp_interval_factor: f64,
    pub readings: Vec<ProtocolReading>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ProtocolReading {
    pub reading: String,
    /// The pull stages of its seeds.
    pub runs: Vec<String>,
    pub stats: RunStats,
}
