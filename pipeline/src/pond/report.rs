//! The report's §4.4.1 section: the pond.

use super::values::PondValues;
use crate::report::format::{json_num, sample_text, sig};
use anyhow::Result;
use std::fmt::Write;

/// §4.4.1: the boulder pulled out of a regolith pond, beside the paper's 0.04 N, the L4 2–3
/// bridge and the effective-area model.
pub(crate) fn pond_section(md: &mut String, r: &PondValues, source: &str) -> Result<()> {
    writeln!(
        md,
        "\n## The boulder in a regolith pond (§4.4.1, Figs. 9–10) — {source}\n"
    )?;
    writeln!(md, "A 1 m boulder (the bridges') half-immersed in a hemispherical bowl of cohesive grains (C_s = 1, 1/d law) in a uniform 1 milli-g field, pulled vertically. Terms declared by the scene: contacts (linear spring–dashpot, tangential spring with the adhesive Coulomb cap, van der Waals cohesion between grains and grain–boulder), the uniform field, a non-cohesive bowl wall; no self-gravity, no periodic box. The weight (16.4 N) comes off along a 20 s raised cosine, then Δf = F − W grows from one grain–boulder bond with an e-folding time of 20 s (crates/experiments/src/pond/pull.rs says why). Detachment is read two ways: Δf when the boulder has risen half a smallest grain (the paper's \"force at which the boulder begins to move significantly\"), and the largest downward pull of the grains on the boulder over every step.\n")?;
    writeln!(md, "| container radius [m] | Δf at onset [N] | largest regolith tension [N] | at Δf = 0 (the hold): largest regolith tension [N] | rise speed [mm/s] | rise when the ramp starts [mm] | grains lifted out | all out | all settled |\n|---|---|---|---|---|---|---|---|---|")?;
    for c in &r.containers {
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            json_num(c.radius_m),
            sample_text(&c.onset_delta_f_n, 1.0),
            sample_text(&c.max_tension_n, 1.0),
            sample_text(&c.zero_pull.max_regolith_tension_n, 1.0),
            sample_text(&c.zero_pull.rise_speed_m_s, 1e3),
            sample_text(&c.zero_pull.rise_at_ramp_start_m, 1e3),
            sample_text(&c.grains_lifted, 1.0),
            c.all_out,
            c.all_settled
        )?;
    }
    // Newton at zero net pull: what the onset reading means depends on it.
    let (pushed, pulls) = r.containers.iter().fold((0, 0), |(a, b), c| {
        (a + c.zero_pull.pushed_out, b + c.zero_pull.pulls)
    });
    if pulls > 0 {
        writeln!(md, "\nAt zero net pull (the hold between the unload and the ramp, Δf = 0 exactly) the boulder is weightless and only the grains act on it. In {pushed} of {pulls} pulls their net force points **up** at every sample of the hold (largest regolith tension < 0) while the boulder rises{}.",
            if pushed == pulls {
                ": the bed cannot hold a weightless boulder, it pushes it out with no pull at all. Its detachment force is therefore ≤ 0, and the onset Δf in the table (read when the rise passes half a grain, on the ramp's first steps, which start from one grain–boulder bond) is only an upper bound of it"
            } else if pushed > 0 {
                "; in those the onset Δf is only an upper bound of a detachment force ≤ 0"
            } else {
                ""
            })?;
    }
    let finite = |x: f64| Some(x).filter(|x| x.is_finite());
    for c in &r.container_independence {
        writeln!(
            md,
            "\nContainer {} m ({}) against the base: difference {} N, 2 standard errors {} N: **{}**.",
            json_num(c.radius_m),
            if c.seeds == 1 {
                "one seed, a single draw set against the base's seed spread, sd × √(1 + 1/n)".to_string()
            } else {
                format!("{} seeds", c.seeds)
            },
            finite(c.difference_n).map_or("—".into(), sig),
            finite(c.two_standard_errors_n).map_or("—".into(), sig),
            c.verdict
        )?;
    }
    if let Some(rc) = &r.rate_check {
        let o = |k: usize| rc.onset_delta_f_n[k].map_or("—".into(), sig);
        writeln!(md, "\nRate check (first pond, e-folding time × {}): Δf at onset {} N → {} N (relative change {}); largest tension {} N → {} N.",
            json_num(rc.factor), o(0), o(1),
            rc.relative_change.map_or("—".into(), sig),
            rc.max_tension_n[0].map_or("—".into(), sig),
            rc.max_tension_n[1].map_or("—".into(), sig))?;
    }
    let m = &r.effective_area_model;
    let show = |v: Option<f64>| v.map_or("not run in this profile".to_string(), sig);
    writeln!(md, "\n| quantity | paper | simulated |\n|---|---|---|")?;
    writeln!(
        md,
        "| net detachment force | {} N | {} N |",
        json_num(r.paper_detachment_n),
        show(r.detachment_n)
    )?;
    writeln!(
        md,
        "| largest force to break the L4 2–3 bridge | {} N | {} N |",
        json_num(r.paper_l4_bridge_n),
        show(r.our_l4_bridge_max_tension_n)
    )?;
    writeln!(
        md,
        "| pond ÷ L4 2–3 bridge | {} | {} |",
        sig(r.paper_ratio_to_l4),
        show(r.our_ratio_to_l4)
    )?;
    writeln!(md, "| effective-area model 2πR² s_yy / r̄ | {} N (printed s_yy = {} N/m) | {} (our s_yy = {}) |",
        sig(m.force_printed_s_yy_n), json_num(m.printed_s_yy_n_per_m),
        m.force_our_s_yy_n.map_or("—".into(), |f| format!("{} N", sig(f))),
        m.our_s_yy_n_per_m.map_or("not run".into(), |s| format!("{} N/m", sig(s))))?;
    writeln!(md, "\nA negative Δf at onset means the boulder began to rise before its weight was fully compensated: the grains under it push it up (the bed's elastic rebound and its granular buoyancy) harder than the cohesion holds it. The model's force uses this profile's mean grain radius, {} m.\n", sig(m.mean_grain_radius_m))?;
    Ok(())
}
