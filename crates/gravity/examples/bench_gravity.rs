//! Gravity kernel benchmark: exact N² at N = 5000 on 1 and 2 rayon threads, and Barnes–Hut
//! at θ = 0.5, 0.7 for N = 5000 and 50000.
//!
//! A "pair interaction" is one unordered pair per step, N(N−1)/2 (the LAMMPS convention),
//! whatever the kernel actually evaluates. Each timing is the median of several repeats;
//! the machine is shared, so expect noise.

use glam::DVec3;
use rubble_gravity::*;
use std::time::Instant;

fn cloud(n: usize, seed: u64) -> (Vec<DVec3>, Vec<f64>) {
    let mut s = seed;
    let mut u = move || {
        s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut pos = Vec::with_capacity(n);
    while pos.len() < n {
        let p = DVec3::new(2.0 * u() - 1.0, 2.0 * u() - 1.0, 2.0 * u() - 1.0);
        if p.length_squared() <= 1.0 {
            pos.push(p * 0.5);
        }
    }
    let mass = (0..n).map(|_| 1e-3 * (1.0 + u())).collect();
    (pos, mass)
}

thread_local! {
    /// Fastest repeat of the last `median_secs` call (least disturbed by other load).
    static MIN: std::cell::Cell<f64> = const { std::cell::Cell::new(0.0) };
}

fn last_min() -> f64 {
    MIN.with(|m| m.get())
}

fn median_secs(reps: usize, mut f: impl FnMut()) -> f64 {
    f(); // warm-up
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let t0 = Instant::now();
            f();
            t0.elapsed().as_secs_f64()
        })
        .collect();
    t.sort_by(f64::total_cmp);
    MIN.with(|m| m.set(t[0]));
    t[reps / 2]
}

fn main() {
    let reps: usize = std::env::var("BENCH_REPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(7);
    println!(
        "kernel path: {}   repeats per timing: {reps} (median reported)",
        kernel_name()
    );
    let n = 5000;
    let (pos, mass) = cloud(n, 1);
    let s = Sources::new(&pos, &mass).unwrap();
    let pairs = (n * (n - 1) / 2) as f64;
    let mut out = vec![DVec3::ZERO; n];
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            let t = median_secs(reps, || {
                direct_self_accelerations(s, G_SI, 0.0, &mut out).unwrap();
            });
            println!(
                "direct self (symmetric)  N={n} threads={threads}: median {:8.3} ms/step = {:.3e} pair interactions/s  (best {:.3e})",
                t * 1e3,
                pairs / t,
                pairs / last_min()
            );
            let t = median_secs(reps, || {
                direct_accelerations(s.as_targets(), s, G_SI, 0.0, &mut out).unwrap();
            });
            println!(
                "direct full N^2          N={n} threads={threads}: median {:8.3} ms/step = {:.3e} pair interactions/s  (best {:.3e}; {:.3e} pair evaluations/s)",
                t * 1e3,
                pairs / t,
                pairs / last_min(),
                2.0 * pairs / t
            );
        });
    }
    for n in [5000usize, 50000] {
        let (pos, mass) = cloud(n, 2);
        let s = Sources::new(&pos, &mass).unwrap();
        let mut out = vec![DVec3::ZERO; n];
        let mut exact = vec![DVec3::ZERO; n];
        direct_self_accelerations(s, G_SI, 0.0, &mut exact).unwrap();
        let pairs = (n * (n - 1) / 2) as f64;
        for theta in [0.5, 0.7] {
            let mut tree = None;
            let tb = median_secs(reps, || tree = Some(BarnesHut::build(s, 8).unwrap()));
            let tree = tree.unwrap();
            let tw = median_secs(reps, || {
                tree.accelerations(s.as_targets(), theta, G_SI, 0.0, &mut out)
                    .unwrap();
            });
            let rms = (out
                .iter()
                .zip(&exact)
                .map(|(a, e)| ((*a - *e).length() / e.length()).powi(2))
                .sum::<f64>()
                / n as f64)
                .sqrt();
            println!(
                "barnes-hut N={n:6} theta={theta}: build {:7.3} ms + walk {:8.3} ms  = {:.3e} equivalent pair interactions/s  (rms rel err {rms:.2e})",
                tb * 1e3,
                tw * 1e3,
                pairs / (tb + tw)
            );
        }
    }
}
