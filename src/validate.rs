//! Range checks and the error they raise: the bottom layer, imported by
//! the model and the config alike (so neither imports the other for it).

use thiserror::Error;

/// A configuration value that cannot be used.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ConfigError {
    #[error("{field} = {value} is out of range: allowed {allowed}")]
    OutOfRange {
        field: String,
        value: f64,
        allowed: String,
    },
    #[error("{field}: {message}")]
    Invalid { field: String, message: String },
    #[error("cannot read config file {path}: {message}")]
    Io { path: String, message: String },
    #[error("config file {path}: {message}")]
    Parse { path: String, message: String },
}

/// Checks `lo ≤ value ≤ hi` and finiteness.
pub(crate) fn check_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            field: field.to_string(),
            value,
            allowed: format!("finite, {lo} to {hi}"),
        })
    }
}

/// Checks `value` finite and `value > 0` (and ≤ hi).
pub(crate) fn check_positive(field: &str, value: f64, hi: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 && value <= hi {
        Ok(())
    } else {
        Err(ConfigError::OutOfRange {
            field: field.to_string(),
            value,
            allowed: format!("finite, > 0 and ≤ {hi}"),
        })
    }
}

/// At most `max` characters of `text` around character `position`
/// (`…` where cut, and the whole length named); `text` itself where it is
/// short enough.
pub(crate) fn around(text: &str, position: usize, max: usize) -> String {
    let n = text.chars().count();
    if n <= max {
        return text.to_string();
    }
    let start = position.saturating_sub(max / 2).min(n - max);
    let window: String = text.chars().skip(start).take(max).collect();
    format!(
        "{}{window}{} ({n} characters, from character {start})",
        if start > 0 { "…" } else { "" },
        if start + max < n { "…" } else { "" }
    )
}

/// At most `max` characters of `text` for a message: the text itself when
/// short, else its start, "…" and how long it is.
pub fn excerpt(text: &str, max: usize) -> String {
    let n = text.chars().count();
    if n <= max {
        return text.to_string();
    }
    let head: String = text.chars().take(max).collect();
    format!("{head}… ({n} characters)")
}

/// Checks every count within `lo..=hi`; the message names `flag`.
pub(crate) fn check_counts(
    counts: &[usize],
    flag: &str,
    lo: usize,
    hi: usize,
) -> Result<(), String> {
    match counts.iter().find(|&&n| n < lo || n > hi) {
        Some(n) => Err(format!("{flag}: {n} is out of range: allowed {lo} to {hi}")),
        None => Ok(()),
    }
}

/// A comma-separated list of integers within `lo..=hi` (`--lanes
/// 1024,4096`); the message names `flag`.
pub fn parse_counts(text: &str, flag: &str, lo: usize, hi: usize) -> Result<Vec<usize>, String> {
    let mut out = Vec::new();
    for part in text.split(',').map(str::trim) {
        let n: usize = part.parse().map_err(|_| {
            format!(
                "{flag}: '{part}' is not a count; allowed: comma-separated integers {lo} to {hi}"
            )
        })?;
        check_counts(&[n], flag, lo, hi)?;
        out.push(n);
    }
    Ok(out)
}
