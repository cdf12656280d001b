//! The rubble pile on a small aggregate: it forms and settles, its measurements are those of its
//! bodies, a checkpoint resumes to the same bits, the thread count changes no bit, and the
//! spin-up's failure criteria tell a cohesionless body from a strongly cohesive one.

use rubble_dem::{FrictionCap, GravityMode};
use rubble_experiments::rubble_pile::*;
use rubble_experiments::Result;
use rubble_experiments::{Checkpoints, NoCheckpoints};

fn spec(n: usize) -> AggregateSpec {
    AggregateSpec {
        n_boulders: n,
        d_min_m: 8.0,
        d_max_m: 9.0,
        density_kg_m3: 3200.0,
        cloud_packing: 0.075,
    }
}

/// The quick profile's contact law and gravity, at 25 steps per contact instead of its 15: at 15
/// the strong body of `cohesion_raises_the_failure_spin` relaxes in 14 of its 19 holds, under the
/// three quarters that test asks for.
fn contact() -> PileContact {
    PileContact {
        kn_n_m: 2.0e4,
        gamma_n_per_s: 0.085,
        kt_n_m: 2.0 / 7.0 * 2.0e4,
        gamma_t_per_s: 0.0425,
        mu: 0.5,
        steps_per_contact: 25.0,
        skin_over_radius: 0.2,
        friction_cap: FrictionCap::AdhesiveNet,
    }
}

const EXACT: PileGravity = PileGravity {
    mode: GravityMode::Direct,
    refresh_every: 1,
};

fn form_options() -> FormOptions {
    FormOptions {
        energy_ratio_threshold: 1e-6,
        max_time_s: 1.0e5,
        check_every_s: 50.0,
        verify_s: 500.0,
        damping_per_s: 7.0e-4,
    }
}

fn spin_options() -> SpinOptions {
    SpinOptions {
        relax_s: 1000.0,
        start_over_omega_sph: 0.3,
        step_over_omega_sph: 0.1,
        hold_s: 1500.0,
        max_over_omega_sph: 3.0,
        record_every_s: 100.0,
        post_failure_steps: 2,
        contact_gap_over_radius: 0.01,
        reshape_axis_change: 0.01,
        shed_mass_fraction: 0.01,
        fission_mass_fraction: 0.1,
    }
}

fn formed(n: usize, seed: u64) -> Aggregate {
    form(
        &spec(n),
        seed,
        &contact(),
        &EXACT,
        &form_options(),
        None,
        &mut NoCheckpoints,
        &mut |_| {},
    )
    .unwrap()
}

#[test]
fn a_cloud_has_its_boulders_in_range_and_apart() {
    let b = cloud(&spec(400), 5).unwrap();
    assert_eq!(b.len(), 400);
    for i in 0..b.len() {
        assert!((4.0..=4.5).contains(&b.radius[i]), "{}", b.radius[i]);
        for j in i + 1..b.len() {
            assert!((b.pos[i] - b.pos[j]).length() >= b.radius[i] + b.radius[j]);
        }
    }
    // Same seed, same cloud; another seed, another one.
    assert_eq!(cloud(&spec(400), 5).unwrap().pos, b.pos);
    assert_ne!(cloud(&spec(400), 6).unwrap().pos, b.pos);
}

/// A 100-boulder aggregate settles; its packing is a random packing's, its ω_sph is that of its
/// bulk density, and its reference boulder is the farthest one.
#[test]
fn an_aggregate_forms_settles_and_is_measured() {
    let a = formed(100, 1);
    assert!(a.report.settled, "{}", a.report.reason);
    assert!(
        (0.45..0.68).contains(&a.shape.packing_fraction),
        "packing {}",
        a.shape.packing_fraction
    );
    let w = (4.0 * std::f64::consts::PI * rubble_gravity::G_SI * a.shape.bulk_density_kg_m3 / 3.0)
        .sqrt();
    assert!((a.omega_sph_rad_s / w - 1.0).abs() < 1e-12);
    let c = {
        let m: f64 = a.mass.iter().sum();
        a.bodies
            .pos
            .iter()
            .zip(&a.mass)
            .fold(glam::DVec3::ZERO, |s, (p, m)| s + *p * *m)
            / m
    };
    let far = (0..a.bodies.pos.len())
        .map(|i| (a.bodies.pos[i] - c).length())
        .fold(0.0, f64::max);
    assert!((a.surface.distance_m - far).abs() < 1e-9);
    assert!(a.surface.weight_n > 0.0);
    // Bulk radius between the ellipsoid's smallest and largest semi-axes.
    let [x, _, z] = a.shape.ellipsoid_axes_m;
    assert!(z <= a.shape.bulk_radius_m && a.shape.bulk_radius_m <= x);
}

/// Saves every checkpoint offered, through JSON as the pipeline stores them (so a checkpoint
/// that cannot be written or read back fails here).
struct Keep<T> {
    saved: Vec<T>,
}

impl<T: Send + serde::Serialize + serde::de::DeserializeOwned> Checkpoints<T> for Keep<T> {
    fn due(&mut self) -> bool {
        true
    }
    fn save(&mut self, c: &T) -> Result<()> {
        let json = serde_json::to_string(c).expect("a checkpoint serialises to JSON");
        self.saved
            .push(serde_json::from_str(&json).expect("a checkpoint reads back from JSON"));
        Ok(())
    }
}

/// A formation and a spin-up resumed from a checkpoint end in exactly the state of runs that
/// were never stopped.
#[test]
fn checkpoints_resume_to_the_same_bits() {
    let o = form_options();
    let mut keep = Keep { saved: vec![] };
    let whole = form(
        &spec(60),
        2,
        &contact(),
        &EXACT,
        &o,
        None,
        &mut keep,
        &mut |_| {},
    )
    .unwrap();
    let mid = keep.saved[keep.saved.len() / 2].clone();
    let resumed = form(
        &spec(60),
        2,
        &contact(),
        &EXACT,
        &o,
        Some(mid),
        &mut NoCheckpoints,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(
        serde_json::to_string(&whole).unwrap(),
        serde_json::to_string(&resumed).unwrap()
    );

    let s = spin_options();
    let mut keep = Keep { saved: vec![] };
    let whole = spin_up(&resumed, 5.0, &s, None, &mut keep, &mut |_| {}).unwrap();
    assert!(keep.saved.len() > 3);
    let mid = keep.saved[2].clone();
    let again = spin_up(
        &resumed,
        5.0,
        &s,
        Some(mid),
        &mut NoCheckpoints,
        &mut |_| {},
    )
    .unwrap();
    assert_eq!(
        serde_json::to_string(&whole).unwrap(),
        serde_json::to_string(&again).unwrap()
    );
    // A checkpoint of another Bond number is refused, never resumed.
    let other = keep.saved[2].clone();
    assert!(spin_up(
        &resumed,
        6.0,
        &s,
        Some(other),
        &mut NoCheckpoints,
        &mut |_| {}
    )
    .is_err());
}

/// 300 boulders (two force blocks of 256, contacts across them): the same bits for 1 and 2
/// threads, formation and spin-up.
#[test]
fn the_thread_count_changes_no_bit() {
    let run = |t: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap()
            .install(|| {
                let mut o = form_options();
                o.max_time_s = 3000.0; // the collapse, not the whole settle
                let a = form(
                    &spec(300),
                    3,
                    &contact(),
                    &EXACT,
                    &o,
                    None,
                    &mut NoCheckpoints,
                    &mut |_| {},
                )
                .unwrap();
                let mut s = spin_options();
                s.relax_s = 300.0;
                s.max_over_omega_sph = 0.4;
                s.hold_s = 300.0;
                let r = spin_up(&a, 1.0, &s, None, &mut NoCheckpoints, &mut |_| {}).unwrap();
                (
                    serde_json::to_string(&a).unwrap(),
                    serde_json::to_string(&r).unwrap(),
                )
            })
    };
    let (one, two) = (run(1), run(2));
    assert!(one.0 == two.0, "formation differs between 1 and 2 threads");
    assert!(one.1 == two.1, "spin-up differs between 1 and 2 threads");
}

/// On one 150-boulder aggregate the cohesionless control fails first and by reshaping; strong
/// cohesion (B = 20) holds to a higher spin, and every hold it held through relaxed. The kicks
/// raise the measured spin by what they impose (less the boulders' own spins, a few %).
#[test]
fn cohesion_raises_the_failure_spin() {
    let a = formed(150, 4);
    let s = spin_options();
    let dry = spin_up(&a, 0.0, &s, None, &mut NoCheckpoints, &mut |_| {}).unwrap();
    let strong = spin_up(&a, 20.0, &s, None, &mut NoCheckpoints, &mut |_| {}).unwrap();
    assert_eq!(dry.cohesive_force_n, 0.0);
    assert!((strong.cohesive_force_n / (20.0 * a.surface.weight_n) - 1.0).abs() < 1e-12);
    let (fd, fs) = (
        dry.failure.clone().unwrap(),
        strong.failure.clone().unwrap(),
    );
    assert_eq!(fd.mode, FailureMode::Reshaping, "{fd:?}");
    assert!(
        fs.target_omega_rad_s
            > fd.target_omega_rad_s + 2.0 * s.step_over_omega_sph * a.omega_sph_rad_s,
        "{fd:?} vs {fs:?}"
    );
    for h in &strong.holds[..fs.step as usize] {
        let ratio = h.omega_rad_s / h.target_omega_rad_s;
        assert!((0.9..1.0).contains(&ratio), "hold {}: {ratio}", h.step);
    }
    let relaxed = strong.holds[..fs.step as usize]
        .iter()
        .filter(|h| h.relaxed())
        .count();
    assert!(
        relaxed * 4 >= fs.step as usize * 3,
        "{relaxed} of {}",
        fs.step
    );
    // The bond network is recorded through every hold; the dry pile has no bond in tension (no
    // cohesion holds one), the cohesive one does, and each has its network at failure.
    for r in [&dry, &strong] {
        assert_eq!(r.network.len(), r.holds.len());
        let fnet = r.failure_network.as_ref().expect("a network at failure");
        assert_eq!(fnet.pos.len(), r.radius.len());
    }
    assert!(dry.network.iter().all(|h| h.tension_bonds == 0));
    assert!(dry
        .network
        .iter()
        .flat_map(|h| &h.broken)
        .all(|b| !b.in_tension));
    assert!(strong.network.iter().any(|h| h.tension_bonds > 0));
    // Bonds break when it fails, not while it holds: more in the failure window than before.
    let broken = |r: &SpinRecord, from: usize, to: usize| -> usize {
        r.network[from..to.min(r.network.len())]
            .iter()
            .map(|h| h.broken.len())
            .sum()
    };
    let k = fs.step as usize;
    assert!(
        broken(&strong, k, k + 3) > broken(&strong, 0, k) / k.max(1),
        "per hold before {} vs in the failure window {}",
        broken(&strong, 0, k) / k.max(1),
        broken(&strong, k, k + 3)
    );

    // How each failed, from the network: the dry pile cannot fail in tension (no bond is held
    // by cohesion); the B = 20 body breaks its bonds in tension and cracks.
    let rules = mode_rules();
    let d = classify(&dry, &rules).expect("the dry pile failed");
    assert_eq!(d.tension_share, 0.0);
    assert_ne!(d.mode, PhysicalMode::TensileFracture, "{d:?}");
    let t = classify(&strong, &rules).expect("the strong pile failed");
    assert_eq!(t.mode, PhysicalMode::TensileFracture, "{t:?}");
    assert!(t.tension_share >= 0.5 && (t.cracked || t.second_piece_fraction >= 0.1));
    assert_eq!(t.window[0], fs.step);
    // Each branch turns on its own evidence: the same breaks read as slides are not tensile.
    let mut slid = strong.clone();
    for h in &mut slid.network {
        for b in &mut h.broken {
            b.in_tension = false;
        }
    }
    let s2 = classify(&slid, &rules).unwrap();
    assert_ne!(s2.mode, PhysicalMode::TensileFracture, "{s2:?}");
    // ... and slides at the surface with mass lost are shedding.
    for h in &mut slid.network {
        for b in &mut h.broken {
            b.depth_m = 0.1;
        }
    }
    let window_end = fs.step + s.post_failure_steps;
    let end = slid
        .holds
        .iter_mut()
        .filter(|h| h.step <= window_end)
        .next_back()
        .unwrap();
    end.largest_fraction = 0.95;
    end.second_fraction = 0.01;
    let shed = classify(&slid, &rules).unwrap();
    assert_eq!(shed.mode, PhysicalMode::SurfaceShedding, "{shed:?}");
    assert!((shed.shed_mass_fraction - 0.05).abs() < 1e-12);
    // A body that did not fail has no mode.
    let mut held = strong.clone();
    held.failure = None;
    assert!(classify(&held, &rules).is_none());
}

/// The rules of configs/rubble.toml's `[rubble_pile.failure_mode]`.
fn mode_rules() -> ModeRules {
    ModeRules {
        tension_share: 0.5,
        crack_density_fraction: 0.5,
        surface_depth_over_diameter: 1.0,
        surface_share: 0.5,
        shed_mass_fraction: 0.01,
        split_mass_fraction: 0.1,
    }
}
