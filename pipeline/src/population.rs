//! The asteroid spin/size population from the Lightcurve Database (§6, Figs. 1, 12–14, 2008 TC3):
//! its config, the selection stage and the figure stage.

use crate::output::{emit, upstream_values, values_output, FiguresConfig};
use crate::table1_failure::{FailureValues, LabelledCurve};
use anyhow::{Context, Result};
use rubble_analytic::failure;
use rubble_dag::{Outputs, StageInput};
use rubble_figures::{palette, spin, Axis, Figure, Layer};
use rubble_population::{
    binaries_quality3, spin_size_all, tumblers_below, LcdbTable, Quality, Selection, SpinSizeCut,
    TumblerRule,
};
use serde::{Deserialize, Serialize};

/// What the population stage reads: its selections and the bulk density of the limits.
#[derive(Serialize, Deserialize)]
pub struct PopulationParams {
    pub population: PopulationConfig,
    pub bulk_density_kg_m3: f64,
}

/// `points.json`: the selections the figures draw. Fields in key order, so the file is the
/// canonical JSON it has always been.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PointsFile {
    pub all: PointSet,
    pub binaries: PointSet,
    /// 2008 TC3's [diameter_km, period_h] (NaN where unknown).
    #[serde(deserialize_with = "rubble_experiments::json_nan::f64s_or_nan")]
    pub tc3: Vec<f64>,
    pub tumblers: PointSet,
}

/// One selection's points.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PointSet {
    pub count: usize,
    /// [diameter_km, period_h] pairs in table order.
    pub points: Vec<[f64; 2]>,
    pub rule: String,
}

pub(crate) fn points(sel: &Selection) -> PointSet {
    PointSet {
        count: sel.count(),
        points: sel
            .points
            .iter()
            .map(|p| [p.diameter_km, p.period_h])
            .collect(),
        rule: sel.rule.clone(),
    }
}

pub fn population(input: &StageInput, p: PopulationParams) -> Result<Outputs> {
    let c = &p.population;
    let path = input.data_path(&c.dataset)?;
    input.progress.set_message("parsing LCDB");
    let table =
        LcdbTable::from_path(path).with_context(|| format!("parsing {}", path.display()))?;
    let min_quality = Quality::parse(&c.min_quality)
        .with_context(|| format!("population.min_quality `{}`", c.min_quality))?;
    // The config check already refused an unknown name; this only guards a stage run by hand.
    let rule = c.tumbler_rule;
    let all = spin_size_all(
        &table,
        &SpinSizeCut {
            min_quality,
            ..SpinSizeCut::default()
        },
    );
    let binaries = binaries_quality3(&table);
    let tumblers = tumblers_below(&table, c.tumbler_max_diameter_km, rule);

    let failures = failure::ESCAPE_RATIO; // recorded so the report can cite the criterion used
    let fail: FailureValues = upstream_values(input, "failure")?;
    let binaries_below: Vec<BinariesBelowCutoff> = fail
        .escape
        .cutoffs
        .iter()
        .map(|cut| {
            let d_km = cut.cutoff_diameter_m / 1e3;
            let n = binaries
                .points
                .iter()
                .filter(|b| b.diameter_km < d_km)
                .count();
            BinariesBelowCutoff {
                label: cut.label.clone(),
                cutoff_diameter_km: d_km,
                binaries_smaller: n,
            }
        })
        .collect();
    let smallest_binary_km = binaries
        .points
        .iter()
        .map(|b| b.diameter_km)
        .fold(f64::INFINITY, f64::min);

    let tc3 = table
        .find(&c.tc3_designation)
        .with_context(|| format!("`{}` is not in the LCDB summary table", c.tc3_designation))?;
    let (d_km, p_h) = (
        tc3.diameter_km
            .context("2008 TC3 has no diameter in the LCDB")?,
        tc3.period_h.context("2008 TC3 has no period in the LCDB")?,
    );
    let tc3_strength =
        failure::required_strength_pa(d_km * 1e3, p.bulk_density_kg_m3, p_h * 3600.0)?;
    // The diameter at which TC3's spin would need the paper's quoted 25 Pa: σ ∝ D², so
    // D = D_lcdb √(25 Pa / σ(D_lcdb)). Shows what size the paper's number implies.
    let tc3_diameter_for_25pa_m = d_km * 1e3 * (25.0 / tc3_strength).sqrt();
    let tumblers_below_100m = tumblers
        .points
        .iter()
        .filter(|t| t.diameter_km < 0.1)
        .count();
    // Fig. 14's counts under every reading of the Notes codes (the README's and the one used
    // before it was found), so the report can show what the choice moves.
    let readings: Vec<TumblerReading> = TumblerRule::ALL
        .into_iter()
        .map(|r| {
            let sel = tumblers_below(&table, c.tumbler_max_diameter_km, r);
            let below_100m = sel.points.iter().filter(|t| t.diameter_km < 0.1).count();
            TumblerReading {
                rule: r.name().to_string(),
                codes: r.codes().to_string(),
                fig14_tumblers: sel.count(),
                tumblers_below_100m: below_100m,
                used: r == rule,
            }
        })
        .collect();
    let binaries_below_400m = binaries
        .points
        .iter()
        .filter(|b| b.diameter_km < 0.4)
        .count();

    let claims = section6_claims(&all, &tumblers, p.bulk_density_kg_m3)?;

    let values = PopulationValues {
        section6_claims: claims,
        rows_parsed: table.records.len(),
        rows_rejected: table.rejected.len(),
        rejected_examples: table
            .rejected
            .iter()
            .take(5)
            .map(|r| r.to_string())
            .collect(),
        counts: Counts {
            fig1_fig12_all: all.count(),
            fig13_binaries_u3: binaries.count(),
            fig14_tumblers: tumblers.count(),
        },
        rules: Rules {
            all: all.rule.clone(),
            binaries: binaries.rule.clone(),
            tumblers: tumblers.rule.clone(),
        },
        smallest_binary_u3_km: smallest_binary_km,
        tumblers_below_100m,
        tumbler_readings: readings,
        binaries_u3_below_400m: binaries_below_400m,
        binaries_below_cutoffs: binaries_below,
        escape_ratio_used: failures,
        tc3: Tc3 {
            designation: c.tc3_designation.clone(),
            diameter_km: d_km,
            period_h: p_h,
            quality: tc3.quality_raw.clone(),
            notes: tc3.notes.clone(),
            bulk_density_kg_m3: p.bulk_density_kg_m3,
            required_strength_pa: tc3_strength,
            diameter_for_25_pa_m: tc3_diameter_for_25pa_m,
        },
    };
    let mut out = values_output(&values);
    let pts = PointsFile {
        all: points(&all),
        binaries: points(&binaries),
        tc3: vec![d_km, p_h],
        tumblers: points(&tumblers),
    };
    out.insert("points.json".into(), serde_json::to_vec(&pts)?);
    Ok(out)
}

/// What Figs. 1 and 12–14 read: the style and the strength curves each draws.
#[derive(Serialize, Deserialize)]
pub struct PopulationFigureParams {
    pub figures: FiguresConfig,
    pub binary_strengths: Vec<String>,
    pub tumbler_strengths: Vec<String>,
}

/// Spin/size axes shared by Figs. 1 and 12–14 (Pravec & Harris convention).
pub(crate) const D_RANGE_KM: (f64, f64) = (1e-3, 1e3);

pub(crate) const RATE_RANGE: (f64, f64) = (1e-2, 3e3);

/// The §6 statements that carry a number, measured on the LCDB selections (ρ = the population's
/// bulk density, the conservative φ = 90° limit of the figures):
/// - the fast tumblers (spinning beyond the strengthless barrier) "are all in close proximity to
///   the weak regolith strength limit": the strength each needs, over the weak regolith's 100 Pa;
/// - their "relaxation times on the order of 1 Million years" (Pravec et al. 2005's damping
///   relation, the lines of Fig. 1);
/// - the 3 kPa and 1 kPa curves "would be able to fill up the area beneath the strength curve,
///   which is definitely not seen … between 100 meters and 10 km" (1 kPa: "up to 1 km"): the
///   bodies in that band that need some strength, but no more than the curve's;
/// - "a few of these rapidly spinning monoliths of size greater than or equal to 200 meters, but
///   the remaining members range from 100 meters down": the bodies beyond the weak limit by size.
fn section6_claims(all: &Selection, tumblers: &Selection, rho: f64) -> Result<Section6Claims> {
    const WEAK_PA: f64 = 100.0;
    let need = |d_km: f64, p_h: f64| failure::required_strength_pa(d_km * 1e3, rho, p_h * 3600.0);
    // The strengthless sphere's surface-disruption period at this density (the spin barrier).
    let barrier_h = 2.0 * std::f64::consts::PI
        / rubble_analytic::ellipsoid::sphere_omega_sq(rho)?.sqrt()
        / 3600.0;
    let mut fast = vec![];
    for t in &tumblers.points {
        if t.period_h < barrier_h {
            fast.push(FastTumbler {
                diameter_km: t.diameter_km,
                period_h: t.period_h,
                strength_over_weak: need(t.diameter_km, t.period_h)? / WEAK_PA,
                damping_time_myr: 1e3
                    * spin::damping_time_gyr(spin::PRAVEC2005_C, t.period_h, t.diameter_km),
            });
        }
    }
    let ratios: Vec<f64> = fast
        .iter()
        .map(|f| f.strength_over_weak)
        .filter(|x| x.is_finite())
        .collect();
    let damping: Vec<f64> = fast
        .iter()
        .map(|f| f.damping_time_myr)
        .filter(|x| x.is_finite())
        .collect();
    let within = |factor: f64| {
        ratios
            .iter()
            .filter(|r| **r <= factor && **r >= 1.0 / factor)
            .count()
    };
    let band = |strength_pa: f64, d_max_km: f64| -> Result<Gap> {
        let (mut total, mut beneath) = (0usize, 0usize);
        for b in &all.points {
            if b.diameter_km >= 0.1 && b.diameter_km <= d_max_km {
                total += 1;
                let s = need(b.diameter_km, b.period_h)?;
                if s > 0.0 && s <= strength_pa {
                    beneath += 1;
                }
            }
        }
        Ok(Gap {
            strength_pa,
            diameter_km: [0.1, d_max_km],
            bodies: total,
            beneath_curve_beyond_barrier: beneath,
            fraction: beneath as f64 / total.max(1) as f64,
        })
    };
    let mut monolith_d_km: Vec<f64> = vec![];
    for b in &all.points {
        if need(b.diameter_km, b.period_h)? > WEAK_PA {
            monolith_d_km.push(b.diameter_km);
        }
    }
    monolith_d_km.sort_by(f64::total_cmp);
    let stat = |xs: &[f64]| {
        let mut v = xs.to_vec();
        v.sort_by(f64::total_cmp);
        match v.len() {
            0 => None,
            n => Some(Spread {
                n,
                min: v[0],
                median: v[n / 2],
                max: v[n - 1],
            }),
        }
    };
    Ok(Section6Claims {
        barrier_period_h: barrier_h,
        weak_strength_pa: WEAK_PA,
        fast_tumbler_strength_over_weak: stat(&ratios),
        fast_tumblers_within_factor_3_of_weak: within(3.0),
        fast_tumblers_within_factor_10_of_weak: within(10.0),
        fast_tumbler_damping_time_myr: stat(&damping),
        fast_tumblers: fast,
        gap_3kpa: band(3000.0, 10.0)?,
        gap_1kpa: band(1000.0, 1.0)?,
        gap_1kpa_to_10km: band(1000.0, 10.0)?,
        gap_25pa: band(25.0, 10.0)?,
        monoliths_beyond_weak: Monoliths {
            n: monolith_d_km.len(),
            at_least_200m: monolith_d_km.iter().filter(|d| **d >= 0.2).count(),
            between_100_and_200m: monolith_d_km
                .iter()
                .filter(|d| **d >= 0.1 && **d < 0.2)
                .count(),
            below_100m: monolith_d_km.iter().filter(|d| **d < 0.1).count(),
            largest_km: monolith_d_km.last().copied(),
        },
    })
}

pub(crate) fn scatter(label: String, pts: &PointSet, color: palette::Rgb, marker_px: u32) -> Layer {
    let points = pts
        .points
        .iter()
        .map(|&[d_km, p_h]| (d_km, spin::period_h_to_rev_per_day(p_h)))
        .collect();
    Layer::Scatter {
        label,
        points,
        color,
        marker_px,
    }
}

/// Strength curves (conservative limit) from the failure stage, optionally only the named ones.
pub(crate) fn strength_lines(curves: &[LabelledCurve], only: Option<&[String]>) -> Vec<Layer> {
    let mut layers = vec![];
    for (i, c) in curves.iter().enumerate() {
        let label = c.label.clone();
        if only.is_some_and(|o| !o.contains(&label)) {
            continue;
        }
        let (d, p) = (&c.curve.diameter_m, &c.curve.period_h);
        layers.push(Layer::Line {
            label: format!("σ_Y = {label}"),
            points: d
                .iter()
                .zip(p.iter())
                .map(|(d, p)| (d / 1e3, spin::period_h_to_rev_per_day(*p)))
                .collect(),
            color: palette::STRENGTH[i % palette::STRENGTH.len()],
            dashed: false,
        });
    }
    layers
}

pub fn fig_population(input: &StageInput, p: PopulationFigureParams) -> Result<Outputs> {
    let pts: PointsFile = serde_json::from_slice(input.upstream_file("population", "points.json")?)
        .context("population: points.json")?;
    let fail: FailureValues = upstream_values(input, "failure")?;
    let size = (p.figures.width_px, p.figures.height_px);
    let axes = || {
        (
            Axis::log("Diameter [km]", D_RANGE_KM.0, D_RANGE_KM.1),
            Axis::log("Spin rate [rev/day]", RATE_RANGE.0, RATE_RANGE.1),
        )
    };
    let all = |marker| {
        scatter(
            format!("LCDB asteroids ({})", pts.all.count),
            &pts.all,
            palette::ALL_ASTEROIDS,
            marker,
        )
    };
    let binaries = |marker| {
        scatter(
            format!("binaries, U = 3 ({})", pts.binaries.count),
            &pts.binaries,
            palette::BINARIES,
            marker,
        )
    };
    let tumblers = |marker| {
        scatter(
            format!("tumblers ({})", pts.tumblers.count),
            &pts.tumblers,
            palette::TUMBLERS,
            marker,
        )
    };
    let mut out = Outputs::new();
    let mut dropped = serde_json::Map::new();

    // Fig. 1: everything, binaries and tumblers called out, damping-time lines.
    let (x, y) = axes();
    let mut layers = vec![all(2), binaries(3), tumblers(3)];
    // One style per damping time, light to dark as the time grows, so the three are told apart.
    const DAMPING_STYLES: [(palette::Rgb, bool); 3] = [
        (palette::Rgb(150, 150, 150), true),
        (palette::Rgb(90, 90, 90), false),
        (palette::Rgb(0, 0, 0), true),
    ];
    for (k, tau) in p.figures.damping_times_gyr.iter().enumerate() {
        let (color, dashed) = DAMPING_STYLES[k % DAMPING_STYLES.len()];
        layers.push(Layer::Line {
            label: format!("tumbling damping time {} Gyr", tau),
            points: spin::damping_line(spin::PRAVEC2005_C, *tau, D_RANGE_KM.0, D_RANGE_KM.1, 2),
            color,
            dashed,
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
    layers.extend(strength_lines(&fail.spin_limits, None));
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
        &fail.binary_spin_limits,
        Some(&p.binary_strengths),
    ));
    let esc_h = fail.escape.period_h;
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
        &fail.spin_limits,
        Some(&p.tumbler_strengths),
    ));
    if let [d, ph] = pts.tc3[..]
        .iter()
        .copied()
        .filter(|x| x.is_finite())
        .collect::<Vec<_>>()[..]
    {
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

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PopulationConfig {
    pub manifest: String,
    pub dataset: String,
    pub min_quality: String,
    pub tumbler_rule: TumblerRule,
    pub tumbler_max_diameter_km: f64,
    pub tc3_designation: String,
}

/// What the `population` stage writes to `values.json`, written and read through this type.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PopulationValues {
    pub section6_claims: Section6Claims,
    pub rows_parsed: usize,
    pub rows_rejected: usize,
    pub rejected_examples: Vec<String>,
    pub counts: Counts,
    pub rules: Rules,
    pub smallest_binary_u3_km: f64,
    pub tumblers_below_100m: usize,
    pub tumbler_readings: Vec<TumblerReading>,
    pub binaries_u3_below_400m: usize,
    pub binaries_below_cutoffs: Vec<BinariesBelowCutoff>,
    pub escape_ratio_used: f64,
    pub tc3: Tc3,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Counts {
    pub fig1_fig12_all: usize,
    pub fig13_binaries_u3: usize,
    pub fig14_tumblers: usize,
}

/// Each selection's rule, in words.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Rules {
    pub all: String,
    pub binaries: String,
    pub tumblers: String,
}

/// Fig. 14's counts under one reading of the LCDB `Notes` codes.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TumblerReading {
    pub rule: String,
    pub codes: String,
    pub fig14_tumblers: usize,
    pub tumblers_below_100m: usize,
    pub used: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BinariesBelowCutoff {
    pub label: String,
    pub cutoff_diameter_km: f64,
    pub binaries_smaller: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Tc3 {
    pub designation: String,
    pub diameter_km: f64,
    pub period_h: f64,
    pub quality: String,
    pub notes: String,
    pub bulk_density_kg_m3: f64,
    pub required_strength_pa: f64,
    /// The diameter at which its spin would need the paper's 25 Pa.
    pub diameter_for_25_pa_m: f64,
}

/// The §6 statements that carry a number ([`section6_claims`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Section6Claims {
    pub barrier_period_h: f64,
    pub weak_strength_pa: f64,
    pub fast_tumblers: Vec<FastTumbler>,
    pub fast_tumbler_strength_over_weak: Option<Spread>,
    pub fast_tumblers_within_factor_3_of_weak: usize,
    pub fast_tumblers_within_factor_10_of_weak: usize,
    pub fast_tumbler_damping_time_myr: Option<Spread>,
    pub gap_3kpa: Gap,
    pub gap_1kpa: Gap,
    pub gap_1kpa_to_10km: Gap,
    pub gap_25pa: Gap,
    pub monoliths_beyond_weak: Monoliths,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FastTumbler {
    pub diameter_km: f64,
    pub period_h: f64,
    pub strength_over_weak: f64,
    pub damping_time_myr: f64,
}

/// `{n, min, median, max}` of a sample (the upper median for an even count).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Spread {
    pub n: usize,
    pub min: f64,
    pub median: f64,
    pub max: f64,
}

/// The bodies of a size band that need some strength but no more than a curve's.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Gap {
    pub strength_pa: f64,
    pub diameter_km: [f64; 2],
    pub bodies: usize,
    pub beneath_curve_beyond_barrier: usize,
    pub fraction: f64,
}

/// The bodies spinning beyond the weak regolith's limit, by size.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Monoliths {
    pub n: usize,
    pub at_least_200m: usize,
    pub between_100_and_200m: usize,
    pub below_100m: usize,
    pub largest_km: Option<f64>,
}

/// The report's §6 paragraphs: the statements that carry a number, tested on this release, the
/// selection rules and Fig. 14 under each reading of the `Notes` codes.
pub(crate) fn population_claims_section(md: &mut String, v: &PopulationValues) -> Result<()> {
    use crate::report::format::{json_text, sig};
    use std::fmt::Write;
    {
        let c = &v.section6_claims;
        let f = |x: f64| sig(x);
        let fo = |x: Option<f64>| x.map_or("—".to_string(), sig);
        let st = c.fast_tumbler_strength_over_weak.as_ref();
        let dt = c.fast_tumbler_damping_time_myr.as_ref();
        let m = &c.monoliths_beyond_weak;
        let gap = |g: &Gap| {
            format!(
                "{} of {} bodies of {}–{} km ({} %) need some strength but no more than {} Pa",
                g.beneath_curve_beyond_barrier,
                g.bodies,
                f(g.diameter_km[0]),
                f(g.diameter_km[1]),
                sig(100.0 * g.fraction),
                f(g.strength_pa)
            )
        };
        writeln!(md, "\n**The §6 statements that carry a number, on this LCDB release** (conservative φ = 90° limit, the population's bulk density; the spin barrier of a strengthless sphere is P = {} h):\n", f(c.barrier_period_h))?;
        let holds = |ok: bool, moved: String| {
            if ok {
                "holds".to_string()
            } else {
                format!("**moved**: {moved}")
            }
        };
        let frac = |g: &Gap| g.fraction;
        let n_fast = st.map_or(0, |s| s.n);
        let near = c.fast_tumblers_within_factor_3_of_weak;
        let med_myr = dt.map_or(f64::NAN, |d| d.median);
        let big = m.at_least_200m;
        let mid = m.between_100_and_200m;
        writeln!(md, "Whether each still holds, by a stated reading: \"close proximity\" is within a factor 3 of the weak limit in strength; \"on the order of\" is within a factor 10; an area \"not seen\" filled holds fewer than 5 % of the size band's bodies, one that \"disappears\" fewer than 1 %; \"a few\" is at most 5.\n")?;
        writeln!(
            md,
            "| the paper (§6) | here | on this release |\n|---|---|---|"
        )?;
        writeln!(md, "| \"the rapid tumblers are all in close proximity to the weak regolith strength limit\" | {} tumblers spin beyond the barrier; the strength they need is {}–{}× the weak regolith's {} Pa (median {}×); {} lie within a factor 3 of it, {} within a factor 10 | {} |",
            st.map_or("null".to_string(), |s| s.n.to_string()), fo(st.map(|s| s.min)), fo(st.map(|s| s.max)), f(c.weak_strength_pa), fo(st.map(|s| s.median)),
            c.fast_tumblers_within_factor_3_of_weak, c.fast_tumblers_within_factor_10_of_weak,
            holds(n_fast > 0 && near == n_fast, format!("{near} of {n_fast} within a factor 3")))?;
        {
            let t = v.tumblers_below_100m;
            writeln!(md, "| \"there are only 6 such bodies in the current population with size below 100 meters\" | {t} tumblers below 100 m | {} |", holds(t == 6, format!("{t} instead of 6")))?;
        }
        {
            let b = v.binaries_u3_below_400m;
            writeln!(md, "| the binaries end at 400 m, \"with only one binary ... at a smaller size\" (§6.1) | {b} binaries (U = 3) below 400 m | {} |", holds(b <= 1, format!("{b} below 400 m")))?;
        }
        writeln!(md, "| the small fast tumblers' relaxation times are \"on the order of 1 Million years\" | Pravec et al. (2005)'s damping relation (Fig. 1's lines) gives {}–{} Myr for them (median {} Myr) | {} |",
            fo(dt.map(|d| d.min)), fo(dt.map(|d| d.max)), fo(dt.map(|d| d.median)),
            holds((0.1..=10.0).contains(&med_myr), format!("median {} Myr", sig(med_myr))))?;
        writeln!(md, "| at 3 kPa rubble piles \"would be able to fill up the area beneath the strength curve, which is definitely not seen … between 100 meters and 10 km\" | {} | {} |", gap(&c.gap_3kpa),
            holds(frac(&c.gap_3kpa) < 0.05, format!("{} % fill it", sig(100.0 * frac(&c.gap_3kpa)))))?;
        writeln!(md, "| \"At 1 kPa this gap exists up to 1 km sized asteroids\" | {}; up to 10 km: {} | {} |", gap(&c.gap_1kpa), gap(&c.gap_1kpa_to_10km),
            holds(frac(&c.gap_1kpa) < 0.05, format!("{} % fill it", sig(100.0 * frac(&c.gap_1kpa)))))?;
        writeln!(
            md,
            "| \"for 25 or 1 Pa it seems to disappear\" | {} | {} |",
            gap(&c.gap_25pa),
            holds(
                frac(&c.gap_25pa) < 0.01,
                format!("{} % fill it", sig(100.0 * frac(&c.gap_25pa)))
            )
        )?;
        writeln!(md, "| \"a few of these rapidly spinning monoliths of size greater than or equal to 200 meters, but the remaining members range from 100 meters down\" | {} bodies spin beyond the weak limit: {} of at least 200 m, {} of 100–200 m, {} below 100 m; the largest is {} km | {} |\n",
            m.n, m.at_least_200m, m.between_100_and_200m, m.below_100m, fo(m.largest_km),
            holds(big <= 5 && mid == 0, format!("{big} of at least 200 m and {mid} of 100–200 m")))?;
    }
    {
        let r = &v.rules;
        writeln!(
            md,
            "\nSelection rules: all = {}; binaries = {}; tumblers = {}.",
            json_text(&r.all),
            json_text(&r.binaries),
            json_text(&r.tumblers)
        )?;
    }
    {
        let readings = &v.tumbler_readings;
        writeln!(md, "\nFig. 14's tumblers under each reading of the LCDB `Notes` codes. The LCDB README (revised 2018 October 7, §4.1) defines `T` as definitely tumbling (PAR < −1), `T+` as observed tumbling where the damping time says it should not (PAR < 0), `T?` as possible (PAR 0 to −1), `T0` as undetermined (PAR = 0) and `T-` as observed **not** tumbling (PAR ≥ 1). The V4.0 bundle's own column definition points to `pds_readme.pdf` Table 4.1.5.3, which is not in the bundle used here, so the 2018 README is the source; `graded` is the reading used before it was found (`+`/`−` as reliability grades, as for U).\n")?;
        writeln!(md, "| reading | codes counted | tumblers, D < 10 km (Fig. 14) | of them D < 100 m | used |\n|---|---|---|---|---|")?;
        for r in readings {
            writeln!(
                md,
                "| `{}` | {} | {} | {} | {} |",
                r.rule,
                r.codes,
                r.fig14_tumblers,
                r.tumblers_below_100m,
                if r.used { "yes" } else { "" }
            )?;
        }
    }

    Ok(())
}
