//! Figure stages: they read upstream numbers and only draw, so a style change re-renders figures
//! without re-running any computation.

use crate::config::FiguresConfig;
use crate::dag::{Outputs, StageInput};
use anyhow::{Context, Result};
use rubble_figures::{palette, render_png, render_svg, spin, Axis, Figure, Layer};
use serde::Deserialize;
use serde_json::Value;

/// PNG and SVG of one figure, plus how many points fell outside the axes (reported, not hidden).
fn emit(
    out: &mut Outputs,
    name: &str,
    fig: &Figure,
    dropped: &mut serde_json::Map<String, Value>,
) -> Result<()> {
    out.insert(
        format!("{name}.png"),
        render_png(fig).with_context(|| format!("rendering {name}.png"))?,
    );
    out.insert(
        format!("{name}.svg"),
        render_svg(fig)
            .with_context(|| format!("rendering {name}.svg"))?
            .into_bytes(),
    );
    dropped.insert(name.to_string(), Value::from(fig.out_of_range_total()));
    Ok(())
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default()
}

pub fn fig_size_distribution(input: &StageInput) -> Result<Outputs> {
    let style: FiguresConfig = input.params()?;
    let v: Value = input.upstream_json("size_distribution", "values.json")?;
    let mut layers = vec![];
    for (i, c) in v["fig2_weight_fraction"]
        .as_array()
        .context("fig2 curves")?
        .iter()
        .enumerate()
    {
        let d = f64s(&c["diameter_m"]);
        let w = f64s(&c["fraction_finer"]);
        let b = c["exponent_b"].as_f64().unwrap_or(f64::NAN);
        layers.push(Layer::Line {
            label: format!("ideal 1/d^{b}"),
            points: d
                .iter()
                .zip(&w)
                .map(|(d, w)| (d * 1e3, 100.0 * w))
                .collect(),
            color: palette::SERIES[i % palette::SERIES.len()],
            dashed: false,
        });
    }
    let fig = Figure {
        title: "Fig. 2: ideal cumulative weight fraction finer than d (0.01–1 mm)".into(),
        x: Axis::log("Grain size d [mm]", 0.01, 1.0),
        y: Axis::linear("Percent finer by weight [%]", 0.0, 100.0),
        layers,
        legend: true,
        size_px: (style.width_px, style.height_px),
    };
    let mut out = Outputs::new();
    let mut dropped = serde_json::Map::new();
    emit(&mut out, "fig2", &fig, &mut dropped)?;
    Ok(out)
}

#[derive(Deserialize)]
struct PopulationFigureParams {
    figures: FiguresConfig,
    binary_strengths: Vec<String>,
    tumbler_strengths: Vec<String>,
}

/// Spin/size axes shared by Figs. 1 and 12–14 (Pravec & Harris convention).
const D_RANGE_KM: (f64, f64) = (1e-3, 1e3);
const RATE_RANGE: (f64, f64) = (1e-2, 3e3);

fn scatter(label: String, pts: &Value, color: palette::Rgb, marker_px: u32) -> Layer {
    let points = pts["points"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|p| {
                    Some((
                        p[0].as_f64()?,
                        spin::period_h_to_rev_per_day(p[1].as_f64()?),
                    ))
                })
                .collect()
        })
        .unwrap_or_default();
    Layer::Scatter {
        label,
        points,
        color,
        marker_px,
    }
}

/// Strength curves (conservative limit) from the failure stage, optionally only the named ones.
fn strength_lines(curves: &Value, only: Option<&[String]>) -> Vec<Layer> {
    let mut layers = vec![];
    for (i, c) in curves
        .as_array()
        .map(|a| a.as_slice())
        .unwrap_or_default()
        .iter()
        .enumerate()
    {
        let label = c["label"].as_str().unwrap_or("?").to_string();
        if only.is_some_and(|o| !o.contains(&label)) {
            continue;
        }
        let d = f64s(&c["curve"]["diameter_m"]);
        let p = f64s(&c["curve"]["period_h"]);
        layers.push(Layer::Line {
            label: format!("σ_Y = {label}"),
            points: d
                .iter()
                .zip(&p)
                .map(|(d, p)| (d / 1e3, spin::period_h_to_rev_per_day(*p)))
                .collect(),
            color: palette::STRENGTH[i % palette::STRENGTH.len()],
            dashed: false,
        });
    }
    layers
}

pub fn fig_population(input: &StageInput) -> Result<Outputs> {
    let p: PopulationFigureParams = input.params()?;
    let pts: Value = input.upstream_json("population", "points.json")?;
    let fail: Value = input.upstream_json("failure", "values.json")?;
    let size = (p.figures.width_px, p.figures.height_px);
    let axes = || {
        (
            Axis::log("Diameter [km]", D_RANGE_KM.0, D_RANGE_KM.1),
            Axis::log("Spin rate [rev/day]", RATE_RANGE.0, RATE_RANGE.1),
        )
    };
    let n = |k: &str| pts[k]["count"].as_u64().unwrap_or(0);
    let all = |marker| {
        scatter(
            format!("LCDB asteroids ({})", n("all")),
            &pts["all"],
            palette::ALL_ASTEROIDS,
            marker,
        )
    };
    let binaries = |marker| {
        scatter(
            format!("binaries, U = 3 ({})", n("binaries")),
            &pts["binaries"],
            palette::BINARIES,
            marker,
        )
    };
    let tumblers = |marker| {
        scatter(
            format!("tumblers ({})", n("tumblers")),
            &pts["tumblers"],
            palette::TUMBLERS,
            marker,
        )
    };
    let mut out = Outputs::new();
    let mut dropped = serde_json::Map::new();

    // Fig. 1: everything, binaries and tumblers called out, damping-time lines.
    let (x, y) = axes();
    let mut layers = vec![all(2), binaries(3), tumblers(3)];
    for tau in &p.figures.damping_times_gyr {
        layers.push(Layer::Line {
            label: format!("tumbling damping time {} Gyr", tau),
            points: spin::damping_line(spin::PRAVEC2005_C, *tau, D_RANGE_KM.0, D_RANGE_KM.1, 2),
            color: palette::GUIDE,
            dashed: true,
        });
    }
    let fig1 = Figure {
        title: "Fig. 1: asteroid spin rate vs diameter (LCDB V4.0)".into(),
        x,
        y,
        layers,
        legend: true,
        size_px: size,
    };
    emit(&mut out, "fig1", &fig1, &mut dropped)?;

    // Fig. 12: the population with every strength curve.
    let (x, y) = axes();
    let mut layers = vec![all(2)];
    layers.extend(strength_lines(&fail["spin_limits"], None));
    let fig12 = Figure {
        title: "Fig. 12: spin limits for cohesive strength (φ = 90°, ρ = 2.0 g/cm³)".into(),
        x,
        y,
        layers,
        legend: true,
        size_px: size,
    };
    emit(&mut out, "fig12", &fig12, &mut dropped)?;

    // Fig. 13: U = 3 binaries, strongest and weakest strength, and the escape limit.
    let (x, y) = axes();
    let mut layers = vec![binaries(4)];
    layers.extend(strength_lines(
        &fail["binary_spin_limits"],
        Some(&p.binary_strengths),
    ));
    let esc_h = fail["escape"]["period_h"]
        .as_f64()
        .context("escape period")?;
    layers.push(Layer::Line {
        label: format!("immediate escape of fission products (P = {esc_h:.2} h)"),
        points: spin::constant_period_line(esc_h, D_RANGE_KM.0, D_RANGE_KM.1),
        color: palette::REFERENCE,
        dashed: true,
    });
    let fig13 = Figure {
        title: "Fig. 13: binaries (U = 3) with spin limits (ρ = 2.1 g/cm³)".into(),
        x,
        y,
        layers,
        legend: true,
        size_px: size,
    };
    emit(&mut out, "fig13", &fig13, &mut dropped)?;

    // Fig. 14: tumblers below 10 km, strength curves, 2008 TC3 marked.
    let (x, y) = axes();
    let mut layers = vec![tumblers(4)];
    layers.extend(strength_lines(
        &fail["spin_limits"],
        Some(&p.tumbler_strengths),
    ));
    let tc3 = &pts["tc3"];
    if let (Some(d), Some(ph)) = (tc3[0].as_f64(), tc3[1].as_f64()) {
        layers.push(Layer::Marker {
            label: "2008 TC3".into(),
            point: (d, spin::period_h_to_rev_per_day(ph)),
            color: palette::HIGHLIGHT,
        });
    }
    let fig14 = Figure {
        title: "Fig. 14: tumblers below 10 km with spin limits".into(),
        x,
        y,
        layers,
        legend: true,
        size_px: size,
    };
    emit(&mut out, "fig14", &fig14, &mut dropped)?;

    out.insert(
        "dropped_points.json".into(),
        serde_json::to_vec_pretty(&dropped)?,
    );
    Ok(out)
}
