//! One sample of a sweep: its edits of the base, its bench, the runs of every
//! controller compared, and the rows they give.
//!
//! A row is one (sample, controller): the sampled values, the run's seed, its `status`
//! (`ok`, or what failed, e.g. an unreachable figure-8 or a plant that diverged) and the
//! metrics of [`METRICS`]. A failed run has no metric values (nulls, never NaN); the
//! sweep goes on.

use invdyn_dynamics::LinkErrors;
use nalgebra::Vector3;
use toml::Value;

use super::super::ExperimentError;
use super::super::runner::{self, RunRecord};
use super::base::{Base, SweepBench, set_key};
use super::definition::{Sweep, SweepFile, Target};
use super::sampler::Sample;

/// The metrics of every row: name and meaning.
pub const METRICS: [(&str, &str); 11] = [
    (
        "task_mm",
        "RMS tool (chapter 6: wrist-centre) position error over the measured cycle, mm",
    ),
    (
        "task_deg",
        "RMS tool orientation error over the measured cycle, deg",
    ),
    (
        "joint_deg",
        "mean over joints of the RMS joint error over the last cycle, deg",
    ),
    (
        "joint_max_deg",
        "largest per-joint RMS joint error over the last cycle, deg",
    ),
    (
        "initial_joint_deg",
        "mean over joints of the RMS joint error over the first cycle, deg",
    ),
    (
        "tick_mean_us",
        "mean controller tick on the deterministic cost clock, us",
    ),
    (
        "tick_p99_us",
        "99th percentile of the tick on the cost clock, us",
    ),
    ("tick_max_us", "longest tick on the cost clock, us"),
    ("overruns", "ticks over the control period"),
    (
        "fallbacks",
        "ticks whose model output was replaced by the fallback",
    ),
    ("updates", "training samples the learner processed"),
];

/// One (sample, controller).
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    /// The sample's index.
    pub sample: usize,
    /// The controller's name.
    pub controller: String,
    /// The run's seed.
    pub seed: u64,
    /// `ok`, or what failed.
    pub status: String,
    /// The sampled values, one per value column ([`applied_values`]).
    pub values: Vec<f64>,
    /// One value per entry of [`METRICS`] (`None`: the run failed or does not have it).
    pub metrics: Vec<Option<f64>>,
}

/// One cycle of one run (the `curves` output).
#[derive(Debug, Clone, PartialEq)]
pub struct CurvePoint {
    /// The sample's index.
    pub sample: usize,
    /// The controller's name.
    pub controller: String,
    /// The cycle, from 0.
    pub cycle: usize,
    /// Simulated time at its end, s.
    pub end_s: Option<f64>,
    /// Mean over joints of its RMS joint error, deg.
    pub joint_deg: f64,
}

/// The values a row records for a sample: as drawn, but `plant.<group>` columns times
/// the error scale (the relative error the plant was given).
pub fn applied_values(sweep: &Sweep, values: &[f64]) -> Vec<f64> {
    let mut col = 0;
    let mut scale = 1.0;
    for a in &sweep.axes {
        if a.target == Target::ErrorScale {
            scale = values[col];
        }
        col += a.width;
    }
    let mut out = values.to_vec();
    let mut col = 0;
    for a in &sweep.axes {
        if matches!(a.target, Target::PlantGroup(_)) {
            for v in &mut out[col..col + a.width] {
                *v *= scale;
            }
        }
        col += a.width;
    }
    out
}

/// What a sample's edits are, decoded from its values.
struct Edits {
    keys: Vec<(String, f64)>,
    speed: f64,
    amplitude: f64,
    errors: LinkErrors,
    any_error: bool,
    payload: Option<f64>,
    offset: Vector3<f64>,
}

fn decode(sweep: &Sweep, dof: usize, values: &[f64]) -> Edits {
    let mut e = Edits {
        keys: Vec::new(),
        speed: 1.0,
        amplitude: 1.0,
        errors: LinkErrors::default(),
        any_error: false,
        payload: None,
        offset: Vector3::zeros(),
    };
    let mut scale = 1.0;
    let mut col = 0;
    for a in &sweep.axes {
        let v = &values[col..col + a.width];
        col += a.width;
        match &a.target {
            Target::ErrorScale => scale = v[0],
            Target::PlantGroup(g) => {
                let per: Vec<f64> = if a.width == 1 {
                    vec![v[0]; dof]
                } else {
                    v.to_vec()
                };
                e.any_error = true;
                let slot = match *g {
                    "masses" => &mut e.errors.masses,
                    "centres_of_mass" => &mut e.errors.centres_of_mass,
                    "inertias" => &mut e.errors.inertias,
                    "friction" => &mut e.errors.friction,
                    _ => &mut e.errors.rotor_inertia,
                };
                *slot = per;
            }
            Target::PayloadMass => e.payload = Some(v[0]),
            Target::PayloadOffset(i) => e.offset[*i] = v[0],
            Target::Speed => e.speed = v[0],
            Target::Amplitude => e.amplitude = v[0],
            Target::Seed => {}
            Target::Key(k) => e.keys.push((k.clone(), v[0])),
        }
    }
    for g in [
        &mut e.errors.masses,
        &mut e.errors.centres_of_mass,
        &mut e.errors.inertias,
        &mut e.errors.friction,
        &mut e.errors.rotor_inertia,
    ] {
        for x in g.iter_mut() {
            *x *= scale;
        }
    }
    e
}

/// The base definition with the sweep's `[set]` keys and a sample's key, speed and
/// amplitude edits, as TOML text.
pub fn edited_text(
    file: &SweepFile,
    base: &Base,
    keys: &[(String, f64)],
    speed: f64,
    amplitude: f64,
) -> Result<String, ExperimentError> {
    let mut v = base.value()?;
    for (k, x) in &file.set {
        set_key(&mut v, k, x.clone()).map_err(|e| ExperimentError::Config(format!("[set] {e}")))?;
    }
    for (k, x) in keys {
        set_key(&mut v, k, Value::Float(*x))?;
    }
    base.scale_trajectory(&mut v, speed, amplitude)?;
    toml::to_string(&v).map_err(|e| ExperimentError::Config(format!("base: {e}")))
}

/// The bench of a sample: the edited base, its plant perturbed, the payload site moved.
/// Also returns the payload mass to attach, if the sweep has a payload axis.
pub fn sample_bench(
    sweep: &Sweep,
    base: &Base,
    dof: usize,
    values: &[f64],
    quick: bool,
    seed: u64,
) -> Result<(SweepBench, Option<f64>), ExperimentError> {
    let e = decode(sweep, dof, values);
    let text = edited_text(&sweep.file, base, &e.keys, e.speed, e.amplitude)?;
    let mut bench = base.bench(&text, quick, seed)?;
    if e.any_error {
        let p = &mut bench.rig.plants[bench.sampled_plant];
        *p = p
            .with_link_errors(&e.errors)
            .map_err(ExperimentError::dynamics)?;
    }
    bench.rig.payload_site += e.offset;
    if let Some(m) = e.payload
        && m > 0.0
    {
        // The payload must be physical on the plant it goes on.
        bench.rig.plants[bench.sampled_plant]
            .with_point_payload(m, bench.rig.payload_site)
            .map_err(ExperimentError::dynamics)?;
    }
    Ok((bench, e.payload))
}

/// Runs every controller of the sweep on sample `s`: its rows (in the sweep's
/// controller order) and, if asked, its per-cycle curves.
pub fn run_sample(
    sweep: &Sweep,
    base: &Base,
    dof: usize,
    s: &Sample,
    quick: bool,
) -> (Vec<Row>, Vec<CurvePoint>) {
    let applied = applied_values(sweep, &s.values);
    let row = |controller: &str, status: String, metrics: Vec<Option<f64>>| Row {
        sample: s.index,
        controller: controller.to_string(),
        seed: s.seed,
        status,
        values: applied.clone(),
        metrics,
    };
    let none = || vec![None; METRICS.len()];
    let (bench, payload) = match sample_bench(sweep, base, dof, &s.values, quick, s.seed) {
        Ok(b) => b,
        Err(e) => {
            let rows = sweep
                .file
                .controllers
                .iter()
                .map(|c| row(c, format!("failed: {e}"), none()))
                .collect();
            return (rows, Vec::new());
        }
    };
    let mut rows = Vec::new();
    let mut curves = Vec::new();
    for name in &sweep.file.controllers {
        let Some(run) = bench.controllers.iter().find(|r| &r.name == name) else {
            // `prepare` checks the names against the base.
            rows.push(row(name, "failed: not offered by the base".into(), none()));
            continue;
        };
        let mut spec = run.spec.clone();
        if let Some(m) = payload
            && let Some(ph) = spec.phases.get_mut(run.sampled_phase)
        {
            ph.payload = Some(m);
        }
        match runner::run(&bench.rig, &spec, s.seed).and_then(|r| metrics(&r).map(|m| (r, m))) {
            Ok((r, m)) => {
                if sweep.file.metrics.curves {
                    for (k, c) in r.cycles.cycles.iter().enumerate() {
                        curves.push(CurvePoint {
                            sample: s.index,
                            controller: name.clone(),
                            cycle: k,
                            end_s: r.cycle_end_s.get(k).copied(),
                            joint_deg: c.iter().sum::<f64>() / c.len().max(1) as f64,
                        });
                    }
                }
                rows.push(row(name, "ok".into(), m));
            }
            Err(e) => rows.push(row(name, format!("failed: {e}"), none())),
        }
    }
    (rows, curves)
}

/// The metrics of a run (in [`METRICS`]' order); a non-finite one fails the run.
fn metrics(r: &RunRecord) -> Result<Vec<Option<f64>>, ExperimentError> {
    let last = r.phases.last().and_then(|p| p.task);
    let cycles = &r.cycles.cycles;
    let mean = |c: &Vec<f64>| c.iter().sum::<f64>() / c.len().max(1) as f64;
    let max = |c: &Vec<f64>| c.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let t = &r.ticks.0;
    let m = vec![
        last.map(|e| e.rms_mm()),
        last.map(|e| e.rms_deg()),
        cycles.last().map(mean),
        cycles.last().map(max),
        cycles.first().map(mean),
        Some(t.mean_us),
        Some(t.p99_us),
        Some(t.max_us),
        Some(r.counters.overruns as f64),
        Some(r.counters.fallbacks as f64),
        Some(r.updates() as f64),
    ];
    if let Some((i, v)) = m
        .iter()
        .enumerate()
        .find_map(|(i, v)| v.filter(|x| !x.is_finite()).map(|x| (i, x)))
    {
        return Err(ExperimentError::Failed {
            part: "result",
            message: format!("`{}` is {v}, not a finite number", METRICS[i].0),
        });
    }
    Ok(m)
}
