//! Barnes–Hut octree with monopole + quadrupole cells.
//!
//! Cells are opened unless `s/θ + δ < d`, where `s` is the cell side, `d` the distance from
//! the target to the cell's centre of mass and `δ` the offset of that centre of mass from the
//! cell's geometric centre. For `δ = 0` this is the standard `s/d < θ`; the `δ` term (Barnes
//! 1994; also used by GADGET-style codes) keeps a target that sits inside a lopsided cell from
//! accepting it. Accepted cells contribute their monopole and traceless quadrupole about the
//! centre of mass; leaves that are not accepted are summed exactly with the direct kernel.

use crate::direct::{batch_fn, reduce, rsqrt, sum_one_target, KernelPath, Soa, LANES};
use crate::runner::{self, Rayon, Runner};
use crate::{check_g_softening, check_out, GravityError, Sources, Targets};
use glam::DVec3;

/// Depth at which subdivision stops whatever the occupancy (guards coincident points).
const MAX_DEPTH: u32 = 40;
/// Targets that share one tree walk (a Morton-ordered run of nearby targets).
const GROUP_SIZE: usize = 32;

#[derive(Clone, Copy, Debug)]
struct Node {
    /// Geometric centre of the cubic cell, m.
    center: DVec3,
    /// Cell side length, m.
    side: f64,
    /// Centre of mass, m (geometric centre if massless).
    com: DVec3,
    /// Total mass, kg.
    mass: f64,
    /// |com − center|, m.
    delta: f64,
    /// Traceless quadrupole about `com`: Σ m (3 x xᵀ − |x|² I), order xx, yy, zz, xy, xz, yz.
    quad: [f64; 6],
    /// Leaf: particle range [start, end) in tree order. Internal: children range in `nodes`.
    start: u32,
    end: u32,
    leaf: bool,
}

/// An octree over a set of sources, reusable for any number of target sets.
#[derive(Clone, Debug)]
pub struct BarnesHut {
    nodes: Vec<Node>,
    /// Sources in tree order (leaves are contiguous ranges), unpadded.
    soa: Soa,
    leaf_size: usize,
}

impl BarnesHut {
    /// Builds the tree; `leaf_size` (1..=4096) is the largest number of sources a leaf holds.
    pub fn build(sources: Sources, leaf_size: usize) -> Result<Self, GravityError> {
        if !(1..=4096).contains(&leaf_size) {
            return Err(GravityError::InvalidParameter {
                name: "leaf_size",
                value: leaf_size as f64,
                allowed: "integer in 1..=4096",
            });
        }
        if sources.len() >= u32::MAX as usize {
            return Err(GravityError::InvalidParameter {
                name: "sources.len",
                value: sources.len() as f64,
                allowed: "< 2^32 - 1",
            });
        }
        let pos = sources.pos();
        let mass = sources.mass();
        let mut tree = BarnesHut {
            nodes: Vec::new(),
            soa: Soa::with_capacity(pos.len()),
            leaf_size,
        };
        if pos.is_empty() {
            return Ok(tree);
        }
        let (lo, hi) = pos.iter().fold(
            (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let center = 0.5 * (lo + hi);
        // Slightly enlarged so that points on the upper faces fall strictly inside.
        let side = (hi - lo).max_element().max(f64::MIN_POSITIVE) * (1.0 + 1e-12);
        let mut idx: Vec<u32> = (0..pos.len() as u32).collect();
        let mut scratch = vec![0u32; pos.len()];
        tree.nodes.push(Node::empty(center, side));
        tree.build_node(0, &mut idx, &mut scratch, 0, pos, mass, 0);
        for &i in &idx {
            tree.soa.push(pos[i as usize], mass[i as usize]);
        }
        Ok(tree)
    }

    /// Number of cells (internal + leaf).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Maximum sources per leaf this tree was built with.
    pub fn leaf_size(&self) -> usize {
        self.leaf_size
    }

    #[allow(clippy::too_many_arguments)]
    fn build_node(
        &mut self,
        node: usize,
        idx: &mut [u32],
        scratch: &mut [u32],
        offset: usize,
        pos: &[DVec3],
        mass: &[f64],
        depth: u32,
    ) {
        let Node { center, side, .. } = self.nodes[node];
        if idx.len() <= self.leaf_size || depth >= MAX_DEPTH {
            let (m, com) = mass_and_com(idx.iter().map(|&i| (pos[i as usize], mass[i as usize])));
            let com = if m > 0.0 { com } else { center };
            let mut quad = [0.0; 6];
            for &i in idx.iter() {
                add_point_quad(&mut quad, pos[i as usize] - com, mass[i as usize]);
            }
            self.nodes[node] = Node {
                com,
                mass: m,
                delta: (com - center).length(),
                quad,
                start: offset as u32,
                end: (offset + idx.len()) as u32,
                leaf: true,
                ..self.nodes[node]
            };
            return;
        }
        // Counting sort by octant (stable, so the order is deterministic).
        let octant = |p: DVec3| -> usize {
            (usize::from(p.x >= center.x))
                | (usize::from(p.y >= center.y) << 1)
                | (usize::from(p.z >= center.z) << 2)
        };
        let mut counts = [0usize; 8];
        for &i in idx.iter() {
            counts[octant(pos[i as usize])] += 1;
        }
        let mut starts = [0usize; 9];
        for o in 0..8 {
            starts[o + 1] = starts[o] + counts[o];
        }
        let mut fill = starts;
        let scratch = &mut scratch[..idx.len()];
        for &i in idx.iter() {
            let o = octant(pos[i as usize]);
            scratch[fill[o]] = i;
            fill[o] += 1;
        }
        idx.copy_from_slice(scratch);
        let first_child = self.nodes.len();
        let mut children = Vec::with_capacity(8);
        for o in 0..8 {
            if counts[o] == 0 {
                continue;
            }
            let q = side * 0.25;
            let c = center
                + DVec3::new(
                    if o & 1 != 0 { q } else { -q },
                    if o & 2 != 0 { q } else { -q },
                    if o & 4 != 0 { q } else { -q },
                );
            children.push((self.nodes.len(), starts[o], starts[o + 1]));
            self.nodes.push(Node::empty(c, side * 0.5));
        }
        for &(child, a, b) in &children {
            self.build_node(
                child,
                &mut idx[a..b],
                &mut scratch[a..b],
                offset + a,
                pos,
                mass,
                depth + 1,
            );
        }
        let kids = &self.nodes[first_child..first_child + children.len()];
        let (m, com) = mass_and_com(kids.iter().map(|k| (k.com, k.mass)));
        let com = if m > 0.0 { com } else { center };
        let mut quad = [0.0; 6];
        for k in kids {
            for (q, kq) in quad.iter_mut().zip(k.quad) {
                *q += kq;
            }
            add_point_quad(&mut quad, k.com - com, k.mass);
        }
        self.nodes[node] = Node {
            com,
            mass: m,
            delta: (com - center).length(),
            quad,
            start: first_child as u32,
            end: (first_child + children.len()) as u32,
            leaf: false,
            ..self.nodes[node]
        };
    }

    /// Accelerations (m s⁻²) of `targets` due to the tree's sources, written to `out`.
    ///
    /// `theta` (opening angle, 0 < θ ≤ 1.5): smaller is more accurate and slower; θ → 0
    /// reproduces the direct sum. Softening ε applies to leaf pairs and cell monopoles
    /// (cells are accepted only at distances ≫ ε in any sensible setup, where the quadrupole
    /// correction is unsoftened). Parallel over targets, bitwise independent of thread count.
    pub fn accelerations(
        &self,
        targets: Targets,
        theta: f64,
        g: f64,
        softening_m: f64,
        out: &mut [DVec3],
    ) -> Result<(), GravityError> {
        self.accelerations_using(KernelPath::Auto, targets, theta, g, softening_m, out)
    }

    /// [`BarnesHut::accelerations`] with an explicit kernel path (tests and benchmarks).
    pub fn accelerations_using(
        &self,
        path: KernelPath,
        targets: Targets,
        theta: f64,
        g: f64,
        softening_m: f64,
        out: &mut [DVec3],
    ) -> Result<(), GravityError> {
        self.accelerations_on(&Rayon, path, targets, theta, g, softening_m, out)
    }

    /// [`BarnesHut::accelerations_using`] with its pieces (one group of targets each) on
    /// `runner`.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn accelerations_on(
        &self,
        runner: &dyn Runner,
        path: KernelPath,
        targets: Targets,
        theta: f64,
        g: f64,
        softening_m: f64,
        out: &mut [DVec3],
    ) -> Result<(), GravityError> {
        check_g_softening(g, softening_m)?;
        check_out(out.len(), targets.len())?;
        if !(theta.is_finite() && theta > 0.0 && theta <= 1.5) {
            return Err(GravityError::InvalidParameter {
                name: "theta",
                value: theta,
                allowed: "0 < theta <= 1.5",
            });
        }
        batch_fn(path)?; // availability check
        let walk = walk_fn(path.resolve());
        let eps2 = softening_m * softening_m;
        let inv_theta = 1.0 / theta;
        if self.nodes.is_empty() {
            out.fill(DVec3::ZERO);
            return Ok(());
        }
        // Targets are walked in spatially compact groups (Morton order) that share one
        // interaction list; the grouping depends only on the target positions.
        let pos = targets.pos();
        let order = morton_order(pos);
        let groups: Vec<&[u32]> = order.chunks(GROUP_SIZE).collect();
        // Scratch buffers are reused between groups; which group gets which changes no value.
        let scratch = std::sync::Mutex::new(Vec::<Scratch>::new());
        let results: Vec<Vec<DVec3>> = runner::map(runner, groups.len(), |k| {
            let idx = groups[k];
            let mut scr = scratch
                .lock()
                .expect("unpoisoned")
                .pop()
                .unwrap_or_default();
            let pts: Vec<DVec3> = idx.iter().map(|&i| pos[i as usize]).collect();
            let mut o = vec![DVec3::ZERO; pts.len()];
            walk(self, &pts, inv_theta, eps2, g, &mut o, &mut scr);
            scratch.lock().expect("unpoisoned").push(scr);
            o
        });
        for (idx, r) in groups.iter().zip(results) {
            for (&i, a) in idx.iter().zip(r) {
                out[i as usize] = a;
            }
        }
        Ok(())
    }
}

impl Node {
    fn empty(center: DVec3, side: f64) -> Self {
        Node {
            center,
            side,
            com: center,
            mass: 0.0,
            delta: 0.0,
            quad: [0.0; 6],
            start: 0,
            end: 0,
            leaf: true,
        }
    }
}

fn mass_and_com(items: impl Iterator<Item = (DVec3, f64)>) -> (f64, DVec3) {
    let (m, mx) = items.fold((0.0, DVec3::ZERO), |(m, mx), (p, mi)| (m + mi, mx + mi * p));
    (m, if m > 0.0 { mx / m } else { DVec3::ZERO })
}

/// Adds the quadrupole of point mass `m` at offset `d`: m (3 d dᵀ − |d|² I).
fn add_point_quad(q: &mut [f64; 6], d: DVec3, m: f64) {
    let r2 = d.length_squared();
    q[0] += m * (3.0 * d.x * d.x - r2);
    q[1] += m * (3.0 * d.y * d.y - r2);
    q[2] += m * (3.0 * d.z * d.z - r2);
    q[3] += m * 3.0 * d.x * d.y;
    q[4] += m * 3.0 * d.x * d.z;
    q[5] += m * 3.0 * d.y * d.z;
}

/// Target indices sorted by Morton key (ties by index), so consecutive runs are compact.
fn morton_order(pos: &[DVec3]) -> Vec<u32> {
    let (lo, hi) = pos.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let scale = ((1u64 << 21) - 1) as f64 / (hi - lo).max_element().max(f64::MIN_POSITIVE);
    let spread = |v: u64| {
        let mut x = v & 0x1F_FFFF;
        x = (x | (x << 32)) & 0x1F_0000_0000_FFFF;
        x = (x | (x << 16)) & 0x1F_0000_FF00_00FF;
        x = (x | (x << 8)) & 0x100F_00F0_0F00_F00F;
        x = (x | (x << 4)) & 0x10C3_0C30_C30C_30C3;
        x = (x | (x << 2)) & 0x1249_2492_4924_9249;
        x
    };
    let mut keyed: Vec<(u64, u32)> = pos
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let q = (*p - lo) * scale;
            let key = spread(q.x as u64) | (spread(q.y as u64) << 1) | (spread(q.z as u64) << 2);
            (key, i as u32)
        })
        .collect();
    keyed.sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// Accepted cells gathered for one group, structure of arrays padded to `LANES`.
#[derive(Default)]
struct CellList {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    m: Vec<f64>,
    q: [Vec<f64>; 6],
}

impl CellList {
    fn clear(&mut self) {
        for v in [&mut self.x, &mut self.y, &mut self.z, &mut self.m] {
            v.clear();
        }
        for v in &mut self.q {
            v.clear();
        }
    }

    fn push(&mut self, com: DVec3, m: f64, q: &[f64; 6]) {
        self.x.push(com.x);
        self.y.push(com.y);
        self.z.push(com.z);
        self.m.push(m);
        for (v, &qk) in self.q.iter_mut().zip(q) {
            v.push(qk);
        }
    }

    /// Pads with massless cells, which the kernel masks out.
    fn pad(&mut self) {
        while !self.x.len().is_multiple_of(LANES) {
            self.push(DVec3::splat(1e300), 0.0, &[0.0; 6]);
        }
    }
}

/// Per-task reusable buffers.
#[derive(Default)]
struct Scratch {
    stack: Vec<u32>,
    leaf_soa: Soa,
    cells: CellList,
}

type WalkFn = fn(&BarnesHut, &[DVec3], f64, f64, f64, &mut [DVec3], &mut Scratch);

fn walk_fn(path: KernelPath) -> WalkFn {
    match path {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the caller checked availability with `batch_fn(path)`.
        KernelPath::Avx2Fma => |t, p, it, e, g, o, s| unsafe { walk_avx2(t, p, it, e, g, o, s) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        KernelPath::Avx512 => |t, p, it, e, g, o, s| unsafe { walk_avx512(t, p, it, e, g, o, s) },
        _ => walk_portable,
    }
}

fn walk_portable(
    t: &BarnesHut,
    p: &[DVec3],
    it: f64,
    e: f64,
    g: f64,
    o: &mut [DVec3],
    s: &mut Scratch,
) {
    walk_generic(t, p, it, e, g, o, s)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn walk_avx2(
    t: &BarnesHut,
    p: &[DVec3],
    it: f64,
    e: f64,
    g: f64,
    o: &mut [DVec3],
    s: &mut Scratch,
) {
    walk_generic(t, p, it, e, g, o, s)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
fn walk_avx512(
    t: &BarnesHut,
    p: &[DVec3],
    it: f64,
    e: f64,
    g: f64,
    o: &mut [DVec3],
    s: &mut Scratch,
) {
    walk_generic(t, p, it, e, g, o, s)
}

/// One depth-first walk for a group of targets: a cell is accepted only if the criterion
/// holds for the *nearest point of the group's bounding box* (so for every target in it);
/// otherwise leaves are gathered for exact summation. Then every target sums the shared
/// lists in list order.
#[inline(always)]
fn walk_generic(
    tree: &BarnesHut,
    targets: &[DVec3],
    inv_theta: f64,
    eps2: f64,
    g: f64,
    out: &mut [DVec3],
    scr: &mut Scratch,
) {
    let nodes = &tree.nodes;
    let (lo, hi) = targets.iter().fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    scr.stack.clear();
    scr.stack.push(0);
    scr.leaf_soa.clear();
    scr.cells.clear();
    while let Some(ni) = scr.stack.pop() {
        let n = &nodes[ni as usize];
        if n.mass == 0.0 {
            continue;
        }
        // Squared distance from the centre of mass to the group's bounding box.
        let gap = (lo - n.com).max(n.com - hi).max(DVec3::ZERO);
        let r2 = gap.length_squared();
        let open = n.side.mul_add(inv_theta, n.delta);
        if open * open < r2 {
            scr.cells.push(n.com, n.mass, &n.quad);
        } else if n.leaf {
            let (a, b) = (n.start as usize, n.end as usize);
            let s = &tree.soa;
            scr.leaf_soa.x.extend_from_slice(&s.x[a..b]);
            scr.leaf_soa.y.extend_from_slice(&s.y[a..b]);
            scr.leaf_soa.z.extend_from_slice(&s.z[a..b]);
            scr.leaf_soa.m.extend_from_slice(&s.m[a..b]);
        } else {
            // Push in reverse so children are visited in octant order.
            for c in (n.start..n.end).rev() {
                scr.stack.push(c);
            }
        }
    }
    scr.leaf_soa.pad();
    scr.cells.pad();
    for (o, &p) in out.iter_mut().zip(targets) {
        let pp = sum_one_target(p, eps2, scr.leaf_soa.slices());
        let pc = sum_cells(p, eps2, &scr.cells);
        *o = g * (pc + pp);
    }
}

/// Σ over accepted cells of monopole (softened) + quadrupole accelerations, without G:
/// a = M d / (r²+ε²)^{3/2} − Q d / r⁵ + (5/2) (dᵀ Q d) d / r⁷, with d = com − target.
/// Same lane/reduction structure as the particle kernel.
#[inline(always)]
fn sum_cells(p: DVec3, eps2: f64, c: &CellList) -> DVec3 {
    let mut ax = [0.0f64; LANES];
    let mut ay = [0.0f64; LANES];
    let mut az = [0.0f64; LANES];
    for ch in 0..c.x.len() / LANES {
        let r = ch * LANES..(ch + 1) * LANES;
        let xc: &[f64; LANES] = c.x[r.clone()].try_into().unwrap();
        let yc: &[f64; LANES] = c.y[r.clone()].try_into().unwrap();
        let zc: &[f64; LANES] = c.z[r.clone()].try_into().unwrap();
        let mc: &[f64; LANES] = c.m[r.clone()].try_into().unwrap();
        let q0: &[f64; LANES] = c.q[0][r.clone()].try_into().unwrap();
        let q1: &[f64; LANES] = c.q[1][r.clone()].try_into().unwrap();
        let q2: &[f64; LANES] = c.q[2][r.clone()].try_into().unwrap();
        let q3: &[f64; LANES] = c.q[3][r.clone()].try_into().unwrap();
        let q4: &[f64; LANES] = c.q[4][r.clone()].try_into().unwrap();
        let q5: &[f64; LANES] = c.q[5][r].try_into().unwrap();
        for k in 0..LANES {
            let dx = xc[k] - p.x;
            let dy = yc[k] - p.y;
            let dz = zc[k] - p.z;
            let r2 = dz.mul_add(dz, dy.mul_add(dy, dx * dx));
            let inv_s = rsqrt(r2 + eps2);
            let mono = mc[k] * (inv_s * inv_s * inv_s);
            let inv = rsqrt(r2);
            let inv2 = inv * inv;
            let inv5 = inv2 * inv2 * inv;
            let qx = q4[k].mul_add(dz, q3[k].mul_add(dy, q0[k] * dx));
            let qy = q5[k].mul_add(dz, q1[k].mul_add(dy, q3[k] * dx));
            let qz = q2[k].mul_add(dz, q5[k].mul_add(dy, q4[k] * dx));
            let dqd = dz.mul_add(qz, dy.mul_add(qy, dx * qx));
            let t = 2.5 * dqd * inv2;
            let fx = inv5 * t.mul_add(dx, -qx);
            let fy = inv5 * t.mul_add(dy, -qy);
            let fz = inv5 * t.mul_add(dz, -qz);
            let live = mc[k] > 0.0;
            ax[k] += if live { mono.mul_add(dx, fx) } else { 0.0 };
            ay[k] += if live { mono.mul_add(dy, fy) } else { 0.0 };
            az[k] += if live { mono.mul_add(dz, fz) } else { 0.0 };
        }
    }
    DVec3::new(reduce(&ax), reduce(&ay), reduce(&az))
}
