//! Pure analysis functions of the bridge experiments (no simulation; unit-tested on synthetic
//! data with known answers).

use crate::error::{analysis, invalid, Result};
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Onset threshold: max(`k` × RMS deviation of `hold` from its mean, `floor_m`). `hold` is the
/// separation change recorded before any pull (pure noise); `k` = 10 keeps a Gaussian false
/// positive below 1e-20 per sample, and the floor keeps a perfectly quiet run from calling
/// rounding-level motion a strain.
pub fn onset_threshold_m(hold: &[f64], k: f64, floor_m: f64) -> f64 {
    if hold.is_empty() {
        return floor_m;
    }
    let n = hold.len() as f64;
    let mean = hold.iter().sum::<f64>() / n;
    let rms = (hold.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt();
    (k * rms).max(floor_m)
}

/// Largest separation change a chain of touching grains across the gap can take elastically
/// before any of its contacts opens: `layers + 1` contacts in series (boulder, grains, boulder),
/// each stretched from rest by at most its cohesive overlap C_s A_h r_eff / k_n with
/// r_eff ≤ r_max (a grain on a boulder). Strain below this is contact elasticity, not the
/// breaking of contacts the paper's onset refers to; it is the onset floor of cohesive runs.
pub fn elastic_stretch_limit_m(
    layers: u32,
    hamaker_effective_n_m: f64,
    r_max_m: f64,
    kn_n_m: f64,
) -> f64 {
    (layers as f64 + 1.0) * hamaker_effective_n_m * r_max_m / kn_n_m
}

/// Where the boulders start to separate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Onset {
    /// Sample index.
    pub index: usize,
    /// Time \[s\].
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub t_s: f64,
    /// Δf there \[N\].
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub delta_f_n: f64,
    /// Threshold used \[m\].
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub threshold_m: f64,
}

/// First sample after `hold_s` whose separation change exceeds [`onset_threshold_m`] of the
/// samples at t ≤ `hold_s`.
pub fn strain_onset(
    t_s: &[f64],
    sep_m: &[f64],
    delta_f_n: &[f64],
    hold_s: f64,
    k: f64,
    floor_m: f64,
) -> Result<Onset> {
    same_len("strain_onset", &[t_s.len(), sep_m.len(), delta_f_n.len()])?;
    let hold: Vec<f64> = t_s
        .iter()
        .zip(sep_m)
        .filter(|(t, _)| **t <= hold_s)
        .map(|(_, x)| *x)
        .collect();
    let thr = onset_threshold_m(&hold, k, floor_m);
    (0..t_s.len())
        .find(|&i| t_s[i] > hold_s && sep_m[i] > thr)
        .map(|i| Onset {
            index: i,
            t_s: t_s[i],
            delta_f_n: delta_f_n[i],
            threshold_m: thr,
        })
        .ok_or_else(|| {
            analysis(
                "strain_onset",
                format!("separation never exceeds {thr:e} m"),
            )
        })
}

fn same_len(what: &'static str, n: &[usize]) -> Result<()> {
    if n.windows(2).any(|w| w[0] != w[1]) {
        return Err(analysis(what, format!("series lengths differ: {n:?}")));
    }
    Ok(())
}

/// Indices of the last sample of each load step (the quasi-static points of a stepped pull):
/// the last sample with t ≤ `hold_s`, then the last one before each `hold_s + n interval_s`.
pub fn load_step_ends(t_s: &[f64], hold_s: f64, interval_s: f64) -> Vec<usize> {
    let mut out = Vec::new();
    for i in 0..t_s.len() {
        let step = |t: f64| {
            if t <= hold_s + 1e-9 {
                -1i64
            } else {
                ((t - hold_s - 1e-9) / interval_s).floor() as i64
            }
        };
        let last = i + 1 == t_s.len();
        if last || step(t_s[i + 1]) != step(t_s[i]) {
            out.push(i);
        }
    }
    out
}

/// Mean of `value` over each load step (index = load step, step −1 = hold omitted) and the
/// largest of these means: the "maximum force" of a staircase load, free of contact ringing.
pub fn max_load_step_mean(
    t_s: &[f64],
    value: &[f64],
    hold_s: f64,
    interval_s: f64,
) -> Result<(usize, f64)> {
    same_len("max_load_step_mean", &[t_s.len(), value.len()])?;
    let mut sums: Vec<(f64, usize)> = Vec::new();
    for (t, v) in t_s.iter().zip(value) {
        if *t <= hold_s + 1e-9 {
            continue;
        }
        let k = ((t - hold_s - 1e-9) / interval_s).floor() as usize;
        if sums.len() <= k {
            sums.resize(k + 1, (0.0, 0));
        }
        sums[k].0 += v;
        sums[k].1 += 1;
    }
    sums.iter()
        .enumerate()
        .filter(|(_, (_, n))| *n > 0)
        .map(|(k, (s, n))| (k, s / *n as f64))
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .ok_or_else(|| analysis("max_load_step_mean", "no samples after the hold"))
}

/// Least-squares line y = slope x + intercept.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LineFit {
    /// Slope.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub slope: f64,
    /// Intercept.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub intercept: f64,
    /// Coefficient of determination.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub r2: f64,
    /// Points used.
    pub n: usize,
}

/// Ordinary least squares through (x, y); needs ≥ 2 points with distinct x.
pub fn linear_fit(x: &[f64], y: &[f64]) -> Result<LineFit> {
    same_len("linear_fit", &[x.len(), y.len()])?;
    let n = x.len();
    if n < 2 {
        return Err(analysis("linear_fit", format!("need >= 2 points, got {n}")));
    }
    let nf = n as f64;
    let mx = x.iter().sum::<f64>() / nf;
    let my = y.iter().sum::<f64>() / nf;
    let sxx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let syy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    if !(sxx > 0.0) {
        return Err(analysis("linear_fit", "all x equal"));
    }
    let slope = sxy / sxx;
    let r2 = if syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    Ok(LineFit {
        slope,
        intercept: my - slope * mx,
        r2,
        n,
    })
}

/// The proportional (linear) part of a curve starting at `start`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Proportional {
    /// Last index of the linear part: the yield point (end of proportionality).
    pub end_index: usize,
    /// Fit over `start..=end_index`.
    pub fit: LineFit,
}

/// Grow a window from `start` one point at a time and keep the longest one whose least-squares
/// line leaves every point within `rel_tol` × (y range of the window); the yield point is that
/// window's last point. Needs `min_points` ≥ 3 points to start.
pub fn proportional_limit(
    x: &[f64],
    y: &[f64],
    start: usize,
    rel_tol: f64,
    min_points: usize,
) -> Result<Proportional> {
    same_len("proportional_limit", &[x.len(), y.len()])?;
    if !(rel_tol > 0.0 && rel_tol < 1.0) {
        return Err(invalid("rel_tol", rel_tol, "0 < rel_tol < 1"));
    }
    let min_points = min_points.max(3);
    if start + min_points > x.len() {
        return Err(analysis(
            "proportional_limit",
            format!(
                "need {min_points} points from index {start}, have {}",
                x.len().saturating_sub(start)
            ),
        ));
    }
    let mut best: Option<Proportional> = None;
    for end in start + min_points - 1..x.len() {
        let (xs, ys) = (&x[start..=end], &y[start..=end]);
        let fit = match linear_fit(xs, ys) {
            Ok(f) => f,
            Err(_) => continue,
        };
        let range = ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - ys.iter().cloned().fold(f64::INFINITY, f64::min);
        let worst = xs
            .iter()
            .zip(ys)
            .map(|(a, b)| (b - fit.slope * a - fit.intercept).abs())
            .fold(0.0, f64::max);
        if worst <= rel_tol * range {
            best = Some(Proportional {
                end_index: end,
                fit,
            });
        } else if best.is_some() {
            break;
        }
    }
    best.ok_or_else(|| analysis("proportional_limit", "no linear window found"))
}

/// How to measure the bridge's shape.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProfileSpec {
    /// Slab thickness along the axis \[m\] (default 4 r̄: two grain diameters).
    pub slab_m: f64,
    /// Annulus width \[m\] (default 2 r̄: one grain diameter).
    pub annulus_m: f64,
    /// Radius of the central cylinder for φ_centre \[m\] (default 0.1 m).
    pub centre_radius_m: f64,
    /// Slabs measured on each side of the mid-plane slab.
    pub slabs_each_side: usize,
    /// Outermost radius considered \[m\] (default: half the box, 0.75 m).
    pub max_radius_m: f64,
}

impl ProfileSpec {
    /// Defaults for grains of mean radius `r_mean_m`.
    pub fn for_mean_radius(r_mean_m: f64) -> Self {
        Self {
            slab_m: 4.0 * r_mean_m,
            annulus_m: 2.0 * r_mean_m,
            centre_radius_m: 0.1,
            slabs_each_side: 2,
            max_radius_m: 0.75,
        }
    }
}

/// Radial profile in one slab.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SlabProfile {
    /// Slab centre along the axis \[m\].
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub z_m: f64,
    /// Solid fraction per annulus (grain volume over the volume not occupied by boulders).
    #[serde(deserialize_with = "crate::json_nan::f64s_or_nan")]
    pub phi: Vec<f64>,
    /// Solid fraction of the central cylinder.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub phi_centre: f64,
    /// Radius where φ first falls below half of `phi_centre` (linear interpolation between
    /// annulus mid-radii) \[m\].
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub outer_radius_m: f64,
    /// Boulder cross-section radius at the slab centre (0 in the gap) \[m\].
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub inner_radius_m: f64,
    /// Grain-filled cross-section π (outer² − inner²) \[m²\].
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub area_m2: f64,
}

/// The bridge's shape.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BridgeProfile {
    /// Slabs from bottom to top.
    pub slabs: Vec<SlabProfile>,
    /// Index of the narrowest (smallest area) slab between the boulders.
    pub narrowest: usize,
    /// Half-density radius of the narrowest slab \[m\]: a shape diagnostic. The bridge radius is
    /// the mid-plane's ([`BridgeSection`]).
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub radius_m: f64,
    /// Area of the narrowest slab \[m²\] (a diagnostic, as `radius_m`).
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub area_m2: f64,
    /// Packing fraction at the centre (mid-plane slab, central cylinder).
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub centre_packing_fraction: f64,
}

impl BridgeProfile {
    /// The bridge's cross-section: the slab centred on the mid-plane between the boulders
    /// ([`BridgeSection`] says why this one).
    pub fn mid_plane(&self) -> &SlabProfile {
        &self.slabs[mid_plane_index(self.slabs.len())]
    }
}

/// Which of a profile's `n_slabs` slabs (bottom to top, `slabs_each_side` on each side of the
/// mid-plane) is centred on the mid-plane.
pub fn mid_plane_index(n_slabs: usize) -> usize {
    n_slabs / 2
}

/// The bridge's section quantities, each defined once: the bridge radius is the half-density
/// radius of the slab centred on the mid-plane between the boulders (the plane of symmetry: a
/// neck's waist, a sheet's widest part), the section is that slab's grain-filled disc, and the
/// stresses divide a force by that area. The narrowest slab is not used: for a bridge whose gap
/// is barely wider than a slab (L4 2–3), the narrowest lies against a boulder's cap, where the
/// grains coating the cap read as a neck that the bridge does not have (paper L4 2–3: 0.41–0.43 m
/// there, 0.68 m at the mid-plane).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BridgeSection {
    /// Half-density radius at the mid-plane \[m\].
    pub radius_m: f64,
    /// Grain-filled mid-plane disc π (r_b² − inner²) \[m²\] (inner = 0 between the boulders).
    pub area_m2: f64,
    /// Largest bridge tension / section \[Pa\] (the base reading of "yield").
    pub yield_stress_pa: f64,
    /// Δf at the end of proportionality / section \[Pa\] (None without a linear part).
    pub delta_f_over_section_pa: Option<f64>,
    /// s_yy = yield stress × r̄ \[N/m\].
    pub s_yy_direct_n_m: f64,
}

impl BridgeSection {
    /// From the mid-plane slab's radius and area, the bridge's largest tension, the Δf at the end
    /// of proportionality and the grains' mean radius (NaN where a run could not measure one).
    pub fn new(
        radius_m: f64,
        area_m2: f64,
        max_tension_n: f64,
        yield_delta_f_n: Option<f64>,
        mean_grain_radius_m: f64,
    ) -> Self {
        let yield_stress_pa = max_tension_n / area_m2;
        BridgeSection {
            radius_m,
            area_m2,
            yield_stress_pa,
            delta_f_over_section_pa: yield_delta_f_n.map(|f| f / area_m2),
            s_yy_direct_n_m: yield_stress_pa * mean_grain_radius_m,
        }
    }

    /// The section of `profile`.
    pub fn of(
        profile: &BridgeProfile,
        max_tension_n: f64,
        yield_delta_f_n: Option<f64>,
        mean_grain_radius_m: f64,
    ) -> Self {
        let m = profile.mid_plane();
        Self::new(
            m.outer_radius_m,
            m.area_m2,
            max_tension_n,
            yield_delta_f_n,
            mean_grain_radius_m,
        )
    }
}

/// Volume of a sphere (centre height zc, radius r) between z1 < z2 (spherical-cap algebra).
pub fn sphere_slab_volume(zc: f64, r: f64, z1: f64, z2: f64) -> f64 {
    // Volume of the part of the sphere below height h (relative to the bottom of the sphere).
    let below = |z: f64| {
        let h = (z - (zc - r)).clamp(0.0, 2.0 * r);
        PI * h * h * (3.0 * r - h) / 3.0
    };
    (below(z2) - below(z1)).max(0.0)
}

/// Volume of an on-axis sphere (centre height zc, radius big_r) inside the annulus ρ1 ≤ ρ < ρ2
/// and the slab z1..z2 (Gauss–Legendre-free midpoint rule, 256 points: < 1e-4 relative).
fn boulder_annulus_volume(zc: f64, big_r: f64, rho1: f64, rho2: f64, z1: f64, z2: f64) -> f64 {
    let (lo, hi) = (z1.max(zc - big_r), z2.min(zc + big_r));
    if hi <= lo {
        return 0.0;
    }
    let n = 256;
    let dz = (hi - lo) / n as f64;
    let mut v = 0.0;
    for k in 0..n {
        let z = lo + (k as f64 + 0.5) * dz;
        let a2 = (big_r * big_r - (z - zc).powi(2)).max(0.0);
        let a2c = a2.clamp(rho1 * rho1, rho2 * rho2);
        v += PI * (a2c - rho1 * rho1) * dz;
    }
    v
}

/// Measure the bridge between two on-axis boulders `(z_centre, radius)` from grain positions and
/// radii. Method: slabs of thickness `slab_m` centred on the boulders' mid-plane and
/// `slabs_each_side` neighbours; in each, grain volume inside the slab (exact cap volumes) is
/// binned by the grain centre's distance from the axis into annuli of width `annulus_m` and
/// divided by the annulus volume not occupied by boulders. φ_centre: the same over the central
/// cylinder of the mid-plane slab. Bridge radius: scanning outward from the reference cylinder
/// (and the boulder's section), where φ first drops below the slab's φ_centre/2 (the
/// half-density edge, like a Gibbs dividing surface); narrowest cross-section: the slab of
/// smallest grain-filled area among the slabs whose centre plane lies between the boulders. A
/// plane that cuts a boulder is not a cross-section of the bridge: there the load also runs
/// through the boulder, and the annulus of grains coating its cap (measured on paper L1 2–3
/// seed 2: 0.12 m² against the mid-plane's 0.9 m²) would pass for a neck.
pub fn bridge_profile(
    grains_pos: &[DVec3],
    grains_radius: &[f64],
    axis_xy: (f64, f64),
    boulders: [(f64, f64); 2],
    spec: &ProfileSpec,
) -> Result<BridgeProfile> {
    if grains_pos.len() != grains_radius.len() || grains_pos.is_empty() {
        return Err(analysis(
            "bridge_profile",
            "need as many radii as positions (>= 1)",
        ));
    }
    for (n, v) in [
        ("slab_m", spec.slab_m),
        ("annulus_m", spec.annulus_m),
        ("centre_radius_m", spec.centre_radius_m),
        ("max_radius_m", spec.max_radius_m),
    ] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(invalid(n, v, "must be finite and > 0"));
        }
    }
    let z_mid = 0.5 * (boulders[0].0 + boulders[1].0);
    let nann = (spec.max_radius_m / spec.annulus_m).ceil() as usize;
    let ns = spec.slabs_each_side as i64;
    let mut slabs = Vec::new();
    for k in -ns..=ns {
        let zc = z_mid + k as f64 * spec.slab_m;
        let (z1, z2) = (zc - 0.5 * spec.slab_m, zc + 0.5 * spec.slab_m);
        let mut vg = vec![0.0; nann];
        let mut vg_c = 0.0;
        for (p, &r) in grains_pos.iter().zip(grains_radius) {
            let v = sphere_slab_volume(p.z, r, z1, z2);
            if v == 0.0 {
                continue;
            }
            let rho = ((p.x - axis_xy.0).powi(2) + (p.y - axis_xy.1).powi(2)).sqrt();
            let a = (rho / spec.annulus_m) as usize;
            if a < nann {
                vg[a] += v;
            }
            if rho < spec.centre_radius_m {
                vg_c += v;
            }
        }
        let avail = |r1: f64, r2: f64| {
            let mut v = PI * (r2 * r2 - r1 * r1) * spec.slab_m;
            for &(zb, rb) in &boulders {
                v -= boulder_annulus_volume(zb, rb, r1, r2, z1, z2);
            }
            v
        };
        let phi: Vec<f64> = (0..nann)
            .map(|a| {
                let (r1, r2) = (a as f64 * spec.annulus_m, (a + 1) as f64 * spec.annulus_m);
                let v = avail(r1, r2);
                if v > 1e-9 * PI * (r2 * r2 - r1 * r1) * spec.slab_m {
                    vg[a] / v
                } else {
                    f64::NAN
                }
            })
            .collect();
        let vc = avail(0.0, spec.centre_radius_m);
        let phi_centre = if vc > 0.0 { vg_c / vc } else { f64::NAN };
        let inner = boulders
            .iter()
            .map(|&(zb, rb)| (rb * rb - (zc - zb).powi(2)).max(0.0).sqrt())
            .fold(0.0, f64::max);
        // Scan outward from the first annulus outside the boulder section.
        let half = 0.5 * phi_centre;
        let mid = |a: usize| (a as f64 + 0.5) * spec.annulus_m;
        let mut outer = f64::NAN;
        let mut prev: Option<(f64, f64)> = None;
        for (a, &p) in phi.iter().enumerate() {
            // Inner annuli hold too few grains to be meaningful; the edge lies outside the
            // reference cylinder.
            if p.is_nan() || mid(a) < inner.max(spec.centre_radius_m) {
                continue;
            }
            if p < half {
                outer = match prev {
                    Some((r0, p0)) if p0 > p => r0 + (p0 - half) / (p0 - p) * (mid(a) - r0),
                    _ => mid(a),
                };
                break;
            }
            prev = Some((mid(a), p));
        }
        let area = if outer.is_nan() {
            f64::NAN
        } else {
            PI * (outer * outer - inner * inner).max(0.0)
        };
        slabs.push(SlabProfile {
            z_m: zc,
            phi,
            phi_centre,
            outer_radius_m: outer,
            inner_radius_m: inner,
            area_m2: area,
        });
    }
    let narrowest = (0..slabs.len())
        .filter(|&k| slabs[k].inner_radius_m == 0.0)
        .filter(|&k| slabs[k].area_m2.is_finite() && slabs[k].area_m2 > 0.0)
        .min_by(|&a, &b| slabs[a].area_m2.total_cmp(&slabs[b].area_m2))
        .ok_or_else(|| {
            analysis(
                "bridge_profile",
                "no slab between the boulders with a measurable bridge edge",
            )
        })?;
    let centre = ns as usize;
    Ok(BridgeProfile {
        radius_m: slabs[narrowest].outer_radius_m,
        area_m2: slabs[narrowest].area_m2,
        centre_packing_fraction: slabs[centre].phi_centre,
        narrowest,
        slabs,
    })
}

/// Correction factors measured at yield.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CorrectionFactors {
    /// Fraction of all contacts (grain–grain and grain–boulder) in tension (paper ≈ 0.6).
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub tension_fraction: f64,
    /// Mean |cos θ| of tensile grain–grain contacts to the pull axis, all angles.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub mean_abs_cos: f64,
    /// Same within 60° of the axis (the paper's selection; paper value (3/π) sin(π/3) = 0.827).
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub cone_mean_abs_cos: f64,
    /// Mean net tensile grain–grain force over A_h C_s r̄/2 (paper 1/11.25 = 0.0889).
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub tension_force_ratio: f64,
    /// Coordination number C#.
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub coordination: f64,
}

/// The ideal law's coefficient s_Y = 0.125 A_h C# φ \[N/m\] (Eq. 6 of the paper).
pub fn ideal_s_y(hamaker_n_m: f64, coordination: f64, packing_fraction: f64) -> f64 {
    0.125 * hamaker_n_m * coordination * packing_fraction
}

/// s_yy as the product of the measured factors with the ideal law (cone-selected mean cos, as
/// the paper's construction) \[N/m\].
pub fn s_yy_from_factors(hamaker_n_m: f64, f: &CorrectionFactors, packing_fraction: f64) -> f64 {
    ideal_s_y(hamaker_n_m, f.coordination, packing_fraction)
        * f.tension_fraction
        * f.cone_mean_abs_cos
        * f.tension_force_ratio
}

/// The paper's own numbers: (ideal s_Y = 0.125·0.036·4.5·0.55, that times 0.6 · (3/π) sin(π/3)
/// / 11.25, and the printed 1.56e-4). The product is 4.9e-4 N/m; the printed value equals it
/// divided by π, i.e. the paper used a cross-section πr_b² instead of the r_b² of its Eq. 3.
pub fn paper_arithmetic() -> (f64, f64, f64) {
    let ideal = ideal_s_y(0.036, 4.5, 0.55);
    let corr = ideal * 0.6 * (3.0 / PI) * (PI / 3.0).sin() / 11.25;
    (ideal, corr, 1.56e-4)
}
