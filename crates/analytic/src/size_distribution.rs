//! Cubic (d^-3) size distribution of the paper's Appendix and §2.3, plus the Fig. 2 ideal
//! weight-fraction curves.
//!
//! Conventions: `min_radius_m` = r0, `max_radius_m` = r1, `n_largest` = N1, the number of grains of
//! the largest size (the Appendix normalisation N(r1) = N1). The number density is
//! n(r) = 3 N1 r1³ / r⁴ on [r0, r1]. Everything is written in terms of the ratio x = r0/r1 ∈ (0, 1] or
//! of ln(r1/r0) so that r0/r1 down to 1e-9 and the degenerate r0 = r1 (a single grain size) stay exact:
//! no 0/0 and no cancellation.

use serde::Serialize;

use crate::error::{finite, fraction, ordered, point_count, positive, AnalyticError, Result};
use crate::log_space;

/// A cubic cumulative size distribution N(r) = N1 (r1/r)³ truncated to [r0, r1] (Appendix).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct CubicDistribution {
    /// Smallest grain radius r0 (m).
    pub min_radius_m: f64,
    /// Largest grain radius r1 (m).
    pub max_radius_m: f64,
    /// Number of largest grains N1 (dimensionless; need not be an integer).
    pub n_largest: f64,
}

/// All closed-form moments of one distribution, for snapshotting.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct DistributionSummary {
    /// The distribution summarised.
    pub distribution: CubicDistribution,
    /// Mean grain radius r̄ (m), Appendix formula.
    pub mean_radius_m: f64,
    /// Total number of grains ∫ n dr = N1((r1/r0)³ − 1).
    pub total_number: f64,
    /// Total surface area SA_T = 12π N1 r1² (r1/r0 − 1) (m²).
    pub total_surface_area_m2: f64,
    /// The §2.3 r0 ≪ r1 approximation 12π N1 r1³ / r0 (m²), kept to show it matches SA_T.
    pub total_surface_area_approx_m2: f64,
    /// Total grain volume V_T = 4π N1 r1³ ln(r1/r0) (m³).
    pub total_volume_m3: f64,
    /// Radius splitting the surface area in half, 2 r0 r1/(r0 + r1) (m).
    pub half_area_radius_m: f64,
    /// Radius splitting the volume in half, √(r0 r1) (m).
    pub half_volume_radius_m: f64,
}

impl CubicDistribution {
    /// Validates 0 < r0 <= r1 (r0 = r1 allowed) and N1 > 0.
    pub fn new(min_radius_m: f64, max_radius_m: f64, n_largest: f64) -> Result<Self> {
        positive("min_radius_m", min_radius_m)?;
        positive("max_radius_m", max_radius_m)?;
        positive("n_largest", n_largest)?;
        ordered("min_radius_m", min_radius_m, "max_radius_m", max_radius_m)?;
        Ok(Self {
            min_radius_m,
            max_radius_m,
            n_largest,
        })
    }

    /// x = r0/r1 ∈ (0, 1].
    pub fn radius_ratio(&self) -> f64 {
        self.min_radius_m / self.max_radius_m
    }

    /// ln(r1/r0) >= 0, the logarithmic width; exactly 0 when r0 = r1.
    pub fn log_width(&self) -> f64 {
        (self.max_radius_m / self.min_radius_m).ln()
    }

    fn check_radius(&self, radius_m: f64) -> Result<f64> {
        finite("radius_m", radius_m)?;
        if radius_m < self.min_radius_m || radius_m > self.max_radius_m {
            return Err(AnalyticError::OutOfRange {
                name: "radius_m",
                value: radius_m,
                allowed: "[min_radius_m, max_radius_m] of the distribution",
            });
        }
        Ok(radius_m)
    }

    /// Number density n(r) = −dN/dr = 3 N1 r1³ / r⁴ (grains per metre of radius), r ∈ [r0, r1].
    pub fn number_density(&self, radius_m: f64) -> Result<f64> {
        let r = self.check_radius(radius_m)?;
        let s = self.max_radius_m / r;
        Ok(3.0 * self.n_largest * s * s * s / r)
    }

    /// Normalised density n̄(r) = 3 r1³ r0³ / ((r1³ − r0³) r⁴) (Appendix). Undefined (a Dirac delta)
    /// for r0 = r1, which is reported as an error.
    pub fn normalized_density(&self, radius_m: f64) -> Result<f64> {
        let r = self.check_radius(radius_m)?;
        let t = self.log_width();
        if t == 0.0 {
            return Err(AnalyticError::NoSolution {
                name: "min_radius_m",
                reason: "normalised density is a Dirac delta when min_radius_m == max_radius_m"
                    .into(),
            });
        }
        // 3 r0³ / ((1 − x³) r⁴) with 1 − x³ = −expm1(−3 ln(r1/r0)), no cancellation near x = 1.
        let s = self.min_radius_m / r;
        Ok(3.0 * s * s * s / (r * -(-3.0 * t).exp_m1()))
    }

    /// Total number of grains N1 ((r1/r0)³ − 1), via expm1 to stay exact for r0 → r1.
    pub fn total_number(&self) -> f64 {
        self.n_largest * (3.0 * self.log_width()).exp_m1()
    }

    /// Mean grain radius r̄ = (3/2) r1 r0 (r1 + r0)/(r1² + r1 r0 + r0²) (Appendix), written as
    /// (3/2) r0 (1 + x)/(1 + x + x²): → 1.5 r0 for x → 0 and exactly r0 for x = 1.
    pub fn mean_radius_m(&self) -> f64 {
        let x = self.radius_ratio();
        // Factor grouped so that x = 1 gives exactly 3/3 = 1, i.e. r̄ = r0 with no rounding.
        self.min_radius_m * (1.5 * (1.0 + x) / (1.0 + x + x * x))
    }

    /// Total surface area SA_T = 12π N1 r1² (r1/r0 − 1) (Appendix), computed with (r1 − r0)/r0.
    pub fn total_surface_area_m2(&self) -> f64 {
        let r1 = self.max_radius_m;
        12.0 * std::f64::consts::PI
            * self.n_largest
            * r1
            * r1
            * ((r1 - self.min_radius_m) / self.min_radius_m)
    }

    /// Total grain volume V_T = 4π N1 r1³ ln(r1/r0) (Appendix); exactly 0 for r0 = r1.
    pub fn total_volume_m3(&self) -> f64 {
        let r1 = self.max_radius_m;
        4.0 * std::f64::consts::PI * self.n_largest * r1 * r1 * r1 * self.log_width()
    }

    /// Harmonic mean 2 r0 r1/(r0 + r1): equal surface area below and above (Appendix).
    pub fn half_area_radius_m(&self) -> f64 {
        let x = self.radius_ratio();
        2.0 * self.min_radius_m / (1.0 + x)
    }

    /// Geometric mean √(r0 r1): equal volume below and above (Appendix).
    pub fn half_volume_radius_m(&self) -> f64 {
        self.min_radius_m.sqrt() * self.max_radius_m.sqrt()
    }

    /// Surface area of grains in [r0, r_C] over that in [r_C, r1]: (r_C/r0 − 1)/(1 − r_C/r1)
    /// (Appendix), evaluated as r1 (r_C − r0) / (r0 (r1 − r_C)).
    ///
    /// Requires r0 <= r_C < r1. By convention r_C = r0 gives 0 (no area below the split) even in the
    /// degenerate r0 = r1 case, so the ratio is always finite; r_C = r1 > r0 diverges and is an error.
    pub fn surface_area_ratio(&self, split_radius_m: f64) -> Result<f64> {
        let rc = self.check_radius(split_radius_m)?;
        let (r0, r1) = (self.min_radius_m, self.max_radius_m);
        if rc == r0 {
            return Ok(0.0);
        }
        if rc == r1 {
            return Err(AnalyticError::OutOfRange {
                name: "split_radius_m",
                value: rc,
                allowed: "[min_radius_m, max_radius_m) (ratio diverges at max_radius_m)",
            });
        }
        Ok(r1 * (rc - r0) / (r0 * (r1 - rc)))
    }

    /// All moments at once.
    pub fn summary(&self) -> DistributionSummary {
        DistributionSummary {
            distribution: *self,
            mean_radius_m: self.mean_radius_m(),
            total_number: self.total_number(),
            total_surface_area_m2: self.total_surface_area_m2(),
            total_surface_area_approx_m2: 12.0
                * std::f64::consts::PI
                * self.n_largest
                * self.max_radius_m.powi(3)
                / self.min_radius_m,
            total_volume_m3: self.total_volume_m3(),
            half_area_radius_m: self.half_area_radius_m(),
            half_volume_radius_m: self.half_volume_radius_m(),
        }
    }
}

/// Coating estimate of §2.3 for one boulder/grain pair.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct CoatingEstimate {
    /// Boulder size R (m); radius or diameter, the same measure as `grain_size_m`.
    pub boulder_size_m: f64,
    /// Coating grain size ΔR (m).
    pub grain_size_m: f64,
    /// Grains needed for one layer, 3 (R/ΔR)².
    pub grains_per_layer: f64,
    /// Grains available per boulder from the d^-3 law, n(ΔR) ΔR ≈ 3 (R/ΔR)³.
    pub grains_available: f64,
    /// Number of layers N_o/N_1 = R/ΔR.
    pub layers: f64,
}

/// §2.3 coating layers: a boulder of size R can be coated by R/ΔR layers of grains of size ΔR.
///
/// The estimate depends only on the ratio R/ΔR, so radius or diameter may be used as long as both
/// arguments use the same one. The paper's "1 m boulders ... 50 layers of 2 cm grains" uses the
/// boulder diameter (1 m) and grain diameter (2 cm) consistently; equivalently radii 0.5 m / 1 cm.
pub fn coating_layers(boulder_size_m: f64, grain_size_m: f64) -> Result<CoatingEstimate> {
    positive("boulder_size_m", boulder_size_m)?;
    positive("grain_size_m", grain_size_m)?;
    ordered(
        "grain_size_m",
        grain_size_m,
        "boulder_size_m",
        boulder_size_m,
    )?;
    let q = boulder_size_m / grain_size_m;
    Ok(CoatingEstimate {
        boulder_size_m,
        grain_size_m,
        grains_per_layer: 3.0 * q * q,
        grains_available: 3.0 * q * q * q,
        layers: q,
    })
}

/// Largest grain radius r1 of a body of radius R (Appendix, "Largest Grain"), solving
/// 4π N1 r1³ ln(r1/r0) = φ (4π/3) R³, i.e. ln(r1/r0) = φ R³ / (3 N1 r1³).
///
/// This is the packing-fraction form ("incorporating the packing fraction"): the grains fill a
/// fraction φ of the bulk volume. φ = 1 recovers the Appendix's printed relation
/// (1/(3N1)) (R/r1)³ = ln(r1/r0). With u = ln(r1/r0) the equation is u e^{3u} = c,
/// c = φ R³/(3 N1 r0³), solved as h(u) = ln u + 3u − ln c = 0 (strictly increasing, concave) by
/// Newton steps safeguarded by a bisection bracket, so it cannot diverge.
pub fn largest_grain_radius_m(
    body_radius_m: f64,
    min_radius_m: f64,
    n_largest: f64,
    packing_fraction: f64,
) -> Result<f64> {
    positive("body_radius_m", body_radius_m)?;
    positive("min_radius_m", min_radius_m)?;
    positive("n_largest", n_largest)?;
    fraction("packing_fraction", packing_fraction)?;
    let ln_c =
        packing_fraction.ln() + 3.0 * (body_radius_m / min_radius_m).ln() - (3.0 * n_largest).ln();
    let h = |u: f64| u.ln() + 3.0 * u - ln_c;
    // Brackets with h(lo) < 0 < h(hi), derived in closed form (see crate notes).
    let mut hi = ln_c.max(0.0) / 3.0 + 1.0;
    let mut lo = if ln_c < 3.0 {
        (ln_c - 3.0).exp()
    } else {
        (ln_c - ln_c.ln()) / 3.0
    };
    debug_assert!(h(lo) < 0.0 && h(hi) > 0.0);
    let mut u = if ln_c > 1.0 {
        ln_c / 3.0
    } else {
        0.5 * (lo + hi)
    };
    if !(u > lo && u < hi) {
        u = 0.5 * (lo + hi);
    }
    for _ in 0..200 {
        let hu = h(u);
        if hu < 0.0 {
            lo = u;
        } else {
            hi = u;
        }
        let newton = u - hu / (1.0 / u + 3.0);
        let next = if newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
        if (next - u).abs() <= 4.0 * f64::EPSILON * u {
            u = next;
            break;
        }
        u = next;
    }
    Ok(min_radius_m * u.exp())
}

/// Inputs of the §2.3 worked numbers; `Default` holds the values the paper quotes.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct Section23Inputs {
    /// r1 of the Itokawa-motivated example (paper: 20 m).
    pub max_radius_m: f64,
    /// r0 values of the example (paper: 1 and 10 µm).
    pub min_radii_m: Vec<f64>,
    /// N1 (the worked ratios do not depend on it; paper leaves it symbolic).
    pub n_largest: f64,
    /// Area-ratio example r1 (paper: 10 m).
    pub area_example_max_radius_m: f64,
    /// Area-ratio example r0 (paper: 1 µm).
    pub area_example_min_radius_m: f64,
    /// Area-ratio example split r_C (paper: 1 mm).
    pub area_example_split_radius_m: f64,
    /// Boulder size of the coating example (paper: 1 m).
    pub coating_boulder_size_m: f64,
    /// Grain sizes of the coating example (paper: 2 cm and 5 cm).
    pub coating_grain_sizes_m: Vec<f64>,
}

impl Default for Section23Inputs {
    fn default() -> Self {
        Self {
            max_radius_m: 20.0,
            min_radii_m: vec![1e-6, 1e-5],
            n_largest: 1.0,
            area_example_max_radius_m: 10.0,
            area_example_min_radius_m: 1e-6,
            area_example_split_radius_m: 1e-3,
            coating_boulder_size_m: 1.0,
            coating_grain_sizes_m: vec![0.02, 0.05],
        }
    }
}

/// The §2.3 / Appendix worked numbers computed from [`Section23Inputs`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Section23Numbers {
    /// Summary for each r0 with the common r1.
    pub distributions: Vec<DistributionSummary>,
    /// Surface-area ratio of the 10 m / 1 µm / 1 mm example (paper: "approximately 1000").
    pub area_ratio_example: f64,
    /// Coating layers for each grain size (paper: 50 and 20).
    pub coating: Vec<CoatingEstimate>,
}

/// Computes the §2.3 worked numbers for the given inputs.
pub fn section_2_3(inputs: &Section23Inputs) -> Result<Section23Numbers> {
    let distributions = inputs
        .min_radii_m
        .iter()
        .map(|&r0| {
            CubicDistribution::new(r0, inputs.max_radius_m, inputs.n_largest).map(|d| d.summary())
        })
        .collect::<Result<Vec<_>>>()?;
    let area = CubicDistribution::new(
        inputs.area_example_min_radius_m,
        inputs.area_example_max_radius_m,
        inputs.n_largest,
    )?;
    let area_ratio_example = area.surface_area_ratio(inputs.area_example_split_radius_m)?;
    let coating = inputs
        .coating_grain_sizes_m
        .iter()
        .map(|&g| coating_layers(inputs.coating_boulder_size_m, g))
        .collect::<Result<Vec<_>>>()?;
    Ok(Section23Numbers {
        distributions,
        area_ratio_example,
        coating,
    })
}

/// Cumulative weight (mass) fraction finer than `diameter_m` for a cumulative number distribution
/// N(>d) ∝ d^−b on [d_min, d_max] (Fig. 2 ideal curves).
///
/// Mass per diameter ∝ d³ · d^{−b−1}, so W(d) = (d^{3−b} − d_min^{3−b})/(d_max^{3−b} − d_min^{3−b}),
/// which tends to ln(d/d_min)/ln(d_max/d_min) at b = 3. With s = 3 − b, a = ln(d/d_min),
/// A = ln(d_max/d_min) this is W = expm1(s a)/expm1(s A): one formula, accurate through s → 0
/// (only s == 0 exactly needs the limit a/A). For s > 0 it is evaluated as
/// e^{s(a−A)} · expm1(−s a)/expm1(−s A) so that neither term can overflow.
pub fn weight_fraction_finer(
    diameter_m: f64,
    min_diameter_m: f64,
    max_diameter_m: f64,
    exponent_b: f64,
) -> Result<f64> {
    positive("min_diameter_m", min_diameter_m)?;
    positive("max_diameter_m", max_diameter_m)?;
    finite("exponent_b", exponent_b)?;
    if min_diameter_m >= max_diameter_m {
        return Err(AnalyticError::OutOfRange {
            name: "min_diameter_m",
            value: min_diameter_m,
            allowed: "(0, max_diameter_m) (strictly smaller)",
        });
    }
    finite("diameter_m", diameter_m)?;
    if diameter_m < min_diameter_m || diameter_m > max_diameter_m {
        return Err(AnalyticError::OutOfRange {
            name: "diameter_m",
            value: diameter_m,
            allowed: "[min_diameter_m, max_diameter_m]",
        });
    }
    let s = 3.0 - exponent_b;
    let a = (diameter_m / min_diameter_m).ln();
    let big_a = (max_diameter_m / min_diameter_m).ln();
    let w = if s == 0.0 {
        a / big_a
    } else if s < 0.0 {
        (s * a).exp_m1() / (s * big_a).exp_m1()
    } else {
        (s * (a - big_a)).exp() * ((-s * a).exp_m1() / (-s * big_a).exp_m1())
    };
    Ok(w.clamp(0.0, 1.0))
}

/// A sampled Fig. 2 ideal curve.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct WeightFractionCurve {
    /// Exponent b of N(>d) ∝ d^−b.
    pub exponent_b: f64,
    /// Log-spaced diameters (m), including both end points.
    pub diameter_m: Vec<f64>,
    /// Weight fraction finer than each diameter, in [0, 1].
    pub fraction_finer: Vec<f64>,
}

/// Samples [`weight_fraction_finer`] at `n_points` log-spaced diameters.
pub fn weight_fraction_curve(
    exponent_b: f64,
    min_diameter_m: f64,
    max_diameter_m: f64,
    n_points: usize,
) -> Result<WeightFractionCurve> {
    point_count("n_points", n_points)?;
    // Validate once (also catches min >= max) before sampling.
    weight_fraction_finer(min_diameter_m, min_diameter_m, max_diameter_m, exponent_b)?;
    let diameter_m = log_space(min_diameter_m, max_diameter_m, n_points);
    let fraction_finer = diameter_m
        .iter()
        .map(|&d| weight_fraction_finer(d, min_diameter_m, max_diameter_m, exponent_b))
        .collect::<Result<Vec<_>>>()?;
    Ok(WeightFractionCurve {
        exponent_b,
        diameter_m,
        fraction_finer,
    })
}

/// Exponents of the Fig. 2 overlays (1/d², 1/d^2.7, 1/d³, 1/d^3.3).
pub const FIG2_EXPONENTS: [f64; 4] = [2.0, 2.7, 3.0, 3.3];
/// Fig. 2 smallest diameter, 0.01 mm.
pub const FIG2_MIN_DIAMETER_M: f64 = 1e-5;
/// Fig. 2 largest diameter, 1 mm.
pub const FIG2_MAX_DIAMETER_M: f64 = 1e-3;

/// The four Fig. 2 ideal curves on d ∈ [0.01, 1] mm.
pub fn fig2_ideal_curves(n_points: usize) -> Result<Vec<WeightFractionCurve>> {
    FIG2_EXPONENTS
        .iter()
        .map(|&b| weight_fraction_curve(b, FIG2_MIN_DIAMETER_M, FIG2_MAX_DIAMETER_M, n_points))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{log_simpson, rel};
    use std::f64::consts::PI;

    fn dist(r0: f64, r1: f64) -> CubicDistribution {
        CubicDistribution::new(r0, r1, 3.0).unwrap()
    }

    #[test]
    fn mean_matches_appendix_closed_form() {
        for &(r0, r1) in &[(1e-3, 1.0), (0.2, 0.5), (1e-6, 20.0)] {
            let expected = 1.5 * r1 * r0 * (r1 + r0) / (r1 * r1 + r1 * r0 + r0 * r0);
            assert!(rel(dist(r0, r1).mean_radius_m(), expected) < 1e-14);
        }
    }

    #[test]
    fn moments_match_numerical_quadrature_of_defining_integrals() {
        for &(r0, r1) in &[(1e-3, 1.0), (0.3, 0.5), (1e-6, 20.0), (2.0, 2.5)] {
            let d = dist(r0, r1);
            let n = |r: f64| d.number_density(r).unwrap();
            let count = log_simpson(n, r0, r1, 4000);
            let mean = log_simpson(|r| r * n(r), r0, r1, 4000) / count;
            let area = log_simpson(|r| 4.0 * PI * r * r * n(r), r0, r1, 4000);
            let vol = log_simpson(|r| 4.0 / 3.0 * PI * r.powi(3) * n(r), r0, r1, 4000);
            let nbar = log_simpson(|r| r * d.normalized_density(r).unwrap(), r0, r1, 4000);
            assert!(rel(count, d.total_number()) < 1e-8, "count {r0} {r1}");
            assert!(rel(mean, d.mean_radius_m()) < 1e-8, "mean {r0} {r1}");
            assert!(rel(nbar, d.mean_radius_m()) < 1e-8, "nbar mean {r0} {r1}");
            assert!(
                rel(area, d.total_surface_area_m2()) < 1e-8,
                "area {r0} {r1}"
            );
            assert!(rel(vol, d.total_volume_m3()) < 1e-8, "vol {r0} {r1}");
            // Half-area and half-volume radii split the integrals in two.
            let rh = d.half_area_radius_m();
            let below = log_simpson(|r| r * r * n(r), r0, rh, 4000);
            let above = log_simpson(|r| r * r * n(r), rh, r1, 4000);
            assert!(rel(below, above) < 1e-8);
            let rv = d.half_volume_radius_m();
            let below = log_simpson(|r| r.powi(3) * n(r), r0, rv, 4000);
            let above = log_simpson(|r| r.powi(3) * n(r), rv, r1, 4000);
            assert!(rel(below, above) < 1e-8);
            // Area ratio at an interior split.
            let rc = (r0 * r0 * r1).cbrt();
            let below = log_simpson(|r| r * r * n(r), r0, rc, 4000);
            let above = log_simpson(|r| r * r * n(r), rc, r1, 4000);
            assert!(rel(below / above, d.surface_area_ratio(rc).unwrap()) < 1e-8);
        }
    }

    #[test]
    fn small_ratio_limits_are_stable_down_to_1e_minus_9() {
        let d = dist(1e-9, 1.0);
        assert!(rel(d.mean_radius_m(), 1.5e-9) < 1e-8);
        assert!(rel(d.half_area_radius_m(), 2e-9) < 1e-8);
        assert!(rel(d.half_volume_radius_m(), (1e-9f64).sqrt()) < 1e-15);
        assert!(rel(d.total_volume_m3(), 4.0 * PI * 3.0 * 9.0 * 10f64.ln()) < 1e-14);
        assert!(rel(d.total_number(), 3.0 * 1e27) < 1e-8);
        assert!(d.total_surface_area_m2().is_finite());
    }

    #[test]
    fn equal_radii_is_a_single_size_without_nans() {
        let d = dist(0.7, 0.7);
        assert_eq!(d.mean_radius_m(), 0.7);
        assert_eq!(d.total_volume_m3(), 0.0);
        assert_eq!(d.total_surface_area_m2(), 0.0);
        assert_eq!(d.total_number(), 0.0);
        assert!((d.half_area_radius_m() - 0.7).abs() < 1e-15);
        assert!((d.half_volume_radius_m() - 0.7).abs() < 1e-15);
        assert_eq!(d.surface_area_ratio(0.7).unwrap(), 0.0);
        assert!(d.normalized_density(0.7).is_err());
        // Nearly equal radii: expm1 keeps the count accurate: N1((1+ε)³ − 1) ≈ 3 N1 ε.
        let e = 1e-12;
        let d = dist(1.0, 1.0 + e);
        assert!(rel(d.total_number(), 3.0 * 3.0 * e) < 1e-3);
        assert!(rel(d.mean_radius_m(), 1.0 + 0.5 * e) < 1e-15);
    }

    #[test]
    fn invalid_inputs_are_typed_errors() {
        let err = CubicDistribution::new(2.0, 1.0, 1.0).unwrap_err();
        assert!(err.to_string().contains("min_radius_m"));
        assert!(CubicDistribution::new(0.0, 1.0, 1.0).is_err());
        assert!(CubicDistribution::new(1.0, 2.0, -1.0).is_err());
        assert!(dist(1.0, 2.0).number_density(3.0).is_err());
        assert!(dist(1.0, 2.0).surface_area_ratio(2.0).is_err());
        assert!(coating_layers(0.01, 1.0).is_err());
        assert!(largest_grain_radius_m(100.0, 1e-6, 1.0, 1.5).is_err());
    }

    #[test]
    fn section_2_3_worked_numbers() {
        let n = section_2_3(&Section23Inputs::default()).unwrap();
        // Mean ~ 1.5 r0 for r0 = 1 and 10 µm.
        assert!(rel(n.distributions[0].mean_radius_m, 1.5e-6) < 1e-6);
        assert!(rel(n.distributions[1].mean_radius_m, 1.5e-5) < 1e-6);
        // Half-volume radius √(1e-6 × 20) = 4.47 mm ("4.5 millimeters").
        assert!((n.distributions[0].half_volume_radius_m - 4.472e-3).abs() < 1e-6);
        // SA_T ≈ 12π N1 r1³/r0 when r0 ≪ r1.
        let s = &n.distributions[0];
        assert!(rel(s.total_surface_area_m2, s.total_surface_area_approx_m2) < 1e-6);
        // "approximately 1000 times more surface area": (1000 − 1)/(1 − 1e-4).
        assert!(rel(n.area_ratio_example, 999.0 / (1.0 - 1e-4)) < 1e-12);
        assert!((n.coating[0].layers - 50.0).abs() < 1e-9);
        assert!((n.coating[1].layers - 20.0).abs() < 1e-9);
        assert!(
            rel(
                n.coating[0].grains_available / n.coating[0].grains_per_layer,
                50.0
            ) < 1e-12
        );
    }

    #[test]
    fn largest_grain_solves_the_volume_balance() {
        for &(big_r, r0, n1, phi) in &[
            (162.0, 1e-6, 1.0, 0.59),
            (162.0, 1e-6, 100.0, 1.0),
            (1.0, 0.5, 2.0, 0.6),
            (1e4, 1e-9, 1e6, 0.3),
            (1.0, 1e-3, 1e9, 0.5),
        ] {
            let r1 = largest_grain_radius_m(big_r, r0, n1, phi).unwrap();
            assert!(r1 >= r0);
            let lhs = 4.0 * PI * n1 * r1.powi(3) * (r1 / r0).ln();
            let rhs = phi * 4.0 / 3.0 * PI * big_r.powi(3);
            assert!(
                rel(lhs, rhs) < 1e-12,
                "{big_r} {r0} {n1} {phi}: {lhs} vs {rhs}"
            );
        }
        // φ = 1 recovers the Appendix's printed form (1/(3N1))(R/r1)³ = ln(r1/r0).
        let r1 = largest_grain_radius_m(162.0, 1e-6, 1.0, 1.0).unwrap();
        assert!(rel((162.0 / r1).powi(3) / 3.0, (r1 / 1e-6).ln()) < 1e-12);
    }

    #[test]
    fn weight_fraction_matches_closed_forms() {
        let (lo, hi) = (1e-5, 1e-3);
        for &d in &[1e-5, 3e-5, 1e-4, 5e-4, 1e-3] {
            let w2 = weight_fraction_finer(d, lo, hi, 2.0).unwrap();
            assert!((w2 - (d - lo) / (hi - lo)).abs() < 1e-14);
            let w3 = weight_fraction_finer(d, lo, hi, 3.0).unwrap();
            assert!((w3 - (d / lo).ln() / (hi / lo).ln()).abs() < 1e-14);
            let w33 = weight_fraction_finer(d, lo, hi, 3.3).unwrap();
            let p = -0.3f64;
            let expected = (d.powf(p) - lo.powf(p)) / (hi.powf(p) - lo.powf(p));
            assert!((w33 - expected).abs() < 1e-12);
            // Continuity through b = 3.
            for &b in &[3.0 - 1e-9, 3.0 + 1e-9] {
                let w = weight_fraction_finer(d, lo, hi, b).unwrap();
                assert!((w - w3).abs() < 1e-8, "b = {b}");
            }
        }
    }

    #[test]
    fn weight_fraction_matches_mass_quadrature() {
        let (lo, hi, b) = (1e-5, 1e-3, 2.7);
        let mass = |d: f64| d.powi(3) * d.powf(-b - 1.0);
        let total = log_simpson(mass, lo, hi, 4000);
        let d = 2e-4;
        let part = log_simpson(mass, lo, d, 4000);
        assert!(rel(weight_fraction_finer(d, lo, hi, b).unwrap(), part / total) < 1e-9);
    }

    #[test]
    fn fig2_curves_are_monotone_from_0_to_1() {
        let curves = fig2_ideal_curves(50).unwrap();
        assert_eq!(curves.len(), 4);
        for c in &curves {
            assert_eq!(c.diameter_m.len(), 50);
            assert_eq!(c.fraction_finer[0], 0.0);
            assert!((c.fraction_finer[49] - 1.0).abs() < 1e-15);
            assert!(c.fraction_finer.windows(2).all(|w| w[1] >= w[0]));
        }
        // Steeper distributions hold more mass in fines at any interior diameter.
        let mid = 25;
        assert!(curves
            .windows(2)
            .all(|w| w[1].fraction_finer[mid] > w[0].fraction_finer[mid]));
        assert!(weight_fraction_curve(3.0, 1e-3, 1e-5, 10).is_err());
        assert!(weight_fraction_curve(3.0, 1e-5, 1e-3, 1).is_err());
    }
}
