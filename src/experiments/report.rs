//! Experiment reports: the thesis' table layout with the thesis' numbers beside ours,
//! as text, Markdown and JSON.

use serde::Serialize;

/// One row of a table: a controller or condition, our figures and the thesis' figures.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// Row label as in the thesis (e.g. `LWPR, 180s`).
    pub label: String,
    /// Our values, one per column (`None`: not run, the thesis' `/`).
    pub ours: Vec<Option<f64>>,
    /// The thesis' values, one per column (`None`: the thesis has none).
    pub thesis: Vec<Option<f64>>,
    /// Standard deviation of ours over seeds (`--seeds K`; empty for one seed).
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub sd: Vec<Option<f64>>,
}

/// A table in the thesis' layout.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Table {
    /// Caption, e.g. `Table 4.1: Frequency - RMS position error [mm], orientation error [deg]`.
    pub caption: String,
    /// Column headers, e.g. `0.25 Hz [mm]`.
    pub columns: Vec<String>,
    /// Rows.
    pub rows: Vec<Row>,
}

fn cell(v: Option<f64>) -> String {
    v.map_or("/".to_string(), |x| format!("{x:.2}"))
}

impl Table {
    /// Plain-text rendering: each column as `ours (thesis)`.
    pub fn to_text(&self) -> String {
        let width = self
            .rows
            .iter()
            .map(|r| r.label.len())
            .max()
            .unwrap_or(8)
            .max(8);
        let mut s = format!("{}\n", self.caption);
        s.push_str(&format!("{:<width$}", ""));
        for c in &self.columns {
            s.push_str(&format!(" | {c:>18}"));
        }
        s.push('\n');
        s.push_str(&format!("{:<width$}", ""));
        for _ in &self.columns {
            s.push_str(&format!(" | {:>18}", "ours (thesis)"));
        }
        s.push('\n');
        for r in &self.rows {
            s.push_str(&format!("{:<width$}", r.label));
            for (k, (o, t)) in r.ours.iter().zip(&r.thesis).enumerate() {
                let ours = match (o, r.sd.get(k).copied().flatten()) {
                    (Some(m), Some(sd)) => format!("{m:.2}+-{sd:.2}"),
                    _ => cell(*o),
                };
                s.push_str(&format!(" | {:>18}", format!("{ours} ({})", cell(*t))));
            }
            s.push('\n');
        }
        s
    }

    /// The thesis' claims, as orderings of its rows, that our figures do not reproduce:
    /// for every column and pair of rows, where the thesis has one row better (smaller)
    /// than the other and we have the opposite.
    pub fn disagreements(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (c, col) in self.columns.iter().enumerate() {
            for i in 0..self.rows.len() {
                for j in i + 1..self.rows.len() {
                    let (a, b) = (&self.rows[i], &self.rows[j]);
                    let (Some(ta), Some(tb), Some(oa), Some(ob)) =
                        (a.thesis[c], b.thesis[c], a.ours[c], b.ours[c])
                    else {
                        continue;
                    };
                    if (ta - tb) * (oa - ob) < 0.0 {
                        out.push(format!(
                            "{col}: the thesis has {} {} {} ({ta:.2} vs {tb:.2}), we have the opposite ({oa:.2} vs {ob:.2})",
                            a.label,
                            if ta < tb { "below" } else { "above" },
                            b.label
                        ));
                    }
                }
            }
        }
        out
    }

    /// Markdown rendering.
    pub fn to_markdown(&self) -> String {
        let mut s = format!("**{}**\n\n| |", self.caption);
        for c in &self.columns {
            s.push_str(&format!(" {c} ours | {c} thesis |"));
        }
        s.push_str("\n|---|");
        for _ in &self.columns {
            s.push_str("---:|---:|");
        }
        s.push('\n');
        for r in &self.rows {
            s.push_str(&format!("| {} |", r.label));
            for (k, (o, t)) in r.ours.iter().zip(&r.thesis).enumerate() {
                let ours = match (o, r.sd.get(k).copied().flatten()) {
                    (Some(m), Some(sd)) => format!("{m:.2} +- {sd:.2}"),
                    _ => cell(*o),
                };
                s.push_str(&format!(" {ours} | {} |", cell(*t)));
            }
            s.push('\n');
        }
        s
    }
}
