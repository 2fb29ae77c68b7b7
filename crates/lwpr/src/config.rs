//! The user-facing configuration of an LWPR model.
//!
//! Field names are those of the reference library (LWPR 1.2.x by Klanke, Vijayakumar and
//! Schaal): `init_D`, `init_alpha`, `w_gen`, `w_prune`, `penalty`, `diag_only`, `meta`,
//! `meta_rate`, `update_D`, `init_lambda`, `final_lambda`, `tau_lambda`, `init_S2`,
//! `add_threshold`, `kernel`, `norm_in`, `norm_out`; defaults are the reference's. The
//! capacity keys (`max_rfs`, `max_projections`, `pool_full`) and the prior keys
//! (`prior_weight`, `prior_tol`) are this crate's own. So a TOML file such as
//!
//! ```toml
//! init_D = 50          # a number (times I), a list (the diagonal) or a matrix
//! init_alpha = 250
//! w_gen = 0.2
//! norm_in = "std"      # resolved from data with LwprConfig::resolve_std
//! max_rfs = 300
//! ```
//!
//! deserialises directly into [`LwprConfig`]; every key is optional and unknown keys are
//! an error (to catch typos).
//!
//! [`Lwpr::new`](crate::Lwpr::new) validates the whole configuration before it allocates
//! anything. Sizes are bounded by documented limits ([`crate::limits`]): `n_in <=`
//! [`MAX_INPUTS`](crate::limits::MAX_INPUTS), `n_out <=`
//! [`MAX_OUTPUTS`](crate::limits::MAX_OUTPUTS), `1 <= max_rfs <=`
//! [`MAX_RFS`](crate::limits::MAX_RFS), and the memory the model needs (`max_rfs` slots
//! of every per-RF array for every output, and a rollback arena of about the same size) must
//! not exceed [`MAX_MODEL_BYTES`](crate::limits::MAX_MODEL_BYTES). Every number must be
//! finite and in its range (given with each field below); `norm_in` / `norm_out`
//! factors must lie in [`MIN_NORM`]`..=`
//! [`MAX_NORM`]. An error names the key, the value and the
//! limit.

use serde::{Deserialize, Serialize};

use crate::error::{LwprError, Result, fmt_num};
use crate::limits::{MAX_NORM, MIN_NORM};

/// A matrix-valued parameter (`init_D`, `init_alpha`): a number `a` (meaning `a` in every
/// relevant entry: `a I` for `init_D`, all entries for `init_alpha`), a list (the
/// diagonal) or a full matrix (a list of rows).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum MatrixSpec {
    /// One number for every entry (`init_D`: the diagonal of a multiple of the identity).
    Scalar(f64),
    /// The diagonal, one value per input.
    Diagonal(Vec<f64>),
    /// A full `n_in x n_in` matrix as a list of rows.
    Full(Vec<Vec<f64>>),
}

/// The keyword `"std"` of [`NormSpec`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum NormKeyword {
    /// Normalise each column by its standard deviation in the training data.
    #[serde(rename = "std")]
    Std,
}

/// An input or output normalisation (`norm_in`, `norm_out`): the model divides each input
/// (output) by its factor before anything else.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum NormSpec {
    /// The same factor for every dimension.
    Value(f64),
    /// One factor per dimension.
    List(Vec<f64>),
    /// `"std"`: the standard deviation of each training column; it must be resolved with
    /// [`LwprConfig::resolve_std`] before the model is built.
    Keyword(NormKeyword),
}

/// The receptive-field kernel, a function of `q = (x-c)^T D (x-c)` (3.6).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Kernel {
    /// `w = exp(-q/2)` (3.6), the reference default.
    #[default]
    #[serde(alias = "Gaussian")]
    Gaussian,
    /// `w = (1 - q/4)^2` for `q < 4`, else 0 (compact support).
    #[serde(alias = "BiSquare", alias = "Bisquare")]
    Bisquare,
}

/// What happens when a new receptive field is due but the pool of one output is full.
///
/// The reference library grows without bound; invdyn preallocates a fixed capacity
/// (`max_rfs`), so reaching it is a defined event, counted in
/// [`OutputStats::refused`](crate::OutputStats::refused) or
/// [`OutputStats::replaced`](crate::OutputStats::replaced).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PoolFullPolicy {
    /// No new receptive field: the sample has already been absorbed by every existing RF
    /// that it activates above 0.001 (the nearest ones), and learning goes on there.
    #[default]
    Skip,
    /// The receptive field with the least data support (smallest forgetting-weighted
    /// sum of activations, `sum_w[0]`) is overwritten by the new one.
    ReplaceWeakest,
}

/// All parameters of an LWPR model; see the module documentation for the file format.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LwprConfig {
    /// Initial distance metric `D` of new receptive fields (3.6), in normalised input
    /// units. Default `25 I`.
    #[serde(rename = "init_D")]
    pub init_d: MatrixSpec,
    /// Initial learning rates of the elements of `M` (`D = M^T M`, 3.8). Default 50.
    ///
    /// As in the reference, nothing but the data opposes the widening of an RF (the
    /// penalty of (3.9) only opposes narrowing): on trajectory data, which excite few
    /// directions, wide initial RFs with a large rate can see entries of `D` decay to 0
    /// and become global. Narrower `init_D` or a smaller rate avoid it.
    pub init_alpha: MatrixSpec,
    /// A receptive field is created when no RF is activated above this; in `(0, 1)`,
    /// default 0.1.
    pub w_gen: f64,
    /// When two RFs are both activated above this, the narrower one (larger trace of `D`)
    /// is pruned; `> 0`. Default 1.0, which disables pruning as in the reference.
    pub w_prune: f64,
    /// Penalty `gamma` of the cost (3.9), `>= 0`; used as `gamma / n_in`. Default 1e-6.
    pub penalty: f64,
    /// Learn only the diagonal of `D` (O(d) activation and update). Default true.
    pub diag_only: bool,
    /// Meta-learn the learning rates by incremental delta-bar-delta. Default false.
    pub meta: bool,
    /// Meta learning rate, `> 0`. Default 250.
    pub meta_rate: f64,
    /// Learn the distance metric at all (3.8). Default true.
    #[serde(rename = "update_D")]
    pub update_d: bool,
    /// Initial forgetting factor of new RFs and projections, in `(0, 1]`. Default 0.999.
    pub init_lambda: f64,
    /// Final forgetting factor, in `(0, 1]`. Default 0.99999.
    pub final_lambda: f64,
    /// Annealing rate of the forgetting factor: `lambda <- tau lambda + final (1 - tau)`.
    /// In `[0, 1]`, default 0.9999.
    pub tau_lambda: f64,
    /// Initial value of the projection variances `SSs2`, at least `f64::MIN_POSITIVE`
    /// (a normal number, so that its reciprocal is finite). Default 1e-10.
    #[serde(rename = "init_S2")]
    pub init_s2: f64,
    /// A PLS projection is added when the last one reduced the CV error to below this
    /// fraction of the previous one's; `> 0`. Default 0.5.
    pub add_threshold: f64,
    /// Receptive-field kernel. Default Gaussian.
    pub kernel: Kernel,
    /// Input normalisation (a number, a list, or `"std"`), factors in
    /// `MIN_NORM..=MAX_NORM` (1e-100..=1e100). Default 1.
    pub norm_in: NormSpec,
    /// Output normalisation (a number, a list, or `"std"`), factors in
    /// `MIN_NORM..=MAX_NORM` (1e-100..=1e100). Default 1.
    pub norm_out: NormSpec,
    /// Prediction cutoff: RFs activated at or below it are ignored. Default 0.001 (the
    /// value the reference examples pass to `lwpr_predict`); in `[0, 1]`.
    pub cutoff: f64,
    /// Capacity: receptive fields per output, preallocated; `1..=MAX_RFS` (100000) and
    /// within the memory budget `MAX_MODEL_BYTES` (2 GiB) for the whole model. Default
    /// 2000, enough for a 7-DOF arm's inverse dynamics (21 inputs), which needs about
    /// 900 RFs per output after one pass over a real data set and about 1,200 after
    /// five. Reaching it is reported, never silent:
    /// [`OutputStats::capacity_reached`](crate::OutputStats::capacity_reached), the
    /// counts `refused` / `replaced`, and a warning of `invdyn fit`.
    ///
    /// Memory: every slot is allocated at construction, `n_out x max_rfs` slots of
    /// ```text
    /// bytes per RF = 56 n + 80 m + 72 p n + 144 p + 225
    /// ```
    /// with `n = n_in`, `p` = projections per RF (`max_projections`) and `m = n` for a
    /// diagonal metric (`diag_only`, the default) or `m = n^2` for a full one; this
    /// counts the pool and the rollback copy that makes updates transactional
    /// ([`LwprConfig::model_bytes`] gives the whole model). Diagonal examples: 18
    /// inputs, 10 projections: 17,073 B (16.7 KiB); 21 inputs, 10 projections: 19,641 B
    /// (19.2 KiB), so the default 2000 RFs x 7 outputs reserve 262 MiB; 21 inputs, 21
    /// projections: 37,857 B. The memory is reserved zero-filled and the operating
    /// system commits the pages as receptive fields are created, so an unused capacity
    /// costs address space rather than resident memory (a clone of the model copies
    /// it all).
    pub max_rfs: usize,
    /// Capacity: PLS projections per RF (at most `n_in`). Default `min(n_in, 10)`; the
    /// reference allows `n_in`. At least 1; larger values than `n_in` mean `n_in`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_projections: Option<usize>,
    /// What to do when the RF pool of an output is full. Default `skip`.
    pub pool_full: PoolFullPolicy,
    /// Pseudo-count of a receptive field initialised from a prior (thesis 5.2): how many
    /// samples' worth of weight its linear model carries. Default `2 n_in + 1`, the least
    /// that makes it trustworthy at once; `> 0`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub prior_weight: Option<f64>,
    /// Perturbation step for the prior's slope when it has no analytic one (5.2), in
    /// input units; `> 0`. Default 1e-5.
    pub prior_tol: f64,
    /// Optional outlier gate (off by default): a training sample is refused when, for
    /// some output, the sample lies inside the model's coverage (some receptive field is
    /// activated above `w_gen`, so no new RF would be created), and the residual
    /// `|y - y_hat|` exceeds `outlier_gate x conf`, where `y_hat` and `conf` are the
    /// prediction and the confidence bound of
    /// [`Lwpr::predict_with_confidence`](crate::Lwpr::predict_with_confidence) taken
    /// over the trusted RFs whose error statistics are established (`n_data (1 -
    /// lambda) > 0.2`: about 200 updates of the RF with the default forgetting; before
    /// that an RF's bound holds little or no error estimate). Where no such RF is active
    /// nothing is gated, so the gate protects a model that has learned, not the first
    /// samples of a region. A refused sample is not an
    /// error: [`Lwpr::update`](crate::Lwpr::update) returns the prediction, the learned
    /// state is unchanged and [`LwprStats::outliers`](crate::LwprStats::outliers) counts
    /// it. Values around 3 to 5 suit noisy data; with noise-free targets `conf` is small
    /// and the gate refuses more. `> 0`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub outlier_gate: Option<f64>,
}

impl Default for LwprConfig {
    fn default() -> Self {
        LwprConfig {
            init_d: MatrixSpec::Scalar(25.0),
            init_alpha: MatrixSpec::Scalar(50.0),
            w_gen: 0.1,
            w_prune: 1.0,
            penalty: 1e-6,
            diag_only: true,
            meta: false,
            meta_rate: 250.0,
            update_d: true,
            init_lambda: 0.999,
            final_lambda: 0.99999,
            tau_lambda: 0.9999,
            init_s2: 1e-10,
            add_threshold: 0.5,
            kernel: Kernel::Gaussian,
            norm_in: NormSpec::Value(1.0),
            norm_out: NormSpec::Value(1.0),
            cutoff: 0.001,
            max_rfs: 2000,
            max_projections: None,
            pool_full: PoolFullPolicy::Skip,
            prior_weight: None,
            prior_tol: 1e-5,
            outlier_gate: None,
        }
    }
}

impl LwprConfig {
    /// Parses a TOML document (see the module documentation).
    pub fn from_toml_str(text: &str) -> Result<Self> {
        Ok(toml::from_str(text)?)
    }

    /// Reads and parses a TOML file.
    pub fn from_toml_file(path: impl AsRef<std::path::Path>) -> Result<Self> {
        Self::from_toml_str(&std::fs::read_to_string(path)?)
    }

    /// Replaces a `"std"` in `norm_in` / `norm_out` by the given per-column standard
    /// deviations of the training data. A deviation that is not a valid factor (zero,
    /// as for a constant column, below `MIN_NORM`, above `MAX_NORM`, or non-finite)
    /// becomes 1. Numbers and lists are left alone.
    pub fn resolve_std(&mut self, input_std: &[f64], output_std: &[f64]) {
        let fix = |s: &[f64]| -> Vec<f64> {
            s.iter()
                .map(|&v| {
                    if (MIN_NORM..=MAX_NORM).contains(&v) {
                        v
                    } else {
                        1.0
                    }
                })
                .collect()
        };
        if matches!(self.norm_in, NormSpec::Keyword(NormKeyword::Std)) {
            self.norm_in = NormSpec::List(fix(input_std));
        }
        if matches!(self.norm_out, NormSpec::Keyword(NormKeyword::Std)) {
            self.norm_out = NormSpec::List(fix(output_std));
        }
    }

    /// Bytes a model of this configuration with `n_in` inputs and `n_out` outputs
    /// reserves at construction (all `max_rfs` slots of every output, their rollback
    /// copies and the scratch buffers), as [`Lwpr::new`](crate::Lwpr::new) checks it
    /// against [`MAX_MODEL_BYTES`](crate::limits::MAX_MODEL_BYTES); see
    /// [`max_rfs`](Self::max_rfs) for the bytes per receptive field. `None` on
    /// arithmetic overflow.
    pub fn model_bytes(&self, n_in: usize, n_out: usize) -> Option<u64> {
        let p = match self.max_projections {
            Some(p) => p.clamp(1, n_in.max(1)),
            None => n_in.min(10),
        };
        let m = if self.diag_only {
            n_in
        } else {
            n_in.checked_mul(n_in)?
        };
        crate::limits::model_bytes(n_in, n_out, m, p, self.max_rfs)
    }

    /// True when `norm_in` or `norm_out` still is the keyword `"std"`.
    pub fn needs_std(&self) -> bool {
        matches!(self.norm_in, NormSpec::Keyword(_))
            || matches!(self.norm_out, NormSpec::Keyword(_))
    }
}

/// Expands a normalisation spec to `n` positive factors.
pub(crate) fn expand_norm(name: &str, spec: &NormSpec, n: usize) -> Result<Vec<f64>> {
    let v = match spec {
        NormSpec::Value(a) => vec![*a; n],
        NormSpec::List(v) => {
            if v.len() != n {
                return Err(LwprError::InvalidConfig(format!(
                    "`{name}` has {} entries, expected {n}",
                    v.len()
                )));
            }
            v.clone()
        }
        NormSpec::Keyword(_) => {
            return Err(LwprError::InvalidConfig(format!(
                "`{name}` = \"std\" must be resolved from data first (LwprConfig::resolve_std)"
            )));
        }
    };
    if let Some((i, bad)) = v
        .iter()
        .enumerate()
        .find(|(_, a)| !(MIN_NORM..=MAX_NORM).contains(*a))
    {
        let which = match spec {
            NormSpec::List(_) => format!("`{name}[{i}]`"),
            _ => format!("`{name}`"),
        };
        return Err(LwprError::InvalidConfig(format!(
            "{which} = {} must lie in {}..={} (MIN_NORM..=MAX_NORM)",
            fmt_num(*bad),
            fmt_num(MIN_NORM),
            fmt_num(MAX_NORM)
        )));
    }
    Ok(v)
}
