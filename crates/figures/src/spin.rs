//! Spin/size plot helpers. Convention (Pravec & Harris): x = diameter \[km\] (log),
//! y = spin rate \[rev/day\] (log).

/// Hours per day: spin rate \[rev/day\] = 24 / period \[h\].
pub const HOURS_PER_DAY: f64 = 24.0;

/// Constant `C` of the Pravec et al. (2005) tumbling damping relation `P = C τ^{1/3} D^{2/3}`
/// (P in h, τ in Gyr, D in km). Pravec, P. et al. (2005) "Tumbling asteroids", Icarus 173,
/// 108–131, after the damping-time estimate of Harris (1994, Icarus 107, 209) for rubble-pile
/// material rigidity × quality factor μQ ≈ 5×10¹² Pa. This is the source of the "relaxation
/// timescales for tumbling asteroids" lines in the paper's Fig. 1.
pub const PRAVEC2005_C: f64 = 17.0;

/// Period \[h\] → spin rate \[rev/day\].
pub fn period_h_to_rev_per_day(period_h: f64) -> f64 {
    HOURS_PER_DAY / period_h
}

/// Spin rate \[rev/day\] → period \[h\].
pub fn rev_per_day_to_period_h(rate_rev_per_day: f64) -> f64 {
    HOURS_PER_DAY / rate_rev_per_day
}

/// Period \[h\] at which the tumbling damping time equals `tau_gyr` for a body of diameter
/// `diameter_km`: `P = C τ^{1/3} D^{2/3}`. Bodies rotating *slower* (longer P) than this take
/// longer than τ to damp to principal-axis rotation.
pub fn damping_period_h(c: f64, tau_gyr: f64, diameter_km: f64) -> f64 {
    c * tau_gyr.cbrt() * diameter_km.powf(2.0 / 3.0)
}

/// Damping time \[Gyr\] for a body of given period and diameter (inverse of
/// [`damping_period_h`]): `τ = (P / (C D^{2/3}))³`.
pub fn damping_time_gyr(c: f64, period_h: f64, diameter_km: f64) -> f64 {
    (period_h / (c * diameter_km.powf(2.0 / 3.0))).powi(3)
}

/// A constant-damping-time line on spin/size axes: `n >= 2` points, log-spaced in diameter over
/// `d_min_km..=d_max_km`, as `(diameter_km, rev_per_day)`. (A straight line on log-log axes,
/// slope −2/3, so two points suffice; more are harmless.)
pub fn damping_line(
    c: f64,
    tau_gyr: f64,
    d_min_km: f64,
    d_max_km: f64,
    n: usize,
) -> Vec<(f64, f64)> {
    let n = n.max(2);
    let (l0, l1) = (d_min_km.log10(), d_max_km.log10());
    (0..n)
        .map(|i| {
            let d = 10f64.powf(l0 + (l1 - l0) * i as f64 / (n - 1) as f64);
            (d, period_h_to_rev_per_day(damping_period_h(c, tau_gyr, d)))
        })
        .collect()
}

/// A horizontal line at constant period (e.g. the 2.2 h spin barrier) in `(diameter_km,
/// rev_per_day)`.
pub fn constant_period_line(period_h: f64, d_min_km: f64, d_max_km: f64) -> Vec<(f64, f64)> {
    let f = period_h_to_rev_per_day(period_h);
    vec![(d_min_km, f), (d_max_km, f)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn period_conversions() {
        assert_eq!(period_h_to_rev_per_day(24.0), 1.0);
        assert_eq!(period_h_to_rev_per_day(2.4), 10.0);
        // 2008 TC3: P = 0.0269409 h = 97 s -> ~891 rev/day.
        let f = period_h_to_rev_per_day(0.0269409);
        assert!((f - 890.838).abs() < 1e-3, "{f}");
        assert!((rev_per_day_to_period_h(f) - 0.0269409).abs() < 1e-15);
    }

    #[test]
    fn damping_relation_scalings() {
        // Exponents: 8x diameter -> 4x period; 8x damping time -> 2x period; C at (1 Gyr, 1 km).
        assert!((damping_period_h(17.0, 1.0, 1.0) - 17.0).abs() < 1e-12);
        assert!((damping_period_h(17.0, 1.0, 8.0) - 68.0).abs() < 1e-12);
        assert!((damping_period_h(17.0, 8.0, 1.0) - 34.0).abs() < 1e-12);
        let p = damping_period_h(PRAVEC2005_C, 0.001, 0.05);
        assert!((damping_time_gyr(PRAVEC2005_C, p, 0.05) - 0.001).abs() < 1e-15);
    }

    #[test]
    fn damping_line_is_straight_with_slope_minus_two_thirds() {
        let l = damping_line(PRAVEC2005_C, 4.5, 0.001, 100.0, 6);
        assert_eq!(l.len(), 6);
        assert!((l[0].0 - 0.001).abs() < 1e-15 && (l[5].0 - 100.0).abs() < 1e-9);
        for w in l.windows(2) {
            let slope = (w[1].1.log10() - w[0].1.log10()) / (w[1].0.log10() - w[0].0.log10());
            assert!((slope + 2.0 / 3.0).abs() < 1e-12, "{slope}");
        }
    }
}
