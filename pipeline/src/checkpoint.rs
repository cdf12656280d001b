//! The experiments' checkpoint sink over the DAG's digested checkpoint files.

use rubble_dag::checkpoint::FileCheckpoints;
use rubble_dag::StageInput;
use serde::Serialize;

/// A stage's checkpoints in its scratch folder, saved as often as `--checkpoint-every` says.
pub(crate) struct StageCheckpoints(pub FileCheckpoints);

impl StageCheckpoints {
    pub fn new(input: &StageInput, name: &str) -> Self {
        StageCheckpoints(FileCheckpoints::new(input, name))
    }
}

impl std::ops::Deref for StageCheckpoints {
    type Target = FileCheckpoints;
    fn deref(&self) -> &FileCheckpoints {
        &self.0
    }
}

impl std::ops::DerefMut for StageCheckpoints {
    fn deref_mut(&mut self) -> &mut FileCheckpoints {
        &mut self.0
    }
}

impl<C: Serialize> rubble_experiments::Checkpoints<C> for StageCheckpoints {
    fn due(&mut self) -> bool {
        // Under the fail point the first check writes a checkpoint: however fast the machine,
        // the stage pauses before it can finish.
        failpoint_armed() || self.0.due()
    }
    fn save(&mut self, c: &C) -> rubble_experiments::Result<()> {
        self.0
            .write(c)
            .map_err(rubble_experiments::ExperimentError::Checkpoint)?;
        pause_if_asked();
        Ok(())
    }
}

fn failpoint_armed() -> bool {
    std::env::var("RUBBLE_FAILPOINT").as_deref() == Ok("pause-after-checkpoint")
}

/// A fail point for the kill and resume tests: with `RUBBLE_FAILPOINT=pause-after-checkpoint` a
/// stage writes a checkpoint at its first check and then waits there until it is killed, so a
/// test kills it at a known point instead of racing the simulation's speed.
fn pause_if_asked() {
    if failpoint_armed() {
        loop {
            std::thread::sleep(std::time::Duration::from_secs(3600));
        }
    }
}
