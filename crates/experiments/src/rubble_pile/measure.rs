//! Pure measurements of an aggregate's state: mass moments, principal axes, the best-fit
//! ellipsoid, bulk radius and packing, the weight of the farthest surface boulder, the contact
//! graph's connected pieces, and the spin of the largest piece. Every function reads positions,
//! velocities, radii and masses only, so the same numbers come out of a live simulation, a
//! stored state or a test's hand-made bodies.

use glam::{DMat3, DVec3};
use serde::{Deserialize, Serialize};

/// Mass, centre of mass and inertia tensor (about the centre of mass, each sphere's own
/// 2/5 m r² included) of the bodies in `members`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassMoments {
    pub mass_kg: f64,
    pub centre_m: DVec3,
    /// Inertia tensor about `centre_m` \[kg m²\].
    pub inertia: DMat3,
}

pub fn mass_moments(pos: &[DVec3], radius: &[f64], mass: &[f64], members: &[usize]) -> MassMoments {
    let m: f64 = members.iter().map(|&i| mass[i]).sum();
    let c = members
        .iter()
        .fold(DVec3::ZERO, |acc, &i| acc + pos[i] * mass[i])
        / m;
    let mut t = [[0.0f64; 3]; 3];
    for &i in members {
        let d = pos[i] - c;
        let own = 0.4 * mass[i] * radius[i] * radius[i];
        let r2 = d.length_squared();
        let dv = d.to_array();
        for (a, row) in t.iter_mut().enumerate() {
            for (b, cell) in row.iter_mut().enumerate() {
                let delta = if a == b { 1.0 } else { 0.0 };
                *cell += mass[i] * (r2 * delta - dv[a] * dv[b]) + own * delta;
            }
        }
    }
    MassMoments {
        mass_kg: m,
        centre_m: c,
        inertia: DMat3::from_cols_array_2d(&t),
    }
}

/// Eigenvalues (ascending) and unit eigenvectors (columns, same order) of a symmetric 3×3
/// matrix, by cyclic Jacobi rotations (converges to round-off in a few sweeps).
// Each rotation loop updates two rows (or columns) at the same index: an iterator over one of
// them would hide the pair.
#[allow(clippy::needless_range_loop)]
pub fn symmetric_eigen(m: DMat3) -> ([f64; 3], DMat3) {
    let mut a = m.to_cols_array_2d();
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _ in 0..50 {
        let off = a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2);
        let scale = a[0][0].powi(2) + a[1][1].powi(2) + a[2][2].powi(2);
        if off <= 1e-30 * scale.max(f64::MIN_POSITIVE) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = 0.5 * (a[q][q] - a[p][p]) / a[p][q];
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // a ← Jᵀ a J, v ← v J (columns are the matrix's columns: a[col][row]).
            for k in 0..3 {
                let (akp, akq) = (a[p][k], a[q][k]);
                a[p][k] = c * akp - s * akq;
                a[q][k] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[k][p], a[k][q]);
                a[k][p] = c * apk - s * aqk;
                a[k][q] = s * apk + c * aqk;
            }
            let (vp, vq) = (v[p], v[q]);
            for k in 0..3 {
                v[p][k] = c * vp[k] - s * vq[k];
                v[q][k] = s * vp[k] + c * vq[k];
            }
        }
    }
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&i, &j| a[i][i].total_cmp(&a[j][j]));
    let vals = idx.map(|i| a[i][i]);
    let vecs = DMat3::from_cols(
        DVec3::from_array(v[idx[0]]).normalize(),
        DVec3::from_array(v[idx[1]]).normalize(),
        DVec3::from_array(v[idx[2]]).normalize(),
    );
    (vals, vecs)
}

/// The shape numbers of one piece of the aggregate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Shape {
    pub mass_kg: f64,
    /// Principal moments about the centre of mass, ascending \[kg m²\].
    pub principal_moments_kg_m2: [f64; 3],
    /// Semi-axes α ≥ β ≥ γ of the uniform ellipsoid with the same mass and principal moments
    /// (I_a = M (b² + c²)/5, …) \[m\].
    pub ellipsoid_axes_m: [f64; 3],
    /// Radius of the uniform sphere with the same mean square radius (⟨r²⟩ = 3/5 R², each
    /// sphere's own 3/5 r² included) \[m\].
    pub bulk_radius_m: f64,
    /// Volume of the spheres over the best-fit ellipsoid's volume.
    pub packing_fraction: f64,
    /// Mass over the best-fit ellipsoid's volume \[kg/m³\].
    pub bulk_density_kg_m3: f64,
}

pub fn shape(pos: &[DVec3], radius: &[f64], mass: &[f64], members: &[usize]) -> Shape {
    let mm = mass_moments(pos, radius, mass, members);
    let (moments, _) = symmetric_eigen(mm.inertia);
    let m = mm.mass_kg;
    // Smallest moment ↔ longest axis.
    let sq = |i: usize| {
        let (a, b, c) = (moments[i], moments[(i + 1) % 3], moments[(i + 2) % 3]);
        (2.5 / m * (b + c - a)).max(0.0).sqrt()
    };
    let mut axes = [sq(0), sq(1), sq(2)];
    axes.sort_by(|a, b| b.total_cmp(a));
    let mean_r2 = members
        .iter()
        .map(|&i| mass[i] * ((pos[i] - mm.centre_m).length_squared() + 0.6 * radius[i] * radius[i]))
        .sum::<f64>()
        / m;
    let ell_volume = 4.0 / 3.0 * std::f64::consts::PI * axes[0] * axes[1] * axes[2];
    let solid: f64 = members
        .iter()
        .map(|&i| 4.0 / 3.0 * std::f64::consts::PI * radius[i].powi(3))
        .sum();
    Shape {
        mass_kg: m,
        principal_moments_kg_m2: moments,
        ellipsoid_axes_m: axes,
        bulk_radius_m: (5.0 / 3.0 * mean_r2).sqrt(),
        packing_fraction: solid / ell_volume,
        bulk_density_kg_m3: m / ell_volume,
    }
}

/// ω_sph = √(4π G ρ / 3): the spin at which a uniform sphere of bulk density ρ has zero gravity
/// at its equator \[rad/s\].
pub fn omega_sphere_rad_s(bulk_density_kg_m3: f64) -> f64 {
    (4.0 * std::f64::consts::PI * rubble_gravity::G_SI * bulk_density_kg_m3 / 3.0).sqrt()
}

/// The boulder farthest from the centre of mass (the paper's Bond-number reference: "the
/// boulder that is furthest away from the centre of mass and on the surface") and its weight,
/// the magnitude of the gravity of all other bodies on it (direct sum) \[N\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SurfaceBoulder {
    pub index: usize,
    pub distance_m: f64,
    pub weight_n: f64,
}

pub fn farthest_surface_boulder(pos: &[DVec3], radius: &[f64], mass: &[f64]) -> SurfaceBoulder {
    let all: Vec<usize> = (0..pos.len()).collect();
    let c = mass_moments(pos, radius, mass, &all).centre_m;
    let (index, distance_m) = all
        .iter()
        .map(|&i| (i, (pos[i] - c).length()))
        .fold((0, -1.0), |best, x| if x.1 > best.1 { x } else { best });
    let g: DVec3 = all
        .iter()
        .filter(|&&j| j != index)
        .map(|&j| {
            let d = pos[j] - pos[index];
            d * (mass[j] / d.length().powi(3))
        })
        .sum();
    SurfaceBoulder {
        index,
        distance_m,
        weight_n: rubble_gravity::G_SI * mass[index] * g.length(),
    }
}

/// Connected pieces of the contact graph: bodies whose surfaces are within `gap_m` of each
/// other (`pairs` lists candidate pairs, e.g. a neighbour list), largest mass first, members in
/// ascending order. Union–find, deterministic.
pub fn pieces(
    pos: &[DVec3],
    radius: &[f64],
    mass: &[f64],
    pairs: impl Iterator<Item = (usize, usize)>,
    gap_m: f64,
) -> Vec<Vec<usize>> {
    let n = pos.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for (i, j) in pairs {
        if (pos[i] - pos[j]).length() - radius[i] - radius[j] <= gap_m {
            let (a, b) = (find(&mut parent, i), find(&mut parent, j));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut groups: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for i in 0..n {
        let r = find(&mut parent, i);
        groups.entry(r).or_default().push(i);
    }
    let mut out: Vec<Vec<usize>> = groups.into_values().collect();
    let m = |g: &Vec<usize>| g.iter().map(|&i| mass[i]).sum::<f64>();
    out.sort_by(|a, b| m(b).total_cmp(&m(a)).then(a[0].cmp(&b[0])));
    out
}

/// Spin of a piece about `axis`: ω = L·axis / (axis·I·axis), L and I about its centre of mass
/// (sphere spins included) \[rad/s\]; the kinetic energy of its motion relative to that rigid
/// rotation and to its centre's drift (what has not relaxed) \[J\]; and the kinetic energy of
/// the rigid rotation itself, ½ I ω² \[J\].
pub fn spin_about(
    pos: &[DVec3],
    vel: &[DVec3],
    omega: &[DVec3],
    radius: &[f64],
    mass: &[f64],
    members: &[usize],
    axis: DVec3,
) -> (f64, f64, f64) {
    let mm = mass_moments(pos, radius, mass, members);
    let v_c = members
        .iter()
        .fold(DVec3::ZERO, |acc, &i| acc + vel[i] * mass[i])
        / mm.mass_kg;
    let l: DVec3 = members
        .iter()
        .map(|&i| {
            mass[i] * (pos[i] - mm.centre_m).cross(vel[i] - v_c)
                + omega[i] * (0.4 * mass[i] * radius[i] * radius[i])
        })
        .sum();
    let i_axis = axis.dot(mm.inertia * axis);
    let w = l.dot(axis) / i_axis;
    let rigid = axis * w;
    let ke_rel = members
        .iter()
        .map(|&i| {
            let v = vel[i] - v_c - rigid.cross(pos[i] - mm.centre_m);
            0.5 * mass[i] * v.length_squared()
        })
        .sum();
    (w, ke_rel, 0.5 * i_axis * w * w)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn jacobi_recovers_a_rotated_diagonal() {
        let rot = DMat3::from_rotation_z(0.3) * DMat3::from_rotation_x(1.1);
        let d = DMat3::from_diagonal(DVec3::new(3.0, 1.0, 2.0));
        let (vals, vecs) = symmetric_eigen(rot * d * rot.transpose());
        for (v, w) in vals.iter().zip([1.0, 2.0, 3.0]) {
            assert!((v - w).abs() < 1e-12, "{vals:?}");
        }
        // Smallest eigenvalue's vector is the rotated y axis.
        let y = rot * DVec3::Y;
        assert!((vecs.x_axis.dot(y).abs() - 1.0).abs() < 1e-12);
    }

    /// Points filling an ellipsoid uniformly: the best-fit axes come back, the packing is the
    /// solid fraction and the bulk radius that of the equal-⟨r²⟩ sphere.
    #[test]
    fn a_uniform_ellipsoid_cloud_gives_back_its_axes() {
        let (a, b, c) = (30.0, 20.0, 15.0);
        let mut u = rng(7);
        let mut pos = vec![];
        while pos.len() < 20000 {
            let p = DVec3::new(2.0 * u() - 1.0, 2.0 * u() - 1.0, 2.0 * u() - 1.0);
            if p.length_squared() <= 1.0 {
                pos.push(DVec3::new(a * p.x, b * p.y, c * p.z));
            }
        }
        let n = pos.len();
        let radius = vec![1e-3; n];
        let mass = vec![1.0; n];
        let all: Vec<usize> = (0..n).collect();
        let s = shape(&pos, &radius, &mass, &all);
        for (got, want) in s.ellipsoid_axes_m.iter().zip([a, b, c]) {
            assert!((got / want - 1.0).abs() < 0.01, "{:?}", s.ellipsoid_axes_m);
        }
        let r_eq = ((a * a + b * b + c * c) / 3.0).sqrt();
        assert!((s.bulk_radius_m / r_eq - 1.0).abs() < 0.01);
    }

    #[test]
    fn pieces_split_where_the_gap_opens() {
        let pos = vec![
            DVec3::ZERO,
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(10.0, 0.0, 0.0),
            DVec3::new(12.0, 0.0, 0.0),
            DVec3::new(14.0, 0.0, 0.0),
        ];
        let radius = vec![1.0; 5];
        let mass = vec![1.0; 5];
        let pairs = (0..5).flat_map(|i| (i + 1..5).map(move |j| (i, j)));
        let p = pieces(&pos, &radius, &mass, pairs, 1e-9);
        assert_eq!(p, vec![vec![2, 3, 4], vec![0, 1]]);
    }

    #[test]
    fn a_rigid_rotation_has_its_spin_and_no_relative_energy() {
        let mut u = rng(3);
        let pos: Vec<DVec3> = (0..200)
            .map(|_| DVec3::new(u() - 0.5, u() - 0.5, u() - 0.5) * 40.0)
            .collect();
        let w = DVec3::new(0.0, 0.0, 1e-3);
        let vel: Vec<DVec3> = pos.iter().map(|p| w.cross(*p) + DVec3::X * 0.2).collect();
        let omega = vec![w; 200];
        let (radius, mass) = (vec![1.0; 200], vec![5.0; 200]);
        let all: Vec<usize> = (0..200).collect();
        let (spin, ke, rot) = spin_about(&pos, &vel, &omega, &radius, &mass, &all, DVec3::Z);
        assert!(rot > 0.0);
        assert!((spin / 1e-3 - 1.0).abs() < 1e-12, "{spin}");
        assert!(ke < 1e-20, "{ke}");
    }

    #[test]
    fn the_farthest_boulder_feels_the_others() {
        // Two unit masses 10 m apart and a third far out: it is the farthest one.
        let pos = vec![
            DVec3::ZERO,
            DVec3::new(10.0, 0.0, 0.0),
            DVec3::new(0.0, 100.0, 0.0),
        ];
        let (radius, mass) = (vec![1.0; 3], vec![1.0e6; 3]);
        let s = farthest_surface_boulder(&pos, &radius, &mass);
        assert_eq!(s.index, 2);
        let g = rubble_gravity::G_SI * 1e6;
        let want = 1e6
            * (DVec3::new(0.0, -100.0, 0.0) * (g / 1e6)
                + DVec3::new(10.0, -100.0, 0.0) * (g / 10100f64.powf(1.5)))
            .length();
        assert!((s.weight_n / want - 1.0).abs() < 1e-12);
    }
}
