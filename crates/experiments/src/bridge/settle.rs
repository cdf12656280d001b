//! Settling: run the freshly built system until the paper's E_r < 1e-6.
//!
//! **E_r definition** (the paper does not give one): E_r = KE(t) / max_{t' ≤ t} KE(t'), the
//! kinetic energy of all movable bodies (grains and both boulders, translation and rotation)
//! over its peak so far. It is scale free, needs no reference configuration, and — unlike
//! KE/|U_grav| — cannot be satisfied at t = 0 by a lattice that has not moved yet (the initial
//! random velocities are tiny): the system must first fall together under self-gravity and then
//! lose six orders of magnitude of that kinetic energy. KE/|U_grav| is reported alongside.

use super::params::ContactParams;
use super::state::{build_sim, shear_entries, SettleReport, SettledState};
use super::system::BridgeSystem;
use super::Progress;
use crate::error::{invalid, Result};
use serde::{Deserialize, Serialize};

/// When to stop settling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SettleOptions {
    /// E_r threshold (paper: 1e-6).
    pub energy_ratio_threshold: f64,
    /// Time guard \[s\]; reaching it is reported as *not settled*.
    pub max_time_s: f64,
    /// E_r is evaluated every this many seconds of simulated time.
    pub check_every_s: f64,
}

impl SettleOptions {
    /// Paper profile: E_r < 1e-6 with a 20 000 s guard (≈ 10 free-fall times of a grain from
    /// the box edge onto the boulders, ~2000 s).
    pub fn paper() -> Self {
        Self {
            energy_ratio_threshold: 1e-6,
            max_time_s: 20_000.0,
            check_every_s: 1.0,
        }
    }

    /// Quick profile: same criterion, shorter guard.
    pub fn quick() -> Self {
        Self {
            energy_ratio_threshold: 1e-6,
            max_time_s: 3_000.0,
            check_every_s: 1.0,
        }
    }

    fn validate(&self) -> Result<()> {
        if !(self.energy_ratio_threshold > 0.0 && self.energy_ratio_threshold < 1.0) {
            return Err(invalid(
                "energy_ratio_threshold",
                self.energy_ratio_threshold,
                "0 < E_r threshold < 1",
            ));
        }
        if !(self.max_time_s > 0.0 && self.max_time_s.is_finite()) {
            return Err(invalid("max_time_s", self.max_time_s, "finite and > 0 s"));
        }
        if !(self.check_every_s > 0.0 && self.check_every_s <= self.max_time_s) {
            return Err(invalid(
                "check_every_s",
                self.check_every_s,
                "0 < check_every_s <= max_time_s",
            ));
        }
        Ok(())
    }
}

/// Build `system` and run it until E_r < threshold or the time guard (reported in
/// `report.settled`, never silently).
pub fn settle(
    system: &BridgeSystem,
    params: &ContactParams,
    options: &SettleOptions,
    progress: &mut dyn FnMut(Progress),
) -> Result<SettledState> {
    options.validate()?;
    let bodies = system.build_bodies()?;
    let mut sim = build_sim(bodies, system, params, system.cs_settle, None)?;
    let every = ((options.check_every_s / sim.dt_s).round() as u64).max(1);
    let max_steps = (options.max_time_s / sim.dt_s).ceil() as u64;
    let gravity = sim.terms.gravity.clone().expect("bridge sims have gravity");
    let mut peak = sim.kinetic_energy();
    let mut history = Vec::new();
    let (settled, reason, er) = loop {
        sim.run(every)?;
        let ke = sim.kinetic_energy();
        peak = peak.max(ke);
        let er = if peak > 0.0 { ke / peak } else { 0.0 };
        history.push((sim.time_s, ke, er));
        progress(Progress {
            stage: "settle",
            time_s: sim.time_s,
            fraction: sim.steps as f64 / max_steps as f64,
            value: er,
        });
        if er < options.energy_ratio_threshold {
            break (true, "energy ratio below threshold".to_string(), er);
        }
        if sim.steps >= max_steps {
            break (false, "max time reached (NOT settled)".to_string(), er);
        }
    };
    let u = gravity.potential_energy(&sim.bodies);
    let b = &sim.bodies;
    Ok(SettledState {
        system: system.clone(),
        params: *params,
        dt_s: sim.dt_s,
        pos: b.pos.clone(),
        vel: b.vel.clone(),
        omega: b.omega.clone(),
        radius: b.radius.clone(),
        mass: b.mass.clone(),
        shear: shear_entries(&sim),
        report: SettleReport {
            settled,
            reason,
            threshold: options.energy_ratio_threshold,
            energy_ratio: er,
            virial_ratio: sim.kinetic_energy() / u.abs(),
            peak_kinetic_energy_j: peak,
            time_s: sim.time_s,
            steps: sim.steps,
            history,
        },
    })
}
