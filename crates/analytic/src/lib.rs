//! Closed-form models of Sánchez & Scheeres (2014), "The Strength of Regolith and Rubble Pile
//! Asteroids". Pure functions: no I/O, no plotting; result structs derive `Serialize` for snapshots.
//! SI units throughout; friction angles in degrees at the API boundary; every physical input is
//! validated and bad input returns [`AnalyticError`] naming the argument and its allowed range.
//!
//! Paper equation → function:
//!
//! | Paper | Function |
//! |---|---|
//! | App. N(r) = N1 (r1/r)³, n(r), n̄(r) | [`size_distribution::CubicDistribution`] (`number_density`, `normalized_density`, `total_number`) |
//! | App. mean radius r̄ = 1.5 r1 r0 (r1+r0)/(r1²+r1r0+r0²) | [`size_distribution::CubicDistribution::mean_radius_m`] |
//! | App. SA_T = 12π N1 r1² (r1/r0 − 1) | [`size_distribution::CubicDistribution::total_surface_area_m2`] |
//! | App. r_H = 2 r0 r1/(r0+r1) | [`size_distribution::CubicDistribution::half_area_radius_m`] |
//! | App. area ratio (r_C/r0 − 1)/(1 − r_C/r1) | [`size_distribution::CubicDistribution::surface_area_ratio`] |
//! | App. V_T = 4π N1 r1³ ln(r1/r0), r_half = √(r0 r1) | [`size_distribution::CubicDistribution::total_volume_m3`], `half_volume_radius_m` |
//! | App. largest grain (1/(3N1))(R/r1)³ = ln(r1/r0), with φ | [`size_distribution::largest_grain_radius_m`] |
//! | §2.3 coating layers N_o/N_1 = R/ΔR; worked numbers | [`size_distribution::coating_layers`], [`size_distribution::section_2_3`] |
//! | Fig. 2 ideal weight fractions | [`size_distribution::weight_fraction_finer`], [`size_distribution::fig2_ideal_curves`] |
//! | §3.2 s_Y = 0.125 A_h C# φ, σ_Y = s_Y/r̄ (Eq. numeric-sigma) | [`strength::ideal_strength_coefficient`], [`strength::yield_strength_pa`] |
//! | §4.3 correction factors, σ = 1.56e-4/r̄ | [`strength::correction_comparison`], [`strength::projection_factor`] |
//! | §5/§6 grain-size predictions and inverse (25 Pa → 12.5 µm, ~8 µm) | [`strength::strength_for_grain_diameter_pa`], [`strength::grain_size_for_strength`], [`strength::min_radius_for_mean_m`] |
//! | §4.4 A_eff and Eq. net-cohesion | [`strength::effective_area_m2`], [`strength::net_cohesive_force_n`] |
//! | Table 1 | [`table1::table1_rows`], [`table1::aggregate_surface_weight`] |
//! | §5.1 ω_α², ω_β², ω_γ² | [`ellipsoid::Ellipsoid::gravity_coefficients`] (via [`ellipsoid::carlson_rd`]) |
//! | §5.1 σ_x, σ_y, σ_z | [`failure::principal_stresses`] |
//! | §5.2 √J2, Drucker–Prager | [`failure::von_mises_sqrt_j2`], [`failure::drucker_prager`] |
//! | §5.2–5.3 elongate / oblate / conservative spin limits | [`failure::failure_spin_sq`], [`failure::spin_limit_period_h`], [`failure::spin_limit_curve`], [`failure::ellipsoid_spin_limit_period_h`] |
//! | §5.3 shape ratio 3(1+sinφ)/(3+sinφ); §6 "factor 0.8 and 0.7" | [`failure::shape_ratio_elongate_over_oblate`], [`failure::strength_reduction_factor`] |
//! | §6.1 binary escape cut-off (criterion not stated in the paper; see [`failure::ESCAPE_RATIO`]) | [`failure::escape_cutoff_diameter_m`], [`failure::implied_escape_ratio`] |
//! | §6.4 2008 TC3 required strength | [`failure::required_strength_pa`] |

pub mod ellipsoid;
pub mod error;
pub mod failure;
pub mod size_distribution;
pub mod strength;
pub mod table1;

pub use error::{AnalyticError, Result};

/// Newtonian constant of gravitation, CODATA 2018 (m³ kg⁻¹ s⁻²).
pub const G_SI: f64 = 6.674_30e-11;

/// `n >= 2` log-spaced points from `lo` to `hi` (both > 0), with both end points exact.
pub(crate) fn log_space(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    let (a, b) = (lo.ln(), hi.ln());
    (0..n)
        .map(|i| {
            if i == 0 {
                lo
            } else if i == n - 1 {
                hi
            } else {
                (a + (b - a) * i as f64 / (n - 1) as f64).exp()
            }
        })
        .collect()
}

/// Composite Simpson quadrature: the independent check of the closed forms (the tests) and the
/// accuracy study's quadrature axis (error against interval count and time).
pub mod quadrature {
    /// Composite Simpson rule with `n` (even, ≥ 2) intervals.
    pub fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
        assert!(
            n >= 2 && n.is_multiple_of(2),
            "Simpson needs an even n ≥ 2, got {n}"
        );
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for i in 1..n {
            let x = a + h * i as f64;
            s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(x);
        }
        s * h / 3.0
    }

    /// ∫_lo^hi f(r) dr evaluated in u = ln r (well resolved over many decades).
    pub fn log_simpson(f: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> f64 {
        simpson(|u| f(u.exp()) * u.exp(), lo.ln(), hi.ln(), n)
    }
}

#[cfg(test)]
pub(crate) mod test_util {
    pub use crate::quadrature::{log_simpson, simpson};

    /// Relative difference.
    pub fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_space_hits_end_points_and_is_geometric() {
        let v = log_space(1e-5, 1e-3, 3);
        assert_eq!(v[0], 1e-5);
        assert_eq!(v[2], 1e-3);
        assert!((v[1] - 1e-4).abs() < 1e-18);
    }
}
