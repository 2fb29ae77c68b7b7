//! The LWPR model: construction, training, prediction and queries with a prior.

use std::sync::Arc;

use crate::config::{LwprConfig, PoolFullPolicy};
use crate::error::{LwprError, Result, check_len, check_result, check_vector};
use crate::journal::Journal;
use crate::limits::MAX_MAGNITUDE;
use crate::params::Params;
use crate::pool::Pool;
use crate::predict;
use crate::prior::{self, Prior};
use crate::stats::{LwprStats, OutputStats};
use crate::structure::{PriorInit, create_rf, prune};
use crate::train::{TopTwo, distance, train_output};
use crate::view::ReceptiveField;
use crate::workspace::Workspace;

/// A Locally Weighted Projection Regression model of a map `R^n_in -> R^n_out`: one
/// independent set of receptive fields per output, as in the reference library.
///
/// Capacity is fixed at construction (`max_rfs` RFs per output, `max_projections` PLS
/// projections per RF, checked against [`crate::limits`]) and all storage is allocated
/// then, including the rollback arena that makes [`update`](Self::update) and
/// [`query`](Self::query) transactional: they and every `predict*` method allocate
/// nothing, also when they refuse a sample. Predictions take `&self`, so one model can
/// serve several threads.
#[derive(Clone)]
pub struct Lwpr {
    pub(crate) config: LwprConfig,
    pub(crate) params: Params,
    pub(crate) pools: Vec<Pool>,
    pub(crate) stats: Vec<OutputStats>,
    pub(crate) n_data: u64,
    pub(crate) mean_x: Vec<f64>,
    pub(crate) var_x: Vec<f64>,
    pub(crate) ws: Workspace,
    pub(crate) prior: Option<Arc<dyn Prior>>,
    /// Rollback storage, one per output (scratch: not part of the model's state).
    pub(crate) journals: Vec<Journal>,
    /// Samples refused by the outlier gate.
    pub(crate) n_outliers: u64,
}

impl std::fmt::Debug for Lwpr {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Lwpr")
            .field("n_in", &self.params.n_in)
            .field("n_out", &self.params.n_out)
            .field("n_data", &self.n_data)
            .field("rfs", &self.rfs_per_output())
            .field("prior", &self.prior.is_some())
            .field("config", &self.config)
            .finish()
    }
}

impl Lwpr {
    /// A model with no receptive fields for `n_in` inputs and `n_out` outputs. Fails if
    /// the configuration is invalid (the message names the parameter, its value and what
    /// is allowed), including a `norm_in` / `norm_out` of `"std"` not yet resolved, and
    /// if the sizes exceed the limits of [`crate::limits`] (`n_in`, `n_out`, `max_rfs`
    /// and the memory budget); sizes are checked before anything is allocated.
    pub fn new(config: LwprConfig, n_in: usize, n_out: usize) -> Result<Lwpr> {
        let params = Params::new(&config, n_in, n_out)?;
        Ok(Self::from_parts(config, params))
    }

    pub(crate) fn from_parts(config: LwprConfig, params: Params) -> Lwpr {
        let (n, ml, rc) = (params.n_in, params.m_len, params.max_proj);
        let pools = (0..params.n_out)
            .map(|_| Pool::new(n, ml, rc, params.max_rfs))
            .collect();
        let journals = (0..params.n_out)
            .map(|_| Journal::new(n, ml, rc, params.max_rfs))
            .collect();
        Lwpr {
            journals,
            n_outliers: 0,
            ws: Workspace::new(n, params.n_out, ml, rc),
            stats: vec![OutputStats::default(); params.n_out],
            pools,
            n_data: 0,
            mean_x: vec![0.0; n],
            var_x: vec![0.0; n],
            config,
            params,
            prior: None,
        }
    }

    /// Attaches a prior (builder form of [`set_prior`](Self::set_prior)).
    pub fn with_prior(mut self, prior: impl Prior + 'static) -> Self {
        self.set_prior(prior);
        self
    }

    /// Attaches a prior: from now on every RF created (by a training point, or by
    /// [`query`](Self::query)) starts from the prior's first-order expansion, and
    /// outputs that no trusted RF covers predict the prior's value. A prior is not
    /// saved with the model; attach it again after loading.
    pub fn set_prior(&mut self, prior: impl Prior + 'static) {
        self.prior = Some(Arc::new(prior));
    }

    /// Attaches a prior that is shared with other models.
    pub fn set_shared_prior(&mut self, prior: Arc<dyn Prior>) {
        self.prior = Some(prior);
    }

    /// Removes the prior.
    pub fn clear_prior(&mut self) {
        self.prior = None;
    }

    /// Whether a prior is attached.
    pub fn has_prior(&self) -> bool {
        self.prior.is_some()
    }

    /// Number of inputs.
    pub fn n_in(&self) -> usize {
        self.params.n_in
    }

    /// Number of outputs.
    pub fn n_out(&self) -> usize {
        self.params.n_out
    }

    /// The configuration the model was built with.
    pub fn config(&self) -> &LwprConfig {
        &self.config
    }

    /// Training samples seen.
    pub fn n_data(&self) -> u64 {
        self.n_data
    }

    /// Running mean of the training inputs (original units).
    pub fn input_mean(&self) -> &[f64] {
        &self.mean_x
    }

    /// Running (population) variance of the training inputs (original units).
    pub fn input_var(&self) -> &[f64] {
        &self.var_x
    }

    /// Receptive fields of output `dim`.
    pub fn num_rfs(&self, dim: usize) -> Result<usize> {
        self.pool(dim).map(|p| p.len)
    }

    /// Receptive fields of all outputs, summed.
    pub fn total_rfs(&self) -> usize {
        self.pools.iter().map(|p| p.len).sum()
    }

    /// Receptive fields per output.
    pub fn rfs_per_output(&self) -> Vec<usize> {
        self.pools.iter().map(|p| p.len).collect()
    }

    /// Training samples refused by the outlier gate (`outlier_gate`; 0 when it is off).
    pub fn n_outliers(&self) -> u64 {
        self.n_outliers
    }

    /// Statistics: RF counts, creations, prunings, pool-full events and whether the
    /// capacity `max_rfs` was reached, projections, samples refused by the outlier gate.
    pub fn stats(&self) -> LwprStats {
        LwprStats {
            n_data: self.n_data,
            outliers: self.n_outliers,
            max_rfs: self.params.max_rfs,
            capacity_reached: self.stats.iter().any(|s| s.capacity_reached),
            capacity_misses: self.stats.iter().map(|s| s.refused + s.replaced).sum(),
            max_projections: self.params.max_proj,
            outputs: self.stats.clone(),
            mean_projections: self
                .pools
                .iter()
                .map(|p| {
                    if p.len == 0 {
                        0.0
                    } else {
                        p.n_reg[..p.len].iter().sum::<usize>() as f64 / p.len as f64
                    }
                })
                .collect(),
        }
    }

    /// Read-only view of receptive field `k` of output `dim`.
    pub fn receptive_field(&self, dim: usize, k: usize) -> Result<ReceptiveField<'_>> {
        let pool = self.pool(dim)?;
        if k >= pool.len {
            return Err(LwprError::NoSuchReceptiveField {
                dim,
                index: k,
                len: pool.len,
            });
        }
        Ok(ReceptiveField::new(self, dim, k))
    }

    fn pool(&self, dim: usize) -> Result<&Pool> {
        self.pools.get(dim).ok_or(LwprError::NoSuchOutput {
            dim,
            n_out: self.params.n_out,
        })
    }

    /// Trains on one sample `(x, y)` and returns the model's prediction at `x` made
    /// during the update (the weighted mean of the updated, trusted RFs; 0 where there
    /// are none), in original units.
    ///
    /// For each output: every RF activated above 0.001 updates its means, PLS
    /// regression, distance metric and forgetting factors; then a new RF is created at
    /// `x` if no RF was activated above `w_gen` (from the prior if one is attached), or
    /// else the narrower of the two most active RFs is pruned if both exceed `w_prune`.
    ///
    /// The update is transactional: it either happens completely or not at all, and an
    /// error leaves the model bit-identical to before (counters included). Refused with
    /// an error are
    /// - wrong lengths ([`LwprError::WrongLength`]) and NaN or infinite values
    ///   ([`LwprError::NonFinite`]);
    /// - finite values too large to learn safely ([`LwprError::TooLarge`]): `|x_i|`,
    ///   `|x_i / norm_in_i|`, `|y_i|` and `|y_i / norm_out_i|` must not exceed
    ///   [`MAX_MAGNITUDE`](crate::limits::MAX_MAGNITUDE), which keeps every quantity of
    ///   one update finite;
    /// - any sample after which a touched receptive field (or the returned prediction,
    ///   or the input statistics) would still hold a non-finite number
    ///   ([`LwprError::NonFiniteUpdate`], [`LwprError::NonFiniteResult`]): every RF is
    ///   copied into preallocated rollback storage before it is first changed and
    ///   checked after, and the copies are written back.
    ///
    /// With the optional outlier gate (`outlier_gate`, off by default) a sample whose
    /// residual exceeds the gate is not learned and not an error: the call returns the
    /// model's prediction at `x`, leaves the learned state unchanged and counts the
    /// sample in [`n_outliers`](Self::n_outliers).
    pub fn update(&mut self, x: &[f64], y: &[f64]) -> Result<&[f64]> {
        check_vector("x", x, self.params.n_in)?;
        check_vector("y", y, self.params.n_out)?;
        check_magnitude("x", "norm_in", x, &self.params.norm_in)?;
        check_magnitude("y", "norm_out", y, &self.params.norm_out)?;
        if let Some(k) = self.params.outlier_gate
            && self.is_outlier(x, y, k)
        {
            self.n_outliers += 1;
            return Ok(&self.ws.yp);
        }
        for i in 0..self.params.n_in {
            self.ws.xn[i] = x[i] * self.params.inv_norm_in[i];
        }
        self.ws.prior_ready = false;
        // the normalised input leaves the workspace while the workspace is in use
        let xn = std::mem::take(&mut self.ws.xn);
        let mut failed = None;
        let mut begun = 0;
        for dim in 0..self.params.n_out {
            self.journals[dim].begin(&self.pools[dim], &self.stats[dim]);
            begun = dim + 1;
            let yn = y[dim] / self.params.norm_out[dim];
            let trained = train_output(
                &mut self.pools[dim],
                &self.params,
                &mut self.ws,
                &mut self.journals[dim],
                x,
                &xn,
                yn,
                &mut self.stats[dim],
            );
            let step = trained.and_then(|out| {
                let yp = out.yp * self.params.norm_out[dim];
                self.ws.yp[dim] = yp;
                if !yp.is_finite() {
                    return Err("prediction");
                }
                self.structural_step(dim, out.top, x, &xn, yn)
            });
            if let Err(field) = step {
                failed = Some(LwprError::NonFiniteUpdate { output: dim, field });
                break;
            }
        }
        self.ws.xn = xn;
        if failed.is_none() {
            failed = self.next_model_stats(x).err();
        }
        if let Some(e) = failed {
            for dim in 0..begun {
                self.journals[dim].rollback(&mut self.pools[dim], &mut self.stats[dim]);
            }
            return Err(e);
        }
        for j in &mut self.journals {
            j.commit();
        }
        self.mean_x.copy_from_slice(&self.ws.mean_new);
        self.var_x.copy_from_slice(&self.ws.var_new);
        self.n_data += 1;
        Ok(&self.ws.yp)
    }

    /// The outlier gate: whether, for some output, `x` lies inside the coverage (an RF
    /// is activated above `w_gen`), the confidence bound of the RFs with error
    /// statistics is finite and the residual exceeds `k` of them. For a refused sample
    /// leaves the model's predictions in `ws.yp`.
    fn is_outlier(&mut self, x: &[f64], y: &[f64], k: f64) -> bool {
        let mut outlier = false;
        for (dim, pool) in self.pools.iter().enumerate() {
            let (m, conf) = predict::mean_conf_of(pool, &self.params, x, true);
            let residual = (y[dim] / self.params.norm_out[dim] - m.y).abs();
            if m.sum_w > 0.0 && m.w_max > self.params.w_gen && conf.is_finite() {
                outlier |= residual > k * conf;
            }
        }
        if outlier {
            for (dim, pool) in self.pools.iter().enumerate() {
                self.ws.yp[dim] =
                    predict::mean(pool, &self.params, x).y * self.params.norm_out[dim];
            }
        }
        outlier
    }

    /// The running mean and variance of the inputs after `x`, into `ws.mean_new` /
    /// `ws.var_new` (committed by the caller).
    fn next_model_stats(&mut self, x: &[f64]) -> Result<()> {
        let n = self.n_data as f64;
        let inv = 1.0 / (self.n_data + 1) as f64;
        for (i, &xi) in x.iter().enumerate() {
            let m = (self.mean_x[i] * n + xi) * inv;
            self.ws.mean_new[i] = m;
            let d = xi - m;
            self.ws.var_new[i] = (self.var_x[i] * n + d * d) * inv;
        }
        check_result("input_mean", &self.ws.mean_new)?;
        check_result("input_var", &self.ws.var_new)
    }

    /// Creation or pruning after the RFs of output `dim` have seen the sample; the name
    /// of a non-finite quantity of a created RF is an error.
    fn structural_step(
        &mut self,
        dim: usize,
        top: TopTwo,
        x: &[f64],
        xn: &[f64],
        yn: f64,
    ) -> std::result::Result<(), &'static str> {
        if top.w_max <= self.params.w_gen {
            let template = self.template(dim, top);
            if let Some(slot) = self.add_rf(dim, template, x, xn, yn, false)
                && let Some(field) = self.pools[dim].non_finite_field(slot)
            {
                return Err(field);
            }
        } else if top.w_sec > self.params.w_prune
            && let (Some(a), Some(b)) = (top.i_max, top.i_sec)
        {
            prune(
                &mut self.pools[dim],
                &self.params,
                &mut self.stats[dim],
                &mut self.journals[dim],
                a,
                b,
            );
        }
        Ok(())
    }

    /// The RF whose metric a new RF copies: the most active one, if it is trusted and
    /// activated above `0.1 w_gen` (the reference's rule).
    fn template(&self, dim: usize, top: TopTwo) -> Option<usize> {
        top.i_max
            .filter(|&k| top.w_max > 0.1 * self.params.w_gen && self.pools[dim].trusted[k])
    }

    /// Creates an RF of output `dim` at `x` (from the prior if one is attached); returns
    /// its slot, or `None` if none was created.
    fn add_rf(
        &mut self,
        dim: usize,
        template: Option<usize>,
        x: &[f64],
        xn: &[f64],
        yn: f64,
        at_query: bool,
    ) -> Option<usize> {
        let params = &self.params;
        let stats = &mut self.stats[dim];
        let pool = &mut self.pools[dim];
        let journal = &mut self.journals[dim];
        let before = stats.created;
        if pool.len == pool.cap && params.pool_full == PoolFullPolicy::Skip {
            // refused without evaluating the prior
            stats.refused += 1;
            stats.capacity_reached = true;
            return None;
        }
        let mut with_prior = false;
        if let Some(p) = &self.prior {
            if prior::evaluate(p.as_ref(), x, params.prior_tol, &mut self.ws) {
                with_prior = true;
            } else {
                stats.prior_failures += 1;
            }
        }
        let no = params.norm_out[dim];
        let value = self.ws.prior_y[dim] / no;
        if with_prior {
            let n = params.n_in;
            for k in 0..n {
                self.ws.prior_g[k] = self.ws.prior_jac[dim * n + k] * params.norm_in[k] / no;
            }
            // in normalised units the expansion must be as bounded as the data
            let bounded = |v: f64| v.abs() <= MAX_MAGNITUDE;
            if !(bounded(value) && self.ws.prior_g.iter().all(|&g| bounded(g))) {
                with_prior = false;
                stats.prior_failures += 1;
            }
        }
        let slot = if with_prior {
            let init = PriorInit {
                value,
                slope: &self.ws.prior_g,
            };
            create_rf(pool, params, stats, journal, template, xn, yn, Some(init))
        } else if !at_query {
            create_rf(pool, params, stats, journal, template, xn, yn, None)
        } else {
            None
        };
        if at_query && stats.created > before {
            stats.created_at_query += 1;
        }
        slot
    }

    /// Algorithm 4 of the thesis: for every output whose RFs are all activated at or
    /// below `w_gen` by `x`, a new RF is centred at `x` with the prior's first-order
    /// expansion there (nothing is created without a prior); then predicts as
    /// [`predict`](Self::predict). Returns the number of RFs created.
    ///
    /// Like [`update`](Self::update) it is transactional and takes only inputs within
    /// [`MAX_MAGNITUDE`](crate::limits::MAX_MAGNITUDE) ([`LwprError::TooLarge`]): if a
    /// created RF or the prediction would not be finite, the creations are undone and
    /// the call is an error.
    pub fn query(&mut self, x: &[f64], y: &mut [f64]) -> Result<usize> {
        check_vector("x", x, self.params.n_in)?;
        check_len("y", y.len(), self.params.n_out)?;
        check_magnitude("x", "norm_in", x, &self.params.norm_in)?;
        if self.prior.is_none() {
            self.predict(x, y)?;
            return Ok(0);
        }
        let before: u64 = self.stats.iter().map(|s| s.created).sum();
        for i in 0..self.params.n_in {
            self.ws.xn[i] = x[i] * self.params.inv_norm_in[i];
        }
        self.ws.prior_ready = false;
        let xn = std::mem::take(&mut self.ws.xn);
        let mut failed = None;
        let mut begun = 0;
        for dim in 0..self.params.n_out {
            self.journals[dim].begin(&self.pools[dim], &self.stats[dim]);
            begun = dim + 1;
            let mut top = TopTwo::default();
            let pool = &self.pools[dim];
            for k in 0..pool.len {
                let q = distance(pool, &self.params, k, x);
                if top.could_enter(q) {
                    top.push(self.params.kernel.weight(q), q, k);
                }
            }
            if top.w_max <= self.params.w_gen {
                let template = self.template(dim, top);
                if let Some(slot) = self.add_rf(dim, template, x, &xn, 0.0, true)
                    && let Some(field) = self.pools[dim].non_finite_field(slot)
                {
                    failed = Some(LwprError::NonFiniteUpdate { output: dim, field });
                    break;
                }
            }
        }
        self.ws.xn = xn;
        let result = match failed {
            Some(e) => Err(e),
            None => self.predict(x, y),
        };
        if let Err(e) = result {
            for dim in 0..begun {
                self.journals[dim].rollback(&mut self.pools[dim], &mut self.stats[dim]);
            }
            return Err(e);
        }
        for j in &mut self.journals {
            j.commit();
        }
        let after: u64 = self.stats.iter().map(|s| s.created).sum();
        Ok((after - before) as usize)
    }

    /// Predicts `y` at `x` (3.7). Outputs with no trusted RF activated above `cutoff`
    /// predict the prior's value if a prior is attached, else 0. A prediction that is not
    /// finite (an overflow far outside the data, or a prior giving NaN) is an error
    /// ([`LwprError::NonFiniteResult`]; the contents of `y` are then unspecified).
    pub fn predict(&self, x: &[f64], y: &mut [f64]) -> Result<()> {
        check_vector("x", x, self.params.n_in)?;
        check_len("y", y.len(), self.params.n_out)?;
        let mut uncovered = false;
        for (dim, pool) in self.pools.iter().enumerate() {
            let m = predict::mean(pool, &self.params, x);
            y[dim] = m.y * self.params.norm_out[dim];
            uncovered |= m.sum_w <= 0.0;
        }
        if uncovered && let Some(p) = &self.prior {
            // the prior writes every output; covered ones are then predicted again
            p.value(x, y);
            for (dim, pool) in self.pools.iter().enumerate() {
                let m = predict::mean(pool, &self.params, x);
                if m.sum_w > 0.0 {
                    y[dim] = m.y * self.params.norm_out[dim];
                }
            }
        }
        check_result("y", y)
    }

    /// Predicts `y` at `x` with the reference's confidence bound `conf` (a standard
    /// deviation in output units; infinite where no trusted RF is active) and the
    /// largest activation `max_w` of any RF of each output. A non-finite `y` or a NaN
    /// `conf` is an error, as in [`predict`](Self::predict).
    pub fn predict_with_confidence(
        &self,
        x: &[f64],
        y: &mut [f64],
        conf: &mut [f64],
        max_w: &mut [f64],
    ) -> Result<()> {
        check_vector("x", x, self.params.n_in)?;
        let n_out = self.params.n_out;
        check_len("y", y.len(), n_out)?;
        check_len("conf", conf.len(), n_out)?;
        check_len("max_w", max_w.len(), n_out)?;
        let mut uncovered = false;
        for (dim, pool) in self.pools.iter().enumerate() {
            let (m, c) = predict::mean_conf(pool, &self.params, x);
            let no = self.params.norm_out[dim];
            y[dim] = m.y * no;
            conf[dim] = c * no;
            max_w[dim] = m.w_max;
            uncovered |= m.sum_w <= 0.0;
        }
        if uncovered && let Some(p) = &self.prior {
            p.value(x, y);
            for (dim, pool) in self.pools.iter().enumerate() {
                let m = predict::mean(pool, &self.params, x);
                if m.sum_w > 0.0 {
                    y[dim] = m.y * self.params.norm_out[dim];
                }
            }
        }
        check_result("y", y)?;
        if let Some((index, &value)) = conf.iter().enumerate().find(|(_, c)| c.is_nan()) {
            return Err(LwprError::NonFiniteResult {
                name: "conf",
                index,
                value,
            });
        }
        Ok(())
    }

    /// Predicts `y` at `x` and its Jacobian `jac[i * n_in + k] = d y_i / d x_k`
    /// (row-major `n_out x n_in`, original units). Outputs that no trusted RF covers get
    /// the prior's value and analytic slope if it has one (else a zero row), or zeros
    /// without a prior. A non-finite value of either is an error, as in
    /// [`predict`](Self::predict).
    pub fn predict_jacobian(&self, x: &[f64], y: &mut [f64], jac: &mut [f64]) -> Result<()> {
        let (n, n_out) = (self.params.n_in, self.params.n_out);
        check_vector("x", x, n)?;
        check_len("y", y.len(), n_out)?;
        check_len("jac", jac.len(), n_out * n)?;
        let mut uncovered = false;
        for (dim, pool) in self.pools.iter().enumerate() {
            let row = &mut jac[dim * n..(dim + 1) * n];
            let m = predict::mean_grad(pool, &self.params, x, row);
            self.scale_row(dim, m.y, y, row);
            uncovered |= m.sum_w <= 0.0;
        }
        if uncovered && let Some(p) = &self.prior {
            p.value(x, y);
            jac.fill(0.0);
            if !p.slope(x, jac) {
                jac.fill(0.0);
            }
            // covered outputs are predicted again over the prior's values
            for (dim, pool) in self.pools.iter().enumerate() {
                if predict::mean(pool, &self.params, x).sum_w > 0.0 {
                    let row = &mut jac[dim * n..(dim + 1) * n];
                    let m = predict::mean_grad(pool, &self.params, x, row);
                    self.scale_row(dim, m.y, y, row);
                }
            }
        }
        check_result("y", y)?;
        check_result("jac", jac)
    }

    fn scale_row(&self, dim: usize, yn: f64, y: &mut [f64], row: &mut [f64]) {
        let no = self.params.norm_out[dim];
        y[dim] = yn * no;
        for (g, ni) in row.iter_mut().zip(&self.params.norm_in) {
            *g *= no / ni;
        }
    }
}

/// Checks `|v_i| <= MAX_MAGNITUDE` and `|v_i / norm_i| <= MAX_MAGNITUDE` (allocation-free).
fn check_magnitude(
    name: &'static str,
    norm_name: &'static str,
    v: &[f64],
    norm: &[f64],
) -> Result<()> {
    for (index, (&value, &f)) in v.iter().zip(norm).enumerate() {
        if !(value.abs() <= MAX_MAGNITUDE && (value / f).abs() <= MAX_MAGNITUDE) {
            return Err(LwprError::TooLarge {
                name,
                index,
                value,
                norm: norm_name,
                limit: MAX_MAGNITUDE,
            });
        }
    }
    Ok(())
}
