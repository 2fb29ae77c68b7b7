//! The plans of chapter 4's tables (Simulations I-IV, section 4.3) and how their records
//! become the tables: which runs each table makes, in which phases, and which phase of
//! which run fills each cell.

use invdyn_controller::AdaptiveFriction;
use invdyn_sim::trajectory::{Babbling, JointTrajectory};

use super::super::closed_loop::Errors;
use super::super::cycles::CycleTrace;
use super::super::limits::DT;
use super::super::plan::{ControllerSpec, Law, Phase, PlantChange, Prior, Record, RunSpec, TASK};
use super::super::runner::RunRecord;
use super::super::thesis::{self, ThesisTable};
use super::super::{ExperimentError, Row, Table};
use super::{Ch4, cfg_err, evaluated, figure8, pair, pe, settle_and_evaluate};

/// A table, the runs behind it and the traces kept for the signals (by row label).
pub(super) struct Done {
    pub(super) table: Table,
    pub(super) runs: Vec<RunRecord>,
    pub(super) kept: Vec<(String, CycleTrace)>,
}

impl Done {
    /// A table in the layout of the thesis' `thesis` (its caption and columns).
    fn of(
        thesis: &ThesisTable,
        rows: Vec<Row>,
        runs: Vec<RunRecord>,
        kept: Vec<(String, CycleTrace)>,
    ) -> Self {
        Done {
            table: Table {
                caption: thesis.caption().into(),
                columns: thesis.columns().to_vec(),
                rows,
            },
            runs,
            kept,
        }
    }
}

/// The trace of phase `p` of `r`, labelled.
fn kept(r: &RunRecord, p: usize, label: impl Into<String>) -> Option<(String, CycleTrace)> {
    r.phases
        .get(p)
        .and_then(|ph| ph.trace.clone())
        .map(|t| (label.into(), t))
}

/// Our figures of a row: `pair` of every condition.
fn pairs(errors: &[Errors]) -> Vec<Option<f64>> {
    errors.iter().flat_map(pair).collect()
}

pub(super) fn sim1(ch: &mut Ch4, notes: &mut Vec<String>) -> Result<Done, ExperimentError> {
    let k_c = ch.cfg.trajectory.k_c.clone();
    let (slow, k1) = figure8(ch, k_c[0])?;
    let (fast, k2) = figure8(ch, k_c[1])?;
    notes.push(format!(
        "K_c rounded to whole-millisecond periods: {:.6} and {:.6} rad/s ({:.4} and {:.4} Hz)",
        k1,
        k2,
        k1 / std::f64::consts::TAU,
        k2 / std::f64::consts::TAU
    ));
    if !ch.cfg.trajectory.enforce_joint_limits {
        notes.push("the figure-8 from the thesis' start point needs the elbow past its joint limit (q3 < -225 deg); joint limits are not enforced, as in the thesis' MATLAB simulation".into());
    }
    let lwpr = ch.lwpr(&slow)?;
    ch.with(vec![ch.plant_model(0.0, 0.0)?], vec![slow, fast]);
    let d = ch.cfg.durations.clone();
    let label180 = format!("LWPR, 180s (0.3 Hz: +{}s)", d.extra);
    let mut specs = Vec::new();
    for (label, law) in [("PD", Law::Pd), ("CT", Law::ComputedTorque)] {
        for traj in [0, 1] {
            specs.push(RunSpec::new(
                format!("{label} {}", ["slow", "fast"][traj]),
                ControllerSpec::new(law.clone()),
                settle_and_evaluate(traj).to_vec(),
            ));
        }
    }
    // LWPR: evaluated before training, after the milestones, then on the faster
    // trajectory (both start at the start point) before and after more training.
    specs.push(RunSpec::new(
        "LWPR",
        lwpr,
        vec![
            evaluated(0),
            Phase::seconds(0, d.train[0]),
            evaluated(0),
            Phase::seconds(0, d.train[1] - d.train[0]),
            evaluated(0),
            evaluated(1).restart(),
            Phase::seconds(1, d.extra),
            evaluated(1),
        ],
    ));
    let runs = ch.run(&specs)?;
    let thesis = thesis::table("4.1")?;
    let e = |r: usize, p: usize| runs[r].task(p);
    let row = |label: &str, key: &str, ours: Vec<Option<f64>>| -> Result<Row, ExperimentError> {
        Ok(Row {
            label: label.into(),
            ours,
            thesis: thesis.row(key)?,
            sd: Vec::new(),
        })
    };
    let lw = &runs[4];
    let rows = vec![
        row("PD", "PD", pairs(&[e(0, 1)?, e(1, 1)?]))?,
        row("CT", "CT", pairs(&[e(2, 1)?, e(3, 1)?]))?,
        row(
            "LWPR Initial",
            "LWPR Initial",
            pairs(&[lw.task(0)?, lw.task(5)?]),
        )?,
        row(
            "LWPR, 60s",
            "LWPR, 60s",
            [pair(&lw.task(2)?), [None, None]].concat(),
        )?,
        row(&label180, "LWPR, 180s", pairs(&[lw.task(4)?, lw.task(7)?]))?,
    ];
    // Signals: the 0.25 Hz evaluations (Figure 4.1), labelled by their rows.
    let kept = [
        kept(&runs[0], 1, "PD"),
        kept(&runs[2], 1, "CT"),
        kept(lw, 0, "LWPR Initial"),
        kept(lw, 2, "LWPR, 60s"),
        kept(lw, 4, label180.clone()),
    ]
    .into_iter()
    .flatten()
    .collect();
    Ok(Done::of(thesis, rows, runs, kept))
}

pub(super) fn sim23(ch: &mut Ch4, notes: &mut Vec<String>) -> Result<Done, ExperimentError> {
    let is2 = ch.cfg.table == "sim2";
    let p = &ch.cfg.plant;
    let conditions: Vec<(f64, f64)> = if is2 {
        p.payloads_kg.iter().map(|m| (*m, 0.0)).collect()
    } else {
        p.param_errors.iter().map(|e| (0.0, *e)).collect()
    };
    let (traj, _) = figure8(ch, ch.cfg.trajectory.k_c[0])?;
    let lwpr = ch.lwpr(&traj)?;
    let mut plants = vec![ch.plant_model(0.0, 0.0)?];
    for &(payload, error) in &conditions {
        plants.push(ch.plant_model(payload, error)?);
    }
    ch.with(plants, vec![traj]);
    // LWPR is pre-trained on the nominal plant as in Simulation I, then trains under
    // each condition.
    let d = ch.cfg.durations.clone();
    let pretrain = d.train.last().copied().unwrap_or(0.0);
    notes.push(format!(
        "LWPR pre-trained {pretrain} s on the nominal plant, then trained under each condition"
    ));
    let labels = [
        "PD".to_string(),
        "CT".to_string(),
        format!("ACT, {}s", d.act),
        format!("LWPR, +{}s", d.extra),
    ];
    let mut specs = Vec::new();
    for (ci, &(payload, error)) in conditions.iter().enumerate() {
        let c = ci + 1;
        specs.extend(pd_and_ct(&labels, c));
        specs.push(ch.act(format!("{} {c}", labels[2]), c, AdaptiveFriction::None));
        // Back at the start: a payload is attached to the nominal plant; a parameter
        // error is a plant of its own.
        let under = if error != 0.0 {
            Phase::seconds(0, d.extra).plant(PlantChange::Swap(c))
        } else {
            let ph = Phase::seconds(0, d.extra).plant(PlantChange::Reset);
            if payload != 0.0 {
                ph.payload(payload)
            } else {
                ph
            }
        };
        specs.push(RunSpec::new(
            format!("{} {c}", labels[3]),
            lwpr.clone(),
            vec![Phase::seconds(0, pretrain), under.restart(), evaluated(0)],
        ));
    }
    let runs = ch.run(&specs)?;
    // The evaluated phase of each row's run under each condition; the thesis' rows in
    // its order (PD, CT, ACT, LWPR). Signals: the last condition's evaluations (Figures
    // 4.3 and 4.5).
    condition_table(
        thesis::table(if is2 { "4.2" } else { "4.3" })?,
        &labels,
        &[1, 1, 1, 2],
        conditions.len(),
        runs,
    )
}

/// The PD and CT runs of Simulations II-IV on plant condition `c` (rows 0 and 1 of
/// `labels`): one settling and one evaluated cycle each.
fn pd_and_ct(labels: &[String], c: usize) -> [RunSpec; 2] {
    [Law::Pd, Law::ComputedTorque].map(|law| {
        let r = usize::from(law == Law::ComputedTorque);
        RunSpec::new(
            format!("{} {c}", labels[r]),
            ControllerSpec::new(law),
            settle_and_evaluate(0).to_vec(),
        )
        .on_plant(c)
    })
}

/// The table of Simulations II-IV from runs made condition by condition (run
/// `labels.len() * c + r` is row `r` under condition `c`, evaluated in its phase
/// `eval[r]`), with the thesis' rows in its order (rows of ours beyond them have none)
/// and the last condition's evaluations kept for the signals.
fn condition_table(
    thesis: &ThesisTable,
    labels: &[String],
    eval: &[usize],
    conditions: usize,
    runs: Vec<RunRecord>,
) -> Result<Done, ExperimentError> {
    let keys: Vec<&str> = thesis.keys().collect();
    let per = labels.len();
    let mut rows = Vec::new();
    for r in 0..per {
        let errors = (0..conditions)
            .map(|c| runs[per * c + r].task(eval[r]))
            .collect::<Result<Vec<_>, _>>()?;
        rows.push(Row {
            label: labels[r].clone(),
            ours: pairs(&errors),
            thesis: match keys.get(r) {
                Some(k) => thesis.row(k)?,
                None => vec![None; thesis.columns().len()],
            },
            sd: Vec::new(),
        });
    }
    let last = per * (conditions - 1);
    let kept = (0..per)
        .filter_map(|r| kept(&runs[last + r], eval[r], labels[r].clone()))
        .collect();
    Ok(Done::of(thesis, rows, runs, kept))
}

pub(super) fn sim4(ch: &mut Ch4, notes: &mut Vec<String>) -> Result<Done, ExperimentError> {
    let traj = pe(ch)?;
    let errors = ch.cfg.plant.param_errors.clone();
    let d = ch.cfg.durations.clone();
    let train = d.train.first().copied().unwrap_or(240.0);
    let bab = ch
        .cfg
        .babbling
        .clone()
        .ok_or_else(|| ExperimentError::Config("[babbling] is needed".into()))?;
    let labels = [
        "PD".to_string(),
        "CT".to_string(),
        format!("ACT, partial friction, {}s", d.act),
        format!("ACT, full friction, {}s", d.act),
        format!("LWPR, {train}s"),
        format!("LWPR, motor babbling, {}s", d.after_babbling),
        // Ours, beside the thesis' rows: the other half of the friction model.
        format!("ACT, Coulomb friction only (ours), {}s", d.act),
    ];
    // The babbling trajectory (the same for both conditions), tabulated before anything
    // is simulated.
    let n = ch.nominal.dof();
    let b = Babbling {
        lower: bab.lower.clone(),
        upper: bab.upper.clone(),
        start: traj.sample(0).0.to_vec(),
        points: ((bab.points as f64 / ch.scale).ceil() as usize).max(1),
        move_time: bab.move_time,
        dwell_time: bab.dwell_time,
        amplitude: vec![bab.amplitude; n],
        frequency: bab.frequency,
        seed: ch.seed,
    };
    let btraj = b.tabulate(DT).map_err(ExperimentError::sim)?;
    let bticks = btraj.len();
    let lwpr = ch.lwpr(&traj)?;
    let mut plants = vec![ch.plant_model(0.0, 0.0)?];
    for &e in &errors {
        plants.push(ch.plant_model(0.0, e)?);
    }
    ch.with(plants, vec![traj, btraj]);
    let mut specs = Vec::new();
    for ci in 0..errors.len() {
        let c = ci + 1;
        specs.extend(pd_and_ct(&labels, c));
        // Thesis 4.4: "only partial knowledge ... (in this case only viscous friction)".
        specs.push(ch.act(
            format!("{} {c}", labels[2]),
            c,
            AdaptiveFriction::ViscousOnly,
        ));
        specs.push(ch.act(format!("{} {c}", labels[3]), c, AdaptiveFriction::Full));
        // LWPR from scratch on the PE trajectory.
        specs.push(
            RunSpec::new(
                format!("{} {c}", labels[4]),
                lwpr.clone(),
                vec![Phase::seconds(0, train), evaluated(0)],
            )
            .on_plant(c),
        );
        // LWPR trained during PD-tracked motor babbling (it predicts ~0 at first, so
        // the command is the PD's), then on the PE trajectory on a fresh plant.
        specs.push(
            RunSpec::new(
                format!("{} {c}", labels[5]),
                lwpr.clone(),
                vec![
                    Phase::cycles(1, 1),
                    Phase::seconds(0, d.after_babbling).plant(PlantChange::Swap(c)),
                    evaluated(0),
                ],
            )
            .on_plant(c),
        );
        specs.push(ch.act(
            format!("{} {c}", labels[6]),
            c,
            AdaptiveFriction::CoulombOnly,
        ));
    }
    let runs = ch.run(&specs)?;
    notes.push(format!(
        "motor babbling: {bticks} samples at 1 kHz ({} learner updates at {} Hz)",
        (bticks as f64 * ch.lwpr_hz * DT) as usize,
        ch.lwpr_hz
    ));
    notes.push(
        "ACT, partial friction: the adaptive model has viscous friction only, as thesis 4.4 says; on the PUMA 560 with the Robotics Toolbox's friction the Coulomb levels dominate at these speeds, so it tracks far worse than with the full model. The row 'Coulomb friction only (ours)' has the other half of the friction model".into(),
    );
    // The thesis' rows in its order; the last row of ours has none. Signals: the last
    // condition's evaluations (Figure 4.6).
    condition_table(
        thesis::table("4.4")?,
        &labels,
        &[1, 1, 1, 1, 1, 2, 1],
        errors.len(),
        runs,
    )
}

/// Thesis 4.3, as runs: how far LWPR trained on the 0.25 Hz figure-8 generalises in
/// speed, payload and parameter error before it "predicts zero and relies on feedback".
/// For each condition: RMS position error of the LWPR controller and of PD alone (mm),
/// and the share of the needed torque that LWPR's feedforward supplies along the
/// desired path (`100 * |f_LWPR| / |tau_needed|`, RMS over the cycle, %). With a
/// `[blend]` table, rows `<condition>, blended` follow: the same trained LWPR blended
/// with the nominal model by its confidence (its error, PD's, and the share of the
/// needed torque the blended feedforward supplies).
pub(super) fn generalisation(
    ch: &mut Ch4,
    notes: &mut Vec<String>,
) -> Result<Done, ExperimentError> {
    let k_c = ch.cfg.trajectory.k_c.clone();
    let mut conditions: Vec<(String, f64, f64, f64)> = Vec::new();
    for k in &k_c {
        conditions.push((format!("{:.2} Hz", k / std::f64::consts::TAU), *k, 0.0, 0.0));
    }
    for p in &ch.cfg.plant.payloads_kg {
        conditions.push((format!("+{p} kg"), k_c[0], *p, 0.0));
    }
    for e in &ch.cfg.plant.param_errors {
        conditions.push((format!("+{}% parameters", e * 100.0), k_c[0], 0.0, *e));
    }
    // Every speed's trajectory (0: the training one), converted before the first run;
    // every condition's plant (0: the nominal one).
    let mut trajs: Vec<JointTrajectory> = Vec::new();
    let mut speeds: Vec<f64> = Vec::new();
    for k in &k_c {
        if !speeds.contains(k) {
            speeds.push(*k);
            trajs.push(figure8(ch, *k)?.0);
        }
    }
    let traj_of = |k: f64| speeds.iter().position(|s| *s == k).unwrap_or(0);
    let mut lwpr = ch.lwpr(&trajs[0])?;
    let mut plants = vec![ch.plant_model(0.0, 0.0)?];
    for (_, _, payload, error) in &conditions {
        plants.push(ch.plant_model(*payload, *error)?);
    }
    ch.with(plants, trajs);
    let blend = ch.cfg.blend.clone();
    if blend.is_some() {
        // The prior of the blended rows: what CT knows (the nominal model).
        lwpr = lwpr.with_fallback(Some(Prior::Rbd));
    }
    let pretrain = ch.cfg.durations.train.last().copied().unwrap_or(180.0);
    // PD under every condition.
    let mut specs: Vec<RunSpec> = conditions
        .iter()
        .enumerate()
        .map(|(i, (label, k, _, _))| {
            RunSpec::new(
                format!("PD {label}"),
                ControllerSpec::new(Law::Pd),
                settle_and_evaluate(traj_of(*k)).to_vec(),
            )
            .on_plant(i + 1)
        })
        .collect();
    // LWPR trained on the nominal plant, then evaluated (learning off) under every
    // condition on a fresh plant, without and (with `[blend]`) with the blend.
    let measure = Record {
        share: true,
        ..TASK
    };
    let mut phases = vec![Phase::seconds(0, pretrain)];
    for (i, (_, k, _, _)) in conditions.iter().enumerate() {
        let t = traj_of(*k);
        let fresh = Phase::cycles(t, 1)
            .learning(false)
            .restart()
            .plant(PlantChange::Swap(i + 1));
        let eval = evaluated(t).recording(measure);
        phases.push(if blend.is_some() {
            fresh.clone().blend(None)
        } else {
            fresh.clone()
        });
        phases.push(eval.clone());
        if let Some(bl) = &blend {
            phases.push(fresh.blend(Some(bl.clone())));
            phases.push(eval);
        }
    }
    specs.push(RunSpec::new("LWPR", lwpr, phases));
    let runs = ch.run(&specs)?;
    let lw = runs.last().ok_or_else(|| cfg_err("no LWPR run"))?;
    let per = if blend.is_some() { 4 } else { 2 };
    let mut rows = Vec::new();
    let mut blended_rows = Vec::new();
    let mut weights = Vec::new();
    let mut shares = Vec::new();
    let mut kept_traces = Vec::new();
    for (i, (label, k, _, _)) in conditions.into_iter().enumerate() {
        let pd = runs[i].task(1)?;
        let base = 1 + per * i;
        let lwe = lw.task(base + 1)?;
        let share = lw.phases[base + 1].share.unwrap_or(f64::NAN);
        // Signals: the conditions on the training trajectory (the same time axis).
        let on_training = k == k_c[0];
        if on_training {
            kept_traces.extend(self::kept(lw, base + 1, label.clone()));
        }
        if blend.is_some() {
            let lb = lw.task(base + 3)?;
            let bshare = lw.phases[base + 3].share.unwrap_or(f64::NAN);
            if on_training {
                kept_traces.extend(self::kept(lw, base + 3, format!("{label}, blended")));
            }
            // The blend's counters over the blended settling and evaluated cycles.
            let (before, after) = (&lw.phases[base + 1].counters, &lw.phases[base + 3].counters);
            let ticks = after.blended_ticks - before.blended_ticks;
            let mean = (ticks > 0)
                .then(|| (after.blend_weight_sum - before.blend_weight_sum) / ticks as f64);
            weights.push(format!(
                "{label} {:.2} (prior dominant in {:.0} % of ticks)",
                mean.unwrap_or(f64::NAN),
                100.0 * (after.prior_dominated_ticks - before.prior_dominated_ticks) as f64
                    / ticks.max(1) as f64
            ));
            blended_rows.push(Row {
                label: format!("{label}, blended"),
                ours: vec![Some(lb.rms_mm()), Some(pd.rms_mm()), Some(bshare)],
                thesis: vec![None, None, None],
                sd: Vec::new(),
            });
        }
        shares.push((label.clone(), share));
        rows.push(Row {
            label,
            ours: vec![Some(lwe.rms_mm()), Some(pd.rms_mm()), Some(share)],
            thesis: vec![None, None, None],
            sd: Vec::new(),
        });
    }
    if let Some(bl) = &blend {
        notes.push(format!(
            "rows `, blended`: the same trained LWPR with its output blended with the nominal rigid-body model (what CT knows) by its own confidence, w = s^2 / (s^2 + std^2) per joint with s = {:?} N m and std = LWPR's confidence bound / sqrt(max activation) (infinite where no receptive field is active); not in the thesis. Mean LWPR weight over the evaluated cycles: {}",
            bl.scale,
            weights.join(", ")
        ));
        notes.push("the blend weighs by how well LWPR knows the *inputs*: on the training trajectory (the payload and parameter-error conditions) it is confident and keeps its output, so a changed plant under known inputs is not detected; at new speeds the inputs are new and the nominal model takes over".into());
    }
    rows.extend(blended_rows);
    let fallen: Vec<&str> = shares
        .iter()
        .filter(|(_, s)| *s < 50.0)
        .map(|(l, _)| l.as_str())
        .collect();
    notes.push(if fallen.is_empty() {
        "LWPR supplies at least half the needed torque in every condition tried".to_string()
    } else {
        format!(
            "LWPR supplies less than half the needed torque (falls back on feedback) at: {}",
            fallen.join(", ")
        )
    });
    notes.push("the thesis reports this qualitatively (4.3): beyond 0.3 Hz, 1 kg and 10 % error LWPR predicts ~0".into());
    Ok(Done {
        table: Table {
            caption: format!(
                "Section 4.3: generalisation of LWPR trained {pretrain} s on the 0.25 Hz figure-8"
            ),
            columns: vec![
                "LWPR [mm]".into(),
                "PD [mm]".into(),
                "LWPR share of torque [%]".into(),
            ],
            rows,
        },
        runs,
        kept: kept_traces,
    })
}
