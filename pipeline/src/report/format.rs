//! How the report prints numbers and ensembles.

use serde_json::Value;

pub(crate) fn sig(x: f64) -> String {
    if x == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&x.abs()) {
        format!("{}", (x * 1e4).round() / 1e4)
            .chars()
            .take(10)
            .collect()
    } else {
        format!("{x:.4e}")
    }
}

/// `mean ± sd (n = …)`, `mean (n = …)` without a spread, the bare value outside an ensemble.
pub(crate) fn stat_text(mean: Option<f64>, sd: Option<f64>, n: Option<u64>) -> String {
    match (mean, sd, n) {
        (Some(m), Some(sd), Some(n)) => format!("{} ± {} (n = {n})", sig(m), sig(sd)),
        (Some(m), None, Some(n)) => format!("{} (n = {n})", sig(m)),
        (Some(m), _, None) => sig(m),
        (None, ..) => "—".into(),
    }
}

/// An interval `[low, high]` as the table prints it: `low – high`, `≥ low` or `≤ high` where one
/// side is open, the bare value where it is a point.
pub(crate) fn band_text(band: [f64; 2]) -> String {
    match (band[0].is_finite(), band[1].is_finite()) {
        (true, true) if band[0] == band[1] => sig(band[0]),
        (true, true) => format!("{} – {}", sig(band[0]), sig(band[1])),
        (true, false) => format!("≥ {}", sig(band[0])),
        (false, true) => format!("≤ {}", sig(band[1])),
        (false, false) => "any".into(),
    }
}

/// [`stat_text`] of a typed sample, in `scale` units.
pub(crate) fn sample_text(s: &crate::stats::Sample, scale: f64) -> String {
    stat_text(
        s.mean().map(|m| m * scale),
        s.sd().map(|m| m * scale),
        Some(s.n() as u64),
    )
}

/// A number as `values.json` writes it (`0.0`, `2.5e-5`): the report quotes parameters the way
/// the stage files show them.
pub(crate) fn json_num(x: f64) -> String {
    Value::from(x).to_string()
}

/// A value as `values.json` writes it, on one line (`[1,2,3]`, `{"mode":"direct",…}`).
pub(crate) fn json_text<T: serde::Serialize>(x: &T) -> String {
    serde_json::to_value(x).map_or("?".into(), |v| v.to_string())
}
