//! Table 1 (§4.4.2: Bond number, cohesive force, mean grain radius) and the §5–6 failure model
//! (ellipsoid gravity, Drucker–Prager spin limits, escape cut-offs): their config and stages.

use crate::output::values_output;
use anyhow::{Context, Result};
use rubble_analytic::ellipsoid::{sphere_omega_sq, Ellipsoid};
use rubble_analytic::failure::{self, FailureModel};
use rubble_analytic::table1;
use rubble_dag::{Outputs, StageInput};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What Table 1 reads: its printed columns and the corrected s_yy.
#[derive(Serialize, Deserialize)]
pub struct Table1Params {
    pub table1: Table1Config,
    pub s_yy_n_per_m: f64,
}

pub fn table1(_input: &StageInput, p: Table1Params) -> Result<Outputs> {
    let t = &p.table1;
    let rows = table1::table1_rows(
        &t.bond_numbers,
        t.boulder_radius_m,
        t.boulder_radius_m,
        t.boulder_weight_n,
        p.s_yy_n_per_m,
    )?;
    let agg = table1::aggregate_surface_weight(
        t.aggregate_boulders,
        t.boulder_radius_m,
        t.aggregate_grain_density_kg_m3,
        t.aggregate_packing_fraction,
    )?;
    let rows_with_estimate = table1::table1_rows(
        &t.bond_numbers,
        t.boulder_radius_m,
        t.boulder_radius_m,
        agg.boulder_weight_n,
        p.s_yy_n_per_m,
    )?;
    let mut csv = String::from("bond_number,cohesive_force_n,mean_grain_radius_mm\n");
    for r in &rows {
        csv.push_str(&format!(
            "{},{:.6e},{:.6e}\n",
            r.bond_number,
            r.cohesive_force_n,
            r.mean_grain_radius_m * 1e3
        ));
    }
    let mut out = values_output(&Table1Values {
        boulder_weight_n: t.boulder_weight_n,
        rows,
        aggregate_estimate: agg,
        rows_with_aggregate_weight: rows_with_estimate,
    });
    out.insert("table1.csv".into(), csv.into_bytes());
    Ok(out)
}

/// What the failure stage reads: the ellipsoids, strengths and escape criterion of §5–6.1.
#[derive(Serialize, Deserialize)]
pub struct FailureParams {
    pub failure: FailureConfig,
}

pub fn failure(
    _input: &StageInput,
    FailureParams { failure: c }: FailureParams,
) -> Result<Outputs> {
    let strength_of = |label: &str| -> Result<f64> {
        c.strengths
            .iter()
            .find(|s| s.label == label)
            .map(|s| s.pa)
            .with_context(|| format!("strength label `{label}` not in failure.strengths"))
    };
    let curves = |density: f64| -> Result<Vec<LabelledCurve>> {
        c.strengths
            .iter()
            .map(|s| {
                let curve = failure::spin_limit_curve(
                    density,
                    s.pa,
                    c.friction_angle_deg,
                    FailureModel::Conservative,
                    c.min_diameter_m,
                    c.max_diameter_m,
                    c.samples,
                )?;
                Ok(LabelledCurve {
                    label: s.label.clone(),
                    curve,
                })
            })
            .collect()
    };
    let k = failure::ESCAPE_RATIO;
    let rho_b = c.binary_bulk_density_kg_m3;
    // The escape ratio the paper's quoted cut-offs would imply (§6.1 prints 1 Pa → 100 m,
    // 25 Pa → 400 m, 100 Pa → 800 m, 3 kPa → 4 km), so the report can show the criterion gap.
    let implied = [
        (1.0, 100.0),
        (25.0, 400.0),
        (100.0, 800.0),
        (3000.0, 4000.0),
    ]
    .iter()
    .map(|&(s, d)| {
        let k = failure::implied_escape_ratio(s, rho_b, d)?;
        Ok(ImpliedEscape {
            strength_pa: s,
            paper_cutoff_m: d,
            implied_escape_ratio: k,
            // The two-body energy criterion's secondary/primary radius ratio for it.
            implied_size_ratio: failure::size_ratio_for_escape_ratio(k)?,
        })
    })
    .collect::<Result<Vec<_>>>()?;
    // The two-body energy criterion (a contact pair of spheres escapes when its orbital energy
    // ½ μ d² ω² − G M₁M₂/d ≥ 0): ω_esc²/ω_sph² = 2(1 + q³)/(1 + q)³ for a secondary q times the
    // primary's radius; above 1 a cut-off exists. The paper's four strengths at each q.
    let by_size_ratio = [0.01, 0.05, 0.1, 0.15, 0.2, 0.25, 0.5, 1.0]
        .iter()
        .map(|&q| {
            let k = failure::contact_pair_escape_ratio(q)?;
            let cut = |s: f64| -> Result<Option<f64>> {
                Ok(if k > 1.0 {
                    Some(failure::escape_cutoff_diameter_m(s, rho_b, k)?)
                } else {
                    None
                })
            };
            let mut cutoff_m = BTreeMap::new();
            for s in [1.0, 25.0, 100.0, 3000.0] {
                cutoff_m.insert(format!("{s}"), cut(s)?);
            }
            Ok(EscapeBySizeRatio {
                size_ratio: q,
                escape_ratio: k,
                cutoff_m,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let cutoffs = c
        .cutoff_strengths
        .iter()
        .map(|l| {
            let s = strength_of(l)?;
            Ok(Cutoff {
                label: l.clone(),
                strength_pa: s,
                cutoff_diameter_m: failure::escape_cutoff_diameter_m(s, rho_b, k)?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let [a, b, g] = c.test_ellipsoid_axes_m;
    let body = Ellipsoid::new(a, b, g)?;
    let coeffs = body.gravity_coefficients(c.bulk_density_kg_m3)?;
    let sphere = sphere_omega_sq(c.bulk_density_kg_m3)?;
    let shape_ratio = [0.0, 30.0, 45.0, 90.0]
        .iter()
        .map(|&phi| {
            Ok(ShapeFactor {
                friction_angle_deg: phi,
                elongate_over_oblate: failure::shape_ratio_elongate_over_oblate(phi)?,
                strength_factor_vs_90deg: failure::strength_reduction_factor(phi)?,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(values_output(&FailureValues {
        friction_angle_deg: c.friction_angle_deg,
        bulk_density_kg_m3: c.bulk_density_kg_m3,
        binary_bulk_density_kg_m3: rho_b,
        sphere_omega_sq: sphere,
        surface_disruption_period_h: 2.0 * std::f64::consts::PI / sphere.sqrt() / 3600.0,
        test_ellipsoid: TestEllipsoid {
            axes_m: [a, b, g],
            coefficients: coeffs,
        },
        shape_factors: shape_ratio,
        spin_limits: curves(c.bulk_density_kg_m3)?,
        binary_spin_limits: curves(rho_b)?,
        escape: Escape {
            escape_ratio: k,
            period_h: failure::escape_period_h(rho_b, k)?,
            cutoffs,
            implied,
            by_size_ratio,
        },
    }))
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Table1Config {
    pub bond_numbers: Vec<f64>,
    pub boulder_radius_m: f64,
    pub boulder_weight_n: f64,
    pub aggregate_boulders: usize,
    pub aggregate_grain_density_kg_m3: f64,
    pub aggregate_packing_fraction: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FailureConfig {
    pub bulk_density_kg_m3: f64,
    pub binary_bulk_density_kg_m3: f64,
    pub friction_angle_deg: f64,
    pub strengths: Vec<NamedStrength>,
    pub binary_strengths: Vec<String>,
    pub tumbler_strengths: Vec<String>,
    pub min_diameter_m: f64,
    pub max_diameter_m: f64,
    pub samples: usize,
    pub cutoff_strengths: Vec<String>,
    pub test_ellipsoid_axes_m: [f64; 3],
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NamedStrength {
    pub label: String,
    pub pa: f64,
}

/// What the `failure` stage writes to `values.json`, written and read through this type.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FailureValues {
    pub friction_angle_deg: f64,
    pub bulk_density_kg_m3: f64,
    pub binary_bulk_density_kg_m3: f64,
    pub sphere_omega_sq: f64,
    pub surface_disruption_period_h: f64,
    pub test_ellipsoid: TestEllipsoid,
    pub shape_factors: Vec<ShapeFactor>,
    pub spin_limits: Vec<LabelledCurve>,
    pub binary_spin_limits: Vec<LabelledCurve>,
    pub escape: Escape,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TestEllipsoid {
    pub axes_m: [f64; 3],
    pub coefficients: rubble_analytic::ellipsoid::GravityCoefficients,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ShapeFactor {
    pub friction_angle_deg: f64,
    pub elongate_over_oblate: f64,
    pub strength_factor_vs_90deg: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LabelledCurve {
    pub label: String,
    pub curve: failure::SpinLimitCurve,
}

/// The binaries' escape criterion and the cut-off diameters it gives.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Escape {
    /// ω_esc² / ω_sph² used (the small-fragment limit of the two-body criterion).
    pub escape_ratio: f64,
    pub period_h: f64,
    pub cutoffs: Vec<Cutoff>,
    /// What the paper's printed cut-offs imply.
    pub implied: Vec<ImpliedEscape>,
    pub by_size_ratio: Vec<EscapeBySizeRatio>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Cutoff {
    pub label: String,
    pub strength_pa: f64,
    pub cutoff_diameter_m: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ImpliedEscape {
    pub strength_pa: f64,
    pub paper_cutoff_m: f64,
    pub implied_escape_ratio: f64,
    /// The two-body criterion's secondary/primary radius ratio for it (None: no ratio gives it).
    pub implied_size_ratio: Option<f64>,
}

/// The paper's four strengths at one secondary/primary size ratio q.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct EscapeBySizeRatio {
    pub size_ratio: f64,
    pub escape_ratio: f64,
    /// Per strength [Pa] (as written by `f64`'s `Display`): the cut-off diameter, None where
    /// every fission escapes.
    pub cutoff_m: BTreeMap<String, Option<f64>>,
}

/// The report's escape-criterion paragraphs: the cut-offs used, and the cut-offs against the
/// secondary-to-primary size ratio of the two-body criterion beside the paper's.
pub(crate) fn escape_section(md: &mut String, f: &FailureValues) -> Result<()> {
    use crate::report::format::{json_num, sig};
    use std::fmt::Write;
    let e = &f.escape;
    if !e.cutoffs.is_empty() {
        writeln!(md, "\nEscape cut-off diameters (binary density):\n")?;
        for c in &e.cutoffs {
            writeln!(md, "- {}: {} m", c.label, sig(c.cutoff_diameter_m))?;
        }
    }
    if !e.by_size_ratio.is_empty() {
        writeln!(md, "\n**The escape criterion the cut-offs hinge on.** The paper does not state it. The two-body energy criterion: a body that fissions into a contact pair of spheres, the secondary q times the primary's radius, releases a pair whose orbit is unbound when ½ μ d² ω² ≥ G M₁M₂/d, i.e. ω_esc²/ω_sph² = 2(1 + q³)/(1 + q)³, from 2 for a small fragment to 0.5 for equal halves. A cut-off exists only where that exceeds 1 (q < 0.26): at larger q even a strengthless body's failure spin escapes. This report's cut-offs take the small-fragment limit (2). The paper's four cut-offs against q (binary bulk density):\n")?;
        writeln!(md, "| q = r₂/r₁ | ω_esc²/ω_sph² | 1 Pa (paper 100 m) | 25 Pa (paper 400 m) | 100 Pa (paper 800 m) | 3 kPa (paper 4 km) |\n|---|---|---|---|---|---|")?;
        for r in &e.by_size_ratio {
            let c = |k: &str| {
                r.cutoff_m
                    .get(k)
                    .copied()
                    .flatten()
                    .map_or("none (every fission escapes)".to_string(), |d| {
                        format!("{} m", sig(d))
                    })
            };
            writeln!(
                md,
                "| {} | {} | {} | {} | {} | {} |",
                json_num(r.size_ratio),
                sig(r.escape_ratio),
                c("1"),
                c("25"),
                c("100"),
                c("3000")
            )?;
        }
        if !e.implied.is_empty() {
            let words: Vec<String> = e
                .implied
                .iter()
                .map(|i| {
                    format!(
                        "{} Pa → {} m needs ω_esc²/ω_sph² = {}, q = {}",
                        sig(i.strength_pa),
                        sig(i.paper_cutoff_m),
                        sig(i.implied_escape_ratio),
                        i.implied_size_ratio
                            .map_or("none".to_string(), |q| format!("{q:.3}"))
                    )
                })
                .collect();
            writeln!(md, "\nWhich q gives the paper's numbers: {}. One q near 0.1 (a fragment of a thousandth of the mass) gives the paper's 25 Pa, 100 Pa and 3 kPa cut-offs within their rounding; its 1 Pa → 100 m needs a larger fragment, as the 80 m its own D ∝ √σ scaling gives from 400 m at 25 Pa is rounded up to 100 m.\n", words.join("; "))?;
        }
    }
    Ok(())
}

/// What the `table1` stage writes to `values.json`, written and read through this type.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Table1Values {
    pub boulder_weight_n: f64,
    /// Table 1 recomputed with the printed weight.
    pub rows: Vec<table1::Table1Row>,
    /// The boulder weight a 2000-boulder aggregate of the stated size gives.
    pub aggregate_estimate: table1::AggregateWeight,
    pub rows_with_aggregate_weight: Vec<table1::Table1Row>,
}
