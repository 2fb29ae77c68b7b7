//! The sweep's results table: Parquet and CSV round trips (nulls, extreme ints and
//! floats, awkward text, zero rows), a Parquet file read by the parquet crate's generic
//! row reader, schema/arity/type/NaN refusals, atomic writes, and the journal with a
//! torn last line.

use std::path::Path;
use std::sync::Arc;

use invdyn::experiments::sweep::table::{
    ColumnData, ColumnType, Journal, ResultTable, Schema, TableError, Value,
};
use parquet::file::reader::FileReader;
use parquet::file::serialized_reader::SerializedFileReader;
use parquet::record::Field;

fn schema() -> Schema {
    vec![
        ("sample".into(), ColumnType::Int),
        ("controller".into(), ColumnType::Text),
        ("payload kg".into(), ColumnType::Float),
        ("rms_mm".into(), ColumnType::Float),
        ("status".into(), ColumnType::Text),
    ]
}

const TEXTS: [&str; 6] = [
    "PD",
    "LWPR, 180s",
    "say \"hi\"",
    "Δq ü 漢字 🤖",
    "",
    "two\nlines, \"both\"",
];

const FLOATS: [Option<f64>; 12] = [
    Some(0.1),
    None,
    Some(1.0 / 3.0),
    Some(-0.0),
    Some(1e-300),
    Some(5e-324), // the smallest subnormal
    Some(f64::MAX),
    Some(-f64::MIN_POSITIVE),
    None,
    Some(123456789.125),
    Some(3.0),
    Some(-2.5e17),
];

fn sample() -> ResultTable {
    let mut t = ResultTable::new(schema()).unwrap();
    let ints = [0, 1, -1, i64::MIN, i64::MAX, 42];
    for r in 0..12 {
        t.push_row(&[
            Value::Int(ints[r % ints.len()]),
            Value::Text(TEXTS[r % TEXTS.len()].into()),
            Value::Float(FLOATS[(r + 5) % FLOATS.len()]),
            Value::Float(FLOATS[r]),
            Value::Text(
                if FLOATS[r].is_some() {
                    "ok"
                } else {
                    "failed: diverged"
                }
                .into(),
            ),
        ])
        .unwrap();
    }
    t
}

/// Equal, float bits included (so `-0.0` is not `0.0`).
fn assert_same(a: &ResultTable, b: &ResultTable) {
    assert_eq!(a.schema(), b.schema());
    assert_eq!(a.len(), b.len());
    for (x, y) in a.columns().iter().zip(b.columns()) {
        match (&x.data, &y.data) {
            (ColumnData::Float(u), ColumnData::Float(v)) => {
                let bits =
                    |w: &[Option<f64>]| w.iter().map(|o| o.map(f64::to_bits)).collect::<Vec<_>>();
                assert_eq!(bits(u), bits(v), "column `{}`", x.name);
            }
            _ => assert_eq!(x, y),
        }
    }
}

fn files_in(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

#[test]
fn parquet_and_csv_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let t = sample();
    for rows in [t.clone(), ResultTable::new(schema()).unwrap()] {
        let pq = dir.path().join("results.parquet");
        let csv = dir.path().join("results.csv");
        rows.write_parquet(&pq).unwrap();
        rows.write_csv(&csv).unwrap();
        let back = ResultTable::read_parquet(&pq).unwrap();
        assert_same(&back, &rows);
        back.expect_schema(&schema()).unwrap();
        assert_same(&ResultTable::read_csv(&csv, schema()).unwrap(), &rows);
        // Written under a temporary name and renamed: nothing else is left.
        assert_eq!(files_in(dir.path()), ["results.csv", "results.parquet"]);
    }
    // The CSV as a person sees it: header, nulls empty, shortest round-trip floats,
    // quoted text.
    let csv = dir.path().join("results.csv");
    t.write_csv(&csv).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("sample,controller,payload kg,rms_mm,status")
    );
    assert_eq!(lines.next(), Some("0,PD,5e-324,0.1,ok"));
    assert_eq!(
        lines.next(),
        Some("1,\"LWPR, 180s\",1.7976931348623157e308,,failed: diverged")
    );
    assert!(
        text.contains(",-0.0,") && text.contains(",1e-300,"),
        "{text}"
    );
    assert!(text.contains(",3.0,"), "{text}");
}

#[test]
fn parquet_file_is_standard() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("r.parquet");
    let t = sample();
    t.write_parquet(&path).unwrap();
    // The parquet crate's generic row reader sees our types and nulls.
    let reader = SerializedFileReader::new(std::fs::File::open(&path).unwrap()).unwrap();
    let meta = reader.metadata().file_metadata();
    assert_eq!(meta.num_rows(), 12);
    let kv = meta.key_value_metadata().unwrap();
    assert_eq!(kv[0].key, "invdyn");
    let descr = meta.schema_descr();
    let names: Vec<String> = (0..descr.num_columns())
        .map(|i| descr.column(i).name().to_string())
        .collect();
    assert_eq!(
        names,
        ["sample", "controller", "payload kg", "rms_mm", "status"]
    );
    let rows: Vec<_> = reader
        .get_row_iter(None)
        .unwrap()
        .map(|r| r.unwrap())
        .collect();
    assert_eq!(rows.len(), 12);
    let fields: Vec<&Field> = rows[1].get_column_iter().map(|(_, f)| f).collect();
    assert_eq!(fields[0], &Field::Long(1));
    assert_eq!(fields[1], &Field::Str("LWPR, 180s".into()));
    assert_eq!(fields[2], &Field::Double(f64::MAX));
    assert_eq!(fields[3], &Field::Null);
    assert_eq!(fields[4], &Field::Str("failed: diverged".into()));
    let fields: Vec<&Field> = rows[3].get_column_iter().map(|(_, f)| f).collect();
    assert_eq!(fields[0], &Field::Long(i64::MIN));
    assert_eq!(fields[1], &Field::Str("Δq ü 漢字 🤖".into()));
    match fields[3] {
        Field::Double(x) => assert_eq!(x.to_bits(), (-0.0f64).to_bits()),
        f => panic!("{f:?}"),
    }
}

/// A file with these columns written by the parquet crate itself, in several row groups,
/// reads back; a column of another type is refused, naming it.
#[test]
fn reads_foreign_files_with_row_groups_and_refuses_other_types() {
    use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int32Type, Int64Type};
    use parquet::file::properties::WriterProperties;
    use parquet::file::writer::SerializedFileWriter;
    use parquet::schema::parser::parse_message_type;

    let dir = tempfile::tempdir().unwrap();
    let write = |path: &Path, message: &str, groups: usize| {
        let schema = Arc::new(parse_message_type(message).unwrap());
        let file = std::fs::File::create(path).unwrap();
        let mut w =
            SerializedFileWriter::new(file, schema, Arc::new(WriterProperties::builder().build()))
                .unwrap();
        for g in 0..groups {
            let mut rg = w.next_row_group().unwrap();
            let mut k = 0;
            while let Some(mut c) = rg.next_column().unwrap() {
                match k {
                    0 if message.contains("int32") => {
                        c.typed::<Int32Type>()
                            .write_batch(&[g as i32, 7], None, None)
                            .unwrap();
                    }
                    0 => {
                        c.typed::<Int64Type>()
                            .write_batch(&[g as i64, 7], None, None)
                            .unwrap();
                    }
                    1 => {
                        c.typed::<DoubleType>()
                            .write_batch(&[0.5 + g as f64], Some(&[0, 1]), None)
                            .unwrap();
                    }
                    _ => {
                        let v = [ByteArray::from("a"), ByteArray::from("b")];
                        c.typed::<ByteArrayType>()
                            .write_batch(&v, None, None)
                            .unwrap();
                    }
                }
                c.close().unwrap();
                k += 1;
            }
            rg.close().unwrap();
        }
        w.close().unwrap();
    };
    let good = dir.path().join("good.parquet");
    write(
        &good,
        "message m { required int64 sample; optional double rms; required binary c (STRING); }",
        3,
    );
    let t = ResultTable::read_parquet(&good).unwrap();
    assert_eq!(t.len(), 6);
    assert_eq!(
        t.column("sample").unwrap().as_int().unwrap(),
        [0, 7, 1, 7, 2, 7]
    );
    assert_eq!(
        t.column("rms").unwrap().as_float().unwrap(),
        [None, Some(0.5), None, Some(1.5), None, Some(2.5)]
    );
    let bad = dir.path().join("bad.parquet");
    write(
        &bad,
        "message m { required int32 sample; optional double rms; required binary c (STRING); }",
        1,
    );
    let e = ResultTable::read_parquet(&bad).unwrap_err().to_string();
    assert!(e.contains("column `sample`") && e.contains("INT32"), "{e}");
    // Not a Parquet file at all.
    std::fs::write(&bad, "sample,rms\n1,2\n").unwrap();
    let e = ResultTable::read_parquet(&bad).unwrap_err().to_string();
    assert!(e.contains("bad.parquet"), "{e}");
}

#[test]
fn schema_arity_type_and_nan_refused() {
    let e = |r: Result<ResultTable, TableError>| r.unwrap_err().to_string();
    assert!(e(ResultTable::new(vec![])).contains("no columns"));
    assert!(e(ResultTable::new(vec![("".into(), ColumnType::Int)])).contains("empty"));
    assert!(e(ResultTable::new(vec![(" a".into(), ColumnType::Int)])).contains("white space"));
    assert!(e(ResultTable::new(vec![("a\tb".into(), ColumnType::Int)])).contains("control"));
    assert!(e(ResultTable::new(vec![("x".repeat(300), ColumnType::Int)])).contains("256 bytes"));
    let dup = ResultTable::new(vec![
        ("a".into(), ColumnType::Int),
        ("a".into(), ColumnType::Float),
    ]);
    assert!(e(dup).contains("`a` appears twice"));

    let mut t = sample();
    let before = t.clone();
    let row = |rms: Value| {
        vec![
            Value::Int(1),
            Value::Text("PD".into()),
            Value::Float(Some(0.0)),
            rms,
            Value::Text("ok".into()),
        ]
    };
    let err = t
        .push_row(&row(Value::Float(Some(0.1)))[..4])
        .unwrap_err()
        .to_string();
    assert_eq!(err, "results table, row 12: 4 values for 5 columns");
    let err = t.push_row(&row(Value::Int(3))).unwrap_err().to_string();
    assert_eq!(
        err,
        "results table, column `rms_mm`, row 12: a int value in a float column"
    );
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let err = t
            .push_row(&row(Value::Float(Some(bad))))
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("results table, column `rms_mm`, row 12: the value is"),
            "{err}"
        );
        assert!(err.contains("not a finite number"), "{err}");
    }
    let mut long = row(Value::Float(None));
    long[4] = Value::Text("x".repeat(70_000));
    let err = t.push_row(&long).unwrap_err().to_string();
    assert!(
        err.contains("column `status`, row 12: text of 70000 bytes"),
        "{err}"
    );
    // Nothing was added by the refused rows.
    assert_same(&t, &before);
    t.push_row(&row(Value::Float(None))).unwrap();
    assert_eq!(t.len(), 13);

    // extend needs the same schema.
    let other = ResultTable::new(vec![("sample".into(), ColumnType::Int)]).unwrap();
    let err = t.extend(&other).unwrap_err().to_string();
    assert!(
        err.contains("expected (sample: int, controller: text"),
        "{err}"
    );
    let n = t.len();
    t.extend(&before).unwrap();
    assert_eq!(t.len(), n + before.len());
    assert_eq!(t.row(n).unwrap(), before.row(0).unwrap());

    // Sorting needs an int and a text column.
    let err = t
        .sort_by_int_then_text("controller", "sample")
        .unwrap_err()
        .to_string();
    assert!(err.contains("`controller` is a text column"), "{err}");
    assert!(
        t.sort_by_int_then_text("nope", "controller")
            .unwrap_err()
            .to_string()
            .contains("`nope`")
    );
}

#[test]
fn csv_refusals_name_column_and_row() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("r.csv");
    let s = || {
        vec![
            ("sample".into(), ColumnType::Int),
            ("rms".into(), ColumnType::Float),
        ]
    };
    let read = |text: &str| {
        std::fs::write(&p, text).unwrap();
        ResultTable::read_csv(&p, s()).map_err(|e| e.to_string())
    };
    assert_eq!(
        read("sample,rms\n1,\n2,0.5\n")
            .unwrap()
            .column("rms")
            .unwrap()
            .as_float()
            .unwrap(),
        [None, Some(0.5)]
    );
    assert!(
        read("rms,sample\n1,2\n")
            .unwrap_err()
            .contains("expected `sample,rms`")
    );
    assert!(
        read("sample,rms\n1,2\nx,3\n")
            .unwrap_err()
            .contains("column `sample`, row 1: `x` is not an integer")
    );
    assert!(
        read("sample,rms\n1,2\n2,\n3,NaN\n")
            .unwrap_err()
            .contains("column `rms`, row 2: the value is NaN")
    );
    assert!(
        read("sample,rms\n1,inf\n")
            .unwrap_err()
            .contains("column `rms`, row 0")
    );
    assert!(read("sample,rms\n1,2,3\n").is_err());
    assert!(
        read("sample,rms\n,2\n")
            .unwrap_err()
            .contains("column `sample`, row 0")
    );
}

#[test]
fn failed_writes_leave_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no such folder").join("r.parquet");
    let e = sample().write_parquet(&missing).unwrap_err().to_string();
    assert!(e.contains("r.parquet"), "{e}");
    assert!(sample().write_csv(&missing.with_extension("csv")).is_err());
    assert!(files_in(dir.path()).is_empty());
    // Over an existing file: replaced whole.
    let p = dir.path().join("r.parquet");
    std::fs::write(&p, b"old").unwrap();
    sample().write_parquet(&p).unwrap();
    assert_same(&ResultTable::read_parquet(&p).unwrap(), &sample());
    assert_eq!(files_in(dir.path()), ["r.parquet"]);
}

#[test]
fn sort_puts_rows_in_sample_controller_order() {
    let mut t = ResultTable::new(schema()).unwrap();
    for (s, c, x) in [
        (2, "PD", 1.0),
        (0, "LWPR", 2.0),
        (2, "CT", 3.0),
        (0, "CT", 4.0),
        (1, "PD", 5.0),
    ] {
        t.push_row(&[
            Value::Int(s),
            Value::Text(c.into()),
            Value::Float(None),
            Value::Float(Some(x)),
            Value::Text(format!("{s}{c}")),
        ])
        .unwrap();
    }
    t.sort_by_int_then_text("sample", "controller").unwrap();
    assert_eq!(
        t.column("sample").unwrap().as_int().unwrap(),
        [0, 0, 1, 2, 2]
    );
    assert_eq!(
        t.column("controller").unwrap().as_text().unwrap(),
        ["CT", "LWPR", "PD", "CT", "PD"]
    );
    assert_eq!(
        t.column("rms_mm").unwrap().as_float().unwrap(),
        [Some(4.0), Some(2.0), Some(5.0), Some(3.0), Some(1.0)]
    );
    assert_eq!(
        t.column("status").unwrap().as_text().unwrap(),
        ["0CT", "0LWPR", "1PD", "2CT", "2PD"]
    );
}

#[test]
fn journal_survives_a_torn_last_line() {
    use std::io::Write;
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("journal.jsonl");
    let t = sample();
    let part = |from: usize, to: usize| {
        let mut r = ResultTable::new(schema()).unwrap();
        for i in from..to {
            r.push_row(&t.row(i).unwrap()).unwrap();
        }
        r
    };
    let mut j = Journal::open(&p, schema()).unwrap();
    assert_eq!(j.rows(), 0);
    j.append(&part(0, 5)).unwrap();
    j.append(&part(5, 8)).unwrap();
    assert_eq!(j.rows(), 8);
    drop(j);
    assert_same(&Journal::read(&p, schema()).unwrap(), &part(0, 8));
    let text = std::fs::read_to_string(&p).unwrap();
    assert_eq!(text.lines().count(), 8);
    assert!(
        text.lines().nth(1).unwrap().contains("\"rms_mm\":null"),
        "{text}"
    );

    // A crash in the middle of writing a line: the torn line is not a row.
    let line9 = {
        let mut one = String::new();
        let mut k = Journal::open(&dir.path().join("one.jsonl"), schema()).unwrap();
        k.append(&part(8, 9)).unwrap();
        one.push_str(&std::fs::read_to_string(k.path()).unwrap());
        one
    };
    let mut f = std::fs::OpenOptions::new().append(true).open(&p).unwrap();
    f.write_all(&line9.as_bytes()[..line9.len() / 2]).unwrap();
    drop(f);
    assert_same(&Journal::read(&p, schema()).unwrap(), &part(0, 8));
    // Reopening cuts the torn line off; appending goes on from a fresh line.
    let mut j = Journal::open(&p, schema()).unwrap();
    assert_eq!(j.rows(), 8);
    j.append(&part(8, 12)).unwrap();
    assert_same(&Journal::read(&p, schema()).unwrap(), &t);

    // A journal of another schema is refused on open and append.
    let other = vec![("sample".into(), ColumnType::Int)];
    let e = Journal::open(&p, other.clone()).unwrap_err().to_string();
    assert!(e.contains("line 1: 5 fields for 1 columns"), "{e}");
    let e = j
        .append(&ResultTable::new(other).unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("expected (sample: int, controller: text"), "{e}");
    // A damaged line that is not the last is an error naming it.
    let mut text = std::fs::read_to_string(&p).unwrap();
    text = text.replacen("\"controller\":\"LWPR, 180s\"", "\"controller\":7", 1);
    std::fs::write(&p, &text).unwrap();
    let e = Journal::read(&p, schema()).unwrap_err().to_string();
    assert!(
        e.contains("line 2: field `controller`: 7 is not a text"),
        "{e}"
    );
    // A NaN cannot get in through the journal either.
    let mut lines: Vec<&str> = text.lines().collect();
    let nan = lines[0].replace("\"rms_mm\":0.1", "\"rms_mm\":NaN");
    lines[0] = &nan;
    std::fs::write(&p, lines.join("\n") + "\n").unwrap();
    assert!(
        Journal::read(&p, schema())
            .unwrap_err()
            .to_string()
            .contains("line 1")
    );
}
