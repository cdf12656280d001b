//! The report's accuracy section: what each knob's accuracy costs.

use super::values::AccuracyValues;
use crate::report::format::json_num;
use anyhow::Result;
use serde_json::Value;

pub(crate) fn pct(v: &Value) -> String {
    match v.as_f64() {
        Some(0.0) => "0".into(),
        Some(x) if x < 1e-3 => format!("{:.1e} %", 100.0 * x),
        Some(x) => format!("{:.2} %", 100.0 * x),
        None => "—".into(),
    }
}

pub(crate) fn num(v: &Value, digits: usize) -> String {
    v.as_f64().map_or("—".into(), |x| format!("{x:.digits$}"))
}

/// The report's section: per study a table of every run (its cost from `timing.json`, its
/// errors from `values.json`), the spread, whether the profile is on the Pareto front, and the
/// analytic tolerances.
pub(crate) fn report_section(
    md: &mut String,
    v: &AccuracyValues,
    t: &Value,
    profile: &str,
) -> Result<()> {
    use super::figures::{points, Point, NOISE};
    use std::fmt::Write;
    writeln!(md, "\n## What accuracy costs in time (stage `accuracy`)\n")?;
    if t.is_null() {
        writeln!(md, "*Built from the pinned record, which holds no wall times (they depend on the machine and its load): the cost columns are empty and the Pareto verdicts left out; the errors are the record's. A run's own `REPORT.md` has both.*\n")?;
    }
    writeln!(md, "One knob at a time, each run against the **finest value of its own axis** (most steps per contact, exact gravity every step, the stiffest k_n, the most grains, the lowest E_r, the longest hold between spin kicks; for the Verlet skin, which must change no bit, the profile's own value): a run finest in every knob at once would cost the product of the axes' extra costs. The profile's own run is on every axis. Each error is |x − x_ref| / |x_ref| per headline number; *error / spread* divides it by the seed spread (sd / |mean| of the profile's settings over independent seeds), and the RMS over the numbers is the figure's y. Settling is chaotic: a run that differs from its reference by a single bit is another draw of the packing, and two independent draws differ by √2 × the spread, so an RMS error / spread below √2 ≈ 1.41 says the knob's effect is not resolved from chance; only errors above it are the knob's. Cost is measured in the `accuracy` stage's own process, so every ratio compares runs under one load: each run's simulation is rebuilt from its own end state with its own settings (contact law, gravity mode and refresh, grain count, skin), stepped in turn with the other runs (forwards, then backwards, several times), and its median time per step × its steps (preparation and measurement, deterministic) is its cost; *× profile* is that over the profile run's. A settled state steps about as fast as a settling one except for neighbour-list rebuilds, so the Verlet skin's cost is the least well caught. *Recorded × profile* is the ratio of the wall times the cache recorded when the runs' stages ran: those ran at different times and loads (or on other machines, for imported entries), so they are context, not the measurement.\n")?;
    for (study, what, system, data) in [
        ("bridge", "Bridge", v.bridge_system.clone(), &v.bridge),
        (
            "pile",
            "Aggregate",
            format!("B = {}", json_num(v.pile_bond_number)),
            &v.pile,
        ),
    ] {
        let Some(data) = data else {
            continue;
        };
        let rows = &data.rows;
        let times = t[study].as_array().cloned().unwrap_or_default();
        let names: Vec<String> = data.spread.keys().cloned().collect();
        writeln!(md, "### {what} ({system}, profile `{profile}`)\n")?;
        let mut head =
            "| axis | run | settled | cost [s] | × profile | recorded × profile | preparation steps × profile |"
                .to_string();
        let mut rule = "|---|---|---|---|---|---|---|".to_string();
        for n in &names {
            head.push_str(&format!(" {n} |"));
            rule.push_str("---|");
        }
        head.push_str(" RMS error / spread | same bits as profile |");
        rule.push_str("---|---|");
        writeln!(md, "{head}\n{rule}")?;
        for (i, r) in rows.iter().enumerate() {
            let tm = times.get(i).unwrap_or(&Value::Null);
            let mut line = format!(
                "| {} | `{}`{}{} | {} | {} | {} | {} | {} |",
                r.axis,
                r.label,
                if r.is_reference { " (reference)" } else { "" },
                if r.is_profile { " (profile)" } else { "" },
                match r.settled {
                    Some(true) => "yes",
                    Some(false) => "**no**",
                    None => "—",
                },
                num(&tm["cost_s"], 1),
                num(&tm["cost_over_profile"], 2),
                num(&tm["recorded_wall_over_profile"], 2),
                num_of(r.steps_over_profile, 2),
            );
            for n in &names {
                if r.is_reference {
                    line.push_str(" ref |");
                } else {
                    let e = r.errors.get(n);
                    line.push_str(&format!(
                        " {} ({}) |",
                        pct_of(e.and_then(|e| e.relative_error)),
                        num_of(e.and_then(|e| e.over_spread), 2)
                    ));
                }
            }
            line.push_str(&format!(
                " {} | {} |",
                if r.is_reference {
                    "ref".into()
                } else {
                    num_of(r.rms_error_over_spread, 2)
                },
                if r.identical_to_profile_run {
                    "yes"
                } else {
                    "no"
                }
            ));
            writeln!(md, "{line}")?;
        }
        let mut line = "| seed spread | relative sd over the seeds | | | | | |".to_string();
        for (_, s) in &data.spread {
            line.push_str(&format!(" {} (n = {}) |", pct_of(s.relative_sd), s.n));
        }
        line.push_str(" 1 | |");
        writeln!(md, "{line}\n")?;
        writeln!(
            md,
            "Each cell: relative error (error / spread). `ref`: the axis's reference.\n"
        )?;
        // The profile's place on each axis's front (errors on one axis share a reference).
        let pts = points(data, &t[study]);
        let mut verdicts = vec![];
        for p in pts.iter().filter(|p| p.is_profile && !p.is_reference) {
            let axis: Vec<&Point> = pts.iter().filter(|q| q.axis == p.axis).collect();
            let err = |q: &Point| if q.is_reference { 0.0 } else { q.error };
            let dominated_by: Vec<&str> = axis
                .iter()
                .filter(|q| q.cost_s < p.cost_s && err(q) < p.error)
                .map(|q| q.label.as_str())
                .collect();
            let place = if dominated_by.is_empty() {
                "on its front".to_string()
            } else {
                format!("dominated by `{}`", dominated_by.join("`, `"))
            };
            let noise = if p.error < NOISE {
                ", below √2 (two seeds differ by as much: the knob's effect is not resolved)"
            } else {
                ", above √2 (beyond what another seed gives)"
            };
            // A run that ended on its settle guard compares where the guard cut it, not a
            // settled packing: say so where the profile's run or the axis's reference did.
            let unsettled = |reference: bool| {
                data.rows.iter().any(|r| {
                    r.axis == p.axis
                        && (if reference {
                            r.is_reference
                        } else {
                            r.label == p.label
                        })
                        && r.settled == Some(false)
                })
            };
            let guard = match (unsettled(false), unsettled(true)) {
                (true, true) => " — the profile's run and the reference both ended on the settle guard, not settled, so this compares two unsettled packings",
                (true, false) => " — the profile's run ended on the settle guard, not settled, so its error is partly the guard's",
                (false, true) => " — the reference ended on the settle guard, not settled",
                (false, false) => "",
            };
            verdicts.push(format!(
                "{}: RMS error / spread {:.2}, {place}{noise}{guard}",
                p.axis.replace('_', " "),
                p.error
            ));
        }
        if !verdicts.is_empty() {
            writeln!(
                md,
                "The profile's run on each axis: {}.\n",
                verdicts.join("; ")
            )?;
        }
        if study == "pile" {
            writeln!(md, "The failure spin is resolved to one kick ({} ω_sph): an error of one kick is the smallest it can show. On the body-size axis (`n_boulders`) the bulk radius is left out: it grows as N^⅓ by construction, so it measures the size, not an error of the smaller body.\n", json_num(v.pile_failure_spin_resolution_over_omega_sph))?;
        }
    }
    let a = &v.analytic;
    {
        let rows = &a.rd.rows;
        writeln!(
            md,
            "### Analytic: Carlson's R_D tolerance (ellipsoid {:?} m, index symbols A_i)\n",
            a.rd.ellipsoid_axes_m.to_vec()
        )?;
        writeln!(md, "| tolerance r | max relative error of A_i | |ΣA_i − 2| / 2 | time per call [s] | × reference |\n|---|---|---|---|---|")?;
        let times = t["analytic"]["rd"].as_array().cloned().unwrap_or_default();
        for (i, r) in rows.iter().enumerate() {
            let tm = times.get(i).unwrap_or(&Value::Null);
            writeln!(
                md,
                "| {:e}{} | {:.2e} | {:.2e} | {} | {} |",
                r.tolerance,
                if r.is_reference {
                    " (the engine's)"
                } else {
                    ""
                },
                r.max_relative_error,
                r.sum_minus_two_over_two,
                tm["s_per_call"]
                    .as_f64()
                    .map_or("—".to_string(), |x| format!("{x:.3e}")),
                num(&tm["time_over_reference"], 2)
            )?;
        }
    }
    {
        let rows = &a.quadrature.rows;
        writeln!(md, "\n### Analytic: log-Simpson quadrature of the Appendix's mean radius against its closed form\n")?;
        writeln!(
            md,
            "| r0 [m] | intervals | relative error | time per evaluation [s] |\n|---|---|---|---|"
        )?;
        let times = t["analytic"]["quadrature"]
            .as_array()
            .cloned()
            .unwrap_or_default();
        for (i, r) in rows.iter().enumerate() {
            let tm = times.get(i).unwrap_or(&Value::Null);
            writeln!(
                md,
                "| {:e} | {} | {:.2e} | {} |",
                r.smallest_radius_m,
                r.intervals,
                r.relative_error,
                tm["s_per_evaluation"]
                    .as_f64()
                    .map_or("—".to_string(), |x| format!("{x:.3e}"))
            )?;
        }
        writeln!(md, "\nThe analytic stages use the closed forms (the quadrature is their tests' independent check) and R_D at r = 1e-16; the tables show what a looser tolerance or a coarser quadrature would save and lose. Times are medians of 5 repeats measured in the `accuracy` stage's own process.\n")?;
    }
    Ok(())
}

/// [`pct`] of a typed value.
pub(crate) fn pct_of(v: Option<f64>) -> String {
    pct(&v.map_or(Value::Null, Value::from))
}

/// [`num`] of a typed value.
pub(crate) fn num_of(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".into(), |x| format!("{x:.digits$}"))
}
