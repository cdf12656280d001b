//! The granular-bridge scene of §4.1: two 1 m boulders on the box axis with HCP grain layers
//! between them, built directly as engine bodies.

use crate::error::{invalid, Result};
use glam::DVec3;
use rubble_dem::rng::SplitMix64;
use rubble_dem::{Bodies, Constraint, GravityMode};
use serde::{Deserialize, Serialize};

/// Grain and boulder density \[kg/m³\] (the paper).
pub const DENSITY_KG_M3: f64 = 3200.0;
/// Boulder radius \[m\] (1 m boulders).
pub const BOULDER_RADIUS_M: f64 = 0.5;
/// Periodic box (contacts only) \[m\].
pub const BOX_M: [f64; 3] = [1.5, 1.5, 2.5];
/// Group id of the grains (gravity interaction matrix, outputs).
pub const GRAIN_GROUP: u32 = 0;
/// Group id of the boulders.
pub const BOULDER_GROUP: u32 = 1;
/// Body index of the lower boulder; the upper one is [`TOP`]; grains follow.
pub const BOTTOM: usize = 0;
/// Body index of the upper boulder.
pub const TOP: usize = 1;

/// The paper's L1 grain counts (§4.1): (d_min, d_max) in metres → grains per layer.
pub const PAPER_L1_COUNTS: [((f64, f64), usize); 6] = [
    ((0.02, 0.02), 5265),
    ((0.03, 0.03), 2340),
    ((0.04, 0.04), 1307),
    ((0.05, 0.05), 822),
    ((0.02, 0.03), 2340),
    ((0.03, 0.04), 1307),
];

/// Paper L1 count for a diameter range (1 µm tolerance), if the paper ran it.
pub fn paper_l1_count(d_min_m: f64, d_max_m: f64) -> Option<usize> {
    PAPER_L1_COUNTS
        .iter()
        .find(|((a, b), _)| (a - d_min_m).abs() < 1e-6 && (b - d_max_m).abs() < 1e-6)
        .map(|(_, n)| *n)
}

/// Self-gravity settings (exact direct sum every step by default, as in the paper).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GravitySettings {
    /// Direct or Barnes–Hut.
    pub mode: GravityMode,
    /// Recompute every k steps (1 = every step).
    pub refresh_every: u32,
    /// Sum every interaction with a boulder (boulder–grain, grain–boulder, boulder–boulder)
    /// directly at every step; `mode` and `refresh_every` then apply to grain–grain only.
    #[serde(default)]
    pub boulders_every_step: bool,
    /// Leave out the grains' pull on one another (grains still feel the boulders and the
    /// boulders the grains): the accuracy study's "grain–grain gravity off" point. Not serialised
    /// when false, so the settings of every other run keep their bytes (and cache keys).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub no_grain_grain: bool,
}

impl GravitySettings {
    /// Check the mode and refresh interval ([`crate::rules::gravity`]).
    pub fn validate(&self) -> crate::Result<()> {
        crate::rules::gravity(self.mode, self.refresh_every)
    }
}

impl Default for GravitySettings {
    fn default() -> Self {
        Self {
            mode: GravityMode::Direct,
            refresh_every: 1,
            boulders_every_step: false,
            no_grain_grain: false,
        }
    }
}

/// How many grains a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Fidelity {
    /// The paper's counts (`PAPER_L1_COUNTS` per layer), full protocol.
    Paper,
    /// CI profile: only the `grains_per_layer` grains nearest the axis of each HCP layer (a
    /// central disc of the same lattice, same box, boulders and gap). The disc still spans the
    /// boulders' facing caps, so the grains still fall onto both boulders and form a (thinner)
    /// bridge; it settles sooner because no grain has to travel in from the box edge.
    Quick {
        /// Grains per layer.
        grains_per_layer: usize,
    },
}

/// One bridge system: L`layers` with grain diameters in [d_min, d_max].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BridgeSystem {
    /// Number of HCP layers (1–4).
    pub layers: u32,
    /// Smallest grain diameter \[m\].
    pub d_min_m: f64,
    /// Largest grain diameter \[m\] (= d_min: monodisperse; else pdf ∝ 1/d).
    pub d_max_m: f64,
    /// Eq. 1 cohesion on while settling (false: the non-cohesive control, or a packing
    /// prepared dry and pulled cohesive). The pull chooses its own C_s, whatever this says.
    pub cohesive: bool,
    /// C_s used while settling when `cohesive`.
    pub cs_settle: f64,
    /// Seed of the SplitMix64 stream for radii and velocities.
    pub seed: u64,
    /// Grains per layer.
    pub grains_per_layer: usize,
    /// σ of each initial velocity component \[m/s\].
    pub velocity_sigma_m_s: f64,
    /// Self-gravity settings.
    pub gravity: GravitySettings,
    /// Boulder radius \[m\]: the paper's "1 m in size" read as a diameter ([`BOULDER_RADIUS_M`])
    /// unless a run reads it as a radius. Not serialised at the default, so every
    /// other system keeps its bytes (and cache keys).
    #[serde(
        default = "default_boulder_radius",
        skip_serializing_if = "is_default_boulder_radius"
    )]
    pub boulder_radius_m: f64,
    /// Periodic box \[m\] ([`BOX_M`] unless the boulders need a larger one). Not serialised at
    /// the default.
    #[serde(default = "default_box", skip_serializing_if = "is_default_box")]
    pub box_m: [f64; 3],
}

fn default_boulder_radius() -> f64 {
    BOULDER_RADIUS_M
}
fn is_default_boulder_radius(r: &f64) -> bool {
    *r == BOULDER_RADIUS_M
}
fn default_box() -> [f64; 3] {
    BOX_M
}
fn is_default_box(b: &[f64; 3]) -> bool {
    *b == BOX_M
}

/// Where everything was put.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BridgeGeometry {
    /// Bridge (box) centre \[m\].
    pub centre: DVec3,
    /// HCP nearest-neighbour spacing a = 1.1 d_max \[m\].
    pub spacing_m: f64,
    /// Vertical distance between HCP layers a √(2/3) \[m\].
    pub layer_dz_m: f64,
    /// Boulder surface-to-surface gap on the axis at the start \[m\].
    pub gap_m: f64,
    /// Lattice sites available per layer inside the box (before selection).
    pub sites_per_layer: usize,
}

impl BridgeSystem {
    /// A paper system: L`layers` of the paper's grain set with its L1 count; errors if the
    /// paper did not run that diameter range.
    pub fn paper(
        layers: u32,
        d_min_m: f64,
        d_max_m: f64,
        cohesive: bool,
        seed: u64,
    ) -> Result<Self> {
        let n = paper_l1_count(d_min_m, d_max_m).ok_or_else(|| {
            invalid(
                "d_min_m/d_max_m",
                format!("{d_min_m}/{d_max_m}"),
                "a paper grain set: 2, 3, 4, 5 cm monodisperse or 2-3, 3-4 cm polydisperse",
            )
        })?;
        let s = Self {
            layers,
            d_min_m,
            d_max_m,
            cohesive,
            cs_settle: 1.0,
            seed,
            grains_per_layer: n,
            // 2 % of the escape speed from a boulder surface, sqrt(2GM/R) = 6.7e-4 m/s: enough
            // to break the lattice symmetry, far too little to unbind a grain.
            velocity_sigma_m_s: 1.0e-5,
            gravity: GravitySettings::default(),
            boulder_radius_m: BOULDER_RADIUS_M,
            box_m: BOX_M,
        };
        s.validate()?;
        Ok(s)
    }

    /// The same system with boulders of radius `r` and the box scaled with them (the base box's
    /// proportions to its 0.5 m boulders: 3 × 3 × 5 boulder radii), the grain count unchanged.
    /// The other reading of "two boulders, 1 m in size": 1 m-radius boulders do not fit
    /// the 1.5 m periodic cell (a 2 m sphere would touch its own images), so the cell grows; the
    /// paper's layer count of grains then fills a central disc of it (the radial trim of
    /// [`BridgeSystem::lattice_sites`]), as the quick profile's discs do.
    pub fn with_boulder_radius(mut self, r: f64) -> Result<Self> {
        let k = r / BOULDER_RADIUS_M;
        self.boulder_radius_m = r;
        self.box_m = [BOX_M[0] * k, BOX_M[1] * k, BOX_M[2] * k];
        self.validate()?;
        Ok(self)
    }

    /// Apply a fidelity profile (the paper count or a central disc of the lattice).
    pub fn with_fidelity(mut self, f: Fidelity) -> Result<Self> {
        if let Fidelity::Quick { grains_per_layer } = f {
            self.grains_per_layer = grains_per_layer;
        }
        self.validate()?;
        Ok(self)
    }

    /// The C_s that acts while settling: `cs_settle` when cohesive, else 0.
    pub fn settle_cs(&self) -> f64 {
        if self.cohesive {
            self.cs_settle
        } else {
            0.0
        }
    }

    /// Number of grains.
    pub fn n_grains(&self) -> usize {
        self.grains_per_layer * self.layers as usize
    }

    /// Mean grain radius of the 1/d distribution (or d/2) \[m\]:
    /// ⟨d⟩ = (d_max − d_min)/ln(d_max/d_min).
    pub fn mean_radius_m(&self) -> f64 {
        if self.d_max_m == self.d_min_m {
            0.5 * self.d_min_m
        } else {
            0.5 * (self.d_max_m - self.d_min_m) / (self.d_max_m / self.d_min_m).ln()
        }
    }

    /// Range checks.
    pub fn validate(&self) -> Result<()> {
        if !(1..=4).contains(&self.layers) {
            return Err(invalid("layers", self.layers, "1 to 4 (the paper's L1-L4)"));
        }
        if !(self.d_min_m > 0.0 && self.d_min_m <= 0.1) {
            return Err(invalid("d_min_m", self.d_min_m, "0 < d_min <= 0.1 m"));
        }
        if !(self.d_max_m >= self.d_min_m && self.d_max_m <= 0.1) {
            return Err(invalid("d_max_m", self.d_max_m, "d_min <= d_max <= 0.1 m"));
        }
        if !(self.cs_settle >= 0.0 && self.cs_settle.is_finite()) {
            return Err(invalid("cs_settle", self.cs_settle, "finite and >= 0"));
        }
        if !(self.velocity_sigma_m_s >= 0.0 && self.velocity_sigma_m_s < 1e-3) {
            return Err(invalid(
                "velocity_sigma_m_s",
                self.velocity_sigma_m_s,
                "0 <= sigma < 1e-3 m/s (below the escape speed)",
            ));
        }
        if !(self.boulder_radius_m > 0.0 && self.boulder_radius_m <= 10.0) {
            return Err(invalid(
                "boulder_radius_m",
                self.boulder_radius_m,
                "0 < R <= 10 m",
            ));
        }
        // The boulders (and the grains around them) must not meet their periodic images.
        let side = self.box_m[0].min(self.box_m[1]);
        if !(side > 2.0 * self.boulder_radius_m + 4.0 * self.d_max_m
            && self.box_m.iter().all(|l| l.is_finite()))
        {
            return Err(invalid(
                "box_m",
                format!("{:?}", self.box_m),
                &format!(
                    "a periodic cell wider than the boulder diameter {} m plus 4 d_max",
                    2.0 * self.boulder_radius_m
                ),
            ));
        }
        self.gravity.validate()?;
        let sites = self.sites_per_layer();
        if self.grains_per_layer == 0 || self.grains_per_layer > sites {
            return Err(invalid(
                "grains_per_layer",
                self.grains_per_layer,
                &format!("1 to {sites} (HCP sites in the box cross-section at 1.1 d_max)"),
            ));
        }
        Ok(())
    }

    /// Lattice sites available in every layer used (the A and B layers differ slightly).
    pub fn sites_per_layer(&self) -> usize {
        let n0 = self.lattice_sites(0).len();
        if self.layers > 1 {
            n0.min(self.lattice_sites(1).len())
        } else {
            n0
        }
    }

    /// Geometry of the initial state.
    ///
    /// The boulders' surfaces start `gap = (layers − 1) dz + a` apart on the axis: every layer
    /// fits with a/2 = 0.55 d_max between the outer grain centres and the boulder surfaces, so
    /// nothing overlaps, and the boulders are as close as that allows. Why close: the paper's
    /// bridge radii (0.30, 0.35, 0.40, 0.43 m for L1–L4) are what the grain volume fills between
    /// two 0.5 m spheres whose surfaces nearly touch — the volume between the spheres inside
    /// radius ρ is π ρ² g + 4π [R ρ²/2 + ((R² − ρ²)^{3/2} − R³)/3]; with g → 0 this is 0.027,
    /// 0.052, 0.092, 0.127 m³ for those radii, against 0.032 n m³ of packed (φ ≈ 0.58) 2–3 cm
    /// grains for Ln. A 0.30 m gap (the LAMMPS bench) would need 0.085 m³ more for the same L1
    /// radius. Self-gravity then pulls the boulders onto the grains during settling.
    pub fn geometry(&self) -> BridgeGeometry {
        let a = 1.1 * self.d_max_m;
        let dz = a * (2.0f64 / 3.0).sqrt();
        BridgeGeometry {
            centre: DVec3::from_array(self.box_m) * 0.5,
            spacing_m: a,
            layer_dz_m: dz,
            gap_m: (self.layers as f64 - 1.0) * dz + a,
            sites_per_layer: self.sites_per_layer(),
        }
    }

    /// Horizontal sites (x, y) of HCP layer `layer` (A layers at even, B at odd indices): a
    /// triangular lattice of spacing a centred on the axis, clipped to the box cross-section
    /// [−L/2, L/2), sorted by distance from the axis (ties by generation order), keeping a site
    /// only if its periodic images stay ≥ d_max from every site kept before it (the lattice is
    /// not commensurate with the 1.5 m box, so sites on opposite faces can nearly coincide
    /// through the periodic boundary). The run takes the first `grains_per_layer`: a radial trim
    /// of the square's corners. The paper's counts are 1–4 % below a full plane and not a
    /// lattice rectangle (1307 is prime), so a radial trim is the symmetric reading.
    pub fn lattice_sites(&self, layer: u32) -> Vec<(f64, f64)> {
        let a = 1.1 * self.d_max_m;
        let dy = a * 3f64.sqrt() / 2.0;
        let (lx, ly) = (self.box_m[0], self.box_m[1]);
        let (ox, oy) = if layer % 2 == 1 {
            (0.5 * a, a / (2.0 * 3f64.sqrt()))
        } else {
            (0.0, 0.0)
        };
        let nx = (lx / a).ceil() as i64 + 2;
        let ny = (ly / dy).ceil() as i64 + 2;
        let mut sites = Vec::new();
        for j in -ny..=ny {
            let y = oy + j as f64 * dy;
            let sx = if j.rem_euclid(2) == 1 { 0.5 * a } else { 0.0 };
            for i in -nx..=nx {
                let x = ox + sx + i as f64 * a;
                if x >= -0.5 * lx && x < 0.5 * lx && y >= -0.5 * ly && y < 0.5 * ly {
                    sites.push((x, y));
                }
            }
        }
        let mut idx: Vec<usize> = (0..sites.len()).collect();
        idx.sort_by(|&p, &q| {
            let (a, b) = (sites[p], sites[q]);
            (a.0 * a.0 + a.1 * a.1)
                .total_cmp(&(b.0 * b.0 + b.1 * b.1))
                .then(p.cmp(&q))
        });
        // Only sites within d_max of a face can meet another through the boundary.
        let near = |(x, y): (f64, f64)| {
            x.abs() > 0.5 * lx - self.d_max_m || y.abs() > 0.5 * ly - self.d_max_m
        };
        let mut kept_near: Vec<(f64, f64)> = Vec::new();
        let mut out = Vec::with_capacity(sites.len());
        let (cx, cy) = (0.5 * lx, 0.5 * ly);
        for &k in &idx {
            let s = sites[k];
            if near(s) {
                let clash = kept_near.iter().any(|&(x, y)| {
                    let mut dx = (s.0 - x).abs();
                    let mut dy = (s.1 - y).abs();
                    dx = dx.min(lx - dx);
                    dy = dy.min(ly - dy);
                    dx * dx + dy * dy < self.d_max_m * self.d_max_m
                });
                if clash {
                    continue;
                }
                kept_near.push(s);
            }
            out.push((cx + s.0, cy + s.1));
        }
        out
    }

    /// Build the engine bodies: boulder 0 below, boulder 1 above (axis-constrained along z, no
    /// rotation), then the grains layer by layer (radius then velocity drawn per grain from one
    /// SplitMix64 stream seeded with `seed`).
    pub fn build_bodies(&self) -> Result<Bodies> {
        self.validate()?;
        let g = self.geometry();
        let mut b = Bodies::new();
        let axis = Constraint::Axis(DVec3::Z);
        let zb = 0.5 * g.gap_m + self.boulder_radius_m;
        for dz in [-zb, zb] {
            b.push_sphere(
                g.centre + DVec3::Z * dz,
                DVec3::ZERO,
                self.boulder_radius_m,
                DENSITY_KG_M3,
                BOULDER_GROUP,
                0,
                axis,
            );
        }
        let mut rng = SplitMix64::new(self.seed);
        for layer in 0..self.layers {
            let z = g.centre.z + (layer as f64 - 0.5 * (self.layers as f64 - 1.0)) * g.layer_dz_m;
            for &(x, y) in self.lattice_sites(layer).iter().take(self.grains_per_layer) {
                let d = if self.d_max_m > self.d_min_m {
                    self.d_min_m * (self.d_max_m / self.d_min_m).powf(rng.uniform())
                } else {
                    self.d_min_m
                };
                let s = self.velocity_sigma_m_s;
                let v = DVec3::new(rng.normal(), rng.normal(), rng.normal()) * s;
                b.push_sphere(
                    DVec3::new(x, y, z),
                    v,
                    0.5 * d,
                    DENSITY_KG_M3,
                    GRAIN_GROUP,
                    0,
                    Constraint::Free,
                );
            }
        }
        Ok(b)
    }
}
