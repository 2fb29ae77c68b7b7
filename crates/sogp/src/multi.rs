//! The multi-output front end all three learners share: a model with `n_out` outputs is
//! `n_out` single-output GPs ([`OutputGp`]) behind one [`Frontend`] (validation,
//! normalisation, the prior mean). Prediction, the transactional update, the prior,
//! and saving and loading are written once here; what differs per learner (how one
//! output prepares, commits and undoes a sample; what else a model saves; fitting and
//! learning) is the [`OutputGp`] implementation and the model's own `impl` block
//! ([`crate::sogp`], [`crate::spgp`], [`crate::gpr`]).

use std::fmt::Debug;
use std::path::Path;

use nalgebra::DMatrix;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::config::GpConfig;
use crate::error::{GpError, Result, at_most};
use crate::frontend::Frontend;
use crate::init::initial_hyperparameters;
use crate::kernel::Hyperparameters;
use crate::persist;
use crate::pretrain::optimise_initial;
use crate::prior::SharedPrior;
use crate::scratch::Scratch;
use crate::sparse_evidence::SparseObjective;
use crate::stats::OptimiseReport;

/// What a single-output GP provides to [`MultiOutput`]. Everything is in normalised
/// units: inputs `x / norm_in`, targets the residuals `(y_j - m_j(x)) / norm_out_j`.
///
/// (Public only in name: the module is private, so that the trait is sealed.)
pub trait OutputGp: Sized + Clone + Debug + Serialize {
    /// What the model saves besides its outputs, the configuration, the front end and
    /// the outlier count (flattened into the model's JSON object, so that the field
    /// names are those of the model).
    type Shared: Clone + Debug + Serialize + DeserializeOwned;
    /// What an output is read as from JSON before it is checked and built.
    type Saved: DeserializeOwned;

    /// A fresh output `j` of `n_out` with hyperparameters `hp`.
    fn fresh(config: &GpConfig, hp: Hyperparameters, j: usize, n_out: usize) -> Self;
    /// The model-wide state of a fresh model with these outputs.
    fn fresh_shared(config: &GpConfig, outputs: &[Self]) -> Self::Shared;
    /// The memory budget check of a model of this configuration (before allocating).
    fn check_memory(config: &GpConfig, n_in: usize, n_out: usize) -> Result<()>;

    /// Hyperparameters in use.
    fn hyperparameters(&self) -> &Hyperparameters;
    /// Predictive mean at a normalised input.
    fn predict_mean(&self, x: &[f64]) -> f64;
    /// Predictive mean and latent variance at a normalised input.
    fn predict(&self, x: &[f64]) -> (f64, f64);

    /// Refuses a sample before anything else when the outputs can hold no more.
    fn check_room(_outputs: &[Self]) -> Result<()> {
        Ok(())
    }
    /// Whether the outlier gate scores the prepared step ([`OutputGp::gate_moments`]
    /// after [`OutputGp::prepare`]) rather than a prediction before preparing.
    const GATE_AFTER_PREPARE: bool = false;
    /// Predictive mean and latent variance the outlier gate scores the residual with.
    fn gate_moments(&self, x: &[f64]) -> (f64, f64) {
        self.predict(x)
    }
    /// Plans learning residual `r` at `x` and checks it without changing the output's
    /// state (`output` names it in the error).
    fn prepare(&mut self, output: usize, x: &[f64], r: f64) -> Result<()>;
    /// Learns the prepared sample; on error the output is unchanged.
    fn commit(&mut self, output: usize, x: &[f64], r: f64) -> Result<()>;
    /// Undoes the last successful [`OutputGp::commit`] (when a later output fails).
    fn rollback(&mut self);
    /// After every output committed a sample.
    fn committed(_shared: &mut Self::Shared) {}

    /// Counts of the model-wide state to check against [`crate::limits::MAX_COUNT`].
    fn counts(_shared: &Self::Shared) -> Vec<(&'static str, u64)> {
        Vec::new()
    }
    /// Builds the outputs of a saved model, with the checks that must come before
    /// anything is allocated for them.
    fn build(config: &GpConfig, front: &Frontend, saved: Vec<Self::Saved>) -> Result<Vec<Self>>;
    /// The model's own checks of a saved (or to be saved) model, after those of the
    /// configuration, the front end and the counts; `built`: the outputs were just made
    /// by [`OutputGp::build`].
    fn validate(model: &MultiOutput<Self>, built: bool) -> Result<()>;
    /// Rebuilds what is not saved after loading.
    fn restore(_outputs: &mut [Self], _shared: &mut Self::Shared) {}
}

pub(crate) fn is_zero(v: &u64) -> bool {
    *v == 0
}

/// A GP model of a map `R^n_in -> R^n_out`: one single-output GP `G` per output on
/// normalised inputs, each learning its normalised residual from the prior mean.
/// Used as [`crate::Sogp`], [`crate::Spgp`] and [`crate::Gpr`].
#[derive(Debug, Clone, Serialize)]
#[serde(bound(serialize = ""))]
pub struct MultiOutput<G: OutputGp> {
    pub(crate) config: GpConfig,
    pub(crate) front: Frontend,
    pub(crate) outputs: Vec<G>,
    #[serde(flatten)]
    pub(crate) shared: G::Shared,
    /// Samples refused by the outlier gate.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub(crate) outliers: u64,
    #[serde(skip)]
    pub(crate) scratch: Scratch,
}

/// A saved [`MultiOutput`] before its outputs are built.
#[derive(Deserialize)]
#[serde(bound(deserialize = ""))]
struct Saved<G: OutputGp> {
    config: GpConfig,
    front: Frontend,
    outputs: Vec<G::Saved>,
    #[serde(flatten)]
    shared: G::Shared,
    #[serde(default)]
    outliers: u64,
}

impl<G: OutputGp> MultiOutput<G> {
    /// A model with no data for `n_in` inputs and `n_out` outputs. Hyperparameters not
    /// given in `config` start at `l = 1`, `sf^2 = 1`, `sn^2 = 0.1` (normalised units)
    /// until data chooses them (`fit`, or for SOGP with `optimise` the first online
    /// optimisation). SPGP: the first `capacity` distinct samples of `update` become
    /// pseudo-inputs, `fit` chooses them from a batch instead. GPR: holds at most
    /// `capacity` points (1000 by default) before its first `fit`.
    ///
    /// The configuration is validated whole first ([`GpConfig::validate`]), and the
    /// sizes (`n_in`, `n_out`, `capacity`, `window`) against [`crate::limits`],
    /// including the memory budget
    /// [`MAX_MODEL_BYTES`](crate::limits::MAX_MODEL_BYTES) for all buffers, before
    /// anything is allocated.
    pub fn new(config: GpConfig, n_in: usize, n_out: usize) -> Result<Self> {
        let front = Frontend::new(&config, n_in, n_out)?;
        G::check_memory(&config, n_in, n_out)?;
        let hp = initial_hyperparameters(&config, &[], &[], 0, n_in)?;
        let outputs: Vec<G> = (0..n_out)
            .map(|j| G::fresh(&config, hp.clone(), j, n_out))
            .collect();
        Ok(Self {
            shared: G::fresh_shared(&config, &outputs),
            scratch: Scratch::new(n_in + n_out),
            config,
            front,
            outputs,
            outliers: 0,
        })
    }

    /// Attaches (or removes) the prior mean function.
    pub fn set_prior(&mut self, prior: Option<SharedPrior>) {
        self.front.prior = prior;
    }

    /// Builder form of [`MultiOutput::set_prior`].
    pub fn with_prior(mut self, prior: SharedPrior) -> Self {
        self.set_prior(Some(prior));
        self
    }

    /// The configuration.
    pub fn config(&self) -> &GpConfig {
        &self.config
    }

    /// Input dimension.
    pub fn n_in(&self) -> usize {
        self.front.n_in
    }

    /// Output dimension.
    pub fn n_out(&self) -> usize {
        self.front.n_out
    }

    /// The GP of output `j`.
    pub fn output(&self, j: usize) -> &G {
        &self.outputs[j]
    }

    /// Noise variance of output `j` in raw output units.
    pub fn noise_variance(&self, j: usize) -> f64 {
        let s = self.front.norm.norm_out[j];
        s * s * self.outputs[j].hyperparameters().noise_variance()
    }

    /// Learns from one sample with the attached prior (zero without one), per output
    /// `O(M^2 + M D)` (SOGP, SPGP) or `O(N^2)` (GPR), allocation-free (also when it
    /// refuses).
    ///
    /// The update is transactional: the model is unchanged (bit for bit) when it returns
    /// an error, which it does for
    /// - wrong lengths ([`GpError::WrongLength`]) and NaN or infinite values, also in the
    ///   prior's output ([`GpError::NonFinite`]);
    /// - finite values too large to learn safely ([`GpError::TooLarge`]): `|x_d|`,
    ///   `|x_d / norm_in_d|`, `|y_j|` or `|(y_j - m_j(x)) / norm_out_j|` above
    ///   [`MAX_MAGNITUDE`](crate::limits::MAX_MAGNITUDE);
    /// - GPR: an exhausted capacity ([`GpError::CapacityExhausted`]) or a kernel matrix
    ///   that would become singular ([`GpError::NotPositiveDefinite`]);
    /// - a sample that would make the posterior of any output non-finite or larger than
    ///   [`MAX_STATE`](crate::limits::MAX_STATE) ([`GpError::NonFiniteUpdate`]): every
    ///   output's step is planned and checked before any output is changed where
    ///   possible (SOGP: always, in `O(M)`), else the committed outputs are rolled back
    ///   from preallocated copies;
    /// - with [`GpConfig::outlier_gate`], an outlier ([`GpError::Outlier`]; counted in
    ///   the `outliers` of the model's statistics).
    ///
    /// (SOGP: a posterior found broken by round-off at `x`, with a negative predictive
    /// variance, is still rebuilt from the BVs and window first, as before.)
    pub fn update(&mut self, x: &[f64], y: &[f64]) -> Result<()> {
        self.update_inner(x, y, None)
    }

    /// As [`MultiOutput::update`] with the prior mean `m(x)` given by the caller.
    pub fn update_with_prior(&mut self, x: &[f64], y: &[f64], prior: &[f64]) -> Result<()> {
        self.update_inner(x, y, Some(prior))
    }

    fn update_inner(&mut self, x: &[f64], y: &[f64], prior: Option<&[f64]>) -> Result<()> {
        let (n_in, n_out) = (self.front.n_in, self.front.n_out);
        let buf = self.scratch.get_mut(n_in + n_out);
        let (xs, r) = buf.split_at_mut(n_in);
        self.front.residuals(x, y, prior, xs, r)?;
        G::check_room(&self.outputs)?;
        if G::GATE_AFTER_PREPARE {
            prepare_all(&mut self.outputs, xs, r)?;
        }
        if let Some(limit) = self.config.outlier_gate {
            let mut worst: Option<(usize, f64)> = None;
            for (j, (gp, &rj)) in self.outputs.iter().zip(r.iter()).enumerate() {
                let (mu, var) = gp.gate_moments(xs);
                let sn2 = gp.hyperparameters().noise_variance();
                let score = (rj - mu).abs() / (var + sn2).sqrt();
                if !at_most(score, limit) && worst.is_none_or(|(_, w)| score > w) {
                    worst = Some((j, score));
                }
            }
            if let Some((output, score)) = worst {
                self.outliers += 1;
                return Err(GpError::Outlier {
                    output,
                    score,
                    limit,
                });
            }
        }
        if !G::GATE_AFTER_PREPARE {
            prepare_all(&mut self.outputs, xs, r)?;
        }
        for output in 0..n_out {
            if let Err(e) = self.outputs[output].commit(output, xs, r[output]) {
                for gp in &mut self.outputs[..output] {
                    gp.rollback();
                }
                return Err(e);
            }
        }
        G::committed(&mut self.shared);
        Ok(())
    }

    /// Predictive mean `m(x) + k^T alpha` and latent variance (never negative) of every
    /// output, allocation-free: per output `O(M D)` mean and `O(M^2)` variance (SOGP,
    /// SPGP: (3.16)) or `O(N D)` and `O(N^2)` (GPR: (3.13)). Add
    /// [`MultiOutput::noise_variance`] for the variance of a new observation. A result
    /// that would not be finite is an error ([`GpError::NonFiniteResult`]).
    pub fn predict(&self, x: &[f64], mean_out: &mut [f64], var_out: &mut [f64]) -> Result<()> {
        self.predict_inner(x, None, mean_out, Some(var_out))
    }

    /// Predictive mean only, `O(M D)` (or `O(N D)`) per output.
    pub fn predict_mean(&self, x: &[f64], mean_out: &mut [f64]) -> Result<()> {
        self.predict_inner(x, None, mean_out, None)
    }

    /// As [`MultiOutput::predict`] (or [`MultiOutput::predict_mean`], without
    /// `var_out`) with the prior mean `m(x)` given by the caller.
    pub fn predict_with_prior(
        &self,
        x: &[f64],
        prior: &[f64],
        mean_out: &mut [f64],
        var_out: Option<&mut [f64]>,
    ) -> Result<()> {
        self.predict_inner(x, Some(prior), mean_out, var_out)
    }

    fn predict_inner(
        &self,
        x: &[f64],
        prior: Option<&[f64]>,
        mean_out: &mut [f64],
        mut var_out: Option<&mut [f64]>,
    ) -> Result<()> {
        self.front.check_outputs(mean_out, var_out.as_deref())?;
        self.scratch.with(self.front.n_in, |xs| -> Result<()> {
            self.front.input(x, xs)?;
            self.front.prior_mean(x, prior, mean_out)?;
            for (j, gp) in self.outputs.iter().enumerate() {
                let s = self.front.norm.norm_out[j];
                match var_out.as_deref_mut() {
                    Some(v) => {
                        let (mu, var) = gp.predict(xs);
                        mean_out[j] += s * mu;
                        v[j] = s * s * var;
                    }
                    None => mean_out[j] += s * gp.predict_mean(xs),
                }
            }
            Ok(())
        })?;
        self.front.check_results(mean_out, var_out.as_deref())
    }

    /// The model as JSON (everything needed to resume learning, except the prior).
    /// Refuses ([`GpError::InvalidModel`], naming the field) a model that
    /// [`MultiOutput::from_json`] would refuse, e.g. one holding a non-finite number.
    pub fn to_json(&self) -> Result<String> {
        self.validate(false)?;
        persist::to_json(self)
    }

    /// A model from JSON (re-attach the prior with [`MultiOutput::set_prior`]). The
    /// model is validated whole, its sizes against [`crate::limits`] (including the
    /// memory budget) before anything large is allocated for it: every array length
    /// consistent with `n_in`, `n_out`, the capacity and the window or buffer, counts
    /// within them, every number finite and within its bound, hyperparameters
    /// positive, the configuration valid and consistent with the outputs, and the
    /// saved factors what they claim to be (SOGP: `C` and `Q` symmetric and `Q`
    /// positive definite; SPGP: `L` the Cholesky factor of `K_M` of the pseudo-inputs;
    /// GPR: `L` the Cholesky factor of `K + sn^2 I` of the points, to round-off,
    /// `O(N^3)`); the error ([`GpError::InvalidModel`]) names the field.
    pub fn from_json(s: &str) -> Result<Self> {
        let file: Saved<G> = persist::from_json(s)?;
        let outputs = G::build(&file.config, &file.front, file.outputs)?;
        let mut m = Self {
            config: file.config,
            front: file.front,
            outputs,
            shared: file.shared,
            outliers: file.outliers,
            scratch: Scratch::default(),
        };
        m.validate(true)?;
        m.scratch.ensure(m.front.n_in + m.front.n_out);
        G::restore(&mut m.outputs, &mut m.shared);
        Ok(m)
    }

    /// Saves the model as JSON (refusing as [`MultiOutput::to_json`] does).
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        persist::save_text(&self.to_json()?, path.as_ref())
    }

    /// Loads a model saved by [`MultiOutput::save`], validated as by
    /// [`MultiOutput::from_json`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        Self::from_json(&persist::read_text(path.as_ref())?)
    }

    /// The checks of [`MultiOutput::from_json`] (`built`: see [`OutputGp::validate`]).
    fn validate(&self, built: bool) -> Result<()> {
        self.front.validate_with_config(&self.config)?;
        let mut counts = G::counts(&self.shared);
        counts.push(("outliers", self.outliers));
        crate::limits::check_counts("", &counts)?;
        G::validate(self, built)
    }
}

/// Plans the sample in every output ([`OutputGp::prepare`]), changing none.
fn prepare_all<G: OutputGp>(outputs: &mut [G], xs: &[f64], r: &[f64]) -> Result<()> {
    for (output, (gp, &rj)) in outputs.iter_mut().zip(r).enumerate() {
        gp.prepare(output, xs, rj)?;
    }
    Ok(())
}

/// The next output of a round robin over `n` (advancing `next`), `None` if `n == 0`.
pub(crate) fn round_robin(next: &mut usize, n: usize) -> Option<usize> {
    if n == 0 {
        return None;
    }
    let j = *next % n;
    *next = (j + 1) % n;
    Some(j)
}

impl<G: OutputGp> MultiOutput<G> {
    /// Thesis 5.3's initialisation, shared by SOGP and SPGP: optimises each output's
    /// initial hyperparameters by `objective` on a random subset of the batch
    /// and starts output `j` again from them with `restart`. Only
    /// for a model that has learned nothing yet (`fresh`). One report per output.
    pub(crate) fn pretrain(
        &mut self,
        fresh: bool,
        objective: SparseObjective,
        x: &DMatrix<f64>,
        y: &DMatrix<f64>,
        mut restart: impl FnMut(&mut Self, usize, Hyperparameters),
    ) -> Result<Vec<OptimiseReport>> {
        if !fresh {
            return Err(GpError::InvalidData(
                "initial hyperparameters can only be set before the model learns".into(),
            ));
        }
        let (xs, res) = self.front.batch(x, y)?;
        let (n, d) = (x.nrows(), self.front.n_in);
        let mut found = Vec::with_capacity(res.len());
        for r in &res {
            found.push(optimise_initial(&self.config, objective, &xs, r, n, d)?);
        }
        let mut reports = Vec::with_capacity(found.len());
        for (j, (hp, report)) in found.into_iter().enumerate() {
            restart(self, j, hp);
            reports.push(report);
        }
        Ok(reports)
    }
}
