//! The regolith pond of §4.4.1: `pond_settle.R<r>.s<seed>` prepares one pond per container radius
//! and seed; `pond_pull.R<r>.s<seed>` pulls its boulder out (and `….tau<f>` pulls the first pond
//! again with the e-folding time × f, the rate check); `pond` gathers them (detachment force per
//! container over the seeds, the rate check, the paper's 0.04 N and its ×6 over the L4 2–3 bridge,
//! and the effective-area model with the printed and our s_yy); `fig_pond` draws Figs. 9 and 10.

pub mod config;
pub mod figures;
pub mod report;
pub mod stages;
pub mod values;

use crate::config::Config;
use figures::fig_pond;
use rubble_dag::Stage;
use stages::*;

/// The stages of the profile's `[pond]` (none when it is disabled).
pub fn stages(config: &Config) -> Vec<Stage<Config>> {
    let pc = &config.profile.pond;
    if !pc.enabled {
        return vec![];
    }
    let mut stages = vec![];
    let mut pulls = vec![];
    for (k, &radius) in pc.container_radii_m.iter().enumerate() {
        for (j, &seed) in seeds_of(&pc.seeds, pc.check_seeds.as_deref(), k)
            .iter()
            .enumerate()
        {
            let sid = settle_id(radius, seed);
            stages.push(Stage::typed(
                sid.clone(),
                1,
                format!("§4.4.1: fill and settle pond {seed} in a {radius} m bowl"),
                move |c: &Config| {
                    let p = &c.profile.pond;
                    stages::SettleParams {
                        seed,
                        radius_m: radius,
                        spec: p.spec.clone(),
                        contact: p.contact,
                        prepare: p.prepare.clone(),
                    }
                },
                settle_stage,
            ));
            let mut factors = vec![1.0];
            if k == 0 && j == 0 && pc.rate_check_factor != 1.0 {
                factors.push(pc.rate_check_factor);
            }
            for f in factors {
                let id = pull_id(radius, seed, f);
                stages.push(
                    Stage::typed(
                        id.clone(),
                        1,
                        format!(
                            "§4.4.1: pull the boulder out of pond {seed} ({radius} m), τ × {f}"
                        ),
                        move |c: &Config| stages::PullParams {
                            rate_factor: f,
                            pull: c.profile.pond.pull.clone(),
                        },
                        pull_stage,
                    )
                    .deps(std::slice::from_ref(&sid)),
                );
                pulls.push(id);
            }
        }
    }
    let mut summary = Stage::typed(
        "pond",
        4, // v4: the L4 bridge's breaking force is the bridges' max tension; v3: no container verdict on onsets where both are pushed out; v2: the pond at zero net pull (the hold), read from each pull's record
        "§4.4.1: detachment force per container over the seeds, rate check, paper comparisons",
        |c: &Config| {
            let p = &c.profile.pond;
            stages::SummaryParams {
                seeds: p.seeds.clone(),
                // The check seeds matter only where there is a check container.
                check_seeds: p
                    .check_seeds
                    .clone()
                    .filter(|_| p.container_radii_m.len() > 1),
                container_radii_m: p.container_radii_m.clone(),
                rate_check_factor: p.rate_check_factor,
                mean_grain_radius_m: p.spec.mean_grain_radius_m(),
                s_yy_n_per_m: c.paper.strength.s_yy_n_per_m,
            }
        },
        summary_stage,
    )
    .deps(&pulls);
    let mut fig_optional = vec![];
    if config.profile.bridges.enabled {
        summary = summary.optional_deps(&["bridges"]);
        fig_optional.push(L4_BRIDGE_PULL);
    }
    stages.push(summary);
    let r0 = pc.container_radii_m[0];
    let mut fig_deps = vec!["pond".to_string(), settle_id(r0, pc.seeds[0])];
    fig_deps.extend(pc.seeds.iter().map(|&s| pull_id(r0, s, 1.0)));
    stages.push(
        Stage::typed(
            "fig_pond",
            2, // v2: one colour per seed in Fig. 10, its whole range drawn
            "Figs. 9–10: the pond in cross-section; net force against the boulder's rise",
            |c: &Config| {
                let p = &c.profile.pond;
                figures::FigPondParams {
                    figures: c.paper.figures.clone(),
                    radius_m: p.container_radii_m[0],
                    seeds: p.seeds.clone(),
                }
            },
            fig_pond,
        )
        .deps(&fig_deps)
        .optional_deps(&fig_optional),
    );
    stages
}

#[cfg(test)]
mod tests {
    use super::*;
    use rubble_experiments::pond::PullSample;

    /// `check_seeds` gives the containers after the first their own seeds (the paper profile's
    /// 0.7 m check runs one), and the first container keeps `seeds` and its rate check.
    #[test]
    fn the_check_container_runs_its_own_seeds() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .parent()
            .unwrap()
            .to_path_buf();
        let mut c = Config::load(&root, "paper").unwrap();
        c.profile.pond.container_radii_m = vec![0.6, 0.7];
        c.profile.pond.seeds = vec![1, 2, 3];
        c.profile.pond.check_seeds = Some(vec![4]);
        let ids: Vec<String> = stages(&c).iter().map(|s| s.id.clone()).collect();
        for want in [
            "pond_settle.R0.6.s1",
            "pond_settle.R0.6.s3",
            "pond_pull.R0.6.s1.tau2",
            "pond_settle.R0.7.s4",
            "pond_pull.R0.7.s4",
        ] {
            assert!(ids.iter().any(|i| i == want), "{want} missing from {ids:?}");
        }
        assert!(!ids.iter().any(|i| i.starts_with("pond_settle.R0.7.s1")));
        c.profile.pond.check_seeds = None;
        let ids: Vec<String> = stages(&c).iter().map(|s| s.id.clone()).collect();
        assert!(ids.iter().any(|i| i == "pond_pull.R0.7.s3"));
    }

    fn at(t_s: f64, delta_f_n: f64, regolith_tension_n: f64, rise_m: f64) -> PullSample {
        PullSample {
            t_s,
            delta_f_n,
            regolith_tension_n,
            rise_m,
            boulder_velocity_m_s: 0.0,
            boulder_tension_contacts: 0,
            boulder_compression_contacts: 0,
            grain_tension_contacts: 0,
            kinetic_energy_j: 0.0,
        }
    }

    /// Only the samples at Δf = 0 exactly count; the verdict needs the grains pushing up at every
    /// one of them and the boulder rising, and a hold with one pulling sample is not pushed out.
    #[test]
    fn the_hold_reads_newton_at_zero_net_pull() {
        let unload = at(19.0, -0.5, 3.0, 0.002);
        let ramp = at(26.0, 4e-4, 0.2, 0.009);
        let pushing = vec![
            unload,
            at(21.0, 0.0, -0.09, 0.004),
            at(25.0, 0.0, -0.06, 0.007),
            ramp,
        ];
        let h = zero_pull_hold(&pushing).unwrap();
        assert_eq!(h.samples, 2);
        assert!(h.pushed_out);
        assert!((h.rise_speed_m_s - 0.003 / 4.0).abs() < 1e-15);
        assert_eq!(h.max_regolith_tension_n, -0.06);
        assert_eq!(h.rise_at_ramp_start_m, 0.007);
        let held = vec![at(21.0, 0.0, -0.09, 0.004), at(25.0, 0.0, 1e-4, 0.0041)];
        assert!(!zero_pull_hold(&held).unwrap().pushed_out);
        let sinking = vec![at(21.0, 0.0, -0.09, 0.004), at(25.0, 0.0, -0.01, 0.003)];
        assert!(!zero_pull_hold(&sinking).unwrap().pushed_out);
        assert_eq!(zero_pull_hold(&[unload, ramp]), None);
    }
}
