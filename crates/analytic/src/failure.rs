//! Stress, Drucker–Prager failure and spin limits of a cohesive rubble pile (§5), the binary escape
//! cut-off (§6.1) and the strength needed by a fast rotator (§6.4, 2008 TC3).
//!
//! Sign convention (Holsapple's): tension positive, so σ_x > 0 once ω > ω_α.

use serde::Serialize;

use crate::ellipsoid::{sphere_omega_sq, Ellipsoid};
use crate::error::{
    finite, friction_sine, non_negative, ordered, point_count, positive, AnalyticError, Result,
};
use crate::log_space;

/// Principal stresses (Pa) at one interior point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PrincipalStresses {
    /// σ_x along α (Pa).
    pub sigma_x_pa: f64,
    /// σ_y along β (Pa).
    pub sigma_y_pa: f64,
    /// σ_z along γ, the spin axis (Pa).
    pub sigma_z_pa: f64,
}

/// Holsapple's elastic principal stresses of a spinning self-gravitating ellipsoid (§5.1):
/// σ_x = −ρ/2 (ω_α² − ω²) α² 𝓔, σ_y = −ρ/2 (ω_β² − ω²) β² 𝓔, σ_z = −ρ/2 ω_γ² γ² 𝓔,
/// 𝓔 = 1 − (x/α)² − (y/β)² − (z/γ)², for a point inside the body (𝓔 >= 0).
pub fn principal_stresses(
    body: &Ellipsoid,
    density_kg_m3: f64,
    spin_rad_s: f64,
    point_m: [f64; 3],
) -> Result<PrincipalStresses> {
    let g = body.gravity_coefficients(density_kg_m3)?;
    finite("spin_rad_s", spin_rad_s)?;
    for &c in &point_m {
        finite("point_m", c)?;
    }
    let e = 1.0
        - (point_m[0] / body.alpha_m).powi(2)
        - (point_m[1] / body.beta_m).powi(2)
        - (point_m[2] / body.gamma_m).powi(2);
    if e < 0.0 {
        return Err(AnalyticError::OutOfRange {
            name: "point_m",
            value: e,
            allowed: "a point inside the ellipsoid (1 − Σ(x_i/a_i)² >= 0)",
        });
    }
    let w2 = spin_rad_s * spin_rad_s;
    let h = -0.5 * density_kg_m3 * e;
    Ok(PrincipalStresses {
        sigma_x_pa: h * (g.omega_alpha_sq - w2) * body.alpha_m.powi(2),
        sigma_y_pa: h * (g.omega_beta_sq - w2) * body.beta_m.powi(2),
        sigma_z_pa: h * g.omega_gamma_sq * body.gamma_m.powi(2),
    })
}

/// von Mises stress √J2 = √((σx−σy)² + (σy−σz)² + (σz−σx)²)/√6 (Pa).
pub fn von_mises_sqrt_j2(s: &PrincipalStresses) -> f64 {
    let (a, b, c) = (s.sigma_x_pa, s.sigma_y_pa, s.sigma_z_pa);
    (((a - b).powi(2) + (b - c).powi(2) + (c - a).powi(2)) / 6.0).sqrt()
}

/// Outcome of the Drucker–Prager check.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DruckerPragerCheck {
    /// √J2 (Pa).
    pub sqrt_j2_pa: f64,
    /// Right-hand side k − 2 sinφ/(√3(3 − sinφ)) (σx+σy+σz) (Pa).
    pub allowed_pa: f64,
    /// allowed − √J2 (Pa); >= 0 means stable.
    pub margin_pa: f64,
    /// margin >= 0.
    pub stable: bool,
}

/// Drucker–Prager criterion (tensile upper limit), √J2 <= k − 2 sinφ/(√3(3−sinφ)) I1, with
/// k = σ_Y/√3 (Desai & Siriwardane).
pub fn drucker_prager(
    stresses: &PrincipalStresses,
    strength_pa: f64,
    friction_angle_deg: f64,
) -> Result<DruckerPragerCheck> {
    non_negative("strength_pa", strength_pa)?;
    let s = friction_sine("friction_angle_deg", friction_angle_deg)?;
    let sqrt3 = 3f64.sqrt();
    let i1 = stresses.sigma_x_pa + stresses.sigma_y_pa + stresses.sigma_z_pa;
    let sqrt_j2 = von_mises_sqrt_j2(stresses);
    let allowed = strength_pa / sqrt3 - 2.0 * s / (sqrt3 * (3.0 - s)) * i1;
    let margin = allowed - sqrt_j2;
    Ok(DruckerPragerCheck {
        sqrt_j2_pa: sqrt_j2,
        allowed_pa: allowed,
        margin_pa: margin,
        stable: margin >= 0.0,
    })
}

/// Which closed-form spin limit of §5.2–5.3 to use (all at the body centre, 𝓔 = 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, serde::Deserialize)]
pub enum FailureModel {
    /// ω² <= ω_α² + (2/(ρα²)) ((3 − sinφ)/(3 + sinφ)) σ_Y (σ_x ≫ σ_y, σ_z).
    Elongate,
    /// ω² <= ω_α² + (2/(3ρα²)) ((3 − sinφ)/(1 + sinφ)) σ_Y (σ_x = σ_y ≫ σ_z).
    Oblate,
    /// ω² <= ω_α² + σ_Y/(ρα²): the elongate limit at φ = 90°; friction angle ignored. Used for
    /// the population figures.
    Conservative,
}

/// The cohesive term added to ω_α² by a failure model (s⁻²).
pub fn cohesive_spin_term(
    model: FailureModel,
    density_kg_m3: f64,
    alpha_m: f64,
    strength_pa: f64,
    friction_angle_deg: f64,
) -> Result<f64> {
    positive("density_kg_m3", density_kg_m3)?;
    positive("alpha_m", alpha_m)?;
    non_negative("strength_pa", strength_pa)?;
    let s = friction_sine("friction_angle_deg", friction_angle_deg)?;
    let base = strength_pa / (density_kg_m3 * alpha_m * alpha_m);
    Ok(match model {
        FailureModel::Elongate => 2.0 * (3.0 - s) / (3.0 + s) * base,
        FailureModel::Oblate => 2.0 / 3.0 * (3.0 - s) / (1.0 + s) * base,
        FailureModel::Conservative => base,
    })
}

/// Limiting ω² = ω_α² + cohesive term (s⁻²).
pub fn failure_spin_sq(
    model: FailureModel,
    omega_alpha_sq: f64,
    density_kg_m3: f64,
    alpha_m: f64,
    strength_pa: f64,
    friction_angle_deg: f64,
) -> Result<f64> {
    non_negative("omega_alpha_sq", omega_alpha_sq)?;
    Ok(omega_alpha_sq
        + cohesive_spin_term(
            model,
            density_kg_m3,
            alpha_m,
            strength_pa,
            friction_angle_deg,
        )?)
}

/// Holsapple's full Drucker–Prager spin limit of a triaxial ellipsoid: the largest ω² at which
/// the criterion holds at the body's centre (where 𝓔 = 1 and every stress is largest), with all
/// three principal stresses and the friction term, not the elongate or oblate approximations.
/// The margin k − c I1 − √J2 is concave in ω² (I1 is affine in it, √J2 the norm of an affine
/// map), so it crosses zero once: found by bisection to 1e-12 relative. `None` when the body
/// fails at rest (a cohesionless elongate body with too little friction).
pub fn full_drucker_prager_spin_sq(
    body: &Ellipsoid,
    density_kg_m3: f64,
    strength_pa: f64,
    friction_angle_deg: f64,
) -> Result<Option<f64>> {
    let margin = |w2: f64| -> Result<f64> {
        let s = principal_stresses(body, density_kg_m3, w2.sqrt(), [0.0; 3])?;
        Ok(drucker_prager(&s, strength_pa, friction_angle_deg)?.margin_pa)
    };
    if margin(0.0)? < 0.0 {
        return Ok(None);
    }
    // Bracket: double until the criterion fails (σ_x, σ_y grow as ω² while the confinement does
    // not, so it does).
    let mut hi = body
        .gravity_coefficients(density_kg_m3)?
        .omega_alpha_sq
        .max(1e-30);
    let mut lo = 0.0;
    let mut doublings = 0;
    while margin(hi)? >= 0.0 {
        lo = hi;
        hi *= 2.0;
        doublings += 1;
        if doublings > 2000 {
            return Err(AnalyticError::OutOfRange {
                name: "strength_pa",
                value: strength_pa,
                allowed: "a strength whose spin limit is finite",
            });
        }
    }
    while hi - lo > 1e-12 * hi {
        let mid = 0.5 * (lo + hi);
        if margin(mid)? >= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(Some(lo))
}

/// The least strength at which Holsapple's full Drucker–Prager limit
/// ([`full_drucker_prager_spin_sq`]) holds a body at `spin_rad_s`: 0 when friction and gravity
/// alone hold it. The limit grows with strength, so bisection (to 1e-9 relative) finds it.
pub fn full_drucker_prager_required_strength_pa(
    body: &Ellipsoid,
    density_kg_m3: f64,
    spin_rad_s: f64,
    friction_angle_deg: f64,
) -> Result<f64> {
    finite("spin_rad_s", spin_rad_s)?;
    let w2 = spin_rad_s * spin_rad_s;
    let holds = |strength: f64| -> Result<bool> {
        Ok(
            full_drucker_prager_spin_sq(body, density_kg_m3, strength, friction_angle_deg)?
                .is_some_and(|limit| limit >= w2),
        )
    };
    if holds(0.0)? {
        return Ok(0.0);
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while !holds(hi)? {
        lo = hi;
        hi *= 2.0;
        if hi > 1e15 {
            return Err(AnalyticError::OutOfRange {
                name: "spin_rad_s",
                value: spin_rad_s,
                allowed: "a spin some finite strength can hold",
            });
        }
    }
    while hi - lo > 1e-9 * hi {
        let mid = 0.5 * (lo + hi);
        if holds(mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(hi)
}

/// Ratio of the elongate over the oblate cohesive term, 3(1 + sinφ)/(3 + sinφ): 1 at 0°, 1.5 at 90°.
pub fn shape_ratio_elongate_over_oblate(friction_angle_deg: f64) -> Result<f64> {
    let s = friction_sine("friction_angle_deg", friction_angle_deg)?;
    Ok(3.0 * (1.0 + s) / (3.0 + s))
}

/// Factor by which the strength inferred from a given spin excess changes if the elongate model is
/// evaluated at φ instead of 90°: σ(φ)/σ(90°) = (3 + sinφ)/(2(3 − sinφ)). This is what the paper's
/// "factor 0.8 and 0.7 at 45° and 30°" refers to: 0.808 and exactly 0.7 (and 0.5 at 0°).
pub fn strength_reduction_factor(friction_angle_deg: f64) -> Result<f64> {
    let s = friction_sine("friction_angle_deg", friction_angle_deg)?;
    Ok((3.0 + s) / (2.0 * (3.0 - s)))
}

/// Failure spin period (h) of a sphere-like body of diameter D: α = D/2, ω_α² = (4/3)πGρ (a
/// sphere of the given bulk density, as for the population figures) plus the model's cohesive term.
pub fn spin_limit_period_h(
    diameter_m: f64,
    density_kg_m3: f64,
    strength_pa: f64,
    friction_angle_deg: f64,
    model: FailureModel,
) -> Result<f64> {
    positive("diameter_m", diameter_m)?;
    let w2 = failure_spin_sq(
        model,
        sphere_omega_sq(density_kg_m3)?,
        density_kg_m3,
        0.5 * diameter_m,
        strength_pa,
        friction_angle_deg,
    )?;
    Ok(2.0 * std::f64::consts::PI / w2.sqrt() / 3600.0)
}

/// Failure spin period (h) of a triaxial ellipsoid: α and ω_α² taken from the body itself
/// (Carlson R_D), plus the model's cohesive term. For a sphere this equals [`spin_limit_period_h`].
pub fn ellipsoid_spin_limit_period_h(
    body: &Ellipsoid,
    density_kg_m3: f64,
    strength_pa: f64,
    friction_angle_deg: f64,
    model: FailureModel,
) -> Result<f64> {
    let g = body.gravity_coefficients(density_kg_m3)?;
    let w2 = failure_spin_sq(
        model,
        g.omega_alpha_sq,
        density_kg_m3,
        body.alpha_m,
        strength_pa,
        friction_angle_deg,
    )?;
    Ok(2.0 * std::f64::consts::PI / w2.sqrt() / 3600.0)
}

/// Smallest diameter of the default spin-limit curve, 1 m.
pub const SPIN_CURVE_MIN_DIAMETER_M: f64 = 1.0;
/// Largest diameter of the default spin-limit curve, 100 km.
pub const SPIN_CURVE_MAX_DIAMETER_M: f64 = 1e5;

/// A sampled spin-limit curve P(D).
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct SpinLimitCurve {
    /// Strength (Pa).
    pub strength_pa: f64,
    /// Bulk density (kg/m³).
    pub density_kg_m3: f64,
    /// Friction angle (deg).
    pub friction_angle_deg: f64,
    /// Model used.
    pub model: FailureModel,
    /// Log-spaced diameters (m).
    pub diameter_m: Vec<f64>,
    /// Failure period at each diameter (h).
    pub period_h: Vec<f64>,
}

/// Samples [`spin_limit_period_h`] at `n_points` log-spaced diameters in [d_min, d_max].
pub fn spin_limit_curve(
    density_kg_m3: f64,
    strength_pa: f64,
    friction_angle_deg: f64,
    model: FailureModel,
    min_diameter_m: f64,
    max_diameter_m: f64,
    n_points: usize,
) -> Result<SpinLimitCurve> {
    point_count("n_points", n_points)?;
    positive("min_diameter_m", min_diameter_m)?;
    positive("max_diameter_m", max_diameter_m)?;
    ordered(
        "min_diameter_m",
        min_diameter_m,
        "max_diameter_m",
        max_diameter_m,
    )?;
    let diameter_m = log_space(min_diameter_m, max_diameter_m, n_points);
    let period_h = diameter_m
        .iter()
        .map(|&d| spin_limit_period_h(d, density_kg_m3, strength_pa, friction_angle_deg, model))
        .collect::<Result<Vec<_>>>()?;
    Ok(SpinLimitCurve {
        strength_pa,
        density_kg_m3,
        friction_angle_deg,
        model,
        diameter_m,
        period_h,
    })
}

/// Escape ratio k = ω_esc²/ω_α² adopted here: 2.
///
/// Why 2: a piece released from a body rotating at ω moves at v = ω r relative to the remainder;
/// it escapes if v² >= 2GM/r, while it was only just bound (zero-strength fission) at
/// v² = GM/r. For a test fragment on the equator of a sphere this is ω² >= 2GM/R³ = 2 ω_sph²; for a
/// contact pair of spheres separated by d it is ω² >= 2G M_tot/d³ = 2 ω_K², twice that pair's own
/// zero-strength (Keplerian-contact) spin. Either way escape needs twice the gravitational spin
/// limit ω_α² of the configuration, so with the paper's sphere model (ω_α² = ω_sph²) k = 2. Measured
/// instead against the parent sphere's ω_sph², an equal-halves contact pair gives only k = 0.5
/// ([`contact_pair_escape_ratio`]) < 1, i.e. every cohesive failure would escape and no cut-off
/// would exist, so that reading is not usable with the sphere failure model. Not tuned to the paper.
pub const ESCAPE_RATIO: f64 = 2.0;

/// ω_esc²/ω_sph²(primary) for a contact pair of spheres of radii r1 (primary) and r2 = q r1 of the
/// same density: 2(1 + q³)/(1 + q)³, running from 2 (q → 0, test fragment) to 0.5 (q = 1).
/// Exposition only: it shows what mass ratio a given implied escape ratio would correspond to.
pub fn contact_pair_escape_ratio(radius_ratio: f64) -> Result<f64> {
    positive("radius_ratio", radius_ratio)?;
    if radius_ratio > 1.0 {
        return Err(AnalyticError::OutOfRange {
            name: "radius_ratio",
            value: radius_ratio,
            allowed: "(0, 1] (secondary over primary radius)",
        });
    }
    let q = radius_ratio;
    Ok(2.0 * (1.0 + q * q * q) / (1.0 + q).powi(3))
}

/// The secondary-to-primary radius ratio q whose contact pair escapes at `escape_ratio` =
/// ω_esc²/ω_sph² ([`contact_pair_escape_ratio`], which falls monotonically from 2 at q → 0 to
/// 0.5 at q = 1); `None` outside (0.5, 2), where no pair of spheres escapes at that spin.
pub fn size_ratio_for_escape_ratio(escape_ratio: f64) -> Result<Option<f64>> {
    finite("escape_ratio", escape_ratio)?;
    if !(escape_ratio > 0.5 && escape_ratio < 2.0) {
        return Ok(None);
    }
    let (mut lo, mut hi) = (0.0f64, 1.0f64);
    while hi - lo > 1e-13 {
        let mid = 0.5 * (lo + hi);
        let k = if mid == 0.0 {
            2.0
        } else {
            contact_pair_escape_ratio(mid)?
        };
        if k > escape_ratio {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(Some(0.5 * (lo + hi)))
}

/// Escape spin ω_esc² = k ω_sph² (s⁻²) for a sphere of bulk density ρ; k > 1.
pub fn escape_spin_sq(density_kg_m3: f64, escape_ratio: f64) -> Result<f64> {
    check_escape_ratio(escape_ratio)?;
    Ok(escape_ratio * sphere_omega_sq(density_kg_m3)?)
}

/// Escape spin period (h), independent of size for the sphere model.
pub fn escape_period_h(density_kg_m3: f64, escape_ratio: f64) -> Result<f64> {
    Ok(2.0 * std::f64::consts::PI / escape_spin_sq(density_kg_m3, escape_ratio)?.sqrt() / 3600.0)
}

fn check_escape_ratio(escape_ratio: f64) -> Result<f64> {
    if escape_ratio.is_finite() && escape_ratio > 1.0 {
        Ok(escape_ratio)
    } else {
        Err(AnalyticError::OutOfRange {
            name: "escape_ratio",
            value: escape_ratio,
            allowed: "finite and > 1 (escape must need more spin than gravitational failure)",
        })
    }
}

/// Diameter (m) at which the conservative cohesive failure spin equals the escape spin:
/// α² = σ_Y/(ρ(ω_esc² − ω_α²)) = σ_Y/(ρ (k − 1) ω_sph²), D = 2α. Smaller bodies fail faster than
/// escape, so their fission products separate at once and cannot form binaries.
pub fn escape_cutoff_diameter_m(
    strength_pa: f64,
    density_kg_m3: f64,
    escape_ratio: f64,
) -> Result<f64> {
    non_negative("strength_pa", strength_pa)?;
    let w_sph = sphere_omega_sq(density_kg_m3)?;
    let k = check_escape_ratio(escape_ratio)?;
    Ok(2.0 * (strength_pa / (density_kg_m3 * (k - 1.0) * w_sph)).sqrt())
}

/// Escape ratio k = ω_esc²/ω_sph² that would put the cut-off of strength σ at diameter D:
/// k = 1 + σ/(ρ α² ω_sph²). Used to show what the paper's quoted cut-offs imply.
pub fn implied_escape_ratio(
    strength_pa: f64,
    density_kg_m3: f64,
    cutoff_diameter_m: f64,
) -> Result<f64> {
    non_negative("strength_pa", strength_pa)?;
    positive("cutoff_diameter_m", cutoff_diameter_m)?;
    let w_sph = sphere_omega_sq(density_kg_m3)?;
    let alpha = 0.5 * cutoff_diameter_m;
    Ok(1.0 + strength_pa / (density_kg_m3 * alpha * alpha * w_sph))
}

/// One quoted binary cut-off compared with this crate's escape criterion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CutoffComparison {
    /// Strength (Pa).
    pub strength_pa: f64,
    /// Cut-off diameter quoted by the paper (m), an input.
    pub quoted_diameter_m: f64,
    /// Cut-off diameter from [`escape_cutoff_diameter_m`] with the given escape ratio (m).
    pub computed_diameter_m: f64,
    /// Escape ratio that the quoted diameter implies, [`implied_escape_ratio`].
    pub implied_escape_ratio: f64,
}

/// Compares (strength, quoted cut-off diameter) pairs with the cut-offs from `escape_ratio`.
pub fn compare_cutoffs(
    quoted: &[(f64, f64)],
    density_kg_m3: f64,
    escape_ratio: f64,
) -> Result<Vec<CutoffComparison>> {
    quoted
        .iter()
        .map(|&(strength_pa, quoted_diameter_m)| {
            Ok(CutoffComparison {
                strength_pa,
                quoted_diameter_m,
                computed_diameter_m: escape_cutoff_diameter_m(
                    strength_pa,
                    density_kg_m3,
                    escape_ratio,
                )?,
                implied_escape_ratio: implied_escape_ratio(
                    strength_pa,
                    density_kg_m3,
                    quoted_diameter_m,
                )?,
            })
        })
        .collect()
}

/// The §6.1 cut-offs as quoted (strength Pa, diameter m) at ρ = 2.1 g/cm³: 1 Pa → 100 m,
/// 25 Pa → 400 m, weak lunar regolith 100 Pa → 800 m, strong 3 kPa → 4 km. Inputs for comparison.
pub const PAPER_QUOTED_CUTOFFS: [(f64, f64); 4] = [
    (1.0, 100.0),
    (25.0, 400.0),
    (100.0, 800.0),
    (3000.0, 4000.0),
];
/// Bulk density used for the paper's binary figure (kg/m³).
pub const PAPER_BINARY_DENSITY_KG_M3: f64 = 2100.0;

/// Strength a sphere-like body of diameter D spinning with period P needs under the conservative
/// model, σ_Y = ρ α² (ω² − ω_sph²), clamped at 0 for bodies below the gravitational limit (Pa).
pub fn required_strength_pa(diameter_m: f64, density_kg_m3: f64, period_s: f64) -> Result<f64> {
    positive("diameter_m", diameter_m)?;
    positive("period_s", period_s)?;
    let w_sph = sphere_omega_sq(density_kg_m3)?;
    let w = 2.0 * std::f64::consts::PI / period_s;
    let alpha = 0.5 * diameter_m;
    Ok((density_kg_m3 * alpha * alpha * (w * w - w_sph)).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::rel;
    use crate::G_SI;
    use std::f64::consts::PI;

    const RHO: f64 = 2100.0;

    #[test]
    fn sphere_stress_is_hydrostatic_at_rest() {
        let body = Ellipsoid::sphere(100.0).unwrap();
        let s = principal_stresses(&body, RHO, 0.0, [0.0; 3]).unwrap();
        let p = -0.5 * RHO * 4.0 / 3.0 * PI * G_SI * RHO * 1e4;
        for v in [s.sigma_x_pa, s.sigma_y_pa, s.sigma_z_pa] {
            assert!(rel(v, p) < 1e-14);
        }
        assert!(von_mises_sqrt_j2(&s) < 1e-12 * p.abs());
        // Stresses vanish at the surface (𝓔 = 0) and outside points are rejected.
        let s = principal_stresses(&body, RHO, 1e-3, [100.0, 0.0, 0.0]).unwrap();
        assert_eq!(s.sigma_x_pa, 0.0);
        assert!(principal_stresses(&body, RHO, 0.0, [101.0, 0.0, 0.0]).is_err());
    }

    #[test]
    fn elongate_body_orders_stresses_above_omega_alpha() {
        // §5.1: ω_α < ω_β < ω_γ ⇒ σ_x > σ_y > σ_z for non-zero spin.
        let body = Ellipsoid::new(300.0, 200.0, 150.0).unwrap();
        let g = body.gravity_coefficients(RHO).unwrap();
        let w = (1.2 * g.omega_alpha_sq).sqrt();
        let s = principal_stresses(&body, RHO, w, [0.0; 3]).unwrap();
        assert!(s.sigma_x_pa > 0.0, "tension along α beyond ω_α");
        assert!(s.sigma_x_pa > s.sigma_y_pa && s.sigma_y_pa > s.sigma_z_pa);
        // 𝓔 scaling: half-way out along α the stress is (1 − 1/4) of the centre value.
        let h = principal_stresses(&body, RHO, w, [150.0, 0.0, 0.0]).unwrap();
        assert!(rel(h.sigma_y_pa, 0.75 * s.sigma_y_pa) < 1e-14);
    }

    #[test]
    fn ellipsoid_period_reduces_to_sphere_and_is_slower_when_elongated() {
        let sphere = Ellipsoid::sphere(200.0).unwrap();
        for model in [
            FailureModel::Elongate,
            FailureModel::Oblate,
            FailureModel::Conservative,
        ] {
            let a = ellipsoid_spin_limit_period_h(&sphere, RHO, 25.0, 40.0, model).unwrap();
            let b = spin_limit_period_h(400.0, RHO, 25.0, 40.0, model).unwrap();
            assert!(rel(a, b) < 1e-13);
        }
        // Cohesionless elongated body: ω_α² < ω_sph², so the gravitational limit period is longer.
        let long = Ellipsoid::new(400.0, 200.0, 200.0).unwrap();
        let p_long =
            ellipsoid_spin_limit_period_h(&long, RHO, 0.0, 40.0, FailureModel::Elongate).unwrap();
        let p_sph =
            ellipsoid_spin_limit_period_h(&sphere, RHO, 0.0, 40.0, FailureModel::Elongate).unwrap();
        assert!(p_long > p_sph);
    }

    #[test]
    fn von_mises_of_uniaxial_is_sigma_over_root3() {
        let s = PrincipalStresses {
            sigma_x_pa: 6.0,
            sigma_y_pa: 0.0,
            sigma_z_pa: 0.0,
        };
        assert!(rel(von_mises_sqrt_j2(&s), 6.0 / 3f64.sqrt()) < 1e-15);
    }

    /// At each closed-form limit, the Drucker–Prager margin of the assumed stress state is zero.
    #[test]
    fn drucker_prager_boundary_equals_closed_form_limits() {
        let (alpha, sigma_y, w_a2) = (200.0, 25.0, 5e-7);
        for &phi in &[0.0, 30.0, 45.0, 90.0] {
            let w2 =
                failure_spin_sq(FailureModel::Elongate, w_a2, RHO, alpha, sigma_y, phi).unwrap();
            let sx = 0.5 * RHO * (w2 - w_a2) * alpha * alpha;
            let st = PrincipalStresses {
                sigma_x_pa: sx,
                sigma_y_pa: 0.0,
                sigma_z_pa: 0.0,
            };
            let c = drucker_prager(&st, sigma_y, phi).unwrap();
            assert!(
                c.margin_pa.abs() < 1e-12 * sigma_y,
                "elongate φ={phi}: {}",
                c.margin_pa
            );
            let w2 = failure_spin_sq(FailureModel::Oblate, w_a2, RHO, alpha, sigma_y, phi).unwrap();
            let sx = 0.5 * RHO * (w2 - w_a2) * alpha * alpha;
            let st = PrincipalStresses {
                sigma_x_pa: sx,
                sigma_y_pa: sx,
                sigma_z_pa: 0.0,
            };
            let c = drucker_prager(&st, sigma_y, phi).unwrap();
            assert!(
                c.margin_pa.abs() < 1e-12 * sigma_y,
                "oblate φ={phi}: {}",
                c.margin_pa
            );
            // A little more spin violates it.
            let st = PrincipalStresses {
                sigma_x_pa: 1.01 * sx,
                sigma_y_pa: 1.01 * sx,
                sigma_z_pa: 0.0,
            };
            assert!(!drucker_prager(&st, sigma_y, phi).unwrap().stable);
        }
    }

    /// The full limit reduces to the elongate closed form where σ_x dominates (a strong, long
    /// body), and a cohesionless body's limit comes from friction alone: none without it, higher
    /// with more.
    #[test]
    fn full_drucker_prager_limit_has_its_limits() {
        let rho = 2000.0;
        let long = Ellipsoid::new(100.0, 10.0, 10.0).unwrap();
        let w_alpha_sq = long.gravity_coefficients(rho).unwrap().omega_alpha_sq;
        for phi in [0.0, 30.0, 60.0] {
            let strength = 1e3 * rho * 100f64.powi(2) * w_alpha_sq; // ≫ the gravitational stress
            let full = full_drucker_prager_spin_sq(&long, rho, strength, phi)
                .unwrap()
                .unwrap();
            let closed = failure_spin_sq(
                FailureModel::Elongate,
                w_alpha_sq,
                rho,
                100.0,
                strength,
                phi,
            )
            .unwrap();
            assert!(
                (full / closed - 1.0).abs() < 0.02,
                "φ = {phi}: {full} vs {closed}"
            );
        }
        let sphere = Ellipsoid::sphere(100.0).unwrap();
        let at = |phi: f64| {
            full_drucker_prager_spin_sq(&sphere, rho, 0.0, phi)
                .unwrap()
                .unwrap_or(0.0)
        };
        let w_sph_sq = sphere_omega_sq(rho).unwrap();
        assert!(at(0.0) < 1e-9 * w_sph_sq, "{}", at(0.0));
        assert!(at(20.0) > 0.1 * w_sph_sq && at(40.0) > at(20.0) && at(90.0) > at(40.0));
        // More strength, a faster limit.
        let weak = full_drucker_prager_spin_sq(&sphere, rho, 1.0, 30.0)
            .unwrap()
            .unwrap();
        let strong = full_drucker_prager_spin_sq(&sphere, rho, 10.0, 30.0)
            .unwrap()
            .unwrap();
        assert!(strong > weak && weak > at(30.0));
        // An elongate cohesionless body with no friction fails at rest.
        assert!(full_drucker_prager_spin_sq(&long, rho, 0.0, 0.0)
            .unwrap()
            .is_none());
    }

    #[test]
    fn conservative_limit_is_elongate_at_90_degrees() {
        for &alpha in &[1.0, 300.0, 5e4] {
            let c = cohesive_spin_term(FailureModel::Conservative, RHO, alpha, 100.0, 0.0).unwrap();
            let e = cohesive_spin_term(FailureModel::Elongate, RHO, alpha, 100.0, 90.0).unwrap();
            assert!(rel(c, e) < 1e-15);
            // φ = 0 doubles the elongate term ("only by a factor of 2").
            let e0 = cohesive_spin_term(FailureModel::Elongate, RHO, alpha, 100.0, 0.0).unwrap();
            assert!(rel(e0, 2.0 * c) < 1e-15);
        }
    }

    #[test]
    fn shape_ratio_runs_from_one_to_one_and_a_half() {
        assert!(rel(shape_ratio_elongate_over_oblate(0.0).unwrap(), 1.0) < 1e-15);
        assert!(rel(shape_ratio_elongate_over_oblate(90.0).unwrap(), 1.5) < 1e-15);
        let v: Vec<f64> = (0..=90)
            .map(|d| shape_ratio_elongate_over_oblate(d as f64).unwrap())
            .collect();
        assert!(v.windows(2).all(|w| w[1] > w[0]));
        // Consistency with the two model terms themselves.
        let e = cohesive_spin_term(FailureModel::Elongate, RHO, 10.0, 1.0, 40.0).unwrap();
        let o = cohesive_spin_term(FailureModel::Oblate, RHO, 10.0, 1.0, 40.0).unwrap();
        assert!(rel(e / o, shape_ratio_elongate_over_oblate(40.0).unwrap()) < 1e-14);
        assert!(shape_ratio_elongate_over_oblate(91.0).is_err());
        assert!(shape_ratio_elongate_over_oblate(-1.0).is_err());
    }

    #[test]
    fn paper_factors_at_45_and_30_degrees() {
        let f45 = strength_reduction_factor(45.0).unwrap();
        let s = 0.5f64.sqrt();
        assert!(rel(f45, (3.0 + s) / (2.0 * (3.0 - s))) < 1e-15);
        assert!((f45 - 0.8).abs() < 0.01); // paper: 0.8 (really 0.808)
        assert!(rel(strength_reduction_factor(30.0).unwrap(), 0.7) < 1e-14); // paper: 0.7
        assert!(rel(strength_reduction_factor(90.0).unwrap(), 1.0) < 1e-15);
        assert!(rel(strength_reduction_factor(0.0).unwrap(), 0.5) < 1e-15);
        // Combined with the oblate factor 1/1.5: 0.7 × 0.667 ≈ 0.47 (paper: 0.47).
        let comb = strength_reduction_factor(30.0).unwrap()
            / shape_ratio_elongate_over_oblate(90.0).unwrap();
        assert!((comb - 0.47).abs() < 0.005);
    }

    #[test]
    fn zero_strength_period_is_the_spin_barrier() {
        // P = √(3π/(Gρ)): ≈ 2.33 h at 2 g/cm³, independent of size.
        let expected = (3.0 * PI / (G_SI * 2000.0)).sqrt() / 3600.0;
        for &d in &[1.0, 1e3, 1e5] {
            let p = spin_limit_period_h(d, 2000.0, 0.0, 90.0, FailureModel::Conservative).unwrap();
            assert!(rel(p, expected) < 1e-14);
        }
        assert!((expected - 2.33).abs() < 0.01);
    }

    #[test]
    fn spin_curve_is_faster_for_smaller_bodies() {
        let c = spin_limit_curve(
            RHO,
            25.0,
            90.0,
            FailureModel::Conservative,
            SPIN_CURVE_MIN_DIAMETER_M,
            SPIN_CURVE_MAX_DIAMETER_M,
            60,
        )
        .unwrap();
        assert_eq!(c.diameter_m[0], 1.0);
        assert_eq!(c.diameter_m[59], 1e5);
        assert!(c.period_h.windows(2).all(|w| w[1] > w[0]));
        // Small-body limit: ω ≈ √(σ/ρ)/α, P ≈ 2π α √(ρ/σ).
        let p_small = 2.0 * PI * 0.5 * (RHO / 25.0f64).sqrt() / 3600.0;
        assert!(rel(c.period_h[0], p_small) < 1e-3);
        assert!(
            spin_limit_curve(RHO, 25.0, 90.0, FailureModel::Conservative, 10.0, 1.0, 10).is_err()
        );
    }

    #[test]
    fn escape_cutoff_is_where_failure_spin_equals_escape_spin() {
        for &sigma in &[1.0, 25.0, 100.0, 3000.0] {
            let d = escape_cutoff_diameter_m(sigma, RHO, ESCAPE_RATIO).unwrap();
            let w_fail = failure_spin_sq(
                FailureModel::Conservative,
                sphere_omega_sq(RHO).unwrap(),
                RHO,
                0.5 * d,
                sigma,
                90.0,
            )
            .unwrap();
            assert!(rel(w_fail, escape_spin_sq(RHO, ESCAPE_RATIO).unwrap()) < 1e-13);
            assert!(rel(implied_escape_ratio(sigma, RHO, d).unwrap(), ESCAPE_RATIO) < 1e-13);
        }
        // k = 2: D = 2√(σ/(ρ ω_sph²)).
        let d25 = escape_cutoff_diameter_m(25.0, RHO, 2.0).unwrap();
        assert!(
            rel(
                d25,
                2.0 * (25.0 / (RHO * sphere_omega_sq(RHO).unwrap())).sqrt()
            ) < 1e-15
        );
        assert!(escape_cutoff_diameter_m(25.0, RHO, 1.0).is_err());
        assert!(
            rel(
                escape_period_h(RHO, 2.0).unwrap() * 2f64.sqrt(),
                spin_limit_period_h(1.0, RHO, 0.0, 0.0, FailureModel::Conservative).unwrap()
            ) < 1e-14
        );
    }

    #[test]
    fn cutoff_comparison_round_trips() {
        let rows = compare_cutoffs(&PAPER_QUOTED_CUTOFFS, PAPER_BINARY_DENSITY_KG_M3, 2.0).unwrap();
        assert_eq!(rows.len(), 4);
        for r in &rows {
            let d = escape_cutoff_diameter_m(r.strength_pa, RHO, r.implied_escape_ratio).unwrap();
            assert!(rel(d, r.quoted_diameter_m) < 1e-12);
            // Cut-off scales as √σ at fixed k.
            assert!(
                rel(
                    r.computed_diameter_m / r.strength_pa.sqrt(),
                    rows[0].computed_diameter_m
                ) < 1e-12
            );
        }
    }

    #[test]
    fn contact_pair_escape_ratio_limits() {
        assert!(rel(contact_pair_escape_ratio(1e-9).unwrap(), 2.0) < 1e-8);
        assert!(rel(contact_pair_escape_ratio(1.0).unwrap(), 0.5) < 1e-15);
        // Direct energy balance for q = 0.5: ω² d² >= 2 G M_tot / d, in units of ω_sph²(primary).
        let (r1, r2) = (1.0f64, 0.5f64);
        let k = 2.0 * (r1.powi(3) + r2.powi(3)) / (r1 + r2).powi(3);
        assert!(rel(contact_pair_escape_ratio(0.5).unwrap(), k) < 1e-15);
        assert!(contact_pair_escape_ratio(1.5).is_err());
    }

    /// The two-body energy criterion inverts: q → k(q) → q, k falls from 2 to 0.5, and a
    /// ratio no pair of spheres has gives none.
    /// The required strength inverts the full limit: holding a body at the limit of strength S
    /// needs S; a slow spin needs none.
    #[test]
    fn the_required_strength_inverts_the_full_limit() {
        let body = Ellipsoid::new(300.0, 250.0, 200.0).unwrap();
        let (rho, phi) = (1800.0, 30.0);
        for s in [5.0, 100.0, 3000.0] {
            let w2 = full_drucker_prager_spin_sq(&body, rho, s, phi)
                .unwrap()
                .unwrap();
            let back =
                full_drucker_prager_required_strength_pa(&body, rho, w2.sqrt(), phi).unwrap();
            assert!((back / s - 1.0).abs() < 1e-6, "{s} → {back}");
        }
        let slow = 0.1 * sphere_omega_sq(rho).unwrap().sqrt();
        assert_eq!(
            full_drucker_prager_required_strength_pa(&body, rho, slow, phi).unwrap(),
            0.0
        );
    }

    #[test]
    fn the_escape_ratio_inverts_to_a_size_ratio() {
        for q in [0.01, 0.1, 0.3, 0.7, 0.99] {
            let k = contact_pair_escape_ratio(q).unwrap();
            let back = size_ratio_for_escape_ratio(k).unwrap().unwrap();
            assert!((back - q).abs() < 1e-9, "{q} → {k} → {back}");
        }
        assert!(contact_pair_escape_ratio(0.1).unwrap() > contact_pair_escape_ratio(0.2).unwrap());
        assert_eq!(size_ratio_for_escape_ratio(2.0).unwrap(), None);
        assert_eq!(size_ratio_for_escape_ratio(0.4).unwrap(), None);
    }

    #[test]
    fn required_strength_inverts_the_conservative_limit() {
        for &(d, sigma) in &[(4.0, 25.0), (200.0, 100.0), (1e3, 3e3)] {
            let p_h = spin_limit_period_h(d, RHO, sigma, 90.0, FailureModel::Conservative).unwrap();
            let back = required_strength_pa(d, RHO, p_h * 3600.0).unwrap();
            assert!(rel(back, sigma) < 1e-10);
        }
        // A slow rotator needs no strength.
        assert_eq!(
            required_strength_pa(100.0, RHO, 10.0 * 3600.0).unwrap(),
            0.0
        );
        assert!(required_strength_pa(100.0, RHO, 0.0).is_err());
    }
}
