//! Relaxing a packing to the paper's rest criterion, E_r = KE / max KE so far below a
//! threshold, with preparation-only viscous damping that is switched off for a verification
//! window in which the free dynamics must hold the criterion. One loop for every scene that
//! prepares a state this way (the rubble pile's aggregate, the regolith pond).

use crate::error::Result;
use rubble_dem::{CohesionModel, LocalDamping, Simulation, TangentialModel, ViscousDamping};
use serde::{Deserialize, Serialize};

/// The criterion and the check cadence, in steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Relax {
    /// E_r threshold.
    pub threshold: f64,
    /// Steps between checks.
    pub every: u64,
    /// Steps of the verification window (damping off); 0: none.
    pub verify_steps: u64,
    /// Time guard: the step count at which the run stops unsettled.
    pub max_steps: u64,
    /// Preparation damping applied outside the verification window: viscous, local.
    pub damping: Option<ViscousDamping>,
    pub local_damping: Option<LocalDamping>,
}

/// What a relaxation carries between checks (and in a checkpoint).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RelaxState {
    /// Peak kinetic energy so far \[J\].
    pub peak_kinetic_energy_j: f64,
    /// (t \[s\], KE \[J\], E_r) at every check.
    pub history: Vec<(f64, f64, f64)>,
    /// While verifying: the step at which the window ends.
    pub verifying_until: Option<u64>,
}

impl RelaxState {
    /// A fresh state whose peak starts at the simulation's kinetic energy.
    pub fn start<T: TangentialModel, C: CohesionModel>(sim: &Simulation<T, C>) -> Self {
        Self {
            peak_kinetic_energy_j: sim.kinetic_energy(),
            ..Self::default()
        }
    }
}

/// How a relaxation ended.
#[derive(Debug, Clone, PartialEq)]
pub struct RelaxEnd {
    /// The criterion held (through the verification window, if any).
    pub settled: bool,
    /// In words.
    pub reason: String,
    /// E_r at the last check.
    pub energy_ratio: f64,
}

/// Sets the damping that belongs to `state` (on unless verifying): call after restoring a
/// checkpoint.
pub fn apply_damping<T: TangentialModel, C: CohesionModel>(
    sim: &mut Simulation<T, C>,
    relax: &Relax,
    state: &RelaxState,
) {
    let on = state.verifying_until.is_none();
    sim.terms.damping = relax.damping.filter(|_| on);
    sim.terms.local_damping = relax.local_damping.filter(|_| on);
}

/// What [`relax`] calls after every check: the simulation, the state and that check's E_r.
pub type AfterCheck<'a, T, C> = dyn FnMut(&Simulation<T, C>, &RelaxState, f64) -> Result<()> + 'a;

/// Runs `sim` check by check until E_r < threshold held for the verification window, or the
/// time guard. `after_check` runs after every check's decision (progress bars, checkpoints:
/// a checkpoint taken there resumes to the same bits).
pub fn relax<T: TangentialModel, C: CohesionModel>(
    sim: &mut Simulation<T, C>,
    relax: &Relax,
    state: &mut RelaxState,
    after_check: &mut AfterCheck<'_, T, C>,
) -> Result<RelaxEnd> {
    loop {
        sim.run(relax.every)?;
        let ke = sim.kinetic_energy();
        state.peak_kinetic_energy_j = state.peak_kinetic_energy_j.max(ke);
        let peak = state.peak_kinetic_energy_j;
        let er = if peak > 0.0 { ke / peak } else { 0.0 };
        state.history.push((sim.time_s, ke, er));
        let below = er < relax.threshold;
        let end = match state.verifying_until {
            None if below && relax.verify_steps == 0 => Some("energy ratio below threshold"),
            None if below => {
                state.verifying_until = Some(sim.steps + relax.verify_steps);
                apply_damping(sim, relax, state);
                None
            }
            Some(_) if !below => {
                state.verifying_until = None;
                apply_damping(sim, relax, state);
                None
            }
            Some(end) if sim.steps >= end => {
                Some("energy ratio below threshold (held without damping)")
            }
            _ => None,
        };
        after_check(sim, state, er)?;
        if let Some(reason) = end {
            return Ok(RelaxEnd {
                settled: true,
                reason: reason.to_string(),
                energy_ratio: er,
            });
        }
        if sim.steps >= relax.max_steps {
            return Ok(RelaxEnd {
                settled: false,
                reason: "max time reached (NOT settled)".to_string(),
                energy_ratio: er,
            });
        }
    }
}
