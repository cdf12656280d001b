//! One run's headline numbers from its settled state and pull record.

use super::analysis::*;
use super::pull::{correction_factors, PullRecord};
use super::state::SettledState;
use super::system::{BOTTOM, TOP};
use crate::error::Result;
use serde::{Deserialize, Serialize};

/// Analysis choices (defaults stated in [`AnalysisOptions::default`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnalysisOptions {
    /// Relative tolerance of the proportional part (max residual / Δf range of the window).
    pub linear_rel_tol: f64,
    /// Fewest quasi-static points in the linear window.
    pub linear_min_points: usize,
    /// Shape measurement (None: [`ProfileSpec::for_mean_radius`] of the run's r̄).
    pub profile: Option<ProfileSpec>,
}

impl Default for AnalysisOptions {
    /// 5 % residual tolerance, ≥ 3 points.
    fn default() -> Self {
        Self {
            linear_rel_tol: 0.05,
            linear_min_points: 3,
            profile: None,
        }
    }
}

/// Headline numbers of one pull.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BridgeSummary {
    /// Strain onset (None if the separation never left the noise).
    pub onset: Option<Onset>,
    /// Line through the quasi-static (load-step end) points from the onset to yield.
    pub linear: Option<Proportional>,
    /// Δf at the yield point (end of proportionality) \[N\].
    pub yield_delta_f_n: Option<f64>,
    /// Time of the yield point \[s\].
    pub yield_t_s: Option<f64>,
    /// Largest load-step mean of the bridge tension \[N\].
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub max_tension_n: f64,
    /// Largest Δf while the bridge still connected the boulders \[N\].
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub max_connected_delta_f_n: f64,
    /// Shape of the settled bridge.
    pub profile: BridgeProfile,
    /// Max tension / the narrowest slab's area \[Pa\]. Kept as the run recorded it; the yield
    /// stress of the report is [`BridgeSection`]'s, over the mid-plane section.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub yield_stress_pa: f64,
    /// The same bridge read the other ways the paper's text allows.
    pub yield_readings: YieldReadings,
    /// Correction factors at the yield point (cohesive runs).
    pub factors: Option<CorrectionFactors>,
    /// s_yy = yield stress × r̄ \[N/m\].
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub s_yy_direct_n_m: f64,
    /// s_yy = ideal law (measured C#, φ) × measured factors \[N/m\].
    pub s_yy_product_n_m: Option<f64>,
}

/// "Yield stress" by both readings the paper's text allows: it defines the yield limit as "the
/// end of the proportionality region in the stress-strain plot", while its Fig. 4 plots the
/// applied net pull Δf and its Fig. 7 a normal stress. So the force is the bridge's largest
/// internal tension (the base) or the applied Δf at the end of proportionality, over the
/// narrowest section. That section is a full disc (the narrowest slab is taken among those with
/// no hole, so its area is π r_b² of the measured radius): the paper's π r_b² reading is the same
/// area, not a third one.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct YieldReadings {
    /// Largest tension / narrowest section \[Pa\] (= `yield_stress_pa`).
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub tension_over_section_pa: f64,
    /// Δf at the end of proportionality / narrowest section \[Pa\] (None without a linear part).
    pub delta_f_over_section_pa: Option<f64>,
}

impl YieldReadings {
    /// From the two forces and the profile's narrowest section.
    pub fn new(max_tension_n: f64, yield_delta_f_n: Option<f64>, profile: &BridgeProfile) -> Self {
        YieldReadings {
            tension_over_section_pa: max_tension_n / profile.area_m2,
            delta_f_over_section_pa: yield_delta_f_n.map(|f| f / profile.area_m2),
        }
    }
}

/// Analyse one pull of one settled state.
pub fn summarize(
    settled: &SettledState,
    rec: &PullRecord,
    opt: &AnalysisOptions,
) -> Result<BridgeSummary> {
    let s = &rec.samples;
    let t: Vec<f64> = s.iter().map(|x| x.t_s).collect();
    let x: Vec<f64> = s.iter().map(|x| x.separation_change_m).collect();
    let y: Vec<f64> = s.iter().map(|x| x.delta_f_n).collect();
    let tension: Vec<f64> = s.iter().map(|x| x.bridge_tension_n).collect();
    let p = &rec.protocol;
    let floor = p.onset_floor_m.max(elastic_stretch_limit_m(
        settled.system.layers,
        rec.hamaker_effective_n_m,
        0.5 * settled.system.d_max_m,
        settled.params.kn_n_m,
    ));
    let onset = strain_onset(&t, &x, &y, p.hold_s, p.onset_noise_multiple, floor).ok();
    let ends = load_step_ends(&t, p.hold_s, p.interval_s);
    let (mut linear, mut yield_df, mut yield_t, mut factors) = (None, None, None, None);
    if let Some(o) = &onset {
        let q: Vec<usize> = ends.iter().cloned().filter(|&i| i >= o.index).collect();
        let qx: Vec<f64> = q.iter().map(|&i| x[i]).collect();
        let qy: Vec<f64> = q.iter().map(|&i| y[i]).collect();
        if let Ok(l) = proportional_limit(&qx, &qy, 0, opt.linear_rel_tol, opt.linear_min_points) {
            let iy = q[l.end_index];
            yield_df = Some(y[iy]);
            yield_t = Some(t[iy]);
            if rec.hamaker_effective_n_m > 0.0 {
                factors =
                    correction_factors(&s[iy], rec.hamaker_effective_n_m, rec.mean_grain_radius_m)
                        .ok();
            }
            linear = Some(l);
        }
    }
    let (_, max_tension) = max_load_step_mean(&t, &tension, p.hold_s, p.interval_s)?;
    let max_connected = s
        .iter()
        .filter(|x| x.connected)
        .map(|x| x.delta_f_n)
        .fold(f64::NEG_INFINITY, f64::max);
    let spec = opt
        .profile
        .unwrap_or_else(|| ProfileSpec::for_mean_radius(rec.mean_grain_radius_m));
    let boulders = [
        (settled.bodies.pos[BOTTOM].z, settled.bodies.radius[BOTTOM]),
        (settled.bodies.pos[TOP].z, settled.bodies.radius[TOP]),
    ];
    let profile = bridge_profile(
        &settled.bodies.pos[2..],
        &settled.bodies.radius[2..],
        (0.5 * settled.system.box_m[0], 0.5 * settled.system.box_m[1]),
        boulders,
        &spec,
    )?;
    let yield_readings = YieldReadings::new(max_tension, yield_df, &profile);
    let yield_stress = yield_readings.tension_over_section_pa;
    let s_direct = yield_stress * rec.mean_grain_radius_m;
    let s_product = factors.as_ref().map(|f| {
        s_yy_from_factors(
            rec.hamaker_effective_n_m,
            f,
            profile.centre_packing_fraction,
        )
    });
    Ok(BridgeSummary {
        onset,
        linear,
        yield_delta_f_n: yield_df,
        yield_t_s: yield_t,
        max_tension_n: max_tension,
        max_connected_delta_f_n: max_connected,
        profile,
        yield_stress_pa: yield_stress,
        yield_readings,
        factors,
        s_yy_direct_n_m: s_direct,
        s_yy_product_n_m: s_product,
    })
}
