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
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CubicDistribution {
    /// Smallest grain radius r0 (m).
    pub min_radius_m: f64,
    /// Largest grain radius r1 (m).
    pub max_radius_m: f64,
    /// Number of largest grains N1 (dimensionless; need not be an integer).
    pub n_largest: f64,
}

/// All closed-form moments of one distribution, for snapshotting.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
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
        1.5 * self.min_radius_m * (1.0 + x) / (1.0 + x + x * x)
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
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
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
#[derive(Debug, Clone, PartialEq, Serialize)]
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
#[derive(Debug, Clone, PartialEq, Serialize)]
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
