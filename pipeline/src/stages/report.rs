//! The report: every number in `expected/paper.toml` beside the reproduced value, and every figure.
//!
//! Tolerances come only from how the paper printed a number (see the rule in
//! `expected/paper.toml`), never from the value reproduced here.

use crate::config::Config;
use crate::dag::{Outputs, StageInput};
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::fmt::Write;

/// One published number.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Expected {
    pub id: String,
    pub what: String,
    /// Section, equation, table or figure of the paper.
    #[serde(rename = "where")]
    pub location: String,
    /// The number as printed (its digits set the tolerance).
    pub printed: String,
    pub unit: String,
    /// `exact` (as printed), `approx` ("~", "about": the last digit itself is uncertain), or
    /// `lower_bound` ("over").
    pub kind: String,
    /// Where the reproduced value lives: stage and JSON pointer into its `values.json`.
    pub stage: String,
    pub pointer: String,
    /// Multiplier from the stage's SI value to the printed unit (e.g. 1e3 for m → mm).
    #[serde(default = "one")]
    pub scale: f64,
    /// Why the replication differs, when it does (written after reading the difference; never a
    /// reason to change the tolerance).
    #[serde(default)]
    pub note: String,
}

fn one() -> f64 {
    1.0
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExpectedFile {
    pub value: Vec<Expected>,
}

impl Expected {
    /// The printed value and its tolerance: half a unit in the last printed significant digit
    /// (`exact`), a whole unit (`approx`). Trailing zeros of an integer are not significant.
    pub fn paper_value_and_tolerance(&self) -> Result<(f64, f64)> {
        let s = self.printed.trim();
        let v: f64 = s
            .parse()
            .with_context(|| format!("expected `{}`: printed `{s}` is not a number", self.id))?;
        let mantissa = s.split(['e', 'E']).next().unwrap_or(s);
        let exp: i32 = s
            .split(['e', 'E'])
            .nth(1)
            .map_or(Ok(0), |e| e.parse())
            .unwrap_or(0);
        let last_digit_exp = match mantissa.split_once('.') {
            Some((_, frac)) => -(frac.len() as i32),
            None => {
                mantissa.trim_start_matches('-').len() as i32
                    - mantissa
                        .trim_start_matches('-')
                        .trim_end_matches('0')
                        .len()
                        .max(1) as i32
            }
        } + exp;
        let ulp = 10f64.powi(last_digit_exp);
        let tol = match self.kind.as_str() {
            "exact" => 0.5 * ulp,
            "approx" => ulp,
            "lower_bound" => 0.0,
            k => bail!(
                "expected `{}`: kind `{k}` is not one of exact, approx, lower_bound",
                self.id
            ),
        };
        Ok((v, tol))
    }
}

pub fn load_expected(config: &Config) -> Result<ExpectedFile> {
    let path = config.root.join("expected/paper.toml");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
}

pub fn params(config: &Config) -> Value {
    // A broken expected file must fail the report stage (with the message), not the whole DAG.
    match load_expected(config) {
        Ok(e) => json!({"expected": e, "profile": config.profile_name,
                        "bridges_enabled": config.profile.bridges.enabled}),
        Err(e) => json!({"error": format!("{e:#}")}),
    }
}

#[derive(Serialize)]
pub struct Comparison {
    pub id: String,
    pub paper: f64,
    pub tolerance: f64,
    pub reproduced: Option<f64>,
    pub relative_difference: Option<f64>,
    pub status: &'static str,
}

pub fn compare(e: &Expected, values: Option<&Value>) -> Result<Comparison> {
    let (paper, tolerance) = e.paper_value_and_tolerance()?;
    let reproduced = values
        .and_then(|v| v.pointer(&e.pointer))
        .and_then(Value::as_f64)
        .map(|x| x * e.scale);
    let (rel, status) = match reproduced {
        None => (None, "missing"),
        Some(r) => {
            let ok = if e.kind == "lower_bound" {
                r >= paper
            } else {
                (r - paper).abs() <= tolerance
            };
            (
                Some((r - paper) / paper.abs().max(f64::MIN_POSITIVE)),
                if ok { "pass" } else { "MISMATCH" },
            )
        }
    };
    Ok(Comparison {
        id: e.id.clone(),
        paper,
        tolerance,
        reproduced,
        relative_difference: rel,
        status,
    })
}

fn sig(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&x.abs()) {
        format!("{}", (x * 1e4).round() / 1e4)
            .chars()
            .take(10)
            .collect()
    } else {
        format!("{x:.4e}")
    }
}

pub fn report(input: &StageInput) -> Result<Outputs> {
    if let Some(err) = input.params.get("error").and_then(Value::as_str) {
        bail!("{err}");
    }
    let file: ExpectedFile = serde_json::from_value(input.params["expected"].clone())?;
    let profile = input.params["profile"].as_str().unwrap_or("?");
    let values = |stage: &str| -> Option<Value> {
        input
            .upstream
            .get(stage)?
            .get("values.json")
            .and_then(|b| serde_json::from_slice(b).ok())
    };

    let mut md = String::new();
    writeln!(md, "# Replication report: Sánchez & Scheeres (2014)\n")?;
    writeln!(md, "Generated by `rubble run` (profile `{profile}`). Analytic stages do not depend on the profile; simulation stages say which profile produced them. Tolerances are set by the paper's printed precision only: half a unit in the last printed digit, a whole unit where the paper says \"~\" or \"about\", and a bound where it says \"over\". `MISMATCH` rows stay visible with their explanation.\n")?;
    if input.params["bridges_enabled"].as_bool() != Some(true) {
        writeln!(md, "> **Granular-bridge simulations (§4, Figs. 3–8) were not run in this profile** (`bridges.enabled = false` in configs/profiles/{profile}.toml, which says why). Their numbers are not in this report.\n")?;
    } else {
        writeln!(md, "> Granular-bridge simulations (§4) run in this profile, but their numbers are not yet compared here (issue 4 is open: ensembles, the paper-fidelity runs and their rows in expected/paper.toml are still to come); see `../bridges/values.json` and `../fig_bridges/`.\n")?;
    }
    let missing: Vec<&str> = ["population", "fig_population"]
        .into_iter()
        .filter(|s| !input.upstream.contains_key(*s))
        .collect();
    if !missing.is_empty() {
        writeln!(md, "> **Not available in this run:** {} (see the run's error output; the LCDB data file is probably missing or has the wrong hash). Their rows show `missing`.\n", missing.join(", "))?;
    }
    writeln!(
        md,
        "| id | quantity | where | paper | reproduced | unit | rel. diff | tol. | status |"
    )?;
    writeln!(md, "|---|---|---|---|---|---|---|---|---|")?;
    let mut comparisons = vec![];
    let mut notes = vec![];
    let (mut pass, mut mismatch, mut absent) = (0, 0, 0);
    for e in &file.value {
        let c = compare(e, values(&e.stage).as_ref())?;
        match c.status {
            "pass" => pass += 1,
            "MISMATCH" => mismatch += 1,
            _ => absent += 1,
        }
        let shown_tol = if e.kind == "lower_bound" {
            "≥".to_string()
        } else {
            format!("±{}", sig(c.tolerance))
        };
        let status = if c.status == "MISMATCH" && !e.note.is_empty() {
            notes.push(format!("- **{}** ({}): {}", e.id, e.location, e.note));
            "MISMATCH (see note)".to_string()
        } else {
            c.status.to_string()
        };
        writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            e.id,
            e.what,
            e.location,
            e.printed,
            c.reproduced.map_or("—".into(), sig),
            e.unit,
            c.relative_difference
                .map_or("—".into(), |r| format!("{:+.2}%", 100.0 * r)),
            shown_tol,
            status
        )?;
        comparisons.push(c);
    }
    writeln!(
        md,
        "\n**{pass} pass, {mismatch} mismatch, {absent} missing** of {} published numbers.\n",
        file.value.len()
    )?;
    if !notes.is_empty() {
        writeln!(md, "## Mismatches explained\n")?;
        for n in &notes {
            writeln!(md, "{n}")?;
        }
        writeln!(md)?;
    }

    writeln!(
        md,
        "## Further reproduced numbers (no printed counterpart)\n"
    )?;
    let extra = |stage: &str, ptr: &str| values(stage).and_then(|v| v.pointer(ptr).cloned());
    let extras: [(&str, &str, &str, &str); 9] = [
        (
            "Largest grain radius of Itokawa for r0 = 1 µm (Appendix, with φ)",
            "size_distribution",
            "/largest_grain_radius_m",
            "m",
        ),
        (
            "Product of the paper's stated correction factors × ideal s_Y",
            "strength",
            "/correction/corrected_s_n_per_m",
            "N/m",
        ),
        (
            "Net cohesion between the two 1 m simulation boulders (Eq. net-cohesion)",
            "strength",
            "/boulder_pair/net_cohesive_force_n",
            "N",
        ),
        (
            "Boulder weight from a 2000-boulder aggregate estimate",
            "table1",
            "/aggregate_estimate/boulder_weight_n",
            "N",
        ),
        (
            "Escape ratio ω_esc²/ω_sph² used (criterion in crates/analytic)",
            "failure",
            "/escape/escape_ratio",
            "",
        ),
        (
            "Objects in Figs. 1 and 12",
            "population",
            "/counts/fig1_fig12_all",
            "",
        ),
        (
            "Binaries (U = 3) in Fig. 13",
            "population",
            "/counts/fig13_binaries_u3",
            "",
        ),
        (
            "Tumblers (D < 10 km) in Fig. 14",
            "population",
            "/counts/fig14_tumblers",
            "",
        ),
        (
            "2008 TC3 diameter in the LCDB",
            "population",
            "/tc3/diameter_km",
            "km",
        ),
    ];
    for (what, stage, ptr, unit) in extras {
        let v =
            extra(stage, ptr).map_or("—".to_string(), |v| v.as_f64().map_or(v.to_string(), sig));
        writeln!(md, "- {what}: **{v}** {unit}")?;
    }
    if let Some(cuts) = extra("failure", "/escape/cutoffs").and_then(|v| v.as_array().cloned()) {
        writeln!(md, "\nEscape cut-off diameters (binary density):\n")?;
        for c in cuts {
            writeln!(
                md,
                "- {}: {} m",
                c["label"].as_str().unwrap_or("?"),
                sig(c["cutoff_diameter_m"].as_f64().unwrap_or(f64::NAN))
            )?;
        }
    }
    if let Some(r) = extra("population", "/rules") {
        writeln!(
            md,
            "\nSelection rules: all = {}; binaries = {}; tumblers = {}.",
            r["all"], r["binaries"], r["tumblers"]
        )?;
    }

    writeln!(md, "\n## Figures\n")?;
    writeln!(md, "Fig. 2 overlays Apollo grain-size measurements (Mitchell et al. 1972) that are not available as data: only the ideal curves are drawn.\n")?;
    let figs: [(&str, &str, &str); 5] = [
        (
            "fig_size_distribution",
            "fig2",
            "Fig. 2: ideal cumulative weight fractions",
        ),
        (
            "fig_population",
            "fig1",
            "Fig. 1: spin/size of all asteroids, binaries, tumblers",
        ),
        (
            "fig_population",
            "fig12",
            "Fig. 12: strength curves over the population",
        ),
        (
            "fig_population",
            "fig13",
            "Fig. 13: binaries with escape limit",
        ),
        (
            "fig_population",
            "fig14",
            "Fig. 14: tumblers, 2008 TC3 marked",
        ),
    ];
    for (stage, name, caption) in figs {
        if input.upstream.contains_key(stage) {
            writeln!(md, "### {caption}\n\n![{caption}](../{stage}/{name}.png)\n\n[SVG](../{stage}/{name}.svg)\n")?;
        } else {
            writeln!(
                md,
                "### {caption}\n\n(not produced in this run: stage `{stage}` did not complete)\n"
            )?;
        }
    }
    let mut out = Outputs::new();
    out.insert("REPORT.md".into(), md.into_bytes());
    out.insert(
        "comparisons.json".into(),
        serde_json::to_vec_pretty(&comparisons)?,
    );
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e(printed: &str, kind: &str) -> Expected {
        Expected {
            id: "x".into(),
            what: String::new(),
            location: String::new(),
            printed: printed.into(),
            unit: String::new(),
            kind: kind.into(),
            stage: String::new(),
            pointer: String::new(),
            scale: 1.0,
            note: String::new(),
        }
    }

    #[test]
    fn tolerance_follows_printed_digits() {
        let t = |p: &str, k: &str| e(p, k).paper_value_and_tolerance().unwrap().1;
        assert!((t("0.011", "exact") - 0.0005).abs() < 1e-15);
        assert!((t("1.56e-4", "exact") - 0.005e-4).abs() < 1e-15);
        assert!((t("300", "approx") - 100.0).abs() < 1e-9);
        assert!((t("35.64", "exact") - 0.005).abs() < 1e-12);
        assert!((t("4", "approx") - 1.0).abs() < 1e-12);
        assert!((t("400", "exact") - 50.0).abs() < 1e-9);
        assert_eq!(t("100", "lower_bound"), 0.0);
    }
}
