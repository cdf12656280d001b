//! Gravitational coefficients of a homogeneous ellipsoid (§5.1), via Carlson's symmetric integral R_D.
//!
//! ω_α² = 2πGρ αβγ ∫0^∞ dv / ((α²+v) √((α²+v)(β²+v)(γ²+v))) and permutations. Since
//! R_D(x, y, z) = (3/2) ∫0^∞ dt / ((t+z) √((t+x)(t+y)(t+z))), the integral is (2/3) R_D(β², γ², α²).
//! In Chandrasekhar's normalisation A_i = αβγ ∫ dv/((a_i²+v)Δ), so ω_i² = 2πGρ A_i and Σ A_i = 2.

use serde::Serialize;

use crate::error::{non_negative, ordered, positive, AnalyticError, Result};
use crate::G_SI;

/// Carlson's symmetric elliptic integral of the second kind R_D(x, y, z), by the duplication
/// algorithm of Carlson (1995, Numer. Algorithms 10, 13–26) with its fifth-order series, relative
/// error ~1e-16. Requires x, y >= 0 with x + y > 0, and z > 0.
pub fn carlson_rd(x: f64, y: f64, z: f64) -> Result<f64> {
    carlson_rd_with_tolerance(x, y, z, RD_TOLERANCE)
}

/// The stopping tolerance of [`carlson_rd`]: Carlson's relative-error bound r, ~1e-16 (machine ε).
pub const RD_TOLERANCE: f64 = 1e-16;

/// [`carlson_rd`] with Carlson's stopping tolerance r in (0, 0.5]: the duplication stops when
/// 4^-m Q < |A_m| with Q = (r/4)^(-1/6) max|A_0 − x_i|, which bounds the relative error by about r
/// (the accuracy study sets error against cost with it).
pub fn carlson_rd_with_tolerance(x: f64, y: f64, z: f64, tolerance: f64) -> Result<f64> {
    if !(tolerance > 0.0 && tolerance <= 0.5) {
        return Err(AnalyticError::OutOfRange {
            name: "tolerance",
            value: tolerance,
            allowed: "(0, 0.5]",
        });
    }
    non_negative("x", x)?;
    non_negative("y", y)?;
    positive("z", z)?;
    if x + y == 0.0 {
        return Err(AnalyticError::OutOfRange {
            name: "x",
            value: x,
            allowed: "x + y > 0 (at most one of x, y may be zero)",
        });
    }
    let a0 = (x + 3.0 * z + y) / 5.0;
    let q =
        (tolerance / 4.0).powf(-1.0 / 6.0) * (a0 - x).abs().max((a0 - y).abs()).max((a0 - z).abs());
    let (mut xm, mut ym, mut zm, mut am) = (x, y, z, a0);
    let mut pow4 = 1.0; // 4^{-m}
    let mut sum = 0.0;
    while pow4 * q >= am.abs() {
        let (sx, sy, sz) = (xm.sqrt(), ym.sqrt(), zm.sqrt());
        let lambda = sx * sy + sx * sz + sy * sz;
        sum += pow4 / (sz * (zm + lambda));
        xm = 0.25 * (xm + lambda);
        ym = 0.25 * (ym + lambda);
        zm = 0.25 * (zm + lambda);
        am = 0.25 * (am + lambda);
        pow4 *= 0.25;
    }
    let xx = (a0 - x) * pow4 / am;
    let yy = (a0 - y) * pow4 / am;
    let zz = -(xx + yy) / 3.0;
    let xy = xx * yy;
    let z2 = zz * zz;
    let e2 = xy - 6.0 * z2;
    let e3 = (3.0 * xy - 8.0 * z2) * zz;
    let e4 = 3.0 * (xy - z2) * z2;
    let e5 = xy * z2 * zz;
    let series = 1.0 - 3.0 * e2 / 14.0 + e3 / 6.0 + 9.0 * e2 * e2 / 88.0
        - 3.0 * e4 / 22.0
        - 9.0 * e2 * e3 / 52.0
        + 3.0 * e5 / 26.0;
    Ok(pow4 * series / (am * am.sqrt()) + 3.0 * sum)
}

/// A homogeneous ellipsoid with semi-axes α >= β >= γ > 0 (m), spinning about the γ axis.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Ellipsoid {
    /// Longest semi-axis α (m).
    pub alpha_m: f64,
    /// Intermediate semi-axis β (m).
    pub beta_m: f64,
    /// Shortest semi-axis γ (m), the spin axis.
    pub gamma_m: f64,
}

/// ω_α², ω_β², ω_γ² (s⁻²) of an ellipsoid of given density.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct GravityCoefficients {
    /// ω_α² (s⁻²): spin at which gravity balances centrifugal acceleration along α.
    pub omega_alpha_sq: f64,
    /// ω_β² (s⁻²).
    pub omega_beta_sq: f64,
    /// ω_γ² (s⁻²).
    pub omega_gamma_sq: f64,
}

impl Ellipsoid {
    /// Validates α >= β >= γ > 0.
    pub fn new(alpha_m: f64, beta_m: f64, gamma_m: f64) -> Result<Self> {
        positive("alpha_m", alpha_m)?;
        positive("beta_m", beta_m)?;
        positive("gamma_m", gamma_m)?;
        ordered("beta_m", beta_m, "alpha_m", alpha_m)?;
        ordered("gamma_m", gamma_m, "beta_m", beta_m)?;
        Ok(Self {
            alpha_m,
            beta_m,
            gamma_m,
        })
    }

    /// A sphere of the given radius.
    pub fn sphere(radius_m: f64) -> Result<Self> {
        Self::new(radius_m, radius_m, radius_m)
    }

    /// Chandrasekhar's index symbols [A_α, A_β, A_γ] (dimensionless, Σ = 2), computed with axes
    /// scaled by α (R_D is homogeneous of degree −3/2) so any aspect ratio is safe.
    pub fn index_symbols(&self) -> [f64; 3] {
        self.index_symbols_with_tolerance(RD_TOLERANCE)
    }

    /// [`Ellipsoid::index_symbols`] with R_D's stopping tolerance `tolerance` (see
    /// [`carlson_rd_with_tolerance`]; an invalid tolerance gives NaN).
    pub fn index_symbols_with_tolerance(&self, tolerance: f64) -> [f64; 3] {
        let b = self.beta_m / self.alpha_m;
        let c = self.gamma_m / self.alpha_m;
        let (a2, b2, c2) = (1.0, b * b, c * c);
        let pre = b * c * 2.0 / 3.0;
        // Domains are valid by construction (all squares > 0); only a bad tolerance fails.
        let rd = |x: f64, y: f64, z: f64| {
            carlson_rd_with_tolerance(x, y, z, tolerance).unwrap_or(f64::NAN)
        };
        [
            pre * rd(b2, c2, a2),
            pre * rd(a2, c2, b2),
            pre * rd(a2, b2, c2),
        ]
    }

    /// The paper's ω_α², ω_β², ω_γ² = 2πGρ A_i.
    pub fn gravity_coefficients(&self, density_kg_m3: f64) -> Result<GravityCoefficients> {
        positive("density_kg_m3", density_kg_m3)?;
        let k = 2.0 * std::f64::consts::PI * G_SI * density_kg_m3;
        let [a, b, c] = self.index_symbols();
        Ok(GravityCoefficients {
            omega_alpha_sq: k * a,
            omega_beta_sq: k * b,
            omega_gamma_sq: k * c,
        })
    }
}

/// ω² at which a sphere's surface gravity equals centrifugal acceleration: (4/3)πGρ (s⁻²).
pub fn sphere_omega_sq(density_kg_m3: f64) -> Result<f64> {
    positive("density_kg_m3", density_kg_m3)?;
    Ok(4.0 / 3.0 * std::f64::consts::PI * G_SI * density_kg_m3)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::{rel, simpson};
    use std::f64::consts::PI;

    #[test]
    fn rd_tolerance_bounds_the_error_and_the_default_is_carlson_rd_bit_for_bit() {
        for (x, y, z) in [(0.0, 2.0, 1.0), (1.0, 0.3, 0.05), (0.49, 1.0, 2.5)] {
            let exact = carlson_rd(x, y, z).unwrap();
            let same = carlson_rd_with_tolerance(x, y, z, RD_TOLERANCE).unwrap();
            assert_eq!(exact.to_bits(), same.to_bits());
            for tol in [1e-2, 1e-4, 1e-8, 1e-12] {
                let v = carlson_rd_with_tolerance(x, y, z, tol).unwrap();
                assert!(
                    rel(v, exact) <= tol,
                    "R_D({x},{y},{z}) at r = {tol}: {}",
                    rel(v, exact)
                );
            }
        }
        assert!(carlson_rd_with_tolerance(1.0, 1.0, 1.0, 0.0).is_err());
        assert!(carlson_rd_with_tolerance(1.0, 1.0, 1.0, 0.6).is_err());
    }

    #[test]
    fn carlson_rd_reference_values() {
        // Carlson (1995) Table values.
        assert!(rel(carlson_rd(0.0, 2.0, 1.0).unwrap(), 1.797_210_352_103_4) < 1e-13);
        assert!(rel(carlson_rd(2.0, 3.0, 4.0).unwrap(), 0.165_105_272_942_61) < 1e-13);
        for &x in &[1e-6, 1.0, 7.5, 1e8] {
            assert!(rel(carlson_rd(x, x, x).unwrap(), x.powf(-1.5)) < 1e-14);
        }
        // R_D(x, y, z) symmetric in x, y.
        let swapped = carlson_rd(3.0, 2.0, 4.0).unwrap();
        assert!(rel(carlson_rd(2.0, 3.0, 4.0).unwrap(), swapped) < 1e-15);
        assert!(carlson_rd(0.0, 0.0, 1.0).is_err());
        assert!(carlson_rd(1.0, 1.0, 0.0).is_err());
    }

    #[test]
    fn sphere_gives_four_thirds_pi_g_rho() {
        let g = Ellipsoid::sphere(123.0)
            .unwrap()
            .gravity_coefficients(2100.0)
            .unwrap();
        let w = 4.0 / 3.0 * PI * G_SI * 2100.0;
        for v in [g.omega_alpha_sq, g.omega_beta_sq, g.omega_gamma_sq] {
            assert!(rel(v, w) < 1e-14);
        }
        assert!(rel(sphere_omega_sq(2100.0).unwrap(), w) < 1e-15);
    }

    #[test]
    fn oblate_spheroid_matches_maclaurin_index_symbols() {
        for &c in &[0.9, 0.5, 0.1, 1e-3] {
            // Written with c = √(1−e²) and asin e = acos c so the reference itself is accurate.
            let e2: f64 = (1.0 - c) * (1.0 + c);
            let e = e2.sqrt();
            let a1 = c * c.acos() / (e2 * e) - c * c / e2;
            let a3 = 2.0 / e2 - 2.0 * c * c.acos() / (e2 * e);
            let [x, y, z] = Ellipsoid::new(1.0, 1.0, c).unwrap().index_symbols();
            assert!(rel(x, a1) < 1e-11, "c = {c}");
            assert!(rel(y, a1) < 1e-11);
            assert!(rel(z, a3) < 1e-11);
        }
    }

    #[test]
    fn prolate_spheroid_matches_closed_form() {
        for &b in &[0.9, 0.5, 0.1, 1e-3] {
            // 1 − e² = b², ln((1+e)/(1−e)) = 2 ln((1+e)/b).
            let e2: f64 = (1.0 - b) * (1.0 + b);
            let e = e2.sqrt();
            let l = 2.0 * ((1.0 + e) / b).ln();
            let a1 = b * b / (e2 * e) * (l - 2.0 * e);
            let a2 = 1.0 / e2 - b * b / (2.0 * e2 * e) * l;
            let [x, y, z] = Ellipsoid::new(1.0, b, b).unwrap().index_symbols();
            assert!(rel(x, a1) < 1e-9, "b = {b}: {x} vs {a1}");
            assert!(rel(y, a2) < 1e-11);
            assert!(rel(z, a2) < 1e-11);
        }
    }

    /// αβγ ∫0^∞ dv/((a_i²+v)√(Π(a_j²+v))) by Simpson after v = s t²/(1−t)², which makes the
    /// integrand smooth on [0, 1].
    fn quadrature_index(axes: [f64; 3], i: usize) -> f64 {
        let s = axes[0] * axes[0];
        let f = |t: f64| {
            if t >= 1.0 {
                return 0.0;
            }
            let v = s * t * t / ((1.0 - t) * (1.0 - t));
            let dv = 2.0 * s * t / (1.0 - t).powi(3);
            let d: f64 = axes.iter().map(|a| a * a + v).product();
            dv / ((axes[i] * axes[i] + v) * d.sqrt())
        };
        axes[0] * axes[1] * axes[2] * simpson(f, 0.0, 1.0, 20_000)
    }

    #[test]
    fn triaxial_matches_direct_quadrature_and_sums_to_two() {
        for axes in [[3.0, 2.0, 1.0], [10.0, 4.0, 0.5], [1.0, 0.99, 0.3]] {
            let body = Ellipsoid::new(axes[0], axes[1], axes[2]).unwrap();
            let idx = body.index_symbols();
            for (i, &v) in idx.iter().enumerate() {
                let q = quadrature_index(axes, i);
                assert!(rel(v, q) < 1e-9, "{axes:?} {i}: {v} vs {q}");
            }
            assert!((idx.iter().sum::<f64>() - 2.0).abs() < 1e-13);
            // ω_α² < ω_β² < ω_γ² for α > β > γ (§5.1).
            assert!(idx[0] < idx[1] && idx[1] < idx[2]);
            let g = body.gravity_coefficients(2000.0).unwrap();
            assert!(rel(g.omega_alpha_sq, 2.0 * PI * G_SI * 2000.0 * idx[0]) < 1e-15);
        }
    }

    #[test]
    fn invalid_axes_are_rejected() {
        let e = Ellipsoid::new(1.0, 2.0, 0.5).unwrap_err();
        assert!(e.to_string().contains("beta_m"));
        assert!(Ellipsoid::new(1.0, 0.5, 0.7).is_err());
        assert!(Ellipsoid::new(1.0, 1.0, 0.0).is_err());
        assert!(Ellipsoid::sphere(1.0)
            .unwrap()
            .gravity_coefficients(-1.0)
            .is_err());
    }
}
