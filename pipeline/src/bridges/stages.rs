//! The stage functions of this section (registered in `mod.rs`).

use crate::checkpoint::StageCheckpoints;
use crate::output::{json_output, values_output};
use anyhow::{Context, Result};
use rubble_dag::{Outputs, StageInput};
use rubble_experiments::bridge::{
    settle_resumable, summarize, AnalysisOptions, BridgeSystem, ContactParams, PullProtocol,
    SettleCheckpoint, SettleOptions, SettledState,
};
use serde::{Deserialize, Serialize};
use serde_json::json;

/// v2: preparation-only damping, held boulders, settle snapshots, adhesive friction cap.
pub(crate) const SETTLE_VERSION: u32 = 2;

/// v3: the settle time beside the pull's numbers (the gravity check compares it).
/// v4: the narrowest cross-section is taken only between the boulders.
/// v5: both readings of "yield".
pub(crate) const PULL_VERSION: u32 = 5;

/// What a settle reads: the system, its contact law and the settle criterion.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct SettleParams {
    pub system: BridgeSystem,
    pub contact: ContactParams,
    pub settle: SettleOptions,
}

pub(crate) fn settle_stage(input: &StageInput, p: SettleParams) -> Result<Outputs> {
    input.progress.set_length(rubble_dag::FRACTION_STEPS);
    let mut sink = StageCheckpoints::new(input, SETTLE_CHECKPOINT);
    let resume = sink.resume(
        input,
        |cp: &SettleCheckpoint| cp.fits(&p.system, &p.contact, &p.settle),
        |cp| cp.sim.time_s,
    );
    let state = settle_resumable(
        &p.system,
        &p.contact,
        &p.settle,
        resume,
        &mut sink,
        &mut |pr| {
            input.progress.show_fraction(
                pr.fraction,
                format!("t = {:.0} s, E_r = {:.2e}", pr.time_s, pr.value),
            );
        },
    )?;
    if !state.report.settled {
        input.progress.warn(format!(
            "did NOT settle: stopped on its time guard at t = {:.0} s with E_r = {:.2e} (threshold {:.0e}); its values say `settled: false`",
            state.report.time_s, state.report.energy_ratio, state.report.threshold
        ));
    }
    let mut out = json_output(serde_json::to_value(&state.report)?);
    out.insert("state.json".into(), state.to_json()?.into_bytes());
    Ok(out)
}

/// File name of a settle stage's checkpoint in its scratch folder.
pub(crate) const SETTLE_CHECKPOINT: &str = "settle-checkpoint.json";

/// And of a pull's.
pub(crate) const PULL_CHECKPOINT: &str = "pull-checkpoint.json";

/// A `.dryrelaxed` packing: the control's dry packing with cohesion C_s switched on, relaxed to
/// the profile's settle criterion (resumable like a settle).
/// What a relaxation reads: the cohesion it switches on and the criterion it relaxes to.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct RelaxParams {
    pub cs: f64,
    pub settle: SettleOptions,
}

pub(crate) fn relax_stage(input: &StageInput, p: RelaxParams) -> Result<Outputs> {
    let dry_id = input
        .upstream
        .keys()
        .next()
        .context("a relaxation needs its dry packing")?
        .clone();
    let dry = SettledState::from_json(std::str::from_utf8(
        input.upstream_file(&dry_id, "state.json")?,
    )?)?;
    if !dry.report.settled {
        input.progress.warn(format!(
            "relaxes a packing that did not settle (`{dry_id}`: {})",
            dry.report.reason
        ));
    }
    let wet_system = BridgeSystem {
        cohesive: true,
        cs_settle: p.cs,
        ..dry.system.clone()
    };
    input.progress.set_length(rubble_dag::FRACTION_STEPS);
    let mut sink = StageCheckpoints::new(input, SETTLE_CHECKPOINT);
    let resume = sink.resume(
        input,
        |cp: &SettleCheckpoint| cp.fits(&wet_system, &dry.params, &p.settle),
        |cp| cp.sim.time_s,
    );
    let state = rubble_experiments::bridge::relax_with_cohesion(
        &dry,
        p.cs,
        &p.settle,
        resume,
        &mut sink,
        &mut |pr| {
            input.progress.show_fraction(
                pr.fraction,
                format!("relax: t = {:.0} s, E_r = {:.2e}", pr.time_s, pr.value),
            );
        },
    )?;
    if !state.report.settled {
        input.progress.warn(format!(
            "did NOT relax: stopped on its time guard at t = {:.0} s with E_r = {:.2e}; its values say `settled: false`",
            state.report.time_s, state.report.energy_ratio
        ));
    }
    let mut report = serde_json::to_value(&state.report)?;
    report["dry_settle_time_s"] = json!(dry.report.time_s);
    let mut out = json_output(report);
    out.insert("state.json".into(), state.to_json()?.into_bytes());
    Ok(out)
}

/// What a pull reads. A pull that changes a parameter of its settled packing or of the
/// protocol carries that key; the others leave it out, so their cache keys do not depend on the
/// option existing.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) struct PullParams {
    pub cs: f64,
    pub pull: PullProtocol,
    pub analysis: AnalysisOptions,
    /// μ for the pull, replacing the settled packing's (a `.mu` run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mu: Option<f64>,
    /// The ramp's interval and time guard × this (a `.ramp` run).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ramp_interval_factor: Option<f64>,
    /// The friction cap for the pull, replacing the settled packing's (`.drysettle.caprep`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub friction_cap: Option<rubble_dem::FrictionCap>,
}

pub(crate) fn pull_stage(input: &StageInput, mut p: PullParams) -> Result<Outputs> {
    if let Some(f) = p.ramp_interval_factor {
        p.pull.interval_s *= f;
        p.pull.max_time_s *= f;
    }
    let settle_id = input
        .upstream
        .keys()
        .next()
        .context("pull needs its settle stage")?
        .clone();
    let mut state = SettledState::from_json(std::str::from_utf8(
        input.upstream_file(&settle_id, "state.json")?,
    )?)?;
    if let Some(mu) = p.mu {
        state.params.mu = mu;
    }
    if let Some(cap) = p.friction_cap {
        state.params.friction_cap = cap;
    }
    input.progress.set_length(rubble_dag::FRACTION_STEPS);
    if !state.report.settled {
        input.progress.warn(format!(
            "pulls a packing that did not settle (`{settle_id}`: {}); its values say `settled: false`",
            state.report.reason
        ));
    }
    // A slow-ramp pull runs for over an hour: it checkpoints like the settles, and a rerun after
    // a kill resumes (the checkpoint lives under this stage key's scratch folder).
    let mut sink = StageCheckpoints::new(input, PULL_CHECKPOINT);
    let resume = sink.resume(
        input,
        |cp: &rubble_experiments::bridge::PullCheckpoint| cp.cs == p.cs && cp.protocol == p.pull,
        |cp| cp.sim.time_s,
    );
    let rec = rubble_experiments::bridge::pull_resumable(
        &state,
        p.cs,
        &p.pull,
        resume,
        &mut sink,
        &mut |pr| {
            input.progress.show_fraction(
                pr.fraction,
                format!("t = {:.0} s, Δx = {:.2e} m", pr.time_s, pr.value),
            );
        },
    )?;
    let summary = summarize(&state, &rec, &p.analysis)?;
    let mut out = values_output(&super::values::PullValues {
        settled: state.report.settled,
        settle_reason: state.report.reason.clone(),
        settle_time_s: state.report.time_s,
        n_grains: state.n_grains(),
        mean_grain_radius_m: state.mean_grain_radius_m(),
        apart: rec.apart,
        stop_reason: rec.stop_reason.clone(),
        summary,
    });
    for snap in &rec.snapshots {
        let mut vtk = Vec::new();
        snap.write_vtk_to(&mut vtk, &rec.radius)?;
        out.insert(format!("network_{}.vtk", snap.label), vtk);
    }
    out.insert("record.json".into(), serde_json::to_vec(&rec)?);
    Ok(out)
}
