//! `fig_accuracy`: error against cost per knob, with each axis's Pareto front.

use super::values::{AccuracyValues, Study};
use crate::output::{emit, upstream_values, FiguresConfig};
use anyhow::Result;
use rubble_dag::{Outputs, StageInput};
use rubble_figures::{palette, Axis, Figure, Layer};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Points not dominated in (cost, error): sorted by cost, each with less error than
/// every faster one.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut p: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    let mut front: Vec<(f64, f64)> = vec![];
    for q in p {
        if front.last().is_none_or(|l| q.1 < l.1) {
            front.push(q);
        }
    }
    front
}

/// One point of the figure.
pub(crate) struct Point {
    pub(crate) axis: String,
    pub(crate) label: String,
    pub(crate) is_profile: bool,
    pub(crate) is_reference: bool,
    pub(crate) cost_s: f64,
    pub(crate) error: f64,
}

/// Per study, every run that has both a cost and an error.
/// A study's runs with both a measured cost (its rows of `timing.json`) and an error.
pub(crate) fn points(study: &Study, timing: &Value) -> Vec<Point> {
    let times = timing.as_array().cloned().unwrap_or_default();
    study
        .rows
        .iter()
        .zip(&times)
        .filter_map(|(r, t)| {
            Some(Point {
                axis: r.axis.clone(),
                label: r.label.clone(),
                is_profile: r.is_profile,
                is_reference: r.is_reference,
                cost_s: t["cost_s"].as_f64()?,
                error: r.rms_error_over_spread?,
            })
        })
        .collect()
}

/// The RMS error / spread at which a run is indistinguishable from another seed: settling is
/// chaotic, so a run that differs from its reference by any bit is another draw, and the
/// difference of two independent draws has √2 × the seeds' sd.
pub(crate) const NOISE: f64 = std::f64::consts::SQRT_2;

/// The floor of the error axis: a reference run (error 0 by definition) is drawn on it.
pub(crate) const ERROR_FLOOR: f64 = 1e-3;

/// What the accuracy figure reads: the style.
#[derive(Serialize, Deserialize)]
pub(crate) struct FigAccuracyParams {
    pub figures: FiguresConfig,
}

pub(crate) fn fig_accuracy(input: &StageInput, style: FigAccuracyParams) -> Result<Outputs> {
    let values: AccuracyValues = upstream_values(input, "accuracy")?;
    let timing: Value = input.upstream_json("accuracy", "timing.json")?;
    let mut out = Outputs::new();
    let mut dropped = serde_json::Map::new();
    for (study, title, data) in [
        (
            "bridge",
            "Bridge: error against cost per knob (lines: Pareto fronts)",
            &values.bridge,
        ),
        (
            "pile",
            "Aggregate: error against cost per knob (lines: Pareto fronts)",
            &values.pile,
        ),
    ] {
        let Some(data) = data else {
            continue;
        };
        let pts = points(data, &timing[study]);
        if pts.is_empty() {
            continue;
        }
        let mut axes: Vec<String> = vec![];
        for p in &pts {
            if !axes.contains(&p.axis) {
                axes.push(p.axis.clone());
            }
        }
        let (mut x_lo, mut x_hi, mut y_hi) = (f64::INFINITY, 0.0f64, 1.0f64);
        for p in &pts {
            x_lo = x_lo.min(p.cost_s);
            x_hi = x_hi.max(p.cost_s);
            y_hi = y_hi.max(p.error);
        }
        let clamp = |y: f64| y.max(ERROR_FLOOR);
        let mut layers = vec![Layer::Line {
            label: "two independent seeds differ by this (√2 × spread)".into(),
            points: vec![(x_lo / 2.0, NOISE), (x_hi * 2.0, NOISE)],
            color: palette::GUIDE,
            dashed: true,
        }];
        // A reference's error is 0 by definition (against itself): drawn grey on the floor, and
        // left out of the front, which is over measured errors only.
        layers.push(Layer::Scatter {
            label: "axis references (error 0 by definition)".into(),
            points: pts
                .iter()
                .filter(|p| p.is_reference)
                .map(|p| (p.cost_s, ERROR_FLOOR))
                .collect(),
            color: palette::GUIDE,
            marker_px: 3,
        });
        for (k, axis) in axes.iter().enumerate() {
            if axis == "combined" {
                continue;
            }
            let color = palette::SERIES[k % palette::SERIES.len()];
            let on_axis: Vec<(f64, f64)> = pts
                .iter()
                .filter(|p| &p.axis == axis)
                .map(|p| {
                    (
                        p.cost_s,
                        if p.is_reference {
                            ERROR_FLOOR
                        } else {
                            clamp(p.error)
                        },
                    )
                })
                .collect();
            layers.push(Layer::Scatter {
                label: axis.replace('_', " "),
                points: pts
                    .iter()
                    .filter(|p| &p.axis == axis && !p.is_reference)
                    .map(|p| (p.cost_s, clamp(p.error)))
                    .collect(),
                color,
                marker_px: 5,
            });
            // The axis's Pareto front: its errors share one reference, so they compare.
            layers.push(Layer::Line {
                label: String::new(),
                points: pareto_front(&on_axis),
                color,
                dashed: false,
            });
        }
        // The profile's run sits on every axis with that axis's error; mark its worst.
        if let Some(p) = pts
            .iter()
            .filter(|p| p.is_profile && !p.is_reference)
            .max_by(|a, b| a.error.total_cmp(&b.error))
        {
            layers.push(Layer::Marker {
                label: format!("this profile ({})", input.profile),
                point: (p.cost_s, clamp(p.error)),
                color: palette::HIGHLIGHT,
            });
        }
        for p in pts.iter().filter(|p| p.axis == "combined" && !p.is_profile) {
            layers.push(Layer::Marker {
                label: format!("combined: {}", p.label),
                point: (p.cost_s, clamp(p.error)),
                color: palette::TUMBLERS,
            });
        }
        let decade = |v: f64, up: bool| {
            if up {
                10f64.powf(v.log10().ceil())
            } else {
                10f64.powf(v.log10().floor())
            }
        };
        let fig = Figure {
            title: title.into(),
            x: Axis::log(
                "Cost of the run [s]: its steps × time per step, measured in one process",
                decade(x_lo / 1.5, false),
                decade(x_hi * 1.5, true),
            ),
            y: Axis::log(
                "RMS error / seed spread (reference runs on the floor)",
                ERROR_FLOOR / 1.5,
                // Headroom: the points in the lower 60 % of the height (log scale), the legend
                // (upper right, about a third of the height) above them.
                decade(
                    (ERROR_FLOOR / 1.5) * ((y_hi * 1.5) / (ERROR_FLOOR / 1.5)).powf(1.0 / 0.6),
                    true,
                ),
            ),
            layers,
            legend: true,
            size_px: (style.figures.width_px, style.figures.height_px),
        };
        emit(&mut out, &format!("accuracy_{study}"), &fig, &mut dropped)?;
    }
    let mut d = serde_json::to_vec_pretty(&Value::Object(dropped))?;
    d.push(b'\n');
    out.insert("dropped_points.json".into(), d);
    Ok(out)
}
