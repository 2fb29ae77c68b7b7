//! `thesis-claims`: runs the chapter 4-6 experiments and states, for each claim of the
//! thesis' chapter summaries (4.4, 5.4, 6.3, 7.1), whether our simulation reproduces it,
//! with the numbers it was judged on.
//!
//! A claim is an inequality between cells of our tables (the same cells the thesis
//! argues from); it is "reproduced" when our numbers satisfy it. The experiments run
//! with the options given (`--quick` runs the quick variants, whose verdicts can differ
//! from the full runs'), in parallel on the bounded pool of [`super::pool`]. The
//! prediction-time claim is judged on wall-clock measurements and so may change from run
//! to run; its verdict is kept under `timing`.

use std::collections::BTreeMap;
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
    /// The experiments run (a claim whose experiment is missing is reported as not
    /// evaluated).
    pub experiments: Vec<String>,
}

/// One claim and our verdict.
#[derive(Debug, Clone, Serialize)]
pub struct Claim {
    /// Short id, e.g. `6.9`.
    pub id: String,
    /// Where the thesis says it.
    pub source: String,
    /// The claim, in the thesis' words or close to them.
    pub claim: String,
    /// `Some(true)`: reproduced; `Some(false)`: not; `None`: not evaluated.
    pub reproduced: Option<bool>,
    /// The numbers it was judged on.
    pub evidence: String,
    /// Whether the verdict rests on wall-clock figures.
    pub wall_clock: bool,
    /// A claim of the thesis (`true`), or one about an addition of ours, reported
    /// apart and never counted with the thesis' (`false`).
    pub thesis: bool,
}

type Outcomes = BTreeMap<String, Outcome>;

/// The cell of `experiment`'s row whose label starts with `row`, column `col`.
fn cell(o: &Outcomes, experiment: &str, row: &str, col: usize) -> Option<f64> {
    o.get(experiment)?
        .table
        .rows
        .iter()
        .find(|r| r.label.starts_with(row))?
        .ours
        .get(col)
        .copied()
        .flatten()
}

/// The share of the needed torque (%) below which LWPR's prediction counts as the
/// thesis' "~0" (claim 4.5): a bound of ours.
const NEAR_ZERO_SHARE: f64 = 10.0;

/// The last column (the average) of a row.
fn avg(o: &Outcomes, experiment: &str, row: &str) -> Option<f64> {
    let t = &o.get(experiment)?.table;
    cell(o, experiment, row, t.columns.len() - 1)
}

struct Builder<'a> {
    o: &'a Outcomes,
    claims: Vec<Claim>,
}

impl Builder<'_> {
    /// Claim `a < b` for every pair, with the labels naming the numbers.
    fn less(
        &mut self,
        id: &str,
        source: &str,
        claim: &str,
        pairs: &[(&str, Option<f64>, &str, Option<f64>)],
    ) {
        self.judge(id, source, claim, pairs, |la, a, lb, b| {
            Some((
                a < b,
                format!("{la} {a:.2} {} {lb} {b:.2}", if a < b { "<" } else { ">=" }),
            ))
        });
    }

    /// Claim `a` within a factor `factor` of `b` (either way) for every pair: the
    /// thesis' "very similar", with a bound of ours stated in the claim.
    fn within(
        &mut self,
        id: &str,
        source: &str,
        claim: &str,
        factor: f64,
        pairs: &[(&str, Option<f64>, &str, Option<f64>)],
    ) {
        self.judge(id, source, claim, pairs, |la, a, lb, b| {
            (a > 0.0 && b > 0.0).then(|| {
                let r = a / b;
                let inside = r.max(1.0 / r) <= factor;
                (
                    inside,
                    format!(
                        "{la} {a:.2} / {lb} {b:.2} = {r:.2} ({} {factor}x)",
                        if inside { "within" } else { "not within" }
                    ),
                )
            })
        });
    }

    /// A claim judged pair by pair: `test(label_a, a, label_b, b)` gives whether the
    /// pair holds and its evidence, or `None` when it cannot be judged. The claim is
    /// reproduced if every pair holds, not evaluated if a number is missing or a pair
    /// cannot be judged.
    fn judge(
        &mut self,
        id: &str,
        source: &str,
        claim: &str,
        pairs: &[(&str, Option<f64>, &str, Option<f64>)],
        test: impl Fn(&str, f64, &str, f64) -> Option<(bool, String)>,
    ) {
        let mut ok = Some(true);
        let mut ev = Vec::new();
        for (la, a, lb, b) in pairs {
            match a.zip(*b).and_then(|(a, b)| test(la, a, lb, b)) {
                Some((holds, evidence)) => {
                    if !holds {
                        ok = ok.map(|_| false);
                    }
                    ev.push(evidence);
                }
                None => {
                    ok = None;
                    ev.push(format!("{la} vs {lb}: not run"));
                }
            }
        }
        self.claims.push(Claim {
            id: id.into(),
            source: source.into(),
            claim: claim.into(),
            reproduced: ok,
            evidence: ev.join("; "),
            wall_clock: false,
            thesis: true,
        });
    }

    /// As [`Builder::less`], for a claim about an addition of ours (not the thesis').
    fn less_ours(
        &mut self,
        id: &str,
        source: &str,
        claim: &str,
        pairs: &[(&str, Option<f64>, &str, Option<f64>)],
    ) {
        self.less(id, source, claim, pairs);
        if let Some(c) = self.claims.last_mut() {
            c.thesis = false;
        }
    }
}

/// Evaluates every claim on the outcomes.
pub fn evaluate(o: &Outcomes) -> Vec<Claim> {
    let mut b = Builder {
        o,
        claims: Vec::new(),
    };
    let c = |e: &str, r: &str, k: usize| cell(o, e, r, k);
    // Chapter 4.
    b.less(
        "4.1",
        "4.4, Table 4.1",
        "CT with the exact model tracks better than PD",
        &[("CT", c("ch4-sim1", "CT", 0), "PD", c("ch4-sim1", "PD", 0))],
    );
    b.less(
        "4.2",
        "4.4, Table 4.1",
        "LWPR improves with training time (180 s better than 60 s)",
        &[(
            "LWPR 180 s",
            c("ch4-sim1", "LWPR, 180s", 0),
            "LWPR 60 s",
            c("ch4-sim1", "LWPR, 60s", 0),
        )],
    );
    b.less(
        "4.3",
        "4.4, Table 4.2",
        "with an unknown +1 kg payload, ACT and LWPR beat CT",
        &[
            ("ACT", c("ch4-sim2", "ACT", 2), "CT", c("ch4-sim2", "CT", 2)),
            (
                "LWPR",
                c("ch4-sim2", "LWPR", 2),
                "CT",
                c("ch4-sim2", "CT", 2),
            ),
        ],
    );
    b.less(
        "4.6",
        "4.4, Simulation III, Table 4.3",
        "inaccurate knowledge of the dynamic parameters causes significant degradation in performance for the CT controller (+5 % error worse than +1 %)",
        &[("CT +1 %", c("ch4-sim3", "CT", 0), "CT +5 %", c("ch4-sim3", "CT", 2))],
    );
    b.less(
        "4.7",
        "4.4, Simulation III, Table 4.3",
        "with errors in every link's parameters the ACT controller was particularly poor in comparison to the LWPR controller, and even the CT controller",
        &[
            ("LWPR +1 %", c("ch4-sim3", "LWPR", 0), "ACT +1 %", c("ch4-sim3", "ACT", 0)),
            ("LWPR +5 %", c("ch4-sim3", "LWPR", 2), "ACT +5 %", c("ch4-sim3", "ACT", 2)),
            ("CT +1 %", c("ch4-sim3", "CT", 0), "ACT +1 %", c("ch4-sim3", "ACT", 0)),
            ("CT +5 %", c("ch4-sim3", "CT", 2), "ACT +5 %", c("ch4-sim3", "ACT", 2)),
        ],
    );
    b.less(
        "4.4",
        "7.1, Table 4.4",
        "on a PE trajectory with known structure, ACT (full friction) outperforms LWPR",
        &[(
            "ACT full",
            c("ch4-sim4", "ACT, full", 0),
            "LWPR 240 s",
            c("ch4-sim4", "LWPR, 240s", 0),
        )],
    );
    // "~0" read as below 10 % of the needed torque: a bound of ours.
    let near_zero = Some(NEAR_ZERO_SHARE);
    b.less(
        "4.5",
        "4.3, 4.4, 7.1",
        "outside its training region (0.5 Hz, masses above 1 kg, parameter errors above 10 %) LWPR predicts ~0 and the controller relies entirely on feedback (~0: below 10 % of the needed torque, our bound)",
        &[
            ("share at 0.50 Hz", c("ch4-generalisation", "0.50 Hz", 2), "~0", near_zero),
            ("share at +2 kg", c("ch4-generalisation", "+2 kg", 2), "~0", near_zero),
            (
                "share at +20 % parameters",
                c("ch4-generalisation", "+20% parameters", 2),
                "~0",
                near_zero,
            ),
        ],
    );
    // Chapter 5.
    let f = "ch5-full-prior";
    let g = "ch5-gravity-prior";
    b.within(
        "5.1a",
        "5.3.2, Table 5.1",
        "with the RBD prior, the performance of the GP controllers after one cycle is very similar to that of the computed torque controller (very similar: within 1.5x, our bound)",
        1.5,
        &[
            ("SOGP initial", avg(o, f, "SOGP, Initial"), "CT", avg(o, f, "CT")),
            ("SPGP initial", avg(o, f, "SPGP, Initial"), "CT", avg(o, f, "CT")),
        ],
    );
    b.less(
        "5.1",
        "5.4, Table 5.1",
        "with the RBD prior, LWPR starts worse than the GPs",
        &[
            (
                "SOGP initial",
                avg(o, f, "SOGP, Initial"),
                "LWPR initial",
                avg(o, f, "LWPR, Initial"),
            ),
            (
                "SPGP initial",
                avg(o, f, "SPGP, Initial"),
                "LWPR initial",
                avg(o, f, "LWPR, Initial"),
            ),
        ],
    );
    for (id, e, t) in [("5.2", f, "90s"), ("5.3", g, "150s")] {
        let lw = format!("LWPR, {t}");
        let so = format!("SOGP, {t}");
        let sp = format!("SPGP, {t}");
        b.less(
            id,
            "5.4, Tables 5.1-5.2",
            &format!("every learner improves on its initial performance ({e})"),
            &[
                (
                    "LWPR final",
                    avg(o, e, &lw),
                    "initial",
                    avg(o, e, "LWPR, Initial"),
                ),
                (
                    "SPGP final",
                    avg(o, e, &sp),
                    "initial",
                    avg(o, e, "SPGP, Initial"),
                ),
                (
                    "SOGP final",
                    avg(o, e, &so),
                    "initial",
                    avg(o, e, "SOGP, Initial"),
                ),
            ],
        );
    }
    b.less(
        "5.4",
        "5.4",
        "after training, the learners outperform CT with the erroneous model (full prior)",
        &[
            (
                "LWPR 90 s",
                avg(o, f, "LWPR, 90s (4"),
                "CT",
                avg(o, f, "CT"),
            ),
            (
                "SOGP 90 s",
                avg(o, f, "SOGP, 90s (1"),
                "CT",
                avg(o, f, "CT"),
            ),
        ],
    );
    b.less(
        "5.4c",
        "5.4, Table 5.2",
        "after 150 s with the gravity prior, the learners have compensated for friction and clearly outperform CT with the erroneous model",
        &[
            (
                "LWPR 150 s",
                avg(o, g, "LWPR, 150s (4"),
                "CT",
                avg(o, g, "CT"),
            ),
            (
                "SPGP 150 s",
                avg(o, g, "SPGP, 150s (1"),
                "CT",
                avg(o, g, "CT"),
            ),
            (
                "SOGP 150 s",
                avg(o, g, "SOGP, 150s (1"),
                "CT",
                avg(o, g, "CT"),
            ),
        ],
    );
    b.less_ours(
        "5.4b",
        "5.4 (our second LWPR setting)",
        "after training, LWPR with std-normalised inputs (init_D = 5) outperforms CT with the erroneous model (full prior)",
        &[(
            "LWPR (alt) 90 s",
            avg(o, f, "LWPR (alt), 90s"),
            "CT",
            avg(o, f, "CT"),
        )],
    );
    b.less(
        "5.5",
        "5.4, Tables 5.1-5.2",
        "initial performance with the full RBD prior is better than with the gravity prior",
        &[
            (
                "LWPR full",
                avg(o, f, "LWPR, Initial"),
                "LWPR gravity",
                avg(o, g, "LWPR, Initial"),
            ),
            (
                "SOGP full",
                avg(o, f, "SOGP, Initial"),
                "SOGP gravity",
                avg(o, g, "SOGP, Initial"),
            ),
        ],
    );
    b.less(
        "5.6",
        "5.3, Figures 5.4, 5.6",
        "a prior makes the initial performance better than no prior",
        &[
            (
                "LWPR gravity prior",
                avg(o, g, "LWPR, Initial"),
                "no prior",
                avg(o, g, "LWPR, no prior"),
            ),
            (
                "SOGP gravity prior",
                avg(o, g, "SOGP, Initial"),
                "no prior",
                avg(o, g, "SOGP, no prior"),
            ),
        ],
    );
    prediction_time_claim(&mut b);
    // Chapter 6.
    let x = |e: &str, r: &str| avg(o, e, r);
    b.less(
        "6.1",
        "6.3.1, Table 6.1",
        "FF outperforms CT on filtered finite-difference derivatives",
        &[("FF", x("ch6-ff-vs-ct", "FF"), "CT", x("ch6-ff-vs-ct", "CT"))],
    );
    let i = "ch6-init";
    b.less(
        "6.2",
        "6.3.2, Table 6.2",
        "motor babbling gives LWPR the best initial performance",
        &[
            (
                "MB",
                x(i, "LWPR MB Initial"),
                "RBD",
                x(i, "LWPR RBD Initial"),
            ),
            (
                "MB",
                x(i, "LWPR MB Initial"),
                "Grav",
                x(i, "LWPR Grav Initial"),
            ),
        ],
    );
    b.less(
        "6.3",
        "6.3.2, Tables 6.2-6.3",
        "RBD initialisation starts better than gravity-only initialisation",
        &[
            (
                "LWPR RBD",
                x(i, "LWPR RBD Initial"),
                "LWPR Grav",
                x(i, "LWPR Grav Initial"),
            ),
            (
                "SOGP RBD",
                x(i, "SOGP RBD Initial"),
                "SOGP Grav",
                x(i, "SOGP Grav Initial"),
            ),
        ],
    );
    for l in ["LWPR", "SOGP"] {
        let finals: Vec<Option<f64>> = ["RBD", "Grav", "MB"]
            .iter()
            .map(|s| x(i, &format!("{l} {s} Final")))
            .collect();
        let spread = finals
            .iter()
            .copied()
            .collect::<Option<Vec<f64>>>()
            .map(|v| {
                let lo = v.iter().cloned().fold(f64::MAX, f64::min);
                let hi = v.iter().cloned().fold(f64::MIN, f64::max);
                hi / lo.max(1e-12)
            });
        b.less(
            if l == "LWPR" { "6.4a" } else { "6.4b" },
            "6.3.2, 7.1",
            &format!("after 50 cycles the three initialisations of {l} converge (largest final error within 1.5x of the smallest)"),
            &[("max/min final", spread, "1.5", Some(1.5))],
        );
    }
    b.less(
        "6.5",
        "6.3.2, 7.1",
        "the trained learners end better than FF with the inaccurate model",
        &[
            ("LWPR RBD final", x(i, "LWPR RBD Final"), "FF", x(i, "FF")),
            ("SOGP RBD final", x(i, "SOGP RBD Final"), "FF", x(i, "FF")),
        ],
    );
    b.less(
        "6.6",
        "6.3.2",
        "SOGP initialised by motor babbling starts significantly better than FF",
        &[("SOGP MB initial", x(i, "SOGP MB Initial"), "FF", x(i, "FF"))],
    );
    b.less(
        "6.7",
        "6.3.3, Figures 6.6-6.7",
        "PD is worst in z (no gravity compensation); the RBD-initialised learners compensate gravity from the start",
        &[
            ("LWPR RBD initial z", c("ch6-pd", "LWPR RBD Initial", 2), "PD z", c("ch6-pd", "PD", 2)),
            ("SOGP RBD initial z", c("ch6-pd", "SOGP RBD Initial", 2), "PD z", c("ch6-pd", "PD", 2)),
        ],
    );
    let p = "ch6-payload";
    b.less(
        "6.8",
        "6.3.4, Tables 6.4-6.5",
        "heavier unknown payloads make the initial performance worse",
        &[
            (
                "LWPR no load",
                x(p, "LWPR No Load Initial"),
                "55 %",
                x(p, "LWPR 55% Initial"),
            ),
            (
                "LWPR 55 %",
                x(p, "LWPR 55% Initial"),
                "80 %",
                x(p, "LWPR 80% Initial"),
            ),
            (
                "SOGP no load",
                x(p, "SOGP No Load Initial"),
                "55 %",
                x(p, "SOGP 55% Initial"),
            ),
            (
                "SOGP 55 %",
                x(p, "SOGP 55% Initial"),
                "80 %",
                x(p, "SOGP 80% Initial"),
            ),
        ],
    );
    let settle = |l: &str, k: &str| {
        o.get(p)
            .and_then(|r| r.summary["settling_cycles"][l][k].as_f64())
    };
    b.less(
        "6.9",
        "6.3.4, Figures 6.11-6.12",
        "after the payload is removed LWPR re-adapts faster than with the payload, and faster than SOGP",
        &[
            (
                "LWPR cycles after removal",
                settle("LWPR", "after_removal"),
                "with the payload",
                settle("LWPR", "with_payload"),
            ),
            (
                "LWPR cycles after removal",
                settle("LWPR", "after_removal"),
                "SOGP",
                settle("SOGP", "after_removal"),
            ),
        ],
    );
    let fa = "ch6-fast";
    b.less(
        "6.10",
        "6.3.5, Tables 6.6-6.7",
        "on the fast trajectory, gravity-initialised learners are worse than RBD-initialised ones",
        &[
            (
                "LWPR RBD initial",
                x(fa, "LWPR RBD Initial"),
                "Grav",
                x(fa, "LWPR Grav Initial"),
            ),
            (
                "LWPR RBD final",
                x(fa, "LWPR RBD Final"),
                "Grav",
                x(fa, "LWPR Grav Final"),
            ),
            (
                "SOGP RBD initial",
                x(fa, "SOGP RBD Initial"),
                "Grav",
                x(fa, "SOGP Grav Initial"),
            ),
        ],
    );
    b.less(
        "6.11",
        "7.1",
        "in simulation SOGP ends at least as well as LWPR although it sees fewer points",
        &[
            (
                "SOGP RBD final",
                x(i, "SOGP RBD Final"),
                "LWPR",
                x(i, "LWPR RBD Final"),
            ),
            (
                "SOGP Grav final",
                x(i, "SOGP Grav Final"),
                "LWPR",
                x(i, "LWPR Grav Final"),
            ),
        ],
    );
    b.claims
}

/// Figure 5.8: LWPR predicts fastest, SOGP faster than SPGP (at the largest dataset).
fn prediction_time_claim(b: &mut Builder<'_>) {
    let last = |key: &str| -> Option<f64> {
        let s = b.o.get("ch5-prediction-time")?.summary.get("signals")?;
        let (_, v) = s
            .as_object()?
            .iter()
            .find(|(k, _)| k.to_lowercase() == format!("prediction_time/{key}"))?;
        v.as_array()?.last()?.as_f64()
    };
    let (l, so, sp) = (last("lwpr"), last("sogp"), last("spgp"));
    b.less(
        "5.7",
        "5.3.2, Figure 5.8",
        "LWPR has the lowest prediction time; SOGP is faster than SPGP",
        &[
            ("LWPR us", l, "SOGP us", so),
            ("SOGP us", so, "SPGP us", sp),
        ],
    );
    if let Some(c) = b.claims.last_mut() {
        c.wall_clock = true;
    }
}

/// Parses and checks the report's definition: `kind`, and every experiment a shipped
/// one other than a claims report.
fn prepare(text: &str) -> Result<ClaimsConfig, ExperimentError> {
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
    Ok(cfg)
}

/// Checks the report's definition, as [`run`] does before running anything.
pub fn check(text: &str) -> Result<(), ExperimentError> {
    prepare(text).map(drop)
}

/// Runs the claims report from its TOML text: every experiment it lists, then every
/// claim evaluated on their tables.
pub fn run(text: &str, opts: &RunOptions) -> Result<Outcome, ExperimentError> {
    let wall = Instant::now();
    let cfg = prepare(text)?;
    let sub = RunOptions {
        out: None,
        config: None,
        progress: false,
        seeds: 1,
        ..opts.clone()
    };
    // On the bounded pool (see `pool`): at most as many at once as the machine has
    // cores, results in the listed order; their own parallel runs share the same cores.
    let mut outcomes = Outcomes::new();
    let sub = &sub;
    let progress = Progress::new(opts.progress, cfg.experiments.len() as u64, "experiments");
    progress.message("running the chapters");
    let jobs: Vec<_> = cfg
        .experiments
        .iter()
        .map(|name| {
            let progress = progress.clone();
            move || {
                let o = super::run(name, sub);
                progress.inc(1);
                o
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
    let claims = evaluate(&outcomes);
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
    let not_reproduced: Vec<&str> = det
        .iter()
        .filter(|c| c.reproduced == Some(false))
        .map(|c| c.id.as_str())
        .collect();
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
    deterministic_table
        .rows
        .retain(|r| !clock.iter().any(|c| r.label.starts_with(&c.id)));
    let summary = json!({
        "experiment": cfg.name,
        "seed": opts.seed,
        "quick": opts.quick,
        "settings": serde_json::to_value(&cfg).map_err(ExperimentError::io)?,
        "table": deterministic_table,
        "claims": det,
        "reproduced": yes,
        "evaluated": det.iter().filter(|c| c.reproduced.is_some()).count(),
        "not_reproduced": not_reproduced,
        "own_claims": own,
        "notes": notes.iter().filter(|n| !n.ends_with("(wall-clock)")).collect::<Vec<_>>(),
        "timing": {
            "wall_s": wall.elapsed().as_secs_f64(),
            "claims": clock,
            "notes": notes.iter().filter(|n| n.ends_with("(wall-clock)")).collect::<Vec<_>>(),
        },
    });
    Ok(Outcome {
        table,
        summary,
        log_path: None,
    })
}
