//! Ensemble statistics over seeds.

use serde_json::{json, Value};

/// `{n, mean, sd, min, max, values}` of a sample (sd null below two values).
pub(crate) fn mean_sd(xs: &[f64]) -> Value {
    let n = xs.len() as f64;
    if xs.is_empty() {
        return json!({"n": 0});
    }
    let m = xs.iter().sum::<f64>() / n;
    let sd = if xs.len() > 1 {
        (xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        f64::NAN
    };
    let (lo, hi) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    json!({"n": xs.len(), "mean": m, "sd": if sd.is_finite() { json!(sd) } else { Value::Null },
           "min": lo, "max": hi, "values": xs})
}

/// A sample over seeds, written as [`mean_sd`] writes it: `{n, mean, sd, min, max, values}`, `sd`
/// null below two values, only `{n: 0}` when empty. The summary is kept as read, so a sample
/// read from a stage's output writes back the same bytes, and one read from the pinned record
/// (its numbers rounded) shows the record's own mean and sd.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Sample {
    pub values: Vec<f64>,
    mean: Option<f64>,
    sd: Option<f64>,
    min: Option<f64>,
    max: Option<f64>,
}

impl Sample {
    pub fn of(values: &[f64]) -> Self {
        let v = mean_sd(values);
        Self {
            values: values.to_vec(),
            mean: v["mean"].as_f64(),
            sd: v["sd"].as_f64(),
            min: v["min"].as_f64(),
            max: v["max"].as_f64(),
        }
    }
    pub fn n(&self) -> usize {
        self.values.len()
    }
    /// The mean (None when empty or undefined, as `values.json` writes it: null).
    pub fn mean(&self) -> Option<f64> {
        self.mean
    }
    /// The sample standard deviation (None below two values).
    pub fn sd(&self) -> Option<f64> {
        self.sd
    }
}

impl serde::Serialize for Sample {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        if self.values.is_empty() {
            return serde_json::json!({"n": 0}).serialize(s);
        }
        serde_json::json!({"n": self.values.len(), "mean": self.mean, "sd": self.sd,
                           "min": self.min, "max": self.max, "values": self.values})
        .serialize(s)
    }
}

impl<'de> serde::Deserialize<'de> for Sample {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        use serde::de::Error;
        #[derive(serde::Deserialize)]
        #[serde(deny_unknown_fields)]
        struct Written {
            n: usize,
            #[serde(default)]
            values: Vec<Option<f64>>,
            #[serde(default)]
            mean: Option<f64>,
            #[serde(default)]
            sd: Option<f64>,
            #[serde(default)]
            min: Option<f64>,
            #[serde(default)]
            max: Option<f64>,
        }
        let w = Written::deserialize(d)?;
        if w.n != w.values.len() {
            return Err(D::Error::custom(format!(
                "a sample says n = {} but holds {} values",
                w.n,
                w.values.len()
            )));
        }
        Ok(Sample {
            values: w
                .values
                .into_iter()
                .map(|x| x.unwrap_or(f64::NAN))
                .collect(),
            mean: w.mean,
            sd: w.sd,
            min: w.min,
            max: w.max,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_writes_as_mean_sd_and_reads_back_to_the_same_bytes() {
        for xs in [vec![], vec![1.5], vec![1.0, 2.0, 4.0]] {
            let s = Sample::of(&xs);
            let written = serde_json::to_string(&serde_json::to_value(&s).unwrap()).unwrap();
            assert_eq!(written, mean_sd(&xs).to_string());
            let back: Sample = serde_json::from_str(&written).unwrap();
            assert_eq!(back, s);
        }
        assert_eq!(Sample::of(&[1.5]).sd(), None);
        assert_eq!(Sample::of(&[1.0, 3.0]).mean(), Some(2.0));
        let lying = r#"{"n": 2, "values": [1.0]}"#;
        assert!(serde_json::from_str::<Sample>(lying).is_err());
    }
}
