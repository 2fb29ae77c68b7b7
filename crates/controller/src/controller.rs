//! The controller: a control law evaluated every tick, a training pipeline feeding its
//! learner, and a multi-rate scheduler that fits learner work into each tick's budget.
//!
//! A tick, in order:
//! 1. the control law (always, first, so the command is never late): PD (2.30),
//!    feedforward (2.37-2.39), computed torque (2.41-2.42) or adaptive computed torque
//!    (3.2), with any [`InverseModel`] as the model;
//! 2. safety: a learned output that is not finite or exceeds `max_model_output` is
//!    replaced by the fallback (the prior model, or feedback alone) and counted; the
//!    command is saturated at `limits` — nothing non-finite is ever emitted;
//! 3. the training sample `([q, qd, qdd_train], u)` goes into a bounded queue if it is
//!    due (every tick's sample, or samples taken at `update_hz`) and lies inside the
//!    schedule's [`Envelope`] (samples outside are counted, not learned);
//! 4. due learner updates and background steps (hyperparameter NCG) run while the
//!    clock says they fit into the tick's budget; work that does not fit is deferred (or
//!    dropped, by policy) and counted: samples learned, deferred and dropped, and
//!    background steps run, deferred and dropped, separately (see [`Counters`]).
//!
//! With [`Schedule::blend`], step 1 blends a learner's output with the prior (the
//! `fallback` model) by the learner's own uncertainty (see [`crate::blend`]); off by
//! default, as in the thesis.
//!
//! Rates follow the thesis: updates at `update_hz` (400 Hz LWPR, 100 Hz or 10 Hz SOGP),
//! background steps at `background_hz` (1 Hz NCG in chapter 6), or as often as the
//! budget allows when a rate is `None`.

use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::adaptive::Adaptive;
use crate::blend::Blend;
use crate::clock::{Clock, Operation};
use crate::envelope::Envelope;
use crate::error::{ControlError, Result, check_input, invalid};
use crate::gains::Gains;
use crate::inverse_model::InverseModel;
use crate::queue::SampleQueue;
use crate::stats::{Counters, Latency, TickReport};

/// The desired motion at this tick.
#[derive(Debug, Clone, Copy)]
pub struct Reference<'a> {
    /// `q_d`.
    pub q: &'a [f64],
    /// `qd_d`.
    pub qd: &'a [f64],
    /// `qdd_d`.
    pub qdd: &'a [f64],
}

/// What the sensors report at this tick.
#[derive(Debug, Clone, Copy)]
pub struct Measured<'a> {
    /// Measured `q`.
    pub q: &'a [f64],
    /// Estimated `qd`.
    pub qd: &'a [f64],
    /// Estimated (filtered) `qdd`.
    pub qdd: &'a [f64],
}

/// Which acceleration a training sample carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TrainingAcceleration {
    /// The filtered measurement (what the arm did with the command).
    #[default]
    Measured,
    /// The desired acceleration (thesis chapter 6: learn `(q, qd, qdd_d) -> v_m`).
    Desired,
}

/// What happens to due work that does not fit the tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OverrunPolicy {
    /// Keep it for a later tick.
    #[default]
    Defer,
    /// Discard the sample (updates) or skip the step (background work).
    Drop,
}

/// Settings of the learning pipeline and scheduler.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Schedule {
    /// Learner update rate, Hz: training samples are taken at this rate (the latest
    /// tick's sample each time one is due) and each is learned, as soon as the budget
    /// allows; `None`: every tick's sample is taken, and learned as the budget allows.
    pub update_hz: Option<f64>,
    /// Background (hyperparameter) step rate, Hz; `None`: as the budget allows.
    pub background_hz: Option<f64>,
    /// Part of the period available for control plus learning (the rest is margin).
    pub budget_fraction: f64,
    /// Capacity of the training-sample queue.
    pub queue_capacity: usize,
    /// What to do with work that does not fit.
    pub policy: OverrunPolicy,
    /// Most updates run in one tick.
    pub max_updates_per_tick: u32,
    /// Which acceleration training samples carry.
    pub acceleration: TrainingAcceleration,
    /// Whether to train at all.
    pub learn: bool,
    /// Bounds a training sample must satisfy to be learned (e.g.
    /// [`Envelope::from_model`]); `None`: every finite sample is learned.
    pub envelope: Option<Envelope>,
    /// Blend the learner's output with the prior (the controller's `fallback` model) by
    /// the learner's uncertainty ([`crate::blend`]); `None` (default): the learner's
    /// output as it is (the thesis). Needs a feedforward or computed-torque law whose
    /// model reports its uncertainty, and a fallback model.
    pub blend: Option<Blend>,
}

impl Default for Schedule {
    fn default() -> Self {
        Self {
            update_hz: None,
            background_hz: None,
            budget_fraction: 0.8,
            queue_capacity: 64,
            policy: OverrunPolicy::Defer,
            max_updates_per_tick: 4,
            acceleration: TrainingAcceleration::Measured,
            learn: true,
            envelope: None,
            blend: None,
        }
    }
}

/// The control law.
pub enum Law {
    /// Independent-joint PD (2.30): `u = K_p e + K_d e'` (torque gains).
    Pd,
    /// Feedforward (2.37-2.39): `u = K_p e + K_d e' + f(q_d, qd_d, qdd_d)` (torque gains).
    Feedforward(Box<dyn InverseModel>),
    /// Computed torque (2.41-2.42): `u = f(q, qd, qdd_d + K_d e' + K_p e)` (acceleration
    /// gains).
    ComputedTorque(Box<dyn InverseModel>),
    /// Adaptive computed torque (3.2) (acceleration gains).
    Adaptive(Box<Adaptive>),
}

impl std::fmt::Debug for Law {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Law::Pd => write!(f, "Pd"),
            Law::Feedforward(m) => write!(f, "Feedforward({})", m.name()),
            Law::ComputedTorque(m) => write!(f, "ComputedTorque({})", m.name()),
            Law::Adaptive(_) => write!(f, "Adaptive"),
        }
    }
}

/// Settings of a [`Controller`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerConfig {
    /// Control period, s.
    pub period_s: f64,
    /// Feedback gains (torque gains for PD/feedforward, acceleration gains for the
    /// computed-torque forms).
    pub gains: Gains,
    /// Torque gains of the feedback-only fallback of a computed-torque law whose model
    /// output is unusable and that has no prior (default: `gains`).
    #[serde(default)]
    pub fallback_gains: Option<Gains>,
    /// Saturation of the command per joint (N m or V).
    pub limits: Vec<f64>,
    /// Largest believable model output per joint (default: 10 x `limits`).
    #[serde(default)]
    pub max_model_output: Option<Vec<f64>>,
    /// Learning and scheduling.
    #[serde(default)]
    pub schedule: Schedule,
}

/// A controller for an `n`-joint arm.
pub struct Controller {
    config: ControllerConfig,
    n: usize,
    law: Law,
    fallback: Option<Box<dyn InverseModel>>,
    clock: Box<dyn Clock>,
    queue: SampleQueue,
    max_out: Vec<f64>,
    fb_gains: Gains,
    x: Vec<f64>,
    f: Vec<f64>,
    /// The learner's uncertainty per joint (blending).
    std: Vec<f64>,
    /// The prior's output (blending).
    fp: Vec<f64>,
    e: Vec<f64>,
    ed: Vec<f64>,
    u: Vec<f64>,
    /// Accumulated sampling rate `update_hz * period` not yet spent on a sample.
    sample_credit: f64,
    background_credit: f64,
    background_pending: bool,
    est_update_ns: u64,
    est_background_ns: u64,
    latency: Latency,
    wall_latency: Latency,
    last_latency_ns: u64,
    counters: Counters,
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Controller")
            .field("law", &self.law)
            .field("counters", &self.counters)
            .finish()
    }
}

impl Controller {
    /// Builds a controller. `fallback` is the prior used when a learned output is
    /// unusable (typically the RBD or gravity model the learner was initialised with).
    pub fn new(
        config: ControllerConfig,
        law: Law,
        fallback: Option<Box<dyn InverseModel>>,
        clock: Box<dyn Clock>,
    ) -> Result<Self> {
        let n = config.limits.len();
        if n == 0 {
            return Err(invalid("limits", "one limit per joint is needed"));
        }
        if !(config.period_s.is_finite() && config.period_s > 0.0) {
            return Err(invalid("period_s", "must be finite and > 0"));
        }
        config.gains.validate(n)?;
        if let Some(g) = &config.fallback_gains {
            g.validate(n)?;
        }
        if let Some(i) = config.limits.iter().position(|l| l.is_nan() || *l <= 0.0) {
            return Err(invalid(format!("limits[{i}]"), "must be > 0"));
        }
        let s = &config.schedule;
        if !(s.budget_fraction > 0.0 && s.budget_fraction <= 1.0) {
            return Err(invalid("schedule.budget_fraction", "must be in (0, 1]"));
        }
        for (name, r) in [
            ("update_hz", s.update_hz),
            ("background_hz", s.background_hz),
        ] {
            if let Some(r) = r
                && !(r.is_finite() && r > 0.0)
            {
                return Err(invalid(
                    format!("schedule.{name}"),
                    "must be finite and > 0",
                ));
            }
        }
        let check_model = |m: &dyn InverseModel, what: &str| -> Result<()> {
            if m.input_dim() != 3 * n || m.output_dim() != n {
                return Err(invalid(
                    what,
                    format!(
                        "`{}` maps {} -> {}, the controller needs {} -> {n}",
                        m.name(),
                        m.input_dim(),
                        m.output_dim(),
                        3 * n
                    ),
                ));
            }
            Ok(())
        };
        match &law {
            Law::Feedforward(m) | Law::ComputedTorque(m) => check_model(m.as_ref(), "law model")?,
            Law::Adaptive(a) => {
                if a.estimate().dof() != n {
                    return Err(invalid(
                        "law",
                        "adaptive model has another number of joints",
                    ));
                }
            }
            Law::Pd => {}
        }
        if let Some(m) = &fallback {
            check_model(m.as_ref(), "fallback")?;
        }
        if let Some(e) = &s.envelope {
            e.validate(n)?;
        }
        if let Some(b) = &s.blend {
            check_blend(b, &law, fallback.is_some(), n)?;
        }
        let max_out = match &config.max_model_output {
            Some(v) if v.len() == n => v.clone(),
            Some(v) => {
                return Err(invalid(
                    "max_model_output",
                    format!("has {} values for {n} joints", v.len()),
                ));
            }
            None => config.limits.iter().map(|l| 10.0 * l).collect(),
        };
        let fb_gains = config
            .fallback_gains
            .clone()
            .unwrap_or_else(|| config.gains.clone());
        let queue = SampleQueue::new(config.schedule.queue_capacity, 3 * n, n);
        let est_update_ns = clock.expected_ns(Operation::Update).unwrap_or(0);
        let est_background_ns = clock.expected_ns(Operation::Background).unwrap_or(0);
        Ok(Self {
            n,
            law,
            fallback,
            clock,
            queue,
            max_out,
            fb_gains,
            x: vec![0.0; 3 * n],
            f: vec![0.0; n],
            std: vec![0.0; n],
            fp: vec![0.0; n],
            e: vec![0.0; n],
            ed: vec![0.0; n],
            u: vec![0.0; n],
            sample_credit: 0.0,
            background_credit: 0.0,
            background_pending: true,
            est_update_ns,
            est_background_ns,
            latency: Latency::default(),
            wall_latency: Latency::default(),
            last_latency_ns: 0,
            counters: Counters::default(),
            config,
        })
    }

    /// The law (e.g. to read an adaptive estimate or a learner's statistics).
    pub fn law(&self) -> &Law {
        &self.law
    }

    /// Mutable access to the law (e.g. to stop training or swap a model's settings).
    pub fn law_mut(&mut self) -> &mut Law {
        &mut self.law
    }

    /// Scheduler and safety counters.
    pub fn counters(&self) -> &Counters {
        &self.counters
    }

    /// Turns training on or off (e.g. "training was stopped and performance evaluated").
    pub fn set_learning(&mut self, learn: bool) {
        self.config.schedule.learn = learn;
    }

    /// Turns the confidence blend ([`Schedule::blend`]) on (`Some`) or off (`None`)
    /// between ticks, e.g. to evaluate one trained learner with and without it. Checked
    /// as [`Controller::new`] checks the configured blend (a learner that reports its
    /// uncertainty, and a fallback model to blend with); on error nothing changes.
    pub fn set_blend(&mut self, blend: Option<Blend>) -> Result<()> {
        if let Some(b) = &blend {
            check_blend(b, &self.law, self.fallback.is_some(), self.n)?;
        }
        self.config.schedule.blend = blend;
        Ok(())
    }

    /// The model output the last tick used, per joint: the feedforward `f(q_d, qd_d,
    /// qdd_d)` of a feedforward law or the torque of a computed-torque law, after any
    /// fallback or blend (what a learner "predicted" for the command); zero for PD and
    /// the adaptive law.
    pub fn prediction(&self) -> &[f64] {
        &self.f
    }

    /// The last tick's latency by the controller's clock, ns.
    pub fn last_latency_ns(&self) -> u64 {
        self.last_latency_ns
    }

    /// Latency statistics by the controller's clock.
    pub fn report(&self) -> TickReport {
        TickReport::new(
            &self.latency,
            &self.counters,
            self.config.period_s,
            self.clock.is_deterministic(),
        )
    }

    /// Latency statistics by the wall clock (always measured).
    pub fn wall_report(&self) -> TickReport {
        TickReport::new(
            &self.wall_latency,
            &self.counters,
            self.config.period_s,
            false,
        )
    }

    /// Gives the clock a chance to move to the start of the next tick (cost-model clocks
    /// are advanced by the caller; see [`crate::clock::CostClock::advance`]).
    pub fn clock_mut(&mut self) -> &mut dyn Clock {
        self.clock.as_mut()
    }

    fn usable(&self, y: &[f64]) -> bool {
        y.iter()
            .zip(&self.max_out)
            .all(|(v, m)| v.is_finite() && v.abs() <= *m)
    }

    /// One control tick: writes the command into `out`. Never allocates.
    pub fn tick(
        &mut self,
        reference: Reference<'_>,
        measured: Measured<'_>,
        out: &mut [f64],
    ) -> Result<()> {
        let n = self.n;
        check_input("reference.q", reference.q, n)?;
        check_input("reference.qd", reference.qd, n)?;
        check_input("reference.qdd", reference.qdd, n)?;
        check_input("measured.q", measured.q, n)?;
        check_input("measured.qd", measured.qd, n)?;
        check_input("measured.qdd", measured.qdd, n)?;
        if out.len() != n {
            return Err(ControlError::BadInput {
                name: "out",
                reason: "wrong length",
            });
        }
        let wall0 = Instant::now();
        let t0 = self.clock.now_ns();
        for i in 0..n {
            self.e[i] = reference.q[i] - measured.q[i];
            self.ed[i] = reference.qd[i] - measured.qd[i];
        }
        self.control(reference, measured)?;
        self.clock.charge(Operation::Control);
        // Saturate; nothing non-finite leaves (control() guarantees finiteness).
        let mut saturated = false;
        for i in 0..n {
            let l = self.config.limits[i];
            let v = self.u[i];
            let c = v.clamp(-l, l);
            saturated |= c != v;
            self.u[i] = c;
            out[i] = c;
        }
        if saturated {
            self.counters.saturated += 1;
        }
        let learner = match &self.law {
            Law::Feedforward(m) | Law::ComputedTorque(m) => m.learns(),
            _ => false,
        };
        if self.config.schedule.learn && learner {
            self.enqueue(measured, reference);
            self.run_updates(t0)?;
        }
        if self.config.schedule.learn && self.has_background() {
            self.run_background(t0)?;
        }
        if let Law::Adaptive(a) = &mut self.law
            && self.config.schedule.learn
        {
            a.adapt(
                self.config.period_s,
                measured.q,
                measured.qd,
                measured.qdd,
                &self.e,
                &self.ed,
            )?;
            self.counters.rejected_estimates = a.rejected();
        }
        let elapsed = self.clock.now_ns().saturating_sub(t0);
        self.latency.record(elapsed);
        self.last_latency_ns = elapsed;
        self.wall_latency.record(wall0.elapsed().as_nanos() as u64);
        if elapsed as f64 > self.config.period_s * 1e9 {
            self.counters.overruns += 1;
        }
        self.counters.ticks += 1;
        Ok(())
    }

    fn has_background(&self) -> bool {
        match &self.law {
            Law::Feedforward(m) | Law::ComputedTorque(m) => m.has_background_work(),
            _ => false,
        }
    }

    /// The control law into `self.u`, with the safety fallback.
    fn control(&mut self, r: Reference<'_>, m: Measured<'_>) -> Result<()> {
        let n = self.n;
        match &mut self.law {
            Law::Pd => {
                let g = &self.config.gains;
                for i in 0..n {
                    self.u[i] = g.kp[i] * self.e[i] + g.kd[i] * self.ed[i]; // (2.30)
                }
                return Ok(());
            }
            Law::Feedforward(model) => {
                self.x[..n].copy_from_slice(r.q);
                self.x[n..2 * n].copy_from_slice(r.qd);
                self.x[2 * n..].copy_from_slice(r.qdd);
                let blend = self.config.schedule.blend.is_some();
                let (ok, have_std) =
                    predict_model(model.as_mut(), &self.x, &mut self.f, &mut self.std, blend);
                if !(ok && self.usable(&self.f)) {
                    self.counters.fallbacks += 1;
                    self.fallback_prediction();
                } else if have_std {
                    self.blend_with_prior();
                }
                let g = &self.config.gains;
                for i in 0..n {
                    // (2.37)-(2.39)
                    self.u[i] = g.kp[i] * self.e[i] + g.kd[i] * self.ed[i] + self.f[i];
                }
            }
            Law::ComputedTorque(model) => {
                let g = &self.config.gains;
                self.x[..n].copy_from_slice(m.q);
                self.x[n..2 * n].copy_from_slice(m.qd);
                for i in 0..n {
                    // (2.42): qdd_r = qdd_d + K_d e' + K_p e
                    self.x[2 * n + i] = r.qdd[i] + g.kd[i] * self.ed[i] + g.kp[i] * self.e[i];
                }
                let blend = self.config.schedule.blend.is_some();
                let (ok, have_std) =
                    predict_model(model.as_mut(), &self.x, &mut self.f, &mut self.std, blend);
                if ok && self.usable(&self.f) {
                    if have_std {
                        self.blend_with_prior();
                    }
                    self.u.copy_from_slice(&self.f); // (2.41)
                } else {
                    self.counters.fallbacks += 1;
                    if self.fallback_prediction() {
                        self.u.copy_from_slice(&self.f);
                    } else {
                        // No prior, or its output is unusable too: feedback alone.
                        self.feedback_only();
                    }
                }
            }
            Law::Adaptive(a) => {
                let g = &self.config.gains;
                for i in 0..n {
                    self.x[i] = r.qdd[i] + g.kd[i] * self.ed[i] + g.kp[i] * self.e[i];
                }
                a.control(m.q, m.qd, &self.x[..n], &mut self.u)?;
            }
        }
        if !self.u.iter().all(|v| v.is_finite()) {
            // Last line of defence: feedback only.
            self.counters.fallbacks += 1;
            self.feedback_only();
        }
        Ok(())
    }

    /// `u = K_p e + K_d e'` with the fallback (torque) gains.
    fn feedback_only(&mut self) {
        let fb = &self.fb_gains;
        for i in 0..self.n {
            self.u[i] = fb.kp[i] * self.e[i] + fb.kd[i] * self.ed[i];
        }
    }

    /// `self.f = w self.f + (1 - w) f_prior(self.x)` per joint, `w` from the learner's
    /// uncertainty in `self.std` ([`crate::blend`]), counted. Leaves `self.f` as it is
    /// when the prior's output is unusable.
    fn blend_with_prior(&mut self) {
        let Some(b) = &self.config.schedule.blend else {
            return;
        };
        let ok = match &mut self.fallback {
            Some(fb) => fb.predict(&self.x, &mut self.fp).is_ok(),
            None => false,
        };
        if !(ok
            && self
                .fp
                .iter()
                .zip(&self.max_out)
                .all(|(v, m)| v.is_finite() && v.abs() <= *m))
        {
            return;
        }
        let mut sum = 0.0;
        let mut low = false;
        for j in 0..self.n {
            let w = b.weight(j, self.std[j]);
            self.f[j] = w * self.f[j] + (1.0 - w) * self.fp[j];
            sum += w;
            low |= w < 0.5;
        }
        self.counters.blended_ticks += 1;
        self.counters.blend_weight_sum += sum / self.n as f64;
        if low {
            self.counters.prior_dominated_ticks += 1;
        }
    }

    /// `self.f` from the fallback model at `self.x`; zero, and `false`, when there is
    /// none or its output is unusable too.
    fn fallback_prediction(&mut self) -> bool {
        let ok = match &mut self.fallback {
            Some(fb) => fb.predict(&self.x, &mut self.f).is_ok(),
            None => false,
        };
        let usable = ok && self.usable(&self.f);
        if !usable {
            self.f.fill(0.0);
        }
        usable
    }

    fn enqueue(&mut self, m: Measured<'_>, r: Reference<'_>) {
        if let Some(hz) = self.config.schedule.update_hz {
            // Sampling at the update rate: a sample is due when a whole one has accrued.
            // (The tolerance keeps rounding from skipping a sample: 10 x 0.1 < 1.)
            self.sample_credit += hz * self.config.period_s;
            if self.sample_credit < 1.0 - 1e-9 {
                return;
            }
            self.sample_credit = (self.sample_credit - 1.0).min(1.0);
        }
        let n = self.n;
        self.x[..n].copy_from_slice(m.q);
        self.x[n..2 * n].copy_from_slice(m.qd);
        let acc = match self.config.schedule.acceleration {
            TrainingAcceleration::Measured => m.qdd,
            TrainingAcceleration::Desired => r.qdd,
        };
        self.x[2 * n..].copy_from_slice(acc);
        if let Some(e) = &self.config.schedule.envelope
            && !e.contains(&self.x, &self.u, &self.config.limits)
        {
            self.counters.outside_envelope += 1;
            return;
        }
        self.counters.samples_enqueued += 1;
        if self.queue.push(&self.x, &self.u) {
            self.counters.samples_dropped += 1;
        }
    }

    fn budget_ns(&self) -> u64 {
        (self.config.schedule.budget_fraction * self.config.period_s * 1e9) as u64
    }

    fn budget_end(&self, t0: u64) -> u64 {
        t0 + self.budget_ns()
    }

    fn run_updates(&mut self, t0: u64) -> Result<()> {
        let s = &self.config.schedule;
        // Every queued sample is due (it was taken at the update rate, if any).
        let mut due = s.max_updates_per_tick;
        let end = self.budget_end(t0);
        while due > 0 && !self.queue.is_empty() {
            let now = self.clock.now_ns();
            if now + self.est_update_ns > end {
                // A due update does not fit: with a rate and the drop policy its sample
                // goes; otherwise it stays queued for a later tick.
                if s.update_hz.is_some() && s.policy == OverrunPolicy::Drop {
                    self.queue.pop();
                    self.counters.samples_dropped += 1;
                } else {
                    self.counters.samples_deferred += 1;
                }
                if !self.clock.is_deterministic() {
                    // The measured estimate also decays while nothing runs: one update
                    // that was slow (the thread preempted) would otherwise keep it above
                    // the budget, and every later update deferred, for ever.
                    self.est_update_ns = self.est_update_ns * 99 / 100;
                }
                break;
            }
            let model = match &mut self.law {
                Law::Feedforward(m) | Law::ComputedTorque(m) => m,
                _ => break,
            };
            if let Some((x, y)) = self.queue.front() {
                match model.update(x, y) {
                    // The learner refused the sample and is unchanged: count it.
                    Err(ControlError::Refused { .. }) => self.counters.refused += 1,
                    other => {
                        other?;
                        self.counters.samples_learned += 1;
                    }
                }
            }
            self.queue.pop();
            self.clock.charge(Operation::Update);
            let cost = self.clock.now_ns().saturating_sub(now);
            self.est_update_ns = if self.clock.is_deterministic() {
                cost
            } else {
                next_estimate(self.est_update_ns, cost, self.budget_ns())
            };
            due -= 1;
        }
        Ok(())
    }

    fn run_background(&mut self, t0: u64) -> Result<()> {
        let s = &self.config.schedule;
        let due = match s.background_hz {
            Some(hz) => {
                self.background_credit =
                    (self.background_credit + hz * self.config.period_s).min(1.0);
                self.background_credit >= 1.0
            }
            None => true,
        };
        if !due {
            return Ok(());
        }
        let now = self.clock.now_ns();
        if now + self.est_background_ns > self.budget_end(t0) {
            if s.policy == OverrunPolicy::Drop {
                self.background_credit = 0.0;
                self.counters.background_dropped += 1;
            } else {
                self.counters.background_deferred += 1;
            }
            if !self.clock.is_deterministic() {
                // As for updates: a slow step must not latch the estimate.
                self.est_background_ns = self.est_background_ns * 99 / 100;
            }
            return Ok(());
        }
        let model = match &mut self.law {
            Law::Feedforward(m) | Law::ComputedTorque(m) => m,
            _ => return Ok(()),
        };
        self.background_pending = model.background_step()?;
        self.clock.charge(Operation::Background);
        let cost = self.clock.now_ns().saturating_sub(now);
        self.est_background_ns = if self.clock.is_deterministic() {
            cost
        } else {
            next_estimate(self.est_background_ns, cost, self.budget_ns())
        };
        self.counters.background_steps += 1;
        if s.background_hz.is_some() {
            self.background_credit -= 1.0;
        }
        Ok(())
    }
}

/// The running estimate of a measured (wall-clock) cost after one more measurement
/// `cost`: the first measurement, at most the budget; then the new cost, but at most
/// twice the estimate (a thread preempted for milliseconds makes one step look slow:
/// it should not stop that work for hundreds of ticks, while a learner that really has
/// become slow is caught within a few doublings) and at least 99 % of it (it decays
/// slowly, and also while work waits: see the callers).
fn next_estimate(est: u64, cost: u64, budget: u64) -> u64 {
    if est == 0 {
        cost.min(budget)
    } else {
        cost.min(est.saturating_mul(2)).max(est * 99 / 100)
    }
}

/// `f = model(x)` and, with `want_std` and a model that reports it, the model's
/// uncertainty into `std`. Returns whether the prediction succeeded and whether `std`
/// was written (a model swapped in through [`Controller::law_mut`] may not report it:
/// then it is predicted without).
/// Checks that `b` can blend the output of `law`: valid for `n` joints, a feedforward or
/// computed-torque law whose model reports its uncertainty, and a fallback (the prior
/// blended with) present.
fn check_blend(b: &Blend, law: &Law, has_fallback: bool, n: usize) -> Result<()> {
    b.validate(n)?;
    match law {
        Law::Feedforward(m) | Law::ComputedTorque(m) if !m.reports_uncertainty() => {
            return Err(invalid(
                "schedule.blend",
                format!(
                    "the law's model `{}` does not report its uncertainty (LWPR, SOGP and SPGP do)",
                    m.name()
                ),
            ));
        }
        Law::Feedforward(_) | Law::ComputedTorque(_) => {}
        _ => {
            return Err(invalid(
                "schedule.blend",
                "needs a feedforward or computed-torque law with a learner",
            ));
        }
    }
    if !has_fallback {
        return Err(invalid(
            "schedule.blend",
            "needs the prior to blend with as the controller's `fallback` model",
        ));
    }
    Ok(())
}

fn predict_model(
    model: &mut dyn InverseModel,
    x: &[f64],
    f: &mut [f64],
    std: &mut [f64],
    want_std: bool,
) -> (bool, bool) {
    if want_std {
        match model.predict_with_uncertainty(x, f, std) {
            Ok(true) => return (true, true),
            Ok(false) => {}
            Err(_) => return (false, false),
        }
    }
    (model.predict(x, f).is_ok(), false)
}
