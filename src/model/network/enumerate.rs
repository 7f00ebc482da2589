//! Exhaustive enumeration of series-parallel networks within an element
//! budget: exact counting first, then explicit listing.
//!
//! # What is listed
//!
//! Every distinct series-parallel network with at most `b` inerters, `k`
//! springs and `c` dampers (and at least one element). "Distinct" is taken
//! in *canonical form*:
//!
//! * series and parallel groups are n-ary (no series directly inside a
//!   series, no parallel directly inside a parallel, at least two members)
//!   and unordered;
//! * elements of one kind are interchangeable: `k1` and `k2` are labels, so
//!   the canonical form is taken on the unindexed tree;
//! * there are no redundant branches: no group has two members that are equal
//!   in canonical form (`k | k` is one spring, and so are `k - k` up to its
//!   value; `(k - c) | (k - c)` is one `k - c`).
//!
//! With a supporting spring every listed network is `K | N`, where `N` is an
//! enumerated network that is not a lone spring and, if `N` is a parallel
//! group, has no plain spring as a direct member (such a spring would merge
//! into `K`). The listed network is `K | N` with `N`'s members spliced in when
//! `N` is parallel.
//!
//! # Canonical member order
//!
//! Members of a group are sorted by:
//!
//! 1. elements before groups;
//! 2. elements by kind in the order `K`, `k`, `c`, `b` ([`Element`]'s order);
//! 3. groups by their number of elements, then by their canonical key
//!    (byte-wise string order).
//!
//! The canonical key ([`canonical_key`]) is the expression of the sorted,
//! flattened, unindexed tree (`K | b - (k | c)`), so it is readable and
//! parses back to the same canonical form. Listings are ordered by number of
//! elements, then canonical key.
//!
//! # Counting
//!
//! With `E(v)` = 1 for a unit vector and `S(v)`, `P(v)` the numbers of
//! canonical series and parallel groups with element-count vector `v`, a
//! series group is a set of at least two distinct non-series members (an
//! element or a parallel group) whose vectors sum to `v`, and dually for a
//! parallel group, so by induction `S(v) = P(v)` and there are
//! `n(u) = E(u) + P(u)` candidate members of each kind with vector `u`.
//! Processing vectors by increasing total size, the bounded knapsack
//! `Π_u (1 + x^u)^n(u)` over the items already added (all of a smaller size)
//! holds, at every vector `v` of the current size, the number of sets with at
//! least two members summing to `v`: that is `P(v)`. Arithmetic saturates at
//! `u128::MAX`.

use std::collections::HashMap;

use super::canonical::{canon, id_of, make_group, preset_keys, Node};
use super::{Element, ElementValues, Network, NetworkError, Symbol};

// ---------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------

/// Everything that can go wrong while parsing a budget or enumerating.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub(crate) enum EnumerateError {
    /// The budget allows more networks than the bound.
    #[error(
        "element budget {budget} gives {count} networks, more than the bound of {bound}; lower a count"
    )]
    TooMany {
        /// Exact number of networks the budget gives (saturates at
        /// `u128::MAX`).
        count: u128,
        /// The bound that was exceeded.
        bound: usize,
        /// The budget, as [`Budget::to_text`] writes it.
        budget: String,
    },

    /// The budget text is empty.
    #[error("empty element budget {text:?}: give field=count pairs for b (inerters), k (springs), c (dampers), each count in 0..=9, e.g. \"b=1,k=2,c=2\"")]
    EmptyBudget {
        /// The text as given.
        text: String,
    },

    /// An entry of the budget is not `field=count`.
    #[error("element budget {text:?}: entry {entry:?} is not field=count; the fields are b (inerters), k (springs), c (dampers), each count in 0..=9, e.g. \"b=1,k=2,c=2\"")]
    BadEntry {
        /// The offending entry.
        entry: String,
        /// The text as given.
        text: String,
    },

    /// A field other than `b`, `k`, `c`.
    #[error("element budget {text:?}: unknown field {field:?}; the fields are b (inerters), k (springs), c (dampers), each count in 0..=9")]
    UnknownField {
        /// The unknown field name.
        field: String,
        /// The text as given.
        text: String,
    },

    /// A field given more than once.
    #[error("element budget {text:?}: field {field} is given more than once; give each of b, k, c at most once, each count in 0..=9")]
    DuplicateField {
        /// The repeated field.
        field: char,
        /// The text as given.
        text: String,
    },

    /// A count that is not a whole number in 0..=9.
    #[error("element budget {text:?}: the count of field {field} must be a whole number in 0..=9, not {value:?}")]
    BadCount {
        /// The field.
        field: char,
        /// The count as given.
        value: String,
        /// The budget text.
        text: String,
    },

    /// Every count is zero.
    #[error("element budget {text:?} has no elements: at least one of b, k, c must be in 1..=9")]
    NoElements {
        /// The text as given.
        text: String,
    },

    /// Internal error: the explicit enumeration disagrees with the count.
    #[error("internal error: budget {budget} (support: {support}) counts {counted} networks but enumerates {enumerated}")]
    CountMismatch {
        /// The budget.
        budget: String,
        /// Whether a supporting spring was added.
        support: bool,
        /// The count of [`count_networks`].
        counted: u128,
        /// The number enumerated.
        enumerated: usize,
    },

    /// Two different networks got the same id.
    #[error("id collision: {first:?} and {second:?} both hash to {id}")]
    IdCollision {
        /// The shared id.
        id: String,
        /// The canonical key of the first network.
        first: String,
        /// The canonical key of the second network.
        second: String,
    },

    /// An enumerated network could not be realised.
    #[error("network {expression:?} could not be realised: {source}")]
    Realise {
        /// The network's expression.
        expression: String,
        /// The realisation error.
        #[source]
        source: NetworkError,
    },
}

// ---------------------------------------------------------------------------
// Budget
// ---------------------------------------------------------------------------

/// Element budget of an enumeration.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub struct Budget {
    /// Most inerters `b`, 0..=9.
    pub inerters: usize,
    /// Most springs `k` (not counting the supporting spring `K`), 0..=9.
    pub springs: usize,
    /// Most dampers `c`, 0..=9.
    pub dampers: usize,
}

/// Highest count of one kind in a [`Budget`] (the highest symbol index).
const MAX_COUNT: usize = super::MAX_INDEX as usize;

impl Budget {
    /// Parses "b=1,k=2,c=2" (any order, each at most once, missing = 0, each 0..=9, at least one > 0); errors name the field and the allowed range. Keys b, k, c only.
    ///
    /// Whitespace around entries, names and counts is ignored.
    pub(crate) fn parse(text: &str) -> Result<Budget, EnumerateError> {
        if text.trim().is_empty() {
            return Err(EnumerateError::EmptyBudget {
                text: text.to_string(),
            });
        }
        let mut counts: [Option<usize>; 3] = [None; 3];
        for entry in text.split(',') {
            let Some((name, value)) = entry.split_once('=') else {
                return Err(EnumerateError::BadEntry {
                    entry: entry.trim().to_string(),
                    text: text.to_string(),
                });
            };
            let name = name.trim();
            let (slot, field) = match name {
                "b" => (0, 'b'),
                "k" => (1, 'k'),
                "c" => (2, 'c'),
                "" => {
                    return Err(EnumerateError::BadEntry {
                        entry: entry.trim().to_string(),
                        text: text.to_string(),
                    })
                }
                _ => {
                    return Err(EnumerateError::UnknownField {
                        field: name.to_string(),
                        text: text.to_string(),
                    })
                }
            };
            if counts[slot].is_some() {
                return Err(EnumerateError::DuplicateField {
                    field,
                    text: text.to_string(),
                });
            }
            let value = value.trim();
            let count = value
                .parse::<usize>()
                .ok()
                .filter(|n| *n <= MAX_COUNT && value.bytes().all(|b| b.is_ascii_digit()))
                .ok_or_else(|| EnumerateError::BadCount {
                    field,
                    value: value.to_string(),
                    text: text.to_string(),
                })?;
            counts[slot] = Some(count);
        }
        let budget = Budget {
            inerters: counts[0].unwrap_or(0),
            springs: counts[1].unwrap_or(0),
            dampers: counts[2].unwrap_or(0),
        };
        if budget.total() == 0 {
            return Err(EnumerateError::NoElements {
                text: text.to_string(),
            });
        }
        Ok(budget)
    }

    /// "b=1,k=2,c=2"
    pub(crate) fn to_text(self) -> String {
        format!("b={},k={},c={}", self.inerters, self.springs, self.dampers)
    }

    fn total(&self) -> usize {
        self.inerters + self.springs + self.dampers
    }

    /// Checks that every count is in 0..=9 (a hand-built budget may not be).
    fn check(&self) -> Result<(), EnumerateError> {
        for (field, n) in [
            ('b', self.inerters),
            ('k', self.springs),
            ('c', self.dampers),
        ] {
            if n > MAX_COUNT {
                return Err(EnumerateError::BadCount {
                    field,
                    value: n.to_string(),
                    text: self.to_text(),
                });
            }
        }
        Ok(())
    }
}

/// The default bound on a listing.
pub const MAX_NETWORKS: usize = 10_000;

/// The largest bound `enumerate` takes: a listing of this many networks
/// holds under 1 GiB (about 1.9 kB a network while it is enumerated and
/// realised: 511 MB for the 265 150 of b=3,k=4,c=3). A larger bound is
/// taken as this one, so no listing beyond it is ever materialised.
pub const MAX_LISTING: usize = 500_000;

// ---------------------------------------------------------------------------
// Element-count vectors
// ---------------------------------------------------------------------------

/// Vectors `[springs, dampers, inerters]` within a budget, flattened.
struct Space {
    dims: [usize; 3],
}

type Vector = [usize; 3];

/// The element kinds of the vector coordinates.
const KINDS: [Element; 3] = [Element::Spring, Element::Damper, Element::Inerter];

impl Space {
    fn new(budget: Budget) -> Space {
        Space {
            dims: [budget.springs + 1, budget.dampers + 1, budget.inerters + 1],
        }
    }

    fn len(&self) -> usize {
        self.dims.iter().product()
    }

    fn index(&self, v: Vector) -> usize {
        (v[0] * self.dims[1] + v[1]) * self.dims[2] + v[2]
    }

    fn vector(&self, i: usize) -> Vector {
        [
            i / (self.dims[1] * self.dims[2]),
            (i / self.dims[2]) % self.dims[1],
            i % self.dims[2],
        ]
    }

    /// Indices of the non-zero vectors, grouped by total size (entry `s`
    /// holds the vectors of size `s`; entry 0 is empty).
    fn by_size(&self) -> Vec<Vec<usize>> {
        let max = self.dims.iter().map(|d| d - 1).sum::<usize>();
        let mut out = vec![Vec::new(); max + 1];
        for i in 1..self.len() {
            let v = self.vector(i);
            out[v.iter().sum::<usize>()].push(i);
        }
        out
    }
}

fn fits(u: Vector, rem: Vector) -> bool {
    u.iter().zip(rem.iter()).all(|(a, b)| a <= b)
}

fn minus(a: Vector, b: Vector) -> Vector {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn unit_kind(v: Vector) -> Option<Element> {
    match v {
        [1, 0, 0] => Some(KINDS[0]),
        [0, 1, 0] => Some(KINDS[1]),
        [0, 0, 1] => Some(KINDS[2]),
        _ => None,
    }
}

// ---------------------------------------------------------------------------
// Counting
// ---------------------------------------------------------------------------

/// `C(n, j)`, saturating at `u128::MAX`.
fn binomial(n: u128, j: usize) -> u128 {
    let mut c: u128 = 1;
    for i in 0..j as u128 {
        if i >= n {
            return 0;
        }
        // c = C(n, i) and C(n, i)·(n − i) = C(n, i + 1)·(i + 1) exactly.
        c = match c.checked_mul(n - i) {
            Some(x) => x / (i + 1),
            None => return u128::MAX,
        };
    }
    c
}

/// Multiplies the set-count table by `(1 + x^u)^n`.
fn add_item(space: &Space, table: &mut [u128], u: Vector, n: u128) {
    let max_j = (0..3)
        .filter(|&d| u[d] > 0)
        .map(|d| (space.dims[d] - 1) / u[d])
        .min()
        .unwrap_or(0);
    let binomials: Vec<u128> = (0..=max_j).map(|j| binomial(n, j)).collect();
    // Descending: every w − j·u (j ≥ 1) has a lower index, still unchanged.
    for w in (0..table.len()).rev() {
        let wv = space.vector(w);
        let mut acc = table[w];
        for (j, &c) in binomials.iter().enumerate().skip(1) {
            let ju = [j * u[0], j * u[1], j * u[2]];
            if c == 0 || !fits(ju, wv) {
                break;
            }
            acc = acc.saturating_add(c.saturating_mul(table[space.index(minus(wv, ju))]));
        }
        table[w] = acc;
    }
}

/// Exact number of networks `enumerate` lists (DP, no enumeration).
///
/// Saturates at `u128::MAX`. Meant for counts in 0..=9 (larger budgets are
/// counted too, in time growing with the square of the number of vectors).
pub(crate) fn count_networks(budget: Budget, support: bool) -> u128 {
    let space = Space::new(budget);
    let spring = [1, 0, 0];
    // Sets of distinct non-parallel (equivalently non-series) networks, by
    // vector: all of them, and those without the lone spring element.
    let mut sets = vec![0u128; space.len()];
    let mut sets_no_spring = vec![0u128; space.len()];
    sets[0] = 1;
    sets_no_spring[0] = 1;
    let mut total: u128 = 0;
    for level in space.by_size() {
        let mut items = Vec::with_capacity(level.len());
        for &i in &level {
            let v = space.vector(i);
            let e = u128::from(unit_kind(v).is_some());
            let p = sets[i]; // items so far are all smaller: ≥ 2 members
            total = total.saturating_add(e.saturating_add(p.saturating_mul(2)));
            items.push((v, e.saturating_add(p)));
        }
        for (v, n) in items {
            add_item(&space, &mut sets, v, n);
            if v != spring {
                add_item(&space, &mut sets_no_spring, v, n);
            }
        }
    }
    if !support || budget.springs == 0 {
        return total;
    }
    // Excluded: the lone spring, and parallel groups with the spring element
    // as a member: {k} ∪ X for X a non-empty set of distinct non-parallel
    // networks without the spring element, summing to v − e_k.
    let mut excluded: u128 = 1;
    for w in 1..space.len() {
        let wv = space.vector(w);
        if wv[0] < budget.springs {
            excluded = excluded.saturating_add(sets_no_spring[w]);
        }
    }
    total.saturating_sub(excluded)
}

// ---------------------------------------------------------------------------
// Enumeration
// ---------------------------------------------------------------------------

/// One enumerated network.
#[derive(Clone, Debug, PartialEq)]
pub struct Enumerated {
    /// Stable id: 12 lowercase hex digits of FNV-1a 64 of the unindexed canonical key (the same network gets the same id in every budget).
    ///
    /// The digits are the top 48 bits of the hash.
    pub id: String,
    /// The network with indexed symbols.
    pub network: Network,
    /// network.to_expression(), e.g. "K | b1 - (k1 | c1)".
    pub expression: String,
    /// The preset (passive, L1..L8) it equals in canonical form, if any.
    pub preset: Option<&'static str>,
    /// Number of network states (Realisation::order()) at generic element values: K = 25000, k_i = 20000·(1 + 0.137 i), c_i = 1500·(1 + 0.173 i), b_i = 300·(1 + 0.119 i) (distinct values so no accidental pole-zero cancellation).
    pub order: usize,
    /// Number of elements (including K when support).
    pub elements: usize,
}

/// Appends every set of at least two distinct members (strictly increasing
/// `(group, position)`) from `lists` summing to `rem`, as a group.
#[allow(clippy::too_many_arguments)]
fn collect_sets<'a>(
    space: &Space,
    lists: &'a [Vec<Node>],
    groups: &[usize],
    rem: Vector,
    start: (usize, usize),
    chosen: &mut Vec<&'a Node>,
    series: bool,
    out: &mut Vec<Node>,
) {
    if rem == [0, 0, 0] {
        if chosen.len() >= 2 {
            out.push(make_group(
                chosen.iter().map(|n| (*n).clone()).collect(),
                series,
            ));
        }
        return;
    }
    for (g, &vi) in groups.iter().enumerate().skip(start.0) {
        let u = space.vector(vi);
        if !fits(u, rem) {
            continue;
        }
        let first = if g == start.0 { start.1 } else { 0 };
        for (i, node) in lists[vi].iter().enumerate().skip(first) {
            chosen.push(node);
            collect_sets(
                space,
                lists,
                groups,
                minus(rem, u),
                (g, i + 1),
                chosen,
                series,
                out,
            );
            chosen.pop();
        }
    }
}

/// Every canonical network with exactly each vector (index by vector).
fn enumerate_canonical(space: &Space) -> Vec<Vec<Node>> {
    // Elements and parallel groups (members of series groups), and elements
    // and series groups (members of parallel groups).
    let mut non_series: Vec<Vec<Node>> = vec![Vec::new(); space.len()];
    let mut non_parallel: Vec<Vec<Node>> = vec![Vec::new(); space.len()];
    let mut all: Vec<Vec<Node>> = vec![Vec::new(); space.len()];
    let mut smaller: Vec<usize> = Vec::new();
    for level in space.by_size() {
        for &i in &level {
            let v = space.vector(i);
            let mut series = Vec::new();
            let mut parallel = Vec::new();
            let mut chosen = Vec::new();
            collect_sets(
                space,
                &non_series,
                &smaller,
                v,
                (0, 0),
                &mut chosen,
                true,
                &mut series,
            );
            collect_sets(
                space,
                &non_parallel,
                &smaller,
                v,
                (0, 0),
                &mut chosen,
                false,
                &mut parallel,
            );
            let element: Vec<Node> = unit_kind(v).map(Node::element).into_iter().collect();
            non_series[i] = element
                .iter()
                .cloned()
                .chain(parallel.iter().cloned())
                .collect();
            non_parallel[i] = element
                .iter()
                .cloned()
                .chain(series.iter().cloned())
                .collect();
            all[i] = element.into_iter().chain(series).chain(parallel).collect();
        }
        smaller.extend_from_slice(&level);
    }
    all
}

/// Indexes every element but `K` per kind in order of appearance.
fn indexed(n: &Network, next: &mut [u8; 3]) -> Network {
    match n {
        Network::Element(s) => match KINDS.iter().position(|k| *k == s.element) {
            Some(row) => {
                next[row] += 1;
                Network::Element(Symbol::indexed(s.element, next[row]).unwrap_or(*s))
            }
            None => Network::Element(*s),
        },
        Network::Series(m) => Network::Series(m.iter().map(|c| indexed(c, next)).collect()),
        Network::Parallel(m) => Network::Parallel(m.iter().map(|c| indexed(c, next)).collect()),
    }
}

/// The generic values of [`Enumerated::order`].
fn generic_values() -> ElementValues {
    let mut v = ElementValues::new(25000.0, 20000.0, 1500.0, 300.0);
    for i in 1..=super::MAX_INDEX {
        let x = f64::from(i);
        let set = [
            (Element::Spring, 20000.0 * (1.0 + 0.137 * x)),
            (Element::Damper, 1500.0 * (1.0 + 0.173 * x)),
            (Element::Inerter, 300.0 * (1.0 + 0.119 * x)),
        ];
        for (e, value) in set {
            if let Some(s) = Symbol::indexed(e, i) {
                v.set(s, value);
            }
        }
    }
    v
}

/// Every network within the budget, in a stable order: by number of elements, then canonical key. Err(TooMany) above `bound`.
///
/// The count ([`count_networks`]) is checked against the bound (at most
/// [`MAX_LISTING`]) before anything is enumerated.
///
/// # Errors
/// [`EnumerateError::BadCount`] for a count above 9,
/// [`EnumerateError::TooMany`] above `bound`, and the internal errors
/// [`EnumerateError::CountMismatch`], [`EnumerateError::IdCollision`] and
/// [`EnumerateError::Realise`].
pub(crate) fn enumerate(
    budget: Budget,
    support: bool,
    bound: usize,
) -> Result<Vec<Enumerated>, EnumerateError> {
    budget.check()?;
    let bound = bound.min(MAX_LISTING);
    let count = count_networks(budget, support);
    if count > bound as u128 {
        return Err(EnumerateError::TooMany {
            count,
            bound,
            budget: budget.to_text(),
        });
    }
    let space = Space::new(budget);
    let spring = Network::Element(Symbol::plain(Element::Spring));
    let mut listed: Vec<Node> = Vec::new();
    for node in enumerate_canonical(&space).into_iter().flatten() {
        if !support {
            listed.push(node);
            continue;
        }
        let merges = match &node.net {
            Network::Element(s) => s.element == Element::Spring,
            Network::Parallel(m) => m.contains(&spring),
            Network::Series(_) => false,
        };
        if !merges {
            let with_k = Network::Parallel(vec![
                Network::Element(Symbol::plain(Element::SupportSpring)),
                node.net,
            ]);
            listed.push(canon(&with_k.normalised()));
        }
    }
    if listed.len() as u128 != count {
        return Err(EnumerateError::CountMismatch {
            budget: budget.to_text(),
            support,
            counted: count,
            enumerated: listed.len(),
        });
    }
    listed.sort_by(|a, b| a.size.cmp(&b.size).then_with(|| a.key.cmp(&b.key)));

    let values = generic_values();
    let mut seen: HashMap<String, String> = HashMap::with_capacity(listed.len());
    let mut out = Vec::with_capacity(listed.len());
    for node in listed {
        let id = id_of(&node.key);
        if let Some(first) = seen.get(&id) {
            return Err(EnumerateError::IdCollision {
                id,
                first: first.clone(),
                second: node.key,
            });
        }
        seen.insert(id.clone(), node.key.clone());
        let network = indexed(&node.net, &mut [0; 3]);
        let expression = network.to_expression();
        let order = network
            .realise(&values)
            .map_err(|source| EnumerateError::Realise {
                expression: expression.clone(),
                source,
            })?
            .order();
        let preset = preset_keys()
            .iter()
            .find(|(k, _)| *k == node.key)
            .map(|(_, name)| *name);
        out.push(Enumerated {
            id,
            network,
            expression,
            preset,
            order,
            elements: node.size,
        });
    }
    Ok(out)
}
