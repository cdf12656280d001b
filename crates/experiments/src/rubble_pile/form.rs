//! Forming the self-gravitating aggregate: boulders placed at random, at rest, in a dilute
//! spherical cloud collapse under their own gravity with dissipative contacts and settle.
//!
//! Sánchez & Scheeres (2012) form their aggregates by gravitational aggregation; the stored
//! corpus holds only that paper's abstract (docs/literature.md), so the cloud's size, the
//! damping and the rest criterion are the bridges' choices, justified where a profile sets them.

use super::measure::{farthest_surface_boulder, omega_sphere_rad_s, shape, Shape, SurfaceBoulder};
use super::params::{AggregateSpec, FormOptions, PileContact, PileGravity};
use crate::error::{invalid, Result};
use crate::relax::{apply_damping, relax, Relax, RelaxState};
use crate::Checkpoints;
use crate::Progress;
use glam::DVec3;
use rubble_dem::rng::SplitMix64;
use rubble_dem::{
    time_step_info, Bodies, BodyKinematics, BodyTerms, Constraint, ContactLaw, GravityTerm,
    LinearHistory, SimState, Simulation, ViscousDamping,
};
use serde::{Deserialize, Serialize};

/// The one group of the boulders.
pub const BOULDER_GROUP: u32 = 0;

/// A formed aggregate: the state the spin-ups start from and its measured shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Aggregate {
    pub spec: AggregateSpec,
    pub seed: u64,
    pub contact: PileContact,
    pub gravity: PileGravity,
    pub form: FormOptions,
    pub dt_s: f64,
    /// The boulders, in body order.
    #[serde(flatten)]
    pub bodies: BodyKinematics,
    pub mass: Vec<f64>,
    pub report: FormReport,
    pub shape: Shape,
    /// The Bond-number reference boulder and its weight.
    pub surface: SurfaceBoulder,
    /// ω_sph of the measured bulk density \[rad/s\].
    pub omega_sph_rad_s: f64,
}

/// How forming ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FormReport {
    pub settled: bool,
    pub reason: String,
    pub time_s: f64,
    pub steps: u64,
    pub energy_ratio: f64,
    pub peak_kinetic_energy_j: f64,
    /// Mean contacts per boulder at the end.
    pub coordination: f64,
    /// (t \[s\], KE \[J\], E_r) at every check.
    pub history: Vec<(f64, f64, f64)>,
}

/// A formation stopped at one of its checks (resumes to the same bits).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FormCheckpoint {
    pub spec: AggregateSpec,
    pub seed: u64,
    pub contact: PileContact,
    pub gravity: PileGravity,
    pub form: FormOptions,
    pub sim: SimState,
    /// Peak, history and verification window of the relaxation.
    pub relax: RelaxState,
}

/// The boulders of `spec` at random in a sphere of the radius that gives `cloud_packing`, at
/// rest, none overlapping (rejection sampling, deterministic for a seed). Diameters follow
/// the 1/d law between the limits (inverse-CDF sampling).
pub fn cloud(spec: &AggregateSpec, seed: u64) -> Result<Bodies> {
    spec.validate()?;
    let mut rng = SplitMix64::new(seed);
    let (a, b) = (spec.d_min_m, spec.d_max_m);
    let diameters: Vec<f64> = (0..spec.n_boulders)
        .map(|_| {
            if a == b {
                a
            } else {
                a * (b / a).powf(rng.uniform())
            }
        })
        .collect();
    let solid: f64 = diameters
        .iter()
        .map(|d| std::f64::consts::PI / 6.0 * d.powi(3))
        .sum();
    let r_cloud = (solid / spec.cloud_packing / (4.0 / 3.0 * std::f64::consts::PI)).cbrt();
    let radii: Vec<f64> = diameters.iter().map(|d| 0.5 * d).collect();
    let placed = place_at_random(&radii, b, &mut rng, |rng, r| {
        let q = DVec3::new(
            2.0 * rng.uniform() - 1.0,
            2.0 * rng.uniform() - 1.0,
            2.0 * rng.uniform() - 1.0,
        ) * (r_cloud - r);
        (q.length() <= r_cloud - r).then_some(q)
    })
    .map_err(|()| {
        invalid(
            "cloud_packing",
            spec.cloud_packing,
            "a cloud random placement can fill (100000 tries failed)",
        )
    })?;
    let mut bodies = Bodies::new();
    for (p, r) in placed {
        bodies.push_sphere(
            p,
            DVec3::ZERO,
            r,
            spec.density_kg_m3,
            BOULDER_GROUP,
            0,
            Constraint::Free,
        );
    }
    Ok(bodies)
}

/// Spheres of `radii` placed one by one at the candidates `draw` gives (None: outside the
/// region, draw again), each kept only where it overlaps none placed before: rejection sampling
/// on a grid of cells of `cell_m` (at least the largest diameter), so the test is local. Err
/// after 100 000 failed tries for one sphere.
pub(crate) fn place_at_random(
    radii: &[f64],
    cell_m: f64,
    rng: &mut SplitMix64,
    mut draw: impl FnMut(&mut SplitMix64, f64) -> Option<DVec3>,
) -> std::result::Result<Vec<(DVec3, f64)>, ()> {
    let mut grid: std::collections::HashMap<[i64; 3], Vec<usize>> = Default::default();
    let key = |p: DVec3| (p / cell_m).floor().as_i64vec3().to_array();
    let mut placed: Vec<(DVec3, f64)> = Vec::with_capacity(radii.len());
    for &r in radii {
        let mut tries = 0u32;
        let p = loop {
            tries += 1;
            if tries > 100_000 {
                return Err(());
            }
            let Some(q) = draw(rng, r) else {
                continue;
            };
            let k = key(q);
            let clear = (-1..=1).all(|dx| {
                (-1..=1).all(|dy| {
                    (-1..=1).all(|dz| {
                        grid.get(&[k[0] + dx, k[1] + dy, k[2] + dz])
                            .is_none_or(|v| {
                                v.iter()
                                    .all(|&j| (placed[j].0 - q).length() >= placed[j].1 + r)
                            })
                    })
                })
            });
            if clear {
                break q;
            }
        };
        grid.entry(key(p)).or_default().push(placed.len());
        placed.push((p, r));
    }
    Ok(placed)
}

/// The simulation of a pile with contact law `law`.
pub(crate) fn pile_sim<C: rubble_dem::CohesionModel>(
    bodies: Bodies,
    law: ContactLaw<LinearHistory, C>,
    contact: &PileContact,
    gravity: &PileGravity,
    dt_s: Option<f64>,
) -> Result<Simulation<LinearHistory, C>> {
    contact.validate()?;
    gravity.validate()?;
    let mut g = GravityTerm::all_pairs(&bodies, rubble_gravity::G_SI, gravity.mode);
    g.refresh_every = gravity.refresh_every;
    g.validate()?;
    let dt = dt_s.unwrap_or_else(|| {
        time_step_info(&bodies, &law, contact.steps_per_contact).dt_recommended_s
    });
    let mut r = bodies.radius.clone();
    r.sort_by(|a, b| a.total_cmp(b));
    let skin = contact.skin_over_radius * r[r.len() / 2];
    Ok(Simulation::builder(bodies, law)
        .terms(BodyTerms {
            gravity: Some(g),
            ..Default::default()
        })
        .dt_s(dt)
        .skin_m(skin)
        .build()?)
}

/// Mean contacts per body of the last force evaluation.
pub(crate) fn coordination<T: rubble_dem::TangentialModel, C: rubble_dem::CohesionModel>(
    sim: &Simulation<T, C>,
) -> f64 {
    let c = sim.contact_counts();
    2.0 * (c.compression + c.tension) as f64 / sim.bodies.len() as f64
}

/// Forms the aggregate of `spec` and `seed`: collapse, settle to E_r below the threshold with
/// preparation damping, then hold `verify_s` without it (as the bridges' settle). Resumes from
/// `resume` when given; offers `checkpoints` a checkpoint at every check.
#[allow(clippy::too_many_arguments)]
pub fn form(
    spec: &AggregateSpec,
    seed: u64,
    contact: &PileContact,
    gravity: &PileGravity,
    options: &FormOptions,
    resume: Option<FormCheckpoint>,
    checkpoints: &mut dyn Checkpoints<FormCheckpoint>,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<Aggregate> {
    // On a pool worker: a parallel pass entered from outside the pool costs two context
    // switches (ARCHITECTURE.md).
    rubble_dem::on_pool_worker(|| {
        options.validate()?;
        let bodies = cloud(spec, seed)?;
        let mut sim = pile_sim(bodies, contact.law_dry(), contact, gravity, None)?;
        let damping = (options.damping_per_s > 0.0).then_some(ViscousDamping {
            rate_per_s: options.damping_per_s,
        });
        let relax_opts = Relax {
            threshold: options.energy_ratio_threshold,
            every: ((options.check_every_s / sim.dt_s).round() as u64).max(1),
            verify_steps: (options.verify_s / sim.dt_s).round() as u64,
            max_steps: (options.max_time_s / sim.dt_s).ceil() as u64,
            damping,
            local_damping: None,
        };
        let mut state = RelaxState::start(&sim);
        if let Some(cp) = resume {
            let fits = cp.spec == *spec
                && cp.seed == seed
                && cp.contact == *contact
                && cp.gravity == *gravity
                && cp.form == *options;
            if !fits {
                return Err(invalid(
                    "form checkpoint",
                    cp.sim.time_s,
                    "a checkpoint of this aggregate with these parameters",
                ));
            }
            sim.restore_state(cp.sim)?;
            state = cp.relax;
        }
        apply_damping(&mut sim, &relax_opts, &state);
        let end = relax(&mut sim, &relax_opts, &mut state, &mut |sim, state, er| {
            progress(Progress {
                stage: "form",
                time_s: sim.time_s,
                fraction: sim.steps as f64 / relax_opts.max_steps as f64,
                value: er,
            });
            if checkpoints.due() {
                checkpoints.save(&FormCheckpoint {
                    spec: spec.clone(),
                    seed,
                    contact: *contact,
                    gravity: *gravity,
                    form: options.clone(),
                    sim: sim.save_state(),
                    relax: state.clone(),
                })?;
            }
            Ok(())
        })?;
        let b = &sim.bodies;
        let all: Vec<usize> = (0..b.len()).collect();
        let shape = shape(&b.pos, &b.radius, &b.mass, &all);
        let surface = farthest_surface_boulder(&b.pos, &b.radius, &b.mass);
        Ok(Aggregate {
            spec: spec.clone(),
            seed,
            contact: *contact,
            gravity: *gravity,
            form: options.clone(),
            dt_s: sim.dt_s,
            bodies: BodyKinematics::of(b),
            mass: b.mass.clone(),
            report: FormReport {
                settled: end.settled,
                reason: end.reason,
                time_s: sim.time_s,
                steps: sim.steps,
                energy_ratio: end.energy_ratio,
                peak_kinetic_energy_j: state.peak_kinetic_energy_j,
                coordination: coordination(&sim),
                history: state.history,
            },
            omega_sph_rad_s: omega_sphere_rad_s(shape.bulk_density_kg_m3),
            shape,
            surface,
        })
    })
}
