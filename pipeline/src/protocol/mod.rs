//! The protocol study: which reading of the bridges' unstated set-up gives the paper's numbers
//! (one reading per row, L1 2–3 over seeds). Its runs are ordinary bridge settles and pulls
//! (`crate::bridges`); this stage gathers them.

pub mod config;
pub mod report;
pub mod settle_length;
pub mod values;

use crate::bridges::aggregate::*;
use crate::bridges::runs::protocol_runs;
use crate::bridges::values::Pull;
use crate::output::values_output;
use anyhow::Result;
use rubble_dag::{Outputs, StageInput};
use serde::{Deserialize, Serialize};
use values::{ProtocolReading, ProtocolValues};

/// What the protocol table reads: the study's readings.
#[derive(Serialize, Deserialize)]
pub(crate) struct ProtocolParams {
    pub protocol: crate::protocol::config::ProtocolStudy,
}

/// The protocol study's table: per reading, mean ± sd over its seeds of every headline quantity
/// (the same `describe_runs` as the §4 aggregate), beside the base.
pub(crate) fn protocol_stage(input: &StageInput, p: ProtocolParams) -> Result<Outputs> {
    let mut groups: Vec<(String, Vec<String>, Vec<Pull>)> = vec![];
    for (reading, run) in protocol_runs(&p.protocol) {
        let id = format!("pull.{}", run.id());
        let v = crate::bridges::aggregate::pull_values(input, &id)?;
        match groups.iter_mut().find(|g| g.0 == reading) {
            Some(g) => {
                g.1.push(id);
                g.2.push(v);
            }
            None => groups.push((reading, vec![id], vec![v])),
        }
    }
    let readings: Vec<ProtocolReading> = groups
        .into_iter()
        .map(|(reading, runs, rows)| ProtocolReading {
            reading,
            stats: describe_runs(&rows),
            runs,
        })
        .collect();
    Ok(values_output(&ProtocolValues {
        system: p.protocol.system.clone(),
        seeds: p.protocol.seeds.clone(),
        ramp_interval_factor: p.protocol.ramp_interval_factor,
        readings,
    }))
}
