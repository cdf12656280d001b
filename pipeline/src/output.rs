//! What every stage writes: `values.json`, and figures as PNG and SVG drawn the same way
//! (`[figures]`).

use anyhow::{Context, Result};
use rubble_dag::{Outputs, StageInput};
use rubble_figures::{render_png, render_svg, Figure};
use serde::{de::DeserializeOwned, Deserialize, Serialize};
use serde_json::Value;

/// `values.json`: the numbers a stage produced (read by the report and the snapshots).
pub(crate) fn json_output(values: Value) -> Outputs {
    let mut bytes = serde_json::to_vec_pretty(&values).expect("values serialise");
    bytes.push(b'\n');
    Outputs::from([("values.json".to_string(), bytes)])
}

/// `values.json` written through the stage's values type (the same bytes as [`json_output`] of
/// the equal `json!` value: keys in sorted order).
pub(crate) fn values_output<T: Serialize>(values: &T) -> Outputs {
    json_output(to_json(values))
}

/// A stage's `values.json` read through its values type. The bytes must come back unchanged
/// when written again, so a key the type lacks, a missing one or a value of another kind is an
/// error naming the stage, never a silent "missing".
pub(crate) fn parse_values<T: Serialize + DeserializeOwned>(
    stage: &str,
    bytes: &[u8],
) -> Result<T> {
    let v: T = serde_json::from_slice(bytes).with_context(|| {
        format!(
            "`{stage}`/values.json does not read as {}",
            std::any::type_name::<T>()
        )
    })?;
    let again = &json_output(to_json(&v))["values.json"];
    if again.as_slice() != bytes {
        let at = again
            .iter()
            .zip(bytes)
            .position(|(a, b)| a != b)
            .unwrap_or(again.len().min(bytes.len()));
        anyhow::bail!(
            "`{stage}`/values.json does not round-trip through {} (first difference at byte {at}): the stage wrote keys or kinds its type does not say",
            std::any::type_name::<T>()
        );
    }
    Ok(v)
}

/// A stage's values as the report reads them: through their type (an unknown key, a missing
/// one or a value of another kind is an error naming the stage), from the stage's own output or
/// from the pinned record (`rubble pin`), whose numbers are rounded and whose long arrays are
/// stand-ins (`{"#len", "#sha256"}`, read here as empty: the report never prints one).
pub(crate) fn report_values<T: DeserializeOwned>(stage: &str, bytes: &[u8]) -> Result<T> {
    fn drop_stand_ins(v: &mut Value) {
        match v {
            Value::Object(o) if o.contains_key("#len") && o.contains_key("#sha256") => {
                *v = Value::Array(vec![]);
            }
            Value::Object(o) => o.values_mut().for_each(drop_stand_ins),
            Value::Array(a) => a.iter_mut().for_each(drop_stand_ins),
            _ => {}
        }
    }
    let mut v: Value = serde_json::from_slice(bytes)
        .with_context(|| format!("`{stage}`/values.json is not JSON"))?;
    drop_stand_ins(&mut v);
    serde_json::from_value(v).with_context(|| {
        format!(
            "`{stage}`/values.json does not read as {}",
            std::any::type_name::<T>()
        )
    })
}

/// An upstream stage's values, read through their type ([`parse_values`]).
pub(crate) fn upstream_values<T: Serialize + DeserializeOwned>(
    input: &StageInput,
    stage: &str,
) -> Result<T> {
    parse_values(stage, input.upstream_file(stage, "values.json")?)
}

pub(crate) fn to_json<T: serde::Serialize>(v: &T) -> Value {
    serde_json::to_value(v).expect("config sections serialise")
}

/// PNG and SVG of one figure, plus how many points fell outside the axes (reported, not hidden).
pub(crate) fn emit(
    out: &mut Outputs,
    name: &str,
    fig: &Figure,
    dropped: &mut serde_json::Map<String, Value>,
) -> Result<()> {
    out.insert(
        format!("{name}.png"),
        render_png(fig).with_context(|| format!("rendering {name}.png"))?,
    );
    out.insert(
        format!("{name}.svg"),
        render_svg(fig)
            .with_context(|| format!("rendering {name}.svg"))?
            .into_bytes(),
    );
    dropped.insert(name.to_string(), Value::from(fig.out_of_range_total()));
    Ok(())
}

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FiguresConfig {
    pub width_px: u32,
    pub height_px: u32,
    pub damping_times_gyr: Vec<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct V {
        a: f64,
        b: Vec<f64>,
        c: Option<f64>,
    }

    fn written(v: Value) -> Vec<u8> {
        json_output(v)["values.json"].clone()
    }

    #[test]
    fn a_stage_output_reads_through_its_type_only_when_it_round_trips() {
        let ok = written(serde_json::json!({"a": 1.5, "b": [1.0], "c": null}));
        let v: V = parse_values("s", &ok).unwrap();
        assert_eq!(values_output(&v)["values.json"], ok);
        // A renamed key, a missing one, another kind: refused, naming the stage.
        for bad in [
            serde_json::json!({"a": 1.5, "b": [1.0], "c": null, "renamed": 1}),
            serde_json::json!({"a": 1.5, "c": null}),
            serde_json::json!({"a": "1.5", "b": [1.0], "c": null}),
        ] {
            let e = parse_values::<V>("stage_x", &written(bad)).unwrap_err();
            assert!(format!("{e:#}").contains("stage_x"), "{e:#}");
        }
        // The same keys, but bytes the type would not write (an integer where it writes 1.0):
        // the round trip catches it.
        let e = parse_values::<V>(
            "s",
            &written(serde_json::json!({"a": 1, "b": [], "c": null})),
        )
        .unwrap_err();
        assert!(format!("{e:#}").contains("round-trip"), "{e:#}");
    }

    #[test]
    fn the_report_reads_a_pinned_record_with_its_stand_ins_but_no_unknown_key() {
        let record = serde_json::to_vec(&serde_json::json!(
            {"a": 1.5, "b": {"#len": 61, "#sha256": "00"}, "c": 2.0}
        ))
        .unwrap();
        let v: V = report_values("s", &record).unwrap();
        assert_eq!(
            v,
            V {
                a: 1.5,
                b: vec![],
                c: Some(2.0)
            }
        );
        let renamed =
            serde_json::to_vec(&serde_json::json!({"a": 1.5, "bb": [], "c": 2.0})).unwrap();
        assert!(report_values::<V>("s", &renamed).is_err());
    }
}
