//! The settled state (serialisable, bit-exact) and the engine simulation built from it.

use super::params::ContactParams;
use super::system::{BridgeSystem, BOULDER_GROUP};
use crate::error::Result;
use glam::DVec3;
use rubble_dem::{
    time_step_info, Adhesion, Bodies, BodyKinematics, BodyTerms, CohesionModel, Constraint,
    ContactLaw, GravityTerm, LinearHistory, PeriodicBox, Simulation, VanDerWaals,
};
use serde::{Deserialize, Serialize};

/// The engine simulation of a cohesive bridge run (the friction cap is
/// [`ContactParams::friction_cap`]). A run without cohesion (C_s = 0: the non-cohesive control)
/// is a `Simulation<LinearHistory, NoCohesion>` instead, so its cohesion term is never compiled
/// in, not evaluated as zero (see [`ContactParams::dry_law`]).
pub type BridgeSim = Simulation<LinearHistory, Adhesion<VanDerWaals>>;

/// A bridge simulation with any cohesion slot.
pub type BridgeSimOf<C> = Simulation<LinearHistory, C>;

/// Accumulated tangential displacement of one touching pair (the engine's [`PairShear`]).
pub type ShearEntry = rubble_dem::PairShear;

/// How settling ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SettleReport {
    /// True only if E_r fell below the threshold (never true on the time guard).
    pub settled: bool,
    /// "energy ratio below threshold" or "max time reached (NOT settled)".
    pub reason: String,
    /// The threshold used.
    pub threshold: f64,
    /// Final E_r = KE / KE_peak.
    pub energy_ratio: f64,
    /// Final KE / |U_grav| (the alternative, virial-type ratio, for the report).
    pub virial_ratio: f64,
    /// Peak kinetic energy during settling \[J\].
    pub peak_kinetic_energy_j: f64,
    /// Settling time \[s\].
    pub time_s: f64,
    /// Steps taken.
    pub steps: u64,
    /// Whether the boulders were held `Fixed` while settling (then E_r measures the grains).
    #[serde(default)]
    pub boulders_held_fixed: bool,
    /// When the grains alone met the criterion with the boulders held \[s\] (None: never, or
    /// not held).
    #[serde(default)]
    pub grains_settled_time_s: Option<f64>,
    /// Whether the boulders were released to their axis during settling (`release_s > 0`).
    #[serde(default)]
    pub boulders_released: bool,
    /// Touching grain–grain pairs at the end.
    #[serde(default)]
    pub grain_grain_contacts: u32,
    /// Touching grain–boulder pairs at the end.
    #[serde(default)]
    pub grain_boulder_contacts: u32,
    /// Coordination number C# = (2 N_gg + N_gb)/N_grains at the end (a loose, frozen packing
    /// has C# ≈ 2; a mechanically stable frictional packing ≈ 4–6).
    #[serde(default)]
    pub coordination: f64,
    /// Net +z force (gravity and contacts) on the top boulder at the end \[N\]: what it feels
    /// when the pull releases it (≈ −f_g while it does not rest on the grains, ≈ 0 when it
    /// does).
    #[serde(default)]
    pub top_boulder_net_force_n: f64,
    /// Preparation damping rate used while settling (off during the verify window) \[1/s\];
    /// 0 = none.
    #[serde(default)]
    pub damping_per_s: f64,
    /// (t \[s\], KE \[J\], E_r) at each check.
    pub history: Vec<(f64, f64, f64)>,
    /// The bridge's shape through the settle (with a geometry criterion only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub geometry: Vec<super::geometry::GeometrySample>,
}

/// Positions of every body at one settling time (Fig. 3; radii are [`SettledState::radius`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SettleSnapshot {
    /// The time asked for (`SettleOptions::snapshot_times_s`) \[s\].
    pub requested_t_s: f64,
    /// The simulated time of the step taken (within half a step of the request) \[s\].
    pub t_s: f64,
    /// Positions \[m\] (body order: bottom boulder, top boulder, grains).
    pub pos: Vec<DVec3>,
}

/// Everything a pull needs, serialisable; f64 values survive JSON bit for bit (serde_json with
/// `float_roundtrip`, tested).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SettledState {
    /// The system that was settled.
    pub system: BridgeSystem,
    /// Contact parameters used.
    pub params: ContactParams,
    /// Time step \[s\] (reused by the pull).
    pub dt_s: f64,
    /// The bodies (order: bottom boulder, top boulder, grains).
    #[serde(flatten)]
    pub bodies: BodyKinematics,
    /// Masses \[kg\].
    pub mass: Vec<f64>,
    /// Shear histories of the touching pairs (pair order), so a pull continues the contacts
    /// exactly instead of re-growing them.
    pub shear: Vec<ShearEntry>,
    /// Position snapshots during settling (for Fig. 3), in time order.
    #[serde(default)]
    pub snapshots: Vec<SettleSnapshot>,
    /// How settling ended.
    pub report: SettleReport,
}

impl SettledState {
    /// Serialise to JSON.
    pub fn to_json(&self) -> Result<String> {
        Ok(serde_json::to_string(self)?)
    }

    /// Parse from JSON.
    pub fn from_json(s: &str) -> Result<Self> {
        Ok(serde_json::from_str(s)?)
    }

    /// Number of grains.
    pub fn n_grains(&self) -> usize {
        self.bodies.pos.len() - 2
    }

    /// Mean radius of the actual grains \[m\].
    pub fn mean_grain_radius_m(&self) -> f64 {
        let r = &self.bodies.radius[2..];
        r.iter().sum::<f64>() / r.len() as f64
    }
}

/// The engine's bodies from stored ones (the two boulders axis-constrained and not spinning).
pub(crate) fn bodies_from_stored(stored: &BodyKinematics, mass: &[f64]) -> Result<Bodies> {
    stored.validate()?;
    if mass.len() != stored.len() {
        return Err(crate::error::invalid(
            "settled state: mass",
            format!("{} entries", mass.len()),
            &format!("{}, one per body", stored.len()),
        ));
    }
    let mut b = Bodies::new();
    for k in 0..stored.len() {
        let boulder = k < 2;
        let c = if boulder {
            Constraint::Axis(DVec3::Z)
        } else {
            Constraint::Free
        };
        let g = if boulder { BOULDER_GROUP } else { 0 };
        let i = b.push_with_mass(
            stored.pos[k],
            stored.vel[k],
            stored.radius[k],
            mass[k],
            g,
            0,
            c,
        );
        if !boulder {
            b.omega[i] = stored.omega[k];
        }
    }
    Ok(b)
}

/// Build the engine simulation: exact (or configured) self-gravity among all bodies, contacts
/// periodic in the paper's box, cohesion A_h × `cs` (0: none). `dt_s = None`: t_c/steps_per_contact.
/// The caller chooses `cs`: a packing settled dry may be pulled cohesive (the preparation check).
pub(crate) fn build_sim<C: CohesionModel>(
    bodies: Bodies,
    system: &BridgeSystem,
    params: &ContactParams,
    law: ContactLaw<LinearHistory, C>,
    dt_s: Option<f64>,
) -> Result<BridgeSimOf<C>> {
    params.validate()?;
    let mut gravity = GravityTerm::all_pairs(&bodies, rubble_gravity::G_SI, system.gravity.mode);
    gravity.refresh_every = system.gravity.refresh_every;
    if system.gravity.boulders_every_step {
        gravity.exact_groups = vec![BOULDER_GROUP];
    }
    if system.gravity.no_grain_grain {
        // Grains are group 0 (`bodies_from_stored`).
        gravity.interactions.retain(|&pair| pair != (0, 0));
    }
    gravity.validate()?;
    let terms = BodyTerms {
        gravity: Some(gravity),
        ..Default::default()
    };
    let pbc = PeriodicBox {
        lo: DVec3::ZERO,
        hi: DVec3::from_array(system.box_m),
        periodic: [true; 3],
    };
    let dt = dt_s.unwrap_or_else(|| {
        time_step_info(&bodies, &law, params.steps_per_contact).dt_recommended_s
    });
    let mut r: Vec<f64> = bodies.radius[2..].to_vec();
    r.sort_by(|a, b| a.total_cmp(b));
    let skin = params.skin_over_radius * r[r.len() / 2];
    Ok(Simulation::builder(bodies, law)
        .terms(terms)
        .periodic(pbc)
        .dt_s(dt)
        .skin_m(skin)
        .build()?)
}

/// Shear histories of touching pairs, in pair order.
pub(crate) fn shear_entries<C: CohesionModel>(sim: &BridgeSimOf<C>) -> Vec<ShearEntry> {
    sim.pair_shears()
}

/// Rebuild the simulation of a settled state with contact law `law` and restore its shear
/// histories.
pub(crate) fn sim_from_state<C: CohesionModel>(
    s: &SettledState,
    law: ContactLaw<LinearHistory, C>,
) -> Result<BridgeSimOf<C>> {
    let bodies = bodies_from_stored(&s.bodies, &s.mass)?;
    let mut sim = build_sim(bodies, &s.system, &s.params, law, Some(s.dt_s))?;
    sim.restore_shears(&s.shear, &[]);
    // Recompute the initial forces with the restored histories.
    sim.refresh();
    Ok(sim)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::{ContactParams, Fidelity};

    /// The accuracy study's "grain–grain gravity off": grains still feel the boulders and the
    /// boulders the grains and each other; only the (grain, grain) interaction is gone.
    #[test]
    fn no_grain_grain_removes_only_the_grains_pull_on_one_another() {
        let mut system = BridgeSystem::paper(1, 0.05, 0.05, true, 1)
            .unwrap()
            .with_fidelity(Fidelity::Quick {
                grains_per_layer: 20,
            })
            .unwrap();
        let p = ContactParams::paper_default();
        let interactions = |system: &BridgeSystem| {
            let bodies = system.build_bodies().unwrap();
            let law = p.law(1.0);
            let sim = build_sim(bodies, system, &p, law, None).unwrap();
            sim.terms.gravity.unwrap().interactions
        };
        let all = interactions(&system);
        assert!(all.contains(&(0, 0)));
        system.gravity.no_grain_grain = true;
        let some = interactions(&system);
        let mut expected = all.clone();
        expected.retain(|&g| g != (0, 0));
        assert_eq!(some, expected);
        assert!(some.contains(&(0, BOULDER_GROUP)) && some.contains(&(BOULDER_GROUP, 0)));
    }
}
