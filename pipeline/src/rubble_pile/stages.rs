//! The stage functions of this section (registered in `mod.rs`).

use super::values::*;
use crate::checkpoint::StageCheckpoints;
use crate::output::{upstream_values, values_output};
use crate::stats::Sample;
use anyhow::{Context, Result};
use glam::DVec3;
use rubble_dag::{Outputs, StageInput};
use rubble_experiments::rubble_pile::{
    form, spin_up, Aggregate, AggregateSpec, FailureMode, FormCheckpoint, FormOptions,
    ModeEvidence, PhysicalMode, PileContact, PileGravity, ReposeOptions, ReposeSpec,
    SpinCheckpoint, SpinOptions, SpinRecord,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

pub fn aggregate_id(seed: u64) -> String {
    format!("aggregate.s{seed}")
}

pub fn spinup_id(bond_number: f64, seed: u64) -> String {
    format!("spinup.B{bond_number}.s{seed}")
}

pub(crate) const AGGREGATE_VERSION: u32 = 1;

/// v2: relaxation judged against the rotation's kinetic energy. v3: the bond network through
/// each hold (the bonds broken, where and how, the weakest plane, the boulders' mean stress) and
/// the network at failure (`failure_network.vtk`), so that the failure mode comes from physics.
pub(crate) const SPINUP_VERSION: u32 = 3;

/// Legacy VTK of spheres at `pos` (ParaView: Glyph filter, scale by radius).
pub(crate) fn vtk(pos: &[DVec3], radius: &[f64], mass: &[f64]) -> Vec<u8> {
    let mut b = rubble_dem::Bodies::new();
    for i in 0..pos.len() {
        b.push_with_mass(
            pos[i],
            DVec3::ZERO,
            radius[i],
            mass[i],
            0,
            0,
            rubble_dem::Constraint::Free,
        );
    }
    rubble_dem::io::vtk_bodies(&b).into_bytes()
}

pub(crate) const FORM_CHECKPOINT: &str = "form-checkpoint.json";

pub(crate) const SPIN_CHECKPOINT: &str = "spin-checkpoint.json";

/// What forming an aggregate reads: its seed, its boulders, their contact law and gravity,
/// and how it is formed.
#[derive(Serialize, Deserialize)]
pub(crate) struct AggregateParams {
    pub seed: u64,
    pub aggregate: AggregateSpec,
    pub contact: PileContact,
    pub gravity: PileGravity,
    pub form: FormOptions,
}

pub(crate) fn aggregate_stage(input: &StageInput, p: AggregateParams) -> Result<Outputs> {
    input.progress.set_length(rubble_dag::FRACTION_STEPS);
    let mut sink = StageCheckpoints::new(input, FORM_CHECKPOINT);
    let resume = sink.resume(
        input,
        |cp: &FormCheckpoint| {
            cp.spec == p.aggregate
                && cp.seed == p.seed
                && cp.contact == p.contact
                && cp.gravity == p.gravity
                && cp.form == p.form
        },
        |cp| cp.sim.time_s,
    );
    let a = form(
        &p.aggregate,
        p.seed,
        &p.contact,
        &p.gravity,
        &p.form,
        resume,
        &mut sink,
        &mut |pr| {
            input.progress.show_fraction(
                pr.fraction,
                format!("t = {:.0} s, E_r = {:.2e}", pr.time_s, pr.value),
            );
        },
    )?;
    if !a.report.settled {
        input.progress.warn(format!(
            "did NOT settle: stopped on its time guard at t = {:.0} s with E_r = {:.2e}; its values say `settled: false`",
            a.report.time_s, a.report.energy_ratio
        ));
    }
    let mean_radius = a.bodies.radius.iter().sum::<f64>() / a.bodies.radius.len() as f64;
    let mut out = values_output(&AggregateValues {
        settled: a.report.settled,
        reason: a.report.reason.clone(),
        time_s: a.report.time_s,
        steps: a.report.steps,
        dt_s: a.dt_s,
        energy_ratio: a.report.energy_ratio,
        coordination: a.report.coordination,
        n_boulders: a.bodies.radius.len(),
        mean_boulder_radius_m: mean_radius,
        shape: a.shape,
        surface_boulder: a.surface,
        omega_sph_rad_s: a.omega_sph_rad_s,
    });
    out.insert("state.json".into(), serde_json::to_vec(&a)?);
    out.insert(
        "aggregate.vtk".into(),
        vtk(&a.bodies.pos, &a.bodies.radius, &a.mass),
    );
    Ok(out)
}

/// What a spin-up reads: its Bond number and the spin protocol.
#[derive(Serialize, Deserialize)]
pub(crate) struct SpinParams {
    pub bond_number: f64,
    pub spin: SpinOptions,
}

pub(crate) fn spin_stage(input: &StageInput, p: SpinParams) -> Result<Outputs> {
    let aid = input
        .upstream
        .keys()
        .next()
        .context("a spin-up needs its aggregate")?
        .clone();
    let a: Aggregate = serde_json::from_slice(input.upstream_file(&aid, "state.json")?)?;
    if !a.report.settled {
        input.progress.warn(format!(
            "spins an aggregate that did not settle (`{aid}`: {})",
            a.report.reason
        ));
    }
    input.progress.set_length(rubble_dag::FRACTION_STEPS);
    let mut sink = StageCheckpoints::new(input, SPIN_CHECKPOINT);
    let resume = sink.resume(
        input,
        |cp: &SpinCheckpoint| cp.bond_number == p.bond_number && cp.options == p.spin,
        |cp| cp.sim.time_s,
    );
    let rec = spin_up(&a, p.bond_number, &p.spin, resume, &mut sink, &mut |pr| {
        input.progress.show_fraction(
            pr.fraction,
            format!("t = {:.0} s, imposed ω = {:.2} ω_sph", pr.time_s, pr.value),
        );
    })?;
    let w = a.omega_sph_rad_s;
    // Relaxation (`HoldEnd::relaxed`), counted over the holds before the failure check.
    let stable = rec
        .failure
        .as_ref()
        .map_or(rec.holds.len(), |f| f.step as usize);
    let ratios: Vec<f64> = rec.holds[..stable]
        .iter()
        .map(|h| h.ke_rel_end_j / h.rotation_energy_j.max(f64::MIN_POSITIVE))
        .collect();
    let relaxed = rec.holds[..stable].iter().filter(|h| h.relaxed()).count();
    let mut out = values_output(&SpinupValues {
        bond_number: rec.bond_number,
        cohesive_force_n: rec.cohesive_force_n,
        reference_weight_n: rec.reference_weight_n,
        omega_sph_rad_s: w,
        failed: rec.failure.is_some(),
        failure: rec.failure.as_ref().map(|f| SpinFailure {
            mode: f.mode,
            criteria: f.criteria.clone(),
            step: f.step,
            t_s: f.t_s,
            omega_over_omega_sph: f.target_omega_rad_s / w,
            last_stable_omega_over_omega_sph: f.last_stable_omega_rad_s / w,
            axis_change_before: f.axis_change_before,
            axis_change_at_failure: f.axis_change_at_failure,
        }),
        holds: rec.holds.len(),
        stable_holds: stable,
        relaxed_holds: relaxed,
        max_relaxation_ratio: ratios.iter().cloned().fold(0.0, f64::max),
        end_reason: rec.end_reason.clone(),
        end_time_s: rec.end_time_s,
        settled_aggregate: a.report.settled,
    });
    out.insert("record.json".into(), serde_json::to_vec(&rec)?);
    out.insert(
        "final.vtk".into(),
        vtk(&rec.final_pos, &rec.radius, &a.mass),
    );
    if let Some(net) = &rec.failure_network {
        out.insert(
            "failure_network.vtk".into(),
            net.vtk(&rec.radius).into_bytes(),
        );
    }
    Ok(out)
}

pub fn repose_id(seed: u64) -> String {
    format!("repose.s{seed}")
}

pub(crate) const REPOSE_VERSION: u32 = 1;

/// What the repose column reads: its seed, the aggregate's boulders and contact law, the
/// column and how its deposit comes to rest.
#[derive(Serialize, Deserialize)]
pub(crate) struct ReposeParams {
    pub seed: u64,
    pub aggregate: AggregateSpec,
    pub contact: PileContact,
    pub repose: ReposeSpec,
    pub settle: ReposeOptions,
}

/// The boulders' angle of repose (the bulk friction angle of the Drucker–Prager limit): a
/// column of the aggregate's boulders, with its contact law, collapsed on a rough floor.
pub(crate) fn repose_stage(input: &StageInput, p: ReposeParams) -> Result<Outputs> {
    input.progress.set_length(rubble_dag::FRACTION_STEPS);
    let r = rubble_experiments::rubble_pile::repose(
        &p.aggregate,
        &p.contact,
        &p.repose,
        &p.settle,
        p.seed,
        &mut |pr| {
            // The column, then the collapse: each half of the bar.
            let half = if pr.stage == "repose column" {
                0.0
            } else {
                0.5
            };
            input.progress.show_fraction(
                half + 0.5 * pr.fraction.min(1.0),
                format!(
                    "{}: t = {:.0} s, E_r = {:.2e}",
                    pr.stage, pr.time_s, pr.value
                ),
            );
        },
    )?;
    for (name, ph) in [("column", &r.column), ("collapse", &r.collapse)] {
        if !ph.settled {
            input.progress.warn(format!(
                "the {name} did NOT settle: stopped on its time guard after {:.0} s with E_r = {:.2e}; its values say `settled: false`",
                ph.time_s, ph.energy_ratio
            ));
        }
    }
    let mass: Vec<f64> = r
        .radius
        .iter()
        .map(|x| p.aggregate.density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * x.powi(3))
        .collect();
    let mut out = values_output(&ReposeValues {
        seed: r.seed,
        dt_s: r.dt_s,
        n_boulders: r.radius.len(),
        n_floor: r.n_floor,
        column_radius_m: r.column_radius_m,
        column_height_m: r.column_height_m,
        column: r.column.clone(),
        collapse: r.collapse.clone(),
        settled: r.column.settled && r.collapse.settled,
        angle: r.angle.clone(),
    });
    out.insert("deposit.vtk".into(), vtk(&r.pos, &r.radius, &mass));
    Ok(out)
}

/// The median of `xs` (None when empty).
fn median(xs: &[f64]) -> Option<f64> {
    let mut s = xs.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    (n > 0).then(|| {
        if n % 2 == 1 {
            s[n / 2]
        } else {
            0.5 * (s[n / 2 - 1] + s[n / 2])
        }
    })
}

/// Whether two ensembles of failure spins differ: by more than one kick (the resolution) plus
/// twice the standard error of their difference (from the seeds, where there are several).
pub(crate) fn differs(a: &[f64], b: &[f64], step: f64) -> Option<bool> {
    if a.is_empty() || b.is_empty() {
        return None;
    }
    let stat = |x: &[f64]| {
        let n = x.len() as f64;
        let m = x.iter().sum::<f64>() / n;
        let var = if x.len() > 1 {
            x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0) / n
        } else {
            0.0
        };
        (m, var)
    };
    let ((ma, va), (mb, vb)) = (stat(a), stat(b));
    Some((ma - mb).abs() > step + 2.0 * (va + vb).sqrt())
}

/// What the rubble-pile summary reads: the runs, the kick size, the mode rules, μ, and the
/// paper's Table 1 and s_yy that it compares with.
#[derive(Serialize, Deserialize)]
pub(crate) struct SummaryParams {
    pub seeds: Vec<u64>,
    pub bond_numbers: Vec<f64>,
    pub step_over_omega_sph: f64,
    pub failure_mode: rubble_experiments::rubble_pile::ModeRules,
    pub mu: f64,
    pub table1_bond_numbers: Vec<f64>,
    pub table1_boulder_radius_m: f64,
    pub table1_boulder_weight_n: f64,
    pub s_yy_n_per_m: f64,
}

pub(crate) fn summary_stage(input: &StageInput, p: SummaryParams) -> Result<Outputs> {
    let aggs: Vec<AggregateValues> = p
        .seeds
        .iter()
        .map(|&s| upstream_values(input, &aggregate_id(s)))
        .collect::<Result<_>>()?;
    let col = |f: &dyn Fn(&AggregateValues) -> f64| -> Vec<f64> { aggs.iter().map(f).collect() };
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len().max(1) as f64;
    let weights = col(&|a| a.surface_boulder.weight_n);
    let radii_b = col(&|a| a.mean_boulder_radius_m);
    let axes: Vec<Vec<f64>> = (0..3)
        .map(|k| col(&|a| a.shape.ellipsoid_axes_m[k]))
        .collect();
    let density = col(&|a| a.shape.bulk_density_kg_m3);
    let aggregates = AggregatesSummary {
        n: aggs.len(),
        n_boulders: aggs.first().map(|a| a.n_boulders),
        all_settled: aggs.iter().all(|a| a.settled),
        bulk_radius_m: Sample::of(&col(&|a| a.shape.bulk_radius_m)),
        bulk_diameter_m: Sample::of(&col(&|a| 2.0 * a.shape.bulk_radius_m)),
        packing_fraction: Sample::of(&col(&|a| a.shape.packing_fraction)),
        bulk_density_kg_m3: Sample::of(&density),
        axes_m: axes.iter().map(|a| Sample::of(a)).collect(),
        principal_moments_kg_m2: (0..3)
            .map(|k| Sample::of(&col(&|a| a.shape.principal_moments_kg_m2[k])))
            .collect(),
        reference_weight_n: Sample::of(&weights),
        reference_distance_m: Sample::of(&col(&|a| a.surface_boulder.distance_m)),
        mean_boulder_radius_m: Sample::of(&radii_b),
        omega_sph_rad_s: Sample::of(&col(&|a| a.omega_sph_rad_s)),
        formation_time_s: Sample::of(&col(&|a| a.time_s)),
        coordination: Sample::of(&col(&|a| a.coordination)),
    };

    // Table 1 from the simulated body: F_c = B × W for each body, r̄_p through Eq.
    // net-cohesion with its mean boulder radius, once with the printed s_yy and once with the
    // bridges' measured one (when that stage ran).
    let ours = input
        .upstream
        .get("bridges")
        .map(|_| upstream_values::<crate::bridges::values::BridgesValues>(input, "bridges"))
        .transpose()?
        .and_then(|v| v.layer_pool.s_yy_direct_n_per_m.mean());
    let rp = |s_yy: f64, w: f64, r: f64, b: f64| -> Result<f64> {
        Ok(rubble_analytic::strength::effective_area_m2(r, r)? * s_yy / (b * w))
    };
    let mut rows = vec![];
    for &b in &p.table1_bond_numbers {
        let fc: Vec<f64> = weights.iter().map(|w| b * w).collect();
        let printed: Vec<f64> = weights
            .iter()
            .zip(&radii_b)
            .map(|(w, r)| rp(p.s_yy_n_per_m, *w, *r, b).map(|x| x * 1e3))
            .collect::<Result<_>>()?;
        let with_ours: Option<Vec<f64>> = ours.map(|s| {
            weights
                .iter()
                .zip(&radii_b)
                .filter_map(|(w, r)| rp(s, *w, *r, b).ok().map(|x| x * 1e3))
                .collect()
        });
        rows.push(SimulatedTable1Row {
            bond_number: b,
            cohesive_force_n: Sample::of(&fc),
            mean_grain_radius_mm_printed_s_yy: Sample::of(&printed),
            mean_grain_radius_mm_our_s_yy: with_ours.map(|v| Sample::of(&v)),
            paper_cohesive_force_n: b * p.table1_boulder_weight_n,
            paper_mean_grain_radius_mm: rp(
                p.s_yy_n_per_m,
                p.table1_boulder_weight_n,
                p.table1_boulder_radius_m,
                b,
            )? * 1e3,
        });
    }
    let table1 = SimulatedTable1 {
        rows,
        s_yy_printed_n_per_m: p.s_yy_n_per_m,
        s_yy_ours_n_per_m: ours,
        printed_implies: PrintedBoulder {
            boulder_weight_n: p.table1_boulder_weight_n,
            boulder_radius_m: p.table1_boulder_radius_m,
        },
        simulated_over_printed_weight: mean(&weights) / p.table1_boulder_weight_n,
    };

    // Failure spins and modes per B, the Drucker–Prager limits of the measured mean body beside
    // them (σ_Y = F_c / A_eff, the paper's Eq. net-cohesion with A_eff = π R² for equal
    // boulders: F_c = A_eff s_yy / r̄_p = A_eff σ_Y).
    let a_eff = rubble_analytic::strength::effective_area_m2(mean(&radii_b), mean(&radii_b))?;
    let mut ax = [mean(&axes[0]), mean(&axes[1]), mean(&axes[2])];
    ax.sort_by(|a, b| b.total_cmp(a));
    let body = rubble_analytic::ellipsoid::Ellipsoid::new(ax[0], ax[1], ax[2])?;
    let rho = mean(&density);
    let w_sph = rubble_analytic::ellipsoid::sphere_omega_sq(rho)?.sqrt();
    let w_alpha_sq = body.gravity_coefficients(rho)?.omega_alpha_sq;
    let phi_mu = p.mu.atan().to_degrees();
    // The bulk friction angle: each column's mean flank angle over its sectors, then the mean
    // over the columns (their spread is the seeds').
    let reposes: Vec<ReposeValues> = p
        .seeds
        .iter()
        .map(|&s| upstream_values(input, &repose_id(s)))
        .collect::<Result<_>>()?;
    let repose_angles: Vec<f64> = reposes.iter().map(|r| r.angle.mean_deg).collect();
    let phi_repose = mean(&repose_angles);
    if repose_angles.is_empty() {
        anyhow::bail!("no repose column measured a flank angle; the Drucker–Prager limit at the measured friction angle needs one");
    }
    let dp = |b: f64, model, phi| -> Result<f64> {
        let sigma = b * mean(&weights) / a_eff;
        Ok(rubble_analytic::failure::failure_spin_sq(
            model,
            w_alpha_sq,
            rho,
            body.alpha_m,
            sigma,
            phi,
        )?
        .sqrt()
            / w_sph)
    };
    use rubble_analytic::failure::FailureModel;
    // Holsapple's full limit (all three stresses and friction, at the centre) for the measured
    // ellipsoid; `None` where the body could not stand at rest.
    let dp_full = |b: f64, phi: f64| -> Result<Option<f64>> {
        let sigma = b * mean(&weights) / a_eff;
        Ok(
            rubble_analytic::failure::full_drucker_prager_spin_sq(&body, rho, sigma, phi)?
                .map(|w2| w2.sqrt() / w_sph),
        )
    };
    let mut per_b = vec![];
    // (B, failure spins, physical modes) per B.
    type Fails = (f64, Vec<f64>, Vec<PhysicalMode>);
    let mut fails: Vec<Fails> = vec![];
    for &b in &p.bond_numbers {
        let runs: Vec<SpinupValues> = p
            .seeds
            .iter()
            .map(|&s| upstream_values(input, &spinup_id(b, s)))
            .collect::<Result<_>>()?;
        let failures: Vec<&SpinFailure> = runs.iter().filter_map(|r| r.failure.as_ref()).collect();
        let spins: Vec<f64> = failures.iter().map(|f| f.omega_over_omega_sph).collect();
        // Every stable hold's KE_rel / E_rot over the seeds, read off the spin-ups' records (the
        // spin-up stage keeps only the largest): how far from relaxed the holds end. And how each
        // failed, from its bond network.
        let mut hold_ratios = vec![];
        let mut evidence = vec![];
        for &s in &p.seeds {
            let rec: rubble_experiments::rubble_pile::SpinRecord =
                input.upstream_json(&spinup_id(b, s), "record.json")?;
            let stable = rec
                .failure
                .as_ref()
                .map_or(rec.holds.len(), |f| f.step as usize);
            hold_ratios.extend(
                rec.holds[..stable]
                    .iter()
                    .map(|h| h.ke_rel_end_j / h.rotation_energy_j.max(f64::MIN_POSITIVE)),
            );
            if let Some(e) = rubble_experiments::rubble_pile::classify(&rec, &p.failure_mode) {
                evidence.push(SeedEvidence {
                    seed: s,
                    evidence: e,
                });
            }
        }
        hold_ratios.sort_by(f64::total_cmp);
        let median_ratio = match hold_ratios.len() {
            0 => f64::NAN,
            n if n % 2 == 1 => hold_ratios[n / 2],
            n => 0.5 * (hold_ratios[n / 2 - 1] + hold_ratios[n / 2]),
        };
        let of_failures = |f: &dyn Fn(&SpinFailure) -> f64| -> Sample {
            Sample::of(
                &failures
                    .iter()
                    .map(|x| f(x))
                    .filter(|x| x.is_finite())
                    .collect::<Vec<_>>(),
            )
        };
        let count = |m: FailureMode| failures.iter().filter(|f| f.mode == m).count();
        let physical: Vec<PhysicalMode> = evidence.iter().map(|e| e.evidence.mode).collect();
        let physical_count = |m: PhysicalMode| physical.iter().filter(|x| **x == m).count();
        // Over the seeds whose value is defined (a median of no broken bonds is not).
        let ev = |f: &dyn Fn(&ModeEvidence) -> f64| -> Sample {
            Sample::of(
                &evidence
                    .iter()
                    .map(|e| f(&e.evidence))
                    .filter(|x| x.is_finite())
                    .collect::<Vec<_>>(),
            )
        };
        // How far below (negative) or above a full limit the median body failed, in kicks:
        // within one kick the limit is met to the resolution of the spin-up.
        let gap = |limit: Option<f64>| {
            limit.and_then(|w| median(&spins).map(|m| (m - w) / p.step_over_omega_sph))
        };
        per_b.push(SpinByBond {
            bond_number: b,
            cohesive_force_n: Sample::of(
                &runs.iter().map(|r| r.cohesive_force_n).collect::<Vec<_>>(),
            ),
            failed: runs.iter().filter(|r| r.failed).count(),
            runs: runs.len(),
            failure_omega_over_omega_sph: Sample::of(&spins),
            last_stable_omega_over_omega_sph: of_failures(&|f| f.last_stable_omega_over_omega_sph),
            axis_change_before: of_failures(&|f| f.axis_change_before),
            axis_change_at_failure: of_failures(&|f| f.axis_change_at_failure),
            criteria_modes: CriteriaCounts {
                reshaping: count(FailureMode::Reshaping),
                mass_shedding: count(FailureMode::MassShedding),
                tensile_fission: count(FailureMode::TensileFission),
            },
            modes: PhysicalCounts {
                surface_shedding: physical_count(PhysicalMode::SurfaceShedding),
                internal_deformation: physical_count(PhysicalMode::InternalDeformation),
                tensile_fracture: physical_count(PhysicalMode::TensileFracture),
            },
            broken_bonds: ev(&|e| f64::from(e.broken)),
            broken_tension_share: ev(&|e| e.tension_share),
            broken_surface_share: ev(&|e| e.surface_share),
            broken_equatorial_share: ev(&|e| e.equatorial_share),
            broken_median_depth_over_diameter: ev(&|e| e.median_depth_over_diameter),
            weakest_plane_intact: ev(&|e| e.weakest_plane_intact),
            weakest_plane_least: ev(&|e| e.weakest_plane_least),
            shed_mass_fraction: ev(&|e| e.shed_mass_fraction),
            second_piece_fraction: ev(&|e| e.second_piece_fraction),
            tensile_volume_fraction: ev(&|e| e.tensile_volume_fraction),
            failure_evidence: evidence,
            relaxed_holds: runs.iter().map(|r| r.relaxed_holds as f64).sum(),
            stable_holds: runs.iter().map(|r| r.stable_holds as f64).sum(),
            max_relaxation_ratio: runs
                .iter()
                .map(|r| r.max_relaxation_ratio)
                .fold(0.0, f64::max),
            min_relaxation_ratio: hold_ratios.first().copied(),
            median_relaxation_ratio: (!hold_ratios.is_empty()).then_some(median_ratio),
            dp_conservative_omega_over_omega_sph: dp(b, FailureModel::Conservative, 90.0)?,
            dp_elongate_phi_mu_omega_over_omega_sph: dp(b, FailureModel::Elongate, phi_mu)?,
            dp_full_phi_mu_omega_over_omega_sph: dp_full(b, phi_mu)?,
            dp_full_phi_repose_omega_over_omega_sph: dp_full(b, phi_repose)?,
            gap_to_full_dp_repose_kicks: gap(dp_full(b, phi_repose)?),
            gap_to_full_dp_kicks: gap(dp_full(b, phi_mu)?),
        });
        fails.push((b, spins, physical));
    }
    // The paper's claims, tested: only B ≥ 10 differs from the control; those fail in tension
    // without reshaping, at higher spins as B grows.
    let control = fails.iter().find(|f| f.0 == 0.0).map(|f| f.1.clone());
    let claims = control.map(|c| {
        let mut differs_by_b = BTreeMap::new();
        for (b, spins, ..) in fails.iter().filter(|f| f.0 > 0.0) {
            differs_by_b.insert(b.to_string(), differs(spins, &c, p.step_over_omega_sph));
        }
        let strong: Vec<&Fails> = fails.iter().filter(|f| f.0 >= 10.0).collect();
        let weak: Vec<&Fails> = fails.iter().filter(|f| f.0 > 0.0 && f.0 < 10.0).collect();
        let tensile = |m: &PhysicalMode| *m == PhysicalMode::TensileFracture;
        let only_strong_differ = fails
            .iter()
            .filter(|f| f.0 > 0.0)
            .all(|f| differs(&f.1, &c, p.step_over_omega_sph) == Some(f.0 >= 10.0));
        let strong_means: Vec<f64> = strong.iter().map(|f| mean(&f.1)).collect();
        Claims {
            differs_from_control: differs_by_b,
            only_b_ge_10_differs: only_strong_differ,
            b_ge_10_all_tensile: !strong.is_empty()
                && strong
                    .iter()
                    .all(|f| !f.2.is_empty() && f.2.iter().all(tensile)),
            b_lt_10_none_tensile: weak.iter().all(|f| f.2.iter().all(|m| !tensile(m))),
            b_ge_10_increasing: strong_means.windows(2).all(|w| w[1] > w[0]),
        }
    });
    // Drucker–Prager curves over B for the figure.
    let grid: Vec<f64> = (0..=60)
        .map(|k| 10f64.powf(-3.5 + k as f64 * 5.0 / 60.0))
        .collect();
    let curve = |model, phi| -> Result<Vec<(f64, f64)>> {
        grid.iter().map(|&b| Ok((b, dp(b, model, phi)?))).collect()
    };
    let full_curve = |phi| -> Result<Vec<(f64, f64)>> {
        let mut pts = vec![];
        for &b in &grid {
            if let Some(w) = dp_full(b, phi)? {
                pts.push((b, w));
            }
        }
        Ok(pts)
    };
    Ok(values_output(&RubblePileValues {
        aggregates,
        table1,
        spin: per_b,
        failure_mode_rules: p.failure_mode,
        claims,
        drucker_prager: DruckerPragerLimits {
            sigma_y_pa_per_bond_number: mean(&weights) / a_eff,
            effective_area_m2: a_eff,
            body_axes_m: ax,
            bulk_density_kg_m3: rho,
            omega_alpha_over_omega_sph: w_alpha_sq.sqrt() / w_sph,
            phi_mu_deg: phi_mu,
            conservative: curve(FailureModel::Conservative, 90.0)?,
            elongate_phi_mu: curve(FailureModel::Elongate, phi_mu)?,
            full_phi_mu: full_curve(phi_mu)?,
            full_cohesionless_phi_mu_omega_over_omega_sph: dp_full(0.0, phi_mu)?,
            phi_repose_deg: Sample::of(&repose_angles),
            repose_columns: reposes
                .iter()
                .map(|r| ReposeColumn {
                    seed: r.seed,
                    settled: r.settled,
                    angle: r.angle.clone(),
                    n_boulders: r.n_boulders,
                    column_height_m: r.column_height_m,
                    column_radius_m: r.column_radius_m,
                })
                .collect(),
            full_phi_repose: full_curve(phi_repose)?,
            full_cohesionless_phi_repose_omega_over_omega_sph: dp_full(0.0, phi_repose)?,
        },
    }))
}

/// The records of the figure's spin-ups (first seed), in Bond-number order.
pub(crate) fn spin_records(input: &StageInput) -> Result<Vec<SpinRecord>> {
    let mut recs: Vec<SpinRecord> = input
        .upstream
        .iter()
        .filter(|(k, _)| k.starts_with("spinup."))
        .map(|(k, files)| {
            let bytes = files
                .get("record.json")
                .with_context(|| format!("`{k}` has no record.json"))?;
            Ok(serde_json::from_slice(bytes)?)
        })
        .collect::<Result<_>>()?;
    recs.sort_by(|a, b| a.bond_number.total_cmp(&b.bond_number));
    Ok(recs)
}
