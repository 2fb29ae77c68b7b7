//! Nonlinear conjugate gradients (thesis 5.3, Algorithm 5, corrected as in
//! `docs/algorithms.md`, "Nonlinear conjugate gradients") as a resumable state machine.
//!
//! Polak-Ribiere directions (5.5)-(5.6) with restarts (`d = r` when `xi <= 0` or every
//! `n` iterations) and the secant line search (5.8)-(5.10) in Shewchuk's accumulating
//! form (`a <- a zeta / (zeta_prev - zeta)`, starting from `a = -sigma_0`). The thesis'
//! loop conditions are inverted; here the outer loop runs while
//! `||r_i|| > eps_CG ||r_0||` and `i < i_max`, the line search while `j < j_max` and
//! `||a d|| > eps_LS`.
//!
//! Each [`Ncg::step`] performs **at most one** objective/gradient evaluation and returns,
//! so that an optimisation can be spread over many control ticks (thesis 5.3, last
//! paragraph). Where even one evaluation is too long for a tick, the caller drives the
//! optimiser by asking and telling instead: [`Ncg::ask`] gives the point to evaluate,
//! the caller evaluates it in as many pieces as it likes, and [`Ncg::tell`] hands back
//! the value and gradient; `step` is exactly `ask`, evaluate, `tell`. The thesis splits Algorithm 5 into the segments 1:2, 3:5, 6:12 and
//! 13:18; here the phases are: start (line 2), probe (line 5, plus the first secant step,
//! which reuses the gradient already known at `chi`), and evaluate (line 7 of the next
//! secant step, or line 14 at the end of an iteration).
//!
//! Safeguards the thesis leaves out, needed on non-convex likelihoods: a non-descent
//! direction is reset to `r`; where the secant sees non-positive curvature it steps
//! downhill by twice the last step instead; steps can be capped in length
//! ([`NcgOptions::max_step`]); a point where the objective is not finite (a failed
//! Cholesky) is backed off by halving the last step; and the best point evaluated is
//! remembered, so the result is never worse than the start.

use serde::{Deserialize, Serialize};

use crate::error::all_finite;

/// A function to minimise: value and gradient at `x` in one evaluation.
pub trait Objective {
    /// Returns `f(x)` and writes `f'(x)` into `grad`. A non-finite value marks a point
    /// where the function cannot be evaluated (the optimiser backs off).
    fn evaluate(&mut self, x: &[f64], grad: &mut [f64]) -> f64;
}

impl<F: FnMut(&[f64], &mut [f64]) -> f64> Objective for F {
    fn evaluate(&mut self, x: &[f64], grad: &mut [f64]) -> f64 {
        self(x, grad)
    }
}

/// Settings of the optimiser.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NcgOptions {
    /// `i_max`: conjugate-gradient iterations (line searches).
    pub max_iterations: usize,
    /// `eps_CG`: stop when `||r_i|| <= eps_CG ||r_0||`.
    pub tolerance: f64,
    /// `j_max`: secant steps per line search (the thesis uses 25).
    pub line_search_iterations: usize,
    /// `eps_LS`: the line search stops when a step `||a d||` is at most this.
    pub line_search_tolerance: f64,
    /// Length `||sigma_0 d||` of the secant probe step.
    pub sigma0: f64,
    /// Largest length `||a d||` of one secant step (`None`: no cap).
    pub max_step: Option<f64>,
    /// Hard bound on objective evaluations.
    pub max_evaluations: usize,
    /// Inexact line search: a secant step whose point has a lower objective than the
    /// line search's start and a slope `|f'(chi)^T d|` at most this fraction of the
    /// start's (the strong Wolfe curvature condition) ends the line search there
    /// (`0`: off, the line search runs until `eps_LS` or `j_max`; in `0..1`).
    pub curvature: f64,
}

impl Default for NcgOptions {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            tolerance: 1e-6,
            line_search_iterations: 25,
            line_search_tolerance: 1e-6,
            sigma0: 1e-2,
            max_step: None,
            max_evaluations: 100_000,
            curvature: 0.0,
        }
    }
}

/// What an optimisation is doing or why it stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum NcgStatus {
    /// More steps are needed.
    Running,
    /// The gradient fell below `tolerance` times its initial norm.
    Converged,
    /// `max_iterations` or `max_evaluations` was reached.
    IterationLimit,
    /// The objective could not be evaluated at the start, or the back-off failed.
    Failed,
}

/// Where the state machine is.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
enum Phase {
    /// Evaluate at the initial point (Algorithm 5, line 2).
    Start,
    /// Evaluate the secant probe `chi + sigma d` (line 5) and take the first secant step.
    Probe,
    /// Evaluate at the current point: for the next secant step (lines 7-12) if
    /// `line_search`, else to end the iteration (lines 13-17).
    Eval { line_search: bool },
    /// Finished.
    Done(NcgStatus),
}

/// Consecutive back-offs after non-finite evaluations before giving up.
const MAX_BACKOFF: usize = 40;

/// The resumable optimiser: create with [`Ncg::new`], call [`Ncg::step`] until it
/// returns something other than [`NcgStatus::Running`], read [`Ncg::best`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ncg {
    options: NcgOptions,
    phase: Phase,
    /// `chi`, the current point.
    x: Vec<f64>,
    /// Probe point / gradient scratch.
    xp: Vec<f64>,
    g: Vec<f64>,
    /// `r = -f'(chi)` at the end of the last iteration.
    r: Vec<f64>,
    /// Search direction.
    d: Vec<f64>,
    best_x: Vec<f64>,
    best_f: Option<f64>,
    initial_f: Option<f64>,
    delta_new: f64,
    delta0: f64,
    /// `d^T d` of the current line search.
    delta_d: f64,
    /// Last secant step `a` (the previous point is at `chi - a d`).
    step: f64,
    /// `zeta_prev`.
    eta_prev: f64,
    /// Probe scale of the current line search.
    sigma: f64,
    /// Objective at `chi` when last evaluated there, and objective and slope
    /// `f'(chi)^T d` where the current line search started.
    #[serde(default)]
    f_x: f64,
    #[serde(default)]
    ls_f0: f64,
    #[serde(default)]
    ls_slope0: f64,
    /// Distance moved along `d` in the current line search (in units of `d`), and the
    /// distance the last line search moved along its direction (`0` before the first).
    #[serde(default)]
    ls_alpha: f64,
    #[serde(default)]
    last_alpha: f64,
    /// `f'^T d` at the start of the last line search.
    #[serde(default)]
    last_slope0: f64,
    /// Iterations `i`, secant steps `j`, iterations since restart `k`.
    iterations: usize,
    ls_steps: usize,
    since_restart: usize,
    evaluations: usize,
    backoffs: usize,
}

impl Ncg {
    /// A new optimisation from `x0` (no evaluation yet).
    pub fn new(x0: &[f64], options: NcgOptions) -> Self {
        let n = x0.len();
        Self {
            options,
            phase: Phase::Start,
            x: x0.to_vec(),
            xp: vec![0.0; n],
            g: vec![0.0; n],
            r: vec![0.0; n],
            d: vec![0.0; n],
            best_x: x0.to_vec(),
            best_f: None,
            initial_f: None,
            delta_new: 0.0,
            delta0: 0.0,
            delta_d: 0.0,
            step: 0.0,
            eta_prev: 0.0,
            sigma: 0.0,
            f_x: 0.0,
            ls_f0: 0.0,
            ls_slope0: 0.0,
            ls_alpha: 0.0,
            last_alpha: 0.0,
            last_slope0: 0.0,
            iterations: 0,
            ls_steps: 0,
            since_restart: 0,
            evaluations: 0,
            backoffs: 0,
        }
    }

    /// Restarts from `x0` (same dimension) without allocating.
    pub fn reset(&mut self, x0: &[f64]) {
        assert_eq!(x0.len(), self.x.len(), "Ncg::reset with another dimension");
        self.x.copy_from_slice(x0);
        self.best_x.copy_from_slice(x0);
        self.best_f = None;
        self.initial_f = None;
        self.phase = Phase::Start;
        self.iterations = 0;
        self.ls_steps = 0;
        self.since_restart = 0;
        self.evaluations = 0;
        self.backoffs = 0;
    }

    /// Checks a loaded optimiser of dimension `dim`: every vector of that length, every
    /// number finite, the options valid. `path` names it in errors.
    pub(crate) fn validate(&self, path: &str, dim: usize) -> crate::error::Result<()> {
        use crate::error::invalid_model;
        let f = |field: &str| format!("{path}.{field}");
        for (field, v) in [
            ("x", &self.x),
            ("xp", &self.xp),
            ("g", &self.g),
            ("r", &self.r),
            ("d", &self.d),
            ("best_x", &self.best_x),
        ] {
            if v.len() != dim {
                return Err(invalid_model(
                    f(field),
                    format!("has {} values, expected {dim}", v.len()),
                ));
            }
            if let Some(i) = v.iter().position(|a| !a.is_finite()) {
                return Err(invalid_model(
                    format!("{path}.{field}[{i}]"),
                    "is not finite",
                ));
            }
        }
        for (field, v) in [
            ("delta_new", self.delta_new),
            ("delta0", self.delta0),
            ("delta_d", self.delta_d),
            ("step", self.step),
            ("eta_prev", self.eta_prev),
            ("sigma", self.sigma),
            ("f_x", self.f_x),
            ("ls_f0", self.ls_f0),
            ("ls_slope0", self.ls_slope0),
            ("ls_alpha", self.ls_alpha),
            ("last_alpha", self.last_alpha),
            ("last_slope0", self.last_slope0),
            ("best_f", self.best_f.unwrap_or(0.0)),
            ("initial_f", self.initial_f.unwrap_or(0.0)),
        ] {
            if !v.is_finite() {
                return Err(invalid_model(f(field), "is not finite"));
            }
        }
        crate::limits::check_counts(
            path,
            &[
                ("iterations", self.iterations as u64),
                ("ls_steps", self.ls_steps as u64),
                ("since_restart", self.since_restart as u64),
                ("evaluations", self.evaluations as u64),
                ("backoffs", self.backoffs as u64),
            ],
        )?;
        let o = &self.options;
        let ok = o.tolerance.is_finite()
            && o.tolerance >= 0.0
            && o.line_search_tolerance.is_finite()
            && o.line_search_tolerance >= 0.0
            && o.sigma0.is_finite()
            && o.sigma0 > 0.0
            && (0.0..1.0).contains(&o.curvature)
            && o.max_step.is_none_or(|m| m.is_finite() && m > 0.0)
            && o.max_iterations <= crate::limits::MAX_ITERATIONS
            && o.line_search_iterations <= crate::limits::MAX_LINE_SEARCH_ITERATIONS
            && o.max_evaluations <= 100 * crate::limits::MAX_ITERATIONS.max(1);
        if !ok {
            return Err(invalid_model(f("options"), "are out of range"));
        }
        Ok(())
    }

    /// The options in use.
    pub fn options(&self) -> &NcgOptions {
        &self.options
    }

    /// Replaces the options (takes effect at the next step).
    pub fn set_options(&mut self, options: NcgOptions) {
        self.options = options;
    }

    /// Dimension of the problem.
    pub fn dim(&self) -> usize {
        self.x.len()
    }

    /// The current point `chi` (not necessarily evaluated yet).
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// The best point evaluated so far (the start point before any evaluation).
    pub fn best(&self) -> &[f64] {
        &self.best_x
    }

    /// The objective at [`Ncg::best`] (`+inf` before any evaluation).
    pub fn best_value(&self) -> f64 {
        self.best_f.unwrap_or(f64::INFINITY)
    }

    /// The objective at the start point (`+inf` before the first step).
    pub fn initial_value(&self) -> f64 {
        self.initial_f.unwrap_or(f64::INFINITY)
    }

    /// Completed conjugate-gradient iterations.
    pub fn iterations(&self) -> usize {
        self.iterations
    }

    /// Objective evaluations so far.
    pub fn evaluations(&self) -> usize {
        self.evaluations
    }

    /// `Running` until the optimisation has stopped, then why it stopped.
    pub fn status(&self) -> NcgStatus {
        match self.phase {
            Phase::Done(s) => s,
            _ => NcgStatus::Running,
        }
    }

    /// Whether the optimisation has stopped.
    pub fn is_done(&self) -> bool {
        matches!(self.phase, Phase::Done(_))
    }

    /// Runs steps until the optimisation stops; returns the final status.
    pub fn minimise(&mut self, objective: &mut impl Objective) -> NcgStatus {
        loop {
            let s = self.step(objective);
            if s != NcgStatus::Running {
                return s;
            }
        }
    }

    /// Advances the optimisation by at most one objective evaluation.
    pub fn step(&mut self, objective: &mut impl Objective) -> NcgStatus {
        if !self.prepare() {
            return self.status();
        }
        let f = match self.phase {
            Phase::Probe => objective.evaluate(&self.xp, &mut self.g),
            _ => objective.evaluate(&self.x, &mut self.g),
        };
        self.absorb(f)
    }

    /// The point the optimisation needs evaluated next, or `None` once it has stopped.
    /// Asking again before [`Ncg::tell`] gives the same point.
    pub fn ask(&mut self) -> Option<&[f64]> {
        if !self.prepare() {
            return None;
        }
        Some(match self.phase {
            Phase::Probe => &self.xp,
            _ => &self.x,
        })
    }

    /// Hands back the objective `f` and its gradient `grad` at the point of the last
    /// [`Ncg::ask`] (a non-finite `f` marks a point where the objective cannot be
    /// evaluated) and advances the optimisation. A `tell` once the optimisation has
    /// stopped changes nothing.
    pub fn tell(&mut self, f: f64, grad: &[f64]) -> NcgStatus {
        if !self.prepare() {
            return self.status();
        }
        let n = self.g.len();
        self.g.copy_from_slice(&grad[..n]);
        self.absorb(f)
    }

    /// Makes the next evaluation point ready (the probe point of a new line search);
    /// `false` when the optimisation has stopped. Idempotent.
    fn prepare(&mut self) -> bool {
        if self.is_done() {
            return false;
        }
        if self.evaluations >= self.options.max_evaluations {
            self.finish(NcgStatus::IterationLimit);
            return false;
        }
        if self.phase == Phase::Probe {
            if self.sigma == 0.0 {
                // A new line search: make sure d points downhill.
                if dot(&self.r, &self.d) <= 0.0 {
                    self.d.copy_from_slice(&self.r);
                    self.since_restart = 0;
                }
                self.delta_d = dot(&self.d, &self.d);
                let dnorm = self.delta_d.sqrt();
                self.sigma = self.options.sigma0 / dnorm;
                // With the inexact line search, the probe is the step that would give
                // the decrease the last line search predicted, `a_prev zeta0_prev /
                // zeta0` (Rasmussen's `minimize`, at most 10 times the last step and
                // within `max_step`), so that it can be accepted as the step.
                let slope0 = -dot(&self.r, &self.d);
                if self.options.curvature > 0.0 && self.last_alpha > 0.0 && slope0 < 0.0 {
                    let ratio = (self.last_slope0 / slope0).min(10.0);
                    let mut a = self.last_alpha * ratio;
                    if let Some(max_step) = self.options.max_step {
                        a = a.min(max_step / dnorm);
                    }
                    if a.is_finite() && a > self.sigma {
                        self.sigma = a;
                    }
                }
                self.ls_alpha = 0.0;
            }
            for ((p, x), d) in self.xp.iter_mut().zip(&self.x).zip(&self.d) {
                *p = x + self.sigma * d;
            }
        }
        true
    }

    /// Takes the evaluation at the prepared point (value `f`, gradient in `self.g`).
    fn absorb(&mut self, f: f64) -> NcgStatus {
        match self.phase {
            Phase::Start => self.start(f),
            Phase::Probe => self.probe(f),
            Phase::Eval { line_search } => self.evaluate_here(f, line_search),
            Phase::Done(s) => s,
        }
    }

    fn finish(&mut self, status: NcgStatus) -> NcgStatus {
        self.phase = Phase::Done(status);
        status
    }

    fn record(&mut self, f: f64, at_probe: bool) {
        if f < self.best_value() {
            self.best_f = Some(f);
            let src = if at_probe { &self.xp } else { &self.x };
            self.best_x.copy_from_slice(src);
        }
    }

    /// Line 2: `r <- -f'(chi)`, `d <- r`.
    fn start(&mut self, f: f64) -> NcgStatus {
        self.evaluations += 1;
        if !f.is_finite() || self.g.iter().any(|v| !v.is_finite()) {
            // The gradient scratch of a failed evaluation is never read; keep the state
            // finite (and so savable).
            if !all_finite(&self.g) {
                self.g.fill(0.0);
            }
            return self.finish(NcgStatus::Failed);
        }
        self.initial_f = Some(f);
        self.f_x = f;
        self.ls_f0 = f;
        self.last_alpha = 0.0;
        self.record(f, false);
        for ((r, d), g) in self.r.iter_mut().zip(&mut self.d).zip(&self.g) {
            *r = -g;
            *d = -g;
        }
        self.delta_new = dot(&self.r, &self.r);
        self.delta0 = self.delta_new;
        self.iterations = 0;
        self.since_restart = 0;
        self.sigma = 0.0;
        if self.delta0 == 0.0 {
            return self.finish(NcgStatus::Converged);
        }
        if self.options.max_iterations == 0 {
            return self.finish(NcgStatus::IterationLimit);
        }
        self.phase = Phase::Probe;
        NcgStatus::Running
    }

    /// Line 5 (`zeta_prev <- f'(chi + sigma d)^T d`) and the first secant step (lines
    /// 7-12), which uses the gradient `-r` already known at `chi`.
    /// (The probe point `xp` was made ready by `prepare`.)
    fn probe(&mut self, f: f64) -> NcgStatus {
        self.evaluations += 1;
        if !f.is_finite() || self.g.iter().any(|v| !v.is_finite()) {
            // The gradient scratch of a failed evaluation is never read; keep the state
            // finite (and so savable).
            if !all_finite(&self.g) {
                self.g.fill(0.0);
            }
            self.backoffs += 1;
            if self.backoffs > MAX_BACKOFF {
                return self.give_up();
            }
            self.sigma *= 0.5;
            return NcgStatus::Running;
        }
        self.backoffs = 0;
        self.record(f, true);
        self.eta_prev = dot(&self.g, &self.d);
        self.ls_steps = 0;
        let eta = -dot(&self.r, &self.d);
        self.ls_slope0 = eta;
        let c = self.options.curvature;
        if c > 0.0 && f < self.ls_f0 && self.eta_prev.abs() <= c * eta.abs() {
            // The probe satisfies the inexact line search: it is the step.
            self.x.copy_from_slice(&self.xp);
            self.f_x = f;
            self.ls_alpha = self.sigma;
            self.end_iteration();
            return self.status();
        }
        // The previous point is chi + sigma d, i.e. a = -sigma.
        self.step = -self.sigma;
        self.secant_step(eta);
        NcgStatus::Running
    }

    /// One secant step (5.10) from the slope `eta` at `chi`, with the previous slope at
    /// `chi - a d`; then decides whether the line search continues (line 12).
    fn secant_step(&mut self, eta: f64) {
        let p = -self.step; // offset of the previous point along d
        let curvature = (self.eta_prev - eta) / p;
        let dnorm = self.delta_d.sqrt();
        let mut t = if curvature > 0.0 && curvature.is_finite() {
            -eta / curvature // = a zeta / (zeta_prev - zeta)
        } else {
            // Non-positive curvature: the secant points at a maximum. Go downhill.
            -eta.signum() * 2.0 * p.abs()
        };
        if let Some(max_step) = self.options.max_step {
            let cap = max_step / dnorm;
            if t.abs() > cap {
                t = cap * t.signum();
            }
        }
        self.ls_steps += 1;
        let small = t.abs() * dnorm <= self.options.line_search_tolerance;
        if small && self.ls_steps > 1 {
            // The step is below eps_LS: the line search has converged at chi, whose
            // gradient is known; end the iteration without another evaluation.
            self.end_iteration();
            return;
        }
        for (x, d) in self.x.iter_mut().zip(&self.d) {
            *x += t * d;
        }
        self.step = t;
        self.ls_alpha += t;
        self.eta_prev = eta;
        let more = self.ls_steps < self.options.line_search_iterations && !small;
        self.phase = Phase::Eval { line_search: more };
    }

    /// Evaluates at `chi`: either the next secant step or the end of the iteration.
    fn evaluate_here(&mut self, f: f64, line_search: bool) -> NcgStatus {
        self.evaluations += 1;
        if !f.is_finite() || self.g.iter().any(|v| !v.is_finite()) {
            // The gradient scratch of a failed evaluation is never read; keep the state
            // finite (and so savable).
            if !all_finite(&self.g) {
                self.g.fill(0.0);
            }
            self.backoffs += 1;
            if self.backoffs > MAX_BACKOFF {
                return self.give_up();
            }
            // Halve the last step: chi <- chi - (a/2) d.
            let half = 0.5 * self.step;
            for (x, d) in self.x.iter_mut().zip(&self.d) {
                *x -= half * d;
            }
            self.step = half;
            self.ls_alpha -= half;
            return NcgStatus::Running;
        }
        self.backoffs = 0;
        self.f_x = f;
        self.record(f, false);
        if line_search {
            let eta = dot(&self.g, &self.d);
            let c = self.options.curvature;
            if c > 0.0 && f < self.ls_f0 && eta.abs() <= c * self.ls_slope0.abs() {
                // Inexact line search: enough decrease and a flat enough slope.
                self.end_iteration();
            } else {
                self.secant_step(eta);
            }
        } else {
            self.end_iteration();
        }
        self.status()
    }

    /// Lines 13-17 with the gradient at `chi` in `self.g`: Polak-Ribiere (5.5), restart,
    /// new direction (5.6), and the outer loop condition.
    fn end_iteration(&mut self) {
        let delta_old = self.delta_new;
        let mut delta_mid = 0.0;
        let mut delta_new = 0.0;
        for (r, g) in self.r.iter_mut().zip(&self.g) {
            let rn = -g;
            delta_mid += rn * *r;
            delta_new += rn * rn;
            *r = rn;
        }
        self.delta_new = delta_new;
        let xi = (delta_new - delta_mid) / delta_old;
        self.since_restart += 1;
        if self.since_restart >= self.x.len() || xi.is_nan() || xi <= 0.0 {
            self.d.copy_from_slice(&self.r);
            self.since_restart = 0;
        } else {
            for (d, r) in self.d.iter_mut().zip(&self.r) {
                *d = r + xi * *d;
            }
        }
        self.iterations += 1;
        self.sigma = 0.0;
        self.ls_f0 = self.f_x;
        self.last_alpha = self.ls_alpha;
        self.last_slope0 = self.ls_slope0;
        let tol = self.options.tolerance;
        self.phase = if delta_new <= tol * tol * self.delta0 {
            Phase::Done(NcgStatus::Converged)
        } else if self.iterations >= self.options.max_iterations {
            Phase::Done(NcgStatus::IterationLimit)
        } else {
            Phase::Probe
        };
    }

    fn give_up(&mut self) -> NcgStatus {
        self.x.copy_from_slice(&self.best_x);
        self.finish(NcgStatus::Failed)
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
