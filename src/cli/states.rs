//! Reading the input CSV of joint states and checking it against the robot and the
//! quantity: header names and order, field counts, numbers that parse and are finite.

use std::fs::File;
use std::io::Read;
use std::path::Path;

use super::error::CliError;
use super::quantity::InputLayout;

/// The parsed input: per row, the columns the quantity uses (`used_groups * n` values:
/// `q`, then `qd` and the third group when used).
#[derive(Debug, Clone, PartialEq)]
pub struct States {
    /// Values per row.
    pub stride: usize,
    /// All rows, row-major.
    pub values: Vec<f64>,
    /// 1-based file line of every row (for error messages).
    pub lines: Vec<u64>,
}

impl States {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.lines.len()
    }

    /// The used values of row `r` (0-based).
    pub fn row(&self, r: usize) -> &[f64] {
        &self.values[r * self.stride..(r + 1) * self.stride]
    }
}

/// What the header is checked against, for the error messages.
#[derive(Debug, Clone, Copy)]
pub struct Expectation<'a> {
    /// The columns the quantity reads.
    pub layout: InputLayout,
    /// The robot's degrees of freedom.
    pub dof: usize,
    /// The robot's name.
    pub robot: &'a str,
    /// The quantity's name.
    pub quantity: &'a str,
}

impl Expectation<'_> {
    fn expected_header(&self) -> String {
        let (l, n) = (&self.layout, self.dof);
        let base = format!(
            "`{}` on {} ({n} DOF) expects the header {}",
            self.quantity,
            self.robot,
            l.describe(n, 0..l.required_groups)
        );
        if l.required_groups < 3 {
            format!(
                "{base}, optionally followed by {}",
                l.describe(n, l.required_groups..3)
            )
        } else {
            base
        }
    }
}

/// `a, b, c` or `a, b, ..., z (26 columns)`.
fn name_list(names: &[String]) -> String {
    if names.len() <= 4 {
        names
            .iter()
            .map(|n| format!("`{n}`"))
            .collect::<Vec<_>>()
            .join(", ")
    } else {
        format!(
            "`{}`, `{}`, ..., `{}` ({} columns)",
            names[0],
            names[1],
            names[names.len() - 1],
            names.len()
        )
    }
}

fn shown(name: &str) -> String {
    if name.is_empty() {
        "empty".to_string()
    } else {
        format!("`{name}`")
    }
}

/// Checks a header against the expectation. Returns how many column groups it has
/// (a multiple of the dof), or a message naming the first wrong, extra or missing column.
pub fn check_header(header: &[&str], exp: &Expectation) -> Result<usize, String> {
    let n = exp.dof;
    let all = exp.layout.all_columns(n);
    let required = exp.layout.required_groups * n;
    for (i, &h) in header.iter().enumerate() {
        let Some(want) = all.get(i) else {
            return Err(format!(
                "unexpected column {} ({}) after `{}`; {}",
                i + 1,
                shown(h),
                all[all.len() - 1],
                exp.expected_header()
            ));
        };
        if h != want {
            let hint = match all.iter().position(|a| a == h) {
                Some(j) => format!(" (`{h}` belongs in column {})", j + 1),
                None => String::new(),
            };
            return Err(format!(
                "column {} is {}, expected `{want}`{hint}; {}",
                i + 1,
                shown(h),
                exp.expected_header()
            ));
        }
    }
    let len = header.len();
    let complete = if len < required {
        required
    } else {
        len.div_ceil(n) * n
    };
    if len < complete {
        return Err(format!(
            "missing column{} {} after `{}`; {}",
            if complete - len == 1 { "" } else { "s" },
            name_list(&all[len..complete]),
            header[len - 1],
            exp.expected_header()
        ));
    }
    Ok(len / n)
}

fn open(path: &Path) -> Result<(String, Box<dyn Read>), CliError> {
    if path.as_os_str() == "-" {
        return Ok(("<stdin>".to_string(), Box::new(std::io::stdin().lock())));
    }
    let shown = path.display().to_string();
    let file = File::open(path).map_err(|source| CliError::Read {
        path: shown.clone(),
        source,
    })?;
    Ok((shown, Box::new(std::io::BufReader::new(file))))
}

/// Reads and validates the input CSV (`-` is stdin). Fields are trimmed; lines starting
/// with `#` are comments; blank lines are skipped.
pub fn read(path: &Path, exp: &Expectation) -> Result<States, CliError> {
    let (path, reader) = open(path)?;
    parse(reader, path, exp)
}

/// Parses CSV input as [`read`] does; `path` names the input in errors.
pub fn parse(reader: impl Read, path: String, exp: &Expectation) -> Result<States, CliError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(reader);
    let csv_error = |e: csv::Error, path: &str| {
        let message = e.to_string();
        match e.into_kind() {
            csv::ErrorKind::Io(source) => CliError::Read {
                path: path.to_string(),
                source,
            },
            _ => CliError::Csv {
                path: path.to_string(),
                message,
            },
        }
    };
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| csv_error(e, &path))?
        .iter()
        .map(|h| h.trim_start_matches('\u{feff}').to_string())
        .collect();
    if header.is_empty() || (header.len() == 1 && header[0].is_empty()) {
        return Err(CliError::Header {
            path,
            message: format!("the input is empty; {}", exp.expected_header()),
        });
    }
    let refs: Vec<&str> = header.iter().map(String::as_str).collect();
    check_header(&refs, exp).map_err(|message| CliError::Header {
        path: path.clone(),
        message,
    })?;
    let stride = exp.layout.required_groups * exp.dof;
    let mut states = States {
        stride,
        values: Vec::new(),
        lines: Vec::new(),
    };
    for (k, record) in rdr.records().enumerate() {
        let record = record.map_err(|e| csv_error(e, &path))?;
        let row = k + 1;
        let line = record.position().map_or(0, |p| p.line());
        if record.len() != header.len() {
            return Err(CliError::FieldCount {
                path,
                row,
                line,
                got: record.len(),
                expected: header.len(),
            });
        }
        for (c, field) in record.iter().take(stride).enumerate() {
            let bad = |reason: String| CliError::Value {
                path: path.clone(),
                row,
                line,
                column: c + 1,
                name: header[c].clone(),
                reason,
            };
            if field.is_empty() {
                return Err(bad("the value is empty".to_string()));
            }
            let v: f64 = field
                .parse()
                .map_err(|_| bad(format!("`{field}` is not a number")))?;
            if !v.is_finite() {
                return Err(bad(format!(
                    "`{field}` is not finite (NaN and infinities are refused)"
                )));
            }
            states.values.push(v);
        }
        states.lines.push(line);
    }
    Ok(states)
}

#[cfg(test)]
mod tests {
    use super::*;
    // Relative, so that the fuzz harness (which includes this file) compiles it too.
    use super::super::quantity::Quantity;

    fn exp(q: Quantity, dof: usize) -> Expectation<'static> {
        Expectation {
            layout: q.input_layout(),
            dof,
            robot: "r",
            quantity: q.name(),
        }
    }

    #[test]
    fn header_checks() {
        let e = exp(Quantity::Tau, 2);
        assert_eq!(
            check_header(&["q1", "q2", "qd1", "qd2", "qdd1", "qdd2"], &e),
            Ok(3)
        );
        let m = check_header(&["q1", "q2", "qd1", "qd2", "qdd1"], &e).unwrap_err();
        assert!(m.starts_with("missing column `qdd2` after `qdd1`"), "{m}");
        let m = check_header(&["q1", "qd1", "q2", "qd2", "qdd1", "qdd2"], &e).unwrap_err();
        assert!(
            m.starts_with("column 2 is `qd1`, expected `q2` (`qd1` belongs in column 3)"),
            "{m}"
        );
        let m = check_header(&["q1", "q2", "qd1", "qd2", "qdd1", "qdd2", ""], &e).unwrap_err();
        assert!(
            m.starts_with("unexpected column 7 (empty) after `qdd2`"),
            "{m}"
        );
        let g = exp(Quantity::Gravity, 2);
        assert_eq!(check_header(&["q1", "q2"], &g), Ok(1));
        assert_eq!(check_header(&["q1", "q2", "qd1", "qd2"], &g), Ok(2));
        let m = check_header(&["q1", "q2", "qd1"], &g).unwrap_err();
        assert!(
            m.contains("optionally followed by qd1..qd2,qdd1..qdd2"),
            "{m}"
        );
        let f = exp(Quantity::Fd, 1);
        let m = check_header(&["q1", "qd1", "qdd1"], &f).unwrap_err();
        assert!(m.starts_with("column 3 is `qdd1`, expected `tau1`"), "{m}");
        assert!(m.contains("expects the header q1,qd1,tau1"), "{m}");
    }
}
