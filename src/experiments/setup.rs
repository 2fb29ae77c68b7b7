//! Pieces of experiment set-up shared by the chapters: gains, LWPR normalisation, the
//! learning clock and the training envelope. (Parameter errors are
//! `invdyn_dynamics::Model::with_parameter_error`.)

use invdyn_controller::Gains;
use invdyn_dynamics::{Model, Workspace, mass_matrix_full};

use super::ExperimentError;

/// Torque gains giving each joint the error dynamics of natural frequency `omega` and
/// damping `zeta` for its own inertia at `q` (the diagonal of the full `M(q)`):
/// `K_p = m_ii omega^2`, `K_d = 2 zeta omega m_ii`.
pub fn torque_gains(
    model: &Model,
    q: &[f64],
    omega: f64,
    zeta: f64,
) -> Result<Gains, ExperimentError> {
    let n = model.dof();
    let mut ws = Workspace::new(model);
    let mut m = nalgebra::DMatrix::zeros(n, n);
    mass_matrix_full(model, &mut ws, q, &mut m).map_err(ExperimentError::dynamics)?;
    Ok(Gains {
        kp: (0..n).map(|i| m[(i, i)] * omega * omega).collect(),
        kd: (0..n).map(|i| m[(i, i)] * 2.0 * zeta * omega).collect(),
    })
}

/// Voltage gains for a motor-driven arm: the torque gains of [`torque_gains`] divided by
/// each motor's stall torque per volt `g_r k_m / r_a`, so that the loop has about the
/// same error dynamics as torque control (the back-EMF adds damping on top).
pub fn voltage_gains(
    model: &Model,
    q: &[f64],
    omega: f64,
    zeta: f64,
) -> Result<Gains, ExperimentError> {
    let mut g = torque_gains(model, q, omega, zeta)?;
    for (i, j) in model.joints().iter().enumerate() {
        let m = j.motor.ok_or_else(|| {
            ExperimentError::Config(format!("joint {i} has no motor: voltage control needs one"))
        })?;
        let per_volt = m.torque_per_volt(&j.drive);
        g.kp[i] /= per_volt;
        g.kd[i] /= per_volt;
    }
    Ok(g)
}

/// Resolves `norm_in = "std"` of an LWPR configuration from the desired trajectory the
/// learner will see: the standard deviation of every `[q, qd, qdd]` column (known before
/// the run, unlike the measured data). `norm_out = "std"` has no such source and is an
/// error (give numbers).
pub fn resolve_lwpr_norm(
    cfg: &mut invdyn_lwpr::LwprConfig,
    traj: &invdyn_sim::trajectory::JointTrajectory,
) -> Result<(), ExperimentError> {
    use invdyn_sim::trajectory::Quantity;
    if !cfg.needs_std() {
        return Ok(());
    }
    let n = traj.dof();
    let input: Vec<f64> = [
        Quantity::Position,
        Quantity::Velocity,
        Quantity::Acceleration,
    ]
    .into_iter()
    .flat_map(|k| (0..n).map(move |i| (k, i)))
    .map(|(k, i)| crate::fit::data::std_columns(&traj.column(k, i), 1)[0])
    .collect();
    if matches!(cfg.norm_out, invdyn_lwpr::NormSpec::Keyword(_)) {
        return Err(ExperimentError::Config(
            "lwpr: norm_out = \"std\" cannot be resolved before the run; give numbers".into(),
        ));
    }
    cfg.resolve_std(&input, &[]);
    Ok(())
}

/// Checks an LWPR configuration of a definition before anything runs, by building the
/// model once (every key, size and value the LWPR crate checks; `norm_in = "std"` with
/// placeholder factors, since the trajectory resolves it later; `norm_out = "std"` is
/// refused as [`resolve_lwpr_norm`] refuses it).
pub fn check_lwpr(
    key: &str,
    cfg: &invdyn_lwpr::LwprConfig,
    n_in: usize,
    n_out: usize,
) -> Result<(), ExperimentError> {
    let mut c = cfg.clone();
    if matches!(c.norm_out, invdyn_lwpr::NormSpec::Keyword(_)) {
        return Err(ExperimentError::Config(format!(
            "{key}: norm_out = \"std\" cannot be resolved before the run; give numbers"
        )));
    }
    if c.needs_std() {
        c.resolve_std(&vec![1.0; n_in], &[]);
    }
    invdyn_lwpr::Lwpr::new(c, n_in, n_out)
        .map(drop)
        .map_err(|e| ExperimentError::Config(format!("{key}: {e}")))
}

/// The deterministic clock of the chapter 5 and 6 controllers: 20 us per control law,
/// 50 us per learner update and 50 us per background step (estimates of the learners'
/// costs at M = 35; a hyperparameter step is bounded by `learn_step_flops`, about
/// 20-40 us), so that the scheduler's budget decisions, and with them the results, do
/// not depend on the machine.
pub fn learning_clock() -> Box<invdyn_controller::CostClock> {
    Box::new(invdyn_controller::CostClock::new(LEARNING_COSTS))
}

/// The costs of [`learning_clock`].
pub const LEARNING_COSTS: invdyn_controller::Costs = invdyn_controller::Costs {
    control_ns: 20_000,
    update_ns: 50_000,
    background_ns: 50_000,
};

/// The envelope of training samples the learned controllers of every chapter use: a
/// sample is learned only if each joint's speed is within ten times the model's velocity
/// limit (20 rad/s where it has none), its acceleration within 1000 rad/s^2 and the
/// command within the controller's limits. Positions are not bounded (Simulation I
/// starts past the PUMA's elbow limit, as the thesis' runs do). The bounds are far
/// outside every shipped trajectory: they refuse only glitches (a filter transient, a
/// diverging plant), never the motion the thesis studies.
pub(crate) fn training_envelope(model: &Model) -> invdyn_controller::Envelope {
    let mut e = invdyn_controller::Envelope::from_model(model, 0.0, 20.0, 1000.0);
    e.q = None;
    for (v, j) in e.qd_max.iter_mut().zip(model.joints()) {
        if j.velocity_limit.is_some() {
            *v *= 10.0;
        }
    }
    e
}
