//! The pull (§4.1): nothing for 5 s, then equal and opposite axial forces on the boulders equal
//! to their mutual gravitational attraction, +10 % every 5 s, continuing after breakage.

use super::analysis::{elastic_stretch_limit_m, onset_threshold_m, CorrectionFactors};
use super::state::{sim_from_state, BridgeSimOf, SettledState};
use super::system::{BOTTOM, TOP};
use super::Progress;
use crate::error::{analysis, invalid, Result};
use crate::{Checkpoints, NoCheckpoints};
use glam::DVec3;
use rubble_dem::neighbor::separation;
use rubble_dem::{CohesionModel, ContactKind, ContactLaw, ExternalLoad, LinearHistory, Schedule};
use serde::{Deserialize, Serialize};
use std::io::Write;

/// Pull protocol and output cadence.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PullProtocol {
    /// No pull before this time \[s\] (paper: 5).
    pub hold_s: f64,
    /// Growth factor per step (paper: 1.1).
    pub factor: f64,
    /// Step length \[s\] (paper: 5).
    pub interval_s: f64,
    /// A [`PullSample`] every this many seconds.
    pub record_every_s: f64,
    /// "Clearly apart": the separation grew by more than this many d_max **and** no chain of
    /// touching bodies links the two boulders.
    pub stop_separation_diameters: f64,
    /// Time guard \[s\]; reaching it is reported (`apart = false`).
    pub max_time_s: f64,
    /// Extra contact-network snapshots at these times \[s\] (e.g. the paper's 110 s and 120 s).
    pub snapshot_times_s: Vec<f64>,
    /// How the steps grow: `compound` (× `factor` per step, the base) or `linear` (+ (factor − 1)
    /// of the first pull per step; the reading of "+10 % every 5 s" from the paper's own
    /// timing). Not serialised when compound, so every other pull keeps its bytes and key.
    #[serde(default, skip_serializing_if = "Ramp::is_compound")]
    pub ramp: Ramp,
    /// Strain onset for the automatic snapshots: separation change above
    /// max(`onset_noise_multiple` × RMS during the hold, floor), floor = max(`onset_floor_m`,
    /// [`super::analysis::elastic_stretch_limit_m`]) (same rule as [`super::summarize`]).
    pub onset_noise_multiple: f64,
    /// See `onset_noise_multiple` \[m\].
    pub onset_floor_m: f64,
}

/// How the pull's steps grow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Ramp {
    /// f0 · factor^n.
    #[default]
    Compound,
    /// f0 · (1 + (factor − 1) n).
    Linear,
}

impl Ramp {
    fn is_compound(&self) -> bool {
        *self == Ramp::Compound
    }
}

impl PullProtocol {
    /// The paper's protocol with a 0.5 s record cadence and a 2000 s guard.
    pub fn paper() -> Self {
        Self {
            hold_s: 5.0,
            factor: 1.1,
            interval_s: 5.0,
            record_every_s: 0.5,
            stop_separation_diameters: 2.0,
            max_time_s: 2000.0,
            snapshot_times_s: vec![],
            ramp: Ramp::Compound,
            onset_noise_multiple: 10.0,
            onset_floor_m: 1e-5,
        }
    }

    /// Quick profile: same loading, coarser records, shorter guard.
    pub fn quick() -> Self {
        Self {
            record_every_s: 1.0,
            max_time_s: 800.0,
            ..Self::paper()
        }
    }

    /// Check every value's range (the pipeline reports it at its config key).
    pub fn validate(&self) -> Result<()> {
        let pos = |n: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(invalid(n, v, "must be finite and > 0"))
            }
        };
        if !(self.hold_s >= 0.0 && self.hold_s.is_finite()) {
            return Err(invalid("hold_s", self.hold_s, "finite and >= 0 s"));
        }
        if !(self.factor > 1.0 && self.factor <= 10.0) {
            return Err(invalid(
                "factor",
                self.factor,
                "must be in (1, 10] (growth of the pull per interval; the paper's is 1.1)",
            ));
        }
        pos("interval_s", self.interval_s)?;
        pos("record_every_s", self.record_every_s)?;
        pos("stop_separation_diameters", self.stop_separation_diameters)?;
        pos("max_time_s", self.max_time_s)?;
        pos("onset_noise_multiple", self.onset_noise_multiple)?;
        pos("onset_floor_m", self.onset_floor_m)?;
        for &t in &self.snapshot_times_s {
            if !(t >= 0.0 && t.is_finite()) {
                return Err(invalid(
                    "snapshot_times_s",
                    t,
                    "every entry finite and >= 0 s",
                ));
            }
        }
        Ok(())
    }
}

/// One row of the pull time series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PullSample {
    /// Time since the pull phase began \[s\].
    pub t_s: f64,
    /// Applied pull on each boulder f_p \[N\].
    pub f_pull_n: f64,
    /// Gravitational pull on the top boulder from all other bodies, along −z, f_g \[N\].
    pub f_grav_n: f64,
    /// Δf = f_p − f_g \[N\].
    pub delta_f_n: f64,
    /// Tension the bridge exerts on the top boulder (−z component of its net contact force) \[N\].
    pub bridge_tension_n: f64,
    /// Boulder centre separation minus its value at the pull start \[m\].
    pub separation_change_m: f64,
    /// Grain–grain contacts in tension.
    pub gg_tension: u32,
    /// Grain–grain contacts in compression.
    pub gg_compression: u32,
    /// Grain–boulder contacts in tension.
    pub gb_tension: u32,
    /// Grain–boulder contacts in compression.
    pub gb_compression: u32,
    /// Mean |cos θ| between tensile grain–grain contact normals and the pull axis.
    pub gg_tension_mean_abs_cos: f64,
    /// Fraction of tensile grain–grain contacts within 60° of the axis (the paper's selection).
    pub gg_tension_cone_fraction: f64,
    /// Mean |cos θ| of the tensile grain–grain contacts within 60° of the axis.
    pub gg_tension_cone_mean_abs_cos: f64,
    /// Mean net tensile normal force of tensile grain–grain contacts (positive) \[N\].
    pub gg_mean_tension_n: f64,
    /// Coordination number C# = (2 N_gg + N_gb)/N_grains.
    pub coordination: f64,
    /// Kinetic energy of all bodies \[J\].
    pub kinetic_energy_j: f64,
    /// Whether a chain of touching bodies still links the two boulders.
    pub connected: bool,
}

/// One touching pair in a snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactForce {
    /// First body.
    pub i: u32,
    /// Second body.
    pub j: u32,
    /// Net normal force (positive compression, negative tension) \[N\].
    pub fn_n: f64,
}

/// The contact network at one instant (force-chain figure, VTK).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NetworkSnapshot {
    /// "pre_onset", "onset", "post_onset", "break", "final" or "t=…".
    pub label: String,
    /// Time since the pull began \[s\].
    pub t_s: f64,
    /// Positions of all bodies \[m\].
    pub pos: Vec<DVec3>,
    /// Touching pairs.
    pub contacts: Vec<ContactForce>,
}

impl NetworkSnapshot {
    /// Legacy-VTK polydata: one line per contact (drawn through the box if it crosses a periodic
    /// face), cell scalars `fn_n` and `tension` (1/0). Bodies as points with a `radius` scalar.
    pub fn write_vtk(&self, path: &std::path::Path, radius: &[f64]) -> std::io::Result<()> {
        let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
        self.write_vtk_to(&mut w, radius)?;
        w.flush()
    }

    /// As [`Self::write_vtk`], into any writer (the pipeline stores the bytes itself).
    pub fn write_vtk_to(&self, mut w: impl Write, radius: &[f64]) -> std::io::Result<()> {
        writeln!(
            w,
            "# vtk DataFile Version 3.0\n{} t={}\nASCII\nDATASET POLYDATA",
            self.label, self.t_s
        )?;
        writeln!(w, "POINTS {} double", self.pos.len())?;
        for p in &self.pos {
            writeln!(w, "{:e} {:e} {:e}", p.x, p.y, p.z)?;
        }
        let n = self.contacts.len();
        writeln!(w, "LINES {} {}", n, 3 * n)?;
        for c in &self.contacts {
            writeln!(w, "2 {} {}", c.i, c.j)?;
        }
        writeln!(
            w,
            "POINT_DATA {}\nSCALARS radius double 1\nLOOKUP_TABLE default",
            self.pos.len()
        )?;
        for r in radius {
            writeln!(w, "{r:e}")?;
        }
        writeln!(
            w,
            "CELL_DATA {n}\nSCALARS fn_n double 1\nLOOKUP_TABLE default"
        )?;
        for c in &self.contacts {
            writeln!(w, "{:e}", c.fn_n)?;
        }
        writeln!(w, "SCALARS tension int 1\nLOOKUP_TABLE default")?;
        for c in &self.contacts {
            writeln!(w, "{}", (c.fn_n < 0.0) as i32)?;
        }
        Ok(())
    }
}

/// Everything a pull produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PullRecord {
    /// C_s of this pull.
    pub cs: f64,
    /// Effective A_h C_s (0 for the non-cohesive control) \[N/m\].
    pub hamaker_effective_n_m: f64,
    /// Protocol used.
    pub protocol: PullProtocol,
    /// Time step \[s\].
    pub dt_s: f64,
    /// First pull magnitude: the boulders' mutual attraction at the pull start \[N\].
    pub f0_n: f64,
    /// Boulder centre separation at the pull start \[m\].
    pub d0_m: f64,
    /// Number of grains.
    pub n_grains: usize,
    /// Mean grain radius r̄ \[m\].
    pub mean_grain_radius_m: f64,
    /// Largest grain diameter \[m\].
    pub d_max_m: f64,
    /// Time series.
    pub samples: Vec<PullSample>,
    /// Contact-network snapshots.
    pub snapshots: Vec<NetworkSnapshot>,
    /// Radii of all bodies (for the snapshots) \[m\].
    pub radius: Vec<f64>,
    /// True if the boulders came clearly apart before the guard.
    pub apart: bool,
    /// Why the run ended.
    pub stop_reason: String,
    /// Simulated pull time \[s\].
    pub end_time_s: f64,
}

fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let p = parent[x as usize];
        parent[x as usize] = parent[p as usize];
        x = p;
    }
    x
}

/// Contact statistics of the current force evaluation.
fn sample<C: CohesionModel>(sim: &BridgeSimOf<C>, t_s: f64, f_pull: f64, d0: f64) -> PullSample {
    let b = &sim.bodies;
    let n = b.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let (mut ggt, mut ggc, mut gbt, mut gbc) = (0u32, 0u32, 0u32, 0u32);
    let (mut cos_sum, mut cone_n, mut cone_cos, mut ten_sum) = (0.0, 0u32, 0.0, 0.0);
    for pair in sim.contacts() {
        let (kind, i, j) = (pair.kind, pair.i, pair.j);
        let (ri, rj) = (find(&mut parent, i), find(&mut parent, j));
        if ri != rj {
            parent[ri.max(rj) as usize] = ri.min(rj);
        }
        let boulder = (i as usize) < 2 || (j as usize) < 2;
        let tension = kind == ContactKind::Tension;
        match (boulder, tension) {
            (false, true) => {
                ggt += 1;
                let d = separation(sim.pbc.as_ref(), b.pos[i as usize], b.pos[j as usize]);
                let c = d.z.abs() / d.length();
                cos_sum += c;
                if c >= 0.5 {
                    cone_n += 1;
                    cone_cos += c;
                }
                ten_sum += -pair.normal_force_n;
            }
            (false, false) => ggc += 1,
            (true, true) => gbt += 1,
            (true, false) => gbc += 1,
        }
    }
    let connected = find(&mut parent, BOTTOM as u32) == find(&mut parent, TOP as u32);
    let m_top = b.mass[TOP];
    let a_top = sim.gravity_acceleration(TOP);
    let f_grav = -m_top * a_top.z;
    let contact_z = b.force[TOP].z - m_top * a_top.z - f_pull;
    let div = |a: f64, k: u32| if k > 0 { a / k as f64 } else { 0.0 };
    PullSample {
        t_s,
        f_pull_n: f_pull,
        f_grav_n: f_grav,
        delta_f_n: f_pull - f_grav,
        bridge_tension_n: -contact_z,
        separation_change_m: (b.pos[TOP].z - b.pos[BOTTOM].z) - d0,
        gg_tension: ggt,
        gg_compression: ggc,
        gb_tension: gbt,
        gb_compression: gbc,
        gg_tension_mean_abs_cos: div(cos_sum, ggt),
        gg_tension_cone_fraction: div(cone_n as f64, ggt),
        gg_tension_cone_mean_abs_cos: div(cone_cos, cone_n),
        gg_mean_tension_n: div(ten_sum, ggt),
        coordination: (2.0 * (ggt + ggc) as f64 + (gbt + gbc) as f64) / (n - 2) as f64,
        kinetic_energy_j: sim.kinetic_energy(),
        connected,
    }
}

fn snapshot<C: CohesionModel>(sim: &BridgeSimOf<C>, label: String, t_s: f64) -> NetworkSnapshot {
    let contacts = sim
        .contacts()
        .map(|c| ContactForce {
            i: c.i,
            j: c.j,
            fn_n: c.normal_force_n,
        })
        .collect();
    NetworkSnapshot {
        label,
        t_s,
        pos: sim.bodies.pos.clone(),
        contacts,
    }
}

/// Pull a settled bridge apart with cohesion A_h × `cs` (0: the non-cohesive control), whatever
/// cohesion the packing was settled with.
///
/// Ends when the boulders are clearly apart (see [`PullProtocol::stop_separation_diameters`]),
/// when the upper boulder would come within 2 d_max of the lower one's periodic image (reported),
/// or at the time guard (reported, `apart = false`).
pub fn pull(
    settled: &SettledState,
    cs: f64,
    protocol: &PullProtocol,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<PullRecord> {
    pull_resumable(settled, cs, protocol, None, &mut NoCheckpoints, progress)
}

/// A pull stopped at one of its sample points (resumes to the same bits; the load is a function
/// of time and of the settled state, so it is rebuilt, not stored).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PullCheckpoint {
    pub cs: f64,
    pub protocol: PullProtocol,
    /// The settled state's step count and first boulder height: this checkpoint continues a pull
    /// of that packing.
    pub settled_steps: u64,
    pub d0_m: f64,
    pub sim: rubble_dem::SimState,
    pub samples: Vec<PullSample>,
    pub snapshots: Vec<NetworkSnapshot>,
    pub pending: Vec<(f64, String)>,
    pub last_boundary: NetworkSnapshot,
    pub next_boundary_s: f64,
    pub onset_seen: bool,
    pub broken_seen: bool,
}

/// [`pull`], resumed from `resume` and offering `checkpoints` a checkpoint at each sample point:
/// a slow-ramp pull runs for over an hour.
pub fn pull_resumable(
    settled: &SettledState,
    cs: f64,
    protocol: &PullProtocol,
    resume: Option<PullCheckpoint>,
    checkpoints: &mut dyn Checkpoints<PullCheckpoint>,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<PullRecord> {
    rubble_dem::on_pool_worker(|| {
        protocol.validate()?;
        if !(cs >= 0.0 && cs.is_finite()) {
            return Err(invalid("cs", cs, "finite and >= 0"));
        }
        // A pull without cohesion (the non-cohesive control) compiles no cohesion term.
        super::params::with_law!(settled.params, cs, 0.5 * settled.system.d_max_m, |law| {
            pull_from(law, settled, cs, protocol, resume, checkpoints, progress)
        })
    })
}

/// What `steps` steps of a run's own simulation cost on this machine, for the accuracy study's
/// same-run cost ratios: the pull's simulation rebuilt from `settled` (its contact law, gravity
/// mode and refresh, box and skin), stepped without the load. `min_steps` is rounded up to whole
/// grain-gravity refresh periods so a two-rate run pays its refreshes in proportion. Returns
/// (steps, wall seconds).
pub fn time_steps(settled: &SettledState, cs: f64, min_steps: u64) -> Result<(u64, f64)> {
    fn go<C: CohesionModel>(
        law: ContactLaw<LinearHistory, C>,
        settled: &SettledState,
        min_steps: u64,
    ) -> Result<(u64, f64)> {
        let mut sim = sim_from_state(settled, law)?;
        crate::time_whole_periods(&mut sim, settled.system.gravity.refresh_every, min_steps)
    }
    if !(cs >= 0.0 && cs.is_finite()) {
        return Err(invalid("cs", cs, "finite and >= 0"));
    }
    rubble_dem::on_pool_worker(|| {
        super::params::with_law!(settled.params, cs, 0.5 * settled.system.d_max_m, |law| {
            go(law, settled, min_steps)
        })
    })
}

/// Factors from one sample's contact statistics.
pub fn correction_factors(
    s: &PullSample,
    hamaker_effective_n_m: f64,
    mean_radius_m: f64,
) -> Result<CorrectionFactors> {
    if !(hamaker_effective_n_m > 0.0) {
        return Err(invalid(
            "hamaker_effective_n_m",
            hamaker_effective_n_m,
            "> 0 (factors are defined for cohesive runs only)",
        ));
    }
    let all = (s.gg_tension + s.gg_compression + s.gb_tension + s.gb_compression) as f64;
    if all == 0.0 {
        return Err(analysis("correction_factors", "no contacts in this sample"));
    }
    Ok(CorrectionFactors {
        tension_fraction: (s.gg_tension + s.gb_tension) as f64 / all,
        mean_abs_cos: s.gg_tension_mean_abs_cos,
        cone_mean_abs_cos: s.gg_tension_cone_mean_abs_cos,
        tension_force_ratio: s.gg_mean_tension_n / (0.5 * hamaker_effective_n_m * mean_radius_m),
        coordination: s.coordination,
    })
}

#[cfg(test)]
pub(crate) fn pull_on_worker<C: CohesionModel>(
    law: ContactLaw<LinearHistory, C>,
    settled: &SettledState,
    cs: f64,
    protocol: &PullProtocol,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<PullRecord> {
    pull_from(
        law,
        settled,
        cs,
        protocol,
        None,
        &mut NoCheckpoints,
        progress,
    )
}

#[allow(clippy::too_many_arguments)]
fn pull_from<C: CohesionModel>(
    law: ContactLaw<LinearHistory, C>,
    settled: &SettledState,
    cs: f64,
    protocol: &PullProtocol,
    resume: Option<PullCheckpoint>,
    checkpoints: &mut dyn Checkpoints<PullCheckpoint>,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<PullRecord> {
    let mut sim = sim_from_state(settled, law)?;
    let b = &sim.bodies;
    let d0 = b.pos[TOP].z - b.pos[BOTTOM].z;
    let f0 = rubble_gravity::G_SI * b.mass[TOP] * b.mass[BOTTOM] / (d0 * d0);
    let schedule = match protocol.ramp {
        Ramp::Compound => Schedule::SteppedGeometric {
            start_s: protocol.hold_s,
            f0,
            factor: protocol.factor,
            interval_s: protocol.interval_s,
        },
        Ramp::Linear => Schedule::SteppedLinear {
            start_s: protocol.hold_s,
            f0,
            increment: protocol.factor - 1.0,
            interval_s: protocol.interval_s,
        },
    };
    sim.terms.loads = vec![ExternalLoad {
        bodies: vec![TOP, BOTTOM],
        directions: vec![DVec3::Z, -DVec3::Z],
        schedule: schedule.clone(),
        t0_s: 0.0,
    }];
    sim.refresh();
    let d_max = settled.system.d_max_m;
    let onset_floor = protocol.onset_floor_m.max(elastic_stretch_limit_m(
        settled.system.layers,
        settled.params.hamaker_n_m * cs,
        0.5 * d_max,
        sim.law.normal.kn_n_m,
    ));
    let stop_sep = protocol.stop_separation_diameters * d_max;
    // Periodic image of the lower boulder: centre distance Lz − d must stay > 2R + 2 d_max.
    let image_limit =
        settled.system.box_m[2] - 2.0 * settled.system.boulder_radius_m - 2.0 * d_max - d0;
    let rec = ((protocol.record_every_s / sim.dt_s).round() as u64).max(1);
    let max_steps = (protocol.max_time_s / sim.dt_s).ceil() as u64;
    let mut samples = vec![sample(&sim, 0.0, 0.0, d0)];
    let mut snaps = vec![snapshot(&sim, "start".into(), 0.0)];
    let mut pending: Vec<(f64, String)> = protocol
        .snapshot_times_s
        .iter()
        .map(|&t| (t, format!("t={t}")))
        .collect();
    let mut last_boundary = snaps[0].clone();
    let mut next_boundary = protocol.hold_s;
    let mut onset_seen = false;
    let mut broken_seen = false;
    let settled_steps = sim.steps;
    if let Some(cp) = resume {
        let fits = cp.cs == cs
            && cp.protocol == *protocol
            && cp.settled_steps == settled_steps
            && cp.d0_m == d0
            && cp.sim.steps < settled_steps + max_steps;
        if !fits {
            return Err(invalid(
                "pull checkpoint",
                cp.sim.time_s,
                "a checkpoint of a pull of this packing with this C_s and protocol",
            ));
        }
        sim.restore_state(cp.sim)?;
        (samples, snaps, pending) = (cp.samples, cp.snapshots, cp.pending);
        (last_boundary, next_boundary) = (cp.last_boundary, cp.next_boundary_s);
        (onset_seen, broken_seen) = (cp.onset_seen, cp.broken_seen);
    }
    let (apart, reason) = loop {
        sim.run(rec)?;
        let t = sim.time_s;
        let fp = schedule.value(t);
        let s = sample(&sim, t, fp, d0);
        samples.push(s);
        if t + 1e-9 >= next_boundary {
            last_boundary = snapshot(&sim, "pre_onset".into(), t);
            next_boundary += protocol.interval_s;
        }
        if !onset_seen && t > protocol.hold_s {
            let hold: Vec<f64> = samples
                .iter()
                .filter(|x| x.t_s <= protocol.hold_s)
                .map(|x| x.separation_change_m)
                .collect();
            let thr = onset_threshold_m(&hold, protocol.onset_noise_multiple, onset_floor);
            if s.separation_change_m > thr {
                onset_seen = true;
                snaps.push(last_boundary.clone());
                snaps.push(snapshot(&sim, "onset".into(), t));
                pending.push((t + protocol.interval_s, "post_onset".into()));
            }
        }
        if !broken_seen && !s.connected {
            broken_seen = true;
            snaps.push(snapshot(&sim, "break".into(), t));
        }
        pending.retain(|(tp, label)| {
            if t + 1e-9 >= *tp {
                snaps.push(snapshot(&sim, label.clone(), t));
                false
            } else {
                true
            }
        });
        progress(Progress {
            stage: "pull",
            time_s: t,
            fraction: sim.steps as f64 / max_steps as f64,
            value: s.separation_change_m,
        });
        if s.separation_change_m > stop_sep && !s.connected {
            break (
                true,
                "boulders apart (separation and no contact path)".to_string(),
            );
        }
        if s.separation_change_m > image_limit {
            // "Apart" needs the contact path gone too: a bridge stretched to the image limit but
            // still connected has necked, not broken.
            let apart = s.separation_change_m > stop_sep && !s.connected;
            break (
                apart,
                if apart {
                    "separation at the periodic-image limit".to_string()
                } else {
                    "separation at the periodic-image limit, still connected (NOT apart)"
                        .to_string()
                },
            );
        }
        if sim.steps >= max_steps {
            break (false, "max time reached (NOT apart)".to_string());
        }
        // Only between samples that go on: the state saved is one the loop continues from.
        if checkpoints.due() {
            checkpoints.save(&PullCheckpoint {
                cs,
                protocol: protocol.clone(),
                settled_steps,
                d0_m: d0,
                sim: sim.save_state(),
                samples: samples.clone(),
                snapshots: snaps.clone(),
                pending: pending.clone(),
                last_boundary: last_boundary.clone(),
                next_boundary_s: next_boundary,
                onset_seen,
                broken_seen,
            })?;
        }
    };
    snaps.push(snapshot(&sim, "final".into(), sim.time_s));
    Ok(PullRecord {
        cs,
        hamaker_effective_n_m: settled.params.hamaker_n_m * cs,
        protocol: protocol.clone(),
        dt_s: sim.dt_s,
        f0_n: f0,
        d0_m: d0,
        n_grains: settled.n_grains(),
        mean_grain_radius_m: settled.mean_grain_radius_m(),
        d_max_m: d_max,
        samples,
        snapshots: snaps,
        radius: settled.bodies.radius.clone(),
        apart,
        stop_reason: reason,
        end_time_s: sim.time_s,
    })
}
