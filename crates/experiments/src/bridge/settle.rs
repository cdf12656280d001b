//! Settling: run the freshly built system until the paper's E_r < 1e-6.
//!
//! **E_r definition** (the paper does not give one): E_r = KE(t) / max_{t' ≤ t} KE(t'), the
//! kinetic energy of all movable bodies (grains and both boulders, translation and rotation)
//! over its peak so far. It is scale free, needs no reference configuration, and — unlike
//! KE/|U_grav| — cannot be satisfied at t = 0 by a lattice that has not moved yet (the initial
//! random velocities are tiny): the system must first fall together under self-gravity and then
//! lose six orders of magnitude of that kinetic energy. KE/|U_grav| is reported alongside.

use super::params::ContactParams;
use super::state::{build_sim, shear_entries, BridgeSim, SettleReport, SettledState};
use super::system::BridgeSystem;
use super::Progress;
use crate::error::{invalid, Result};
use serde::{Deserialize, Serialize};

/// When to stop settling.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SettleOptions {
    /// E_r threshold (paper: 1e-6).
    pub energy_ratio_threshold: f64,
    /// Time guard \[s\]; reaching it is reported as *not settled*.
    pub max_time_s: f64,
    /// E_r is evaluated every this many seconds of simulated time.
    pub check_every_s: f64,
    /// Kinetic quenching during settling: after every step, a body moving against its net force
    /// (v·F < 0) is stopped. It removes the energy of slow oscillations (a 1675 kg boulder on
    /// the grains' springs rings for thousands of seconds under contact damping alone) without
    /// slowing the self-gravitational infall (v·F > 0) and without pushing anything: it only
    /// ever removes kinetic energy, so the result is a state the free dynamics holds still.
    /// The paper's settling method (Sánchez et al. 2004; Sánchez & Scheeres 2011) is likewise
    /// a preparation, not part of the measurement.
    pub quench: bool,
    /// Once E_r < threshold, the run continues this long without quenching and must still
    /// satisfy E_r < threshold (against the same peak) to count as settled \[s\]. Default 5 s:
    /// as long as the pull's hold, the window in which the state must stay quiet.
    pub verify_s: f64,
}

impl SettleOptions {
    /// Paper profile: E_r < 1e-6 with a 20 000 s guard (≈ 10 free-fall times of a grain from
    /// the box edge onto the boulders, ~2000 s).
    pub fn paper() -> Self {
        Self {
            energy_ratio_threshold: 1e-6,
            max_time_s: 20_000.0,
            check_every_s: 1.0,
            quench: false,
            verify_s: 5.0,
        }
    }

    /// Quick profile: same criterion, a 600 s guard, and kinetic quenching so a small system
    /// can come to rest inside it (the paper profile relies on contact dissipation alone).
    pub fn quick() -> Self {
        Self {
            energy_ratio_threshold: 1e-6,
            max_time_s: 600.0,
            check_every_s: 1.0,
            quench: true,
            verify_s: 5.0,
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
        if !(self.verify_s >= 0.0 && self.verify_s.is_finite()) {
            return Err(invalid("verify_s", self.verify_s, "finite and >= 0 s"));
        }
        Ok(())
    }
}

/// Stop every movable body whose velocity points against its net force (axis bodies: along the
/// axis, which is all they can move along).
fn quench(sim: &mut BridgeSim) {
    let b = &mut sim.bodies;
    for i in 0..b.len() {
        if b.vel[i].dot(b.force[i]) < 0.0 {
            b.vel[i] = glam::DVec3::ZERO;
            b.omega[i] = glam::DVec3::ZERO;
        }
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
    let verify_steps = (options.verify_s / sim.dt_s).round() as u64;
    // While verifying: the step at which the free (unquenched) window ends.
    let mut verifying_until: Option<u64> = None;
    let (settled, reason, er) = loop {
        for _ in 0..every {
            sim.run(1)?;
            if options.quench && verifying_until.is_none() {
                quench(&mut sim);
            }
        }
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
        let below = er < options.energy_ratio_threshold;
        match verifying_until {
            None if below && (verify_steps == 0 || !options.quench) => {
                break (true, "energy ratio below threshold".to_string(), er)
            }
            None if below => verifying_until = Some(sim.steps + verify_steps),
            Some(_) if !below => verifying_until = None,
            Some(end) if sim.steps >= end => {
                break (
                    true,
                    "energy ratio below threshold (held without quenching)".to_string(),
                    er,
                )
            }
            _ => {}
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
