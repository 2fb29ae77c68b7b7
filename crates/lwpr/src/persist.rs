//! Saving and loading whole models (serde; JSON helpers).
//!
//! The file holds the configuration, the global input statistics, the counters and, per
//! output, every receptive field's state (only its live projections). Derived caches
//! (slopes, effective projections) are recomputed on load by the same code that keeps
//! them during training, and JSON floats round-trip exactly, so a loaded model predicts
//! identically and continues learning bit-identically to one that was never saved.
//! A prior is not part of the file.
//!
//! Loading checks everything before the model is used, and an error names the field
//! (`outputs[1].fields.SSs2[4]`, `config.max_rfs`, ...): the format tag; the stored
//! configuration and sizes, as [`Lwpr::new`] does (limits of [`crate::limits`], before
//! anything is allocated); the length of every array against `n_in`, `n_out`, the
//! number of receptive fields (at most `max_rfs`) and their numbers of projections (1 to
//! `max_projections`); that every number is finite; and the invariants that training
//! keeps: variances, metric diagonals, learning rates, sums of weights and errors,
//! sample counts non-negative (`SSs2` and `sum_w` positive; the gradient traces `H` and
//! `r` may take either sign, as in the reference, where `h > 1`), forgetting
//! factors in `(0, 1]`, projection directions of unit length, `D = M^T M` with `M`
//! upper triangular, the counters consistent with the number of receptive fields
//! (`created - replaced - pruned = n_rfs`), and finite derived slopes. Syntax errors
//! (a truncated file, `NaN`, a number such as `1e309` that overflows) name the field
//! they occur in. Saving refuses a model holding a non-finite number.

use std::collections::BTreeMap;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::Value;

use crate::config::LwprConfig;
use crate::error::{LwprError, Result, all_finite, fmt_num};
use crate::model::Lwpr;
use crate::params::Params;
use crate::pool::{Kind, Pool};
use crate::stats::OutputStats;

/// Format tag written into every file.
pub const FORMAT: &str = "invdyn-lwpr/1";

fn is_zero(v: &u64) -> bool {
    *v == 0
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format: String,
    n_in: usize,
    n_out: usize,
    config: LwprConfig,
    n_data: u64,
    /// Samples refused by the outlier gate (absent when 0, as in older files).
    #[serde(default, skip_serializing_if = "is_zero")]
    outliers: u64,
    mean_x: Vec<f64>,
    var_x: Vec<f64>,
    outputs: Vec<OutputFile>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct OutputFile {
    stats: OutputStats,
    n_rfs: usize,
    n_projections: Vec<usize>,
    trustworthy: Vec<bool>,
    fields: BTreeMap<String, Vec<f64>>,
}

/// Keys of the file and of one output, for the diagnosis of malformed files.
const TOP_KEYS: [&str; 9] = [
    "format", "n_in", "n_out", "config", "n_data", "outliers", "mean_x", "var_x", "outputs",
];
const OUTPUT_KEYS: [&str; 5] = ["stats", "n_rfs", "n_projections", "trustworthy", "fields"];

/// Entries of RF `k` that a field stores.
fn used(pool: &Pool, kind: Kind, stride: usize, k: usize) -> std::ops::Range<usize> {
    pool.extent(kind, stride, k, 0, pool.n_reg[k])
}

fn invalid(msg: String) -> LwprError {
    LwprError::InvalidModel(msg)
}

/// The first non-finite entry of `v` as an error naming `path`.
fn finite(path: &str, v: &[f64], doing: &str) -> Result<()> {
    if all_finite(v) {
        return Ok(());
    }
    let (i, x) = v
        .iter()
        .enumerate()
        .find(|(_, x)| !x.is_finite())
        .map_or((0, f64::NAN), |(i, x)| (i, *x));
    Err(invalid(format!("{doing}`{path}[{i}]` = {x} is not finite")))
}

fn to_file(model: &Lwpr) -> Result<ModelFile> {
    const SAVING: &str = "cannot save the model: ";
    finite("mean_x", &model.mean_x, SAVING)?;
    finite("var_x", &model.var_x, SAVING)?;
    let mut outputs = Vec::with_capacity(model.pools.len());
    for (dim, (pool, stats)) in model.pools.iter().zip(&model.stats).enumerate() {
        let mut fields = BTreeMap::new();
        for f in pool.fields() {
            if f.kind.is_derived() {
                continue;
            }
            let mut v = Vec::new();
            for k in 0..pool.len {
                v.extend_from_slice(&f.data[used(pool, f.kind, f.stride, k)]);
            }
            finite(&format!("outputs[{dim}].fields.{}", f.name), &v, SAVING)?;
            fields.insert(f.name.to_string(), v);
        }
        outputs.push(OutputFile {
            stats: stats.clone(),
            n_rfs: pool.len,
            n_projections: pool.n_reg[..pool.len].to_vec(),
            trustworthy: pool.trusted[..pool.len].to_vec(),
            fields,
        });
    }
    Ok(ModelFile {
        format: FORMAT.to_string(),
        n_in: model.params.n_in,
        n_out: model.params.n_out,
        config: model.config.clone(),
        n_data: model.n_data,
        outliers: model.n_outliers,
        mean_x: model.mean_x.clone(),
        var_x: model.var_x.clone(),
        outputs,
    })
}

fn check_len(path: &str, got: usize, expected: usize, what: &str) -> Result<()> {
    if got == expected {
        Ok(())
    } else {
        Err(invalid(format!(
            "`{path}` has {got} entries, expected {expected} ({what})"
        )))
    }
}

/// Checks that every entry of `v` satisfies `ok`, naming the first that does not.
fn check_all(path: &str, v: &[f64], ok: impl Fn(f64) -> bool, rule: &str) -> Result<()> {
    match v.iter().position(|&x| !ok(x)) {
        None => Ok(()),
        Some(i) => Err(invalid(format!("`{path}[{i}]` = {} {rule}", fmt_num(v[i])))),
    }
}

/// A per-projection array of one RF, the rule it must satisfy and its description.
type ScalarCheck<'a> = (
    &'static str,
    &'a [f64],
    &'a dyn Fn(f64) -> bool,
    &'static str,
);

/// The invariants of the stored (non-derived) quantities of an output's pool.
fn check_pool(dim: usize, pool: &Pool, diag_only: bool) -> Result<()> {
    let at = |name: &str| format!("outputs[{dim}].fields.{name}");
    let (n, len, rc, ml) = (pool.n, pool.len, pool.rc, pool.ml);
    // packed copies in file order are not needed: check slot by slot, naming the
    // position in the stored (packed) array
    let mut packed_proj = 0; // index of RF k's first projection in the packed arrays
    for k in 0..len {
        let r = pool.n_reg[k];
        let so = k * rc;
        let nonneg = |x: f64| x >= 0.0;
        let pos = |x: f64| x > 0.0;
        let scalar_checks: [ScalarCheck<'_>; 5] = [
            ("SSs2", &pool.ss_s2[so..so + r], &pos, "must be positive"),
            ("sum_w", &pool.sum_w[so..so + r], &pos, "must be positive"),
            ("n_data", &pool.n_data[so..so + r], &nonneg, "must be >= 0"),
            (
                "sum_e_cv2",
                &pool.sum_e_cv2[so..so + r],
                &nonneg,
                "must be >= 0",
            ),
            (
                "lambda",
                &pool.lambda[so..so + r],
                &|x: f64| x > 0.0 && x <= 1.0 + 1e-12,
                "must lie in (0, 1]",
            ),
        ];
        for (name, v, ok, rule) in scalar_checks {
            if let Some(j) = v.iter().position(|&x| !ok(x)) {
                return Err(invalid(format!(
                    "`{}[{}]` = {} {rule} (receptive field {k}, projection {j})",
                    at(name),
                    packed_proj + j,
                    fmt_num(v[j])
                )));
            }
        }
        for (name, v) in [("SSp", pool.ssp[k]), ("sum_e2", pool.sum_e2[k])] {
            if v < 0.0 {
                return Err(invalid(format!(
                    "`{}[{k}]` = {} must be >= 0",
                    at(name),
                    fmt_num(v)
                )));
            }
        }
        let vr = pool.vr(k);
        check_all(
            &format!("{} (receptive field {k})", at("var_x")),
            &pool.var_x[vr],
            |x| x >= 0.0,
            "must be >= 0",
        )?;
        let mr = pool.mr(k);
        check_all(
            &format!("{} (receptive field {k})", at("alpha")),
            &pool.alpha[mr.clone()],
            |x| x >= 0.0,
            "must be >= 0",
        )?;
        // projection directions have unit length
        for j in 0..r {
            let u = &pool.u[pool.pr(k, j)];
            let norm2: f64 = u.iter().map(|v| v * v).sum();
            if (norm2 - 1.0).abs() > 1e-6 {
                return Err(invalid(format!(
                    "`{}`: projection {j} of receptive field {k} has length {}, expected 1",
                    at("U"),
                    fmt_num(norm2.sqrt())
                )));
            }
        }
        // D = M^T M with M upper triangular (the diagonal alone when diag_only)
        let (d, m) = (&pool.d[mr.clone()], &pool.m[mr]);
        let scale = d.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        let tol = 1e-9 * scale + f64::MIN_POSITIVE;
        if diag_only {
            for i in 0..n {
                let g = m[i] * m[i];
                if !(d[i] >= 0.0 && g.is_finite() && (d[i] - g).abs() <= tol) {
                    return Err(invalid(format!(
                        "`{}`: entry {i} of receptive field {k} is {}, but M^2 = {}",
                        at("D"),
                        fmt_num(d[i]),
                        fmt_num(g)
                    )));
                }
            }
        } else {
            debug_assert_eq!(ml, n * n);
            for i in 0..n {
                for j in 0..i {
                    if m[i * n + j] != 0.0 {
                        return Err(invalid(format!(
                            "`{}`: receptive field {k} is not upper triangular at ({i}, {j})",
                            at("M")
                        )));
                    }
                }
            }
            for i in 0..n {
                for j in i..n {
                    let g: f64 = (0..=i).map(|l| m[l * n + i] * m[l * n + j]).sum();
                    let (a, b) = (d[i * n + j], d[j * n + i]);
                    if a != b || !g.is_finite() || (a - g).abs() > tol || (i == j && a < 0.0) {
                        return Err(invalid(format!(
                            "`{}`: entry ({i}, {j}) of receptive field {k} is {} (transposed {}), \
                             but M^T M gives {}",
                            at("D"),
                            fmt_num(a),
                            fmt_num(b),
                            fmt_num(g)
                        )));
                    }
                }
            }
        }
        packed_proj += r;
    }
    Ok(())
}

fn check_stats(dim: usize, s: &OutputStats, len: usize) -> Result<()> {
    let p = |name: &str| format!("outputs[{dim}].stats.{name}");
    let alive = s
        .created
        .checked_sub(s.replaced)
        .and_then(|v| v.checked_sub(s.pruned));
    if alive != Some(len as u64) {
        return Err(invalid(format!(
            "`{}` = {} minus `replaced` = {} and `pruned` = {} must equal n_rfs = {len}",
            p("created"),
            s.created,
            s.replaced,
            s.pruned
        )));
    }
    for (name, v) in [
        ("created_from_prior", s.created_from_prior),
        ("created_at_query", s.created_at_query),
    ] {
        if v > s.created {
            return Err(invalid(format!(
                "`{}` = {v} exceeds `created` = {}",
                p(name),
                s.created
            )));
        }
    }
    Ok(())
}

fn from_file(file: ModelFile) -> Result<Lwpr> {
    if file.format != FORMAT {
        return Err(invalid(format!(
            "`format` is `{}`, expected `{FORMAT}`",
            file.format
        )));
    }
    // sizes and values of the configuration, before anything is allocated
    let params = Params::new(&file.config, file.n_in, file.n_out).map_err(|e| match e {
        LwprError::InvalidConfig(m) => invalid(format!(
            "stored configuration (`config`, `n_in`, `n_out`): {m}"
        )),
        other => other,
    })?;
    check_len("outputs", file.outputs.len(), file.n_out, "n_out")?;
    check_len("mean_x", file.mean_x.len(), file.n_in, "n_in")?;
    check_len("var_x", file.var_x.len(), file.n_in, "n_in")?;
    finite("mean_x", &file.mean_x, "")?;
    finite("var_x", &file.var_x, "")?;
    check_all("var_x", &file.var_x, |x| x >= 0.0, "must be >= 0")?;
    // the stored arrays of each output, checked before the model is built
    let (cap, rc) = (params.max_rfs, params.max_proj);
    for (dim, out) in file.outputs.iter().enumerate() {
        let len = out.n_rfs;
        if len > cap {
            return Err(invalid(format!(
                "`outputs[{dim}].n_rfs` = {len} exceeds max_rfs = {cap}"
            )));
        }
        let per = "n_rfs";
        check_len(
            &format!("outputs[{dim}].n_projections"),
            out.n_projections.len(),
            len,
            per,
        )?;
        check_len(
            &format!("outputs[{dim}].trustworthy"),
            out.trustworthy.len(),
            len,
            per,
        )?;
        if let Some(i) = out.n_projections.iter().position(|&r| r == 0 || r > rc) {
            return Err(invalid(format!(
                "`outputs[{dim}].n_projections[{i}]` = {} must lie in 1..={rc} (max_projections)",
                out.n_projections[i]
            )));
        }
        check_stats(dim, &out.stats, len)?;
    }
    let mut model = Lwpr::from_parts(file.config, params);
    model.n_data = file.n_data;
    model.n_outliers = file.outliers;
    model.mean_x = file.mean_x;
    model.var_x = file.var_x;
    let diag_only = model.params.diag_only;
    for (dim, out) in file.outputs.into_iter().enumerate() {
        let pool = &mut model.pools[dim];
        let len = out.n_rfs;
        pool.len = len;
        pool.n_reg[..len].copy_from_slice(&out.n_projections);
        pool.trusted[..len].copy_from_slice(&out.trustworthy);
        let mut fields = out.fields;
        if let Some(name) = fields.keys().find(|k| {
            !pool
                .fields()
                .iter()
                .any(|f| !f.kind.is_derived() && f.name == k.as_str())
        }) {
            return Err(invalid(format!(
                "`outputs[{dim}].fields.{name}`: unknown field"
            )));
        }
        let n_reg = pool.n_reg.clone();
        let (n, ml) = (pool.n, pool.ml);
        for f in pool.fields_mut() {
            if f.kind.is_derived() {
                continue;
            }
            let path = format!("outputs[{dim}].fields.{}", f.name);
            let v = fields
                .remove(f.name)
                .ok_or_else(|| invalid(format!("`{path}` is missing")))?;
            let per_rf = |k: usize| match f.kind {
                Kind::ProjVector => n_reg[k] * n,
                Kind::ProjScalar => n_reg[k],
                Kind::Vector => n,
                Kind::Metric => ml,
                _ => 1,
            };
            let total: usize = (0..len).map(per_rf).sum();
            let what = match f.kind {
                Kind::ProjVector => "n_in per projection of every receptive field",
                Kind::ProjScalar => "one per projection of every receptive field",
                Kind::Vector => "n_in per receptive field",
                Kind::Metric if diag_only => "n_in per receptive field",
                Kind::Metric => "n_in^2 per receptive field",
                _ => "one per receptive field",
            };
            check_len(&path, v.len(), total, what)?;
            finite(&path, &v, "")?;
            let mut at = 0;
            for k in 0..len {
                let c = per_rf(k);
                f.data[k * f.stride..k * f.stride + c].copy_from_slice(&v[at..at + c]);
                at += c;
            }
        }
        check_pool(dim, pool, diag_only)?;
        for k in 0..len {
            pool.refresh_derived(k);
            if let Some(field) = pool.non_finite_field(k) {
                return Err(invalid(format!(
                    "output {dim}: receptive field {k} gives a non-finite `{field}` \
                     (its stored statistics overflow)"
                )));
            }
        }
        let mut stats = out.stats;
        stats.rfs = len;
        // files written before the flag existed: derive it from what they record
        stats.capacity_reached |= len == pool.cap || stats.refused > 0 || stats.replaced > 0;
        model.stats[dim] = stats;
    }
    Ok(model)
}

/// Explains why `text` is not a model file, naming the field: by position for a syntax
/// error, else by deserialising the parts one by one. Only on the error path.
fn explain(text: &str, e: serde_json::Error) -> LwprError {
    match serde_json::from_str::<Value>(text) {
        Err(_) => match position_context(text, e.line(), e.column()) {
            Some(ctx) => invalid(format!("{e} (in {ctx})")),
            None => LwprError::Json(e),
        },
        Ok(v) => match diagnose(&v) {
            Err(msg) => invalid(msg),
            Ok(()) => LwprError::Json(e),
        },
    }
}

/// The field around a (1-based) line and column of `text`: the innermost key and, inside
/// an array, the element index.
fn position_context(text: &str, line: usize, column: usize) -> Option<String> {
    if line == 0 {
        return None;
    }
    let start: usize = text
        .split_inclusive('\n')
        .take(line - 1)
        .map(str::len)
        .sum();
    let mut pos = (start + column.saturating_sub(1)).min(text.len());
    while !text.is_char_boundary(pos) {
        pos -= 1;
    }
    let b = text.as_bytes();
    let mut i = pos;
    let (mut depth, mut commas) = (0usize, 0usize);
    let mut index = None;
    while i > 0 {
        i -= 1;
        match b[i] {
            b']' | b'}' => depth += 1,
            b'[' | b'{' if depth > 0 => depth -= 1,
            b'[' => {
                index = Some(commas);
                break;
            }
            b'{' => break,
            b',' if depth == 0 => commas += 1,
            _ => {}
        }
    }
    // the nearest key before the array (or the error, inside an object)
    let upto = if index.is_some() { i } else { pos };
    let head = &text[..upto];
    let colon = head.rfind("\":")?;
    let open = head[..colon].rfind('"')?;
    let key = &head[open + 1..colon];
    Some(match index {
        Some(k) => format!("`{key}[{k}]`"),
        None => format!("`{key}`"),
    })
}

fn kind_of(v: &Value) -> &'static str {
    match v {
        Value::Null => "null",
        Value::Bool(_) => "a boolean",
        Value::Number(_) => "a number",
        Value::String(_) => "a string",
        Value::Array(_) => "an array",
        Value::Object(_) => "an object",
    }
}

fn as_type<T: DeserializeOwned>(v: &Value, path: &str) -> std::result::Result<(), String> {
    T::deserialize(v)
        .map(|_| ())
        .map_err(|e| format!("`{path}`: {e}"))
}

fn as_list<T: DeserializeOwned>(v: &Value, path: &str) -> std::result::Result<(), String> {
    match v.as_array() {
        Some(a) => a
            .iter()
            .enumerate()
            .try_for_each(|(i, x)| as_type::<T>(x, &format!("{path}[{i}]"))),
        None => as_type::<Vec<T>>(v, path),
    }
}

/// An object's keys against the allowed and required ones.
fn keys<'a>(
    v: &'a Value,
    path: &str,
    allowed: &[&str],
    optional: &[&str],
) -> std::result::Result<&'a serde_json::Map<String, Value>, String> {
    let obj = v.as_object().ok_or_else(|| {
        let what = if path.is_empty() {
            "the model file".to_string()
        } else {
            format!("`{path}`")
        };
        format!("{what} must be a JSON object, found {}", kind_of(v))
    })?;
    let sep = if path.is_empty() { "" } else { "." };
    if let Some(k) = obj.keys().find(|k| !allowed.contains(&k.as_str())) {
        return Err(format!("`{path}{sep}{k}`: unknown field"));
    }
    if let Some(k) = allowed
        .iter()
        .find(|k| !optional.contains(k) && !obj.contains_key(**k))
    {
        return Err(format!("`{path}{sep}{k}`: missing field"));
    }
    Ok(obj)
}

/// Each key of an object deserialised alone as `T` (a struct whose keys all have
/// defaults), naming the first that fails.
fn per_key<T: DeserializeOwned>(v: &Value, path: &str) -> std::result::Result<(), String> {
    let Some(obj) = v.as_object() else {
        return as_type::<T>(v, path);
    };
    for (k, x) in obj {
        let mut one = serde_json::Map::new();
        one.insert(k.clone(), x.clone());
        as_type::<T>(&Value::Object(one), &format!("{path}.{k}"))?;
    }
    as_type::<T>(v, path)
}

/// Finds the part of a parsed file that does not deserialise.
fn diagnose(v: &Value) -> std::result::Result<(), String> {
    let top = keys(v, "", &TOP_KEYS, &["outliers"])?;
    as_type::<String>(&top["format"], "format")?;
    as_type::<usize>(&top["n_in"], "n_in")?;
    as_type::<usize>(&top["n_out"], "n_out")?;
    per_key::<LwprConfig>(&top["config"], "config")?;
    as_type::<u64>(&top["n_data"], "n_data")?;
    if let Some(o) = top.get("outliers") {
        as_type::<u64>(o, "outliers")?;
    }
    as_list::<f64>(&top["mean_x"], "mean_x")?;
    as_list::<f64>(&top["var_x"], "var_x")?;
    let outputs = top["outputs"].as_array().ok_or_else(|| {
        format!(
            "`outputs` must be an array, found {}",
            kind_of(&top["outputs"])
        )
    })?;
    for (i, out) in outputs.iter().enumerate() {
        let path = format!("outputs[{i}]");
        let o = keys(out, &path, &OUTPUT_KEYS, &[])?;
        per_key::<OutputStats>(&o["stats"], &format!("{path}.stats"))?;
        as_type::<usize>(&o["n_rfs"], &format!("{path}.n_rfs"))?;
        as_list::<usize>(&o["n_projections"], &format!("{path}.n_projections"))?;
        as_list::<bool>(&o["trustworthy"], &format!("{path}.trustworthy"))?;
        let fpath = format!("{path}.fields");
        let fields = o["fields"].as_object().ok_or_else(|| {
            format!(
                "`{fpath}` must be an object, found {}",
                kind_of(&o["fields"])
            )
        })?;
        for (name, f) in fields {
            as_list::<f64>(f, &format!("{fpath}.{name}"))?;
        }
    }
    Ok(())
}

impl Serialize for Lwpr {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        to_file(self)
            .map_err(serde::ser::Error::custom)?
            .serialize(s)
    }
}

impl<'de> Deserialize<'de> for Lwpr {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let file = ModelFile::deserialize(d)?;
        from_file(file).map_err(serde::de::Error::custom)
    }
}

impl Lwpr {
    /// The whole model as compact JSON. Refuses (an error naming the field) a model
    /// holding a non-finite number, which JSON cannot represent.
    pub fn to_json(&self) -> Result<String> {
        Ok(serde_json::to_string(&to_file(self)?)?)
    }

    /// A model from JSON written by [`to_json`](Self::to_json) or [`save`](Self::save);
    /// every size, value and invariant is validated (see the module documentation) and
    /// an error names the field.
    pub fn from_json(text: &str) -> Result<Lwpr> {
        match serde_json::from_str::<ModelFile>(text) {
            Ok(file) => from_file(file),
            Err(e) => Err(explain(text, e)),
        }
    }

    /// Writes the model as JSON to `path`, atomically: the text is written to a
    /// temporary file beside it, which is then renamed, so a failed save leaves no
    /// partial file (and an existing file unchanged). Refuses a model holding a
    /// non-finite number.
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> Result<()> {
        use std::io::Write;
        let path = path.as_ref();
        let text = self.to_json()?;
        let mut name = path.file_name().unwrap_or_default().to_os_string();
        name.push(format!(".tmp-{}", std::process::id()));
        let tmp = path.with_file_name(name);
        let written = (|| {
            let mut f = std::fs::File::create(&tmp)?;
            f.write_all(text.as_bytes())?;
            f.sync_all()?;
            std::fs::rename(&tmp, path)
        })();
        if written.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        Ok(written?)
    }

    /// Reads a model saved by [`save`](Self::save).
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Lwpr> {
        Self::from_json(&std::fs::read_to_string(path)?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saving_refuses_a_non_finite_number() {
        let mut m = Lwpr::new(LwprConfig::default(), 2, 1).unwrap();
        m.update(&[0.1, 0.2], &[0.3]).unwrap();
        assert!(m.to_json().is_ok());
        m.pools[0].beta0[0] = f64::NAN;
        let e = m.to_json().unwrap_err().to_string();
        assert!(
            e.contains("cannot save the model: `outputs[0].fields.beta0[0]` = NaN"),
            "{e}"
        );
        assert!(serde_json::to_string(&m).is_err());
        // save writes nothing, and an existing file is kept
        let path =
            std::env::temp_dir().join(format!("invdyn-lwpr-nan-{}.json", std::process::id()));
        std::fs::write(&path, "previous").unwrap();
        assert!(m.save(&path).is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "previous");
        std::fs::remove_file(&path).unwrap();
        m.pools[0].beta0[0] = 0.0;
        m.var_x[1] = f64::INFINITY;
        let e = m.to_json().unwrap_err().to_string();
        assert!(e.contains("`var_x[1]` = inf"), "{e}");
    }
}
