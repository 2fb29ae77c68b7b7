//! `thesis-claims`: runs the chapter 4-6 experiments and states, for each claim the
//! thesis makes about its results (sections 4.3-4.4, 5.3.2, 6.3, 7.1), whether our
//! simulation reproduces it, with the numbers it was judged on.
//!
//! The claims are data: the `[[claim]]` entries of the report's definition
//! (`experiments/thesis-claims.toml`, whose header documents the format). Each has its
//! id, the thesis' section and words, our reading of it, whether it is the thesis' or
//! about an addition of ours, and a test on cells of our outcomes: `less` (every pair
//! `a < b`), `within` (every pair within a factor), `below` (every cell under a bound)
//! or `spread` (largest / smallest cell under a bound); a factor or bound is a
//! `tolerance` whose source (`thesis` or `ours`) and reason are stated. The definition
//! is parsed and checked whole before anything runs ([`check`]): unknown tests, a
//! tolerance missing or out of place, bad cell references, duplicate ids and claims
//! naming an experiment the report does not run are refused.
//!
//! A claim is "reproduced" when our numbers satisfy it, not evaluated when a number it
//! needs is missing (the evidence says which). The experiments run with the options
//! given (`--quick` runs the quick variants, whose verdicts can differ from the full
//! runs'), in parallel on the bounded pool of [`super::pool`]. Only the thesis' claims
//! are counted (`reproduced`, `evaluated`, `not_reproduced`, `not_evaluated`); ours are
//! listed apart (`own_claims`). A claim judged on wall-clock figures (the prediction
//! time of Figure 5.8) may change from run to run; its verdict is kept under `timing`.

use std::collections::{BTreeMap, HashSet};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use serde_json::json;

use super::progress::Progress;
use super::{ExperimentError, Outcome, Row, RunOptions, Table};

/// The TOML definition of the claims report.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClaimsConfig {
    /// Always `claims`.
    pub kind: String,
    /// Name.
    pub name: String,
    /// The experiments run; every experiment a claim names must be one of them.
    pub experiments: Vec<String>,
    /// The claims (`[[claim]]`), in the report's order.
    #[serde(default)]
    pub claim: Vec<ClaimSpec>,
}

/// One claim as the definition writes it (see the header of
/// `experiments/thesis-claims.toml`).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClaimSpec {
    /// Short id, unique, e.g. `6.9`.
    pub id: String,
    /// Where the thesis says it (section, tables, figures).
    pub section: String,
    /// The thesis' words, verbatim (or, where it makes the point only by a table, that
    /// table's cells).
    pub words: String,
    /// What we judge, in our words: the report's row label (after the id).
    pub claim: String,
    /// A claim of the thesis (`true`), or about an addition of ours (`false`: reported
    /// apart, never counted).
    pub thesis: bool,
    /// `less`, `within`, `below` or `spread`.
    pub test: String,
    /// The factor (`within`) or bound (`below`, `spread`); none for `less`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// Whose tolerance it is: `thesis` (its own criterion) or `ours`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance_source: Option<String>,
    /// Why the tolerance has this value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance_why: Option<String>,
    /// The bound's name in the evidence (default: the number).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance_label: Option<String>,
    /// The name of the spread in the evidence (`spread` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// Judged on wall-clock figures (the verdict goes under `timing`).
    #[serde(default)]
    pub wall_clock: bool,
    /// The default experiment of the claim's cells.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub experiment: Option<String>,
    /// The pairs `[a, b]` of `less` and `within`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pairs: Option<Vec<Vec<CellSpec>>>,
    /// The cells of `below` and `spread`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cells: Option<Vec<CellSpec>>,
}

/// A number a claim is judged on, as the definition writes it: a table cell (`row` and
/// `column`), a number of the summary (`summary`, a JSON pointer) or the last value of a
/// summary signal (`signal`), of `experiment` (default: the claim's).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CellSpec {
    /// Its name in the evidence.
    pub label: String,
    /// The experiment (default: the claim's `experiment`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub experiment: Option<String>,
    /// The first row whose label starts with this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub row: Option<String>,
    /// The row's column: a 0-based index or `"avg"` (the last column).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub column: Option<ColumnSpec>,
    /// A JSON pointer into the experiment's summary, e.g.
    /// `/settling_cycles/LWPR/after_removal`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub summary: Option<String>,
    /// A summary signal (e.g. `prediction_time/LWPR`): its last value.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub signal: Option<String>,
}

/// A column as the definition writes it (checked by [`check`]).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ColumnSpec {
    /// A 0-based index.
    Index(i64),
    /// `"avg"`: the last column.
    Name(String),
    /// Anything else (refused).
    Other(toml::Value),
}

/// The tolerance a claim was judged with.
#[derive(Debug, Clone, Serialize)]
pub struct Tolerance {
    /// The factor or bound.
    pub value: f64,
    /// `thesis` (the thesis' own criterion) or `ours`.
    pub source: String,
    /// Why this value.
    pub why: String,
}

/// One claim and our verdict.
#[derive(Debug, Clone, Serialize)]
pub struct Claim {
    /// Short id, e.g. `6.9`.
    pub id: String,
    /// Where the thesis says it.
    pub source: String,
    /// The claim as we judge it, in our words.
    pub claim: String,
    /// The thesis' words.
    pub words: String,
    /// `Some(true)`: reproduced; `Some(false)`: not; `None`: not evaluated.
    pub reproduced: Option<bool>,
    /// The numbers it was judged on.
    pub evidence: String,
    /// The tolerance of a `within`, `below` or `spread` test.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<Tolerance>,
    /// Whether the verdict rests on wall-clock figures.
    pub wall_clock: bool,
    /// A claim of the thesis (`true`), or one about an addition of ours, reported
    /// apart and never counted with the thesis' (`false`).
    pub thesis: bool,
}

type Outcomes = BTreeMap<String, Outcome>;

/// A column of a table row.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Column {
    Index(usize),
    /// The last column (the average).
    Avg,
}

/// Where a number comes from.
#[derive(Debug, Clone, PartialEq)]
enum Source {
    Cell {
        experiment: String,
        row: String,
        column: Column,
    },
    Summary {
        experiment: String,
        pointer: String,
    },
    Signal {
        experiment: String,
        name: String,
    },
}

/// A checked number reference with its name in the evidence.
#[derive(Debug, Clone, PartialEq)]
struct Ref {
    label: String,
    source: Source,
}

/// A checked test.
#[derive(Debug, Clone, PartialEq)]
enum Test {
    /// Every pair `a < b`.
    Less(Vec<(Ref, Ref)>),
    /// Every pair within `factor` of each other.
    Within { factor: f64, pairs: Vec<(Ref, Ref)> },
    /// Every cell below `bound` (named `name` in the evidence).
    Below {
        bound: f64,
        name: String,
        cells: Vec<Ref>,
    },
    /// Largest / smallest cell below `bound` (the ratio named `label`, the bound `name`).
    Spread {
        bound: f64,
        name: String,
        label: String,
        cells: Vec<Ref>,
    },
}

/// A checked claim, ready to be judged.
#[derive(Debug, Clone)]
struct Checked {
    id: String,
    section: String,
    words: String,
    claim: String,
    thesis: bool,
    wall_clock: bool,
    tolerance: Option<Tolerance>,
    test: Test,
}

/// The test kinds a claim may name.
const TESTS: &str = "less, within, below, spread";

/// The number `s` refers to in the outcomes, or why there is none.
fn value(o: &Outcomes, s: &Source) -> Result<f64, String> {
    let outcome = |e: &str| o.get(e).ok_or_else(|| format!("`{e}` was not run"));
    match s {
        Source::Cell {
            experiment,
            row,
            column,
        } => {
            let t = &outcome(experiment)?.table;
            let r = t
                .rows
                .iter()
                .find(|r| r.label.starts_with(row.as_str()))
                .ok_or_else(|| format!("`{experiment}` has no row starting `{row}`"))?;
            let c = match column {
                Column::Index(c) => *c,
                Column::Avg => t
                    .columns
                    .len()
                    .checked_sub(1)
                    .ok_or_else(|| format!("`{experiment}`'s table has no columns"))?,
            };
            match r.ours.get(c) {
                Some(Some(v)) => Ok(*v),
                Some(None) => Err(format!(
                    "`{experiment}` row `{}` column {c} is blank",
                    r.label
                )),
                None => Err(format!(
                    "`{experiment}` row `{}` has no column {c} ({} columns)",
                    r.label,
                    r.ours.len()
                )),
            }
        }
        Source::Summary {
            experiment,
            pointer,
        } => outcome(experiment)?
            .summary
            .pointer(pointer)
            .and_then(serde_json::Value::as_f64)
            .ok_or_else(|| format!("`{experiment}`'s summary has no number at `{pointer}`")),
        Source::Signal { experiment, name } => outcome(experiment)?
            .summary
            .get("signals")
            .and_then(|s| s.get(name))
            .and_then(serde_json::Value::as_array)
            .and_then(|v| v.last())
            .and_then(serde_json::Value::as_f64)
            .ok_or_else(|| {
                format!("`{experiment}`'s summary has no signal `{name}` with a last value")
            }),
    }
}

/// `a < b` as evidence: `{la} {a} < {lb} {b}` (or `>=`).
fn ordered(la: &str, a: f64, lb: &str, b: f64) -> (bool, String) {
    (
        a < b,
        format!("{la} {a:.2} {} {lb} {b:.2}", if a < b { "<" } else { ">=" }),
    )
}

/// Judges every part of a claim: each gives whether it holds and its evidence, or why
/// it cannot be judged. Reproduced if every part holds, not evaluated if one cannot be
/// judged.
fn judge(parts: Vec<Result<(bool, String), String>>) -> (Option<bool>, String) {
    let mut ok = Some(true);
    let mut ev = Vec::with_capacity(parts.len());
    for p in parts {
        match p {
            Ok((holds, evidence)) => {
                if !holds {
                    ok = ok.map(|_| false);
                }
                ev.push(evidence);
            }
            Err(why) => {
                ok = None;
                ev.push(why);
            }
        }
    }
    (ok, ev.join("; "))
}

/// A pair's two numbers, or why it cannot be judged.
fn pair(o: &Outcomes, a: &Ref, b: &Ref) -> Result<(f64, f64), String> {
    let not = |why: String| format!("{} vs {}: not evaluated ({why})", a.label, b.label);
    Ok((
        value(o, &a.source).map_err(not)?,
        value(o, &b.source).map_err(not)?,
    ))
}

impl Checked {
    /// The claim judged on the outcomes.
    fn evaluate(&self, o: &Outcomes) -> Claim {
        let parts: Vec<Result<(bool, String), String>> = match &self.test {
            Test::Less(pairs) => pairs
                .iter()
                .map(|(ra, rb)| pair(o, ra, rb).map(|(a, b)| ordered(&ra.label, a, &rb.label, b)))
                .collect(),
            Test::Within { factor, pairs } => pairs
                .iter()
                .map(|(ra, rb)| {
                    let (la, lb) = (&ra.label, &rb.label);
                    let (a, b) = pair(o, ra, rb)?;
                    if !(a > 0.0 && b > 0.0) {
                        return Err(format!(
                            "{la} vs {lb}: not evaluated ({a:.2} / {b:.2}: a ratio needs two positive numbers)"
                        ));
                    }
                    let r = a / b;
                    let inside = r.max(1.0 / r) <= *factor;
                    Ok((
                        inside,
                        format!(
                            "{la} {a:.2} / {lb} {b:.2} = {r:.2} ({} {factor}x)",
                            if inside { "within" } else { "not within" }
                        ),
                    ))
                })
                .collect(),
            Test::Below { bound, name, cells } => cells
                .iter()
                .map(|r| {
                    value(o, &r.source)
                        .map(|a| ordered(&r.label, a, name, *bound))
                        .map_err(|why| format!("{} vs {name}: not evaluated ({why})", r.label))
                })
                .collect(),
            Test::Spread {
                bound,
                name,
                label,
                cells,
            } => {
                let values: Result<Vec<f64>, String> = cells
                    .iter()
                    .map(|r| {
                        value(o, &r.source).map_err(|why| format!("{}: {why}", r.label))
                    })
                    .collect();
                vec![
                    values
                        .map(|v| {
                            let lo = v.iter().copied().fold(f64::MAX, f64::min);
                            let hi = v.iter().copied().fold(f64::MIN, f64::max);
                            ordered(label, hi / lo.max(1e-12), name, *bound)
                        })
                        .map_err(|why| format!("{label} vs {name}: not evaluated ({why})")),
                ]
            }
        };
        let (reproduced, evidence) = judge(parts);
        Claim {
            id: self.id.clone(),
            source: self.section.clone(),
            claim: self.claim.clone(),
            words: self.words.clone(),
            reproduced,
            evidence,
            tolerance: self.tolerance.clone(),
            wall_clock: self.wall_clock,
            thesis: self.thesis,
        }
    }
}

/// Every claim judged on the outcomes, in the definition's order.
fn evaluate(claims: &[Checked], o: &Outcomes) -> Vec<Claim> {
    claims.iter().map(|c| c.evaluate(o)).collect()
}

fn bad(msg: impl Into<String>) -> ExperimentError {
    ExperimentError::Config(msg.into())
}

/// Checks one number reference of claim `c` (`at` names it in messages).
fn check_ref(
    c: &ClaimSpec,
    at: &str,
    r: &CellSpec,
    experiments: &[String],
) -> Result<Ref, ExperimentError> {
    let here = format!("claim `{}`, {at}", c.id);
    if r.label.trim().is_empty() {
        return Err(bad(format!("{here}: `label` is empty")));
    }
    let experiment = r
        .experiment
        .as_ref()
        .or(c.experiment.as_ref())
        .ok_or_else(|| {
            bad(format!(
                "{here}: no `experiment` (give one here or in the claim)"
            ))
        })?
        .clone();
    if !experiments.contains(&experiment) {
        return Err(bad(format!(
            "{here} names the experiment `{experiment}`, which `experiments` does not list (it runs: {})",
            experiments.join(", ")
        )));
    }
    let source = match (&r.row, &r.column, &r.summary, &r.signal) {
        (Some(row), Some(column), None, None) => {
            let column = match column {
                ColumnSpec::Index(i) if *i >= 0 => Column::Index(*i as usize),
                ColumnSpec::Name(s) if s == "avg" => Column::Avg,
                ColumnSpec::Index(i) => {
                    return Err(bad(format!(
                        "{here}: `column` must be a 0-based index or \"avg\", got {i}"
                    )));
                }
                ColumnSpec::Name(s) => {
                    return Err(bad(format!(
                        "{here}: `column` must be a 0-based index or \"avg\", got \"{s}\""
                    )));
                }
                ColumnSpec::Other(v) => {
                    return Err(bad(format!(
                        "{here}: `column` must be a 0-based index or \"avg\", got {v}"
                    )));
                }
            };
            if row.is_empty() {
                return Err(bad(format!("{here}: `row` is empty")));
            }
            Source::Cell {
                experiment,
                row: row.clone(),
                column,
            }
        }
        (None, None, Some(pointer), None) => {
            if !pointer.starts_with('/') {
                return Err(bad(format!(
                    "{here}: `summary` must be a JSON pointer starting with `/`, got `{pointer}`"
                )));
            }
            Source::Summary {
                experiment,
                pointer: pointer.clone(),
            }
        }
        (None, None, None, Some(name)) => Source::Signal {
            experiment,
            name: name.clone(),
        },
        _ => {
            return Err(bad(format!(
                "{here} (`{}`): give exactly one of `row` with `column`, `summary` or `signal`",
                r.label
            )));
        }
    };
    Ok(Ref {
        label: r.label.clone(),
        source,
    })
}

/// Checks one claim against the report's experiments.
fn check_claim(c: &ClaimSpec, experiments: &[String]) -> Result<Checked, ExperimentError> {
    let id = &c.id;
    for (key, v) in [
        ("section", &c.section),
        ("words", &c.words),
        ("claim", &c.claim),
    ] {
        if v.trim().is_empty() {
            return Err(bad(format!("claim `{id}`: `{key}` is empty")));
        }
    }
    let test = c.test.as_str();
    if !matches!(test, "less" | "within" | "below" | "spread") {
        return Err(bad(format!(
            "claim `{id}`: unknown test `{test}` (tests: {TESTS})"
        )));
    }
    // The tolerance: required by within, below and spread, refused by less.
    let tolerance = match (test, c.tolerance) {
        ("less", None) => {
            if c.tolerance_source.is_some()
                || c.tolerance_why.is_some()
                || c.tolerance_label.is_some()
            {
                return Err(bad(format!(
                    "claim `{id}`: test `less` takes no tolerance (`tolerance_*` given)"
                )));
            }
            None
        }
        ("less", Some(_)) => {
            return Err(bad(format!(
                "claim `{id}`: test `less` takes no `tolerance` (use `within` for a factor)"
            )));
        }
        (_, None) => {
            return Err(bad(format!(
                "claim `{id}`: test `{test}` needs a `tolerance` (with `tolerance_source` and `tolerance_why`)"
            )));
        }
        (_, Some(t)) => {
            if !t.is_finite() {
                return Err(bad(format!(
                    "claim `{id}`: `tolerance` must be finite, got {t}"
                )));
            }
            if matches!(test, "within" | "spread") && t < 1.0 {
                return Err(bad(format!(
                    "claim `{id}`: the `tolerance` of `{test}` is a factor of at least 1, got {t}"
                )));
            }
            let source = c.tolerance_source.clone().unwrap_or_default();
            if !matches!(source.as_str(), "thesis" | "ours") {
                return Err(bad(format!(
                    "claim `{id}`: `tolerance_source` must be \"thesis\" (the thesis' own criterion) or \"ours\", got {}",
                    c.tolerance_source
                        .as_ref()
                        .map_or("nothing".to_string(), |s| format!("\"{s}\""))
                )));
            }
            let why = c.tolerance_why.clone().unwrap_or_default();
            if why.trim().is_empty() {
                return Err(bad(format!(
                    "claim `{id}`: `tolerance_why` must say why the tolerance is {t}"
                )));
            }
            Some(Tolerance {
                value: t,
                source,
                why,
            })
        }
    };
    if c.label.is_some() != (test == "spread") {
        return Err(bad(format!(
            "claim `{id}`: `label` (the name of the spread) {}",
            if test == "spread" {
                "is needed by test `spread`"
            } else {
                "is only for test `spread`"
            }
        )));
    }
    let pairs = || -> Result<Vec<(Ref, Ref)>, ExperimentError> {
        if c.cells.is_some() {
            return Err(bad(format!(
                "claim `{id}`: test `{test}` takes `pairs`, not `cells`"
            )));
        }
        let pairs = c.pairs.as_deref().unwrap_or_default();
        if pairs.is_empty() {
            return Err(bad(format!(
                "claim `{id}`: test `{test}` needs at least one pair in `pairs`"
            )));
        }
        pairs
            .iter()
            .enumerate()
            .map(|(k, p)| match p.as_slice() {
                [a, b] => Ok((
                    check_ref(c, &format!("pair {}, a", k + 1), a, experiments)?,
                    check_ref(c, &format!("pair {}, b", k + 1), b, experiments)?,
                )),
                _ => Err(bad(format!(
                    "claim `{id}`, pair {}: a pair is [a, b], got {} cells",
                    k + 1,
                    p.len()
                ))),
            })
            .collect()
    };
    let cells = |least: usize| -> Result<Vec<Ref>, ExperimentError> {
        if c.pairs.is_some() {
            return Err(bad(format!(
                "claim `{id}`: test `{test}` takes `cells`, not `pairs`"
            )));
        }
        let cells = c.cells.as_deref().unwrap_or_default();
        if cells.len() < least {
            return Err(bad(format!(
                "claim `{id}`: test `{test}` needs at least {least} cell(s) in `cells`, got {}",
                cells.len()
            )));
        }
        cells
            .iter()
            .enumerate()
            .map(|(k, r)| check_ref(c, &format!("cell {}", k + 1), r, experiments))
            .collect()
    };
    let bound = tolerance.as_ref().map_or(0.0, |t| t.value);
    let name = c
        .tolerance_label
        .clone()
        .unwrap_or_else(|| format!("{bound}"));
    let test = match test {
        "less" => Test::Less(pairs()?),
        "within" => Test::Within {
            factor: bound,
            pairs: pairs()?,
        },
        "below" => Test::Below {
            bound,
            name,
            cells: cells(1)?,
        },
        _ => Test::Spread {
            bound,
            name,
            label: c.label.clone().unwrap_or_default(),
            cells: cells(2)?,
        },
    };
    Ok(Checked {
        id: id.clone(),
        section: c.section.clone(),
        words: c.words.clone(),
        claim: c.claim.clone(),
        thesis: c.thesis,
        wall_clock: c.wall_clock,
        tolerance,
        test,
    })
}

/// Parses and checks the report's definition whole: `kind`, every experiment a
/// shipped one other than a claims report (each once), and every claim (unique ids,
/// known tests, tolerances where a test needs one and only there, every number
/// reference well formed and naming a listed experiment).
fn prepare(text: &str) -> Result<(ClaimsConfig, Vec<Checked>), ExperimentError> {
    let cfg: ClaimsConfig =
        toml::from_str(text).map_err(|e| ExperimentError::Config(e.to_string()))?;
    if cfg.kind != "claims" {
        return Err(ExperimentError::Config(format!(
            "`kind` must be `claims`, got `{}`",
            cfg.kind
        )));
    }
    if cfg.experiments.is_empty() {
        return Err(ExperimentError::Config(
            "`experiments` must name at least one experiment".into(),
        ));
    }
    if let Some(bad) = cfg.experiments.iter().find(|e| {
        e.as_str() == cfg.name
            || !super::EXPERIMENTS
                .iter()
                .any(|x| x.name == e.as_str() && !x.config.contains("kind = \"claims\""))
    }) {
        return Err(ExperimentError::Config(format!(
            "experiments: `{bad}` is not a shipped experiment (or is a claims report itself)"
        )));
    }
    let mut seen = HashSet::new();
    if let Some(twice) = cfg.experiments.iter().find(|e| !seen.insert(e.as_str())) {
        return Err(bad(format!("experiments: `{twice}` is listed twice")));
    }
    if cfg.claim.is_empty() {
        return Err(bad("the report has no `[[claim]]`"));
    }
    let mut ids = HashSet::new();
    let mut claims = Vec::with_capacity(cfg.claim.len());
    for c in &cfg.claim {
        if c.id.trim().is_empty() {
            return Err(bad("a claim has an empty `id`"));
        }
        if !ids.insert(c.id.as_str()) {
            return Err(bad(format!("claim id `{}` appears twice", c.id)));
        }
        claims.push(check_claim(c, &cfg.experiments)?);
    }
    Ok((cfg, claims))
}

/// Checks the report's definition, as [`run`] does before running anything.
pub fn check(text: &str) -> Result<(), ExperimentError> {
    prepare(text).map(drop)
}

/// Runs the claims report from its TOML text: every experiment it lists, then every
/// claim evaluated on their tables.
pub fn run(text: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    let wall = Instant::now();
    let (cfg, checked) = prepare(text)?;
    let sub = RunOptions {
        out: None,
        config: None,
        progress: false,
        on_progress: None,
        seeds: 1,
        ..opts.clone()
    };
    // With `--out DIR`, every experiment writes its own outputs (and log) to
    // `DIR/<experiment>/`.
    let sub_out = |name: &str| RunOptions {
        out: opts.out.as_ref().map(|d| d.join(name)),
        ..sub.clone()
    };
    // On the bounded pool (see `pool`): at most as many at once as the machine has
    // cores, results in the listed order; their own parallel runs share the same cores.
    let mut outcomes = Outcomes::new();
    let progress = Progress::from_options(opts, cfg.experiments.len() as u64, "experiments");
    progress.message("running the chapters");
    let jobs: Vec<_> = cfg
        .experiments
        .iter()
        .map(|name| {
            let progress = progress.clone();
            let o = sub_out(name);
            move || {
                let r = super::run(name, &o);
                progress.inc(1);
                r
            }
        })
        .collect();
    for (name, o) in cfg
        .experiments
        .iter()
        .zip(super::pool::in_parallel("an experiment", jobs)?)
    {
        outcomes.insert(name.clone(), o);
    }
    progress.finish();
    let claims = evaluate(&checked, &outcomes);
    let rows = claims
        .iter()
        .map(|c| Row {
            label: if c.thesis {
                format!("{} {}", c.id, c.claim)
            } else {
                format!("{} (ours, not counted) {}", c.id, c.claim)
            },
            ours: vec![c.reproduced.map(|r| if r { 1.0 } else { 0.0 })],
            thesis: vec![Some(1.0)],
            sd: Vec::new(),
        })
        .collect();
    let table = Table {
        caption: "Claims of the thesis' chapters 4-6: reproduced by our simulation (1) or not (0)"
            .into(),
        columns: vec!["reproduced".into()],
        rows,
    };
    let (det, clock): (Vec<&Claim>, Vec<&Claim>) = claims.iter().partition(|c| !c.wall_clock);
    // Only the thesis' claims are counted; ours are reported beside them.
    let (det, own): (Vec<&Claim>, Vec<&Claim>) = det.into_iter().partition(|c| c.thesis);
    let yes = det.iter().filter(|c| c.reproduced == Some(true)).count();
    let ids = |verdict: Option<bool>| -> Vec<&str> {
        det.iter()
            .filter(|c| c.reproduced == verdict)
            .map(|c| c.id.as_str())
            .collect()
    };
    let (not_reproduced, not_evaluated) = (ids(Some(false)), ids(None));
    let notes: Vec<String> = claims
        .iter()
        .map(|c| {
            format!(
                "{}{} ({}): {} -- {}{}",
                c.id,
                if c.thesis { "" } else { " (ours, not counted)" },
                c.source,
                match c.reproduced {
                    Some(true) => "reproduced",
                    Some(false) => "NOT reproduced",
                    None => "not evaluated",
                },
                c.evidence,
                if c.wall_clock { " (wall-clock)" } else { "" }
            )
        })
        .collect();
    let mut deterministic_table = table.clone();
    deterministic_table.rows.retain(|r| {
        !clock
            .iter()
            .any(|c| r.label.starts_with(&format!("{} ", c.id)))
    });
    let log_path = match &opts.out {
        Some(dir) => Some(write_log(dir, &cfg.experiments, &outcomes, &claims)?),
        None => None,
    };
    // Every experiment's per-run tick statistics (deterministic clock; wall clock
    // under `timing`).
    let ticks: serde_json::Map<String, serde_json::Value> = outcomes
        .iter()
        .map(|(name, o)| (name.clone(), o.summary["ticks"].clone()))
        .collect();
    let wall_ticks: serde_json::Map<String, serde_json::Value> = outcomes
        .iter()
        .map(|(name, o)| (name.clone(), o.summary["timing"]["ticks"].clone()))
        .collect();
    let summary = json!({
        "experiment": cfg.name,
        "seed": opts.seed,
        "quick": opts.quick,
        "settings": serde_json::to_value(&cfg).map_err(ExperimentError::io)?,
        "table": deterministic_table,
        "log": log_path.as_ref().map(|p| p.display().to_string()),
        "ticks": ticks,
        "claims": det,
        "reproduced": yes,
        "evaluated": det.iter().filter(|c| c.reproduced.is_some()).count(),
        "not_reproduced": not_reproduced,
        "not_evaluated": not_evaluated,
        "own_claims": own,
        "notes": notes.iter().filter(|n| !n.ends_with("(wall-clock)")).collect::<Vec<_>>(),
        "timing": {
            "wall_s": wall.elapsed().as_secs_f64(),
            "ticks": wall_ticks,
            "claims": clock,
            "notes": notes.iter().filter(|n| n.ends_with("(wall-clock)")).collect::<Vec<_>>(),
        },
    });
    Ok(Outcome {
        table,
        summary,
        log_path,
    })
}

/// The report's MCAP log `dir/run.mcap`: a metadata record `experiment` (`name`, `log`:
/// its own log, relative to `dir`) per experiment run, one `claim` (`id`, `section`,
/// `thesis`, `verdict`, `evidence`) per claim, and the channel `/claims`
/// (`index`, `reproduced`: 1, 0, or NaN when not evaluated) with one message per claim
/// at `t = index` s.
fn write_log(
    dir: &std::path::Path,
    experiments: &[String],
    outcomes: &Outcomes,
    claims: &[Claim],
) -> Result<std::path::PathBuf, ExperimentError> {
    std::fs::create_dir_all(dir).map_err(ExperimentError::io)?;
    let file = crate::atomic::TempFile::new(&dir.join("run.mcap"));
    let sim = ExperimentError::sim;
    let mut log = invdyn_sim::McapLog::create(file.path()).map_err(sim)?;
    for name in experiments {
        let has_log = outcomes.get(name).is_some_and(|o| o.log_path.is_some());
        let rel = if has_log {
            format!("{name}/run.mcap")
        } else {
            String::new()
        };
        log.write_metadata("experiment", &[("experiment", name), ("log", &rel)])
            .map_err(sim)?;
    }
    let ch = log
        .add_channel("/claims", &["index", "reproduced"])
        .map_err(sim)?;
    for (i, c) in claims.iter().enumerate() {
        let verdict = match c.reproduced {
            Some(true) => "reproduced",
            Some(false) => "not reproduced",
            None => "not evaluated",
        };
        log.write_metadata(
            "claim",
            &[
                ("id", c.id.as_str()),
                ("section", c.source.as_str()),
                ("thesis", if c.thesis { "true" } else { "false" }),
                ("verdict", verdict),
                ("evidence", c.evidence.as_str()),
            ],
        )
        .map_err(sim)?;
        let v = c.reproduced.map_or(f64::NAN, |r| if r { 1.0 } else { 0.0 });
        log.write(ch, i as f64, &[&[i as f64], &[v]]).map_err(sim)?;
    }
    log.finish().map_err(sim)?;
    file.commit().map_err(ExperimentError::io)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped() -> &'static str {
        super::super::EXPERIMENTS
            .iter()
            .find(|e| e.name == "thesis-claims")
            .unwrap()
            .config
    }

    /// A report over `ch4-sim1` and `ch6-init` with the claims `claims` (TOML).
    fn report(claims: &str) -> String {
        format!(
            "kind = \"claims\"\nname = \"thesis-claims\"\nexperiments = [\"ch4-sim1\", \"ch6-init\"]\n{claims}"
        )
    }

    const LESS: &str = r#"
[[claim]]
id = "t.1"
section = "4.3, Table 4.1"
words = "Table 4.1: PD 4.07, CT 1.80"
claim = "CT beats PD"
thesis = true
test = "less"
experiment = "ch4-sim1"
pairs = [[{ row = "CT", column = 0, label = "CT" }, { row = "PD", column = "avg", label = "PD" }]]
"#;

    const WITHIN: &str = r#"
[[claim]]
id = "t.2"
section = "5.3.2"
words = "very similar"
claim = "CT and PD very similar"
thesis = true
test = "within"
tolerance = 1.5
tolerance_source = "ours"
tolerance_why = "no measure in the thesis"
experiment = "ch4-sim1"
pairs = [[{ row = "CT", column = 0, label = "CT" }, { row = "PD", column = 0, label = "PD" }]]
"#;

    fn err(text: &str) -> String {
        check(text).unwrap_err().to_string()
    }

    fn outcome(rows: &[(&str, &[f64])], summary: serde_json::Value) -> Outcome {
        let n = rows.first().map_or(0, |r| r.1.len());
        Outcome {
            table: Table {
                caption: "test".into(),
                columns: (0..n).map(|c| format!("c{c}")).collect(),
                rows: rows
                    .iter()
                    .map(|(label, v)| Row {
                        label: (*label).into(),
                        ours: v.iter().map(|x| Some(*x)).collect(),
                        thesis: vec![None; v.len()],
                        sd: Vec::new(),
                    })
                    .collect(),
            },
            summary,
            log_path: None,
        }
    }

    /// `ch4-sim1` with PD and CT rows (the last column is the average).
    fn sim1(pd: f64, ct: f64) -> Outcomes {
        let mut o = Outcomes::new();
        o.insert(
            "ch4-sim1".into(),
            outcome(&[("PD", &[pd, 0.0, pd]), ("CT", &[ct, 0.0, ct])], json!({})),
        );
        o
    }

    fn judged(text: &str, o: &Outcomes) -> Vec<Claim> {
        let (_, checked) = prepare(text).unwrap();
        evaluate(&checked, o)
    }

    #[test]
    fn the_shipped_claims_parse_and_check() {
        let (cfg, claims) = prepare(shipped()).unwrap();
        assert_eq!(claims.len(), cfg.claim.len());
        assert!(claims.len() >= 25, "{}", claims.len());
        // Chapter 4's Simulation III is judged, by two claims.
        let sim3 = claims
            .iter()
            .filter(|c| {
                let refs: Vec<&Ref> = match &c.test {
                    Test::Less(p) | Test::Within { pairs: p, .. } => {
                        p.iter().flat_map(|(a, b)| [a, b]).collect()
                    }
                    Test::Below { cells, .. } | Test::Spread { cells, .. } => {
                        cells.iter().collect()
                    }
                };
                refs.iter().any(|r| {
                    matches!(&r.source, Source::Cell { experiment, .. } if experiment == "ch4-sim3")
                })
            })
            .map(|c| c.id.as_str())
            .collect::<Vec<_>>();
        assert_eq!(sim3, ["4.6", "4.7"]);
        // Ours apart, the wall-clock one marked, every tolerance stated and ours.
        let own: Vec<&str> = claims
            .iter()
            .filter(|c| !c.thesis)
            .map(|c| c.id.as_str())
            .collect();
        assert_eq!(own, ["5.4b"]);
        let clock: Vec<&str> = claims
            .iter()
            .filter(|c| c.wall_clock)
            .map(|c| c.id.as_str())
            .collect();
        assert_eq!(clock, ["5.7"]);
        let tol: Vec<(&str, f64, &str)> = claims
            .iter()
            .filter_map(|c| {
                c.tolerance
                    .as_ref()
                    .map(|t| (c.id.as_str(), t.value, t.source.as_str()))
            })
            .collect();
        assert_eq!(
            tol,
            [
                ("4.5", 10.0, "ours"),
                ("5.1a", 1.5, "ours"),
                ("6.4a", 1.5, "ours"),
                ("6.4b", 1.5, "ours")
            ]
        );
        assert!(claims.iter().all(|c| !c.words.is_empty()));
    }

    #[test]
    fn bad_claim_files_are_refused_with_clear_messages() {
        assert!(check(&report(LESS)).is_ok());
        assert!(check(&report(WITHIN)).is_ok());
        let e = err(&report(
            &LESS.replace("test = \"less\"", "test = \"fewer\""),
        ));
        assert!(
            e.contains("claim `t.1`: unknown test `fewer` (tests: less, within, below, spread)"),
            "{e}"
        );
        let e = err(&report(&format!("{LESS}{LESS}")));
        assert!(e.contains("claim id `t.1` appears twice"), "{e}");
        let e = err(&report(&WITHIN.replace("tolerance = 1.5\n", "")));
        assert!(
            e.contains("claim `t.2`: test `within` needs a `tolerance`"),
            "{e}"
        );
        let e = err(&report(
            &LESS.replace("experiment = \"ch4-sim1\"", "experiment = \"ch4-sim3\""),
        ));
        assert!(
            e.contains(
                "claim `t.1`, pair 1, a names the experiment `ch4-sim3`, which `experiments` does not list"
            ),
            "{e}"
        );
        let e = err(&report(&LESS.replace("column = 0", "column = \"mean\"")));
        assert!(
            e.contains("pair 1, a: `column` must be a 0-based index or \"avg\", got \"mean\""),
            "{e}"
        );
        let e = err(&report(&LESS.replace("column = 0", "column = -1")));
        assert!(e.contains("got -1"), "{e}");
        let e = err(&report(
            &LESS.replace("test = \"less\"", "test = \"less\"\ntolerance = 1.1"),
        ));
        assert!(e.contains("test `less` takes no `tolerance`"), "{e}");
        let e = err(&report(&WITHIN.replace("\"ours\"", "\"mine\"")));
        assert!(e.contains("`tolerance_source` must be \"thesis\""), "{e}");
        let e = err(&report(
            &WITHIN.replace("tolerance = 1.5", "tolerance = 0.5"),
        ));
        assert!(e.contains("a factor of at least 1, got 0.5"), "{e}");
        let e = err(&report(
            &WITHIN.replace("tolerance_why = \"no measure in the thesis\"\n", ""),
        ));
        assert!(e.contains("`tolerance_why` must say why"), "{e}");
        let e = err(&report(&LESS.replace(
            "{ row = \"CT\", column = 0, label = \"CT\" }",
            "{ row = \"CT\", column = 0, summary = \"/x\", label = \"CT\" }",
        )));
        assert!(
            e.contains("give exactly one of `row` with `column`, `summary` or `signal`"),
            "{e}"
        );
        let e = err(&report(&LESS.replace(
            "{ row = \"PD\", column = \"avg\", label = \"PD\" }]",
            "{ row = \"PD\", column = \"avg\", label = \"PD\" }, { row = \"PD\", column = 1, label = \"x\" }]",
        )));
        assert!(e.contains("pair 1: a pair is [a, b], got 3 cells"), "{e}");
        let e = err(&report(&LESS.replace(
            "words = \"Table 4.1: PD 4.07, CT 1.80\"",
            "words = \" \"",
        )));
        assert!(e.contains("claim `t.1`: `words` is empty"), "{e}");
        let e = err(&report(&LESS.replace("thesis = true\n", "")));
        assert!(e.contains("thesis"), "{e}");
        let e = err(&report(""));
        assert!(e.contains("no `[[claim]]`"), "{e}");
        let e = err(&report(LESS).replace("\"ch6-init\"]", "\"ch6-init\", \"ch4-sim1\"]"));
        assert!(e.contains("`ch4-sim1` is listed twice"), "{e}");
    }

    #[test]
    fn less_and_within_judge_both_ways() {
        let text = report(&format!("{LESS}{WITHIN}"));
        // CT 1.0 < PD 1.2, and within 1.5x.
        let c = judged(&text, &sim1(1.2, 1.0));
        assert_eq!(c[0].reproduced, Some(true));
        assert_eq!(c[0].evidence, "CT 1.00 < PD 1.20");
        assert_eq!(c[1].reproduced, Some(true));
        assert_eq!(c[1].evidence, "CT 1.00 / PD 1.20 = 0.83 (within 1.5x)");
        assert_eq!(c[1].tolerance.as_ref().unwrap().source, "ours");
        // CT 2.0 >= PD 1.0, and 2x apart.
        let c = judged(&text, &sim1(1.0, 2.0));
        assert_eq!(c[0].reproduced, Some(false));
        assert_eq!(c[0].evidence, "CT 2.00 >= PD 1.00");
        assert_eq!(c[1].reproduced, Some(false));
        assert_eq!(c[1].evidence, "CT 2.00 / PD 1.00 = 2.00 (not within 1.5x)");
        // Equal numbers: not less, but within.
        let c = judged(&text, &sim1(1.0, 1.0));
        assert_eq!(
            (c[0].reproduced, c[1].reproduced),
            (Some(false), Some(true))
        );
        // A zero cannot be judged as a ratio.
        let c = judged(&text, &sim1(1.0, 0.0));
        assert_eq!(c[1].reproduced, None);
        assert!(c[1].evidence.contains("not evaluated"), "{}", c[1].evidence);
    }

    #[test]
    fn below_spread_summaries_signals_and_missing_numbers() {
        let text = report(
            r#"
[[claim]]
id = "b"
section = "s"
words = "w"
claim = "c"
thesis = true
test = "below"
tolerance = 10.0
tolerance_source = "ours"
tolerance_why = "y"
tolerance_label = "~0"
experiment = "ch6-init"
cells = [{ row = "LWPR RBD Final", column = "avg", label = "RBD" }, { row = "LWPR Grav", column = 0, label = "Grav" }]

[[claim]]
id = "s"
section = "s"
words = "w"
claim = "c"
thesis = true
test = "spread"
label = "max/min final"
tolerance = 1.5
tolerance_source = "thesis"
tolerance_why = "y"
experiment = "ch6-init"
cells = [{ row = "LWPR RBD Final", column = "avg", label = "RBD" }, { row = "LWPR Grav", column = "avg", label = "Grav" }]

[[claim]]
id = "o"
section = "s"
words = "w"
claim = "c"
thesis = false
test = "less"
experiment = "ch6-init"
pairs = [[{ summary = "/settle/after", label = "after" }, { signal = "time/x", label = "x" }]]

[[claim]]
id = "m"
section = "s"
words = "w"
claim = "c"
thesis = true
test = "less"
experiment = "ch6-init"
pairs = [[{ row = "SOGP", column = 0, label = "SOGP" }, { row = "FF", column = 9, label = "FF" }]]
"#,
        );
        let mut o = Outcomes::new();
        o.insert(
            "ch6-init".into(),
            outcome(
                &[
                    ("LWPR RBD Final", &[4.0, 6.0]),
                    ("LWPR Grav Final", &[12.0, 9.0]),
                ],
                json!({ "settle": { "after": 3 }, "signals": { "time/x": [9.0, 2.0] } }),
            ),
        );
        let c = judged(&text, &o);
        // 6 and 12 below 10: not all.
        assert_eq!(c[0].reproduced, Some(false));
        assert_eq!(c[0].evidence, "RBD 6.00 < ~0 10.00; Grav 12.00 >= ~0 10.00");
        // 9 / 6 = 1.5 is not below 1.5.
        assert_eq!(c[1].reproduced, Some(false));
        assert_eq!(c[1].evidence, "max/min final 1.50 >= 1.5 1.50");
        assert_eq!(c[1].tolerance.as_ref().unwrap().source, "thesis");
        // Summary 3 against the signal's last value 2; ours, not the thesis'.
        assert_eq!((c[2].reproduced, c[2].thesis), (Some(false), false));
        assert_eq!(c[2].evidence, "after 3.00 >= x 2.00");
        // A row that is not there: not evaluated, saying why.
        assert_eq!(c[3].reproduced, None);
        assert_eq!(
            c[3].evidence,
            "SOGP vs FF: not evaluated (`ch6-init` has no row starting `SOGP`)"
        );
        // Smaller numbers reverse the first two.
        o.get_mut("ch6-init").unwrap().table.rows[1].ours = vec![Some(5.0), Some(7.0)];
        let c = judged(&text, &o);
        assert_eq!((c[0].reproduced, c[1].reproduced), (Some(true), Some(true)));
        assert_eq!(c[1].evidence, "max/min final 1.17 < 1.5 1.50");
    }
}
