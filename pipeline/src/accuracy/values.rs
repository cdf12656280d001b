//! What the `accuracy` stage writes to `values.json`, written and read through these types.
//! (`timing.json`, measured wall times, is the one output outside the determinism rule and
//! stays plain JSON.)

use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

/// A run's quantities by name (None where it could not measure one).
pub(crate) type Quantities = BTreeMap<String, Option<f64>>;

/// `accuracy`: per study (bridge, rubble pile) its rows along each axis against the axis's
/// finest run and the seed spread, and the analytic kernels' errors.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct AccuracyValues {
    pub bridge_system: String,
    pub pile_bond_number: f64,
    pub pile_failure_spin_resolution_over_omega_sph: f64,
    /// Absent when the profile runs no bridge study.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bridge: Option<Study>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pile: Option<Study>,
    pub analytic: AnalyticStudy,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Study {
    pub rows: Vec<StudyRow>,
    /// Per quantity, its spread over the seed runs.
    pub spread: BTreeMap<String, SeedSpread>,
    pub spread_runs: Vec<SpreadRun>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SeedSpread {
    pub n: usize,
    pub mean: Option<f64>,
    pub sd: Option<f64>,
    /// sd / |mean|.
    pub relative_sd: Option<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SpreadRun {
    pub label: String,
    /// The preparation and the measuring stage.
    pub stages: [String; 2],
    pub values: Quantities,
}

/// One run of an axis.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct StudyRow {
    pub axis: String,
    pub label: String,
    /// The knob's value (the config value as JSON: a number, a gravity setting, …).
    pub value: Value,
    pub settled: Option<bool>,
    pub is_reference: bool,
    pub is_profile: bool,
    pub stages: [String; 2],
    pub values: Quantities,
    pub errors: BTreeMap<String, QuantityError>,
    pub rms_error_over_spread: Option<f64>,
    pub identical_to_profile_run: bool,
    pub prep_steps: Option<u64>,
    pub steps_over_profile: Option<f64>,
}

/// A quantity's error against the axis's finest run: relative, and over the seeds' relative sd.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct QuantityError {
    pub relative_error: Option<f64>,
    pub over_spread: Option<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct AnalyticStudy {
    pub rd: RdStudy,
    pub quadrature: QuadratureStudy,
}

/// Carlson's R_D index symbols against the tolerance they are computed to.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RdStudy {
    pub ellipsoid_axes_m: [f64; 3],
    pub rows: Vec<RdRow>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RdRow {
    pub tolerance: f64,
    pub index_symbols: [f64; 3],
    pub max_relative_error: f64,
    /// |A₁ + A₂ + A₃ − 2| / 2 (the symbols sum to 2).
    pub sum_minus_two_over_two: f64,
    pub is_reference: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct QuadratureStudy {
    pub rows: Vec<QuadratureRow>,
}

/// The Appendix's mean radius by log-Simpson quadrature against its closed form.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct QuadratureRow {
    pub smallest_radius_m: f64,
    pub intervals: usize,
    pub mean_radius_m: f64,
    pub closed_form_m: f64,
    pub relative_error: f64,
}
