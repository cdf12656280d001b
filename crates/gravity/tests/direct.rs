mod common;

use common::{bridge_cloud, uniform_ball, Rng};
use glam::DVec3;
use rubble_gravity::*;

const G: f64 = G_SI;

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

#[test]
fn two_body_force_matches_newton() {
    let pos = [DVec3::new(0.3, -1.2, 2.0), DVec3::new(1.7, 0.4, -0.5)];
    let mass = [2.5e3, 7.0e2];
    let s = Sources::new(&pos, &mass).unwrap();
    let mut a = [DVec3::ZERO; 2];
    direct_self_accelerations(s, G, 0.0, &mut a).unwrap();
    let d = pos[1] - pos[0];
    let r = d.length();
    // |F| = G m1 m2 / r^2 on each body, along the line of centres.
    let f_expected = G * mass[0] * mass[1] / (r * r);
    let f0 = a[0] * mass[0];
    let f1 = a[1] * mass[1];
    assert!(
        rel(f0.length(), f_expected) < 1e-12,
        "{}",
        rel(f0.length(), f_expected)
    );
    assert!(rel(f1.length(), f_expected) < 1e-12);
    assert!((f0.normalize() - d / r).length() < 1e-12);
    assert!((f1.normalize() + d / r).length() < 1e-12);
}

#[test]
fn softened_two_body_matches_plummer() {
    let pos = [DVec3::ZERO, DVec3::new(0.01, 0.0, 0.0)];
    let mass = [1.0, 3.0];
    let eps = 0.02;
    let s = Sources::new(&pos, &mass).unwrap();
    let mut a = [DVec3::ZERO; 2];
    direct_self_accelerations(s, G, eps, &mut a).unwrap();
    let r: f64 = 0.01;
    let expected = G * 3.0 * r / (r * r + eps * eps).powf(1.5);
    assert!(rel(a[0].x, expected) < 1e-12);
    // Coincident bodies with softening: finite, zero force.
    let pos = [DVec3::ONE, DVec3::ONE];
    let s = Sources::new(&pos, &mass).unwrap();
    direct_self_accelerations(s, G, eps, &mut a).unwrap();
    assert_eq!(a, [DVec3::ZERO; 2]);
    // ... and without softening (zero-separation pairs are skipped).
    direct_self_accelerations(s, G, 0.0, &mut a).unwrap();
    assert_eq!(a, [DVec3::ZERO; 2]);
}

#[test]
fn far_field_of_uniform_ball_is_point_mass() {
    // Shell theorem: outside a spherically symmetric body the field is G M / r^2. A random
    // ball is only statistically symmetric; its dipole about the origin is the sampling
    // error of the centre of mass, so compare against the point mass at the COM, to which
    // the residual is quadrupolar, O((R/r)^2 / sqrt(N)).
    let (pos, mass) = uniform_ball(4000, 10.0, 1e9, 7);
    let total: f64 = mass.iter().sum();
    let com = pos.iter().zip(&mass).map(|(p, m)| *p * *m).sum::<DVec3>() / total;
    let s = Sources::new(&pos, &mass).unwrap();
    for far in [
        DVec3::new(1000.0, 0.0, 0.0),
        DVec3::new(-300.0, 400.0, 1200.0),
    ] {
        let t = [far];
        let mut a = [DVec3::ZERO];
        direct_accelerations(Targets::new(&t).unwrap(), s, G, 0.0, &mut a).unwrap();
        let d = com - far;
        let expected = G * total / d.length_squared();
        let r = rel(a[0].length(), expected);
        assert!(r < 1e-4, "far-field relative error {r}");
        assert!((a[0].normalize() - d.normalize()).length() < 1e-4);
    }
}

#[test]
fn interior_of_uniform_ball_is_linear() {
    // Gauss's law: the radial field averaged over a sphere of radius r is exactly
    // −G M_enc(r) / r², with M_enc the sampled mass inside r (≈ M r³/R³ for a uniform ball).
    // A single target's field is dominated by its nearest neighbours (Holtsmark noise), so
    // average over 4000 random points on the r = R/2 sphere; a wrong force law (e.g. 1/r)
    // misses by > 30 %.
    let (pos, mass) = uniform_ball(20000, 10.0, 1e9, 11);
    let s = Sources::new(&pos, &mass).unwrap();
    let mut rng = Rng(5);
    let t: Vec<DVec3> = (0..4000)
        .map(|_| rng.in_ball(1.0).normalize() * 5.0)
        .collect();
    let mut a = vec![DVec3::ZERO; t.len()];
    direct_accelerations(Targets::new(&t).unwrap(), s, G, 0.0, &mut a).unwrap();
    let mean_radial = -a
        .iter()
        .zip(&t)
        .map(|(a, p)| a.dot(p.normalize()))
        .sum::<f64>()
        / 4000.0;
    let m_enc: f64 = pos
        .iter()
        .zip(&mass)
        .filter(|(p, _)| p.length() < 5.0)
        .map(|(_, m)| m)
        .sum();
    let expected = G * m_enc / 25.0;
    eprintln!("M_enc / (M/8) = {}", m_enc / (1e9 / 8.0));
    let r = rel(mean_radial, expected);
    eprintln!("interior mean radial field relative error {r:e}");
    assert!(r < 0.01, "interior field relative error {r}");
}

#[test]
fn shell_theorem_inside_and_outside_a_shell() {
    // N points uniformly on a sphere: zero field inside, G M / r^2 outside, up to sampling
    // noise ~ G M / R^2 / sqrt(N) (≈ 0.7 % for N = 20000).
    let n = 20000;
    let radius = 3.0;
    let mut rng = Rng(17);
    let pos: Vec<DVec3> = (0..n)
        .map(|_| rng.in_ball(1.0).normalize() * radius)
        .collect();
    let mass = vec![1e6 / n as f64; n];
    let s = Sources::new(&pos, &mass).unwrap();
    let t = [
        DVec3::ZERO,
        DVec3::new(0.9, 0.0, 0.0),
        DVec3::new(0.0, -1.0, 1.0),
        DVec3::new(0.0, 0.0, 6.0),
    ];
    let mut a = [DVec3::ZERO; 4];
    direct_accelerations(Targets::new(&t).unwrap(), s, G, 0.0, &mut a).unwrap();
    let scale = G * 1e6 / (radius * radius);
    for a in &a[..3] {
        assert!(
            a.length() < 0.05 * scale,
            "inside field {} vs scale {scale}",
            a.length()
        );
    }
    let r = rel(-a[3].z, G * 1e6 / 36.0);
    assert!(r < 0.02, "outside shell relative error {r}");
}

#[test]
fn newtons_third_law_total_force_vanishes() {
    let (pos, mass) = bridge_cloud(3000, 3);
    let s = Sources::new(&pos, &mass).unwrap();
    let mut a = vec![DVec3::ZERO; pos.len()];
    for f in [
        direct_self_accelerations as fn(Sources, f64, f64, &mut [DVec3]) -> _,
        |s, g, e, o: &mut [DVec3]| direct_accelerations(s.as_targets(), s, g, e, o),
    ] {
        f(s, G, 0.0, &mut a).unwrap();
        let total: DVec3 = a.iter().zip(&mass).map(|(a, m)| *a * *m).sum();
        let scale: f64 = a.iter().zip(&mass).map(|(a, m)| a.length() * m).sum();
        assert!(
            total.length() < 1e-12 * scale,
            "{} vs {}",
            total.length(),
            scale
        );
    }
}

#[test]
fn self_and_general_kernels_agree() {
    let (pos, mass) = bridge_cloud(1001, 5);
    let s = Sources::new(&pos, &mass).unwrap();
    let mut a = vec![DVec3::ZERO; pos.len()];
    let mut b = vec![DVec3::ZERO; pos.len()];
    direct_self_accelerations(s, G, 1e-3, &mut a).unwrap();
    direct_accelerations(s.as_targets(), s, G, 1e-3, &mut b).unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert!((*x - *y).length() <= 1e-12 * y.length(), "{x} {y}");
    }
}

#[test]
fn potential_matches_pair_formula_and_force() {
    // Three bodies: U by hand.
    let pos = [
        DVec3::ZERO,
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.0, 2.0, 0.0),
    ];
    let mass = [1.0, 2.0, 3.0];
    let s = Sources::new(&pos, &mass).unwrap();
    let u = direct_potential(s, G, 0.0).unwrap();
    let expected = -G * (1.0 * 2.0 / 1.0 + 1.0 * 3.0 / 2.0 + 2.0 * 3.0 / 5f64.sqrt());
    assert!(rel(u, expected) < 1e-14);
    // Force is minus the gradient of U (central differences), including with softening.
    let (pos, mass) = bridge_cloud(200, 9);
    for eps in [0.0, 0.05] {
        let s = Sources::new(&pos, &mass).unwrap();
        let mut a = vec![DVec3::ZERO; pos.len()];
        direct_self_accelerations(s, G, eps, &mut a).unwrap();
        let h = 1e-5;
        for i in [0usize, 57, 199] {
            let mut p = pos.clone();
            p[i].y += h;
            let up = direct_potential(Sources::new(&p, &mass).unwrap(), G, eps).unwrap();
            p[i].y -= 2.0 * h;
            let um = direct_potential(Sources::new(&p, &mass).unwrap(), G, eps).unwrap();
            let fy = -(up - um) / (2.0 * h);
            assert!(
                rel(fy, a[i].y * mass[i]) < 1e-5,
                "{fy} {}",
                a[i].y * mass[i]
            );
        }
    }
}

#[test]
fn kernel_paths_agree_bitwise() {
    let (pos, mass) = bridge_cloud(523, 21); // not a multiple of the lane count
    let s = Sources::new(&pos, &mass).unwrap();
    let t = s.as_targets();
    let mut reference = vec![DVec3::ZERO; pos.len()];
    direct_accelerations_using(KernelPath::Portable, t, s, G, 0.0, &mut reference).unwrap();
    let mut tested = 0;
    for path in [KernelPath::Avx2Fma, KernelPath::Avx512, KernelPath::Auto] {
        if !path.is_available() {
            eprintln!("{path:?} not available on this CPU; skipped");
            continue;
        }
        let mut a = vec![DVec3::ZERO; pos.len()];
        direct_accelerations_using(path, t, s, G, 0.0, &mut a).unwrap();
        for (x, y) in a.iter().zip(&reference) {
            assert_eq!(
                x.to_array().map(f64::to_bits),
                y.to_array().map(f64::to_bits)
            );
        }
        tested += 1;
    }
    eprintln!("{tested} SIMD paths matched the portable path bitwise");
}

#[test]
fn deterministic_across_thread_counts() {
    let (pos, mass) = bridge_cloud(2000, 13);
    let s = Sources::new(&pos, &mass).unwrap();
    let run = |threads: usize, which: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut a = vec![DVec3::ZERO; pos.len()];
        let mut u = 0.0;
        pool.install(|| {
            match which {
                0 => direct_accelerations(s.as_targets(), s, G, 0.0, &mut a).unwrap(),
                1 => direct_self_accelerations(s, G, 0.0, &mut a).unwrap(),
                _ => BarnesHut::build(s, 8)
                    .unwrap()
                    .accelerations(s.as_targets(), 0.5, G, 0.0, &mut a)
                    .unwrap(),
            }
            u = direct_potential(s, G, 0.0).unwrap();
        });
        (a, u)
    };
    for which in 0..3 {
        let (a1, u1) = run(1, which);
        for threads in [2, 4] {
            let (a, u) = run(threads, which);
            assert_eq!(u.to_bits(), u1.to_bits());
            assert!(a
                .iter()
                .zip(&a1)
                .all(|(x, y)| x.to_array().map(f64::to_bits) == y.to_array().map(f64::to_bits)));
        }
    }
}

#[test]
fn inverse_sqrt_is_accurate() {
    // The kernel's 1/sqrt is compared to the correctly rounded libm route indirectly: the
    // two-body test above already needs < 1e-12; here check it over many decades.
    let mut rng = Rng(99);
    let pos0 = DVec3::ZERO;
    let mut worst: f64 = 0.0;
    for _ in 0..2000 {
        let r = 10f64.powf(30.0 * rng.uniform() - 15.0);
        let pos = [pos0, DVec3::new(r, 0.0, 0.0)];
        let mass = [1.0, 1.0];
        let s = Sources::new(&pos, &mass).unwrap();
        let mut a = [DVec3::ZERO; 2];
        direct_self_accelerations(s, 1.0, 0.0, &mut a).unwrap();
        worst = worst.max(rel(a[0].x, 1.0 / (r * r)));
    }
    eprintln!("worst relative error of 1/r^2 over 30 decades: {worst:e}");
    assert!(worst < 2e-15, "{worst}");
}

#[test]
fn bad_input_is_rejected_with_named_parameter() {
    let pos = [DVec3::ZERO, DVec3::X];
    let e = Sources::new(&pos, &[1.0]).unwrap_err();
    assert!(e.to_string().contains("sources.mass"), "{e}");
    let e = Sources::new(&pos, &[1.0, -1.0]).unwrap_err();
    assert!(e.to_string().contains(">= 0"), "{e}");
    let bad = [DVec3::new(f64::NAN, 0.0, 0.0)];
    assert!(Targets::new(&bad)
        .unwrap_err()
        .to_string()
        .contains("targets.pos[0]"));
    let s = Sources::new(&pos, &[1.0, 1.0]).unwrap();
    let mut out = [DVec3::ZERO; 2];
    let e = direct_self_accelerations(s, G, -1.0, &mut out).unwrap_err();
    assert!(e.to_string().contains("softening_m"), "{e}");
    let e = direct_self_accelerations(s, f64::NAN, 0.0, &mut out).unwrap_err();
    assert!(e.to_string().contains("g = NaN"), "{e}");
    let e = direct_self_accelerations(s, G, 0.0, &mut out[..1]).unwrap_err();
    assert!(e.to_string().contains("out"), "{e}");
    let e = BarnesHut::build(s, 0).unwrap_err();
    assert!(e.to_string().contains("leaf_size"), "{e}");
    let t = BarnesHut::build(s, 4).unwrap();
    let e = t
        .accelerations(s.as_targets(), 0.0, G, 0.0, &mut out)
        .unwrap_err();
    assert!(e.to_string().contains("theta"), "{e}");
    let e = GravitySolver::new(GravityConfig {
        refresh_every: 0,
        ..Default::default()
    })
    .unwrap_err();
    assert!(e.to_string().contains("refresh_every"), "{e}");
}
