//! Writing the result CSV: a header line, then one line of numbers per input row, each
//! number in the shortest form that reads back to the same `f64`; to a file atomically
//! (temporary name, renamed when complete) or to stdout.

use std::fmt::Write as _;
use std::io::{BufWriter, Write};
use std::path::Path;

use super::error::CliError;

/// Appends `x` in the shortest representation that parses back to the same double:
/// Rust's `{}` for moderate magnitudes, its `{:e}` form (`1.5e-7`) for very small or
/// very large ones, which `{}` would spell out digit by digit.
pub fn push_f64(buf: &mut String, x: f64) {
    let a = x.abs();
    // Writing to a String cannot fail.
    let _ = if a == 0.0 || (1e-5..1e16).contains(&a) {
        write!(buf, "{x}")
    } else {
        write!(buf, "{x:e}")
    };
}

/// Writes `header` and the rows of `values` (`header.len()` values each) to `dest`, or to
/// stdout when `dest` is `None`. A file is written under a temporary name in its folder
/// and renamed onto `dest` once complete, so a failure leaves no partial file.
pub fn write(dest: Option<&Path>, header: &[String], values: &[f64]) -> Result<(), CliError> {
    let shown = dest.map_or("<stdout>".to_string(), |p| p.display().to_string());
    let err = |source| CliError::Write {
        path: shown.clone(),
        source,
    };
    match dest {
        Some(p) => invdyn::atomic::write_with(p, |w| write_rows(w, header, values)).map_err(err),
        None => {
            let mut sink = BufWriter::new(std::io::stdout().lock());
            write_rows(&mut sink, header, values)
                .and_then(|()| sink.flush())
                .map_err(err)
        }
    }
}

fn write_rows(sink: &mut dyn Write, header: &[String], values: &[f64]) -> std::io::Result<()> {
    let mut line = header.join(",");
    line.push('\n');
    sink.write_all(line.as_bytes())?;
    let width = header.len().max(1);
    for row in values.chunks(width) {
        line.clear();
        for (k, &v) in row.iter().enumerate() {
            if k > 0 {
                line.push(',');
            }
            push_f64(&mut line, v);
        }
        line.push('\n');
        sink.write_all(line.as_bytes())?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::push_f64;

    #[test]
    fn numbers_round_trip() {
        for x in [
            0.0,
            -0.0,
            1.0,
            -2.5,
            0.1 + 0.2,
            std::f64::consts::PI,
            1e-5,
            9.99e-6,
            -1.2345678901234567e-300,
            1e16,
            123456789012345.67,
            f64::MIN_POSITIVE,
            f64::MAX,
        ] {
            let mut s = String::new();
            push_f64(&mut s, x);
            let back: f64 = s.parse().unwrap();
            assert_eq!(back.to_bits(), x.to_bits(), "{x} -> {s}");
            assert!(s.len() <= 24, "{s}");
        }
    }
}
