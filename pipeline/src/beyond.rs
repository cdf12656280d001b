//! Beyond the paper: its strength model against bodies measured since 2014
//! (configs/beyond/bodies.toml, every value with its published source).
//!
//! For each body: the cohesion the paper's model needs to hold it together at its spin, size,
//! shape and density (Holsapple's full Drucker–Prager limit at the centre, with the body's
//! published friction angle where there is one, else the paper's conservative 90°), over the
//! corners of the published uncertainties; the mean grain radius the paper's law σ = s_yy / r̄
//! then implies; where it sits against the paper's weak (100 Pa) and strong (3 kPa) regolith;
//! and, beside it, the published cohesion. Stages `beyond` and `fig_beyond`.

use crate::output::{emit, FiguresConfig};
use anyhow::{bail, Context, Result};
use rubble_analytic::ellipsoid::Ellipsoid;
use rubble_analytic::failure;
use rubble_dag::{Outputs, StageInput};
use rubble_figures::{palette, spin, Axis, Figure, Layer};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::path::Path;

/// The bodies file, relative to the repository root.
pub const BODIES_FILE: &str = "configs/beyond/bodies.toml";
/// The alternative cohesion laws.
pub const LAWS_FILE: &str = "configs/beyond/cohesion_laws.toml";

/// The paper's weak and strong regolith strengths [Pa] (§6.1's "weak lunar" and "strong").
const WEAK_PA: f64 = 100.0;
const STRONG_PA: f64 = 3000.0;

/// The bodies file as JSON for the stage's key (its content is an input), or the error that
/// fails the stage with the file and the reason.
pub fn bodies_params(root: &Path) -> Value {
    toml_params(root, BODIES_FILE)
}

/// The cohesion-laws file as JSON for the stage's key, or the error.
pub fn laws_params(root: &Path) -> Value {
    toml_params(root, LAWS_FILE)
}

fn toml_params(root: &Path, file: &str) -> Value {
    let path = root.join(file);
    let parsed = std::fs::read_to_string(&path)
        .map_err(|e| format!("reading {}: {e}", path.display()))
        .and_then(|t| {
            toml::from_str::<toml::Value>(&t).map_err(|e| format!("{}: {e}", path.display()))
        });
    match parsed.and_then(|v| serde_json::to_value(v).map_err(|e| e.to_string())) {
        Ok(v) => v,
        Err(e) => json!({ "error": e }),
    }
}

/// A published value as `(central, low, high)`: a value with its sigmas, a range, or a bound.
fn interval(v: &Value) -> Option<(f64, f64, f64)> {
    let f = |k: &str| v.get(k).and_then(Value::as_f64);
    let (value, low, high) = (f("value"), f("low"), f("high"));
    let (sp, sm) = match (f("sigma"), f("sigma_plus"), f("sigma_minus")) {
        (Some(s), ..) => (s, s),
        (None, Some(p), Some(m)) => (p, m),
        _ => (0.0, 0.0),
    };
    match (value, low, high) {
        (Some(x), Some(l), Some(h)) => Some((x, l.min(x), h.max(x))),
        (Some(x), None, None) => Some((x, x - sm, x + sp)),
        (None, Some(l), Some(h)) => Some((0.5 * (l + h), l, h)),
        (Some(x), Some(l), None) => Some((x, l, x + sp)),
        (Some(x), None, Some(h)) => Some((x, x - sm, h)),
        (None, None, Some(h)) => Some((h, 0.0, h)),
        (None, Some(l), None) => Some((l, l, f64::INFINITY)),
        (None, None, None) => None,
    }
}

/// A body's name without its catalogue number and alternative names, with its epoch in two
/// words where it has one ("Didymos (after DART)").
fn short_name(b: &Value, id: &str) -> String {
    let name = b["name"].as_str().unwrap_or(id);
    let bare = match name.split_once(") ") {
        Some((num, rest)) if num.starts_with('(') => rest,
        _ => name,
    };
    let bare = bare.split(" (").next().unwrap_or(bare);
    match b["epoch"].as_str() {
        Some(e) if e.starts_with("before") => format!("{bare} (before DART)"),
        Some(e) if e.starts_with("after") => format!("{bare} (after DART)"),
        _ => bare.to_string(),
    }
}

/// What the beyond-the-paper stage reads: the bodies and laws files as parsed (or the error
/// that fails the stage), the printed s_yy and the fallback density.
#[derive(Serialize, Deserialize)]
pub struct BeyondParams {
    pub bodies: Value,
    pub laws: Value,
    pub s_yy_n_per_m: f64,
    /// Where a body has no published density: the population's bulk density, ±25 %.
    pub default_density_kg_m3: f64,
}

pub fn beyond(_input: &StageInput, p: BeyondParams) -> Result<Outputs> {
    if let Some(e) = p.bodies.get("error").and_then(Value::as_str) {
        bail!("{e}");
    }
    if let Some(e) = p.laws.get("error").and_then(Value::as_str) {
        bail!("{e}");
    }
    let pb = &p.laws["persson_biele_2022"];
    let law = |key: &str| {
        pb[key]
            .as_f64()
            .with_context(|| format!("{LAWS_FILE}: [persson_biele_2022] needs `{key}` (a number)"))
    };
    let (r_ref, reduction) = (0.5 * law("reference_diameter_m")?, law("reduction")?);
    let rough_radius = |sigma: f64| -> Result<Option<f64>> {
        Ok(if sigma > 0.0 {
            Some(
                rubble_analytic::strength::size_independent_radius_for_strength_m(
                    p.s_yy_n_per_m,
                    sigma,
                    r_ref,
                    reduction,
                )?,
            )
        } else {
            None
        })
    };
    // The paper's predictions (§6: 1, 10 and 100 µm grains; §7: 25 Pa from 12.5 µm) under both
    // laws.
    let mut predictions = vec![];
    for d_um in [1.0f64, 10.0, 100.0] {
        let r = 0.5e-6 * d_um;
        predictions.push(LawPrediction {
            grain_diameter_um: d_um,
            paper_pa: rubble_analytic::strength::yield_strength_pa(p.s_yy_n_per_m, r)?,
            size_independent_pa: rubble_analytic::strength::size_independent_strength_pa(
                p.s_yy_n_per_m,
                r,
                r_ref,
                reduction,
            )?,
        });
    }
    let for_25pa = For25Pa {
        paper_diameter_um: 2e6
            * rubble_analytic::strength::mean_radius_for_strength_m(p.s_yy_n_per_m, 25.0)?,
        size_independent_diameter_um: 2e6 * rough_radius(25.0)?.unwrap_or(f64::NAN),
    };
    let bodies = p.bodies["body"]
        .as_array()
        .with_context(|| format!("{BODIES_FILE}: no [[body]] table"))?;
    let mut rows = vec![];
    for b in bodies {
        let id = b["id"].as_str().unwrap_or("?");
        let need = |key: &str| {
            interval(&b[key]).with_context(|| format!("{BODIES_FILE}: body `{id}` has no `{key}`"))
        };
        let period = need("period_h")?;
        let diameter = need("diameter_m")?;
        let (density, density_assumed) = match interval(&b["bulk_density_kg_m3"]) {
            Some(d) => (d, false),
            None => {
                let d = p.default_density_kg_m3;
                ((d, 0.75 * d, 1.25 * d), true)
            }
        };
        let ratio = |k: &str| interval(&b[k]).map_or(1.0, |r| r.0.min(1.0));
        let (qb, qc) = (ratio("axis_ratio_b_over_a"), ratio("axis_ratio_c_over_a"));
        let shape_assumed =
            b.get("axis_ratio_b_over_a").is_none() && b.get("axis_ratio_c_over_a").is_none();
        let (phi, phi_source) = match interval(&b["friction_angle_deg"]) {
            Some((_, _, hi)) if hi.is_finite() => (
                hi.min(90.0),
                "published (its upper bound where only that is given)",
            ),
            Some((v, ..)) => (v.min(90.0), "published"),
            None => (90.0, "the paper's conservative 90° (none published)"),
        };
        let required = |p_h: f64, d_m: f64, rho: f64| -> Result<f64> {
            // D is read as the volume-equivalent diameter of the ellipsoid a ≥ b ≥ c.
            let a = 0.5 * d_m / (qb * qc).cbrt();
            let body = Ellipsoid::new(a, qb * a, qc * a)?;
            Ok(failure::full_drucker_prager_required_strength_pa(
                &body,
                rho,
                2.0 * std::f64::consts::PI / (p_h * 3600.0),
                phi,
            )?)
        };
        let central = required(period.0, diameter.0, density.0)?;
        let (mut lo, mut hi) = (central, central);
        for p_h in [period.1, period.2] {
            for d in [diameter.1, diameter.2] {
                for rho in [density.1, density.2] {
                    if p_h > 0.0 && d > 0.0 && rho > 0.0 && p_h.is_finite() && d.is_finite() {
                        let s = required(p_h, d, rho)?;
                        lo = lo.min(s);
                        hi = hi.max(s);
                    }
                }
            }
        }
        let published = interval(&b["published_cohesion_pa"]);
        let grain = |sigma: f64| (sigma > 0.0).then(|| p.s_yy_n_per_m / sigma);
        let verdict = match published {
            _ if hi == 0.0 => "not tested: gravity and friction hold it at its spin",
            Some((_, _, pub_hi)) if pub_hi < lo => {
                "contradicts: its published cohesion is below what the model needs at its spin"
            }
            Some(_) => "supports: its published cohesion reaches what the model needs",
            None => "no published cohesion",
        };
        let place = if central > STRONG_PA {
            "beyond the strong-regolith curve (a monolith, by the paper)"
        } else if central > WEAK_PA {
            "between the weak and strong curves"
        } else if central > 0.0 {
            "inside the weak-regolith curve"
        } else {
            "below the cohesionless limit"
        };
        // The bodies file's words, kept as it writes them (a string, or nothing).
        let text = |v: &Value| v.as_str().map(String::from);
        let fin = |x: f64| x.is_finite().then_some(x);
        rows.push(BodyRow {
            id: id.to_string(),
            short_name: short_name(b, id),
            name: match b["epoch"].as_str() {
                Some(e) => format!("{}, {e}", b["name"].as_str().unwrap_or(id)),
                None => b["name"].as_str().unwrap_or(id).to_string(),
            },
            period_h: period.0,
            diameter_m: [fin(diameter.0), fin(diameter.1), fin(diameter.2)],
            bulk_density_kg_m3: [fin(density.0), fin(density.1), fin(density.2)],
            density_assumed,
            axis_ratios: [qb, qc],
            shape_assumed_sphere: shape_assumed,
            friction_angle_deg: phi,
            friction_angle_source: phi_source.to_string(),
            tumbling: b["tumbling"]["value"].as_bool(),
            required_cohesion_pa: CohesionRange {
                central,
                low: lo,
                high: hi,
            },
            implied_mean_grain_radius_m: grain(central),
            implied_mean_grain_radius_size_independent_m: rough_radius(central)?,
            place: place.to_string(),
            published_cohesion_pa: published.map(|(v, l, h)| PublishedCohesion {
                central: v,
                low: l,
                high: fin(h),
            }),
            published_kind: text(&b["published_cohesion_pa"]["kind"]),
            published_source: text(&b["published_cohesion_pa"]["source"]),
            grain_radius_from_published_m: published.and_then(|(v, ..)| grain(v)),
            verdict: verdict.to_string(),
            sources: Sources {
                period_h: text(&b["period_h"]["source"]),
                diameter_m: text(&b["diameter_m"]["source"]),
                bulk_density_kg_m3: if density_assumed {
                    Some("none published: the population's bulk density, ±25 %, assumed".into())
                } else {
                    text(&b["bulk_density_kg_m3"]["source"])
                },
                axis_ratio_b_over_a: text(&b["axis_ratio_b_over_a"]["source"]),
                axis_ratio_c_over_a: text(&b["axis_ratio_c_over_a"]["source"]),
                friction_angle_deg: text(&b["friction_angle_deg"]["source"]),
                published_cohesion_pa: text(&b["published_cohesion_pa"]["source"]),
            },
        });
    }
    let count = |word: &str| rows.iter().filter(|r| r.verdict.starts_with(word)).count();
    let (supports, contradicts, untested) =
        (count("supports"), count("contradicts"), count("not tested"));
    Ok(crate::output::values_output(&BeyondValues {
        bodies: rows,
        s_yy_n_per_m: p.s_yy_n_per_m,
        size_independent_law: SizeIndependentLaw {
            reference_radius_m: r_ref,
            reduction,
            predictions,
            for_25_pa: for_25pa,
        },
        weak_pa: WEAK_PA,
        strong_pa: STRONG_PA,
        supports,
        contradicts,
        not_tested: untested,
    }))
}

/// The paper's Fig. 12 axes with the bodies marked (error bars over their published diameter
/// range) and the strength curves of the failure stage.
/// What the beyond figure reads: the style.
#[derive(Serialize, Deserialize)]
pub struct FigBeyondParams {
    pub figures: FiguresConfig,
}

pub fn fig_beyond(input: &StageInput, style: FigBeyondParams) -> Result<Outputs> {
    let v: BeyondValues = crate::output::upstream_values(input, "beyond")?;
    let fail: crate::table1_failure::FailureValues =
        crate::output::upstream_values(input, "failure")?;
    let mut layers = crate::population::strength_lines(&fail.spin_limits, None);
    for (k, b) in v.bodies.iter().enumerate() {
        let rate = spin::period_h_to_rev_per_day(b.period_h);
        let d = |i: usize| b.diameter_m[i].unwrap_or(f64::NAN) / 1e3;
        let color = palette::SERIES[k % palette::SERIES.len()];
        layers.push(Layer::Segments {
            label: String::new(),
            segments: vec![((d(1), rate), (d(2), rate))],
            color,
            width_px: 2,
        });
        // Short names keep the legend narrow enough to leave the small fast bodies visible;
        // annotations beside the points overlapped where bodies crowd near the barrier.
        layers.push(Layer::Scatter {
            label: b.short_name.clone(),
            points: vec![(d(0), rate)],
            color,
            marker_px: 7,
        });
    }
    let fig = Figure {
        title: "Bodies measured since the paper against its strength curves (φ = 90°)".into(),
        x: Axis::log("Diameter [km]", 1e-3, 100.0),
        y: Axis::log("Spin rate [rev/day]", 0.1, 2000.0),
        layers,
        legend: true,
        size_px: (style.figures.width_px, style.figures.height_px),
    };
    let mut out = Outputs::new();
    let mut dropped = serde_json::Map::new();
    emit(&mut out, "fig_beyond", &fig, &mut dropped)?;
    Ok(out)
}

/// What the `beyond` stage writes to `values.json`, written and read through this type.
/// Intervals keep JSON's null where a bound is open (an infinite upper bound).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BeyondValues {
    pub bodies: Vec<BodyRow>,
    pub s_yy_n_per_m: f64,
    pub size_independent_law: SizeIndependentLaw,
    pub weak_pa: f64,
    pub strong_pa: f64,
    /// How many bodies each verdict has.
    pub supports: usize,
    pub contradicts: usize,
    pub not_tested: usize,
}

/// One body against the paper's model.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BodyRow {
    pub id: String,
    pub short_name: String,
    pub name: String,
    pub period_h: f64,
    /// (central, low, high).
    pub diameter_m: [Option<f64>; 3],
    pub bulk_density_kg_m3: [Option<f64>; 3],
    pub density_assumed: bool,
    /// b/a, c/a.
    pub axis_ratios: [f64; 2],
    pub shape_assumed_sphere: bool,
    pub friction_angle_deg: f64,
    pub friction_angle_source: String,
    pub tumbling: Option<bool>,
    pub required_cohesion_pa: CohesionRange,
    pub implied_mean_grain_radius_m: Option<f64>,
    pub implied_mean_grain_radius_size_independent_m: Option<f64>,
    pub place: String,
    pub published_cohesion_pa: Option<PublishedCohesion>,
    pub published_kind: Option<String>,
    pub published_source: Option<String>,
    pub grain_radius_from_published_m: Option<f64>,
    pub verdict: String,
    pub sources: Sources,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CohesionRange {
    pub central: f64,
    pub low: f64,
    pub high: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PublishedCohesion {
    pub central: f64,
    pub low: f64,
    /// None: no upper bound published.
    pub high: Option<f64>,
}

/// Each value's source, in the bodies file's words (None where it gives none).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Sources {
    pub period_h: Option<String>,
    pub diameter_m: Option<String>,
    pub bulk_density_kg_m3: Option<String>,
    pub axis_ratio_b_over_a: Option<String>,
    pub axis_ratio_c_over_a: Option<String>,
    pub friction_angle_deg: Option<String>,
    pub published_cohesion_pa: Option<String>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SizeIndependentLaw {
    pub reference_radius_m: f64,
    pub reduction: f64,
    pub predictions: Vec<LawPrediction>,
    pub for_25_pa: For25Pa,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LawPrediction {
    pub grain_diameter_um: f64,
    pub paper_pa: f64,
    pub size_independent_pa: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct For25Pa {
    pub paper_diameter_um: f64,
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64_or_nan")]
    pub size_independent_diameter_um: f64,
}

/// Beyond the paper: the bodies measured since 2014 against the paper's strength model.
pub(crate) fn beyond_section(
    md: &mut String,
    v: &BeyondValues,
    figure: Option<String>,
) -> Result<()> {
    use crate::report::format::sig;
    use std::fmt::Write;
    let f = |x: f64| {
        Some(x)
            .filter(|x| x.is_finite())
            .map_or("—".to_string(), sig)
    };
    let fo = |x: Option<f64>| x.map_or("—".to_string(), sig);
    writeln!(
        md,
        "## Beyond the paper: its strength model against bodies measured since 2014\n"
    )?;
    writeln!(md, "Each body's published spin, size, shape and bulk density (configs/beyond/bodies.toml, every value with its source and uncertainty) give the cohesion the paper's model needs to hold it together: Holsapple's full Drucker–Prager limit at the body's centre, with its published friction angle where there is one, else the paper's conservative 90°; the range is over the corners of the published uncertainties. The paper's law σ = s_yy / r̄ (s_yy = {} N/m) turns a cohesion into a mean grain radius. **supports**: the published cohesion reaches what the model needs; **contradicts**: it lies wholly below; **not tested**: gravity and friction alone hold the body at its spin, so its spin says nothing about cohesion.\n", sig(v.s_yy_n_per_m))?;
    writeln!(md, "| body | P [h] | D [m] | ρ [kg/m³] | φ [°] | cohesion the model needs [Pa] | mean grain radius it implies | against the paper's curves | published cohesion [Pa] | grain radius from it | verdict |\n|---|---|---|---|---|---|---|---|---|---|---|")?;
    let um = |r: Option<f64>| r.map_or("—".to_string(), |m| format!("{} µm", sig(m * 1e6)));
    for b in &v.bodies {
        let rc = &b.required_cohesion_pa;
        let published = match &b.published_cohesion_pa {
            Some(p) => format!(
                "{} ({}–{}; {})",
                f(p.central),
                f(p.low),
                p.high.map_or("no upper bound".to_string(), sig),
                b.published_kind.as_deref().unwrap_or("estimate")
            ),
            None => "—".into(),
        };
        writeln!(
            md,
            "| {} | {} | {} ({}–{}) | {}{} | {} | {} ({}–{}) | {} | {} | {} | {} | {} |",
            b.name,
            f(b.period_h),
            fo(b.diameter_m[0]),
            fo(b.diameter_m[1]),
            fo(b.diameter_m[2]),
            fo(b.bulk_density_kg_m3[0]),
            if b.density_assumed {
                " (assumed: none published)"
            } else {
                ""
            },
            f(b.friction_angle_deg),
            f(rc.central),
            f(rc.low),
            f(rc.high),
            um(b.implied_mean_grain_radius_m),
            b.place,
            published,
            um(b.grain_radius_from_published_m),
            b.verdict,
        )?;
    }
    writeln!(md, "\n**{} bodies support the 2014 model, {} contradict it, {} are not tested by their spin.** Shapes without published axis ratios are spheres; D is read as the volume-equivalent diameter; the sources' own words on each value are in the bodies file.\n", v.supports, v.contradicts, v.not_tested)?;
    writeln!(md, "Where each value comes from (the bodies file keeps the uncertainties and the sources' own words):\n")?;
    for b in &v.bodies {
        let src = &b.sources;
        let parts: Vec<String> = [
            ("P", &src.period_h),
            ("D", &src.diameter_m),
            ("ρ", &src.bulk_density_kg_m3),
            ("b/a", &src.axis_ratio_b_over_a),
            ("c/a", &src.axis_ratio_c_over_a),
            ("φ", &src.friction_angle_deg),
            ("cohesion", &src.published_cohesion_pa),
        ]
        .iter()
        .filter_map(|(what, t)| t.as_ref().map(|t| format!("{what}: {t}")))
        .collect();
        writeln!(md, "- **{}**: {}", b.name, parts.join("; "))?;
    }
    writeln!(md)?;
    let law = &v.size_independent_law;
    writeln!(md, "**An alternative cohesion law.** Persson & Biele (2022) argue that surface roughness lowers the van der Waals force between rock grains about 100× for micrometre grains and makes it independent of their size. Only their abstract was readable, so the law here is that abstract read literally (configs/beyond/cohesion_laws.toml): every contact carries the smooth force of a 1 µm grain divided by {}, whatever the grain size; in the paper's strength law (a force ∝ r̄ per contact over a contact density ∝ 1/r̄²) that gives σ = s_yy (r_ref / {}) / r̄², falling as 1/r̄² instead of 1/r̄.\n", f(law.reduction), f(law.reduction))?;
    writeln!(md, "| grain diameter | the paper's strength | with the size-independent force |\n|---|---|---|")?;
    for pr in &law.predictions {
        writeln!(
            md,
            "| {} µm | {} Pa | {} Pa |",
            f(pr.grain_diameter_um),
            f(pr.paper_pa),
            f(pr.size_independent_pa)
        )?;
    }
    writeln!(md, "\nThe paper's 25 Pa needs grains of {} µm (its 12.5 µm) under its own law, {} µm under the size-independent one, below the 1 µm the law is anchored at (the abstract states the reduction for micrometre grains and larger): a body held by 25 Pa would need sub-micron fines throughout, where neither law is tested. The table's \"mean grain radius it implies\" column reads each body's required cohesion through the paper's law; through the size-independent one the required cohesions need mean radii of {}.\n",
        f(law.for_25_pa.paper_diameter_um), f(law.for_25_pa.size_independent_diameter_um),
        v.bodies.iter()
            .filter_map(|b| b.implied_mean_grain_radius_size_independent_m.map(|r| format!("{} µm ({})", sig(r * 1e6), b.short_name)))
            .collect::<Vec<_>>().join(", "))?;
    writeln!(md, "The LCDB release read here is newer than the paper's; the §6 statements it moves are in the failure section's table.\n")?;
    if let Some(shown) = figure {
        writeln!(md, "{shown}")?;
    }
    Ok(())
}
