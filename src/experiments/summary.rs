//! The JSON summary every experiment's runs share (`summary.json` with `--out`): the
//! experiment, seed and settings, the table and what of the thesis it does not
//! reproduce, the notes, the plotting `signals`, the log's path, and the tick statistics
//! of every run (on the deterministic cost clock under `ticks`; in wall time, like every
//! wall-clock figure, under `timing`). A chapter adds its own keys after these.

use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;
use serde_json::{Map, Value, json};

use super::runner::RunRecord;
use super::{ExperimentError, RunOptions, Table};

/// What a summary is made of.
pub(crate) struct Summary<'a, S: Serialize> {
    /// The experiment's name.
    pub name: &'a str,
    /// The options it ran with.
    pub opts: &'a RunOptions,
    /// Its definition.
    pub settings: &'a S,
    /// Its table.
    pub table: &'a Table,
    /// The notes under the table.
    pub notes: &'a [String],
    /// Plotting signals.
    pub signals: Map<String, Value>,
    /// The MCAP log written, if any.
    pub log: Option<&'a PathBuf>,
    /// The runs behind the table.
    pub runs: &'a [&'a RunRecord],
    /// When the experiment started.
    pub started: Instant,
}

impl<S: Serialize> Summary<'_, S> {
    /// The summary as JSON.
    pub(crate) fn to_json(&self) -> Result<Value, ExperimentError> {
        let (mut ticks, mut wall_ticks) = (Map::new(), Map::new());
        for r in self.runs {
            ticks.insert(r.label.clone(), json!(r.ticks.0));
            wall_ticks.insert(r.label.clone(), json!(r.ticks.1));
        }
        Ok(json!({
            "experiment": self.name,
            "seed": self.opts.seed,
            "quick": self.opts.quick,
            "settings": serde_json::to_value(self.settings).map_err(ExperimentError::io)?,
            "table": self.table,
            "not_reproduced": self.table.disagreements(),
            "notes": self.notes,
            "signals": self.signals,
            "log": self.log.map(|p| p.display().to_string()),
            "ticks": ticks,
            "simulated_ticks": self.runs.iter().map(|r| r.simulated_ticks).sum::<u64>(),
            "timing": {
                "wall_s": self.started.elapsed().as_secs_f64(),
                "ticks": wall_ticks,
            },
        }))
    }
}
