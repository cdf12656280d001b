//! The stage DAG: declaration, cache-aware scheduling, the event log, and `explain`.
//!
//! A [`Stage`] declares what it reads (a projection of the config, upstream stages, data files) and
//! produces named output files. Its cache key ([`KeyInputs::key`]) covers exactly those inputs plus
//! an explicit version, so:
//! - editing config text a stage does not read (a comment, another stage's plot colour) changes
//!   nothing for it;
//! - a stage whose re-run produced identical bytes leaves its dependents' keys unchanged (early
//!   cutoff), because dependents hash upstream *outputs*, not upstream keys.
//!
//! Stages are pure functions of their inputs; the runner owns all I/O (cache, output folder).

use crate::cache::{sha256_hex, write_atomic, Cache, Entry, EntryState, KeyInputs};
use anyhow::{anyhow, bail, Context, Result};
use indicatif::{MultiProgress, ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};

/// Output file name → bytes.
pub type Outputs = BTreeMap<String, Vec<u8>>;

type ParamsFn<C> = Arc<dyn Fn(&C) -> serde_json::Value + Send + Sync>;
type RunFn = Arc<dyn Fn(&StageInput) -> Result<Outputs> + Send + Sync>;

/// What a stage's worker reports to the scheduler.
enum Done {
    /// It ran (or failed); `lock` is the stage-key lock, released once the entry is stored.
    Ran {
        id: String,
        inputs: KeyInputs,
        out: Result<Outputs>,
        elapsed: f64,
        rebuilt: Option<String>,
        warnings: Vec<String>,
        lock: Option<crate::cache::CacheLock>,
    },
    /// Another process stored the entry while this one waited for the stage-key lock.
    CachedMeanwhile {
        id: String,
        inputs: KeyInputs,
        entry: Entry,
        t0: Instant,
    },
}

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

/// How often a stage (or `rubble scene run`) writes a plain progress line when stderr is not a
/// terminal (a `make paper` log): hour-long settles would otherwise say nothing until they end.
/// 300 s, or `RUBBLE_PROGRESS_EVERY_S` seconds when set.
pub fn log_every() -> Duration {
    std::env::var("RUBBLE_PROGRESS_EVERY_S")
        .ok()
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|s| *s >= 0.0 && s.is_finite())
        .map_or(Duration::from_secs(300), Duration::from_secs_f64)
}

/// Bar length of a stage that reports a fraction ([`StageProgress::show_fraction`]).
pub const FRACTION_STEPS: u64 = 1000;

/// Progress reporting for a stage. The bar only appears once the stage has run for a second, so
/// quick stages print just their summary line. Without a terminal (`log_lines`), every
/// [`log_every`] it prints one plain line instead.
pub struct StageProgress {
    bar: ProgressBar,
    started: Instant,
    shown: Mutex<bool>,
    multi: Option<MultiProgress>,
    log_lines: bool,
    last_line: Mutex<Instant>,
    /// Wall time spent on this stage by earlier, interrupted runs it resumed from \[s\].
    prior_wall_s: Mutex<f64>,
    /// What [`StageProgress::warn`] said: the stage finished, but not as it should have.
    warnings: Mutex<Vec<String>>,
    log_every: Duration,
}

impl StageProgress {
    fn new(stage: &str, multi: Option<MultiProgress>) -> Self {
        Self::with_log(stage, multi, false)
    }
    fn with_log(stage: &str, multi: Option<MultiProgress>, log_lines: bool) -> Self {
        let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix:>24} [{bar:30}] {pos}/{len} {msg} ({elapsed} elapsed, ETA {eta})",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        bar.set_prefix(stage.to_string());
        let now = Instant::now();
        StageProgress {
            bar,
            started: now,
            shown: Mutex::new(false),
            multi,
            log_lines,
            last_line: Mutex::new(now),
            prior_wall_s: Mutex::new(0.0),
            warnings: Mutex::new(vec![]),
            log_every: log_every(),
        }
    }
    /// A progress handle that draws nothing (tests, library use).
    pub fn hidden() -> Self {
        Self::new("", None)
    }
    pub fn set_length(&self, len: u64) {
        self.bar.set_length(len);
        self.maybe_show();
    }
    pub fn set_position(&self, pos: u64) {
        self.bar.set_position(pos);
        self.maybe_show();
    }
    pub fn inc(&self, delta: u64) {
        self.bar.inc(delta);
        self.maybe_show();
    }
    pub fn set_message(&self, msg: impl Into<String>) {
        self.bar.set_message(msg.into());
    }
    /// A simulation's progress on a bar of [`FRACTION_STEPS`] (set with
    /// `set_length(FRACTION_STEPS)`): `fraction` (0–1) of the way, with what it is doing.
    pub fn show_fraction(&self, fraction: f64, msg: impl Into<String>) {
        self.set_position((fraction.clamp(0.0, 1.0) * FRACTION_STEPS as f64) as u64);
        self.set_message(msg);
    }
    /// A stage resumed from a checkpoint says how much wall time the interrupted runs before
    /// it spent, so the recorded stage time is the whole cost, not the last part.
    pub fn add_prior_wall_s(&self, s: f64) {
        *self.prior_wall_s.lock().unwrap() += s;
    }
    fn prior_wall_s(&self) -> f64 {
        *self.prior_wall_s.lock().unwrap()
    }
    /// Print one line now (with a bar: above it; else on stderr) — for events worth a line of
    /// their own, such as resuming from a checkpoint.
    pub fn note(&self, line: impl AsRef<str>) {
        let line = format!(
            "{:>10}  {:<24} {}",
            "note",
            self.bar.prefix(),
            line.as_ref()
        );
        match &self.multi {
            Some(m) => {
                let _ = m.println(line);
            }
            None if self.log_lines => eprintln!("{line}"),
            None => {}
        }
    }
    /// The stage finished but its result is not what was asked for (a settle that ended on its
    /// time guard): printed now as a `WARNING` line and again in the run's closing summary, so a
    /// run that exits 0 still says so. The stage's values must record the same fact.
    pub fn warn(&self, line: impl Into<String>) {
        let line = line.into();
        let shown = format!("{:>10}  {:<24} {line}", "WARNING", self.bar.prefix());
        match &self.multi {
            Some(m) => {
                let _ = m.println(shown);
            }
            None => eprintln!("{shown}"),
        }
        self.warnings.lock().unwrap().push(line);
    }
    fn take_warnings(&self) -> Vec<String> {
        std::mem::take(&mut self.warnings.lock().unwrap())
    }
    fn maybe_show(&self) {
        if self.log_lines {
            let mut last = self.last_line.lock().unwrap();
            if last.elapsed() >= self.log_every {
                *last = Instant::now();
                eprintln!("{}", self.log_line());
            }
            return;
        }
        if self.started.elapsed() < Duration::from_secs(1) {
            return;
        }
        let mut shown = self.shown.lock().unwrap();
        if !*shown {
            if let Some(m) = &self.multi {
                let b = m.add(self.bar.clone());
                b.tick();
            }
            *shown = true;
        }
    }
    /// `   running  <stage> 12.3 % <message> (600 s so far)`, aligned with the summary lines.
    fn log_line(&self) -> String {
        let len = self.bar.length().unwrap_or(0).max(1);
        format!(
            "{:>10}  {:<24} {:.1} % {} ({:.0} s so far)",
            "running",
            self.bar.prefix(),
            100.0 * self.bar.position() as f64 / len as f64,
            self.bar.message(),
            self.started.elapsed().as_secs_f64()
        )
    }
    fn finish(&self) {
        self.bar.finish_and_clear();
        if let Some(m) = &self.multi {
            m.remove(&self.bar);
        }
    }
}

/// What happened to one stage in one run: the event log that tests assert on.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// Executed. `rebuilt` carries the reason when a corrupt cache entry was replaced.
    Ran {
        rebuilt: Option<String>,
    },
    Cached,
    Failed(String),
    /// Not run because a required upstream failed.
    Skipped(String),
}

#[derive(Clone, Debug)]
pub struct StageEvent {
    pub stage: String,
    pub outcome: Outcome,
    pub elapsed_s: f64,
    /// [`StageProgress::warn`] lines of a stage that ran.
    pub warnings: Vec<String>,
}

#[derive(Debug, Default)]
pub struct RunReport {
    pub events: Vec<StageEvent>,
}

impl RunReport {
    /// Stages that executed, in completion order.
    pub fn ran(&self) -> Vec<&str> {
        self.events
            .iter()
            .filter(|e| matches!(e.outcome, Outcome::Ran { .. }))
            .map(|e| e.stage.as_str())
            .collect()
    }
    pub fn cached(&self) -> Vec<&str> {
        self.events
            .iter()
            .filter(|e| e.outcome == Outcome::Cached)
            .map(|e| e.stage.as_str())
            .collect()
    }
    pub fn failed(&self) -> Vec<&str> {
        self.events
            .iter()
            .filter(|e| matches!(e.outcome, Outcome::Failed(_) | Outcome::Skipped(_)))
            .map(|e| e.stage.as_str())
            .collect()
    }
    pub fn outcome(&self, stage: &str) -> Option<&Outcome> {
        self.events
            .iter()
            .find(|e| e.stage == stage)
            .map(|e| &e.outcome)
    }
}

/// Finds data manifest entries (implemented over the population crate's manifest; mocked in tests).
pub trait DataResolver: Sync {
    /// The verified path and sha256 of a data entry, or an error telling the user what to do.
    fn resolve(&self, name: &str) -> Result<(PathBuf, String)>;
}

pub struct RunOptions<'a> {
    pub profile: &'a str,
    /// Stages to run; empty = all.
    pub targets: Vec<String>,
    /// Re-run the targets even when cached.
    pub force: bool,
    pub jobs: usize,
    /// Rayon worker threads of each running stage, in a pool of its own (see [`Dag::run`]).
    pub threads_per_stage: usize,
    /// Where outputs are materialised: `<out_dir>/<stage>/<file>`.
    pub out_dir: Option<&'a Path>,
    /// Print progress bars and one summary line per stage.
    pub interactive: bool,
    /// How often long stages save a checkpoint \[wall s\]; see [`StageInput::checkpoint_every_s`].
    pub checkpoint_every_s: f64,
}

/// The whole DAG plus the config it runs with.
pub struct Dag<C> {
    stages: Vec<Stage<C>>,
}

impl<C: Sync> Dag<C> {
    /// Checks ids are unique, every dependency exists, and there is no cycle.
    pub fn new(stages: Vec<Stage<C>>) -> Result<Self> {
        let ids: BTreeSet<&str> = stages.iter().map(|s| s.id.as_str()).collect();
        if ids.len() != stages.len() {
            bail!("duplicate stage id in the DAG");
        }
        for s in &stages {
            for d in s.all_deps() {
                if !ids.contains(d.as_str()) {
                    bail!("stage `{}` depends on unknown stage `{d}`", s.id);
                }
            }
        }
        let dag = Dag { stages };
        dag.topo_order(&dag.ids())?;
        Ok(dag)
    }

    pub fn stages(&self) -> &[Stage<C>] {
        &self.stages
    }

    pub fn ids(&self) -> Vec<String> {
        self.stages.iter().map(|s| s.id.to_string()).collect()
    }

    pub fn stage(&self, id: &str) -> Result<&Stage<C>> {
        self.stages.iter().find(|s| s.id == id).ok_or_else(|| {
            let ids = self.ids();
            let near = nearest(id, &ids, 5)
                .iter()
                .map(|s| format!("`{s}`"))
                .collect::<Vec<_>>()
                .join(", ");
            if ids.len() <= 12 {
                anyhow!(
                    "unknown stage `{id}`; did you mean {near}? valid stages are: {}",
                    ids.join(", ")
                )
            } else {
                anyhow!(
                    "unknown stage `{id}`; did you mean {near}? (`rubble list` shows all {} stages)",
                    ids.len()
                )
            }
        })
    }

    /// The targets and everything they depend on, in a deterministic topological order.
    pub fn closure(&self, targets: &[String]) -> Result<Vec<String>> {
        let mut want = BTreeSet::new();
        let mut stack: Vec<String> = if targets.is_empty() {
            self.ids()
        } else {
            targets.to_vec()
        };
        while let Some(id) = stack.pop() {
            let s = self.stage(&id)?;
            if want.insert(s.id.clone()) {
                stack.extend(s.all_deps().map(|d| d.to_string()));
            }
        }
        self.topo_order(&want.into_iter().collect::<Vec<_>>())
    }

    /// Kahn's algorithm, ties broken by declaration order so output is stable.
    fn topo_order(&self, subset: &[String]) -> Result<Vec<String>> {
        let set: BTreeSet<&str> = subset.iter().map(|s| s.as_str()).collect();
        let mut done: BTreeSet<&str> = BTreeSet::new();
        let mut order = vec![];
        while order.len() < set.len() {
            let next = self.stages.iter().find(|s| {
                set.contains(s.id.as_str())
                    && !done.contains(s.id.as_str())
                    && s.all_deps()
                        .all(|d| !set.contains(d.as_str()) || done.contains(d.as_str()))
            });
            match next {
                Some(s) => {
                    done.insert(s.id.as_str());
                    order.push(s.id.clone());
                }
                None => bail!("the stage graph has a cycle among: {:?}", set),
            }
        }
        Ok(order)
    }

    fn key_inputs(
        &self,
        stage: &Stage<C>,
        config: &C,
        upstream: &BTreeMap<String, BTreeMap<String, String>>,
        data: &BTreeMap<String, String>,
    ) -> KeyInputs {
        KeyInputs {
            stage: stage.id.clone(),
            version: stage.version,
            params: (stage.params)(config),
            upstream: upstream.clone(),
            data: data.clone(),
        }
    }

    /// Runs the selected stages in dependency order, independent ones in parallel (up to `jobs`),
    /// reusing cache entries whose inputs are unchanged. Each running stage computes on a rayon
    /// pool of its own with `threads_per_stage` workers, so one stage's parallel passes never
    /// hold up another's (results do not depend on the thread count).
    pub fn run(
        &self,
        config: &C,
        cache: &Cache,
        resolver: &dyn DataResolver,
        opts: &RunOptions,
    ) -> Result<RunReport> {
        let order = self.closure(&opts.targets)?;
        let forced: BTreeSet<String> = if !opts.force {
            BTreeSet::new()
        } else if opts.targets.is_empty() {
            order.iter().cloned().collect()
        } else {
            opts.targets.iter().cloned().collect()
        };
        use std::io::IsTerminal;
        let tty = std::io::stderr().is_terminal();
        // Bars only on a terminal; summary lines always (CI logs read them).
        let multi = (opts.interactive && tty).then(MultiProgress::new);
        let log_lines = opts.interactive && !tty;
        let say = |line: String| match &multi {
            Some(m) => {
                let _ = m.println(line);
            }
            None if opts.interactive => eprintln!("{line}"),
            None => {}
        };

        // stage → Ok(entry) | Err(reason it has no outputs)
        let mut results: BTreeMap<String, std::result::Result<Entry, String>> = BTreeMap::new();
        let mut report = RunReport::default();
        // A stage that fails before it starts (data, lost upstream object, output folder): says
        // so, records no outputs, and leaves the other stages to go on.
        let fail = |results: &mut BTreeMap<String, std::result::Result<Entry, String>>,
                    report: &mut RunReport,
                    id: String,
                    why: String,
                    t0: Instant| {
            say(format!("{:>10}  {:<24} {why}", "FAILED", id));
            results.insert(id.clone(), Err(why.clone()));
            report.events.push(StageEvent {
                stage: id,
                outcome: Outcome::Failed(why),
                elapsed_s: t0.elapsed().as_secs_f64(),
                warnings: vec![],
            });
        };
        // A stage whose entry is in the cache, found at once or stored by another process while
        // this one waited for its lock: recorded as this profile's, shown, and counted cached.
        let reuse = |results: &mut BTreeMap<String, std::result::Result<Entry, String>>,
                     report: &mut RunReport,
                     id: String,
                     inputs: &KeyInputs,
                     entry: Entry,
                     t0: Instant,
                     label: String| {
            let shown = cache
                .record_last(opts.profile, inputs)
                .and_then(|_| match opts.out_dir {
                    Some(out) => materialise(cache, out, &entry),
                    None => Ok(()),
                });
            if let Err(e) = shown {
                // An object deleted after the entry was checked: this stage fails, the others
                // go on.
                fail(results, report, id, format!("{e:#}"), t0);
                return;
            }
            say(format!("{:>10}  {:<24} ({label})", "cached", id));
            results.insert(id.clone(), Ok(entry));
            report.events.push(StageEvent {
                stage: id,
                outcome: Outcome::Cached,
                elapsed_s: t0.elapsed().as_secs_f64(),
                warnings: vec![],
            });
        };
        let mut pending: Vec<String> = order.clone();
        let mut running = 0usize;
        let (tx, rx) = mpsc::channel::<Done>();

        std::thread::scope(|scope| -> Result<()> {
            loop {
                // Start every stage whose upstreams are settled, cached ones inline.
                let mut i = 0;
                while i < pending.len() {
                    let id = pending[i].clone();
                    let stage = self.stage(&id)?;
                    let settled = stage.all_deps().all(|d| results.contains_key(d));
                    if !settled {
                        i += 1;
                        continue;
                    }
                    if let Some(bad) = stage.deps.iter().find(|d| results[*d].is_err()) {
                        let why = format!("upstream `{bad}` failed");
                        say(format!("{:>10}  {:<24} ({why})", "skipped", id));
                        results.insert(id.clone(), Err(why.clone()));
                        report.events.push(StageEvent {
                            stage: id,
                            outcome: Outcome::Skipped(why),
                            elapsed_s: 0.0,
                            warnings: vec![],
                        });
                        pending.remove(i);
                        continue;
                    }
                    if running >= opts.jobs.max(1) {
                        break;
                    }
                    pending.remove(i);
                    let t0 = Instant::now();
                    // Resolve data files (hash-verified) before anything else.
                    let mut data_hashes = BTreeMap::new();
                    let mut data_paths = BTreeMap::new();
                    let mut data_err = None;
                    for name in &stage.data {
                        match resolver.resolve(name) {
                            Ok((p, h)) => {
                                data_paths.insert(name.clone(), p);
                                data_hashes.insert(name.clone(), h);
                            }
                            Err(e) => {
                                data_err = Some(format!("{e:#}"));
                                break;
                            }
                        }
                    }
                    if let Some(e) = data_err {
                        fail(&mut results, &mut report, id, e, t0);
                        continue;
                    }
                    let upstream_hashes: BTreeMap<String, BTreeMap<String, String>> = stage
                        .all_deps()
                        .map(|d| {
                            let files = match &results[d] {
                                Ok(e) => e.outputs.clone(),
                                Err(_) => BTreeMap::from([("<failed>".to_string(), String::new())]),
                            };
                            (d.clone(), files)
                        })
                        .collect();
                    let inputs = self.key_inputs(stage, config, &upstream_hashes, &data_hashes);
                    let mut rebuilt = None;
                    if !forced.contains(&id) {
                        match cache.load_entry(&inputs) {
                            EntryState::Valid(entry) => {
                                let label = format!("{:.2} s when it ran", entry.elapsed_s);
                                reuse(&mut results, &mut report, id, &inputs, entry, t0, label);
                                continue;
                            }
                            EntryState::Corrupt(why) => {
                                say(format!(
                                    "{:>10}  {:<24} cache entry corrupt ({why}); rebuilding",
                                    "warning", id
                                ));
                                rebuilt = Some(why);
                            }
                            EntryState::Missing => {}
                        }
                    }
                    // Load upstream bytes and run on a worker thread. An upstream object that
                    // vanished since its entry was checked (deleted during the run) fails this
                    // stage alone, naming the object, and the run goes on.
                    let mut upstream = BTreeMap::new();
                    let upstream_elapsed_s: BTreeMap<String, f64> = upstream_hashes
                        .keys()
                        .filter_map(|d| match &results[d] {
                            Ok(e) => Some((d.clone(), e.elapsed_s)),
                            Err(_) => None,
                        })
                        .collect();
                    let mut lost = None;
                    'load: for (d, files) in &upstream_hashes {
                        if files.contains_key("<failed>") {
                            continue;
                        }
                        let mut o = Outputs::new();
                        for (name, hash) in files {
                            match cache.get_object(hash) {
                                Ok(bytes) => {
                                    o.insert(name.clone(), bytes);
                                }
                                Err(e) => {
                                    lost = Some(format!(
                                        "upstream `{d}` output `{name}` (object {hash}) is gone from the cache ({e:#}); was it deleted during the run? Run again: `{d}` is rebuilt"
                                    ));
                                    break 'load;
                                }
                            }
                        }
                        upstream.insert(d.clone(), o);
                    }
                    if let Some(e) = lost {
                        fail(&mut results, &mut report, id, e, t0);
                        continue;
                    }
                    let tx = tx.clone();
                    let run = stage.run.clone();
                    let profile = opts.profile;
                    let multi = multi.clone();
                    let scratch = cache.scratch_dir(&id, &inputs.key());
                    let checkpoint_every_s = opts.checkpoint_every_s;
                    let threads = opts.threads_per_stage.max(1);
                    let recheck = !forced.contains(&id);
                    running += 1;
                    scope.spawn(move || {
                        let progress = StageProgress::with_log(&id, multi, log_lines);
                        // One process computes a (stage, key) at a time; another that needs it
                        // waits here and then takes the entry the first one stored. Held until
                        // this run has stored its own entry (the lock travels with the result).
                        let key = inputs.key();
                        let lock = match cache.lock_stage(&id, &key, || {
                            progress.note("waiting: another process is computing this stage")
                        }) {
                            Ok(l) => l,
                            Err(e) => {
                                progress.finish();
                                let _ = tx.send(Done::Ran {
                                    id,
                                    inputs,
                                    out: Err(e),
                                    elapsed: 0.0,
                                    rebuilt,
                                    warnings: vec![],
                                    lock: None,
                                });
                                return;
                            }
                        };
                        if recheck {
                            if let EntryState::Valid(entry) = cache.load_entry(&inputs) {
                                progress.finish();
                                let _ = tx.send(Done::CachedMeanwhile {
                                    id,
                                    inputs,
                                    entry,
                                    t0,
                                });
                                return;
                            }
                        }
                        let input = StageInput {
                            stage: &id,
                            profile,
                            params: &inputs.params,
                            upstream: &upstream,
                            upstream_elapsed_s: &upstream_elapsed_s,
                            data: &data_paths,
                            progress: &progress,
                            scratch: &scratch,
                            checkpoint_every_s,
                        };
                        let guarded = || {
                            std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| run(&input)))
                                .unwrap_or_else(|p| {
                                    let msg = p
                                        .downcast_ref::<String>()
                                        .cloned()
                                        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                                        .unwrap_or_else(|| "panic".into());
                                    Err(anyhow!("stage panicked: {msg}"))
                                })
                        };
                        // A pool of the stage's own. In one pool shared by the running stages,
                        // a worker running one stage's step loop keeps the other workers busy
                        // stealing its parallel passes, and a stage queued behind it waits for
                        // as long as it runs (seen: a 3-minute pull waited 32 minutes behind a
                        // settle, and its recorded wall time would have included the wait).
                        let out = match rayon::ThreadPoolBuilder::new().num_threads(threads).build()
                        {
                            Ok(pool) => pool.install(guarded),
                            Err(e) => Err(anyhow!("starting the stage's {threads} threads: {e}")),
                        };
                        progress.finish();
                        let elapsed = t0.elapsed().as_secs_f64() + progress.prior_wall_s();
                        let warnings = progress.take_warnings();
                        let _ = tx.send(Done::Ran {
                            id,
                            inputs,
                            out,
                            elapsed,
                            rebuilt,
                            warnings,
                            lock: Some(lock),
                        });
                    });
                }
                if running == 0 {
                    if pending.is_empty() {
                        return Ok(());
                    }
                    bail!("scheduler stalled with pending stages {pending:?}");
                }
                // Wait for one worker to finish and record it.
                let done = rx.recv().expect("workers hold a sender");
                running -= 1;
                let (id, inputs, out, elapsed, rebuilt, warnings, _lock) = match done {
                    Done::Ran {
                        id,
                        inputs,
                        out,
                        elapsed,
                        rebuilt,
                        warnings,
                        lock,
                    } => (id, inputs, out, elapsed, rebuilt, warnings, lock),
                    Done::CachedMeanwhile {
                        id,
                        inputs,
                        entry,
                        t0,
                    } => {
                        let label = format!(
                            "another process computed it meanwhile, {:.2} s",
                            entry.elapsed_s
                        );
                        reuse(&mut results, &mut report, id, &inputs, entry, t0, label);
                        continue;
                    }
                };
                match out.and_then(|o| {
                    let scratch = cache.scratch_dir(&id, &inputs.key());
                    let e = cache.store_entry(opts.profile, inputs, &o, elapsed)?;
                    // The entry is stored: its checkpoints are of no more use (the stage's
                    // folder too, once no other key has any).
                    let _ = std::fs::remove_dir_all(&scratch);
                    if let Some(stage_dir) = scratch.parent() {
                        let _ = std::fs::remove_dir(stage_dir);
                    }
                    if let Some(dir) = opts.out_dir {
                        materialise(cache, dir, &e)?;
                    }
                    Ok(e)
                }) {
                    Ok(entry) => {
                        say(format!("{:>10}  {:<24} {:.2} s", "ran", id, elapsed));
                        results.insert(id.clone(), Ok(entry));
                        report.events.push(StageEvent {
                            stage: id,
                            outcome: Outcome::Ran { rebuilt },
                            elapsed_s: elapsed,
                            warnings,
                        });
                    }
                    Err(e) => {
                        let msg = format!("{e:#}");
                        say(format!("{:>10}  {:<24} {msg}", "FAILED", id));
                        results.insert(id.clone(), Err(msg.clone()));
                        report.events.push(StageEvent {
                            stage: id,
                            outcome: Outcome::Failed(msg),
                            elapsed_s: elapsed,
                            warnings,
                        });
                    }
                }
            }
        })?;
        Ok(report)
    }

    /// For each stage in the closure of `target`: fresh, or the reasons it would re-run.
    pub fn explain(
        &self,
        config: &C,
        cache: &Cache,
        resolver: &dyn DataResolver,
        profile: &str,
        targets: &[String],
    ) -> Result<Vec<(String, Freshness)>> {
        let order = self.closure(targets)?;
        let mut known: BTreeMap<String, Option<BTreeMap<String, String>>> = BTreeMap::new();
        let mut out = vec![];
        for id in order {
            let stage = self.stage(&id)?;
            let mut reasons = vec![];
            let mut data = BTreeMap::new();
            for name in &stage.data {
                match resolver.resolve(name) {
                    Ok((_, h)) => {
                        data.insert(name.clone(), h);
                    }
                    Err(e) => reasons.push(format!("data `{name}` unavailable: {e:#}")),
                }
            }
            let mut upstream = BTreeMap::new();
            for d in stage.all_deps() {
                match &known[d] {
                    Some(files) => {
                        upstream.insert(d.clone(), files.clone());
                    }
                    None => reasons.push(format!(
                        "upstream `{d}` will re-run; this stage re-runs if its outputs change"
                    )),
                }
            }
            if !reasons.is_empty() {
                known.insert(id.clone(), None);
                out.push((id, Freshness::Stale(reasons)));
                continue;
            }
            let inputs = self.key_inputs(stage, config, &upstream, &data);
            match cache.load_entry(&inputs) {
                EntryState::Valid(e) => {
                    known.insert(id.clone(), Some(e.outputs.clone()));
                    out.push((
                        id,
                        Freshness::Fresh {
                            ran_for_s: e.elapsed_s,
                            outputs: e.outputs.clone(),
                        },
                    ));
                }
                state => {
                    let mut reasons = match cache.last_inputs(profile, &id) {
                        None => vec![format!("never run with profile `{profile}`")],
                        Some(last) => diff_inputs(&last, &inputs),
                    };
                    if let EntryState::Corrupt(why) = state {
                        reasons.push(format!("cache entry corrupt: {why}"));
                    } else if reasons.is_empty() {
                        reasons.push("no cache entry for the current inputs".into());
                    }
                    known.insert(id.clone(), None);
                    out.push((id, Freshness::Stale(reasons)));
                }
            }
        }
        Ok(out)
    }
}

/// The `k` names closest to `wanted`: those that contain it first (shortest first), then by
/// edit distance (ties in name order).
pub fn nearest<'a>(wanted: &str, names: &'a [String], k: usize) -> Vec<&'a str> {
    let mut scored: Vec<(bool, usize, &str)> = names
        .iter()
        .map(|n| {
            let contains = !wanted.is_empty() && n.contains(wanted);
            let score = if contains {
                n.len()
            } else {
                edit_distance(wanted, n)
            };
            (!contains, score, n.as_str())
        })
        .collect();
    scored.sort();
    scored.into_iter().take(k).map(|(_, _, n)| n).collect()
}

/// Levenshtein distance over chars.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let sub = prev + usize::from(ca != *cb);
            prev = row[j + 1];
            row[j + 1] = sub.min(prev + 1).min(row[j] + 1);
        }
    }
    row[b.len()]
}

#[derive(Clone, Debug, PartialEq)]
pub enum Freshness {
    /// Cached outputs match every input; `ran_for_s` is the wall time of the run that made them.
    Fresh {
        ran_for_s: f64,
        /// Output file → sha256 of its bytes (objects in the cache, verified on lookup).
        outputs: BTreeMap<String, String>,
    },
    Stale(Vec<String>),
}

/// Human-readable differences between the inputs of the last run and the current ones.
pub fn diff_inputs(last: &KeyInputs, now: &KeyInputs) -> Vec<String> {
    let mut r = vec![];
    if last.version != now.version {
        r.push(format!("stage version {} → {}", last.version, now.version));
    }
    diff_json("", &last.params, &now.params, &mut r);
    for (up, files) in &now.upstream {
        match last.upstream.get(up) {
            None => r.push(format!("new upstream `{up}`")),
            Some(old) if old != files => {
                let changed: Vec<_> = files
                    .iter()
                    .filter(|(k, v)| old.get(*k) != Some(*v))
                    .map(|(k, _)| k.as_str())
                    .chain(
                        old.keys()
                            .filter(|k| !files.contains_key(*k))
                            .map(|k| k.as_str()),
                    )
                    .collect();
                r.push(format!(
                    "upstream `{up}` outputs changed: {}",
                    changed.join(", ")
                ));
            }
            _ => {}
        }
    }
    for (name, hash) in &now.data {
        if last.data.get(name) != Some(hash) {
            r.push(format!(
                "data file `{name}` changed (sha256 {})",
                &hash[..12.min(hash.len())]
            ));
        }
    }
    r
}

fn diff_json(path: &str, a: &serde_json::Value, b: &serde_json::Value, out: &mut Vec<String>) {
    use serde_json::Value::Object;
    match (a, b) {
        (Object(x), Object(y)) => {
            let keys: BTreeSet<&String> = x.keys().chain(y.keys()).collect();
            for k in keys {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                match (x.get(k), y.get(k)) {
                    (Some(u), Some(v)) => diff_json(&p, u, v, out),
                    (None, Some(v)) => out.push(format!("parameter `{p}` added: {v}")),
                    (Some(u), None) => out.push(format!("parameter `{p}` removed (was {u})")),
                    (None, None) => {}
                }
            }
        }
        _ if a != b => out.push(format!("parameter `{path}`: {a} → {b}")),
        _ => {}
    }
}

/// Copies an entry's outputs to `<out>/<stage>/`, rewriting only files whose bytes differ.
fn materialise(cache: &Cache, out: &Path, entry: &Entry) -> Result<()> {
    let dir = out.join(&entry.inputs.stage);
    for (name, hash) in &entry.outputs {
        let path = dir.join(name);
        if let Ok(existing) = std::fs::read(&path) {
            if sha256_hex(&existing) == *hash {
                continue;
            }
        }
        let bytes = cache.get_object(hash).with_context(|| {
            format!(
                "stage `{}` output `{name}` (object {hash})",
                entry.inputs.stage
            )
        })?;
        write_atomic(&path, &bytes)?;
    }
    // The folder shows exactly this entry: files an earlier version of the stage wrote (a renamed
    // figure) would otherwise pass for current results. Removed only after the new files are in.
    for e in std::fs::read_dir(&dir).with_context(|| format!("listing {}", dir.display()))? {
        let e = e?;
        let name = e.file_name().to_string_lossy().into_owned();
        if e.file_type()?.is_file() && !entry.outputs.contains_key(&name) {
            std::fs::remove_file(e.path())
                .with_context(|| format!("removing stale output {}", e.path().display()))?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_names_prefer_containing_then_edit_distance() {
        let names: Vec<String> = [
            "pull.L1_2-3.cs1.s1",
            "pull.L1_2-3.cs1.s2",
            "settle.L1_2-3.cs1.s1",
            "table1",
            "strength",
            "report",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        assert_eq!(nearest("tabel1", &names, 1), vec!["table1"]);
        assert_eq!(
            nearest("L1_2-3.cs1.s1", &names, 2),
            vec!["pull.L1_2-3.cs1.s1", "settle.L1_2-3.cs1.s1"]
        );
        assert_eq!(
            nearest("pull.L1_2-3.cs1.s3", &names, 1),
            vec!["pull.L1_2-3.cs1.s1"]
        );
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }

    /// The plain line a log file gets names the stage, how far it is and what it last said.
    #[test]
    fn a_progress_log_line_names_stage_fraction_and_message() {
        let p = StageProgress::with_log("settle.L2_2-3.cs1.s1", None, true);
        p.set_length(1000);
        p.set_position(250);
        p.set_message("t = 5000 s, E_r = 3.10e-5");
        let line = p.log_line();
        assert!(
            line.trim_start()
                .starts_with("running  settle.L2_2-3.cs1.s1"),
            "{line}"
        );
        assert!(
            line.contains(" 25.0 % t = 5000 s, E_r = 3.10e-5 ("),
            "{line}"
        );
        assert!(line.ends_with(" s so far)"), "{line}");
    }
}
