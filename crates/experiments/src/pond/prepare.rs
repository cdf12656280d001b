//! Preparing the pond: fill, settle around the held boulder, skim, release, settle again.
//!
//! 1. **Fill.** Grains on an FCC lattice of nearest-neighbour spacing 1.1 d_max, inside a
//!    spherical container of the pond's radius and outside the boulder (held `Fixed` with its
//!    centre on the rim plane), taken from the bottom up until they could fill the pond at the
//!    solid fraction `fill_packing`. The lattice packs at only ~0.3, so the fill rises above
//!    the rim; a cylinder of the bowl's radius above the rim holds it there.
//! 2. **Settle** under the field with preparation damping until E_r < `fill_energy_ratio`.
//! 3. **Skim** every grain whose centre lies above the rim plane (the boulder's equator): the
//!    pond's surface is then level with the equator to within a grain radius, whatever packing
//!    the grains reached, so "half-immersed" does not depend on a guessed packing fraction.
//!    The container becomes the hemispherical bowl alone.
//! 4. **Release** the boulder to its vertical axis, let it sink under its weight, and settle the
//!    whole pond to the paper's E_r < 1e-6, held for `verify_s` without damping (as the
//!    bridges). The pull starts from this state: the boulder resting in the pond, loaded.
//!
//! E_r = KE / max KE over the whole preparation (the bridges' definition).

use super::{PondSpec, BOULDER};
use crate::bridge::params::ContactParams;
use crate::bridge::state::ShearEntry;
use crate::bridge::system::{BOULDER_GROUP, DENSITY_KG_M3, GRAIN_GROUP};
use crate::error::{invalid, Result};
use crate::relax::{apply_damping, relax, Relax, RelaxState};
use crate::Checkpoints;
use crate::Progress;
use glam::DVec3;
use rubble_dem::rng::SplitMix64;
use rubble_dem::{
    time_step_info, Adhesion, Bodies, BodyKinematics, BodyTerms, Constraint, ExternalLoad,
    LinearHistory, LocalDamping, Schedule, SimState, Simulation, VanDerWaals, ViscousDamping, Wall,
    WallShape,
};
use serde::{Deserialize, Serialize};

/// The engine simulation of the pond (cohesion A_h × C_s, the bridges' law).
pub type PondSim = Simulation<LinearHistory, Adhesion<VanDerWaals>>;

/// When each preparation phase stops.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrepareOptions {
    /// E_r that ends the fill's settle (phase 2), before the skim.
    pub fill_energy_ratio: f64,
    /// E_r of the final settle (paper: 1e-6).
    pub energy_ratio_threshold: f64,
    /// The final E_r must hold this long without damping \[s\].
    pub verify_s: f64,
    /// E_r is checked this often \[s\].
    pub check_every_s: f64,
    /// Preparation-only viscous damping rate \[1/s\] (off while verifying, never in the pull).
    pub damping_per_s: f64,
    /// Preparation-only local (Cundall) damping fraction in \[0, 1) (off while verifying).
    pub local_damping: f64,
    /// Time guard of each phase \[s\]; reaching it is reported as not settled.
    pub max_time_s: f64,
}

impl PrepareOptions {
    pub fn validate(&self) -> Result<()> {
        for (n, v) in [
            ("fill_energy_ratio", self.fill_energy_ratio),
            ("energy_ratio_threshold", self.energy_ratio_threshold),
        ] {
            if !(v > 0.0 && v < 1.0) {
                return Err(invalid(n, v, "in (0, 1)"));
            }
        }
        for (n, v) in [
            ("check_every_s", self.check_every_s),
            ("max_time_s", self.max_time_s),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(invalid(n, v, "finite and > 0 s"));
            }
        }
        if !(self.verify_s >= 0.0 && self.verify_s.is_finite()) {
            return Err(invalid("verify_s", self.verify_s, "finite and >= 0 s"));
        }
        if !(self.local_damping >= 0.0 && self.local_damping < 1.0) {
            return Err(invalid("local_damping", self.local_damping, "in [0, 1)"));
        }
        if !(self.damping_per_s >= 0.0 && self.damping_per_s.is_finite()) {
            return Err(invalid(
                "damping_per_s",
                self.damping_per_s,
                "finite and >= 0 1/s",
            ));
        }
        Ok(())
    }
}

/// The pond's state at the end of a phase.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PondStats {
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub time_s: f64,
    /// Boulder centre height over the rim plane \[m\] (< 0: it sank).
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub boulder_z_m: f64,
    /// Vertical force of the grains on the boulder \[N\] (≈ W while it rests loaded).
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub boulder_contact_force_z_n: f64,
    /// Grain–boulder contacts, and the largest and mean overlap of those contacts over the
    /// grain's radius (the stiffness check).
    pub boulder_contacts: usize,
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub boulder_overlap_max_over_r: f64,
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub boulder_overlap_mean_over_r: f64,
    /// Largest overlap over the smaller radius of any contact.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub overlap_max_over_r: f64,
    /// (2 N_gg + N_gb) / N_grains.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub coordination: f64,
    /// Solid fraction of the pond: volume of the grains whose centres lie in the bowl over
    /// the bowl's volume less the boulder's lower half.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub packing: f64,
    /// Highest grain top above the rim plane \[m\] (the surface's roughness).
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub highest_grain_top_m: f64,
}

/// How the preparation went, with the numbers that show the pond is what the paper describes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PrepareReport {
    pub settled: bool,
    pub reason: String,
    /// Grains placed by the fill, and left after the skim.
    pub n_filled: usize,
    pub n_grains: usize,
    /// When the fill's settle ended (the skim) \[s\].
    pub skim_time_s: f64,
    pub time_s: f64,
    pub steps: u64,
    pub energy_ratio: f64,
    pub peak_kinetic_energy_j: f64,
    /// The pond at the end: the boulder resting under its weight.
    pub stats: PondStats,
    /// (t \[s\], KE \[J\], E_r) at every check of every phase.
    pub history: Vec<(f64, f64, f64)>,
}

/// A prepared pond: everything a pull needs, bit-exact through JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PondState {
    pub spec: PondSpec,
    pub seed: u64,
    pub contact: ContactParams,
    pub prepare: PrepareOptions,
    pub dt_s: f64,
    /// Time and step count at the end of the preparation.
    pub time_s: f64,
    pub steps: u64,
    /// Bodies: the boulder (index 0), then the grains.
    #[serde(flatten)]
    pub bodies: BodyKinematics,
    /// Shear histories of touching pairs and of grains touching the bowl.
    pub pair_shear: Vec<ShearEntry>,
    pub wall_shear: Vec<(u32, DVec3)>,
    pub report: PrepareReport,
}

/// A preparation stopped at one of its checks (resumes to the same bits).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PondCheckpoint {
    pub spec: PondSpec,
    pub seed: u64,
    pub contact: ContactParams,
    pub prepare: PrepareOptions,
    /// 1: the fill's settle; 2: after the skim.
    pub phase: u8,
    pub n_filled: usize,
    pub skim_time_s: f64,
    pub skim_steps: u64,
    pub sim: SimState,
    pub relax: RelaxState,
}

/// The bowl's walls: the hemisphere, and while the fill stands above the rim a cylinder of the
/// bowl's radius above it (a test tube). Not cohesive: the container is a device, its wall must
/// add no strength.
fn walls(spec: &PondSpec, phase: u8) -> Vec<Wall> {
    let (centre, radius_m) = (DVec3::ZERO, spec.container_radius_m);
    let mut shapes = vec![WallShape::Hemisphere {
        centre,
        radius_m,
        axis: DVec3::Z,
    }];
    if phase == 1 {
        shapes.push(WallShape::CylinderInside {
            centre,
            axis: DVec3::Z,
            radius_m,
        });
    }
    shapes
        .into_iter()
        .map(|shape| Wall {
            shape,
            cohesive: false,
            material: None,
        })
        .collect()
}

/// The upward force that takes the boulder's weight off along a raised cosine from `t0_s`
/// (a staircase of `step_s`); it stays at W after `unload_s`.
pub(super) fn compensation(weight_n: f64, t0_s: f64, unload_s: f64, step_s: f64) -> ExternalLoad {
    let n = (unload_s / step_s).ceil() as usize;
    let times_s: Vec<f64> = (0..=n).map(|k| (k as f64 * step_s).min(unload_s)).collect();
    let values = times_s
        .iter()
        .map(|&t| 0.5 * weight_n * (1.0 - (std::f64::consts::PI * t / unload_s).cos()))
        .collect();
    ExternalLoad {
        bodies: vec![BOULDER],
        directions: vec![DVec3::Z],
        schedule: Schedule::PiecewiseConstant { times_s, values },
        t0_s,
    }
}

/// The simulation of a pond phase: contacts, the uniform field, the bowl and `loads`; nothing
/// else.
pub(super) fn pond_sim(
    bodies: Bodies,
    spec: &PondSpec,
    contact: &ContactParams,
    phase: u8,
    dt_s: Option<f64>,
    loads: Vec<ExternalLoad>,
) -> Result<PondSim> {
    contact.validate()?;
    let law = contact.law(spec.cs);
    let dt = dt_s.unwrap_or_else(|| {
        time_step_info(&bodies, &law, contact.steps_per_contact).dt_recommended_s
    });
    let mut r: Vec<f64> = bodies.radius[1..].to_vec();
    r.sort_by(|a, b| a.total_cmp(b));
    let skin = contact.skin_over_radius * r[r.len() / 2];
    Ok(Simulation::builder(bodies, law)
        .walls(walls(spec, phase))
        .terms(BodyTerms {
            uniform_g: Some(DVec3::new(0.0, 0.0, -spec.g_m_s2)),
            loads,
            ..Default::default()
        })
        .dt_s(dt)
        .skin_m(skin)
        .build()?)
}

/// The fill: the held boulder, then grains on FCC sites (inside the bowl and the column
/// above it, outside the boulder, half a spacing clear of both) from the bottom up (radius, then
/// velocity, drawn per grain from one SplitMix64 stream of `seed`).
pub fn fill(spec: &PondSpec, seed: u64) -> Result<Bodies> {
    spec.validate()?;
    let a = 1.1 * spec.d_max_m;
    let c = a * std::f64::consts::SQRT_2;
    let (rc, rb) = (spec.container_radius_m, spec.boulder_radius_m());
    let clear = 0.5 * a;
    let want =
        (spec.fill_packing * spec.pond_volume_m3() / spec.mean_grain_volume_m3()).ceil() as usize;
    let n = (rc / c).ceil() as i64 + 1;
    // Column height that holds `want` sites: the bowl's lattice volume plus the cylinder's,
    // with a factor 2 for the clearances.
    let column_m = 2.0 * want as f64 * c.powi(3) / 4.0 / (std::f64::consts::PI * rc * rc);
    let n_top = (column_m / c).ceil() as i64 + 1;
    let basis = [
        DVec3::ZERO,
        DVec3::new(0.0, 0.5, 0.5),
        DVec3::new(0.5, 0.0, 0.5),
        DVec3::new(0.5, 0.5, 0.0),
    ];
    let mut sites = vec![];
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n_top {
                for b in basis {
                    let p = (DVec3::new(i as f64, j as f64, k as f64) + b) * c;
                    let inside = if p.z <= 0.0 {
                        p.length() <= rc - clear
                    } else {
                        p.x.hypot(p.y) <= rc - clear
                    };
                    if inside && p.length() >= rb + clear {
                        sites.push(p);
                    }
                }
            }
        }
    }
    // Bottom up; within a height, from the axis out (a partial top layer stays symmetric).
    sites.sort_by(|p, q| {
        p.z.total_cmp(&q.z)
            .then((p.x * p.x + p.y * p.y).total_cmp(&(q.x * q.x + q.y * q.y)))
            .then(p.y.total_cmp(&q.y))
            .then(p.x.total_cmp(&q.x))
    });
    if sites.len() < want {
        return Err(invalid(
            "fill_packing",
            spec.fill_packing,
            &format!(
                "a fill the container's sphere can hold: {want} grains wanted, {} lattice sites",
                sites.len()
            ),
        ));
    }
    let mut b = Bodies::new();
    b.push_sphere(
        DVec3::ZERO,
        DVec3::ZERO,
        rb,
        DENSITY_KG_M3,
        BOULDER_GROUP,
        0,
        Constraint::Fixed,
    );
    let mut rng = SplitMix64::new(seed);
    let (dmin, dmax) = (spec.d_min_m, spec.d_max_m);
    for &p in sites.iter().take(want) {
        let d = if dmax > dmin {
            dmin * (dmax / dmin).powf(rng.uniform())
        } else {
            dmin
        };
        let s = spec.velocity_sigma_m_s;
        let v = DVec3::new(rng.normal(), rng.normal(), rng.normal()) * s;
        b.push_sphere(
            p,
            v,
            0.5 * d,
            DENSITY_KG_M3,
            GRAIN_GROUP,
            0,
            Constraint::Free,
        );
    }
    Ok(b)
}

/// The boulder (free on its axis, at rest) and the grains whose centres lie at or below the
/// rim plane, with their velocities and spins.
fn skim(b: &Bodies) -> Bodies {
    let mut out = Bodies::new();
    out.push_with_mass(
        b.pos[BOULDER],
        DVec3::ZERO,
        b.radius[BOULDER],
        b.mass[BOULDER],
        BOULDER_GROUP,
        0,
        Constraint::Axis(DVec3::Z),
    );
    for i in 1..b.len() {
        if b.pos[i].z <= 0.0 {
            let k = out.push_with_mass(
                b.pos[i],
                b.vel[i],
                b.radius[i],
                b.mass[i],
                GRAIN_GROUP,
                0,
                Constraint::Free,
            );
            out.omega[k] = b.omega[i];
        }
    }
    out
}

/// Prepares the pond of `spec` and `seed` (see the module documentation). Resumes from
/// `resume`; offers `checkpoints` a checkpoint after every check.
pub fn prepare(
    spec: &PondSpec,
    seed: u64,
    contact: &ContactParams,
    options: &PrepareOptions,
    resume: Option<PondCheckpoint>,
    checkpoints: &mut dyn Checkpoints<PondCheckpoint>,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<PondState> {
    rubble_dem::on_pool_worker(|| {
        options.validate()?;
        let filled = fill(spec, seed)?;
        let n_filled = filled.len() - 1;
        // dt of the full fill (its lightest pair), kept through both phases and the pull.
        let mut sim = pond_sim(filled, spec, contact, 1, None, vec![])?;
        let dt = sim.dt_s;
        let damping = (options.damping_per_s > 0.0).then_some(ViscousDamping {
            rate_per_s: options.damping_per_s,
        });
        let local_damping = (options.local_damping > 0.0).then_some(LocalDamping {
            fraction: options.local_damping,
        });
        let (mut phase, mut skim_time_s, mut phase_start_steps) = (1u8, 0.0, 0u64);
        let mut state = RelaxState::start(&sim);
        if let Some(cp) = resume {
            let fits = cp.spec == *spec
                && cp.seed == seed
                && cp.contact == *contact
                && cp.prepare == *options
                && cp.n_filled == n_filled
                && (1..=2).contains(&cp.phase);
            if !fits {
                return Err(invalid(
                    "pond checkpoint",
                    cp.sim.time_s,
                    "a checkpoint of this pond with these parameters",
                ));
            }
            (phase, skim_time_s, phase_start_steps) = (cp.phase, cp.skim_time_s, cp.skim_steps);
            if phase == 2 {
                sim = pond_sim(cp.sim.bodies.clone(), spec, contact, 2, Some(dt), vec![])?;
            }
            sim.restore_state(cp.sim)?;
            state = cp.relax;
        }
        let end = loop {
            let (threshold, verify_s) = if phase == 1 {
                (options.fill_energy_ratio, 0.0)
            } else {
                (options.energy_ratio_threshold, options.verify_s)
            };
            let r = Relax {
                threshold,
                every: ((options.check_every_s / dt).round() as u64).max(1),
                verify_steps: (verify_s / dt).round() as u64,
                max_steps: phase_start_steps + (options.max_time_s / dt).ceil() as u64,
                damping,
                local_damping,
            };
            apply_damping(&mut sim, &r, &state);
            let label = if phase == 1 { "fill" } else { "settle" };
            let e = relax(&mut sim, &r, &mut state, &mut |sim, state, er| {
                progress(Progress {
                    stage: label,
                    time_s: sim.time_s,
                    fraction: (sim.steps - phase_start_steps) as f64
                        / (r.max_steps - phase_start_steps) as f64,
                    value: er,
                });
                if checkpoints.due() {
                    checkpoints.save(&PondCheckpoint {
                        spec: spec.clone(),
                        seed,
                        contact: *contact,
                        prepare: options.clone(),
                        phase,
                        n_filled,
                        skim_time_s,
                        skim_steps: phase_start_steps,
                        sim: sim.save_state(),
                        relax: state.clone(),
                    })?;
                }
                Ok(())
            })?;
            if phase == 2 || !e.settled {
                break e;
            }
            // The skim: a new simulation of the kept bodies on the same clock.
            let kept = skim(&sim.bodies);
            if kept.len() < 2 || kept.pos[1..].iter().all(|p| p.z < -spec.d_max_m) {
                return Err(invalid(
                    "fill_packing",
                    spec.fill_packing,
                    "a fill that reaches the rim plane once settled (raise it)",
                ));
            }
            let (t, steps) = (sim.time_s, sim.steps);
            sim = pond_sim(kept, spec, contact, 2, Some(dt), vec![])?;
            sim.time_s = t;
            sim.steps = steps;
            skim_time_s = t;
            phase_start_steps = steps;
            state.verifying_until = None;
            phase = 2;
        };
        let report = PrepareReport {
            settled: end.settled,
            reason: end.reason,
            n_filled,
            n_grains: sim.bodies.len() - 1,
            skim_time_s,
            time_s: sim.time_s,
            steps: sim.steps,
            energy_ratio: end.energy_ratio,
            peak_kinetic_energy_j: state.peak_kinetic_energy_j,
            stats: stats(&sim, spec, 0.0),
            history: state.history,
        };
        let b = &sim.bodies;
        // The pull's simulation has the bowl alone (wall 0), so there a wall slot is a body. A
        // fill that never settled ends in phase 1, beside the cylinder (slot = body × 2 + wall):
        // its bowl slots are kept, renumbered, and the cylinder's dropped. After the skim
        // (phase 2) this is the identity.
        let pair_shear = sim.pair_shears();
        let n_walls = walls(spec, phase).len() as u32;
        let wall_shear = sim
            .wall_shears()
            .into_iter()
            .filter(|&(slot, _)| slot % n_walls == 0)
            .map(|(slot, shear)| (slot / n_walls, shear))
            .collect();
        Ok(PondState {
            spec: spec.clone(),
            seed,
            contact: *contact,
            prepare: options.clone(),
            dt_s: dt,
            time_s: sim.time_s,
            steps: sim.steps,
            bodies: BodyKinematics::of(b),
            pair_shear,
            wall_shear,
            report,
        })
    })
}

/// The pond's numbers now; `applied_up_n`: the upward load on the boulder (to separate the
/// grains' force from it).
pub(super) fn stats(sim: &PondSim, spec: &PondSpec, applied_up_n: f64) -> PondStats {
    let b = &sim.bodies;
    let n = b.len();
    let (mut gg, mut gb, mut bmax, mut bsum, mut omax) = (0usize, 0usize, 0.0f64, 0.0, 0.0f64);
    for c in sim.contacts() {
        let (i, j) = (c.i as usize, c.j as usize);
        let overlap = b.radius[i] + b.radius[j] - (b.pos[i] - b.pos[j]).length();
        let f = overlap / b.radius[i].min(b.radius[j]);
        omax = omax.max(f);
        if i == BOULDER || j == BOULDER {
            gb += 1;
            bmax = bmax.max(f);
            bsum += f;
        } else {
            gg += 1;
        }
    }
    let in_bowl: f64 = (1..n)
        .filter(|&i| b.pos[i].z <= 0.0)
        .map(|i| 4.0 / 3.0 * std::f64::consts::PI * b.radius[i].powi(3))
        .sum();
    let top = (1..n)
        .map(|i| b.pos[i].z + b.radius[i])
        .fold(f64::NEG_INFINITY, f64::max);
    PondStats {
        time_s: sim.time_s,
        boulder_z_m: b.pos[BOULDER].z,
        boulder_contact_force_z_n: boulder_contact_force_z(sim, spec, applied_up_n),
        boulder_contacts: gb,
        boulder_overlap_max_over_r: bmax,
        boulder_overlap_mean_over_r: if gb > 0 { bsum / gb as f64 } else { 0.0 },
        overlap_max_over_r: omax,
        coordination: (2 * gg + gb) as f64 / (n - 1) as f64,
        packing: in_bowl / spec.pond_volume_m3(),
        highest_grain_top_m: top,
    }
}

/// Vertical force of the grains on the boulder in the last evaluation: its total force less
/// its weight and the upward load `applied_up_n` \[N\].
pub(super) fn boulder_contact_force_z(sim: &PondSim, spec: &PondSpec, applied_up_n: f64) -> f64 {
    let b = &sim.bodies;
    b.force[BOULDER].z + b.mass[BOULDER] * spec.g_m_s2 - applied_up_n
}

/// Rebuilds the simulation of a prepared pond, contact histories included (the pull's start).
/// `loads`: the pull's.
pub(super) fn sim_from_state(s: &PondState, loads: Vec<ExternalLoad>) -> Result<PondSim> {
    s.bodies.validate()?;
    let mut b = Bodies::new();
    for k in 0..s.bodies.pos.len() {
        let boulder = k == BOULDER;
        let i = b.push_sphere(
            s.bodies.pos[k],
            s.bodies.vel[k],
            s.bodies.radius[k],
            DENSITY_KG_M3,
            if boulder { BOULDER_GROUP } else { GRAIN_GROUP },
            0,
            if boulder {
                Constraint::Axis(DVec3::Z)
            } else {
                Constraint::Free
            },
        );
        b.omega[i] = s.bodies.omega[k];
    }
    let mut sim = pond_sim(b, &s.spec, &s.contact, 2, Some(s.dt_s), loads)?;
    sim.time_s = s.time_s;
    sim.steps = s.steps;
    sim.restore_shears(&s.pair_shear, &s.wall_shear);
    sim.refresh();
    Ok(sim)
}
