//! Self-gravity body-force term on top of `rubble-gravity`: a groups × groups interaction
//! matrix chosen by the scene (e.g. boulder–boulder, boulder–grain, grain–grain), direct or
//! Barnes–Hut, refreshed every k steps.

use crate::bodies::Bodies;
use crate::error::{invalid, Result};
use glam::DVec3;
pub use rubble_gravity::GravityMode;
use rubble_gravity::{compute_accelerations, Sources, Targets};

/// Self-gravity configuration.
#[derive(Debug, Clone, PartialEq)]
pub struct GravityTerm {
    /// Gravitational constant \[m³ kg⁻¹ s⁻²\].
    pub g: f64,
    /// Plummer softening \[m\] (0 = point masses, as in the paper).
    pub softening_m: f64,
    /// Direct or tree.
    pub mode: GravityMode,
    /// Recompute every k steps, reuse in between.
    pub refresh_every: u32,
    /// (target group, source group): bodies of the target group feel the source group.
    /// Kept sorted and unique so the summation order is fixed.
    pub interactions: Vec<(u32, u32)>,
}

impl GravityTerm {
    /// All groups attract all groups.
    pub fn all_pairs(bodies: &Bodies, g: f64, mode: GravityMode) -> Self {
        let mut groups: Vec<u32> = bodies.group.clone();
        groups.sort_unstable();
        groups.dedup();
        let mut interactions = Vec::new();
        for &a in &groups {
            for &b in &groups {
                interactions.push((a, b));
            }
        }
        Self {
            g,
            softening_m: 0.0,
            mode,
            refresh_every: 1,
            interactions,
        }
    }

    /// Check ranges.
    pub fn validate(&self) -> Result<()> {
        if !(self.g.is_finite() && self.g >= 0.0) {
            return Err(invalid(
                "gravity.g",
                self.g,
                "finite and >= 0 (m^3 kg^-1 s^-2)",
            ));
        }
        if !(self.softening_m.is_finite() && self.softening_m >= 0.0) {
            return Err(invalid(
                "gravity.softening_m",
                self.softening_m,
                "finite and >= 0 (m)",
            ));
        }
        if self.refresh_every == 0 {
            return Err(invalid("gravity.refresh_every", 0, "integer >= 1 (steps)"));
        }
        let cfg = rubble_gravity::GravityConfig {
            g: self.g,
            softening_m: self.softening_m,
            mode: self.mode,
            refresh_every: self.refresh_every,
        };
        cfg.validate()
            .map_err(|e| invalid("gravity", e, "see rubble-gravity limits"))
    }

    /// Accelerations of all bodies \[m/s²\] into `out` (zero for bodies of groups that feel nothing).
    pub fn accelerations(&self, bodies: &Bodies, out: &mut [DVec3]) {
        out.iter_mut().for_each(|a| *a = DVec3::ZERO);
        let mut inter = self.interactions.clone();
        inter.sort_unstable();
        inter.dedup();
        let members = |g: u32| -> Vec<usize> {
            (0..bodies.len())
                .filter(|&i| bodies.group[i] == g)
                .collect()
        };
        let mut k = 0;
        while k < inter.len() {
            let tg = inter[k].0;
            let tidx = members(tg);
            let tpos: Vec<DVec3> = tidx.iter().map(|&i| bodies.pos[i]).collect();
            let mut acc = vec![DVec3::ZERO; tidx.len()];
            let mut tmp = vec![DVec3::ZERO; tidx.len()];
            while k < inter.len() && inter[k].0 == tg {
                let sidx = members(inter[k].1);
                let spos: Vec<DVec3> = sidx.iter().map(|&i| bodies.pos[i]).collect();
                let smass: Vec<f64> = sidx.iter().map(|&i| bodies.mass[i]).collect();
                // Non-finite positions are reported by the engine's own check; skip here.
                if let (Ok(t), Ok(s)) = (Targets::new(&tpos), Sources::new(&spos, &smass)) {
                    if compute_accelerations(self.mode, t, s, self.g, self.softening_m, &mut tmp)
                        .is_ok()
                    {
                        for (a, d) in acc.iter_mut().zip(&tmp) {
                            *a += *d;
                        }
                    }
                }
                k += 1;
            }
            for (n, &i) in tidx.iter().enumerate() {
                out[i] += acc[n];
            }
        }
    }

    /// Gravitational potential energy of the whole body set (all pairs, direct) \[J\].
    pub fn potential_energy(&self, bodies: &Bodies) -> f64 {
        Sources::new(&bodies.pos, &bodies.mass)
            .ok()
            .and_then(|s| rubble_gravity::direct_potential(s, self.g, self.softening_m).ok())
            .unwrap_or(f64::NAN)
    }
}
