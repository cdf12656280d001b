//! `fig_pond`: Fig. 9 (cross-sections, VTK states) and Fig. 10 (Δf against the rise).

use super::stages::{pull_id, settle_id, vtk, L4_BRIDGE_PULL};
use crate::output::FiguresConfig;
use anyhow::Result;
use rubble_dag::{Outputs, StageInput};
use rubble_experiments::bridge::PullRecord;
use rubble_experiments::pond::{PondPull, PondState};
use rubble_figures::{palette, render_png, render_svg, Axis, Figure, Layer};
use serde::{Deserialize, Serialize};
use serde_json::json;

/// What Figs. 9–10 read: the style, the first container and its seeds.
#[derive(Serialize, Deserialize)]
pub struct FigPondParams {
    pub figures: FiguresConfig,
    pub radius_m: f64,
    pub seeds: Vec<u64>,
}

pub fn fig_pond(input: &StageInput, p: FigPondParams) -> Result<Outputs> {
    let mut out = Outputs::new();
    let emit = |out: &mut Outputs, name: &str, fig: &Figure| -> Result<()> {
        out.insert(format!("{name}.png"), render_png(fig)?);
        out.insert(format!("{name}.svg"), render_svg(fig)?.into_bytes());
        Ok(())
    };
    let state: PondState = serde_json::from_slice(
        input.upstream_file(&settle_id(p.radius_m, p.seeds[0]), "state.json")?,
    )?;
    let first: PondPull = serde_json::from_slice(
        input.upstream_file(&pull_id(p.radius_m, p.seeds[0], 1.0), "record.json")?,
    )?;
    // Fig. 9: the slab |y| < r of each sphere through the axis, before and after the pull.
    let rc = state.spec.container_radius_m;
    let bowl: Vec<(f64, f64)> = (0..=90)
        .map(|k| {
            let a = std::f64::consts::PI * (1.0 + k as f64 / 90.0);
            (rc * a.cos(), rc * a.sin())
        })
        .collect();
    for (label, when, pos) in [
        ("settled", "settled", &state.bodies.pos),
        ("pulled", "end of the pull", &first.final_pos),
    ] {
        let (mut centres, mut radii, mut colors) = (vec![], vec![], vec![]);
        for (i, x) in pos.iter().enumerate() {
            let r = state.bodies.radius[i];
            if x.y.abs() < r {
                centres.push((x.x, x.z));
                radii.push((r * r - x.y * x.y).sqrt());
                colors.push(if i == 0 {
                    palette::GUIDE
                } else {
                    palette::TENSION
                });
            }
        }
        let half = rc * 1.15;
        emit(
            &mut out,
            &format!("fig9_{label}"),
            &Figure {
                title: format!("Fig. 9: pond, slice y = 0, {when}"),
                x: Axis::linear("x [m]", -half, half),
                y: Axis::linear("z [m]", -half, half),
                layers: vec![
                    Layer::Line {
                        label: "bowl".into(),
                        points: bowl.clone(),
                        color: palette::REFERENCE,
                        dashed: false,
                    },
                    Layer::Spheres {
                        label: String::new(),
                        centres,
                        radii,
                        colors,
                    },
                ],
                legend: false,
                size_px: (p.figures.height_px, p.figures.height_px),
            },
        )?;
    }
    // Fig. 10: Δf against the rise, each seed, beside the L4 2–3 bridge.
    let mut layers = vec![];
    let (mut x_max, mut y_min, mut y_max) = (1e-3f64, 0.0f64, 0.01f64);
    // One colour per seed (the bridge is green).
    const SEED_COLOURS: [palette::Rgb; 3] = [
        palette::TUMBLERS,
        palette::NON_COHESIVE,
        palette::SLOPE_GUIDE,
    ];
    for (k, &seed) in p.seeds.iter().enumerate() {
        let colour = SEED_COLOURS[k % SEED_COLOURS.len()];
        let rec: PondPull = serde_json::from_slice(
            input.upstream_file(&pull_id(p.radius_m, seed, 1.0), "record.json")?,
        )?;
        let pts: Vec<(f64, f64)> = rec
            .samples
            .iter()
            // The pull starts below the weight (Δf ≈ −16 N at rest) and ramps up; that approach
            // is left out so the detachment stays readable.
            .filter(|s| s.delta_f_n > -0.1)
            .map(|s| (s.rise_m * 1e3, s.delta_f_n))
            .collect();
        // What is drawn, the unloading spike included, sets the axes.
        for q in &pts {
            x_max = x_max.max(q.0);
            y_min = y_min.min(q.1);
            y_max = y_max.max(q.1 * 1.05);
        }
        if let Some(o) = rec.onset {
            y_max = y_max.max(o.delta_f_n * 2.0);
            layers.push(Layer::Line {
                label: format!("seed {seed}: Δf at onset"),
                points: vec![(0.0, o.delta_f_n), (1e9, o.delta_f_n)],
                color: colour,
                dashed: true,
            });
        }
        layers.push(Layer::Line {
            label: format!("boulder in a pond, seed {seed}"),
            points: pts,
            color: colour,
            dashed: false,
        });
    }
    if let Some(bytes) = input
        .upstream
        .get(L4_BRIDGE_PULL)
        .and_then(|_| input.upstream_file(L4_BRIDGE_PULL, "record.json").ok())
    {
        let rec: PullRecord = serde_json::from_slice(bytes)?;
        let pts: Vec<(f64, f64)> = rec
            .samples
            .iter()
            .map(|s| (s.separation_change_m * 1e3, s.delta_f_n))
            .collect();
        layers.push(Layer::Line {
            label: "L4 2–3 bridge, seed 1".into(),
            points: pts,
            color: palette::BINARIES,
            dashed: false,
        });
    }
    let x_max = x_max.min(60.0);
    y_max = y_max.max(0.06);
    emit(
        &mut out,
        "fig10",
        &Figure {
            title: "Fig. 10: net pulling force on the boulder against its displacement".into(),
            x: Axis::linear("Displacement [mm]", 0.0, x_max * 1.05),
            y: Axis::linear("Net force Δf [N]", y_min.max(-0.1) * 1.1, y_max),
            layers,
            legend: true,
            size_px: (p.figures.width_px, p.figures.height_px),
        },
    )?;
    let mut pond_vtk = Vec::new();
    pond_vtk.extend(vtk(&state.bodies.pos, &state.bodies.radius));
    out.insert("fig9_settled.vtk".into(), pond_vtk);
    out.insert(
        "fig9_pulled.vtk".into(),
        vtk(&first.final_pos, &state.bodies.radius),
    );
    out.insert(
        "values.json".into(),
        serde_json::to_vec_pretty(&json!({"seeds": p.seeds, "radius_m": p.radius_m}))?,
    );
    Ok(out)
}
