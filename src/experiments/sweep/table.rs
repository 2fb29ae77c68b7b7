//! The results table of a sweep: one row per (sample, controller), in named, typed
//! columns, written to Parquet and CSV (atomically) and read back to resume a sweep, and
//! an append-only journal of finished rows that survives a crash.
//!
//! Three column types are enough for a sweep's results: integers (sample index, seed),
//! floats with nulls (a metric of a failed run is null) and text (controller, status).
//! The table never holds NaN or an infinity: [`ResultTable::push_row`] and every reader
//! refuse one, naming the column and the row. Rows are numbered from 0.
//!
//! # Files
//!
//! * Parquet ([`ResultTable::write_parquet`]): a flat schema of `required int64`,
//!   `optional double` (nulls as definition level 0) and `required binary (STRING)`
//!   columns, Snappy-compressed, row groups of at most [`ROW_GROUP_ROWS`] rows. Any
//!   Parquet reader (pyarrow, pandas, polars, DuckDB) reads it as `int64`, `double` with
//!   nulls and `string`.
//! * CSV ([`ResultTable::write_csv`]): a header of the column names, then one record per
//!   row; a null float is an empty field; floats are printed as the shortest decimal that
//!   parses back to the same bits (Rust's `{:?}`, e.g. `0.1`, `3.0`, `1e-300`), so
//!   [`ResultTable::read_csv`] gives back the same table.
//! * Journal ([`Journal`]): one JSON object per row and line, appended, flushed and
//!   synced to disk per [`Journal::append`]; a torn last line (a crash while appending)
//!   is ignored by [`Journal::read`] and cut off by [`Journal::open`].
//!
//! Parquet and CSV files are written under a temporary name and renamed when complete
//! ([`crate::atomic`]), so an interrupted write leaves the previous file (or none).

use std::collections::HashSet;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use parquet::basic::{Compression, ConvertedType, LogicalType, Repetition, Type as PhysicalType};
use parquet::column::reader::ColumnReader;
use parquet::column::writer::ColumnWriter;
use parquet::data_type::ByteArray;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use parquet::file::reader::{FileReader, RowGroupReader};
use parquet::file::serialized_reader::SerializedFileReader;
use parquet::file::writer::SerializedFileWriter;
use parquet::schema::types::Type;

use crate::atomic::TempFile;
use crate::experiments::ExperimentError;

/// At most this many columns in a table.
pub const MAX_COLUMNS: usize = 1024;
/// At most this many rows in a table (and in a file read back).
pub const MAX_ROWS: usize = 10_000_000;
/// A column name has at most this many bytes.
pub const MAX_NAME_BYTES: usize = 256;
/// A text cell has at most this many bytes.
pub const MAX_TEXT_BYTES: usize = 65_536;
/// Rows per Parquet row group.
pub const ROW_GROUP_ROWS: usize = 1 << 20;

/// What can go wrong with a results table or its files.
#[derive(Debug, thiserror::Error)]
pub enum TableError {
    /// The schema is invalid (empty, a bad or repeated name, too many columns), or two
    /// tables (or a table and a file) have different schemas.
    #[error("results table schema: {0}")]
    Schema(String),
    /// A row has the wrong number of values.
    #[error("results table, row {row}: {got} values for {want} columns")]
    Arity {
        /// The row (from 0).
        row: usize,
        /// Values given.
        got: usize,
        /// Columns of the schema.
        want: usize,
    },
    /// A cell is refused: wrong type, not finite, too long, missing.
    #[error("results table, column `{column}`, row {row}: {message}")]
    Cell {
        /// The column's name.
        column: String,
        /// The row (from 0).
        row: usize,
        /// What is wrong.
        message: String,
    },
    /// The table would exceed [`MAX_ROWS`].
    #[error("results table: more than {max} rows", max = MAX_ROWS)]
    TooManyRows,
    /// A file could not be read or written, or is not what this module writes.
    #[error("{}: {message}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl TableError {
    fn file(path: &Path, message: impl std::fmt::Display) -> Self {
        Self::File {
            path: path.to_path_buf(),
            message: message.to_string(),
        }
    }
    fn cell(column: &str, row: usize, message: impl Into<String>) -> Self {
        Self::Cell {
            column: column.to_string(),
            row,
            message: message.into(),
        }
    }
}

impl From<TableError> for ExperimentError {
    fn from(e: TableError) -> Self {
        Self::Failed {
            part: "results",
            message: e.to_string(),
        }
    }
}

/// The type of a column.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColumnType {
    /// 64-bit signed integers, never null.
    Int,
    /// Finite 64-bit floats or null.
    Float,
    /// UTF-8 text, never null (may be empty).
    Text,
}

impl ColumnType {
    /// `int`, `float` or `text`.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Int => "int",
            Self::Float => "float",
            Self::Text => "text",
        }
    }
}

/// The values of one column.
#[derive(Debug, Clone, PartialEq)]
pub enum ColumnData {
    /// Integers.
    Int(Vec<i64>),
    /// Floats; `None` is null (e.g. a metric of a failed run). Every `Some` is finite.
    Float(Vec<Option<f64>>),
    /// Text.
    Text(Vec<String>),
}

impl ColumnData {
    fn empty(ty: ColumnType) -> Self {
        match ty {
            ColumnType::Int => Self::Int(Vec::new()),
            ColumnType::Float => Self::Float(Vec::new()),
            ColumnType::Text => Self::Text(Vec::new()),
        }
    }

    /// The column's type.
    pub fn column_type(&self) -> ColumnType {
        match self {
            Self::Int(_) => ColumnType::Int,
            Self::Float(_) => ColumnType::Float,
            Self::Text(_) => ColumnType::Text,
        }
    }

    /// Number of values.
    pub fn len(&self) -> usize {
        match self {
            Self::Int(v) => v.len(),
            Self::Float(v) => v.len(),
            Self::Text(v) => v.len(),
        }
    }

    /// Whether the column has no values.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The value at `row`.
    pub fn get(&self, row: usize) -> Option<Value> {
        match self {
            Self::Int(v) => v.get(row).map(|&x| Value::Int(x)),
            Self::Float(v) => v.get(row).map(|&x| Value::Float(x)),
            Self::Text(v) => v.get(row).map(|x| Value::Text(x.clone())),
        }
    }

    fn permute(&mut self, order: &[usize]) {
        match self {
            Self::Int(v) => *v = order.iter().map(|&i| v[i]).collect(),
            Self::Float(v) => *v = order.iter().map(|&i| v[i]).collect(),
            Self::Text(v) => *v = order.iter().map(|&i| std::mem::take(&mut v[i])).collect(),
        }
    }
}

/// A named, typed column.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// The column's name (unique in its table).
    pub name: String,
    /// Its values.
    pub data: ColumnData,
}

impl Column {
    /// The integers, if an int column.
    pub fn as_int(&self) -> Option<&[i64]> {
        match &self.data {
            ColumnData::Int(v) => Some(v),
            _ => None,
        }
    }
    /// The floats (with nulls), if a float column.
    pub fn as_float(&self) -> Option<&[Option<f64>]> {
        match &self.data {
            ColumnData::Float(v) => Some(v),
            _ => None,
        }
    }
    /// The texts, if a text column.
    pub fn as_text(&self) -> Option<&[String]> {
        match &self.data {
            ColumnData::Text(v) => Some(v),
            _ => None,
        }
    }
}

/// One cell of a row given to [`ResultTable::push_row`].
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// An integer.
    Int(i64),
    /// A float or null (`None`); a `Some` must be finite.
    Float(Option<f64>),
    /// A text.
    Text(String),
}

impl Value {
    fn column_type(&self) -> ColumnType {
        match self {
            Self::Int(_) => ColumnType::Int,
            Self::Float(_) => ColumnType::Float,
            Self::Text(_) => ColumnType::Text,
        }
    }
}

/// A table's schema: column names and types, in order.
pub type Schema = Vec<(String, ColumnType)>;

/// A columnar table of a sweep's results, one row per (sample, controller).
///
/// Invariants (kept by every constructor and method): at least one column, at most
/// [`MAX_COLUMNS`]; names unique, non-empty, at most [`MAX_NAME_BYTES`] bytes, without
/// control characters or surrounding white space; all columns of one length, at most
/// [`MAX_ROWS`]; floats finite or null; texts at most [`MAX_TEXT_BYTES`] bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultTable {
    columns: Vec<Column>,
}

fn check_name(name: &str) -> Result<(), TableError> {
    let bad = |why: &str| Err(TableError::Schema(format!("column name {name:?}: {why}")));
    if name.is_empty() {
        return bad("empty");
    }
    if name.len() > MAX_NAME_BYTES {
        return bad(&format!("longer than {MAX_NAME_BYTES} bytes"));
    }
    if name.chars().any(char::is_control) {
        return bad("contains a control character");
    }
    if name.trim() != name {
        return bad("starts or ends with white space");
    }
    Ok(())
}

fn check_float(column: &str, row: usize, v: Option<f64>) -> Result<Option<f64>, TableError> {
    match v {
        Some(x) if !x.is_finite() => Err(TableError::cell(
            column,
            row,
            format!("the value is {x}, not a finite number (a failed run's metric is null)"),
        )),
        _ => Ok(v),
    }
}

fn check_text(column: &str, row: usize, s: &str) -> Result<(), TableError> {
    if s.len() > MAX_TEXT_BYTES {
        return Err(TableError::cell(
            column,
            row,
            format!("text of {} bytes, more than {MAX_TEXT_BYTES}", s.len()),
        ));
    }
    Ok(())
}

impl ResultTable {
    /// An empty table with these columns (names unique and valid, at least one column).
    pub fn new(schema: Schema) -> Result<Self, TableError> {
        if schema.is_empty() {
            return Err(TableError::Schema("no columns".into()));
        }
        if schema.len() > MAX_COLUMNS {
            return Err(TableError::Schema(format!(
                "{} columns, more than {MAX_COLUMNS}",
                schema.len()
            )));
        }
        let mut seen = HashSet::new();
        for (name, _) in &schema {
            check_name(name)?;
            if !seen.insert(name.as_str()) {
                return Err(TableError::Schema(format!("column `{name}` appears twice")));
            }
        }
        Ok(Self {
            columns: schema
                .into_iter()
                .map(|(name, ty)| Column {
                    name,
                    data: ColumnData::empty(ty),
                })
                .collect(),
        })
    }

    /// The schema: column names and types, in order.
    pub fn schema(&self) -> Schema {
        self.columns
            .iter()
            .map(|c| (c.name.clone(), c.data.column_type()))
            .collect()
    }

    /// Checks that the table has exactly this schema (e.g. a file read back to resume a
    /// sweep against the sweep's own), naming the first difference.
    pub fn expect_schema(&self, schema: &[(String, ColumnType)]) -> Result<(), TableError> {
        let have = self.schema();
        let show = |s: &[(String, ColumnType)]| {
            s.iter()
                .map(|(n, t)| format!("{n}: {}", t.as_str()))
                .collect::<Vec<_>>()
                .join(", ")
        };
        if have.as_slice() != schema {
            return Err(TableError::Schema(format!(
                "the columns are ({}), expected ({})",
                show(&have),
                show(schema)
            )));
        }
        Ok(())
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.columns[0].data.len()
    }

    /// Whether the table has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The columns, in schema order.
    pub fn columns(&self) -> &[Column] {
        &self.columns
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns.iter().find(|c| c.name == name)
    }

    /// The values of row `row`, in schema order.
    pub fn row(&self, row: usize) -> Option<Vec<Value>> {
        self.columns.iter().map(|c| c.data.get(row)).collect()
    }

    /// Appends one row: one value per column, of the column's type, floats finite or
    /// null. On error the table is unchanged.
    pub fn push_row(&mut self, values: &[Value]) -> Result<(), TableError> {
        let row = self.len();
        if values.len() != self.columns.len() {
            return Err(TableError::Arity {
                row,
                got: values.len(),
                want: self.columns.len(),
            });
        }
        if row >= MAX_ROWS {
            return Err(TableError::TooManyRows);
        }
        for (c, v) in self.columns.iter().zip(values) {
            let want = c.data.column_type();
            if v.column_type() != want {
                return Err(TableError::cell(
                    &c.name,
                    row,
                    format!(
                        "a {} value in a {} column",
                        v.column_type().as_str(),
                        want.as_str()
                    ),
                ));
            }
            match v {
                Value::Float(x) => {
                    check_float(&c.name, row, *x)?;
                }
                Value::Text(s) => check_text(&c.name, row, s)?,
                Value::Int(_) => {}
            }
        }
        for (c, v) in self.columns.iter_mut().zip(values) {
            match (&mut c.data, v) {
                (ColumnData::Int(d), Value::Int(x)) => d.push(*x),
                (ColumnData::Float(d), Value::Float(x)) => d.push(*x),
                (ColumnData::Text(d), Value::Text(x)) => d.push(x.clone()),
                _ => unreachable!("types checked above"),
            }
        }
        Ok(())
    }

    /// Appends the rows of `other`, which must have the same schema.
    pub fn extend(&mut self, other: &ResultTable) -> Result<(), TableError> {
        other.expect_schema(&self.schema())?;
        if self.len() + other.len() > MAX_ROWS {
            return Err(TableError::TooManyRows);
        }
        for (a, b) in self.columns.iter_mut().zip(&other.columns) {
            match (&mut a.data, &b.data) {
                (ColumnData::Int(a), ColumnData::Int(b)) => a.extend_from_slice(b),
                (ColumnData::Float(a), ColumnData::Float(b)) => a.extend_from_slice(b),
                (ColumnData::Text(a), ColumnData::Text(b)) => a.extend_from_slice(b),
                _ => unreachable!("schemas checked above"),
            }
        }
        Ok(())
    }

    /// Sorts the rows by the int column `int_col`, then by the text column `text_col`
    /// (byte order), keeping the order of equal rows: the (sample, controller) order.
    pub fn sort_by_int_then_text(
        &mut self,
        int_col: &str,
        text_col: &str,
    ) -> Result<(), TableError> {
        let get = |name: &str, want: ColumnType| {
            let c = self
                .column(name)
                .ok_or_else(|| TableError::Schema(format!("no column `{name}`")))?;
            if c.data.column_type() != want {
                return Err(TableError::Schema(format!(
                    "column `{name}` is a {} column, not {}",
                    c.data.column_type().as_str(),
                    want.as_str()
                )));
            }
            Ok(c)
        };
        let ints = get(int_col, ColumnType::Int)?.as_int().unwrap_or_default();
        let texts = get(text_col, ColumnType::Text)?
            .as_text()
            .unwrap_or_default();
        let mut order: Vec<usize> = (0..self.len()).collect();
        order.sort_by(|&a, &b| ints[a].cmp(&ints[b]).then_with(|| texts[a].cmp(&texts[b])));
        for c in &mut self.columns {
            c.data.permute(&order);
        }
        Ok(())
    }

    // ---------------------------------------------------------------- Parquet

    fn parquet_schema(&self) -> Result<Arc<Type>, parquet::errors::ParquetError> {
        let fields = self
            .columns
            .iter()
            .map(|c| {
                let b = match c.data {
                    ColumnData::Int(_) => {
                        Type::primitive_type_builder(&c.name, PhysicalType::INT64)
                            .with_repetition(Repetition::REQUIRED)
                    }
                    ColumnData::Float(_) => {
                        Type::primitive_type_builder(&c.name, PhysicalType::DOUBLE)
                            .with_repetition(Repetition::OPTIONAL)
                    }
                    ColumnData::Text(_) => {
                        Type::primitive_type_builder(&c.name, PhysicalType::BYTE_ARRAY)
                            .with_repetition(Repetition::REQUIRED)
                            .with_logical_type(Some(LogicalType::String))
                    }
                };
                b.build().map(Arc::new)
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Arc::new(
            Type::group_type_builder("invdyn_sweep")
                .with_fields(fields)
                .build()?,
        ))
    }

    fn write_parquet_to(&self, file: File) -> Result<File, parquet::errors::ParquetError> {
        let props = WriterProperties::builder()
            .set_compression(Compression::SNAPPY)
            .set_max_row_group_row_count(Some(ROW_GROUP_ROWS))
            .set_key_value_metadata(Some(vec![KeyValue::new(
                "invdyn".to_string(),
                crate::VERSION_LINE.to_string(),
            )]))
            .build();
        let mut w = SerializedFileWriter::new(file, self.parquet_schema()?, Arc::new(props))?;
        let n = self.len();
        // A file of zero rows still has its (empty) row group, so that readers see the
        // columns' types.
        let mut start = 0;
        loop {
            let end = (start + ROW_GROUP_ROWS).min(n);
            let mut rg = w.next_row_group()?;
            let mut cols = self.columns.iter();
            while let Some(mut cw) = rg.next_column()? {
                let col = cols.next().expect("one writer per column");
                match (cw.untyped(), &col.data) {
                    (ColumnWriter::Int64ColumnWriter(t), ColumnData::Int(v)) => {
                        t.write_batch(&v[start..end], None, None)?;
                    }
                    (ColumnWriter::DoubleColumnWriter(t), ColumnData::Float(v)) => {
                        let part = &v[start..end];
                        let values: Vec<f64> = part.iter().flatten().copied().collect();
                        let def: Vec<i16> = part.iter().map(|x| i16::from(x.is_some())).collect();
                        t.write_batch(&values, Some(&def), None)?;
                    }
                    (ColumnWriter::ByteArrayColumnWriter(t), ColumnData::Text(v)) => {
                        let values: Vec<ByteArray> = v[start..end]
                            .iter()
                            .map(|s| ByteArray::from(s.as_bytes().to_vec()))
                            .collect();
                        t.write_batch(&values, None, None)?;
                    }
                    _ => unreachable!("the writer follows our schema"),
                }
                cw.close()?;
            }
            rg.close()?;
            start = end;
            if start >= n {
                break;
            }
        }
        w.into_inner()
    }

    /// Writes the table to a Parquet file at `path`, atomically (a temporary file beside
    /// it, synced, then renamed).
    pub fn write_parquet(&self, path: &Path) -> Result<(), TableError> {
        let tmp = TempFile::new(path);
        let file = File::create(tmp.path()).map_err(|e| TableError::file(path, e))?;
        let file = self
            .write_parquet_to(file)
            .map_err(|e| TableError::file(path, e))?;
        file.sync_all().map_err(|e| TableError::file(path, e))?;
        drop(file);
        tmp.commit().map_err(|e| TableError::file(path, e))?;
        Ok(())
    }

    /// Reads a Parquet file written by [`ResultTable::write_parquet`] (a flat schema of
    /// required int64, optional double and required string columns; anything else is
    /// refused, naming the column). Compare its schema with [`ResultTable::expect_schema`].
    pub fn read_parquet(path: &Path) -> Result<ResultTable, TableError> {
        let err = |e: &dyn std::fmt::Display| TableError::file(path, e);
        let file = File::open(path).map_err(|e| err(&e))?;
        let reader = SerializedFileReader::new(file).map_err(|e| err(&e))?;
        let meta = reader.metadata();
        let descr = meta.file_metadata().schema_descr();
        let mut schema = Schema::new();
        for i in 0..descr.num_columns() {
            let c = descr.column(i);
            let name = c.name().to_string();
            let bad = |what: &str| err(&format!("column `{name}`: {what}"));
            if c.path().parts().len() != 1 || c.max_rep_level() != 0 {
                return Err(bad("nested or repeated, not a column of a results table"));
            }
            let required = c.max_def_level() == 0;
            let ty = match (c.physical_type(), required) {
                (PhysicalType::INT64, true) => ColumnType::Int,
                (PhysicalType::DOUBLE, false) => ColumnType::Float,
                (PhysicalType::BYTE_ARRAY, true)
                    if matches!(c.logical_type_ref(), Some(LogicalType::String))
                        || c.converted_type() == ConvertedType::UTF8 =>
                {
                    ColumnType::Text
                }
                (t, _) => {
                    return Err(bad(&format!(
                        "{} {t}, not required int64, optional double or required string",
                        if required { "required" } else { "optional" }
                    )));
                }
            };
            schema.push((name, ty));
        }
        let mut table = ResultTable::new(schema).map_err(|e| err(&e))?;
        let total = meta.file_metadata().num_rows();
        if total < 0 || total as u64 > MAX_ROWS as u64 {
            return Err(err(&format!("{total} rows, more than {MAX_ROWS}")));
        }
        for g in 0..reader.num_row_groups() {
            let rg = reader.get_row_group(g).map_err(|e| err(&e))?;
            let rows = usize::try_from(rg.metadata().num_rows())
                .map_err(|_| err(&format!("row group {g}: a negative row count")))?;
            let first_row = table.len();
            if first_row + rows > MAX_ROWS {
                return Err(err(&format!("more than {MAX_ROWS} rows")));
            }
            for (i, col) in table.columns.iter_mut().enumerate() {
                read_parquet_column(&*rg, i, rows, first_row, col).map_err(|e| err(&e))?;
            }
        }
        if table.len() as i64 != total {
            return Err(err(&format!(
                "the footer says {total} rows, the row groups hold {}",
                table.len()
            )));
        }
        Ok(table)
    }

    // ---------------------------------------------------------------- CSV

    /// Writes the table to a CSV file at `path`, atomically: a header of the column
    /// names, then one record per row (null floats empty, floats shortest round-trip).
    pub fn write_csv(&self, path: &Path) -> Result<(), TableError> {
        crate::atomic::write_with(path, |w| {
            let mut csv = csv::Writer::from_writer(w);
            csv.write_record(self.columns.iter().map(|c| c.name.as_str()))?;
            let mut record: Vec<String> = Vec::with_capacity(self.columns.len());
            for r in 0..self.len() {
                record.clear();
                for c in &self.columns {
                    record.push(match &c.data {
                        ColumnData::Int(v) => v[r].to_string(),
                        ColumnData::Float(v) => v[r].map_or(String::new(), |x| format!("{x:?}")),
                        ColumnData::Text(v) => v[r].clone(),
                    });
                }
                csv.write_record(&record)?;
            }
            csv.flush()
        })
        .map_err(|e| TableError::file(path, e))
    }

    /// Reads a CSV file written by [`ResultTable::write_csv`]: its header must be the
    /// names of `schema`, in order (CSV does not record the types, so the caller gives
    /// them). An empty float field is null; an int field must be an integer; a float
    /// field a finite number.
    pub fn read_csv(path: &Path, schema: Schema) -> Result<ResultTable, TableError> {
        let err = |e: &dyn std::fmt::Display| TableError::file(path, e);
        let mut table = ResultTable::new(schema).map_err(|e| err(&e))?;
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(true)
            .from_path(path)
            .map_err(|e| err(&e))?;
        let header = rdr.headers().map_err(|e| err(&e))?.clone();
        let names: Vec<&str> = table.columns.iter().map(|c| c.name.as_str()).collect();
        if header.iter().ne(names.iter().copied()) {
            return Err(err(&format!(
                "the header is `{}`, expected `{}`",
                header.iter().collect::<Vec<_>>().join(","),
                names.join(",")
            )));
        }
        let mut values = Vec::with_capacity(table.columns.len());
        for (row, rec) in rdr.records().enumerate() {
            let rec = rec.map_err(|e| err(&e))?;
            values.clear();
            for (c, field) in table.columns.iter().zip(rec.iter()) {
                let bad = |what: &str| TableError::cell(&c.name, row, what);
                values.push(match c.data.column_type() {
                    ColumnType::Int => Value::Int(
                        field
                            .parse()
                            .map_err(|_| bad(&format!("`{field}` is not an integer")))?,
                    ),
                    ColumnType::Float if field.is_empty() => Value::Float(None),
                    ColumnType::Float => Value::Float(Some(
                        field
                            .parse()
                            .map_err(|_| bad(&format!("`{field}` is not a number")))?,
                    )),
                    ColumnType::Text => Value::Text(field.to_string()),
                });
            }
            table.push_row(&values).map_err(|e| err(&e))?;
        }
        Ok(table)
    }
}

/// Reads column `i` of one row group (`rows` rows, starting at table row `first_row`)
/// onto the end of `col`.
fn read_parquet_column(
    rg: &dyn RowGroupReader,
    i: usize,
    rows: usize,
    first_row: usize,
    col: &mut Column,
) -> Result<(), String> {
    let reader = rg.get_column_reader(i).map_err(|e| e.to_string())?;
    let short = |got: usize| format!("column `{}`: {got} values for {rows} rows", col.name);
    match (reader, &mut col.data) {
        (ColumnReader::Int64ColumnReader(mut r), ColumnData::Int(out)) => {
            let mut values = Vec::with_capacity(rows);
            let (n, _, _) = r
                .read_records(rows, None, None, &mut values)
                .map_err(|e| e.to_string())?;
            if n != rows || values.len() != rows {
                return Err(short(values.len()));
            }
            out.extend_from_slice(&values);
        }
        (ColumnReader::DoubleColumnReader(mut r), ColumnData::Float(out)) => {
            let mut values = Vec::with_capacity(rows);
            let mut def = Vec::with_capacity(rows);
            let (n, _, _) = r
                .read_records(rows, Some(&mut def), None, &mut values)
                .map_err(|e| e.to_string())?;
            if n != rows || def.len() != rows {
                return Err(short(def.len()));
            }
            if def.iter().filter(|&&d| d == 1).count() != values.len() {
                return Err(format!(
                    "column `{}`: definition levels and values disagree",
                    col.name
                ));
            }
            let mut it = values.into_iter();
            for (k, d) in def.into_iter().enumerate() {
                let v = if d == 1 { it.next() } else { None };
                check_float(&col.name, first_row + k, v).map_err(|e| e.to_string())?;
                out.push(v);
            }
        }
        (ColumnReader::ByteArrayColumnReader(mut r), ColumnData::Text(out)) => {
            let mut values: Vec<ByteArray> = Vec::with_capacity(rows);
            let (n, _, _) = r
                .read_records(rows, None, None, &mut values)
                .map_err(|e| e.to_string())?;
            if n != rows || values.len() != rows {
                return Err(short(values.len()));
            }
            for (k, b) in values.into_iter().enumerate() {
                let s = std::str::from_utf8(b.data()).map_err(|_| {
                    format!("column `{}`, row {}: not UTF-8", col.name, first_row + k)
                })?;
                check_text(&col.name, first_row + k, s).map_err(|e| e.to_string())?;
                out.push(s.to_string());
            }
        }
        _ => return Err(format!("column `{}`: unexpected reader type", col.name)),
    }
    Ok(())
}

// -------------------------------------------------------------------- Journal

/// An append-only, crash-safe journal of finished rows, for resuming a sweep: one JSON
/// object per row and line (`{"column": value, ...}`, null floats as `null`), each
/// [`Journal::append`] written whole, flushed and synced to disk before it returns. A
/// crash in the middle of an append leaves at most a torn last line, which
/// [`Journal::read`] ignores and [`Journal::open`] cuts off; the complete lines before it
/// (rows of the same append included) are kept.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: File,
    schema: Schema,
    rows: usize,
}

/// Parses the complete lines of a journal's bytes; returns the table and the length of
/// the complete part (everything up to and including the last newline).
fn parse_journal(
    path: &Path,
    bytes: &[u8],
    schema: Schema,
) -> Result<(ResultTable, usize), TableError> {
    let mut table = ResultTable::new(schema)?;
    let complete = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
    let mut values = Vec::with_capacity(table.columns.len());
    for (k, line) in bytes[..complete]
        .split_inclusive(|&b| b == b'\n')
        .enumerate()
    {
        let line = &line[..line.len() - 1];
        let at = |what: String| TableError::file(path, format!("line {}: {what}", k + 1));
        let obj: serde_json::Map<String, serde_json::Value> =
            serde_json::from_slice(line).map_err(|e| at(e.to_string()))?;
        if obj.len() != table.columns.len() {
            return Err(at(format!(
                "{} fields for {} columns",
                obj.len(),
                table.columns.len()
            )));
        }
        values.clear();
        for c in &table.columns {
            let v = obj
                .get(&c.name)
                .ok_or_else(|| at(format!("no field `{}`", c.name)))?;
            let bad = || {
                at(format!(
                    "field `{}`: {v} is not a {}",
                    c.name,
                    c.data.column_type().as_str()
                ))
            };
            values.push(match c.data.column_type() {
                ColumnType::Int => Value::Int(v.as_i64().ok_or_else(bad)?),
                ColumnType::Float if v.is_null() => Value::Float(None),
                ColumnType::Float => Value::Float(Some(v.as_f64().ok_or_else(bad)?)),
                ColumnType::Text => Value::Text(v.as_str().ok_or_else(bad)?.to_string()),
            });
        }
        table.push_row(&values).map_err(|e| at(e.to_string()))?;
    }
    Ok((table, complete))
}

impl Journal {
    /// Opens the journal at `path` for appending rows of `schema`, creating it if
    /// missing. An existing journal is checked whole (every complete line a row of
    /// `schema`) and a torn last line is cut off, so that appends start on a fresh line.
    pub fn open(path: &Path, schema: Schema) -> Result<Journal, TableError> {
        let existed = path.exists();
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(|e| TableError::file(path, e))?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes)
            .map_err(|e| TableError::file(path, e))?;
        let (table, complete) = parse_journal(path, &bytes, schema.clone())?;
        if complete != bytes.len() {
            file.set_len(complete as u64)
                .and_then(|()| file.sync_all())
                .map_err(|e| TableError::file(path, e))?;
        }
        file.seek(SeekFrom::Start(complete as u64))
            .map_err(|e| TableError::file(path, e))?;
        if !existed {
            // Make the new file's name durable too.
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty())
                && let Ok(d) = File::open(dir)
            {
                let _ = d.sync_all();
            }
        }
        Ok(Journal {
            path: path.to_path_buf(),
            file,
            schema,
            rows: table.len(),
        })
    }

    /// Rows in the journal (those there when opened plus those appended).
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The journal's file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends the rows of `rows` (same schema as the journal), one line each, in one
    /// write, then flushes and syncs the file.
    pub fn append(&mut self, rows: &ResultTable) -> Result<(), TableError> {
        rows.expect_schema(&self.schema)?;
        if self.rows + rows.len() > MAX_ROWS {
            return Err(TableError::TooManyRows);
        }
        let mut buf = Vec::new();
        for r in 0..rows.len() {
            let mut obj = serde_json::Map::with_capacity(rows.columns.len());
            for c in &rows.columns {
                let v = match &c.data {
                    ColumnData::Int(v) => serde_json::Value::from(v[r]),
                    ColumnData::Float(v) => {
                        v[r].map_or(serde_json::Value::Null, serde_json::Value::from)
                    }
                    ColumnData::Text(v) => serde_json::Value::from(v[r].as_str()),
                };
                obj.insert(c.name.clone(), v);
            }
            serde_json::to_writer(&mut buf, &obj).map_err(|e| TableError::file(&self.path, e))?;
            buf.push(b'\n');
        }
        self.file
            .write_all(&buf)
            .and_then(|()| self.file.flush())
            .and_then(|()| self.file.sync_data())
            .map_err(|e| TableError::file(&self.path, e))?;
        self.rows += rows.len();
        Ok(())
    }

    /// Reads the rows of the journal at `path` (every complete line a row of `schema`;
    /// a torn last line, without its newline, is ignored).
    pub fn read(path: &Path, schema: Schema) -> Result<ResultTable, TableError> {
        let bytes = std::fs::read(path).map_err(|e| TableError::file(path, e))?;
        Ok(parse_journal(path, &bytes, schema)?.0)
    }
}
