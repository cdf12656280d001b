//! Table 1: Bond number → net cohesive force → mean regolith grain radius, and an independent
//! physical estimate of the boulder weight W of the 2000-boulder aggregate (§4.4.2).

use serde::Serialize;

use crate::error::{fraction, positive, AnalyticError, Result};
use crate::strength::effective_area_m2;
use crate::G_SI;

/// One Table 1 row.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct Table1Row {
    /// Bond number B = F_c / W.
    pub bond_number: f64,
    /// Net cohesive force F_c = B W (N).
    pub cohesive_force_n: f64,
    /// Mean grain radius that yields F_c, r̄_p = A_eff s_yy / F_c (m).
    pub mean_grain_radius_m: f64,
}

/// Table 1 rows for boulders of radii R1, R2 (the paper: equal 8–9 m boulders; its numbers imply
/// R = 4.25 m), boulder weight W (N) and strength coefficient s_yy (N/m).
///
/// Inverts Eq. net-cohesion, F_c = A_eff s_yy / r̄_p, for r̄_p at F_c = B W.
pub fn table1_rows(
    bond_numbers: &[f64],
    radius_1_m: f64,
    radius_2_m: f64,
    boulder_weight_n: f64,
    s_yy_n_per_m: f64,
) -> Result<Vec<Table1Row>> {
    let area = effective_area_m2(radius_1_m, radius_2_m)?;
    positive("boulder_weight_n", boulder_weight_n)?;
    positive("s_yy_n_per_m", s_yy_n_per_m)?;
    if bond_numbers.is_empty() {
        return Err(AnalyticError::OutOfRange {
            name: "bond_numbers",
            value: 0.0,
            allowed: "a non-empty list of values > 0",
        });
    }
    bond_numbers
        .iter()
        .map(|&b| {
            positive("bond_number", b)?;
            let force = b * boulder_weight_n;
            Ok(Table1Row {
                bond_number: b,
                cohesive_force_n: force,
                mean_grain_radius_m: area * s_yy_n_per_m / force,
            })
        })
        .collect()
}

/// Bond numbers of Table 1.
pub const TABLE1_BOND_NUMBERS: [f64; 7] = [0.001, 0.01, 0.1, 1.0, 10.0, 15.0, 20.0];
/// Boulder radius implied by Table 1 (8.5 m diameter, the middle of "8–9 m").
pub const TABLE1_BOULDER_RADIUS_M: f64 = 4.25;
/// Boulder weight implied by Table 1's B = 1 row (F_c = 24.83 N), an input, not derived.
pub const TABLE1_IMPLIED_WEIGHT_N: f64 = 24.83;

/// Physical estimate of the surface weight of one boulder of a self-gravitating aggregate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, serde::Deserialize)]
pub struct AggregateWeight {
    /// Number of boulders.
    pub n_boulders: f64,
    /// Boulder radius (m).
    pub boulder_radius_m: f64,
    /// Bulk radius R_ast = R_b (n/φ)^{1/3} (m): n boulders filling a fraction φ of a sphere.
    pub asteroid_radius_m: f64,
    /// Total mass n ρ (4/3)π R_b³ (kg).
    pub asteroid_mass_kg: f64,
    /// Bulk density ρ φ (kg/m³).
    pub bulk_density_kg_m3: f64,
    /// Surface gravity G M / R_ast² (m/s²).
    pub surface_gravity_m_s2: f64,
    /// Mass of one boulder (kg).
    pub boulder_mass_kg: f64,
    /// Boulder weight m g at the surface (N).
    pub boulder_weight_n: f64,
}

/// Independent estimate of W for Table 1: a spherical aggregate of `n_boulders` equal spheres of
/// grain (material) density ρ packed at fraction φ; W = m_b G M / R_ast².
pub fn aggregate_surface_weight(
    n_boulders: usize,
    boulder_radius_m: f64,
    grain_density_kg_m3: f64,
    packing_fraction: f64,
) -> Result<AggregateWeight> {
    if n_boulders == 0 {
        return Err(AnalyticError::OutOfRange {
            name: "n_boulders",
            value: 0.0,
            allowed: "integer >= 1",
        });
    }
    positive("boulder_radius_m", boulder_radius_m)?;
    positive("grain_density_kg_m3", grain_density_kg_m3)?;
    fraction("packing_fraction", packing_fraction)?;
    let n = n_boulders as f64;
    let boulder_mass =
        grain_density_kg_m3 * 4.0 / 3.0 * std::f64::consts::PI * boulder_radius_m.powi(3);
    let mass = n * boulder_mass;
    let radius = boulder_radius_m * (n / packing_fraction).cbrt();
    let g = G_SI * mass / (radius * radius);
    Ok(AggregateWeight {
        n_boulders: n,
        boulder_radius_m,
        asteroid_radius_m: radius,
        asteroid_mass_kg: mass,
        bulk_density_kg_m3: grain_density_kg_m3 * packing_fraction,
        surface_gravity_m_s2: g,
        boulder_mass_kg: boulder_mass,
        boulder_weight_n: boulder_mass * g,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::strength::PAPER_S_YY_N_PER_M;
    use crate::test_util::rel;
    use std::f64::consts::PI;

    #[test]
    fn rows_follow_eq_net_cohesion() {
        let rows = table1_rows(
            &TABLE1_BOND_NUMBERS,
            TABLE1_BOULDER_RADIUS_M,
            TABLE1_BOULDER_RADIUS_M,
            TABLE1_IMPLIED_WEIGHT_N,
            PAPER_S_YY_N_PER_M,
        )
        .unwrap();
        let area = PI * 4.25 * 4.25;
        for r in &rows {
            assert!(rel(r.cohesive_force_n, r.bond_number * 24.83) < 1e-14);
            assert!(rel(r.mean_grain_radius_m * r.cohesive_force_n, area * 1.56e-4) < 1e-14);
        }
        // Printed: B = 1 → 0.36 mm, B = 0.001 → 356.43 mm (within the paper's rounding of W).
        assert!((rows[3].mean_grain_radius_m - 0.36e-3).abs() < 0.005e-3);
        assert!(rel(rows[0].mean_grain_radius_m, 0.35643) < 1e-3);
        assert!(rel(rows[6].mean_grain_radius_m, 0.018e-3) < 0.02);
        assert!(table1_rows(&[], 1.0, 1.0, 1.0, 1.0).is_err());
        assert!(table1_rows(&[0.0], 1.0, 1.0, 1.0, 1.0).is_err());
    }

    #[test]
    fn aggregate_weight_is_consistent_newtonian_gravity() {
        let a = aggregate_surface_weight(2000, 4.25, 3400.0, 0.59).unwrap();
        // Volume balance: n boulders fill φ of the sphere.
        let v_b = 4.0 / 3.0 * PI * 4.25f64.powi(3);
        assert!(
            rel(
                0.59 * 4.0 / 3.0 * PI * a.asteroid_radius_m.powi(3),
                2000.0 * v_b
            ) < 1e-12
        );
        // g = (4/3)πG ρ_bulk R for a homogeneous sphere.
        let g = 4.0 / 3.0 * PI * G_SI * 3400.0 * 0.59 * a.asteroid_radius_m;
        assert!(rel(a.surface_gravity_m_s2, g) < 1e-12);
        assert!(rel(a.boulder_weight_n, 3400.0 * v_b * g) < 1e-12);
        // "forming an asteroid of size ~100 meters".
        assert!(a.asteroid_radius_m > 50.0 && a.asteroid_radius_m < 80.0);
        assert!(aggregate_surface_weight(0, 4.25, 3400.0, 0.59).is_err());
        assert!(aggregate_surface_weight(10, 4.25, 3400.0, 0.0).is_err());
    }
}
