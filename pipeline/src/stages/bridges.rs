//! The granular-bridge experiments (§4.1–4.3) as stages: one `settle.<run>` and one `pull.<run>`
//! per (system, C_s, seed) named in the profile, then `bridges` (ensembles, cohesion scaling,
//! grain-size sweep, correction factors) and `fig_bridges` (Figs. 3–8).
//!
//! A run id reads like the paper: `L2_2-3.cs0.5.s1` is two layers of 2–3 cm grains with cohesion
//! scaled by 0.5, seed 1; `L1_2-3.dry.s1` is the non-cohesive control.

use super::json_output;
use crate::config::{BridgesConfig, Config};
use crate::dag::{Outputs, Stage, StageInput};
use anyhow::{bail, Context, Result};
use rubble_experiments::bridge::{
    pull, settle, summarize, AnalysisOptions, BridgeSystem, Fidelity, SettledState,
};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

/// One simulated bridge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Run {
    pub system: String,
    pub cs: f64,
    pub cohesive: bool,
    pub seed: u64,
}

impl Run {
    pub fn id(&self) -> String {
        if self.cohesive {
            format!("{}.cs{}.s{}", self.system, self.cs, self.seed)
        } else {
            format!("{}.dry.s{}", self.system, self.seed)
        }
    }
}

/// `L<n>_<a>` or `L<n>_<a>-<b>` (sizes in cm) → (layers, d_min_m, d_max_m).
pub fn parse_system(name: &str) -> Result<(u32, f64, f64)> {
    let bad = || {
        anyhow::anyhow!(
            "bridge system `{name}`: expected L<layers>_<size cm> or L<layers>_<min>-<max> (e.g. L1_2-3, L4_2)"
        )
    };
    let rest = name.strip_prefix('L').ok_or_else(bad)?;
    let (layers, sizes) = rest.split_once('_').ok_or_else(bad)?;
    let layers: u32 = layers.parse().map_err(|_| bad())?;
    let (a, b) = sizes.split_once('-').unwrap_or((sizes, sizes));
    let cm = |s: &str| s.parse::<f64>().map(|v| v / 100.0).map_err(|_| bad());
    Ok((layers, cm(a)?, cm(b)?))
}

/// Every run the profile asks for, each once, in a stable order.
pub fn runs(b: &BridgesConfig) -> Vec<Run> {
    let mut out: Vec<Run> = vec![];
    let mut push = |system: &str, cs: f64, cohesive: bool| {
        for &seed in &b.seeds {
            let r = Run {
                system: system.into(),
                cs,
                cohesive,
                seed,
            };
            if !out.contains(&r) {
                out.push(r);
            }
        }
    };
    for s in &b.layer_series {
        push(s, 1.0, true);
    }
    push(&b.control, 0.0, false);
    for &cs in &b.cohesion_scaling.cs {
        push(&b.cohesion_scaling.system, cs, true);
    }
    for s in &b.grain_sweep {
        push(s, 1.0, true);
    }
    out
}

fn system_for(b: &BridgesConfig, run: &Run) -> Result<BridgeSystem> {
    let (layers, d_min, d_max) = parse_system(&run.system)?;
    let mut s = BridgeSystem::paper(layers, d_min, d_max, run.cohesive, run.seed)?;
    s.cs_settle = if run.cohesive { run.cs } else { 0.0 };
    s.gravity = b.gravity;
    let fidelity = match b.fidelity.as_str() {
        "paper" => Fidelity::Paper,
        _ => Fidelity::Quick {
            grains_per_layer: b.quick_grains_per_layer,
        },
    };
    Ok(s.with_fidelity(fidelity)?)
}

/// The settle and pull stages of every run, plus the aggregate and figure stages.
pub fn stages(config: &Config) -> Result<Vec<Stage<Config>>> {
    let b = &config.profile.bridges;
    let mut stages = vec![];
    if !b.enabled {
        return Ok(stages);
    }
    let mut pulls = vec![];
    for run in runs(b) {
        let system = system_for(b, &run).with_context(|| {
            format!(
                "{}: [bridges] run {}",
                config.profile_path.display(),
                run.id()
            )
        })?;
        let id = run.id();
        let settle_id = format!("settle.{id}");
        let pull_id = format!("pull.{id}");
        let sys = serde_json::to_value(&system)?;
        stages.push(Stage::new(
            settle_id.clone(),
            1,
            format!("§4.1: settle {id} until E_r < threshold"),
            move |c: &Config| json!({"system": sys, "contact": c.profile.bridges.contact, "settle": c.profile.bridges.settle}),
            settle_stage,
        ));
        let cs = if run.cohesive { run.cs } else { 0.0 };
        stages.push(
            Stage::new(
                pull_id.clone(),
                1,
                format!("§4.1: pull {id} apart (hold 5 s, +10 % every 5 s)"),
                move |c: &Config| json!({"cs": cs, "pull": c.profile.bridges.pull, "analysis": c.profile.bridges.analysis}),
                pull_stage,
            )
            .deps(&[settle_id]),
        );
        pulls.push(pull_id);
    }
    let pull_deps = pulls.clone();
    stages.push(
        Stage::new(
            "bridges",
            1,
            "§4.2–4.3: ensembles, layer independence, C_s scaling, 1/r̄ law, correction factors",
            |c: &Config| {
                json!({"bridges": {
                "layer_series": c.profile.bridges.layer_series,
                "control": c.profile.bridges.control,
                "cohesion_scaling": c.profile.bridges.cohesion_scaling,
                "grain_sweep": c.profile.bridges.grain_sweep,
                "seeds": c.profile.bridges.seeds,
                "fidelity": c.profile.bridges.fidelity,
            }, "hamaker_n_per_m": c.paper.strength.hamaker_n_per_m})
            },
            aggregate_stage,
        )
        .deps(&pull_deps),
    );
    Ok(stages)
}

fn settle_stage(input: &StageInput) -> Result<Outputs> {
    #[derive(Deserialize)]
    struct P {
        system: BridgeSystem,
        contact: rubble_experiments::bridge::ContactParams,
        settle: rubble_experiments::bridge::SettleOptions,
    }
    let p: P = input.params()?;
    input.progress.set_length(1000);
    let state = settle(&p.system, &p.contact, &p.settle, &mut |pr| {
        input.progress.set_position((pr.fraction * 1000.0) as u64);
        input
            .progress
            .set_message(format!("t = {:.0} s, E_r = {:.2e}", pr.time_s, pr.value));
    })?;
    let mut out = json_output(serde_json::to_value(&state.report)?);
    out.insert("state.json".into(), state.to_json()?.into_bytes());
    Ok(out)
}

fn pull_stage(input: &StageInput) -> Result<Outputs> {
    #[derive(Deserialize)]
    struct P {
        cs: f64,
        pull: rubble_experiments::bridge::PullProtocol,
        analysis: AnalysisOptions,
    }
    let p: P = input.params()?;
    let settle_id = input
        .upstream
        .keys()
        .next()
        .context("pull needs its settle stage")?
        .clone();
    let state = SettledState::from_json(std::str::from_utf8(
        input.upstream_file(&settle_id, "state.json")?,
    )?)?;
    input.progress.set_length(1000);
    let rec = pull(&state, p.cs, &p.pull, &mut |pr| {
        input.progress.set_position((pr.fraction * 1000.0) as u64);
        input
            .progress
            .set_message(format!("t = {:.0} s, Δx = {:.2e} m", pr.time_s, pr.value));
    })?;
    let summary = summarize(&state, &rec, &p.analysis)?;
    let mut out = json_output(json!({
        "settled": state.report.settled,
        "settle_reason": state.report.reason,
        "n_grains": state.n_grains(),
        "mean_grain_radius_m": state.mean_grain_radius_m(),
        "apart": rec.apart,
        "stop_reason": rec.stop_reason,
        "summary": summary,
    }));
    for snap in &rec.snapshots {
        let mut vtk = Vec::new();
        snap.write_vtk_to(&mut vtk, &rec.radius)?;
        out.insert(format!("network_{}.vtk", snap.label), vtk);
    }
    out.insert("record.json".into(), serde_json::to_vec(&rec)?);
    Ok(out)
}

fn mean_sd(xs: &[f64]) -> Value {
    let n = xs.len() as f64;
    if xs.is_empty() {
        return json!({"n": 0});
    }
    let m = xs.iter().sum::<f64>() / n;
    let sd = if xs.len() > 1 {
        (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        f64::NAN
    };
    json!({"n": xs.len(), "mean": m, "sd": if sd.is_finite() { json!(sd) } else { Value::Null }, "values": xs})
}

#[derive(Deserialize)]
struct AggParams {
    bridges: AggBridges,
    hamaker_n_per_m: f64,
}

#[derive(Deserialize)]
struct AggBridges {
    layer_series: Vec<String>,
    control: String,
    cohesion_scaling: crate::config::CohesionScaling,
    grain_sweep: Vec<String>,
    seeds: Vec<u64>,
    fidelity: String,
}

/// The pull stage's `values.json` for every seed of (system, cs, cohesive). Read as JSON, not as
/// `BridgeSummary`: quantities a run could not measure are NaN there and null here.
fn summaries(
    input: &StageInput,
    system: &str,
    cs: f64,
    cohesive: bool,
    seeds: &[u64],
) -> Result<Vec<Value>> {
    seeds
        .iter()
        .map(|&seed| {
            let id = Run {
                system: system.into(),
                cs,
                cohesive,
                seed,
            }
            .id();
            input.upstream_json(&format!("pull.{id}"), "values.json")
        })
        .collect()
}

fn aggregate_stage(input: &StageInput) -> Result<Outputs> {
    let p: AggParams = input.params()?;
    let b = &p.bridges;
    // Mean ± sd over seeds of a summary quantity (a JSON pointer under `summary`); runs that could
    // not measure it are left out and the count says so.
    let stat = |rows: &[Value], ptr: &str| {
        mean_sd(
            &rows
                .iter()
                .filter_map(|v| v["summary"].pointer(ptr).and_then(Value::as_f64))
                .collect::<Vec<_>>(),
        )
    };
    let describe = |rows: &[Value]| {
        let mut d = serde_json::Map::new();
        for (name, ptr) in [
            ("yield_stress_pa", "/yield_stress_pa"),
            ("max_tension_n", "/max_tension_n"),
            ("max_connected_delta_f_n", "/max_connected_delta_f_n"),
            ("onset_delta_f_n", "/onset/delta_f_n"),
            ("linear_slope_n_per_m", "/linear/fit/slope"),
            ("bridge_radius_m", "/profile/radius_m"),
            (
                "centre_packing_fraction",
                "/profile/centre_packing_fraction",
            ),
            ("tension_fraction_at_yield", "/factors/tension_fraction"),
            ("cone_mean_abs_cos_at_yield", "/factors/cone_mean_abs_cos"),
            (
                "tension_force_ratio_at_yield",
                "/factors/tension_force_ratio",
            ),
            ("coordination_at_yield", "/factors/coordination"),
            ("s_yy_direct_n_per_m", "/s_yy_direct_n_m"),
            ("s_yy_product_n_per_m", "/s_yy_product_n_m"),
        ] {
            d.insert(name.into(), stat(rows, ptr));
        }
        d.insert(
            "all_settled".into(),
            json!(rows.iter().all(|v| v["settled"].as_bool() == Some(true))),
        );
        d.insert(
            "all_apart".into(),
            json!(rows.iter().all(|v| v["apart"].as_bool() == Some(true))),
        );
        Value::Object(d)
    };
    let mut layers = serde_json::Map::new();
    for s in &b.layer_series {
        layers.insert(
            s.clone(),
            describe(&summaries(input, s, 1.0, true, &b.seeds)?),
        );
    }
    let control = describe(&summaries(input, &b.control, 0.0, false, &b.seeds)?);
    let mut scaling = vec![];
    for &cs in &b.cohesion_scaling.cs {
        let rows = summaries(input, &b.cohesion_scaling.system, cs, true, &b.seeds)?;
        let y = mean_sd(
            &rows
                .iter()
                .filter_map(|v| v["summary"]["yield_stress_pa"].as_f64().map(|s| s / cs))
                .collect::<Vec<_>>(),
        );
        scaling.push(json!({"cs": cs, "yield_stress_over_cs_pa": y, "all": describe(&rows)}));
    }
    // σ_Y = s / r̄: least squares through the origin in x = 1/r̄ over every seed of every system.
    let mut sweep = vec![];
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for s in &b.grain_sweep {
        let rows = summaries(input, s, 1.0, true, &b.seeds)?;
        for v in &rows {
            if let (Some(r), Some(y)) = (
                v["mean_grain_radius_m"].as_f64(),
                v["summary"]["yield_stress_pa"].as_f64(),
            ) {
                sxx += 1.0 / (r * r);
                sxy += y / r;
            }
        }
        let r = rows.first().and_then(|v| v["mean_grain_radius_m"].as_f64());
        sweep.push(json!({"system": s, "mean_grain_radius_m": r, "all": describe(&rows)}));
    }
    if sweep.is_empty() {
        bail!("profile lists no grain_sweep systems");
    }
    let fitted_s_yy = sxy / sxx;
    Ok(json_output(json!({
        "fidelity": b.fidelity,
        "seeds": b.seeds,
        "hamaker_n_per_m": p.hamaker_n_per_m,
        "layers": layers,
        "control": control,
        "cohesion_scaling": {"system": b.cohesion_scaling.system, "runs": scaling},
        "grain_sweep": {"systems": sweep, "fitted_s_yy_n_per_m": fitted_s_yy},
    })))
}
