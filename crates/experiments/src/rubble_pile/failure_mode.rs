//! How a spun-up body failed, read off its bond-network records rather than off a piece count.
//!
//! The failure window is the hold in which a failure criterion first held and the
//! `post_failure_steps` holds after it. Over that window:
//!
//! - **tensile fracture**: most of the bonds that broke were pulled apart in tension, and the
//!   body cracked: its weakest plane lost at least half of the bond density it had intact (the
//!   first hold), or it split into a second piece of at least the fission mass fraction;
//! - **surface shedding**: otherwise, if mass left the largest piece and most broken bonds lay
//!   within one mean boulder diameter of the surface (the outermost layer of boulders);
//! - **internal deformation** (shear): otherwise: bonds broke by sliding, or through the body,
//!   without a crack; the body flowed into a new shape.
//!
//! Every threshold is a stated rule ([`ModeRules`]), each one a physical "most", "half" or "one
//! layer", and every number the verdict rests on is kept ([`ModeEvidence`]) for the report.

use super::{NetworkHold, SpinRecord};
use crate::error::invalid;
use crate::Result;
use serde::{Deserialize, Serialize};

/// The physical failure modes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhysicalMode {
    SurfaceShedding,
    InternalDeformation,
    TensileFracture,
}

impl PhysicalMode {
    pub const ALL: [PhysicalMode; 3] = [
        PhysicalMode::SurfaceShedding,
        PhysicalMode::InternalDeformation,
        PhysicalMode::TensileFracture,
    ];

    pub fn words(self) -> &'static str {
        match self {
            PhysicalMode::SurfaceShedding => "surface shedding",
            PhysicalMode::InternalDeformation => "internal deformation",
            PhysicalMode::TensileFracture => "tensile fracture",
        }
    }
}

/// The classification's rules (see the module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeRules {
    /// Tensile: at least this share of the window's broken bonds broke in tension.
    pub tension_share: f64,
    /// A crack: the weakest plane's relative bond density fell to this fraction of its value in
    /// the intact body, or below.
    pub crack_density_fraction: f64,
    /// Surface bonds: a broken bond whose midpoint lies within this many mean boulder diameters
    /// of the best-fit ellipsoid's surface.
    pub surface_depth_over_diameter: f64,
    /// Surface shedding: at least this share of the broken bonds are surface bonds.
    pub surface_share: f64,
    /// Shed: at least this mass fraction left the largest piece by the window's end.
    pub shed_mass_fraction: f64,
    /// Split: a second piece of at least this mass fraction.
    pub split_mass_fraction: f64,
}

impl ModeRules {
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("tension_share", self.tension_share),
            ("crack_density_fraction", self.crack_density_fraction),
            ("surface_share", self.surface_share),
            ("shed_mass_fraction", self.shed_mass_fraction),
            ("split_mass_fraction", self.split_mass_fraction),
        ] {
            if !(v > 0.0 && v < 1.0) {
                return Err(invalid(name, v, "in (0, 1)"));
            }
        }
        let d = self.surface_depth_over_diameter;
        if !(d > 0.0 && d <= 10.0) {
            return Err(invalid("surface_depth_over_diameter", d, "in (0, 10]"));
        }
        Ok(())
    }
}

/// What the classification read off the failure window.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeEvidence {
    pub mode: PhysicalMode,
    /// The window's first and last hold (kick indices).
    pub window: [u32; 2],
    /// Bonds that broke in the window, and the shares of them that broke in tension, lay within
    /// the surface layer, and lay within 30° of the equator.
    pub broken: u32,
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub tension_share: f64,
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub surface_share: f64,
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub equatorial_share: f64,
    /// Median depth of the broken bonds under the surface, in mean boulder diameters.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub median_depth_over_diameter: f64,
    /// The weakest plane's relative bond density intact (first hold) and its least in the window.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub weakest_plane_intact: f64,
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub weakest_plane_least: f64,
    pub cracked: bool,
    /// Mass that left the largest piece, and the second piece, by the window's end.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub shed_mass_fraction: f64,
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub second_piece_fraction: f64,
    /// Largest fraction of the volume whose mean stress was tensile, over the window.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub tensile_volume_fraction: f64,
}

fn median(mut xs: Vec<f64>) -> f64 {
    if xs.is_empty() {
        return f64::NAN;
    }
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    }
}

/// The failure mode of `record` by `rules`; `None` when the body did not fail (or its network
/// was not recorded).
pub fn classify(record: &SpinRecord, rules: &ModeRules) -> Option<ModeEvidence> {
    let failure = record.failure.as_ref()?;
    let intact = record.network.first()?.weakest_plane.relative_bond_density;
    let last = failure.step + record.options.post_failure_steps;
    let window: Vec<&NetworkHold> = record
        .network
        .iter()
        .filter(|h| h.step >= failure.step && h.step <= last)
        .collect();
    let end = record
        .holds
        .iter()
        .filter(|h| h.step >= failure.step && h.step <= last)
        .next_back()?;
    let n = record.radius.len().max(1) as f64;
    let diameter_m = 2.0 * record.radius.iter().sum::<f64>() / n;
    let broken: Vec<_> = window.iter().flat_map(|h| h.broken.iter()).collect();
    let count = broken.len() as f64;
    let share = |f: &dyn Fn(&super::BrokenBond) -> bool| {
        if broken.is_empty() {
            0.0
        } else {
            broken.iter().filter(|b| f(b)).count() as f64 / count
        }
    };
    let tension_share = share(&|b| b.in_tension);
    let surface_share = share(&|b| b.depth_m < rules.surface_depth_over_diameter * diameter_m);
    let equatorial_share = share(&|b| b.latitude_deg.abs() < 30.0);
    let least = window
        .iter()
        .map(|h| h.weakest_plane.relative_bond_density)
        .fold(f64::INFINITY, f64::min);
    let cracked = least <= rules.crack_density_fraction * intact;
    let shed = 1.0 - end.largest_fraction;
    let split = end.second_fraction >= rules.split_mass_fraction;
    let mode = if tension_share >= rules.tension_share && (cracked || split) {
        PhysicalMode::TensileFracture
    } else if shed >= rules.shed_mass_fraction && surface_share >= rules.surface_share {
        PhysicalMode::SurfaceShedding
    } else {
        PhysicalMode::InternalDeformation
    };
    Some(ModeEvidence {
        mode,
        window: [failure.step, window.last().map_or(failure.step, |h| h.step)],
        broken: broken.len() as u32,
        tension_share,
        surface_share,
        equatorial_share,
        median_depth_over_diameter: median(broken.iter().map(|b| b.depth_m / diameter_m).collect()),
        weakest_plane_intact: intact,
        weakest_plane_least: least,
        cracked,
        shed_mass_fraction: shed,
        second_piece_fraction: end.second_fraction,
        tensile_volume_fraction: window
            .iter()
            .map(|h| h.tensile_volume_fraction)
            .fold(0.0, f64::max),
    })
}
