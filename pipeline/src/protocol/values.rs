//! What the `protocol` stage writes to `values.json`, written and read through these types.

use crate::bridges::values::RunStats;
use crate::stats::Sample;
use rubble_experiments::bridge::{GeometryCriterion, GeometrySample};
use rubble_experiments::json_nan::f64_or_nan;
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

/// `settle_longer.<run>`: a base settle continued until its geometry is still.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LongerValues {
    /// Whether the geometry criterion was met within the guard.
    pub settled: bool,
    pub reason: String,
    pub base_time_s: f64,
    pub time_s: f64,
    pub energy_ratio: f64,
    pub coordination: f64,
    /// Every measurement of the continuation.
    pub geometry: Vec<GeometrySample>,
}

/// `settle_length`: radius and centre packing when the base settle ended and when the geometry
/// was still, per layer count.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SettleLengthValues {
    pub geometry: GeometryCriterion,
    pub systems: Vec<SettleLengthSystem>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SettleLengthSystem {
    pub system: String,
    /// Half the periodic cell's smaller side [m].
    #[serde(deserialize_with = "f64_or_nan")]
    pub cell_half_width_m: f64,
    pub all_still: bool,
    pub base_time_s: Sample,
    pub time_s: Sample,
    pub radius_at_base_end_m: Sample,
    pub radius_m: Sample,
    pub packing_at_base_end: Sample,
    pub centre_packing_fraction: Sample,
    pub runs: Vec<SettleLengthRun>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SettleLengthRun {
    pub seed: u64,
    pub settled: bool,
    pub reason: String,
    pub base_time_s: f64,
    pub time_s: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    pub radius_at_base_end_m: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    pub packing_at_base_end: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    pub radius_m: f64,
    #[serde(deserialize_with = "f64_or_nan")]
    pub centre_packing_fraction: f64,
    /// (t [s], radius [m], centre packing): the base's snapshots, its end, the continuation;
    /// None where no edge was found.
    pub series: Vec<[Option<f64>; 3]>,
}
