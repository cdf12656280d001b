//! JSON has no NaN or infinity: `serde_json` writes a non-finite `f64` as `null`. A record field
//! that can be undefined (a median of no broken bonds, a spread of one sector) reads that `null`
//! back as NaN, so a record written and read again is the same record.

use serde::{Deserialize, Deserializer};

/// `#[serde(deserialize_with = "json_nan::f64_or_nan")]`: `null` reads as NaN.
pub fn f64_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// `#[serde(deserialize_with = "json_nan::f64s_or_nan")]`: a list whose `null`s read as NaN.
pub fn f64s_or_nan<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    Ok(Vec::<Option<f64>>::deserialize(d)?
        .into_iter()
        .map(|x| x.unwrap_or(f64::NAN))
        .collect())
}
