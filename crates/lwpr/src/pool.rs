//! Preallocated storage of the receptive fields of one output dimension.
//!
//! Structure of arrays: every per-RF quantity is one `Vec<f64>` of `capacity x stride`
//! entries, sized at construction and never resized, so that creating, copying and
//! removing an RF only moves numbers inside existing buffers. Slot `k < len` is live.
//!
//! Per RF (names follow the reference library):
//! - vectors of `n_in`: centre `c`, weighted input mean `mean_x` and variance `var_x`,
//!   and the cached regression slope `slope` (derived);
//! - metric (`m_len` = `n_in`, or `n_in^2` for a full metric): `D`, its factor `M`
//!   (`D = M^T M`, 3.8), learning rates `alpha`, meta-learning state `meta_b`, `meta_h`;
//! - per projection (`max_proj x n_in`): directions `u`, input loadings `p`, the
//!   statistics `SXresYres` (`sxy`) and `SSXres` (`ssx`), and the effective projection
//!   rows `a` (derived: `s_j = a_j . (x - mean_x)`);
//! - per projection scalars: `beta`, `SSs2`, `SSYres`, `sum_w`, `n_data`, `lambda`,
//!   `sum_e_cv2`, and the memory traces `H`, `r` of the distance-metric gradient;
//! - scalars: number of projections, `beta0`, `SSp`, `sum_e2`, trustworthiness.

/// How a per-RF array is laid out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Kind {
    /// `n_in` entries.
    Vector,
    /// `m_len` entries.
    Metric,
    /// `n_in` entries per projection (`max_proj` slots).
    ProjVector,
    /// One entry per projection (`max_proj` slots).
    ProjScalar,
    /// One entry.
    Scalar,
    /// Recomputed from the others (`refresh_derived`); `n_in` entries.
    Derived,
    /// Recomputed from the others (`refresh_derived`); `n_in` entries per projection.
    DerivedProj,
}

impl Kind {
    /// Whether the field is a cache recomputed from the others (not saved).
    pub fn is_derived(self) -> bool {
        matches!(self, Kind::Derived | Kind::DerivedProj)
    }

    /// Whether the field holds one block per projection.
    pub fn per_projection(self) -> bool {
        matches!(
            self,
            Kind::ProjVector | Kind::ProjScalar | Kind::DerivedProj
        )
    }
}

/// One float array of the pool, with its per-RF stride.
pub(crate) struct FieldRef<'a> {
    pub name: &'static str,
    pub data: &'a [f64],
    pub stride: usize,
    pub kind: Kind,
}

/// Mutable counterpart of [`FieldRef`].
pub(crate) struct FieldMut<'a> {
    pub name: &'static str,
    pub data: &'a mut Vec<f64>,
    pub stride: usize,
    pub kind: Kind,
}

/// The receptive fields of one output.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Pool {
    pub n: usize,
    pub ml: usize,
    pub rc: usize,
    pub cap: usize,
    pub len: usize,
    pub c: Vec<f64>,
    pub mean_x: Vec<f64>,
    pub var_x: Vec<f64>,
    pub slope: Vec<f64>,
    pub d: Vec<f64>,
    pub m: Vec<f64>,
    pub alpha: Vec<f64>,
    pub meta_b: Vec<f64>,
    pub meta_h: Vec<f64>,
    pub u: Vec<f64>,
    pub p: Vec<f64>,
    pub sxy: Vec<f64>,
    pub ssx: Vec<f64>,
    pub a: Vec<f64>,
    pub beta: Vec<f64>,
    pub ss_s2: Vec<f64>,
    pub ss_y: Vec<f64>,
    pub sum_w: Vec<f64>,
    pub n_data: Vec<f64>,
    pub lambda: Vec<f64>,
    pub sum_e_cv2: Vec<f64>,
    pub h_tr: Vec<f64>,
    pub r_tr: Vec<f64>,
    pub beta0: Vec<f64>,
    pub ssp: Vec<f64>,
    pub sum_e2: Vec<f64>,
    pub n_reg: Vec<usize>,
    pub trusted: Vec<bool>,
}

macro_rules! fields {
    ($self:ident, $ty:ident, $($r:tt)*) => {{
        let (n, ml, pr, rc) = ($self.n, $self.ml, $self.rc * $self.n, $self.rc);
        [
            $ty { name: "c", data: $($r)* $self.c, stride: n, kind: Kind::Vector },
            $ty { name: "mean_x", data: $($r)* $self.mean_x, stride: n, kind: Kind::Vector },
            $ty { name: "var_x", data: $($r)* $self.var_x, stride: n, kind: Kind::Vector },
            $ty { name: "slope", data: $($r)* $self.slope, stride: n, kind: Kind::Derived },
            $ty { name: "D", data: $($r)* $self.d, stride: ml, kind: Kind::Metric },
            $ty { name: "M", data: $($r)* $self.m, stride: ml, kind: Kind::Metric },
            $ty { name: "alpha", data: $($r)* $self.alpha, stride: ml, kind: Kind::Metric },
            $ty { name: "b", data: $($r)* $self.meta_b, stride: ml, kind: Kind::Metric },
            $ty { name: "h", data: $($r)* $self.meta_h, stride: ml, kind: Kind::Metric },
            $ty { name: "U", data: $($r)* $self.u, stride: pr, kind: Kind::ProjVector },
            $ty { name: "P", data: $($r)* $self.p, stride: pr, kind: Kind::ProjVector },
            $ty { name: "SXresYres", data: $($r)* $self.sxy, stride: pr, kind: Kind::ProjVector },
            $ty { name: "SSXres", data: $($r)* $self.ssx, stride: pr, kind: Kind::ProjVector },
            $ty { name: "A", data: $($r)* $self.a, stride: pr, kind: Kind::DerivedProj },
            $ty { name: "beta", data: $($r)* $self.beta, stride: rc, kind: Kind::ProjScalar },
            $ty { name: "SSs2", data: $($r)* $self.ss_s2, stride: rc, kind: Kind::ProjScalar },
            $ty { name: "SSYres", data: $($r)* $self.ss_y, stride: rc, kind: Kind::ProjScalar },
            $ty { name: "sum_w", data: $($r)* $self.sum_w, stride: rc, kind: Kind::ProjScalar },
            $ty { name: "n_data", data: $($r)* $self.n_data, stride: rc, kind: Kind::ProjScalar },
            $ty { name: "lambda", data: $($r)* $self.lambda, stride: rc, kind: Kind::ProjScalar },
            $ty { name: "sum_e_cv2", data: $($r)* $self.sum_e_cv2, stride: rc, kind: Kind::ProjScalar },
            $ty { name: "H", data: $($r)* $self.h_tr, stride: rc, kind: Kind::ProjScalar },
            $ty { name: "r", data: $($r)* $self.r_tr, stride: rc, kind: Kind::ProjScalar },
            $ty { name: "beta0", data: $($r)* $self.beta0, stride: 1, kind: Kind::Scalar },
            $ty { name: "SSp", data: $($r)* $self.ssp, stride: 1, kind: Kind::Scalar },
            $ty { name: "sum_e2", data: $($r)* $self.sum_e2, stride: 1, kind: Kind::Scalar },
        ]
    }};
}

impl Pool {
    /// Zero-filled storage for `cap` RFs with `n` inputs, metric length `ml` and up to
    /// `rc` projections each.
    pub fn new(n: usize, ml: usize, rc: usize, cap: usize) -> Pool {
        let z = |s: usize| vec![0.0; s * cap];
        Pool {
            n,
            ml,
            rc,
            cap,
            len: 0,
            c: z(n),
            mean_x: z(n),
            var_x: z(n),
            slope: z(n),
            d: z(ml),
            m: z(ml),
            alpha: z(ml),
            meta_b: z(ml),
            meta_h: z(ml),
            u: z(rc * n),
            p: z(rc * n),
            sxy: z(rc * n),
            ssx: z(rc * n),
            a: z(rc * n),
            beta: z(rc),
            ss_s2: z(rc),
            ss_y: z(rc),
            sum_w: z(rc),
            n_data: z(rc),
            lambda: z(rc),
            sum_e_cv2: z(rc),
            h_tr: z(rc),
            r_tr: z(rc),
            beta0: z(1),
            ssp: z(1),
            sum_e2: z(1),
            n_reg: vec![0; cap],
            trusted: vec![false; cap],
        }
    }

    /// All float arrays, read-only.
    pub fn fields(&self) -> [FieldRef<'_>; 26] {
        fields!(self, FieldRef, &)
    }

    /// All float arrays, mutable.
    pub fn fields_mut(&mut self) -> [FieldMut<'_>; 26] {
        fields!(self, FieldMut, &mut)
    }

    /// Range of RF `k` in a per-input array.
    #[inline]
    pub fn vr(&self, k: usize) -> std::ops::Range<usize> {
        k * self.n..(k + 1) * self.n
    }

    /// Range of RF `k` in a metric array.
    #[inline]
    pub fn mr(&self, k: usize) -> std::ops::Range<usize> {
        k * self.ml..(k + 1) * self.ml
    }

    /// Range of projection `j` of RF `k` in a per-projection vector array.
    #[inline]
    pub fn pr(&self, k: usize, j: usize) -> std::ops::Range<usize> {
        let o = (k * self.rc + j) * self.n;
        o..o + self.n
    }

    /// Index of projection `j` of RF `k` in a per-projection scalar array.
    #[inline]
    pub fn si(&self, k: usize, j: usize) -> usize {
        k * self.rc + j
    }

    /// Length of one projection's block in a per-projection field of kind `kind` (`n_in`
    /// entries, or one for a scalar per projection).
    #[inline]
    pub fn block(&self, kind: Kind) -> usize {
        if kind == Kind::ProjScalar { 1 } else { self.n }
    }

    /// Entries of slot `k` of a field: for a per-projection field those of projections
    /// `from..to`, else the whole slot.
    #[inline]
    pub fn extent(
        &self,
        kind: Kind,
        stride: usize,
        k: usize,
        from: usize,
        to: usize,
    ) -> std::ops::Range<usize> {
        let o = k * stride;
        if kind.per_projection() {
            let b = self.block(kind);
            o + from * b..o + to * b
        } else {
            o..o + stride
        }
    }

    /// The first field of RF `k` (live projections only) holding a non-finite number.
    pub fn non_finite_field(&self, k: usize) -> Option<&'static str> {
        let r = self.n_reg[k];
        for f in self.fields() {
            let e = self.extent(f.kind, f.stride, k, 0, r);
            if !crate::error::all_finite(&f.data[e]) {
                return Some(f.name);
            }
        }
        None
    }

    /// Whether everything that training writes into RF `k` (its live projections, and
    /// the meta-learning state with `meta`; not the centre) is finite. The hot-path
    /// form of [`non_finite_field`](Self::non_finite_field); out of line, so that the
    /// training loop stays small.
    #[inline(never)]
    pub fn trained_finite(&self, k: usize, meta: bool) -> bool {
        use crate::error::any_non_finite as bad;
        let (n, ml, rc) = (self.n, self.ml, self.rc);
        let r = self.n_reg[k];
        let vr = k * n..(k + 1) * n;
        let mr = k * ml..(k + 1) * ml;
        let pv = k * rc * n..(k * rc + r) * n;
        let ps = k * rc..k * rc + r;
        let mut any = bad(&[self.beta0[k], self.ssp[k], self.sum_e2[k]]);
        for v in [&self.mean_x, &self.var_x, &self.slope] {
            any |= bad(&v[vr.clone()]);
        }
        for v in [&self.d, &self.m, &self.alpha] {
            any |= bad(&v[mr.clone()]);
        }
        if meta {
            any |= bad(&self.meta_b[mr.clone()]) | bad(&self.meta_h[mr]);
        }
        for v in [&self.u, &self.p, &self.sxy, &self.ssx, &self.a] {
            any |= bad(&v[pv.clone()]);
        }
        for v in [
            &self.beta,
            &self.ss_s2,
            &self.ss_y,
            &self.sum_w,
            &self.n_data,
            &self.lambda,
            &self.sum_e_cv2,
            &self.h_tr,
            &self.r_tr,
        ] {
            any |= bad(&v[ps.clone()]);
        }
        !any
    }

    /// Copies every quantity of slot `from` into slot `to`.
    pub fn copy_slot(&mut self, from: usize, to: usize) {
        if from == to {
            return;
        }
        for f in self.fields_mut() {
            let s = f.stride;
            f.data.copy_within(from * s..(from + 1) * s, to * s);
        }
        self.n_reg[to] = self.n_reg[from];
        self.trusted[to] = self.trusted[from];
    }

    /// Copies only the metric (`D`, `M`, `alpha`) of slot `from` into slot `to`.
    pub fn copy_metric(&mut self, from: usize, to: usize) {
        let (a, b) = (self.mr(from), self.mr(to).start);
        self.d.copy_within(a.clone(), b);
        self.m.copy_within(a.clone(), b);
        self.alpha.copy_within(a, b);
    }

    /// Zeroes everything of slot `k` except the metric.
    pub fn clear_slot_keep_metric(&mut self, k: usize) {
        for f in self.fields_mut() {
            if matches!(f.name, "D" | "M" | "alpha") {
                continue;
            }
            let s = f.stride;
            f.data[k * s..(k + 1) * s].fill(0.0);
        }
        self.n_reg[k] = 0;
        self.trusted[k] = false;
    }

    /// Removes RF `k` by moving the last live RF into its slot (order is not kept).
    pub fn swap_remove(&mut self, k: usize) {
        debug_assert!(k < self.len);
        let last = self.len - 1;
        self.copy_slot(last, k);
        self.len = last;
    }

    /// Trace of `D` of RF `k` (a narrower RF has a larger trace).
    pub fn trace_d(&self, k: usize, diag_stride: usize) -> f64 {
        let base = k * self.ml;
        (0..self.n).map(|i| self.d[base + i * diag_stride]).sum()
    }

    /// Number of projections used for predictions: the last one only once it has seen
    /// more than `2 n_in` samples (the reference's safety heuristic).
    #[inline]
    pub fn n_eff(&self, k: usize) -> usize {
        let r = self.n_reg[k];
        if self.n_data[self.si(k, r - 1)] > 2.0 * self.n as f64 {
            r
        } else {
            r - 1
        }
    }

    /// Recomputes the derived quantities of RF `k`: the effective projection rows `a_j`
    /// (`s_j = u_j . z_j` with `z_{j+1} = z_j - p_j s_j` equals `a_j . z_0`) and the
    /// slope `sum_{j < n_eff} beta_j a_j` of the local linear model (3.5).
    pub fn refresh_derived(&mut self, k: usize) {
        let r = self.n_reg[k];
        let n = self.n;
        let base = k * self.rc * n;
        let sbase = k * self.rc;
        for j in 0..r {
            let oj = base + j * n;
            // a_j = u_j - sum_{l<j} (u_j . p_l) a_l
            let (before, rest) = self.a.split_at_mut(oj);
            let aj = &mut rest[..n];
            let uj = &self.u[oj..oj + n];
            aj.copy_from_slice(uj);
            for l in 0..j {
                let ol = base + l * n;
                let g = crate::linalg::dot(uj, &self.p[ol..ol + n]);
                let al = &before[ol..ol + n];
                for i in 0..n {
                    aj[i] -= g * al[i];
                }
            }
        }
        let ne = self.n_eff(k);
        let slope = &mut self.slope[k * n..(k + 1) * n];
        slope.fill(0.0);
        for j in 0..ne {
            let b = self.beta[sbase + j];
            let oj = base + j * n;
            let aj = &self.a[oj..oj + n];
            for i in 0..n {
                slope[i] += b * aj[i];
            }
        }
    }
}
