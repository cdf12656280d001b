//! The stage functions of this section (registered in `mod.rs`).

use super::values::*;
use crate::bridges::values::BridgesValues;
use crate::checkpoint::StageCheckpoints;
use crate::output::{upstream_values, values_output};
use crate::stats::Sample;
use anyhow::{Context, Result};
use glam::DVec3;
use rubble_dag::{Outputs, StageInput};
use rubble_experiments::bridge::ContactParams;
use rubble_experiments::pond::{
    prepare, pull_resumable, PondCheckpoint, PondPullCheckpoint, PondSpec, PondState,
    PrepareOptions, PullOptions, PullSample,
};
use serde::{Deserialize, Serialize};

pub fn settle_id(radius_m: f64, seed: u64) -> String {
    format!("pond_settle.R{radius_m}.s{seed}")
}

pub fn pull_id(radius_m: f64, seed: u64, rate_factor: f64) -> String {
    if rate_factor == 1.0 {
        format!("pond_pull.R{radius_m}.s{seed}")
    } else {
        format!("pond_pull.R{radius_m}.s{seed}.tau{rate_factor}")
    }
}

/// The L4 2–3 bridge pull the paper sets beside the pond (when the bridges ran it).
pub(crate) const L4_BRIDGE_PULL: &str = "pull.L4_2-3.cs1.s1";

pub(crate) const CHECKPOINT: &str = "pond-checkpoint.json";

pub(crate) const PULL_CHECKPOINT: &str = "pond-pull-checkpoint.json";

/// Legacy VTK of the pond's spheres (ParaView: Glyph filter, scale by radius; group 1 is the
/// boulder).
pub(crate) fn vtk(pos: &[DVec3], radius: &[f64]) -> Vec<u8> {
    let mut b = rubble_dem::Bodies::new();
    for i in 0..pos.len() {
        b.push_sphere(
            pos[i],
            DVec3::ZERO,
            radius[i],
            rubble_experiments::bridge::system::DENSITY_KG_M3,
            u32::from(i == 0),
            0,
            rubble_dem::Constraint::Free,
        );
    }
    rubble_dem::io::vtk_bodies(&b).into_bytes()
}

/// What a pond's fill and settle reads: its seed, its bowl and the pond's physics.
#[derive(Serialize, Deserialize)]
pub(crate) struct SettleParams {
    pub seed: u64,
    pub radius_m: f64,
    pub spec: PondSpec,
    pub contact: ContactParams,
    pub prepare: PrepareOptions,
}

pub(crate) fn settle_stage(input: &StageInput, p: SettleParams) -> Result<Outputs> {
    let spec = PondSpec {
        container_radius_m: p.radius_m,
        ..p.spec
    };
    input.progress.set_length(rubble_dag::FRACTION_STEPS);
    let mut sink = StageCheckpoints::new(input, CHECKPOINT);
    let resume = sink.resume(
        input,
        |cp: &PondCheckpoint| {
            cp.spec == spec
                && cp.seed == p.seed
                && cp.contact == p.contact
                && cp.prepare == p.prepare
        },
        |cp| cp.sim.time_s,
    );
    let s = prepare(
        &spec,
        p.seed,
        &p.contact,
        &p.prepare,
        resume,
        &mut sink,
        &mut |pr| {
            input.progress.show_fraction(
                pr.fraction,
                format!(
                    "{}: t = {:.0} s, E_r = {:.2e}",
                    pr.stage, pr.time_s, pr.value
                ),
            );
        },
    )?;
    let r = &s.report;
    if !r.settled {
        input.progress.warn(format!(
            "did NOT settle: stopped on its time guard at t = {:.0} s with E_r = {:.2e}; its values say `settled: false`",
            r.time_s, r.energy_ratio
        ));
    }
    let mut out = values_output(&PondSettleValues {
        settled: r.settled,
        reason: r.reason.clone(),
        n_filled: r.n_filled,
        n_grains: r.n_grains,
        skim_time_s: r.skim_time_s,
        time_s: r.time_s,
        steps: r.steps,
        dt_s: s.dt_s,
        energy_ratio: r.energy_ratio,
        stats: r.stats.clone(),
        boulder_weight_n: spec.boulder_weight_n(),
        single_bond_n: spec.single_bond_n(p.contact.hamaker_n_m),
        mean_grain_radius_m: spec.mean_grain_radius_m(),
    });
    out.insert("state.json".into(), serde_json::to_vec(&s)?);
    out.insert("pond.vtk".into(), vtk(&s.bodies.pos, &s.bodies.radius));
    Ok(out)
}

/// What a boulder pull reads: the protocol and its rate factor (the rate check's τ × f).
#[derive(Serialize, Deserialize)]
pub(crate) struct PullParams {
    pub rate_factor: f64,
    pub pull: PullOptions,
}

pub(crate) fn pull_stage(input: &StageInput, p: PullParams) -> Result<Outputs> {
    let sid = input
        .upstream
        .keys()
        .next()
        .context("a pond pull needs its settled pond")?
        .clone();
    let state: PondState = serde_json::from_slice(input.upstream_file(&sid, "state.json")?)?;
    if !state.report.settled {
        input.progress.warn(format!(
            "pulls a pond that did not settle (`{sid}`: {})",
            state.report.reason
        ));
    }
    let options = PullOptions {
        efold_s: p.pull.efold_s * p.rate_factor,
        ..p.pull
    };
    input.progress.set_length(rubble_dag::FRACTION_STEPS);
    // A paper pull runs for an hour or more: it checkpoints like the settles, and a rerun after
    // a kill resumes (the checkpoint lives under this stage key's scratch folder).
    let mut sink = StageCheckpoints::new(input, PULL_CHECKPOINT);
    let resume = sink.resume(
        input,
        |cp: &PondPullCheckpoint| {
            cp.options == options
                && cp.start_steps == state.steps
                && cp.start_time_s == state.time_s
        },
        |cp| cp.sim.time_s - state.time_s,
    );
    let rec = pull_resumable(&state, &options, resume, &mut sink, &mut |pr| {
        input.progress.show_fraction(
            pr.fraction,
            format!("t = {:.0} s, rise = {:.1} mm", pr.time_s, pr.value * 1e3),
        );
    })?;
    if !rec.out {
        input
            .progress
            .warn(format!("the boulder is NOT out: {}", rec.stop_reason));
    }
    let mut out = values_output(&PondPullValues {
        rate_factor: p.rate_factor,
        efold_s: options.efold_s,
        weight_n: rec.weight_n,
        start_n: rec.start_n,
        max_tension_n: rec.max_tension_n,
        max_tension_at: rec.max_tension_at,
        onset: rec.onset,
        onset_delta_f_n: rec.onset.map(|o| o.delta_f_n),
        grains_lifted: rec.grains_lifted,
        out: rec.out,
        stop_reason: rec.stop_reason.clone(),
        end_time_s: rec.end_time_s,
        settled_pond: state.report.settled,
    });
    let mut csv = String::from(
        "t_s,delta_f_n,regolith_tension_n,rise_m,boulder_tension_contacts,boulder_compression_contacts,grain_tension_contacts,kinetic_energy_j\n",
    );
    for s in &rec.samples {
        csv.push_str(&format!(
            "{:e},{:e},{:e},{:e},{},{},{},{:e}\n",
            s.t_s,
            s.delta_f_n,
            s.regolith_tension_n,
            s.rise_m,
            s.boulder_tension_contacts,
            s.boulder_compression_contacts,
            s.grain_tension_contacts,
            s.kinetic_energy_j
        ));
    }
    out.insert("series.csv".into(), csv.into_bytes());
    out.insert(
        "final.vtk".into(),
        vtk(&rec.final_pos, &state.bodies.radius),
    );
    out.insert("record.json".into(), serde_json::to_vec(&rec)?);
    Ok(out)
}

/// The seeds of container `k`: `seeds` for the first, `check_seeds` (where set) for the others.
pub(crate) fn seeds_of<'a>(
    seeds: &'a [u64],
    check_seeds: Option<&'a [u64]>,
    k: usize,
) -> &'a [u64] {
    match check_seeds {
        Some(c) if k > 0 => c,
        _ => seeds,
    }
}

/// The pond at zero net pull. During the hold between the unload and the ramp Δf = 0 exactly,
/// so the boulder is weightless and only the grains act on it: if their net force points up at
/// every sample of the hold (largest regolith tension < 0) while the boulder rises, the bed
/// pushes it out with no pull at all, and the onset read later, on the ramp's first steps, is an
/// upper bound of a detachment force that is ≤ 0. Null for a record without such samples.
pub(crate) fn zero_pull_hold(samples: &[PullSample]) -> Option<Hold> {
    let hold: Vec<&PullSample> = samples.iter().filter(|s| s.delta_f_n == 0.0).collect();
    let (Some(first), Some(last)) = (hold.first(), hold.last()) else {
        return None;
    };
    let max_tension = hold
        .iter()
        .map(|s| s.regolith_tension_n)
        .fold(f64::NEG_INFINITY, f64::max);
    let rise_speed = if last.t_s > first.t_s {
        (last.rise_m - first.rise_m) / (last.t_s - first.t_s)
    } else {
        f64::NAN
    };
    Some(Hold {
        samples: hold.len(),
        rise_at_ramp_start_m: last.rise_m,
        rise_speed_m_s: rise_speed,
        max_regolith_tension_n: max_tension,
        pushed_out: max_tension < 0.0 && rise_speed > 0.0,
    })
}

/// One pull's hold at zero net pull (see [`zero_pull_hold`]).
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Hold {
    /// Samples in the hold.
    pub samples: usize,
    /// The boulder's rise at the hold's last sample, where the ramp starts \[m\].
    pub rise_at_ramp_start_m: f64,
    /// Its mean rise speed over the hold \[m/s\]; NaN for a one-sample hold.
    pub rise_speed_m_s: f64,
    /// The largest regolith tension over the hold \[N\] (< 0: the bed pushes).
    pub max_regolith_tension_n: f64,
    /// Pushed up with no pull at all: the tension stayed negative and the boulder rose.
    pub pushed_out: bool,
}

/// What the pond summary reads. The check seeds are in the key only where there is a check
/// container.
#[derive(Serialize, Deserialize)]
pub(crate) struct SummaryParams {
    pub seeds: Vec<u64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub check_seeds: Option<Vec<u64>>,
    pub container_radii_m: Vec<f64>,
    pub rate_check_factor: f64,
    pub mean_grain_radius_m: f64,
    pub s_yy_n_per_m: f64,
}

pub(crate) fn summary_stage(input: &StageInput, p: SummaryParams) -> Result<Outputs> {
    let pull_values =
        |r: f64, s: u64, f: f64| upstream_values::<PondPullValues>(input, &pull_id(r, s, f));
    // Over the pulls that had a hold, the finite values (NaN is no measurement).
    let col = |hs: &[Option<Hold>], f: fn(&Hold) -> f64| -> Vec<f64> {
        hs.iter()
            .flatten()
            .map(f)
            .filter(|x| x.is_finite())
            .collect()
    };
    // Over the pulls that measured it (a NaN is JSON null, which the old reading skipped too).
    let of = |vs: &[PondPullValues], f: fn(&PondPullValues) -> Option<f64>| -> Vec<f64> {
        vs.iter().filter_map(f).filter(|x| x.is_finite()).collect()
    };
    let mut containers = vec![];
    let mut base_onset = vec![];
    for (k, &r) in p.container_radii_m.iter().enumerate() {
        let seeds = seeds_of(&p.seeds, p.check_seeds.as_deref(), k);
        let vs: Vec<PondPullValues> = seeds
            .iter()
            .map(|&s| pull_values(r, s, 1.0))
            .collect::<Result<_>>()?;
        let onset = of(&vs, |v| v.onset_delta_f_n);
        #[derive(Deserialize)]
        struct Samples {
            samples: Vec<PullSample>,
        }
        let holds: Vec<Option<Hold>> = seeds
            .iter()
            .map(|&s| {
                let rec: Samples = serde_json::from_slice(
                    input.upstream_file(&pull_id(r, s, 1.0), "record.json")?,
                )?;
                Ok(zero_pull_hold(&rec.samples))
            })
            .collect::<Result<_>>()?;
        if k == 0 {
            base_onset = onset.clone();
        }
        containers.push(Container {
            radius_m: r,
            onset_delta_f_n: Sample::of(&onset),
            max_tension_n: Sample::of(&of(&vs, |v| Some(v.max_tension_n))),
            grains_lifted: Sample::of(&of(&vs, |v| Some(v.grains_lifted as f64))),
            all_out: vs.iter().all(|v| v.out),
            all_settled: vs.iter().all(|v| v.settled_pond),
            onsets_found: onset.len(),
            zero_pull: ZeroPull {
                max_regolith_tension_n: Sample::of(&col(&holds, |h| h.max_regolith_tension_n)),
                rise_speed_m_s: Sample::of(&col(&holds, |h| h.rise_speed_m_s)),
                rise_at_ramp_start_m: Sample::of(&col(&holds, |h| h.rise_at_ramp_start_m)),
                pushed_out: holds.iter().flatten().filter(|h| h.pushed_out).count(),
                pulls: holds.len(),
            },
        });
    }
    // Container independence: each other container's mean onset against the base's, within
    // twice the standard error of the difference (from the seeds).
    let stat = |x: &[f64]| {
        let n = x.len() as f64;
        let m = x.iter().sum::<f64>() / n;
        let var = if x.len() > 1 {
            x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0) / n
        } else {
            f64::NAN
        };
        (m, var)
    };
    let mut independence = vec![];
    for c in containers.iter().skip(1) {
        let other: Vec<f64> = c.onset_delta_f_n.values.clone();
        if base_onset.is_empty() || other.is_empty() {
            continue;
        }
        let ((ma, va), (mb, vb)) = (stat(&base_onset), stat(&other));
        // One seed in the other container: its variance is one draw's, estimated by the base's
        // seed variance (n × the variance of its mean).
        let vb = if other.len() == 1 {
            va * base_onset.len() as f64
        } else {
            vb
        };
        let se = (va + vb).sqrt();
        // Where every pull of both containers is pushed out at zero net pull, both detachment
        // forces are ≤ 0 and the onsets are upper bounds read on a creeping boulder: their
        // difference measures how fast the bed pushes, not a strength, so it is no test of
        // whether the strength depends on the container.
        let all_pushed = |c: &Container| {
            let z = &c.zero_pull;
            z.pulls > 0 && z.pushed_out == z.pulls
        };
        let both_pushed = all_pushed(&containers[0]) && all_pushed(c);
        independence.push(Independence {
            both_pushed_out: both_pushed,
            radius_m: c.radius_m,
            difference_n: mb - ma,
            two_standard_errors_n: 2.0 * se,
            seeds: other.len(),
            verdict: if both_pushed { "both ≤ 0: pushed out at zero net pull in both containers, so the onsets are upper bounds and their difference is the bed's push, not a strength" }
                       else if !se.is_finite() { "unresolved (one seed in each)" }
                       else if (mb - ma).abs() <= 2.0 * se { "independent within the spread" }
                       else { "differs" }
                .to_string(),
        });
    }
    let r0 = p.container_radii_m[0];
    let rate = if p.rate_check_factor != 1.0 {
        let a = pull_values(r0, p.seeds[0], 1.0)?;
        let b = pull_values(r0, p.seeds[0], p.rate_check_factor)?;
        let fin = |x: Option<f64>| x.filter(|x| x.is_finite());
        let (oa, ob) = (fin(a.onset_delta_f_n), fin(b.onset_delta_f_n));
        Some(RateCheck {
            factor: p.rate_check_factor,
            onset_delta_f_n: [oa, ob],
            max_tension_n: [fin(Some(a.max_tension_n)), fin(Some(b.max_tension_n))],
            relative_change: match (oa, ob) {
                (Some(x), Some(y)) if x != 0.0 => Some((y - x) / x.abs()),
                _ => None,
            },
        })
    } else {
        None
    };
    // The paper's numbers beside ours.
    let paper_pond_n = 0.04;
    let paper_l4_n = 0.007;
    let ours_l4: Option<BridgesValues> = input
        .upstream
        .get("bridges")
        .map(|_| upstream_values(input, "bridges"))
        .transpose()?;
    // The L4 bridge's breaking force as the bridges section defines it (the largest load-step
    // mean of the bridge's tension, row bridge_max_force_L4): one definition for both rows.
    let l4_max = ours_l4
        .as_ref()
        .and_then(|v| v.layers.get("L4_2-3"))
        .and_then(|l| l.max_tension_n.mean());
    let our_s_yy = ours_l4
        .as_ref()
        .and_then(|v| v.layer_pool.s_yy_direct_n_per_m.mean());
    let (m0, _) = stat(&base_onset);
    // Effective-area model: a boulder of radius R against a flat bed, A_eff → 2πR², times s_yy/r̄.
    let r_b = rubble_experiments::bridge::system::BOULDER_RADIUS_M;
    let a_flat = 2.0 * std::f64::consts::PI * r_b * r_b;
    let model = |s_yy: f64| a_flat * s_yy / p.mean_grain_radius_m;
    Ok(values_output(&PondValues {
        containers,
        container_independence: independence,
        rate_check: rate,
        paper_detachment_n: paper_pond_n,
        paper_l4_bridge_n: paper_l4_n,
        paper_ratio_to_l4: paper_pond_n / paper_l4_n,
        detachment_n: (!base_onset.is_empty()).then_some(m0),
        our_l4_bridge_max_tension_n: l4_max,
        our_ratio_to_l4: l4_max.filter(|_| !base_onset.is_empty()).map(|l| m0 / l),
        effective_area_model: EffectiveAreaModel {
            area_m2: a_flat,
            mean_grain_radius_m: p.mean_grain_radius_m,
            printed_s_yy_n_per_m: p.s_yy_n_per_m,
            force_printed_s_yy_n: model(p.s_yy_n_per_m),
            our_s_yy_n_per_m: our_s_yy,
            force_our_s_yy_n: our_s_yy.map(model),
        },
    }))
}
