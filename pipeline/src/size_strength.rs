//! §2.3 and the Appendix (the 1/d³ size distribution, Fig. 2) and §3.2, §4.3, §6 (the ideal and
//! corrected strength laws): their config, stages and figure.

use crate::output::{emit, upstream_values, values_output, FiguresConfig};
use anyhow::Result;
use rubble_analytic::size_distribution::{self as sd, CubicDistribution};
use rubble_analytic::strength;
use rubble_dag::{Outputs, StageInput};
use rubble_figures::{palette, Axis, Figure, Layer};
use serde::{Deserialize, Serialize};

pub fn size_distribution(_input: &StageInput, c: SizeDistributionConfig) -> Result<Outputs> {
    let distributions = c
        .smallest_radii_m
        .iter()
        .map(|&r0| {
            let d = CubicDistribution::new(r0, c.largest_radius_m, c.n_largest)?;
            Ok(DistributionRow {
                smallest_radius_m: r0,
                largest_radius_m: c.largest_radius_m,
                summary: d.summary(),
                // §2.3 quotes SA_T ≈ 12π N1 r1³/r0 in the r0 ≪ r1 limit.
                surface_area_limit_m2: 12.0
                    * std::f64::consts::PI
                    * c.n_largest
                    * c.largest_radius_m.powi(3)
                    / r0,
                mean_over_smallest: d.mean_radius_m() / r0,
                half_area_over_smallest: d.half_area_radius_m() / r0,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let a = &c.area_ratio_example;
    let area = CubicDistribution::new(a.smallest_radius_m, a.largest_radius_m, c.n_largest)?
        .surface_area_ratio(a.split_radius_m)?;
    let coating = c
        .coating
        .grain_sizes_m
        .iter()
        .map(|&g| sd::coating_layers(c.coating.boulder_size_m, g).map_err(Into::into))
        .collect::<Result<Vec<_>>>()?;
    let l = &c.largest_grain;
    let largest = sd::largest_grain_radius_m(
        l.asteroid_radius_m,
        l.smallest_radius_m,
        l.n_largest,
        l.packing_fraction,
    )?;
    let w = &c.weight_fraction;
    let curves = w
        .exponents
        .iter()
        .map(|&b| sd::weight_fraction_curve(b, w.min_diameter_m, w.max_diameter_m, w.samples))
        .collect::<rubble_analytic::Result<Vec<_>>>()?;
    Ok(values_output(&SizeDistributionValues {
        distributions,
        area_ratio_example: area,
        coating,
        largest_grain_radius_m: largest,
        fig2_weight_fraction: curves,
    }))
}

pub fn strength(_input: &StageInput, c: StrengthConfig) -> Result<Outputs> {
    let s_y = strength::ideal_strength_coefficient(
        c.hamaker_n_per_m,
        c.coordination_number,
        c.packing_fraction,
    )?;
    let ideal = c
        .ideal_mean_radii_m
        .iter()
        .map(|&r| {
            Ok(RadiusStrength {
                mean_radius_m: r,
                strength_pa: strength::yield_strength_pa(s_y, r)?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let corr = strength::correction_comparison(
        s_y,
        c.tension_fraction,
        c.projection_half_angle_deg.to_radians(),
        c.force_ratio,
        c.s_yy_n_per_m,
    )?;
    let predictions = c
        .grain_diameters_m
        .iter()
        .map(|&d| {
            Ok(DiameterStrength {
                grain_diameter_m: d,
                strength_pa: strength::strength_for_grain_diameter_pa(c.s_yy_n_per_m, d)?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let target = strength::grain_size_for_strength(
        c.s_yy_n_per_m,
        c.target_strength_pa,
        c.distribution_largest_radius_m,
    )?;
    let [r1, r2] = c.boulder_pair_radii_m;
    let a_eff = strength::effective_area_m2(r1, r2)?;
    let f_c =
        strength::net_cohesive_force_n(r1, r2, c.s_yy_n_per_m, c.boulder_pair_mean_grain_radius_m)?;
    Ok(values_output(&StrengthValues {
        ideal_s_y_n_per_m: s_y,
        ideal_strength: ideal,
        correction: corr,
        s_yy_n_per_m: c.s_yy_n_per_m,
        bridge_prediction_pa: strength::yield_strength_pa(
            c.s_yy_n_per_m,
            c.boulder_pair_mean_grain_radius_m,
        )?,
        grain_size_predictions: predictions,
        target_mean_diameter_m: 2.0 * target.mean_radius_m,
        target,
        boulder_pair: BoulderPair {
            radii_m: [r1, r2],
            effective_area_m2: a_eff,
            mean_grain_radius_m: c.boulder_pair_mean_grain_radius_m,
            net_cohesive_force_n: f_c,
        },
    }))
}

pub fn fig_size_distribution(input: &StageInput, style: FiguresConfig) -> Result<Outputs> {
    let v: SizeDistributionValues = upstream_values(input, "size_distribution")?;
    let mut layers = vec![];
    for (i, c) in v.fig2_weight_fraction.iter().enumerate() {
        let (d, w, b) = (&c.diameter_m, &c.fraction_finer, c.exponent_b);
        layers.push(Layer::Line {
            label: format!("ideal 1/d^{b}"),
            points: d
                .iter()
                .zip(w.iter())
                .map(|(d, w)| (d * 1e3, 100.0 * w))
                .collect(),
            color: palette::SERIES[i % palette::SERIES.len()],
            dashed: false,
        });
    }
    let fig = Figure {
        title: "Fig. 2: ideal cumulative weight fraction finer than d (0.01–1 mm)".into(),
        x: Axis::log("Grain size d [mm]", 0.01, 1.0),
        // Headroom above 100 % holds the legend, which otherwise covered the curves' ends.
        y: Axis::linear("Percent finer by weight [%]", 0.0, 135.0),
        layers,
        legend: true,
        size_px: (style.width_px, style.height_px),
    };
    let mut out = Outputs::new();
    let mut dropped = serde_json::Map::new();
    emit(&mut out, "fig2", &fig, &mut dropped)?;
    Ok(out)
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SizeDistributionConfig {
    pub largest_radius_m: f64,
    pub smallest_radii_m: Vec<f64>,
    pub n_largest: f64,
    pub area_ratio_example: AreaRatioExample,
    pub coating: Coating,
    pub largest_grain: LargestGrain,
    pub weight_fraction: WeightFraction,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AreaRatioExample {
    pub largest_radius_m: f64,
    pub smallest_radius_m: f64,
    pub split_radius_m: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Coating {
    pub boulder_size_m: f64,
    pub grain_sizes_m: Vec<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LargestGrain {
    pub asteroid_radius_m: f64,
    pub smallest_radius_m: f64,
    pub n_largest: f64,
    pub packing_fraction: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WeightFraction {
    pub exponents: Vec<f64>,
    pub min_diameter_m: f64,
    pub max_diameter_m: f64,
    pub samples: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrengthConfig {
    pub hamaker_n_per_m: f64,
    pub coordination_number: f64,
    pub packing_fraction: f64,
    pub ideal_mean_radii_m: Vec<f64>,
    pub s_yy_n_per_m: f64,
    pub tension_fraction: f64,
    pub projection_half_angle_deg: f64,
    pub force_ratio: f64,
    pub grain_diameters_m: Vec<f64>,
    pub target_strength_pa: f64,
    pub distribution_largest_radius_m: f64,
    pub boulder_pair_radii_m: [f64; 2],
    pub boulder_pair_mean_grain_radius_m: f64,
}

/// What the `size_distribution` stage writes to `values.json`, written and read through this type.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SizeDistributionValues {
    pub distributions: Vec<DistributionRow>,
    pub area_ratio_example: f64,
    pub coating: Vec<sd::CoatingEstimate>,
    pub largest_grain_radius_m: f64,
    pub fig2_weight_fraction: Vec<sd::WeightFractionCurve>,
}

/// One smallest radius's distribution (the largest fixed).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DistributionRow {
    pub smallest_radius_m: f64,
    pub largest_radius_m: f64,
    pub summary: sd::DistributionSummary,
    /// §2.3's SA_T ≈ 12π N1 r1³ / r0 (the r0 ≪ r1 limit).
    pub surface_area_limit_m2: f64,
    pub mean_over_smallest: f64,
    pub half_area_over_smallest: f64,
}

/// What the `strength` stage writes to `values.json`, written and read through this type.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct StrengthValues {
    pub ideal_s_y_n_per_m: f64,
    pub ideal_strength: Vec<RadiusStrength>,
    pub correction: strength::CorrectionComparison,
    pub s_yy_n_per_m: f64,
    pub bridge_prediction_pa: f64,
    pub grain_size_predictions: Vec<DiameterStrength>,
    pub target: strength::GrainSizeForStrength,
    pub target_mean_diameter_m: f64,
    pub boulder_pair: BoulderPair,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RadiusStrength {
    pub mean_radius_m: f64,
    pub strength_pa: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DiameterStrength {
    pub grain_diameter_m: f64,
    pub strength_pa: f64,
}

/// The two 1 m simulation boulders (Eq. net-cohesion).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct BoulderPair {
    pub radii_m: [f64; 2],
    pub effective_area_m2: f64,
    pub mean_grain_radius_m: f64,
    pub net_cohesive_force_n: f64,
}
