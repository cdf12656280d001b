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
use serde::Deserialize;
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

#[derive(Deserialize)]
struct P {
    bodies: Value,
    laws: Value,
    s_yy_n_per_m: f64,
    /// Where a body has no published density: the population's bulk density, ±25 %.
    default_density_kg_m3: f64,
}

pub fn beyond(input: &StageInput) -> Result<Outputs> {
    let p: P = input.params()?;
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
        predictions.push(json!({
            "grain_diameter_um": d_um,
            "paper_pa": rubble_analytic::strength::yield_strength_pa(p.s_yy_n_per_m, r)?,
            "size_independent_pa": rubble_analytic::strength::size_independent_strength_pa(
                p.s_yy_n_per_m, r, r_ref, reduction)?,
        }));
    }
    let for_25pa = json!({
        "paper_diameter_um": 2e6 * rubble_analytic::strength::mean_radius_for_strength_m(p.s_yy_n_per_m, 25.0)?,
        "size_independent_diameter_um": 2e6 * rough_radius(25.0)?.unwrap_or(f64::NAN),
    });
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
        rows.push(json!({
            "id": id,
            "short_name": short_name(b, id),
            "name": match b["epoch"].as_str() {
                Some(e) => format!("{}, {e}", b["name"].as_str().unwrap_or(id)),
                None => b["name"].as_str().unwrap_or(id).to_string(),
            },
            "period_h": period.0,
            "diameter_m": [diameter.0, diameter.1, diameter.2],
            "bulk_density_kg_m3": [density.0, density.1, density.2],
            "density_assumed": density_assumed,
            "axis_ratios": [qb, qc],
            "shape_assumed_sphere": shape_assumed,
            "friction_angle_deg": phi,
            "friction_angle_source": phi_source,
            "tumbling": b["tumbling"]["value"],
            "required_cohesion_pa": {"central": central, "low": lo, "high": hi},
            "implied_mean_grain_radius_m": grain(central),
            "implied_mean_grain_radius_size_independent_m": rough_radius(central)?,
            "place": place,
            "published_cohesion_pa": published.map(|(v, l, h)| json!({"central": v, "low": l,
                "high": if h.is_finite() { json!(h) } else { Value::Null }})),
            "published_kind": b["published_cohesion_pa"]["kind"],
            "published_source": b["published_cohesion_pa"]["source"],
            "grain_radius_from_published_m": published.and_then(|(v, ..)| grain(v)),
            "verdict": verdict,
            "sources": {
                "period_h": b["period_h"]["source"],
                "diameter_m": b["diameter_m"]["source"],
                "bulk_density_kg_m3": if density_assumed {
                    json!("none published: the population's bulk density, ±25 %, assumed")
                } else {
                    b["bulk_density_kg_m3"]["source"].clone()
                },
                "axis_ratio_b_over_a": b["axis_ratio_b_over_a"]["source"],
                "axis_ratio_c_over_a": b["axis_ratio_c_over_a"]["source"],
                "friction_angle_deg": b["friction_angle_deg"]["source"],
                "published_cohesion_pa": b["published_cohesion_pa"]["source"],
            },
        }));
    }
    let count = |word: &str| {
        rows.iter()
            .filter(|r| r["verdict"].as_str().is_some_and(|v| v.starts_with(word)))
            .count()
    };
    let (supports, contradicts, untested) =
        (count("supports"), count("contradicts"), count("not tested"));
    Ok(crate::output::json_output(json!({
        "bodies": rows,
        "s_yy_n_per_m": p.s_yy_n_per_m,
        "size_independent_law": {"reference_radius_m": r_ref, "reduction": reduction,
                                 "predictions": predictions, "for_25_pa": for_25pa},
        "weak_pa": WEAK_PA,
        "strong_pa": STRONG_PA,
        "supports": supports,
        "contradicts": contradicts,
        "not_tested": untested,
    })))
}

/// The paper's Fig. 12 axes with the bodies marked (error bars over their published diameter
/// range) and the strength curves of the failure stage.
pub fn fig_beyond(input: &StageInput) -> Result<Outputs> {
    #[derive(Deserialize)]
    struct F {
        figures: FiguresConfig,
    }
    let style: F = input.params()?;
    let v: Value = input.upstream_json("beyond", "values.json")?;
    let fail: crate::table1_failure::FailureValues =
        crate::output::upstream_values(input, "failure")?;
    let mut layers = crate::population::strength_lines(&fail.spin_limits, None);
    for (k, b) in v["bodies"].as_array().into_iter().flatten().enumerate() {
        let p_h = b["period_h"].as_f64().unwrap_or(f64::NAN);
        let rate = spin::period_h_to_rev_per_day(p_h);
        let d = |i: usize| b["diameter_m"][i].as_f64().unwrap_or(f64::NAN) / 1e3;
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
            label: b["short_name"].as_str().unwrap_or("?").to_string(),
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
