//! What the `bridges` stage and its pulls write to `values.json`, written and read through these
//! types ([`crate::output::values_output`], [`crate::output::parse_values`]). Quantities a pull
//! could not measure are NaN in its summary and null in the file.

use super::config::LargeGravity;
use crate::stats::Sample;
use rubble_experiments::bridge::{BridgeSection, GravitySettings};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Every headline quantity of a set of pulls over their seeds ([`super::aggregate::describe_runs`]);
/// a run that could not measure a quantity is left out of its sample.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RunStats {
    /// Δf at yield over the mid-plane section [Pa] (the paper's σ_Y).
    pub yield_stress_pa: Sample,
    pub yield_delta_f_over_section_pa: Sample,
    pub max_tension_n: Sample,
    pub max_connected_delta_f_n: Sample,
    pub onset_delta_f_n: Sample,
    pub linear_slope_n_per_m: Sample,
    /// The mid-plane's outer radius ([`rubble_experiments::bridge::BridgeSection`]).
    pub bridge_radius_m: Sample,
    pub centre_packing_fraction: Sample,
    pub tension_fraction_at_yield: Sample,
    pub cone_mean_abs_cos_at_yield: Sample,
    pub tension_force_ratio_at_yield: Sample,
    pub coordination_at_yield: Sample,
    pub s_yy_direct_n_per_m: Sample,
    pub s_yy_product_n_per_m: Sample,
    /// The product in the printed s_yy's convention (a force per π r_b²).
    pub s_yy_product_over_pi_n_per_m: Sample,
    pub settle_time_s: Sample,
    pub all_settled: bool,
    pub all_apart: bool,
}

impl RunStats {
    /// A quantity by the name `values.json` gives it (the gravity check's list).
    pub fn quantity(&self, name: &str) -> Option<&Sample> {
        Some(match name {
            "yield_stress_pa" => &self.yield_stress_pa,
            "yield_delta_f_over_section_pa" => &self.yield_delta_f_over_section_pa,
            "max_tension_n" => &self.max_tension_n,
            "max_connected_delta_f_n" => &self.max_connected_delta_f_n,
            "onset_delta_f_n" => &self.onset_delta_f_n,
            "linear_slope_n_per_m" => &self.linear_slope_n_per_m,
            "bridge_radius_m" => &self.bridge_radius_m,
            "centre_packing_fraction" => &self.centre_packing_fraction,
            "tension_fraction_at_yield" => &self.tension_fraction_at_yield,
            "cone_mean_abs_cos_at_yield" => &self.cone_mean_abs_cos_at_yield,
            "tension_force_ratio_at_yield" => &self.tension_force_ratio_at_yield,
            "coordination_at_yield" => &self.coordination_at_yield,
            "s_yy_direct_n_per_m" => &self.s_yy_direct_n_per_m,
            "s_yy_product_n_per_m" => &self.s_yy_product_n_per_m,
            "s_yy_product_over_pi_n_per_m" => &self.s_yy_product_over_pi_n_per_m,
            "settle_time_s" => &self.settle_time_s,
            _ => return None,
        })
    }
}

/// A derived estimate without its sample: `{n, mean, sd}` (sd null when unknown), `{n: 0}`
/// when there is none.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Estimate {
    pub n: usize,
    pub mean: Option<f64>,
    pub sd: Option<f64>,
}

impl Serialize for Estimate {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self.mean {
            Some(m) => serde_json::json!({"n": self.n, "mean": m, "sd": self.sd}).serialize(s),
            None => serde_json::json!({"n": 0}).serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Estimate {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Written {
            n: usize,
            #[serde(default)]
            mean: Option<f64>,
            #[serde(default)]
            sd: Option<f64>,
        }
        let w = Written::deserialize(d)?;
        Ok(Estimate {
            n: w.n,
            mean: w.mean,
            sd: w.sd,
        })
    }
}

/// `bridges`: the §4 ensembles.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BridgesValues {
    pub fidelity: crate::bridges::config::GrainCounts,
    pub seeds: Vec<u64>,
    pub hamaker_n_per_m: f64,
    /// Per layer-series system.
    pub layers: BTreeMap<String, RunStats>,
    /// Every seed of every layer count: §4.3's correction factors.
    pub layer_pool: RunStats,
    pub correction: Correction,
    /// The non-cohesive control.
    pub control: RunStats,
    pub cohesion_scaling: CohesionScaling,
    pub grain_sweep: GrainSweep,
    pub sensitivity: Sensitivity,
    pub gravity_check: GravityCheckValues,
    pub preparation_check: PreparationCheckValues,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Correction {
    /// 1 / (tension force ratio at yield), sd by first-order propagation.
    pub tension_force_ratio_inverse: Estimate,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CohesionScaling {
    pub system: String,
    pub runs: Vec<CohesionRun>,
    /// σ_Y / C_s per C_s (as written by `f64`'s `Display`).
    pub yield_over_cs_pa: BTreeMap<String, Sample>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CohesionRun {
    pub cs: f64,
    pub yield_stress_over_cs_pa: Sample,
    pub all: RunStats,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct GrainSweep {
    pub systems: Vec<GrainSystem>,
    /// s_yy of σ_Y = s_yy / r̄, least squares through the origin over every seed [N/m].
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub fitted_s_yy_n_per_m: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct GrainSystem {
    pub system: String,
    pub mean_grain_radius_m: Option<f64>,
    pub all: RunStats,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Sensitivity {
    pub system: String,
    pub runs: Vec<SensitivityRun>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SensitivityRun {
    /// `none`, `k_n × f` or `μ = m`.
    pub change: String,
    pub all: RunStats,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct GravityCheckValues {
    pub system: String,
    pub seeds: Vec<u64>,
    pub profile_gravity: GravitySettings,
    pub reference_gravity: GravitySettings,
    pub quantities: Vec<GravityQuantity>,
    pub all_within_spread: bool,
    /// The large-system gravity against the same reference (None when not configured).
    pub large: Option<LargeGravityCheck>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LargeGravityCheck {
    pub gravity: LargeGravity,
    pub quantities: Vec<GravityQuantity>,
    pub all_within_spread: bool,
}

/// One headline quantity under a cheaper gravity against the reference.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct GravityQuantity {
    pub quantity: String,
    pub profile: Sample,
    pub reference: Sample,
    pub shift: Option<f64>,
    pub reference_sd: Option<f64>,
    /// The criterion: |shift| below the reference seeds' sd.
    pub within_spread: Option<bool>,
    /// The shift over its (Welch) standard error.
    pub shift_over_standard_error: Option<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PreparationCheckValues {
    pub system: String,
    pub seeds: Vec<u64>,
    pub settled_cohesive: RunStats,
    pub settled_dry: RunStats,
}

/// `pull.<run>`: one settled bridge pulled apart. Its summary keeps NaN where a run could not
/// measure a quantity (JSON null). Readers take it through
/// [`super::aggregate::pull_values`], which adds the mid-plane section.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PullValues {
    pub settled: bool,
    pub settle_reason: String,
    pub settle_time_s: f64,
    pub n_grains: usize,
    pub mean_grain_radius_m: f64,
    /// Whether the boulders ended apart (false: still connected at the box's image limit).
    pub apart: bool,
    pub stop_reason: String,
    pub summary: rubble_experiments::bridge::BridgeSummary,
}

/// A bridge pull as every reader takes it ([`super::aggregate::pull_values`]): its values and
/// its mid-plane section, the one definition of its radius and stresses.
#[derive(Clone, Debug)]
pub(crate) struct Pull {
    pub values: PullValues,
    pub section: BridgeSection,
}

impl Pull {
    /// This run's value of one of [`RunStats`]' quantities (named as there); None where the run
    /// could not measure it.
    ///
    /// # Panics
    /// On a name that is not one of [`RunStats`]' quantities: the names are the code's own.
    pub fn quantity(&self, name: &str) -> Option<f64> {
        let s = &self.values.summary;
        let factor = |f: fn(&rubble_experiments::bridge::analysis::CorrectionFactors) -> f64| {
            s.factors.as_ref().map(f)
        };
        let x = match name {
            "yield_stress_pa" => Some(self.section.yield_stress_pa),
            "yield_delta_f_over_section_pa" => self.section.delta_f_over_section_pa,
            "max_tension_n" => Some(s.max_tension_n),
            "max_connected_delta_f_n" => Some(s.max_connected_delta_f_n),
            "onset_delta_f_n" => s.onset.as_ref().map(|o| o.delta_f_n),
            "linear_slope_n_per_m" => s.linear.as_ref().map(|l| l.fit.slope),
            "bridge_radius_m" => Some(self.section.radius_m),
            "centre_packing_fraction" => Some(s.profile.centre_packing_fraction),
            "tension_fraction_at_yield" => factor(|f| f.tension_fraction),
            "cone_mean_abs_cos_at_yield" => factor(|f| f.cone_mean_abs_cos),
            "tension_force_ratio_at_yield" => factor(|f| f.tension_force_ratio),
            "coordination_at_yield" => factor(|f| f.coordination),
            "s_yy_direct_n_per_m" => Some(self.section.s_yy_direct_n_m),
            "s_yy_product_n_per_m" => s.s_yy_product_n_m,
            "settle_time_s" => Some(self.values.settle_time_s),
            _ => panic!("{name} is not a bridge run quantity"),
        };
        // Read from JSON, an unmeasured quantity is NaN (null in the file), never infinite.
        x.filter(|v| !v.is_nan())
    }
}
