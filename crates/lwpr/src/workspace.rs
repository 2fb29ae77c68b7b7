//! Scratch buffers of the update path, sized once at construction (`docs/architecture.md`, "No allocation on hot paths": the
//! learner's buffers are sized when it is built, so `update` allocates nothing).

/// Every temporary that `update` and `query` need.
#[derive(Clone, Debug)]
pub(crate) struct Workspace {
    /// Normalised input.
    pub xn: Vec<f64>,
    /// Training predictions of the last update (original units).
    pub yp: Vec<f64>,
    /// Residual inputs `z_j` of the PLS projections (`max_proj x n_in`).
    pub z: Vec<f64>,
    /// Input being deflated during re-projection.
    pub xu: Vec<f64>,
    /// `x - c` of the RF being updated.
    pub dx: Vec<f64>,
    /// Projections `s_j`.
    pub s: Vec<f64>,
    /// Cross-validation errors per projection stage.
    pub e_cv: Vec<f64>,
    /// Regression targets per projection stage.
    pub yt: Vec<f64>,
    /// Which projections have enough data for the metric gradient.
    pub ok: Vec<bool>,
    /// `s_j / SSs2_j` and `e s_j / SSs2_j` of the metric gradient.
    pub ps: Vec<f64>,
    pub pse: Vec<f64>,
    /// dw/dM, dJ2/dM (then dJ/dM), d2w/dM2, d2J2/dM2 in the metric layout.
    pub dwdm: Vec<f64>,
    pub dj2dm: Vec<f64>,
    pub ddwdmdm: Vec<f64>,
    pub ddj2dmdm: Vec<f64>,
    /// `M dx` and the squared row norms of `M` (full metric only).
    pub mdx: Vec<f64>,
    pub mrow2: Vec<f64>,
    /// Prior value and Jacobian at the current input (original units).
    pub prior_y: Vec<f64>,
    pub prior_jac: Vec<f64>,
    /// Perturbed input and prior value there (slope by perturbation, 5.2).
    pub prior_x: Vec<f64>,
    pub prior_y2: Vec<f64>,
    /// Normalised slope of one output.
    pub prior_g: Vec<f64>,
    /// Whether `prior_y` / `prior_jac` hold the prior at the current input.
    pub prior_ready: bool,
    /// The model's input mean and variance after the current update, committed only
    /// once every output has accepted the sample.
    pub mean_new: Vec<f64>,
    pub var_new: Vec<f64>,
}

impl Workspace {
    /// Buffers for `n` inputs, `n_out` outputs, metric length `ml`, `rc` projections.
    pub fn new(n: usize, n_out: usize, ml: usize, rc: usize) -> Workspace {
        Workspace {
            xn: vec![0.0; n],
            yp: vec![0.0; n_out],
            z: vec![0.0; rc * n],
            xu: vec![0.0; n],
            dx: vec![0.0; n],
            s: vec![0.0; rc],
            e_cv: vec![0.0; rc],
            yt: vec![0.0; rc],
            ok: vec![false; rc],
            ps: vec![0.0; rc],
            pse: vec![0.0; rc],
            dwdm: vec![0.0; ml],
            dj2dm: vec![0.0; ml],
            ddwdmdm: vec![0.0; ml],
            ddj2dmdm: vec![0.0; ml],
            mdx: vec![0.0; n],
            mrow2: vec![0.0; n],
            prior_y: vec![0.0; n_out],
            prior_jac: vec![0.0; n_out * n],
            prior_x: vec![0.0; n],
            prior_y2: vec![0.0; n_out],
            prior_g: vec![0.0; n],
            prior_ready: false,
            mean_new: vec![0.0; n],
            var_new: vec![0.0; n],
        }
    }
}
