//! The bulk friction angle of the rubble pile's boulders, measured as their angle of repose.
//!
//! Holsapple's Drucker–Prager limit needs the friction angle φ of the material, not of one
//! contact: atan μ is the inter-particle angle, and spheres without rolling resistance pack into
//! heaps much flatter than that. So the same boulders (size law, density, contact law) are
//! settled into a squat cylindrical column on a floor of fixed boulders, the cylinder is
//! removed, and the deposit's flank is measured. A column of height/radius below about 0.7
//! spreads only at its edge and leaves a flat-topped deposit whose flank stands at the angle of
//! repose (Lube et al. 2004, J. Fluid Mech. 508, 175: axisymmetric collapses of aspect ratio
//! a < 0.74 keep an undisturbed top). The deposit settles without any damping: the flank's
//! angle is the contacts' own.
//!
//! Flow: [`ReposeSpec`] + [`PileContact`] → [`repose`] → [`Repose`] (the deposit and its
//! [`HeapAngle`], measured by [`heap_angle`]).

use super::params::{AggregateSpec, PileContact};
use crate::error::{invalid, Result};
use crate::relax::{apply_damping, relax, Relax, RelaxState};
use crate::Progress;
use glam::DVec3;
use rubble_dem::rng::SplitMix64;
use rubble_dem::{
    time_step_info, Bodies, BodyTerms, Constraint, ContactLaw, LinearHistory, NoCohesion,
    Simulation, ViscousDamping, Wall, WallShape,
};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The column, the floor and the gravity of the test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReposeSpec {
    /// Free boulders in the column.
    pub n_boulders: usize,
    /// Uniform gravity \[m/s²\].
    pub g_m_s2: f64,
    /// Height over radius of the settled column (sized for a packing of 0.6).
    pub column_aspect: f64,
    /// Solid fraction of the random fill the column settles from.
    pub fill_packing: f64,
    /// The floor of fixed boulders reaches this many column heights beyond the column.
    pub floor_margin_over_height: f64,
    /// Azimuthal sectors the flank is measured in (each gives one angle).
    pub sectors: usize,
}

impl ReposeSpec {
    pub fn validate(&self) -> Result<()> {
        if self.n_boulders < 20 {
            return Err(invalid(
                "n_boulders",
                self.n_boulders,
                "at least 20 (a heap several boulders high)",
            ));
        }
        if !(self.g_m_s2 > 0.0 && self.g_m_s2.is_finite()) {
            return Err(invalid("g_m_s2", self.g_m_s2, "finite and > 0"));
        }
        if !(self.column_aspect > 0.1 && self.column_aspect <= 2.0) {
            return Err(invalid("column_aspect", self.column_aspect, "in (0.1, 2]"));
        }
        if !(self.fill_packing > 0.0 && self.fill_packing <= 0.3) {
            return Err(invalid(
                "fill_packing",
                self.fill_packing,
                "in (0, 0.3]: a dilute fill that random placement can make",
            ));
        }
        if !(self.floor_margin_over_height >= 1.0 && self.floor_margin_over_height <= 20.0) {
            return Err(invalid(
                "floor_margin_over_height",
                self.floor_margin_over_height,
                "in [1, 20]",
            ));
        }
        if !(1..=64).contains(&self.sectors) {
            return Err(invalid("sectors", self.sectors, "in 1..=64"));
        }
        Ok(())
    }
}

/// When each phase counts as settled (the aggregate's criterion: E_r = KE / peak KE).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReposeOptions {
    pub energy_ratio_threshold: f64,
    /// Time guard of each phase \[s\]: reaching it is reported as not settled.
    pub max_time_s: f64,
    pub check_every_s: f64,
    /// Once below the threshold, stay below this long (undamped) \[s\].
    pub verify_s: f64,
    /// Viscous damping of the column's fill only \[1/s\] (never in the collapse).
    pub fill_damping_per_s: f64,
}

impl ReposeOptions {
    pub fn validate(&self) -> Result<()> {
        if !(self.energy_ratio_threshold > 0.0 && self.energy_ratio_threshold < 1.0) {
            return Err(invalid(
                "energy_ratio_threshold",
                self.energy_ratio_threshold,
                "in (0, 1)",
            ));
        }
        for (n, v) in [
            ("max_time_s", self.max_time_s),
            ("check_every_s", self.check_every_s),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(invalid(n, v, "finite and > 0"));
            }
        }
        for (n, v) in [
            ("verify_s", self.verify_s),
            ("fill_damping_per_s", self.fill_damping_per_s),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(invalid(n, v, "finite and >= 0"));
            }
        }
        Ok(())
    }
}

/// How one phase ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PhaseReport {
    pub settled: bool,
    pub reason: String,
    /// Simulated time of the phase \[s\].
    pub time_s: f64,
    pub steps: u64,
    pub energy_ratio: f64,
}

/// The flank's angle, one fit per azimuthal sector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeapAngle {
    /// Angle of each sector whose flank had at least three bins \[deg\].
    pub sector_angles_deg: Vec<f64>,
    /// Mean and sample standard deviation over those sectors \[deg\].
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub mean_deg: f64,
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub sd_deg: f64,
    /// Highest surface point above the ground \[m\].
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub height_m: f64,
    /// Largest distance from the axis at which a free boulder lies \[m\].
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub runout_m: f64,
}

/// A finished test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Repose {
    pub seed: u64,
    pub dt_s: f64,
    /// Radius of the column's cylinder \[m\].
    pub column_radius_m: f64,
    /// Height of the settled column's top above the ground \[m\].
    pub column_height_m: f64,
    pub n_floor: usize,
    pub column: PhaseReport,
    pub collapse: PhaseReport,
    pub angle: HeapAngle,
    /// The free boulders' final positions and radii (the floor is left out).
    pub pos: Vec<DVec3>,
    pub radius: Vec<f64>,
}

/// The surface height h(ρ) of the boulders in radial bins of width `bin_m` around the z axis,
/// per azimuthal sector, and the flank's slope fitted where 0.2 h_max ≤ h ≤ 0.8 h_max (the
/// flat top and the toe left out). Heights are of the highest boulder top in a bin above
/// `ground_z`; an empty bin is at the ground.
pub fn heap_angle(
    pos: &[DVec3],
    radius: &[f64],
    ground_z: f64,
    bin_m: f64,
    sectors: usize,
) -> Result<HeapAngle> {
    if pos.len() != radius.len() || pos.is_empty() {
        return Err(invalid(
            "heap_angle",
            pos.len(),
            "as many radii as positions (>= 1)",
        ));
    }
    if !(bin_m > 0.0 && bin_m.is_finite()) || sectors == 0 {
        return Err(invalid(
            "heap_angle bin_m",
            bin_m,
            "finite and > 0, sectors >= 1",
        ));
    }
    let rho = |p: &DVec3| (p.x * p.x + p.y * p.y).sqrt();
    let runout = pos.iter().map(rho).fold(0.0, f64::max);
    let nbins = (runout / bin_m).ceil() as usize + 1;
    let mut h = vec![vec![0.0f64; nbins]; sectors];
    for (p, &r) in pos.iter().zip(radius) {
        let a = p.y.atan2(p.x).rem_euclid(2.0 * PI);
        let s = ((a / (2.0 * PI) * sectors as f64) as usize).min(sectors - 1);
        let b = (rho(p) / bin_m) as usize;
        h[s][b] = h[s][b].max(p.z + r - ground_z);
    }
    let height = h.iter().flatten().cloned().fold(0.0, f64::max);
    let mut angles = vec![];
    for hs in &h {
        let hmax = hs.iter().cloned().fold(0.0, f64::max);
        // Only the outer flank: from the sector's highest bin outward.
        let top = hs.iter().position(|&x| x == hmax).unwrap_or(0);
        let pts: Vec<(f64, f64)> = hs
            .iter()
            .enumerate()
            .skip(top)
            .filter(|(_, &x)| x >= 0.2 * hmax && x <= 0.8 * hmax)
            .map(|(b, &x)| ((b as f64 + 0.5) * bin_m, x))
            .collect();
        if pts.len() < 3 {
            continue;
        }
        let n = pts.len() as f64;
        let (mx, my) = (
            pts.iter().map(|p| p.0).sum::<f64>() / n,
            pts.iter().map(|p| p.1).sum::<f64>() / n,
        );
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
        angles.push((-sxy / sxx).atan().to_degrees());
    }
    let n = angles.len() as f64;
    let mean = angles.iter().sum::<f64>() / n;
    let sd = if angles.len() > 1 {
        (angles.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        f64::NAN
    };
    Ok(HeapAngle {
        sector_angles_deg: angles,
        mean_deg: if n > 0.0 { mean } else { f64::NAN },
        sd_deg: sd,
        height_m: height,
        runout_m: runout,
    })
}

fn draw_diameter(rng: &mut SplitMix64, a: f64, b: f64) -> f64 {
    if a == b {
        a
    } else {
        a * (b / a).powf(rng.uniform())
    }
}

/// The floor (fixed boulders on a square grid one largest diameter apart, resting on z = 0, out
/// to `floor_radius_m`) and the column's random fill above it (rejection sampling, at rest),
/// both from the 1/d law of `boulders`. Returns the bodies (floor first), the floor count and
/// the ground height (the floor boulders' mean top).
fn build(
    boulders: &AggregateSpec,
    spec: &ReposeSpec,
    seed: u64,
    column_radius_m: f64,
    floor_radius_m: f64,
) -> Result<(Bodies, usize, f64)> {
    let mut rng = SplitMix64::new(seed);
    let (a, b) = (boulders.d_min_m, boulders.d_max_m);
    let mut bodies = Bodies::new();
    let k = (floor_radius_m / b).ceil() as i64;
    let mut tops = 0.0;
    for i in -k..=k {
        for j in -k..=k {
            let (x, y) = (i as f64 * b, j as f64 * b);
            if x.hypot(y) > floor_radius_m {
                continue;
            }
            let r = 0.5 * draw_diameter(&mut rng, a, b);
            bodies.push_sphere(
                DVec3::new(x, y, r),
                DVec3::ZERO,
                r,
                boulders.density_kg_m3,
                FLOOR_GROUP,
                0,
                Constraint::Fixed,
            );
            tops += 2.0 * r;
        }
    }
    let n_floor = bodies.len();
    let ground = tops / n_floor as f64;
    let diameters: Vec<f64> = (0..spec.n_boulders)
        .map(|_| draw_diameter(&mut rng, a, b))
        .collect();
    let solid: f64 = diameters.iter().map(|d| PI / 6.0 * d.powi(3)).sum();
    let fill_h = solid / spec.fill_packing / (PI * column_radius_m * column_radius_m);
    let z0 = ground + b;
    let radii: Vec<f64> = diameters.iter().map(|d| 0.5 * d).collect();
    let placed = super::form::place_at_random(&radii, b, &mut rng, |rng, r| {
        let q = DVec3::new(
            (2.0 * rng.uniform() - 1.0) * (column_radius_m - r),
            (2.0 * rng.uniform() - 1.0) * (column_radius_m - r),
            z0 + r + rng.uniform() * (fill_h - 2.0 * r),
        );
        (q.x.hypot(q.y) <= column_radius_m - r).then_some(q)
    })
    .map_err(|()| {
        invalid(
            "fill_packing",
            spec.fill_packing,
            "a fill random placement can make (100000 tries failed)",
        )
    })?;
    for (p, r) in placed {
        bodies.push_sphere(
            p,
            DVec3::ZERO,
            r,
            boulders.density_kg_m3,
            HEAP_GROUP,
            0,
            Constraint::Free,
        );
    }
    Ok((bodies, n_floor, ground))
}

/// Group of the floor's fixed boulders.
pub const FLOOR_GROUP: u32 = 1;
/// Group of the heap's free boulders.
pub const HEAP_GROUP: u32 = 0;

type ReposeSim = Simulation<LinearHistory, NoCohesion>;

fn sim(
    bodies: Bodies,
    law: ContactLaw<LinearHistory, NoCohesion>,
    contact: &PileContact,
    walls: Vec<Wall>,
    g: f64,
    dt_s: Option<f64>,
) -> Result<ReposeSim> {
    let dt = dt_s.unwrap_or_else(|| {
        time_step_info(&bodies, &law, contact.steps_per_contact).dt_recommended_s
    });
    let mut r = bodies.radius.clone();
    r.sort_by(|a, b| a.total_cmp(b));
    let skin = contact.skin_over_radius * r[r.len() / 2];
    Ok(Simulation::builder(bodies, law)
        .walls(walls)
        .terms(BodyTerms {
            uniform_g: Some(DVec3::new(0.0, 0.0, -g)),
            ..Default::default()
        })
        .dt_s(dt)
        .skin_m(skin)
        .build()?)
}

/// Runs the test for `seed`: settle the column (damped, then held undamped), remove the
/// cylinder, let the deposit come to rest undamped, measure its flank. The boulders are
/// `boulders`' (its count is not used: the column has `spec.n_boulders`), with the
/// cohesionless law of `contact`.
pub fn repose(
    boulders: &AggregateSpec,
    contact: &PileContact,
    spec: &ReposeSpec,
    options: &ReposeOptions,
    seed: u64,
    progress: &mut (dyn FnMut(Progress) + Send),
) -> Result<Repose> {
    rubble_dem::on_pool_worker(|| {
        spec.validate()?;
        options.validate()?;
        contact.validate()?;
        let d_mean = 0.5 * (boulders.d_min_m + boulders.d_max_m);
        let v_mean = PI / 6.0 * d_mean.powi(3);
        let column_radius_m =
            (spec.n_boulders as f64 * v_mean / (0.6 * PI * spec.column_aspect)).cbrt();
        let floor_radius_m =
            column_radius_m * (1.0 + spec.floor_margin_over_height * spec.column_aspect);
        let (bodies, n_floor, ground) =
            build(boulders, spec, seed, column_radius_m, floor_radius_m)?;
        let law = contact.law_dry();
        let base = Wall::new(
            WallShape::Plane {
                point: DVec3::ZERO,
                normal: DVec3::Z,
            },
            false,
        );
        let cylinder = Wall::new(
            WallShape::CylinderInside {
                centre: DVec3::ZERO,
                axis: DVec3::Z,
                radius_m: column_radius_m,
            },
            false,
        );
        let mut column = sim(
            bodies,
            law,
            contact,
            vec![base, cylinder],
            spec.g_m_s2,
            None,
        )?;
        let dt = column.dt_s;
        let relax_of = |damping: Option<ViscousDamping>| Relax {
            threshold: options.energy_ratio_threshold,
            every: ((options.check_every_s / dt).round() as u64).max(1),
            verify_steps: (options.verify_s / dt).round() as u64,
            max_steps: (options.max_time_s / dt).ceil() as u64,
            damping,
            local_damping: None,
        };
        let mut run_phase =
            |s: &mut ReposeSim, r: Relax, name: &'static str| -> Result<PhaseReport> {
                let mut state = RelaxState::start(s);
                apply_damping(s, &r, &state);
                let (t0, n0) = (s.time_s, s.steps);
                let end = relax(s, &r, &mut state, &mut |s, _, er| {
                    progress(Progress {
                        stage: name,
                        time_s: s.time_s,
                        fraction: (s.steps - n0) as f64 / r.max_steps as f64,
                        value: er,
                    });
                    Ok(())
                })?;
                Ok(PhaseReport {
                    settled: end.settled,
                    reason: end.reason,
                    time_s: s.time_s - t0,
                    steps: s.steps - n0,
                    energy_ratio: end.energy_ratio,
                })
            };
        let fill_damping = (options.fill_damping_per_s > 0.0).then_some(ViscousDamping {
            rate_per_s: options.fill_damping_per_s,
        });
        let column_report = run_phase(&mut column, relax_of(fill_damping), "repose column")?;
        let column_height_m = (n_floor..column.bodies.len())
            .map(|i| column.bodies.pos[i].z + column.bodies.radius[i])
            .fold(f64::NEG_INFINITY, f64::max)
            - ground;
        // Remove the cylinder: the same bodies, the floor plane alone, the contacts' histories
        // kept (wall slot = body × 2 + wall before, body after).
        let pairs = column.pair_shears();
        let walls: Vec<(u32, DVec3)> = column
            .wall_shears()
            .into_iter()
            .filter(|(slot, _)| slot % 2 == 0)
            .map(|(slot, s)| (slot / 2, s))
            .collect();
        let mut deposit = sim(
            column.bodies.clone(),
            law,
            contact,
            vec![base],
            spec.g_m_s2,
            Some(dt),
        )?;
        deposit.restore_shears(&pairs, &walls);
        deposit.refresh();
        let collapse_report = run_phase(&mut deposit, relax_of(None), "repose collapse")?;
        let free = n_floor..deposit.bodies.len();
        let pos: Vec<DVec3> = deposit.bodies.pos[free.clone()].to_vec();
        let radius: Vec<f64> = deposit.bodies.radius[free].to_vec();
        let angle = heap_angle(&pos, &radius, ground, d_mean, spec.sectors)?;
        Ok(Repose {
            seed,
            dt_s: dt,
            column_radius_m,
            column_height_m,
            n_floor,
            column: column_report,
            collapse: collapse_report,
            angle,
            pos,
            radius,
        })
    })
}
