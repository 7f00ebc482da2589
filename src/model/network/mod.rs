//! Inerter-spring-damper (ISD) networks: parsing, exact admittance and
//! state-space realisation.
//!
//! # Why this module exists
//!
//! A passive suspension strut is usually a spring in parallel with a damper.
//! Adding an *inerter* (a two-terminal element whose force is proportional to
//! the relative acceleration of its terminals) opens up a whole family of
//! mechanical networks whose force law is a positive-real rational function of
//! the Laplace variable `s`. To compare such layouts we need three things from
//! one description of the network:
//!
//! 1. a compact, human-writable **expression language** (`K | b - (k | c)`), so
//!    that the command line and configuration files can name any
//!    series-parallel layout, not just the built-in presets;
//! 2. the **exact admittance** `Y(s) = N(s)/D(s)`, composed with a fixed
//!    recipe so that the coefficients of the preset layouts come out in the
//!    same (unnormalised) form as the published equations and can be checked
//!    against them term by term;
//! 3. a **time-domain realisation** that a fixed-step integrator can run:
//!    the part of `Y` that grows like `e·s` (an inertance, which belongs in the
//!    vehicle's mass matrix, because an explicit integrator cannot evaluate a
//!    force proportional to an acceleration it has not computed yet), a direct
//!    damping term, a static stiffness acting on relative displacement, and a
//!    small, well-scaled, strictly proper state-space model for the rest.
//!    The same matrices are later mirrored in `f32` on a GPU, which is why the
//!    realisation is minimal where possible and scaled with exact powers of
//!    two.
//!
//! # Sign convention and units
//!
//! The strut sits between a body corner and its wheel. The admittance maps the
//! relative velocity `Δv = ż_wheel − ż_body` (m/s) to the force acting on the
//! body `F` (N, positive up): `F(s) = Y(s)·Δv(s)`. Admittances are therefore in
//! N·s/m. Element admittances: spring `k/s`, damper `c`, inerter `b·s`.
//! Parallel elements add admittances, series elements add impedances `1/Y`.
//!
//! # Expression syntax
//!
//! * `K` supporting spring, `k` auxiliary spring, `c` damper, `b` inerter
//!   (case-sensitive). A symbol may appear more than once; every occurrence is
//!   a separate physical element with the same value.
//! * Indexed symbols `k1`…`k9`, `c1`…`c9`, `b1`…`b9` are elements of their
//!   kind with values of their own (`k1` and `k2` are two springs that can
//!   differ). An indexed value that is not given is the plain symbol's
//!   (`k1` is `k` until set). `K` takes no index.
//! * `-` joins in series, `|` in parallel; `-` binds tighter than `|`.
//! * Parentheses group; whitespace is ignored.
//!
//! `K | b - (k | c)` is the supporting spring in parallel with an inerter that
//! is in series with a spring-damper pair.

use std::fmt;
use std::str::FromStr;

mod admittance;
mod canonical;
mod enumerate;
mod error;
mod parser;
mod poly;
mod presets;
mod realisation;
mod roots;

pub use admittance::*;
pub(crate) use canonical::{canonical_key, labelled_key, network_id, preset_of};
pub use enumerate::*;
pub use error::*;
pub use parser::*;
use poly::*;
pub use presets::*;
pub use realisation::*;
use roots::*;

// ---------------------------------------------------------------------------
// Elements and their values
// ---------------------------------------------------------------------------

/// One of the four kinds of two-terminal element.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Element {
    /// `K`: the main (supporting) spring, N/m. Admittance `K/s`.
    SupportSpring,
    /// `k`: an auxiliary spring inside the network, N/m. Admittance `k/s`.
    Spring,
    /// `c`: a viscous damper, N·s/m. Admittance `c`.
    Damper,
    /// `b`: an inerter, kg. Admittance `b·s`.
    Inerter,
}

impl Element {
    /// All elements, in the order K, k, c, b.
    pub(crate) const ALL: [Element; 4] = [
        Element::SupportSpring,
        Element::Spring,
        Element::Damper,
        Element::Inerter,
    ];

    /// The expression symbol: `K`, `k`, `c` or `b`.
    pub(crate) fn symbol(&self) -> char {
        match self {
            Element::SupportSpring => 'K',
            Element::Spring => 'k',
            Element::Damper => 'c',
            Element::Inerter => 'b',
        }
    }

    /// The element for an expression symbol (case-sensitive).
    pub(crate) fn from_symbol(symbol: char) -> Option<Element> {
        match symbol {
            'K' => Some(Element::SupportSpring),
            'k' => Some(Element::Spring),
            'c' => Some(Element::Damper),
            'b' => Some(Element::Inerter),
            _ => None,
        }
    }

    /// A human-readable name, e.g. `"supporting spring"`.
    pub(crate) fn name(&self) -> &'static str {
        match self {
            Element::SupportSpring => "supporting spring",
            Element::Spring => "spring",
            Element::Damper => "damper",
            Element::Inerter => "inerter",
        }
    }

    /// The SI unit of the element's value.
    pub(crate) fn unit(&self) -> &'static str {
        match self {
            Element::SupportSpring | Element::Spring => "N/m",
            Element::Damper => "N·s/m",
            Element::Inerter => "kg",
        }
    }
}

impl fmt::Display for Element {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.symbol())
    }
}

/// Highest index of an indexed symbol (`k9`).
pub(crate) const MAX_INDEX: u8 = 9;

/// One element symbol of an expression: a kind and an index (0 for the
/// plain symbols `K`, `k`, `c`, `b`; 1–9 for `k1`…`b9`). Ordered by kind
/// (K, k, c, b), then index.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Symbol {
    pub element: Element,
    pub index: u8,
}

impl Symbol {
    /// The plain symbol of a kind (`k`).
    pub(crate) const fn plain(element: Element) -> Symbol {
        Symbol { element, index: 0 }
    }

    /// An indexed symbol (`k2`); `None` for an index outside 1–9 or for `K`.
    pub(crate) fn indexed(element: Element, index: u8) -> Option<Symbol> {
        (element != Element::SupportSpring && (1..=MAX_INDEX).contains(&index))
            .then_some(Symbol { element, index })
    }
}

impl From<Element> for Symbol {
    fn from(element: Element) -> Symbol {
        Symbol::plain(element)
    }
}

impl fmt::Display for Symbol {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.index == 0 {
            write!(f, "{}", self.element.symbol())
        } else {
            write!(f, "{}{}", self.element.symbol(), self.index)
        }
    }
}

/// Value slots per element kind: the plain symbol (index 0) and `…1`–`…9`.
pub(crate) const SLOTS: usize = MAX_INDEX as usize + 1;
/// Element kinds, the rows of a value map.
pub(crate) const KINDS: usize = Element::ALL.len();

impl Element {
    /// The element's row in value maps keyed by kind (K 0, k 1, c 2, b 3:
    /// the order of [`Element::ALL`]).
    pub(crate) const fn row(self) -> usize {
        match self {
            Element::SupportSpring => 0,
            Element::Spring => 1,
            Element::Damper => 2,
            Element::Inerter => 3,
        }
    }
}

impl Symbol {
    /// The symbol whose value this one reads: itself, except for an
    /// indexed `K` (which expressions never produce), which is `K`.
    pub(crate) const fn normalised(self) -> Symbol {
        match self.element {
            Element::SupportSpring => Symbol::plain(Element::SupportSpring),
            _ => self,
        }
    }
}

/// One axle's element values, keyed by symbol (element kind and index):
/// the plain values `K`, `k`, `c`, `b` (always set) and the own values of
/// the indexed symbols `k1`…`b9` (unset: the plain value of the kind).
/// Every occurrence of a symbol in a network uses the same value. A value
/// of exactly 0 removes the element (it becomes an open circuit, see
/// `Network::admittance`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElementValues {
    /// [kind, [`Element::row`]][index]; index 0 is always `Some`.
    values: [[Option<f64>; SLOTS]; KINDS],
}

impl ElementValues {
    /// Values in the order K (N/m), k (N/m), c (N·s/m), b (kg); no indexed
    /// symbol has its own value.
    pub fn new(support_spring: f64, spring: f64, damper: f64, inerter: f64) -> Self {
        let mut values = [[None; SLOTS]; KINDS];
        for (e, v) in Element::ALL
            .into_iter()
            .zip([support_spring, spring, damper, inerter])
        {
            values[e.row()][0] = Some(v);
        }
        ElementValues { values }
    }

    /// Every value's bits, keyed slot by slot (an unset indexed value as a
    /// pattern no value has): equal only for values equal bit for bit.
    /// What identifies a lane model's suspension; every key counts.
    pub(crate) fn key_bits(&self) -> impl Iterator<Item = u64> + '_ {
        const UNSET: u64 = 0x7ff8_dead_beef_0001;
        self.values
            .iter()
            .flatten()
            .map(|v| v.map_or(UNSET, f64::to_bits))
    }

    /// The value of one plain element kind, in its SI unit.
    pub(crate) fn get(&self, element: Element) -> f64 {
        self.values[element.row()][0].unwrap_or(0.0)
    }

    /// A symbol's own value: the plain value for a plain symbol, `None`
    /// for an indexed symbol that follows its kind.
    pub(crate) fn own(&self, symbol: Symbol) -> Option<f64> {
        let s = symbol.normalised();
        self.values[s.element.row()][s.index as usize]
    }

    /// The value of a symbol: an indexed symbol's own, or else its kind's.
    pub(crate) fn value(&self, symbol: Symbol) -> f64 {
        self.own(symbol).unwrap_or_else(|| self.get(symbol.element))
    }

    /// Sets a symbol's value (an indexed symbol's own; a plain symbol sets
    /// its kind's).
    pub fn set(&mut self, symbol: Symbol, value: f64) {
        self.set_own(symbol, Some(value));
    }

    /// These values with one symbol's value replaced.
    #[cfg(test)]
    pub(crate) fn with(mut self, symbol: impl Into<Symbol>, value: f64) -> Self {
        self.set(symbol.into(), value);
        self
    }

    /// Sets or clears an indexed symbol's own value (a plain value is
    /// never cleared).
    pub(crate) fn set_own(&mut self, symbol: Symbol, value: Option<f64>) {
        let s = symbol.normalised();
        if s.index == 0 && value.is_none() {
            return;
        }
        self.values[s.element.row()][s.index as usize] = value;
    }

    /// Checks that a symbol's value is finite and non-negative.
    pub(crate) fn check(&self, element: impl Into<Symbol>) -> Result<f64, NetworkError> {
        let element = element.into();
        let value = self.value(element);
        if value.is_finite() && value >= 0.0 {
            Ok(value)
        } else {
            Err(NetworkError::InvalidValue { element, value })
        }
    }
}

// ---------------------------------------------------------------------------
// Network tree
// ---------------------------------------------------------------------------

/// Maximum nesting depth of parentheses accepted by [`parse`].
pub(crate) const MAX_NESTING: usize = 128;

/// The largest degree of an admittance's polynomials that
/// [`Network::admittance`] composes (the engine simulates networks of at
/// most six states; the bound keeps a huge network's refusal fast).
pub(crate) const MAX_DEGREE: usize = 64;

/// A series-parallel network of elements.
///
/// Networks produced by [`parse`] are *normalised*: groups have at least two
/// members and never directly contain a group of the same kind (nested
/// groups of the same kind are flattened, which does not change the
/// admittance because both compositions are associative).
///
/// The methods recurse over the tree. The depth of parsed networks is
/// bounded through `MAX_NESTING`; networks built by hand should stay
/// similarly shallow.
#[derive(Clone, Debug, PartialEq)]
pub enum Network {
    /// A single element.
    Element(Symbol),
    /// Members joined end to end: impedances add.
    Series(Vec<Network>),
    /// Members side by side: admittances add.
    Parallel(Vec<Network>),
}

impl Network {
    /// The canonical expression: minimal parentheses, single spaces around
    /// operators, e.g. `"K | b - (k | c)"`.
    ///
    /// The expression describes [`Network::normalised`], so
    /// `parse(&n.to_expression()) == Ok(n.normalised())` for every network
    /// without empty groups (and `== Ok(n)` for every parsed network). An
    /// empty group is written as `()`, which does not parse.
    pub(crate) fn to_expression(&self) -> String {
        let mut out = String::new();
        write_expression(&self.normalised(), &mut out);
        out
    }

    /// Whether the network contains at least one element of kind `e`
    /// (plain or indexed).
    #[cfg(test)]
    pub(crate) fn uses(&self, e: Element) -> bool {
        match self {
            Network::Element(x) => x.element == e,
            Network::Series(m) | Network::Parallel(m) => m.iter().any(|n| n.uses(e)),
        }
    }

    /// The distinct symbols of the network, in [`Symbol`] order.
    pub(crate) fn symbols(&self) -> Vec<Symbol> {
        fn walk(n: &Network, out: &mut std::collections::BTreeSet<Symbol>) {
            match n {
                Network::Element(s) => {
                    out.insert(*s);
                }
                Network::Series(m) | Network::Parallel(m) => m.iter().for_each(|c| walk(c, out)),
            }
        }
        let mut set = std::collections::BTreeSet::new();
        walk(self, &mut set);
        set.into_iter().collect()
    }

    /// Number of element occurrences in the network.
    #[cfg(test)]
    pub(crate) fn element_count(&self) -> usize {
        match self {
            Network::Element(_) => 1,
            Network::Series(m) | Network::Parallel(m) => m.iter().map(Network::element_count).sum(),
        }
    }

    /// The same network with single-member groups replaced by their member
    /// and nested groups of the same kind flattened into their parent.
    /// Member order is preserved, so the admittance is unchanged.
    pub(crate) fn normalised(&self) -> Network {
        match self {
            Network::Element(e) => Network::Element(*e),
            Network::Series(m) => group(m.iter().map(Network::normalised).collect(), true),
            Network::Parallel(m) => group(m.iter().map(Network::normalised).collect(), false),
        }
    }

    /// The exact admittance `Y(s) = N(s)/D(s)` in N·s/m for the given values.
    ///
    /// Recipe (kept fixed so that coefficients are reproducible):
    /// 1. every used element's value is checked (finite, ≥ 0); an element of
    ///    value exactly 0 is an open circuit. A series chain with an open
    ///    member is open, open members of a parallel group vanish, a parallel
    ///    group with no members left is open. A fully open network has
    ///    `Y = 0` (numerator `[0]`, denominator `[1]`).
    /// 2. The remaining network is composed by a left fold in expression
    ///    order: parallel `N = N1·D2 + N2·D1, D = D1·D2`; series
    ///    `N = N1·N2, D = N1·D2 + N2·D1`; spring `k/s`, damper `c/1`,
    ///    inerter `b·s/1`.
    /// 3. Common factors `s^m` are cancelled and leading zeros stripped. No
    ///    other normalisation is applied.
    ///
    /// # Errors
    /// [`NetworkError::InvalidValue`] for a used element whose value is
    /// negative or not finite, [`NetworkError::EmptyGroup`] for a hand-built
    /// network with an empty group, [`NetworkError::NonFinite`] if the
    /// coefficients overflow.
    pub fn admittance(&self, v: &ElementValues) -> Result<Admittance, NetworkError> {
        self.check_values(v)?;
        let reduced = match reduce(self, v)? {
            None => return Ok(Admittance::zero()),
            Some(r) => r,
        };
        let (mut num, mut den) = compose(&reduced, v)?;
        cancel_common_s(&mut num, &mut den);
        strip_leading_zeros(&mut num);
        strip_leading_zeros(&mut den);
        if num.iter().chain(den.iter()).any(|x| !x.is_finite()) {
            return Err(NetworkError::NonFinite {
                what: "an admittance coefficient",
            });
        }
        Ok(Admittance {
            numerator: num,
            denominator: den,
        })
    }

    /// A time-domain realisation of the admittance for the given values; see
    /// [`Realisation`] for the meaning of the parts.
    ///
    /// Same as `self.admittance(v)?.realise()`; see `Admittance::realise`.
    ///
    /// # Errors
    /// Invalid element values, and the errors of `Admittance::realise`.
    pub fn realise(&self, v: &ElementValues) -> Result<Realisation, NetworkError> {
        self.admittance(v)?.realise()
    }

    fn check_values(&self, v: &ElementValues) -> Result<(), NetworkError> {
        for s in self.symbols() {
            v.check(s)?;
        }
        Ok(())
    }
}

impl fmt::Display for Network {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.to_expression())
    }
}

impl FromStr for Network {
    type Err = NetworkError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        parse(s)
    }
}

/// Builds a normalised group from already normalised members.
fn group(members: Vec<Network>, series: bool) -> Network {
    let mut flat = Vec::with_capacity(members.len());
    for m in members {
        match (m, series) {
            (Network::Series(inner), true) | (Network::Parallel(inner), false) => {
                flat.extend(inner)
            }
            (other, _) => flat.push(other),
        }
    }
    if flat.len() == 1 {
        flat.pop().unwrap_or(Network::Series(Vec::new()))
    } else if series {
        Network::Series(flat)
    } else {
        Network::Parallel(flat)
    }
}

fn write_expression(n: &Network, out: &mut String) {
    match n {
        Network::Element(e) => out.push_str(&e.to_string()),
        Network::Series(m) | Network::Parallel(m) if m.is_empty() => out.push_str("()"),
        Network::Series(m) => {
            for (i, child) in m.iter().enumerate() {
                if i > 0 {
                    out.push_str(" - ");
                }
                let paren = !matches!(child, Network::Element(_));
                write_child(child, paren, out);
            }
        }
        Network::Parallel(m) => {
            for (i, child) in m.iter().enumerate() {
                if i > 0 {
                    out.push_str(" | ");
                }
                let paren = matches!(child, Network::Parallel(_));
                write_child(child, paren, out);
            }
        }
    }
}

fn write_child(child: &Network, paren: bool, out: &mut String) {
    if paren {
        out.push('(');
        write_expression(child, out);
        out.push(')');
    } else {
        write_expression(child, out);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balancing_is_an_exact_power_of_two_similarity() {
        let p = [1e-3, 5000.0, 3e4, 2.5e4];
        let original = companion(&p);
        let mut a = original.clone();
        let t = balance(&mut a);
        for &x in &t {
            assert_eq!(x.log2().fract(), 0.0, "scale {x} is not a power of two");
        }
        for i in 0..3 {
            for j in 0..3 {
                assert_eq!(a[(i, j)], original[(i, j)] * t[j] / t[i]);
            }
        }
    }

    #[test]
    fn roots_of_a_cubic_are_found_to_1e_12() {
        // (s + 1)(s + 20)(s + 300)
        let p = poly_mul(&poly_mul(&[1.0, 1.0], &[1.0, 20.0]), &[1.0, 300.0]);
        let mut r: Vec<f64> = poly_roots(&p)
            .unwrap_or_default()
            .iter()
            .map(|z| z.re)
            .collect();
        r.sort_by(|a, b| a.total_cmp(b));
        for (got, want) in r.iter().zip([-300.0, -20.0, -1.0]) {
            assert!((got - want).abs() <= 1e-12 * want.abs(), "{got} vs {want}");
        }
    }

    #[test]
    fn aberth_finds_purely_imaginary_roots_to_1e_10() {
        // (s² + 1)(s² + 4)(s² + 9)
        let p = poly_mul(
            &poly_mul(&[1.0, 0.0, 1.0], &[1.0, 0.0, 4.0]),
            &[1.0, 0.0, 9.0],
        );
        let roots = aberth_roots(&p).unwrap_or_default();
        assert_eq!(roots.len(), 6);
        let mut im: Vec<f64> = roots.iter().map(|z| z.im).collect();
        im.sort_by(|a, b| a.total_cmp(b));
        for (got, want) in im.iter().zip([-3.0, -2.0, -1.0, 1.0, 2.0, 3.0]) {
            assert!((got - want).abs() < 1e-10, "{got} vs {want}");
        }
        assert!(roots.iter().all(|z| z.re.abs() < 1e-10));
    }

    #[test]
    fn aberth_handles_roots_spanning_fourteen_decades() {
        // (s + 1e-7)(s + 1)(s + 3e7)
        let p = poly_mul(&poly_mul(&[1.0, 1e-7], &[1.0, 1.0]), &[1.0, 3e7]);
        let mut r: Vec<f64> = aberth_roots(&p)
            .unwrap_or_default()
            .iter()
            .map(|z| z.re)
            .collect();
        r.sort_by(|a, b| a.total_cmp(b));
        for (got, want) in r.iter().zip([-3e7, -1.0, -1e-7]) {
            assert!((got - want).abs() <= 1e-12 * want.abs(), "{got} vs {want}");
        }
    }

    #[test]
    fn a_double_root_shared_with_a_single_root_cancels_once() {
        // N = (s + 2)², D0 = (s + 2)(s + 5)
        let n = poly_mul(&[1.0, 2.0], &[1.0, 2.0]);
        let d = poly_mul(&[1.0, 2.0], &[1.0, 5.0]);
        let (n2, d2) = cancel_common_roots(&n, &d);
        assert_eq!(n2.len(), 2);
        assert_eq!(d2.len(), 2);
        assert!((n2[1] / n2[0] - 2.0).abs() < 1e-10);
        assert!((d2[1] / d2[0] - 5.0).abs() < 1e-10);
    }
}
