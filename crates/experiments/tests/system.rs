//! Scene construction, parameters, state round trip and thread-count determinism.

use rubble_experiments::bridge::*;
use rubble_experiments::ExperimentError;

#[test]
fn lattice_supplies_every_paper_count_without_periodic_overlaps() {
    for ((dmin, dmax), n) in PAPER_L1_COUNTS {
        for layers in [1, 2] {
            let s = BridgeSystem::paper(layers, dmin, dmax, true, 1).unwrap();
            let avail = s.sites_per_layer();
            assert!(avail >= n, "{dmin}-{dmax}: {avail} sites < {n}");
            // A full plane at spacing a has 2.25 / (a² √3/2) sites; the paper's counts are
            // within a few % below it.
            let a = 1.1 * dmax;
            let full = 2.25 / (a * a * 3f64.sqrt() / 2.0);
            assert!(
                (n as f64) < full && (n as f64) > 0.95 * full,
                "{n} vs plane {full}"
            );
        }
        let s = BridgeSystem::paper(2, dmin, dmax, true, 7).unwrap();
        let b = s.build_bodies().unwrap();
        assert_eq!(b.len(), 2 + 2 * n);
        // No two grains overlap, also through the periodic faces (x, y).
        let mut worst = f64::INFINITY;
        for i in 2..b.len() {
            for j in i + 1..b.len() {
                let mut d = b.pos[i] - b.pos[j];
                d.x -= 1.5 * (d.x / 1.5).round();
                d.y -= 1.5 * (d.y / 1.5).round();
                worst = worst.min(d.length() - b.radius[i] - b.radius[j]);
            }
        }
        assert!(worst > 0.0, "{dmin}-{dmax}: overlap {worst}");
        // Grains clear both boulders.
        for i in 2..b.len() {
            for k in 0..2 {
                let gap = (b.pos[i] - b.pos[k]).length() - b.radius[i] - b.radius[k];
                assert!(gap > 0.0);
            }
        }
    }
}

#[test]
fn radii_follow_the_inverse_d_distribution() {
    let s = BridgeSystem::paper(4, 0.02, 0.03, true, 3).unwrap();
    let b = s.build_bodies().unwrap();
    let d: Vec<f64> = b.radius[2..].iter().map(|r| 2.0 * r).collect();
    assert!(d.iter().all(|&x| (0.02..=0.03).contains(&x)));
    // pdf ∝ 1/d: ⟨d⟩ = (d_max − d_min)/ln(d_max/d_min) = 2.466 cm; 9360 samples: σ/√n ≈ 3e-5.
    let mean = d.iter().sum::<f64>() / d.len() as f64;
    assert!((mean - 0.01 / 1.5f64.ln()).abs() < 1.5e-4, "{mean}");
    assert!((2.0 * s.mean_radius_m() - 0.01 / 1.5f64.ln()).abs() < 1e-12);
    // Median of a 1/d law: √(d_min d_max).
    let mut sorted = d.clone();
    sorted.sort_by(|a, b| a.total_cmp(b));
    assert!((sorted[sorted.len() / 2] - (0.02f64 * 0.03).sqrt()).abs() < 2e-4);
}

#[test]
fn geometry_places_boulders_on_the_axis_around_the_layers() {
    let s = BridgeSystem::paper(3, 0.03, 0.03, true, 1).unwrap();
    let g = s.geometry();
    let b = s.build_bodies().unwrap();
    assert_eq!(b.pos[0].x, 0.75);
    assert_eq!(b.pos[1].y, 0.75);
    let surf = (b.pos[1].z - b.pos[0].z) - 1.0;
    assert!((surf - g.gap_m).abs() < 1e-12);
    assert!((g.gap_m - (2.0 * g.layer_dz_m + 0.033)).abs() < 1e-12);
    // Boulders 3200 kg/m³, 1 m diameter.
    assert!((b.mass[0] - 3200.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.125).abs() < 1e-9);
}

/// The 1 m-radius reading: the box scales with the boulders, the grain count stays, the
/// boulders sit on the axis around the layers without touching a grain, a box too small for its
/// boulders is refused by name, and the default system serialises without the new fields (its
/// bytes, and so every cache key built from them, are unchanged).
#[test]
fn boulders_of_1_m_radius_get_a_scaled_box_and_leave_the_default_bytes_alone() {
    let base = BridgeSystem::paper(1, 0.02, 0.03, true, 1).unwrap();
    let json = serde_json::to_string(&base).unwrap();
    assert!(
        !json.contains("boulder_radius_m") && !json.contains("box_m"),
        "{json}"
    );
    let back: BridgeSystem = serde_json::from_str(&json).unwrap();
    assert_eq!(back, base);
    let big = base.clone().with_boulder_radius(1.0).unwrap();
    assert_eq!(big.box_m, [3.0, 3.0, 5.0]);
    assert_eq!(big.grains_per_layer, base.grains_per_layer);
    let b = big.build_bodies().unwrap();
    assert_eq!((b.radius[0], b.radius[1]), (1.0, 1.0));
    let c = big.geometry().centre;
    assert!((b.pos[0].x - c.x).abs() < 1e-12 && b.pos[0].z < c.z && b.pos[1].z > c.z);
    for i in 2..b.len() {
        for k in [0, 1] {
            let gap = (b.pos[i] - b.pos[k]).length() - b.radius[i] - b.radius[k];
            assert!(gap > 0.0, "grain {i} overlaps boulder {k} by {gap}");
        }
    }
    let round: BridgeSystem = serde_json::from_str(&serde_json::to_string(&big).unwrap()).unwrap();
    assert_eq!(round, big);
    let mut tight = big.clone();
    tight.box_m = [1.5, 1.5, 2.5];
    let e = tight.validate().unwrap_err().to_string();
    assert!(e.contains("box_m"), "{e}");
}

#[test]
fn bad_systems_name_the_parameter() {
    let e = BridgeSystem::paper(5, 0.02, 0.03, true, 1).unwrap_err();
    assert!(e.to_string().contains("layers"), "{e}");
    let e = BridgeSystem::paper(1, 0.02, 0.07, true, 1).unwrap_err();
    assert!(e.to_string().contains("d_min_m/d_max_m"), "{e}");
    let s = BridgeSystem::paper(1, 0.05, 0.05, true, 1).unwrap();
    let e = s
        .with_fidelity(Fidelity::Quick {
            grains_per_layer: 100_000,
        })
        .unwrap_err();
    assert!(
        matches!(e, ExperimentError::InvalidParameter { ref name, .. } if name == "grains_per_layer")
    );
    let mut p = ContactParams::paper_default();
    p.mu = -1.0;
    assert!(p.validate().unwrap_err().to_string().contains("mu"));
}

#[test]
fn paper_contact_parameters_satisfy_their_stated_limits() {
    let p = ContactParams::paper_default();
    assert!((p.kt_n_m - 2.0 / 7.0 * p.kn_n_m).abs() < 1e-15);
    // Cohesive overlap ≪ r for every paper grain size (grain–grain and grain–boulder).
    for r in [0.01, 0.015, 0.02, 0.025] {
        assert!(p.cohesive_overlap_fraction(r, r, 1.0) < 0.004);
        assert!(p.cohesive_overlap_fraction(r, 0.5, 1.0) < 0.0075);
    }
    // Under-damped for every pair of paper grains (t_c defined): γ_n < 2 ω0.
    let m = 3200.0 * 4.0 / 3.0 * std::f64::consts::PI * 0.025f64.powi(3);
    assert!(p.gamma_n_per_s < 2.0 * (p.kn_n_m / (0.5 * m)).sqrt());
    // 2 cm pair: the shorter of the normal (π/√(k/m_eff − γ²/4) = 0.117 s, the LAMMPS bench's
    // number) and tangential (π/√(k_t/(2/7 m_eff)) = π/√(k/m_eff) = 0.115 s) half periods.
    let m1 = 3200.0 * 4.0 / 3.0 * std::f64::consts::PI * 1e-6;
    let w0 = (p.kn_n_m / (0.5 * m1)).sqrt();
    assert!((p.collision_time_s(0.5 * m1) - std::f64::consts::PI / w0).abs() < 1e-12);
    assert!((std::f64::consts::PI / (w0 * w0 - 25.0).sqrt() - 0.117).abs() < 1e-3);
}

fn tiny() -> BridgeSystem {
    BridgeSystem::paper(1, 0.05, 0.05, true, 11)
        .unwrap()
        .with_fidelity(Fidelity::Quick {
            grains_per_layer: 60,
        })
        .unwrap()
}

fn short_settle() -> SettledState {
    let o = SettleOptions {
        // Long enough for the lattice (0.1 d gaps) to close into contacts, far too short to settle.
        max_time_s: 200.0,
        ..SettleOptions::quick()
    };
    settle(&tiny(), &ContactParams::paper_default(), &o, &mut |_| {}).unwrap()
}

#[test]
fn settled_state_round_trips_bit_for_bit() {
    let s = short_settle();
    assert!(!s.report.settled, "200 s cannot settle; must be reported");
    assert!(s.report.reason.contains("NOT settled"));
    assert!(!s.shear.is_empty(), "contacts with shear history expected");
    let json = s.to_json().unwrap();
    // The stored layout (every archived state.json) keeps the bodies' keys in their place
    // between `dt_s` and `mass`, though they are one flattened field now.
    let mut from = 0;
    for key in ["dt_s", "pos", "vel", "omega", "radius", "mass", "shear"] {
        let at = json[from..].find(&format!("\"{key}\":"));
        from += at.unwrap_or_else(|| panic!("`{key}` is not where the stored layout has it"));
    }
    let back = SettledState::from_json(&json).unwrap();
    let bits = |v: &[glam::DVec3]| -> Vec<u64> {
        v.iter()
            .flat_map(|x| x.to_array().map(f64::to_bits))
            .collect()
    };
    assert_eq!(bits(&s.bodies.pos), bits(&back.bodies.pos));
    assert_eq!(bits(&s.bodies.vel), bits(&back.bodies.vel));
    assert_eq!(bits(&s.bodies.omega), bits(&back.bodies.omega));
    let sb: Vec<glam::DVec3> = s.shear.iter().map(|e| e.shear).collect();
    let bb: Vec<glam::DVec3> = back.shear.iter().map(|e| e.shear).collect();
    assert_eq!(bits(&sb), bits(&bb));
    assert_eq!(s, back);
    assert_eq!(s.snapshots, back.snapshots);
    // Awkward values too: subnormals, extremes, many digits.
    let vals: [f64; 6] = [
        5e-324,
        2.2250738585072014e-308,
        1.7976931348623157e308,
        0.1 + 0.2,
        -1.0 / 3.0,
        6.02214076e23,
    ];
    for v in vals {
        let j = serde_json::to_string(&v).unwrap();
        let w: f64 = serde_json::from_str(&j).unwrap();
        assert_eq!(v.to_bits(), w.to_bits(), "{v:e}");
    }
}

/// The engine splits its bodies into blocks of `BODY_BLOCK` (256) and runs the blocks in
/// parallel; a pair whose bodies lie in two blocks goes through the cross buffer. So the system
/// must span several blocks and have contacts across their boundaries, or the thread count could
/// not change anything and the test could not fail (it used 62 bodies, one block). L1 5 cm with
/// 600 grains: 602 bodies, three blocks; the profiles' two-rate gravity (boulders every step, the
/// grains' N² part every 200), which also runs the refreshed and exact gravity paths.
#[test]
fn runs_are_identical_for_one_two_and_three_threads() {
    let mut system = BridgeSystem::paper(1, 0.05, 0.05, true, 11)
        .unwrap()
        .with_fidelity(Fidelity::Quick {
            grains_per_layer: 600,
        })
        .unwrap();
    system.gravity = GravitySettings {
        mode: rubble_dem::GravityMode::Direct,
        refresh_every: 200,
        boulders_every_step: true,
        no_grain_grain: false,
    };
    let block = rubble_dem::neighbor::BODY_BLOCK;
    let run = |t: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap()
            .install(|| {
                let o = SettleOptions {
                    max_time_s: 200.0,
                    ..SettleOptions::quick()
                };
                // The quick profile's 15 steps per contact: the sums' order, not the step, is tested.
                let params = ContactParams {
                    steps_per_contact: 15.0,
                    ..ContactParams::paper_default()
                };
                let s = settle(&system, &params, &o, &mut |_| {}).unwrap();
                let mut pr = PullProtocol::quick();
                pr.max_time_s = 8.0;
                let r = pull(&s, 1.0, &pr, &mut |_| {}).unwrap();
                (s, serde_json::to_string(&r).unwrap())
            })
    };
    let (one, two, three) = (run(1), run(2), run(3));
    let s = &one.0;
    assert!(
        s.bodies.radius.len() > 2 * block,
        "{} bodies",
        s.bodies.radius.len()
    );
    let crossing = s
        .shear
        .iter()
        .filter(|e| e.i as usize / block != e.j as usize / block)
        .count();
    assert!(
        crossing >= 10,
        "only {crossing} contacts cross a block boundary"
    );
    for (t, other) in [(2, &two), (3, &three)] {
        assert!(
            one.0.to_json().unwrap() == other.0.to_json().unwrap(),
            "settle, {t} threads"
        );
        assert!(one.1 == other.1, "pull, {t} threads");
    }
}

#[test]
fn held_boulders_stay_put_and_snapshots_are_taken_at_the_requested_times() {
    let s = short_settle();
    let init = tiny().build_bodies().unwrap();
    // 200 s cannot settle the grains, so the boulders are never released: held exactly.
    assert!(s.report.boulders_held_fixed && !s.report.boulders_released);
    assert_eq!(s.bodies.pos[0], init.pos[0]);
    assert_eq!(s.bodies.pos[1], init.pos[1]);
    let req: Vec<f64> = s.snapshots.iter().map(|x| x.requested_t_s).collect();
    assert_eq!(req, SettleOptions::quick().snapshot_times_s);
    for sn in &s.snapshots {
        assert!(
            (sn.t_s - sn.requested_t_s).abs() <= 0.5 * s.dt_s + 1e-9,
            "{}",
            sn.t_s
        );
        assert_eq!(sn.pos.len(), s.bodies.radius.len());
    }
    // t = 0 is the built lattice; later snapshots show the grains falling onto the boulders.
    assert_eq!(s.snapshots[0].pos, init.pos);
    let moved = |k: usize| {
        s.snapshots[k]
            .pos
            .iter()
            .zip(&init.pos)
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0, f64::max)
    };
    assert!(moved(2) > moved(1) && moved(1) > 0.0);
    // Bad snapshot times are refused with the parameter's name.
    let bad = SettleOptions {
        snapshot_times_s: vec![1e9],
        ..SettleOptions::quick()
    };
    let e = settle(&tiny(), &ContactParams::paper_default(), &bad, &mut |_| {}).unwrap_err();
    assert!(e.to_string().contains("snapshot_times_s"), "{e}");
}

/// The pull's C_s decides its cohesion, whatever the packing settled with: a packing settled
/// without cohesion can be pulled cohesive (the preparation check) and vice versa.
#[test]
fn the_pull_cohesion_is_the_pulls_cs_not_the_settled_flag() {
    let mut dry_settled = short_settle();
    dry_settled.system.cohesive = false;
    let mut pr = PullProtocol::quick();
    pr.max_time_s = 1.0;
    let coh = pull(&dry_settled, 1.0, &pr, &mut |_| {}).unwrap();
    let ah = ContactParams::paper_default().hamaker_n_m;
    assert_eq!(coh.hamaker_effective_n_m, ah);
    let dry = pull(&short_settle(), 0.0, &pr, &mut |_| {}).unwrap();
    assert_eq!(dry.hamaker_effective_n_m, 0.0);
}

struct KeepPulls(Vec<PullCheckpoint>);

impl rubble_experiments::Checkpoints<PullCheckpoint> for KeepPulls {
    fn due(&mut self) -> bool {
        true
    }
    fn save(&mut self, c: &PullCheckpoint) -> rubble_experiments::Result<()> {
        // Through JSON, as the pipeline stores checkpoints.
        let json = serde_json::to_string(c).expect("a checkpoint serialises to JSON");
        self.0
            .push(serde_json::from_str(&json).expect("a checkpoint reads back from JSON"));
        Ok(())
    }
}

/// A pull resumed from one of its checkpoints (early, middle, last) ends in exactly the record of
/// the pull never stopped, snapshots and onset included; one of another C_s is refused by name.
#[test]
fn a_bridge_pull_resumed_from_a_checkpoint_changes_no_bit() {
    let s = short_settle();
    let pr = PullProtocol::quick();
    let whole = serde_json::to_string(&pull(&s, 1.0, &pr, &mut |_| {}).unwrap()).unwrap();
    let mut keep = KeepPulls(vec![]);
    let again = pull_resumable(&s, 1.0, &pr, None, &mut keep, &mut |_| {}).unwrap();
    assert_eq!(serde_json::to_string(&again).unwrap(), whole);
    let n = keep.0.len();
    assert!(n > 10, "{n} checkpoints");
    for k in [2, n / 2, n - 1] {
        let r = pull_resumable(
            &s,
            1.0,
            &pr,
            Some(keep.0[k].clone()),
            &mut rubble_experiments::NoCheckpoints,
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(
            serde_json::to_string(&r).unwrap(),
            whole,
            "resumed from checkpoint {k}"
        );
    }
    let e = pull_resumable(
        &s,
        2.0,
        &pr,
        Some(keep.0[2].clone()),
        &mut rubble_experiments::NoCheckpoints,
        &mut |_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("pull checkpoint"), "{e}");
}

/// The hard cases on the bridge: a C_s = 10 pull stays finite and ends apart (the quick
/// profile's C_s scaling pins its strength against C_s = 1 in the snapshots), and a pull that
/// keeps growing after the break (stop criterion off) still ends by a stated criterion, the time
/// guard after the force grew 1e6-fold or the runaway criterion, with every recorded number
/// finite and its record bounded.
#[test]
fn strong_cohesion_and_a_pull_past_breakage_end_finite() {
    let s = short_settle();
    let pr = PullProtocol::quick();
    let weak = pull(&s, 1.0, &pr, &mut |_| {}).unwrap();
    let strong = pull(&s, 10.0, &pr, &mut |_| {}).unwrap();
    let finite = |r: &PullRecord| {
        r.samples.iter().all(|x| {
            [
                x.f_pull_n,
                x.delta_f_n,
                x.separation_change_m,
                x.kinetic_energy_j,
            ]
            .iter()
            .all(|v| v.is_finite())
        })
    };
    assert!(finite(&weak) && finite(&strong));
    assert!(
        strong.apart && weak.apart,
        "{} / {}",
        strong.stop_reason,
        weak.stop_reason
    );
    // Ten times the cohesion is ten times the pull-off force of every contact.
    assert_eq!(
        strong.hamaker_effective_n_m,
        10.0 * weak.hamaker_effective_n_m
    );

    let mut on = PullProtocol::quick();
    on.stop_separation_diameters = 1e9;
    on.max_time_s = 5.0 + 5.0 * (1e6f64.ln() / 1.1f64.ln()).ceil() + 5.0;
    match pull(&s, 1.0, &on, &mut |_| {}) {
        Ok(r) => {
            assert!(finite(&r), "{}", r.stop_reason);
            let first = r.samples.first().unwrap().f_pull_n;
            let last = r.samples.last().unwrap().f_pull_n;
            assert!(last >= 1e6 * first, "{first} → {last}: {}", r.stop_reason);
            let every = (on.max_time_s / on.record_every_s).ceil() as usize + 2;
            assert!(r.samples.len() <= every, "{} samples", r.samples.len());
        }
        Err(e) => assert!(
            e.to_string().contains("runaway at step"),
            "ended by no stated criterion: {e}"
        ),
    }
}
