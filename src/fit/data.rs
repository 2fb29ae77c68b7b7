//! CSV tables of `invdyn fit`: a header, then one numeric row per sample.

use std::path::Path;

use super::FitError;

/// A numeric table with named columns (row-major).
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Column names.
    pub names: Vec<String>,
    /// Values, row-major.
    pub values: Vec<f64>,
}

/// A table split into input and target columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Split {
    /// Input column names.
    pub input_names: Vec<String>,
    /// Target column names.
    pub target_names: Vec<String>,
    inputs: Vec<f64>,
    targets: Vec<f64>,
}

impl Split {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        if self.target_names.is_empty() {
            0
        } else {
            self.targets.len() / self.target_names.len()
        }
    }
    /// Inputs of row `r`.
    pub fn input(&self, r: usize) -> &[f64] {
        let d = self.input_names.len();
        &self.inputs[r * d..(r + 1) * d]
    }
    /// Targets of row `r`.
    pub fn target(&self, r: usize) -> &[f64] {
        let k = self.target_names.len();
        &self.targets[r * k..(r + 1) * k]
    }
    /// Population standard deviation of every input column.
    pub fn input_std(&self) -> Vec<f64> {
        std_columns(&self.inputs, self.input_names.len())
    }
    /// Population standard deviation of every target column.
    pub fn target_std(&self) -> Vec<f64> {
        std_columns(&self.targets, self.target_names.len())
    }

    /// Checks that the variance of every column is a finite number (every learner
    /// normalises by it or scores against it): a value so large that its square
    /// overflows is an error naming the column and the row of its largest value.
    pub fn check_magnitudes(&self, path: &Path) -> Result<(), FitError> {
        for (names, v) in [
            (&self.input_names, &self.inputs),
            (&self.target_names, &self.targets),
        ] {
            let d = names.len();
            for (j, s) in std_columns(v, d).iter().enumerate() {
                if s.is_finite() {
                    continue;
                }
                let rows = v.len() / d.max(1);
                let r = (0..rows)
                    .max_by(|&a, &b| v[a * d + j].abs().total_cmp(&v[b * d + j].abs()))
                    .unwrap_or(0);
                return Err(data_err(
                    path,
                    format!(
                        "row {}, column `{}`: {:e} is too large (the column's variance \
                         overflows double precision)",
                        r + 1,
                        names[j],
                        v[r * d + j]
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Population standard deviation of every column of the row-major `v` with `d` columns.
pub(crate) fn std_columns(v: &[f64], d: usize) -> Vec<f64> {
    let n = v.len() / d.max(1);
    (0..d)
        .map(|j| {
            let mean = (0..n).map(|r| v[r * d + j]).sum::<f64>() / n as f64;
            ((0..n).map(|r| (v[r * d + j] - mean).powi(2)).sum::<f64>() / n as f64).sqrt()
        })
        .collect()
}

fn data_err(path: &Path, message: impl Into<String>) -> FitError {
    FitError::Data {
        path: path.display().to_string(),
        message: message.into(),
    }
}

impl Table {
    /// Reads a CSV file with a header row; every value must be a finite number.
    pub fn read(path: &Path) -> Result<Table, FitError> {
        let file = std::fs::File::open(path).map_err(|e| data_err(path, e.to_string()))?;
        Self::from_reader(file, path)
    }

    /// Parses CSV bytes as [`Table::read`] does; `source` names them in errors.
    pub fn parse(bytes: &[u8], source: &Path) -> Result<Table, FitError> {
        Self::from_reader(bytes, source)
    }

    fn from_reader(input: impl std::io::Read, path: &Path) -> Result<Table, FitError> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .comment(Some(b'#'))
            .from_reader(input);
        let names: Vec<String> = reader
            .headers()
            .map_err(|e| data_err(path, e.to_string()))?
            .iter()
            .map(|s| s.to_string())
            .collect();
        if names.is_empty() || names.iter().any(|n| n.is_empty()) {
            return Err(data_err(path, "the header must name every column"));
        }
        for (i, n) in names.iter().enumerate() {
            if names[..i].contains(n) {
                return Err(data_err(
                    path,
                    format!("column `{n}` appears twice in the header"),
                ));
            }
        }
        let mut values = Vec::new();
        for (r, record) in reader.records().enumerate() {
            let record = record.map_err(|e| data_err(path, e.to_string()))?;
            if record.len() != names.len() {
                return Err(data_err(
                    path,
                    format!(
                        "row {} has {} fields, the header has {}",
                        r + 1,
                        record.len(),
                        names.len()
                    ),
                ));
            }
            for (c, field) in record.iter().enumerate() {
                let v: f64 = field.parse().map_err(|_| {
                    data_err(
                        path,
                        format!(
                            "row {}, column `{}`: `{field}` is not a number",
                            r + 1,
                            names[c]
                        ),
                    )
                })?;
                if !v.is_finite() {
                    return Err(data_err(
                        path,
                        format!(
                            "row {}, column `{}`: `{field}` is not finite",
                            r + 1,
                            names[c]
                        ),
                    ));
                }
                values.push(v);
            }
        }
        if values.is_empty() {
            return Err(data_err(path, "no data rows"));
        }
        Ok(Table { names, values })
    }

    /// Rows.
    pub fn rows(&self) -> usize {
        self.values.len() / self.names.len()
    }

    fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// Splits into targets (named, or those starting with `y`) and inputs (the rest).
    pub fn split(&self, targets: Option<&[String]>, path: &Path) -> Result<Split, FitError> {
        let target_names: Vec<String> = match targets {
            Some(t) => {
                for name in t {
                    if self.index(name).is_none() {
                        return Err(data_err(
                            path,
                            format!("target column `{name}` is not in the header"),
                        ));
                    }
                }
                t.to_vec()
            }
            None => self
                .names
                .iter()
                .filter(|n| n.starts_with('y'))
                .cloned()
                .collect(),
        };
        if target_names.is_empty() {
            return Err(data_err(
                path,
                "no target columns (name them with --targets, or start their names with `y`)",
            ));
        }
        let input_names: Vec<String> = self
            .names
            .iter()
            .filter(|n| !target_names.contains(n))
            .cloned()
            .collect();
        if input_names.is_empty() {
            return Err(data_err(
                path,
                "no input columns left after taking the targets",
            ));
        }
        self.select(&input_names, &target_names, path)
    }

    /// Picks the named input and target columns (in that order).
    pub fn select(
        &self,
        inputs: &[String],
        targets: &[String],
        path: &Path,
    ) -> Result<Split, FitError> {
        let idx = |names: &[String]| -> Result<Vec<usize>, FitError> {
            names
                .iter()
                .map(|n| {
                    self.index(n)
                        .ok_or_else(|| data_err(path, format!("column `{n}` is missing")))
                })
                .collect()
        };
        let (ii, ti) = (idx(inputs)?, idx(targets)?);
        let d = self.names.len();
        let mut xin = Vec::with_capacity(self.rows() * ii.len());
        let mut yt = Vec::with_capacity(self.rows() * ti.len());
        for r in 0..self.rows() {
            xin.extend(ii.iter().map(|&c| self.values[r * d + c]));
            yt.extend(ti.iter().map(|&c| self.values[r * d + c]));
        }
        Ok(Split {
            input_names: inputs.to_vec(),
            target_names: targets.to_vec(),
            inputs: xin,
            targets: yt,
        })
    }
}
