//! Saving and loading whole models (serde; JSON helpers).
//!
//! The file holds the configuration, the global input statistics, the counters and, per
//! output, every receptive field's state (only its live projections). Derived caches
//! (slopes, effective projections) are recomputed on load by the same code that keeps
//! them during training, and JSON floats round-trip exactly, so a loaded model predicts
//! identically and continues learning bit-identically to one that was never saved.
//! A prior is not part of the file.

use std::collections::BTreeMap;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::config::LwprConfig;
use crate::error::{LwprError, Result};
use crate::model::Lwpr;
use crate::params::Params;
use crate::pool::{Kind, Pool};
use crate::stats::OutputStats;

/// Format tag written into every file.
pub const FORMAT: &str = "invdyn-lwpr/1";

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    format: String,
    n_in: usize,
    n_out: usize,
    config: LwprConfig,
    n_data: u64,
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

/// Entries of RF `k` that a field stores.
fn used(pool: &Pool, kind: Kind, stride: usize, k: usize) -> std::ops::Range<usize> {
    let o = k * stride;
    match kind {
        Kind::ProjVector => o..o + pool.n_reg[k] * pool.n,
        Kind::ProjScalar => o..o + pool.n_reg[k],
        _ => o..o + stride,
    }
}

fn to_file(model: &Lwpr) -> ModelFile {
    let outputs = model
        .pools
        .iter()
        .zip(&model.stats)
        .map(|(pool, stats)| {
            let mut fields = BTreeMap::new();
            for f in pool.fields() {
                if f.kind == Kind::Derived {
                    continue;
                }
                let mut v = Vec::new();
                for k in 0..pool.len {
                    v.extend_from_slice(&f.data[used(pool, f.kind, f.stride, k)]);
                }
                fields.insert(f.name.to_string(), v);
            }
            OutputFile {
                stats: stats.clone(),
                n_rfs: pool.len,
                n_projections: pool.n_reg[..pool.len].to_vec(),
                trustworthy: pool.trusted[..pool.len].to_vec(),
                fields,
            }
        })
        .collect();
    ModelFile {
        format: FORMAT.to_string(),
        n_in: model.params.n_in,
        n_out: model.params.n_out,
        config: model.config.clone(),
        n_data: model.n_data,
        mean_x: model.mean_x.clone(),
        var_x: model.var_x.clone(),
        outputs,
    }
}

fn invalid(msg: String) -> LwprError {
    LwprError::InvalidModel(msg)
}

fn finite(name: &str, v: &[f64]) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(invalid(format!("`{name}` holds non-finite values")))
    }
}

fn from_file(file: ModelFile) -> Result<Lwpr> {
    if file.format != FORMAT {
        return Err(invalid(format!(
            "unknown format `{}` (expected `{FORMAT}`)",
            file.format
        )));
    }
    let params = Params::new(&file.config, file.n_in, file.n_out)?;
    if file.outputs.len() != file.n_out {
        return Err(invalid(format!(
            "{} outputs stored, the model has {}",
            file.outputs.len(),
            file.n_out
        )));
    }
    if file.mean_x.len() != file.n_in || file.var_x.len() != file.n_in {
        return Err(invalid("input statistics have the wrong length".into()));
    }
    finite("mean_x", &file.mean_x)?;
    finite("var_x", &file.var_x)?;
    let mut model = Lwpr::from_parts(file.config, params);
    model.n_data = file.n_data;
    model.mean_x = file.mean_x;
    model.var_x = file.var_x;
    for (dim, out) in file.outputs.into_iter().enumerate() {
        let pool = &mut model.pools[dim];
        let len = out.n_rfs;
        if len > pool.cap {
            return Err(invalid(format!(
                "output {dim}: {len} receptive fields exceed max_rfs = {}",
                pool.cap
            )));
        }
        if out.n_projections.len() != len || out.trustworthy.len() != len {
            return Err(invalid(format!(
                "output {dim}: per-RF lists must have {len} entries"
            )));
        }
        for &r in &out.n_projections {
            if r == 0 || r > pool.rc {
                return Err(invalid(format!(
                    "output {dim}: {r} projections (allowed 1..={})",
                    pool.rc
                )));
            }
        }
        pool.len = len;
        pool.n_reg[..len].copy_from_slice(&out.n_projections);
        pool.trusted[..len].copy_from_slice(&out.trustworthy);
        let mut fields = out.fields;
        let n_reg = pool.n_reg.clone();
        let (n, ml) = (pool.n, pool.ml);
        for f in pool.fields_mut() {
            if f.kind == Kind::Derived {
                continue;
            }
            let v = fields
                .remove(f.name)
                .ok_or_else(|| invalid(format!("output {dim}: field `{}` is missing", f.name)))?;
            finite(f.name, &v)?;
            let per_rf = |k: usize| match f.kind {
                Kind::ProjVector => n_reg[k] * n,
                Kind::ProjScalar => n_reg[k],
                Kind::Vector => n,
                Kind::Metric => ml,
                _ => 1,
            };
            let total: usize = (0..len).map(per_rf).sum();
            if v.len() != total {
                return Err(invalid(format!(
                    "output {dim}: field `{}` has {} values, expected {total}",
                    f.name,
                    v.len()
                )));
            }
            let mut at = 0;
            for k in 0..len {
                let c = per_rf(k);
                f.data[k * f.stride..k * f.stride + c].copy_from_slice(&v[at..at + c]);
                at += c;
            }
        }
        if let Some(name) = fields.keys().next() {
            return Err(invalid(format!("output {dim}: unknown field `{name}`")));
        }
        for k in 0..len {
            pool.refresh_derived(k);
        }
        let mut stats = out.stats;
        stats.rfs = len;
        model.stats[dim] = stats;
    }
    Ok(model)
}

impl Serialize for Lwpr {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        to_file(self).serialize(s)
    }
}

impl<'de> Deserialize<'de> for Lwpr {
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let file = ModelFile::deserialize(d)?;
        from_file(file).map_err(serde::de::Error::custom)
    }
}

impl Lwpr {
    /// The whole model as compact JSON.
    pub fn to_json(&self) -> Result<String> {
        Ok(serde_json::to_string(self)?)
    }

    /// A model from JSON written by [`to_json`](Self::to_json) or [`save`](Self::save);
    /// every size and value is validated.
    pub fn from_json(text: &str) -> Result<Lwpr> {
        let file: ModelFile = serde_json::from_str(text)?;
        from_file(file)
    }

    /// Writes the model as JSON to `path`.
    pub fn save(&self, path: impl AsRef<std::path::Path>) -> Result<()> {
        use std::io::Write;
        let mut f = std::io::BufWriter::new(std::fs::File::create(path)?);
        serde_json::to_writer(&mut f, self)?;
        f.flush()?;
        Ok(())
    }

    /// Reads a model saved by [`save`](Self::save).
    pub fn load(path: impl AsRef<std::path::Path>) -> Result<Lwpr> {
        Self::from_json(&std::fs::read_to_string(path)?)
    }
}
