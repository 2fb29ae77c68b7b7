//! Running a whole sweep on this machine: the samples on a bounded pool, every finished
//! sample's rows appended to a journal (so that an interrupted sweep resumes where it
//! stopped), then the results and their summary written atomically.
//!
//! `--out DIR` holds:
//!
//! * `sweep.toml`: the definition run (a resumed sweep must be the same definition and
//!   `--quick` setting; `fresh` starts over);
//! * `journal.jsonl`, `curves.jsonl`: rows as samples finish (one JSON line per row,
//!   flushed per sample; a torn last line is ignored);
//! * `rows.parquet` (and `rows.csv` on request): one row per (sample, controller) with
//!   `sample`, `controller`, `seed`, `status`, every sampled value and every metric of
//!   [`METRICS`], in sample order and the sweep's controller order;
//! * `curves.parquet` (with `[metrics] curves = true`): per-cycle joint errors;
//! * `summary.md`, `summary.json`: statistics per controller, overall and per bin of
//!   every one-column axis.

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use serde_json::json;

use super::super::{ExperimentError, ProgressHook, RunOptions};
use super::definition::{Distribution, Target};
use super::sample_run::{CurvePoint, METRICS, Row};
use super::stats::{Binning, SummaryTable, summarise};
use super::table::{ColumnType, Journal, ResultTable, Schema, TableError, Value};
use super::{SWEEPS, SweepPlan};

/// How to run a sweep.
#[derive(Clone, Default)]
pub struct SweepOptions {
    /// The base's `--quick` durations and the sweep's `quick_samples`.
    pub quick: bool,
    /// Worker threads (0: every core).
    pub workers: usize,
    /// Where the results go (`None`: nowhere; nothing is resumed).
    pub out: Option<PathBuf>,
    /// Also write `rows.csv`.
    pub csv: bool,
    /// Ignore the journal of an earlier run in `out` and start over.
    pub fresh: bool,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Receives the progress in samples.
    pub on_progress: Option<ProgressHook>,
}

/// What a sweep gave.
pub struct SweepOutcome {
    /// The sweep's name.
    pub name: String,
    /// Every row, in sample and controller order.
    pub rows: ResultTable,
    /// Per-cycle curves (empty unless asked for).
    pub curves: ResultTable,
    /// Statistics per controller over all samples.
    pub overall: SummaryTable,
    /// Statistics per controller and bin, for every one-column axis.
    pub by_axis: Vec<(String, SummaryTable)>,
    /// Samples run now (the others came from the journal).
    pub ran: usize,
    /// Rows whose run failed.
    pub failed: usize,
    /// The summary as markdown.
    pub markdown: String,
}

fn table_err(e: TableError) -> ExperimentError {
    ExperimentError::io(e)
}

/// The schema of the rows of `plan`.
pub fn row_schema(plan: &SweepPlan) -> Schema {
    let mut s: Schema = vec![
        ("sample".into(), ColumnType::Int),
        ("controller".into(), ColumnType::Text),
        ("seed".into(), ColumnType::Int),
        ("status".into(), ColumnType::Text),
    ];
    s.extend(plan.columns().into_iter().map(|c| (c, ColumnType::Float)));
    s.extend(
        METRICS
            .iter()
            .map(|(m, _)| (m.to_string(), ColumnType::Float)),
    );
    s
}

/// The schema of the curves.
pub fn curve_schema() -> Schema {
    vec![
        ("sample".into(), ColumnType::Int),
        ("controller".into(), ColumnType::Text),
        ("cycle".into(), ColumnType::Int),
        ("end_s".into(), ColumnType::Float),
        ("joint_deg".into(), ColumnType::Float),
    ]
}

/// A row as table cells.
pub fn row_values(r: &Row) -> Vec<Value> {
    let mut v = vec![
        Value::Int(r.sample as i64),
        Value::Text(r.controller.clone()),
        Value::Int(r.seed as i64),
        Value::Text(r.status.clone()),
    ];
    v.extend(r.values.iter().map(|x| Value::Float(Some(*x))));
    v.extend(r.metrics.iter().map(|x| Value::Float(*x)));
    v
}

/// Rows as a table.
pub fn rows_table(plan: &SweepPlan, rows: &[Row]) -> Result<ResultTable, ExperimentError> {
    let mut t = ResultTable::new(row_schema(plan)).map_err(table_err)?;
    for r in rows {
        t.push_row(&row_values(r)).map_err(table_err)?;
    }
    Ok(t)
}

/// Curve points as a table.
pub fn curves_table(points: &[CurvePoint]) -> Result<ResultTable, ExperimentError> {
    let mut t = ResultTable::new(curve_schema()).map_err(table_err)?;
    for p in points {
        t.push_row(&[
            Value::Int(p.sample as i64),
            Value::Text(p.controller.clone()),
            Value::Int(p.cycle as i64),
            Value::Float(p.end_s),
            Value::Float(Some(p.joint_deg)),
        ])
        .map_err(table_err)?;
    }
    Ok(t)
}

/// A sweep's definition: a shipped sweep's name or a file, and the folder its relative
/// base paths are read from.
pub fn definition(source: &str) -> Result<(String, Option<PathBuf>), ExperimentError> {
    if let Some(s) = SWEEPS.iter().find(|s| s.name == source) {
        return Ok((s.config.to_string(), None));
    }
    let p = Path::new(source);
    if !p.is_file() {
        return Err(ExperimentError::Config(format!(
            "`{source}` is neither a shipped sweep ({}) nor a file",
            SWEEPS.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
        )));
    }
    let text = std::fs::read_to_string(p)
        .map_err(|e| ExperimentError::Config(format!("{}: {e}", p.display())))?;
    Ok((text, p.parent().map(Path::to_path_buf)))
}

/// The cells of `t` as rows.
fn table_rows(t: &ResultTable) -> Vec<Vec<Value>> {
    (0..t.len()).filter_map(|i| t.row(i)).collect()
}

fn int_at(row: &[Value], i: usize) -> i64 {
    match row.get(i) {
        Some(Value::Int(v)) => *v,
        _ => -1,
    }
}

fn text_at(row: &[Value], i: usize) -> &str {
    match row.get(i) {
        Some(Value::Text(s)) => s,
        _ => "",
    }
}

/// Runs a checked sweep (see the module doc).
pub fn run(plan: &SweepPlan, opts: &SweepOptions) -> Result<SweepOutcome, ExperimentError> {
    let wall = Instant::now();
    let schema = row_schema(plan);
    let controllers = &plan.sweep.file.controllers;
    let n_ctl = controllers.len();
    // Earlier rows of the same sweep in `out`.
    let mut kept: Vec<Vec<Value>> = Vec::new();
    let mut kept_curves: Vec<Vec<Value>> = Vec::new();
    let mut journals: Option<(Mutex<Journal>, Mutex<Journal>)> = None;
    let stamp = format!("# invdyn sweep (quick = {})\n{}", plan.quick, plan.text);
    if let Some(dir) = &opts.out {
        std::fs::create_dir_all(dir)
            .map_err(|e| ExperimentError::io(format!("cannot create {}: {e}", dir.display())))?;
        let spec_path = dir.join("sweep.toml");
        let jpath = dir.join("journal.jsonl");
        let cpath = dir.join("curves.jsonl");
        let same = std::fs::read_to_string(&spec_path).is_ok_and(|t| t == stamp);
        if !opts.fresh && jpath.exists() {
            if !same {
                return Err(ExperimentError::Config(format!(
                    "{} holds the results of another sweep (or of the same sweep with another --quick setting): give another --out, or --fresh to start over",
                    dir.display()
                )));
            }
            let done = Journal::read(&jpath, schema.clone()).map_err(table_err)?;
            let rows = table_rows(&done);
            // A sample counts only with every controller's row.
            let mut count = std::collections::HashMap::<i64, usize>::new();
            for r in &rows {
                *count.entry(int_at(r, 0)).or_default() += 1;
            }
            kept = rows
                .into_iter()
                .filter(|r| count.get(&int_at(r, 0)) == Some(&n_ctl))
                .collect();
            if cpath.exists() {
                let c = Journal::read(&cpath, curve_schema()).map_err(table_err)?;
                kept_curves = table_rows(&c)
                    .into_iter()
                    .filter(|r| count.get(&int_at(r, 0)) == Some(&n_ctl))
                    .collect();
            }
        }
        // Start the journals anew with what is kept (a fresh sweep: empty).
        for p in [&jpath, &cpath] {
            let _ = std::fs::remove_file(p);
        }
        super::super::super::atomic::write(&spec_path, stamp.as_bytes())
            .map_err(|e| ExperimentError::io(format!("{}: {e}", spec_path.display())))?;
        let mut j = Journal::open(&jpath, schema.clone()).map_err(table_err)?;
        let mut c = Journal::open(&cpath, curve_schema()).map_err(table_err)?;
        let mut t = ResultTable::new(schema.clone()).map_err(table_err)?;
        for r in &kept {
            t.push_row(r).map_err(table_err)?;
        }
        j.append(&t).map_err(table_err)?;
        let mut t = ResultTable::new(curve_schema()).map_err(table_err)?;
        for r in &kept_curves {
            t.push_row(r).map_err(table_err)?;
        }
        c.append(&t).map_err(table_err)?;
        journals = Some((Mutex::new(j), Mutex::new(c)));
    }
    let done: std::collections::HashSet<i64> = kept.iter().map(|r| int_at(r, 0)).collect();
    let todo: Vec<usize> = (0..plan.samples.len())
        .filter(|i| !done.contains(&(*i as i64)))
        .collect();
    let progress = plan.progress(
        &RunOptions {
            progress: opts.progress,
            on_progress: opts.on_progress.clone(),
            ..RunOptions::default()
        },
        plan.samples.len() as u64,
    );
    progress.message(&plan.sweep.file.name);
    progress.inc(done.len() as u64);
    let journal_error: Mutex<Option<ExperimentError>> = Mutex::new(None);
    let on_done = |rows: &[Row], curves: &[CurvePoint]| {
        if let Some((j, c)) = &journals {
            let write = || -> Result<(), ExperimentError> {
                let t = rows_table(plan, rows)?;
                let ct = curves_table(curves)?;
                // Curves first: a sample is done when its rows are in.
                c.lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .append(&ct)
                    .map_err(table_err)?;
                j.lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .append(&t)
                    .map_err(table_err)
            };
            if let Err(e) = write() {
                journal_error
                    .lock()
                    .unwrap_or_else(|p| p.into_inner())
                    .get_or_insert(e);
            }
        }
        progress.inc(1);
    };
    let (new_rows, new_curves) = plan.run_samples(&todo, opts.workers, &on_done)?;
    progress.finish();
    if let Some(e) = journal_error
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
    {
        return Err(e);
    }
    // Every row, in sample order and the sweep's controller order.
    let mut all: Vec<Vec<Value>> = kept;
    all.extend(new_rows.iter().map(row_values));
    let ctl_index = |r: &[Value]| {
        controllers
            .iter()
            .position(|c| c == text_at(r, 1))
            .unwrap_or(usize::MAX)
    };
    all.sort_by_key(|r| (int_at(r, 0), ctl_index(r)));
    let mut rows = ResultTable::new(schema).map_err(table_err)?;
    for r in &all {
        rows.push_row(r).map_err(table_err)?;
    }
    let mut call: Vec<Vec<Value>> = kept_curves;
    call.extend(table_rows(&curves_table(&new_curves)?));
    call.sort_by_key(|r| (int_at(r, 0), ctl_index(r), int_at(r, 2)));
    let mut curves = ResultTable::new(curve_schema()).map_err(table_err)?;
    for r in &call {
        curves.push_row(r).map_err(table_err)?;
    }
    let failed = all.iter().filter(|r| text_at(r, 3) != "ok").count();
    let metrics: Vec<&str> = METRICS.iter().map(|(m, _)| *m).collect();
    let overall = summarise(&rows, "controller", &metrics, None).map_err(table_err)?;
    let mut by_axis = Vec::new();
    let bins = plan.sweep.file.metrics.bins.unwrap_or(4);
    for a in plan.sweep.axes.iter().filter(|a| a.width == 1) {
        if a.target == Target::Seed {
            continue;
        }
        let binning = match a.distribution {
            Distribution::Grid(_) => Binning::Distinct,
            _ => Binning::EqualWidth(bins),
        };
        let t = summarise(
            &rows,
            "controller",
            &["task_mm", "task_deg", "joint_deg"],
            Some((&a.name, binning)),
        )
        .map_err(table_err)?;
        by_axis.push((a.name.clone(), t));
    }
    let markdown = markdown(plan, &overall, &by_axis, failed, all.len());
    if let Some(dir) = &opts.out {
        rows.write_parquet(&dir.join("rows.parquet"))
            .map_err(table_err)?;
        if opts.csv {
            rows.write_csv(&dir.join("rows.csv")).map_err(table_err)?;
        }
        if plan.sweep.file.metrics.curves {
            curves
                .write_parquet(&dir.join("curves.parquet"))
                .map_err(table_err)?;
        }
        let summary = json!({
            "name": plan.sweep.file.name,
            "description": plan.sweep.file.description,
            "base": plan.base.origin,
            "quick": plan.quick,
            "samples": plan.samples.len(),
            "controllers": controllers,
            "rows": all.len(),
            "failed": failed,
            "metrics": METRICS.iter().map(|(m, d)| json!({"name": m, "meaning": d})).collect::<Vec<_>>(),
            "overall": overall,
            "by_axis": by_axis.iter().map(|(a, t)| json!({"axis": a, "summary": t})).collect::<Vec<_>>(),
            "invdyn": crate::provenance(),
            "timing": {"wall_s": wall.elapsed().as_secs_f64(), "samples_run": todo.len()},
        });
        let text = serde_json::to_string_pretty(&summary)
            .map_err(|e| ExperimentError::io(e.to_string()))?;
        super::super::super::atomic::write(&dir.join("summary.json"), text.as_bytes())
            .map_err(|e| ExperimentError::io(format!("summary.json: {e}")))?;
        super::super::super::atomic::write(&dir.join("summary.md"), markdown.as_bytes())
            .map_err(|e| ExperimentError::io(format!("summary.md: {e}")))?;
    }
    Ok(SweepOutcome {
        name: plan.sweep.file.name.clone(),
        rows,
        curves,
        overall,
        by_axis,
        ran: todo.len(),
        failed,
        markdown,
    })
}

/// `mean ± sd` of `metric` per controller (columns) and bin (rows; one row without
/// bins), from a summary; `/` where there is no value.
pub fn pivot(t: &SummaryTable, metric: &str, controllers: &[String]) -> String {
    let mut bins: Vec<Option<String>> = Vec::new();
    for r in t.rows.iter().filter(|r| r.metric == metric) {
        if !bins.contains(&r.bin) {
            bins.push(r.bin.clone());
        }
    }
    let first = t.axis.clone().unwrap_or_default();
    let mut s = format!("| {first} | {} |\n|---|", controllers.join(" | "));
    s.push_str(&"---|".repeat(controllers.len()));
    s.push('\n');
    for b in &bins {
        s.push_str(&format!("| {} |", b.as_deref().unwrap_or("all")));
        for c in controllers {
            let cell = t
                .rows
                .iter()
                .find(|r| r.metric == metric && &r.group == c && &r.bin == b)
                .and_then(|r| match (r.stats.mean, r.stats.sd) {
                    (Some(m), Some(sd)) => Some(format!("{} ± {}", sig(m), sig(sd))),
                    (Some(m), None) => Some(sig(m)),
                    _ => None,
                })
                .unwrap_or_else(|| "/".into());
            let failed = t
                .rows
                .iter()
                .find(|r| r.metric == metric && &r.group == c && &r.bin == b)
                .map_or(0, |r| r.stats.failed);
            if failed > 0 {
                s.push_str(&format!(" {cell} ({failed} failed) |"));
            } else {
                s.push_str(&format!(" {cell} |"));
            }
        }
        s.push('\n');
    }
    s
}

/// Three significant digits (plain notation between 1e-3 and 1e5).
fn sig(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let a = x.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{x:.2e}");
    }
    let decimals = (2 - a.log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}

/// The summary as markdown: `task_mm` and `joint_deg` (mean ± sd) per controller,
/// overall and per axis bin, then every statistic of every metric.
fn markdown(
    plan: &SweepPlan,
    overall: &SummaryTable,
    by_axis: &[(String, SummaryTable)],
    failed: usize,
    rows: usize,
) -> String {
    let f = &plan.sweep.file;
    let c = &f.controllers;
    let mut s = format!(
        "# Sweep `{}`{}\n\n{}\n\nBase `{}`, {} samples ({} sampler, seed {}{}), {} rows, {} failed.\n\n",
        f.name,
        if plan.quick { " (quick)" } else { "" },
        f.description,
        plan.base.origin,
        plan.samples.len(),
        match f.sampler {
            super::definition::Sampler::Random => "random",
            super::definition::Sampler::LatinHypercube => "Latin hypercube",
            super::definition::Sampler::Grid => "grid",
        },
        f.seed,
        if plan.quick {
            ", the base's --quick durations"
        } else {
            ""
        },
        rows,
        failed,
    );
    for (metric, what) in [
        (
            "task_mm",
            "RMS tool position error over the measured cycle, mm",
        ),
        (
            "joint_deg",
            "RMS joint error over the last cycle (mean over joints), deg",
        ),
    ] {
        s.push_str(&format!(
            "## `{metric}`: {what} (mean ± sd)\n\n{}",
            pivot(overall, metric, c)
        ));
        for (axis, t) in by_axis {
            s.push_str(&format!("\nBy `{axis}`:\n\n{}", pivot(t, metric, c)));
        }
        s.push('\n');
    }
    s.push_str(&format!("## Every metric\n\n{}\n", overall.to_markdown()));
    s
}
