//! The report's protocol-study section.

use super::values::{ProtocolValues, SettleLengthValues};
use crate::bridges::report::paper_cone_projection;
use crate::report::expected::{compare, ExpectedFile};
use crate::report::format::{json_num, json_text, sample_text, sig, stat_text};
use anyhow::Result;
use std::fmt::Write;

/// The protocol matrix: one row per reading of the paper's unstated set-up, each §4
/// number of L1 2–3 set against the paper's with the report's own rule (printed precision plus
/// the seed spread), then the conclusion the rows support.
pub(crate) fn protocol_section(
    md: &mut String,
    pr: &ProtocolValues,
    file: &ExpectedFile,
    sim_source: &str,
    paper_fidelity: bool,
) -> Result<()> {
    writeln!(
        md,
        "## Which reading of the set-up gives the paper's bridges?\n"
    )?;
    writeln!(md, "System {} over seeds {} ({sim_source}). Each row changes one choice from the base, a combination `a+b` two (settled cohesive, friction cap `adhesive_net`, contact-only van der Waals, +10 % every 5 s, 0.5 m boulders); configs/profiles/*.toml `[bridges.protocol]` says why each reading is plausible. A cell is `mean ± sd` and ✓ where the paper's value lies within its printed precision plus the seeds' spread (the rule of the table above), ✗ where not, `?` where that band is wider than the value. Slow ramp: the interval × {}.\n",
        pr.system, json_text(&pr.seeds), json_num(pr.ramp_interval_factor))?;
    // (column title, stats key, expected row, scale to the printed unit)
    let columns: [(&str, &str, &str, f64); 7] = [
        ("radius [m]", "bridge_radius_m", "bridge_radius_L1", 1.0),
        (
            "centre packing",
            "centre_packing_fraction",
            "bridge_centre_packing_min",
            1.0,
        ),
        (
            "onset Δf [N]",
            "onset_delta_f_n",
            "bridge_onset_delta_f_L1",
            1.0,
        ),
        (
            "slope [N/m]",
            "linear_slope_n_per_m",
            "bridge_slope_L1",
            1.0,
        ),
        (
            "yield, max tension / section [Pa]",
            "yield_stress_pa",
            "bridge_yield_stress_L1",
            1.0,
        ),
        (
            "yield, Δf / section [Pa]",
            "yield_delta_f_over_section_pa",
            "bridge_yield_stress_L1",
            1.0,
        ),
        (
            "tension fraction [%]",
            "tension_fraction_at_yield",
            "bridge_tension_fraction",
            100.0,
        ),
    ];
    let expected = |id: &str| file.value.iter().find(|e| e.id == id);
    write!(md, "| reading | seeds |")?;
    for (title, ..) in &columns {
        write!(md, " {title} |")?;
    }
    writeln!(md, " max tension [N] | settled, apart |")?;
    write!(md, "|---|---|")?;
    for _ in &columns {
        write!(md, "---|")?;
    }
    writeln!(md, "---|---|")?;
    write!(md, "| paper | — |")?;
    for (_, _, id, _) in &columns {
        write!(
            md,
            " {} |",
            expected(id).map_or("—".to_string(), |e| {
                let b = match e.kind.as_str() {
                    "lower_bound" => "≥ ",
                    "upper_bound" => "≤ ",
                    "approx" => "~",
                    _ => "",
                };
                format!("{b}{}", e.printed)
            })
        )?;
    }
    writeln!(md, " — | — |")?;
    let mut matches: Vec<(String, Vec<&str>)> = vec![];
    for r in &pr.readings {
        let name = r.reading.as_str();
        // The expected rows point into the stats as `values.json` writes them.
        let st = serde_json::to_value(&r.stats)?;
        write!(md, "| `{name}` | {} |", r.runs.len())?;
        let mut hit = vec![];
        for (title, key, id, scale) in &columns {
            let Some(e) = expected(id) else {
                write!(md, " — |")?;
                continue;
            };
            let mut e = e.clone();
            e.pointer = format!("/{key}");
            e.scale = *scale;
            let c = compare(&e, Some(&st))?;
            let mark = match c.status {
                "pass" => "✓",
                "MISMATCH" => "✗",
                "unresolved" => "?",
                _ => "—",
            };
            if c.status == "pass" {
                hit.push(*title);
            }
            match c.reproduced {
                Some(_) => write!(md, " {} {mark} |", stat_text(c.reproduced, c.sd, c.n))?,
                None => write!(md, " not measured |")?,
            }
        }
        writeln!(
            md,
            " {} | {}, {} |",
            sample_text(&r.stats.max_tension_n, 1.0),
            if r.stats.all_settled {
                "all settled"
            } else {
                "NOT all settled"
            },
            if r.stats.all_apart {
                "all apart"
            } else {
                "not all apart"
            }
        )?;
        matches.push((name.to_string(), hit));
    }
    // The row also gives the largest force and the measured correction factors;
    // §4.3's factors at yield, one reading per row, against the paper's assumed values.
    writeln!(md, "\nThe same readings' largest force and §4.3 correction factors at yield (as in the layer series' table below; the paper's values are those its Eq. 4 assumes):\n")?;
    let factor_cols: [(&str, &str); 6] = [
        ("max Δf while connected [N]", "max_connected_delta_f_n"),
        ("projection on the pull axis", "cone_mean_abs_cos_at_yield"),
        ("net tension / (A_h r̄ / 2)", "tension_force_ratio_at_yield"),
        ("coordination", "coordination_at_yield"),
        ("s_yy direct [N/m]", "s_yy_direct_n_per_m"),
        ("s_yy factors × ideal law [N/m]", "s_yy_product_n_per_m"),
    ];
    write!(md, "| reading |")?;
    for (title, _) in &factor_cols {
        write!(md, " {title} |")?;
    }
    writeln!(md, "\n|---|{}", "---|".repeat(factor_cols.len()))?;
    let paper_cone = paper_cone_projection();
    writeln!(
        md,
        "| paper | — | (3/π) sin(π/3) = {} | 1/11.25 = {} | 4.5 | 1.56e-4 | 1.56e-4 |",
        sig(paper_cone),
        sig(1.0 / 11.25)
    )?;
    for r in &pr.readings {
        write!(md, "| `{}` |", r.reading)?;
        for (_, key) in &factor_cols {
            match r.stats.quantity(key).filter(|v| v.mean().is_some()) {
                Some(v) => write!(md, " {} |", sample_text(v, 1.0))?,
                None => write!(md, " not measured |")?,
            }
        }
        writeln!(md)?;
    }
    // The conclusion follows from the rows, so it moves when they do.
    let geometry_and_strength: Vec<&str> = matches
        .iter()
        .filter(|(_, h)| h.contains(&"radius [m]") && h.iter().any(|t| t.starts_with("yield")))
        .map(|(n, _)| n.as_str())
        .collect();
    writeln!(md)?;
    let sure = if paper_fidelity {
        "at the paper's grain counts, so it is a replication result; its certainty is that of the seeds shown (a reading's ✓ or ✗ can move with more seeds only where its band is close to the paper's value)"
    } else {
        "from a reduced-fidelity profile, so it exercises the study and is not a replication result; `make paper` runs it at the paper's grain counts"
    };
    if geometry_and_strength.is_empty() {
        writeln!(md, "**Conclusion.** No reading tried here gives the paper's L1 2–3 bridge radius together with its yield stress (either reading of yield): the §4 numbers do not follow from the stated model under any of these set-ups. Matched numbers per reading: {}. This table is {sure}. Still untried: the cited settling method (Sanchez et al. 2004; Sánchez & Scheeres 2011) could not be built as a reading, because its method text is not reachable offline (the stored copies hold abstracts only; docs/literature.md records the search), so the base's settling (dissipative, quenched, verified free) remains the project's documented choice.\n",
            matches.iter().map(|(n, h)| format!("`{n}`: {}", if h.is_empty() { "none".to_string() } else { h.join(", ") })).collect::<Vec<_>>().join("; "))?;
    } else {
        writeln!(md, "**Conclusion.** The reading(s) {} give the paper's L1 2–3 bridge radius together with a yield stress within its precision; the other rows do not. This table is {sure}. A reading that matches becomes the paper profile only after it also matches L1–L4 and the grain-size sweep.\n",
            geometry_and_strength.iter().map(|n| format!("`{n}`")).collect::<Vec<_>>().join(", "))?;
    }
    Ok(())
}

/// The settle-length reading: radius and centre packing when the E_r criterion ended the base
/// settle, and when the continued settle found the geometry still, per layer count.
pub(crate) fn settle_length_section(md: &mut String, v: &SettleLengthValues) -> Result<()> {
    let g = &v.geometry;
    writeln!(
        md,
        "### How long the bridges settle
"
    )?;
    writeln!(md, "The paper ends its settles at E_r < 1e-6. Here each base settle of the layer series is continued on its own clock, with the same damping and criterion, until the bridge has also stopped changing shape: measured every {} s, the mid-plane radius and the centre packing each span at most their seed spread ({} m and {}) over the last {} % of the settle. A run that never meets it within its guard says so.\n",
        json_num(g.every_s), json_num(g.radius_tol_m), json_num(g.packing_tol),
        g.window_fraction * 100.0)?;
    writeln!(md, "| system | base settle ends [s] | radius then [m] | centre packing then | still at [s] | radius [m] | centre packing | every seed still |\n|---|---|---|---|---|---|---|---|")?;
    for s in &v.systems {
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            s.system,
            sample_text(&s.base_time_s, 1.0),
            sample_text(&s.radius_at_base_end_m, 1.0),
            sample_text(&s.packing_at_base_end, 1.0),
            sample_text(&s.time_s, 1.0),
            sample_text(&s.radius_m, 1.0),
            sample_text(&s.centre_packing_fraction, 1.0),
            if s.all_still { "yes" } else { "**no**" },
        )?;
    }
    writeln!(md)?;
    // Each bridge's shape as it is at rest, in words.
    for s in &v.systems {
        let r = s.radius_m.mean().unwrap_or(f64::NAN);
        let half = s.cell_half_width_m;
        let early: Vec<f64> = s
            .runs
            .iter()
            .filter_map(|run| run.series.iter().find_map(|x| x[1]))
            .collect();
        let early_mean = early.iter().sum::<f64>() / early.len().max(1) as f64;
        let shape = if r > 0.8 * half {
            "a sheet reaching the periodic cell's edge"
        } else if r > 0.5 * half {
            "a disc-shaped sheet, well inside the cell, not a neck"
        } else {
            "a neck"
        };
        writeln!(
            md,
            "- {}: at rest, {shape}: mid-plane radius {:.3} m of the cell's {:.2} m half-width ({:.0} %), centre packing {:.3}; the radius at the first snapshot where an edge was found was {:.3} m.",
            s.system,
            r,
            half,
            100.0 * r / half,
            s.centre_packing_fraction.mean().unwrap_or(f64::NAN),
            early_mean
        )?;
    }
    writeln!(md)?;
    Ok(())
}
