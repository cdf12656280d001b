//! The `bridges` stage: ensembles over seeds, layer independence, the C_s scaling, the 1/r̄ law,
//! pooled correction factors, the sensitivity, gravity and preparation checks.

use super::runs::{Run, Variant};
use super::values::*;
use crate::output::{upstream_values, values_output};
use crate::stats::Sample;
use anyhow::{bail, Result};
use rubble_dag::{Outputs, StageInput};
use rubble_experiments::bridge::BridgeSection;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What the ensemble stage reads: the runs it pools and the Hamaker constant of the law.
#[derive(Serialize, Deserialize)]
pub(crate) struct AggParams {
    pub bridges: AggBridges,
    pub hamaker_n_per_m: f64,
}

#[derive(Serialize, Deserialize)]
pub(crate) struct AggBridges {
    pub layer_series: Vec<String>,
    pub control: String,
    pub cohesion_scaling: crate::bridges::config::CohesionScaling,
    pub grain_sweep: Vec<String>,
    pub sensitivity: crate::bridges::config::Sensitivity,
    pub gravity_check: crate::bridges::config::GravityCheck,
    pub preparation_check: crate::bridges::config::PreparationCheck,
    pub gravity: rubble_experiments::bridge::GravitySettings,
    pub gravity_large: Option<crate::bridges::config::LargeGravity>,
    pub seeds: Vec<u64>,
    pub fidelity: crate::bridges::config::GrainCounts,
}

impl AggParams {
    pub fn of(c: &crate::config::Config) -> Self {
        let b = &c.profile.bridges;
        AggParams {
            bridges: AggBridges {
                layer_series: b.layer_series.clone(),
                control: b.control.clone(),
                cohesion_scaling: b.cohesion_scaling.clone(),
                grain_sweep: b.grain_sweep.clone(),
                sensitivity: b.sensitivity.clone(),
                gravity_check: b.gravity_check.clone(),
                preparation_check: b.preparation_check.clone(),
                gravity: b.gravity,
                gravity_large: b.gravity_large,
                seeds: b.seeds.clone(),
                fidelity: b.fidelity,
            },
            hamaker_n_per_m: c.paper.strength.hamaker_n_per_m,
        }
    }
}

/// The headline quantities the gravity check compares (name in `describe`'s output).
pub(crate) const GRAVITY_CHECK_QUANTITIES: [&str; 7] = [
    "settle_time_s",
    "yield_stress_pa",
    "max_tension_n",
    "onset_delta_f_n",
    "linear_slope_n_per_m",
    "tension_fraction_at_yield",
    "centre_packing_fraction",
];

/// Every seed's pull of (system, cs, cohesive).
pub(crate) fn summaries(
    input: &StageInput,
    system: &str,
    cs: f64,
    cohesive: bool,
    seeds: &[u64],
) -> Result<Vec<Pull>> {
    variant_summaries(input, system, cs, cohesive, seeds, Variant::Base)
}

pub(crate) fn variant_summaries(
    input: &StageInput,
    system: &str,
    cs: f64,
    cohesive: bool,
    seeds: &[u64],
    variant: Variant,
) -> Result<Vec<Pull>> {
    seeds
        .iter()
        .map(|&seed| {
            let id = Run::new(system, cs, cohesive, seed).with(variant).id();
            pull_values(input, &format!("pull.{id}"))
        })
        .collect()
}

/// A bridge pull's values with its mid-plane section ([`BridgeSection`]: its radius, area and
/// stresses). Every reader of a pull's bridge radius or stress goes through here, so each has
/// one definition whatever the run recorded beside it (its `summary.profile.radius_m` and
/// `summary.yield_stress_pa` are the narrowest slab's, a shape diagnostic).
pub(crate) fn pull_values(input: &StageInput, pull_id: &str) -> Result<Pull> {
    // Read through its type: a pull whose values do not round-trip is refused here.
    let values: PullValues = upstream_values(input, pull_id)?;
    let s = &values.summary;
    if s.profile.slabs.is_empty() {
        bail!("{pull_id}: values.json has no summary.profile.slabs");
    }
    let section = BridgeSection::of(
        &s.profile,
        s.max_tension_n,
        s.yield_delta_f_n.filter(|f| !f.is_nan()),
        values.mean_grain_radius_m,
    );
    Ok(Pull { values, section })
}

/// Mean ± sd over seeds of every headline quantity of a set of pulls; runs that could not
/// measure a quantity are left out of it and its count says so.
pub(crate) fn describe_runs(rows: &[Pull]) -> RunStats {
    let stat = |name: &str| {
        Sample::of(
            &rows
                .iter()
                .filter_map(|p| p.quantity(name))
                .collect::<Vec<_>>(),
        )
    };
    let s_yy_product = stat("s_yy_product_n_per_m");
    // The product in the convention of the paper's printed s_yy: its 1.56e-4 N/m is its own
    // factors' product divided by π (row corrected_s_yy_from_factors), i.e. a force per π r_b²
    // rather than per r_b²; the same π divides ours, so the row compares like with like.
    let over_pi: Vec<f64> = s_yy_product
        .values
        .iter()
        .filter(|x| x.is_finite())
        .map(|x| x / std::f64::consts::PI)
        .collect();
    RunStats {
        yield_stress_pa: stat("yield_stress_pa"),
        yield_delta_f_over_section_pa: stat("yield_delta_f_over_section_pa"),
        max_tension_n: stat("max_tension_n"),
        max_connected_delta_f_n: stat("max_connected_delta_f_n"),
        onset_delta_f_n: stat("onset_delta_f_n"),
        linear_slope_n_per_m: stat("linear_slope_n_per_m"),
        bridge_radius_m: stat("bridge_radius_m"),
        centre_packing_fraction: stat("centre_packing_fraction"),
        tension_fraction_at_yield: stat("tension_fraction_at_yield"),
        cone_mean_abs_cos_at_yield: stat("cone_mean_abs_cos_at_yield"),
        tension_force_ratio_at_yield: stat("tension_force_ratio_at_yield"),
        coordination_at_yield: stat("coordination_at_yield"),
        s_yy_direct_n_per_m: stat("s_yy_direct_n_per_m"),
        s_yy_product_n_per_m: s_yy_product,
        s_yy_product_over_pi_n_per_m: Sample::of(&over_pi),
        settle_time_s: stat("settle_time_s"),
        all_settled: rows.iter().all(|p| p.values.settled),
        all_apart: rows.iter().all(|p| p.values.apart),
    }
}

pub(crate) fn aggregate_stage(input: &StageInput, p: AggParams) -> Result<Outputs> {
    let b = &p.bridges;
    let describe = describe_runs;
    let mut layers = BTreeMap::new();
    let mut pool = vec![];
    for s in &b.layer_series {
        let rows = summaries(input, s, 1.0, true, &b.seeds)?;
        layers.insert(s.clone(), describe(&rows));
        pool.extend(rows);
    }
    // §4.3's correction factors come from "our simulations": every seed of every layer count.
    let layer_pool = describe(&pool);
    let ratio = &layer_pool.tension_force_ratio_at_yield;
    let inverse = match ratio.mean() {
        // First-order propagation: sd(1/x) = sd(x)/x².
        Some(m) => Estimate {
            n: ratio.n(),
            mean: Some(1.0 / m),
            sd: ratio.sd().map(|s| s / (m * m)),
        },
        None => Estimate::default(),
    };
    let control = describe(&summaries(input, &b.control, 0.0, false, &b.seeds)?);
    let mut scaling = vec![];
    let mut by_cs = BTreeMap::new();
    for &cs in &b.cohesion_scaling.cs {
        let rows = summaries(input, &b.cohesion_scaling.system, cs, true, &b.seeds)?;
        let y = Sample::of(
            &rows
                .iter()
                .filter_map(|p| p.quantity("yield_stress_pa").map(|s| s / cs))
                .collect::<Vec<_>>(),
        );
        by_cs.insert(format!("{cs}"), y.clone());
        scaling.push(CohesionRun {
            cs,
            yield_stress_over_cs_pa: y,
            all: describe(&rows),
        });
    }
    // σ_Y = s / r̄: least squares through the origin in x = 1/r̄ over every seed of every system.
    let mut sweep = vec![];
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for s in &b.grain_sweep {
        let rows = summaries(input, s, 1.0, true, &b.seeds)?;
        for p in &rows {
            let r = Some(p.values.mean_grain_radius_m).filter(|r| !r.is_nan());
            if let (Some(r), Some(y)) = (r, p.quantity("yield_stress_pa")) {
                sxx += 1.0 / (r * r);
                sxy += y / r;
            }
        }
        let r = rows
            .first()
            .map(|p| p.values.mean_grain_radius_m)
            .filter(|r| !r.is_nan());
        sweep.push(GrainSystem {
            system: s.clone(),
            mean_grain_radius_m: r,
            all: describe(&rows),
        });
    }
    if sweep.is_empty() {
        bail!("profile lists no grain_sweep systems");
    }
    let fitted_s_yy = sxy / sxx;

    // Sensitivity: the same system with k_n scaled or another μ, beside the base runs.
    let sens = &b.sensitivity;
    let mut sensitivity = vec![SensitivityRun {
        change: "none".into(),
        all: describe(&summaries(input, &sens.system, 1.0, true, &b.seeds)?),
    }];
    for (label, v) in sens
        .kn_factors
        .iter()
        .map(|&f| (format!("k_n × {f}"), Variant::KnFactor(f)))
        .chain(
            sens.mu
                .iter()
                .map(|&m| (format!("μ = {m}"), Variant::Mu(m))),
        )
    {
        let rows = variant_summaries(input, &sens.system, 1.0, true, &b.seeds, v)?;
        sensitivity.push(SensitivityRun {
            change: label,
            all: describe(&rows),
        });
    }

    // Gravity check: a headline number passes when a cheaper gravity moves its seed mean by less
    // than the reference runs' seed standard deviation (the ensemble spread).
    let g = &b.gravity_check;
    let seeds_of = |v: Variant| variant_summaries(input, &g.system, 1.0, true, &g.seeds, v);
    let dr = describe(&seeds_of(Variant::ReferenceGravity)?);
    let compare = |dp: &RunStats| -> (Vec<GravityQuantity>, bool) {
        let mut checks = vec![];
        for q in GRAVITY_CHECK_QUANTITIES {
            let (sp, sr) = (
                dp.quantity(q).expect("a listed quantity"),
                dr.quantity(q).expect("a listed quantity"),
            );
            let (mp, mr, sd) = (sp.mean(), sr.mean(), sr.sd());
            let shift = mp.zip(mr).map(|(a, b)| a - b);
            let within = shift.zip(sd).map(|(d, s)| d.abs() < s);
            // Beside the criterion (the shift below the reference seeds' sd): the shift over its
            // standard error (Welch), i.e. whether 3 seeds a side can tell the two modes apart.
            let var_of_mean = |s: &Sample| s.sd().map(|sd| sd * sd / s.n() as f64);
            let se = var_of_mean(sp)
                .zip(var_of_mean(sr))
                .map(|(a, b)| (a + b).sqrt());
            let t = shift.zip(se).and_then(|(d, e)| (e > 0.0).then_some(d / e));
            checks.push(GravityQuantity {
                quantity: q.to_string(),
                profile: sp.clone(),
                reference: sr.clone(),
                shift,
                reference_sd: sd,
                within_spread: within,
                shift_over_standard_error: t,
            });
        }
        let all_within = checks.iter().all(|c| c.within_spread == Some(true));
        (checks, all_within)
    };
    let (checks, all_within) = compare(&describe(&seeds_of(Variant::Base)?));
    let large = match &b.gravity_large {
        Some(l) => {
            let (checks, all_within) = compare(&describe(&seeds_of(Variant::LargeGravity)?));
            Some(LargeGravityCheck {
                gravity: *l,
                quantities: checks,
                all_within_spread: all_within,
            })
        }
        None => None,
    };
    // Preparation check: the same seeds settled cohesive (base) and settled dry, both pulled at C_s = 1.
    let pc = &b.preparation_check;
    let preparation = PreparationCheckValues {
        system: pc.system.clone(),
        seeds: pc.seeds.clone(),
        settled_cohesive: describe(&summaries(input, &pc.system, 1.0, true, &pc.seeds)?),
        settled_dry: describe(&variant_summaries(
            input,
            &pc.system,
            1.0,
            true,
            &pc.seeds,
            Variant::DrySettle,
        )?),
    };
    Ok(values_output(&BridgesValues {
        fidelity: b.fidelity,
        seeds: b.seeds.clone(),
        hamaker_n_per_m: p.hamaker_n_per_m,
        layers,
        layer_pool,
        correction: Correction {
            tension_force_ratio_inverse: inverse,
        },
        control,
        cohesion_scaling: CohesionScaling {
            system: b.cohesion_scaling.system.clone(),
            runs: scaling,
            yield_over_cs_pa: by_cs,
        },
        grain_sweep: GrainSweep {
            systems: sweep,
            fitted_s_yy_n_per_m: fitted_s_yy,
        },
        sensitivity: Sensitivity {
            system: sens.system.clone(),
            runs: sensitivity,
        },
        gravity_check: GravityCheckValues {
            system: g.system.clone(),
            seeds: g.seeds.clone(),
            profile_gravity: b.gravity,
            reference_gravity: g.reference,
            quantities: checks,
            all_within_spread: all_within,
            large,
        },
        preparation_check: preparation,
    }))
}
