//! The record of what decided a table's rows: `DIR/chart.spec.json` (`reach.spec.json`,
//! `margin.spec.json`) beside the table, written atomically before the first row is appended.
//! It holds every setting of the spec that decides a row's numbers — the spec as the library
//! serialises it (margins, rate limit, field kind, ranges, `[hardware]`, seed, budget), less the
//! axes the sweep sets itself — the table's shard of the sweep (`[K, N]`, or `null`) and the
//! number of points of the whole sweep. A resumed run whose spec differs from the record is
//! refused, naming the first differing key, as is a merge of shards whose records differ; a
//! merge of shards that do not make the whole sweep names the missing shards, or the shard
//! whose run did not finish.
//!
//! A table written before tables had a record (or whose record was deleted) is accepted with a
//! warning: its rows are checked against the ranges of this run's spec (resume) or of the other
//! shards' record (merge), and a resume writes the record from then on.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};
use std::collections::BTreeMap;
use std::path::Path;
use uru3::design::optimisation::Spec;
use uru3::model::modes::Margins;
use uru3_answers::chart_rows::Kind;
use uru3_answers::io::atomic::write_atomically;
use uru3_answers::io::input::InputError;

/// Largest record file read (bytes): a record is under 2 kB; this only bounds the read.
const MAX_RECORD_BYTES: u64 = 1 << 20;

/// What decided a table's rows.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// The table it describes (`chart.csv`, `reach.csv` or `margin.csv`).
    pub table: String,
    /// The spec as the library serialises it, without the swept axes.
    pub spec: Map<String, Value>,
    /// The table's shard of the sweep, `[K, N]`; `None` for the whole sweep.
    pub shard: Option<[usize; 2]>,
    /// Points of the whole sweep.
    pub sweep_points: usize,
}

/// The keys of the spec that a table's sweep sets itself, so that they do not decide a row.
fn swept(kind: Kind) -> &'static [&'static str] {
    match kind {
        // Each point sets xi_x_max and zeta; the chart never frees zeta.
        Kind::Chart | Kind::Reach => &["xi_x_max", "zeta", "zeta_range"],
        // Each point sets the margins; the chart searches up to its own inclination and sets
        // the free range itself.
        Kind::Margin => &["xi_x_max", "zeta_range", "margins"],
    }
}

/// The fields of a recorded spec that decide which designs a row may hold.
#[derive(Deserialize)]
struct DesignRules {
    min_base_ratio: f64,
    min_height_ratio: f64,
    /// Absent from a margin table's record: its rows sweep the margins (and only design rows,
    /// of `chart.csv`, are checked against them).
    #[serde(default)]
    margins: Option<Margins>,
    separate_l3: bool,
}

impl Record {
    /// The record of rows computed now with `spec` (the shard `shard` of a sweep of
    /// `sweep_points` points).
    pub fn of(kind: Kind, spec: &Spec, shard: Option<(usize, usize)>, sweep_points: usize) -> Self {
        let mut map = match serde_json::to_value(spec) {
            Ok(Value::Object(m)) => m,
            _ => Map::new(),
        };
        for key in swept(kind) {
            map.remove(*key);
        }
        Record {
            table: kind.file().to_string(),
            spec: map,
            shard: shard.map(|(k, n)| [k, n]),
            sweep_points,
        }
    }

    /// The spec whose ranges a recorded table's rows are checked against: the recorded design
    /// rules on the default spec (the other settings do not decide a row's ranges).
    pub fn rules(&self, at: &Path) -> Result<Spec, InputError> {
        let r: DesignRules = serde_json::from_value(Value::Object(self.spec.clone()))
            .map_err(|e| InputError(format!("{}: spec: {e}", at.display())))?;
        Ok(Spec {
            min_base_ratio: r.min_base_ratio,
            min_height_ratio: r.min_height_ratio,
            margins: r.margins.unwrap_or_default(),
            separate_l3: r.separate_l3,
            ..Spec::default()
        })
    }

    /// The first recorded setting in which `self` and `other` differ: its dotted key and the
    /// two values (`absent` for a key one of them lacks).
    pub fn spec_difference(&self, other: &Record) -> Option<(String, String, String)> {
        let (a, b) = (flatten(&self.spec), flatten(&other.spec));
        let keys: std::collections::BTreeSet<String> = a.keys().chain(b.keys()).cloned().collect();
        let shown = |v: Option<&String>| v.cloned().unwrap_or_else(|| "absent".into());
        keys.into_iter().find(|k| a.get(k) != b.get(k)).map(|k| {
            let (x, y) = (shown(a.get(&k)), shown(b.get(&k)));
            (k, x, y)
        })
    }

    /// Write the record to `path` atomically.
    pub fn write(&self, path: &Path) -> anyhow::Result<()> {
        let mut text = serde_json::to_string_pretty(self)?;
        text.push('\n');
        Ok(write_atomically(path, &text)?)
    }

    /// The record at `path`, if there is one. Only a regular file of at most 1 MiB is read.
    pub fn read(path: &Path) -> Result<Option<Record>, InputError> {
        let shown = path.display();
        let meta = match std::fs::metadata(path) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(InputError(format!("{shown}: cannot read: {e}"))),
        };
        if !meta.is_file() || meta.len() > MAX_RECORD_BYTES {
            return Err(InputError(format!(
                "{shown}: not a record uru3 chart wrote (a regular file under 1 MiB)"
            )));
        }
        let text = std::fs::read_to_string(path)
            .map_err(|e| InputError(format!("{shown}: cannot read: {e}")))?;
        let record: Record = serde_json::from_str(&text).map_err(|e| {
            InputError(format!(
                "{shown}:{}: not a record uru3 chart wrote: {e}",
                e.line()
            ))
        })?;
        Ok(Some(record))
    }
}

/// `key.sub = value text` of every leaf of a JSON object.
fn flatten(map: &Map<String, Value>) -> BTreeMap<String, String> {
    fn walk(prefix: &str, v: &Value, out: &mut BTreeMap<String, String>) {
        match v {
            Value::Object(m) => {
                for (k, v) in m {
                    let key = if prefix.is_empty() {
                        k.clone()
                    } else {
                        format!("{prefix}.{k}")
                    };
                    walk(&key, v, out);
                }
            }
            other => {
                out.insert(prefix.to_string(), other.to_string());
            }
        }
    }
    let mut out = BTreeMap::new();
    for (k, v) in map {
        walk(k, v, &mut out);
    }
    out
}

/// How many of a sweep's `total` points shard `k` of `n` runs: the indices `i < total` with
/// `i mod n = k`.
pub fn shard_points(k: usize, n: usize, total: usize) -> usize {
    if k >= total {
        0
    } else {
        (total - k).div_ceil(n)
    }
}

/// Whether the table file at `path` holds a row (a complete line after its header).
pub fn holds_rows(path: &Path) -> Result<bool, InputError> {
    if !path.exists() {
        return Ok(false);
    }
    let bytes = super::table::read_table_file(path)?;
    Ok(bytes.iter().filter(|&&b| b == b'\n').count() >= 2)
}
