//! Canonical forms of networks: series and parallel groups flattened and
//! their members sorted, indices ignored (elements of one kind are
//! interchangeable); the canonical key, the stable id and the preset a
//! network equals. The member order is documented in [`super::enumerate`]'s
//! module documentation.

use std::cmp::Ordering;
use std::sync::OnceLock;

use super::{parse, Element, Network, Symbol, PRESET_EXPRESSIONS, PRESET_NAMES};

// ---------------------------------------------------------------------------
// Canonical form
// ---------------------------------------------------------------------------

/// A canonical (sorted, flattened, unindexed) network with its key.
#[derive(Clone, Debug)]
pub(super) struct Node {
    pub(super) net: Network,
    pub(super) key: String,
    pub(super) size: usize,
}

impl Node {
    pub(super) fn element(e: Element) -> Node {
        Node {
            net: Network::Element(Symbol::plain(e)),
            key: e.symbol().to_string(),
            size: 1,
        }
    }
}

/// The canonical member order (see the module documentation).
fn member_order(a: &Node, b: &Node) -> Ordering {
    match (&a.net, &b.net) {
        (Network::Element(x), Network::Element(y)) => x.element.cmp(&y.element),
        (Network::Element(_), _) => Ordering::Less,
        (_, Network::Element(_)) => Ordering::Greater,
        _ => a.size.cmp(&b.size).then_with(|| a.key.cmp(&b.key)),
    }
}

/// A group of canonical members that are already non-series (for a series
/// group) or non-parallel (for a parallel group), sorted; its key is its
/// expression ([`Network::to_expression`]).
pub(super) fn make_group(mut members: Vec<Node>, series: bool) -> Node {
    members.sort_by(member_order);
    let size = members.iter().map(|m| m.size).sum();
    let nets = members.into_iter().map(|m| m.net).collect();
    let net = if series {
        Network::Series(nets)
    } else {
        Network::Parallel(nets)
    };
    Node {
        key: net.to_expression(),
        net,
        size,
    }
}

/// Canonical form of a normalised network.
pub(super) fn canon(n: &Network) -> Node {
    match n {
        Network::Element(s) => Node::element(s.element),
        Network::Series(m) => make_group(m.iter().map(canon).collect(), true),
        Network::Parallel(m) => make_group(m.iter().map(canon).collect(), false),
    }
}

/// The unindexed canonical key of any network (indices ignored, children sorted, groups flattened); equal keys ⇔ equal canonical form.
///
/// The key is the canonical expression of that form, e.g.
/// `canonical_key(&parse("(c1 | k2) - b | K")?) == "K | b - (k | c)"`.
pub(crate) fn canonical_key(n: &Network) -> String {
    canon(&n.normalised()).key
}

/// The canonical key of a network whose elements carry labels (a
/// design's values): the network normalised, every element written as
/// `label(symbol)`, every group's members sorted by their text and every
/// nested group in parentheses. Two networks that differ only in the order
/// of a group's members, in their nesting of same-kind groups or in the
/// names of their symbols (`k1` for `k`) have equal keys when their
/// labels agree element by element.
pub(crate) fn labelled_key(n: &Network, label: &dyn Fn(Symbol) -> String) -> String {
    fn walk(n: &Network, label: &dyn Fn(Symbol) -> String) -> String {
        let (members, join) = match n {
            Network::Element(s) => return label(*s),
            Network::Series(m) => (m, " - "),
            Network::Parallel(m) => (m, " | "),
        };
        let mut keys: Vec<String> = members
            .iter()
            .map(|c| match c {
                Network::Element(_) => walk(c, label),
                _ => format!("({})", walk(c, label)),
            })
            .collect();
        keys.sort();
        keys.join(join)
    }
    walk(&n.normalised(), label)
}

/// FNV-1a 64 of a key, as 12 lowercase hex digits (the top 48 bits).
pub(super) fn id_of(key: &str) -> String {
    format!("{:016x}", crate::hash::fnv1a(key))[..12].to_string()
}

/// A network's stable id: 12 hex digits of FNV-1a of its canonical key
/// (indices ignored), the same in every budget and list.
pub(crate) fn network_id(n: &Network) -> String {
    id_of(&canonical_key(n))
}

pub(super) fn preset_keys() -> &'static [(String, &'static str)] {
    static KEYS: OnceLock<Vec<(String, &'static str)>> = OnceLock::new();
    KEYS.get_or_init(|| {
        PRESET_NAMES
            .iter()
            .zip(PRESET_EXPRESSIONS.iter())
            .filter_map(|(name, expr)| parse(expr).ok().map(|n| (canonical_key(&n), *name)))
            .collect()
    })
}

/// The preset whose canonical form equals n's, if any.
pub(crate) fn preset_of(n: &Network) -> Option<&'static str> {
    let key = canonical_key(n);
    preset_keys()
        .iter()
        .find(|(k, _)| *k == key)
        .map(|(_, name)| *name)
}
