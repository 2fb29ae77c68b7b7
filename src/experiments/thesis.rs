//! The thesis' own numbers, read from one data file: `experiments/thesis-tables.toml`
//! (embedded), every table of the thesis our experiments print beside theirs (Tables
//! 4.1-4.4, 5.1-5.2, 6.1-6.7), keyed by table id, row key and column.
//!
//! The file is parsed and validated once, on first use: every table has a unique id,
//! at least one column, unique column labels and row keys, and rows exactly as wide as
//! its columns; a cell is a finite number or the blank `"-"` (the thesis has none). The
//! file's header comment says where the numbers come from.
//!
//! ```
//! use invdyn::experiments::thesis;
//!
//! let t = thesis::table("4.1")?;
//! assert_eq!(t.columns()[0], "0.25 Hz [mm]");
//! assert_eq!(t.row("PD")?[0], Some(4.07)); // PD at 0.25 Hz, mm
//! assert_eq!(t.row("LWPR, 60s")?[2], None); // blank in the thesis
//! assert!(thesis::table("4.9").is_err());
//! # Ok::<(), invdyn::experiments::ExperimentError>(())
//! ```

use std::collections::HashSet;
use std::sync::OnceLock;

use serde::Deserialize;

use super::ExperimentError;

/// The embedded data file.
const TEXT: &str = include_str!("../../experiments/thesis-tables.toml");

/// Where errors say the numbers come from.
const FILE: &str = "experiments/thesis-tables.toml";

/// How a blank cell of the thesis is written in the file.
pub const BLANK: &str = "-";

/// One table of the thesis.
#[derive(Debug, Clone, PartialEq)]
pub struct ThesisTable {
    id: String,
    section: String,
    caption: String,
    columns: Vec<String>,
    rows: Vec<(String, Vec<Option<f64>>)>,
}

impl ThesisTable {
    /// The thesis' table number, e.g. `4.1`.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// Where the table is in the thesis, e.g. `4.3, Simulation I`.
    pub fn section(&self) -> &str {
        &self.section
    }

    /// The thesis' caption, written as our tables print captions (`Table N.M: ...`).
    pub fn caption(&self) -> &str {
        &self.caption
    }

    /// The column labels, as our tables label them (e.g. `0.25 Hz [mm]`).
    pub fn columns(&self) -> &[String] {
        &self.columns
    }

    /// The row keys, in the thesis' order.
    pub fn keys(&self) -> impl Iterator<Item = &str> {
        self.rows.iter().map(|(k, _)| k.as_str())
    }

    /// The row `key`'s cells, one per column (`None`: blank in the thesis), or `None`
    /// when the thesis has no such row (e.g. a row of ours it does not have).
    pub fn get(&self, key: &str) -> Option<&[Option<f64>]> {
        self.rows
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_slice())
    }

    /// The row `key`'s cells, one per column (`None`: blank in the thesis); an unknown
    /// key is an error naming it and listing the table's keys.
    pub fn row(&self, key: &str) -> Result<Vec<Option<f64>>, ExperimentError> {
        self.get(key).map(<[_]>::to_vec).ok_or_else(|| {
            ExperimentError::Config(format!(
                "thesis Table {} has no row `{key}` (rows: {})",
                self.id,
                self.keys().collect::<Vec<_>>().join(", ")
            ))
        })
    }
}

/// A cell as written in the file: a number or the blank.
#[derive(Deserialize)]
#[serde(untagged)]
enum RawCell {
    Number(f64),
    Text(String),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRow {
    key: String,
    values: Vec<RawCell>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTable {
    id: String,
    section: String,
    caption: String,
    columns: Vec<String>,
    rows: Vec<RawRow>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    table: Vec<RawTable>,
}

/// Parses and validates a tables file (the format of `experiments/thesis-tables.toml`).
pub fn parse(text: &str) -> Result<Vec<ThesisTable>, String> {
    let raw: RawFile = toml::from_str(text).map_err(|e| e.to_string())?;
    let mut ids = HashSet::new();
    let mut out = Vec::with_capacity(raw.table.len());
    for t in raw.table {
        let id = t.id.trim().to_string();
        if id.is_empty() {
            return Err("a table has an empty `id`".into());
        }
        if !ids.insert(id.clone()) {
            return Err(format!("table id `{id}` appears twice"));
        }
        if t.columns.is_empty() {
            return Err(format!("table {id}: `columns` is empty"));
        }
        let mut cols = HashSet::new();
        if let Some(c) = t.columns.iter().find(|c| !cols.insert(c.as_str())) {
            return Err(format!("table {id}: column `{c}` appears twice"));
        }
        let mut keys = HashSet::new();
        let mut rows = Vec::with_capacity(t.rows.len());
        for r in t.rows {
            if !keys.insert(r.key.clone()) {
                return Err(format!("table {id}: row `{}` appears twice", r.key));
            }
            if r.values.len() != t.columns.len() {
                return Err(format!(
                    "table {id}, row `{}`: {} values for {} columns ({})",
                    r.key,
                    r.values.len(),
                    t.columns.len(),
                    t.columns.join(", ")
                ));
            }
            let mut values = Vec::with_capacity(r.values.len());
            for (v, c) in r.values.into_iter().zip(&t.columns) {
                values.push(match v {
                    RawCell::Number(x) if x.is_finite() => Some(x),
                    RawCell::Number(x) => {
                        return Err(format!(
                            "table {id}, row `{}`, column `{c}`: {x} is not a finite number",
                            r.key
                        ));
                    }
                    RawCell::Text(s) if s == BLANK => None,
                    RawCell::Text(s) => {
                        return Err(format!(
                            "table {id}, row `{}`, column `{c}`: `{s}` is neither a number nor the blank \"{BLANK}\"",
                            r.key
                        ));
                    }
                });
            }
            rows.push((r.key, values));
        }
        out.push(ThesisTable {
            id,
            section: t.section,
            caption: t.caption,
            columns: t.columns,
            rows,
        });
    }
    Ok(out)
}

/// Every table of the shipped file, parsed once (or why the file is invalid).
fn all() -> Result<&'static [ThesisTable], ExperimentError> {
    static TABLES: OnceLock<Result<Vec<ThesisTable>, String>> = OnceLock::new();
    match TABLES.get_or_init(|| parse(TEXT)) {
        Ok(t) => Ok(t),
        Err(e) => Err(ExperimentError::Config(format!("{FILE}: {e}"))),
    }
}

/// The thesis' table `id` (e.g. `4.1`); an unknown id is an error naming it and listing
/// the tables there are.
pub fn table(id: &str) -> Result<&'static ThesisTable, ExperimentError> {
    let tables = all()?;
    tables.iter().find(|t| t.id == id).ok_or_else(|| {
        ExperimentError::Config(format!(
            "{FILE} has no thesis Table {id} (tables: {})",
            tables
                .iter()
                .map(|t| t.id.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        parse(text).unwrap_err()
    }

    #[test]
    fn the_shipped_file_parses_and_every_row_is_as_wide_as_its_table() {
        let tables = parse(TEXT).unwrap();
        let ids: Vec<&str> = tables.iter().map(|t| t.id()).collect();
        assert_eq!(
            ids,
            [
                "4.1", "4.2", "4.3", "4.4", "5.1", "5.2", "6.1", "6.2", "6.3", "6.4", "6.5", "6.6",
                "6.7"
            ]
        );
        for t in &tables {
            assert!(t.caption().starts_with(&format!("Table {}: ", t.id())));
            assert!(!t.section().is_empty());
            assert!(t.keys().count() >= 2, "table {}", t.id());
            for k in t.keys() {
                let r = t.row(k).unwrap();
                assert_eq!(r.len(), t.columns().len(), "table {} row {k}", t.id());
                assert!(r.iter().flatten().all(|v| v.is_finite() && *v > 0.0));
            }
        }
        // The lookups read the same parse.
        assert_eq!(table("6.7").unwrap(), &tables[12]);
    }

    #[test]
    fn spot_values_are_the_thesis() {
        // Table 4.1, PD at 0.25 Hz: 4.07 mm, 0.89 deg; LWPR 60 s was not run at 0.3 Hz.
        let t = table("4.1").unwrap();
        assert_eq!(t.columns()[0], "0.25 Hz [mm]");
        assert_eq!(
            t.row("PD").unwrap(),
            [Some(4.07), Some(0.89), Some(5.54), Some(2.89)]
        );
        assert_eq!(
            t.row("LWPR, 60s").unwrap(),
            [Some(2.71), Some(1.31), None, None]
        );
        // Table 4.4, ACT with partial friction: printed "2.0" and "2.1".
        assert_eq!(
            table("4.4")
                .unwrap()
                .row("ACT, partial friction, 40s")
                .unwrap()[..3],
            [Some(2.0), Some(0.40), Some(2.1)]
        );
        // Table 5.2, SPGP initial joint 2 and the average.
        let r = table("5.2").unwrap().row("SPGP, Initial").unwrap();
        assert_eq!((r[1], r[6]), (Some(6.66), Some(2.15)));
        // Table 6.1 CT average; Table 6.5 80 % final z; Table 6.6 gravity initial y.
        assert_eq!(table("6.1").unwrap().row("CT").unwrap()[3], Some(1.55));
        assert_eq!(
            table("6.5").unwrap().row("80% Final").unwrap()[2],
            Some(0.30)
        );
        assert_eq!(
            table("6.6").unwrap().row("Grav Initial").unwrap()[1],
            Some(29.95)
        );
        assert_eq!(
            table("6.3").unwrap().caption(),
            "Table 6.3: (*SIM*) SOGP Initialization - Task Space Error"
        );
    }

    #[test]
    fn unknown_tables_and_rows_are_errors_listing_what_exists() {
        let e = table("4.9").unwrap_err().to_string();
        assert!(e.contains("no thesis Table 4.9"), "{e}");
        assert!(e.contains("4.1, 4.2"), "{e}");
        let t = table("6.2").unwrap();
        let e = t.row("RBD Middle").unwrap_err().to_string();
        assert!(e.contains("Table 6.2 has no row `RBD Middle`"), "{e}");
        assert!(e.contains("RBD Initial, RBD Final, Grav Initial"), "{e}");
        assert_eq!(t.get("RBD Middle"), None);
        assert_eq!(t.get("MB Final").map(<[_]>::len), Some(4));
    }

    #[test]
    fn bad_files_are_refused() {
        let one = |rows: &str| {
            format!(
                "[[table]]\nid = \"9.1\"\nsection = \"9\"\ncaption = \"Table 9.1: x\"\ncolumns = [\"a\", \"b\"]\nrows = [{rows}]\n"
            )
        };
        assert!(parse(&one(r#"{ key = "A", values = [1.0, "-"] }"#)).is_ok());
        let e = err(&one(r#"{ key = "A", values = [1.0] }"#));
        assert!(e.contains("row `A`: 1 values for 2 columns"), "{e}");
        let e = err(&one(r#"{ key = "A", values = [1.0, "/"] }"#));
        assert!(e.contains("`/` is neither a number nor the blank"), "{e}");
        let e = err(&one(r#"{ key = "A", values = [1.0, nan] }"#));
        assert!(e.contains("column `b`: NaN is not a finite number"), "{e}");
        let e = err(&one(r#"{ key = "A", values = [inf, 1.0] }"#));
        assert!(e.contains("not a finite number"), "{e}");
        let e = err(&one(
            r#"{ key = "A", values = [1.0, 2.0] }, { key = "A", values = [1.0, 2.0] }"#,
        ));
        assert!(e.contains("row `A` appears twice"), "{e}");
        let twice = format!("{}{}", one(""), one(""));
        assert!(err(&twice).contains("table id `9.1` appears twice"));
        let e = err(&one("").replace("[\"a\", \"b\"]", "[\"a\", \"a\"]"));
        assert!(e.contains("column `a` appears twice"), "{e}");
        let e = err(&one("").replace("section", "sektion"));
        assert!(e.contains("sektion"), "{e}");
    }
}
