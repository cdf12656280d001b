//! Static walls as contact partners of infinite mass, evaluated with the pair contact law or
//! with coefficients of their own (LAMMPS `fix wall/gran/region` hooke/history: its own k_n, k_t,
//! γ_n, γ_t, μ; m_eff = m_i, wall velocity 0).

use crate::contact::{CohesionModel, ContactLaw, NormalSpringDashpot, TangentialModel};
use glam::DVec3;

/// Wall geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WallShape {
    /// Infinite plane through `point`; `normal` (unit) points into the allowed half-space.
    Plane {
        /// A point on the plane \[m\].
        point: DVec3,
        /// Unit normal towards the particles.
        normal: DVec3,
    },
    /// Spherical container: particles live inside.
    SphereInside {
        /// Centre \[m\].
        centre: DVec3,
        /// Radius \[m\].
        radius_m: f64,
    },
    /// Fixed spherical obstacle (e.g. a boulder held in place): particles live outside.
    SphereOutside {
        /// Centre \[m\].
        centre: DVec3,
        /// Radius \[m\].
        radius_m: f64,
    },
    /// Hemispherical bowl (the paper's regolith pond): the half of a spherical shell with
    /// (x − c)·axis ≤ 0; `axis` (unit) points to the open side. Particles live inside; above the
    /// rim plane the nearest shell point is on the rim circle.
    Hemisphere {
        /// Centre of the sphere \[m\].
        centre: DVec3,
        /// Radius \[m\].
        radius_m: f64,
        /// Unit axis towards the opening.
        axis: DVec3,
    },
    /// Infinite circular cylinder: particles live inside (e.g. the pond's fill column above
    /// the bowl's rim while it settles).
    CylinderInside {
        /// A point on the axis \[m\].
        centre: DVec3,
        /// Unit axis direction.
        axis: DVec3,
        /// Radius \[m\].
        radius_m: f64,
    },
}

/// A wall plus its per-wall options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Wall {
    /// Geometry.
    pub shape: WallShape,
    /// Whether the cohesion slot acts between particles and this wall (LAMMPS bench: false).
    pub cohesive: bool,
    /// The wall's own spring–dashpot and friction coefficients (LAMMPS `fix wall/gran`); None:
    /// the pair law's. The tangential model stays the pair law's kind (a frictionless law gives
    /// frictionless walls; the scene refuses a wall friction it could not apply).
    pub material: Option<WallMaterial>,
}

/// A wall's contact coefficients, in the pair law's units and meaning.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallMaterial {
    /// Normal stiffness k_n \[N/m\].
    pub kn_n_m: f64,
    /// Normal damping γ_n \[1/s\] (force m γ_n v_n).
    pub gamma_n_per_s: f64,
    /// Tangential stiffness k_t \[N/m\].
    pub kt_n_m: f64,
    /// Tangential damping γ_t \[1/s\].
    pub gamma_t_per_s: f64,
    /// Coulomb friction coefficient μ.
    pub mu: f64,
}

impl Wall {
    /// A wall with the pair law's coefficients.
    pub fn new(shape: WallShape, cohesive: bool) -> Self {
        Wall {
            shape,
            cohesive,
            material: None,
        }
    }

    /// The law this wall's contacts use: `law` itself, or `law` with the wall's coefficients
    /// (its cohesion slot unchanged). A copy of a few numbers: cheap enough per body and step.
    #[inline(always)]
    pub fn law<T: TangentialModel, C: CohesionModel>(
        &self,
        law: &ContactLaw<T, C>,
    ) -> ContactLaw<T, C> {
        match self.material {
            None => *law,
            Some(m) => ContactLaw {
                normal: NormalSpringDashpot {
                    kn_n_m: m.kn_n_m,
                    gamma_n_per_s: m.gamma_n_per_s,
                },
                tangential: law
                    .tangential
                    .with_coefficients(m.kt_n_m, m.gamma_t_per_s, m.mu),
                cohesion: law.cohesion,
            },
        }
    }
}

/// Geometry of a sphere–wall interaction.
#[derive(Debug, Clone, Copy)]
pub struct WallContactGeom {
    /// x − (closest wall point) \[m\].
    pub del: DVec3,
    /// Derjaguin radius for cohesion \[m\].
    pub r_eff_m: f64,
}

impl WallShape {
    /// Closest-point geometry for a sphere of radius `r` at `x`, if the surface is within
    /// `r + extra` (extra = cohesion range). None otherwise.
    #[inline(always)]
    pub fn contact(&self, x: DVec3, r: f64, extra: f64) -> Option<WallContactGeom> {
        let reach = r + extra;
        match *self {
            WallShape::Plane { point, normal } => {
                let d = (x - point).dot(normal);
                (d < reach).then(|| WallContactGeom {
                    del: normal * d,
                    r_eff_m: r,
                })
            }
            WallShape::SphereInside { centre, radius_m } => {
                sphere_inside(x - centre, radius_m, r, reach)
            }
            WallShape::SphereOutside { centre, radius_m } => {
                let rel = x - centre;
                let rho2 = rel.length_squared();
                let far = radius_m + reach;
                if rho2 >= far * far {
                    return None;
                }
                let rho = rho2.sqrt();
                let gap = rho - radius_m;
                if gap >= reach || rho == 0.0 {
                    return None;
                }
                Some(WallContactGeom {
                    del: rel * ((rho - radius_m) / rho),
                    r_eff_m: r * radius_m / (radius_m + r),
                })
            }
            WallShape::Hemisphere {
                centre,
                radius_m,
                axis,
            } => {
                let rel = x - centre;
                let h = rel.dot(axis);
                if h <= 0.0 {
                    return sphere_inside(rel, radius_m, r, reach);
                }
                let radial = rel - axis * h;
                let rl = radial.length();
                if rl == 0.0 {
                    return None;
                }
                let rim = centre + radial * (radius_m / rl);
                let del = x - rim;
                (del.length_squared() < reach * reach)
                    .then_some(WallContactGeom { del, r_eff_m: r })
            }
            WallShape::CylinderInside {
                centre,
                axis,
                radius_m,
            } => {
                let rel = x - centre;
                let radial = rel - axis * rel.dot(axis);
                let rho = radial.length();
                if radius_m - rho >= reach || rho == 0.0 {
                    return None;
                }
                // Derjaguin radius of a sphere inside a cylinder, taken like the sphere's:
                // the wall's curvature along its circle.
                Some(WallContactGeom {
                    del: radial * ((rho - radius_m) / rho),
                    r_eff_m: r * radius_m / (radius_m - r).max(r),
                })
            }
        }
    }
}

#[inline(always)]
fn sphere_inside(rel: DVec3, radius_m: f64, r: f64, reach: f64) -> Option<WallContactGeom> {
    let rho2 = rel.length_squared();
    let near = radius_m - reach;
    if near > 0.0 && rho2 <= near * near {
        return None;
    }
    let rho = rho2.sqrt();
    if radius_m - rho >= reach || rho == 0.0 {
        return None;
    }
    Some(WallContactGeom {
        del: rel * ((rho - radius_m) / rho),
        r_eff_m: r * radius_m / (radius_m - r).max(r),
    })
}
