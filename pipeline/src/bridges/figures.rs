//! `fig_bridges`: Figs. 3–8 (Fig. 4 at the paper's scale too), Fig. 3's states as VTK.

use super::runs::{Run, Variant};
use super::values::Pull;
use crate::config::Config;
use anyhow::{Context, Result};
use rubble_dag::{Outputs, Stage, StageInput};
use rubble_experiments::bridge::{PullRecord, SettledState};
use serde::{Deserialize, Serialize};

/// Figure stage over the pull records (and the aggregate): Figs. 3–8.
pub fn figure_stage(config: &Config) -> Option<Stage<Config>> {
    let b = &config.profile.bridges;
    if !b.enabled {
        return None;
    }
    let seed = *b.seeds.first()?;
    let id = |system: &str, cs: f64, cohesive: bool| {
        format!("pull.{}", Run::new(system, cs, cohesive, seed).id())
    };
    let mut deps: Vec<String> = vec!["bridges".into()];
    deps.extend(b.layer_series.iter().map(|s| id(s, 1.0, true)));
    deps.push(id(&b.control, 0.0, false));
    deps.push(id(&b.control, 1.0, true));
    // Fig. 3 draws the settling snapshots.
    for cohesive in [true, false] {
        let cs = if cohesive { 1.0 } else { 0.0 };
        deps.push(format!(
            "settle.{}",
            Run::new(&b.control, cs, cohesive, seed).id()
        ));
    }
    deps.extend(
        b.cohesion_scaling
            .cs
            .iter()
            .map(|&cs| id(&b.cohesion_scaling.system, cs, true)),
    );
    deps.extend(b.grain_sweep.iter().map(|s| id(s, 1.0, true)));
    // Fig. 4b: the preparation check's first seed, settled cohesive and settled dry.
    if let Some(&ps) = b.preparation_check.seeds.first() {
        for v in [Variant::Base, Variant::DrySettle] {
            let r = Run::new(&b.preparation_check.system, 1.0, true, ps).with(v);
            deps.push(format!("pull.{}", r.id()));
        }
    }
    deps.sort();
    deps.dedup();
    Some(
        Stage::typed(
            "fig_bridges",
            // v7: Fig. 8 as two panels (8a, 8b), 8a in a window of four median yield separations.
            // v8: Fig. 8b's points as plain markers named in the legend.
            // v9: stresses over the mid-plane section. v10: Fig. 6's contacts end at the contact
            // point, and the bonds broken between its two views are drawn.
            10,
            "Figs. 3–8: bridge snapshots, Δf–separation, contacts, force chains, C_s scaling, grain sizes",
            move |c: &Config| FigBridgesParams {
                figures: c.paper.figures.clone(),
                seed,
                layer_series: c.profile.bridges.layer_series.clone(),
                control: c.profile.bridges.control.clone(),
                cohesion_scaling: c.profile.bridges.cohesion_scaling.clone(),
                grain_sweep: c.profile.bridges.grain_sweep.clone(),
                preparation_check: c.profile.bridges.preparation_check.clone(),
                s_yy_n_per_m: c.paper.strength.s_yy_n_per_m,
            },
            fig_bridges,
        )
        .deps(&deps),
    )
}

/// Every point of the line layers (for the axis ranges).
pub(crate) fn line_points(layers: &[rubble_figures::Layer]) -> Vec<(f64, f64)> {
    layers
        .iter()
        .flat_map(|l| match l {
            rubble_figures::Layer::Line { points, .. } => points.clone(),
            _ => vec![],
        })
        .collect()
}

/// What Figs. 3–8 read: the style, the runs they draw and the printed s_yy.
#[derive(Serialize, Deserialize)]
pub(crate) struct FigBridgesParams {
    pub figures: crate::output::FiguresConfig,
    pub seed: u64,
    pub layer_series: Vec<String>,
    pub control: String,
    pub cohesion_scaling: crate::bridges::config::CohesionScaling,
    pub grain_sweep: Vec<String>,
    pub preparation_check: crate::bridges::config::PreparationCheck,
    pub s_yy_n_per_m: f64,
}

pub(crate) fn fig_bridges(input: &StageInput, p: FigBridgesParams) -> Result<Outputs> {
    use rubble_figures::{palette, render_png, render_svg, Axis, Figure, Layer};
    let size = (p.figures.width_px, p.figures.height_px);
    let record_of = |run: Run| -> Result<(PullRecord, Pull)> {
        let id = format!("pull.{}", run.id());
        let rec: PullRecord = serde_json::from_slice(input.upstream_file(&id, "record.json")?)
            .with_context(|| format!("{id}: record.json"))?;
        Ok((rec, super::aggregate::pull_values(input, &id)?))
    };
    let record =
        |system: &str, cs: f64, cohesive: bool| record_of(Run::new(system, cs, cohesive, p.seed));
    let mut out = Outputs::new();
    let mut vtk_files: Vec<(String, Vec<u8>)> = vec![];
    let mut emit = |name: &str, fig: Figure| -> Result<()> {
        out.insert(format!("{name}.png"), render_png(&fig)?);
        out.insert(format!("{name}.svg"), render_svg(&fig)?.into_bytes());
        Ok(())
    };
    let range = |vals: &mut dyn Iterator<Item = f64>| {
        let (lo, hi) = vals
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(v), b.max(v))
            });
        if lo.is_finite() && hi > lo {
            let pad = 0.05 * (hi - lo);
            (lo - pad, hi + pad)
        } else {
            (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0)
        }
    };

    // Δf vs separation change for each series, with the paper's 2.3 N/m guide (Figs. 4 and 4b).
    // `window`: fixed (x, y) ranges for a zoomed panel; `None` fits every point.
    type Window = Option<((f64, f64), (f64, f64))>;
    let delta_f_figure =
        |title: &str, series: &[(String, PullRecord, rubble_figures::Rgb)], window: Window| {
            let mut layers: Vec<Layer> = series
                .iter()
                .map(|(label, r, color)| Layer::Line {
                    label: label.clone(),
                    points: r
                        .samples
                        .iter()
                        .filter(|s| s.t_s >= r.protocol.hold_s)
                        .map(|s| (s.separation_change_m, s.delta_f_n))
                        .collect(),
                    color: *color,
                    dashed: false,
                })
                .collect();
            let all = line_points(&layers);
            let ((x0, x1), (y0, y1)) = window.unwrap_or_else(|| {
                (
                    range(&mut all.iter().map(|p| p.0)),
                    range(&mut all.iter().map(|p| p.1)),
                )
            });
            layers.push(Layer::Line {
                label: "paper's guide, slope 2.3 N/m".into(),
                points: vec![(0.0, 4.5e-4), (x1, 4.5e-4 + 2.3 * x1)],
                color: palette::SLOPE_GUIDE,
                dashed: true,
            });
            Figure {
                title: title.into(),
                x: Axis::linear("Separation change [m]", x0, x1),
                y: Axis::linear("Δf = f_p − f_g [N]", y0, y1),
                layers,
                legend: true,
                size_px: size,
            }
        };

    // Fig. 4: each layer count and the dry control.
    let mut series = vec![];
    for (i, s) in p.layer_series.iter().enumerate() {
        series.push((
            format!("{s} cohesive"),
            record(s, 1.0, true)?.0,
            palette::LAYER_SERIES[i % palette::LAYER_SERIES.len()],
        ));
    }
    series.push((
        format!("{} non-cohesive", p.control),
        record(&p.control, 0.0, false)?.0,
        palette::NON_COHESIVE,
    ));
    emit(
        "fig4",
        delta_f_figure(
            "Fig. 4: net pull on the top boulder vs separation change",
            &series,
            None,
        ),
    )?;
    // The same curves at the scale of the paper's numbers: the whole pull reaches ~0.1 N and
    // squeezes the onset (4.5e-4 N) and the 2.3 N/m stretch the text discusses into one corner.
    // Δf up to 8e-3 N holds the paper's largest bridge force (L4 2–3, 0.007 N, §4.4.1); 5 mm of
    // separation is where its 2.3 N/m guide passes that force (at 2.8 mm) with room beyond it.
    emit(
        "fig4_paper_scale",
        delta_f_figure(
            "Fig. 4 at the paper's scale: Δf ≤ 8 mN, separation change ≤ 5 mm",
            &series,
            Some(((0.0, 5e-3), (-1e-3, 8e-3))),
        ),
    )?;

    // Fig. 4b: one packing prepared both ways (the preparation check), pulled at C_s = 1.
    if let Some(&ps) = p.preparation_check.seeds.first() {
        let sys = &p.preparation_check.system;
        let mut series = vec![];
        for (v, label, color) in [
            (Variant::Base, "settled cohesive", palette::SERIES[1]),
            (
                Variant::DrySettle,
                "settled dry, pulled cohesive",
                palette::SERIES[2],
            ),
        ] {
            let (r, _) = record_of(Run::new(sys, 1.0, true, ps).with(v))?;
            series.push((format!("{sys} s{ps} {label}"), r, color));
        }
        emit(
            "fig4b_preparation",
            delta_f_figure(
                "Fig. 4b (not in the paper): the same system settled cohesive or dry",
                &series,
                None,
            ),
        )?;
    }

    // Fig. 5: contacts in tension and compression over time, L1 system of the layer series.
    let (rec, _) = record(&p.layer_series[0], 1.0, true)?;
    let t: Vec<f64> = rec.samples.iter().map(|s| s.t_s).collect();
    let tension: Vec<(f64, f64)> = rec
        .samples
        .iter()
        .map(|s| (s.t_s, f64::from(s.gg_tension + s.gb_tension)))
        .collect();
    let compression: Vec<(f64, f64)> = rec
        .samples
        .iter()
        .map(|s| (s.t_s, f64::from(s.gg_compression + s.gb_compression)))
        .collect();
    let ymax = tension
        .iter()
        .chain(&compression)
        .map(|p| p.1)
        .fold(1.0, f64::max);
    emit(
        "fig5",
        Figure {
            title: format!(
                "Fig. 5: contacts in tension and compression, {}",
                p.layer_series[0]
            ),
            x: Axis::linear(
                "Time since settling [s]",
                0.0,
                t.last().copied().unwrap_or(1.0).max(1.0),
            ),
            y: Axis::linear("Contacts", 0.0, 1.05 * ymax),
            layers: vec![
                Layer::Line {
                    label: "in tension".into(),
                    points: tension,
                    color: palette::TENSION,
                    dashed: false,
                },
                Layer::Line {
                    label: "in compression".into(),
                    points: compression,
                    color: palette::COMPRESSION,
                    dashed: false,
                },
            ],
            legend: true,
            size_px: size,
        },
    )?;

    // Fig. 6: force chains before and after the first fracture, side (x–z) and top (x–y) views.
    // A contact is drawn from each body's centre to the contact point (a grain on a boulder ends
    // at the boulder's surface, not at its centre). The later views (one load step after the
    // onset, and when the boulders are first apart) mark what changed since the pre-onset view:
    // the contacts that switched from compression to tension, and the bonds that broke, drawn
    // at their pre-onset places.
    let pre = rec.snapshots.iter().find(|s| s.label == "pre_onset");
    let pair_key = |c: &rubble_experiments::bridge::ContactForce| (c.i.min(c.j), c.i.max(c.j));
    for label in ["pre_onset", "post_onset", "break"] {
        let Some(snap) = rec.snapshots.iter().find(|s| s.label == label) else {
            continue;
        };
        let now: std::collections::BTreeMap<(u32, u32), f64> = snap
            .contacts
            .iter()
            .map(|c| (pair_key(c), c.fn_n))
            .collect();
        let (broken, to_tension): (Vec<_>, Vec<_>) = match pre.filter(|_| label != "pre_onset") {
            Some(pre) => (
                pre.contacts
                    .iter()
                    .filter(|c| !now.contains_key(&pair_key(c)))
                    .collect(),
                pre.contacts
                    .iter()
                    .filter(|c| c.fn_n >= 0.0 && now.get(&pair_key(c)).is_some_and(|f| *f < 0.0))
                    .collect(),
            ),
            None => (vec![], vec![]),
        };
        for (view, axes) in [("side", [0usize, 2]), ("top", [0usize, 1])] {
            let proj = |v: glam::DVec3| {
                let a = [v.x, v.y, v.z];
                (a[axes[0]], a[axes[1]])
            };
            // Centre to centre, shortened at a body more than 3× the other's radius to the
            // contact point on its surface.
            let segment = |pos: &[glam::DVec3], c: &rubble_experiments::bridge::ContactForce| {
                let (i, j) = (c.i as usize, c.j as usize);
                let (xi, xj) = (pos[i], pos[j]);
                let (ri, rj) = (rec.radius[i], rec.radius[j]);
                let n = (xj - xi).normalize_or_zero();
                let a = if ri > 3.0 * rj { xj - n * rj } else { xi };
                let b = if rj > 3.0 * ri { xi + n * ri } else { xj };
                (proj(a), proj(b))
            };
            // Contacts across a periodic face would draw across the box: skip long ones.
            let short = |s: &((f64, f64), (f64, f64))| {
                ((s.0 .0 - s.1 .0).powi(2) + (s.0 .1 - s.1 .1).powi(2)).sqrt() < 1.2
            };
            let seg = |tension: bool| -> Vec<((f64, f64), (f64, f64))> {
                snap.contacts
                    .iter()
                    .filter(|c| (c.fn_n < 0.0) == tension)
                    .map(|c| segment(&snap.pos, c))
                    .filter(short)
                    .collect()
            };
            let c = if view == "side" {
                (0.75, 1.25)
            } else {
                (0.75, 0.75)
            };
            let half = if view == "side" { 0.6 } else { 0.75 };
            let mut layers = vec![
                Layer::Segments {
                    label: "compression".into(),
                    segments: seg(false),
                    color: palette::COMPRESSION,
                    width_px: 2,
                },
                Layer::Segments {
                    label: "tension".into(),
                    segments: seg(true),
                    color: palette::TENSION,
                    width_px: 2,
                },
            ];
            if label != "pre_onset" {
                layers.push(Layer::Segments {
                    label: format!(
                        "compression → tension since pre-onset ({})",
                        to_tension.len()
                    ),
                    segments: to_tension
                        .iter()
                        .map(|c| segment(&snap.pos, c))
                        .filter(short)
                        .collect(),
                    color: palette::SLOPE_GUIDE,
                    width_px: 3,
                });
            }
            if let Some(pre) = pre.filter(|_| label != "pre_onset") {
                layers.push(Layer::Segments {
                    label: format!("broke since pre-onset ({})", broken.len()),
                    segments: broken
                        .iter()
                        .map(|c| segment(&pre.pos, c))
                        .filter(short)
                        .collect(),
                    color: palette::HIGHLIGHT,
                    width_px: 3,
                });
            }
            emit(
                &format!("fig6_{view}_{label}"),
                Figure {
                    title: format!(
                        "Fig. 6: force chains, {view} view, {} (t = {:.0} s)",
                        label.replace('_', " "),
                        snap.t_s
                    ),
                    x: Axis::linear("x [m]", c.0 - half, c.0 + half),
                    y: Axis::linear(
                        if view == "side" { "z [m]" } else { "y [m]" },
                        c.1 - half,
                        c.1 + half,
                    ),
                    layers,
                    legend: true,
                    size_px: (size.1, size.1),
                },
            )?;
        }
    }

    // Fig. 3: side views of the cohesive and non-cohesive L1 bridges while settling (the paper's
    // t = 0, 1000, 2000 s), once settled, and at the end of the pull; each also as VTK.
    for (name, cohesive) in [("cohesive", true), ("non_cohesive", false)] {
        let cs = if cohesive { 1.0 } else { 0.0 };
        let run_id = Run::new(&p.control, cs, cohesive, p.seed).id();
        let settle_id = format!("settle.{run_id}");
        let state = SettledState::from_json(std::str::from_utf8(
            input.upstream_file(&settle_id, "state.json")?,
        )?)
        .with_context(|| format!("{settle_id}: state.json"))?;
        let (r, _) = record(&p.control, cs, cohesive)?;
        let mut frames: Vec<(String, String, Vec<_>)> = state
            .snapshots
            .iter()
            .map(|sn| {
                (
                    format!("settle_t{:.0}", sn.requested_t_s),
                    format!("t = {:.0} s of settling", sn.t_s),
                    sn.pos.clone(),
                )
            })
            .collect();
        frames.push((
            "settled".into(),
            format!("settled, t = {:.0} s", state.report.time_s),
            state.bodies.pos.clone(),
        ));
        if let Some(snap) = r.snapshots.iter().find(|s| s.label == "final") {
            frames.push((
                "pull_final".into(),
                format!("end of pull, t = {:.0} s", snap.t_s),
                snap.pos.clone(),
            ));
        }
        let colors: Vec<_> = (0..state.bodies.radius.len())
            .map(|i| {
                if i < 2 {
                    palette::GUIDE
                } else if cohesive {
                    palette::TENSION
                } else {
                    palette::NON_COHESIVE
                }
            })
            .collect();
        for (label, when, pos) in frames {
            let mut vtk = Vec::new();
            rubble_experiments::bridge::NetworkSnapshot {
                label: label.clone(),
                t_s: 0.0,
                pos: pos.clone(),
                contacts: vec![],
            }
            .write_vtk_to(&mut vtk, &state.bodies.radius)?;
            vtk_files.push((format!("fig3_{name}_{label}.vtk"), vtk));
            emit(
                &format!("fig3_{name}_{label}"),
                Figure {
                    title: format!(
                        "Fig. 3: {} {} bridge, {when}",
                        p.control,
                        name.replace('_', "-")
                    ),
                    // The whole 2.5 m box height, and an x range of the same length so that the
                    // square figure has (nearly) equal scales and the boulders stay in the axes.
                    x: Axis::linear("x [m]", -0.5, 2.0),
                    y: Axis::linear("z [m]", 0.0, 2.5),
                    layers: vec![Layer::Spheres {
                        label: String::new(),
                        centres: pos.iter().map(|v| (v.x, v.z)).collect(),
                        radii: state.bodies.radius.clone(),
                        colors: colors.clone(),
                    }],
                    legend: false,
                    size_px: (size.1, size.1),
                },
            )?;
        }
    }

    // Figs. 7 and 8: normal stress (bridge tension over the mid-plane section) vs separation.
    let stress_curve = |(r, pull): &(PullRecord, Pull), scale: f64| -> Vec<(f64, f64)> {
        let area = Some(pull.section.area_m2)
            .filter(|a| *a > 0.0)
            .unwrap_or(f64::NAN);
        r.samples
            .iter()
            .filter(|s| s.t_s >= r.protocol.hold_s)
            .map(|s| (s.separation_change_m, s.bridge_tension_n / area * scale))
            .collect()
    };
    let mut layers = vec![];
    for (i, &cs) in p.cohesion_scaling.cs.iter().enumerate() {
        layers.push(Layer::Line {
            label: format!("C_s = {cs}"),
            points: stress_curve(&record(&p.cohesion_scaling.system, cs, true)?, 1.0 / cs),
            color: palette::SERIES[i % palette::SERIES.len()],
            dashed: false,
        });
    }
    let all = line_points(&layers);
    let (x0, x1) = range(&mut all.iter().map(|p| p.0));
    let (y0, y1) = range(&mut all.iter().map(|p| p.1));
    emit(
        "fig7",
        Figure {
            title: format!("Fig. 7: normal stress / C_s, {}", p.cohesion_scaling.system),
            x: Axis::linear("Separation change [m]", x0, x1),
            y: Axis::linear("Normal stress / C_s [Pa]", y0, y1),
            layers,
            legend: true,
            size_px: size,
        },
    )?;
    // Fig. 8, as the two panels the paper's one figure overlays on shared ticks: (a) the stress–
    // separation curve of each grain size, (b) the yield stress against grain diameter, each
    // size's measured yield beside the predicted σ = s_yy / r̄ (the paper's black line).
    let sweep_colors: Vec<_> = palette::SERIES
        .into_iter()
        .filter(|c| *c != palette::REFERENCE)
        .collect();
    let mut layers = vec![];
    let mut measured = vec![];
    // The separation at each size's yield: the window is four times their median (the paper: the
    // strain "was never more than a few millimeters"; one late yield reading, as the paper L1 5 cm
    // seed's at 0.35 m, must not stretch it), so the elastic part and the yield are seen.
    let mut yield_seps_m: Vec<f64> = vec![];
    for (i, s) in p.grain_sweep.iter().enumerate() {
        let pull = record(s, 1.0, true)?;
        let d = 2.0 * pull.0.mean_grain_radius_m;
        let color = sweep_colors[i % sweep_colors.len()];
        // While the bridge joins the boulders: after it breaks the boulders fly apart and the
        // curve says nothing of the grain matrix.
        let n_connected = pull
            .0
            .samples
            .iter()
            .filter(|s| s.t_s >= pull.0.protocol.hold_s)
            .take_while(|s| s.connected)
            .count();
        layers.push(Layer::Line {
            label: s.clone(),
            points: stress_curve(&pull, 1.0)
                .into_iter()
                .take(n_connected)
                .collect(),
            color,
            dashed: false,
        });
        if let Some(y) = pull.1.quantity("yield_stress_pa") {
            measured.push((s.clone(), (d, y), color));
        }
        if let Some(ty) = pull.1.values.summary.yield_t_s.filter(|t| !t.is_nan()) {
            if let Some(at) = pull.0.samples.iter().find(|s| s.t_s >= ty) {
                yield_seps_m.push(at.separation_change_m);
            }
        }
    }
    yield_seps_m.sort_by(f64::total_cmp);
    let median_yield_sep_m = yield_seps_m
        .get(yield_seps_m.len() / 2)
        .copied()
        .unwrap_or(0.0);
    let x1 = (4.0 * median_yield_sep_m).max(5e-3);
    let all = line_points(&layers);
    let (y0, y1) = range(&mut all.iter().filter(|p| p.0 <= x1).map(|p| p.1));
    let x0 = all
        .iter()
        .map(|p| p.0)
        .fold(0.0f64, f64::min)
        .max(-0.1 * x1);
    emit(
        "fig8a",
        Figure {
            title: "Fig. 8a: normal stress vs separation change while connected, per grain size"
                .into(),
            x: Axis::linear("Separation change [m]", x0, x1),
            y: Axis::linear("Normal stress [Pa]", y0, y1),
            layers,
            legend: true,
            size_px: size,
        },
    )?;
    let d_max = measured.iter().map(|m| m.1 .0).fold(0.06f64, f64::max);
    let d_min = measured
        .iter()
        .map(|m| m.1 .0)
        .fold(f64::INFINITY, f64::min)
        .min(0.015);
    let predicted: Vec<(f64, f64)> = (0..=60)
        .map(|k| {
            let d = d_min + (d_max - d_min) * k as f64 / 60.0;
            (d, p.s_yy_n_per_m / (0.5 * d))
        })
        .collect();
    let (y0, y1) = range(
        &mut measured
            .iter()
            .map(|m| m.1 .1)
            .chain(predicted.iter().map(|p| p.1))
            .chain([0.0]),
    );
    let mut layers = vec![Layer::Line {
        label: format!("predicted σ = s_yy / r̄ (s_yy = {:.3e} N/m)", p.s_yy_n_per_m),
        points: predicted,
        color: palette::REFERENCE,
        dashed: true,
    }];
    // Plain markers named in the legend: annotations beside each point overlapped the
    // neighbouring points at these spacings.
    for (label, point, color) in measured {
        layers.push(Layer::Scatter {
            label: format!("{label} measured"),
            points: vec![point],
            color,
            marker_px: 7,
        });
    }
    emit(
        "fig8b",
        Figure {
            title: "Fig. 8b: yield stress vs grain diameter, measured and predicted".into(),
            x: Axis::linear("Mean grain diameter [m]", 0.0, d_max * 1.05),
            y: Axis::linear("Yield stress [Pa]", y0, y1),
            layers,
            legend: true,
            size_px: size,
        },
    )?;
    out.extend(vtk_files);
    Ok(out)
}
