//! What accuracy costs in time: stage `accuracy` and figure `fig_accuracy`.
//!
//! One knob at a time, on one cheap bridge (`[bridges.gravity_check].system`, seed
//! `[accuracy.bridge].seed`) and on one small aggregate spun up at one Bond number, each run
//! compared with the *finest value of its own axis* (more steps per contact, exact gravity, the
//! stiffest k_n, the most grains, the lowest E_r, the longest hold between spin kicks; for the Verlet skin, which must change no bit,
//! the profile's own value). The profile's base run is a point on every axis. A finest run of every
//! knob at once would cost the product of the axes' extra costs (at paper fidelity ~4× steps × exact
//! gravity ≈ 30× a base run), so each axis has its own reference; the report says so.
//!
//! Each run is an ordinary settle + pull (bridge) or aggregate + spin-up (pile) stage, cached and
//! resumable like any other; a run whose parameters equal an existing stage's (the base seed, the
//! gravity check's `.gref` and `.glarge`, the sensitivity's `.kn`, the paper aggregate) *is* that
//! stage. The errors are deterministic and go to `values.json` (snapshot-pinned). The costs go
//! only to `timing.json`: each run's step count × its time per step, measured in this stage's own
//! process on the run's own end state (`[accuracy.timing]`), so every ratio compares runs under
//! one load; the wall times the cache recorded for the runs' stages ride along for comparison.

use crate::accuracy::config::BridgeKnobs;
use crate::bridges::{self, runs::Run};
use crate::config::Config;
use crate::output::to_json;
use crate::rubble_pile;
use anyhow::{Context, Result};
use figures::fig_accuracy;
use rubble_analytic::ellipsoid::{Ellipsoid, RD_TOLERANCE};
use rubble_dag::{Outputs, Stage, StageInput};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::time::Instant;

pub mod config;
pub mod figures;
pub mod report;
pub mod values;
use values::*;

/// The bridge's headline numbers, by [`crate::bridges::values::RunStats`]' names.
pub(crate) const BRIDGE_QUANTITIES: [&str; 7] = [
    "yield_stress_pa",
    "onset_delta_f_n",
    "linear_slope_n_per_m",
    "tension_fraction_at_yield",
    "bridge_radius_m",
    "max_tension_n",
    "settle_time_s",
];

/// The aggregate's headline numbers: (name, which output, where in it).
pub(crate) const PILE_QUANTITIES: [(&str, Prep, &str); 4] = [
    (
        "failure_omega_over_omega_sph",
        Prep::Run,
        "/failure/omega_over_omega_sph",
    ),
    ("bulk_radius_m", Prep::Prep, "/shape/bulk_radius_m"),
    ("packing_fraction", Prep::Prep, "/shape/packing_fraction"),
    ("form_time_s", Prep::Prep, "/time_s"),
];

#[derive(Clone, Copy)]
pub(crate) enum Prep {
    /// The preparation stage (settle, aggregate).
    Prep,
    /// The measuring stage (pull, spin-up).
    Run,
}

/// One run of the study: its place on an axis and its two stages.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AccRun {
    /// `base`, a knob name, `combined` or `seed` (the spread runs).
    pub axis: String,
    pub label: String,
    /// The knob's value on this axis (JSON of the config value).
    pub value: Value,
    /// Larger is finer; the axis reference is its finest run.
    pub fineness: f64,
    /// The preparation stage (settle or aggregate) and the measuring one (pull or spin-up).
    pub prep: String,
    pub run: String,
}

/// A gravity setting in a few characters, for labels and stage ids.
pub(crate) fn gravity_label(g: &rubble_experiments::bridge::GravitySettings) -> String {
    let mode = match g.mode {
        rubble_dem::GravityMode::Direct => "direct".to_string(),
        rubble_dem::GravityMode::Tree { theta, .. } => format!("tree{theta}"),
    };
    let mut s = format!("{mode}.r{}", g.refresh_every);
    if g.boulders_every_step {
        s.push_str(".b1");
    }
    if g.no_grain_grain {
        s.push_str(".nogg");
    }
    s
}

pub(crate) fn exact_gravity(g: &rubble_experiments::bridge::GravitySettings) -> bool {
    g.mode == rubble_dem::GravityMode::Direct && g.refresh_every == 1 && !g.no_grain_grain
}

/// The id part of a knob set (fixed order, so equal knobs give equal ids).
pub(crate) fn bridge_label(k: &BridgeKnobs) -> String {
    let mut parts = vec![];
    if !k.label.is_empty() {
        parts.push(k.label.clone());
    }
    if let Some(v) = k.steps_per_contact {
        parts.push(format!("spc{v}"));
    }
    if let Some(g) = &k.gravity {
        parts.push(format!("g.{}", gravity_label(g)));
    }
    if let Some(v) = k.skin_over_radius {
        parts.push(format!("skin{v}"));
    }
    if let Some(v) = k.kn_factor {
        parts.push(format!("kn{v}"));
    }
    if let Some(v) = k.grains_per_layer {
        parts.push(format!("grains{v}"));
    }
    if let Some(v) = k.energy_ratio {
        parts.push(format!("er{v:e}"));
    }
    if parts.is_empty() {
        "base".into()
    } else {
        parts.join(".")
    }
}

/// The settle and pull parameters of the bridge run with `knobs` (the same JSON the bridge
/// stages hash, so a run equal to an existing stage finds it).
pub(crate) fn bridge_params(c: &Config, knobs: &BridgeKnobs, seed: u64) -> Result<(Value, Value)> {
    let b = &c.profile.bridges;
    let run = Run::new(&b.gravity_check.system, 1.0, true, seed);
    let mut system = bridges::runs::system_for(b, &run)?;
    let mut contact = run.contact(b);
    let mut settle = b.settle.clone();
    if let Some(n) = knobs.grains_per_layer {
        system.grains_per_layer = n;
        system.validate()?;
    }
    if let Some(g) = knobs.gravity {
        system.gravity = g;
    }
    if let Some(v) = knobs.steps_per_contact {
        contact.steps_per_contact = v;
    }
    if let Some(v) = knobs.skin_over_radius {
        contact.skin_over_radius = v;
    }
    if let Some(f) = knobs.kn_factor {
        contact.kn_n_m *= f;
        contact.kt_n_m *= f;
    }
    if let Some(e) = knobs.energy_ratio {
        settle.energy_ratio_threshold = e;
    }
    let settle_p = bridges::stages::SettleParams {
        system,
        contact,
        settle,
    };
    let pull_p = bridges::stages::PullParams {
        cs: 1.0,
        pull: b.pull.clone(),
        analysis: b.analysis,
        mu: None,
        ramp_interval_factor: None,
        friction_cap: None,
    };
    Ok((to_json(&settle_p), to_json(&pull_p)))
}

/// What one accuracy run of the pile changes (unset: `[rubble_pile]`'s value).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct PileKnobs {
    steps_per_contact: Option<f64>,
    gravity: Option<rubble_experiments::rubble_pile::PileGravity>,
    kn_factor: Option<f64>,
    energy_ratio: Option<f64>,
    n_boulders: Option<usize>,
    seed: Option<u64>,
    hold_factor: Option<f64>,
}

pub(crate) fn pile_label(k: &PileKnobs) -> String {
    let mut parts = vec![];
    if let Some(n) = k.n_boulders {
        parts.push(format!("n{n}"));
    }
    if let Some(v) = k.steps_per_contact {
        parts.push(format!("spc{v}"));
    }
    if let Some(g) = &k.gravity {
        let mode = match g.mode {
            rubble_dem::GravityMode::Direct => "direct".to_string(),
            rubble_dem::GravityMode::Tree { theta, .. } => format!("tree{theta}"),
        };
        parts.push(format!("g.{mode}.r{}", g.refresh_every));
    }
    if let Some(v) = k.kn_factor {
        parts.push(format!("kn{v}"));
    }
    if let Some(v) = k.energy_ratio {
        parts.push(format!("er{v:e}"));
    }
    if let Some(s) = k.seed {
        parts.push(format!("s{s}"));
    }
    if let Some(f) = k.hold_factor {
        parts.push(format!("hold{f}"));
    }
    if parts.is_empty() {
        "base".into()
    } else {
        parts.join(".")
    }
}

/// Aggregate and spin-up parameters of the pile run with `knobs` (the rubble-pile stages' JSON).
pub(crate) fn pile_params(c: &Config, k: &PileKnobs) -> (Value, Value) {
    let rp = &c.profile.rubble_pile;
    let a = &c.profile.accuracy.pile;
    let mut aggregate = rp.aggregate.clone();
    aggregate.n_boulders = k.n_boulders.unwrap_or(a.n_boulders);
    let mut contact = rp.contact;
    if let Some(v) = k.steps_per_contact {
        contact.steps_per_contact = v;
    }
    if let Some(f) = k.kn_factor {
        contact.kn_n_m *= f;
        contact.kt_n_m *= f;
    }
    let gravity = k.gravity.unwrap_or(rp.gravity);
    let mut form = rp.form.clone();
    if let Some(e) = k.energy_ratio {
        form.energy_ratio_threshold = e;
    }
    let seed = k.seed.unwrap_or(a.seed);
    let mut spin = rp.spin.clone();
    if let Some(f) = k.hold_factor {
        spin.hold_s *= f;
    }
    let aggregate_p = rubble_pile::stages::AggregateParams {
        seed,
        aggregate,
        contact,
        gravity,
        form,
    };
    let spin_p = rubble_pile::stages::SpinParams {
        bond_number: a.bond_number,
        spin,
    };
    (to_json(&aggregate_p), to_json(&spin_p))
}

/// The existing stages by (version, params) so that an accuracy run equal to one reuses it.
pub(crate) struct Existing {
    prep: BTreeMap<(String, u32, String), String>,
    run: BTreeMap<(String, u32, String, String), String>,
}

impl Existing {
    fn new(config: &Config, stages: &[Stage<Config>]) -> Self {
        let mut prep = BTreeMap::new();
        let mut run = BTreeMap::new();
        for s in stages {
            let kind = s.id.split('.').next().unwrap_or("").to_string();
            let p = rubble_dag::cache::canonical_json(&(s.params)(config));
            match kind.as_str() {
                "settle" | "aggregate" => {
                    prep.insert((kind, s.version, p), s.id.clone());
                }
                "pull" | "spinup" if s.deps.len() == 1 => {
                    run.insert((kind, s.version, s.deps[0].clone(), p), s.id.clone());
                }
                _ => {}
            }
        }
        Existing { prep, run }
    }
}

pub(crate) type RunFn = fn(&StageInput) -> Result<Outputs>;

/// The two stages of one run: the existing ones where their parameters match, else new ones.
#[allow(clippy::too_many_arguments)]
pub(crate) fn add_run(
    existing: &Existing,
    config: &Config,
    new: &mut Vec<Stage<Config>>,
    (prep_kind, prep_version, prep_fn): (&str, u32, RunFn),
    (run_kind, run_version, run_fn): (&str, u32, RunFn),
    label: &str,
    (prep_p, run_p): (Value, Value),
) -> (String, String) {
    let pkey = (
        prep_kind.to_string(),
        prep_version,
        rubble_dag::cache::canonical_json(&prep_p),
    );
    // A run that changes only the second stage (the hold axis) shares the first stage of the
    // run it varies, whether that one is the profile's or the study's own.
    let same_new_prep = new.iter().find(|s| {
        s.id.starts_with(&format!("acc_{prep_kind}."))
            && s.version == prep_version
            && rubble_dag::cache::canonical_json(&(s.params)(config)) == pkey.2
    });
    let prep_id = match existing.prep.get(&pkey) {
        Some(id) => id.clone(),
        None if same_new_prep.is_some() => same_new_prep.unwrap().id.clone(),
        None => {
            let id = format!("acc_{prep_kind}.{label}");
            if !new.iter().any(|s| s.id == id) {
                new.push(Stage::new(
                    id.clone(),
                    prep_version,
                    format!("accuracy study: {prep_kind} of run `{label}`"),
                    move |_: &Config| prep_p.clone(),
                    prep_fn,
                ));
            }
            id
        }
    };
    let rkey = (
        run_kind.to_string(),
        run_version,
        prep_id.clone(),
        rubble_dag::cache::canonical_json(&run_p),
    );
    let run_id = match existing.run.get(&rkey) {
        Some(id) => id.clone(),
        None => {
            let id = format!("acc_{run_kind}.{label}");
            if !new.iter().any(|s| s.id == id) {
                new.push(
                    Stage::new(
                        id.clone(),
                        run_version,
                        format!("accuracy study: {run_kind} of run `{label}`"),
                        move |_: &Config| run_p.clone(),
                        run_fn,
                    )
                    .deps(std::slice::from_ref(&prep_id)),
                );
            }
            id
        }
    };
    (prep_id, run_id)
}

/// The study's runs and stages: `(bridge runs, bridge spread runs, pile runs, pile spread runs,
/// new stages)`.
pub(crate) type Plan = (
    Vec<AccRun>,
    Vec<AccRun>,
    Vec<AccRun>,
    Vec<AccRun>,
    Vec<Stage<Config>>,
);

pub(crate) fn plan(config: &Config, stages: &[Stage<Config>]) -> Result<Plan> {
    let acc = &config.profile.accuracy;
    let existing = Existing::new(config, stages);
    let mut new = vec![];
    let (mut bruns, mut bspread, mut pruns, mut pspread) = (vec![], vec![], vec![], vec![]);
    let ctx = |what: &str| format!("{}: [accuracy.{what}]", config.profile_path.display());
    if config.profile.bridges.enabled {
        let b = &config.profile.bridges;
        let a = &acc.bridge;
        let settle = (
            "settle",
            bridges::stages::SETTLE_VERSION,
            (|i: &StageInput| bridges::stages::settle_stage(i, i.params()?)) as RunFn,
        );
        let pull = (
            "pull",
            bridges::stages::PULL_VERSION,
            (|i: &StageInput| bridges::stages::pull_stage(i, i.params()?)) as RunFn,
        );
        let mut push = |axis: &str,
                        value: Value,
                        fineness: f64,
                        knobs: BridgeKnobs,
                        seed: u64,
                        out: &mut Vec<AccRun>|
         -> Result<()> {
            let mut label = bridge_label(&knobs);
            if seed != a.seed {
                label = format!("{label}.s{seed}");
            }
            let params = bridge_params(config, &knobs, seed).with_context(|| ctx("bridge"))?;
            let (prep, run) = add_run(&existing, config, &mut new, settle, pull, &label, params);
            out.push(AccRun {
                axis: axis.into(),
                label,
                value,
                fineness,
                prep,
                run,
            });
            Ok(())
        };
        let base = BridgeKnobs::default();
        let c = &b.contact;
        // The base on every axis, with its fineness there.
        let axes: Vec<(&str, Value, f64)> = vec![
            (
                "steps_per_contact",
                json!(c.steps_per_contact),
                c.steps_per_contact,
            ),
            (
                "gravity",
                json!(gravity_label(&b.gravity)),
                if exact_gravity(&b.gravity) { 1.0 } else { 0.0 },
            ),
            ("skin_over_radius", json!(c.skin_over_radius), 1.0),
            ("kn_factor", json!(1.0), 1.0),
            (
                "grains_per_layer",
                json!(
                    bridges::runs::system_for(
                        b,
                        &Run::new(&b.gravity_check.system, 1.0, true, a.seed)
                    )?
                    .grains_per_layer
                ),
                0.0,
            ),
            (
                "energy_ratio",
                json!(b.settle.energy_ratio_threshold),
                -b.settle.energy_ratio_threshold.log10(),
            ),
        ];
        let base_grains = axes[4].1.as_u64().unwrap_or(0) as f64;
        for (axis, v, f) in axes {
            let f = if axis == "grains_per_layer" {
                base_grains
            } else {
                f
            };
            push(axis, v, f, base.clone(), a.seed, &mut bruns)?;
        }
        for &v in &a.steps_per_contact {
            push(
                "steps_per_contact",
                json!(v),
                v,
                BridgeKnobs {
                    steps_per_contact: Some(v),
                    ..base.clone()
                },
                a.seed,
                &mut bruns,
            )?;
        }
        for g in &a.gravity {
            push(
                "gravity",
                json!(gravity_label(g)),
                if exact_gravity(g) { 1.0 } else { 0.0 },
                BridgeKnobs {
                    gravity: Some(*g),
                    ..base.clone()
                },
                a.seed,
                &mut bruns,
            )?;
        }
        for &v in &a.skin_over_radius {
            push(
                "skin_over_radius",
                json!(v),
                0.0,
                BridgeKnobs {
                    skin_over_radius: Some(v),
                    ..base.clone()
                },
                a.seed,
                &mut bruns,
            )?;
        }
        for &v in &a.kn_factors {
            push(
                "kn_factor",
                json!(v),
                v,
                BridgeKnobs {
                    kn_factor: Some(v),
                    ..base.clone()
                },
                a.seed,
                &mut bruns,
            )?;
        }
        for &n in &a.grains_per_layer {
            push(
                "grains_per_layer",
                json!(n),
                n as f64,
                BridgeKnobs {
                    grains_per_layer: Some(n),
                    ..base.clone()
                },
                a.seed,
                &mut bruns,
            )?;
        }
        for &e in &a.energy_ratio {
            push(
                "energy_ratio",
                json!(e),
                -e.log10(),
                BridgeKnobs {
                    energy_ratio: Some(e),
                    ..base.clone()
                },
                a.seed,
                &mut bruns,
            )?;
        }
        push(
            "combined",
            json!("profile"),
            1.0,
            base.clone(),
            a.seed,
            &mut bruns,
        )?;
        for k in &a.combined {
            push(
                "combined",
                json!(k.label),
                0.0,
                k.clone(),
                a.seed,
                &mut bruns,
            )?;
        }
        for &s in &b.gravity_check.seeds {
            push("seed", json!(s), 0.0, base.clone(), s, &mut bspread)?;
        }
    }
    if config.profile.rubble_pile.enabled {
        let rp = &config.profile.rubble_pile;
        let a = &acc.pile;
        let agg = (
            "aggregate",
            rubble_pile::stages::AGGREGATE_VERSION,
            (|i: &StageInput| rubble_pile::stages::aggregate_stage(i, i.params()?)) as RunFn,
        );
        let spin = (
            "spinup",
            rubble_pile::stages::SPINUP_VERSION,
            (|i: &StageInput| rubble_pile::stages::spin_stage(i, i.params()?)) as RunFn,
        );
        let mut push =
            |axis: &str, value: Value, fineness: f64, knobs: PileKnobs, out: &mut Vec<AccRun>| {
                let label = pile_label(&knobs);
                let params = pile_params(config, &knobs);
                let (prep, run) = add_run(&existing, config, &mut new, agg, spin, &label, params);
                out.push(AccRun {
                    axis: axis.into(),
                    label,
                    value,
                    fineness,
                    prep,
                    run,
                });
            };
        let base = PileKnobs::default();
        let c = &rp.contact;
        let exact =
            rp.gravity.mode == rubble_dem::GravityMode::Direct && rp.gravity.refresh_every == 1;
        let gl = |g: &rubble_experiments::rubble_pile::PileGravity| match g.mode {
            rubble_dem::GravityMode::Direct => format!("direct/{}", g.refresh_every),
            rubble_dem::GravityMode::Tree { theta, .. } => {
                format!("tree θ{theta}/{}", g.refresh_every)
            }
        };
        for (axis, v, f) in [
            (
                "steps_per_contact",
                json!(c.steps_per_contact),
                c.steps_per_contact,
            ),
            (
                "gravity",
                json!(gl(&rp.gravity)),
                if exact { 1.0 } else { 0.0 },
            ),
            ("kn_factor", json!(1.0), 1.0),
            (
                "energy_ratio",
                json!(rp.form.energy_ratio_threshold),
                -rp.form.energy_ratio_threshold.log10(),
            ),
            ("n_boulders", json!(a.n_boulders), a.n_boulders as f64),
            ("hold_s", json!(rp.spin.hold_s), rp.spin.hold_s),
            ("combined", json!("profile"), 1.0),
        ] {
            push(axis, v, f, base.clone(), &mut pruns);
        }
        for &v in &a.steps_per_contact {
            push(
                "steps_per_contact",
                json!(v),
                v,
                PileKnobs {
                    steps_per_contact: Some(v),
                    ..base.clone()
                },
                &mut pruns,
            );
        }
        for g in &a.gravity {
            let e = g.mode == rubble_dem::GravityMode::Direct && g.refresh_every == 1;
            push(
                "gravity",
                json!(gl(g)),
                if e { 1.0 } else { 0.0 },
                PileKnobs {
                    gravity: Some(*g),
                    ..base.clone()
                },
                &mut pruns,
            );
        }
        for &v in &a.kn_factors {
            push(
                "kn_factor",
                json!(v),
                v,
                PileKnobs {
                    kn_factor: Some(v),
                    ..base.clone()
                },
                &mut pruns,
            );
        }
        for &e in &a.energy_ratio {
            push(
                "energy_ratio",
                json!(e),
                -e.log10(),
                PileKnobs {
                    energy_ratio: Some(e),
                    ..base.clone()
                },
                &mut pruns,
            );
        }
        for &n in &a.n_boulders_axis {
            push(
                "n_boulders",
                json!(n),
                n as f64,
                PileKnobs {
                    n_boulders: Some(n),
                    ..base.clone()
                },
                &mut pruns,
            );
        }
        for &f in &a.hold_factors {
            let hold_s = rp.spin.hold_s * f;
            push(
                "hold_s",
                json!(hold_s),
                hold_s,
                PileKnobs {
                    hold_factor: Some(f),
                    ..base.clone()
                },
                &mut pruns,
            );
        }
        push("seed", json!(a.seed), 0.0, base.clone(), &mut pspread);
        for &s in &a.spread_seeds {
            push(
                "seed",
                json!(s),
                0.0,
                PileKnobs {
                    seed: Some(s),
                    ..base.clone()
                },
                &mut pspread,
            );
        }
    }
    Ok((bruns, bspread, pruns, pspread, new))
}

/// The accuracy study's stages: the runs the profile's stages do not already hold, `accuracy`
/// and `fig_accuracy` (none when `[accuracy].enabled` is false).
pub fn stages(config: &Config, existing: &[Stage<Config>]) -> Result<Vec<Stage<Config>>> {
    let acc = &config.profile.accuracy;
    if !acc.enabled {
        return Ok(vec![]);
    }
    let (bruns, bspread, pruns, pspread, mut stages) = plan(config, existing)?;
    let mut deps: Vec<String> = vec![];
    for r in bruns.iter().chain(&bspread).chain(&pruns).chain(&pspread) {
        for id in [&r.prep, &r.run] {
            if !deps.contains(id) {
                deps.push(id.clone());
            }
        }
    }
    let params = StudyParams {
        bridge_system: config.profile.bridges.gravity_check.system.clone(),
        bridge_runs: bruns,
        bridge_spread: bspread,
        pile_runs: pruns,
        pile_spread: pspread,
        pile_bond_number: acc.pile.bond_number,
        pile_kick_over_omega_sph: config.profile.rubble_pile.spin.step_over_omega_sph,
        analytic: acc.analytic.clone(),
        timing: acc.timing.clone(),
        size_distribution: SizeParams {
            largest_radius_m: config.paper.size_distribution.largest_radius_m,
            smallest_radii_m: config.paper.size_distribution.smallest_radii_m.clone(),
        },
    };
    stages.push(
        Stage::typed(
            "accuracy",
            // v2: the body-size axis leaves the bulk radius out of its errors.
            // v3: the bridge radius and yield stress at the mid-plane section.
            3,
            "error of every headline number against its cost in time, one knob at a time",
            move |_: &Config| params.clone(),
            accuracy_stage,
        )
        .deps(&deps),
    );
    stages.push(
        Stage::typed(
            "fig_accuracy",
            // v4: headroom above the points for the legend (v2, v3: trials never committed).
            4,
            "error against cost in time (log–log) per knob, with the Pareto front",
            |c: &Config| figures::FigAccuracyParams {
                figures: c.paper.figures.clone(),
            },
            fig_accuracy,
        )
        .deps(&["accuracy"]),
    );
    Ok(stages)
}

/// What the study reads: every run it compares (by axis), the spin-up's B and kick, and the
/// analytic knobs with their timing.
#[derive(Clone, Serialize, Deserialize)]
pub(crate) struct StudyParams {
    bridge_system: String,
    bridge_runs: Vec<AccRun>,
    bridge_spread: Vec<AccRun>,
    pile_runs: Vec<AccRun>,
    pile_spread: Vec<AccRun>,
    pile_bond_number: f64,
    pile_kick_over_omega_sph: f64,
    analytic: crate::accuracy::config::AccuracyAnalytic,
    timing: crate::accuracy::config::AccuracyTiming,
    size_distribution: SizeParams,
}

#[derive(Clone, Serialize, Deserialize)]
pub(crate) struct SizeParams {
    largest_radius_m: f64,
    smallest_radii_m: Vec<f64>,
}

/// A run's headline numbers (null where it could not measure one).
pub(crate) fn quantities(input: &StageInput, r: &AccRun, bridge: bool) -> Result<Quantities> {
    let prep: Value = input.upstream_json(&r.prep, "values.json")?;
    let mut q = BTreeMap::new();
    if bridge {
        let pull = crate::bridges::aggregate::pull_values(input, &r.run)?;
        for name in BRIDGE_QUANTITIES {
            q.insert(name.to_string(), pull.quantity(name));
        }
    } else {
        let run: Value = input.upstream_json(&r.run, "values.json")?;
        for (name, which, ptr) in PILE_QUANTITIES {
            let v = match which {
                Prep::Prep => &prep,
                Prep::Run => &run,
            };
            q.insert(name.to_string(), v.pointer(ptr).and_then(Value::as_f64));
        }
    }
    Ok(q)
}

/// Steps the preparation took (deterministic: the cost in work, whatever the machine).
pub(crate) fn prep_steps(input: &StageInput, r: &AccRun) -> Option<u64> {
    input
        .upstream_json::<Value>(&r.prep, "values.json")
        .ok()?
        .get("steps")?
        .as_u64()
}

/// Whether two runs computed the same physics bit for bit: the same preparation report and end
/// state (its `params`, which name the knob, left out) and the same measuring outputs.
pub(crate) fn same_physics(input: &StageInput, a: &AccRun, b: &AccRun) -> bool {
    let file = |id: &str, f: &str| input.upstream_file(id, f).ok();
    let state = |id: &str| -> Option<Value> {
        let mut v: Value = serde_json::from_slice(file(id, "state.json")?).ok()?;
        v.as_object_mut()?.remove("params");
        Some(v)
    };
    let (sa, sb) = (state(&a.prep), state(&b.prep));
    sa.is_some()
        && sa == sb
        && ["values.json", "record.json"]
            .iter()
            .all(|f| file(&a.run, f).is_some() && file(&a.run, f) == file(&b.run, f))
        && file(&a.prep, "values.json") == file(&b.prep, "values.json")
}

/// Relative spread of each quantity over the spread runs: sd / |mean|.
pub(crate) fn spread(rows: &[Quantities]) -> BTreeMap<String, SeedSpread> {
    let mut out = BTreeMap::new();
    let Some(first) = rows.first() else {
        return out;
    };
    for name in first.keys() {
        let xs: Vec<f64> = rows.iter().filter_map(|r| r[name]).collect();
        let s = crate::stats::Sample::of(&xs);
        let rel = match (s.mean(), s.sd()) {
            (Some(m), Some(sd)) if m != 0.0 => Some(sd / m.abs()),
            _ => None,
        };
        out.insert(
            name.clone(),
            SeedSpread {
                n: xs.len(),
                mean: s.mean(),
                sd: s.sd(),
                relative_sd: rel,
            },
        );
    }
    out
}

/// The rows of one study: per run its numbers, and per axis its errors against the axis's finest.
pub(crate) fn study(
    input: &StageInput,
    runs: &[AccRun],
    spread_runs: &[AccRun],
    bridge: bool,
    timing: &crate::accuracy::config::AccuracyTiming,
) -> Result<(Study, Value)> {
    let mut q = vec![];
    for r in runs {
        q.push(quantities(input, r, bridge)?);
    }
    let sq: Vec<_> = spread_runs
        .iter()
        .map(|r| quantities(input, r, bridge))
        .collect::<Result<_>>()?;
    let spread = spread(&sq);
    let base = runs
        .iter()
        .position(|r| r.axis != "seed")
        .context("no base run")?;
    let mut rows = vec![];
    let mut timing_rows = vec![];
    let wall = |r: &AccRun| -> Option<f64> {
        Some(input.upstream_elapsed_s.get(&r.prep)? + input.upstream_elapsed_s.get(&r.run)?)
    };
    let base_wall = wall(&runs[base]);
    let base_steps = prep_steps(input, &runs[base]);
    let costs = same_run_costs(input, runs, bridge, timing)?;
    let base_cost = costs[base].cost_s;
    let mut axes: Vec<&str> = vec![];
    for r in runs {
        if !axes.contains(&r.axis.as_str()) {
            axes.push(&r.axis);
        }
    }
    for axis in axes {
        let idx: Vec<usize> = (0..runs.len()).filter(|&i| runs[i].axis == axis).collect();
        // The finest; ties go to the earlier (the base comes first on every axis).
        let reference = idx.iter().copied().fold(idx[0], |best, i| {
            if runs[i].fineness > runs[best].fineness {
                i
            } else {
                best
            }
        });
        for &i in &idx {
            let r = &runs[i];
            let mut err = BTreeMap::new();
            let mut over = vec![];
            for (name, v) in &q[i] {
                let e = match (v, q[reference][name]) {
                    // A body of other size has another bulk radius by construction (∝ N^⅓):
                    // not an error of the small body, so not on its axis.
                    _ if axis == "n_boulders" && name == "bulk_radius_m" => None,
                    (Some(x), Some(rf)) if rf != 0.0 => Some((x - rf).abs() / rf.abs()),
                    (Some(x), Some(rf)) if rf == 0.0 && *x == 0.0 => Some(0.0),
                    _ => None,
                };
                let rel_sd = spread.get(name).and_then(|s| s.relative_sd);
                let o = match (e, rel_sd) {
                    (Some(e), Some(s)) if s > 0.0 => Some(e / s),
                    _ => None,
                };
                if let Some(o) = o {
                    over.push(o);
                }
                err.insert(
                    name.clone(),
                    QuantityError {
                        relative_error: e,
                        over_spread: o,
                    },
                );
            }
            let rms = if over.is_empty() {
                None
            } else {
                Some((over.iter().map(|o| o * o).sum::<f64>() / over.len() as f64).sqrt())
            };
            let identical = r.prep == runs[base].prep && r.run == runs[base].run
                || same_physics(input, r, &runs[base]);
            let steps = prep_steps(input, r);
            let settled = input
                .upstream_json::<Value>(&r.prep, "values.json")
                .ok()
                .and_then(|v| v["settled"].as_bool());
            rows.push(StudyRow {
                axis: axis.to_string(),
                label: r.label.clone(),
                value: r.value.clone(),
                settled,
                is_reference: i == reference,
                is_profile: r.label == runs[base].label,
                stages: [r.prep.clone(), r.run.clone()],
                values: q[i].clone(),
                errors: err,
                rms_error_over_spread: rms,
                identical_to_profile_run: identical,
                prep_steps: steps,
                steps_over_profile: match (steps, base_steps) {
                    (Some(s), Some(b)) if b > 0 => Some(s as f64 / b as f64),
                    _ => None,
                },
            });
            let w = wall(r);
            let c = &costs[i];
            timing_rows.push(json!({
                "axis": axis, "label": r.label,
                "cost_s": c.cost_s,
                "cost_over_profile": match (c.cost_s, base_cost) { (Some(x), Some(b)) if b > 0.0 => Some(x / b), _ => None },
                "s_per_step": c.s_per_step, "timed_steps": c.timed_steps, "total_steps": c.total_steps,
                "recorded_wall_s": w,
                "recorded_wall_over_profile": match (w, base_wall) { (Some(w), Some(b)) if b > 0.0 => Some(w / b), _ => None },
            }));
        }
    }
    let spread_rows: Vec<SpreadRun> = spread_runs
        .iter()
        .zip(&sq)
        .map(|(r, v)| SpreadRun {
            label: r.label.clone(),
            stages: [r.prep.clone(), r.run.clone()],
            values: v.clone(),
        })
        .collect();
    Ok((
        Study {
            rows,
            spread,
            spread_runs: spread_rows,
        },
        Value::Array(timing_rows),
    ))
}

/// One run's cost, measured in this process (see `[accuracy.timing]`).
pub(crate) struct Cost {
    s_per_step: Option<f64>,
    timed_steps: Option<u64>,
    /// Preparation and measuring steps (deterministic).
    total_steps: Option<u64>,
    /// `total_steps` × `s_per_step`.
    cost_s: Option<f64>,
}

/// The measuring stage's step count: its end time over its step (both in its `record.json`).
pub(crate) fn run_steps(input: &StageInput, r: &AccRun) -> Option<u64> {
    #[derive(Deserialize)]
    struct End {
        end_time_s: f64,
        dt_s: f64,
    }
    let e: End = serde_json::from_slice(input.upstream_file(&r.run, "record.json").ok()?).ok()?;
    (e.dt_s > 0.0).then(|| (e.end_time_s / e.dt_s).round() as u64)
}

/// Every run's cost from the same process: each run's own end state (the settled packing or the
/// formed aggregate) rebuilt with its own settings and stepped, the runs in turn, forwards then
/// backwards, `repeats` times; the median time per step, times the run's steps. A run that
/// shares both stages with an earlier one is timed once. Only `timing.json` carries the result.
pub(crate) fn same_run_costs(
    input: &StageInput,
    runs: &[AccRun],
    bridge: bool,
    timing: &crate::accuracy::config::AccuracyTiming,
) -> Result<Vec<Cost>> {
    enum Timed {
        Bridge(rubble_experiments::bridge::SettledState, f64),
        Pile(rubble_experiments::rubble_pile::Aggregate, f64),
    }
    #[derive(Deserialize)]
    struct Cs {
        cs: f64,
    }
    #[derive(Deserialize)]
    struct Bond {
        bond_number: f64,
    }
    // One entry per distinct (prep, run).
    let mut distinct: Vec<(&str, &str)> = vec![];
    let slot: Vec<usize> = runs
        .iter()
        .map(|r| {
            let key = (r.prep.as_str(), r.run.as_str());
            distinct.iter().position(|k| *k == key).unwrap_or_else(|| {
                distinct.push(key);
                distinct.len() - 1
            })
        })
        .collect();
    let mut states = vec![];
    for (prep, run) in &distinct {
        let state = input.upstream_file(prep, "state.json")?;
        states.push(if bridge {
            let cs: Cs = serde_json::from_slice(input.upstream_file(run, "record.json")?)
                .with_context(|| format!("`{run}`'s record.json has no cs"))?;
            Timed::Bridge(
                rubble_experiments::bridge::SettledState::from_json(std::str::from_utf8(state)?)?,
                cs.cs,
            )
        } else {
            let b: Bond = input.upstream_json(run, "values.json")?;
            Timed::Pile(serde_json::from_slice(state)?, b.bond_number)
        });
    }
    let mut per_step: Vec<Vec<f64>> = vec![vec![]; distinct.len()];
    let mut steps_timed = vec![0u64; distinct.len()];
    for rep in 0..timing.repeats {
        let order: Vec<usize> = if rep % 2 == 0 {
            (0..distinct.len()).collect()
        } else {
            (0..distinct.len()).rev().collect()
        };
        for k in order {
            let (n, s) = match &states[k] {
                Timed::Bridge(st, cs) => {
                    rubble_experiments::bridge::time_steps(st, *cs, timing.min_steps)?
                }
                Timed::Pile(a, b) => {
                    rubble_experiments::rubble_pile::time_steps(a, *b, timing.min_steps)?
                }
            };
            steps_timed[k] = n;
            per_step[k].push(s / n as f64);
        }
    }
    Ok(runs
        .iter()
        .zip(&slot)
        .map(|(r, &k)| {
            let mut t = per_step[k].clone();
            t.sort_by(f64::total_cmp);
            let s_per_step = t.get(t.len() / 2).copied();
            let total = match (prep_steps(input, r), run_steps(input, r)) {
                (Some(a), Some(b)) => Some(a + b),
                _ => None,
            };
            Cost {
                s_per_step,
                timed_steps: Some(steps_timed[k]),
                total_steps: total,
                cost_s: match (total, s_per_step) {
                    (Some(n), Some(s)) => Some(n as f64 * s),
                    _ => None,
                },
            }
        })
        .collect())
}

/// Median wall time of `calls` evaluations of `f`, over 5 repeats \[s per call\].
pub(crate) fn time_per_call(calls: usize, mut f: impl FnMut() -> f64) -> f64 {
    let mut t = vec![];
    let mut sink = 0.0;
    for _ in 0..5 {
        let t0 = Instant::now();
        for _ in 0..calls {
            sink += f();
        }
        t.push(t0.elapsed().as_secs_f64() / calls as f64);
    }
    std::hint::black_box(sink);
    t.sort_by(f64::total_cmp);
    t[2]
}

/// The analytic side: errors (deterministic) and times per call (measured here, in one process).
pub(crate) fn analytic(
    p: &crate::accuracy::config::AccuracyAnalytic,
    sd: &SizeParams,
) -> Result<(AnalyticStudy, Value)> {
    let [a, b, c] = p.ellipsoid_axes_m;
    let e = Ellipsoid::new(a, b, c)?;
    let exact = e.index_symbols_with_tolerance(RD_TOLERANCE);
    let mut rd_rows = vec![];
    let mut rd_time = vec![];
    let mut tols = p.rd_tolerances.clone();
    if !tols.contains(&RD_TOLERANCE) {
        tols.push(RD_TOLERANCE);
    }
    tols.sort_by(|x, y| y.total_cmp(x));
    let t_ref = time_per_call(p.timing_calls, || {
        e.index_symbols_with_tolerance(RD_TOLERANCE)[0]
    });
    for &tol in &tols {
        let v = e.index_symbols_with_tolerance(tol);
        let err = (0..3)
            .map(|i| ((v[i] - exact[i]) / exact[i]).abs())
            .fold(0.0, f64::max);
        let sum_err = ((v[0] + v[1] + v[2]) - 2.0).abs() / 2.0;
        rd_rows.push(RdRow {
            tolerance: tol,
            index_symbols: v,
            max_relative_error: err,
            sum_minus_two_over_two: sum_err,
            is_reference: tol == RD_TOLERANCE,
        });
        let t = time_per_call(p.timing_calls, || e.index_symbols_with_tolerance(tol)[0]);
        rd_time.push(json!({"tolerance": tol, "s_per_call": t, "time_over_reference": t / t_ref}));
    }
    // The Appendix's mean radius by log-Simpson quadrature against its closed form.
    let mut q_rows = vec![];
    let mut q_time = vec![];
    for &r0 in &sd.smallest_radii_m {
        let d = rubble_analytic::size_distribution::CubicDistribution::new(
            r0,
            sd.largest_radius_m,
            1.0,
        )?;
        let closed = d.mean_radius_m();
        // log-Simpson's exp(ln r) can land a rounding outside [r0, r1]: clamp it back in.
        let n_of = |r: f64| {
            d.number_density(r.clamp(d.min_radius_m, d.max_radius_m))
                .unwrap_or(f64::NAN)
        };
        let mean = |n: usize| {
            let lo = d.min_radius_m;
            let hi = d.max_radius_m;
            rubble_analytic::quadrature::log_simpson(|r| r * n_of(r), lo, hi, n)
                / rubble_analytic::quadrature::log_simpson(n_of, lo, hi, n)
        };
        for &n in &p.simpson_intervals {
            let v = mean(n);
            q_rows.push(QuadratureRow {
                smallest_radius_m: r0,
                intervals: n,
                mean_radius_m: v,
                closed_form_m: closed,
                relative_error: ((v - closed) / closed).abs(),
            });
            let calls = (p.timing_calls / n.max(1)).max(1);
            q_time.push(json!({"smallest_radius_m": r0, "intervals": n,
                               "s_per_evaluation": time_per_call(calls, || mean(n))}));
        }
    }
    Ok((
        AnalyticStudy {
            rd: RdStudy {
                ellipsoid_axes_m: p.ellipsoid_axes_m,
                rows: rd_rows,
            },
            quadrature: QuadratureStudy { rows: q_rows },
        },
        json!({"rd": rd_time, "quadrature": q_time}),
    ))
}

pub(crate) fn accuracy_stage(input: &StageInput, p: StudyParams) -> Result<Outputs> {
    let mut timing = json!({});
    let mut bridge = None;
    if !p.bridge_runs.is_empty() {
        let (v, t) = study(input, &p.bridge_runs, &p.bridge_spread, true, &p.timing)?;
        bridge = Some(v);
        timing["bridge"] = t;
    }
    let mut pile = None;
    if !p.pile_runs.is_empty() {
        let (v, t) = study(input, &p.pile_runs, &p.pile_spread, false, &p.timing)?;
        pile = Some(v);
        timing["pile"] = t;
    }
    let (analytic, t) = analytic(&p.analytic, &p.size_distribution)?;
    timing["analytic"] = t;
    let mut out = crate::output::values_output(&AccuracyValues {
        bridge_system: p.bridge_system.clone(),
        pile_bond_number: p.pile_bond_number,
        pile_failure_spin_resolution_over_omega_sph: p.pile_kick_over_omega_sph,
        bridge,
        pile,
        analytic,
    });
    let mut t = serde_json::to_vec_pretty(&timing)?;
    t.push(b'\n');
    out.insert("timing.json".into(), t);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::figures::pareto_front;
    use super::*;

    #[test]
    fn the_pareto_front_keeps_only_undominated_points() {
        let pts = [
            (1.0, 5.0),
            (2.0, 1.0),
            (3.0, 2.0),
            (0.5, 9.0),
            (4.0, 0.5),
            (2.0, 3.0),
        ];
        assert_eq!(
            pareto_front(&pts),
            vec![(0.5, 9.0), (1.0, 5.0), (2.0, 1.0), (4.0, 0.5)]
        );
        assert!(pareto_front(&[(f64::NAN, 1.0)]).is_empty());
    }

    fn config(profile: &str) -> Config {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .unwrap()
            .to_path_buf();
        Config::load(&root, profile).unwrap()
    }

    #[test]
    fn runs_equal_to_existing_stages_are_those_stages() {
        for profile in ["quick", "paper"] {
            let c = config(profile);
            let mut st = bridges::stages(&c).unwrap();
            st.extend(rubble_pile::stages(&c));
            let (bruns, bspread, pruns, _, _) = plan(&c, &st).unwrap();
            let study = stages(&c, &st).unwrap();
            let in_dag = |id: &str| st.iter().chain(&study).any(|s| s.id == id);
            let sys = &c.profile.bridges.gravity_check.system;
            let s = c.profile.accuracy.bridge.seed;
            let base = bruns.iter().find(|r| r.label == "base").unwrap();
            assert_eq!(base.prep, format!("settle.{sys}.cs1.s{s}"), "{profile}");
            assert_eq!(base.run, format!("pull.{sys}.cs1.s{s}"), "{profile}");
            // The exact-gravity point is the gravity check's reference run.
            let exact = bruns
                .iter()
                .find(|r| r.axis == "gravity" && r.fineness == 1.0)
                .unwrap();
            assert_eq!(
                exact.prep,
                format!("settle.{sys}.cs1.s{s}.gref"),
                "{profile}"
            );
            assert_eq!(bspread.len(), c.profile.bridges.gravity_check.seeds.len());
            // Every run's stages are in the DAG.
            for r in bruns.iter().chain(&pruns) {
                assert!(in_dag(&r.prep) && in_dag(&r.run), "{}", r.label);
            }
        }
        // The quick aggregate is the quick profile's own seed-1 spin-up at the study's B.
        let c = config("quick");
        let mut st = bridges::stages(&c).unwrap();
        st.extend(rubble_pile::stages(&c));
        let (_, _, pruns, _, _) = plan(&c, &st).unwrap();
        let base = pruns.iter().find(|r| r.label == "base").unwrap();
        assert_eq!(base.prep, "aggregate.s1");
    }

    /// The hold axis changes only the spin-up: it shares the base run's aggregate (the profile's
    /// or the study's own) and its spin parameters differ from the base's by hold_s alone.
    #[test]
    fn a_longer_hold_spins_up_the_base_aggregate() {
        for profile in ["quick", "paper"] {
            let c = config(profile);
            let mut st = bridges::stages(&c).unwrap();
            st.extend(rubble_pile::stages(&c));
            let (_, _, pruns, _, _) = plan(&c, &st).unwrap();
            let base = pruns.iter().find(|r| r.label == "base").unwrap();
            let f = c.profile.accuracy.pile.hold_factors[0];
            let hold = pruns
                .iter()
                .find(|r| r.axis == "hold_s" && r.label != "base")
                .unwrap_or_else(|| panic!("{profile}: no hold run"));
            assert_eq!(hold.prep, base.prep, "{profile}");
            assert_ne!(hold.run, base.run, "{profile}");
            let k = PileKnobs {
                hold_factor: Some(f),
                ..Default::default()
            };
            let (a0, s0) = pile_params(&c, &PileKnobs::default());
            let (a1, mut s1) = pile_params(&c, &k);
            assert_eq!(a0, a1);
            let h0 = s0["spin"]["hold_s"].as_f64().unwrap();
            assert_eq!(s1["spin"]["hold_s"].as_f64(), Some(h0 * f));
            s1["spin"]["hold_s"] = json!(h0);
            assert_eq!(s0, s1);
        }
    }

    #[test]
    fn a_knob_changes_exactly_its_parameter() {
        let c = config("paper");
        let (s0, p0) = bridge_params(&c, &BridgeKnobs::default(), 1).unwrap();
        let k = BridgeKnobs {
            steps_per_contact: Some(100.0),
            ..Default::default()
        };
        let (s1, p1) = bridge_params(&c, &k, 1).unwrap();
        assert_eq!(p0, p1);
        let mut s = s0.clone();
        s["contact"]["steps_per_contact"] = json!(100.0);
        assert_eq!(s, s1);
        let k = BridgeKnobs {
            kn_factor: Some(2.0),
            ..Default::default()
        };
        let (s2, _) = bridge_params(&c, &k, 1).unwrap();
        assert_eq!(
            s2["contact"]["kn_n_m"],
            json!(s0["contact"]["kn_n_m"].as_f64().unwrap() * 2.0)
        );
        assert_eq!(
            s2["contact"]["kt_n_m"],
            json!(s0["contact"]["kt_n_m"].as_f64().unwrap() * 2.0)
        );
    }
}
