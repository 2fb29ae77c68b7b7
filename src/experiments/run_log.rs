//! The MCAP log of an experiment (`--out DIR` writes `DIR/run.mcap`, zstd-compressed).
//!
//! Every run of the experiment is one segment of one time axis: the runs follow each
//! other in the order of the table, each starting where the previous one ended, and a
//! metadata record `run` (`label`, `index`, `start_s`, `end_s`) precedes the messages of
//! each. Topics (no spaces):
//!
//! * `/desired` (`q`, `qd`, `qdd`), `/measured` (`q`, `qd`: what the controller saw),
//!   `/command` (`u`: N m or V), `/prediction` (`f`: the controller's model output), per
//!   kept tick;
//! * `/latency` (`us`: the tick's latency on the deterministic cost clock);
//! * `/learner` (`samples_learned`, `samples_refused`, `fallbacks`, `background_steps`,
//!   `overruns`: the controller's running counters);
//! * `/cycles/<run>` (`joint_deg`, per joint, and `task_mm` where measured) at the end
//!   of every complete cycle.
//!
//! Every [`LogSettings::every`]-th tick is kept (10 by default: 100 Hz, plenty for
//! plots of these trajectories; the summary's tick statistics cover every tick).

use std::path::{Path, PathBuf};

use invdyn_sim::McapLog;

use super::ExperimentError;
use super::closed_loop::Tick;
use super::limits::DT;
use super::runner::RunRecord;

/// What runs keep for the log.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogSettings {
    /// Keep every this-many-th tick.
    pub every: usize,
}

impl Default for LogSettings {
    fn default() -> Self {
        Self { every: 10 }
    }
}

/// The decimated trace of one run, kept in memory until the log is written (runs go in
/// parallel; the log is written in table order once they are done).
#[derive(Debug, Clone)]
pub struct RunTrace {
    n: usize,
    every: usize,
    since: usize,
    /// Ticks seen: the run's own time axis is `ticks * DT` (a swapped plant restarts
    /// its clock; the run's does not).
    ticks: u64,
    t: Vec<f64>,
    /// Per kept tick: q, qd, qdd desired; q, qd measured; u; f (7 n values); latency and
    /// 5 counters.
    rows: Vec<f64>,
    /// Per cycle: end time and the per-joint error.
    cycles: Vec<(f64, Vec<f64>)>,
}

impl RunTrace {
    /// An empty trace of an `n`-joint run keeping every `every`-th tick.
    pub fn new(n: usize, every: usize) -> Self {
        Self {
            n,
            every: every.max(1),
            since: 0,
            ticks: 0,
            t: Vec::new(),
            rows: Vec::new(),
            cycles: Vec::new(),
        }
    }

    fn width(&self) -> usize {
        7 * self.n + 6
    }

    /// Keeps tick `t` if it is due.
    pub(crate) fn tick(&mut self, t: &Tick<'_>) {
        self.ticks += 1;
        self.since += 1;
        if self.since < self.every {
            return;
        }
        self.since = 0;
        let c = t.controller.counters();
        self.t.push(self.ticks as f64 * DT);
        for part in [
            t.q_des,
            t.qd_des,
            t.qdd_des,
            &t.measured.q[..],
            &t.measured.qd[..],
            t.command,
            t.controller.prediction(),
        ] {
            self.rows.extend_from_slice(part);
        }
        self.rows.extend_from_slice(&[
            t.controller.last_latency_ns() as f64 * 1e-3,
            c.samples_learned as f64,
            c.refused as f64,
            c.fallbacks as f64,
            c.background_steps as f64,
            c.overruns as f64,
        ]);
    }

    /// A complete cycle ended (at the last tick seen) with these per-joint errors.
    pub(crate) fn cycle(&mut self, joint_deg: &[f64]) {
        self.cycles
            .push((self.ticks as f64 * DT, joint_deg.to_vec()));
    }
}

/// A run label as one segment of an MCAP topic: letters, digits, `-`, `.` and `_` kept,
/// every other run of characters (spaces, commas, parentheses) one `_` (e.g. `LWPR RBD`
/// -> `LWPR_RBD`), so that topics hold no spaces.
pub fn topic_segment(label: &str) -> String {
    let mut out = String::with_capacity(label.len());
    for c in label.chars() {
        if c.is_ascii_alphanumeric() || matches!(c, '-' | '.' | '_') {
            out.push(c);
        } else if !out.ends_with('_') {
            out.push('_');
        }
    }
    out.trim_matches('_').to_string()
}

/// A channel of an experiment's own, beside the runs' (e.g. chapter 5's prediction
/// times): messages of scalar fields at times on the log's axis.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Topic (no spaces).
    pub topic: String,
    /// Field names.
    pub fields: Vec<String>,
    /// `(time s, one value per field)`.
    pub rows: Vec<(f64, Vec<f64>)>,
}

/// The log of `runs` in `out` (`--out`), if there is one: [`write()`]'s path, or `None`.
pub fn write_to(
    out: Option<&Path>,
    runs: &[&RunRecord],
) -> Result<Option<PathBuf>, ExperimentError> {
    out.map(|dir| write(dir, runs)).transpose()
}

/// Writes the log of `runs` (in this order) to `dir/run.mcap`, under a temporary name
/// renamed when complete. Runs without a trace are left out.
pub fn write(dir: &Path, runs: &[&RunRecord]) -> Result<PathBuf, ExperimentError> {
    write_with(dir, runs, &[])
}

/// As [`write()`], with the experiment's own channels `extra` after the runs.
pub fn write_with(
    dir: &Path,
    runs: &[&RunRecord],
    extra: &[Series],
) -> Result<PathBuf, ExperimentError> {
    std::fs::create_dir_all(dir).map_err(ExperimentError::io)?;
    let file = crate::atomic::TempFile::new(&dir.join("run.mcap"));
    let mut log = McapLog::create(file.path()).map_err(ExperimentError::sim)?;
    let sim = ExperimentError::sim;
    let desired = log
        .add_channel("/desired", &["q", "qd", "qdd"])
        .map_err(sim)?;
    let measured = log.add_channel("/measured", &["q", "qd"]).map_err(sim)?;
    let command = log.add_channel("/command", &["u"]).map_err(sim)?;
    let prediction = log.add_channel("/prediction", &["f"]).map_err(sim)?;
    let latency = log.add_channel("/latency", &["us"]).map_err(sim)?;
    let learner = log
        .add_channel(
            "/learner",
            &[
                "samples_learned",
                "samples_refused",
                "fallbacks",
                "background_steps",
                "overruns",
            ],
        )
        .map_err(sim)?;
    let mut offset = 0.0;
    for (index, r) in runs.iter().enumerate() {
        let Some(tr) = &r.trace else { continue };
        let end = tr.ticks as f64 * DT;
        log.write_metadata(
            invdyn_sim::log::RUN_METADATA,
            &[
                ("label", r.label.as_str()),
                ("index", &index.to_string()),
                ("start_s", &format!("{offset}")),
                ("end_s", &format!("{}", offset + end)),
            ],
        )
        .map_err(sim)?;
        let n = tr.n;
        let w = tr.width();
        for (k, &t) in tr.t.iter().enumerate() {
            let row = &tr.rows[k * w..(k + 1) * w];
            let part = |i: usize| &row[i * n..(i + 1) * n];
            let t = offset + t;
            log.write(desired, t, &[part(0), part(1), part(2)])
                .map_err(sim)?;
            log.write(measured, t, &[part(3), part(4)]).map_err(sim)?;
            log.write(command, t, &[part(5)]).map_err(sim)?;
            log.write(prediction, t, &[part(6)]).map_err(sim)?;
            let s = &row[7 * n..];
            log.write(latency, t, &[&s[..1]]).map_err(sim)?;
            log.write(
                learner,
                t,
                &[&s[1..2], &s[2..3], &s[3..4], &s[4..5], &s[5..6]],
            )
            .map_err(sim)?;
        }
        let fields: &[&str] = if r.task_cycles_mm.is_empty() {
            &["joint_deg"]
        } else {
            &["joint_deg", "task_mm"]
        };
        let ch = log
            .add_channel(&format!("/cycles/{}", topic_segment(&r.label)), fields)
            .map_err(sim)?;
        for (k, (t, j)) in tr.cycles.iter().enumerate() {
            match r.task_cycles_mm.get(k) {
                Some(task) => log.write(ch, offset + t, &[j, task]),
                None => log.write(ch, offset + t, &[j]),
            }
            .map_err(sim)?;
        }
        offset += end;
    }
    for series in extra {
        let fields: Vec<&str> = series.fields.iter().map(String::as_str).collect();
        let ch = log.add_channel(&series.topic, &fields).map_err(sim)?;
        for (t, row) in &series.rows {
            let values: Vec<&[f64]> = row.iter().map(std::slice::from_ref).collect();
            log.write(ch, *t, &values).map_err(sim)?;
        }
    }
    log.finish().map_err(sim)?;
    file.commit().map_err(ExperimentError::io)
}

#[cfg(test)]
mod tests {
    #[test]
    fn topic_segments_hold_no_spaces() {
        assert_eq!(super::topic_segment("LWPR RBD"), "LWPR_RBD");
        assert_eq!(
            super::topic_segment("SOGP MB blended, 1.6 kg"),
            "SOGP_MB_blended_1.6_kg"
        );
        assert_eq!(super::topic_segment(" (FF) "), "FF");
    }
}
