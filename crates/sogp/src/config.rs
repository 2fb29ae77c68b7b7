//! Configuration of the GP models, readable from TOML or JSON (`invdyn fit --config`).
//!
//! One [`GpConfig`] serves all three models ([`crate::Sogp`], [`crate::Spgp`],
//! [`crate::Gpr`]); keys a model does not use are ignored by it. Every key is optional;
//! unset hyperparameters are chosen from the training data (see the crate documentation).
//!
//! Limits ([`crate::limits`]): `capacity` is `1..=`[`MAX_CAPACITY`], `window`
//! `0..=`[`MAX_WINDOW`], `max_iterations` and `fit_max_iterations`
//! `0..=`[`MAX_ITERATIONS`],
//! `line_search_iterations` `0..=`[`MAX_LINE_SEARCH_ITERATIONS`], and the buffers the
//! model needs for `capacity`, `window`, `n_in` (at most
//! [`MAX_INPUTS`](crate::limits::MAX_INPUTS)) and `n_out` (at most
//! [`MAX_OUTPUTS`](crate::limits::MAX_OUTPUTS)) must fit the memory budget
//! [`MAX_MODEL_BYTES`](crate::limits::MAX_MODEL_BYTES); all checked before anything is
//! allocated. Numbers must be finite: `lengthscales`, `signal_variance` and
//! `noise_variance` in [`MIN_HYPERPARAMETER`]`..=`[`MAX_HYPERPARAMETER`], `noise_floor`
//! in `0..=`[`MAX_HYPERPARAMETER`], `norm_in` and `norm_out` in
//! [`MIN_NORM`]`..=`[`MAX_NORM`], `jitter` in `0..=`[`MAX_JITTER`], `novelty` in
//! `0..=`[`MAX_NOVELTY`], `tolerance` non-negative, `outlier_gate` positive, `hyper_trust` in
//! `0 < r <=`[`MAX_HYPER_TRUST`].
//!
//! ```
//! let cfg = invdyn_sogp::GpConfig::from_toml_str(r#"
//!     capacity = 35
//!     kernel = "se-ard"
//!     noise_floor = 1e-4
//!     window = 100
//!     norm_out = [10.0, 10.0]
//! "#)?;
//! assert_eq!(cfg.capacity, Some(35));
//! # Ok::<(), invdyn_sogp::GpError>(())
//! ```

use serde::{Deserialize, Serialize};

use crate::error::{GpError, Result, fmt_num};
use crate::hyperlearn::LearnObjective;
use crate::kernel::KernelKind;
use crate::limits::{
    MAX_CAPACITY, MAX_HYPERPARAMETER, MAX_ITERATIONS, MAX_JITTER, MAX_LINE_SEARCH_ITERATIONS,
    MAX_NORM, MAX_NOVELTY, MAX_WINDOW, MIN_HYPERPARAMETER, MIN_NORM, check_size,
};
use crate::ncg::NcgOptions;

/// Default [`GpConfig::fit_max_iterations`]. On 21-input arm data with 35 pseudo-inputs
/// (`tests/spgp_gpy_parity.rs`, 800 rows, 7 torques) the mean test nMSE of `Spgp::fit`
/// is 0.0137 after 50 iterations, 0.0087 after 200, 0.0094 after 500 and 0.0098 after
/// 1000 (GPy's FITC: 0.0133 after 1000 L-BFGS-B evaluations). The likelihood still
/// improves from 200 to 500 iterations while the test error is level, and 500 NCG
/// iterations (about 930 evaluations, 2 s per output there) match GPy's evaluation
/// budget.
pub const DEFAULT_FIT_MAX_ITERATIONS: usize = 500;

/// Default [`GpConfig::learn_step_flops`].
pub const DEFAULT_LEARN_STEP_FLOPS: u64 = 100_000;

/// Settings of a GP model. Key names are the config-file keys.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GpConfig {
    /// Basis vectors (SOGP, default 35), pseudo-inputs (SPGP, default 35), or training
    /// points an exact GP can hold (default: 1000, or the size of the `fit` batch).
    /// `1..=`[`MAX_CAPACITY`] and within the memory budget
    /// [`MAX_MODEL_BYTES`](crate::limits::MAX_MODEL_BYTES).
    pub capacity: Option<usize>,
    /// `"se-ard"` (default) or `"se"` (isotropic), (3.11).
    pub kernel: KernelKind,
    /// Initial lengthscales in normalised input units: one value or one per input, each
    /// in [`MIN_HYPERPARAMETER`]`..=`[`MAX_HYPERPARAMETER`]. Default: from the training
    /// data.
    pub lengthscales: Option<Vec<f64>>,
    /// Initial `sf^2` in normalised output units
    /// ([`MIN_HYPERPARAMETER`]`..=`[`MAX_HYPERPARAMETER`]). Default: from the training
    /// data.
    pub signal_variance: Option<f64>,
    /// Initial `sn^2` in normalised output units
    /// ([`MIN_HYPERPARAMETER`]`..=`[`MAX_HYPERPARAMETER`]). Default: from the training
    /// data.
    pub noise_variance: Option<f64>,
    /// Lower bound of the noise variance, normalised units (default `1e-6`;
    /// `0..=`[`MAX_HYPERPARAMETER`]).
    pub noise_floor: f64,
    /// Learn the hyperparameters (default `true`).
    pub optimise: bool,
    /// NCG iterations per optimisation of online learning and of the batch
    /// initialisations that use its options (SOGP's and SPGP's `learn_step` and
    /// `initialise_hyperparameters`, [`crate::Gpr::fit`]'s `D + 2` hyperparameters;
    /// default 50; at most [`MAX_ITERATIONS`]). [`crate::Spgp::fit`] uses
    /// [`GpConfig::fit_max_iterations`].
    pub max_iterations: usize,
    /// NCG iterations of the batch optimisation of [`crate::Spgp::fit`] (default
    /// [`DEFAULT_FIT_MAX_ITERATIONS`]; at most [`MAX_ITERATIONS`]; at most 100 times as
    /// many evaluations). It optimises the `M D` pseudo-input coordinates with the
    /// hyperparameters (`35 x 21 + 23 = 758` parameters for 35 pseudo-inputs on 21
    /// inputs), which 50 iterations leave far from an optimum; the optimisation still
    /// ends earlier when the gradient norm falls below `tolerance` times its initial one.
    pub fit_max_iterations: usize,
    /// NCG stop: gradient norm relative to the initial one (default `1e-4`).
    pub tolerance: f64,
    /// Secant steps per line search, `j_max` (default 10; the thesis uses 25; at most
    /// [`MAX_LINE_SEARCH_ITERATIONS`]).
    pub line_search_iterations: usize,
    /// Recent samples used by online optimisation: SOGP's window (default 100), SPGP's
    /// incremental data buffer (default 2000), the subset an exact GP optimises on
    /// (default 1000). At most [`MAX_WINDOW`] and within the memory budget.
    pub window: Option<usize>,
    /// Inputs are divided by these (one per input, or one for all) before anything else
    /// (default 1; each in [`MIN_NORM`]`..=`[`MAX_NORM`]).
    pub norm_in: Option<Vec<f64>>,
    /// Outputs are divided by these (one per output, or one for all) before anything else
    /// (default 1; each in [`MIN_NORM`]`..=`[`MAX_NORM`]).
    pub norm_out: Option<Vec<f64>>,
    /// SOGP novelty threshold `eps_tol`, relative to `k(x, x)` (default `1e-4`): a point
    /// with `gamma < eps_tol k(x, x)` (and `gamma < sn^2 / 100`) gets the projected
    /// update. Much smaller values let
    /// near-duplicate BVs in and make `K_B` ill-conditioned (round-off in `gamma` then
    /// exceeds the threshold itself). `0..=`[`MAX_NOVELTY`].
    pub novelty: f64,
    /// Scale the projected update by `eta = 1 / (1 + gamma r)` (default `true`; Csato's
    /// toolbox) or use `eta = 1` (the paper and Algorithm 3).
    pub eta_scaling: bool,
    /// Rebuild SOGP's `Q = K_B^{-1}` from the basis vectors every this many updates
    /// (default 500; 0 never). The outputs' rebuilds are spread over the period (output
    /// `j` of `n` first after `(n - j) / n` of it), so that no update rebuilds them all.
    pub rebuild_every: usize,
    /// Jitter `jitter * sf^2` added to the diagonal of kernel matrices that are
    /// factorised (default: `1e-8` for SOGP's rebuilt `K_B`, `1e-6` for SPGP's `K_M`;
    /// `0..=`[`MAX_JITTER`]).
    pub jitter: Option<f64>,
    /// During `fit` of a SOGP, one hyperparameter step every this many samples
    /// (default 10).
    pub learn_every: usize,
    /// What SOGP's online hyperparameter learning minimises on the BVs and window:
    /// `"vfe"` (default), `"fitc"`, `"dtc"` or `"exact"` (see [`LearnObjective`]).
    pub learn_objective: LearnObjective,
    /// SOGP: swap learned hyperparameters in only if they are better than those in use
    /// on the *current* BVs and window (default `true`).
    ///
    /// An online optimisation runs on the data present when it started and is spread
    /// over many steps (one evaluation each, outputs in turn), so it can finish minutes
    /// later, when that data no longer describes what the model sees: in a controller at
    /// 1 Hz with three outputs, 200 evaluations take 10 minutes, and hyperparameters
    /// fitted to a few seconds of a slow trajectory were swapped in while the arm ran a
    /// fast one (noise variance `4e-5` instead of `~0.1`, lengthscales of 25-500, and on
    /// the current data an objective of `1e5`-`1e6` against `~1e2` for the
    /// hyperparameters in use), which destabilised the closed loop. NCG's own test
    /// ("the objective improved") compares against its start point on its own snapshot.
    /// With this check, when NCG stops, the learning objective of the new and of the
    /// current hyperparameters is evaluated on the data the rebuilt posterior will be
    /// computed from (two more learning steps, one evaluation each), and the swap happens
    /// only if the new value is lower; otherwise the next optimisation starts from the
    /// hyperparameters in use on fresh data. `false`: swap whenever NCG improved on its
    /// start point (the behaviour before this option).
    pub validate_swap: bool,
    /// SOGP: restart a running hyperparameter optimisation on the current data when the
    /// BVs plus window hold this many times the points it started on (default `2`;
    /// `0` never; otherwise greater than 1).
    ///
    /// Learning may start as soon as 8 samples exist; an optimisation of the `D + 2`
    /// hyperparameters on so few points overfits them (the noise collapses to the floor)
    /// and, spread over hundreds of steps, occupies the learner long after the data
    /// has grown. Data grow only until the BV set and window are full (`M + W` points),
    /// so this only restarts the first few optimisations (at about 2x, 4x, ... the
    /// starting points), each from the hyperparameters in use (or chosen again from the
    /// larger data set, for the first run) and costs a handful of evaluations.
    pub restart_growth: f64,
    /// Seed for everything random (SPGP's initial pseudo-inputs, subsets).
    pub seed: u64,
    /// Work of one online hyperparameter step (`learn_step`, and a controller's
    /// background step), in approximate floating-point operations (default `100000`,
    /// about 20 us on a 2020s x86-64 core; `0`: no limit, one whole objective and
    /// gradient evaluation per step).
    ///
    /// One evaluation of the learning objective costs `O((M + W) (M^2 + M D))`: for a
    /// 35-BV SOGP with the default window on 18 inputs about 2 million operations, more
    /// than the slack of a 1 kHz control tick. Evaluations are therefore split into work
    /// units (rows, factorisation columns, blocks of points; see
    /// `SparseWorkspace::resume`) and each step runs
    /// units up to this budget: the same split on every machine and in every run, so
    /// that results do not depend on timing. The validation and swap at the end of an
    /// optimisation are steps of their own.
    pub learn_step_flops: u64,
    /// Optional outlier gate (off by default): `update` refuses a sample whose
    /// standardised residual `|y_j - mean_j(x)| / sqrt(var_j(x) + sn_j^2)` (the
    /// prediction before the sample, in any output `j`, latent variance plus noise)
    /// exceeds this many standard deviations, with [`GpError::Outlier`]; the model is
    /// unchanged except that the statistics count the outlier (`outliers` of
    /// [`crate::SogpStats`], [`crate::SpgpStats`], [`crate::GprStats`]). Not applied by
    /// `fit`. Values of 4 to 6 suit noisy data; the gate judges by the hyperparameters
    /// in use, so before they have been learned (or with a noise variance that is much
    /// too small) it refuses more. Positive.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outlier_gate: Option<f64>,
    /// Optional trust region of online hyperparameter learning (SOGP's and SPGP's
    /// `learn_step`; off by default:
    /// unconstrained maximum likelihood, as the thesis): every log-hyperparameter (`log
    /// sf`, each `log l_d`, and the noise's `t_n` of `sn^2 = noise_floor + exp(2 t_n)`)
    /// stays within this distance of the value the model started from. That start is
    /// the batch optimum of `initialise_hyperparameters` (thesis 5.3's motor babbling),
    /// else the configured values, or those chosen from the data of the first
    /// optimisation. NCG runs on the objective at the parameters clamped to the box
    /// (flat outside it).
    ///
    /// Why: online learning optimises on the BVs and a window of recent samples. In a
    /// control loop the window holds a second or less of one smooth trajectory, which
    /// maximum likelihood explains best with no noise at all; the noise then falls to
    /// its floor, the SOGP interpolates, its posterior becomes ill-conditioned, and the
    /// feedforward it gives can destabilise the loop (see `docs/algorithms.md`, "Trust
    /// region"). `2` lets each lengthscale and `sf` move by a factor of `e^2 ~ 7.4` and
    /// the noise variance by `e^4 ~ 55` in either direction. Positive and at most
    /// [`MAX_HYPER_TRUST`]. Batch fits (`fit`, `initialise_hyperparameters`) and exact
    /// GPR ignore it; SPGP's pseudo-inputs are not confined.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hyper_trust: Option<f64>,
}

/// Largest [`GpConfig::hyper_trust`]: the width of the whole box `|theta| <= 15` that
/// online learning explores anyway.
pub const MAX_HYPER_TRUST: f64 = 30.0;

impl Default for GpConfig {
    fn default() -> Self {
        Self {
            capacity: None,
            kernel: KernelKind::SeArd,
            lengthscales: None,
            signal_variance: None,
            noise_variance: None,
            noise_floor: 1e-6,
            optimise: true,
            max_iterations: 50,
            fit_max_iterations: DEFAULT_FIT_MAX_ITERATIONS,
            tolerance: 1e-4,
            line_search_iterations: 10,
            window: None,
            norm_in: None,
            norm_out: None,
            novelty: 1e-4,
            eta_scaling: true,
            rebuild_every: 500,
            jitter: None,
            learn_every: 10,
            learn_objective: LearnObjective::Vfe,
            validate_swap: true,
            restart_growth: 2.0,
            seed: 0,
            learn_step_flops: DEFAULT_LEARN_STEP_FLOPS,
            outlier_gate: None,
            hyper_trust: None,
        }
    }
}

impl GpConfig {
    /// Parses a TOML document.
    pub fn from_toml_str(s: &str) -> Result<Self> {
        toml::from_str(s).map_err(|e| GpError::Serde(e.to_string()))
    }

    /// Parses a JSON document.
    pub fn from_json_str(s: &str) -> Result<Self> {
        serde_json::from_str(s).map_err(|e| GpError::Serde(e.to_string()))
    }

    /// The work budget of one learning step ([`GpConfig::learn_step_flops`], `0` as
    /// unlimited).
    pub fn step_budget(&self) -> u64 {
        match self.learn_step_flops {
            0 => u64::MAX,
            b => b,
        }
    }

    /// The optimiser settings this configuration asks for (log-hyperparameter space:
    /// probe `0.01`, steps capped at 2 log units).
    pub fn ncg_options(&self) -> NcgOptions {
        NcgOptions {
            max_iterations: self.max_iterations,
            tolerance: self.tolerance,
            line_search_iterations: self.line_search_iterations.max(1),
            line_search_tolerance: 1e-4,
            sigma0: 1e-2,
            max_step: Some(2.0),
            max_evaluations: 100 * self.max_iterations.max(1),
            curvature: 0.0,
        }
    }

    /// The options of [`crate::Spgp::fit`]'s batch optimisation: [`GpConfig::ncg_options`]
    /// with [`GpConfig::fit_max_iterations`] iterations (and at most 100 times as many
    /// evaluations).
    pub fn fit_ncg_options(&self) -> NcgOptions {
        NcgOptions {
            max_iterations: self.fit_max_iterations,
            max_evaluations: 100 * self.fit_max_iterations.max(1),
            ..self.ncg_options()
        }
    }

    /// Checks the values that do not depend on the data dimensions: sizes against
    /// [`MAX_CAPACITY`], [`MAX_WINDOW`], [`MAX_ITERATIONS`] and
    /// [`MAX_LINE_SEARCH_ITERATIONS`] (the memory budget [`MAX_MODEL_BYTES`] needs the
    /// dimensions and is checked by the models' constructors), and every number finite
    /// and in its documented range. The error names the key, the value and the limit.
    ///
    /// [`MAX_MODEL_BYTES`]: crate::limits::MAX_MODEL_BYTES
    pub fn validate(&self) -> Result<()> {
        let range = |field: &'static str, v: f64, lo: f64, hi: f64, what: &str| -> Result<()> {
            if v.is_finite() && v >= lo && v <= hi {
                Ok(())
            } else {
                Err(GpError::InvalidConfig {
                    field,
                    reason: format!(
                        "{field} = {} must be finite and in {}..={} ({what})",
                        fmt_num(v),
                        fmt_num(lo),
                        fmt_num(hi)
                    ),
                })
            }
        };
        let hyper = "MIN_HYPERPARAMETER..=MAX_HYPERPARAMETER";
        if let Some(c) = self.capacity {
            if c == 0 {
                return Err(GpError::InvalidConfig {
                    field: "capacity",
                    reason: "capacity = 0 must be at least 1".into(),
                });
            }
            check_size("capacity", c, MAX_CAPACITY, "MAX_CAPACITY")?;
        }
        if let Some(w) = self.window {
            check_size("window", w, MAX_WINDOW, "MAX_WINDOW")?;
        }
        check_size(
            "max_iterations",
            self.max_iterations,
            MAX_ITERATIONS,
            "MAX_ITERATIONS",
        )?;
        check_size(
            "fit_max_iterations",
            self.fit_max_iterations,
            MAX_ITERATIONS,
            "MAX_ITERATIONS",
        )?;
        check_size(
            "line_search_iterations",
            self.line_search_iterations,
            MAX_LINE_SEARCH_ITERATIONS,
            "MAX_LINE_SEARCH_ITERATIONS",
        )?;
        if let Some(ls) = &self.lengthscales {
            if ls.is_empty() {
                return Err(GpError::InvalidConfig {
                    field: "lengthscales",
                    reason: "needs at least one value".into(),
                });
            }
            for &l in ls {
                range(
                    "lengthscales",
                    l,
                    MIN_HYPERPARAMETER,
                    MAX_HYPERPARAMETER,
                    hyper,
                )?;
            }
        }
        if let Some(v) = self.signal_variance {
            range(
                "signal_variance",
                v,
                MIN_HYPERPARAMETER,
                MAX_HYPERPARAMETER,
                hyper,
            )?;
        }
        if let Some(v) = self.noise_variance {
            range(
                "noise_variance",
                v,
                MIN_HYPERPARAMETER,
                MAX_HYPERPARAMETER,
                hyper,
            )?;
        }
        range(
            "noise_floor",
            self.noise_floor,
            0.0,
            MAX_HYPERPARAMETER,
            "0..=MAX_HYPERPARAMETER",
        )?;
        range("tolerance", self.tolerance, 0.0, f64::MAX, "non-negative")?;
        range("novelty", self.novelty, 0.0, MAX_NOVELTY, "0..=MAX_NOVELTY")?;
        if !(self.restart_growth == 0.0
            || self.restart_growth > 1.0 && self.restart_growth.is_finite())
        {
            return Err(GpError::InvalidConfig {
                field: "restart_growth",
                reason: format!(
                    "must be 0 or a finite value above 1, got {}",
                    self.restart_growth
                ),
            });
        }
        if let Some(j) = self.jitter {
            range("jitter", j, 0.0, MAX_JITTER, "0..=MAX_JITTER")?;
        }
        for (field, norm) in [("norm_in", &self.norm_in), ("norm_out", &self.norm_out)] {
            if let Some(v) = norm {
                if v.is_empty() {
                    return Err(GpError::InvalidConfig {
                        field,
                        reason: "needs at least one value".into(),
                    });
                }
                for &a in v {
                    range(field, a, MIN_NORM, MAX_NORM, "MIN_NORM..=MAX_NORM")?;
                }
            }
        }
        if let Some(k) = self.outlier_gate {
            range("outlier_gate", k, f64::MIN_POSITIVE, f64::MAX, "positive")?;
        }
        if let Some(r) = self.hyper_trust {
            range(
                "hyper_trust",
                r,
                f64::MIN_POSITIVE,
                MAX_HYPER_TRUST,
                "positive, at most MAX_HYPER_TRUST",
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn issue_keys_parse_from_toml() {
        let cfg = GpConfig::from_toml_str(
            r#"
            capacity = 35
            kernel = "se"
            lengthscales = [0.5]
            signal_variance = 2.0
            noise_variance = 0.01
            noise_floor = 1e-5
            optimise = false
            max_iterations = 20
            fit_max_iterations = 300
            tolerance = 1e-3
            window = 50
            norm_in = [1.0, 2.0]
            norm_out = [3.0]
            "#,
        )
        .unwrap();
        assert_eq!(cfg.kernel, KernelKind::Se);
        assert_eq!(cfg.window, Some(50));
        assert_eq!((cfg.max_iterations, cfg.fit_max_iterations), (20, 300));
        assert_eq!(cfg.fit_ncg_options().max_iterations, 300);
        assert_eq!(cfg.ncg_options().max_iterations, 20);
        assert!(!cfg.optimise);
        assert!(cfg.validate().is_ok());
        assert!(GpConfig::from_toml_str("kernel = \"rbf\"").is_err());
        assert!(GpConfig::from_toml_str("capacty = 3").is_err());
        let back: GpConfig =
            GpConfig::from_json_str(&serde_json::to_string(&cfg).unwrap()).unwrap();
        assert_eq!(back, cfg);
    }

    #[test]
    fn invalid_values_are_named() {
        let cfg = GpConfig {
            noise_variance: Some(-1.0),
            ..GpConfig::default()
        };
        match cfg.validate() {
            Err(GpError::InvalidConfig { field, .. }) => assert_eq!(field, "noise_variance"),
            other => panic!("{other:?}"),
        }
        // A growth factor of 1 would restart the optimisation at every step.
        for bad in [1.0, 0.5, -2.0, f64::INFINITY] {
            let cfg = GpConfig {
                restart_growth: bad,
                ..GpConfig::default()
            };
            match cfg.validate() {
                Err(GpError::InvalidConfig { field, .. }) => assert_eq!(field, "restart_growth"),
                other => panic!("{bad}: {other:?}"),
            }
        }
        let cfg = GpConfig {
            fit_max_iterations: crate::limits::MAX_ITERATIONS + 1,
            ..GpConfig::default()
        };
        match cfg.validate() {
            Err(GpError::InvalidConfig { field, .. }) => assert_eq!(field, "fit_max_iterations"),
            other => panic!("{other:?}"),
        }
        let cfg = GpConfig::from_toml_str("validate_swap = false\nrestart_growth = 0.0").unwrap();
        assert!(!cfg.validate_swap && cfg.restart_growth == 0.0 && cfg.validate().is_ok());
    }
}
