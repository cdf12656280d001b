//! insta snapshots of every table and figure data series the quick profile's stages produce, one
//! test per snapshot, so a review round shows every changed snapshot at once. Floats are rounded
//! to 6 significant figures so that last-bit libm differences do not flip a snapshot; a real change
//! of a number shows as a diff to review (`cargo insta review`). Large point clouds (the LCDB
//! selections) are pinned by count, extremes and a digest.
//!
//! The tests share one quick-profile DAG run ([`Fixture`]): each asks for the stages its snapshot
//! needs, which run once in this process into one cache, so a test of an analytic stage costs
//! seconds and the whole file one run of the quick DAG. `RUBBLE_SNAPSHOT_ROOT` points the fixture
//! at another repository root (the snapshot-review check edits a copy of the configs there).

use rubble_dag::cache::{sha256_hex, Cache};
use rubble_dag::{Dag, Outcome, RunOptions};
use rubble_pipeline::config::Config;
use rubble_pipeline::paper::{paper_dag, ManifestResolver};
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

const SIG_FIGS: usize = 6;

fn round_sig(x: f64) -> Value {
    if !x.is_finite() || x == 0.0 {
        return json!(x);
    }
    let s = format!("{:.*e}", SIG_FIGS - 1, x);
    json!(s.parse::<f64>().unwrap())
}

fn rounded(v: &Value) -> Value {
    match v {
        Value::Number(n) if n.is_f64() => round_sig(n.as_f64().unwrap()),
        Value::Array(a) => Value::Array(a.iter().map(rounded).collect()),
        Value::Object(o) => Value::Object(o.iter().map(|(k, v)| (k.clone(), rounded(v))).collect()),
        other => other.clone(),
    }
}

/// A point cloud as count, extremes and a digest of the rounded points.
fn summarise_points(sel: &Value) -> Value {
    let pts = sel["points"].as_array().unwrap();
    let col = |i: usize| {
        pts.iter()
            .map(|p| p[i].as_f64().unwrap())
            .collect::<Vec<_>>()
    };
    let (d, p) = (col(0), col(1));
    let min = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
    let max = |v: &[f64]| v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    json!({
        "rule": sel["rule"],
        "count": pts.len(),
        "diameter_km_min": round_sig(min(&d)), "diameter_km_max": round_sig(max(&d)),
        "period_h_min": round_sig(min(&p)), "period_h_max": round_sig(max(&p)),
        "digest": sha256_hex(rounded(&sel["points"]).to_string().as_bytes()),
    })
}

/// One quick-profile DAG for every test of this file: a cache and an output folder of its own,
/// filled stage closure by stage closure as the tests ask.
struct Fixture {
    config: Config,
    dag: Dag<Config>,
    resolver: ManifestResolver,
    cache: Cache,
    _cache_dir: tempfile::TempDir,
    out_dir: tempfile::TempDir,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let root = std::env::var_os("RUBBLE_SNAPSHOT_ROOT")
            .map(PathBuf::from)
            .unwrap_or_else(|| {
                Path::new(env!("CARGO_MANIFEST_DIR"))
                    .parent()
                    .unwrap()
                    .to_path_buf()
            });
        let config = Config::load(&root, "quick").expect("the shipped config is valid");
        let dag = paper_dag(&config).unwrap();
        let resolver = ManifestResolver::new(&config).unwrap();
        let cache_dir = tempfile::tempdir().unwrap();
        let cache = Cache::open(cache_dir.path()).unwrap();
        Fixture {
            config,
            dag,
            resolver,
            cache,
            _cache_dir: cache_dir,
            out_dir: tempfile::tempdir().unwrap(),
        }
    })
}

impl Fixture {
    /// Runs `targets` and what they need (stages another test already ran are cached); every one
    /// must succeed.
    fn need(&self, targets: &[&str]) {
        let report = self
            .dag
            .run(
                &self.config,
                &self.cache,
                &self.resolver,
                &RunOptions {
                    profile: "quick",
                    targets: targets.iter().map(|t| t.to_string()).collect(),
                    force: false,
                    // Two stages at once, one thread each: most tests wait on the same bridge
                    // stages, so one stage per test left a core idle.
                    jobs: 2,
                    threads_per_stage: 1,
                    out_dir: Some(self.out_dir.path()),
                    interactive: false,
                    checkpoint_every_s: 600.0,
                },
            )
            .unwrap();
        for e in &report.events {
            assert!(
                matches!(e.outcome, Outcome::Ran { .. } | Outcome::Cached),
                "{}: {:?}",
                e.stage,
                e.outcome
            );
        }
    }

    /// `file` of `stage`, parsed, after running what it needs.
    fn read(&self, stage: &str, file: &str) -> Value {
        self.need(&[stage]);
        let path = self.out_dir.path().join(stage).join(file);
        serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap()
    }

    fn values(&self, stage: &str) -> Value {
        self.read(stage, "values.json")
    }

    /// The DAG's stage ids that start with one of `prefixes`.
    fn ids(&self, prefixes: &[&str]) -> Vec<String> {
        self.dag
            .ids()
            .into_iter()
            .filter(|id| prefixes.iter().any(|p| id.starts_with(p)))
            .collect()
    }
}

fn snapshot(name: &str, value: Value) {
    let mut settings = insta::Settings::clone_current();
    settings.set_prepend_module_to_snapshot(false);
    settings.bind(|| insta::assert_yaml_snapshot!(name, value));
}

macro_rules! analytic_values {
    ($($test:ident => $stage:literal),* $(,)?) => {$(
        #[test]
        fn $test() {
            snapshot($stage, rounded(&fixture().values($stage)));
        }
    )*};
}

analytic_values! {
    size_distribution_values => "size_distribution",
    strength_values => "strength",
    table1_values => "table1",
    beyond_values => "beyond",
    failure_values => "failure",
    population_values => "population",
}

#[test]
fn population_points() {
    let pts = fixture().read("population", "points.json");
    snapshot(
        "population_points",
        json!({
            "all": summarise_points(&pts["all"]),
            "binaries": summarise_points(&pts["binaries"]),
            "tumblers": summarise_points(&pts["tumblers"]),
            "tc3": rounded(&pts["tc3"]),
        }),
    );
}

#[test]
fn figure_dropped_points() {
    snapshot(
        "figure_dropped_points",
        fixture().read("fig_population", "dropped_points.json"),
    );
}

#[test]
fn report_comparisons() {
    snapshot(
        "report_comparisons",
        rounded(&fixture().read("report", "comparisons.json")),
    );
}

/// Every mismatch of the report carries its explanation.
#[test]
fn every_report_mismatch_has_a_note() {
    let verdicts = fixture().values("report");
    assert_eq!(
        verdicts["unexplained_mismatches"],
        json!([]),
        "MISMATCH rows without a note in expected/paper.toml"
    );
}

/// The quick profile's bridge numbers: the aggregate and the protocol matrix.
#[test]
fn bridges_values() {
    snapshot("bridges", rounded(&fixture().values("bridges")));
}

#[test]
fn protocol_values() {
    snapshot("protocol", rounded(&fixture().values("protocol")));
}

/// The settle-length reading: radius and packing against settle time per layer count.
#[test]
fn settle_length_values() {
    snapshot("settle_length", rounded(&fixture().values("settle_length")));
}

/// Per bridge run how it settled and broke.
#[test]
fn bridge_runs() {
    let f = fixture();
    let pulls = f.ids(&["pull."]);
    let targets: Vec<&str> = pulls.iter().map(String::as_str).collect();
    f.need(&targets);
    let mut runs = serde_json::Map::new();
    for stage in &pulls {
        let id = stage.strip_prefix("pull.").unwrap();
        // A `.drysettle` pull starts from the control's settle stage: take the pull's own dep.
        let settle_id = &f.dag.stage(stage).unwrap().deps[0];
        let settle = f.values(settle_id);
        let pull = f.values(stage);
        runs.insert(
            id.to_string(),
            rounded(&json!({
                "settled": settle["settled"], "settle_time_s": settle["time_s"],
                "settle_steps": settle["steps"], "energy_ratio": settle["energy_ratio"],
                "coordination": settle["coordination"],
                "apart": pull["apart"], "stop_reason": pull["stop_reason"],
                "yield_stress_pa": pull["summary"]["yield_stress_pa"],
                "max_tension_n": pull["summary"]["max_tension_n"],
                "onset_delta_f_n": pull["summary"]["onset"]["delta_f_n"],
            })),
        );
    }
    snapshot("bridge_runs", Value::Object(runs));
}

/// Every run of the stages with these prefixes, by stage id.
fn runs_of(prefixes: &[&str]) -> Value {
    let f = fixture();
    let ids = f.ids(prefixes);
    let targets: Vec<&str> = ids.iter().map(String::as_str).collect();
    f.need(&targets);
    Value::Object(
        ids.iter()
            .map(|id| (id.clone(), rounded(&f.values(id))))
            .collect(),
    )
}

/// The quick rubble pile: the aggregate over the spin-ups (Table 1 from the body, the claims,
/// the limits), and per aggregate and spin-up how it formed and failed.
#[test]
fn rubble_pile_values() {
    snapshot("rubble_pile", rounded(&fixture().values("rubble_pile")));
}

#[test]
fn rubble_pile_runs() {
    snapshot("rubble_pile_runs", runs_of(&["aggregate.", "spinup."]));
}

/// The quick pond: the summary, and each settle's and pull's numbers.
#[test]
fn pond_values() {
    snapshot("pond", rounded(&fixture().values("pond")));
}

#[test]
fn pond_runs() {
    snapshot("pond_runs", runs_of(&["pond_settle.", "pond_pull."]));
}

/// What accuracy costs: every run's errors against its axis's reference (the wall times live in
/// timing.json and are not pinned). The Verlet skin decides only when the neighbour list is
/// rebuilt, so it must change no bit of the physics.
#[test]
fn accuracy_values() {
    let acc = fixture().values("accuracy");
    let skin: Vec<&Value> = acc["bridge"]["rows"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["axis"] == "skin_over_radius")
        .collect();
    assert!(skin.len() >= 2, "the quick profile varies the skin");
    for r in skin {
        assert_eq!(r["identical_to_profile_run"], json!(true), "{}", r["label"]);
    }
    snapshot("accuracy", rounded(&acc));
}

/// Fig. 8 is the two panels the paper's figure overlays on one axis: the stress–separation
/// curves (8a) and the yield against grain diameter (8b), each with its own x axis.
#[test]
fn fig8_is_two_panels_with_their_own_axes() {
    let f = fixture();
    f.need(&["fig_bridges"]);
    let dir = f.out_dir.path().join("fig_bridges");
    let svg = |name: &str| std::fs::read_to_string(dir.join(name)).unwrap_or_default();
    assert!(!dir.join("fig8.svg").exists(), "no single overlaid Fig. 8");
    let (a, b) = (svg("fig8a.svg"), svg("fig8b.svg"));
    assert!(
        a.contains("Separation change [m]") && !a.contains("diameter"),
        "fig8a"
    );
    assert!(
        b.contains("Mean grain diameter [m]") && b.contains("predicted"),
        "fig8b"
    );
}

/// The browser that renders REPORT.html: $CHROMIUM, else `chromium` or `chromium-browser` on
/// the PATH (`make test` installs Debian's chromium when missing and it runs as root).
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .flat_map(|d| ["chromium", "chromium-browser"].map(|n| d.join(n)))
        .find(|p| p.is_file())
}

/// REPORT.html opens in headless Chromium with every figure decoded (the page's script counts
/// the images that loaded onto `<body data-figures="ok/all">`), from the same Markdown as
/// REPORT.md: every figure REPORT.md shows is an image of the page. Without a browser the test
/// fails under CI and is skipped elsewhere, saying so.
#[test]
fn the_html_report_renders_with_every_figure() {
    let Some(browser) = chromium() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "no chromium on the PATH (set CHROMIUM): `make test` installs it as root"
        );
        eprintln!("skipped: no chromium on the PATH (set CHROMIUM to run this test)");
        return;
    };
    let f = fixture();
    f.need(&["report"]);
    let dir = f.out_dir.path().join("report");
    let md = std::fs::read_to_string(dir.join("REPORT.md")).unwrap();
    let html = std::fs::read_to_string(dir.join("REPORT.html")).unwrap();
    assert!(!md.contains("NO CAPTION"), "a figure without a caption");
    let figures_in_md = md.matches("![").count();
    assert!(figures_in_md > 20, "{figures_in_md} figures in REPORT.md");
    assert_eq!(html.matches("<img ").count(), figures_in_md);
    assert!(html.contains("<table>") && html.contains("id=\"verdicts\""));
    // Self-contained: no image refers to a file beside the page.
    assert!(!html.contains("<img src=\"../"), "an image was not inlined");
    let profile_dir = tempfile::tempdir().unwrap();
    let out = std::process::Command::new(&browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--virtual-time-budget=20000",
            &format!("--user-data-dir={}", profile_dir.path().display()),
            "--dump-dom",
        ])
        .arg(format!("file://{}", dir.join("REPORT.html").display()))
        .output()
        .unwrap_or_else(|e| panic!("running {}: {e}", browser.display()));
    let dom = String::from_utf8_lossy(&out.stdout);
    let want = format!("data-figures=\"{figures_in_md}/{figures_in_md}\"");
    assert!(
        dom.contains(&want),
        "the page did not show every figure (want {want}); status {:?}, stderr {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}
