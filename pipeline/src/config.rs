//! The configuration: `configs/rubble.toml` (the paper's physical inputs, one section per stage
//! family) and `configs/profiles/<name>.toml` (simulation fidelity). Both are parsed into typed
//! structs that reject unknown keys; values are then range-checked. Every error names the file,
//! the line and column where known, the key, and what is allowed.

use anyhow::Result;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::{Path, PathBuf};

/// The paper's inputs. Each field's justification lives beside it in `configs/rubble.toml`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperConfig {
    pub size_distribution: SizeDistributionConfig,
    pub strength: StrengthConfig,
    pub table1: Table1Config,
    pub failure: FailureConfig,
    pub population: PopulationConfig,
    pub figures: FiguresConfig,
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

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PopulationConfig {
    pub manifest: String,
    pub dataset: String,
    pub min_quality: String,
    pub tumbler_rule: String,
    pub tumbler_max_diameter_km: f64,
    pub tc3_designation: String,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FiguresConfig {
    pub width_px: u32,
    pub height_px: u32,
    pub damping_times_gyr: Vec<f64>,
}

/// Simulation fidelity (`configs/profiles/<name>.toml`).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileConfig {
    pub profile: ProfileInfo,
    pub bridges: BridgesConfig,
    pub rubble_pile: RubblePileConfig,
    pub pond: PondConfig,
    pub accuracy: AccuracyConfig,
}

/// `[accuracy]` (issue 29): what accuracy costs in time. One knob at a time on one cheap bridge
/// (the gravity check's system, whose seeds give the spread) and on one small aggregate, each run
/// against the finest value of its axis; and the analytic side's tolerances.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccuracyConfig {
    pub enabled: bool,
    pub bridge: AccuracyBridge,
    pub pile: AccuracyPile,
    pub analytic: AccuracyAnalytic,
    pub timing: AccuracyTiming,
}

/// How the `accuracy` stage measures each run's cost in its own process (issue 29: every knob's
/// cost a ratio from the same run): each run's simulation is rebuilt from its own end state and
/// stepped `min_steps` (rounded up to whole gravity refresh periods), the runs in turn, forwards
/// then backwards, `repeats` times; the median time per step × the run's total step count is its
/// cost.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccuracyTiming {
    pub min_steps: u64,
    pub repeats: usize,
}

/// The bridge axes. Each lists the values besides the profile's own (the base run, which is on
/// every axis); the reference of an axis is its finest value (see `stages::accuracy`).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccuracyBridge {
    /// The seed of `[bridges.gravity_check].system` the knobs vary.
    pub seed: u64,
    pub steps_per_contact: Vec<f64>,
    pub gravity: Vec<rubble_experiments::bridge::GravitySettings>,
    pub skin_over_radius: Vec<f64>,
    pub kn_factors: Vec<f64>,
    pub grains_per_layer: Vec<usize>,
    pub energy_ratio: Vec<f64>,
    /// Runs that change several knobs at once (another profile's settings), drawn as points.
    #[serde(default)]
    pub combined: Vec<BridgeKnobs>,
}

/// What one accuracy run of the bridge changes from the profile (unset: the profile's value).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeKnobs {
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub label: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub steps_per_contact: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<rubble_experiments::bridge::GravitySettings>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skin_over_radius: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kn_factor: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grains_per_layer: Option<usize>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub energy_ratio: Option<f64>,
}

/// The aggregate axes: a `n_boulders` aggregate of `[rubble_pile]` spun up at `bond_number`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccuracyPile {
    pub seed: u64,
    /// More aggregates with the base settings: their spread is the noise level.
    pub spread_seeds: Vec<u64>,
    pub bond_number: f64,
    pub n_boulders: usize,
    pub steps_per_contact: Vec<f64>,
    pub gravity: Vec<rubble_experiments::rubble_pile::PileGravity>,
    pub kn_factors: Vec<f64>,
    pub energy_ratio: Vec<f64>,
    /// Other aggregate sizes (the paper's 2000 against the small one).
    pub n_boulders_axis: Vec<usize>,
    /// `[rubble_pile.spin] hold_s` multiplied by each factor: whether the holds are long enough
    /// that the failure spin is not set by the spin-up's rate (issue 28: the body must relax
    /// between kicks).
    #[serde(default)]
    pub hold_factors: Vec<f64>,
}

/// The analytic side: Carlson's R_D at several stopping tolerances, and the log-Simpson quadrature
/// of the size distribution's mean radius at several interval counts, each against its finest.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccuracyAnalytic {
    pub rd_tolerances: Vec<f64>,
    pub simpson_intervals: Vec<usize>,
    /// The ellipsoid whose gravity coefficients the R_D sweep evaluates \[m\].
    pub ellipsoid_axes_m: [f64; 3],
    /// Calls per timing (each timing is the median of 5 repeats in one process).
    pub timing_calls: usize,
}

/// The regolith pond of §4.4.1 (issue 28): one pond per (container radius, seed), each pulled
/// once, and the first pulled again with the e-folding time × `rate_check_factor`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PondConfig {
    pub enabled: bool,
    pub seeds: Vec<u64>,
    /// Container radii \[m\]: the first is the base, the others show the result does not depend
    /// on the choice.
    pub container_radii_m: Vec<f64>,
    /// Seeds of the containers after the first (unset: `seeds`). One seed there is set against
    /// the first container's seed spread.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub check_seeds: Option<Vec<u64>>,
    /// The first pond's second pull has τ × this (1: none).
    pub rate_check_factor: f64,
    pub spec: rubble_experiments::pond::PondSpec,
    pub contact: rubble_experiments::bridge::ContactParams,
    pub prepare: rubble_experiments::pond::PrepareOptions,
    pub pull: rubble_experiments::pond::PullOptions,
}

/// The rubble pile of §4.4.2 (issue 28): aggregates formed per seed and spun up per Bond number.
/// The embedded structs are `rubble-experiments`' own (unknown keys rejected there too).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RubblePileConfig {
    pub enabled: bool,
    /// One aggregate per seed; every Bond number spins each of them.
    pub seeds: Vec<u64>,
    /// B = F_c / W (0: the cohesionless control).
    pub bond_numbers: Vec<f64>,
    pub aggregate: rubble_experiments::rubble_pile::AggregateSpec,
    pub contact: rubble_experiments::rubble_pile::PileContact,
    pub gravity: rubble_experiments::rubble_pile::PileGravity,
    pub form: rubble_experiments::rubble_pile::FormOptions,
    pub spin: rubble_experiments::rubble_pile::SpinOptions,
}

/// The granular-bridge experiments of §4 (issue 4): which runs, at which fidelity, with which
/// contact parameters and protocols. The embedded structs are `rubble-experiments`' own (unknown
/// keys are rejected there too).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgesConfig {
    /// Whether this profile runs the bridge simulations at all (see the profile file for why).
    pub enabled: bool,
    /// `paper` (the paper's grain counts) or `quick` (`quick_grains_per_layer` per layer).
    pub fidelity: String,
    pub quick_grains_per_layer: usize,
    /// Independent packings per system (the paper profile: at least 3).
    pub seeds: Vec<u64>,
    pub layer_series: Vec<String>,
    pub control: String,
    pub cohesion_scaling: CohesionScaling,
    pub grain_sweep: Vec<String>,
    /// The referee's question: the yield stress with k_n scaled and with other μ.
    pub sensitivity: Sensitivity,
    /// Reference runs with exact gravity beside the profile's (cheaper) gravity mode.
    pub gravity_check: GravityCheck,
    /// The paper's unstated preparation: the same system and seeds pulled cohesive from the
    /// non-cohesive control's settled packing, beside those settled cohesive.
    pub preparation_check: PreparationCheck,
    /// Issue 31's protocol matrix: the paper's unstated set-up choices, one per row.
    pub protocol: ProtocolStudy,
    pub contact: rubble_experiments::bridge::ContactParams,
    pub gravity: rubble_experiments::bridge::GravitySettings,
    /// A cheaper gravity mode for systems of at least `min_grains` grains (absent: `gravity` for all).
    #[serde(default)]
    pub gravity_large: Option<LargeGravity>,
    pub settle: rubble_experiments::bridge::SettleOptions,
    pub pull: rubble_experiments::bridge::PullProtocol,
    pub analysis: rubble_experiments::bridge::AnalysisOptions,
}

/// One system over seeds, pulled under each reading of a set-up choice the paper leaves open,
/// beside the base (the profile's own choices). Its pulls are not inputs of `bridges`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProtocolStudy {
    pub enabled: bool,
    pub system: String,
    pub seeds: Vec<u64>,
    /// Each a name of `Variant::PROTOCOL_READINGS`.
    pub readings: Vec<String>,
    /// `slow_ramp`: the +10 % interval (and the pull's time guard) × this.
    pub ramp_interval_factor: f64,
    /// `cohesion_ramp`: C_s grows from 0 to 1 over this long while settling \[s\].
    pub cohesion_ramp_s: f64,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CohesionScaling {
    pub system: String,
    pub cs: Vec<f64>,
}

/// Re-runs of one system with one contact parameter changed (everything else as the profile).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sensitivity {
    pub system: String,
    /// Multipliers of k_n (k_t is scaled with it, keeping Silbert's k_t = 2/7 k_n).
    pub kn_factors: Vec<f64>,
    /// Friction coefficients replacing μ.
    pub mu: Vec<f64>,
}

/// The same system and seeds run with `reference` gravity and with the profile's `[bridges.gravity]`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GravityCheck {
    pub system: String,
    pub seeds: Vec<u64>,
    pub reference: rubble_experiments::bridge::GravitySettings,
}

/// `[bridges.gravity_large]`: the gravity of systems with at least `min_grains` grains; the
/// gravity check also runs its system's seeds with it (`.glarge`) against the reference.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LargeGravity {
    pub min_grains: usize,
    pub mode: rubble_dem::GravityMode,
    pub refresh_every: u32,
    #[serde(default)]
    pub boulders_every_step: bool,
}

impl LargeGravity {
    pub fn settings(&self) -> rubble_experiments::bridge::GravitySettings {
        rubble_experiments::bridge::GravitySettings {
            mode: self.mode,
            refresh_every: self.refresh_every,
            boulders_every_step: self.boulders_every_step,
            no_grain_grain: false,
        }
    }
}

/// Runs of `system` settled without cohesion and pulled with C_s = 1 (`.drysettle`), compared
/// with the same seeds settled cohesive.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PreparationCheck {
    pub system: String,
    pub seeds: Vec<u64>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProfileInfo {
    pub description: String,
}

/// The loaded configuration with where it came from.
#[derive(Clone, Debug)]
pub struct Config {
    pub profile_name: String,
    pub paper_path: PathBuf,
    pub profile_path: PathBuf,
    pub paper: PaperConfig,
    pub profile: ProfileConfig,
    /// The repository root: relative data search paths start here.
    pub root: PathBuf,
}

/// A configuration error, formatted `file:line:col: key: message`.
#[derive(Debug, Clone, PartialEq)]
pub struct ConfigError {
    pub file: PathBuf,
    pub line_col: Option<(usize, usize)>,
    pub key: String,
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((l, c)) = self.line_col {
            write!(f, ":{l}:{c}")?;
        }
        if self.key.is_empty() {
            write!(f, ": {}", self.message)
        } else {
            write!(f, ": `{}`: {}", self.key, self.message)
        }
    }
}

impl std::error::Error for ConfigError {}

/// Several errors at once, so a user fixes them in one go.
#[derive(Debug)]
pub struct ConfigErrors(pub Vec<ConfigError>);

impl fmt::Display for ConfigErrors {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "invalid configuration ({} problem(s)):", self.0.len())?;
        for e in &self.0 {
            writeln!(f, "  {e}")?;
        }
        write!(
            f,
            "nothing was run; the cache and output folders are untouched"
        )
    }
}

impl std::error::Error for ConfigErrors {}

fn parse_typed<T: serde::de::DeserializeOwned>(path: &Path) -> Result<(T, String), ConfigErrors> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        ConfigErrors(vec![ConfigError {
            file: path.into(),
            line_col: None,
            key: String::new(),
            message: format!("cannot read: {e}"),
        }])
    })?;
    match toml::from_str::<T>(&text) {
        Ok(v) => Ok((v, text)),
        Err(e) => {
            let line_col = e.span().map(|s| offset_to_line_col(&text, s.start));
            Err(ConfigErrors(vec![ConfigError {
                file: path.into(),
                line_col,
                key: String::new(),
                message: e.message().to_string(),
            }]))
        }
    }
}

fn offset_to_line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// Best-effort line/column of a dotted key (`section.key`) in TOML text: the `key =` line after the
/// `[section]` header.
pub fn locate_key(text: &str, dotted: &str) -> Option<(usize, usize)> {
    let (section, key) = match dotted.rsplit_once('.') {
        Some((s, k)) => (s, k),
        None => ("", dotted),
    };
    let key = key.split('[').next().unwrap_or(key);
    let mut in_section = section.is_empty();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        if t.starts_with('[') {
            let name = t
                .trim_start_matches('[')
                .split(']')
                .next()
                .unwrap_or("")
                .trim();
            in_section = name == section;
            continue;
        }
        if in_section {
            let lhs = t.split('=').next().unwrap_or("").trim();
            if t.contains('=') && lhs == key {
                return Some((i + 1, line.len() - t.len() + 1));
            }
        }
    }
    None
}

/// Collects range violations with their locations.
struct Checker<'a> {
    file: &'a Path,
    text: &'a str,
    errors: Vec<ConfigError>,
}

impl Checker<'_> {
    fn fail(&mut self, key: &str, message: String) {
        self.errors.push(ConfigError {
            file: self.file.into(),
            line_col: locate_key(self.text, key),
            key: key.into(),
            message,
        });
    }
    fn positive(&mut self, key: &str, v: f64) {
        if !(v > 0.0 && v.is_finite()) {
            self.fail(key, format!("is {v}; must be a finite number > 0"));
        }
    }
    fn non_negative(&mut self, key: &str, v: f64) {
        if !(v >= 0.0 && v.is_finite()) {
            self.fail(key, format!("is {v}; must be a finite number ≥ 0"));
        }
    }
    fn within(&mut self, key: &str, v: f64, lo: f64, hi: f64, what: &str) {
        if !(v >= lo && v <= hi) {
            self.fail(key, format!("is {v}; must be in [{lo}, {hi}] ({what})"));
        }
    }
    fn fraction(&mut self, key: &str, v: f64) {
        if !(v > 0.0 && v <= 1.0) {
            self.fail(key, format!("is {v}; must be in (0, 1]"));
        }
    }
    /// A refresh interval of at least one step and, for a tree, a usable θ and leaf size.
    fn gravity(&mut self, key: &str, g: rubble_experiments::bridge::GravitySettings) {
        if g.refresh_every == 0 {
            self.fail(
                &format!("{key}.refresh_every"),
                "is 0; must be an integer ≥ 1 (steps)".into(),
            );
        }
        if let rubble_dem::GravityMode::Tree { theta, leaf_size } = g.mode {
            if !(theta > 0.0 && theta <= 1.5) {
                self.fail(
                    &format!("{key}.mode.tree.theta"),
                    format!("is {theta}; must be in (0, 1.5] (Barnes–Hut opening angle)"),
                );
            }
            if !(1..=4096).contains(&leaf_size) {
                self.fail(
                    &format!("{key}.mode.tree.leaf_size"),
                    format!("is {leaf_size}; must be an integer in 1..=4096"),
                );
            }
        }
    }
    /// `lo < v ≤ hi` (an open lower end: the quantity must exist), with what the range means.
    fn above_at_most(&mut self, key: &str, v: f64, lo: f64, hi: f64, what: &str) {
        if !(v > lo && v <= hi) {
            self.fail(key, format!("is {v}; must be in ({lo}, {hi}] ({what})"));
        }
    }
    /// A physical density \[kg/m³\]: above 0 and at most 3e4 (osmium, the densest element at
    /// rest, is 22 590 kg/m³; rock and regolith grains are 1 000–8 000).
    fn density(&mut self, key: &str, v: f64) {
        self.above_at_most(key, v, 0.0, 3.0e4, "kg/m³; the densest element is 22 590");
    }
    /// The contact parameters of a profile: each must be physical and keep the integrator stable.
    fn contact(&mut self, key: &str, p: &rubble_experiments::bridge::ContactParams) {
        let k = |f: &str| format!("{key}.{f}");
        self.positive(&k("kn_n_m"), p.kn_n_m);
        self.non_negative(&k("gamma_n_per_s"), p.gamma_n_per_s);
        self.non_negative(&k("kt_n_m"), p.kt_n_m);
        self.non_negative(&k("gamma_t_per_s"), p.gamma_t_per_s);
        self.within(
            &k("mu"),
            p.mu,
            0.0,
            10.0,
            "Coulomb friction coefficient; rock on rock is 0.1–1",
        );
        self.within(
            &k("hamaker_n_m"),
            p.hamaker_n_m,
            0.0,
            10.0,
            "N/m; the paper's lunar value is 0.036",
        );
        // The engine refuses a step above t_c / MIN_STEPS_PER_CONTACT (10): say so up front.
        self.within(
            &k("steps_per_contact"),
            p.steps_per_contact,
            rubble_dem::sim::MIN_STEPS_PER_CONTACT,
            1.0e5,
            "the engine refuses fewer than 10 steps per contact time",
        );
        self.above_at_most(
            &k("skin_over_radius"),
            p.skin_over_radius,
            0.0,
            10.0,
            "Verlet skin in grain radii; 0 would rebuild the list every step",
        );
    }
    fn settle(&mut self, key: &str, s: &rubble_experiments::bridge::SettleOptions) {
        let k = |f: &str| format!("{key}.{f}");
        if !(s.energy_ratio_threshold > 0.0 && s.energy_ratio_threshold < 1.0) {
            self.fail(
                &k("energy_ratio_threshold"),
                format!(
                    "is {}; must be in (0, 1) (E_r = KE / peak KE; the paper's is 1e-6)",
                    s.energy_ratio_threshold
                ),
            );
        }
        self.positive(&k("max_time_s"), s.max_time_s);
        self.positive(&k("check_every_s"), s.check_every_s);
        self.at_most(
            &k("check_every_s"),
            s.check_every_s,
            &k("max_time_s"),
            s.max_time_s,
        );
        self.non_negative(&k("verify_s"), s.verify_s);
        self.non_negative(&k("release_s"), s.release_s);
        self.non_negative(&k("damping_per_s"), s.damping_per_s);
        if !(s.local_damping >= 0.0 && s.local_damping < 1.0) {
            self.fail(
                &k("local_damping"),
                format!(
                    "is {}; must be in [0, 1) (Cundall's local damping fraction)",
                    s.local_damping
                ),
            );
        }
        for t in &s.snapshot_times_s {
            self.non_negative(&k("snapshot_times_s"), *t);
        }
    }
    fn pull(&mut self, key: &str, p: &rubble_experiments::bridge::PullProtocol) {
        let k = |f: &str| format!("{key}.{f}");
        self.non_negative(&k("hold_s"), p.hold_s);
        self.above_at_most(
            &k("factor"),
            p.factor,
            1.0,
            10.0,
            "growth of the pull per interval; the paper's is 1.1",
        );
        self.positive(&k("interval_s"), p.interval_s);
        self.positive(&k("record_every_s"), p.record_every_s);
        self.positive(&k("stop_separation_diameters"), p.stop_separation_diameters);
        self.positive(&k("max_time_s"), p.max_time_s);
        for t in &p.snapshot_times_s {
            self.non_negative(&k("snapshot_times_s"), *t);
        }
        self.positive(&k("onset_noise_multiple"), p.onset_noise_multiple);
        self.non_negative(&k("onset_floor_m"), p.onset_floor_m);
    }
    fn analysis(&mut self, key: &str, a: &rubble_experiments::bridge::AnalysisOptions) {
        if !(a.linear_rel_tol > 0.0 && a.linear_rel_tol < 1.0) {
            self.fail(
                &format!("{key}.linear_rel_tol"),
                format!("is {}; must be in (0, 1)", a.linear_rel_tol),
            );
        }
        if a.linear_min_points < 2 {
            self.fail(
                &format!("{key}.linear_min_points"),
                format!(
                    "is {}; must be ≥ 2 (a line needs two points)",
                    a.linear_min_points
                ),
            );
        }
    }
    fn all_positive(&mut self, key: &str, vs: &[f64]) {
        if vs.is_empty() {
            self.fail(key, "must list at least one value".into());
        }
        for (i, v) in vs.iter().enumerate() {
            if !(*v > 0.0 && v.is_finite()) {
                self.fail(
                    key,
                    format!("entry {i} is {v}; every entry must be a finite number > 0"),
                );
            }
        }
    }
    fn at_most(&mut self, key: &str, v: f64, other_key: &str, other: f64) {
        if v > other {
            self.fail(key, format!("is {v}; must be ≤ `{other_key}` = {other}"));
        }
    }
    fn less(&mut self, key: &str, v: f64, other_key: &str, other: f64) {
        if v >= other {
            self.fail(key, format!("is {v}; must be < `{other_key}` = {other}"));
        }
    }
    fn samples(&mut self, key: &str, n: usize) {
        if !(2..=100_000).contains(&n) {
            self.fail(key, format!("is {n}; must be in [2, 100000]"));
        }
    }
}

impl PaperConfig {
    fn check(&self, c: &mut Checker) {
        let s = &self.size_distribution;
        c.positive("size_distribution.largest_radius_m", s.largest_radius_m);
        c.all_positive("size_distribution.smallest_radii_m", &s.smallest_radii_m);
        // The rule: r0 ≥ r1 is out of range in a config (the analytic functions themselves
        // stay finite at r0 = r1, which their tests check).
        for r0 in &s.smallest_radii_m {
            c.less(
                "size_distribution.smallest_radii_m",
                *r0,
                "size_distribution.largest_radius_m",
                s.largest_radius_m,
            );
        }
        c.positive("size_distribution.n_largest", s.n_largest);
        let a = &s.area_ratio_example;
        c.positive(
            "size_distribution.area_ratio_example.smallest_radius_m",
            a.smallest_radius_m,
        );
        c.at_most(
            "size_distribution.area_ratio_example.smallest_radius_m",
            a.smallest_radius_m,
            "largest_radius_m",
            a.largest_radius_m,
        );
        c.within(
            "size_distribution.area_ratio_example.split_radius_m",
            a.split_radius_m,
            a.smallest_radius_m,
            a.largest_radius_m,
            "between the smallest and largest radius",
        );
        c.positive(
            "size_distribution.coating.boulder_size_m",
            s.coating.boulder_size_m,
        );
        c.all_positive(
            "size_distribution.coating.grain_sizes_m",
            &s.coating.grain_sizes_m,
        );
        let l = &s.largest_grain;
        c.positive(
            "size_distribution.largest_grain.asteroid_radius_m",
            l.asteroid_radius_m,
        );
        c.positive(
            "size_distribution.largest_grain.smallest_radius_m",
            l.smallest_radius_m,
        );
        c.less(
            "size_distribution.largest_grain.smallest_radius_m",
            l.smallest_radius_m,
            "asteroid_radius_m",
            l.asteroid_radius_m,
        );
        c.positive("size_distribution.largest_grain.n_largest", l.n_largest);
        c.fraction(
            "size_distribution.largest_grain.packing_fraction",
            l.packing_fraction,
        );
        let w = &s.weight_fraction;
        c.all_positive("size_distribution.weight_fraction.exponents", &w.exponents);
        c.positive(
            "size_distribution.weight_fraction.min_diameter_m",
            w.min_diameter_m,
        );
        c.less(
            "size_distribution.weight_fraction.min_diameter_m",
            w.min_diameter_m,
            "max_diameter_m",
            w.max_diameter_m,
        );
        c.samples("size_distribution.weight_fraction.samples", w.samples);

        let st = &self.strength;
        c.positive("strength.hamaker_n_per_m", st.hamaker_n_per_m);
        c.positive("strength.coordination_number", st.coordination_number);
        c.fraction("strength.packing_fraction", st.packing_fraction);
        c.all_positive("strength.ideal_mean_radii_m", &st.ideal_mean_radii_m);
        c.positive("strength.s_yy_n_per_m", st.s_yy_n_per_m);
        c.fraction("strength.tension_fraction", st.tension_fraction);
        c.within(
            "strength.projection_half_angle_deg",
            st.projection_half_angle_deg,
            0.0,
            90.0,
            "degrees",
        );
        c.positive("strength.force_ratio", st.force_ratio);
        c.all_positive("strength.grain_diameters_m", &st.grain_diameters_m);
        c.positive("strength.target_strength_pa", st.target_strength_pa);
        c.positive(
            "strength.distribution_largest_radius_m",
            st.distribution_largest_radius_m,
        );
        c.all_positive("strength.boulder_pair_radii_m", &st.boulder_pair_radii_m);
        c.positive(
            "strength.boulder_pair_mean_grain_radius_m",
            st.boulder_pair_mean_grain_radius_m,
        );

        let t = &self.table1;
        c.all_positive("table1.bond_numbers", &t.bond_numbers);
        c.positive("table1.boulder_radius_m", t.boulder_radius_m);
        c.positive("table1.boulder_weight_n", t.boulder_weight_n);
        if t.aggregate_boulders == 0 {
            c.fail("table1.aggregate_boulders", "is 0; must be ≥ 1".into());
        }
        c.density(
            "table1.aggregate_grain_density_kg_m3",
            t.aggregate_grain_density_kg_m3,
        );
        c.fraction(
            "table1.aggregate_packing_fraction",
            t.aggregate_packing_fraction,
        );

        let f = &self.failure;
        c.density("failure.bulk_density_kg_m3", f.bulk_density_kg_m3);
        c.density(
            "failure.binary_bulk_density_kg_m3",
            f.binary_bulk_density_kg_m3,
        );
        c.within(
            "failure.friction_angle_deg",
            f.friction_angle_deg,
            0.0,
            90.0,
            "degrees",
        );
        if f.strengths.is_empty() {
            c.fail(
                "failure.strengths",
                "must list at least one strength".into(),
            );
        }
        for s in &f.strengths {
            c.non_negative("failure.strengths", s.pa);
        }
        let labels: Vec<&str> = f.strengths.iter().map(|s| s.label.as_str()).collect();
        for (key, list) in [
            ("failure.binary_strengths", &f.binary_strengths),
            ("failure.tumbler_strengths", &f.tumbler_strengths),
            ("failure.cutoff_strengths", &f.cutoff_strengths),
        ] {
            for l in list {
                if !labels.contains(&l.as_str()) {
                    c.fail(
                        key,
                        format!(
                            "names `{l}`, which is not a label in `failure.strengths` (labels: {})",
                            labels.join(", ")
                        ),
                    );
                }
            }
        }
        c.positive("failure.min_diameter_m", f.min_diameter_m);
        c.less(
            "failure.min_diameter_m",
            f.min_diameter_m,
            "failure.max_diameter_m",
            f.max_diameter_m,
        );
        c.samples("failure.samples", f.samples);
        c.all_positive("failure.test_ellipsoid_axes_m", &f.test_ellipsoid_axes_m);
        let [a, b, g] = f.test_ellipsoid_axes_m;
        if !(a >= b && b >= g) {
            c.fail(
                "failure.test_ellipsoid_axes_m",
                format!("is [{a}, {b}, {g}]; must be ordered α ≥ β ≥ γ"),
            );
        }

        let p = &self.population;
        if rubble_population::Quality::parse(&p.min_quality).is_none() {
            c.fail("population.min_quality", format!("is `{}`; must be an LCDB U code such as \"1\", \"2-\", \"2\", \"2+\", \"3-\", \"3\"", p.min_quality));
        }
        if rubble_population::TumblerRule::parse(&p.tumbler_rule).is_none() {
            let allowed: Vec<String> = rubble_population::TumblerRule::ALL
                .iter()
                .map(|r| format!("{} ({})", r.name(), r.codes()))
                .collect();
            c.fail(
                "population.tumbler_rule",
                format!("is `{}`; allowed: {}", p.tumbler_rule, allowed.join(", ")),
            );
        }
        c.positive(
            "population.tumbler_max_diameter_km",
            p.tumbler_max_diameter_km,
        );

        let g = &self.figures;
        if !(200..=8000).contains(&g.width_px) {
            c.fail(
                "figures.width_px",
                format!("is {}; must be in [200, 8000]", g.width_px),
            );
        }
        if !(200..=8000).contains(&g.height_px) {
            c.fail(
                "figures.height_px",
                format!("is {}; must be in [200, 8000]", g.height_px),
            );
        }
        c.all_positive("figures.damping_times_gyr", &g.damping_times_gyr);
    }
}

impl RubblePileConfig {
    fn check(&self, c: &mut Checker) {
        if self.seeds.is_empty() {
            c.fail(
                "rubble_pile.seeds",
                "is empty; list at least one seed".into(),
            );
        }
        if self.bond_numbers.is_empty() {
            c.fail(
                "rubble_pile.bond_numbers",
                "is empty; list at least one Bond number".into(),
            );
        }
        for b in &self.bond_numbers {
            c.non_negative("rubble_pile.bond_numbers", *b);
        }
        // The experiments' own range checks, each reported at its key.
        let checks: [(&str, rubble_experiments::Result<()>); 4] = [
            ("rubble_pile.aggregate", self.aggregate.validate()),
            ("rubble_pile.contact", self.contact.validate()),
            ("rubble_pile.form", self.form.validate()),
            ("rubble_pile.spin", self.spin.validate()),
        ];
        for (section, r) in checks {
            if let Err(e) = r {
                let key = match &e {
                    rubble_experiments::ExperimentError::InvalidParameter { name, .. } => {
                        format!("{section}.{name}")
                    }
                    _ => section.to_string(),
                };
                c.fail(&key, e.to_string());
            }
        }
        c.density(
            "rubble_pile.aggregate.density_kg_m3",
            self.aggregate.density_kg_m3,
        );
        if self.gravity.refresh_every == 0 {
            c.fail(
                "rubble_pile.gravity.refresh_every",
                "is 0; must be an integer ≥ 1 (steps)".into(),
            );
        }
    }
}

impl PondConfig {
    fn check(&self, c: &mut Checker) {
        if self.seeds.is_empty() {
            c.fail("pond.seeds", "is empty; list at least one seed".into());
        }
        if let Some(cs) = &self.check_seeds {
            if cs.is_empty() {
                c.fail(
                    "pond.check_seeds",
                    "is empty; list at least one seed, or leave it out to use `seeds`".into(),
                );
            }
            if self.container_radii_m.len() < 2 {
                c.fail(
                    "pond.check_seeds",
                    "is set but there is no second container: it names the seeds of the \
                     containers after the first in `container_radii_m`"
                        .into(),
                );
            }
        }
        if self.container_radii_m.is_empty() {
            c.fail(
                "pond.container_radii_m",
                "is empty; list at least one radius".into(),
            );
        }
        if !(self.rate_check_factor >= 1.0 && self.rate_check_factor <= 100.0) {
            c.fail(
                "pond.rate_check_factor",
                format!("is {}; must be in [1, 100]", self.rate_check_factor),
            );
        }
        let mut checks: Vec<(&str, rubble_experiments::Result<()>)> = vec![
            ("pond.contact", self.contact.validate()),
            ("pond.prepare", self.prepare.validate()),
            ("pond.pull", self.pull.validate()),
        ];
        for &r in &self.container_radii_m {
            let mut spec = self.spec.clone();
            spec.container_radius_m = r;
            checks.push(("pond.spec", spec.validate()));
        }
        for (section, r) in checks {
            if let Err(e) = r {
                let key = match &e {
                    rubble_experiments::ExperimentError::InvalidParameter { name, .. } => {
                        format!("{section}.{name}")
                    }
                    _ => section.to_string(),
                };
                c.fail(&key, e.to_string());
            }
        }
    }
}

impl AccuracyConfig {
    fn check(&self, c: &mut Checker, bridges: &BridgesConfig) {
        let b = &self.bridge;
        for &v in &b.steps_per_contact {
            c.positive("accuracy.bridge.steps_per_contact", v);
        }
        for &s in &b.steps_per_contact {
            c.within(
                "accuracy.bridge.steps_per_contact",
                s,
                10.0,
                1000.0,
                "steps per contact time; below 10 the engine refuses the step",
            );
        }
        for (i, g) in b.gravity.iter().enumerate() {
            c.gravity(&format!("accuracy.bridge.gravity[{i}]"), *g);
        }
        let exact = |g: &rubble_experiments::bridge::GravitySettings| {
            g.mode == rubble_dem::GravityMode::Direct && g.refresh_every == 1 && !g.no_grain_grain
        };
        if self.enabled && !exact(&bridges.gravity) && !b.gravity.iter().any(exact) {
            c.fail(
                "accuracy.bridge.gravity",
                "has no exact entry ({ mode = \"direct\", refresh_every = 1 }); the gravity axis needs it as its reference".into(),
            );
        }
        for &v in &b.skin_over_radius {
            c.positive("accuracy.bridge.skin_over_radius", v);
        }
        for &v in &b.kn_factors {
            c.positive("accuracy.bridge.kn_factors", v);
        }
        for &n in &b.grains_per_layer {
            if n == 0 {
                c.fail(
                    "accuracy.bridge.grains_per_layer",
                    "has 0; each must be ≥ 1".into(),
                );
            }
        }
        for &e in &b.energy_ratio {
            c.above_at_most("accuracy.bridge.energy_ratio", e, 0.0, 1.0, "E_r threshold");
        }
        if self.enabled && !bridges.gravity_check.seeds.contains(&b.seed) {
            c.fail(
                "accuracy.bridge.seed",
                format!(
                    "is {}; must be one of [bridges.gravity_check].seeds {:?} (their spread is the noise level)",
                    b.seed, bridges.gravity_check.seeds
                ),
            );
        }
        let p = &self.pile;
        for &s in &p.steps_per_contact {
            c.within(
                "accuracy.pile.steps_per_contact",
                s,
                10.0,
                1000.0,
                "steps per contact time",
            );
        }
        for (i, g) in p.gravity.iter().enumerate() {
            if g.refresh_every == 0 {
                c.fail(
                    &format!("accuracy.pile.gravity[{i}].refresh_every"),
                    "is 0; must be an integer ≥ 1 (steps)".into(),
                );
            }
        }
        for &v in &p.kn_factors {
            c.positive("accuracy.pile.kn_factors", v);
        }
        for &e in &p.energy_ratio {
            c.above_at_most("accuracy.pile.energy_ratio", e, 0.0, 1.0, "E_r threshold");
        }
        for &f in &p.hold_factors {
            c.positive("accuracy.pile.hold_factors", f);
        }
        c.non_negative("accuracy.pile.bond_number", p.bond_number);
        for &n in std::iter::once(&p.n_boulders).chain(&p.n_boulders_axis) {
            if n < 2 {
                c.fail("accuracy.pile.n_boulders", format!("is {n}; must be ≥ 2"));
            }
        }
        let a = &self.analytic;
        for &t in &a.rd_tolerances {
            c.above_at_most(
                "accuracy.analytic.rd_tolerances",
                t,
                0.0,
                0.5,
                "R_D stopping tolerance",
            );
        }
        if a.rd_tolerances.is_empty() || a.simpson_intervals.is_empty() {
            c.fail(
                "accuracy.analytic",
                "needs at least one R_D tolerance and one interval count".into(),
            );
        }
        for &n in &a.simpson_intervals {
            if n < 2 || n % 2 == 1 || n > 10_000_000 {
                c.fail(
                    "accuracy.analytic.simpson_intervals",
                    format!("has {n}; each must be even, in 2..=10 000 000"),
                );
            }
        }
        if !(a.ellipsoid_axes_m[0] >= a.ellipsoid_axes_m[1]
            && a.ellipsoid_axes_m[1] >= a.ellipsoid_axes_m[2]
            && a.ellipsoid_axes_m[2] > 0.0)
        {
            c.fail(
                "accuracy.analytic.ellipsoid_axes_m",
                format!("is {:?}; must be α ≥ β ≥ γ > 0", a.ellipsoid_axes_m),
            );
        }
        if !(1..=10_000_000).contains(&a.timing_calls) {
            c.fail(
                "accuracy.analytic.timing_calls",
                format!("is {}; must be in 1..=10 000 000", a.timing_calls),
            );
        }
        let t = &self.timing;
        if !(1..=1_000_000).contains(&t.min_steps) {
            c.fail(
                "accuracy.timing.min_steps",
                format!("is {}; must be in 1..=1 000 000 steps", t.min_steps),
            );
        }
        if !(1..=99).contains(&t.repeats) || t.repeats.is_multiple_of(2) {
            c.fail(
                "accuracy.timing.repeats",
                format!(
                    "is {}; must be odd (the median is one measurement) and in 1..=99",
                    t.repeats
                ),
            );
        }
    }
}

impl ProfileConfig {
    fn check(&self, c: &mut Checker) {
        self.rubble_pile.check(c);
        self.pond.check(c);
        self.accuracy.check(c, &self.bridges);
        let b = &self.bridges;
        if !["paper", "quick"].contains(&b.fidelity.as_str()) {
            c.fail(
                "bridges.fidelity",
                format!("is `{}`; allowed: paper, quick", b.fidelity),
            );
        }
        if b.quick_grains_per_layer == 0 {
            c.fail("bridges.quick_grains_per_layer", "is 0; must be ≥ 1".into());
        }
        let mut names: Vec<(&str, &str)> = b
            .layer_series
            .iter()
            .map(|s| ("bridges.layer_series", s.as_str()))
            .collect();
        names.push(("bridges.control", &b.control));
        names.push((
            "bridges.cohesion_scaling.system",
            &b.cohesion_scaling.system,
        ));
        names.extend(
            b.grain_sweep
                .iter()
                .map(|s| ("bridges.grain_sweep", s.as_str())),
        );
        names.push(("bridges.sensitivity.system", &b.sensitivity.system));
        names.push(("bridges.gravity_check.system", &b.gravity_check.system));
        names.push((
            "bridges.preparation_check.system",
            &b.preparation_check.system,
        ));
        names.push(("bridges.protocol.system", &b.protocol.system));
        let pr = &b.protocol;
        for r in &pr.readings {
            if !crate::stages::bridges::Variant::PROTOCOL_READINGS.contains(&r.as_str()) {
                c.fail(
                    "bridges.protocol.readings",
                    format!(
                        "has `{r}`; allowed: {}",
                        crate::stages::bridges::Variant::PROTOCOL_READINGS.join(", ")
                    ),
                );
            }
        }
        if pr.enabled && pr.seeds.is_empty() {
            c.fail(
                "bridges.protocol.seeds",
                "is empty; list at least one seed".into(),
            );
        }
        c.positive(
            "bridges.protocol.ramp_interval_factor",
            pr.ramp_interval_factor,
        );
        c.positive("bridges.protocol.cohesion_ramp_s", pr.cohesion_ramp_s);
        let ramps = pr.enabled && pr.readings.iter().any(|r| r == "cohesion_ramp");
        if ramps && pr.cohesion_ramp_s >= b.settle.max_time_s {
            c.fail(
                "bridges.protocol.cohesion_ramp_s",
                format!(
                    "is {} s; must be below bridges.settle.max_time_s ({} s)",
                    pr.cohesion_ramp_s, b.settle.max_time_s
                ),
            );
        }
        // The dry readings start from the control's packing: same system, and seeds the control
        // runs.
        let needs_control = pr.readings.iter().any(|r| {
            crate::stages::bridges::Variant::protocol_reading(pr, r)
                .is_some_and(|v| v.starts_from_control())
        });
        if pr.enabled && needs_control {
            if pr.system != b.control {
                c.fail(
                    "bridges.protocol.system",
                    format!(
                        "is `{}`; the dry readings (drysettle, dry_relaxed, drysettle+…) start from the non-cohesive control's packing, so it must be bridges.control (`{}`)",
                        pr.system, b.control
                    ),
                );
            }
            if let Some(s) = pr.seeds.iter().find(|s| !b.seeds.contains(s)) {
                c.fail(
                    "bridges.protocol.seeds",
                    format!("has {s}, which bridges.seeds does not run; the dry readings need the control's packing of each seed"),
                );
            }
        }
        for (key, n) in names {
            if let Err(e) = crate::stages::bridges::parse_system(n) {
                c.fail(key, format!("{e}"));
            }
        }
        for cs in &b.cohesion_scaling.cs {
            c.positive("bridges.cohesion_scaling.cs", *cs);
        }
        c.all_positive("bridges.sensitivity.kn_factors", &b.sensitivity.kn_factors);
        c.all_positive("bridges.sensitivity.mu", &b.sensitivity.mu);
        let mut gravities = vec![
            ("bridges.gravity", b.gravity),
            ("bridges.gravity_check.reference", b.gravity_check.reference),
        ];
        if let Some(l) = &b.gravity_large {
            gravities.push(("bridges.gravity_large", l.settings()));
        }
        for (key, g) in gravities {
            c.gravity(key, g);
        }
        if b.seeds.is_empty() {
            c.fail("bridges.seeds", "is empty; list at least one seed".into());
        }
        c.contact("bridges.contact", &b.contact);
        c.settle("bridges.settle", &b.settle);
        c.pull("bridges.pull", &b.pull);
        c.analysis("bridges.analysis", &b.analysis);
        if let Some(l) = &b.gravity_large {
            if l.min_grains == 0 {
                c.fail(
                    "bridges.gravity_large.min_grains",
                    "is 0; must be ≥ 1 (grains)".into(),
                );
            }
        }
    }
}

impl Config {
    /// Loads `configs/rubble.toml` and `configs/profiles/<profile>.toml` under `root`.
    pub fn load(root: &Path, profile: &str) -> Result<Config, ConfigErrors> {
        let paper_path = root.join("configs/rubble.toml");
        // A profile is a name, never a path: `--profile ../rubble` must not load rubble.toml.
        let is_name = !profile.is_empty()
            && profile
                .chars()
                .all(|ch| ch.is_ascii_alphanumeric() || ch == '_' || ch == '-');
        if !is_name {
            return Err(ConfigErrors(vec![ConfigError {
                file: root.join("configs/profiles"),
                line_col: None,
                key: "--profile".into(),
                message: format!(
                    "`{profile}` is not a profile name; give the name of a file in configs/profiles/ \
                     without `.toml` (letters, digits, `_` and `-` only; available: {})",
                    known_profiles(&root.join("configs/profiles")).join(", ")
                ),
            }]));
        }
        let profile_path = root
            .join("configs/profiles")
            .join(format!("{profile}.toml"));
        Self::load_files(root, profile, &paper_path, &profile_path)
    }

    pub fn load_files(
        root: &Path,
        profile: &str,
        paper_path: &Path,
        profile_path: &Path,
    ) -> Result<Config, ConfigErrors> {
        if !profile_path.exists() {
            let dir = profile_path.parent().unwrap_or(Path::new("."));
            return Err(ConfigErrors(vec![ConfigError {
                file: profile_path.into(),
                line_col: None,
                key: "--profile".into(),
                message: format!(
                    "unknown profile `{profile}`; available: {}",
                    known_profiles(dir).join(", ")
                ),
            }]));
        }
        let (paper, paper_text) = parse_typed::<PaperConfig>(paper_path)?;
        let (profile_cfg, profile_text) = parse_typed::<ProfileConfig>(profile_path)?;
        let mut pc = Checker {
            file: profile_path,
            text: &profile_text,
            errors: vec![],
        };
        profile_cfg.check(&mut pc);
        if !pc.errors.is_empty() {
            return Err(ConfigErrors(pc.errors));
        }
        let mut c = Checker {
            file: paper_path,
            text: &paper_text,
            errors: vec![],
        };
        paper.check(&mut c);
        if !c.errors.is_empty() {
            return Err(ConfigErrors(c.errors));
        }
        Ok(Config {
            profile_name: profile.into(),
            paper_path: paper_path.into(),
            profile_path: profile_path.into(),
            paper,
            profile: profile_cfg,
            root: root.into(),
        })
    }
}

/// The profile names in `dir` (its `*.toml` files without the extension), sorted.
pub fn known_profiles(dir: &Path) -> Vec<String> {
    let mut known: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(|e| e.ok())
                .filter_map(|e| {
                    e.file_name()
                        .to_str()?
                        .strip_suffix(".toml")
                        .map(String::from)
                })
                .collect()
        })
        .unwrap_or_default();
    known.sort();
    known
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locates_keys_in_sections() {
        let t = "[a]\nx = 1\n[b]\n  x = 2\ny=3\n";
        assert_eq!(locate_key(t, "a.x"), Some((2, 1)));
        assert_eq!(locate_key(t, "b.x"), Some((4, 3)));
        assert_eq!(locate_key(t, "b.y"), Some((5, 1)));
        assert_eq!(locate_key(t, "b.z"), None);
    }

    /// A tree gravity with an unusable opening angle is refused before anything runs, and the
    /// error names the file and the key.
    #[test]
    fn a_bad_tree_opening_angle_names_its_key() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let quick = std::fs::read_to_string(root.join("configs/profiles/quick.toml")).unwrap();
        let needle = "mode = { tree = { theta = 0.5, leaf_size = 8 } }";
        assert!(
            quick.contains(needle),
            "quick.toml has no gravity_large tree"
        );
        let dir = tempfile::tempdir().unwrap();
        let bad = dir.path().join("quick.toml");
        std::fs::write(
            &bad,
            quick.replacen(
                needle,
                "mode = { tree = { theta = 0.0, leaf_size = 8 } }",
                1,
            ),
        )
        .unwrap();
        let paper = root.join("configs/rubble.toml");
        let e = Config::load_files(&root, "quick", &paper, &bad).unwrap_err();
        let text = format!("{e}");
        assert!(
            text.contains("bridges.gravity_large.mode.tree.theta"),
            "{text}"
        );
        assert!(text.contains("quick.toml"), "{text}");
        assert!(Config::load_files(
            &root,
            "quick",
            &paper,
            &root.join("configs/profiles/quick.toml")
        )
        .is_ok());
    }

    /// The accuracy study refuses, before anything runs, a seed whose spread it cannot measure,
    /// a step count the engine would refuse and a gravity axis without its exact reference.
    #[test]
    fn bad_accuracy_axes_name_their_keys() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let quick = std::fs::read_to_string(root.join("configs/profiles/quick.toml")).unwrap();
        let section = &quick[quick.find("[accuracy.bridge]").unwrap()..];
        let edited = section
            .replacen("seed = 1", "seed = 7", 1)
            .replacen("steps_per_contact = [50.0]", "steps_per_contact = [5.0]", 1)
            .replacen("    { mode = \"direct\", refresh_every = 1 },\n", "", 1);
        let text = quick.replacen(section, &edited, 1);
        assert_ne!(text, quick);
        let dir = tempfile::tempdir().unwrap();
        let bad = dir.path().join("quick.toml");
        std::fs::write(&bad, text).unwrap();
        let e = Config::load_files(&root, "quick", &root.join("configs/rubble.toml"), &bad)
            .unwrap_err();
        let text = format!("{e}");
        for key in [
            "accuracy.bridge.seed",
            "accuracy.bridge.steps_per_contact",
            "accuracy.bridge.gravity",
        ] {
            assert!(text.contains(&format!("`{key}`")), "{key}: {text}");
        }
    }
}
