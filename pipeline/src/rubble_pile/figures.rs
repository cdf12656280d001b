//! `fig_rubble_pile`: Fig. 11 and the failure spins beside the Drucker–Prager limits.

use super::values::RubblePileValues;
use crate::output::{emit, upstream_values, FiguresConfig};
use anyhow::Result;
use glam::DVec3;
use rubble_dag::{Outputs, StageInput};
use rubble_experiments::rubble_pile::{BondState, SpinRecord};
use rubble_figures::{palette, Axis, Figure, Layer};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// Fig. 11's colour for a Bond number, in its caption's order (20 blue, 15 red, 10 green, 1
/// black, 0.1 orange, 0.01 magenta, 0.001 brown, 0 cyan); other values take the guide grey.
pub(crate) fn bond_colour(b: f64) -> palette::Rgb {
    const CAPTION: [f64; 8] = [20.0, 15.0, 10.0, 1.0, 0.1, 0.01, 0.001, 0.0];
    CAPTION
        .iter()
        .position(|&c| c == b)
        .map_or(palette::GUIDE, |k| palette::SERIES[k])
}

/// Where B = 0 sits on the figure's log B axis (below the smallest Table 1 value).
pub(crate) const CONTROL_AT_B: f64 = 3.0e-4;

/// What Fig. 11 reads: the style, and the aggregate whose spin histories it draws (its first
/// seed; none when the profile lists none).
#[derive(Serialize, Deserialize)]
pub struct FigPileParams {
    pub figures: FiguresConfig,
    pub seed: Option<u64>,
}

/// Fig. 11 (spin rate against time, every B, the first aggregate) and the failure spins of all
/// aggregates beside the Drucker–Prager limits of the measured body (`fig11_dp`).
pub fn fig_rubble_pile(input: &StageInput, p: FigPileParams) -> Result<Outputs> {
    let style = p.figures;
    let recs = super::spin_records(input)?;
    let v: RubblePileValues = upstream_values(input, "rubble_pile")?;
    let mut out = Outputs::new();
    let mut dropped = serde_json::Map::new();
    let mut layers = vec![];
    let (mut t_max, mut w_max) = (1.0f64, 1.0f64);
    // Draw the strongest first so the control ends on top, as the caption lists them.
    for r in recs.iter().rev() {
        let pts: Vec<(f64, f64)> = r
            .samples
            .iter()
            .map(|s| (s.t_s / 3600.0, s.omega_rad_s / r.omega_sph_rad_s))
            .collect();
        for p in &pts {
            t_max = t_max.max(p.0);
            w_max = w_max.max(p.1);
        }
        let label = if r.bond_number == 0.0 {
            "B = 0 (control)".to_string()
        } else {
            format!("B = {}", r.bond_number)
        };
        // The control is drawn last and dashed, so the weakly cohesive runs that follow it
        // (B ≤ 0.1 fail where it does) show through its gaps.
        layers.push(Layer::Line {
            label,
            points: pts,
            color: bond_colour(r.bond_number),
            dashed: r.bond_number == 0.0,
        });
    }
    let fig = Figure {
        title: "Fig. 11: spin of the largest piece while the spin is raised in steps".into(),
        x: Axis::linear("Time [h]", 0.0, (t_max * 1.05).ceil()),
        y: Axis::linear("Spin rate / ω_sph", 0.0, (w_max * 1.1 * 4.0).ceil() / 4.0),
        layers,
        legend: true,
        size_px: (style.width_px, style.height_px),
    };
    emit(&mut out, "fig11", &fig, &mut dropped)?;

    // Failure spins against B, with the Drucker–Prager limits.
    let mut layers = vec![];
    let mut y_max = 1.0f64;
    let dp = &v.drucker_prager;
    for (curve, label, dashed, full) in [
        (
            &dp.conservative,
            "Drucker–Prager, φ = 90° (the paper's conservative limit)",
            false,
            false,
        ),
        (
            &dp.elongate_phi_mu,
            "Drucker–Prager elongate, φ = atan μ",
            true,
            false,
        ),
        (
            &dp.full_phi_mu,
            "Drucker–Prager full (Holsapple, measured ellipsoid), φ = atan μ",
            true,
            true,
        ),
        (
            &dp.full_phi_repose,
            "Drucker–Prager full, φ = the boulders' measured angle of repose",
            false,
            true,
        ),
    ] {
        let pts: Vec<(f64, f64)> = curve.clone();
        for p in &pts {
            y_max = y_max.max(p.1.min(10.0));
        }
        layers.push(Layer::Line {
            label: label.into(),
            points: pts,
            color: if full {
                palette::SLOPE_GUIDE
            } else {
                palette::REFERENCE
            },
            dashed,
        });
    }
    // Each B's median failure spin, with a bar over its seeds' range. The x axis names each B,
    // so one legend entry serves them all (coloured as their spin histories in Fig. 11) and the
    // legend leaves the limits' high-B end in view.
    let mut labelled = false;
    for row in &v.spin {
        let b = row.bond_number;
        let x = if b == 0.0 { CONTROL_AT_B } else { b };
        let mut ys: Vec<f64> = row
            .failure_omega_over_omega_sph
            .values
            .iter()
            .copied()
            .filter(|y| y.is_finite())
            .collect();
        if ys.is_empty() {
            continue;
        }
        ys.sort_by(f64::total_cmp);
        let n = ys.len();
        let median = if n % 2 == 1 {
            ys[n / 2]
        } else {
            0.5 * (ys[n / 2 - 1] + ys[n / 2])
        };
        y_max = y_max.max(ys[n - 1]);
        let label = if b == 0.0 {
            format!(
                "B = 0 (control, drawn at B = {CONTROL_AT_B}): median of {n}{}",
                if n > 1 { ", bar: range" } else { "" }
            )
        } else if !labelled {
            labelled = true;
            format!(
                "B > 0: median of {n}{}, coloured as in Fig. 11",
                if n > 1 { ", bar: range" } else { "" }
            )
        } else {
            String::new()
        };
        if n > 1 {
            layers.push(Layer::Line {
                label: String::new(),
                points: vec![(x, ys[0]), (x, ys[n - 1])],
                color: bond_colour(b),
                dashed: false,
            });
        }
        layers.push(Layer::Scatter {
            label,
            points: vec![(x, median)],
            color: bond_colour(b),
            marker_px: 6,
        });
    }
    let fig = Figure {
        title: "Failure spin of the simulated aggregates and the Drucker–Prager limits".into(),
        x: Axis::log("Bond number B", 1e-4, 100.0),
        y: Axis::linear(
            "Spin at failure / ω_sph",
            0.0,
            // Headroom above the curves for the legend.
            (y_max * 1.4 * 4.0).ceil() / 4.0,
        ),
        layers,
        legend: true,
        size_px: (style.width_px, style.height_px),
    };
    emit(&mut out, "fig11_dp", &fig, &mut dropped)?;

    // One picture per B of the network at failure: a meridional slab through the centre of mass.
    for r in &recs {
        if let Some(fig) = network_figure(r, &style) {
            emit(
                &mut out,
                &format!("fig11_network_B{}", r.bond_number),
                &fig,
                &mut dropped,
            )?;
        }
    }
    out.insert(
        "dropped_points.json".into(),
        serde_json::to_vec_pretty(&Value::Object(dropped))?,
    );
    Ok(out)
}

/// Bonds that broke in the failure hold: pulled apart (red) or slid or rolled apart (orange).
const BROKE_IN_TENSION: palette::Rgb = palette::Rgb(210, 30, 30);
const BROKE_SLIDING: palette::Rgb = palette::Rgb(240, 140, 0);

/// The bond network of `r` at the end of the hold where its failure was found, seen from the
/// side (x–z, the spin axis up) in a slab one mean boulder diameter thick through the centre
/// of mass: the boulders in grey, each bond between two of them coloured by its state. `None`
/// when the run did not fail.
fn network_figure(r: &SpinRecord, style: &FiguresConfig) -> Option<Figure> {
    let net = r.failure_network.as_ref()?;
    let n = net.pos.len().max(1) as f64;
    let centre = net.pos.iter().copied().sum::<DVec3>() / n;
    let mean_radius = r.radius.iter().sum::<f64>() / n;
    let in_slab = |p: DVec3| (p.y - centre.y).abs() < mean_radius;
    let rel = |p: DVec3| (p.x - centre.x, p.z - centre.z);
    let inside: Vec<usize> = (0..net.pos.len())
        .filter(|&i| in_slab(net.pos[i]))
        .collect();
    let extent = net
        .pos
        .iter()
        .map(|p| (p.x - centre.x).abs().max((p.z - centre.z).abs()) + mean_radius)
        .fold(0.0, f64::max)
        .min(20.0 * (n.cbrt()) * mean_radius);
    let mut layers = vec![Layer::Spheres {
        label: String::new(),
        centres: inside.iter().map(|&i| rel(net.pos[i])).collect(),
        radii: inside.iter().map(|&i| r.radius[i]).collect(),
        colors: vec![palette::Rgb(225, 225, 225); inside.len()],
    }];
    for (state, label, color, width_px) in [
        (
            BondState::Compression,
            "bond, compressed",
            palette::GUIDE,
            1,
        ),
        (
            BondState::Tension,
            "bond, held in tension",
            palette::TENSION,
            2,
        ),
        (
            BondState::BrokenInShear,
            "broke sliding or rolling (this hold)",
            BROKE_SLIDING,
            3,
        ),
        (
            BondState::BrokenInTension,
            "broke in tension (this hold)",
            BROKE_IN_TENSION,
            3,
        ),
    ] {
        let segments: Vec<_> = net
            .bonds
            .iter()
            .filter(|(i, j, s)| {
                *s == state && in_slab(net.pos[*i as usize]) && in_slab(net.pos[*j as usize])
            })
            .map(|(i, j, _)| (rel(net.pos[*i as usize]), rel(net.pos[*j as usize])))
            .collect();
        let count = segments.len();
        layers.push(Layer::Segments {
            label: format!("{label}: {count}"),
            segments,
            color,
            width_px,
        });
    }
    let b = if r.bond_number == 0.0 {
        "B = 0 (control)".to_string()
    } else {
        format!("B = {}", r.bond_number)
    };
    let spin = r
        .failure
        .as_ref()
        .map_or(f64::NAN, |f| f.target_omega_rad_s / r.omega_sph_rad_s);
    let side = (
        style.width_px.min(style.height_px),
        style.width_px.min(style.height_px),
    );
    Some(Figure {
        title: format!(
            "{b} at failure ({spin:.2} ω_sph, {:.0} h)",
            net.t_s / 3600.0
        ),
        x: Axis::linear("x [m] (in the spin plane)", -extent, extent),
        y: Axis::linear("z [m] (spin axis)", -extent, extent),
        layers,
        legend: true,
        size_px: side,
    })
}
