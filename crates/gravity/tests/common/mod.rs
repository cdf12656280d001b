//! Shared deterministic test helpers (no RNG crate needed).
#![allow(dead_code)]

use glam::DVec3;

/// SplitMix64: tiny, deterministic, good enough for test point clouds.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform point in a ball of radius r (rejection sampling).
    pub fn in_ball(&mut self, r: f64) -> DVec3 {
        loop {
            let p = DVec3::new(
                2.0 * self.uniform() - 1.0,
                2.0 * self.uniform() - 1.0,
                2.0 * self.uniform() - 1.0,
            );
            if p.length_squared() <= 1.0 {
                return r * p;
            }
        }
    }
}

/// Uniform random ball: N points of equal mass totalling `total_mass`.
pub fn uniform_ball(n: usize, radius: f64, total_mass: f64, seed: u64) -> (Vec<DVec3>, Vec<f64>) {
    let mut rng = Rng(seed);
    let pos = (0..n).map(|_| rng.in_ball(radius)).collect();
    (pos, vec![total_mass / n as f64; n])
}

/// A clumpy, bridge-like cloud: two dense 1 m "boulder" balls 3 m apart joined by a
/// cylinder of grains, masses spread over two decades.
pub fn bridge_cloud(n: usize, seed: u64) -> (Vec<DVec3>, Vec<f64>) {
    let mut rng = Rng(seed);
    let mut pos = Vec::with_capacity(n);
    let mut mass = Vec::with_capacity(n);
    for i in 0..n {
        let p = match i % 4 {
            0 => DVec3::new(-1.5, 0.0, 0.0) + rng.in_ball(0.5),
            1 => DVec3::new(1.5, 0.0, 0.0) + rng.in_ball(0.5),
            _ => {
                let mut q = rng.in_ball(0.4);
                q.x = 3.0 * rng.uniform() - 1.5;
                q
            }
        };
        pos.push(p);
        mass.push(10f64.powf(2.0 * rng.uniform()) * 1e-3);
    }
    (pos, mass)
}
