//! JSON helpers shared by every layer's reports.

use serde_json::{json, Value};

/// A JSON number, or null where the value is not finite (JSON has no NaN).
pub(crate) fn json_number(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}
