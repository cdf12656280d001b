//! Spinning a formed aggregate up to failure: impulsive increments of its spin about its axis of
//! largest inertia (Sánchez & Scheeres 2012), each followed by a hold in which it relaxes, with a
//! constant cohesive force F_c = B × W between boulders in contact (the paper's §4.4.2 model;
//! B = 0 compiles no cohesion term at all). At the end of every hold the state is measured and
//! three failure criteria are tested (all from the state, thresholds in [`SpinOptions`]):
//! reshaping (a semi-axis of the largest piece's best-fit ellipsoid moved), mass shedding (mass
//! no longer in the largest piece) and tensile fission (a second large piece).

use super::form::{pile_sim, Aggregate};
use super::measure::{mass_moments, pieces, shape, spin_about, symmetric_eigen, Shape};
use super::network::{BondTracker, FailureNetwork, NetworkHold};
use super::params::SpinOptions;
use crate::error::{invalid, Result};
use crate::Checkpoints;
use crate::Progress;
use glam::{DMat3, DVec3};
use rubble_dem::{
    spin_kick, Bodies, CohesionModel, Constraint, ContactLaw, LinearHistory, SimState, Simulation,
};
use serde::{Deserialize, Serialize};

/// How the body failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureMode {
    Reshaping,
    MassShedding,
    TensileFission,
}

/// The spin the body failed at and how.
///
/// The failure check is the first hold end at which any criterion is met; the mode is read off
/// the failure window, that check and the `post_failure_steps` holds after it: tensile fission
/// if a second piece above `fission_mass_fraction` appears in the window (the body broke), else
/// reshaping if the axis criterion was met at the failure check (it deformed and held
/// together), else mass shedding. `axis_change_before` and `axis_change_at_failure` say whether
/// the body crept before it failed or went at once.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Failure {
    pub mode: FailureMode,
    /// Every criterion met at the failure check.
    pub criteria: Vec<FailureMode>,
    /// Largest relative change of a semi-axis at the hold end before the failure check, and at
    /// it (against the reference after the relaxation hold).
    pub axis_change_before: f64,
    pub axis_change_at_failure: f64,
    /// Index of the hold at whose end it was found (0: the first kick's).
    pub step: u32,
    pub t_s: f64,
    /// The spin imposed by the kicks up to that hold \[rad/s\]: the failure spin, known to one
    /// kick (`step_over_omega_sph` × ω_sph).
    pub target_omega_rad_s: f64,
    /// The largest piece's measured spin at the end of the last hold before it \[rad/s\].
    pub last_stable_omega_rad_s: f64,
}

/// One sample of the spin history (Fig. 11).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpinSample {
    pub t_s: f64,
    /// Spin of the largest piece about the spin axis \[rad/s\].
    pub omega_rad_s: f64,
    pub largest_fraction: f64,
}

/// The state at the end of one hold.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HoldEnd {
    pub step: u32,
    pub t_s: f64,
    pub target_omega_rad_s: f64,
    pub omega_rad_s: f64,
    pub axes_m: [f64; 3],
    pub largest_fraction: f64,
    pub second_fraction: f64,
    /// Kinetic energy of motion relative to the largest piece's rigid rotation: at the end of
    /// the hold and its largest value during the hold \[J\].
    pub ke_rel_end_j: f64,
    pub ke_rel_peak_j: f64,
    /// Kinetic energy of the largest piece's rigid rotation at the end of the hold \[J\]: the
    /// hold has relaxed when `ke_rel_end_j` is below [`RELAXED_ENERGY_RATIO`] of it.
    pub rotation_energy_j: f64,
}

/// A hold has relaxed when the motion left relative to the rigid rotation carries less than
/// this fraction of the rotation's kinetic energy: the settling criterion of the formation and
/// of the bridges (E_r < 1e-6), with the rotation as the reference energy.
pub const RELAXED_ENERGY_RATIO: f64 = 1e-6;

impl HoldEnd {
    pub fn relaxed(&self) -> bool {
        self.ke_rel_end_j <= RELAXED_ENERGY_RATIO * self.rotation_energy_j
    }
}

/// A spin-up run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpinRecord {
    pub bond_number: f64,
    pub cohesive_force_n: f64,
    pub reference_weight_n: f64,
    pub omega_sph_rad_s: f64,
    pub options: SpinOptions,
    pub dt_s: f64,
    /// The largest piece after the zero-spin relaxation (the reshaping reference).
    pub reference: Shape,
    pub samples: Vec<SpinSample>,
    pub holds: Vec<HoldEnd>,
    pub failure: Option<Failure>,
    pub end_reason: String,
    pub end_time_s: f64,
    /// Positions at the end (principal frame), with the radii: for a VTK snapshot.
    pub final_pos: Vec<DVec3>,
    pub radius: Vec<f64>,
    /// The bond network through each hold, one per `holds` entry (see `network`).
    #[serde(default)]
    pub network: Vec<NetworkHold>,
    /// The network at the end of the hold in which the failure was found.
    #[serde(default)]
    pub failure_network: Option<FailureNetwork>,
}

/// A spin-up stopped at the end of a hold (resumes to the same bits).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpinCheckpoint {
    pub bond_number: f64,
    pub options: SpinOptions,
    pub sim: SimState,
    pub record: SpinRecord,
    pub kicks_done: u32,
    /// The bonds at the last sample.
    #[serde(default)]
    pub tracker: BondTracker,
}

/// The aggregate's bodies in its principal frame (centre of mass at the origin, the axis of
/// largest inertia along z), velocities rotated with them.
pub fn principal_frame(a: &Aggregate) -> Bodies {
    let all: Vec<usize> = (0..a.bodies.pos.len()).collect();
    let mm = mass_moments(&a.bodies.pos, &a.bodies.radius, &a.mass, &all);
    let (_, mut v) = symmetric_eigen(mm.inertia);
    if v.determinant() < 0.0 {
        v.x_axis = -v.x_axis;
    }
    // Columns ascending: the largest moment's axis (third column) becomes z.
    let to_principal: DMat3 = v.transpose();
    let mut b = Bodies::new();
    for i in 0..a.bodies.pos.len() {
        let k = b.push_sphere(
            to_principal * (a.bodies.pos[i] - mm.centre_m),
            to_principal * a.bodies.vel[i],
            a.bodies.radius[i],
            a.spec.density_kg_m3,
            super::form::BOULDER_GROUP,
            0,
            Constraint::Free,
        );
        b.omega[k] = to_principal * a.bodies.omega[i];
    }
    b
}

/// Spins `aggregate` up with Bond number `bond_number` (F_c = B × the aggregate's reference
/// weight). Resumes from `resume` when given.
pub fn spin_up(
    aggregate: &Aggregate,
    bond_number: f64,
    options: &SpinOptions,
    resume: Option<SpinCheckpoint>,
    checkpoints: &mut dyn Checkpoints<SpinCheckpoint>,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<SpinRecord> {
    options.validate()?;
    if !(bond_number >= 0.0 && bond_number.is_finite()) {
        return Err(invalid("bond_number", bond_number, "finite and >= 0"));
    }
    aggregate.bodies.validate()?;
    if aggregate.mass.len() != aggregate.bodies.len() {
        let value = format!("{} entries", aggregate.mass.len());
        let allowed = format!("{}, one per boulder", aggregate.bodies.len());
        return Err(invalid("aggregate: mass", value, &allowed));
    }
    let force = bond_number * aggregate.surface.weight_n;
    let c = &aggregate.contact;
    rubble_dem::on_pool_worker(|| {
        if force == 0.0 {
            run(
                aggregate,
                c.law_dry(),
                bond_number,
                force,
                options,
                resume,
                checkpoints,
                progress,
            )
        } else {
            let law = c.law_cohesive(force);
            run(
                aggregate,
                law,
                bond_number,
                force,
                options,
                resume,
                checkpoints,
                progress,
            )
        }
    })
}

/// The spin-up's simulation: the aggregate in its principal frame, with its gravity and step.
fn spin_sim<C: CohesionModel>(
    aggregate: &Aggregate,
    law: ContactLaw<LinearHistory, C>,
) -> Result<Simulation<LinearHistory, C>> {
    pile_sim(
        principal_frame(aggregate),
        law,
        &aggregate.contact,
        &aggregate.gravity,
        Some(aggregate.dt_s),
    )
}

/// What `steps` steps of a spin-up's simulation cost on this machine (the accuracy study's
/// same-run cost ratios): the aggregate in its principal frame with the spin-up's contact law for
/// `bond_number` and the aggregate's gravity, stepped at zero spin. `min_steps` is rounded up to
/// whole gravity refresh periods. Returns (steps, wall seconds).
pub fn time_steps(aggregate: &Aggregate, bond_number: f64, min_steps: u64) -> Result<(u64, f64)> {
    fn go<C: CohesionModel>(
        aggregate: &Aggregate,
        law: ContactLaw<LinearHistory, C>,
        min_steps: u64,
    ) -> Result<(u64, f64)> {
        let mut sim = spin_sim(aggregate, law)?;
        crate::time_whole_periods(&mut sim, aggregate.gravity.refresh_every, min_steps)
    }
    if !(bond_number >= 0.0 && bond_number.is_finite()) {
        return Err(invalid("bond_number", bond_number, "finite and >= 0"));
    }
    let force = bond_number * aggregate.surface.weight_n;
    let c = &aggregate.contact;
    rubble_dem::on_pool_worker(|| {
        if force == 0.0 {
            go(aggregate, c.law_dry(), min_steps)
        } else {
            go(aggregate, c.law_cohesive(force), min_steps)
        }
    })
}

/// What one measurement of the state gives.
struct Measured {
    omega: f64,
    ke_rel: f64,
    rotation_energy: f64,
    largest: Vec<usize>,
    largest_fraction: f64,
    second_fraction: f64,
}

fn measure<C: CohesionModel>(sim: &Simulation<LinearHistory, C>, gap_over_r: f64) -> Measured {
    let b = &sim.bodies;
    let r_min = b.radius.iter().cloned().fold(f64::INFINITY, f64::min);
    let ps = pieces(
        &b.pos,
        &b.radius,
        &b.mass,
        sim.pairs().map(|p| (p.i as usize, p.j as usize)),
        gap_over_r * r_min,
    );
    let total: f64 = b.mass.iter().sum();
    let frac = |k: usize| {
        ps.get(k)
            .map_or(0.0, |g| g.iter().map(|&i| b.mass[i]).sum::<f64>() / total)
    };
    let (omega, ke_rel, rotation_energy) = spin_about(
        &b.pos,
        &b.vel,
        &b.omega,
        &b.radius,
        &b.mass,
        &ps[0],
        DVec3::Z,
    );
    Measured {
        omega,
        ke_rel,
        rotation_energy,
        largest_fraction: frac(0),
        second_fraction: frac(1),
        largest: ps.into_iter().next().unwrap_or_default(),
    }
}

/// Runs `steps` steps in chunks of `record_steps`, measuring the state after each chunk into a
/// spin sample (and telling `each`); returns the last measurement (none when `steps` is 0).
fn run_sampled<C: CohesionModel>(
    sim: &mut Simulation<LinearHistory, C>,
    steps: u64,
    record_steps: u64,
    o: &SpinOptions,
    samples: &mut Vec<SpinSample>,
    mut each: impl FnMut(&Measured, &Simulation<LinearHistory, C>),
) -> Result<Option<Measured>> {
    let (mut done, mut last) = (0, None);
    while done < steps {
        let n = record_steps.min(steps - done);
        sim.run(n)?;
        done += n;
        let m = measure(sim, o.contact_gap_over_radius);
        samples.push(SpinSample {
            t_s: sim.time_s,
            omega_rad_s: m.omega,
            largest_fraction: m.largest_fraction,
        });
        each(&m, sim);
        last = Some(m);
    }
    Ok(last)
}

#[allow(clippy::too_many_arguments)]
fn run<C: CohesionModel>(
    aggregate: &Aggregate,
    law: ContactLaw<LinearHistory, C>,
    bond_number: f64,
    force: f64,
    o: &SpinOptions,
    resume: Option<SpinCheckpoint>,
    checkpoints: &mut dyn Checkpoints<SpinCheckpoint>,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<SpinRecord> {
    let mut sim = spin_sim(aggregate, law)?;
    let w_sph = aggregate.omega_sph_rad_s;
    let steps_of = |t: f64| ((t / sim.dt_s).round() as u64).max(1);
    let record_steps = steps_of(o.record_every_s);
    let hold_steps = steps_of(o.hold_s);
    let n_kicks = 1
        + ((o.max_over_omega_sph - o.start_over_omega_sph) / o.step_over_omega_sph + 1e-9).floor()
            as u32;
    let target_after = |k: u32| w_sph * (o.start_over_omega_sph + k as f64 * o.step_over_omega_sph);
    let total_steps = steps_of(o.relax_s) + n_kicks as u64 * hold_steps;
    let (mut rec, mut kicks_done, mut tracker) = match resume {
        Some(cp) => {
            if cp.bond_number != bond_number || cp.options != *o {
                return Err(invalid(
                    "spin checkpoint",
                    cp.sim.time_s,
                    "a checkpoint of this spin-up",
                ));
            }
            sim.restore_state(cp.sim)?;
            (cp.record, cp.kicks_done, cp.tracker)
        }
        None => {
            // Zero-spin relaxation: the contact histories start afresh in the principal frame.
            let mut samples = vec![];
            let relax = steps_of(o.relax_s) * u64::from(o.relax_s > 0.0);
            let last = run_sampled(&mut sim, relax, record_steps, o, &mut samples, |_, _| {})?;
            let m = last.unwrap_or_else(|| measure(&sim, o.contact_gap_over_radius));
            let b = &sim.bodies;
            (
                SpinRecord {
                    bond_number,
                    cohesive_force_n: force,
                    reference_weight_n: aggregate.surface.weight_n,
                    omega_sph_rad_s: w_sph,
                    options: o.clone(),
                    dt_s: sim.dt_s,
                    reference: shape(&b.pos, &b.radius, &b.mass, &m.largest),
                    samples,
                    holds: vec![],
                    failure: None,
                    end_reason: String::new(),
                    end_time_s: 0.0,
                    final_pos: vec![],
                    radius: b.radius.clone(),
                    network: vec![],
                    failure_network: None,
                },
                0,
                BondTracker::new(sim.contacts(), force > 0.0),
            )
        }
    };
    // The gap beyond which a bond has broken: the one the pieces use.
    let bond_gap_m = o.contact_gap_over_radius
        * sim
            .bodies
            .radius
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
    let mut prev_axis_change = rec.holds.last().map_or(0.0, |h| {
        h.axes_m
            .iter()
            .zip(rec.reference.ellipsoid_axes_m)
            .map(|(a, r)| (a / r - 1.0).abs())
            .fold(0.0, f64::max)
    });
    let end_reason = loop {
        if kicks_done >= n_kicks {
            break "reached max_over_omega_sph without failing".to_string();
        }
        if let Some(f) = &rec.failure {
            if kicks_done > f.step + o.post_failure_steps {
                break format!("{} kicks after the failure", o.post_failure_steps);
            }
        }
        let k = kicks_done;
        let before = if k == 0 { 0.0 } else { target_after(k - 1) };
        spin_kick(&mut sim.bodies, DVec3::Z * (target_after(k) - before));
        let mut peak: f64 = 0.0;
        let last = run_sampled(
            &mut sim,
            hold_steps,
            record_steps,
            o,
            &mut rec.samples,
            |m, sim| {
                peak = peak.max(m.ke_rel);
                let b = &sim.bodies;
                tracker.sample(
                    sim.time_s,
                    sim.contacts(),
                    &b.pos,
                    &b.radius,
                    &b.mass,
                    &m.largest,
                    bond_gap_m,
                );
                progress(Progress {
                    stage: "spin",
                    time_s: sim.time_s,
                    fraction: (sim.steps as f64 / total_steps as f64).min(1.0),
                    value: target_after(k) / w_sph,
                });
            },
        )?;
        let m = last.expect("a hold has at least one sample");
        let b = &sim.bodies;
        let sh = shape(&b.pos, &b.radius, &b.mass, &m.largest);
        rec.holds.push(HoldEnd {
            step: k,
            t_s: sim.time_s,
            target_omega_rad_s: target_after(k),
            omega_rad_s: m.omega,
            axes_m: sh.ellipsoid_axes_m,
            largest_fraction: m.largest_fraction,
            second_fraction: m.second_fraction,
            ke_rel_end_j: m.ke_rel,
            ke_rel_peak_j: peak,
            rotation_energy_j: m.rotation_energy,
        });
        let axis_change = sh
            .ellipsoid_axes_m
            .iter()
            .zip(rec.reference.ellipsoid_axes_m)
            .map(|(a, r)| (a / r - 1.0).abs())
            .fold(0.0, f64::max);
        match &mut rec.failure {
            Some(f) if m.second_fraction > o.fission_mass_fraction => {
                f.mode = FailureMode::TensileFission;
            }
            _ => {}
        }
        if rec.failure.is_none() {
            let mut criteria = vec![];
            if m.second_fraction > o.fission_mass_fraction {
                criteria.push(FailureMode::TensileFission);
            }
            if axis_change > o.reshape_axis_change {
                criteria.push(FailureMode::Reshaping);
            }
            if 1.0 - m.largest_fraction > o.shed_mass_fraction {
                criteria.push(FailureMode::MassShedding);
            }
            if let Some(&mode) = criteria.first() {
                let (last_stable, axis_before) = match k {
                    0 => (0.0, 0.0),
                    _ => (rec.holds[k as usize - 1].omega_rad_s, prev_axis_change),
                };
                rec.failure = Some(Failure {
                    mode,
                    criteria,
                    axis_change_before: axis_before,
                    axis_change_at_failure: axis_change,
                    step: k,
                    t_s: sim.time_s,
                    target_omega_rad_s: target_after(k),
                    last_stable_omega_rad_s: last_stable,
                });
            }
        }
        let contacts: Vec<_> = sim.contacts().collect();
        let b = &sim.bodies;
        let net = tracker.end_hold(k, &contacts, &b.pos, &b.radius, &b.mass, &m.largest);
        if rec.failure.as_ref().is_some_and(|f| f.step == k) && rec.failure_network.is_none() {
            rec.failure_network = Some(FailureNetwork::new(
                sim.time_s,
                &b.pos,
                &contacts,
                &net,
                force > 0.0,
            ));
        }
        rec.network.push(net);
        prev_axis_change = axis_change;
        kicks_done += 1;
        if checkpoints.due() {
            checkpoints.save(&SpinCheckpoint {
                bond_number,
                options: o.clone(),
                sim: sim.save_state(),
                record: rec.clone(),
                kicks_done,
                tracker: tracker.clone(),
            })?;
        }
    };
    rec.end_reason = end_reason;
    rec.end_time_s = sim.time_s;
    rec.final_pos = sim.bodies.pos.clone();
    Ok(rec)
}
