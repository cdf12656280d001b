//! The report's table of scenes and the force terms each declares.

use super::format::{json_num, json_text, sig};
use crate::bridges::config::LargeGravity;
use crate::config::Config;
use anyhow::Result;
use rubble_dem::contact::FrictionCap;
use rubble_dem::GravityMode;
use rubble_experiments::bridge::GravitySettings;
use rubble_experiments::rubble_pile::PileGravity;
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// What the scenes-and-terms table reads from the profile.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TermsParams {
    pub bridges: BridgeTerms,
    pub rubble_pile: PileTerms,
    pub pond: PondTerms,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BridgeTerms {
    pub enabled: bool,
    pub gravity: GravitySettings,
    pub gravity_large: Option<LargeGravity>,
    pub friction_cap: FrictionCap,
    pub settle_damping_per_s: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PileTerms {
    pub enabled: bool,
    pub gravity: PileGravity,
    pub friction_cap: FrictionCap,
    pub form_damping_per_s: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PondTerms {
    pub enabled: bool,
    pub g_m_s2: f64,
    pub friction_cap: FrictionCap,
    pub damping_per_s: f64,
}

pub(crate) fn terms_params(config: &Config) -> TermsParams {
    let b = &config.profile.bridges;
    let rp = &config.profile.rubble_pile;
    let pond = &config.profile.pond;
    TermsParams {
        bridges: BridgeTerms {
            enabled: b.enabled,
            gravity: b.gravity,
            gravity_large: b.gravity_large,
            friction_cap: b.contact.friction_cap,
            settle_damping_per_s: b.settle.damping_per_s,
        },
        rubble_pile: PileTerms {
            enabled: rp.enabled,
            gravity: rp.gravity,
            friction_cap: rp.contact.friction_cap,
            form_damping_per_s: rp.form.damping_per_s,
        },
        pond: PondTerms {
            enabled: pond.enabled,
            g_m_s2: pond.spec.g_m_s2,
            friction_cap: pond.contact.friction_cap,
            damping_per_s: pond.prepare.damping_per_s,
        },
    }
}

/// A gravity setting in words.
fn gravity_text(mode: GravityMode, refresh_every: u32, boulders_every_step: bool) -> String {
    let mode = match mode {
        GravityMode::Direct => "direct".to_string(),
        GravityMode::Tree { theta, leaf_size } => {
            format!("Barnes–Hut, θ = {}, leaves of {leaf_size}", json_num(theta))
        }
    };
    let mut s = if refresh_every == 1 {
        format!("self-gravity ({mode}, every step)")
    } else {
        format!("self-gravity ({mode}, refreshed every {refresh_every} steps)")
    };
    if boulders_every_step {
        s.push_str("; boulder pairs summed every step");
    }
    s
}

/// Each simulation stage's scene and the terms it declares (the engine evaluates nothing else:
/// an absent body term is `None`, an absent cohesion slot is `NoCohesion`).
pub(crate) fn terms_section(md: &mut String, t: &TermsParams) -> Result<()> {
    let damping = |c: f64| {
        if c > 0.0 {
            format!(
                "; preparation only: viscous damping {} /s, off while verifying",
                sig(c)
            )
        } else {
            String::new()
        }
    };
    let cap = |c: &FrictionCap| json_text(c).trim_matches('"').to_string();
    writeln!(md, "\n## Scenes and the terms they declare\n")?;
    writeln!(md, "Every contact has the linear spring–dashpot normal law and the tangential spring with a Coulomb cap (LAMMPS `gran/hooke/history`); the rest is listed per scene. A term not listed is not evaluated (tests in `crates/dem/tests/declared_terms.rs` count evaluations).\n")?;
    writeln!(
        md,
        "| stages | scene | cohesion slot | body terms and boundaries |\n|---|---|---|---|"
    )?;
    let b = &t.bridges;
    if b.enabled {
        let large = match &b.gravity_large {
            None => String::new(),
            Some(l) => format!(
                "; systems of ≥ {} grains: {}",
                l.min_grains,
                gravity_text(l.mode, l.refresh_every, l.boulders_every_step)
            ),
        };
        let g = &b.gravity;
        writeln!(md, "| `settle.*`, `pull.*` (C_s > 0) | two 1 m boulders (axis-constrained) and cm grains in a periodic box | van der Waals (Eq. 1, × C_s), friction cap `{}` | {}{large}; periodic contact boundaries{} |",
            cap(&b.friction_cap), gravity_text(g.mode, g.refresh_every, g.boulders_every_step), damping(b.settle_damping_per_s))?;
        writeln!(md, "| `settle.*.dry.*`, `pull.*.dry.*` (C_s = 0) | the same | none (`NoCohesion`) | the same |")?;
    }
    let r = &t.rubble_pile;
    if r.enabled {
        writeln!(md, "| `aggregate.*`, `spinup.B0.*` | 8–9 m boulders, no walls, no box | none (`NoCohesion`) | {}{}; spin-ups: impulsive spin kicks about the centre of mass |",
            gravity_text(r.gravity.mode, r.gravity.refresh_every, false), damping(r.form_damping_per_s))?;
        writeln!(md, "| `spinup.B<b>.*` (B > 0) | the same | constant F_c = B W while in contact, friction cap `{}` | the same |",
            cap(&r.friction_cap))?;
    }
    let p = &t.pond;
    if p.enabled {
        writeln!(md, "| `pond_settle.*`, `pond_pull.*` | a 1 m boulder (axis-constrained) half-immersed in cm grains | van der Waals (Eq. 1, C_s of the profile), friction cap `{}`; the bowl wall is not cohesive | uniform field {} m/s², hemispherical bowl (and a cylinder above it while the fill settles), external loads on the boulder; no self-gravity, no box{} |",
            cap(&p.friction_cap), sig(p.g_m_s2), damping(p.damping_per_s))?;
    }
    Ok(())
}
