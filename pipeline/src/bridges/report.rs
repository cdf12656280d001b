//! The report's §4 section: the bridges table and notes, the gravity check.

use super::values::{BridgesValues, GravityQuantity, RunStats};
use crate::report::format::{json_num, json_text, sample_text, sig};
use anyhow::Result;
use std::fmt::Write;

/// The paper's mean projection of tensile forces on the pull axis, (3/π) sin(π/3) (§4.3): the
/// value both correction-factor tables set the measured one beside.
pub(crate) fn paper_cone_projection() -> f64 {
    3.0 / std::f64::consts::PI * (std::f64::consts::PI / 3.0).sin()
}

pub(crate) fn bridges_section(
    md: &mut String,
    b: &BridgesValues,
    strength: Option<&crate::size_strength::StrengthValues>,
) -> Result<()> {
    writeln!(
        md,
        "\n## Granular bridges (§4): the measurements behind the rows above\n"
    )?;
    writeln!(md, "E_r = kinetic energy of the grains over its peak during settling (the paper does not define it; configs/profiles and crates/experiments say why). Statistics are mean ± sample sd over seeds (independent packings).\n")?;
    let mut unsettled = vec![];
    let mut check = |name: &str, d: &RunStats| {
        if !d.all_settled {
            unsettled.push(format!(
                "{name} (not every seed reached E_r < threshold within the guard)"
            ));
        }
        if !d.all_apart {
            unsettled.push(format!(
                "{name} (not every pull ended with the boulders apart)"
            ));
        }
    };
    for (k, d) in &b.layers {
        check(k, d);
    }
    for d in &b.grain_sweep.systems {
        check(&d.system, &d.all);
    }
    for d in &b.cohesion_scaling.runs {
        check(&format!("C_s = {}", json_num(d.cs)), &d.all);
    }
    if unsettled.is_empty() {
        writeln!(md, "Every run settled and every pull ended apart.\n")?;
    } else {
        writeln!(
            md,
            "**Runs that did not meet the protocol** (their numbers are still shown):\n"
        )?;
        for u in unsettled {
            writeln!(md, "- {u}")?;
        }
        writeln!(md)?;
    }

    writeln!(md, "### Layer series (Figs. 4, 5)\n")?;
    writeln!(md, "| system | yield stress [Pa] | max bridge tension [N] | max Δf while connected [N] | Δf at strain onset [N] | linear slope [N/m] | bridge radius [m] | centre packing | tension fraction at yield |")?;
    writeln!(md, "|---|---|---|---|---|---|---|---|---|")?;
    let mut rows: Vec<(String, &RunStats)> = b.layers.iter().map(|(k, v)| (k.clone(), v)).collect();
    // The control's stats carry no system name: the row has always read "control".
    rows.push(("control non-cohesive".to_string(), &b.control));
    for (k, d) in rows {
        writeln!(
            md,
            "| {k} | {} | {} | {} | {} | {} | {} | {} | {} |",
            ms(&d.yield_stress_pa),
            ms(&d.max_tension_n),
            ms(&d.max_connected_delta_f_n),
            ms(&d.onset_delta_f_n),
            ms(&d.linear_slope_n_per_m),
            ms(&d.bridge_radius_m),
            ms(&d.centre_packing_fraction),
            ms(&d.tension_fraction_at_yield)
        )?;
    }
    writeln!(md, "\nMax bridge tension: the largest load-step mean of the grains' net contact force on the top boulder along the pull axis (what the bridge transmits; in a quasi-static bridge the same force crosses every section, so the yield stress divides it by the mid-plane section's area). Max Δf while connected: the applied pull minus gravity at the last sample with a contact path between the boulders; after yield the pull keeps growing 10 % per step while a thinning neck still links them, so it exceeds what the bridge carries. Bridge radius: in the slab centred on the mid-plane between the boulders, where the grain density falls to half its central value (the narrowest slab is not used: where the gap is barely wider than a slab, as in L4, it lies against a boulder's cap and its coat of grains reads as a neck); centre packing: grain volume fraction within 0.1 m of the axis in the central slab (crates/experiments/src/bridge/analysis.rs).\n")?;

    writeln!(
        md,
        "### Cohesion scaling (Fig. 7, {})\n",
        b.cohesion_scaling.system
    )?;
    writeln!(md, "| C_s | yield stress / C_s [Pa] |\n|---|---|")?;
    for r in &b.cohesion_scaling.runs {
        writeln!(
            md,
            "| {} | {} |",
            json_num(r.cs),
            ms(&r.yield_stress_over_cs_pa)
        )?;
    }

    writeln!(md, "\n### Grain-size sweep (Fig. 8)\n")?;
    writeln!(md, "| system | mean grain radius [m] | yield stress [Pa] | s = σ_Y r̄, direct [N/m] |\n|---|---|---|---|")?;
    for r in &b.grain_sweep.systems {
        writeln!(
            md,
            "| {} | {} | {} | {} |",
            r.system,
            r.mean_grain_radius_m.map_or("—".into(), sig),
            ms(&r.all.yield_stress_pa),
            ms(&r.all.s_yy_direct_n_per_m)
        )?;
    }
    let fitted = Some(b.grain_sweep.fitted_s_yy_n_per_m)
        .filter(|s| s.is_finite())
        .map_or("—".into(), sig);
    writeln!(md, "\nLeast-squares fit σ_Y = s / r̄ through the origin over every seed: s = **{}** N/m (paper: 1.56e-4).\n", fitted)?;

    writeln!(
        md,
        "### Correction factors at yield (§4.3), pooled over the layer series\n"
    )?;
    let pool = &b.layer_pool;
    let paper_cone = paper_cone_projection();
    writeln!(md, "| factor | measured | paper |\n|---|---|---|")?;
    writeln!(
        md,
        "| fraction of contacts in tension | {} | ~0.6 |",
        ms(&pool.tension_fraction_at_yield)
    )?;
    writeln!(
        md,
        "| mean projection of tensile forces on the pull axis | {} | (3/π) sin(π/3) = {} |",
        ms(&pool.cone_mean_abs_cos_at_yield),
        sig(paper_cone)
    )?;
    writeln!(
        md,
        "| mean net tension / (A_h r̄ / 2) | {} | 1/11.25 = {} |",
        ms(&pool.tension_force_ratio_at_yield),
        sig(1.0 / 11.25)
    )?;
    writeln!(
        md,
        "| coordination number at yield | {} | 4.5 (assumed in Eq. 4) |",
        ms(&pool.coordination_at_yield)
    )?;
    writeln!(
        md,
        "| s_yy = yield stress × r̄ (direct) [N/m] | {} | 1.56e-4 |",
        ms(&pool.s_yy_direct_n_per_m)
    )?;
    writeln!(
        md,
        "| s_yy = measured factors × ideal law [N/m] | {} | 1.56e-4 |",
        ms(&pool.s_yy_product_n_per_m)
    )?;
    if let Some(c) = strength.map(|s| s.correction.corrected_s_n_per_m) {
        writeln!(md, "\nThe paper's own arithmetic: its stated factors × its ideal law give {} N/m, not 1.56e-4; {} / π = {}, so the printed coefficient divides by a circular cross-section π r_b² where Eq. 3 uses r_b². The measured product above uses Eq. 3's r_b² (the stage `strength` shows the same).\n", sig(c), sig(c), sig(c / std::f64::consts::PI))?;
    }

    let g = &b.gravity_check;
    writeln!(md, "### Gravity check (a cheaper gravity mode must move the headline numbers by less than the seed spread)\n")?;
    writeln!(
        md,
        "System {}, seeds {}: profile gravity {} vs reference {}.\n",
        g.system,
        json_text(&g.seeds),
        json_text(&g.profile_gravity),
        json_text(&g.reference_gravity)
    )?;
    gravity_check_table(md, &g.quantities, g.all_within_spread)?;
    if let Some(large) = &g.large {
        let l = &large.gravity;
        writeln!(
            md,
            "Systems of at least {} grains use `[bridges.gravity_large]` (mode {}, refresh every {} steps{}); the same seeds of {} run with it (`.glarge`) vs the same reference:\n",
            l.min_grains,
            json_text(&l.mode),
            l.refresh_every,
            if l.boulders_every_step {
                " for grain–grain, the boulders' interactions every step"
            } else {
                ""
            },
            g.system
        )?;
        gravity_check_table(md, &large.quantities, large.all_within_spread)?;
    }
    let p = &b.preparation_check;
    writeln!(
        md,
        "### Preparation check (the paper does not say whether the grains settled cohesive)\n"
    )?;
    writeln!(
        md,
        "System {}, seeds {}, both pulled with C_s = 1: settled with cohesion (the base runs) vs settled without it and cohesion switched on at the start of the pull (`.drysettle`, the non-cohesive control's packings). The paper's radius for L1 2–3 is 0.30 m, its centre packing 0.55–0.60, its yield stress 0.012 Pa.\n",
        p.system,
        json_text(&p.seeds)
    )?;
    writeln!(
        md,
        "| quantity | settled cohesive | settled dry |\n|---|---|---|"
    )?;
    for (label, q) in [
        ("bridge radius [m]", "bridge_radius_m"),
        ("centre packing fraction", "centre_packing_fraction"),
        ("yield stress [Pa]", "yield_stress_pa"),
        ("max tension [N]", "max_tension_n"),
        ("Δf at onset [N]", "onset_delta_f_n"),
        ("linear slope [N/m]", "linear_slope_n_per_m"),
        ("tension fraction at yield", "tension_fraction_at_yield"),
        (
            "mean net tension / (A_h r̄ / 2)",
            "tension_force_ratio_at_yield",
        ),
        ("s_yy direct [N/m]", "s_yy_direct_n_per_m"),
        ("max Δf while connected [N]", "max_connected_delta_f_n"),
    ] {
        writeln!(
            md,
            "| {label} | {} | {} |",
            quantity(&p.settled_cohesive, q),
            quantity(&p.settled_dry, q)
        )?;
    }
    for (label, flag, no) in [
        (
            "every packing settled (E_r below the threshold)",
            "all_settled",
            "**no**: at least one reached the settle time guard",
        ),
        (
            "every run broke apart",
            "all_apart",
            "**no**: at least one was still connected when the top boulder reached the box's periodic-image limit, so its max tension is a lower bound on its strength",
        ),
    ] {
        let yes_no = |d: &RunStats| {
            let ok = if flag == "all_settled" {
                d.all_settled
            } else {
                d.all_apart
            };
            if ok {
                "yes"
            } else {
                no
            }
        };
        writeln!(
            md,
            "| {label} | {} | {} |",
            yes_no(&p.settled_cohesive),
            yes_no(&p.settled_dry)
        )?;
    }
    writeln!(md)?;

    writeln!(md, "### What \"yield\" measures\n")?;
    writeln!(md, "The paper defines the yield limit as \"the end of the proportionality region in the stress-strain plot\"; its Fig. 4 plots the applied net pull Δf and its Fig. 7 a normal stress over an area it does not state. Each layer system read both ways: the bridge's largest internal tension (the base) or Δf at the end of the linear part, each over the mid-plane section. That section is a full disc, so it is also the paper's π r_b² of the measured radius. The paper's L1 2–3 value is 0.012 Pa.\n")?;
    writeln!(md, "| system | max tension / section [Pa] | Δf at the end of proportionality / section [Pa] |\n|---|---|---|")?;
    for (k, d) in &b.layers {
        writeln!(
            md,
            "| {k} | {} | {} |",
            ms(&d.yield_stress_pa),
            ms(&d.yield_delta_f_over_section_pa)
        )?;
    }
    writeln!(md)?;

    writeln!(
        md,
        "### Sensitivity to the parameters the paper omits ({})\n",
        b.sensitivity.system
    )?;
    writeln!(md, "| change | yield stress [Pa] | max Δf while connected [N] | Δf at onset [N] | slope [N/m] | tension fraction |\n|---|---|---|---|---|---|")?;
    for r in &b.sensitivity.runs {
        let d = &r.all;
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} |",
            r.change,
            ms(&d.yield_stress_pa),
            ms(&d.max_connected_delta_f_n),
            ms(&d.onset_delta_f_n),
            ms(&d.linear_slope_n_per_m),
            ms(&d.tension_fraction_at_yield)
        )?;
    }
    writeln!(
        md,
        "\nA k_n run settles and is pulled with its k_n (k_t scaled with it); a μ run pulls its seed's \
         base packing with its μ, set at the start of the 5 s hold, so the μ rows are paired with the \
         base row seed by seed.\n"
    )?;
    Ok(())
}

/// One gravity check's table: each headline quantity with a cheaper mode (`profile`) and the
/// reference, the shift of the mean and whether it is within the reference seeds' spread.
pub(crate) fn gravity_check_table(
    md: &mut String,
    quantities: &[GravityQuantity],
    all_within_spread: bool,
) -> Result<()> {
    writeln!(md, "| quantity | cheaper gravity | reference gravity | shift of the mean | reference sd | within spread | shift / its standard error |\n|---|---|---|---|---|---|---|")?;
    for q in quantities {
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} |",
            q.quantity,
            ms(&q.profile),
            ms(&q.reference),
            q.shift.map_or("—".into(), sig),
            q.reference_sd.map_or("—".into(), sig),
            match q.within_spread {
                Some(true) => "yes",
                Some(false) => "**NO**",
                None => "—",
            },
            q.shift_over_standard_error
                .map_or("—".into(), |t| format!("{t:.2}"))
        )?;
    }
    writeln!(
        md,
        "\n**All within spread: {}.**\n",
        if all_within_spread {
            "yes"
        } else {
            "NO — the cheaper gravity mode is not shown to be harmless"
        }
    )?;
    writeln!(md, "The criterion: a cheaper mode passes when its shift is below the reference seeds' sd. The last column is the shift over its Welch standard error √(sd₁²/n₁ + sd₂²/n₂): |t| ≲ 2 means these seeds cannot tell the two modes apart.\n")?;
    Ok(())
}

/// A sample as the bridges tables print it.
fn ms(s: &crate::stats::Sample) -> String {
    sample_text(s, 1.0)
}

/// A named quantity of a run set, printed (`—` for a name it does not have).
fn quantity(d: &RunStats, name: &str) -> String {
    d.quantity(name).map_or("—".into(), ms)
}
