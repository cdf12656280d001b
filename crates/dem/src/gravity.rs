//! Self-gravity body-force term on top of `rubble-gravity`: a groups × groups interaction
//! matrix chosen by the scene (e.g. boulder–boulder, boulder–grain, grain–grain), direct or
//! Barnes–Hut, refreshed every k steps. Interactions with the few bodies of an `exact_groups`
//! group (a bridge's two boulders) are direct sums every step: they cost O(N) and carry most of
//! the field, so only the O(N²) rest is refreshed.

use crate::bodies::Bodies;
use crate::error::{invalid, Result};
use glam::DVec3;
pub use rubble_gravity::GravityMode;
use rubble_gravity::{compute_accelerations_on, Sources, Targets};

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
    /// Groups whose interactions (as target or as source) are direct sums at every step, whatever
    /// `mode` and `refresh_every` say; `mode` and `refresh_every` apply to the other interactions.
    /// Meant for groups of a few bodies: each costs O(N) per step. Empty: no exception.
    pub exact_groups: Vec<u32>,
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
            exact_groups: Vec::new(),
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
        // The mode and refresh interval are checked where they are defined, in rubble-gravity.
        let cfg = rubble_gravity::GravityConfig {
            g: self.g,
            softening_m: self.softening_m,
            mode: self.mode,
            refresh_every: self.refresh_every,
        };
        cfg.validate()
            .map_err(|e| invalid("gravity", e, "see rubble-gravity limits"))
    }

    /// Accelerations of all bodies \[m/s²\] into `out` (zero for bodies of groups that feel
    /// nothing): the refreshed part plus the exact part, summed in that order (as a step does).
    pub fn accelerations(&self, bodies: &Bodies, out: &mut [DVec3]) {
        self.refreshed_accelerations(bodies, out);
        if !self.exact_groups.is_empty() {
            let mut exact = vec![DVec3::ZERO; out.len()];
            self.exact_accelerations(bodies, crate::kernels::Kernels::Auto, &mut exact);
            for (a, e) in out.iter_mut().zip(&exact) {
                *a += *e;
            }
        }
    }

    /// Whether the interaction (target group, source group) is summed directly every step.
    fn is_exact(&self, target: u32, source: u32) -> bool {
        self.exact_groups.contains(&target) || self.exact_groups.contains(&source)
    }

    /// The interactions `mode` and `refresh_every` apply to (none of an `exact_groups` group).
    /// Target group by target group in sorted order, into `out` (overwritten).
    pub fn refreshed_accelerations(&self, bodies: &Bodies, out: &mut [DVec3]) {
        out.iter_mut().for_each(|a| *a = DVec3::ZERO);
        let mut inter: Vec<(u32, u32)> = self
            .interactions
            .iter()
            .copied()
            .filter(|&(t, s)| !self.is_exact(t, s))
            .collect();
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
                    let runner = &crate::pool::StepThreads;
                    let (g, eps) = (self.g, self.softening_m);
                    if compute_accelerations_on(runner, self.mode, t, s, g, eps, &mut tmp).is_ok() {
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

    /// The interactions of the `exact_groups` groups, direct (zero when there are none). Not
    /// the N² kernels: with a few exact bodies it is O(N) per step, and their packing and
    /// allocation cost more than the sums (measured: half a step). Each exact–other pair is
    /// evaluated once for both bodies, eight other bodies at a time where they share a group
    /// (the lanes vectorise); every sum runs in body order, so the AVX2 and portable builds
    /// give the same bits.
    pub fn exact_accelerations(
        &self,
        bodies: &Bodies,
        kernels: crate::kernels::Kernels,
        out: &mut [DVec3],
    ) {
        #[cfg(target_arch = "x86_64")]
        if let Some(proof) = kernels.avx2_proof() {
            return exact_accelerations_avx2(proof, self, bodies, out);
        }
        exact_accelerations_impl(self, bodies, out)
    }

    /// Gravitational potential energy of the whole body set (all pairs, direct) \[J\].
    pub fn potential_energy(&self, bodies: &Bodies) -> f64 {
        Sources::new(&bodies.pos, &bodies.mass)
            .ok()
            .and_then(|s| rubble_gravity::direct_potential(s, self.g, self.softening_m).ok())
            .unwrap_or(f64::NAN)
    }
}

/// [`exact_accelerations_impl`] compiled for AVX2; the proof says the CPU has it.
#[cfg(target_arch = "x86_64")]
fn exact_accelerations_avx2(
    _proof: crate::kernels::Avx2,
    term: &GravityTerm,
    bodies: &Bodies,
    out: &mut [DVec3],
) {
    #[target_feature(enable = "avx2")]
    unsafe fn avx2(term: &GravityTerm, bodies: &Bodies, out: &mut [DVec3]) {
        exact_accelerations_impl(term, bodies, out)
    }
    // SAFETY: an `Avx2` proof exists only where the CPU has AVX2.
    unsafe { avx2(term, bodies, out) }
}

/// Other bodies per vector batch of [`GravityTerm::exact_accelerations`].
const LANES: usize = 8;

/// (x_j − x_i) / (|x_j − x_i|² + ε²)^{3/2} for one source and `L` targets, component arrays in
/// and out; zero at zero separation. One formula for the batches and the single bodies (L = 1).
#[inline(always)]
fn pull_lanes<const L: usize>(
    src: DVec3,
    x: &[f64; L],
    y: &[f64; L],
    z: &[f64; L],
    eps2: f64,
) -> [[f64; L]; 3] {
    let mut u = [[0.0; L]; 3];
    for l in 0..L {
        let (dx, dy, dz) = (src.x - x[l], src.y - y[l], src.z - z[l]);
        let r2 = dx * dx + dy * dy + dz * dz + eps2;
        let inv = if r2 > 0.0 {
            1.0 / (r2 * r2.sqrt())
        } else {
            0.0
        };
        u[0][l] = dx * inv;
        u[1][l] = dy * inv;
        u[2][l] = dz * inv;
    }
    u
}

#[inline(always)]
fn exact_accelerations_impl(term: &GravityTerm, bodies: &Bodies, out: &mut [DVec3]) {
    out.iter_mut().for_each(|a| *a = DVec3::ZERO);
    let is_exact = |g: u32| term.exact_groups.contains(&g);
    let feels = |t: u32, s: u32| term.interactions.contains(&(t, s));
    let (pos, mass, group) = (&bodies.pos, &bodies.mass, &bodies.group);
    let n = pos.len();
    let few: Vec<usize> = (0..n).filter(|&i| is_exact(group[i])).collect();
    if few.is_empty() {
        return;
    }
    let eps2 = term.softening_m * term.softening_m;
    let single = |i: usize, j: usize| -> DVec3 {
        let p = pos[i];
        let u = pull_lanes::<1>(pos[j], &[p.x], &[p.y], &[p.z], eps2);
        DVec3::new(u[0][0], u[1][0], u[2][0])
    };
    let mut few_sum: Vec<DVec3> = few
        .iter()
        .map(|&i| {
            few.iter()
                .filter(|&&j| j != i && feels(group[i], group[j]))
                .fold(DVec3::ZERO, |a, &j| a + single(i, j) * mass[j])
        })
        .collect();
    // Per exact body: (the other body feels it, it feels the other body), for `flags_group`.
    let mut flags_group = None;
    let mut flags = vec![(false, false); few.len()];
    let mut set_flags = |gi: u32, flags: &mut Vec<(bool, bool)>| {
        if flags_group != Some(gi) {
            flags_group = Some(gi);
            for (f, &j) in flags.iter_mut().zip(&few) {
                *f = (feels(gi, group[j]), feels(group[j], gi));
            }
        }
    };
    let mut i = 0;
    while i < n {
        let gi = group[i];
        if is_exact(gi) {
            i += 1;
            continue;
        }
        set_flags(gi, &mut flags);
        let batch = i + LANES <= n && group[i..i + LANES].iter().all(|&g| g == gi);
        let width = if batch { LANES } else { 1 };
        let (mut x, mut y, mut z) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
        for l in 0..width {
            (x[l], y[l], z[l]) = (pos[i + l].x, pos[i + l].y, pos[i + l].z);
        }
        let mut a = [DVec3::ZERO; LANES];
        for (k, &j) in few.iter().enumerate() {
            let (other_feels, exact_feels) = flags[k];
            if !(other_feels || exact_feels) {
                continue;
            }
            let u = if batch {
                pull_lanes::<LANES>(pos[j], &x, &y, &z, eps2)
            } else {
                let u1 = pull_lanes::<1>(pos[j], &[x[0]], &[y[0]], &[z[0]], eps2);
                let mut u = [[0.0; LANES]; 3];
                (u[0][0], u[1][0], u[2][0]) = (u1[0][0], u1[1][0], u1[2][0]);
                u
            };
            for l in 0..width {
                let ul = DVec3::new(u[0][l], u[1][l], u[2][l]);
                if other_feels {
                    a[l] += ul * mass[j];
                }
                if exact_feels {
                    few_sum[k] -= ul * mass[i + l];
                }
            }
        }
        for l in 0..width {
            out[i + l] = a[l] * term.g;
        }
        i += width;
    }
    for (&j, a) in few.iter().zip(&few_sum) {
        out[j] = *a * term.g;
    }
}
