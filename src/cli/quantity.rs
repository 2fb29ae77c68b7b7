//! What `--quantity` computes: the input columns it needs, the output columns it writes
//! and its evaluation on one joint state.

use clap::ValueEnum;
use invdyn_dynamics::kinematics::forward_kinematics_matrix;
use invdyn_dynamics::{
    DynamicsError, Model, Workspace, forward_dynamics, forward_dynamics_full, gravity_torque,
    inverse_dynamics, mass_matrix, mass_matrix_full, rne,
};
use nalgebra::DMatrix;

/// Which model `--model` evaluates, the words of the Python package's `model=`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ValueEnum)]
pub enum ModelChoice {
    /// Rigid body + motor armature G^2 J_m + friction (2.26), as the Robotics Toolbox.
    #[default]
    Full,
    /// The rigid body alone (2.23), as Pinocchio.
    Rigid,
}

/// A quantity of the joint-space dynamics, evaluated per input row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Quantity {
    /// Inverse dynamics: M(q) qdd + C(q, qd) qd + G(q), plus armature and friction for
    /// --model full.
    Tau,
    /// Deprecated: `tau` (--model full is the default).
    #[value(hide = true)]
    TauFull,
    /// Gravity load G(q) (the same for both models).
    Gravity,
    /// Joint-space inertia matrix, row-major: M(q), plus the armature diag(G^2 J_m) for
    /// --model full.
    Mass,
    /// Forward kinematics of the tool frame: position and rotation matrix.
    Fk,
    /// Forward dynamics: qdd from (q, qd, tau), the inverse of `tau` with the same model.
    Fd,
    /// Deprecated: `fd` (--model full is the default).
    #[value(hide = true)]
    FdFull,
}

/// The third group of input columns after `q` and `qd`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Third {
    /// `qdd1..qddn`.
    Qdd,
    /// `tau1..taun`.
    Tau,
}

impl Third {
    /// Column prefix.
    pub fn prefix(self) -> &'static str {
        match self {
            Third::Qdd => "qdd",
            Third::Tau => "tau",
        }
    }
}

/// The input columns a quantity reads: always the three groups `q`, `qd` and
/// [`Third`] in that order; `required_groups` of them (1 or 3) must be present, and a
/// quantity needing only `q` accepts and ignores the other two.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputLayout {
    /// What the third group holds.
    pub third: Third,
    /// How many leading groups are needed: 1 (`q` only) or 3.
    pub required_groups: usize,
}

impl InputLayout {
    /// Every column name the layout allows, in order, for `n` joints.
    pub fn all_columns(&self, n: usize) -> Vec<String> {
        ["q", "qd", self.third.prefix()]
            .iter()
            .flat_map(|p| (1..=n).map(move |i| format!("{p}{i}")))
            .collect()
    }

    /// Column groups `groups` (0 = `q`, 1 = `qd`, 2 = the third) for `n` joints, written
    /// compactly, e.g. `q1..q6,qd1..qd6,qdd1..qdd6` for `0..3`.
    pub fn describe(&self, n: usize, groups: std::ops::Range<usize>) -> String {
        ["q", "qd", self.third.prefix()][groups]
            .iter()
            .map(|p| {
                if n == 1 {
                    format!("{p}1")
                } else {
                    format!("{p}1..{p}{n}")
                }
            })
            .collect::<Vec<_>>()
            .join(",")
    }
}

impl Quantity {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Tau => "tau",
            Quantity::TauFull => "tau-full",
            Quantity::Gravity => "gravity",
            Quantity::Mass => "mass",
            Quantity::Fk => "fk",
            Quantity::Fd => "fd",
            Quantity::FdFull => "fd-full",
        }
    }

    /// The quantity and model that `self` and `--model` (if given) name: the deprecated
    /// `tau-full` and `fd-full` are `tau` and `fd` of the full model (an error with
    /// `--model rigid`; the second value is then the message).
    pub fn resolve(self, model: Option<ModelChoice>) -> Result<(Quantity, ModelChoice), String> {
        let (q, implied) = match self {
            Quantity::TauFull => (Quantity::Tau, Some(ModelChoice::Full)),
            Quantity::FdFull => (Quantity::Fd, Some(ModelChoice::Full)),
            other => (other, None),
        };
        match (implied, model) {
            (Some(_), Some(ModelChoice::Rigid)) => Err(format!(
                "--quantity {} is the full model (deprecated; write --quantity {}) and \
                 contradicts --model rigid",
                self.name(),
                q.name()
            )),
            (_, m) => Ok((q, m.unwrap_or_default())),
        }
    }

    /// The input columns this quantity reads.
    pub fn input_layout(self) -> InputLayout {
        match self {
            Quantity::Tau | Quantity::TauFull => InputLayout {
                third: Third::Qdd,
                required_groups: 3,
            },
            Quantity::Fd | Quantity::FdFull => InputLayout {
                third: Third::Tau,
                required_groups: 3,
            },
            Quantity::Gravity | Quantity::Mass | Quantity::Fk => InputLayout {
                third: Third::Qdd,
                required_groups: 1,
            },
        }
    }

    /// The output header for a robot with `n` joints.
    pub fn output_columns(self, n: usize) -> Vec<String> {
        let numbered = |p: &str| (1..=n).map(|i| format!("{p}{i}")).collect();
        match self {
            Quantity::Tau | Quantity::TauFull => numbered("tau"),
            Quantity::Gravity => numbered("g"),
            Quantity::Fd | Quantity::FdFull => numbered("qdd"),
            Quantity::Mass => {
                let sep = if n >= 10 { "_" } else { "" };
                (1..=n)
                    .flat_map(|i| (1..=n).map(move |j| format!("m{i}{sep}{j}")))
                    .collect()
            }
            Quantity::Fk => FK_COLUMNS.iter().map(|s| s.to_string()).collect(),
        }
    }
}

/// Output columns of [`Quantity::Fk`]: tool position, then its rotation matrix row by row.
const FK_COLUMNS: [&str; 12] = [
    "x", "y", "z", "r11", "r12", "r13", "r21", "r22", "r23", "r31", "r32", "r33",
];

/// Evaluates one quantity for one model, row after row, with preallocated buffers.
pub struct Evaluator<'m> {
    model: &'m Model,
    quantity: Quantity,
    choice: ModelChoice,
    ws: Workspace,
    mass: DMatrix<f64>,
}

impl<'m> Evaluator<'m> {
    /// Allocates the workspace and buffers for `model`; `choice` says which model
    /// (`tau-full` and `fd-full` are the full model whatever `choice` is).
    pub fn new(model: &'m Model, quantity: Quantity, choice: ModelChoice) -> Self {
        let n = model.dof();
        Self {
            model,
            quantity,
            choice,
            ws: Workspace::new(model),
            mass: DMatrix::zeros(n, n),
        }
    }

    /// Number of output values per row.
    pub fn output_len(&self) -> usize {
        self.quantity.output_columns(self.model.dof()).len()
    }

    /// Computes one row. `q`, `qd` and `third` (qdd or tau) have the model's length;
    /// `qd` and `third` are ignored (and may be empty) when the quantity needs only `q`.
    /// `out` has [`Evaluator::output_len`] entries.
    pub fn eval(
        &mut self,
        q: &[f64],
        qd: &[f64],
        third: &[f64],
        out: &mut [f64],
    ) -> Result<(), DynamicsError> {
        let (model, ws) = (self.model, &mut self.ws);
        let full = self.choice == ModelChoice::Full;
        match self.quantity {
            Quantity::Tau if !full => rne(model, ws, q, qd, third, out),
            Quantity::Tau | Quantity::TauFull => inverse_dynamics(model, ws, q, qd, third, out),
            Quantity::Gravity => gravity_torque(model, ws, q, out),
            Quantity::Fd if !full => forward_dynamics(model, ws, q, qd, third, out),
            Quantity::Fd | Quantity::FdFull => forward_dynamics_full(model, ws, q, qd, third, out),
            Quantity::Mass => {
                if full {
                    mass_matrix_full(model, ws, q, &mut self.mass)?;
                } else {
                    mass_matrix(model, ws, q, &mut self.mass)?;
                }
                let n = model.dof();
                for i in 0..n {
                    for j in 0..n {
                        out[i * n + j] = self.mass[(i, j)];
                    }
                }
                Ok(())
            }
            Quantity::Fk => {
                let (r, p) = forward_kinematics_matrix(model, ws, q)?;
                out[..3].copy_from_slice(p.as_slice());
                for i in 0..3 {
                    for j in 0..3 {
                        out[3 + 3 * i + j] = r[(i, j)];
                    }
                }
                Ok(())
            }
        }
    }
}
