//! When a bridge's geometry counts as still: the criterion of a settle that waits for its shape
//! ([`GeometryCriterion`]) and the shape measured through it ([`GeometrySample`]).

use crate::error::{invalid, Result};
use serde::{Deserialize, Serialize};

/// A settle that ends only once the bridge has stopped changing shape: its radius (at the
/// mid-plane, [`super::analysis::BridgeSection`]) and its centre packing, measured every
/// `every_s`, each spanned at most its tolerance over the last `window_fraction` of the settle's
/// elapsed time (and the E_r criterion held, as always).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometryCriterion {
    /// Between measurements \[s\].
    pub every_s: f64,
    /// The window: this last fraction of the elapsed settle time.
    pub window_fraction: f64,
    /// Largest spread (max − min) of the radius over the window \[m\].
    pub radius_tol_m: f64,
    /// Largest spread of the centre packing fraction over the window.
    pub packing_tol: f64,
}

impl GeometryCriterion {
    pub(crate) fn validate(&self) -> Result<()> {
        for (n, v) in [
            ("geometry.every_s", self.every_s),
            ("geometry.radius_tol_m", self.radius_tol_m),
            ("geometry.packing_tol", self.packing_tol),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(invalid(n, v, "finite and > 0"));
            }
        }
        if !(self.window_fraction > 0.0 && self.window_fraction < 1.0) {
            return Err(invalid(
                "geometry.window_fraction",
                self.window_fraction,
                "in (0, 1)",
            ));
        }
        Ok(())
    }

    /// Whether `samples` (time order) show the geometry still at time `t_s`: at least three
    /// measurements in the window, the first within one interval of its start, every one
    /// measured, and each quantity's spread within its tolerance.
    pub fn still(&self, samples: &[GeometrySample], t_s: f64) -> bool {
        let start = t_s * (1.0 - self.window_fraction);
        let w: Vec<&GeometrySample> = samples.iter().filter(|g| g.t_s >= start).collect();
        let spread = |f: &dyn Fn(&GeometrySample) -> f64| {
            let v: Vec<f64> = w.iter().map(|g| f(g)).collect();
            if v.iter().any(|x| !x.is_finite()) {
                return f64::INFINITY;
            }
            v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                - v.iter().cloned().fold(f64::INFINITY, f64::min)
        };
        w.len() >= 3
            && w[0].t_s <= start + self.every_s
            && spread(&|g| g.radius_m) <= self.radius_tol_m
            && spread(&|g| g.centre_packing_fraction) <= self.packing_tol
    }
}

/// The bridge's shape at one settle time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GeometrySample {
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub t_s: f64,
    /// Half-density radius at the mid-plane \[m\] (NaN where no edge was found).
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub radius_m: f64,
    #[serde(deserialize_with = "crate::json_nan::f64_or_nan")]
    pub centre_packing_fraction: f64,
}
