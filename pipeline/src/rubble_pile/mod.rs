//! The rubble pile of §4.4.2: `aggregate.s<seed>` forms one self-gravitating aggregate per seed;
//! `spinup.B<b>.s<seed>` spins it up at Bond number b; `repose.s<seed>` measures the boulders'
//! angle of repose (the bulk friction angle); `rubble_pile` gathers them (the bodies'
//! shapes and reference weights, Table 1 from the simulated body, the failure spin and mode per
//! B, the Drucker–Prager limits beside them, the paper's claims tested); `fig_rubble_pile` draws
//! Fig. 11 and the failure spins beside the limits.

pub mod config;
pub mod figures;
pub mod report;
pub mod stages;
pub mod values;

use crate::config::Config;
use rubble_dag::Stage;
use stages::*;

/// The stages of the profile's `[rubble_pile]` (none when it is disabled).
pub fn stages(config: &Config) -> Vec<Stage<Config>> {
    let rp = &config.profile.rubble_pile;
    if !rp.enabled {
        return vec![];
    }
    let mut stages = vec![];
    let mut all = vec![];
    for &seed in &rp.seeds {
        let aid = aggregate_id(seed);
        stages.push(Stage::typed(
            aid.clone(),
            AGGREGATE_VERSION,
            format!("§4.4.2: form aggregate {seed} (collapse, settle to E_r)"),
            move |c: &Config| {
                let r = &c.profile.rubble_pile;
                AggregateParams {
                    seed,
                    aggregate: r.aggregate.clone(),
                    contact: r.contact,
                    gravity: r.gravity,
                    form: r.form.clone(),
                }
            },
            aggregate_stage,
        ));
        all.push(aid.clone());
        let rid = repose_id(seed);
        stages.push(Stage::typed(
            rid.clone(),
            REPOSE_VERSION,
            format!("§4.4.2: angle of repose of the boulders, column {seed}"),
            move |c: &Config| {
                let r = &c.profile.rubble_pile;
                ReposeParams {
                    seed,
                    aggregate: r.aggregate.clone(),
                    contact: r.contact,
                    repose: r.repose.clone(),
                    settle: r.repose_settle.clone(),
                }
            },
            repose_stage,
        ));
        all.push(rid);
        for &b in &rp.bond_numbers {
            let sid = spinup_id(b, seed);
            stages.push(
                Stage::typed(
                    sid.clone(),
                    SPINUP_VERSION,
                    format!("§4.4.2: spin aggregate {seed} up to failure at B = {b}"),
                    move |c: &Config| SpinParams {
                        bond_number: b,
                        spin: c.profile.rubble_pile.spin.clone(),
                    },
                    spin_stage,
                )
                .deps(std::slice::from_ref(&aid)),
            );
            all.push(sid);
        }
    }
    let mut summary = Stage::typed(
        "rubble_pile",
        // v2: the spread of the holds' relaxation ratios (smallest, median, largest). v3: the
        // failure modes from the bond network. v4: Holsapple's full Drucker–Prager limit.
        // v5: and at the boulders' measured angle of repose.
        5,
        "§4.4.2: aggregates, Table 1 from the body, failure spins and modes, Drucker–Prager",
        |c: &Config| {
            let r = &c.profile.rubble_pile;
            SummaryParams {
                seeds: r.seeds.clone(),
                bond_numbers: r.bond_numbers.clone(),
                step_over_omega_sph: r.spin.step_over_omega_sph,
                failure_mode: r.failure_mode.clone(),
                mu: r.contact.mu,
                table1_bond_numbers: c.paper.table1.bond_numbers.clone(),
                table1_boulder_radius_m: c.paper.table1.boulder_radius_m,
                table1_boulder_weight_n: c.paper.table1.boulder_weight_n,
                s_yy_n_per_m: c.paper.strength.s_yy_n_per_m,
            }
        },
        summary_stage,
    )
    .deps(&all);
    if config.profile.bridges.enabled {
        summary = summary.optional_deps(&["bridges"]);
    }
    stages.push(summary);
    let fig_deps: Vec<String> = std::iter::once("rubble_pile".to_string())
        .chain(
            rp.seeds
                .first()
                .into_iter()
                .flat_map(|&s| rp.bond_numbers.iter().map(move |&b| spinup_id(b, s))),
        )
        .collect();
    stages.push(
        Stage::typed(
            "fig_rubble_pile",
            // v2: the bond network at failure, one picture per B. v3: the full limit at the
            // repose angle; one legend entry for the B > 0 medians.
            3,
            "Fig. 11: spin histories for every B; failure spins beside the Drucker–Prager limits",
            |c: &Config| figures::FigPileParams {
                figures: c.paper.figures.clone(),
                seed: c.profile.rubble_pile.seeds.first().copied(),
            },
            figures::fig_rubble_pile,
        )
        .deps(&fig_deps),
    );
    stages
}
