//! The regolith pond on a coarse pond (12–15 cm grains, ~400 of them): the fill is where it
//! should be, the settled pond carries the boulder's weight at the boulder's equator, the pull
//! balances its forces until the boulder moves and then takes it out, a checkpoint resumes to
//! the same bits, and the thread count changes no bit.

use rubble_experiments::bridge::ContactParams;
use rubble_experiments::pond::*;
use rubble_experiments::Result;
use rubble_experiments::{Checkpoints, NoCheckpoints};

fn spec() -> PondSpec {
    PondSpec {
        container_radius_m: 0.8,
        d_min_m: 0.12,
        d_max_m: 0.15,
        g_m_s2: 1e-3 * STANDARD_GRAVITY_M_S2,
        cs: 1.0,
        velocity_sigma_m_s: 1e-4,
        fill_packing: 0.64,
    }
}

/// The profiles' law (×40 the bridges' stiffness, the same restitution), 25 steps per contact
/// (at 15 this coarse 12–15 cm fill does not settle within the 1000 s guard).
fn contact() -> ContactParams {
    let mut c = ContactParams::paper_default().with_stiffness_factor(40.0);
    c.gamma_n_per_s *= 40f64.sqrt();
    c.gamma_t_per_s *= 40f64.sqrt();
    c.steps_per_contact = 25.0;
    c
}

fn prepare_options() -> PrepareOptions {
    PrepareOptions {
        fill_energy_ratio: 1e-3,
        energy_ratio_threshold: 1e-6,
        verify_s: 5.0,
        check_every_s: 0.5,
        damping_per_s: 0.2,
        local_damping: 0.0,
        max_time_s: 1000.0,
    }
}

fn pull_options() -> PullOptions {
    PullOptions {
        unload_s: 20.0,
        unload_step_s: 0.05,
        hold_s: 5.0,
        start_over_bond: 1.0,
        efold_s: 20.0,
        step_s: 0.05,
        record_every_s: 0.5,
        onset_rise_over_d_min: 0.5,
        stop_rise_over_d_max: 2.0,
        max_time_s: 600.0,
    }
}

fn prepared(seed: u64) -> PondState {
    prepare(
        &spec(),
        seed,
        &contact(),
        &prepare_options(),
        None,
        &mut NoCheckpoints,
        &mut |_| {},
    )
    .unwrap()
}

#[test]
fn the_fill_lies_in_the_bowl_and_its_column_clear_of_the_boulder_and_overlaps_nothing() {
    let s = spec();
    let b = fill(&s, 1).unwrap();
    let want = (s.fill_packing * s.pond_volume_m3() / s.mean_grain_volume_m3()).ceil() as usize;
    assert_eq!(b.len() - 1, want);
    let rc = s.container_radius_m;
    for i in 1..b.len() {
        let (p, r) = (b.pos[i], b.radius[i]);
        let wall_gap = if p.z <= 0.0 {
            rc - p.length()
        } else {
            rc - p.x.hypot(p.y)
        };
        assert!(wall_gap >= r, "grain {i} at {p} crosses the container");
        assert!(
            p.length() - s.boulder_radius_m() >= r,
            "grain {i} overlaps the boulder"
        );
        for j in 1..i {
            assert!(
                (p - b.pos[j]).length() >= r + b.radius[j],
                "grains {j} and {i} overlap"
            );
        }
    }
    // The fill stands above the rim: the lattice packs less than the pond will.
    assert!(b.pos.iter().any(|p| p.z > 0.1));
}

#[test]
fn a_settled_pond_carries_the_boulder_at_its_equator_and_the_pull_takes_it_out() {
    let s = spec();
    let state = prepared(1);
    let r = &state.report;
    assert!(r.settled, "{}", r.reason);
    assert!(
        r.n_grains < r.n_filled,
        "the skim removed the fill above the rim"
    );
    // Half-immersed: the surface is at the equator to within a grain, and the boulder sank
    // into the pond by less than a grain.
    assert!(r.stats.highest_grain_top_m <= s.d_max_m);
    assert!(r.stats.boulder_z_m < 0.0 && r.stats.boulder_z_m > -s.d_max_m);
    // At rest the grains carry the boulder's weight (static equilibrium, 0.1 %).
    let w = s.boulder_weight_n();
    assert!(
        (r.stats.boulder_contact_force_z_n - w).abs() < 1e-3 * w,
        "{} N against {w} N",
        r.stats.boulder_contact_force_z_n
    );
    let p = pull(&state, &pull_options(), &mut |_| {}).unwrap();
    assert!(p.out, "{}", p.stop_reason);
    let onset = p.onset.expect("the boulder moved");
    assert!(onset.rise_m >= 0.5 * s.d_min_m && onset.t_s <= p.end_time_s);
    // The pull starts loaded: 0.5 s in, the raised cosine has taken 0.15 % of W off, and the
    // grains still push with the rest.
    let q = p.samples[0];
    assert!(q.delta_f_n < -0.99 * w && (q.regolith_tension_n - q.delta_f_n).abs() < 0.01 * w);
    assert!(p.max_tension_n.is_finite() && p.final_pos.iter().all(|x| x.is_finite()));
}

/// The pull's force accounting is the engine's: sampled every step, the boulder's momentum
/// changes by the velocity-Verlet impulse of the net force Δf − T,
/// M (v₁ − v₀) = dt/2 (F₀ + F₁), to round-off. A load or a weight counted wrongly breaks it by
/// a force of order W.
#[test]
fn the_regolith_tension_and_the_net_load_account_for_the_boulder_s_momentum() {
    let state = prepared(1);
    let mut o = pull_options();
    o.record_every_s = 1e-9; // every step
    o.max_time_s = 30.0; // through the unloading into the ramp
    let p = pull(&state, &o, &mut |_| {}).unwrap();
    let m = spec().boulder_mass_kg();
    let w = spec().boulder_weight_n();
    let dt = state.dt_s;
    assert!(p.samples.len() > 1000);
    for q in p.samples.windows(2) {
        let f = |x: &PullSample| x.delta_f_n - x.regolith_tension_n;
        let impulse = 0.5 * dt * (f(&q[0]) + f(&q[1]));
        let dp = m * (q[1].boulder_velocity_m_s - q[0].boulder_velocity_m_s);
        assert!(
            (dp - impulse).abs() < 1e-9 * w * dt,
            "t = {} s: Δp {dp:e}, impulse {impulse:e}",
            q[1].t_s
        );
    }
}

struct Keep<T> {
    saved: Vec<T>,
}

/// Keeps every checkpoint, through JSON as the pipeline stores them.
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

/// Resumed from a checkpoint of either phase (before and after the skim), the preparation ends
/// in exactly the state of the run that was not interrupted; so does a run on two threads.
#[test]
fn a_checkpoint_of_either_phase_and_the_thread_count_change_no_bit() {
    // One thread, saving checkpoints, against two threads without: both must give the same bits
    // (a saver that perturbed the run, or a thread-dependent sum, would each break it).
    let mut keep = Keep { saved: vec![] };
    let whole = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| {
            prepare(
                &spec(),
                2,
                &contact(),
                &prepare_options(),
                None,
                &mut keep,
                &mut |_| {},
            )
        })
        .unwrap();
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap()
        .install(|| prepared(2));
    assert_eq!(two, whole);
    for phase in [1u8, 2] {
        let cp = keep
            .saved
            .iter()
            .filter(|c| c.phase == phase)
            .nth(3)
            .expect("checkpoints of both phases")
            .clone();
        let resumed = prepare(
            &spec(),
            2,
            &contact(),
            &prepare_options(),
            Some(cp),
            &mut NoCheckpoints,
            &mut |_| {},
        )
        .unwrap();
        assert_eq!(resumed, whole, "resumed in phase {phase}");
    }
    let (p1, p2) = (
        pull(&whole, &pull_options(), &mut |_| {}).unwrap(),
        rayon::ThreadPoolBuilder::new()
            .num_threads(2)
            .build()
            .unwrap()
            .install(|| pull(&whole, &pull_options(), &mut |_| {}).unwrap()),
    );
    assert_eq!(p1, p2);
}

/// A pull resumed from one of its checkpoints ends in exactly the record of the pull that was
/// not interrupted; a checkpoint of other options is refused, not silently continued.
#[test]
fn a_pull_resumed_from_a_checkpoint_changes_no_bit() {
    let state = prepared(1);
    let o = pull_options();
    let whole = pull(&state, &o, &mut |_| {}).unwrap();
    let mut keep = Keep { saved: vec![] };
    let again = pull_resumable(&state, &o, None, &mut keep, &mut |_| {}).unwrap();
    assert_eq!(again, whole);
    assert!(keep.saved.len() > 10, "{} checkpoints", keep.saved.len());
    for k in [3, keep.saved.len() / 2, keep.saved.len() - 1] {
        let cp = keep.saved[k].clone();
        let resumed =
            pull_resumable(&state, &o, Some(cp), &mut NoCheckpoints, &mut |_| {}).unwrap();
        assert_eq!(resumed, whole, "resumed from checkpoint {k}");
    }
    let mut other = o.clone();
    other.efold_s *= 2.0;
    let e = pull_resumable(
        &state,
        &other,
        Some(keep.saved[3].clone()),
        &mut NoCheckpoints,
        &mut |_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("pond pull checkpoint"), "{e}");
}

#[test]
fn a_container_too_small_for_its_grains_is_refused_by_name() {
    let mut s = spec();
    s.container_radius_m = 0.6;
    let e = s.validate().unwrap_err().to_string();
    assert!(e.contains("container_radius_m"), "{e}");
}

/// A fill stopped by its time guard before it settles ends beside the cylinder (two walls); its
/// state says NOT settled, keeps the bowl's contact histories in the pull's one-wall numbering
/// and still rebuilds into a pull instead of indexing past the bowl's slots.
#[test]
fn a_fill_stopped_before_the_skim_says_so_and_its_state_still_pulls() {
    let o = PrepareOptions {
        max_time_s: 20.0,
        ..prepare_options()
    };
    let state = prepare(
        &spec(),
        1,
        &contact(),
        &o,
        None,
        &mut NoCheckpoints,
        &mut |_| {},
    )
    .unwrap();
    assert!(!state.report.settled, "{}", state.report.reason);
    assert_eq!(state.report.skim_time_s, 0.0, "stopped before the skim");
    let n = state.bodies.pos.len() as u32;
    assert!(!state.wall_shear.is_empty(), "grains touch the bowl");
    assert!(state.wall_shear.iter().all(|&(slot, _)| slot < n));
    let short = PullOptions {
        max_time_s: 1.0,
        ..pull_options()
    };
    pull(&state, &short, &mut |_| {}).unwrap();
}
