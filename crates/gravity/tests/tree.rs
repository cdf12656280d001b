mod common;

use common::{bridge_cloud, uniform_ball, Rng};
use glam::DVec3;
use rubble_gravity::*;

const G: f64 = G_SI;

#[test]
fn quadrupole_error_falls_as_inverse_cube_of_distance() {
    // A lopsided cluster seen from afar as one accepted cell: with monopole + quadrupole the
    // leading neglected term is the octupole, so the relative error falls as (s/d)^3
    // (monopole-only would be (s/d)^2). Doubling d must cut the error by ~8.
    let mut rng = Rng(3);
    let pos: Vec<DVec3> = (0..40)
        .map(|_| DVec3::new(rng.uniform(), 0.5 * rng.uniform(), 0.2 * rng.uniform()))
        .collect();
    let mass: Vec<f64> = (0..40).map(|_| 1.0 + rng.uniform()).collect();
    let s = Sources::new(&pos, &mass).unwrap();
    let tree = BarnesHut::build(s, 1).unwrap();
    let dir = DVec3::new(0.6, -0.3, 0.74).normalize();
    let err = |d: f64| {
        let t = [DVec3::splat(0.5) + d * dir];
        let tt = Targets::new(&t).unwrap();
        let mut a = [DVec3::ZERO];
        let mut e = [DVec3::ZERO];
        tree.accelerations(tt, 1.5, 1.0, 0.0, &mut a).unwrap();
        direct_accelerations(tt, s, 1.0, 0.0, &mut e).unwrap();
        (a[0] - e[0]).length() / e[0].length()
    };
    let (e1, e2, e3) = (err(8.0), err(16.0), err(32.0));
    eprintln!("relative errors at d = 8, 16, 32: {e1:e} {e2:e} {e3:e}");
    assert!(e1 < 1e-3);
    for ratio in [e1 / e2, e2 / e3] {
        assert!(
            (6.0..11.0).contains(&ratio),
            "error ratio {ratio}, expected ~8"
        );
    }
}

/// (RMS of per-body relative errors, sqrt(Σ|Δa|² / Σ|a|²), max relative error)
fn error_metrics(a: &[DVec3], exact: &[DVec3]) -> (f64, f64, f64) {
    let n = a.len() as f64;
    let rel: Vec<f64> = a
        .iter()
        .zip(exact)
        .map(|(a, e)| (*a - *e).length() / e.length())
        .collect();
    let rms = (rel.iter().map(|r| r * r).sum::<f64>() / n).sqrt();
    let num: f64 = a
        .iter()
        .zip(exact)
        .map(|(a, e)| (*a - *e).length_squared())
        .sum();
    let den: f64 = exact.iter().map(|e| e.length_squared()).sum();
    (
        rms,
        (num / den).sqrt(),
        rel.iter().cloned().fold(0.0, f64::max),
    )
}

#[test]
fn barnes_hut_matches_direct_on_5000_bodies() {
    for (name, (pos, mass)) in [
        ("bridge-like cloud", bridge_cloud(5000, 1)),
        ("uniform ball", uniform_ball(5000, 1.0, 1.0, 2)),
    ] {
        let s = Sources::new(&pos, &mass).unwrap();
        let mut exact = vec![DVec3::ZERO; pos.len()];
        direct_accelerations(s.as_targets(), s, G, 0.0, &mut exact).unwrap();
        let tree = BarnesHut::build(s, 8).unwrap();
        let mut a = vec![DVec3::ZERO; pos.len()];
        let mut last = 0.0;
        for theta in [0.3, 0.5, 0.7] {
            tree.accelerations(s.as_targets(), theta, G, 0.0, &mut a)
                .unwrap();
            let (rms, norm, max) = error_metrics(&a, &exact);
            eprintln!("{name}: theta = {theta}: rms relative error {rms:.3e}, sqrt(sum|da|^2/sum|a|^2) {norm:.3e}, max {max:.3e}");
            assert!(rms > last, "error must grow with theta");
            last = rms;
            if theta == 0.5 {
                assert!(
                    rms < 1e-3,
                    "{name}: rms relative error {rms} at theta = 0.5"
                );
            }
        }
    }
}
