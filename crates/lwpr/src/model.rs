//! The LWPR model: construction, training, prediction and queries with a prior.

use std::sync::Arc;

use crate::config::{LwprConfig, PoolFullPolicy};
use crate::error::{LwprError, Result, check_len, check_vector};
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
/// projections per RF) and all storage is allocated then: [`update`](Self::update),
/// [`query`](Self::query) and every `predict*` method allocate nothing. Predictions
/// take `&self`, so one model can serve several threads.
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
    /// the configuration is invalid (the message names the parameter), including a
    /// `norm_in` / `norm_out` of `"std"` not yet resolved.
    pub fn new(config: LwprConfig, n_in: usize, n_out: usize) -> Result<Lwpr> {
        let params = Params::new(&config, n_in, n_out)?;
        Ok(Self::from_parts(config, params))
    }

    pub(crate) fn from_parts(config: LwprConfig, params: Params) -> Lwpr {
        let (n, ml, rc) = (params.n_in, params.m_len, params.max_proj);
        let pools = (0..params.n_out)
            .map(|_| Pool::new(n, ml, rc, params.max_rfs))
            .collect();
        Lwpr {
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

    /// Statistics: RF counts, creations, prunings, pool-full events, projections.
    pub fn stats(&self) -> LwprStats {
        LwprStats {
            n_data: self.n_data,
            max_rfs: self.params.max_rfs,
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
    /// NaN/infinite or wrong-length input is rejected and the model is left unchanged.
    pub fn update(&mut self, x: &[f64], y: &[f64]) -> Result<&[f64]> {
        check_vector("x", x, self.params.n_in)?;
        check_vector("y", y, self.params.n_out)?;
        self.update_model_stats(x);
        for i in 0..self.params.n_in {
            self.ws.xn[i] = x[i] * self.params.inv_norm_in[i];
        }
        self.ws.prior_ready = false;
        // the normalised input leaves the workspace while the workspace is in use
        let xn = std::mem::take(&mut self.ws.xn);
        for dim in 0..self.params.n_out {
            let yn = y[dim] / self.params.norm_out[dim];
            let out = train_output(
                &mut self.pools[dim],
                &self.params,
                &mut self.ws,
                x,
                &xn,
                yn,
                &mut self.stats[dim],
            );
            self.ws.yp[dim] = out.yp * self.params.norm_out[dim];
            self.structural_step(dim, out.top, x, &xn, yn);
        }
        self.ws.xn = xn;
        Ok(&self.ws.yp)
    }

    fn update_model_stats(&mut self, x: &[f64]) {
        let n = self.n_data as f64;
        self.n_data += 1;
        let inv = 1.0 / self.n_data as f64;
        for (i, &xi) in x.iter().enumerate() {
            let m = (self.mean_x[i] * n + xi) * inv;
            self.mean_x[i] = m;
            let d = xi - m;
            self.var_x[i] = (self.var_x[i] * n + d * d) * inv;
        }
    }

    /// Creation or pruning after the RFs of output `dim` have seen the sample.
    fn structural_step(&mut self, dim: usize, top: TopTwo, x: &[f64], xn: &[f64], yn: f64) {
        if top.w_max <= self.params.w_gen {
            let template = self.template(dim, top);
            self.add_rf(dim, template, x, xn, yn, false);
        } else if top.w_sec > self.params.w_prune
            && let (Some(a), Some(b)) = (top.i_max, top.i_sec)
        {
            prune(
                &mut self.pools[dim],
                &self.params,
                &mut self.stats[dim],
                a,
                b,
            );
        }
    }

    /// The RF whose metric a new RF copies: the most active one, if it is trusted and
    /// activated above `0.1 w_gen` (the reference's rule).
    fn template(&self, dim: usize, top: TopTwo) -> Option<usize> {
        top.i_max
            .filter(|&k| top.w_max > 0.1 * self.params.w_gen && self.pools[dim].trusted[k])
    }

    fn add_rf(
        &mut self,
        dim: usize,
        template: Option<usize>,
        x: &[f64],
        xn: &[f64],
        yn: f64,
        at_query: bool,
    ) {
        let params = &self.params;
        let stats = &mut self.stats[dim];
        let pool = &mut self.pools[dim];
        let before = stats.created;
        if pool.len == pool.cap && params.pool_full == PoolFullPolicy::Skip {
            // refused without evaluating the prior
            stats.refused += 1;
            return;
        }
        let mut with_prior = false;
        if let Some(p) = &self.prior {
            if prior::evaluate(p.as_ref(), x, params.prior_tol, &mut self.ws) {
                with_prior = true;
            } else {
                stats.prior_failures += 1;
            }
        }
        if with_prior {
            let n = params.n_in;
            let no = params.norm_out[dim];
            for k in 0..n {
                self.ws.prior_g[k] = self.ws.prior_jac[dim * n + k] * params.norm_in[k] / no;
            }
            let init = PriorInit {
                value: self.ws.prior_y[dim] / no,
                slope: &self.ws.prior_g,
            };
            create_rf(pool, params, stats, template, xn, yn, Some(init));
        } else if !at_query {
            create_rf(pool, params, stats, template, xn, yn, None);
        }
        if at_query && stats.created > before {
            stats.created_at_query += 1;
        }
    }

    /// Algorithm 4 of the thesis: for every output whose RFs are all activated at or
    /// below `w_gen` by `x`, a new RF is centred at `x` with the prior's first-order
    /// expansion there (nothing is created without a prior); then predicts as
    /// [`predict`](Self::predict). Returns the number of RFs created.
    pub fn query(&mut self, x: &[f64], y: &mut [f64]) -> Result<usize> {
        check_vector("x", x, self.params.n_in)?;
        check_len("y", y.len(), self.params.n_out)?;
        let before: u64 = self.stats.iter().map(|s| s.created).sum();
        if self.prior.is_some() {
            for i in 0..self.params.n_in {
                self.ws.xn[i] = x[i] * self.params.inv_norm_in[i];
            }
            self.ws.prior_ready = false;
            let xn = std::mem::take(&mut self.ws.xn);
            for dim in 0..self.params.n_out {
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
                    self.add_rf(dim, template, x, &xn, 0.0, true);
                }
            }
            self.ws.xn = xn;
        }
        let after: u64 = self.stats.iter().map(|s| s.created).sum();
        self.predict(x, y)?;
        Ok((after - before) as usize)
    }

    /// Predicts `y` at `x` (3.7). Outputs with no trusted RF activated above `cutoff`
    /// predict the prior's value if a prior is attached, else 0.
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
        Ok(())
    }

    /// Predicts `y` at `x` with the reference's confidence bound `conf` (a standard
    /// deviation in output units; infinite where no trusted RF is active) and the
    /// largest activation `max_w` of any RF of each output.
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
        Ok(())
    }

    /// Predicts `y` at `x` and its Jacobian `jac[i * n_in + k] = d y_i / d x_k`
    /// (row-major `n_out x n_in`, original units). Outputs that no trusted RF covers get
    /// the prior's value and analytic slope if it has one (else a zero row), or zeros
    /// without a prior.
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
        Ok(())
    }

    fn scale_row(&self, dim: usize, yn: f64, y: &mut [f64], row: &mut [f64]) {
        let no = self.params.norm_out[dim];
        y[dim] = yn * no;
        for (g, ni) in row.iter_mut().zip(&self.params.norm_in) {
            *g *= no / ni;
        }
    }
}
