//! The granular-bridge experiments (§4.1–4.3) as stages: one `settle.<run>` and one `pull.<run>`
//! per (system, C_s, seed) named in the profile, then `bridges` (ensembles, cohesion scaling,
//! grain-size sweep, correction factors) and `fig_bridges` (Figs. 3–8).

pub mod aggregate;
pub mod config;
pub mod figures;
pub mod report;
pub mod runs;
pub mod stages;
pub mod values;

use crate::config::Config;
use crate::protocol::protocol_stage;
use aggregate::aggregate_stage;
use anyhow::{bail, Context, Result};
use figures::figure_stage;
use rubble_dag::Stage;
use runs::{protocol_runs, runs, system_for, PullChange, Run, Variant};
use stages::*;

/// The settle and pull stages of every run, plus the aggregate and figure stages.
pub fn stages(config: &Config) -> Result<Vec<Stage<Config>>> {
    let b = &config.profile.bridges;
    let mut stages = vec![];
    if !b.enabled {
        return Ok(stages);
    }
    let mut pulls = vec![];
    let mut settles = std::collections::BTreeSet::new();
    let mut pull_ids = std::collections::BTreeSet::new();
    // Adds a run's settle (once per packing) and pull (once per run) stages; returns the pull id.
    let mut add_run = |run: Run, stages: &mut Vec<Stage<Config>>| -> Result<String> {
        let id = run.id();
        let settled = run.settled_as();
        let settle_id = format!("settle.{}", settled.id());
        let pull_id = format!("pull.{id}");
        if settles.insert(settle_id.clone()) {
            let sid = settled.id();
            if settled.variant == Variant::DryRelaxed {
                // The relaxation starts from the non-cohesive control's settled packing.
                let dry_id = format!(
                    "settle.{}",
                    Run::new(&settled.system, 0.0, false, settled.seed).id()
                );
                if !settles.contains(&dry_id) {
                    bail!(
                        "{}: [bridges.protocol] reading dry_relaxed of {sid} needs the control's packing `{dry_id}`: the protocol system must be the control system and its seeds among [bridges] seeds",
                        config.profile_path.display()
                    );
                }
                stages.push(
                    Stage::typed(
                        settle_id.clone(),
                        SETTLE_VERSION,
                        format!("{sid}: the dry packing with cohesion on, relaxed until E_r < threshold"),
                        move |c: &Config| RelaxParams {
                            cs: settled.cs,
                            settle: c.profile.bridges.settle.clone(),
                        },
                        relax_stage,
                    )
                    .deps(&[dry_id]),
                );
            } else {
                let system = system_for(b, &settled).with_context(|| {
                    format!(
                        "{}: [bridges] run {}",
                        config.profile_path.display(),
                        settled.id()
                    )
                })?;
                // A cohesion-ramp run settles with the ramp in its settle options.
                let ramp = match settled.variant {
                    Variant::CohesionRamp(t) => t,
                    _ => 0.0,
                };
                stages.push(Stage::typed(
                    settle_id.clone(),
                    SETTLE_VERSION,
                    format!("§4.1: settle {sid} until E_r < threshold"),
                    move |c: &Config| {
                        let mut settle = c.profile.bridges.settle.clone();
                        settle.cohesion_ramp_s = ramp;
                        SettleParams {
                            system: system.clone(),
                            contact: settled.contact(&c.profile.bridges),
                            settle,
                        }
                    },
                    settle_stage,
                ));
            }
        }
        if !pull_ids.insert(pull_id.clone()) {
            return Ok(pull_id);
        }
        let cs = if run.cohesive { run.cs } else { 0.0 };
        // A pull that changes a parameter of its settled packing or of the protocol says so;
        // the others carry no such key, so their cache keys do not depend on the option existing.
        let mu = match run.variant {
            Variant::Mu(m) => Some(m),
            _ => None,
        };
        let change = run.variant.pull_change();
        let ramp = match change {
            Some(PullChange::SlowRamp(f)) => Some(f),
            _ => None,
        };
        let linear = change == Some(PullChange::LinearRamp);
        let repulsive = change == Some(PullChange::RepulsiveCap);
        stages.push(
            Stage::typed(
                pull_id.clone(),
                PULL_VERSION,
                format!("§4.1: pull {id} apart (hold 5 s, +10 % every 5 s)"),
                move |c: &Config| {
                    let mut pull = c.profile.bridges.pull.clone();
                    if linear {
                        pull.ramp = rubble_experiments::bridge::Ramp::Linear;
                    }
                    PullParams {
                        cs,
                        pull,
                        analysis: c.profile.bridges.analysis,
                        mu,
                        ramp_interval_factor: ramp,
                        friction_cap: repulsive.then_some(rubble_dem::FrictionCap::Repulsive),
                    }
                },
                pull_stage,
            )
            .deps(&[settle_id]),
        );
        Ok(pull_id)
    };
    for run in runs(b) {
        let id = add_run(run, &mut stages)?;
        pulls.push(id);
    }
    let mut protocol_deps = vec![];
    if b.protocol.enabled {
        for (_, run) in protocol_runs(&b.protocol) {
            protocol_deps.push(add_run(run, &mut stages)?);
        }
    }
    let continued = crate::protocol::settle_length::stages(config, &settles)?;
    let pull_deps = pulls.clone();
    stages.push(
        Stage::typed(
            "bridges",
            // v2: sensitivity, gravity check, pooled correction factors, min/max.
            // v3: preparation check.
            // v4: the gravity check also compares `[bridges.gravity_large]` with the reference.
            // v5: and gives each shift over its standard error.
            // v6: both readings of "yield". v7: the factor product in the printed s_yy's convention.
            // v8: radius and stresses at the mid-plane section (`BridgeSection`).
            8,
            "§4.2–4.3: ensembles, layer independence, C_s scaling, 1/r̄ law, correction factors",
            aggregate::AggParams::of,
            aggregate_stage,
        )
        .deps(&pull_deps),
    );
    if b.protocol.enabled {
        protocol_deps.sort();
        protocol_deps.dedup();
        stages.push(
            Stage::typed(
                "protocol",
                // v2: radius and stresses at the mid-plane section.
                2,
                "one reading of the paper's unstated set-up per row, L1 2–3 over seeds",
                |c: &Config| crate::protocol::ProtocolParams {
                    protocol: c.profile.bridges.protocol.clone(),
                },
                protocol_stage,
            )
            .deps(&protocol_deps),
        );
    }
    stages.extend(continued);
    stages.extend(figure_stage(config));
    Ok(stages)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stages_of(profile: &str) -> Vec<Stage<Config>> {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let config = Config::load(&root, profile).expect("the shipped profile loads");
        stages(&config).unwrap()
    }

    /// A dry-settled run starts from the non-cohesive control's own settle stage: one settling
    /// per packing, and the preparation check compares two pulls of one packing.
    #[test]
    fn a_dry_settled_pull_starts_from_the_controls_settle_stage() {
        for profile in ["quick", "paper"] {
            let st = stages_of(profile);
            let dry_pulls: Vec<_> = st.iter().filter(|s| s.id.ends_with(".drysettle")).collect();
            assert!(
                !dry_pulls.is_empty(),
                "{profile}: no preparation-check runs"
            );
            for p in dry_pulls {
                assert!(p.id.starts_with("pull."), "{}", p.id);
                let seed = p.id.rsplit('.').nth(1).unwrap(); // "s1"
                assert_eq!(p.deps, [format!("settle.L1_2-3.dry.{seed}")], "{}", p.id);
            }
            let mut ids: Vec<_> = st.iter().map(|s| s.id.as_str()).collect();
            let n = ids.len();
            ids.sort();
            ids.dedup();
            assert_eq!(ids.len(), n, "{profile}: a stage id is declared twice");
            for s in &st {
                if s.id.starts_with("pull.") {
                    assert!(
                        st.iter().any(|t| t.id == s.deps[0]),
                        "{} lacks {}",
                        s.id,
                        s.deps[0]
                    );
                }
            }
        }
    }

    /// `[bridges.gravity_large]` applies from its `min_grains` up and to the gravity check's
    /// `.glarge` runs; every other run keeps `[bridges.gravity]` (so its cache key is unchanged).
    #[test]
    fn large_systems_and_glarge_runs_use_the_large_gravity() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        for profile in ["quick", "paper"] {
            let config = Config::load(&root, profile).unwrap();
            let b = &config.profile.bridges;
            let large = b
                .gravity_large
                .expect("both profiles set gravity_large")
                .settings();
            assert_ne!(
                large, b.gravity,
                "{profile}: the large mode is the same as the default"
            );
            let gravity = |run: Run| system_for(b, &run).unwrap().gravity;
            let l1 = Run::new("L1_2-3", 1.0, true, 1);
            let l4 = Run::new("L4_2-3", 1.0, true, 1);
            assert_eq!(gravity(l1.clone()), b.gravity, "{profile}: L1 2–3");
            assert_eq!(gravity(l4.clone()), large, "{profile}: L4 2–3");
            assert_eq!(gravity(l1.clone().with(Variant::LargeGravity)), large);
            assert_eq!(
                gravity(l4.with(Variant::ReferenceGravity)),
                b.gravity_check.reference
            );
            let check = &b.gravity_check;
            let glarge: Vec<_> = runs(b)
                .into_iter()
                .filter(|r| r.variant == Variant::LargeGravity)
                .collect();
            assert_eq!(glarge.len(), check.seeds.len(), "{profile}");
            assert!(glarge
                .iter()
                .all(|r| r.system == check.system && r.id().ends_with(".glarge")));
        }
    }

    /// The cohesion-scaling pulls of a seed start from that seed's C_s = 1 settle stage.
    #[test]
    fn cohesion_scaling_pulls_share_the_systems_settled_packing() {
        for profile in ["quick", "paper"] {
            let st = stages_of(profile);
            for cs in ["0.25", "0.5", "0.75", "1", "10"] {
                let p = st
                    .iter()
                    .find(|s| s.id == format!("pull.L2_2-3.cs{cs}.s1"))
                    .unwrap_or_else(|| panic!("{profile}: no C_s = {cs} pull"));
                assert_eq!(p.deps, ["settle.L2_2-3.cs1.s1"], "{profile}: {}", p.id);
            }
            assert!(
                !st.iter().any(|s| s.id.starts_with("settle.")
                    && s.id.contains(".cs")
                    && !s.id.contains(".cs1.")),
                "{profile}: a settle stage at C_s != 1"
            );
        }
    }

    /// A μ run pulls its seed's base packing with its own μ; no other pull names a μ, so their
    /// cache keys are what they were before μ became a pull parameter.
    #[test]
    fn mu_runs_pull_the_base_packing_with_their_own_mu() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        for profile in ["quick", "paper"] {
            let config = Config::load(&root, profile).unwrap();
            let st = stages(&config).unwrap();
            let sens = &config.profile.bridges.sensitivity;
            assert!(!sens.mu.is_empty(), "{profile}: no μ runs");
            assert!(
                !st.iter()
                    .any(|s| s.id.starts_with("settle.") && s.id.contains(".mu")),
                "{profile}: a μ run has a settle stage of its own"
            );
            for &m in &sens.mu {
                for &seed in &config.profile.bridges.seeds {
                    let id = format!("pull.{}.cs1.s{seed}.mu{m}", sens.system);
                    let p = st
                        .iter()
                        .find(|s| s.id == id)
                        .unwrap_or_else(|| panic!("{profile}: no {id}"));
                    assert_eq!(p.deps, [format!("settle.{}.cs1.s{seed}", sens.system)]);
                    assert_eq!((p.params)(&config)["mu"].as_f64(), Some(m), "{id}");
                }
            }
            for s in st
                .iter()
                .filter(|s| s.id.starts_with("pull.") && !s.id.contains(".mu"))
            {
                assert!((s.params)(&config).get("mu").is_none(), "{}", s.id);
            }
        }
    }

    /// The combinations pull the control's dry packing with exactly their one pull-side change;
    /// no other pull names a friction cap, so the other pulls keep their cache keys. (That every
    /// reading builds a run is `Variant::of_reading`'s exhaustive match.)
    #[test]
    fn combined_readings_pull_the_dry_packing_with_their_pull_change() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        for profile in ["quick", "paper"] {
            let config = Config::load(&root, profile).unwrap();
            let pr = &config.profile.bridges.protocol;
            let st = stages(&config).unwrap();
            let params = |id: &str| {
                let s = st
                    .iter()
                    .find(|s| s.id == id)
                    .unwrap_or_else(|| panic!("{profile}: no {id}"));
                assert_eq!(s.deps, ["settle.L1_2-3.dry.s1"], "{id}");
                (s.params)(&config)
            };
            let cap = params("pull.L1_2-3.cs1.s1.drysettle.caprep");
            assert_eq!(cap["friction_cap"], "repulsive");
            assert!(cap.get("ramp_interval_factor").is_none());
            assert_eq!(cap["pull"], params("pull.L1_2-3.cs1.s1.drysettle")["pull"]);
            let lin = params("pull.L1_2-3.cs1.s1.drysettle.linramp");
            assert_eq!(lin["pull"]["ramp"], "linear");
            assert!(lin.get("friction_cap").is_none());
            let f = pr.ramp_interval_factor;
            let slow = params(&format!("pull.L1_2-3.cs1.s1.drysettle.ramp{f}"));
            assert_eq!(slow["ramp_interval_factor"].as_f64(), Some(f));
            assert!(slow.get("friction_cap").is_none());
            for s in st
                .iter()
                .filter(|s| s.id.starts_with("pull.") && !s.id.ends_with(".caprep"))
            {
                assert!(
                    (s.params)(&config).get("friction_cap").is_none(),
                    "{}",
                    s.id
                );
            }
        }
    }

    /// The pull's C_s, not the settled packing's flag, decides the cohesion of a pull.
    #[test]
    fn the_pull_stage_carries_the_runs_cs() {
        let st = stages_of("quick");
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let config = Config::load(&root, "quick").unwrap();
        let cs = |id: &str| {
            let s = st.iter().find(|s| s.id == id).unwrap();
            (s.params)(&config)["cs"].as_f64().unwrap()
        };
        assert_eq!(cs("pull.L1_2-3.cs1.s1.drysettle"), 1.0);
        assert_eq!(cs("pull.L1_2-3.dry.s1"), 0.0);
    }
}
