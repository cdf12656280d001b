//! The settle-length reading: each base settle of the layer series continued, on its own clock,
//! until the bridge's geometry has stopped changing (`settle_longer.<run>`), and `settle_length`,
//! which gathers the radius and the centre packing against settle time for every layer count
//! and draws them (`fig_settle_length`).

use super::values::{LongerValues, SettleLengthRun, SettleLengthSystem, SettleLengthValues};
use crate::bridges::runs::Run;
use crate::bridges::stages::SETTLE_CHECKPOINT;
use crate::checkpoint::StageCheckpoints;
use crate::config::Config;
use crate::output::{upstream_values, values_output};
use crate::stats::Sample;
use anyhow::{bail, Context, Result};
use rubble_dag::{Outputs, Stage, StageInput};
use rubble_experiments::bridge::analysis::{bridge_profile, ProfileSpec};
use rubble_experiments::bridge::{
    GeometryCriterion, SettleCheckpoint, SettleOptions, SettledState,
};
use serde::{Deserialize, Serialize};

const VERSION: u32 = 1;
/// v2: the periodic cell's half-width beside the radius.
const SUMMARY_VERSION: u32 = 2;

fn longer_id(run: &Run) -> String {
    format!("settle_longer.{}", run.id())
}

/// The continued settles, their summary and its figure (none when disabled). `settles` are the
/// settle stages the profile already has: every continued settle must start from one.
pub fn stages(
    config: &Config,
    settles: &std::collections::BTreeSet<String>,
) -> Result<Vec<Stage<Config>>> {
    let sl = &config.profile.bridges.settle_length;
    if !sl.enabled {
        return Ok(vec![]);
    }
    let mut stages = vec![];
    let mut ids = vec![];
    for system in &sl.systems {
        for &seed in &sl.seeds {
            let run = Run::new(system, 1.0, true, seed);
            let base = format!("settle.{}", run.id());
            if !settles.contains(&base) {
                bail!(
                    "{}: [bridges.settle_length] continues `{base}`, which this profile does not settle: list systems of [bridges] layer_series and seeds of [bridges] seeds",
                    config.profile_path.display()
                );
            }
            let id = longer_id(&run);
            stages.push(
                Stage::typed(
                    id.clone(),
                    VERSION,
                    format!("§4.2: settle {} on until its geometry is still", run.id()),
                    |c: &Config| LongerParams {
                        settle: longer_options(c),
                    },
                    longer_stage,
                )
                .deps(&[base]),
            );
            ids.push(id);
        }
    }
    let mut deps = ids.clone();
    deps.extend(
        ids.iter()
            .map(|id| id.replacen("settle_longer.", "settle.", 1)),
    );
    stages.push(
        Stage::typed(
            "settle_length",
            SUMMARY_VERSION,
            "§4.2: the bridges' radius and centre packing against settle time, every layer count",
            |c: &Config| {
                let sl = &c.profile.bridges.settle_length;
                SummaryParams {
                    systems: sl.systems.clone(),
                    seeds: sl.seeds.clone(),
                    geometry: sl.geometry,
                    figures: c.paper.figures.clone(),
                }
            },
            summary_stage,
        )
        .deps(&deps),
    );
    Ok(stages)
}

/// The base settle's options with the geometry criterion and the longer guard.
fn longer_options(c: &Config) -> SettleOptions {
    let sl = &c.profile.bridges.settle_length;
    SettleOptions {
        geometry: Some(sl.geometry),
        max_time_s: sl.max_time_s,
        ..c.profile.bridges.settle.clone()
    }
}

/// What a continued settle reads: the base's options with the geometry criterion.
#[derive(Serialize, Deserialize)]
struct LongerParams {
    settle: SettleOptions,
}

fn longer_stage(input: &StageInput, p: LongerParams) -> Result<Outputs> {
    let base_id = input
        .upstream
        .keys()
        .next()
        .context("a continued settle needs its base")?
        .clone();
    let base = SettledState::from_json(std::str::from_utf8(
        input.upstream_file(&base_id, "state.json")?,
    )?)?;
    if base.report.time_s >= p.settle.max_time_s {
        bail!(
            "[bridges.settle_length] max_time_s = {} s is not past `{base_id}`'s {:.0} s: it must be longer than the base settle",
            p.settle.max_time_s,
            base.report.time_s
        );
    }
    input.progress.set_length(rubble_dag::FRACTION_STEPS);
    let mut sink = StageCheckpoints::new(input, SETTLE_CHECKPOINT);
    let resume = sink.resume(
        input,
        |cp: &SettleCheckpoint| cp.fits(&base.system, &base.params, &p.settle),
        |cp| cp.sim.time_s,
    );
    let state = rubble_experiments::bridge::settle_longer(
        &base,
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
            "did NOT come to rest with its geometry still: stopped on its time guard at t = {:.0} s; its values say `settled: false`",
            state.report.time_s
        ));
    }
    let r = &state.report;
    Ok(values_output(&LongerValues {
        settled: r.settled,
        reason: r.reason.clone(),
        base_time_s: base.report.time_s,
        time_s: r.time_s,
        energy_ratio: r.energy_ratio,
        coordination: r.coordination,
        geometry: r.geometry.clone(),
    }))
}

/// (t, radius, centre packing) of a set of positions of `state`'s bodies.
fn measure(state: &SettledState, t_s: f64, pos: &[glam::DVec3]) -> (f64, f64, f64) {
    let r = &state.bodies.radius;
    let r_mean = r[2..].iter().sum::<f64>() / (r.len() - 2) as f64;
    let sys = &state.system;
    match bridge_profile(
        &pos[2..],
        &r[2..],
        (0.5 * sys.box_m[0], 0.5 * sys.box_m[1]),
        [(pos[0].z, r[0]), (pos[1].z, r[1])],
        &ProfileSpec::for_mean_radius(r_mean),
    ) {
        Ok(p) => (t_s, p.mid_plane().outer_radius_m, p.centre_packing_fraction),
        Err(_) => (t_s, f64::NAN, f64::NAN),
    }
}

/// What the settle-length table reads: its runs, the criterion and the figure style.
#[derive(Serialize, Deserialize)]
struct SummaryParams {
    systems: Vec<String>,
    seeds: Vec<u64>,
    geometry: GeometryCriterion,
    figures: crate::output::FiguresConfig,
}

fn summary_stage(input: &StageInput, p: SummaryParams) -> Result<Outputs> {
    let mut systems = vec![];
    let mut curves: Vec<(String, usize, Vec<(f64, f64)>)> = vec![];
    for (k, system) in p.systems.iter().enumerate() {
        let mut runs = vec![];
        let mut cell_half_width_m = f64::NAN;
        for &seed in &p.seeds {
            let run = Run::new(system, 1.0, true, seed);
            let base_id = format!("settle.{}", run.id());
            let base = SettledState::from_json(std::str::from_utf8(
                input.upstream_file(&base_id, "state.json")?,
            )?)?;
            let longer: LongerValues = upstream_values(input, &longer_id(&run))?;
            cell_half_width_m = 0.5 * base.system.box_m[0].min(base.system.box_m[1]);
            // The base's own snapshots (Fig. 3's times), its end, then the continuation.
            let mut series: Vec<(f64, f64, f64)> = base
                .snapshots
                .iter()
                .map(|s| measure(&base, s.t_s, &s.pos))
                .collect();
            series.push(measure(&base, base.report.time_s, &base.bodies.pos));
            for g in &longer.geometry {
                series.push((g.t_s, g.radius_m, g.centre_packing_fraction));
            }
            let end = *series.last().context("a settle with no geometry")?;
            let at_base = series[base.snapshots.len()];
            curves.push((
                format!("{system} s{seed}"),
                k,
                series.iter().map(|s| (s.0, s.1)).collect(),
            ));
            let defined = |x: f64| x.is_finite().then_some(x);
            runs.push(SettleLengthRun {
                seed,
                settled: longer.settled,
                reason: longer.reason.clone(),
                base_time_s: base.report.time_s,
                time_s: longer.time_s,
                radius_at_base_end_m: at_base.1,
                packing_at_base_end: at_base.2,
                radius_m: end.1,
                centre_packing_fraction: end.2,
                series: series
                    .iter()
                    .map(|s| [defined(s.0), defined(s.1), defined(s.2)])
                    .collect(),
            });
        }
        // Over the seeds whose value is defined (JSON null, as the runs write NaN, is not).
        let col = |f: fn(&SettleLengthRun) -> f64| -> Sample {
            Sample::of(
                &runs
                    .iter()
                    .map(f)
                    .filter(|x| x.is_finite())
                    .collect::<Vec<_>>(),
            )
        };
        systems.push(SettleLengthSystem {
            system: system.clone(),
            cell_half_width_m,
            all_still: runs.iter().all(|r| r.settled),
            base_time_s: col(|r| r.base_time_s),
            time_s: col(|r| r.time_s),
            radius_at_base_end_m: col(|r| r.radius_at_base_end_m),
            radius_m: col(|r| r.radius_m),
            packing_at_base_end: col(|r| r.packing_at_base_end),
            centre_packing_fraction: col(|r| r.centre_packing_fraction),
            runs,
        });
    }
    let mut out = values_output(&SettleLengthValues {
        geometry: p.geometry,
        systems,
    });
    use rubble_figures::{palette, render_png, render_svg, Axis, Figure, Layer};
    let (mut t_max, mut r_max) = (1.0f64, 0.1f64);
    for (_, _, pts) in &curves {
        for &(t, r) in pts {
            if t.is_finite() && r.is_finite() {
                t_max = t_max.max(t);
                r_max = r_max.max(r);
            }
        }
    }
    let mut layers = vec![];
    let mut labelled = std::collections::BTreeSet::new();
    for (label, k, pts) in curves {
        // One legend entry per layer count; its seeds share its colour.
        let system = label.split(' ').next().unwrap_or("").to_string();
        layers.push(Layer::Line {
            label: if labelled.insert(k) {
                system
            } else {
                String::new()
            },
            points: pts
                .into_iter()
                .filter(|p| p.1.is_finite())
                .map(|(t, r)| (t / 3600.0, r))
                .collect(),
            color: palette::LAYER_SERIES[k % palette::LAYER_SERIES.len()],
            dashed: false,
        });
    }
    let fig = Figure {
        title: "Bridge radius against settle time (every seed)".into(),
        x: Axis::linear("Settle time [h]", 0.0, (t_max / 3600.0 * 1.05).ceil()),
        y: Axis::linear("Mid-plane half-density radius [m]", 0.0, 1.1 * r_max),
        layers,
        legend: true,
        size_px: (p.figures.width_px, p.figures.height_px),
    };
    out.insert("fig_settle_length.png".into(), render_png(&fig)?);
    out.insert(
        "fig_settle_length.svg".into(),
        render_svg(&fig)?.into_bytes(),
    );
    Ok(out)
}
