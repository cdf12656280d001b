//! What the `pond` stage writes to `values.json`, written and read through these types. A
//! pond pull's own `values.json` stays JSON (its unmeasured quantities are null).

use crate::stats::Sample;
use serde::{Deserialize, Serialize};

/// `pond`: the boulder pulled out of its pond, per container, beside the paper and the L4 bridge.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PondValues {
    pub containers: Vec<Container>,
    /// Each container after the first against the first.
    pub container_independence: Vec<Independence>,
    /// The first pond pulled at another rate (None when the profile does not check it).
    pub rate_check: Option<RateCheck>,
    pub paper_detachment_n: f64,
    pub paper_l4_bridge_n: f64,
    pub paper_ratio_to_l4: f64,
    /// The first container's mean Δf at onset (None when no pull found its onset).
    pub detachment_n: Option<f64>,
    /// The bridges section's L4 2–3 breaking force (None when the bridges did not run).
    pub our_l4_bridge_max_tension_n: Option<f64>,
    pub our_ratio_to_l4: Option<f64>,
    pub effective_area_model: EffectiveAreaModel,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Container {
    pub radius_m: f64,
    pub onset_delta_f_n: Sample,
    pub max_tension_n: Sample,
    pub grains_lifted: Sample,
    pub all_out: bool,
    pub all_settled: bool,
    pub onsets_found: usize,
    pub zero_pull: ZeroPull,
}

/// The hold at zero net pull, between the unload and the ramp.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ZeroPull {
    pub max_regolith_tension_n: Sample,
    pub rise_speed_m_s: Sample,
    pub rise_at_ramp_start_m: Sample,
    /// Pulls whose boulder the grains pushed up at every sample of the hold.
    pub pushed_out: usize,
    pub pulls: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Independence {
    pub both_pushed_out: bool,
    pub radius_m: f64,
    pub difference_n: f64,
    /// NaN (null) with one seed on each side.
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub two_standard_errors_n: f64,
    pub seeds: usize,
    pub verdict: String,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RateCheck {
    pub factor: f64,
    /// (base rate, checked rate).
    pub onset_delta_f_n: [Option<f64>; 2],
    pub max_tension_n: [Option<f64>; 2],
    pub relative_change: Option<f64>,
}

/// A boulder against a flat bed: A_eff → 2πR², times s_yy / r̄.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct EffectiveAreaModel {
    pub area_m2: f64,
    pub mean_grain_radius_m: f64,
    pub printed_s_yy_n_per_m: f64,
    pub force_printed_s_yy_n: f64,
    pub our_s_yy_n_per_m: Option<f64>,
    pub force_our_s_yy_n: Option<f64>,
}

/// `pond_settle.<container>.<seed>`: the pond filled and settled around its boulder.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PondSettleValues {
    pub settled: bool,
    pub reason: String,
    pub n_filled: usize,
    pub n_grains: usize,
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub skim_time_s: f64,
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub time_s: f64,
    pub steps: u64,
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub dt_s: f64,
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub energy_ratio: f64,
    pub stats: rubble_experiments::pond::PondStats,
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub boulder_weight_n: f64,
    /// One grain–boulder bond's van der Waals force [N].
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub single_bond_n: f64,
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub mean_grain_radius_m: f64,
}

/// `pond_pull.<container>.<seed>[.tau<f>]`: the boulder pulled out.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PondPullValues {
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub rate_factor: f64,
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub efold_s: f64,
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub weight_n: f64,
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub start_n: f64,
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub max_tension_n: f64,
    pub max_tension_at: rubble_experiments::pond::Crossing,
    /// Where the boulder had risen half a smallest grain (None: it never did).
    pub onset: Option<rubble_experiments::pond::Crossing>,
    pub onset_delta_f_n: Option<f64>,
    pub grains_lifted: usize,
    pub out: bool,
    pub stop_reason: String,
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub end_time_s: f64,
    pub settled_pond: bool,
}
