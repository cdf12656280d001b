//! Exact direct summation.
//!
//! The inner loop runs over structure-of-arrays copies of the sources, `LANES` sources at a
//! time with `LANES` independent accumulators, so LLVM emits packed AVX2/AVX-512 code. The
//! same `#[inline(always)]` source is instantiated in a portable function and in functions
//! compiled with `#[target_feature]`, chosen at run time. All arithmetic that could be fused
//! is written as explicit `mul_add`, and `1/sqrt` is computed by integer bit manipulation plus
//! Newton steps (no hardware approximation instructions), so every path produces the same bits.

use crate::runner::{self, Rayon, Runner};
use crate::{check_g_softening, check_out, GravityError, Sources, Targets};
use glam::DVec3;
use rayon::prelude::*;

/// Sources processed per inner-loop step (one AVX-512 register of f64, two AVX2 registers).
pub(crate) const LANES: usize = 8;

/// Targets handed to one rayon task; fixed, so results do not depend on scheduling.
const TARGET_CHUNK: usize = 32;

/// `1/sqrt(x)` for `x > 0` to within about one ulp, using only operations with exactly
/// specified IEEE results (integer ops, mul, fused mul_add), so all code paths agree bitwise.
///
/// Initial guess: the classic exponent-halving bit trick with Lomont's f64 constant (max
/// relative error 3.4e-2); four Newton steps take it to 1.75e-3, 4.6e-6, 3.2e-11, then
/// rounding-limited. Tests check the error against `1.0 / x.sqrt()`.
#[inline(always)]
pub(crate) fn rsqrt(x: f64) -> f64 {
    const MAGIC: u64 = 0x5FE6_EB50_C7B5_37A9;
    let mut y = f64::from_bits(MAGIC.wrapping_sub(x.to_bits() >> 1));
    let neg_half_x = -0.5 * x;
    for _ in 0..4 {
        // y * (1.5 - x/2 * y^2)
        y *= (neg_half_x * y).mul_add(y, 1.5);
    }
    y
}

/// Structure-of-arrays copy of sources, padded with massless points to a multiple of
/// `LANES` (massless padding contributes exactly zero).
#[derive(Clone, Debug, Default)]
pub(crate) struct Soa {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
    pub m: Vec<f64>,
}

impl Soa {
    pub fn with_capacity(n: usize) -> Self {
        let n = n.div_ceil(LANES) * LANES;
        Self {
            x: Vec::with_capacity(n),
            y: Vec::with_capacity(n),
            z: Vec::with_capacity(n),
            m: Vec::with_capacity(n),
        }
    }

    pub fn from_sources(s: &Sources) -> Self {
        let mut soa = Self::with_capacity(s.len());
        for (p, &m) in s.pos().iter().zip(s.mass()) {
            soa.push(*p, m);
        }
        soa.pad();
        soa
    }

    pub fn clear(&mut self) {
        self.x.clear();
        self.y.clear();
        self.z.clear();
        self.m.clear();
    }

    #[inline]
    pub fn push(&mut self, p: DVec3, m: f64) {
        self.x.push(p.x);
        self.y.push(p.y);
        self.z.push(p.z);
        self.m.push(m);
    }

    /// Pads to a multiple of `LANES` with massless points at the origin.
    pub fn pad(&mut self) {
        while !self.x.len().is_multiple_of(LANES) {
            self.push(DVec3::ZERO, 0.0);
        }
    }

    pub fn slices(&self) -> SoaSlices<'_> {
        SoaSlices {
            x: &self.x,
            y: &self.y,
            z: &self.z,
            m: &self.m,
        }
    }
}

/// Borrowed, padded SoA sources (all four slices have the same length, a multiple of LANES).
#[derive(Clone, Copy, Debug)]
pub(crate) struct SoaSlices<'a> {
    pub x: &'a [f64],
    pub y: &'a [f64],
    pub z: &'a [f64],
    pub m: &'a [f64],
}

/// Σ_j m_j (x_j − x_i) / (|x_j − x_i|² + ε²)^{3/2} over padded SoA sources (without G).
///
/// Lane `k` accumulates sources `j ≡ k (mod LANES)` in increasing `j`; the lanes are then
/// combined in a fixed pairwise order. Pairs at exactly zero squared distance are skipped.
#[inline(always)]
pub(crate) fn sum_one_target(p: DVec3, eps2: f64, s: SoaSlices) -> DVec3 {
    let mut ax = [0.0f64; LANES];
    let mut ay = [0.0f64; LANES];
    let mut az = [0.0f64; LANES];
    let it =
        s.x.chunks_exact(LANES)
            .zip(s.y.chunks_exact(LANES))
            .zip(s.z.chunks_exact(LANES))
            .zip(s.m.chunks_exact(LANES));
    for (((xc, yc), zc), mc) in it {
        for k in 0..LANES {
            let dx = xc[k] - p.x;
            let dy = yc[k] - p.y;
            let dz = zc[k] - p.z;
            let r2 = dz.mul_add(dz, dy.mul_add(dy, dx.mul_add(dx, eps2)));
            let inv = rsqrt(r2);
            let w = mc[k] * (inv * inv * inv);
            let w = if r2 > 0.0 { w } else { 0.0 };
            ax[k] = w.mul_add(dx, ax[k]);
            ay[k] = w.mul_add(dy, ay[k]);
            az[k] = w.mul_add(dz, az[k]);
        }
    }
    DVec3::new(reduce(&ax), reduce(&ay), reduce(&az))
}

/// Fixed pairwise reduction of the lane accumulators.
#[inline(always)]
pub(crate) fn reduce(a: &[f64; LANES]) -> f64 {
    ((a[0] + a[4]) + (a[2] + a[6])) + ((a[1] + a[5]) + (a[3] + a[7]))
}

#[inline(always)]
fn batch_generic(targets: &[DVec3], s: SoaSlices, eps2: f64, g: f64, out: &mut [DVec3]) {
    for (o, p) in out.iter_mut().zip(targets) {
        *o = g * sum_one_target(*p, eps2, s);
    }
}

fn batch_portable(targets: &[DVec3], s: SoaSlices, eps2: f64, g: f64, out: &mut [DVec3]) {
    batch_generic(targets, s, eps2, g, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn batch_avx2(targets: &[DVec3], s: SoaSlices, eps2: f64, g: f64, out: &mut [DVec3]) {
    batch_generic(targets, s, eps2, g, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
fn batch_avx512(targets: &[DVec3], s: SoaSlices, eps2: f64, g: f64, out: &mut [DVec3]) {
    batch_generic(targets, s, eps2, g, out)
}

/// Which compiled instance of the (bitwise identical) kernels to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KernelPath {
    /// Best available on this CPU (AVX-512 > AVX2+FMA > portable).
    Auto,
    /// Plain Rust, no target features (uses software `fma` where the CPU lacks it).
    Portable,
    /// x86-64 AVX2 + FMA.
    Avx2Fma,
    /// x86-64 AVX-512F.
    Avx512,
}

impl KernelPath {
    /// Whether this path can run on the current CPU.
    pub fn is_available(self) -> bool {
        match self {
            KernelPath::Auto | KernelPath::Portable => true,
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx2Fma => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(target_arch = "x86_64")]
            KernelPath::Avx512 => {
                std::arch::is_x86_feature_detected!("avx512f")
                    && std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// Resolves `Auto` to the concrete best path.
    pub fn resolve(self) -> KernelPath {
        match self {
            KernelPath::Auto => [KernelPath::Avx512, KernelPath::Avx2Fma]
                .into_iter()
                .find(|p| p.is_available())
                .unwrap_or(KernelPath::Portable),
            p => p,
        }
    }
}

/// Name of the kernel path `Auto` selects on this CPU (for logs and benchmarks).
pub fn kernel_name() -> &'static str {
    match KernelPath::Auto.resolve() {
        KernelPath::Avx512 => "avx512f",
        KernelPath::Avx2Fma => "avx2+fma",
        _ => "portable",
    }
}

pub(crate) type BatchFn = fn(&[DVec3], SoaSlices, f64, f64, &mut [DVec3]);

/// Returns the batch function for a path, or an error if the CPU cannot run it.
pub(crate) fn batch_fn(path: KernelPath) -> Result<BatchFn, GravityError> {
    let path = path.resolve();
    if !path.is_available() {
        return Err(GravityError::UnsupportedKernel {
            path: format!("{path:?}"),
        });
    }
    Ok(match path {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: availability of the target features was checked above.
        KernelPath::Avx2Fma => |t, s, e, g, o| unsafe { batch_avx2(t, s, e, g, o) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: as above.
        KernelPath::Avx512 => |t, s, e, g, o| unsafe { batch_avx512(t, s, e, g, o) },
        _ => batch_portable,
    })
}

/// Exact direct-sum accelerations (m s⁻²) of `targets` due to `sources`, written to `out`.
///
/// `a_i = G Σ_j m_j (x_j − x_i) / (|x_j − x_i|² + ε²)^{3/2}`, ε = `softening_m`; pairs at
/// exactly zero separation (the self term when targets are the sources) are skipped.
/// Parallel over targets; bitwise independent of the rayon thread count.
pub fn direct_accelerations(
    targets: Targets,
    sources: Sources,
    g: f64,
    softening_m: f64,
    out: &mut [DVec3],
) -> Result<(), GravityError> {
    direct_accelerations_using(KernelPath::Auto, targets, sources, g, softening_m, out)
}

/// [`direct_accelerations`] with an explicit kernel path (for tests and benchmarks).
pub fn direct_accelerations_using(
    path: KernelPath,
    targets: Targets,
    sources: Sources,
    g: f64,
    softening_m: f64,
    out: &mut [DVec3],
) -> Result<(), GravityError> {
    direct_accelerations_on(&Rayon, path, targets, sources, g, softening_m, out)
}

/// [`direct_accelerations_using`] with its pieces (32 targets each) on `runner`.
pub(crate) fn direct_accelerations_on(
    runner: &dyn Runner,
    path: KernelPath,
    targets: Targets,
    sources: Sources,
    g: f64,
    softening_m: f64,
    out: &mut [DVec3],
) -> Result<(), GravityError> {
    check_g_softening(g, softening_m)?;
    check_out(out.len(), targets.len())?;
    let f = batch_fn(path)?;
    let soa = Soa::from_sources(&sources);
    let s = soa.slices();
    let eps2 = softening_m * softening_m;
    let t = targets.pos();
    runner::chunks_mut(runner, out, TARGET_CHUNK, |k, o| {
        let a = k * TARGET_CHUNK;
        f(&t[a..a + o.len()], s, eps2, g, o)
    });
    Ok(())
}

/// Bodies per block of the symmetric self-gravity kernel (a multiple of `LANES`). Fixed, so
/// the summation order never depends on the number of threads.
const SELF_BLOCK: usize = 256;

/// Per-block acceleration accumulators (without G), structure of arrays.
#[derive(Clone, Debug)]
struct BlockAcc {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
}

/// Tile (I, J), I ≠ J: every pair (i ∈ I, j ∈ J) once; `a_i += m_j w d`, `a_j −= m_i w d`
/// with `w = 1/(r²+ε²)^{3/2}`. The `j` side is vectorised; `i` runs over the real bodies of
/// block I in order (two at a time, which halves the `a_j` loads and stores but keeps each
/// accumulator's order of terms), so every accumulator receives its terms in a fixed order.
#[inline(always)]
fn tile_generic(
    bi: SoaSlices,
    ni: usize,
    bj: SoaSlices,
    eps2: f64,
    acc_i: &mut BlockAcc,
    acc_j: &mut BlockAcc,
) {
    let mut i = 0;
    while i + 2 <= ni {
        tile_rows::<2>(bi, i, bj, eps2, acc_i, acc_j);
        i += 2;
    }
    if i < ni {
        tile_rows::<1>(bi, i, bj, eps2, acc_i, acc_j);
    }
}

/// Rows `i0 .. i0 + R` of block I against all of block J (see [`tile_generic`]).
#[inline(always)]
fn tile_rows<const R: usize>(
    bi: SoaSlices,
    i0: usize,
    bj: SoaSlices,
    eps2: f64,
    acc_i: &mut BlockAcc,
    acc_j: &mut BlockAcc,
) {
    let px: [f64; R] = std::array::from_fn(|r| bi.x[i0 + r]);
    let py: [f64; R] = std::array::from_fn(|r| bi.y[i0 + r]);
    let pz: [f64; R] = std::array::from_fn(|r| bi.z[i0 + r]);
    let mi: [f64; R] = std::array::from_fn(|r| bi.m[i0 + r]);
    let mut ax = [[0.0f64; LANES]; R];
    let mut ay = [[0.0f64; LANES]; R];
    let mut az = [[0.0f64; LANES]; R];
    let nc = bj.x.len() / LANES;
    for c in 0..nc {
        let rg = c * LANES..(c + 1) * LANES;
        let xc: &[f64; LANES] = bj.x[rg.clone()].try_into().unwrap();
        let yc: &[f64; LANES] = bj.y[rg.clone()].try_into().unwrap();
        let zc: &[f64; LANES] = bj.z[rg.clone()].try_into().unwrap();
        let mc: &[f64; LANES] = bj.m[rg.clone()].try_into().unwrap();
        let mut jx: [f64; LANES] = acc_j.x[rg.clone()].try_into().unwrap();
        let mut jy: [f64; LANES] = acc_j.y[rg.clone()].try_into().unwrap();
        let mut jz: [f64; LANES] = acc_j.z[rg.clone()].try_into().unwrap();
        for r in 0..R {
            for k in 0..LANES {
                let dx = xc[k] - px[r];
                let dy = yc[k] - py[r];
                let dz = zc[k] - pz[r];
                let r2 = dz.mul_add(dz, dy.mul_add(dy, dx.mul_add(dx, eps2)));
                let inv = rsqrt(r2);
                let w = inv * inv * inv;
                let w = if r2 > 0.0 { w } else { 0.0 };
                let wi = mc[k] * w;
                let wj = -(mi[r] * w);
                ax[r][k] = wi.mul_add(dx, ax[r][k]);
                ay[r][k] = wi.mul_add(dy, ay[r][k]);
                az[r][k] = wi.mul_add(dz, az[r][k]);
                jx[k] = wj.mul_add(dx, jx[k]);
                jy[k] = wj.mul_add(dy, jy[k]);
                jz[k] = wj.mul_add(dz, jz[k]);
            }
        }
        acc_j.x[rg.clone()].copy_from_slice(&jx);
        acc_j.y[rg.clone()].copy_from_slice(&jy);
        acc_j.z[rg].copy_from_slice(&jz);
    }
    for r in 0..R {
        acc_i.x[i0 + r] += reduce(&ax[r]);
        acc_i.y[i0 + r] += reduce(&ay[r]);
        acc_i.z[i0 + r] += reduce(&az[r]);
    }
}

/// Diagonal tile (I, I): each body of the block against all bodies of the block (the self
/// term is removed by the zero-distance rule).
#[inline(always)]
fn diag_generic(b: SoaSlices, n: usize, eps2: f64, acc: &mut BlockAcc) {
    for i in 0..n {
        let a = sum_one_target(DVec3::new(b.x[i], b.y[i], b.z[i]), eps2, b);
        acc.x[i] += a.x;
        acc.y[i] += a.y;
        acc.z[i] += a.z;
    }
}

type TileFn = fn(SoaSlices, usize, SoaSlices, f64, &mut BlockAcc, &mut BlockAcc);
type DiagFn = fn(SoaSlices, usize, f64, &mut BlockAcc);

fn tile_portable(
    bi: SoaSlices,
    ni: usize,
    bj: SoaSlices,
    e: f64,
    ai: &mut BlockAcc,
    aj: &mut BlockAcc,
) {
    tile_generic(bi, ni, bj, e, ai, aj)
}
fn diag_portable(b: SoaSlices, n: usize, e: f64, a: &mut BlockAcc) {
    diag_generic(b, n, e, a)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn tile_avx2(
    bi: SoaSlices,
    ni: usize,
    bj: SoaSlices,
    e: f64,
    ai: &mut BlockAcc,
    aj: &mut BlockAcc,
) {
    tile_generic(bi, ni, bj, e, ai, aj)
}
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn diag_avx2(b: SoaSlices, n: usize, e: f64, a: &mut BlockAcc) {
    diag_generic(b, n, e, a)
}
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
fn tile_avx512(
    bi: SoaSlices,
    ni: usize,
    bj: SoaSlices,
    e: f64,
    ai: &mut BlockAcc,
    aj: &mut BlockAcc,
) {
    tile_generic(bi, ni, bj, e, ai, aj)
}
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx2,fma")]
fn diag_avx512(b: SoaSlices, n: usize, e: f64, a: &mut BlockAcc) {
    diag_generic(b, n, e, a)
}

fn self_fns(path: KernelPath) -> Result<(TileFn, DiagFn), GravityError> {
    batch_fn(path)?; // availability check
    Ok(match path.resolve() {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: availability checked above.
        KernelPath::Avx2Fma => (
            |bi, ni, bj, e, ai, aj| unsafe { tile_avx2(bi, ni, bj, e, ai, aj) },
            |b, n, e, a| unsafe { diag_avx2(b, n, e, a) },
        ),
        #[cfg(target_arch = "x86_64")]
        // SAFETY: availability checked above.
        KernelPath::Avx512 => (
            |bi, ni, bj, e, ai, aj| unsafe { tile_avx512(bi, ni, bj, e, ai, aj) },
            |b, n, e, a| unsafe { diag_avx512(b, n, e, a) },
        ),
        _ => (tile_portable, diag_portable),
    })
}

/// Round-robin ("circle method") schedule over `b` blocks: each round is a set of disjoint
/// block pairs, and every unordered pair of distinct blocks appears in exactly one round.
fn round_robin(b: usize) -> Vec<Vec<(usize, usize)>> {
    let m = b + (b % 2); // add a dummy block when b is odd
    let mut rounds = Vec::new();
    for r in 0..m.saturating_sub(1) {
        let mut round = Vec::new();
        let mut push = |x: usize, y: usize| {
            if x < b && y < b {
                round.push((x.min(y), x.max(y)));
            }
        };
        push(r, m - 1);
        for k in 1..m / 2 {
            push((r + k) % (m - 1), (r + m - 1 - k) % (m - 1));
        }
        rounds.push(round);
    }
    rounds
}

/// Self-gravity of one group (`targets == sources`), exact direct sum, visiting each
/// unordered pair once (the force on `j` from `i` is minus the one on `i` from `j`, times
/// the mass ratio), which halves the work compared with [`direct_accelerations`].
///
/// Same physics as `direct_accelerations(sources.as_targets(), sources, ..)`; the results
/// differ only by rounding (a different, but equally fixed, summation order). Blocks of
/// 256 bodies are paired in round-robin rounds whose tiles touch disjoint blocks, so the
/// tiles of a round run in parallel without changing any accumulator's order of terms:
/// bitwise independent of the thread count.
pub fn direct_self_accelerations(
    sources: Sources,
    g: f64,
    softening_m: f64,
    out: &mut [DVec3],
) -> Result<(), GravityError> {
    direct_self_accelerations_using(KernelPath::Auto, sources, g, softening_m, out)
}

/// [`direct_self_accelerations`] with an explicit kernel path (for tests and benchmarks).
pub fn direct_self_accelerations_using(
    path: KernelPath,
    sources: Sources,
    g: f64,
    softening_m: f64,
    out: &mut [DVec3],
) -> Result<(), GravityError> {
    direct_self_accelerations_on(&Rayon, path, sources, g, softening_m, out)
}

/// [`direct_self_accelerations_using`] with its pieces (the diagonal blocks, then each round's
/// tiles) on `runner`.
pub(crate) fn direct_self_accelerations_on(
    runner: &dyn Runner,
    path: KernelPath,
    sources: Sources,
    g: f64,
    softening_m: f64,
    out: &mut [DVec3],
) -> Result<(), GravityError> {
    use std::sync::Mutex;
    check_g_softening(g, softening_m)?;
    check_out(out.len(), sources.len())?;
    let (tile, diag) = self_fns(path)?;
    let n = sources.len();
    let soa = Soa::from_sources(&sources);
    let s = soa.slices();
    let eps2 = softening_m * softening_m;
    let nb = n.div_ceil(SELF_BLOCK);
    let block = |b: usize| {
        let a = b * SELF_BLOCK;
        let e = ((b + 1) * SELF_BLOCK).min(s.x.len());
        let sl = SoaSlices {
            x: &s.x[a..e],
            y: &s.y[a..e],
            z: &s.z[a..e],
            m: &s.m[a..e],
        };
        (sl, (n - a).min(SELF_BLOCK))
    };
    let accs: Vec<Mutex<BlockAcc>> = (0..nb)
        .map(|b| {
            let len = block(b).0.x.len();
            Mutex::new(BlockAcc {
                x: vec![0.0; len],
                y: vec![0.0; len],
                z: vec![0.0; len],
            })
        })
        .collect();
    runner.for_each(nb, &|b| {
        let (sl, real) = block(b);
        diag(sl, real, eps2, &mut accs[b].lock().unwrap());
    });
    for round in round_robin(nb) {
        runner.for_each(round.len(), &|k| {
            let (bi, bj) = round[k];
            let (si, ni) = block(bi);
            let (sj, _) = block(bj);
            // Tiles of one round touch disjoint blocks: these locks never contend.
            let mut ai = accs[bi].lock().unwrap();
            let mut aj = accs[bj].lock().unwrap();
            tile(si, ni, sj, eps2, &mut ai, &mut aj);
        });
    }
    for (b, acc) in accs.into_iter().enumerate() {
        let acc = acc.into_inner().unwrap();
        let a = b * SELF_BLOCK;
        for (k, o) in out[a..(a + SELF_BLOCK).min(n)].iter_mut().enumerate() {
            *o = g * DVec3::new(acc.x[k], acc.y[k], acc.z[k]);
        }
    }
    Ok(())
}

/// Total gravitational potential energy (J) of the sources:
/// `U = −G Σ_{i<j} m_i m_j / sqrt(|x_i − x_j|² + ε²)`, with exactly coincident pairs skipped
/// when ε = 0 (matching the force). Computed with exact `sqrt` and division in f64; the
/// order of summation is fixed (per `i` over `j > i`, then over `i`), so it is deterministic.
pub fn direct_potential(sources: Sources, g: f64, softening_m: f64) -> Result<f64, GravityError> {
    check_g_softening(g, softening_m)?;
    let pos = sources.pos();
    let mass = sources.mass();
    let eps2 = softening_m * softening_m;
    let rows: Vec<f64> = (0..pos.len())
        .into_par_iter()
        .map(|i| {
            let mut sum = 0.0;
            for j in i + 1..pos.len() {
                let r2 = (pos[j] - pos[i]).length_squared() + eps2;
                if r2 > 0.0 {
                    sum += mass[j] / r2.sqrt();
                }
            }
            mass[i] * sum
        })
        .collect();
    Ok(-g * rows.iter().sum::<f64>())
}

#[cfg(test)]
mod tests {
    use super::round_robin;

    #[test]
    fn round_robin_covers_every_pair_once_with_disjoint_rounds() {
        for b in 0..12 {
            let mut seen = vec![vec![0u32; b]; b];
            for round in round_robin(b) {
                let mut used = vec![false; b];
                for (x, y) in round {
                    assert!(x < y);
                    assert!(!used[x] && !used[y], "block reused within a round");
                    used[x] = true;
                    used[y] = true;
                    seen[x][y] += 1;
                }
            }
            for (x, row) in seen.iter().enumerate() {
                for (y, &count) in row.iter().enumerate().skip(x + 1) {
                    assert_eq!(count, 1, "b = {b}, pair ({x}, {y})");
                }
            }
        }
    }
}
