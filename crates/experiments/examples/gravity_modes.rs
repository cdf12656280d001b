//! What a gravity mode costs: settle one paper-fidelity bridge system for the same simulated
//! time with several gravity settings, alternating them in one process so a shared machine's
//! load hits all alike, and print each one's wall time relative to the first.
//!
//! `cargo run --release -p rubble-experiments --example gravity_modes -- D_MIN D_MAX LAYERS SIM_S ROUNDS [direct|tree]`
//! The settings compared: direct/20 (all pairs refreshed every 20 steps), direct/200 with the
//! boulders' interactions every step, and the same two with a Barnes–Hut tree (θ = 0.5).
use rubble_dem::GravityMode;
use rubble_experiments::bridge::*;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    let arg = |i: usize, d: f64| -> f64 { a.get(i).and_then(|s| s.parse().ok()).unwrap_or(d) };
    let (d_min, d_max) = (arg(1, 0.02), arg(2, 0.03));
    let layers = arg(3, 1.0) as u32;
    let sim_s = arg(4, 20.0);
    let rounds = arg(5, 2.0) as usize;
    let tree = GravityMode::Tree {
        theta: 0.5,
        leaf_size: 8,
    };
    let only = a.get(6).cloned().unwrap_or_default();
    let settings: Vec<_> = [
        ("direct/20", GravityMode::Direct, 20, false),
        (
            "direct/200 + boulders every step",
            GravityMode::Direct,
            200,
            true,
        ),
        ("tree/20", tree, 20, false),
        ("tree/200 + boulders every step", tree, 200, true),
    ]
    .into_iter()
    .filter(|s| s.0.starts_with(only.as_str()))
    .collect();
    let mut so = SettleOptions::paper();
    so.max_time_s = sim_s;
    so.snapshot_times_s.clear();
    let p = ContactParams::paper_default();
    let mut wall = vec![0.0; settings.len()];
    for _ in 0..rounds {
        for (k, &(_, mode, refresh_every, boulders_every_step)) in settings.iter().enumerate() {
            let mut sys = BridgeSystem::paper(layers, d_min, d_max, true, 1)?;
            sys.gravity = GravitySettings {
                mode,
                refresh_every,
                boulders_every_step,
                no_grain_grain: false,
            };
            let t0 = Instant::now();
            let st = settle(&sys, &p, &so, &mut |_| {})?;
            wall[k] += t0.elapsed().as_secs_f64();
            eprintln!(
                "{:>34}: {} steps, E_r {:.3e}",
                settings[k].0, st.report.steps, st.report.energy_ratio
            );
        }
    }
    let n = BridgeSystem::paper(layers, d_min, d_max, true, 1)?.n_grains();
    println!(
        "{n} grains, {sim_s} s simulated, {rounds} rounds; wall time relative to {}:",
        settings[0].0
    );
    for (k, s) in settings.iter().enumerate() {
        println!(
            "{:>34}: {:.3}  ({:.1} simulated s per wall s)",
            s.0,
            wall[k] / wall[0],
            sim_s * rounds as f64 / wall[k]
        );
    }
    Ok(())
}
