//! The pull starts from the loaded pond (the boulder resting under its weight W). An upward
//! force takes W off along a raised cosine over `unload_s` (Δf = F − W runs from −W to 0), holds
//! `hold_s`, then Δf grows geometrically from one grain–boulder bond with e-folding time
//! `efold_s` (a staircase of `step_s`), until the boulder has risen `stop_rise_over_d_max`
//! grain diameters or the time guard.
//!
//! **Why this ramp and not the bridges' +10 % every 5 s.** The paper's net detachment force is
//! ~0.04 N on a boulder that weighs 16 N; the pull must resolve it to better than 5 %.
//! * The weight comes off smoothly: a sudden change ΔF rings the 1675 kg boulder on the bed's
//!   springs (a mode that contact damping removes only over minutes) and loads the bed with up
//!   to 2 ΔF, so removing 16 N in steps would tear a pond of ~0.04 N strength. The unloading is
//!   part of the measurement, not of the preparation: a weightless boulder feels the bed's
//!   upward push (granular buoyancy), and if that push exceeds the cohesion, the boulder moves
//!   before Δf reaches 0, which the record shows as a negative detachment force.
//! * A geometric ramp has the same relative resolution at every force, so it needs no guess
//!   of the answer; it starts at the weakest strength the pond can have, one d_min grain's
//!   pull-off C_s A_h r_eff on the boulder (3.5e-4 N for 2 cm grains), and reaches 0.04 N
//!   after ln(114) = 4.7 e-folds. Its staircase steps of step_s/τ = 0.25 % ring the boulder
//!   with at most twice that.
//! * Slow against the boulder–bed mode: the boulder's inertia takes a fraction 1/(ω_b τ)² of
//!   the load, ≪ 1 for any ω_b ≳ 1 rad/s at τ = 20 s.
//! * Two readings, both reported: the largest tension the grains exert on the boulder, taken
//!   at every step (it needs no waiting for the boulder to move), and the paper's "force at
//!   which the boulder begins to move significantly", Δf when the rise first exceeds
//!   `onset_rise_over_d_min` × d_min. The second lags: a boulder driven by 0.04 N takes ~9 s
//!   to rise 1 mm. Whether the result depends on the rate is measured, not assumed: the
//!   pipeline pulls the same pond with τ and 2τ.
//!
//! A paper-profile pull of a pond that holds its boulder would run for an hour or more (the
//! paper's ponds push theirs out, and their pulls took 6–14 min), so it offers a checkpoint at
//! its sample points ([`pull_resumable`]); resumed, it ends in the same bits as a run never stopped.

use super::prepare::{boulder_contact_force_z, compensation, sim_from_state, PondState};
use super::BOULDER;
use crate::error::{invalid, Result};
use crate::Progress;
use crate::{Checkpoints, NoCheckpoints};
use glam::DVec3;
use rubble_dem::{ContactKind, ExternalLoad, Schedule, SimState};
use serde::{Deserialize, Serialize};

/// The pull protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PullOptions {
    /// Duration of the raised cosine that takes the weight off \[s\], and its staircase step.
    pub unload_s: f64,
    pub unload_step_s: f64,
    /// Δf = 0 for this long after the unloading \[s\] (the bridges' 5 s).
    pub hold_s: f64,
    /// Δf at the ramp's start, in single d_min grain–boulder bonds.
    pub start_over_bond: f64,
    /// e-folding time τ of Δf \[s\].
    pub efold_s: f64,
    /// Step of the staircase that approximates e^{t/τ} \[s\].
    pub step_s: f64,
    /// A sample every this long \[s\].
    pub record_every_s: f64,
    /// "Begins to move significantly": the rise exceeds this many d_min.
    pub onset_rise_over_d_min: f64,
    /// Stop when the boulder has risen this many d_max.
    pub stop_rise_over_d_max: f64,
    /// Time guard \[s\]; reaching it is reported.
    pub max_time_s: f64,
}

impl PullOptions {
    pub fn validate(&self) -> Result<()> {
        let pos = |n: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(invalid(n, v, "finite and > 0"))
            }
        };
        if !(self.hold_s >= 0.0 && self.hold_s.is_finite()) {
            return Err(invalid("hold_s", self.hold_s, "finite and >= 0 s"));
        }
        pos("unload_s", self.unload_s)?;
        pos("unload_step_s", self.unload_step_s)?;
        if self.unload_step_s > self.unload_s {
            return Err(invalid(
                "unload_step_s",
                self.unload_step_s,
                "at most unload_s",
            ));
        }
        pos("start_over_bond", self.start_over_bond)?;
        pos("efold_s", self.efold_s)?;
        pos("record_every_s", self.record_every_s)?;
        pos("onset_rise_over_d_min", self.onset_rise_over_d_min)?;
        pos("stop_rise_over_d_max", self.stop_rise_over_d_max)?;
        pos("max_time_s", self.max_time_s)?;
        if !(self.step_s > 0.0 && self.step_s <= 0.05 * self.efold_s) {
            return Err(invalid(
                "step_s",
                self.step_s,
                "in (0, efold_s / 20]: steps of at most 5 % (the resolution asked for)",
            ));
        }
        Ok(())
    }
}

/// One row of the pull's series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PullSample {
    /// Since the pull began \[s\].
    pub t_s: f64,
    /// Net applied force (pull − weight) \[N\].
    pub delta_f_n: f64,
    /// Downward force of the grains on the boulder (the regolith's tension) \[N\].
    pub regolith_tension_n: f64,
    /// Boulder rise since the pull began \[m\], and its vertical velocity \[m/s\].
    pub rise_m: f64,
    pub boulder_velocity_m_s: f64,
    /// Grain–boulder contacts in tension and compression.
    pub boulder_tension_contacts: u32,
    pub boulder_compression_contacts: u32,
    /// Grain–grain contacts in tension.
    pub grain_tension_contacts: u32,
    pub kinetic_energy_j: f64,
}

/// Where Δf reached a criterion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Crossing {
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub t_s: f64,
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub delta_f_n: f64,
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub rise_m: f64,
}

/// A pull's record.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PondPull {
    pub options: PullOptions,
    /// The boulder's weight, compensated throughout \[N\].
    pub weight_n: f64,
    /// Δf at the ramp's start \[N\].
    pub start_n: f64,
    pub samples: Vec<PullSample>,
    /// Largest regolith tension over every step \[N\] (the detachment force), when, and at what
    /// Δf and rise.
    pub max_tension_n: f64,
    pub max_tension_at: Crossing,
    /// The paper's reading: Δf when the rise first exceeded the onset threshold.
    pub onset: Option<Crossing>,
    /// Grains above the rim plane at the end (carried out with the boulder).
    pub grains_lifted: usize,
    pub stop_reason: String,
    pub out: bool,
    pub end_time_s: f64,
    /// Positions at the end \[m\] (radii: the pond's).
    pub final_pos: Vec<DVec3>,
}

/// A pull stopped at one of its sample points (resumes to the same bits). The loads are
/// functions of time and of the settled pond, so they are rebuilt, not stored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PondPullCheckpoint {
    pub options: PullOptions,
    /// The settled pond's clock: this checkpoint continues a pull of that pond.
    pub start_steps: u64,
    pub start_time_s: f64,
    pub sim: SimState,
    pub samples: Vec<PullSample>,
    pub onset: Option<Crossing>,
    pub max_tension_n: f64,
    pub max_tension_at: Crossing,
}

/// Pulls a prepared pond (see the module documentation).
pub fn pull(
    state: &PondState,
    options: &PullOptions,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<PondPull> {
    pull_resumable(state, options, None, &mut NoCheckpoints, progress)
}

/// [`pull`], resumed from `resume` and offering `checkpoints` a checkpoint at each sample point.
pub fn pull_resumable(
    state: &PondState,
    options: &PullOptions,
    resume: Option<PondPullCheckpoint>,
    checkpoints: &mut dyn Checkpoints<PondPullCheckpoint>,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<PondPull> {
    rubble_dem::on_pool_worker(|| {
        options.validate()?;
        let spec = &state.spec;
        let weight = spec.boulder_weight_n();
        let start = options.start_over_bond * spec.single_bond_n(state.contact.hamaker_n_m);
        let t0 = state.time_s;
        let unload = compensation(weight, t0, options.unload_s, options.unload_step_s);
        let ramp = ExternalLoad {
            bodies: vec![BOULDER],
            directions: vec![DVec3::Z],
            schedule: Schedule::SteppedGeometric {
                start_s: options.unload_s + options.hold_s,
                f0: start,
                factor: (options.step_s / options.efold_s).exp(),
                interval_s: options.step_s,
            },
            t0_s: t0,
        };
        let mut sim = sim_from_state(state, vec![unload.clone(), ramp.clone()])?;
        let dt = sim.dt_s;
        let z0 = sim.bodies.pos[BOULDER].z;
        let onset_rise = options.onset_rise_over_d_min * spec.d_min_m;
        let stop_rise = options.stop_rise_over_d_max * spec.d_max_m;
        let record_every = ((options.record_every_s / dt).round() as u64).max(1);
        let first_step = sim.steps;
        let max_steps = first_step + (options.max_time_s / dt).ceil() as u64;
        let (mut samples, mut onset) = (vec![], None);
        let mut max_tension = (
            f64::NEG_INFINITY,
            Crossing {
                t_s: 0.0,
                delta_f_n: 0.0,
                rise_m: 0.0,
            },
        );
        if let Some(cp) = resume {
            let fits = cp.options == *options
                && cp.start_steps == first_step
                && cp.start_time_s == t0
                && cp.sim.steps >= first_step
                && cp.sim.steps < max_steps;
            if !fits {
                return Err(invalid(
                    "pond pull checkpoint",
                    cp.sim.time_s,
                    "a checkpoint of a pull of this pond with these options",
                ));
            }
            sim.restore_state(cp.sim)?;
            (samples, onset) = (cp.samples, cp.onset);
            max_tension = (cp.max_tension_n, cp.max_tension_at);
        }
        let (out, reason) = loop {
            sim.run(1)?;
            // The loads of the step just taken were evaluated at the step's end time, as here.
            let t_load = (sim.steps - 1) as f64 * dt + dt;
            let up = unload.schedule.value(t_load - unload.t0_s) + ramp.schedule.value(t_load - t0);
            let df = up - weight;
            let tension = -boulder_contact_force_z(&sim, spec, up);
            let rise = sim.bodies.pos[BOULDER].z - z0;
            let at = Crossing {
                t_s: sim.time_s - t0,
                delta_f_n: df,
                rise_m: rise,
            };
            if tension > max_tension.0 {
                max_tension = (tension, at);
            }
            if onset.is_none() && rise > onset_rise {
                onset = Some(at);
            }
            if rise >= stop_rise {
                if (sim.steps - first_step) % record_every == 0 {
                    samples.push(sample(&sim, at, tension));
                }
                break (true, format!("boulder risen {stop_rise} m"));
            }
            if sim.steps >= max_steps {
                if (sim.steps - first_step) % record_every == 0 {
                    samples.push(sample(&sim, at, tension));
                }
                break (false, "max time reached (boulder NOT out)".to_string());
            }
            if (sim.steps - first_step) % record_every == 0 {
                samples.push(sample(&sim, at, tension));
                progress(Progress {
                    stage: "pull",
                    time_s: at.t_s,
                    fraction: (rise / stop_rise).clamp(0.0, 1.0),
                    value: rise,
                });
                // Only between steps that go on: the state saved is one the loop continues from.
                if checkpoints.due() {
                    checkpoints.save(&PondPullCheckpoint {
                        options: options.clone(),
                        start_steps: first_step,
                        start_time_s: t0,
                        sim: sim.save_state(),
                        samples: samples.clone(),
                        onset,
                        max_tension_n: max_tension.0,
                        max_tension_at: max_tension.1,
                    })?;
                }
            }
        };
        let grains_lifted = sim.bodies.pos[1..].iter().filter(|p| p.z > 0.0).count();
        Ok(PondPull {
            options: options.clone(),
            weight_n: weight,
            start_n: start,
            samples,
            max_tension_n: max_tension.0,
            max_tension_at: max_tension.1,
            onset,
            grains_lifted,
            stop_reason: reason,
            out,
            end_time_s: sim.time_s - t0,
            final_pos: sim.bodies.pos.clone(),
        })
    })
}

fn sample(sim: &super::prepare::PondSim, at: Crossing, tension: f64) -> PullSample {
    let (mut bt, mut bc, mut gt) = (0u32, 0u32, 0u32);
    for c in sim.contacts() {
        let boulder = c.i as usize == BOULDER || c.j as usize == BOULDER;
        match (boulder, c.kind == ContactKind::Tension) {
            (true, true) => bt += 1,
            (true, false) => bc += 1,
            (false, true) => gt += 1,
            (false, false) => {}
        }
    }
    PullSample {
        t_s: at.t_s,
        delta_f_n: at.delta_f_n,
        regolith_tension_n: tension,
        rise_m: at.rise_m,
        boulder_velocity_m_s: sim.bodies.vel[BOULDER].z,
        boulder_tension_contacts: bt,
        boulder_compression_contacts: bc,
        grain_tension_contacts: gt,
        kinetic_energy_j: sim.kinetic_energy(),
    }
}
