//! Prints the paper's headline numbers as computed by this crate (for the report; not a test).
//! `cargo run -p rubble-analytic --example paper_numbers`

use rubble_analytic::failure::*;
use rubble_analytic::size_distribution::*;
use rubble_analytic::strength::*;
use rubble_analytic::table1::*;

fn main() -> rubble_analytic::Result<()> {
    let s23 = section_2_3(&Section23Inputs::default())?;
    for d in &s23.distributions {
        println!(
            "r0 = {:e} m, r1 = {} m: r̄ = {:.4e} m, r_H = {:.4e} m, r_half = {:.4e} m",
            d.distribution.min_radius_m,
            d.distribution.max_radius_m,
            d.mean_radius_m,
            d.half_area_radius_m,
            d.half_volume_radius_m
        );
    }
    println!("area ratio example = {:.2}", s23.area_ratio_example);
    for c in &s23.coating {
        println!(
            "coating {} m by {} m grains: {} layers",
            c.boulder_size_m, c.grain_size_m, c.layers
        );
    }
    println!(
        "Itokawa largest grain (R=162 m, r0=1 µm, N1=1, φ=0.59): r1 = {:.2} m",
        largest_grain_radius_m(162.0, 1e-6, 1.0, 0.59)?
    );

    let s_y = ideal_strength_coefficient(
        PAPER_HAMAKER_N_PER_M,
        PAPER_COORDINATION_NUMBER,
        PAPER_PACKING_FRACTION,
    )?;
    let c = correction_comparison(
        s_y,
        PAPER_TENSION_FRACTION,
        PAPER_PROJECTION_HALF_ANGLE_RAD,
        PAPER_FORCE_RATIO,
        PAPER_S_YY_N_PER_M,
    )?;
    println!("{c:#?}");
    for d in [1e-6, 1e-5, 1e-4] {
        println!(
            "σ(d = {d:e} m) = {:.2} Pa",
            strength_for_grain_diameter_pa(PAPER_S_YY_N_PER_M, d)?
        );
    }
    println!(
        "{:#?}",
        grain_size_for_strength(PAPER_S_YY_N_PER_M, 25.0, 20.0)?
    );

    for r in table1_rows(
        &TABLE1_BOND_NUMBERS,
        TABLE1_BOULDER_RADIUS_M,
        TABLE1_BOULDER_RADIUS_M,
        TABLE1_IMPLIED_WEIGHT_N,
        PAPER_S_YY_N_PER_M,
    )? {
        println!(
            "B = {:>6}: F_c = {:>8.4} N, r̄_p = {:.4} mm",
            r.bond_number,
            r.cohesive_force_n,
            r.mean_grain_radius_m * 1e3
        );
    }
    for (rho, phi) in [(3400.0, 0.59), (3400.0, 0.55), (2000.0 / 0.59, 0.59)] {
        let a = aggregate_surface_weight(2000, TABLE1_BOULDER_RADIUS_M, rho, phi)?;
        println!("aggregate ρ_grain = {rho:.0}, φ = {phi}: R_ast = {:.1} m, g = {:.3e} m/s², W = {:.2} N", a.asteroid_radius_m, a.surface_gravity_m_s2, a.boulder_weight_n);
    }

    for phi in [0.0, 30.0, 45.0, 90.0] {
        println!(
            "φ = {phi}: shape ratio {:.4}, strength factor {:.4}",
            shape_ratio_elongate_over_oblate(phi)?,
            strength_reduction_factor(phi)?
        );
    }
    println!(
        "escape period (k = 2, ρ = 2100) = {:.3} h",
        escape_period_h(PAPER_BINARY_DENSITY_KG_M3, ESCAPE_RATIO)?
    );
    for r in compare_cutoffs(
        &PAPER_QUOTED_CUTOFFS,
        PAPER_BINARY_DENSITY_KG_M3,
        ESCAPE_RATIO,
    )? {
        println!(
            "σ = {:>6} Pa: quoted {:>6} m, k=2 gives {:>7.1} m, implied k = {:.3}",
            r.strength_pa, r.quoted_diameter_m, r.computed_diameter_m, r.implied_escape_ratio
        );
    }
    for rho in [2100.0, 1700.0] {
        println!(
            "2008 TC3 (D = 4.1 m, P = 100 s, ρ = {rho}): σ = {:.1} Pa",
            required_strength_pa(4.1, rho, 100.0)?
        );
    }
    Ok(())
}
