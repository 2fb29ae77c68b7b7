//! `invdyn dynamics`: evaluate a quantity for every row of a CSV of joint states.

use super::args::DynamicsArgs;
use super::error::CliError;
use super::quantity::Evaluator;
use super::states::{self, Expectation};
use super::{output, robot};

/// Loads the robot, reads and checks the input, computes every row, then writes the
/// output (nothing is written if any row fails or gives a value that is not finite; a
/// file is written atomically).
pub fn run(args: &DynamicsArgs) -> Result<(), CliError> {
    let (quantity, choice) = args.quantity.resolve(args.model).map_err(CliError::Usage)?;
    if quantity != args.quantity {
        eprintln!(
            "warning: --quantity {} is deprecated; write --quantity {} (--model full is the default)",
            args.quantity.name(),
            quantity.name()
        );
    }
    let model = robot::load(&args.robot, args.tip.as_deref())?;
    let n = model.dof();
    let exp = Expectation {
        layout: quantity.input_layout(),
        dof: n,
        robot: model.name(),
        quantity: quantity.name(),
    };
    let states = states::read(&args.input, &exp)?;
    let columns = quantity.output_columns(n);
    let mut eval = Evaluator::new(&model, quantity, choice);
    let width = eval.output_len();
    let mut values = vec![0.0; states.rows() * width];
    for (r, out) in values.chunks_mut(width).enumerate() {
        let row = states.row(r);
        let (q, rest) = row.split_at(n);
        let (qd, third) = rest.split_at(rest.len().min(n));
        eval.eval(q, qd, third, out)
            .map_err(|source| CliError::Compute {
                path: args.input.display().to_string(),
                row: r + 1,
                line: states.lines[r],
                source,
            })?;
        if let Some(c) = out.iter().position(|v| !v.is_finite()) {
            return Err(CliError::NonFinite {
                path: args.input.display().to_string(),
                row: r + 1,
                line: states.lines[r],
                quantity: quantity.name(),
                column: columns[c].clone(),
                value: out[c],
            });
        }
    }
    output::write(args.output.as_deref(), &columns, &values)
}
