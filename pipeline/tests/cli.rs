//! End-to-end tests of the `rubble` binary: bad input, missing data, SIGKILL at random moments,
//! and two concurrent runs on one cache. They run the `report` closure (analytic stages and the
//! population), which takes well under a second; the simulations are tested in their crates.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// A scratch repository root: the real configs and expected values, and the committed LCDB
/// fixture (which the quick profile reads) with the manifest that names it when `with_data`;
/// without it, the population's data is missing.
/// Sets `dotted = value` (`value` in TOML) in the TOML file at `path`, adding the key, and its
/// table, where the file lacks them: a profile overrides what it writes.
fn set_key(path: &Path, dotted: &str, value: &str) {
    let mut doc: toml_edit::DocumentMut = std::fs::read_to_string(path).unwrap().parse().unwrap();
    let value: toml_edit::Value = value.parse().unwrap();
    let segs: Vec<&str> = dotted.split('.').collect();
    let (leaf, tables) = segs.split_last().unwrap();
    let mut t = doc.as_table_mut();
    for seg in tables {
        t = t
            .entry(seg)
            .or_insert(toml_edit::table())
            .as_table_mut()
            .unwrap();
    }
    t.insert(leaf, toml_edit::value(value));
    std::fs::write(path, doc.to_string()).unwrap();
}

/// The quick profile of a scratch root.
fn quick_toml(root: &Path) -> PathBuf {
    root.join("configs/profiles/quick.toml")
}

fn scratch(with_data: bool) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let src = repo();
    for sub in [
        "configs",
        "configs/profiles",
        "configs/beyond",
        "expected",
        "crates/population/tests/data",
    ] {
        std::fs::create_dir_all(dir.path().join(sub)).unwrap();
    }
    for f in [
        "configs/rubble.toml",
        "configs/cluster.toml",
        "configs/profiles/paper.toml",
        "configs/profiles/quick.toml",
        "configs/beyond/bodies.toml",
        "configs/beyond/cohesion_laws.toml",
        "expected/paper.toml",
    ] {
        std::fs::copy(src.join(f), dir.path().join(f)).unwrap();
    }
    // The simulations are tested in their crates: here every `enabled = true` of the base
    // profile ([bridges], its protocol, [rubble_pile], [pond], [accuracy]) is switched off, and
    // quick, which extends it, inherits that; a test that needs one sets it in quick.toml.
    let path = dir.path().join("configs/profiles/paper.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let off = text.replace("\nenabled = true\n", "\nenabled = false\n");
    assert!(
        off.matches("\nenabled = false\n").count() >= 4,
        "paper.toml: expected `enabled = …` lines in [bridges], [rubble_pile], [pond], [accuracy]"
    );
    std::fs::write(&path, off).unwrap();
    let quick = std::fs::read_to_string(dir.path().join("configs/profiles/quick.toml")).unwrap();
    assert!(
        !quick.contains("\nenabled = "),
        "quick.toml inherits `enabled` from paper.toml"
    );
    let manifest =
        std::fs::read_to_string(src.join("crates/population/data-manifest.toml")).unwrap();
    let fixture = "crates/population/tests/data/lc_summary_fixture.csv";
    if with_data {
        std::fs::copy(src.join(fixture), dir.path().join(fixture)).unwrap();
    }
    // The full table is looked for nowhere (the tests read the fixture).
    let manifest = manifest.replace(
        "\"../shared/data/lcdb/lc_summary.csv\"",
        "\"data/absent.csv\"",
    );
    std::fs::write(
        dir.path().join("crates/population/data-manifest.toml"),
        manifest,
    )
    .unwrap();
    dir
}

fn rubble(root: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rubble"))
        .arg("--root")
        .arg(root)
        .args(args)
        .env_remove("RUBBLE_DATA_DIR")
        .env_remove("PROFILE")
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every file under `dir` with its bytes, sorted by path.
fn snapshot_tree(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut v = vec![];
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd {
            let p = e.unwrap().path();
            if p.is_dir() {
                v.extend(snapshot_tree(&p));
            } else {
                v.push((p.clone(), std::fs::read(&p).unwrap()));
            }
        }
    }
    v.sort();
    v
}

/// Copies every file under `from` to the same place under `to`.
fn copy_tree(from: &Path, to: &Path) {
    for (p, bytes) in snapshot_tree(from) {
        let dst = to.join(p.strip_prefix(from).unwrap());
        std::fs::create_dir_all(dst.parent().unwrap()).unwrap();
        std::fs::write(dst, bytes).unwrap();
    }
}

fn edit(root: &Path, from: &str, to: &str) {
    let p = root.join("configs/rubble.toml");
    let s = std::fs::read_to_string(&p).unwrap();
    assert!(s.contains(from), "{from} not in config");
    std::fs::write(&p, s.replacen(from, to, 1)).unwrap();
}

#[test]
fn bad_config_names_file_line_key_and_touches_nothing() {
    let root = scratch(true);
    let ok = rubble(root.path(), &["run", "--profile", "quick", "report"]);
    assert!(ok.status.success(), "{}", stderr(&ok));
    let before = snapshot_tree(root.path());
    let cases = [
        (
            "packing_fraction = 0.55",
            "packing_fraction = 1.5",
            "strength.packing_fraction",
            "(0, 1]",
        ),
        (
            "friction_angle_deg = 90.0",
            "friction_angle_deg = 120.0",
            "failure.friction_angle_deg",
            "[0, 90]",
        ),
        (
            "bulk_density_kg_m3 = 2000.0",
            "bulk_density_kg_m3 = 0.0",
            "failure.bulk_density_kg_m3",
            "(0, 30000]",
        ),
        (
            "largest_radius_m = 20.0",
            "largest_radius_m = -1.0",
            "size_distribution.largest_radius_m",
            "> 0",
        ),
        (
            "smallest_radii_m = [1.0e-6, 10.0e-6]",
            "smallest_radii_m = [1.0e-6, 20.0]",
            "size_distribution.smallest_radii_m",
            "must be <",
        ),
        (
            "hamaker_n_per_m = 0.036",
            "hamaker_n_per_m = 0.036\nhamaker = 1",
            "unknown field `hamaker`",
            "expected",
        ),
        (
            "hamaker_n_per_m = 0.036",
            "",
            "missing field `hamaker_n_per_m`",
            "",
        ),
        ("[strength]", "[strength", "rubble.toml", ""),
    ];
    let original = std::fs::read_to_string(root.path().join("configs/rubble.toml")).unwrap();
    for (from, to, key, allowed) in cases {
        edit(root.path(), from, to);
        let o = rubble(root.path(), &["run", "--profile", "quick", "report"]);
        let err = stderr(&o);
        assert!(!o.status.success(), "{to}: should fail");
        assert!(
            err.contains("configs/rubble.toml:"),
            "{to}: no file:line in {err}"
        );
        assert!(err.contains(key) && err.contains(allowed), "{to}: {err}");
        std::fs::write(root.path().join("configs/rubble.toml"), &original).unwrap();
        assert_eq!(snapshot_tree(root.path()).len(), before.len());
    }
    assert_eq!(
        snapshot_tree(root.path()),
        before,
        "a failed run changed the cache or outputs"
    );
}

/// Profile values were not range-checked, so 8 stages ran and were cached before 20
/// failed with no file or line. Every one of these is now refused up front with
/// `file:line:col`, the key and the allowed range, exit 2, and nothing written.
#[test]
fn bad_profile_values_are_refused_before_any_stage_runs() {
    let root = scratch(true);
    let before = snapshot_tree(root.path());
    // (file, key, bad value, what the error says is allowed): the contact law is rubble.toml's,
    // fidelity the profiles'; quick inherits what it does not write from paper.toml.
    let cases = [
        ("rubble.toml", "bridges.contact.kn_n_m", "-5.0", "> 0"),
        ("rubble.toml", "bridges.contact.mu", "-1.0", "[0, 10]"),
        (
            "rubble.toml",
            "bridges.contact.gamma_n_per_s",
            "-10.0",
            "≥ 0",
        ),
        (
            "profiles/paper.toml",
            "bridges.contact.skin_over_radius",
            "0.0",
            "(0, 10]",
        ),
        (
            "profiles/quick.toml",
            "bridges.contact.steps_per_contact",
            "0.5",
            "[10, 100000]",
        ),
        (
            "profiles/quick.toml",
            "bridges.pull.factor",
            "0.9",
            "(1, 10]",
        ),
        (
            "profiles/quick.toml",
            "bridges.settle.energy_ratio_threshold",
            "2.0",
            "(0, 1)",
        ),
    ];
    for (file, key, bad, allowed) in cases {
        let path = root.path().join("configs").join(file);
        let original = std::fs::read_to_string(&path).unwrap();
        set_key(&path, key, bad);
        let edited = std::fs::read_to_string(&path).unwrap();
        let leaf = key.rsplit('.').next().unwrap();
        let line = edited
            .lines()
            .position(|l| l == format!("{leaf} = {bad}"))
            .unwrap_or_else(|| panic!("{key} = {bad} not written to {file}"))
            + 1;
        let o = rubble(root.path(), &["run", "--profile", "quick", "report"]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{key} = {bad}: {err}");
        assert!(
            err.contains(&format!("configs/{file}:{line}:1: `{key}`")),
            "{key} = {bad}: no file:line:col and key in {err}"
        );
        assert!(
            err.contains(allowed),
            "{key} = {bad}: no allowed range in {err}"
        );
        std::fs::write(&path, &original).unwrap();
    }
    edit(
        root.path(),
        "bulk_density_kg_m3 = 2000.0",
        "bulk_density_kg_m3 = 1.0e300",
    );
    let o = rubble(root.path(), &["run", "--profile", "quick", "report"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("failure.bulk_density_kg_m3") && stderr(&o).contains("22 590"),
        "{}",
        stderr(&o)
    );
    edit(
        root.path(),
        "bulk_density_kg_m3 = 1.0e300",
        "bulk_density_kg_m3 = 2000.0",
    );
    // A profile is a name in configs/profiles/, never a path to another TOML file.
    let o = rubble(root.path(), &["run", "--profile", "../rubble", "report"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("not a profile name") && stderr(&o).contains("available: paper, quick"),
        "{}",
        stderr(&o)
    );
    for args in [
        ["run", "--jobs", "0", "report"],
        ["run", "--threads", "0", "report"],
    ] {
        let o = rubble(root.path(), &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        assert!(stderr(&o).contains("1..=1024"), "{args:?}: {}", stderr(&o));
    }
    assert_eq!(
        snapshot_tree(root.path()),
        before,
        "a refused run wrote something"
    );
}

/// A settle that stops on its time guard still stores its stage (the pull may use it), but says
/// on the terminal and in its values that it did not settle.
#[test]
fn a_settle_ending_on_its_time_guard_says_so() {
    let root = scratch(false);
    let p = quick_toml(root.path());
    set_key(&p, "bridges.enabled", "true");
    set_key(&p, "bridges.settle.max_time_s", "20.0");
    set_key(&p, "bridges.settle.snapshot_times_s", "[0.0]");
    let stage = "settle.L1_2-3.cs1.s1";
    let o = rubble(root.path(), &["run", "--profile", "quick", stage]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains(&format!(
            "warning: stage `{stage}` finished, but did NOT settle"
        )),
        "{err}"
    );
    let values: serde_json::Value = serde_json::from_slice(
        &std::fs::read(
            root.path()
                .join("out/quick")
                .join(stage)
                .join("values.json"),
        )
        .unwrap(),
    )
    .unwrap();
    assert_eq!(values["settled"], serde_json::json!(false), "{values}");
}

#[test]
fn unknown_stage_and_profile_list_the_valid_ones() {
    let root = scratch(true);
    // A flag the Slurm submitter cannot honour is refused, not ignored, before anything runs.
    let o = rubble(root.path(), &["run", "--wait", "table1"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("--wait waits for Slurm jobs"),
        "{}",
        stderr(&o)
    );
    assert!(!root.path().join(".rubble-cache").exists());
    let o = rubble(root.path(), &["run", "nope"]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("valid stages are: size_distribution, strength"),
        "{}",
        stderr(&o)
    );
    let o = rubble(root.path(), &["run", "--profile", "quick", "tabel1"]);
    assert!(
        stderr(&o).contains("did you mean `table1`"),
        "{}",
        stderr(&o)
    );
    // With the bridges on, the quick DAG has too many stages to list: only the nearest.
    let p = quick_toml(root.path());
    let q = std::fs::read_to_string(&p).unwrap();
    set_key(&p, "bridges.enabled", "true");
    let o = rubble(
        root.path(),
        &["explain", "--profile", "quick", "pull.L1_2-3.cs1.s9"],
    );
    let err = stderr(&o);
    assert!(
        err.contains("did you mean `pull.L1_2-3.cs1.s1`")
            && err.contains("`rubble list` shows all"),
        "{err}"
    );
    std::fs::write(&p, q).unwrap();
    let o = rubble(root.path(), &["run", "--profile", "fast"]);
    assert!(
        stderr(&o).contains("available: paper, quick"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn missing_data_fails_population_only_with_instructions() {
    let root = scratch(false);
    // The paper profile reads the full table, which is where a user needs the instructions.
    let o = rubble(root.path(), &["run", "--profile", "paper", "report"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("lc_summary.csv") && err.contains("PDS"),
        "{err}"
    );
    for stage in [
        "size_distribution",
        "strength",
        "table1",
        "failure",
        "fig_size_distribution",
        "report",
    ] {
        assert!(
            err.contains(&format!("ran  {stage}")),
            "{stage} did not run: {err}"
        );
    }
    assert!(err.contains("skipped  fig_population"), "{err}");
    let report = std::fs::read_to_string(root.path().join("out/paper/report/REPORT.md")).unwrap();
    assert!(report.contains("Not available in this run"));
}

/// `plan` costs every stage the cache recorded: after a run nothing remains, the whole DAG's
/// work is the recorded times' sum, and the wall time on many slots is the critical path.
#[test]
fn plan_costs_the_recorded_stages_and_predicts_the_wall_time() {
    let root = scratch(true);
    assert!(
        rubble(root.path(), &["run", "--profile", "quick", "report"])
            .status
            .success()
    );
    let o = rubble(
        root.path(),
        &[
            "plan",
            "--profile",
            "quick",
            "--nodes",
            "1,64",
            "--cores",
            "2",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("0 to run"), "{out}");
    assert!(out.contains("what remains: 0.00 core-hours"), "{out}");
    assert!(
        out.contains("critical path") && out.contains("report"),
        "{out}"
    );
    assert!(out.contains("0 without any estimate"), "{out}");
    let o = rubble(root.path(), &["plan", "--profile", "quick", "--cores", "0"]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("--cores"), "{}", stderr(&o));
}

#[test]
fn explain_names_the_changed_parameter_and_its_dependents() {
    let root = scratch(true);
    assert!(
        rubble(root.path(), &["run", "--profile", "quick", "report"])
            .status
            .success()
    );
    let o = rubble(root.path(), &["explain", "report", "--profile", "quick"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("strength: fresh"), "{out}");
    // Without --profile, explain and list show the profile last run (not paper's "never run"),
    // and say so on their first line; list fits 100 columns and explains its marks.
    let o = rubble(root.path(), &["explain", "report"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.starts_with("profile `quick` (the one `rubble run` last used"),
        "{out}"
    );
    assert!(
        out.contains("strength: fresh") && !out.contains("never run"),
        "{out}"
    );
    let o = rubble(root.path(), &["list"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.starts_with("profile `quick`"), "{out}");
    assert!(
        out.lines()
            .any(|l| l.contains("?,") || l.trim_end().ends_with('?')),
        "no optional upstream marked: {out}"
    );
    assert!(out.contains("`stage?`: an optional upstream"), "{out}");
    for line in out.lines() {
        assert!(line.chars().count() <= 100, "over 100 columns: {line}");
    }
    let o = rubble(root.path(), &["list", "--profile", "paper"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.starts_with("profile `paper` (chosen with --profile"),
        "{out}"
    );
    edit(
        root.path(),
        "s_yy_n_per_m = 1.56e-4",
        "s_yy_n_per_m = 2.0e-4",
    );
    let o = rubble(root.path(), &["explain", "report", "--profile", "quick"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("parameter `s_yy_n_per_m`: 0.000156 → 0.0002"),
        "{out}"
    );
    assert!(
        out.contains("table1: would re-run") && out.contains("failure: fresh"),
        "{out}"
    );
    let o = rubble(root.path(), &["run", "--profile", "quick", "report"]);
    let err = stderr(&o);
    for s in [
        "ran  strength",
        "ran  table1",
        "cached  failure",
        "cached  population",
        "cached  fig_population",
    ] {
        assert!(err.contains(s), "expected `{s}` in {err}");
    }
    // A comment edit re-runs nothing.
    edit(root.path(), "[strength]", "[strength]\n# a new comment");
    let o = rubble(root.path(), &["run", "--profile", "quick", "report"]);
    assert!(stderr(&o).contains("nothing to do"), "{}", stderr(&o));
}

#[test]
fn sigkill_at_any_moment_leaves_a_cache_that_later_runs_trust_correctly() {
    let reference = scratch(true);
    assert!(
        rubble(reference.path(), &["run", "--profile", "quick", "report"])
            .status
            .success()
    );
    let want = snapshot_tree(&reference.path().join("out"));
    let want: Vec<_> = want
        .into_iter()
        .map(|(p, b)| (p.strip_prefix(reference.path()).unwrap().to_path_buf(), b))
        .collect();

    let root = scratch(true);
    for i in 0..12u64 {
        let mut child = Command::new(env!("CARGO_BIN_EXE_rubble"))
            .arg("--root")
            .arg(root.path())
            .args(["run", "--profile", "quick", "--force", "report"])
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(5 + 9 * i));
        let _ = child.kill(); // SIGKILL on Unix
        let _ = child.wait();
    }
    let o = rubble(root.path(), &["run", "--profile", "quick", "report"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let got: Vec<_> = snapshot_tree(&root.path().join("out"))
        .into_iter()
        .map(|(p, b)| (p.strip_prefix(root.path()).unwrap().to_path_buf(), b))
        .filter(|(p, _)| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    assert_eq!(got.len(), want.len());
    for ((gp, gb), (wp, wb)) in got.iter().zip(&want) {
        assert_eq!(gp, wp);
        assert!(gb == wb, "{} differs after interrupted runs", gp.display());
    }
}

/// Runs share the cache: only `rubble clean` takes it exclusively. A run that meets an exclusive
/// holder waits, says so and completes once it is released; a shared holder (another run, a
/// Slurm job) does not stop it. Then two real runs race each other over the whole quick report
/// and both succeed, leaving one entry per stage.
#[test]
fn concurrent_runs_share_the_cache_and_wait_only_for_clean() {
    use std::io::BufRead;
    let root = scratch(true);
    let cache = root.path().join(".rubble-cache");
    std::fs::create_dir_all(&cache).unwrap();
    let lock = std::fs::File::create(cache.join("lock")).unwrap();
    lock.lock().unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_rubble"))
        .arg("--root")
        .arg(root.path())
        .args(["run", "--profile", "quick", "table1"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let err = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        for line in std::io::BufReader::new(err).lines() {
            let _ = tx.send(line.unwrap());
        }
    });
    let first = rx
        .recv_timeout(std::time::Duration::from_secs(60))
        .expect("the run printed nothing");
    assert!(first.contains("waiting for `rubble clean`"), "{first}");
    std::thread::sleep(std::time::Duration::from_millis(300));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run went on under an exclusive lock"
    );
    assert!(
        !cache.join("entries").join("table1").exists(),
        "a stage ran under an exclusive lock"
    );
    lock.unlock().unwrap();
    let status = child.wait().unwrap();
    reader.join().unwrap();
    let rest: Vec<String> = rx.try_iter().collect();
    assert!(status.success(), "{rest:?}");
    assert!(rest.iter().any(|l| l.contains("ran  table1")), "{rest:?}");
    // A shared holder does not make a run wait.
    lock.lock_shared().unwrap();
    let o = rubble(root.path(), &["run", "--profile", "quick", "strength"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("waiting"), "{}", stderr(&o));
    drop(lock);
    std::fs::remove_dir_all(&cache).unwrap();

    let spawn = || {
        Command::new(env!("CARGO_BIN_EXE_rubble"))
            .arg("--root")
            .arg(root.path())
            .args(["run", "--profile", "quick", "report"])
            .output()
    };
    let (a, b) = std::thread::scope(|s| {
        let a = s.spawn(spawn);
        let b = s.spawn(spawn);
        (a.join().unwrap().unwrap(), b.join().unwrap().unwrap())
    });
    assert!(a.status.success(), "{}", stderr(&a));
    assert!(b.status.success(), "{}", stderr(&b));
    for stage in std::fs::read_dir(cache.join("entries")).unwrap() {
        let stage = stage.unwrap();
        let n = std::fs::read_dir(stage.path())
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .ends_with(".json")
            })
            .count();
        assert_eq!(n, 1, "{:?} has {n} entries", stage.file_name());
    }
    let o = rubble(root.path(), &["run", "--profile", "quick", "report"]);
    assert!(stderr(&o).contains("nothing to do"));
}

/// No lock is held across stages: while one process computes a settle, another process runs a
/// different stage to the end; a third that needs the same settle waits for it and takes its
/// entry instead of computing it again (many Slurm jobs on one cache).
#[test]
fn a_stage_in_progress_blocks_only_the_same_stage() {
    let root = scratch(true);
    set_key(&quick_toml(root.path()), "bridges.enabled", "true");
    let cache = root.path().join(".rubble-cache");
    let settle = "settle.L1_2-3.cs1.s1";
    let spawn = |stage: &str| {
        Command::new(env!("CARGO_BIN_EXE_rubble"))
            .arg("--root")
            .arg(root.path())
            .args(["run", "--profile", "quick", "--jobs", "1", stage])
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap()
    };
    let mut first = spawn(settle);
    // The settle holds its stage-key lock once its lock folder exists.
    let t0 = std::time::Instant::now();
    while !cache.join("locks").join(settle).exists() {
        assert!(t0.elapsed().as_secs() < 120, "the settle never started");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let other = rubble(root.path(), &["run", "--profile", "quick", "table1"]);
    assert!(other.status.success(), "{}", stderr(&other));
    assert!(
        first.try_wait().unwrap().is_none(),
        "the settle ended before the other stage: this test needs a settle longer than a table"
    );
    let second = spawn(settle);
    let (a, b) = (
        first.wait_with_output().unwrap(),
        second.wait_with_output().unwrap(),
    );
    assert!(a.status.success(), "{}", stderr(&a));
    assert!(b.status.success(), "{}", stderr(&b));
    let b_err = stderr(&b);
    assert!(
        b_err.contains("another process computed it meanwhile") || b_err.contains("cached  settle"),
        "the second run computed the settle again: {b_err}"
    );
    let entries = std::fs::read_dir(cache.join("entries").join(settle))
        .unwrap()
        .count();
    assert_eq!(entries, 1);
}

#[test]
fn a_closed_pipe_ends_the_listing_quietly() {
    let root = scratch(true);
    let mut child = Command::new(env!("CARGO_BIN_EXE_rubble"))
        .arg("--root")
        .arg(root.path())
        .args(["list", "--profile", "quick"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Like `rubble list | head -0`: the reader goes away before the listing is written.
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
}

/// A bridge settle SIGKILLed after it saved a checkpoint resumes from it on the next run and
/// stores the same bytes as a settle that was never interrupted (a paper-profile settle runs for
/// hours; this one is the quick L1 2–3 system cut to 600 s of simulated time).
#[test]
fn a_killed_settle_resumes_from_its_checkpoint_to_the_same_bytes() {
    let stage = "settle.L1_2-3.cs1.s1";
    let short = |root: &Path| {
        let p = quick_toml(root);
        set_key(&p, "bridges.enabled", "true");
        set_key(&p, "bridges.settle.max_time_s", "600.0");
        set_key(&p, "bridges.settle.snapshot_times_s", "[0.0, 100.0, 500.0]");
    };
    let run = ["run", "--profile", "quick", "--jobs", "1", stage];
    let reference = scratch(false);
    short(reference.path());
    let o = rubble(reference.path(), &run);
    assert!(o.status.success(), "{}", stderr(&o));
    let state = |root: &Path| std::fs::read(root.join("out/quick").join(stage).join("state.json"));
    let want = state(reference.path()).unwrap();

    let root = scratch(false);
    short(root.path());
    let partial = root.path().join(".rubble-cache/partial").join(stage);
    let checkpoint = || -> Option<PathBuf> {
        let key = std::fs::read_dir(&partial).ok()?.next()?.ok()?.path();
        Some(key.join("settle-checkpoint.json")).filter(|p| p.is_file())
    };
    let mut child = Command::new(env!("CARGO_BIN_EXE_rubble"))
        .arg("--root")
        .arg(root.path())
        .args(run)
        // It writes a checkpoint at its first check and stops there, however fast the settle
        // (see pipeline/src/checkpoint.rs).
        .env("RUBBLE_FAILPOINT", "pause-after-checkpoint")
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    while checkpoint().is_none() && t0.elapsed().as_secs() < 300 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = child.kill(); // SIGKILL on Unix
    let _ = child.wait();
    assert!(checkpoint().is_some(), "no checkpoint was written");
    assert!(
        state(root.path()).is_err(),
        "the settle finished before it was killed: the test needs a longer settle"
    );

    // The same checkpoint with one digit of a position changed, in a copy of the repository: it
    // is dropped with a line that says so, and the settle starts over to the same bytes (before
    // checkpoints carried a digest it was resumed, and stored other bytes under the same key).
    let tampered = tempfile::tempdir().unwrap();
    copy_tree(root.path(), tampered.path());
    let cp = checkpoint()
        .unwrap()
        .strip_prefix(root.path())
        .unwrap()
        .to_path_buf();
    let cp = tampered.path().join(cp);
    let text = std::fs::read_to_string(&cp).unwrap();
    let at = text.find("\"pos\"").expect("a checkpoint holds positions");
    let digit = at + text[at..].find(|c: char| c.is_ascii_digit()).unwrap();
    let mut bytes = text.into_bytes();
    bytes[digit] = if bytes[digit] == b'7' { b'3' } else { b'7' };
    std::fs::write(&cp, bytes).unwrap();
    let o = rubble(tampered.path(), &run);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("dropping the checkpoint") && stderr(&o).contains("edited or damaged"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("resuming"), "{}", stderr(&o));
    assert!(
        state(tampered.path()).unwrap() == want,
        "a settle restarted after a dropped checkpoint differs"
    );

    let o = rubble(root.path(), &run);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("resuming from the checkpoint at t = "),
        "{}",
        stderr(&o)
    );
    assert!(
        state(root.path()).unwrap() == want,
        "resumed settle differs"
    );
    assert!(
        !partial.exists(),
        "checkpoints are removed once the entry is stored"
    );
}

#[test]
fn exported_bundles_make_another_cache_fresh_with_the_same_outputs() {
    let a = scratch(true);
    let ran = rubble(a.path(), &["run", "--profile", "quick", "report"]);
    assert!(ran.status.success(), "{}", stderr(&ran));
    let bundles = tempfile::tempdir().unwrap();
    let dir = bundles.path().to_str().unwrap();
    let o = rubble(a.path(), &["cache", "export", dir]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("entry bundles written, 0 unchanged"),
        "{}",
        stderr(&o)
    );

    let b = scratch(true);
    let o = rubble(b.path(), &["cache", "import", dir]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("entries imported, 0 already here"),
        "{}",
        stderr(&o)
    );
    let o = rubble(b.path(), &["run", "--profile", "quick", "report"]);
    assert!(stderr(&o).contains("nothing to do"), "{}", stderr(&o));
    let outputs = |root: &Path| -> Vec<(PathBuf, Vec<u8>)> {
        let out = root.join("out");
        snapshot_tree(&out)
            .into_iter()
            .map(|(p, bytes)| (p.strip_prefix(&out).unwrap().to_path_buf(), bytes))
            .collect()
    };
    assert_eq!(outputs(a.path()), outputs(b.path()));

    // Re-exporting an unchanged cache rewrites nothing.
    let o = rubble(a.path(), &["cache", "export", dir]);
    assert!(
        stderr(&o).contains(" 0 entry bundles written"),
        "{}",
        stderr(&o)
    );
}

/// `rubble scene run FILE` needs no repository (it used to demand `--root`), and with its output
/// going to a file it prints progress lines (every RUBBLE_PROGRESS_EVERY_S, 300 s by default).
#[test]
fn a_scene_runs_outside_a_checkout_and_logs_progress() {
    let dir = tempfile::tempdir().unwrap();
    let scene = std::fs::read_to_string(repo().join("crates/dem/scenes/small_bridge.toml"))
        .unwrap()
        .replace("max_time_s = 2000.0", "max_time_s = 2.0")
        .replace("time_s = 400.0", "time_s = 1.0");
    let file = dir.path().join("short.toml");
    std::fs::write(&file, scene).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_rubble"))
        .current_dir(dir.path())
        .args(["scene", "run", "short.toml", "--threads", "1"])
        .env("RUBBLE_PROGRESS_EVERY_S", "0")
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("running  short.toml"), "{err}");
    assert!(dir.path().join("out_small_bridge/timeseries.csv").is_file());
}

/// Whether a Slurm controller answers (`.ci/slurm.sh start`, which `make test` runs, starts one).
/// In CI it must: there the test fails instead of being skipped.
fn slurm_up() -> bool {
    let up = Command::new("sinfo")
        .arg("-h")
        .output()
        .is_ok_and(|o| o.status.success());
    if !up {
        assert!(
            std::env::var("CI").is_err(),
            "CI=true but no Slurm controller answers `sinfo`: `.ci/slurm.sh start` (run by `make test`) should have started one"
        );
        eprintln!(
            "skipped: no Slurm here (`make test` starts one as root on Debian: .ci/slurm.sh)"
        );
    }
    up
}

/// Polls `rubble status` until no stage of the run is pending or running.
fn wait_for_jobs(root: &Path, targets: &[&str]) -> String {
    let t0 = std::time::Instant::now();
    loop {
        let mut args = vec!["status", "--profile", "quick"];
        args.extend(targets);
        let o = rubble(root, &args);
        let text = String::from_utf8_lossy(&o.stdout).into_owned();
        assert!(o.status.success(), "{}", stderr(&o));
        let busy = text.lines().any(|l| {
            let w: Vec<&str> = l.split_whitespace().collect();
            w.len() >= 2 && ["pending", "running", "configuring", "completing"].contains(&w[1])
        });
        if !busy {
            return text;
        }
        assert!(
            t0.elapsed().as_secs() < 600,
            "jobs still queued after 10 min:\n{text}"
        );
        std::thread::sleep(std::time::Duration::from_millis(500));
    }
}

/// The Slurm executor on a real one-node Slurm: quick-profile stages (the analytic
/// side, a bridge settle and pull, an aggregate spun up: dependencies two deep) submitted as one
/// job each end in the same bytes as the in-process run; a second submission submits nothing.
#[test]
fn slurm_jobs_give_the_in_process_bytes_and_submit_nothing_twice() {
    if !slurm_up() {
        return;
    }
    // One of the quick profile's shortest bridge settles, with its pull.
    let targets = [
        "table1",
        "fig_size_distribution",
        "pull.L1_2.cs1.s1",
        "spinup.B0.s1",
    ];
    let setup = |root: &Path| {
        let p = quick_toml(root);
        set_key(&p, "bridges.enabled", "true");
        set_key(&p, "rubble_pile.enabled", "true");
    };
    let reference = scratch(true);
    setup(reference.path());
    let mut args = vec!["run", "--profile", "quick"];
    args.extend(targets);
    let o = rubble(reference.path(), &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let tree = |root: &Path| -> Vec<(PathBuf, Vec<u8>)> {
        snapshot_tree(&root.join("out/quick"))
            .into_iter()
            .map(|(p, b)| (p.strip_prefix(root).unwrap().to_path_buf(), b))
            .collect()
    };
    let want = tree(reference.path());

    let root = scratch(true);
    setup(root.path());
    let mut slurm = vec![
        "run",
        "--profile",
        "quick",
        "--executor",
        "slurm",
        "--threads",
        "1",
        "--jobs",
        "1",
    ];
    slurm.extend(targets);
    let o = rubble(root.path(), &slurm);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("submitted"), "{}", stderr(&o));
    let status = wait_for_jobs(root.path(), &targets);
    assert!(!status.contains("failed"), "{status}");
    let got = tree(root.path());
    assert_eq!(got.len(), want.len(), "{status}");
    for ((gp, gb), (wp, wb)) in got.iter().zip(&want) {
        assert_eq!(gp, wp);
        assert!(
            gb == wb,
            "{} differs between Slurm and in-process",
            gp.display()
        );
    }
    // Everything is cached: nothing is submitted.
    let o = rubble(root.path(), &slurm);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("0 submitted, 0 still queued"),
        "{}",
        stderr(&o)
    );
    // A new --out is filled with the cached stages' outputs; --force submits the named stage
    // again and --wait stays until it is done; status works from outside the repository.
    let fresh_out = root.path().join("other-out");
    let mut forced = slurm.clone();
    forced.retain(|a| !targets.contains(a));
    let fresh_out_s = fresh_out.to_str().unwrap().to_string();
    forced.extend([
        "--force",
        "--wait",
        "--poll-s",
        "1",
        "--out",
        &fresh_out_s,
        "fig_size_distribution",
    ]);
    let o = rubble(root.path(), &forced);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 submitted"), "{}", stderr(&o));
    assert!(fresh_out
        .join("quick/size_distribution/values.json")
        .is_file());
    assert!(fresh_out.join("quick/fig_size_distribution").is_dir());
    // With a retry: the first attempt succeeds, Slurm drops the retry, the gate passes, and the
    // run ends done.
    let mut retried = slurm.clone();
    retried.retain(|a| !targets.contains(a));
    retried.extend([
        "--force",
        "--retries",
        "1",
        "--wait",
        "--poll-s",
        "1",
        "table1",
    ]);
    let o = rubble(root.path(), &retried);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout)
            .lines()
            .any(|l| l.starts_with("table1") && l.contains("done")),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let elsewhere = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_rubble"))
        .current_dir(elsewhere.path())
        .args(["--cache-dir"])
        .arg(root.path().join(".rubble-cache"))
        .args(["status", "--profile", "quick", "fig_size_distribution"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("done"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}

/// On the same one-node Slurm, a settle whose job is killed mid-run (as a time limit would) is
/// resubmitted by the next run and resumes from its checkpoint to the in-process run's bytes.
#[test]
fn a_killed_slurm_settle_resumes_from_its_checkpoint_to_the_in_process_bytes() {
    if !slurm_up() {
        return;
    }
    let setup = |root: &Path| {
        let p = quick_toml(root);
        set_key(&p, "bridges.enabled", "true");
    };
    let reference = scratch(true);
    setup(reference.path());
    let root = scratch(true);
    setup(root.path());
    // A settle killed mid-run resumes when resubmitted.
    let settle = "settle.L1_2-3.cs1.s1";
    let mut one = vec![
        "run",
        "--profile",
        "quick",
        "--executor",
        "slurm",
        "--threads",
        "1",
        "--jobs",
        "1",
        "--checkpoint-every",
        "1",
    ];
    one.push(settle);
    // The job stops at its first checkpoint (the fail point of pipeline/src/checkpoint.rs; sbatch
    // passes the environment on), so it is still running when it is cancelled, however fast the
    // settle.
    let o = Command::new(env!("CARGO_BIN_EXE_rubble"))
        .arg("--root")
        .arg(root.path())
        .args(&one)
        .env_remove("RUBBLE_DATA_DIR")
        .env_remove("PROFILE")
        .env("RUBBLE_FAILPOINT", "pause-after-checkpoint")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let partial = root.path().join(".rubble-cache/partial").join(settle);
    let t0 = std::time::Instant::now();
    while std::fs::read_dir(&partial).map_or(true, |mut d| d.next().is_none()) {
        assert!(t0.elapsed().as_secs() < 300, "no checkpoint appeared");
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    let o = rubble(root.path(), &["cancel", "--profile", "quick"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("cancelled 1 job"), "{}", stderr(&o));
    let status = wait_for_jobs(root.path(), &[settle]);
    assert!(
        status.contains("failed"),
        "the cancelled settle should show as failed: {status}"
    );
    let o = rubble(root.path(), &one);
    assert!(stderr(&o).contains("1 submitted"), "{}", stderr(&o));
    let status = wait_for_jobs(root.path(), &[settle]);
    assert!(
        status
            .lines()
            .any(|l| l.starts_with(settle) && l.contains("done")),
        "{status}"
    );
    // One log per attempt: the cancelled one ended without an exit code, the resubmitted one
    // resumed and exited 0; each names its stage, job, host and command.
    let dir = root
        .path()
        .join(".rubble-cache/slurm/logs/quick")
        .join(settle);
    let logs: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| std::fs::read_to_string(e.unwrap().path()).unwrap())
        .collect();
    assert_eq!(logs.len(), 2, "{logs:?}");
    let resumed = logs
        .iter()
        .find(|l| l.contains("resuming from the checkpoint"))
        .unwrap_or_else(|| panic!("{logs:?}"));
    assert!(resumed.contains("rubble job: exit code 0"), "{resumed}");
    assert!(
        resumed.starts_with(&format!("rubble job: stage {settle}, job ")),
        "{resumed}"
    );
    assert!(
        logs.iter().any(|l| !l.contains("rubble job: exit code")),
        "the cancelled attempt's log is kept: {logs:?}"
    );
    let o = rubble(reference.path(), &["run", "--profile", "quick", settle]);
    assert!(o.status.success(), "{}", stderr(&o));
    let state =
        |r: &Path| std::fs::read(r.join("out/quick").join(settle).join("state.json")).unwrap();
    assert!(
        state(root.path()) == state(reference.path()),
        "the resumed settle differs"
    );
}

/// A scene whose settle ends on its time guard says it did NOT settle, on its phase's line and
/// in a warning, instead of a bare "time".
#[test]
fn a_scene_settle_on_its_time_guard_says_not_settled() {
    let dir = tempfile::tempdir().unwrap();
    let scene = std::fs::read_to_string(repo().join("crates/dem/scenes/small_bridge.toml"))
        .unwrap()
        .replace("max_time_s = 2000.0", "max_time_s = 2.0")
        .replace("time_s = 400.0", "time_s = 1.0");
    let file = dir.path().join("short.toml");
    std::fs::write(&file, scene).unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_rubble"))
        .current_dir(dir.path())
        .args(["scene", "run", "short.toml", "--threads", "1"])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("time guard reached, NOT settled"), "{err}");
    assert!(
        err.contains("warning: phase 1 (settle) did NOT settle"),
        "{err}"
    );
}

/// `rubble scene run` uses no repository or cache, so it refuses `--cache-dir` rather than
/// ignore it, and a missing scene file is reported once.
#[test]
fn a_scene_run_refuses_a_cache_and_names_a_missing_file_once() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_rubble"))
        .current_dir(dir.path())
        .args(["--cache-dir", "c", "scene", "run", "x.toml"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("takes no --root or --cache-dir"),
        "{}",
        stderr(&o)
    );
    let o = Command::new(env!("CARGO_BIN_EXE_rubble"))
        .current_dir(dir.path())
        .args(["scene", "run", "missing.toml"])
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("missing.toml"), "{err}");
    assert_eq!(err.matches("No such file").count(), 1, "{err}");
}

/// `rubble run` (and so `make stage`) without --profile runs the profile last run with the cache,
/// and says which, rather than start a paper-size run after `make quick`.
#[test]
fn run_without_a_profile_takes_the_last_one_and_says_so() {
    let root = scratch(true);
    let o = rubble(root.path(), &["run", "--profile", "quick", "table1"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = rubble(root.path(), &["run", "table1"]);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("profile `quick` (the one `rubble run` last used with this cache"),
        "{err}"
    );
    assert!(err.contains("/quick"), "{err}");
}

/// A relative `--out` is taken from the current directory, as every command-line path is, not
/// from `--root`.
#[test]
fn a_relative_out_is_taken_from_the_current_directory() {
    let root = scratch(true);
    let cwd = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_rubble"))
        .current_dir(cwd.path())
        .arg("--root")
        .arg(root.path())
        .args(["run", "--profile", "quick", "--out", "rel", "table1"])
        .env_remove("PROFILE")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(cwd.path().join("rel/quick/table1/values.json").is_file());
    assert!(!root.path().join("rel").exists());
}

/// Every argument says what it is in `--help` (`explain STAGE`, `clean --outputs`).
#[test]
fn every_argument_has_help_text() {
    let help = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_rubble"))
            .args(args)
            .output()
            .unwrap();
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    assert!(help(&["explain", "--help"]).contains("The stage to explain"));
    let clean = help(&["clean", "--help"]);
    assert!(clean.contains("Also delete the output folder"), "{clean}");
    assert!(
        clean.contains("The output folder root to delete"),
        "{clean}"
    );
}

/// A config file that is not UTF-8 is refused with the line where the bad byte is.
#[test]
fn a_config_that_is_not_utf8_names_its_line() {
    let root = scratch(true);
    let path = root.path().join("configs/rubble.toml");
    let mut bytes = std::fs::read(&path).unwrap();
    // A Latin-1 "é" (0xE9) in a comment of line 2.
    let nl = bytes.iter().position(|&b| b == b'\n').unwrap();
    bytes.insert(nl + 3, 0xE9);
    std::fs::write(&path, bytes).unwrap();
    let o = rubble(root.path(), &["run", "--profile", "quick", "table1"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("rubble.toml:2:"), "{err}");
    assert!(err.contains("not UTF-8"), "{err}");
}

/// `rubble plan` costs what the cache has not recorded from the cluster file's family
/// estimates (and says they are upper bounds); a bad value is refused naming its key.
#[test]
fn plan_uses_the_cluster_files_estimates_and_refuses_a_bad_one() {
    let root = scratch(false);
    let o = rubble(root.path(), &["plan", "--profile", "quick"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("from the cluster file's family estimates"),
        "{out}"
    );
    assert!(out.contains("upper bounds"), "{out}");
    let bad = root.path().join("bad.toml");
    std::fs::write(&bad, "[defaults]\ntime_s = -1\n").unwrap();
    let o = rubble(
        root.path(),
        &[
            "plan",
            "--profile",
            "quick",
            "--cluster-config",
            bad.to_str().unwrap(),
        ],
    );
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("defaults.time_s = -1"),
        "{}",
        stderr(&o)
    );
    std::fs::write(&bad, "[defaults]\ntime_s = 1\nmemory = 3\n").unwrap();
    let o = rubble(
        root.path(),
        &[
            "plan",
            "--profile",
            "quick",
            "--cluster-config",
            bad.to_str().unwrap(),
        ],
    );
    assert!(stderr(&o).contains("memory"), "{}", stderr(&o));
}

/// A Slurm submission checks every data file its jobs will read before it queues anything:
/// without the LCDB, `population` is refused at once, naming the stage and the file.
#[test]
fn a_slurm_submission_refuses_missing_data_before_queueing() {
    let root = scratch(false);
    let o = rubble(
        root.path(),
        &[
            "run",
            "--profile",
            "quick",
            "--executor",
            "slurm",
            "population",
        ],
    );
    assert!(!o.status.success());
    let err = stderr(&o);
    assert!(err.contains("stage `population` needs data"), "{err}");
    assert!(err.contains("nothing was submitted"), "{err}");
    assert!(!root.path().join(".rubble-cache/slurm/quick.json").exists());
}
