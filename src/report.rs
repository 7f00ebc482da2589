//! Writers: atomic file output and JSON helpers.
//!
//! Every file is written to a temporary sibling and renamed into place, so a
//! crash or a full disk never leaves a half-written result behind.

use std::fs;
use std::io::Write;
use std::path::Path;

use serde_json::{json, Map, Value};

use crate::engine::metrics::{Metrics, METRIC_NAMES};

/// Writes `bytes` to `path` atomically (temporary file + fsync + rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    fs::rename(&tmp, path).inspect_err(|_| {
        let _ = fs::remove_file(&tmp);
    })
}

/// A JSON number, or null where the value is not finite (JSON has no NaN).
pub fn json_number(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// Metrics as a JSON object keyed by metric name.
pub fn metrics_json(m: &Metrics) -> Value {
    let mut map = Map::new();
    for ((name, _), v) in METRIC_NAMES.iter().zip(m.to_array()) {
        map.insert(name.to_string(), json_number(v));
    }
    Value::Object(map)
}
