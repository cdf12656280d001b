//! A small bridge (the quick profile's L1 2–3 cm: 60 grains) settles, is pulled and breaks; the
//! cohesive bridge must carry more load than the same packing without cohesion.

use rubble_experiments::bridge::*;

// Formerly ignored: a 120-grain 5 cm bridge did not reach E_r < 1e-6 within 8000 s (its collapse
// from the boulders' mid-plane is slow) and necked to the periodic-image limit. The quick L1 2–3
// system settles within the 8000 s guard with the profiles' two-rate gravity and breaks, so the
// test uses it.
#[test]
fn cohesive_bridge_needs_more_force_than_the_non_cohesive_control() {
    let mut sys = BridgeSystem::paper(1, 0.02, 0.03, true, 1)
        .unwrap()
        .with_fidelity(Fidelity::Quick {
            grains_per_layer: 60,
        })
        .unwrap();
    // The profiles' two-rate gravity (configs/profiles/quick.toml, [bridges.gravity]): direct
    // sums, the boulders' interactions every step and grain–grain every 200 steps.
    sys.gravity.refresh_every = 200;
    sys.gravity.boulders_every_step = true;
    // 15 steps per contact as in the quick profile (configs/profiles/quick.toml says why).
    let p = ContactParams {
        steps_per_contact: 15.0,
        ..ContactParams::paper_default()
    };
    let opts = SettleOptions {
        max_time_s: 8000.0,
        ..SettleOptions::quick()
    };
    let st = settle(&sys, &p, &opts, &mut |_| {}).unwrap();
    let r = &st.report;
    eprintln!(
        "settle: {} {} t={} E_r={:e}",
        r.settled, r.reason, r.time_s, r.energy_ratio
    );
    // The report is honest either way: settled iff the last E_r is below the threshold.
    assert_eq!(r.settled, r.energy_ratio < r.threshold);
    assert!(r.settled, "the quick L1 2–3 bridge settles within 8000 s");
    // The boulders were held where they were built; the grains settled onto both of them, so
    // a chain of contacts links the boulders when the pull releases them.
    assert!(st.report.boulders_held_fixed);
    assert!(st.report.grain_boulder_contacts > 0);
    let proto = PullProtocol::quick();
    let coh = pull(&st, 1.0, &proto, &mut |_| {}).unwrap();
    let s0 = coh.samples[0];
    assert!(s0.connected, "{s0:?}");
    // The same packing pulled without cohesion (C_s = 0).
    let control = st.clone();
    let dry = pull(&control, 0.0, &proto, &mut |_| {}).unwrap();
    assert_eq!(dry.hamaker_effective_n_m, 0.0);
    for rec in [&coh, &dry] {
        assert!(rec.apart, "{}", rec.stop_reason);
        // A bridge that links the boulders at the start must be seen breaking (the dry control's
        // grains may touch only one held boulder, then there is nothing to break).
        if rec.samples[0].connected {
            assert!(rec.snapshots.iter().any(|s| s.label == "break"));
        }
    }
    let a = AnalysisOptions::default();
    let sc = summarize(&st, &coh, &a).unwrap();
    let sd = summarize(&control, &dry, &a).unwrap();
    eprintln!(
        "cohesive: T_max {:e} N onset {:?}; dry: T_max {:e} N onset {:?}",
        sc.max_tension_n, sc.onset, sd.max_tension_n, sd.onset
    );
    // Without cohesion contacts cannot pull: the bridge carries (almost) no tension.
    assert!(sc.max_tension_n > 1e-4, "{}", sc.max_tension_n);
    assert!(sd.max_tension_n < 0.25 * sc.max_tension_n);
    let (oc, od) = (sc.onset.unwrap(), sd.onset.unwrap());
    assert!(oc.delta_f_n > od.delta_f_n + 1e-4, "{oc:?} vs {od:?}");
    // Dry boulders move as soon as the pull exceeds gravity; the onset is *detected* a few load
    // steps later, when the 1675 kg boulder under Δf ~ 1e-4 N (a ~ 6e-8 m/s²) has moved the 1e-5 m
    // threshold (~20 s). So the dry onset is a small fraction of the cohesive one, not zero.
    assert!(od.delta_f_n < 0.25 * oc.delta_f_n, "{od:?} vs {oc:?}");
    assert!(sc.profile.centre_packing_fraction > 0.0 && sc.profile.radius_m > 0.05);
    // Factors are taken at yield, the end of the proportional region after onset; this small
    // bridge has no such region (fewer than 3 load steps after onset stay within 5 % of one line)
    // and so no factors (the quick L2–L4 bridges have them). Either way the summary must agree.
    match (&sc.factors, &sc.linear) {
        (Some(f), Some(_)) => {
            assert!(f.tension_fraction > 0.0 && f.tension_fraction < 1.0);
            // Mean |cos| within 60° of the axis lies in [cos 60°, 1] (0: none in the cone).
            assert!(f.cone_mean_abs_cos == 0.0 || (0.5..=1.0).contains(&f.cone_mean_abs_cos));
            assert!((0.0..=1.0).contains(&f.mean_abs_cos));
        }
        (None, None) => assert!(sc.yield_delta_f_n.is_none()),
        (f, l) => panic!("factors {f:?} without a linear region {l:?} or the reverse"),
    }
}
