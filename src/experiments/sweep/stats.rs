//! Summary statistics of a sweep's results: for each metric column, grouped by a text
//! column (the controller) and optionally by bins of an axis column (a swept parameter),
//! the count, failures, mean, sample standard deviation, extremes and quantiles.
//!
//! Nulls (failed runs) are counted as `failed` and left out of every statistic; `count`
//! is the number of values the statistics are made of. Quantiles interpolate linearly
//! between order statistics: for `n` sorted values `x[0..n]` and probability `p`,
//! `h = (n - 1) p` and `q = x[floor(h)] + (h - floor(h)) (x[floor(h) + 1] - x[floor(h)])`
//! (Hyndman and Fan's type 7, numpy's and R's default).

use serde::{Deserialize, Serialize};

use super::table::{ColumnData, ResultTable, TableError};

/// At most this many bins of an axis.
pub const MAX_BINS: usize = 1000;

/// The probabilities of the reported quantiles: q05, q25, median, q75, q95.
pub const QUANTILES: [f64; 5] = [0.05, 0.25, 0.5, 0.75, 0.95];

/// How the rows are binned along an axis column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Binning {
    /// One bin per distinct value (a grid axis), in increasing order (texts in byte
    /// order); labels are the values (floats as the shortest decimal that round-trips).
    Distinct,
    /// `k` (1 to [`MAX_BINS`]) equal-width bins over `[min, max]` of the axis (int or
    /// float), each `[a, b)` but the last `[a, b]`. A single-valued axis makes one bin.
    EqualWidth(usize),
}

/// Statistics of one set of values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Number of (non-null) values.
    pub count: usize,
    /// Number of nulls (failed runs), left out of everything else.
    pub failed: usize,
    /// Mean (`None` without values).
    pub mean: Option<f64>,
    /// Sample standard deviation, divisor `count - 1` (`None` below two values).
    pub sd: Option<f64>,
    /// Smallest value.
    pub min: Option<f64>,
    /// 5 % quantile (type 7).
    pub q05: Option<f64>,
    /// 25 % quantile (type 7).
    pub q25: Option<f64>,
    /// Median.
    pub median: Option<f64>,
    /// 75 % quantile (type 7).
    pub q75: Option<f64>,
    /// 95 % quantile (type 7).
    pub q95: Option<f64>,
    /// Largest value.
    pub max: Option<f64>,
}

/// Quantile `p` (in [0, 1]) of `sorted` (ascending, non-empty, finite) by linear
/// interpolation between order statistics (type 7), interpolating as numpy does
/// (`a + t (b - a)`, or `b - (1 - t) (b - a)` for `t >= 0.5`).
///
/// # Panics
///
/// If `sorted` is empty.
pub fn quantile(sorted: &[f64], p: f64) -> f64 {
    assert!(!sorted.is_empty(), "quantile of no values");
    let h = (sorted.len() - 1) as f64 * p.clamp(0.0, 1.0);
    let lo = h.floor() as usize;
    let hi = (lo + 1).min(sorted.len() - 1);
    let t = h - lo as f64;
    let (a, b) = (sorted[lo], sorted[hi]);
    let d = b - a;
    if t >= 0.5 {
        b - d * (1.0 - t)
    } else {
        a + d * t
    }
}

/// The statistics of `values` (nulls counted as failed and left out).
pub fn describe(values: impl IntoIterator<Item = Option<f64>>) -> Stats {
    let mut failed = 0;
    let mut x: Vec<f64> = Vec::new();
    for v in values {
        match v {
            Some(v) => x.push(v),
            None => failed += 1,
        }
    }
    x.sort_by(f64::total_cmp);
    let n = x.len();
    let mut s = Stats {
        count: n,
        failed,
        mean: None,
        sd: None,
        min: None,
        q05: None,
        q25: None,
        median: None,
        q75: None,
        q95: None,
        max: None,
    };
    if n == 0 {
        return s;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    s.mean = Some(mean);
    if n >= 2 {
        let ss: f64 = x.iter().map(|v| (v - mean) * (v - mean)).sum();
        s.sd = Some((ss / (n - 1) as f64).sqrt());
    }
    s.min = Some(x[0]);
    s.max = Some(x[n - 1]);
    let [a, b, c, d, e] = QUANTILES.map(|p| Some(quantile(&x, p)));
    (s.q05, s.q25, s.median, s.q75, s.q95) = (a, b, c, d, e);
    s
}

/// One row of a summary: a group, a bin of the axis (if binned) and a metric.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// The group (a value of the group column, e.g. the controller).
    pub group: String,
    /// The axis bin's label (`None` when not binned).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub bin: Option<String>,
    /// The metric (a column name).
    pub metric: String,
    /// Its statistics.
    #[serde(flatten)]
    pub stats: Stats,
}

/// Summary statistics of a results table: one row per group, bin and metric.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SummaryTable {
    /// The group column's name.
    pub group_column: String,
    /// The axis column's name (`None` when not binned).
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub axis: Option<String>,
    /// Rows: groups in order of first appearance in the table, then bins in increasing
    /// order (every bin for every group, so an empty bin has a row with `count` and
    /// `failed` zero), then metrics in the order asked.
    pub rows: Vec<SummaryRow>,
}

/// Rows of the table in each bin, and the bins' labels.
fn bins(
    table: &ResultTable,
    axis: &str,
    how: Binning,
) -> Result<(Vec<String>, Vec<usize>), TableError> {
    let col = table
        .column(axis)
        .ok_or_else(|| TableError::Schema(format!("no axis column `{axis}`")))?;
    let too_many = |k: usize| {
        TableError::Schema(format!(
            "axis `{axis}`: {k} bins, more than {MAX_BINS} (use equal-width bins)"
        ))
    };
    let floats = || -> Result<Vec<f64>, TableError> {
        match &col.data {
            ColumnData::Int(v) => Ok(v.iter().map(|&x| x as f64).collect()),
            ColumnData::Float(v) => v
                .iter()
                .enumerate()
                .map(|(r, x)| {
                    x.ok_or_else(|| TableError::Cell {
                        column: axis.to_string(),
                        row: r,
                        message: "the axis value is null: the row cannot be binned".into(),
                    })
                })
                .collect(),
            ColumnData::Text(_) => Err(TableError::Schema(format!(
                "axis `{axis}` is a text column: equal-width bins need numbers"
            ))),
        }
    };
    match how {
        Binning::Distinct => {
            let (labels, idx) = match &col.data {
                ColumnData::Int(v) => distinct(v, |a, b| a.cmp(b), |x| x.to_string()),
                ColumnData::Text(v) => distinct(v, |a, b| a.cmp(b), |x| x.clone()),
                ColumnData::Float(_) => {
                    distinct(&floats()?, f64::total_cmp, |x| format!("{}", x + 0.0))
                }
            };
            if labels.len() > MAX_BINS {
                return Err(too_many(labels.len()));
            }
            Ok((labels, idx))
        }
        Binning::EqualWidth(k) => {
            if k == 0 || k > MAX_BINS {
                return Err(TableError::Schema(format!(
                    "axis `{axis}`: {k} equal-width bins, expected 1 to {MAX_BINS}"
                )));
            }
            let x = floats()?;
            if x.is_empty() {
                return Ok((Vec::new(), Vec::new()));
            }
            let lo = x.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = x.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let k = if hi > lo { k } else { 1 };
            // Edges lo + (hi - lo) i / k, the last exactly hi.
            let edges: Vec<f64> = (0..=k)
                .map(|i| {
                    let t = i as f64 / k as f64;
                    match i {
                        _ if i == k => hi,
                        _ if (hi - lo).is_finite() => lo + (hi - lo) * t,
                        // A range wider than f64::MAX: never overflows.
                        _ => (1.0 - t) * lo + t * hi,
                    }
                })
                .collect();
            let idx = x
                .iter()
                .map(|&v| edges[1..k].partition_point(|&e| e <= v))
                .collect();
            // Enough decimals that neighbouring edges print differently.
            let mut dec = 2;
            while dec < 15
                && edges
                    .windows(2)
                    .any(|w| w[0] != w[1] && format!("{:.dec$}", w[0]) == format!("{:.dec$}", w[1]))
            {
                dec += 1;
            }
            let labels = (0..k)
                .map(|i| {
                    let close = if i + 1 == k { ']' } else { ')' };
                    format!("[{:.dec$}, {:.dec$}{close}", edges[i], edges[i + 1])
                })
                .collect();
            Ok((labels, idx))
        }
    }
}

/// Sorted distinct values' labels and each value's index among them.
fn distinct<T: Clone>(
    v: &[T],
    cmp: impl Fn(&T, &T) -> std::cmp::Ordering,
    label: impl Fn(&T) -> String,
) -> (Vec<String>, Vec<usize>) {
    let mut sorted = v.to_vec();
    sorted.sort_by(&cmp);
    sorted.dedup_by(|a, b| cmp(a, b).is_eq());
    let idx = v
        .iter()
        .map(|x| sorted.partition_point(|s| cmp(s, x).is_lt()))
        .collect();
    (sorted.iter().map(label).collect(), idx)
}

/// Summarises the metric columns `metrics` (float or int) of `table`, grouped by the
/// text column `group` and, with `axis = Some((column, binning))`, by bins of that
/// column. A null axis value is an error naming its row.
pub fn summarise(
    table: &ResultTable,
    group: &str,
    metrics: &[&str],
    axis: Option<(&str, Binning)>,
) -> Result<SummaryTable, TableError> {
    let groups = table
        .column(group)
        .ok_or_else(|| TableError::Schema(format!("no group column `{group}`")))?
        .as_text()
        .ok_or_else(|| {
            TableError::Schema(format!("group column `{group}` is not a text column"))
        })?;
    if metrics.is_empty() {
        return Err(TableError::Schema("no metric to summarise".into()));
    }
    let mut cols = Vec::with_capacity(metrics.len());
    for &m in metrics {
        let c = table
            .column(m)
            .ok_or_else(|| TableError::Schema(format!("no metric column `{m}`")))?;
        let values: Vec<Option<f64>> = match &c.data {
            ColumnData::Float(v) => v.clone(),
            ColumnData::Int(v) => v.iter().map(|&x| Some(x as f64)).collect(),
            ColumnData::Text(_) => {
                return Err(TableError::Schema(format!(
                    "metric column `{m}` is a text column"
                )));
            }
        };
        cols.push((m, values));
    }
    // Groups in order of first appearance.
    let mut names: Vec<&str> = Vec::new();
    let gidx: Vec<usize> = groups
        .iter()
        .map(|g| match names.iter().position(|n| n == g) {
            Some(i) => i,
            None => {
                names.push(g);
                names.len() - 1
            }
        })
        .collect();
    let (labels, bidx) = match axis {
        Some((a, how)) => {
            let (l, i) = bins(table, a, how)?;
            (l.into_iter().map(Some).collect(), i)
        }
        None => (vec![None], vec![0; table.len()]),
    };
    let mut rows = Vec::with_capacity(names.len() * labels.len() * metrics.len());
    for (g, name) in names.iter().enumerate() {
        for (b, label) in labels.iter().enumerate() {
            for (m, values) in &cols {
                let stats = describe(
                    (0..table.len())
                        .filter(|&r| gidx[r] == g && bidx[r] == b)
                        .map(|r| values[r]),
                );
                rows.push(SummaryRow {
                    group: name.to_string(),
                    bin: label.clone(),
                    metric: m.to_string(),
                    stats,
                });
            }
        }
    }
    Ok(SummaryTable {
        group_column: group.to_string(),
        axis: axis.map(|(a, _)| a.to_string()),
        rows,
    })
}

/// A number as the reports print it: fixed decimals, `/` for none.
fn cell(v: Option<f64>, decimals: usize) -> String {
    v.map_or("/".to_string(), |x| format!("{x:.decimals$}"))
}

impl SummaryTable {
    /// Markdown rendering with two decimals, as the experiments' tables
    /// ([`crate::experiments::report::Table::to_markdown`]).
    pub fn to_markdown(&self) -> String {
        self.to_markdown_with(2)
    }

    /// Markdown rendering, every number with `decimals` decimals (`/` for none), columns
    /// padded to a common width (texts left-aligned, numbers right-aligned).
    pub fn to_markdown_with(&self, decimals: usize) -> String {
        let mut header: Vec<String> = vec![self.group_column.clone()];
        if let Some(a) = &self.axis {
            header.push(a.clone());
        }
        let texts = header.len() + 1;
        header.push("metric".into());
        for h in [
            "count", "failed", "mean", "sd", "min", "q05", "q25", "median", "q75", "q95", "max",
        ] {
            header.push(h.into());
        }
        let esc = |s: &str| s.replace('|', "\\|");
        let mut cells: Vec<Vec<String>> = vec![header.iter().map(|h| esc(h)).collect()];
        for r in &self.rows {
            let s = &r.stats;
            let mut row = vec![esc(&r.group)];
            if self.axis.is_some() {
                row.push(esc(r.bin.as_deref().unwrap_or("")));
            }
            row.push(esc(&r.metric));
            row.push(s.count.to_string());
            row.push(s.failed.to_string());
            for v in [
                s.mean, s.sd, s.min, s.q05, s.q25, s.median, s.q75, s.q95, s.max,
            ] {
                row.push(cell(v, decimals));
            }
            cells.push(row);
        }
        let width: Vec<usize> = (0..header.len())
            .map(|c| {
                cells
                    .iter()
                    .map(|r| r[c].chars().count())
                    .max()
                    .unwrap_or(0)
                    .max(3)
            })
            .collect();
        let line = |row: &[String]| {
            let mut s = String::from("|");
            for (c, v) in row.iter().enumerate() {
                let w = width[c];
                if c < texts {
                    s.push_str(&format!(" {v:<w$} |"));
                } else {
                    s.push_str(&format!(" {v:>w$} |"));
                }
            }
            s.push('\n');
            s
        };
        let mut s = line(&cells[0]);
        s.push('|');
        for (c, &w) in width.iter().enumerate() {
            if c < texts {
                s.push_str(&format!(" {} |", "-".repeat(w)));
            } else {
                s.push_str(&format!(" {}: |", "-".repeat(w - 1)));
            }
        }
        s.push('\n');
        for row in &cells[1..] {
            s.push_str(&line(row));
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiments::sweep::table::{ColumnType, Value};

    type Expect = (
        usize,
        usize,
        Option<f64>,
        Option<f64>,
        Option<f64>,
        Option<f64>,
        Option<f64>,
        Option<f64>,
        Option<f64>,
        Option<f64>,
        Option<f64>,
    );

    fn close(a: Option<f64>, b: Option<f64>) -> bool {
        match (a, b) {
            (None, None) => true,
            (Some(a), Some(b)) => (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
            _ => false,
        }
    }

    fn check(s: &Stats, e: &Expect, what: &str) {
        assert_eq!((s.count, s.failed), (e.0, e.1), "{what}: count, failed");
        let got = [
            s.mean, s.sd, s.min, s.q05, s.q25, s.median, s.q75, s.q95, s.max,
        ];
        let want = [e.2, e.3, e.4, e.5, e.6, e.7, e.8, e.9, e.10];
        for (k, (g, w)) in got.iter().zip(want).enumerate() {
            assert!(close(*g, w), "{what}: statistic {k}: {g:?} vs numpy {w:?}");
        }
    }

    const CTRL: [&str; 3] = ["PD", "CT", "LWPR"];
    const PAYLOAD: [f64; 8] = [0.0, 0.5, 1.0, 1.5, 0.0, 0.5, 1.0, 1.5];
    const MASS_ERR: [f64; 8] = [0.0, 0.05, 0.9, 0.2, 0.7, 0.25, 0.65, 0.85];
    const RMS: [[Option<f64>; 8]; 3] = [
        [
            Some(3.1),
            Some(0.5),
            None,
            Some(2.25),
            Some(7.75),
            Some(1.0),
            None,
            Some(4.5),
        ],
        [
            Some(0.125),
            Some(0.375),
            Some(1.0625),
            None,
            Some(0.25),
            Some(2.5),
            Some(0.875),
            None,
        ],
        [
            Some(1.5),
            Some(1.25),
            Some(0.75),
            Some(1.875),
            Some(2.0),
            Some(0.3),
            Some(1.1),
            Some(0.9),
        ],
    ];

    /// 8 samples x 3 controllers, rows in (sample, controller) order.
    fn table() -> ResultTable {
        let mut t = ResultTable::new(vec![
            ("sample".into(), ColumnType::Int),
            ("controller".into(), ColumnType::Text),
            ("payload".into(), ColumnType::Float),
            ("mass_err".into(), ColumnType::Float),
            ("rms".into(), ColumnType::Float),
        ])
        .unwrap();
        for i in 0..8 {
            for (c, name) in CTRL.iter().enumerate() {
                t.push_row(&[
                    Value::Int(i as i64),
                    Value::Text(name.to_string()),
                    Value::Float(Some(PAYLOAD[i])),
                    Value::Float(Some(MASS_ERR[i])),
                    Value::Float(RMS[c][i]),
                ])
                .unwrap();
            }
        }
        t
    }

    // The expected values below were computed with numpy 2.4.6 from the data above:
    // `x = values without the Nones; len(x), number of Nones, np.mean(x),
    // np.std(x, ddof=1), x.min(), np.quantile(x, [0.05, 0.25, 0.5, 0.75, 0.95]), x.max()`
    // (np.quantile's default method, "linear", is type 7).

    #[test]
    fn grouped_against_numpy() {
        let want: [(&str, Expect); 3] = [
            (
                "PD",
                (
                    6,
                    2,
                    Some(3.1833333333333336),
                    Some(2.6620793877468545),
                    Some(0.5),
                    Some(0.625),
                    Some(1.3125),
                    Some(2.675),
                    Some(4.15),
                    Some(6.9375),
                    Some(7.75),
                ),
            ),
            (
                "CT",
                (
                    6,
                    2,
                    Some(0.8645833333333334),
                    Some(0.8807105322787202),
                    Some(0.125),
                    Some(0.15625),
                    Some(0.28125),
                    Some(0.625),
                    Some(1.015625),
                    Some(2.140625),
                    Some(2.5),
                ),
            ),
            (
                "LWPR",
                (
                    8,
                    0,
                    Some(1.209375),
                    Some(0.5732017688887071),
                    Some(0.3),
                    Some(0.4575),
                    Some(0.8625),
                    Some(1.175),
                    Some(1.59375),
                    Some(1.9562499999999998),
                    Some(2.0),
                ),
            ),
        ];
        let s = summarise(&table(), "controller", &["rms"], None).unwrap();
        assert_eq!(s.rows.len(), 3);
        for (row, (g, e)) in s.rows.iter().zip(&want) {
            assert_eq!(
                (row.group.as_str(), row.bin.as_deref(), row.metric.as_str()),
                (*g, None, "rms")
            );
            check(&row.stats, e, g);
        }
        // Sorting the table changes no statistic, only the groups' order (first
        // appearance): CT, LWPR, PD.
        let mut sorted = table();
        sorted
            .sort_by_int_then_text("sample", "controller")
            .unwrap();
        let s2 = summarise(&sorted, "controller", &["rms"], None).unwrap();
        let order: Vec<&str> = s2.rows.iter().map(|r| r.group.as_str()).collect();
        assert_eq!(order, ["CT", "LWPR", "PD"]);
        check(&s2.rows[2].stats, &want[0].1, "PD sorted");
    }

    #[test]
    fn distinct_bins_against_numpy() {
        let want: [(&str, &str, Expect); 12] = [
            (
                "PD",
                "0",
                (
                    2,
                    0,
                    Some(5.425),
                    Some(3.2880465325174457),
                    Some(3.1),
                    Some(3.3325),
                    Some(4.2625),
                    Some(5.425),
                    Some(6.5875),
                    Some(7.5175),
                    Some(7.75),
                ),
            ),
            (
                "PD",
                "0.5",
                (
                    2,
                    0,
                    Some(0.75),
                    Some(0.3535533905932738),
                    Some(0.5),
                    Some(0.525),
                    Some(0.625),
                    Some(0.75),
                    Some(0.875),
                    Some(0.975),
                    Some(1.0),
                ),
            ),
            (
                "PD",
                "1",
                (0, 2, None, None, None, None, None, None, None, None, None),
            ),
            (
                "PD",
                "1.5",
                (
                    2,
                    0,
                    Some(3.375),
                    Some(1.590990257669732),
                    Some(2.25),
                    Some(2.3625),
                    Some(2.8125),
                    Some(3.375),
                    Some(3.9375),
                    Some(4.3875),
                    Some(4.5),
                ),
            ),
            (
                "CT",
                "0",
                (
                    2,
                    0,
                    Some(0.1875),
                    Some(0.08838834764831845),
                    Some(0.125),
                    Some(0.13125),
                    Some(0.15625),
                    Some(0.1875),
                    Some(0.21875),
                    Some(0.24375),
                    Some(0.25),
                ),
            ),
            (
                "CT",
                "0.5",
                (
                    2,
                    0,
                    Some(1.4375),
                    Some(1.5026019100214134),
                    Some(0.375),
                    Some(0.48125),
                    Some(0.90625),
                    Some(1.4375),
                    Some(1.96875),
                    Some(2.39375),
                    Some(2.5),
                ),
            ),
            (
                "CT",
                "1",
                (
                    2,
                    0,
                    Some(0.96875),
                    Some(0.13258252147247765),
                    Some(0.875),
                    Some(0.884375),
                    Some(0.921875),
                    Some(0.96875),
                    Some(1.015625),
                    Some(1.053125),
                    Some(1.0625),
                ),
            ),
            (
                "CT",
                "1.5",
                (0, 2, None, None, None, None, None, None, None, None, None),
            ),
            (
                "LWPR",
                "0",
                (
                    2,
                    0,
                    Some(1.75),
                    Some(0.3535533905932738),
                    Some(1.5),
                    Some(1.525),
                    Some(1.625),
                    Some(1.75),
                    Some(1.875),
                    Some(1.975),
                    Some(2.0),
                ),
            ),
            (
                "LWPR",
                "0.5",
                (
                    2,
                    0,
                    Some(0.775),
                    Some(0.6717514421272202),
                    Some(0.3),
                    Some(0.3475),
                    Some(0.5375),
                    Some(0.775),
                    Some(1.0125),
                    Some(1.2025),
                    Some(1.25),
                ),
            ),
            (
                "LWPR",
                "1",
                (
                    2,
                    0,
                    Some(0.925),
                    Some(0.2474873734152917),
                    Some(0.75),
                    Some(0.7675),
                    Some(0.8375),
                    Some(0.925),
                    Some(1.0125000000000002),
                    Some(1.0825),
                    Some(1.1),
                ),
            ),
            (
                "LWPR",
                "1.5",
                (
                    2,
                    0,
                    Some(1.3875),
                    Some(0.6894291116568838),
                    Some(0.9),
                    Some(0.94875),
                    Some(1.14375),
                    Some(1.3875),
                    Some(1.63125),
                    Some(1.82625),
                    Some(1.875),
                ),
            ),
        ];
        let s = summarise(
            &table(),
            "controller",
            &["rms"],
            Some(("payload", Binning::Distinct)),
        )
        .unwrap();
        assert_eq!(s.axis.as_deref(), Some("payload"));
        assert_eq!(s.rows.len(), want.len());
        for (row, (g, b, e)) in s.rows.iter().zip(&want) {
            assert_eq!((row.group.as_str(), row.bin.as_deref()), (*g, Some(*b)));
            check(&row.stats, e, &format!("{g} at payload {b}"));
        }
    }

    #[test]
    fn equal_width_bins_against_numpy() {
        // Three bins over [0, 0.9]: no sample lies in the middle one.
        let want: [(&str, Expect); 9] = [
            (
                "PD",
                (
                    4,
                    0,
                    Some(1.7125),
                    Some(1.182070922858128),
                    Some(0.5),
                    Some(0.575),
                    Some(0.875),
                    Some(1.625),
                    Some(2.4625),
                    Some(2.9724999999999997),
                    Some(3.1),
                ),
            ),
            (
                "PD",
                (0, 0, None, None, None, None, None, None, None, None, None),
            ),
            (
                "PD",
                (
                    2,
                    2,
                    Some(6.125),
                    Some(2.2980970388562794),
                    Some(4.5),
                    Some(4.6625),
                    Some(5.3125),
                    Some(6.125),
                    Some(6.9375),
                    Some(7.5874999999999995),
                    Some(7.75),
                ),
            ),
            (
                "CT",
                (
                    3,
                    1,
                    Some(1.0),
                    Some(1.3050383136138188),
                    Some(0.125),
                    Some(0.15),
                    Some(0.25),
                    Some(0.375),
                    Some(1.4375),
                    Some(2.2874999999999996),
                    Some(2.5),
                ),
            ),
            (
                "CT",
                (0, 0, None, None, None, None, None, None, None, None, None),
            ),
            (
                "CT",
                (
                    3,
                    1,
                    Some(0.7291666666666666),
                    Some(0.42542870534712784),
                    Some(0.25),
                    Some(0.3125),
                    Some(0.5625),
                    Some(0.875),
                    Some(0.96875),
                    Some(1.04375),
                    Some(1.0625),
                ),
            ),
            (
                "LWPR",
                (
                    4,
                    0,
                    Some(1.23125),
                    Some(0.6718677325188344),
                    Some(0.3),
                    Some(0.4425),
                    Some(1.0125),
                    Some(1.375),
                    Some(1.59375),
                    Some(1.8187499999999999),
                    Some(1.875),
                ),
            ),
            (
                "LWPR",
                (0, 0, None, None, None, None, None, None, None, None, None),
            ),
            (
                "LWPR",
                (
                    4,
                    0,
                    Some(1.1875),
                    Some(0.560319849133808),
                    Some(0.75),
                    Some(0.7725),
                    Some(0.8625),
                    Some(1.0),
                    Some(1.3250000000000002),
                    Some(1.8649999999999998),
                    Some(2.0),
                ),
            ),
        ];
        let labels = ["[0.00, 0.30)", "[0.30, 0.60)", "[0.60, 0.90]"];
        let s = summarise(
            &table(),
            "controller",
            &["rms"],
            Some(("mass_err", Binning::EqualWidth(3))),
        )
        .unwrap();
        assert_eq!(s.rows.len(), want.len());
        for (k, (row, (g, e))) in s.rows.iter().zip(&want).enumerate() {
            assert_eq!(
                (row.group.as_str(), row.bin.as_deref()),
                (*g, Some(labels[k % 3]))
            );
            check(&row.stats, e, &format!("{g} in {}", labels[k % 3]));
        }
        // The maximum (0.9) lies in the last, closed bin: PD's 0.9 sample is null, so
        // that bin has PD's two failures.
        assert_eq!(s.rows[2].stats.failed, 2);
    }

    #[test]
    fn quantiles_against_numpy() {
        // np.quantile(x, [0, 0.05, 0.25, 0.5, 0.75, 0.95, 1, 0.123, 0.9]) of these 11
        // values, numpy 2.4.6.
        let x = [0.3, -1.2, 5.5, 2.0, 2.0, 9.75, -0.5, 3.25, 1e-3, 7.0, 4.4];
        let p = [0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0, 0.123, 0.9];
        let want = [-1.2, -0.85, 0.1505, 2.0, 4.95, 8.375, 9.75, -0.38477, 7.0];
        let mut sorted = x.to_vec();
        sorted.sort_by(f64::total_cmp);
        for (p, w) in p.iter().zip(want) {
            let q = quantile(&sorted, *p);
            assert!(close(Some(q), Some(w)), "quantile {p}: {q} vs numpy {w}");
        }
    }

    #[test]
    fn small_and_empty_sets() {
        let one = describe([None, Some(2.5), None]);
        assert_eq!((one.count, one.failed, one.sd), (1, 2, None));
        for v in [one.mean, one.min, one.q05, one.median, one.q95, one.max] {
            assert_eq!(v, Some(2.5));
        }
        let none = describe([None, None]);
        assert_eq!((none.count, none.failed), (0, 2));
        assert_eq!(none.mean, None);
        let empty = describe([]);
        assert_eq!((empty.count, empty.failed, empty.median), (0, 0, None));
        // A table with no rows has no group, so no summary row.
        let t = ResultTable::new(vec![
            ("controller".into(), ColumnType::Text),
            ("rms".into(), ColumnType::Float),
        ])
        .unwrap();
        assert!(
            summarise(&t, "controller", &["rms"], None)
                .unwrap()
                .rows
                .is_empty()
        );
        assert!(
            summarise(
                &t,
                "controller",
                &["rms"],
                Some(("rms", Binning::EqualWidth(4)))
            )
            .unwrap()
            .rows
            .is_empty()
        );
    }

    #[test]
    fn int_and_text_axes_and_single_valued_axis() {
        // Distinct samples as an int axis: one bin per sample, three rows each.
        let s = summarise(
            &table(),
            "controller",
            &["rms", "payload"],
            Some(("sample", Binning::Distinct)),
        )
        .unwrap();
        assert_eq!(s.rows.len(), 3 * 8 * 2);
        assert_eq!(s.rows[2].bin.as_deref(), Some("1"));
        // PD, sample 0: rms 3.1 and payload 0.
        assert_eq!(
            (s.rows[0].stats.median, s.rows[1].stats.median),
            (Some(3.1), Some(0.0))
        );
        // Controller as its own axis: each group has values in its own bin only.
        let s = summarise(
            &table(),
            "controller",
            &["rms"],
            Some(("controller", Binning::Distinct)),
        )
        .unwrap();
        let bins: Vec<&str> = s.rows[..3]
            .iter()
            .map(|r| r.bin.as_deref().unwrap())
            .collect();
        assert_eq!(bins, ["CT", "LWPR", "PD"]);
        let counts: Vec<usize> = s.rows[..3]
            .iter()
            .map(|r| r.stats.count + r.stats.failed)
            .collect();
        assert_eq!(counts, [0, 0, 8]);
        // An axis with one value makes one bin `[v, v]`.
        let mut t = table();
        let p = t.clone();
        t = ResultTable::new(p.schema()).unwrap();
        for r in 0..3 {
            let mut row = p.row(r).unwrap();
            row[3] = Value::Float(Some(0.25));
            t.push_row(&row).unwrap();
        }
        let s = summarise(
            &t,
            "controller",
            &["rms"],
            Some(("mass_err", Binning::EqualWidth(5))),
        )
        .unwrap();
        assert_eq!(s.rows.len(), 3);
        assert_eq!(s.rows[0].bin.as_deref(), Some("[0.25, 0.25]"));
    }

    #[test]
    fn labels_get_enough_decimals() {
        let mut t = ResultTable::new(vec![
            ("controller".into(), ColumnType::Text),
            ("x".into(), ColumnType::Float),
        ])
        .unwrap();
        for x in [0.001, 0.002, 0.004] {
            t.push_row(&[Value::Text("PD".into()), Value::Float(Some(x))])
                .unwrap();
        }
        let s = summarise(
            &t,
            "controller",
            &["x"],
            Some(("x", Binning::EqualWidth(3))),
        )
        .unwrap();
        let labels: Vec<&str> = s.rows.iter().map(|r| r.bin.as_deref().unwrap()).collect();
        assert_eq!(
            labels,
            ["[0.001, 0.002)", "[0.002, 0.003)", "[0.003, 0.004]"]
        );
        let counts: Vec<usize> = s.rows.iter().map(|r| r.stats.count).collect();
        assert_eq!(counts, [1, 1, 1]);
    }

    #[test]
    fn refusals() {
        let t = table();
        let err = |r: Result<SummaryTable, TableError>| r.unwrap_err().to_string();
        assert!(err(summarise(&t, "nope", &["rms"], None)).contains("`nope`"));
        assert!(err(summarise(&t, "sample", &["rms"], None)).contains("not a text column"));
        assert!(err(summarise(&t, "controller", &["controller"], None)).contains("text column"));
        assert!(err(summarise(&t, "controller", &[], None)).contains("no metric"));
        let e = err(summarise(
            &t,
            "controller",
            &["rms"],
            Some(("payload", Binning::EqualWidth(0))),
        ));
        assert!(e.contains("1 to 1000"), "{e}");
        let e = err(summarise(
            &t,
            "controller",
            &["rms"],
            Some(("controller", Binning::EqualWidth(2))),
        ));
        assert!(e.contains("text column"), "{e}");
        // A null axis value names its row.
        let e = err(summarise(
            &t,
            "controller",
            &["payload"],
            Some(("rms", Binning::Distinct)),
        ));
        assert!(e.contains("column `rms`, row 6"), "{e}");
    }

    #[test]
    fn markdown_and_json() {
        let s = summarise(
            &table(),
            "controller",
            &["rms"],
            Some(("payload", Binning::Distinct)),
        )
        .unwrap();
        let md = s.to_markdown();
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 2 + 12);
        // Aligned: every line has the same width and its bars in the same places.
        let bars = |l: &str| {
            l.char_indices()
                .filter(|c| c.1 == '|')
                .map(|c| c.0)
                .collect::<Vec<_>>()
        };
        for l in &lines {
            assert_eq!(bars(l), bars(lines[0]), "{l}");
        }
        assert!(
            lines[0]
                .starts_with("| controller | payload | metric | count | failed | mean |   sd |"),
            "{}",
            lines[0]
        );
        assert!(
            lines[1].starts_with("| ---------- | ------- | ------ | ----: | -----: | ---: |"),
            "{}",
            lines[1]
        );
        // PD at payload 0: mean 5.425 prints as 5.42 or 5.43 (round half to even on the
        // binary value 5.42499999...), sd 3.29; PD at payload 1: two failures, `/`.
        assert!(
            lines[2].starts_with(
                "| PD         | 0       | rms    |     2 |      0 | 5.42 | 3.29 | 3.10 |"
            ),
            "{}",
            lines[2]
        );
        assert!(
            lines[4].contains("|     0 |      2 |    / |    / |"),
            "{}",
            lines[4]
        );
        let json = serde_json::to_value(&s).unwrap();
        assert_eq!(json["axis"], "payload");
        assert_eq!(json["rows"][0]["group"], "PD");
        assert_eq!(json["rows"][0]["count"], 2);
        assert_eq!(json["rows"][2]["mean"], serde_json::Value::Null);
        let back: SummaryTable = serde_json::from_value(json).unwrap();
        assert_eq!(back, s);
        // A `|` in a label is escaped.
        let mut t = ResultTable::new(vec![
            ("c".into(), ColumnType::Text),
            ("x".into(), ColumnType::Float),
        ])
        .unwrap();
        t.push_row(&[Value::Text("a|b".into()), Value::Float(Some(1.0))])
            .unwrap();
        let md = summarise(&t, "c", &["x"], None)
            .unwrap()
            .to_markdown_with(3);
        assert!(
            md.contains("| a\\|b | x      |     1 |      0 | 1.000 |   / | 1.000 |"),
            "{md}"
        );
    }
}
