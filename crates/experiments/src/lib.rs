//! rubble-experiments: the paper's DEM experiments built on `rubble-dem` through its Rust API.
//!
//! * [`bridge`]: the granular-bridge experiments of Sánchez & Scheeres (2014) §4.1–4.3 — scene
//!   construction ([`bridge::BridgeSystem`]), contact parameters the paper omits
//!   ([`bridge::ContactParams`]), settling ([`bridge::settle`]), the stepped pull
//!   ([`bridge::pull`]) and pure analysis functions ([`bridge::analysis`]);
//! * [`rubble_pile`]: the rubble pile of §4.4.2 — a self-gravitating aggregate of boulders
//!   ([`rubble_pile::form`]) spun up in impulsive steps to failure ([`rubble_pile::spin_up`]) with
//!   a constant cohesive force between boulders in contact;
//! * [`pond`]: the regolith pond of §4.4.1 — a boulder half-immersed in cohesive grains in a
//!   uniform 1 milli-g field, settled ([`pond::prepare`]) and pulled out ([`pond::pull`]);
//! * [`relax`]: the E_r rest criterion with preparation damping that both of those use.

// `!(x > 0.0)` is used on purpose: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bridge;
pub mod checkpoint;
pub mod error;
pub mod json_nan;
pub mod pond;
pub mod relax;
pub mod rubble_pile;
pub mod rules;

pub use checkpoint::{Checkpoints, NoCheckpoints};
pub use error::{ExperimentError, Result};

/// Progress of a long run (for a CLI bar).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// "settle", "pull", "form" or "spin".
    pub stage: &'static str,
    /// Simulated time of the stage \[s\].
    pub time_s: f64,
    /// Fraction of the stage's time guard done.
    pub fraction: f64,
    /// settle, form: E_r; pull: separation change \[m\]; spin: imposed spin / ω_sph.
    pub value: f64,
}

/// Wall time of stepping `sim` at least `min_steps`, rounded up to whole gravity refresh periods
/// of `refresh_every` steps (so a two-rate run pays its refreshes in proportion): the accuracy
/// study's same-run cost per step. Returns (steps, wall seconds).
pub(crate) fn time_whole_periods<T: rubble_dem::TangentialModel, C: rubble_dem::CohesionModel>(
    sim: &mut rubble_dem::Simulation<T, C>,
    refresh_every: u32,
    min_steps: u64,
) -> Result<(u64, f64)> {
    let period = u64::from(refresh_every.max(1));
    let steps = min_steps.max(1).div_ceil(period) * period;
    let t0 = std::time::Instant::now();
    sim.run(steps)?;
    Ok((steps, t0.elapsed().as_secs_f64()))
}
