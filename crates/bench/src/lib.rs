//! `rubble bench`: the engine on the LAMMPS granular-bridge scene of `shared/bench/` (5000
//! spheres from `lattice_init.data`, two fixed 1 m boulders, central harmonic pull, model A =
//! `pair gran/hooke/history`), timed at explicit rayon thread counts, optionally back to back
//! with the LAMMPS peer (`lmp`, `mpirun -np 2`) so that the ratio engine ÷ LAMMPS is measured on
//! the same machine in the same invocation (absolute rates drift 5–15 % between runs).
//!
//! Also home of the scene helpers shared with the LAMMPS cross-check test
//! (`tests/lammps_crosscheck.rs`): [`model_a_law`], [`bodies_from_lammps`], [`bridge_walls`],
//! [`central_pull`].

use glam::DVec3;
use rubble_dem::bodies::{Bodies, Constraint};
use rubble_dem::contact::{
    Adhesion, CohesionModel, ContactLaw, FrictionCap, LinearHistory, NoCohesion,
    NormalSpringDashpot, VanDerWaals,
};
use rubble_dem::error::{invalid, io_err, DemError, Result};
use rubble_dem::gravity::{GravityMode, GravityTerm};
use rubble_dem::io::{read_lammps_data, write_lammps_data, LammpsData};
use rubble_dem::neighbor::PeriodicBox;
use rubble_dem::sim::{BodyTerms, Simulation};
use rubble_dem::terms::CentralHarmonic;
use rubble_dem::walls::{Wall, WallShape};
use std::fmt;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// Time step of the bench scene \[s\] (`in.bridge.lmp`: t_c/58 of the stiffest pair).
pub const BENCH_DT_S: f64 = 2.0e-3;
/// Neighbour skin of the bench scene \[m\] (`neighbor 0.003 bin`).
pub const BENCH_SKIN_M: f64 = 0.003;
/// Strength of the central pull, F = 2 geps ρ \[J/m²\] (`in.bridge.lmp` default).
pub const BENCH_GEPS_J_M2: f64 = 5.0e-5;
/// Centre of the bridge (and of the central pull) \[m\].
pub const BRIDGE_CENTRE: DVec3 = DVec3::new(0.75, 0.75, 1.25);
/// Boulder centres of the bench scene \[m\] (surfaces 0.30 m apart).
pub const BOULDER_CENTRES: [DVec3; 2] =
    [DVec3::new(0.75, 0.75, 0.60), DVec3::new(0.75, 0.75, 1.90)];
/// Boulder radius \[m\].
pub const BOULDER_RADIUS_M: f64 = 0.5;

/// Model A of `contact_model.inc`: k_n = 5 N/m, k_t = 2/7 k_n, γ_n = 10 1/s, γ_t = 5 1/s, μ = 0.6
/// (LAMMPS `gran/hooke/history 5 NULL 10 5 0.6 1`).
pub fn model_a_law() -> ContactLaw<LinearHistory, NoCohesion> {
    let kn = 5.0;
    ContactLaw {
        normal: NormalSpringDashpot {
            kn_n_m: kn,
            gamma_n_per_s: 10.0,
        },
        tangential: LinearHistory {
            kt_n_m: 2.0 / 7.0 * kn,
            gamma_t_per_s: 5.0,
            mu: 0.6,
        },
        cohesion: NoCohesion,
    }
}

/// Bodies from a LAMMPS `atom_style sphere` data file, in id order, with LAMMPS's own mass
/// expression `ρ · (4π/3 · r·r·r)` (`AtomVecSphere::data_atom_post`) and r = 0.5 d, so that a
/// cross-check starts from bit-identical masses (a different rounding order would seed the
/// chaotic divergence with one ulp for no physical reason).
pub fn bodies_from_lammps(data: &LammpsData) -> Bodies {
    let mut b = Bodies::new();
    for a in &data.atoms {
        let r = 0.5 * a.diameter_m;
        let mass = a.density_kg_m3 * (4.0 * std::f64::consts::PI / 3.0 * r * r * r);
        let i = b.push_with_mass(a.pos, a.vel, r, mass, 0, 0, Constraint::Free);
        b.omega[i] = a.omega;
    }
    b
}

/// Fixed spherical boulders as granular walls (LAMMPS `wall/gran/region` on
/// `region sphere … side out`), non-cohesive.
pub fn bridge_walls(centres: &[DVec3], radius_m: f64) -> Vec<Wall> {
    centres
        .iter()
        .map(|&centre| Wall {
            shape: WallShape::SphereOutside { centre, radius_m },
            cohesive: false,
            material: None,
        })
        .collect()
}

/// The bench's stand-in for self-gravity: `fix wall/region <sphere R = 1 m side in> harmonic
/// geps 1.0 1.0`, i.e. F = 2 geps ρ toward `centre`.
pub fn central_pull(centre: DVec3, geps_j_m2: f64) -> CentralHarmonic {
    CentralHarmonic {
        centre,
        radius_m: 1.0,
        cutoff_m: 1.0,
        epsilon_j_m2: geps_j_m2,
    }
}

/// Fully periodic box of a LAMMPS data file (`boundary p p p`).
pub fn periodic_box(data: &LammpsData) -> PeriodicBox {
    PeriodicBox {
        lo: data.lo,
        hi: data.hi,
        periodic: [true; 3],
    }
}

/// What to time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum BenchCase {
    /// Contacts only, from the HCP lattice (contacts forming) — LAMMPS `settle_A`.
    Settling,
    /// Contacts only, on the pile left by the settling run — LAMMPS `settled_A`.
    Settled,
    /// The settled pile with the van der Waals cohesion slot declared (the paper's A_h, C_s = 1,
    /// adhesive friction cap): what the cohesion term costs beside `settled` (no LAMMPS peer).
    SettledCohesive,
    /// Settled pile + exact direct N² self-gravity every step — LAMMPS `gravfull` / `grav`.
    GravityDirect,
    /// Settled pile + Barnes–Hut self-gravity, θ = 0.5.
    GravityTree,
    /// Settled pile + direct N² self-gravity refreshed every 10 steps.
    GravityDirectRefresh10,
}

impl BenchCase {
    /// All cases, in report order.
    pub const ALL: [BenchCase; 6] = [
        BenchCase::Settling,
        BenchCase::Settled,
        BenchCase::SettledCohesive,
        BenchCase::GravityDirect,
        BenchCase::GravityTree,
        BenchCase::GravityDirectRefresh10,
    ];

    /// Short name used on the command line and in the table.
    pub fn name(self) -> &'static str {
        match self {
            BenchCase::Settling => "settling",
            BenchCase::Settled => "settled",
            BenchCase::SettledCohesive => "settled-vdw",
            BenchCase::GravityDirect => "grav-direct",
            BenchCase::GravityTree => "grav-tree",
            BenchCase::GravityDirectRefresh10 => "grav-direct-k10",
        }
    }

    /// Parse a [`Self::name`].
    pub fn parse(s: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| {
                invalid(
                    "bench case",
                    s,
                    "one of settling, settled, settled-vdw, grav-direct, grav-tree, grav-direct-k10",
                )
            })
    }

    fn gravity(self) -> Option<(GravityMode, u32)> {
        match self {
            BenchCase::Settling | BenchCase::Settled | BenchCase::SettledCohesive => None,
            BenchCase::GravityDirect => Some((GravityMode::Direct, 1)),
            BenchCase::GravityTree => Some((
                GravityMode::Tree {
                    theta: 0.5,
                    leaf_size: 16,
                },
                1,
            )),
            BenchCase::GravityDirectRefresh10 => Some((GravityMode::Direct, 10)),
        }
    }
}

/// Whether to run the LAMMPS peer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PeerMode {
    /// Run it when `lmp` is on PATH.
    Auto,
    /// Never.
    Never,
    /// Run it; fail if `lmp` is missing.
    Require,
}

/// Options of [`run_bench`].
#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    /// Timed steps of the contact-only cases (and of the settling run that makes the pile).
    pub steps: u64,
    /// Timed steps of each gravity case (N² gravity is ~1000× a contact step).
    pub gravity_steps: u64,
    /// Rayon thread counts (LAMMPS: MPI ranks).
    pub threads: Vec<usize>,
    /// Timed runs of each (case, threads), engine and LAMMPS alternating, so both see the same
    /// load on a shared machine; rows report the medians and the spread.
    pub repeats: usize,
    /// Cases to time.
    pub cases: Vec<BenchCase>,
    /// LAMMPS peer.
    pub lammps: PeerMode,
    /// Folder with `lammps/in.bridge.lmp`, `lammps/lattice_init.data`, … (`shared/bench`).
    pub shared_bench_dir: PathBuf,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            steps: 20_000,
            gravity_steps: 200,
            threads: vec![1, 2],
            repeats: 3,
            cases: BenchCase::ALL.to_vec(),
            lammps: PeerMode::Auto,
            shared_bench_dir: PathBuf::from("../shared/bench"),
        }
    }
}

impl BenchOptions {
    /// Check ranges.
    pub fn validate(&self) -> Result<()> {
        if self.steps == 0 {
            return Err(invalid("steps", 0, "integer >= 1"));
        }
        if self.gravity_steps == 0 {
            return Err(invalid("gravity_steps", 0, "integer >= 1"));
        }
        if self.threads.is_empty() || self.threads.iter().any(|&t| t == 0 || t > 1024) {
            return Err(invalid(
                "threads",
                format!("{:?}", self.threads),
                "non-empty list of integers in 1..=1024",
            ));
        }
        if self.cases.is_empty() {
            return Err(invalid("cases", "[]", "at least one case"));
        }
        if self.repeats == 0 || self.repeats > 100 {
            return Err(invalid("repeats", self.repeats, "integer in 1..=100"));
        }
        Ok(())
    }
}

/// Progress of a running benchmark, for a CLI bar.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchProgress {
    /// What is running, e.g. "engine settling, 2 threads" or "lammps settled, 2 ranks".
    pub stage: String,
    /// Stages finished so far.
    pub done: usize,
    /// Stages in total.
    pub total: usize,
}

/// One measurement of the LAMMPS peer.
#[derive(Debug, Clone, PartialEq)]
pub struct PeerResult {
    /// LAMMPS "Loop time" \[s\].
    pub loop_s: f64,
    /// Steps of that loop.
    pub steps: u64,
    /// Particle-steps/s (or pairs/s for the gravity-alone row).
    pub rate: f64,
}

/// One row of the report.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchRow {
    /// Case.
    pub case: BenchCase,
    /// Rayon threads (engine) = MPI ranks (LAMMPS).
    pub threads: usize,
    /// Timed steps.
    pub steps: u64,
    /// Engine wall time of the timed steps \[s\], the median run.
    pub engine_s: f64,
    /// Engine particle-steps/s of the median run.
    pub engine_particle_steps_per_s: f64,
    /// Engine particle-steps/s of every run, in run order.
    pub engine_rates: Vec<f64>,
    /// LAMMPS particle-steps/s of every run, in run order (alternating with the engine's).
    pub lammps_rates: Vec<f64>,
    /// Engine N² pair interactions/s (direct gravity cases: N(N−1)/2 per refresh).
    pub engine_pairs_per_s: Option<f64>,
    /// Mean coordination number (2 × body–body contacts / N) at the end.
    pub coordination: f64,
    /// LAMMPS peer (same case, same steps, as many MPI ranks as threads), its median run.
    pub lammps: Option<PeerResult>,
}

/// The median (the mean of the middle two for an even count); NaN for none.
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.total_cmp(b));
    match s.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => s[n / 2],
        n => 0.5 * (s[n / 2 - 1] + s[n / 2]),
    }
}

/// Half the range over the median, in percent ("±x %"); "-" for fewer than two runs.
pub fn spread_pct(v: &[f64]) -> String {
    if v.len() < 2 {
        return "-".into();
    }
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    format!("±{:.0}%", 50.0 * (hi - lo) / median(v))
}

/// The run whose rate is the median (the lower middle one for an even count).
fn median_run(runs: Vec<PeerResult>) -> Option<PeerResult> {
    let mut runs = runs;
    runs.sort_by(|a, b| a.rate.total_cmp(&b.rate));
    let k = runs.len().saturating_sub(1) / 2;
    runs.into_iter().nth(k)
}

impl BenchRow {
    /// Median engine ÷ median LAMMPS particle-steps/s (> 1: engine faster).
    pub fn ratio(&self) -> Option<f64> {
        if self.lammps_rates.is_empty() {
            return None;
        }
        Some(median(&self.engine_rates) / median(&self.lammps_rates))
    }
}

/// Gravity alone (no contacts), engine direct N² vs LAMMPS `coul/cut` emulation, pairs/s.
#[derive(Debug, Clone, PartialEq)]
pub struct GravityAloneRow {
    /// Threads / ranks.
    pub threads: usize,
    /// Evaluations timed.
    pub evaluations: u64,
    /// Engine N(N−1)/2 pair interactions/s, the median run.
    pub engine_pairs_per_s: f64,
    /// Engine pairs/s of every run.
    pub engine_rates: Vec<f64>,
    /// LAMMPS pairs/s of every run.
    pub lammps_rates: Vec<f64>,
    /// LAMMPS (`in.gravity.lmp -var mode gravonly`), pairs/s.
    pub lammps: Option<PeerResult>,
}

/// Result of [`run_bench`].
#[derive(Debug, Clone, PartialEq)]
pub struct BenchReport {
    /// Bodies (spheres).
    pub n_bodies: usize,
    /// Rows in (case, threads) order.
    pub rows: Vec<BenchRow>,
    /// Gravity-alone rows (when a direct gravity case was selected).
    pub gravity_alone: Vec<GravityAloneRow>,
    /// LAMMPS version line, or why the peer did not run.
    pub lammps_note: String,
    /// Rayon/CPU notes (logical CPUs seen).
    pub cpus: usize,
    /// Timed runs per (case, threads) and side.
    pub repeats: usize,
}

fn sci(x: f64) -> String {
    format!("{x:.3e}")
}

impl fmt::Display for BenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "rubble bench: LAMMPS granular-bridge scene, {} spheres, dt = {} s, skin = {} m, {} CPUs",
            self.n_bodies, BENCH_DT_S, BENCH_SKIN_M, self.cpus
        )?;
        writeln!(f, "LAMMPS peer: {}", self.lammps_note)?;
        writeln!(
            f,
            "{:<16} {:>3} {:>6} {:>9} {:>14} {:>6} {:>14} {:>7} {:>14} {:>6} {:>8}",
            "case",
            "thr",
            "steps",
            "engine s",
            "part-steps/s",
            "spread",
            "N2 pairs/s*",
            "Z",
            "LAMMPS p-s/s",
            "spread",
            "ratio"
        )?;
        for r in &self.rows {
            writeln!(
                f,
                "{:<16} {:>3} {:>6} {:>9.3} {:>14} {:>6} {:>14} {:>7.3} {:>14} {:>6} {:>8}",
                r.case.name(),
                r.threads,
                r.steps,
                r.engine_s,
                sci(median(&r.engine_rates)),
                spread_pct(&r.engine_rates),
                r.engine_pairs_per_s.map(sci).unwrap_or_else(|| "-".into()),
                r.coordination,
                if r.lammps_rates.is_empty() {
                    "-".into()
                } else {
                    sci(median(&r.lammps_rates))
                },
                spread_pct(&r.lammps_rates),
                r.ratio()
                    .map(|x| format!("{x:.2}"))
                    .unwrap_or_else(|| "-".into()),
            )?;
        }
        writeln!(
            f,
            "ratio = median engine / median LAMMPS at equal threads = MPI ranks over {} alternating \
             runs each (spread: half the range over the median); Z = 2 contacts / N at the end; \
             * N(N-1)/2 gravity pairs per refresh over the whole step time (contacts included)",
            self.repeats
        )?;
        // What each declared term costs: the time per step of each case over `settled` (contacts
        // only, the same pile) at the same thread count, from this one invocation.
        let per_step = |c: BenchCase, t: usize| {
            self.rows
                .iter()
                .find(|r| r.case == c && r.threads == t)
                .map(|r| r.engine_s / r.steps as f64)
        };
        let threads: Vec<usize> = {
            let mut t: Vec<usize> = self.rows.iter().map(|r| r.threads).collect();
            t.sort();
            t.dedup();
            t
        };
        let costed: Vec<BenchCase> = BenchCase::ALL
            .into_iter()
            .filter(|&c| c != BenchCase::Settling && c != BenchCase::Settled)
            .filter(|&c| self.rows.iter().any(|r| r.case == c))
            .collect();
        if self.rows.iter().any(|r| r.case == BenchCase::Settled) && !costed.is_empty() {
            writeln!(f, "cost per step of each added term, relative to `settled` (contacts only) at the same threads:")?;
            for c in costed {
                let cells: Vec<String> = threads
                    .iter()
                    .map(
                        |&t| match (per_step(c, t), per_step(BenchCase::Settled, t)) {
                            (Some(a), Some(b)) => format!("{t} thr: {:.2}x", a / b),
                            _ => format!("{t} thr: -"),
                        },
                    )
                    .collect();
                writeln!(f, "  {:<16} {}", c.name(), cells.join("   "))?;
            }
        }
        if !self.gravity_alone.is_empty() {
            writeln!(
                f,
                "gravity alone (direct N^2, N(N-1)/2 pairs per evaluation):"
            )?;
            writeln!(
                f,
                "{:<16} {:>3} {:>6} {:>14} {:>6} {:>14} {:>6} {:>8}",
                "", "thr", "evals", "engine pairs/s", "spread", "LAMMPS pairs/s", "spread", "ratio"
            )?;
            for g in &self.gravity_alone {
                writeln!(
                    f,
                    "{:<16} {:>3} {:>6} {:>14} {:>6} {:>14} {:>6} {:>8}",
                    "grav-alone",
                    g.threads,
                    g.evaluations,
                    sci(g.engine_pairs_per_s),
                    spread_pct(&g.engine_rates),
                    g.lammps
                        .as_ref()
                        .map(|p| sci(p.rate))
                        .unwrap_or_else(|| "-".into()),
                    spread_pct(&g.lammps_rates),
                    g.lammps
                        .as_ref()
                        .map(|p| format!("{:.2}", g.engine_pairs_per_s / p.rate))
                        .unwrap_or_else(|| "-".into()),
                )?;
            }
        }
        Ok(())
    }
}

/// Model A with the paper's van der Waals cohesion (A_h = 0.036 N/m, C_s = 1) and the
/// adhesive friction cap: the bridges' cohesive law on the bench's stiffness.
pub fn model_a_cohesive_law() -> ContactLaw<LinearHistory, Adhesion<VanDerWaals>> {
    let a = model_a_law();
    ContactLaw {
        normal: a.normal,
        tangential: a.tangential,
        cohesion: Adhesion {
            model: VanDerWaals {
                hamaker_n_m: 0.036,
                scale: 1.0,
            },
            friction_cap: FrictionCap::AdhesiveNet,
        },
    }
}

/// The bench scene with contact law `law`, built from a LAMMPS data file (lattice or pile).
fn bench_simulation_with<C: CohesionModel>(
    data: &LammpsData,
    gravity: Option<(GravityMode, u32)>,
    law: ContactLaw<LinearHistory, C>,
) -> Result<Simulation<LinearHistory, C>> {
    let bodies = bodies_from_lammps(data);
    let mut terms = BodyTerms {
        harmonic: vec![central_pull(BRIDGE_CENTRE, BENCH_GEPS_J_M2)],
        ..Default::default()
    };
    if let Some((mode, k)) = gravity {
        let mut g = GravityTerm::all_pairs(&bodies, rubble_gravity::G_SI, mode);
        g.refresh_every = k;
        g.validate()?;
        terms.gravity = Some(g);
    }
    Simulation::builder(bodies, law)
        .walls(bridge_walls(&BOULDER_CENTRES, BOULDER_RADIUS_M))
        .terms(terms)
        .periodic(periodic_box(data))
        .dt_s(BENCH_DT_S)
        .skin_m(BENCH_SKIN_M)
        .build()
}

/// The bench scene with model A (no cohesion slot).
fn bench_simulation(
    data: &LammpsData,
    gravity: Option<(GravityMode, u32)>,
) -> Result<Simulation<LinearHistory, NoCohesion>> {
    bench_simulation_with(data, gravity, model_a_law())
}

/// Pile as a LAMMPS data set (what LAMMPS's `read_data settled_A.data` would see).
fn to_lammps_data(bodies: &Bodies, like: &LammpsData) -> LammpsData {
    use rubble_dem::io::LammpsAtom;
    LammpsData {
        lo: like.lo,
        hi: like.hi,
        atoms: (0..bodies.len())
            .map(|i| LammpsAtom {
                id: like.atoms[i].id,
                atom_type: 1,
                diameter_m: like.atoms[i].diameter_m,
                density_kg_m3: like.atoms[i].density_kg_m3,
                pos: bodies.pos[i],
                vel: bodies.vel[i],
                omega: bodies.omega[i],
            })
            .collect(),
    }
}

fn pool(threads: usize) -> Result<rayon::ThreadPool> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| invalid("threads", threads, &format!("rayon pool failed: {e}")))
}

fn coordination<C: CohesionModel>(sim: &Simulation<LinearHistory, C>) -> f64 {
    let c = sim.contact_counts();
    2.0 * (c.compression + c.tension) as f64 / sim.bodies.len() as f64
}

/// Runs `steps` timed steps; wall seconds and the coordination at the end.
fn timed<C: CohesionModel>(
    mut sim: Simulation<LinearHistory, C>,
    steps: u64,
) -> Result<(f64, f64)> {
    let t0 = Instant::now();
    sim.run(steps)?;
    Ok((t0.elapsed().as_secs_f64(), coordination(&sim)))
}

fn pairs(n: usize) -> f64 {
    let n = n as f64;
    0.5 * n * (n - 1.0)
}

/// Run the benchmark. `progress` is told each stage before it starts.
pub fn run_bench(
    opts: &BenchOptions,
    progress: &mut dyn FnMut(BenchProgress),
) -> Result<BenchReport> {
    opts.validate()?;
    let lammps_dir = opts.shared_bench_dir.join("lammps");
    let lattice_path = lammps_dir.join("lattice_init.data");
    let lattice = read_lammps_data(&lattice_path)?;
    let n = lattice.atoms.len();
    let mut cases = opts.cases.clone();
    cases.sort();
    cases.dedup();
    let peer = match opts.lammps {
        PeerMode::Never => None,
        PeerMode::Auto | PeerMode::Require => match Lammps::find(&lammps_dir) {
            Ok(p) => Some(p),
            Err(e) if opts.lammps == PeerMode::Require => return Err(e),
            Err(_) => None,
        },
    };
    let need_pile = cases.iter().any(|&c| c != BenchCase::Settling);
    let settling = cases.contains(&BenchCase::Settling);
    let direct = cases.contains(&BenchCase::GravityDirect);
    let nt = opts.threads.len();
    let reps = opts.repeats;
    let engine_stages =
        (cases.len() * nt + usize::from(direct) * nt) * reps + usize::from(need_pile && !settling);
    let peer_stages = if peer.is_some() {
        (usize::from(settling)
            + usize::from(cases.contains(&BenchCase::Settled))
            + 2 * usize::from(direct))
            * nt
            * reps
    } else {
        0
    };
    let total = engine_stages + peer_stages;
    let mut done = 0usize;
    let mut tell = |stage: String, done: &mut usize| {
        progress(BenchProgress {
            stage,
            done: *done,
            total,
        });
        *done += 1;
    };
    // The peer runs right after the engine at each (case, threads), so both see the same load
    // on a shared machine.
    let work = match &peer {
        Some(p) => {
            let w = tempfile_dir()?;
            p.stage(w.path())?;
            Some(w)
        }
        None => None,
    };
    let wpath = work.as_ref().map(|w| w.path().to_path_buf());
    let peer_run = |t: usize, args: &[&str], steps: u64| -> Result<Option<PeerResult>> {
        match (&peer, &wpath) {
            (Some(p), Some(w)) => p.run(w, t, args, steps, n).map(Some),
            _ => Ok(None),
        }
    };
    const SETTLING: [&str; 5] = ["-in", "in.bridge.lmp", "-var", "model", "A"];
    const SETTLED: [&str; 8] = [
        "-in",
        "in.bridge.lmp",
        "-var",
        "model",
        "A",
        "-var",
        "init",
        "settled_engine.data",
    ];
    const GRAV_FULL: [&str; 8] = [
        "-in",
        "in.gravity.lmp",
        "-var",
        "mode",
        "full",
        "-var",
        "data",
        "settled_engine_hybrid.data",
    ];
    const GRAV_ONLY: [&str; 8] = [
        "-in",
        "in.gravity.lmp",
        "-var",
        "mode",
        "gravonly",
        "-var",
        "data",
        "settled_engine_hybrid.data",
    ];
    let who = |t: usize| {
        if peer.is_some() {
            format!("{t} threads / ranks")
        } else {
            format!("{t} threads")
        }
    };

    let mut rows: Vec<BenchRow> = Vec::new();
    let mut pile: Option<LammpsData> = None;
    if settling {
        for &t in &opts.threads {
            let (mut secs, mut peer_runs, mut last) = (Vec::new(), Vec::new(), None);
            for k in 1..=reps {
                tell(
                    format!("settling, {}, run {k} of {reps}", who(t)),
                    &mut done,
                );
                let (s, z, bodies) = pool(t)?.install(|| -> Result<(f64, f64, Bodies)> {
                    let mut sim = bench_simulation(&lattice, None)?;
                    let t0 = Instant::now();
                    sim.run(opts.steps)?;
                    Ok((t0.elapsed().as_secs_f64(), coordination(&sim), sim.bodies))
                })?;
                secs.push(s);
                if peer.is_some() {
                    tell(
                        format!("lammps settling, {t} ranks, run {k} of {reps}"),
                        &mut done,
                    );
                    peer_runs.extend(peer_run(t, &SETTLING, opts.steps)?);
                }
                last = Some((z, bodies));
            }
            let (z, bodies) = last.expect("at least one run");
            rows.push(row_of(
                BenchCase::Settling,
                t,
                opts.steps,
                n,
                &secs,
                None,
                z,
                peer_runs,
            ));
            // Deterministic for any thread count: every run leaves the same pile.
            pile.get_or_insert_with(|| to_lammps_data(&bodies, &lattice));
        }
    } else if need_pile {
        tell("settling the pile (untimed)".into(), &mut done);
        let bodies = pool(opts.threads[0])?.install(|| -> Result<Bodies> {
            let mut sim = bench_simulation(&lattice, None)?;
            sim.run(opts.steps)?;
            Ok(sim.bodies)
        })?;
        pile = Some(to_lammps_data(&bodies, &lattice));
    }
    if let (Some(w), Some(pile)) = (&wpath, &pile) {
        // The engine's pile, so both settled runs start from the same state.
        write_pile(&w.join("settled_engine.data"), pile)?;
        write_hybrid(
            &w.join("settled_engine.data"),
            &w.join("settled_engine_hybrid.data"),
        )?;
    }
    for &case in cases.iter().filter(|&&c| c != BenchCase::Settling) {
        let pile = pile.as_ref().expect("pile settled above");
        let steps = if case.gravity().is_some() {
            opts.gravity_steps
        } else {
            opts.steps
        };
        for &t in &opts.threads {
            let (mut secs, mut peer_runs, mut z) = (Vec::new(), Vec::new(), 0.0);
            for k in 1..=reps {
                tell(
                    format!("{}, {}, run {k} of {reps}", case.name(), who(t)),
                    &mut done,
                );
                let (s, zk) = pool(t)?.install(|| -> Result<(f64, f64)> {
                    if case == BenchCase::SettledCohesive {
                        timed(
                            bench_simulation_with(pile, None, model_a_cohesive_law())?,
                            steps,
                        )
                    } else {
                        timed(bench_simulation(pile, case.gravity())?, steps)
                    }
                })?;
                secs.push(s);
                z = zk;
                let peer_args: Option<(&[&str], &str)> = match case {
                    BenchCase::Settled => Some((&SETTLED, "settled")),
                    BenchCase::GravityDirect => Some((&GRAV_FULL, "contacts + N^2 gravity")),
                    _ => None,
                };
                if let (Some(_), Some((args, what))) = (&peer, peer_args) {
                    tell(
                        format!("lammps {what}, {t} ranks, run {k} of {reps}"),
                        &mut done,
                    );
                    peer_runs.extend(peer_run(t, args, steps)?);
                }
            }
            // The setup evaluation is untimed; the timed steps refresh at steps k, 2k, ...
            let refreshes = match case.gravity() {
                Some((GravityMode::Direct, k)) => Some((steps / k as u64) as f64),
                _ => None,
            };
            rows.push(row_of(case, t, steps, n, &secs, refreshes, z, peer_runs));
        }
    }
    let mut gravity_alone = Vec::new();
    if direct {
        let pile = pile.as_ref().expect("pile settled above");
        let bodies = bodies_from_lammps(pile);
        let g = GravityTerm::all_pairs(&bodies, rubble_gravity::G_SI, GravityMode::Direct);
        for &t in &opts.threads {
            let (mut rates, mut peer_runs) = (Vec::new(), Vec::new());
            for k in 1..=reps {
                tell(
                    format!("gravity alone, {}, run {k} of {reps}", who(t)),
                    &mut done,
                );
                // On the threads a running simulation's refresh takes (its team).
                let secs = pool(t)?.install(|| {
                    rubble_dem::with_step_team(|| {
                        let mut acc = vec![DVec3::ZERO; n];
                        g.accelerations(&bodies, &mut acc); // warm-up (allocations, page faults)
                        let t0 = Instant::now();
                        for _ in 0..opts.gravity_steps {
                            g.accelerations(&bodies, &mut acc);
                        }
                        t0.elapsed().as_secs_f64()
                    })
                });
                rates.push(pairs(n) * opts.gravity_steps as f64 / secs);
                if peer.is_some() {
                    tell(
                        format!("lammps N^2 gravity alone, {t} ranks, run {k} of {reps}"),
                        &mut done,
                    );
                    peer_runs.extend(peer_run(t, &GRAV_ONLY, opts.gravity_steps)?.map(|mut r| {
                        r.rate = pairs(n) * r.steps as f64 / r.loop_s;
                        r
                    }));
                }
            }
            gravity_alone.push(GravityAloneRow {
                threads: t,
                evaluations: opts.gravity_steps,
                engine_pairs_per_s: median(&rates),
                engine_rates: rates,
                lammps_rates: peer_runs.iter().map(|r| r.rate).collect(),
                lammps: median_run(peer_runs),
            });
        }
    }
    let lammps_note = match &peer {
        Some(p) => p.version.clone(),
        None if opts.lammps == PeerMode::Never => "not run (disabled)".to_string(),
        None => "not run (`lmp` not on PATH)".to_string(),
    };
    Ok(BenchReport {
        n_bodies: n,
        rows,
        gravity_alone,
        lammps_note,
        cpus: std::thread::available_parallelism()
            .map(|c| c.get())
            .unwrap_or(1),
        repeats: opts.repeats,
    })
}

/// A row from one (case, threads)'s timed runs: the engine's median run, every rate, and the
/// peer's median run. `refreshes` = direct-gravity evaluations in the timed steps.
#[allow(clippy::too_many_arguments)]
fn row_of(
    case: BenchCase,
    threads: usize,
    steps: u64,
    n: usize,
    secs: &[f64],
    refreshes: Option<f64>,
    coordination: f64,
    peer_runs: Vec<PeerResult>,
) -> BenchRow {
    let engine_s = median(secs);
    BenchRow {
        case,
        threads,
        steps,
        engine_s,
        engine_particle_steps_per_s: (n as u64 * steps) as f64 / engine_s,
        engine_rates: secs.iter().map(|s| (n as u64 * steps) as f64 / s).collect(),
        lammps_rates: peer_runs.iter().map(|r| r.rate).collect(),
        engine_pairs_per_s: refreshes.map(|k| pairs(n) * k / engine_s),
        coordination,
        lammps: median_run(peer_runs),
    }
}

fn write_pile(path: &Path, pile: &LammpsData) -> Result<()> {
    let b = bodies_from_lammps(pile);
    let pbc = periodic_box(pile);
    write_lammps_data(
        path,
        &b,
        pile.lo,
        pile.hi,
        Some(&pbc),
        "rubble bench settled pile",
    )
}

/// `to_hybrid.py` in Rust (no Python needed): `atom_style sphere` → `hybrid sphere charge`
/// (`id type x y z diameter density q`, q = 0; `in.gravity.lmp` sets q from the mass).
fn write_hybrid(src: &Path, dst: &Path) -> Result<()> {
    let text = std::fs::read_to_string(src).map_err(|e| io_err(src, e))?;
    let mut out = String::with_capacity(text.len() + text.len() / 8);
    let mut sec = "";
    for line in text.lines() {
        let s = line.trim();
        if s.starts_with("Atoms") {
            out.push_str("Atoms # hybrid\n");
            sec = "atoms";
            continue;
        }
        if s.starts_with("Velocities") {
            sec = "vel";
        } else if sec == "atoms" && !s.is_empty() {
            let f: Vec<&str> = s.split_whitespace().collect();
            if f.len() >= 7 {
                out.push_str(&format!(
                    "{} {} {} {} {} {} {} 0.0\n",
                    f[0], f[1], f[4], f[5], f[6], f[2], f[3]
                ));
                continue;
            }
        }
        out.push_str(line);
        out.push('\n');
    }
    std::fs::write(dst, out).map_err(|e| io_err(dst, e))
}

/// Temporary folder removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn tempfile_dir() -> Result<TempDir> {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    let k = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let base = std::env::temp_dir().join(format!("rubble-bench-{}-{k}", std::process::id()));
    std::fs::create_dir_all(&base).map_err(|e| io_err(&base, e))?;
    Ok(TempDir(base))
}

/// The LAMMPS peer: `lmp` on PATH plus the shared inputs.
struct Lammps {
    src_dir: PathBuf,
    version: String,
}

impl Lammps {
    fn find(src_dir: &Path) -> Result<Self> {
        let out = Command::new("lmp")
            .arg("-h")
            .output()
            .map_err(|e| io_err(Path::new("lmp"), e))?;
        let text = String::from_utf8_lossy(&out.stdout);
        let version = text
            .lines()
            .find(|l| l.contains("Large-scale Atomic"))
            .map(|l| {
                l.trim()
                    .trim_start_matches(
                        "Large-scale Atomic/Molecular Massively Parallel Simulator - ",
                    )
                    .to_string()
            })
            .unwrap_or_else(|| "lmp (version unknown)".into());
        for f in ["in.bridge.lmp", "in.gravity.lmp", "contact_model.inc"] {
            let p = src_dir.join(f);
            if !p.is_file() {
                return Err(io_err(
                    &p,
                    std::io::Error::new(std::io::ErrorKind::NotFound, "LAMMPS bench input missing"),
                ));
            }
        }
        Ok(Self {
            src_dir: src_dir.to_path_buf(),
            version: format!("LAMMPS {version}"),
        })
    }

    /// Copy the shared inputs into `dst` (the peer writes logs and data there).
    fn stage(&self, dst: &Path) -> Result<()> {
        let rd = std::fs::read_dir(&self.src_dir).map_err(|e| io_err(&self.src_dir, e))?;
        for entry in rd {
            let entry = entry.map_err(|e| io_err(&self.src_dir, e))?;
            let p = entry.path();
            if p.is_file() {
                let to = dst.join(entry.file_name());
                std::fs::copy(&p, &to).map_err(|e| io_err(&to, e))?;
            }
        }
        Ok(())
    }

    fn run(
        &self,
        cwd: &Path,
        ranks: usize,
        args: &[&str],
        steps: u64,
        n: usize,
    ) -> Result<PeerResult> {
        let steps_s = steps.to_string();
        let mut cmd = if ranks == 1 {
            Command::new("lmp")
        } else {
            let mut c = Command::new("mpirun");
            c.args([
                "--allow-run-as-root",
                "-np",
                &ranks.to_string(),
                "--bind-to",
                "core",
                "lmp",
            ]);
            c
        };
        cmd.current_dir(cwd)
            .args(["-nocite", "-screen", "none", "-log", "log.bench"])
            .args(args)
            .args(["-var", "nsteps", &steps_s]);
        let log = cwd.join("log.bench");
        let _ = std::fs::remove_file(&log);
        let out = cmd.output().map_err(|e| io_err(Path::new("lmp"), e))?;
        let text = std::fs::read_to_string(&log).unwrap_or_default();
        let loop_line = text.lines().rev().find(|l| l.starts_with("Loop time of"));
        let failed = |why: String| DemError::Scene {
            key: "lammps".into(),
            message: format!(
                "`lmp {}` {why}; stderr: {}",
                args.join(" "),
                String::from_utf8_lossy(&out.stderr)
                    .lines()
                    .last()
                    .unwrap_or("")
            ),
        };
        if !out.status.success() {
            return Err(failed(format!("exited with {}", out.status)));
        }
        let line = loop_line.ok_or_else(|| failed("printed no `Loop time of` line".into()))?;
        parse_loop_time(line, n).ok_or_else(|| failed(format!("unparsable line `{line}`")))
    }
}

/// Parse `Loop time of 12.3 on 2 procs for 20000 steps with 5000 atoms` into a [`PeerResult`]
/// (rate = atoms × steps / loop time).
pub fn parse_loop_time(line: &str, n: usize) -> Option<PeerResult> {
    let f: Vec<&str> = line.split_whitespace().collect();
    let loop_s: f64 = f.get(3)?.parse().ok()?;
    let steps: u64 = f.get(8)?.parse().ok()?;
    let atoms: usize = f.get(11).and_then(|s| s.parse().ok()).unwrap_or(n);
    (loop_s > 0.0).then(|| PeerResult {
        loop_s,
        steps,
        rate: (atoms as u64 * steps) as f64 / loop_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_lammps_loop_time() {
        let r = parse_loop_time(
            "Loop time of 12.5 on 2 procs for 20000 steps with 5000 atoms",
            1,
        )
        .unwrap();
        assert_eq!(r.steps, 20000);
        assert_eq!(r.loop_s, 12.5);
        assert_eq!(r.rate, 5000.0 * 20000.0 / 12.5);
        assert!(parse_loop_time("Loop time of x on 2 procs", 1).is_none());
        assert!(parse_loop_time("Loop time of 0 on 1 procs for 5 steps with 3 atoms", 3).is_none());
    }

    #[test]
    fn options_are_validated_with_named_parameters() {
        assert!(BenchOptions::default().validate().is_ok());
        let bad = |o: BenchOptions, name: &str| {
            let e = o.validate().unwrap_err().to_string();
            assert!(e.contains(name), "{e}");
        };
        bad(
            BenchOptions {
                steps: 0,
                ..Default::default()
            },
            "steps",
        );
        bad(
            BenchOptions {
                threads: vec![1, 0],
                ..Default::default()
            },
            "threads",
        );
        bad(
            BenchOptions {
                cases: vec![],
                ..Default::default()
            },
            "cases",
        );
        assert!(BenchCase::parse("grav-tree").is_ok());
        assert!(BenchCase::parse("nope")
            .unwrap_err()
            .to_string()
            .contains("bench case"));
    }

    #[test]
    fn hybrid_conversion_matches_to_hybrid_py_columns() {
        let dir = tempfile_dir().unwrap();
        let src = dir.path().join("a.data");
        let dst = dir.path().join("b.data");
        std::fs::write(
            &src,
            "title\n\n1 atoms\n1 atom types\n\n0 1 xlo xhi\n0 1 ylo yhi\n0 1 zlo zhi\n\n\
             Atoms # sphere\n\n7 1 0.02 3200 0.1 0.2 0.3 0 0 0\n\nVelocities\n\n7 1 2 3 4 5 6\n",
        )
        .unwrap();
        write_hybrid(&src, &dst).unwrap();
        let out = std::fs::read_to_string(&dst).unwrap();
        assert!(out.contains("Atoms # hybrid\n"), "{out}");
        assert!(out.contains("\n7 1 0.1 0.2 0.3 0.02 3200 0.0\n"), "{out}");
        assert!(out.contains("\n7 1 2 3 4 5 6\n"), "{out}");
    }

    /// LAMMPS's mass expression, independent of the engine's `push_sphere`.
    #[test]
    fn lammps_bodies_use_lammps_mass_and_radius() {
        use rubble_dem::io::LammpsAtom;
        let d = LammpsData {
            lo: DVec3::ZERO,
            hi: DVec3::ONE,
            atoms: vec![LammpsAtom {
                id: 3,
                atom_type: 1,
                diameter_m: 0.025,
                density_kg_m3: 3200.0,
                pos: DVec3::splat(0.5),
                vel: DVec3::X,
                omega: DVec3::Y,
            }],
        };
        let b = bodies_from_lammps(&d);
        assert_eq!(b.radius[0], 0.0125);
        let m = 3200.0 * (4.0 / 3.0) * std::f64::consts::PI * 0.0125f64.powi(3);
        assert!((b.mass[0] - m).abs() < 1e-15 * m);
        assert_eq!((b.vel[0], b.omega[0]), (DVec3::X, DVec3::Y));
    }

    #[test]
    fn medians_and_spreads_of_repeated_runs() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
        assert_eq!(spread_pct(&[9.0, 10.0, 11.0]), "±10%");
        assert_eq!(spread_pct(&[10.0]), "-");
        let run = |rate| PeerResult {
            loop_s: 1.0,
            steps: 1,
            rate,
        };
        assert_eq!(
            median_run(vec![run(5.0), run(1.0), run(3.0)]).unwrap().rate,
            3.0
        );
        assert!(median_run(vec![]).is_none());
    }

    /// A short run of every case on the real bench scene. `shared/bench` lies beside the CI
    /// clone, so there (CI set) its absence is a broken set-up and fails; a plain clone skips the
    /// test and says why.
    #[test]
    fn short_bench_runs_every_case_deterministically() {
        let shared = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/bench");
        if !shared.join("lammps/lattice_init.data").is_file() {
            let why = format!(
                "{} not found: the peer benchmark folder (shared/bench, beside the repository) \
                 is missing, so the bench scene cannot be tested",
                shared.display()
            );
            assert!(std::env::var_os("CI").is_none(), "{why}");
            eprintln!("skipped: {why}");
            return;
        }
        let o = BenchOptions {
            steps: 30,
            gravity_steps: 10,
            threads: vec![1, 2],
            lammps: PeerMode::Never,
            shared_bench_dir: shared,
            // Two repeats, not the default three: the test checks that each is kept.
            repeats: 2,
            ..Default::default()
        };
        let mut stages = Vec::new();
        let r = run_bench(&o, &mut |p| stages.push(p)).unwrap();
        assert_eq!(r.n_bodies, 5000);
        assert_eq!(r.rows.len(), 2 * BenchCase::ALL.len());
        assert_eq!(r.gravity_alone.len(), 2);
        assert_eq!(stages.len(), stages.last().unwrap().total);
        for row in &r.rows {
            assert!(
                row.engine_particle_steps_per_s.is_finite()
                    && row.engine_particle_steps_per_s > 0.0
            );
            assert!(row.lammps.is_none() && row.ratio().is_none());
            // Every (case, threads) was timed `repeats` times.
            assert_eq!(row.engine_rates.len(), o.repeats);
        }
        // Same physics on 1 and 2 threads: identical contact networks.
        for pair in r.rows.chunks(2) {
            assert_eq!(pair[0].case, pair[1].case);
            assert_eq!(pair[0].coordination, pair[1].coordination);
        }
        // 10 steps at refresh 10: exactly one timed N^2 evaluation.
        let k10 = r
            .rows
            .iter()
            .find(|x| x.case == BenchCase::GravityDirectRefresh10)
            .unwrap();
        assert!(k10.engine_pairs_per_s.unwrap() > 0.0);
        let text = r.to_string();
        for c in BenchCase::ALL {
            assert!(text.contains(c.name()), "{text}");
        }
        // The per-term cost table: every added term against contacts only, per thread count.
        assert!(text.contains("relative to `settled`"), "{text}");
        assert!(text.contains("settled-vdw      1 thr:"), "{text}");
        assert!(text.contains("not run (disabled)"));
    }
}
