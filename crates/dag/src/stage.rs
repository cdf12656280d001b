//! A stage: what it reads (a projection of the config, upstream stages, data files) and the
//! output files it produces; what a running stage sees.

use crate::progress::StageProgress;
use anyhow::{Context, Result};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Output file name → bytes.
pub type Outputs = BTreeMap<String, Vec<u8>>;

type ParamsFn<C> = Arc<dyn Fn(&C) -> serde_json::Value + Send + Sync>;
type RunFn = Arc<dyn Fn(&StageInput) -> Result<Outputs> + Send + Sync>;

/// One node of the DAG.
#[derive(Clone)]
pub struct Stage<C> {
    pub id: String,
    /// Bump when the stage's semantics change (new formula, new output format): forces a re-run.
    pub version: u32,
    pub about: String,
    /// Upstream stages whose outputs this stage reads; it does not run if one of them failed.
    pub deps: Vec<String>,
    /// Upstream stages this stage reads if present, and runs without when they failed (the report).
    pub optional_deps: Vec<String>,
    /// Data manifest entries this stage reads.
    pub data: Vec<String>,
    /// The canonical parameters this stage reads: its projection of the config.
    pub params: ParamsFn<C>,
    pub run: RunFn,
}

impl<C> Stage<C> {
    pub fn new(
        id: impl Into<String>,
        version: u32,
        about: impl Into<String>,
        params: impl Fn(&C) -> serde_json::Value + Send + Sync + 'static,
        run: impl Fn(&StageInput) -> Result<Outputs> + Send + Sync + 'static,
    ) -> Self {
        Stage {
            id: id.into(),
            version,
            about: about.into(),
            deps: vec![],
            optional_deps: vec![],
            data: vec![],
            params: Arc::new(params),
            run: Arc::new(run),
        }
    }
    /// A stage whose parameters are one serde type `P`: the projection builds a `P` from the
    /// config, its JSON is the cache key, and the run receives the same `P` read back. A key
    /// the run reads can then never be missing from the cache key, nor one spelled otherwise.
    pub fn typed<P>(
        id: impl Into<String>,
        version: u32,
        about: impl Into<String>,
        params: impl Fn(&C) -> P + Send + Sync + 'static,
        run: impl Fn(&StageInput, P) -> Result<Outputs> + Send + Sync + 'static,
    ) -> Self
    where
        P: serde::Serialize + serde::de::DeserializeOwned,
    {
        Stage::new(
            id,
            version,
            about,
            move |c| serde_json::to_value(params(c)).expect("stage parameters serialise to JSON"),
            move |input| run(input, input.params::<P>()?),
        )
    }
    pub fn deps<S: AsRef<str>>(mut self, deps: &[S]) -> Self {
        self.deps = deps.iter().map(|d| d.as_ref().to_string()).collect();
        self
    }
    pub fn optional_deps<S: AsRef<str>>(mut self, deps: &[S]) -> Self {
        self.optional_deps = deps.iter().map(|d| d.as_ref().to_string()).collect();
        self
    }
    pub fn data<S: AsRef<str>>(mut self, data: &[S]) -> Self {
        self.data = data.iter().map(|d| d.as_ref().to_string()).collect();
        self
    }
    pub fn all_deps(&self) -> impl Iterator<Item = &String> {
        self.deps.iter().chain(self.optional_deps.iter())
    }
}

/// What a running stage sees.
pub struct StageInput<'a> {
    pub stage: &'a str,
    pub profile: &'a str,
    pub params: &'a serde_json::Value,
    /// Upstream stage → its output files. Optional upstreams that failed are absent.
    pub upstream: &'a BTreeMap<String, Outputs>,
    /// Upstream stage → the wall time its cache entry recorded \[s\] (this run's, or the run that
    /// made the entry). Machine- and load-dependent: a stage that reads it (the accuracy study's
    /// cost) writes it only to a `timing.json`, never to the `values.json` that snapshots pin.
    pub upstream_elapsed_s: &'a BTreeMap<String, f64>,
    /// Data manifest entry → verified local path.
    pub data: &'a BTreeMap<String, PathBuf>,
    pub progress: &'a StageProgress,
    /// Scratch folder of this stage *and key* ([`Cache::scratch_dir`]) for a long stage's
    /// checkpoints; it may not exist yet. Removed once the stage's entry is stored; never an
    /// input of any key (a checkpoint may shorten a run, never change its bytes).
    pub scratch: &'a Path,
    /// How often a long stage saves a checkpoint \[wall s\] (`rubble run --checkpoint-every`).
    pub checkpoint_every_s: f64,
}

impl StageInput<'_> {
    /// Deserialises this stage's parameters.
    pub fn params<T: serde::de::DeserializeOwned>(&self) -> Result<T> {
        serde_json::from_value(self.params.clone())
            .with_context(|| format!("stage `{}`: parameters do not deserialise", self.stage))
    }
    /// Bytes of an upstream output file.
    pub fn upstream_file(&self, stage: &str, file: &str) -> Result<&[u8]> {
        self.upstream
            .get(stage)
            .with_context(|| format!("stage `{}` needs upstream `{stage}`", self.stage))?
            .get(file)
            .map(|v| v.as_slice())
            .with_context(|| format!("upstream `{stage}` has no output `{file}`"))
    }
    /// An upstream output parsed as JSON.
    pub fn upstream_json<T: serde::de::DeserializeOwned>(
        &self,
        stage: &str,
        file: &str,
    ) -> Result<T> {
        serde_json::from_slice(self.upstream_file(stage, file)?)
            .with_context(|| format!("upstream `{stage}`/{file} is not the expected JSON"))
    }
    pub fn data_path(&self, name: &str) -> Result<&Path> {
        self.data
            .get(name)
            .map(|p| p.as_path())
            .with_context(|| format!("stage `{}` did not declare data `{name}`", self.stage))
    }
}

/// Finds data manifest entries (implemented over the population crate's manifest; mocked in tests).
pub trait DataResolver: Sync {
    /// The verified path and sha256 of a data entry, or an error telling the user what to do.
    fn resolve(&self, name: &str) -> Result<(PathBuf, String)>;
}
