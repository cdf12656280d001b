//! Settling: run the freshly built system until the paper's E_r < 1e-6.
//!
//! **E_r definition** (the paper does not give one): E_r = KE(t) / max_{t' ≤ t} KE(t'), the
//! kinetic energy of all movable bodies (grains and both boulders, translation and rotation)
//! over its peak so far. It is scale free, needs no reference configuration, and — unlike
//! KE/|U_grav| — cannot be satisfied at t = 0 by a lattice that has not moved yet (the initial
//! random velocities are tiny): the system must first fall together under self-gravity and then
//! lose six orders of magnitude of that kinetic energy. KE/|U_grav| is reported alongside.
//!
//! **Boulders held during settling** (default, [`SettleOptions::hold_boulders_fixed`]): the
//! two 1675 kg boulders are `Constraint::Fixed` while the grains settle, so E_r measures the
//! grains. Free on their axis, the boulders ring on the grains' contact springs
//! (ω = √(N k_n/M) ≈ 0.2 rad/s for ~20 contacts, damping rate N γ_n m_grain/(2M) ≈ 1e-3 /s):
//! E_r = 1e-6 then takes many thousand seconds that say nothing about the grain packing. The
//! paper only says the boulders move in 1D; the pull releases them to their axis, and its 5 s
//! hold (plus the first load steps) lets the boulder–grain contacts take up the boulders'
//! weight (a static compression of ~f_g/(N k_n) ≈ µm).
//!
//! **Preparation damping** ([`SettleOptions::damping_per_s`]): the engine has no rolling
//! resistance, so grains resting on the caps keep rolling and rocking in their pockets; contact
//! damping acts on normal and sliding motion only and leaves those modes nearly undamped, and
//! E_r < 1e-6 was not reached in thousands of simulated seconds. Settling therefore applies
//! global viscous damping F −= c m v, τ −= c I ω to every body (Cundall & Strack 1979: the
//! mass-proportional damping of quasi-static DEM; [`rubble_dem::ViscousDamping`]). It is a
//! preparation device only: it is switched **off** for the `verify_s` window (the state counts
//! as settled only if E_r stays below the threshold under the free dynamics) and is never part
//! of the pull, which builds its simulation without it.
use super::geometry::{GeometryCriterion, GeometrySample};
use super::params::ContactParams;
use super::state::{
    build_sim, shear_entries, sim_from_state, BridgeSimOf, SettleReport, SettleSnapshot,
    SettledState,
};
use super::system::{BridgeSystem, BOTTOM, TOP};
use super::Progress;
use crate::error::{invalid, Result};
use crate::{Checkpoints, NoCheckpoints};
use glam::DVec3;
use rubble_dem::{
    BodyKinematics, CohesionModel, Constraint, ContactLaw, LinearHistory, LocalDamping, SimState,
    ViscousDamping,
};
use serde::{Deserialize, Serialize};

/// When to stop settling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// satisfy E_r < threshold at every check (against the same peak) to count as settled \[s\].
    /// Applies with or without quenching: without rolling resistance the grains keep slow
    /// rolling modes whose E_r crosses 1e-6 only at turning points, which is not rest. Default
    /// 5 s: as long as the pull's hold, the window in which the state must stay quiet.
    pub verify_s: f64,
    /// Hold both boulders `Constraint::Fixed` while settling (the pull releases them to their
    /// axis constraint). Default true: see the module documentation.
    #[serde(default = "yes")]
    pub hold_boulders_fixed: bool,
    /// With `hold_boulders_fixed`: once the grains meet the criterion, release the boulders to
    /// their axis and, for at least this long, stop a boulder whenever it moves against its
    /// net axial force (grains untouched); then the whole system (boulders included) must meet
    /// the criterion again and hold it for `verify_s` without any quenching. 0: the boulders
    /// stay fixed to the end and the pull releases them \[s\].
    #[serde(default)]
    pub release_s: f64,
    /// Preparation-only global viscous damping rate c \[1/s\] (see the module documentation):
    /// applied while settling, off during the `verify_s` window and during the pull. 0 = none
    /// (absent in a stored options file: 0).
    #[serde(default)]
    pub damping_per_s: f64,
    /// Preparation-only local (Cundall) damping fraction α in \[0, 1)
    /// ([`rubble_dem::LocalDamping`]), switched like `damping_per_s`. 0 = none.
    #[serde(default)]
    pub local_damping: f64,
    /// Record the positions of all bodies at these settling times \[s\] (Fig. 3: 0, 1000,
    /// 2000 s). A time after the end of settling is not recorded (the state's `pos` is the
    /// final one); radii are [`SettledState::radius`].
    #[serde(default)]
    pub snapshot_times_s: Vec<f64>,
    /// Cohesion grows linearly from 0 to the settle's C_s over this long \[s\] (0: on from the
    /// start, the base); the packing cannot count as settled before the ramp is complete.
    /// The "cohesion ramp during settling". Not serialised at 0, so every other settle
    /// keeps its bytes and cache key.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub cohesion_ramp_s: f64,
    /// Also wait for the bridge's geometry to stop changing ([`GeometryCriterion`]); None (and
    /// absent in a file): E_r alone, the base.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geometry: Option<GeometryCriterion>,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// Measures the bridge of `sim` (grains after the two boulders).
fn measure_geometry<C: CohesionModel>(
    sim: &BridgeSimOf<C>,
    system: &BridgeSystem,
) -> GeometrySample {
    let b = &sim.bodies;
    let r_mean = b.radius[2..].iter().sum::<f64>() / (b.len() - 2) as f64;
    let spec = super::analysis::ProfileSpec::for_mean_radius(r_mean);
    let prof = super::analysis::bridge_profile(
        &b.pos[2..],
        &b.radius[2..],
        (0.5 * system.box_m[0], 0.5 * system.box_m[1]),
        [
            (b.pos[BOTTOM].z, b.radius[BOTTOM]),
            (b.pos[TOP].z, b.radius[TOP]),
        ],
        &spec,
    );
    match prof {
        Ok(p) => GeometrySample {
            t_s: sim.time_s,
            radius_m: p.mid_plane().outer_radius_m,
            centre_packing_fraction: p.centre_packing_fraction,
        },
        Err(_) => GeometrySample {
            t_s: sim.time_s,
            radius_m: f64::NAN,
            centre_packing_fraction: f64::NAN,
        },
    }
}

/// Preparation damping rate of both presets, c = 1e-3 /s, chosen from the system's time scales
/// (never from the results):
/// * the slowest motion that must still happen is the gravitational collapse of the grain
///   layer onto the boulders, at the free-fall rate of a body of the grains' density,
///   ω_g = √(4π G ρ/3) = 9.5e-4 /s (ρ = 3200 kg/m³); c ≈ ω_g damps that collapse about
///   critically (the fastest approach to rest) instead of over-damping it. Measured on the
///   end-to-end 120-grain bridge: c = 0.01 /s left the grains creeping at their terminal speed
///   (E_r = 0.2 after 1500 s, no boulder contact made);
/// * it is 3e4 × below the contact frequency √(k_n/m_eff) ≈ 27 rad/s of a 2 cm pair and 1e4 ×
///   below the contact damping γ_n = 10 /s, so collisions and contact forces are unchanged;
/// * it removes the residual rolling/rocking of grains in their pockets (ω ≈ √(g_b/r) ≈
///   4–7e-3 rad/s, g_b = 4.5e-7 m/s² on a boulder cap) on the time scale 1/c = 1000 s, which
///   contact damping alone (normal and sliding motion only) never does.
pub const DEFAULT_DAMPING_PER_S: f64 = 1e-3;

fn yes() -> bool {
    true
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
            hold_boulders_fixed: true,
            release_s: 0.0,
            damping_per_s: DEFAULT_DAMPING_PER_S,
            local_damping: 0.0,
            snapshot_times_s: vec![0.0, 1000.0, 2000.0],
            cohesion_ramp_s: 0.0,
            geometry: None,
        }
    }

    /// Quick profile: same criterion and boulder hold, no quenching (it freezes the grain layer
    /// at C# ≈ 1.5–2.3), a 600 s guard (the pipeline's quick profile sets its own).
    pub fn quick() -> Self {
        Self {
            energy_ratio_threshold: 1e-6,
            max_time_s: 600.0,
            check_every_s: 1.0,
            quench: false,
            verify_s: 5.0,
            hold_boulders_fixed: true,
            release_s: 0.0,
            damping_per_s: DEFAULT_DAMPING_PER_S,
            local_damping: 0.0,
            snapshot_times_s: vec![0.0, 100.0, 200.0],
            cohesion_ramp_s: 0.0,
            geometry: None,
        }
    }

    /// Check every value's range (the pipeline reports it at its config key).
    pub fn validate(&self) -> Result<()> {
        if !(self.cohesion_ramp_s >= 0.0 && self.cohesion_ramp_s < self.max_time_s) {
            return Err(invalid(
                "cohesion_ramp_s",
                self.cohesion_ramp_s,
                "0 <= ramp < max_time_s",
            ));
        }
        if !(self.energy_ratio_threshold > 0.0 && self.energy_ratio_threshold < 1.0) {
            return Err(invalid(
                "energy_ratio_threshold",
                self.energy_ratio_threshold,
                "must be in (0, 1) (E_r = KE / peak KE; the paper's is 1e-6)",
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
        if !(self.damping_per_s >= 0.0 && self.damping_per_s.is_finite()) {
            return Err(invalid(
                "damping_per_s",
                self.damping_per_s,
                "finite and >= 0 1/s",
            ));
        }
        if !(self.local_damping >= 0.0 && self.local_damping < 1.0) {
            return Err(invalid(
                "local_damping",
                self.local_damping,
                "0 <= local_damping < 1",
            ));
        }
        if (self.damping_per_s > 0.0 || self.local_damping > 0.0) && !(self.verify_s > 0.0) {
            return Err(invalid(
                "verify_s",
                self.verify_s,
                "> 0 s when damping_per_s > 0 (a damped state must be verified undamped)",
            ));
        }
        if !(self.release_s >= 0.0 && self.release_s.is_finite()) {
            return Err(invalid("release_s", self.release_s, "finite and >= 0 s"));
        }
        if let Some(g) = &self.geometry {
            g.validate()?;
        }
        for &t in &self.snapshot_times_s {
            if !(t >= 0.0 && t <= self.max_time_s) {
                return Err(invalid(
                    "snapshot_times_s",
                    t,
                    "every time within 0..=max_time_s",
                ));
            }
        }
        Ok(())
    }
}

/// Stop every movable body whose velocity points against its net force (axis bodies: along the
/// axis, which is all they can move along).
fn quench<C: CohesionModel>(sim: &mut BridgeSimOf<C>) {
    let b = &mut sim.bodies;
    for i in 0..b.len() {
        if b.vel[i].dot(b.force[i]) < 0.0 {
            b.vel[i] = glam::DVec3::ZERO;
            b.omega[i] = glam::DVec3::ZERO;
        }
    }
}

/// Touching pairs at the current force evaluation: (grain–grain, grain–boulder).
fn contact_counts<C: CohesionModel>(sim: &BridgeSimOf<C>) -> (u32, u32) {
    let (mut gg, mut gb) = (0, 0);
    for c in sim.contacts() {
        if (c.i as usize) < 2 || (c.j as usize) < 2 {
            gb += 1;
        } else {
            gg += 1;
        }
    }
    (gg, gb)
}

/// Stop a boulder moving against its net axial force (the release phase: only the boulders'
/// slow ringing on the grains' springs is removed; the grains move freely).
fn quench_boulders<C: CohesionModel>(sim: &mut BridgeSimOf<C>) {
    let b = &mut sim.bodies;
    for i in [BOTTOM, TOP] {
        if b.vel[i].dot(b.force[i]) < 0.0 {
            b.vel[i] = DVec3::ZERO;
        }
    }
}

/// A settle stopped at one of its E_r checks: everything the loop carries, so
/// [`settle_resumable`] continues it to the same bits as a run that was never stopped (tested).
/// A paper-profile settle takes hours; the pipeline saves one of these every few minutes so an
/// interrupted run loses minutes, not the stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SettleCheckpoint {
    /// The system being settled (a checkpoint only resumes the same system…).
    pub system: BridgeSystem,
    /// …with the same contact parameters…
    pub params: ContactParams,
    /// …and the same settle options.
    pub options: SettleOptions,
    /// The simulation at the check.
    pub sim: SimState,
    /// The settle loop's own state at the check.
    pub progress: SettleLoop,
}

/// What the settle loop carries from one E_r check to the next besides the simulation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SettleLoop {
    /// Peak kinetic energy so far \[J\] (E_r's denominator).
    pub peak_kinetic_energy_j: f64,
    /// (t \[s\], KE \[J\], E_r) of every check so far.
    pub history: Vec<(f64, f64, f64)>,
    /// While verifying: the step at which the free (unquenched, undamped) window ends.
    pub verifying_until: Option<u64>,
    /// When the grains first met the criterion (release phase only) \[s\].
    pub grains_settled_s: Option<f64>,
    /// Position snapshots taken so far, in time order.
    pub snapshots: Vec<SettleSnapshot>,
    /// Step at which the boulders were released to their axis (`release_s > 0` only).
    pub released_at: Option<u64>,
    /// The bridge's shape so far (with [`SettleOptions::geometry`] only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub geometry: Vec<GeometrySample>,
}

impl SettleCheckpoint {
    /// Whether this checkpoint belongs to a settle of exactly these inputs.
    pub fn fits(
        &self,
        system: &BridgeSystem,
        params: &ContactParams,
        options: &SettleOptions,
    ) -> bool {
        self.system == *system && self.params == *params && self.options == *options
    }
}

/// Build `system` and run it until E_r < threshold or the time guard (reported in
/// `report.settled`, never silently).
pub fn settle(
    system: &BridgeSystem,
    params: &ContactParams,
    options: &SettleOptions,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<SettledState> {
    settle_resumable(system, params, options, None, &mut NoCheckpoints, progress)
}

/// [`settle`], continued from `resume` when given (it must [`SettleCheckpoint::fits`] these
/// inputs) and offering `checkpoints` a checkpoint at every E_r check. The result is the same,
/// bit for bit, however often the run was stopped and resumed.
pub fn settle_resumable(
    system: &BridgeSystem,
    params: &ContactParams,
    options: &SettleOptions,
    resume: Option<SettleCheckpoint>,
    checkpoints: &mut dyn Checkpoints<SettleCheckpoint>,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<SettledState> {
    rubble_dem::on_pool_worker(|| {
        // A packing settled without cohesion compiles no cohesion term.
        let cs = system.settle_cs();
        if cs == 0.0 {
            settle_on_worker(
                params.dry_law(),
                system,
                params,
                options,
                resume,
                checkpoints,
                progress,
            )
        } else if params.cohesion_gap_over_overlap.is_some() {
            if options.cohesion_ramp_s > 0.0 {
                return Err(invalid(
                    "cohesion_ramp_s",
                    options.cohesion_ramp_s,
                    "0 with cohesion kept past contact (the two readings are not combined)",
                ));
            }
            settle_from(
                params.ranged_law(cs, 0.5 * system.d_max_m)?,
                system,
                params,
                options,
                Start::Fresh,
                resume,
                checkpoints,
                &mut |_, _| {},
                progress,
            )
        } else {
            let law = params.law(cs);
            // C_s(t) = C_s min(1, t / ramp) when the options ramp it, else C_s throughout.
            let ramp = options.cohesion_ramp_s;
            let mut adjust = |sim: &mut super::state::BridgeSim, t: f64| {
                if ramp > 0.0 {
                    sim.law.cohesion.model.scale = cs * (t / ramp).min(1.0);
                }
            };
            settle_from(
                law,
                system,
                params,
                options,
                Start::Fresh,
                resume,
                checkpoints,
                &mut adjust,
                progress,
            )
        }
    })
}

/// Settles a packing that was settled without cohesion again with cohesion C_s = `cs` switched
/// on (the "when cohesion is on" reading: the grains, at rest dry, are let to relax under
/// the new attraction back to the same criterion before any pull). The packing's clock restarts
/// at 0, its peak kinetic energy is that of the relaxation, and its `system` says cohesive at
/// `cs`; everything else (contact parameters, gravity, dt) is the dry packing's. Resumable and
/// bit-reproducible like [`settle_resumable`].
pub fn relax_with_cohesion(
    dry: &SettledState,
    cs: f64,
    options: &SettleOptions,
    resume: Option<SettleCheckpoint>,
    checkpoints: &mut dyn Checkpoints<SettleCheckpoint>,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<SettledState> {
    rubble_dem::on_pool_worker(|| {
        if !(cs > 0.0 && cs.is_finite()) {
            return Err(invalid(
                "cs",
                cs,
                "finite and > 0 (relaxing switches cohesion on)",
            ));
        }
        if dry.system.settle_cs() != 0.0 {
            return Err(invalid(
                "relax_with_cohesion",
                dry.system.settle_cs(),
                "a packing settled without cohesion (C_s = 0)",
            ));
        }
        let system = BridgeSystem {
            cohesive: true,
            cs_settle: cs,
            ..dry.system.clone()
        };
        let law = dry.params.law(cs);
        settle_from(
            law,
            &system,
            &dry.params,
            options,
            Start::Relax(dry),
            resume,
            checkpoints,
            &mut |_, _| {},
            progress,
        )
    })
}

fn settle_on_worker<C: CohesionModel>(
    law: ContactLaw<LinearHistory, C>,
    system: &BridgeSystem,
    params: &ContactParams,
    options: &SettleOptions,
    resume: Option<SettleCheckpoint>,
    checkpoints: &mut dyn Checkpoints<SettleCheckpoint>,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<SettledState> {
    settle_from(
        law,
        system,
        params,
        options,
        Start::Fresh,
        resume,
        checkpoints,
        &mut |_, _| {},
        progress,
    )
}

/// The settle loop, from `system`'s initial lattice (`start = None`) or from a packing already
/// settled (`start`: its bodies and contact histories; the clock restarts at 0).
/// Where a settle starts.
#[derive(Clone, Copy)]
enum Start<'a> {
    /// The system's freshly built bodies.
    Fresh,
    /// A settled packing, its clock restarted (cohesion switched on and relaxed again).
    Relax(&'a SettledState),
    /// A settled packing, its clock and E_r peak going on (the same settle made longer).
    Continue(&'a SettledState),
}

/// The settle of `base` continued under `options` (which should ask for the geometry
/// criterion) with its contact law, clock and E_r peak: the same settle as `base`, run until
/// the new criterion holds too. Resumable and bit-reproducible like [`settle_resumable`].
pub fn settle_longer(
    base: &SettledState,
    options: &SettleOptions,
    resume: Option<SettleCheckpoint>,
    checkpoints: &mut dyn Checkpoints<SettleCheckpoint>,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<SettledState> {
    rubble_dem::on_pool_worker(|| {
        if options.cohesion_ramp_s > 0.0 {
            return Err(invalid(
                "cohesion_ramp_s",
                options.cohesion_ramp_s,
                "0 when a settle is continued (the ramp belongs to the start)",
            ));
        }
        let (system, params) = (&base.system, &base.params);
        let cs = system.settle_cs();
        super::params::with_law!(params, cs, 0.5 * system.d_max_m, |law| {
            settle_from(
                law,
                system,
                params,
                options,
                Start::Continue(base),
                resume,
                checkpoints,
                &mut |_, _| {},
                progress,
            )
        })
    })
}

#[allow(clippy::too_many_arguments)]
fn settle_from<C: CohesionModel>(
    law: ContactLaw<LinearHistory, C>,
    system: &BridgeSystem,
    params: &ContactParams,
    options: &SettleOptions,
    start: Start<'_>,
    resume: Option<SettleCheckpoint>,
    checkpoints: &mut dyn Checkpoints<SettleCheckpoint>,
    // Sets the law for simulated time t (the cohesion ramp); called at the start, on resume and
    // after every E_r check, so a checkpoint always holds the law of its own time.
    adjust: &mut dyn FnMut(&mut BridgeSimOf<C>, f64),
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<SettledState> {
    options.validate()?;
    if let Some(cp) = &resume {
        if !cp.fits(system, params, options) {
            return Err(invalid(
                "settle checkpoint",
                cp.sim.time_s,
                "a checkpoint of this system with these contact parameters and settle options",
            ));
        }
    }
    let mut sim = match start {
        Start::Fresh => {
            let mut bodies = system.build_bodies()?;
            if options.hold_boulders_fixed {
                for k in [BOTTOM, TOP] {
                    bodies.set_constraint(k, Constraint::Fixed);
                }
            }
            build_sim(bodies, system, params, law, None)?
        }
        Start::Relax(state) | Start::Continue(state) => {
            let mut sim = sim_from_state(state, law)?;
            if options.hold_boulders_fixed {
                // Held: at rest where they lie (their residual settle velocity would drift).
                for k in [BOTTOM, TOP] {
                    sim.bodies.set_constraint(k, Constraint::Fixed);
                    sim.bodies.vel[k] = DVec3::ZERO;
                }
            }
            sim.refresh();
            sim
        }
    };
    let damping = (options.damping_per_s > 0.0).then_some(ViscousDamping {
        rate_per_s: options.damping_per_s,
    });
    let local = (options.local_damping > 0.0).then_some(LocalDamping {
        fraction: options.local_damping,
    });
    adjust(&mut sim, 0.0);
    sim.terms.damping = damping;
    sim.terms.local_damping = local;
    let every = ((options.check_every_s / sim.dt_s).round() as u64).max(1);
    let max_steps = (options.max_time_s / sim.dt_s).ceil() as u64;
    let gravity = sim.terms.gravity.clone().expect("bridge sims have gravity");
    let verify_steps = (options.verify_s / sim.dt_s).round() as u64;
    let mut st = match resume {
        Some(cp) => {
            sim.restore_state(cp.sim)?;
            let t = sim.time_s;
            adjust(&mut sim, t);
            cp.progress
        }
        None => match start {
            // The base's clock, peak, history and snapshots go on: one settle, made longer.
            Start::Continue(base) => {
                sim.time_s = base.report.time_s;
                sim.steps = base.report.steps;
                SettleLoop {
                    peak_kinetic_energy_j: base.report.peak_kinetic_energy_j,
                    history: base.report.history.clone(),
                    verifying_until: None,
                    grains_settled_s: base.report.grains_settled_time_s,
                    snapshots: base.snapshots.clone(),
                    released_at: None,
                    geometry: vec![],
                }
            }
            _ => SettleLoop {
                peak_kinetic_energy_j: sim.kinetic_energy(),
                history: Vec::new(),
                verifying_until: None,
                grains_settled_s: None,
                snapshots: Vec::new(),
                released_at: None,
                geometry: vec![],
            },
        },
    };
    if st.verifying_until.is_some() {
        sim.terms.damping = None;
        sim.terms.local_damping = None;
    }
    let mut times = options.snapshot_times_s.clone();
    times.sort_by(|a, b| a.total_cmp(b));
    times.dedup();
    // Snapshots are taken in time order, so those already taken are the first ones.
    let mut pending = times.into_iter().skip(st.snapshots.len()).peekable();
    // A snapshot is taken at the first step whose time is within half a step of (or past) t.
    let mut take = |sim: &BridgeSimOf<C>, snapshots: &mut Vec<SettleSnapshot>| {
        while let Some(&t) = pending.peek() {
            if sim.time_s + 0.5 * sim.dt_s < t {
                break;
            }
            pending.next();
            snapshots.push(SettleSnapshot {
                requested_t_s: t,
                t_s: sim.time_s,
                pos: sim.bodies.pos.clone(),
            });
        }
    };
    // (A no-op on resume: every snapshot due by the checkpoint was taken before it.)
    take(&sim, &mut st.snapshots);
    let release_steps = (options.release_s / sim.dt_s).round() as u64;
    let (settled, reason, er) = loop {
        for _ in 0..every {
            sim.run(1)?;
            if st.verifying_until.is_none() {
                if st.released_at.is_some() {
                    quench_boulders(&mut sim);
                } else if options.quench {
                    quench(&mut sim);
                }
            }
            take(&sim, &mut st.snapshots);
        }
        let ke = sim.kinetic_energy();
        let peak = st.peak_kinetic_energy_j.max(ke);
        st.peak_kinetic_energy_j = peak;
        let er = if peak > 0.0 { ke / peak } else { 0.0 };
        st.history.push((sim.time_s, ke, er));
        if let Some(g) = &options.geometry {
            let due = st
                .geometry
                .last()
                .is_none_or(|l| sim.time_s >= l.t_s + g.every_s);
            if due {
                st.geometry.push(measure_geometry(&sim, system));
            }
        }
        progress(Progress {
            stage: "settle",
            time_s: sim.time_s,
            fraction: sim.steps as f64 / max_steps as f64,
            value: er,
        });
        // Not settled while the cohesion is still ramping up.
        let below = er < options.energy_ratio_threshold && sim.time_s >= options.cohesion_ramp_s;
        // Nor, where asked, while the bridge still changes shape.
        let still = options
            .geometry
            .is_none_or(|g| g.still(&st.geometry, sim.time_s));
        let t = sim.time_s;
        adjust(&mut sim, t);
        match (st.verifying_until, st.released_at) {
            (None, None) if below && options.hold_boulders_fixed && release_steps > 0 => {
                for k in [BOTTOM, TOP] {
                    sim.bodies.set_constraint(k, Constraint::Axis(DVec3::Z));
                }
                sim.refresh();
                st.released_at = Some(sim.steps);
                st.grains_settled_s = Some(sim.time_s);
            }
            (None, Some(r)) if below && sim.steps < r + release_steps => {}
            (None, _) if below && still && verify_steps == 0 => {
                break (true, "energy ratio below threshold".to_string(), er)
            }
            (None, _) if below && verify_steps == 0 => {}
            (None, _) if below => {
                // Free dynamics from here on: the state must hold still without damping.
                st.verifying_until = Some(sim.steps + verify_steps);
                sim.terms.damping = None;
                sim.terms.local_damping = None;
            }
            (Some(_), _) if !below => {
                st.verifying_until = None;
                let local = (options.local_damping > 0.0).then_some(LocalDamping {
                    fraction: options.local_damping,
                });
                sim.terms.damping = damping;
                sim.terms.local_damping = local;
            }
            (Some(end), _) if sim.steps >= end && still => {
                break (
                    true,
                    if options.geometry.is_some() {
                        "energy ratio below threshold (held without quenching), geometry still"
                    } else {
                        "energy ratio below threshold (held without quenching)"
                    }
                    .to_string(),
                    er,
                )
            }
            _ => {}
        }
        if sim.steps >= max_steps {
            break (false, "max time reached (NOT settled)".to_string(), er);
        }
        if checkpoints.due() {
            checkpoints.save(&SettleCheckpoint {
                system: system.clone(),
                params: *params,
                options: options.clone(),
                sim: sim.save_state(),
                progress: st.clone(),
            })?;
        }
    };
    let u = gravity.potential_energy(&sim.bodies);
    let contacts = contact_counts(&sim);
    let b = &sim.bodies;
    // Net axial force on the top boulder (gravity + contacts, +z): what it feels when the pull
    // releases it (≈ −f_g if it does not yet rest on the grains).
    let top_net = b.force[TOP].z;
    Ok(SettledState {
        system: system.clone(),
        params: *params,
        dt_s: sim.dt_s,
        bodies: BodyKinematics::of(b),
        mass: b.mass.clone(),
        shear: shear_entries(&sim),
        snapshots: st.snapshots,
        report: SettleReport {
            settled,
            reason,
            threshold: options.energy_ratio_threshold,
            energy_ratio: er,
            virial_ratio: sim.kinetic_energy() / u.abs(),
            peak_kinetic_energy_j: st.peak_kinetic_energy_j,
            time_s: sim.time_s,
            steps: sim.steps,
            boulders_held_fixed: options.hold_boulders_fixed,
            grains_settled_time_s: st.grains_settled_s,
            boulders_released: st.released_at.is_some(),
            grain_grain_contacts: contacts.0,
            grain_boulder_contacts: contacts.1,
            coordination: (2 * contacts.0 + contacts.1) as f64 / (b.len() - 2) as f64,
            top_boulder_net_force_n: top_net,
            damping_per_s: options.damping_per_s,
            history: st.history,
            geometry: st.geometry,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::{pull, Fidelity, PullProtocol};

    /// A 40-grain dry L1 2–3, the paper's contact parameters, quick settle options to `max_s`.
    fn tiny_dry(max_s: f64) -> (BridgeSystem, ContactParams, SettleOptions) {
        let sys = BridgeSystem::paper(1, 0.02, 0.03, false, 1)
            .unwrap()
            .with_fidelity(Fidelity::Quick {
                grains_per_layer: 40,
            })
            .unwrap();
        let opts = SettleOptions {
            max_time_s: max_s,
            snapshot_times_s: vec![],
            ..SettleOptions::quick()
        };
        // The quick profile's 15 steps per contact: these tests compare runs with each other
        // (resumed, ramped, continued), which any stable step tests as well as the paper's 50.
        let params = ContactParams {
            steps_per_contact: 15.0,
            ..ContactParams::paper_default()
        };
        (sys, params, opts)
    }

    /// The non-cohesive control compiles no cohesion term (`NoCohesion`), and that changes no
    /// bit against the van der Waals term at C_s = 0 it replaced: the archived dry settles stay
    /// valid. The pull of that packing with C_s = 0 dispatches the same way.
    #[test]
    fn the_dry_control_without_a_cohesion_term_is_the_zero_scaled_one_bit_for_bit() {
        let (sys, params, opts) = tiny_dry(150.0);
        let dry = settle(&sys, &params, &opts, &mut |_| {}).unwrap();
        let zero = settle_on_worker(
            params.law(0.0),
            &sys,
            &params,
            &opts,
            None,
            &mut NoCheckpoints,
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(dry, zero);
        let protocol = PullProtocol {
            max_time_s: 60.0,
            ..PullProtocol::quick()
        };
        let a = pull(&dry, 0.0, &protocol, &mut |_| {}).unwrap();
        let b =
            crate::bridge::pull::pull_on_worker(params.law(0.0), &dry, 0.0, &protocol, &mut |_| {})
                .unwrap();
        assert_eq!(
            serde_json::to_string(&a).unwrap(),
            serde_json::to_string(&b).unwrap()
        );
    }
    /// The accuracy study's same-run timing steps a run's own packing in whole gravity refresh
    /// periods (a two-rate run pays its refreshes in proportion) and refuses a bad C_s.
    #[test]
    fn timing_a_run_steps_whole_refresh_periods_of_its_own_packing() {
        let (mut sys, params, opts) = tiny_dry(20.0);
        sys.gravity.refresh_every = 7;
        let dry = settle(&sys, &params, &opts, &mut |_| {}).unwrap();
        let (n, s) = crate::bridge::time_steps(&dry, 1.0, 10).unwrap();
        assert_eq!(n, 14);
        assert!(s > 0.0 && s.is_finite());
        let (n, _) = crate::bridge::time_steps(&dry, 0.0, 21).unwrap();
        assert_eq!(n, 21);
        assert!(crate::bridge::time_steps(&dry, -1.0, 10).is_err());
        assert!(crate::bridge::time_steps(&dry, f64::NAN, 10).is_err());
    }

    struct KeepAll(Vec<SettleCheckpoint>);
    impl Checkpoints<SettleCheckpoint> for KeepAll {
        fn due(&mut self) -> bool {
            true
        }
        fn save(&mut self, c: &SettleCheckpoint) -> Result<()> {
            self.0.push(c.clone());
            Ok(())
        }
    }

    /// The "dry, then cohesion on and relaxed": the packing settled dry relaxes with
    /// cohesion to the same criterion; the result says cohesive at C_s, keeps the dry packing's
    /// grains, is bit-reproducible from a checkpoint, and a cohesive packing is refused.
    #[test]
    fn a_dry_packing_relaxes_with_cohesion_on_and_resumes_to_the_same_bits() {
        let (sys, params, opts) = tiny_dry(300.0);
        let dry = settle(&sys, &params, &opts, &mut |_| {}).unwrap();
        let mut keep = KeepAll(vec![]);
        let wet = relax_with_cohesion(&dry, 1.0, &opts, None, &mut keep, &mut |_| {}).unwrap();
        assert!(wet.system.cohesive && wet.system.cs_settle == 1.0);
        assert_eq!(wet.bodies.radius, dry.bodies.radius);
        assert!(wet.report.time_s > 0.0 && wet.report.time_s <= opts.max_time_s + 1.0);
        assert!(wet.bodies.pos.iter().all(|p| p.is_finite()));
        // Cohesion pulls the resting grains together: the relaxation has kinetic energy.
        assert!(wet.report.peak_kinetic_energy_j > 0.0);
        assert!(keep.0.len() > 2, "{} checkpoints", keep.0.len());
        let cp = keep.0[keep.0.len() / 2].clone();
        let resumed =
            relax_with_cohesion(&dry, 1.0, &opts, Some(cp), &mut NoCheckpoints, &mut |_| {})
                .unwrap();
        assert_eq!(resumed, wet);
        let e = relax_with_cohesion(&wet, 1.0, &opts, None, &mut NoCheckpoints, &mut |_| {})
            .unwrap_err()
            .to_string();
        assert!(e.contains("without cohesion"), "{e}");
    }
    /// The cohesion ramp: a settle with C_s ramped over 300 s never counts as settled
    /// before the ramp ends, resumes from a checkpoint taken mid-ramp to the same bits, and a
    /// settle without the ramp is untouched by the option's existence (its options serialise
    /// without the field).
    #[test]
    fn a_cohesion_ramp_settle_waits_for_full_cohesion_and_resumes_to_the_same_bits() {
        let (mut sys, params, mut opts) = tiny_dry(600.0);
        sys.cohesive = true;
        assert!(!serde_json::to_string(&opts)
            .unwrap()
            .contains("cohesion_ramp_s"));
        opts.cohesion_ramp_s = 300.0;
        let mut keep = KeepAll(vec![]);
        let whole = settle_resumable(&sys, &params, &opts, None, &mut keep, &mut |_| {}).unwrap();
        assert!(whole.report.time_s >= 300.0, "{}", whole.report.time_s);
        let mid = keep
            .0
            .iter()
            .find(|c| c.sim.time_s > 150.0 && c.sim.time_s < 280.0)
            .expect("a checkpoint mid-ramp")
            .clone();
        let resumed = settle_resumable(
            &sys,
            &params,
            &opts,
            Some(mid),
            &mut NoCheckpoints,
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(resumed, whole);
        let plain = settle(
            &sys,
            &params,
            &SettleOptions {
                cohesion_ramp_s: 0.0,
                ..opts.clone()
            },
            &mut |_| {},
        )
        .unwrap();
        assert_ne!(
            plain.bodies.pos, whole.bodies.pos,
            "the ramp changes the settle"
        );
        opts.cohesion_ramp_s = 700.0;
        assert!(
            settle(&sys, &params, &opts, &mut |_| {}).is_err(),
            "a ramp past the guard is refused"
        );
    }

    /// The geometry window: three measurements spanning the window's start, each quantity within
    /// its tolerance; a spread too wide, a gap at the window's start or an unmeasured sample
    /// is not still.
    #[test]
    fn geometry_still_needs_a_covered_window_within_tolerance() {
        let g = GeometryCriterion {
            every_s: 100.0,
            window_fraction: 0.2,
            radius_tol_m: 0.01,
            packing_tol: 0.01,
        };
        let at = |t: f64, r: f64, p: f64| GeometrySample {
            t_s: t,
            radius_m: r,
            centre_packing_fraction: p,
        };
        let steady: Vec<_> = (0..=10).map(|k| at(k as f64 * 100.0, 0.5, 0.45)).collect();
        assert!(g.still(&steady, 1000.0));
        let mut shrinking = steady.clone();
        shrinking[9].radius_m = 0.52;
        assert!(
            !g.still(&shrinking, 1000.0),
            "radius spread 0.02 m > 0.01 m"
        );
        let mut loosening = steady.clone();
        loosening[10].centre_packing_fraction = 0.47;
        assert!(!g.still(&loosening, 1000.0));
        let mut unmeasured = steady.clone();
        unmeasured[10].radius_m = f64::NAN;
        assert!(!g.still(&unmeasured, 1000.0));
        assert!(
            !g.still(&steady[..3], 1000.0),
            "no measurement in the window"
        );
        let late: Vec<_> = [950.0, 975.0, 1000.0].map(|t| at(t, 0.5, 0.45)).to_vec();
        assert!(!g.still(&late, 1000.0), "window's start not covered");
    }

    /// A continued settle goes on from the base's clock and peak, measures the bridge, and ends
    /// only when the geometry is still; a window it cannot cover runs to its guard, unsettled.
    #[test]
    fn a_continued_settle_waits_for_the_geometry() {
        // A loose criterion (E_r < 0.3) so the 40-grain bridge meets it in a test's time.
        let (sys, params, mut opts) = tiny_dry(3000.0);
        opts.energy_ratio_threshold = 0.3;
        let base = settle(&sys, &params, &opts, &mut |_| {}).unwrap();
        assert!(base.report.settled, "{}", base.report.reason);
        let longer = SettleOptions {
            max_time_s: base.report.time_s + 3000.0,
            geometry: Some(GeometryCriterion {
                every_s: 20.0,
                window_fraction: 0.2,
                radius_tol_m: 1.0,
                packing_tol: 1.0,
            }),
            ..opts.clone()
        };
        let go = |o: &SettleOptions| {
            settle_longer(&base, o, None, &mut NoCheckpoints, &mut |_| {}).unwrap()
        };
        let s = go(&longer);
        assert!(s.report.settled, "{}", s.report.reason);
        assert!(s.report.time_s > base.report.time_s);
        assert!(s.report.history.len() > base.report.history.len());
        assert_eq!(
            s.report.history[..base.report.history.len()],
            base.report.history[..]
        );
        assert!(s.report.geometry.len() >= 3);
        assert!(s.report.geometry[0].t_s > base.report.time_s);
        let strict = SettleOptions {
            max_time_s: base.report.time_s + 200.0,
            // A window reaching back before the continuation began is never covered.
            geometry: Some(GeometryCriterion {
                window_fraction: 0.9,
                ..longer.geometry.unwrap()
            }),
            ..longer.clone()
        };
        let t = go(&strict);
        assert!(!t.report.settled, "{}", t.report.reason);
    }
}
