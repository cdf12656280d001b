//! The paper's DAG in reading order, and the data resolver. To add a stage: write its params type
//! (serde, only what it reads: its JSON is the cache key) and `fn(&StageInput, Params) ->
//! Result<Outputs>` in its section's module, then register it with `Stage::typed` in that
//! section's `stages`, with the projection that builds the params from the config, its upstream
//! stages and its data files. Bump its version when its semantics change.

use crate::config::Config;
use crate::{
    accuracy, bridges, pond, population, report, rubble_pile, size_strength, table1_failure,
};
use anyhow::Result;
use rubble_dag::{Dag, DataResolver, Stage};
use rubble_population::Manifest;
use std::path::PathBuf;

/// The DAG of the paper, in reading order. The simulation stages depend on the profile (which
/// runs it lists), so the DAG is built from the config.
pub fn paper_dag(config: &Config) -> Result<Dag<Config>> {
    let mut stages = analytic_stages(config);
    stages.extend(bridges::stages(config)?);
    stages.extend(rubble_pile::stages(config));
    stages.extend(pond::stages(config));
    let study = accuracy::stages(config, &stages)?;
    stages.extend(study);
    Dag::new(stages)
}

pub(crate) fn analytic_stages(config: &Config) -> Vec<Stage<Config>> {
    // The report shows whatever of these completed; a failed simulation never blocks it.
    let mut report_optional = vec!["population", "fig_population", "beyond", "fig_beyond"];
    if config.profile.bridges.enabled {
        report_optional.extend(["bridges", "fig_bridges"]);
        if config.profile.bridges.protocol.enabled {
            report_optional.push("protocol");
        }
        if config.profile.bridges.settle_length.enabled {
            report_optional.push("settle_length");
        }
    }
    if config.profile.rubble_pile.enabled {
        report_optional.extend(["rubble_pile", "fig_rubble_pile"]);
    }
    if config.profile.pond.enabled {
        report_optional.extend(["pond", "fig_pond"]);
    }
    if config.profile.accuracy.enabled {
        report_optional.extend(["accuracy", "fig_accuracy"]);
    }
    vec![
        Stage::typed(
            "size_distribution",
            1,
            "Appendix + §2.3: 1/d³ size-distribution numbers, Fig. 2 curves",
            |c: &Config| c.paper.size_distribution.clone(),
            size_strength::size_distribution,
        ),
        Stage::typed(
            "strength",
            1,
            "§3.2, §4.3, §6: ideal and corrected strength laws, grain-size predictions",
            |c: &Config| c.paper.strength.clone(),
            size_strength::strength,
        ),
        Stage::typed(
            "table1",
            1,
            "§4.4.2 Table 1: Bond number, cohesive force, mean grain radius",
            |c: &Config| table1_failure::Table1Params {
                table1: c.paper.table1.clone(),
                s_yy_n_per_m: c.paper.strength.s_yy_n_per_m,
            },
            table1_failure::table1,
        ),
        Stage::typed(
            "failure",
            2, // v2: the escape criterion against the secondary/primary size ratio
            "§5–6.1: ellipsoid gravity, Drucker–Prager spin limits, escape cut-offs",
            |c: &Config| table1_failure::FailureParams {
                failure: c.paper.failure.clone(),
            },
            table1_failure::failure,
        ),
        Stage::typed(
            "population",
            4, // v4: the §6 statements with a number; v3: tumbler codes read as the LCDB README defines them, Fig. 14 counted under each reading
            "LCDB spin/size selections, counts, 2008 TC3 strength",
            |c: &Config| population::PopulationParams {
                population: c.paper.population.clone(),
                bulk_density_kg_m3: c.paper.failure.bulk_density_kg_m3,
            },
            population::population,
        )
        .deps(&["failure"])
        .data(&[config.paper.population.dataset.as_str()]),
        Stage::typed(
            "beyond",
            3, // v3: every value's source; v2: the size-independent cohesion law
            "Beyond the paper: its strength model against bodies measured since 2014",
            |c: &Config| crate::beyond::BeyondParams {
                bodies: crate::beyond::bodies_params(&c.root),
                laws: crate::beyond::laws_params(&c.root),
                s_yy_n_per_m: c.paper.strength.s_yy_n_per_m,
                default_density_kg_m3: c.paper.failure.bulk_density_kg_m3,
            },
            crate::beyond::beyond,
        ),
        Stage::typed(
            "fig_beyond",
            1,
            "Beyond the paper: the bodies on Fig. 12's axes with the strength curves",
            |c: &Config| crate::beyond::FigBeyondParams {
                figures: c.paper.figures.clone(),
            },
            crate::beyond::fig_beyond,
        )
        .deps(&["beyond", "failure"]),
        Stage::typed(
            "fig_size_distribution",
            2, // v2: headroom for the legend
            "Fig. 2: ideal cumulative weight fractions",
            |c: &Config| c.paper.figures.clone(),
            size_strength::fig_size_distribution,
        )
        .deps(&["size_distribution"]),
        Stage::typed(
            "fig_population",
            2, // v2: distinct damping-time lines; Fig. 13 with the 25 Pa curve
            "Figs. 1, 12, 13, 14: spin/size populations with strength curves",
            |c: &Config| population::PopulationFigureParams {
                figures: c.paper.figures.clone(),
                binary_strengths: c.paper.failure.binary_strengths.clone(),
                tumbler_strengths: c.paper.failure.tumbler_strengths.clone(),
            },
            population::fig_population,
        )
        .deps(&["population", "failure"]),
        Stage::new(
            "report",
            24, // v24: the cohesion-range reading counted as tried; v23: each bridge's shape at rest in words; v22: the gaps to the repose-angle limit explained, the claims with their reasons; v21: the friction angle measured, the bridge section at the mid-plane, Fig. 6 marked; v20: the summary's counts in words; v19: captions corrected (Figs. 1, 2); v18: the beyond-the-paper section; v17: every figure captioned; v16: the summary page and terms; v15: the one verdict rule (intervals), the failure modes from the bond network; v14: the protocol table's correction factors and largest force; v13: the paper audited against itself
            "REPORT.md: every reproduced number beside the paper's, and every figure",
            |c: &Config| report::params(c),
            report::report,
        )
        .deps(&[
            "size_distribution",
            "strength",
            "table1",
            "failure",
            "fig_size_distribution",
        ])
        .optional_deps(&report_optional),
    ]
}

/// Resolves data entries through the data manifest named in the config.
pub struct ManifestResolver {
    manifest: std::result::Result<Manifest, String>,
    root: PathBuf,
}

impl ManifestResolver {
    pub fn new(config: &Config) -> Result<Self> {
        let path = config.root.join(&config.paper.population.manifest);
        // A broken manifest fails only the stages that need data, like a missing file.
        let manifest = Manifest::load(&path).map_err(|e| format!("{}: {e}", path.display()));
        Ok(ManifestResolver {
            manifest,
            root: config.root.clone(),
        })
    }
}

impl DataResolver for ManifestResolver {
    fn resolve(&self, name: &str) -> Result<(PathBuf, String)> {
        let m = self.manifest.as_ref().map_err(|e| anyhow::anyhow!("{e}"))?;
        let f = m.locate(name, &self.root)?;
        Ok((f.path, f.sha256))
    }
}
