//! Event-log tests in the style of salsa: after each kind of change, assert exactly which stages
//! re-ran. Synthetic stages with a JSON config keep these independent of the paper's physics.

use anyhow::Result;
use rubble_dag::cache::Cache;
use rubble_dag::{Dag, DataResolver, Freshness, Outcome, Outputs, RunOptions, Stage};
use serde_json::{json, Value};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// Runs `f` on a worker of the current rayon pool, as a simulating stage does.
fn on_pool_worker<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    if rayon::current_thread_index().is_some() {
        f()
    } else {
        rayon::scope(|_| f())
    }
}

struct NoData;
impl DataResolver for NoData {
    fn resolve(&self, name: &str) -> Result<(PathBuf, String)> {
        anyhow::bail!("data `{name}` is not available in this test")
    }
}

/// a → b → d, a → c → d; `b` reads only `cfg.b`, its output is `floor(b)` so fractional edits give
/// identical output (early cutoff); `plot` reads `cfg.colour` and a's output.
fn dag(counter: Arc<AtomicUsize>) -> Dag<Value> {
    let c = move || {
        let k = counter.clone();
        move || {
            k.fetch_add(1, Ordering::SeqCst);
        }
    };
    let out = |name: &str, v: Value| -> Outputs {
        Outputs::from([(name.to_string(), serde_json::to_vec(&v).unwrap())])
    };
    let (ca, cb, cc, cd, cp) = (c(), c(), c(), c(), c());
    Dag::new(vec![
        Stage::new(
            "a",
            1,
            "source",
            |cfg: &Value| cfg["a"].clone(),
            move |i| {
                ca();
                Ok(out("a.json", i.params.clone()))
            },
        ),
        Stage::new(
            "b",
            1,
            "floor of b",
            |cfg: &Value| cfg["b"].clone(),
            move |i| {
                cb();
                let a: Value = i.upstream_json("a", "a.json")?;
                Ok(out(
                    "b.json",
                    json!({"a": a, "b": i.params.as_f64().unwrap().floor()}),
                ))
            },
        )
        .deps(&["a"]),
        Stage::new(
            "c",
            1,
            "copy of a",
            |_: &Value| json!(null),
            move |i| {
                cc();
                Ok(out("c.json", i.upstream_json::<Value>("a", "a.json")?))
            },
        )
        .deps(&["a"]),
        Stage::new(
            "d",
            1,
            "join",
            |_: &Value| json!(null),
            move |i| {
                cd();
                let b: Value = i.upstream_json("b", "b.json")?;
                let c: Value = i.upstream_json("c", "c.json")?;
                Ok(out("d.json", json!([b, c])))
            },
        )
        .deps(&["b", "c"]),
        Stage::new(
            "plot",
            1,
            "styled",
            |cfg: &Value| cfg["colour"].clone(),
            move |i| {
                cp();
                Ok(out("plot.txt", i.params.clone()))
            },
        )
        .deps(&["a"]),
    ])
    .unwrap()
}

fn opts<'a>(targets: &[&str]) -> RunOptions<'a> {
    RunOptions {
        profile: "test",
        targets: targets.iter().map(|s| s.to_string()).collect(),
        force: false,
        jobs: 2,
        threads_per_stage: 1,
        out_dir: None,
        interactive: false,
        checkpoint_every_s: 600.0,
    }
}

fn sorted(mut v: Vec<&str>) -> Vec<&str> {
    v.sort();
    v
}

#[test]
fn reruns_exactly_what_changed() {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::open(dir.path()).unwrap();
    let n = Arc::new(AtomicUsize::new(0));
    let dag = dag(n.clone());
    let mut cfg = json!({"a": 1, "b": 2.0, "colour": "red", "comment": "x"});

    let r = dag.run(&cfg, &cache, &NoData, &opts(&[])).unwrap();
    assert_eq!(sorted(r.ran()), vec!["a", "b", "c", "d", "plot"]);

    // No change: nothing runs.
    let r = dag.run(&cfg, &cache, &NoData, &opts(&[])).unwrap();
    assert!(r.ran().is_empty(), "{:?}", r.events);
    assert_eq!(r.cached().len(), 5);

    // A key no stage reads (like a comment): nothing runs.
    cfg["comment"] = json!("edited");
    assert!(dag
        .run(&cfg, &cache, &NoData, &opts(&[]))
        .unwrap()
        .ran()
        .is_empty());

    // A plot colour: only the plot re-runs.
    cfg["colour"] = json!("blue");
    let r = dag.run(&cfg, &cache, &NoData, &opts(&[])).unwrap();
    assert_eq!(r.ran(), vec!["plot"]);

    // b's parameter changes its output: b and its dependent d re-run, a and c do not.
    cfg["b"] = json!(3.0);
    let r = dag.run(&cfg, &cache, &NoData, &opts(&[])).unwrap();
    assert_eq!(sorted(r.ran()), vec!["b", "d"]);

    // Early cutoff: b re-runs but yields identical bytes, so d stays cached.
    cfg["b"] = json!(3.5);
    let r = dag.run(&cfg, &cache, &NoData, &opts(&[])).unwrap();
    assert_eq!(r.ran(), vec!["b"]);
    assert_eq!(r.outcome("d"), Some(&Outcome::Cached));

    // Changing the root re-runs everything downstream of it.
    cfg["a"] = json!(7);
    let r = dag.run(&cfg, &cache, &NoData, &opts(&[])).unwrap();
    assert_eq!(sorted(r.ran()), vec!["a", "b", "c", "d", "plot"]);

    // Going back to an earlier configuration is a cache hit (content-addressed, not "last run").
    cfg["a"] = json!(1);
    cfg["b"] = json!(3.0);
    cfg["colour"] = json!("blue");
    assert!(dag
        .run(&cfg, &cache, &NoData, &opts(&[]))
        .unwrap()
        .ran()
        .is_empty());
}

#[test]
fn one_stage_runs_with_what_it_needs_and_force_reruns_it() {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::open(dir.path()).unwrap();
    let dag = dag(Arc::new(AtomicUsize::new(0)));
    let cfg = json!({"a": 1, "b": 2.0, "colour": "red"});
    let r = dag.run(&cfg, &cache, &NoData, &opts(&["b"])).unwrap();
    assert_eq!(sorted(r.ran()), vec!["a", "b"]);
    let mut o = opts(&["b"]);
    o.force = true;
    let r = dag.run(&cfg, &cache, &NoData, &o).unwrap();
    assert_eq!(r.ran(), vec!["b"]);
    assert_eq!(r.cached(), vec!["a"]);
}

#[test]
fn explain_names_the_parameter_that_changed() {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::open(dir.path()).unwrap();
    let dag = dag(Arc::new(AtomicUsize::new(0)));
    let mut cfg = json!({"a": 1, "b": 2.0, "colour": "red"});
    let e = dag
        .explain(&cfg, &cache, &NoData, "test", &["d".into()])
        .unwrap();
    assert!(matches!(&e[0].1, Freshness::Stale(r) if r[0].contains("never run")));
    dag.run(&cfg, &cache, &NoData, &opts(&[])).unwrap();
    cfg["b"] = json!(5.0);
    let e = dag
        .explain(&cfg, &cache, &NoData, "test", &["d".into()])
        .unwrap();
    let get = |id: &str| e.iter().find(|(s, _)| s == id).unwrap().1.clone();
    assert!(matches!(get("a"), Freshness::Fresh { .. }));
    assert!(matches!(get("c"), Freshness::Fresh { .. }));
    match get("b") {
        Freshness::Stale(r) => assert!(r.iter().any(|x| x.contains("2.0 → 5.0")), "{r:?}"),
        f => panic!("b should be stale: {f:?}"),
    }
    match get("d") {
        Freshness::Stale(r) => assert!(r[0].contains("upstream `b` will re-run"), "{r:?}"),
        f => panic!("d should be stale: {f:?}"),
    }
}

#[test]
fn unknown_stage_lists_valid_ones() {
    let dag = dag(Arc::new(AtomicUsize::new(0)));
    let err = dag.closure(&["nope".into()]).unwrap_err().to_string();
    assert!(
        err.contains("unknown stage `nope`") && err.contains("a, b, c, d, plot"),
        "{err}"
    );
}

#[test]
fn a_failed_stage_skips_its_dependents_only() {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::open(dir.path()).unwrap();
    let dag = dag(Arc::new(AtomicUsize::new(0)));
    // b's params are not a number: its run fails (unwrap on None panics → reported as failure).
    let cfg = json!({"a": 1, "b": "oops", "colour": "red"});
    let r = dag.run(&cfg, &cache, &NoData, &opts(&[])).unwrap();
    assert!(matches!(r.outcome("b"), Some(Outcome::Failed(_))));
    assert!(matches!(r.outcome("d"), Some(Outcome::Skipped(_))));
    assert_eq!(r.outcome("c"), Some(&Outcome::Ran { rebuilt: None }));
    assert_eq!(r.outcome("plot"), Some(&Outcome::Ran { rebuilt: None }));
}

#[test]
fn corrupt_entry_is_reported_and_rebuilt() {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::open(dir.path()).unwrap();
    let dag = dag(Arc::new(AtomicUsize::new(0)));
    let cfg = json!({"a": 1, "b": 2.0, "colour": "red"});
    dag.run(&cfg, &cache, &NoData, &opts(&["a"])).unwrap();
    // Flip the bytes of every object (only a's output exists).
    for f in walk(&dir.path().join("objects")) {
        std::fs::write(&f, b"garbage").unwrap();
    }
    let r = dag.run(&cfg, &cache, &NoData, &opts(&["a"])).unwrap();
    assert!(
        matches!(r.outcome("a"), Some(Outcome::Ran { rebuilt: Some(_) })),
        "{:?}",
        r.events
    );
    let r = dag.run(&cfg, &cache, &NoData, &opts(&["a"])).unwrap();
    assert_eq!(r.cached(), vec!["a"]);
}

fn walk(dir: &std::path::Path) -> Vec<PathBuf> {
    let mut v = vec![];
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            v.extend(walk(&p));
        } else {
            v.push(p);
        }
    }
    v
}

#[test]
fn output_folder_holds_exactly_the_current_files() {
    // The file name follows the config, like a figure renamed in a new stage version.
    let dag = Dag::new(vec![Stage::new(
        "fig",
        1,
        "named output",
        |cfg: &Value| cfg["name"].clone(),
        |i| {
            let name = i.params.as_str().unwrap().to_string();
            Ok(Outputs::from([(name, b"x".to_vec())]))
        },
    )])
    .unwrap();
    let cache_dir = tempfile::tempdir().unwrap();
    let out = tempfile::tempdir().unwrap();
    let cache = Cache::open(cache_dir.path()).unwrap();
    let mut o = opts(&["fig"]);
    o.out_dir = Some(out.path());
    let files = || {
        let mut v: Vec<String> = std::fs::read_dir(out.path().join("fig"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    dag.run(&json!({"name": "old.png"}), &cache, &NoData, &o)
        .unwrap();
    assert_eq!(files(), ["old.png"]);
    dag.run(&json!({"name": "new.png"}), &cache, &NoData, &o)
        .unwrap();
    assert_eq!(files(), ["new.png"], "a stale output survived");
    // A cached entry is materialised the same way.
    dag.run(&json!({"name": "old.png"}), &cache, &NoData, &o)
        .unwrap();
    assert_eq!(files(), ["old.png"]);
    // Another run's temporary file in flight (its `write_atomic` before the rename) survives the
    // sweep: two runs into one output folder must not delete each other's writes.
    let in_flight = out.path().join("fig/.values.json.tmp-4242-17-3");
    std::fs::write(&in_flight, b"half").unwrap();
    dag.run(&json!({"name": "new.png"}), &cache, &NoData, &o)
        .unwrap();
    assert_eq!(files(), [".values.json.tmp-4242-17-3", "new.png"]);
}

/// A stage that fails after leaving a checkpoint in its scratch folder finds it on the next run
/// (same key), its recorded time includes the earlier run's, and the folder is gone once the
/// entry is stored; a run with another key never sees it.
#[test]
fn a_stage_resumes_from_its_scratch_folder_which_is_removed_once_stored() {
    let attempts = Arc::new(AtomicUsize::new(0));
    let a2 = attempts.clone();
    let dag = Dag::new(vec![Stage::new(
        "long",
        1,
        "fails once, leaving a checkpoint",
        |cfg: &Value| cfg["n"].clone(),
        move |i| {
            a2.fetch_add(1, Ordering::SeqCst);
            let cp = i.scratch.join("cp.txt");
            match std::fs::read_to_string(&cp) {
                Ok(s) => {
                    i.progress.add_prior_wall_s(1000.0);
                    Ok(Outputs::from([("out.txt".to_string(), s.into_bytes())]))
                }
                Err(_) => {
                    std::fs::create_dir_all(i.scratch)?;
                    std::fs::write(&cp, format!("resumed {}", i.params))?;
                    anyhow::bail!("interrupted")
                }
            }
        },
    )])
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::open(dir.path()).unwrap();
    let cfg = json!({"n": 1});
    let r1 = dag.run(&cfg, &cache, &NoData, &opts(&[])).unwrap();
    assert_eq!(r1.failed(), vec!["long"]);
    let partial = dir.path().join("partial").join("long");
    assert_eq!(std::fs::read_dir(&partial).unwrap().count(), 1);
    let r2 = dag.run(&cfg, &cache, &NoData, &opts(&[])).unwrap();
    assert_eq!(r2.ran(), vec!["long"]);
    let ev = r2.events.iter().find(|e| e.stage == "long").unwrap();
    assert!(
        ev.elapsed_s >= 1000.0,
        "prior wall time counted: {}",
        ev.elapsed_s
    );
    assert!(
        !partial.exists(),
        "scratch folder removed once the entry is stored"
    );
    assert_eq!(attempts.load(Ordering::SeqCst), 2);
    // Another key: its own (empty) scratch folder, so it starts over (fails once again).
    let r3 = dag
        .run(&json!({"n": 2}), &cache, &NoData, &opts(&[]))
        .unwrap();
    assert_eq!(r3.failed(), vec!["long"]);
}

/// Two stages running at once each compute on a rayon pool of their own, of the requested size.
/// `busy` keeps its pool's workers stealing its parallel passes until `waiter` has run on a
/// worker: in one pool shared by both, `waiter` could wait in the queue for as long as `busy`
/// ran (a paper-profile pull waited 32 minutes behind a settle that way).
#[test]
fn each_running_stage_has_a_rayon_pool_of_its_own() {
    use rayon::prelude::*;
    use std::sync::atomic::AtomicBool;
    let waiter_ran = Arc::new(AtomicBool::new(false));
    let (w1, w2) = (waiter_ran.clone(), waiter_ran.clone());
    let on_worker = || {
        json!({
            "threads": rayon::current_num_threads(),
            "on_worker": rayon::current_thread_index().is_some(),
        })
    };
    let out =
        |v: Value| Outputs::from([("pool.json".to_string(), serde_json::to_vec(&v).unwrap())]);
    let dag = Dag::new(vec![
        Stage::new(
            "busy",
            1,
            "parallel passes until `waiter` ran",
            |c: &Value| c.clone(),
            move |_| {
                on_pool_worker(|| {
                    let t0 = std::time::Instant::now();
                    while !w1.load(Ordering::SeqCst) {
                        let s: f64 = (0..4096u32).into_par_iter().map(f64::from).sum();
                        assert_eq!(s, 4095.0 * 4096.0 / 2.0);
                        anyhow::ensure!(t0.elapsed().as_secs() < 60, "`waiter` never ran");
                    }
                    Ok(out(on_worker()))
                })
            },
        ),
        Stage::new(
            "waiter",
            1,
            "runs on a worker",
            |c: &Value| c.clone(),
            move |_| {
                on_pool_worker(|| {
                    w2.store(true, Ordering::SeqCst);
                    Ok(out(on_worker()))
                })
            },
        ),
    ])
    .unwrap();
    for threads in [1, 3] {
        waiter_ran.store(false, Ordering::SeqCst);
        let (dir, out_dir) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let cache = Cache::open(dir.path()).unwrap();
        let mut o = opts(&[]);
        o.threads_per_stage = threads;
        o.out_dir = Some(out_dir.path());
        let r = dag.run(&json!(threads), &cache, &NoData, &o).unwrap();
        assert_eq!(sorted(r.ran()), ["busy", "waiter"], "{:?}", r.events);
        for stage in ["busy", "waiter"] {
            let bytes = std::fs::read(out_dir.path().join(stage).join("pool.json")).unwrap();
            let v: Value = serde_json::from_slice(&bytes).unwrap();
            assert_eq!(v, json!({"threads": threads, "on_worker": true}), "{stage}");
        }
    }
}

/// An object deleted while the run goes on (here by stage `x`, between `a` being stored and `b`
/// reading it) fails the stage that needed it, naming that stage, the upstream and the object;
/// the independent stage still runs, the run does not abort, and the next run rebuilds `a`.
#[test]
fn an_object_deleted_mid_run_fails_only_the_stage_that_needs_it() {
    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::open(dir.path()).unwrap();
    let root = dir.path().to_path_buf();
    let out = |name: &str, v: Value| -> Outputs {
        Outputs::from([(name.to_string(), serde_json::to_vec(&v).unwrap())])
    };
    let dag = Dag::new(vec![
        Stage::new(
            "a",
            1,
            "source",
            |_: &Value| json!(1),
            move |_| Ok(out("a.json", json!(1))),
        ),
        Stage::new(
            "x",
            1,
            "deletes a's object",
            |_: &Value| json!(null),
            move |i| {
                let hash = rubble_dag::cache::sha256_hex(i.upstream_file("a", "a.json")?);
                std::fs::remove_file(root.join("objects").join(&hash[..2]).join(&hash[2..]))?;
                Ok(out("x.json", json!(0)))
            },
        )
        .deps(&["a"]),
        Stage::new(
            "b",
            1,
            "reads a",
            |_: &Value| json!(null),
            move |i| Ok(out("b.json", i.upstream_json::<Value>("a", "a.json")?)),
        )
        .deps(&["a", "x"]),
        Stage::new(
            "d",
            1,
            "independent",
            |_: &Value| json!(2),
            move |_| Ok(out("d.json", json!(2))),
        ),
    ])
    .unwrap();
    let mut o = opts(&[]);
    o.jobs = 1;
    let r = dag.run(&json!({}), &cache, &NoData, &o).unwrap();
    match r.outcome("b") {
        Some(Outcome::Failed(msg)) => {
            assert!(
                msg.contains("upstream `a` output `a.json` (object "),
                "{msg}"
            );
            assert!(msg.contains("gone from the cache"), "{msg}");
        }
        other => panic!("b should fail, got {other:?}"),
    }
    assert_eq!(sorted(r.ran()), vec!["a", "d", "x"]);
    let r = dag.run(&json!({}), &cache, &NoData, &o).unwrap();
    assert!(
        matches!(r.outcome("a"), Some(Outcome::Ran { rebuilt: Some(_) })),
        "{:?}",
        r.events
    );
    assert_eq!(r.outcome("b"), Some(&Outcome::Ran { rebuilt: None }));
}

/// A typed stage's key is its params type as JSON (an unset optional key left out), and its run
/// receives that same value back; a change in a field the type holds re-runs it.
#[test]
fn a_typed_stage_is_keyed_by_and_handed_its_params_type() {
    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct P {
        width_m: f64,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        label: Option<String>,
    }
    let seen = Arc::new(std::sync::Mutex::new(vec![]));
    let record = seen.clone();
    let dag = Dag::new(vec![Stage::typed(
        "t",
        1,
        "typed",
        |cfg: &Value| P {
            width_m: cfg["w"].as_f64().unwrap(),
            label: cfg["label"].as_str().map(String::from),
        },
        move |_, p: P| {
            let bytes = serde_json::to_vec(&p).unwrap();
            record.lock().unwrap().push(p);
            Ok(Outputs::from([("p.json".to_string(), bytes)]))
        },
    )])
    .unwrap();
    let stage = &dag.stages()[0];
    assert_eq!((stage.params)(&json!({"w": 2.0})), json!({"width_m": 2.0}));
    assert_eq!(
        (stage.params)(&json!({"w": 2.0, "label": "x"})),
        json!({"width_m": 2.0, "label": "x"})
    );

    let dir = tempfile::tempdir().unwrap();
    let cache = Cache::open(dir.path()).unwrap();
    let r = dag
        .run(&json!({"w": 2.0}), &cache, &NoData, &opts(&[]))
        .unwrap();
    assert_eq!(r.ran(), vec!["t"]);
    let again = dag
        .run(&json!({"w": 2.0, "unread": 1}), &cache, &NoData, &opts(&[]))
        .unwrap();
    assert!(
        again.ran().is_empty(),
        "a key the type does not hold is not in the key"
    );
    let r = dag
        .run(
            &json!({"w": 2.0, "label": "x"}),
            &cache,
            &NoData,
            &opts(&[]),
        )
        .unwrap();
    assert_eq!(r.ran(), vec!["t"]);
    let seen = seen.lock().unwrap();
    let want = [
        P {
            width_m: 2.0,
            label: None,
        },
        P {
            width_m: 2.0,
            label: Some("x".into()),
        },
    ];
    assert_eq!(*seen, want);
}
