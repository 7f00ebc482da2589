//! The paper's eight layouts and passive, by name, and name-or-expression resolution.

use super::*;

// ---------------------------------------------------------------------------
// Presets
// ---------------------------------------------------------------------------

/// A named network.
#[derive(Clone, Debug)]
pub struct Topology {
    /// Preset name (`"passive"`, `"L1"` … `"L8"`) or, for user networks, the
    /// canonical expression.
    pub name: String,
    /// The canonical expression.
    pub expression: String,
    /// The parsed network.
    pub network: Network,
}

/// Names of the built-in layouts, in display order.
pub(crate) const PRESET_NAMES: [&str; 9] =
    ["passive", "L1", "L2", "L3", "L4", "L5", "L6", "L7", "L8"];

/// Expressions of the built-in layouts, in the order of [`PRESET_NAMES`].
pub(crate) const PRESET_EXPRESSIONS: [&str; 9] = [
    "K | c",
    "K | k - b - c",
    "K | b | c",
    "K | k - (b | c)",
    "K | b - (k | c)",
    "K | c - (k | b)",
    "K | b - c",
    "K | b | k - c",
    "K | c | b - k",
];

/// A built-in layout by name, case-insensitively (`"passive"`, `"L4"`,
/// `"l4"`). The returned name is spelled as in `PRESET_NAMES`.
pub fn preset(name: &str) -> Option<Topology> {
    let wanted = name.trim();
    PRESET_NAMES
        .iter()
        .zip(PRESET_EXPRESSIONS.iter())
        .find(|(n, _)| n.eq_ignore_ascii_case(wanted))
        .and_then(|(n, expr)| {
            parse(expr).ok().map(|network| Topology {
                name: (*n).to_string(),
                expression: (*expr).to_string(),
                network,
            })
        })
}

/// All built-in layouts, in the order of `PRESET_NAMES`.
pub fn presets() -> Vec<Topology> {
    PRESET_NAMES.iter().filter_map(|n| preset(n)).collect()
}

/// A preset by name, or else a network expression. For an expression, both
/// `name` and `expression` are the canonical expression. A bare word that is
/// neither a preset nor made of element symbols gives
/// [`NetworkError::UnknownTopology`]; anything else that fails to parse gives
/// the parser's error.
pub fn resolve(name_or_expr: &str) -> Result<Topology, NetworkError> {
    if let Some(t) = preset(name_or_expr) {
        return Ok(t);
    }
    match parse(name_or_expr) {
        Ok(network) => {
            let expression = network.to_expression();
            Ok(Topology {
                name: expression.clone(),
                expression,
                network,
            })
        }
        Err(err) => {
            let word = name_or_expr.trim();
            let looks_like_name = !word.is_empty()
                && word.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && word.chars().any(|c| Element::from_symbol(c).is_none());
            if looks_like_name {
                Err(NetworkError::UnknownTopology {
                    name: crate::validate::excerpt(word, 80),
                })
            } else {
                Err(err)
            }
        }
    }
}
