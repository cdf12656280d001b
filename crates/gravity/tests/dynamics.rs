mod common;

use common::bridge_cloud;
use glam::DVec3;
use rubble_gravity::*;

#[test]
fn circular_two_body_orbit_keeps_kepler_period() {
    // Two 1e6 kg bodies 1 m apart on a circular orbit about their barycentre:
    // T = 2π sqrt(a³ / (G (m1 + m2))) ≈ 544 s. Kick–drift–kick leapfrog with T/2000 steps
    // has a period error O((ω dt)²) ~ 1e-6 (measured 3e-6), so a 1e-4 check tests the force, not
    // the integrator.
    let g = G_SI;
    let mass = [1.0e6, 1.0e6];
    let a = 1.0;
    let mtot = mass[0] + mass[1];
    let period = 2.0 * std::f64::consts::PI * (a * a * a / (g * mtot)).sqrt();
    let v_rel = (g * mtot / a).sqrt();
    let mut pos = [
        DVec3::new(-0.5 * a, 0.0, 0.0),
        DVec3::new(0.5 * a, 0.0, 0.0),
    ];
    let mut vel = [
        DVec3::new(0.0, -0.5 * v_rel, 0.0),
        DVec3::new(0.0, 0.5 * v_rel, 0.0),
    ];
    let dt = period / 2000.0;
    let mut acc = [DVec3::ZERO; 2];
    let accel = |p: &[DVec3; 2], out: &mut [DVec3; 2]| {
        direct_self_accelerations(Sources::new(p, &mass).unwrap(), g, 0.0, out).unwrap()
    };
    accel(&pos, &mut acc);
    let mut crossings = Vec::new();
    let mut prev_y = pos[1].y - pos[0].y; // relative position starts on +x with y = 0
    let mut t = 0.0;
    while crossings.len() < 11 {
        for i in 0..2 {
            vel[i] += 0.5 * dt * acc[i];
            pos[i] += dt * vel[i];
        }
        accel(&pos, &mut acc);
        for i in 0..2 {
            vel[i] += 0.5 * dt * acc[i];
        }
        t += dt;
        let y = pos[1].y - pos[0].y;
        let x = pos[1].x - pos[0].x;
        if prev_y < 0.0 && y >= 0.0 && x > 0.0 {
            // Linear interpolation of the upward zero crossing of y.
            crossings.push(t - dt * y / (y - prev_y));
        }
        prev_y = y;
        assert!(t < 12.0 * period, "orbit did not close");
    }
    let periods: Vec<f64> = crossings.windows(2).map(|w| w[1] - w[0]).collect();
    let mean = (crossings[10] - crossings[0]) / 10.0;
    eprintln!("Kepler period {period:.6} s, measured mean {mean:.6} s over 10 orbits");
    assert!(((mean - period) / period).abs() < 1e-4);
    for p in periods {
        assert!(((p - period) / period).abs() < 1e-4, "{p} vs {period}");
    }
}

#[test]
fn solver_reuses_accelerations_between_refreshes() {
    let (pos, mass) = bridge_cloud(300, 4);
    let mut moved = pos.clone();
    for p in &mut moved {
        p.x += 0.1;
        p.y *= 1.3;
    }
    let cfg = GravityConfig {
        refresh_every: 3,
        ..Default::default()
    };
    let mut solver = GravitySolver::new(cfg).unwrap();
    let exact = |p: &[DVec3]| {
        let s = Sources::new(p, &mass).unwrap();
        let mut a = vec![DVec3::ZERO; p.len()];
        direct_accelerations(s.as_targets(), s, G_SI, 0.0, &mut a).unwrap();
        a
    };
    let (a0, a1) = (exact(&pos), exact(&moved));
    let close = |x: &[DVec3], y: &[DVec3]| {
        x.iter()
            .zip(y)
            .all(|(u, v)| (*u - *v).length() <= 1e-12 * v.length())
    };
    let mut out = vec![DVec3::ZERO; pos.len()];
    // Step 1 computes; steps 2, 3 reuse (even though the bodies moved); step 4 recomputes.
    let expected_refresh = [true, false, false, true, false, false, true];
    for (step, &refresh) in expected_refresh.iter().enumerate() {
        let p = if step == 0 { &pos } else { &moved };
        let s = Sources::new(p, &mass).unwrap();
        let did = solver.accelerations(s.as_targets(), s, &mut out).unwrap();
        assert_eq!(did, refresh, "step {step}");
        assert!(close(&out, if step < 3 { &a0 } else { &a1 }), "step {step}");
    }
    solver.invalidate();
    let s = Sources::new(&moved, &mass).unwrap();
    assert!(solver.accelerations(s.as_targets(), s, &mut out).unwrap());
}

#[test]
fn tree_mode_solver_and_external_targets() {
    // Boulders (sources) pulling on grains (targets) that are not themselves sources.
    let (pos, mass) = bridge_cloud(2000, 8);
    let (grains, _) = bridge_cloud(500, 9);
    let s = Sources::new(&pos, &mass).unwrap();
    let t = Targets::new(&grains).unwrap();
    let mut exact = vec![DVec3::ZERO; grains.len()];
    direct_accelerations(t, s, G_SI, 0.0, &mut exact).unwrap();
    let mode = GravityMode::Tree {
        theta: 0.4,
        leaf_size: 8,
    };
    let mut a = vec![DVec3::ZERO; grains.len()];
    compute_accelerations(mode, t, s, G_SI, 0.0, &mut a).unwrap();
    let rms = (a
        .iter()
        .zip(&exact)
        .map(|(x, e)| ((*x - *e).length() / e.length()).powi(2))
        .sum::<f64>()
        / a.len() as f64)
        .sqrt();
    eprintln!("external targets, theta 0.4: rms relative error {rms:.2e}");
    assert!(rms < 1e-3);
}

#[test]
fn tree_handles_degenerate_inputs() {
    // Empty, single body, and many coincident bodies (subdivision stops at the depth cap).
    let none = Sources::new(&[], &[]).unwrap();
    let tree = BarnesHut::build(none, 8).unwrap();
    let t = [DVec3::ONE];
    let mut a = [DVec3::X];
    tree.accelerations(Targets::new(&t).unwrap(), 0.5, G_SI, 0.0, &mut a)
        .unwrap();
    assert_eq!(a[0], DVec3::ZERO);
    let pos = vec![DVec3::new(1.0, 2.0, 3.0); 50];
    let mass = vec![2.0; 50];
    let s = Sources::new(&pos, &mass).unwrap();
    let tree = BarnesHut::build(s, 4).unwrap();
    let far = [DVec3::new(11.0, 2.0, 3.0)];
    tree.accelerations(Targets::new(&far).unwrap(), 0.5, 1.0, 0.0, &mut a)
        .unwrap();
    assert!(((a[0].x + 100.0 / 100.0) / 1.0).abs() < 1e-12, "{}", a[0]);
    let mut own = vec![DVec3::X; 50];
    tree.accelerations(s.as_targets(), 0.5, 1.0, 0.0, &mut own)
        .unwrap();
    assert!(own.iter().all(|a| *a == DVec3::ZERO));
}
