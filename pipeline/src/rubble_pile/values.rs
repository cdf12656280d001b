//! What the §4.4.2 stages write to `values.json`, one type per stage, written and read through
//! the same type ([`crate::output::values_output`], [`crate::output::parse_values`]).

use crate::stats::Sample;
use rubble_experiments::rubble_pile::repose::PhaseReport;
use rubble_experiments::rubble_pile::{
    FailureMode, HeapAngle, ModeEvidence, ModeRules, Shape, SurfaceBoulder,
};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// `aggregate.s<seed>`: one formed aggregate.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct AggregateValues {
    pub settled: bool,
    pub reason: String,
    pub time_s: f64,
    pub steps: u64,
    pub dt_s: f64,
    pub energy_ratio: f64,
    pub coordination: f64,
    pub n_boulders: usize,
    pub mean_boulder_radius_m: f64,
    pub shape: Shape,
    pub surface_boulder: SurfaceBoulder,
    pub omega_sph_rad_s: f64,
}

/// `spinup.B<b>.s<seed>`: one spin-up to failure.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SpinupValues {
    pub bond_number: f64,
    pub cohesive_force_n: f64,
    pub reference_weight_n: f64,
    pub omega_sph_rad_s: f64,
    pub failed: bool,
    pub failure: Option<SpinFailure>,
    pub holds: usize,
    /// Holds before the failure check (all of them when the body did not fail).
    pub stable_holds: usize,
    /// Of those, the holds that met the E_r rest criterion.
    pub relaxed_holds: usize,
    pub max_relaxation_ratio: f64,
    pub end_reason: String,
    pub end_time_s: f64,
    pub settled_aggregate: bool,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SpinFailure {
    pub mode: FailureMode,
    pub criteria: Vec<FailureMode>,
    pub step: u32,
    pub t_s: f64,
    pub omega_over_omega_sph: f64,
    pub last_stable_omega_over_omega_sph: f64,
    pub axis_change_before: f64,
    pub axis_change_at_failure: f64,
}

/// `repose.s<seed>`: one column collapsed to its angle of repose.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ReposeValues {
    pub seed: u64,
    pub dt_s: f64,
    pub n_boulders: usize,
    pub n_floor: usize,
    pub column_radius_m: f64,
    pub column_height_m: f64,
    pub column: PhaseReport,
    pub collapse: PhaseReport,
    pub settled: bool,
    pub angle: HeapAngle,
}

/// `rubble_pile`: the aggregates, Table 1 from them, the spin-ups per B against the
/// Drucker–Prager limits, and the paper's claims tested.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RubblePileValues {
    pub aggregates: AggregatesSummary,
    pub table1: SimulatedTable1,
    pub spin: Vec<SpinByBond>,
    pub failure_mode_rules: ModeRules,
    /// None when the control (B = 0) was not run.
    pub claims: Option<Claims>,
    pub drucker_prager: DruckerPragerLimits,
}

/// The aggregates over seeds.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct AggregatesSummary {
    pub n: usize,
    pub n_boulders: Option<usize>,
    pub all_settled: bool,
    pub bulk_radius_m: Sample,
    pub bulk_diameter_m: Sample,
    pub packing_fraction: Sample,
    pub bulk_density_kg_m3: Sample,
    /// Best-fit ellipsoid semi-axes α ≥ β ≥ γ.
    pub axes_m: Vec<Sample>,
    pub principal_moments_kg_m2: Vec<Sample>,
    /// The Bond reference: the weight of the farthest surface boulder, and its distance.
    pub reference_weight_n: Sample,
    pub reference_distance_m: Sample,
    pub mean_boulder_radius_m: Sample,
    pub omega_sph_rad_s: Sample,
    pub formation_time_s: Sample,
    pub coordination: Sample,
}

/// Table 1 recomputed from the simulated body.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SimulatedTable1 {
    pub rows: Vec<SimulatedTable1Row>,
    pub s_yy_printed_n_per_m: f64,
    /// The bridges' measured s_yy (None when the bridges did not run).
    pub s_yy_ours_n_per_m: Option<f64>,
    pub printed_implies: PrintedBoulder,
    pub simulated_over_printed_weight: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SimulatedTable1Row {
    pub bond_number: f64,
    pub cohesive_force_n: Sample,
    pub mean_grain_radius_mm_printed_s_yy: Sample,
    pub mean_grain_radius_mm_our_s_yy: Option<Sample>,
    pub paper_cohesive_force_n: f64,
    pub paper_mean_grain_radius_mm: f64,
}

/// The boulder the printed Table 1 implies (its B = 1 row).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PrintedBoulder {
    pub boulder_weight_n: f64,
    pub boulder_radius_m: f64,
}

/// One Bond number's spin-ups over the seeds.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SpinByBond {
    pub bond_number: f64,
    pub cohesive_force_n: Sample,
    pub failed: usize,
    pub runs: usize,
    pub failure_omega_over_omega_sph: Sample,
    pub last_stable_omega_over_omega_sph: Sample,
    pub axis_change_before: Sample,
    pub axis_change_at_failure: Sample,
    /// How the failure check fired (the stated criteria).
    pub criteria_modes: CriteriaCounts,
    /// How the body failed, read off its bond network.
    pub modes: PhysicalCounts,
    pub failure_evidence: Vec<SeedEvidence>,
    pub broken_bonds: Sample,
    pub broken_tension_share: Sample,
    pub broken_surface_share: Sample,
    pub broken_equatorial_share: Sample,
    pub broken_median_depth_over_diameter: Sample,
    pub weakest_plane_intact: Sample,
    pub weakest_plane_least: Sample,
    pub shed_mass_fraction: Sample,
    pub second_piece_fraction: Sample,
    pub tensile_volume_fraction: Sample,
    /// Summed over the seeds.
    pub relaxed_holds: f64,
    pub stable_holds: f64,
    /// KE_rel / E_rot at the holds' ends before failure, over all seeds.
    pub max_relaxation_ratio: f64,
    pub min_relaxation_ratio: Option<f64>,
    pub median_relaxation_ratio: Option<f64>,
    pub dp_conservative_omega_over_omega_sph: f64,
    pub dp_elongate_phi_mu_omega_over_omega_sph: f64,
    /// Holsapple's full limit; None where the body could not stand at rest.
    pub dp_full_phi_mu_omega_over_omega_sph: Option<f64>,
    pub dp_full_phi_repose_omega_over_omega_sph: Option<f64>,
    /// The median failure spin's distance from the full limit, in kicks (negative: below).
    pub gap_to_full_dp_kicks: Option<f64>,
    pub gap_to_full_dp_repose_kicks: Option<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct CriteriaCounts {
    pub reshaping: usize,
    pub mass_shedding: usize,
    pub tensile_fission: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PhysicalCounts {
    pub surface_shedding: usize,
    pub internal_deformation: usize,
    pub tensile_fracture: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct SeedEvidence {
    pub seed: u64,
    pub evidence: ModeEvidence,
}

/// The paper's claims about the spin-ups, tested.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct Claims {
    /// Per B > 0 (as written by `f64`'s `Display`): whether its failure spins differ from the
    /// control's by more than a kick (None when one side has no failure).
    pub differs_from_control: BTreeMap<String, Option<bool>>,
    pub only_b_ge_10_differs: bool,
    pub b_ge_10_all_tensile: bool,
    pub b_lt_10_none_tensile: bool,
    pub b_ge_10_increasing: bool,
}

/// The Drucker–Prager limits of the mean simulated body.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct DruckerPragerLimits {
    pub sigma_y_pa_per_bond_number: f64,
    pub effective_area_m2: f64,
    pub body_axes_m: [f64; 3],
    pub bulk_density_kg_m3: f64,
    pub omega_alpha_over_omega_sph: f64,
    pub phi_mu_deg: f64,
    /// (B, ω/ω_sph) curves.
    pub conservative: Vec<(f64, f64)>,
    pub elongate_phi_mu: Vec<(f64, f64)>,
    pub full_phi_mu: Vec<(f64, f64)>,
    pub full_cohesionless_phi_mu_omega_over_omega_sph: Option<f64>,
    /// The bulk friction angle, each column's mean flank angle over the columns.
    pub phi_repose_deg: Sample,
    pub repose_columns: Vec<ReposeColumn>,
    pub full_phi_repose: Vec<(f64, f64)>,
    pub full_cohesionless_phi_repose_omega_over_omega_sph: Option<f64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ReposeColumn {
    pub seed: u64,
    pub settled: bool,
    pub angle: HeapAngle,
    pub n_boulders: usize,
    pub column_height_m: f64,
    pub column_radius_m: f64,
}
