//! `rubble_bench::run_bench` from the command line (the `rubble bench` verb does the same).
//! Usage: cargo run --release -p rubble-bench --example bench -- [--steps N] [--gravity-steps N]
//!        [--threads 1,2] [--cases settling,settled,grav-direct,grav-tree,grav-direct-k10]
//!        [--no-lammps] [--shared DIR]

use rubble_bench::{run_bench, BenchCase, BenchOptions, PeerMode};

fn main() {
    let mut o = BenchOptions::default();
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut val = || args.next().unwrap_or_else(|| panic!("{a} needs a value"));
        match a.as_str() {
            "--steps" => o.steps = val().parse().expect("--steps: integer"),
            "--gravity-steps" => o.gravity_steps = val().parse().expect("--gravity-steps: integer"),
            "--threads" => {
                o.threads = val()
                    .split(',')
                    .map(|t| t.parse().expect("--threads: integers"))
                    .collect()
            }
            "--cases" => {
                o.cases = val()
                    .split(',')
                    .map(|c| BenchCase::parse(c).unwrap_or_else(|e| panic!("{e}")))
                    .collect()
            }
            "--no-lammps" => o.lammps = PeerMode::Never,
            "--lammps" => o.lammps = PeerMode::Require,
            "--shared" => o.shared_bench_dir = val().into(),
            _ => panic!("unknown argument {a}"),
        }
    }
    let report = run_bench(&o, &mut |p| {
        eprintln!("[{}/{}] {}", p.done + 1, p.total, p.stage)
    })
    .unwrap_or_else(|e| panic!("bench failed: {e}"));
    println!("{report}");
}
