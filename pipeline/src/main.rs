//! `rubble`: replicate Sánchez & Scheeres (2014) from first principles.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use rubble_pipeline::cache::Cache;
use rubble_pipeline::config::Config;
use rubble_pipeline::dag::{Freshness, Outcome, RunOptions};
use rubble_pipeline::stages::{self, ManifestResolver};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "rubble",
    version,
    about = "Replicate Sánchez & Scheeres (2014), The Strength of Regolith and Rubble Pile Asteroids",
    long_about = "Runs the paper's analyses as a DAG of cached stages. Every stage's outputs are \
                  stored by content hash in the cache folder and copied to the output folder \
                  (<out>/<profile>/<stage>/). A stage re-runs only when a parameter it reads, an \
                  upstream output or a data file changes; `rubble explain STAGE` says which."
)]
struct Cli {
    /// Repository root (holds configs/); default: the nearest ancestor of the current directory
    /// that has configs/rubble.toml.
    #[arg(long, global = true)]
    root: Option<PathBuf>,
    /// Cache folder (default <root>/.rubble-cache).
    #[arg(long, global = true, env = "RUBBLE_CACHE")]
    cache_dir: Option<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run stages (all by default) and what they depend on; cached stages are reused.
    Run {
        /// Stages to run (see `rubble list`); default: all.
        stages: Vec<String>,
        /// Re-run the named stages (or all) even if cached.
        #[arg(long)]
        force: bool,
        /// Fidelity profile: a file configs/profiles/<PROFILE>.toml (paper, quick).
        #[arg(long, default_value = "paper", env = "PROFILE")]
        profile: String,
        /// Stages run at the same time (independent ones only).
        #[arg(long, short, default_value_t = default_jobs())]
        jobs: usize,
        /// Output folder root; outputs go to <OUT>/<profile>/<stage>/.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// List stages with their dependencies and whether they are fresh or stale.
    List {
        #[arg(long, default_value = "paper", env = "PROFILE")]
        profile: String,
    },
    /// Say why a stage (and what it needs) would re-run: which input, parameter or upstream changed.
    Explain {
        stage: String,
        #[arg(long, default_value = "paper", env = "PROFILE")]
        profile: String,
    },
    /// Delete the cache (and with --outputs the output folder).
    Clean {
        #[arg(long)]
        outputs: bool,
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
}

fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

fn find_root(explicit: Option<PathBuf>) -> Result<PathBuf> {
    if let Some(r) = explicit {
        return Ok(r);
    }
    let cwd = std::env::current_dir()?;
    cwd.ancestors()
        .find(|d| d.join("configs/rubble.toml").is_file())
        .map(Path::to_path_buf)
        .with_context(|| {
            format!(
                "no configs/rubble.toml in {} or any parent; run rubble inside the repository or pass --root",
                cwd.display()
            )
        })
}

fn main() -> ExitCode {
    match real_main() {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn real_main() -> Result<ExitCode> {
    let cli = Cli::parse();
    let root = find_root(cli.root)?;
    let cache_dir = cli.cache_dir.unwrap_or_else(|| root.join(".rubble-cache"));
    match cli.command {
        Command::Run {
            stages: targets,
            force,
            profile,
            jobs,
            out,
        } => {
            let t0 = Instant::now();
            // Everything that can be wrong with the input is checked before the cache is touched.
            let config = Config::load(&root, &profile)?;
            let dag = stages::paper_dag()?;
            dag.closure(&targets)?;
            let resolver = ManifestResolver::new(&config)?;
            let cache = Cache::open(&cache_dir)?;
            let _lock = cache.lock(|| {
                eprintln!(
                    "waiting for another rubble run to release {}",
                    cache_dir.display()
                )
            })?;
            let out_dir = root.join(&out).join(&profile);
            let report = dag.run(
                &config,
                &cache,
                &resolver,
                &RunOptions {
                    profile: &profile,
                    targets,
                    force,
                    jobs,
                    out_dir: Some(&out_dir),
                    interactive: true,
                },
            )?;
            let n = report.events.len();
            let (ran, cached, failed) = (
                report.ran().len(),
                report.cached().len(),
                report.failed().len(),
            );
            let secs = t0.elapsed().as_secs_f64();
            if ran == 0 && failed == 0 {
                eprintln!(
                    "nothing to do: all {n} stages fresh ({secs:.2} s); outputs in {}",
                    out_dir.display()
                );
            } else {
                eprintln!(
                    "{ran} ran, {cached} cached, {failed} failed or skipped in {secs:.2} s; outputs in {}",
                    out_dir.display()
                );
            }
            for e in &report.events {
                if let Outcome::Failed(msg) = &e.outcome {
                    eprintln!(
                        "\nstage `{}` failed:\n  {}",
                        e.stage,
                        msg.replace('\n', "\n  ")
                    );
                }
            }
            Ok(if failed == 0 {
                ExitCode::SUCCESS
            } else {
                ExitCode::from(1)
            })
        }
        Command::List { profile } => {
            let config = Config::load(&root, &profile)?;
            let dag = stages::paper_dag()?;
            let resolver = ManifestResolver::new(&config)?;
            let cache = Cache::open(&cache_dir)?;
            let status = dag.explain(&config, &cache, &resolver, &profile, &[])?;
            println!("{:<22} {:<7} {:<40} about", "stage", "status", "depends on");
            for (id, fresh) in status {
                let s = dag.stage(&id)?;
                let mut deps: Vec<String> = s.deps.iter().map(|d| d.to_string()).collect();
                deps.extend(s.optional_deps.iter().map(|d| format!("{d}?")));
                deps.extend(s.data.iter().map(|d| format!("data:{d}")));
                let st = if fresh == Freshness::Fresh {
                    "fresh"
                } else {
                    "stale"
                };
                println!("{:<22} {:<7} {:<40} {}", id, st, deps.join(", "), s.about);
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Explain { stage, profile } => {
            let config = Config::load(&root, &profile)?;
            let dag = stages::paper_dag()?;
            dag.stage(&stage)?;
            let resolver = ManifestResolver::new(&config)?;
            let cache = Cache::open(&cache_dir)?;
            for (id, fresh) in dag.explain(&config, &cache, &resolver, &profile, &[stage])? {
                match fresh {
                    Freshness::Fresh => println!("{id}: fresh (cached outputs match every input)"),
                    Freshness::Stale(reasons) => {
                        println!("{id}: would re-run because");
                        for r in reasons {
                            println!("  - {r}");
                        }
                    }
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Command::Clean { outputs, out } => {
            if cache_dir.exists() {
                std::fs::remove_dir_all(&cache_dir)
                    .with_context(|| format!("removing {}", cache_dir.display()))?;
                eprintln!("removed {}", cache_dir.display());
            }
            if outputs {
                let o = root.join(out);
                if o.exists() {
                    std::fs::remove_dir_all(&o)
                        .with_context(|| format!("removing {}", o.display()))?;
                    eprintln!("removed {}", o.display());
                }
            }
            Ok(ExitCode::SUCCESS)
        }
    }
}
