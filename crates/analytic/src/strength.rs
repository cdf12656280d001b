//! Cohesive strength of a van der Waals grain matrix (§3.2, §4.2, §4.3, §6).
//!
//! The ideal law σ_Y = s_Y / r̄ with s_Y = 0.125 A_h C# φ, the empirical law σ = s_yy / r̄, the
//! paper's correction factors, grain-size predictions and their inverse, and the boulder–boulder
//! effective area / net cohesive force (Eq. net-cohesion).

use serde::Serialize;

use crate::error::{fraction, ordered, positive, AnalyticError, Result};

/// Lunar-regolith cohesion constant A_h used by the paper (N/m), from Perko et al.
pub const PAPER_HAMAKER_N_PER_M: f64 = 3.6e-2;
/// Coordination number C# used by the paper's ideal law.
pub const PAPER_COORDINATION_NUMBER: f64 = 4.5;
/// Packing fraction φ used by the paper's ideal law.
pub const PAPER_PACKING_FRACTION: f64 = 0.55;
/// The empirical strength coefficient s_yy printed in the paper (N/m), Eq. numeric-sigma (2nd).
pub const PAPER_S_YY_N_PER_M: f64 = 1.56e-4;
/// Fraction of contacts in tension read off the paper's simulations (≈ 60 %).
pub const PAPER_TENSION_FRACTION: f64 = 0.6;
/// Half-width of the contact-orientation window, π/3.
pub const PAPER_PROJECTION_HALF_ANGLE_RAD: f64 = std::f64::consts::FRAC_PI_3;
/// Ratio of the two-mean-grain cohesive force to the mean tensile contact force (≈ 11.25).
pub const PAPER_FORCE_RATIO: f64 = 11.25;

/// Ideal strength coefficient s_Y = 0.125 A_h C# φ (N/m): N_c f_c / A_b with
/// N_c = r_b² φ C#/(4 r̄²) contacts of force A_h r̄/2 each.
pub fn ideal_strength_coefficient(
    hamaker_n_per_m: f64,
    coordination_number: f64,
    packing_fraction: f64,
) -> Result<f64> {
    positive("hamaker_n_per_m", hamaker_n_per_m)?;
    positive("coordination_number", coordination_number)?;
    fraction("packing_fraction", packing_fraction)?;
    Ok(0.125 * hamaker_n_per_m * coordination_number * packing_fraction)
}

/// Yield strength σ = s / r̄ (Pa) for a strength coefficient s (N/m) and mean grain radius r̄ (m).
/// Serves both the ideal (s = s_Y) and the empirical (s = s_yy) law.
pub fn yield_strength_pa(strength_coefficient_n_per_m: f64, mean_radius_m: f64) -> Result<f64> {
    positive("strength_coefficient_n_per_m", strength_coefficient_n_per_m)?;
    positive("mean_radius_m", mean_radius_m)?;
    Ok(strength_coefficient_n_per_m / mean_radius_m)
}

/// Mean of cos on [−θ, θ], sin θ / θ: the projection of randomly oriented tensile contacts onto the
/// pull direction. At θ = π/3 this is the paper's (3/π) sin(π/3).
pub fn projection_factor(half_angle_rad: f64) -> Result<f64> {
    positive("half_angle_rad", half_angle_rad)?;
    if half_angle_rad > std::f64::consts::PI {
        return Err(AnalyticError::OutOfRange {
            name: "half_angle_rad",
            value: half_angle_rad,
            allowed: "(0, π]",
        });
    }
    Ok(half_angle_rad.sin() / half_angle_rad)
}

/// The paper's correction of the ideal law and what its arithmetic really gives.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct CorrectionComparison {
    /// Ideal s_Y (N/m).
    pub ideal_s_y_n_per_m: f64,
    /// Fraction of contacts in tension, f_tension.
    pub tension_fraction: f64,
    /// Projection factor f_projection = sin θ/θ.
    pub projection_factor: f64,
    /// Force factor f_force = 1 / force_ratio.
    pub force_factor: f64,
    /// s_Y × f_tension × f_projection × f_force (N/m): the honest product.
    pub corrected_s_n_per_m: f64,
    /// s_yy as printed by the paper (an input) (N/m).
    pub printed_s_yy_n_per_m: f64,
    /// corrected / printed: how far the printed value is from its own stated factors.
    pub corrected_over_printed: f64,
}

/// Applies the paper's three correction factors (§4.3) to an ideal s_Y and compares the product
/// with the printed s_yy. All factors are inputs so the comparison is not built in.
pub fn correction_comparison(
    ideal_s_y_n_per_m: f64,
    tension_fraction: f64,
    projection_half_angle_rad: f64,
    force_ratio: f64,
    printed_s_yy_n_per_m: f64,
) -> Result<CorrectionComparison> {
    positive("ideal_s_y_n_per_m", ideal_s_y_n_per_m)?;
    fraction("tension_fraction", tension_fraction)?;
    let projection = projection_factor(projection_half_angle_rad)?;
    positive("force_ratio", force_ratio)?;
    positive("printed_s_yy_n_per_m", printed_s_yy_n_per_m)?;
    let force_factor = 1.0 / force_ratio;
    let corrected = ideal_s_y_n_per_m * tension_fraction * projection * force_factor;
    Ok(CorrectionComparison {
        ideal_s_y_n_per_m,
        tension_fraction,
        projection_factor: projection,
        force_factor,
        corrected_s_n_per_m: corrected,
        printed_s_yy_n_per_m,
        corrected_over_printed: corrected / printed_s_yy_n_per_m,
    })
}

/// Strength for a grain *diameter* (the paper's "grain size"): σ = s_yy / (d/2).
pub fn strength_for_grain_diameter_pa(s_yy_n_per_m: f64, diameter_m: f64) -> Result<f64> {
    positive("diameter_m", diameter_m)?;
    yield_strength_pa(s_yy_n_per_m, 0.5 * diameter_m)
}

/// Mean grain radius giving a target strength, r̄ = s_yy / σ (m).
pub fn mean_radius_for_strength_m(s_yy_n_per_m: f64, strength_pa: f64) -> Result<f64> {
    positive("s_yy_n_per_m", s_yy_n_per_m)?;
    positive("strength_pa", strength_pa)?;
    Ok(s_yy_n_per_m / strength_pa)
}

/// Strength under a size-independent contact force (the Persson & Biele 2022 reading, see
/// configs/beyond/cohesion_laws.toml): every contact carries the smooth-sphere force of a grain
/// of radius `reference_radius_m` divided by `reduction`. The paper's law σ = s_yy / r̄ rests on
/// a contact force ∝ r̄ over a contact density ∝ 1/r̄², so the constant force gives
/// σ = s_yy (r_ref / reduction) / r̄².
pub fn size_independent_strength_pa(
    s_yy_n_per_m: f64,
    mean_radius_m: f64,
    reference_radius_m: f64,
    reduction: f64,
) -> Result<f64> {
    positive("s_yy_n_per_m", s_yy_n_per_m)?;
    positive("mean_radius_m", mean_radius_m)?;
    positive("reference_radius_m", reference_radius_m)?;
    positive("reduction", reduction)?;
    Ok(s_yy_n_per_m * reference_radius_m / reduction / (mean_radius_m * mean_radius_m))
}

/// The mean grain radius giving `strength_pa` under [`size_independent_strength_pa`]:
/// r̄ = √(s_yy r_ref / (reduction σ)).
pub fn size_independent_radius_for_strength_m(
    s_yy_n_per_m: f64,
    strength_pa: f64,
    reference_radius_m: f64,
    reduction: f64,
) -> Result<f64> {
    positive("strength_pa", strength_pa)?;
    let at_one = size_independent_strength_pa(s_yy_n_per_m, 1.0, reference_radius_m, reduction)?;
    Ok((at_one / strength_pa).sqrt())
}

/// Minimum radius r0 of a cubic distribution with largest radius r1 whose Appendix mean equals
/// `mean_radius_m`. Exact inversion of r̄ = 1.5 r1 (1 − 1/(1 + x + x²)), x = r0/r1:
/// x² + x − q = 0 with q = r̄/(1.5 r1 − r̄), solved as x = 2q/(1 + √(1 + 4q)) (no cancellation).
/// Requires r̄ <= r1 (r̄ = r1 ⇔ r0 = r1).
pub fn min_radius_for_mean_m(mean_radius_m: f64, max_radius_m: f64) -> Result<f64> {
    positive("mean_radius_m", mean_radius_m)?;
    positive("max_radius_m", max_radius_m)?;
    ordered("mean_radius_m", mean_radius_m, "max_radius_m", max_radius_m)?;
    let q = mean_radius_m / (1.5 * max_radius_m - mean_radius_m);
    let x = 2.0 * q / (1.0 + (1.0 + 4.0 * q).sqrt());
    Ok((x * max_radius_m).min(max_radius_m))
}

/// Grain sizes implied by a target strength (§6: 25 Pa → 12.5 µm mean size, ~8 µm minimum size).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct GrainSizeForStrength {
    /// Target strength (Pa).
    pub strength_pa: f64,
    /// s_yy used (N/m).
    pub s_yy_n_per_m: f64,
    /// Largest grain radius r1 assumed for the exact inversion (m).
    pub max_radius_m: f64,
    /// Mean radius r̄ = s_yy/σ (m).
    pub mean_radius_m: f64,
    /// Mean diameter 2 r̄ (m) — the paper's "mean particle size".
    pub mean_diameter_m: f64,
    /// Exact r0 from the Appendix mean with the given r1 (m).
    pub min_radius_exact_m: f64,
    /// r0 ≪ r1 limit, r̄ / 1.5 (m).
    pub min_radius_limit_m: f64,
    /// 2 r0 (exact) (m) — the paper's "minimum grain size".
    pub min_diameter_exact_m: f64,
}

/// Inverts the empirical law for a target strength and a d^-3 distribution with largest radius r1.
pub fn grain_size_for_strength(
    s_yy_n_per_m: f64,
    strength_pa: f64,
    max_radius_m: f64,
) -> Result<GrainSizeForStrength> {
    let mean = mean_radius_for_strength_m(s_yy_n_per_m, strength_pa)?;
    let r0 = min_radius_for_mean_m(mean, max_radius_m)?;
    Ok(GrainSizeForStrength {
        strength_pa,
        s_yy_n_per_m,
        max_radius_m,
        mean_radius_m: mean,
        mean_diameter_m: 2.0 * mean,
        min_radius_exact_m: r0,
        min_radius_limit_m: mean / 1.5,
        min_diameter_exact_m: 2.0 * r0,
    })
}

/// Effective bridge area between two boulders, the harmonic mean of their projected areas:
/// A_eff = 2/(1/(πR1²) + 1/(πR2²)) (§4.4). Evaluated as 2π a²/(1 + (a/b)²), a = min, b = max,
/// which tends to 2πR1² for R2 ≫ R1 and equals πR² for R1 = R2.
pub fn effective_area_m2(radius_1_m: f64, radius_2_m: f64) -> Result<f64> {
    positive("radius_1_m", radius_1_m)?;
    positive("radius_2_m", radius_2_m)?;
    let (a, b) = if radius_1_m <= radius_2_m {
        (radius_1_m, radius_2_m)
    } else {
        (radius_2_m, radius_1_m)
    };
    let q = a / b;
    Ok(2.0 * std::f64::consts::PI * a * a / (1.0 + q * q))
}

/// Net cohesive force between two boulders, F_c = A_eff s_yy / r̄_p (Eq. net-cohesion) (N).
pub fn net_cohesive_force_n(
    radius_1_m: f64,
    radius_2_m: f64,
    s_yy_n_per_m: f64,
    mean_grain_radius_m: f64,
) -> Result<f64> {
    let area = effective_area_m2(radius_1_m, radius_2_m)?;
    Ok(area * yield_strength_pa(s_yy_n_per_m, mean_grain_radius_m)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::size_distribution::CubicDistribution;
    use crate::test_util::{rel, simpson};
    use std::f64::consts::PI;

    fn paper_ideal() -> f64 {
        ideal_strength_coefficient(
            PAPER_HAMAKER_N_PER_M,
            PAPER_COORDINATION_NUMBER,
            PAPER_PACKING_FRACTION,
        )
        .unwrap()
    }

    #[test]
    fn ideal_law_reproduces_numeric_sigma() {
        // 0.125 × 0.036 × 4.5 × 0.55 = 0.0111375 ("0.011").
        assert!(rel(paper_ideal(), 0.0111375) < 1e-14);
        // "micron radius grains ... over 11 kPa", "100 micron grains ... over 100 Pa".
        assert!(yield_strength_pa(paper_ideal(), 1e-6).unwrap() > 11e3);
        assert!(yield_strength_pa(paper_ideal(), 1e-4).unwrap() > 100.0);
    }

    #[test]
    fn projection_factor_is_mean_of_cosine() {
        let theta = PAPER_PROJECTION_HALF_ANGLE_RAD;
        let f = projection_factor(theta).unwrap();
        assert!(rel(f, 3.0 / PI * (PI / 3.0).sin()) < 1e-15);
        let numeric = simpson(f64::cos, -theta, theta, 2000) / (2.0 * theta);
        assert!(rel(f, numeric) < 1e-12);
        assert!(projection_factor(4.0).is_err());
    }

    #[test]
    fn correction_product_is_not_the_printed_value() {
        let c = correction_comparison(
            paper_ideal(),
            PAPER_TENSION_FRACTION,
            PAPER_PROJECTION_HALF_ANGLE_RAD,
            PAPER_FORCE_RATIO,
            PAPER_S_YY_N_PER_M,
        )
        .unwrap();
        let expected = 0.0111375 * 0.6 * (1.5 * 3f64.sqrt() / PI) / 11.25;
        assert!(rel(c.corrected_s_n_per_m, expected) < 1e-14);
        assert!((c.corrected_s_n_per_m - 4.91e-4).abs() < 0.01e-4);
        assert!(c.corrected_over_printed > 3.0 && c.corrected_over_printed < 3.3);
    }

    #[test]
    fn empirical_law_matches_simulation_and_grain_size_predictions() {
        // r̄ = 1.25 cm → 0.0125 Pa (paper: simulations found 0.012 Pa).
        let s = yield_strength_pa(PAPER_S_YY_N_PER_M, 1.25e-2).unwrap();
        assert!(rel(s, 0.01248) < 1e-12);
        // Diameters 1, 10, 100 µm → ~300, 30, 3 Pa (exactly 312, 31.2, 3.12).
        for &(d, p) in &[(1e-6, 312.0), (1e-5, 31.2), (1e-4, 3.12)] {
            assert!(
                rel(
                    strength_for_grain_diameter_pa(PAPER_S_YY_N_PER_M, d).unwrap(),
                    p
                ) < 1e-12
            );
        }
    }

    #[test]
    fn inverse_for_25_pa_gives_paper_sizes() {
        let g = grain_size_for_strength(PAPER_S_YY_N_PER_M, 25.0, 20.0).unwrap();
        assert!(rel(g.mean_diameter_m, 12.48e-6) < 1e-12); // "12.5 microns"
        assert!(rel(g.min_radius_limit_m, 6.24e-6 / 1.5) < 1e-12);
        assert!((2.0 * g.min_radius_exact_m - 8.32e-6).abs() < 1e-9); // "~8 microns"
                                                                      // Exact r0 reproduces the target mean through the Appendix formula.
        let d = CubicDistribution::new(g.min_radius_exact_m, 20.0, 1.0).unwrap();
        assert!(rel(d.mean_radius_m(), g.mean_radius_m) < 1e-13);
    }

    #[test]
    fn min_radius_inverts_the_appendix_mean_everywhere() {
        for &(r0, r1) in &[
            (1e-9, 1.0),
            (0.1, 1.0),
            (0.5, 1.0),
            (0.999, 1.0),
            (1.0, 1.0),
        ] {
            let mean = CubicDistribution::new(r0, r1, 1.0).unwrap().mean_radius_m();
            let back = min_radius_for_mean_m(mean, r1).unwrap();
            assert!(rel(back, r0) < 1e-12, "{r0}: {back}");
        }
        assert!(min_radius_for_mean_m(2.0, 1.0).is_err());
    }

    #[test]
    fn effective_area_limits() {
        let r = 4.25;
        assert!(rel(effective_area_m2(r, r).unwrap(), PI * r * r) < 1e-15);
        assert!(rel(effective_area_m2(1.0, 1e8).unwrap(), 2.0 * PI) < 1e-15);
        assert_eq!(
            effective_area_m2(2.0, 3.0).unwrap(),
            effective_area_m2(3.0, 2.0).unwrap()
        );
        let harmonic = 2.0 / (1.0 / (PI * 4.0) + 1.0 / (PI * 9.0));
        assert!(rel(effective_area_m2(2.0, 3.0).unwrap(), harmonic) < 1e-14);
        let f = net_cohesive_force_n(2.0, 3.0, 1.56e-4, 1e-5).unwrap();
        assert!(rel(f, 2.0 * PI * 4.0 * 9.0 / 13.0 * 1.56e-4 / 1e-5) < 1e-14);
        assert!(effective_area_m2(-1.0, 1.0)
            .unwrap_err()
            .to_string()
            .contains("radius_1_m"));
    }

    /// The size-independent law meets the paper's at the reference radius over the reduction,
    /// falls as 1/r̄², and inverts.
    #[test]
    fn the_size_independent_law() {
        let (s_yy, r_ref, k) = (1.56e-4, 0.5e-6, 100.0);
        let smooth = |r: f64| yield_strength_pa(s_yy, r).unwrap();
        let rough = |r: f64| size_independent_strength_pa(s_yy, r, r_ref, k).unwrap();
        assert!((rough(r_ref) * k / smooth(r_ref) - 1.0).abs() < 1e-12);
        assert!((rough(2.0 * r_ref) / rough(r_ref) - 0.25).abs() < 1e-12);
        let r = size_independent_radius_for_strength_m(s_yy, 25.0, r_ref, k).unwrap();
        assert!((rough(r) / 25.0 - 1.0).abs() < 1e-12);
    }
}
