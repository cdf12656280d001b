//! The report's §4.4.2 section: the rubble pile.

use super::values::{RubblePileValues, SpinByBond};
use crate::report::format::{json_num, sample_text, sig};
use crate::stats::Sample;
use anyhow::Result;
use std::fmt::Write;

/// §4.4.2: the simulated aggregates, Table 1 from them, and the spin-up results with the
/// paper's claims tested.
pub(crate) fn rubble_pile_section(
    md: &mut String,
    r: &RubblePileValues,
    source: &str,
) -> Result<()> {
    writeln!(
        md,
        "\n## The rubble pile (§4.4.2, Table 1, Fig. 11) — {source}\n"
    )?;
    let a = &r.aggregates;
    writeln!(md, "The paper forms \"a self-gravitating granular aggregate of 2000 boulders, 8-9 m in size … forming an asteroid of size ~100 meters\" and gives nothing else about it; the aggregates here collapse from a cloud under exact self-gravity (configs/profiles/*.toml `[rubble_pile]` says why each value).\n")?;
    writeln!(
        md,
        "| quantity | simulated (mean ± sd over aggregates) |\n|---|---|"
    )?;
    let n_boulders = a.n_boulders.map_or("—".to_string(), |n| n.to_string());
    let rows: [(&str, String, &str); 16] = [
        ("boulders per aggregate", n_boulders, ""),
        (
            "bulk diameter (equal-⟨r²⟩ sphere)",
            sample_text(&a.bulk_diameter_m, 1.0),
            "m",
        ),
        ("best-fit ellipsoid α", axis(&a.axes_m, 0), "m"),
        ("best-fit ellipsoid β", axis(&a.axes_m, 1), "m"),
        ("best-fit ellipsoid γ", axis(&a.axes_m, 2), "m"),
        (
            "principal moments I₁ ≤ I₂ ≤ I₃",
            axis(&a.principal_moments_kg_m2, 0),
            "kg m² (I₁)",
        ),
        ("", axis(&a.principal_moments_kg_m2, 1), "kg m² (I₂)"),
        ("", axis(&a.principal_moments_kg_m2, 2), "kg m² (I₃)"),
        (
            "packing fraction (spheres / ellipsoid)",
            sample_text(&a.packing_fraction, 1.0),
            "",
        ),
        (
            "bulk density",
            sample_text(&a.bulk_density_kg_m3, 1.0),
            "kg/m³",
        ),
        (
            "ω_sph = √(4πGρ/3)",
            sample_text(&a.omega_sph_rad_s, 1.0),
            "rad/s",
        ),
        (
            "weight of the farthest surface boulder (Bond reference W)",
            sample_text(&a.reference_weight_n, 1.0),
            "N",
        ),
        (
            "its distance from the centre of mass",
            sample_text(&a.reference_distance_m, 1.0),
            "m",
        ),
        (
            "mean boulder radius",
            sample_text(&a.mean_boulder_radius_m, 1.0),
            "m",
        ),
        (
            "formation time (simulated)",
            sample_text(&a.formation_time_s, 1.0),
            "s",
        ),
        (
            "coordination at the end of formation",
            sample_text(&a.coordination, 1.0),
            "",
        ),
    ];
    for (what, shown, unit) in rows {
        writeln!(md, "| {what} | {shown} {unit} |")?;
    }
    writeln!(
        md,
        "\nAll aggregates settled (E_r < 1e-6, held undamped): **{}**.\n",
        a.all_settled
    )?;

    let t = &r.table1;
    writeln!(md, "### Table 1 from the simulated body\n")?;
    writeln!(md, "F_c = B × W with W the simulated reference weight, and r̄_p through Eq. net-cohesion (A_eff = π R² for equal boulders of the simulated mean radius), with the printed s_yy = {} N/m and with the bridges' measured one ({}). The printed table implies W = {} N and R = {} m (its B = 1 row; `table1` stage).\n",
        json_num(t.s_yy_printed_n_per_m), t.s_yy_ours_n_per_m.map_or("not run in this profile".to_string(), |s| format!("{} N/m", sig(s))),
        json_num(t.printed_implies.boulder_weight_n), json_num(t.printed_implies.boulder_radius_m))?;
    writeln!(md, "| B | F_c paper [N] | F_c simulated [N] | r̄_p paper [mm] | r̄_p, printed s_yy [mm] | r̄_p, our s_yy [mm] |\n|---|---|---|---|---|---|")?;
    for row in &t.rows {
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            json_num(row.bond_number),
            sig(row.paper_cohesive_force_n),
            sample_text(&row.cohesive_force_n, 1.0),
            sig(row.paper_mean_grain_radius_mm),
            sample_text(&row.mean_grain_radius_mm_printed_s_yy, 1.0),
            row.mean_grain_radius_mm_our_s_yy
                .as_ref()
                .map_or("—".to_string(), |s| sample_text(s, 1.0)),
        )?;
    }
    writeln!(md, "\nThe simulated reference weight is **{:.3}×** the printed table's 24.83 N: the table's r̄_p column scales as 1/W.\n", t.simulated_over_printed_weight)?;

    writeln!(md, "### Spin-up to failure\n")?;
    writeln!(md, "Failure is the first hold end at which a stated criterion holds (a best-fit semi-axis of the largest piece moved by the configured fraction, mass left the largest piece, or a second large piece formed); how it failed is read off the bond network through that hold and the next ones (the table after this one). The failure spin is the spin the kicks had imposed, known to one kick. Relaxed holds: the motion left relative to the rigid rotation at a hold's end carries less than 1e-6 of the rotation's kinetic energy (the settles' E_r threshold); the next column gives that ratio's spread over the holds before failure, which shows how close the holds come where they do not meet it. A ratio that grows from kick to kick while the axes drift is the body creeping towards failure, not a hold too short to settle; the accuracy study's hold axis (the hold doubled) tests which, by whether the failure spin moves. Drucker–Prager: σ_Y = F_c / A_eff (Eq. net-cohesion) for the mean simulated ellipsoid and bulk density, the paper's conservative φ = 90° limit, the elongate limit at φ = atan μ, and Holsapple's full limit (all three principal stresses with the friction term, at the centre), the only one with a friction term for the cohesionless control, at two friction angles: atan μ, one contact's, and the bulk angle of the same boulders, measured as their angle of repose (next paragraph).\n")?;
    let dp = &r.drucker_prager;
    let cols: Vec<String> = dp
        .repose_columns
        .iter()
        .map(|c| {
            format!(
                "{:.1}° ± {:.1}° (seed {}, {} sectors{})",
                c.angle.mean_deg,
                c.angle.sd_deg,
                c.seed,
                c.angle.sector_angles_deg.len(),
                if c.settled { "" } else { ", NOT settled" }
            )
        })
        .collect();
    writeln!(md, "**The boulders' friction angle.** A column of {n} boulders of the aggregate's sizes, density and contact law (height/radius 0.7) settles in a cylinder on a floor of fixed boulders; the cylinder is removed and the deposit comes to rest with no damping; the flank's slope is fitted in azimuthal sectors where the surface lies between 20 % and 80 % of its height (rubble_pile/repose.rs). Angle of repose: {cols}; mean over the columns **{phi}** degrees, against atan μ = {mu:.1}°. Spheres without rolling resistance heap far flatter than one contact's friction angle: the contacts roll rather than slide. The repose angle of a collapsed deposit is the friction angle of the loose, sheared material, the state a failing rubble pile reaches; the angle of a dense packing under confinement is higher, so the limit drawn at the repose angle is a lower bound for a body that has not yet failed.\n",
        n = dp.repose_columns.first().map_or("null".to_string(), |c| c.n_boulders.to_string()),
        cols = cols.join("; "),
        phi = sample_text(&dp.phi_repose_deg, 1.0),
        mu = dp.phi_mu_deg)?;
    writeln!(md, "| B | F_c [N] | failure spin / ω_sph | last stable / ω_sph | modes (surface shedding / internal deformation / tensile fracture) | axis change before → at failure | relaxed holds | KE_rel / E_rot at the holds' ends before failure: smallest / median / largest | DP φ = 90° | DP elongate φ = atan μ | DP full φ = atan μ | DP full φ = repose | median failure − full DP [kicks]: φ = atan μ / repose |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|")?;
    for row in &r.spin {
        let m = &row.modes;
        writeln!(
            md,
            "| {} | {} | {} | {} | {} / {} / {} | {} → {} | {} of {} | {} | {} | {} | {} | {} | {} / {} |",
            json_num(row.bond_number),
            sample_text(&row.cohesive_force_n, 1.0),
            sample_text(&row.failure_omega_over_omega_sph, 1.0),
            sample_text(&row.last_stable_omega_over_omega_sph, 1.0),
            m.surface_shedding,
            m.internal_deformation,
            m.tensile_fracture,
            sample_text(&row.axis_change_before, 100.0),
            sample_text(&row.axis_change_at_failure, 100.0),
            row.relaxed_holds,
            row.stable_holds,
            format_args!(
                "{} / {} / {}",
                sig(row.min_relaxation_ratio.unwrap_or(f64::NAN)),
                sig(row.median_relaxation_ratio.unwrap_or(f64::NAN)),
                sig(row.max_relaxation_ratio)
            ),
            sig(row.dp_conservative_omega_over_omega_sph),
            sig(row.dp_elongate_phi_mu_omega_over_omega_sph),
            row.dp_full_phi_mu_omega_over_omega_sph
                .map_or("fails at rest".to_string(), sig),
            row.dp_full_phi_repose_omega_over_omega_sph
                .map_or("fails at rest".to_string(), sig),
            row.gap_to_full_dp_kicks
                .map_or("—".to_string(), |g| format!("{g:+.1}")),
            row.gap_to_full_dp_repose_kicks
                .map_or("—".to_string(), |g| format!("{g:+.1}")),
        )?;
    }
    writeln!(md, "\n(axis changes in %.)\n")?;
    writeln!(md, "Reading the gaps: the full limit is the spin at which the most stressed point (the centre) first reaches the Drucker–Prager surface of a uniform elastic-plastic body; a kick is the spin-up's step, so a gap within ±1 kick is the limit met to the run's resolution. A body that fails several kicks below it fails locally first: bonds at the surface or along a weak plane of the random packing give way before the centre's stress reaches the criterion (the network table below says where). A body that fails above it held, for a hold's length, stresses the continuum says it cannot: creep or the packing's own strength beyond the Drucker–Prager fit.\n")?;
    writeln!(
        md,
        "Each B against the full limit at the repose angle, with what its bond network says:\n"
    )?;
    for row in &r.spin {
        writeln!(
            md,
            "- {}",
            gap_reading(row, r.drucker_prager.phi_repose_deg.mean())
        )?;
    }
    writeln!(md)?;
    writeln!(md, "#### How each body failed, from its bond network\n")?;
    let rules = &r.failure_mode_rules;
    writeln!(md, "Over the failure window (the hold where a criterion first held and the post-failure holds), every bond (a pair of boulders in contact) that opened is classed by its state at the sample before: pulled apart in tension, or slid or rolled apart while compressed; its depth under the best-fit ellipsoid's surface and its latitude about the spin axis are kept. The weakest plane is the plane across the body with the fewest bonds for the boulders it cuts, relative to the median plane (1: uniformly bonded; well below 1: a crack). **Tensile fracture**: at least {ts:.0} % of the broken bonds broke in tension, and the body cracked (its weakest plane kept at most {cd:.0} % of its intact bond density) or split (a second piece of at least {sp:.0} % of the mass). **Surface shedding**: otherwise, if at least {ss:.0} % of the breaks lay within {sd} mean boulder diameter(s) of the surface and {sm:.0} % of the mass or more left the largest piece. **Internal deformation** (shear): otherwise. Values are mean ± sd over the seeds.\n",
        ts = 100.0 * rules.tension_share,
        cd = 100.0 * rules.crack_density_fraction,
        sp = 100.0 * rules.split_mass_fraction,
        ss = 100.0 * rules.surface_share,
        sd = rules.surface_depth_over_diameter,
        sm = 100.0 * rules.shed_mass_fraction)?;
    writeln!(md, "| B | modes (shedding / deformation / fracture) | bonds broken | broke in tension | in the surface layer | within 30° of the equator | median depth [boulder diameters] | weakest plane: intact → least | mass shed | second piece | tensile volume |\n|---|---|---|---|---|---|---|---|---|---|---|")?;
    for row in &r.spin {
        let m = &row.modes;
        let pct = |s: &Sample| short(s, 100.0, 0);
        writeln!(
            md,
            "| {} | {} / {} / {} | {} | {} % | {} % | {} % | {} | {} → {} | {} % | {} % | {} % |",
            json_num(row.bond_number),
            m.surface_shedding,
            m.internal_deformation,
            m.tensile_fracture,
            short(&row.broken_bonds, 1.0, 0),
            pct(&row.broken_tension_share),
            pct(&row.broken_surface_share),
            pct(&row.broken_equatorial_share),
            short(&row.broken_median_depth_over_diameter, 1.0, 2),
            short(&row.weakest_plane_intact, 1.0, 2),
            short(&row.weakest_plane_least, 1.0, 2),
            pct(&row.shed_mass_fraction),
            pct(&row.second_piece_fraction),
            pct(&row.tensile_volume_fraction),
        )?;
    }
    writeln!(md)?;
    match &r.claims {
        Some(c) => {
            let yn = |v: bool| if v { "holds" } else { "**does not hold**" };
            writeln!(md, "The paper's claims, tested on these runs (\"differs\": the failure spins differ by more than one kick plus twice the standard error of the difference):\n")?;
            writeln!(md, "| claim (§4.4.2) | here |\n|---|---|")?;
            let by_b = |want: bool| -> String {
                let bs: Vec<String> = c
                    .differs_from_control
                    .iter()
                    .filter(|(_, v)| **v == Some(want))
                    .map(|(b, _)| b.clone())
                    .collect();
                if bs.is_empty() {
                    "none".into()
                } else {
                    bs.join(", ")
                }
            };
            writeln!(
                md,
                "| only the systems with B ≥ 10 differ from the control | {} (differ: B = {}; do not: B = {}) |",
                yn(c.only_b_ge_10_differs),
                by_b(true),
                by_b(false)
            )?;
            // What the network says of the strong bodies, for the verdict's reason.
            let strong: Vec<&SpinByBond> = r
                .spin
                .iter()
                .filter(|row| row.bond_number >= 10.0)
                .collect();
            let span = |key: fn(&SpinByBond) -> &Sample, scale: f64, digits: usize| -> String {
                let xs: Vec<f64> = strong
                    .iter()
                    .filter_map(|row| key(row).mean())
                    .map(|x| x * scale)
                    .collect();
                match (
                    xs.iter().cloned().reduce(f64::min),
                    xs.iter().cloned().reduce(f64::max),
                ) {
                    (Some(lo), Some(hi)) => format!("{lo:.digits$}–{hi:.digits$}"),
                    _ => "—".into(),
                }
            };
            let why = format!(
                "mean share of broken bonds pulled apart in tension {} %, weakest plane {} of the median plane's bond density against the crack rule's {}",
                span(|r| &r.broken_tension_share, 100.0, 0),
                span(|r| &r.weakest_plane_least, 1.0, 2),
                rules.crack_density_fraction
            );
            writeln!(
                md,
                "| B ≥ 10 fail in tension and do not reshape (tensile fracture, not internal deformation, read off the bond network) | {} ({why}{}) |",
                yn(c.b_ge_10_all_tensile),
                if !c.b_ge_10_all_tensile {
                    ": they break mostly in tension, spread through the body, without a crack across it"
                } else {
                    ""
                }
            )?;
            writeln!(
                md,
                "| B < 10 do not fail in tension (they deform or shed, like the control) | {} |",
                yn(c.b_lt_10_none_tensile)
            )?;
            writeln!(
                md,
                "| stronger cohesion fails at higher spin (B ≥ 10, increasing) | {} |\n",
                yn(c.b_ge_10_increasing)
            )?;
        }
        None => writeln!(
            md,
            "No B = 0 control in this profile: the claims are not tested.\n"
        )?,
    }
    Ok(())
}

/// The `k`th of per-axis samples, as the table prints it (`—` where there is none).
fn axis(samples: &[Sample], k: usize) -> String {
    samples
        .get(k)
        .map_or("—".to_string(), |s| sample_text(s, 1.0))
}

/// A sample as `mean ± sd` with `decimals` (the bare mean for one run), in `scale` units.
fn short(v: &Sample, scale: f64, decimals: usize) -> String {
    match (v.mean(), v.sd()) {
        (Some(m), Some(sd)) => format!("{:.decimals$} ± {:.decimals$}", m * scale, sd * scale),
        (Some(m), None) => format!("{:.decimals$}", m * scale),
        _ => "—".into(),
    }
}

/// One B's failure spin against Holsapple's full limit at the repose angle, in kicks, with the
/// network's numbers that say why a gap is there.
fn gap_reading(row: &SpinByBond, phi_deg: Option<f64>) -> String {
    let b = row.bond_number;
    let pct = |s: &Sample| {
        s.mean()
            .map_or("—".to_string(), |x| format!("{:.0} %", 100.0 * x))
    };
    let limit = row.dp_full_phi_repose_omega_over_omega_sph;
    let spins: Vec<f64> = row
        .failure_omega_over_omega_sph
        .values
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect();
    let phi = phi_deg.map_or("the repose angle".to_string(), |p| format!("φ = {p:.1}°"));
    let (Some(gap), Some(w)) = (row.gap_to_full_dp_repose_kicks, limit) else {
        return match limit {
            None => format!("B = {b}: at {phi} the body could not stand at rest in the continuum model; it stood until {}.", spins.iter().map(|x| format!("{x:.2}")).collect::<Vec<_>>().join(", ")),
            Some(_) => format!("B = {b}: no failure spin recorded."),
        };
    };
    let spread = match (
        spins.iter().cloned().reduce(f64::min),
        spins.iter().cloned().reduce(f64::max),
    ) {
        (Some(lo), Some(hi)) if hi > lo => format!("{lo:.2}–{hi:.2}"),
        (Some(lo), _) => format!("{lo:.2}"),
        _ => "—".into(),
    };
    let network = format!(
        "{} of its broken bonds in the surface layer, {} in tension, weakest plane {} → {} of the median plane's bond density",
        pct(&row.broken_surface_share),
        pct(&row.broken_tension_share),
        row.weakest_plane_intact.mean().map_or("—".into(), |x| format!("{x:.2}")),
        row.weakest_plane_least.mean().map_or("—".into(), |x| format!("{x:.2}")),
    );
    if gap.abs() <= 1.0 {
        format!("B = {b}: failed at {spread} ω_sph against the limit's {w:.2} at {phi}: within one kick ({gap:+.1}), the limit met to the spin-up's resolution ({network}).")
    } else if gap < 0.0 {
        format!("B = {b}: failed at {spread} ω_sph, {:.1} kicks below the limit's {w:.2} at {phi}: it failed locally before the centre reached the criterion ({network}).", -gap)
    } else {
        format!("B = {b}: failed at {spread} ω_sph, {gap:.1} kicks above the limit's {w:.2} at {phi}: it held stresses a uniform Drucker–Prager body at the loose material's angle cannot, as a packing denser than the collapsed deposit does; its holds' median KE_rel / E_rot was {} ({network}).",
            row.median_relaxation_ratio.map_or("—".into(), sig))
    }
}
