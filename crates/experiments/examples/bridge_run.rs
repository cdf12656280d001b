//! Settle and pull one bridge system, printing wall times and the summary.
//!
//! `cargo run --release -p rubble-experiments --example bridge_run -- D_MIN D_MAX LAYERS QUICK_N [nocoh] [settle_guard_s] [pull_guard_s]`
//! Environment: HOLD, QUENCH, RELEASE (settle options), REFRESH, THETA (self-gravity mode).
//! QUICK_N = 0 uses the paper count.
use rubble_experiments::bridge::*;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    let d_min: f64 = a.get(1).map(|s| s.parse()).transpose()?.unwrap_or(0.02);
    let d_max: f64 = a.get(2).map(|s| s.parse()).transpose()?.unwrap_or(0.03);
    let layers: u32 = a.get(3).map(|s| s.parse()).transpose()?.unwrap_or(1);
    let quick: usize = a.get(4).map(|s| s.parse()).transpose()?.unwrap_or(300);
    let cohesive = a.get(5).map(|s| s != "nocoh").unwrap_or(true);
    let sg: Option<f64> = a.get(6).map(|s| s.parse()).transpose()?;
    let pg: Option<f64> = a.get(7).map(|s| s.parse()).transpose()?;
    let mut sys = BridgeSystem::paper(layers, d_min, d_max, cohesive, 1)?;
    let (mut so, mut po) = (SettleOptions::paper(), PullProtocol::paper());
    if quick > 0 {
        sys = sys.with_fidelity(Fidelity::Quick {
            grains_per_layer: quick,
        })?;
        so = SettleOptions::quick();
        po = PullProtocol::quick();
    }
    // HOLD=0 lets the boulders move on their axis while settling; QUENCH=1 turns quenching on.
    if let Ok(v) = std::env::var("HOLD") {
        so.hold_boulders_fixed = v != "0";
    }
    if let Ok(v) = std::env::var("QUENCH") {
        so.quench = v == "1";
    }
    if let Ok(v) = std::env::var("RELEASE") {
        so.release_s = v.parse()?;
    }
    // REFRESH=k recomputes self-gravity every k steps; THETA=x switches to Barnes–Hut.
    if let Ok(v) = std::env::var("REFRESH") {
        sys.gravity.refresh_every = v.parse()?;
    }
    if let Ok(v) = std::env::var("THETA") {
        sys.gravity.mode = rubble_dem::GravityMode::Tree {
            theta: v.parse()?,
            leaf_size: 8,
        };
    }
    so.snapshot_times_s.clear();
    if let Some(g) = sg {
        so.max_time_s = g;
    }
    if let Some(g) = pg {
        po.max_time_s = g;
    }
    let p = ContactParams::paper_default();
    println!("N = {}, geometry {:?}", sys.n_grains(), sys.geometry());
    let t0 = Instant::now();
    let mut last = 0.0;
    let st = settle(&sys, &p, &so, &mut |pr: Progress| {
        if pr.time_s - last >= 100.0 {
            last = pr.time_s;
            eprintln!(
                "settle t={:.0} s E_r={:.3e} wall={:.1}s",
                pr.time_s,
                pr.value,
                t0.elapsed().as_secs_f64()
            );
        }
    })?;
    let ts = t0.elapsed().as_secs_f64();
    let r = &st.report;
    println!(
        "settle: {} ({}) t={:.1} s steps={} dt={:.3e} E_r={:.3e} virial={:.3e} wall={ts:.1} s",
        r.settled, r.reason, r.time_s, r.steps, st.dt_s, r.energy_ratio, r.virial_ratio
    );
    println!(
        "settle: grains settled at {:?} s, released={} held={} quench={} C#={:.2} gg={} gb={} top net force={:.3e} N",
        r.grains_settled_time_s,
        r.boulders_released,
        r.boulders_held_fixed,
        so.quench,
        r.coordination,
        r.grain_grain_contacts,
        r.grain_boulder_contacts,
        r.top_boulder_net_force_n
    );
    let t1 = Instant::now();
    let rec = pull(&st, 1.0, &po, &mut |_| {})?;
    let tp = t1.elapsed().as_secs_f64();
    println!(
        "pull: apart={} ({}) t={:.1} s f0={:.3e} wall={tp:.1} s",
        rec.apart, rec.stop_reason, rec.end_time_s, rec.f0_n
    );
    for s in rec.samples.iter().step_by(10) {
        println!(
            "t={:7.1} fp={:.3e} fg={:.3e} df={:.3e} T={:.3e} dx={:.3e} gg t/c={}/{} gb t/c={}/{} C#={:.2} con={}",
            s.t_s, s.f_pull_n, s.f_grav_n, s.delta_f_n, s.bridge_tension_n, s.separation_change_m,
            s.gg_tension, s.gg_compression, s.gb_tension, s.gb_compression, s.coordination, s.connected
        );
    }
    match summarize(&st, &rec, &AnalysisOptions::default()) {
        Ok(s) => println!("{}", serde_json::to_string_pretty(&s)?),
        Err(e) => println!("summary failed: {e}"),
    }
    Ok(())
}
