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
//! * `-` joins in series, `|` in parallel; `-` binds tighter than `|`.
//! * Parentheses group; whitespace is ignored.
//!
//! `K | b - (k | c)` is the supporting spring in parallel with an inerter that
//! is in series with a spring-damper pair.

use std::fmt;
use std::str::FromStr;

use nalgebra::{Complex, DMatrix, DVector};

// ---------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------

/// What the parser was looking for when it met something else.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Expected {
    /// An element symbol or an opening parenthesis.
    Operand,
    /// An operator, or the end of the expression (at the outermost level).
    OperatorOrEnd,
    /// An operator, or the parenthesis that closes the current group.
    OperatorOrClose,
}

impl fmt::Display for Expected {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Expected::Operand => f.write_str("one of K, k, c, b or '('"),
            Expected::OperatorOrEnd => f.write_str("'|', '-' or the end of the expression"),
            Expected::OperatorOrClose => f.write_str("'|', '-' or ')'"),
        }
    }
}

/// Everything that can go wrong while parsing, evaluating or realising a
/// network. Positions are 0-based character (not byte) indices into the
/// expression as given.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NetworkError {
    /// The expression is empty or contains only whitespace.
    #[error("empty network expression {expression:?}: expected one of K, k, c, b or '(' at position {position}")]
    Empty {
        /// The expression as given.
        expression: String,
        /// Where an operand was expected (the end of the input).
        position: usize,
    },

    /// A character that cannot appear where it does.
    #[error("unexpected character {found:?} at position {position} in {expression:?}; expected {expected}")]
    UnexpectedCharacter {
        /// The offending character.
        found: char,
        /// Its 0-based character index.
        position: usize,
        /// The expression as given.
        expression: String,
        /// What would have been accepted there.
        expected: Expected,
    },

    /// The expression ends right after `|` or `-`.
    #[error("trailing operator {operator:?} at position {position} in {expression:?}; expected one of K, k, c, b or '(' after it")]
    TrailingOperator {
        /// The operator, `'|'` or `'-'`.
        operator: char,
        /// Its 0-based character index.
        position: usize,
        /// The expression as given.
        expression: String,
    },

    /// The expression ends where an operand is still required (after `(`).
    #[error("unexpected end of expression at position {position} in {expression:?}; expected {expected}")]
    UnexpectedEnd {
        /// The character count of the expression.
        position: usize,
        /// The expression as given.
        expression: String,
        /// What would have been accepted there.
        expected: Expected,
    },

    /// A `(` that is never closed.
    #[error("unbalanced parentheses: '(' at position {position} in {expression:?} is never closed; expected ')' before the end at position {end}")]
    UnclosedParenthesis {
        /// 0-based character index of the unmatched `(`.
        position: usize,
        /// The character count of the expression.
        end: usize,
        /// The expression as given.
        expression: String,
    },

    /// A `)` without a matching `(`.
    #[error("unbalanced parentheses: ')' at position {position} in {expression:?} has no matching '('; expected '|', '-' or the end of the expression")]
    UnmatchedParenthesis {
        /// 0-based character index of the unmatched `)`.
        position: usize,
        /// The expression as given.
        expression: String,
    },

    /// Parentheses nested deeper than [`MAX_NESTING`].
    #[error(
        "parentheses nested deeper than {limit} levels at position {position} in {expression:?}"
    )]
    TooDeep {
        /// 0-based character index of the `(` that exceeded the limit.
        position: usize,
        /// The nesting limit.
        limit: usize,
        /// The expression as given.
        expression: String,
    },

    /// Neither a preset name nor a parseable expression.
    #[error("unknown topology {name:?}; expected one of passive, L1, L2, L3, L4, L5, L6, L7, L8 or a network expression such as \"K | b - (k | c)\"")]
    UnknownTopology {
        /// The name as given.
        name: String,
    },

    /// An element value that is negative, NaN or infinite.
    #[error("invalid value {value} for element '{}' ({}, {}); allowed range: finite and >= 0", .element.symbol(), .element.name(), .element.unit())]
    InvalidValue {
        /// The element whose value is invalid.
        element: Element,
        /// The rejected value.
        value: f64,
    },

    /// A series or parallel group without members (only possible for a
    /// network built by hand; the parser never produces one).
    #[error("a {kind} group has no members")]
    EmptyGroup {
        /// `"series"` or `"parallel"`.
        kind: &'static str,
    },

    /// The admittance grows faster than `s` at high frequency, which no
    /// passive (positive-real) network does.
    #[error("admittance is not positive real: numerator degree {numerator_degree} exceeds denominator degree {denominator_degree} by more than one")]
    ImproperAdmittance {
        /// Degree of the (reduced) numerator.
        numerator_degree: usize,
        /// Degree of the (reduced) denominator.
        denominator_degree: usize,
    },

    /// A pole of order two or more at `s = 0`, which no passive network has.
    #[error("admittance is not positive real: pole of order {multiplicity} at s = 0")]
    MultiplePoleAtZero {
        /// Multiplicity of the pole.
        multiplicity: usize,
    },

    /// A computation overflowed (network too large or values too extreme).
    #[error("{what} is not finite (network too large or element values too extreme)")]
    NonFinite {
        /// What overflowed.
        what: &'static str,
    },
}

// ---------------------------------------------------------------------------
// Elements and their values
// ---------------------------------------------------------------------------

/// One of the four kinds of two-terminal element.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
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
    pub const ALL: [Element; 4] = [
        Element::SupportSpring,
        Element::Spring,
        Element::Damper,
        Element::Inerter,
    ];

    /// The expression symbol: `K`, `k`, `c` or `b`.
    pub fn symbol(&self) -> char {
        match self {
            Element::SupportSpring => 'K',
            Element::Spring => 'k',
            Element::Damper => 'c',
            Element::Inerter => 'b',
        }
    }

    /// The element for an expression symbol (case-sensitive).
    pub fn from_symbol(symbol: char) -> Option<Element> {
        match symbol {
            'K' => Some(Element::SupportSpring),
            'k' => Some(Element::Spring),
            'c' => Some(Element::Damper),
            'b' => Some(Element::Inerter),
            _ => None,
        }
    }

    /// A human-readable name, e.g. `"supporting spring"`.
    pub fn name(&self) -> &'static str {
        match self {
            Element::SupportSpring => "supporting spring",
            Element::Spring => "spring",
            Element::Damper => "damper",
            Element::Inerter => "inerter",
        }
    }

    /// The SI unit of the element's value.
    pub fn unit(&self) -> &'static str {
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

/// Values of the four element kinds. Every occurrence of a symbol in a
/// network uses the same value. A value of exactly 0 removes the element
/// (it becomes an open circuit, see [`Network::admittance`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElementValues {
    /// `K`, supporting spring stiffness, N/m.
    pub support_spring: f64,
    /// `k`, auxiliary spring stiffness, N/m.
    pub spring: f64,
    /// `c`, damping coefficient, N·s/m.
    pub damper: f64,
    /// `b`, inertance, kg.
    pub inerter: f64,
}

impl ElementValues {
    /// Values in the order K (N/m), k (N/m), c (N·s/m), b (kg).
    pub fn new(support_spring: f64, spring: f64, damper: f64, inerter: f64) -> Self {
        ElementValues {
            support_spring,
            spring,
            damper,
            inerter,
        }
    }

    /// The value of one element kind, in its SI unit.
    pub fn get(&self, element: Element) -> f64 {
        match element {
            Element::SupportSpring => self.support_spring,
            Element::Spring => self.spring,
            Element::Damper => self.damper,
            Element::Inerter => self.inerter,
        }
    }

    /// Checks that `element`'s value is finite and non-negative.
    pub fn check(&self, element: Element) -> Result<f64, NetworkError> {
        let value = self.get(element);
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
pub const MAX_NESTING: usize = 128;

/// A series-parallel network of elements.
///
/// Networks produced by [`parse`] are *normalised*: groups have at least two
/// members and never directly contain a group of the same kind (nested
/// groups of the same kind are flattened, which does not change the
/// admittance because both compositions are associative).
///
/// The methods recurse over the tree. The depth of parsed networks is
/// bounded through [`MAX_NESTING`]; networks built by hand should stay
/// similarly shallow.
#[derive(Clone, Debug, PartialEq)]
pub enum Network {
    /// A single element.
    Element(Element),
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
    pub fn to_expression(&self) -> String {
        let mut out = String::new();
        write_expression(&self.normalised(), &mut out);
        out
    }

    /// Whether the network contains at least one `e`.
    pub fn uses(&self, e: Element) -> bool {
        match self {
            Network::Element(x) => *x == e,
            Network::Series(m) | Network::Parallel(m) => m.iter().any(|n| n.uses(e)),
        }
    }

    /// Number of element occurrences in the network.
    pub fn element_count(&self) -> usize {
        match self {
            Network::Element(_) => 1,
            Network::Series(m) | Network::Parallel(m) => m.iter().map(Network::element_count).sum(),
        }
    }

    /// The same network with single-member groups replaced by their member
    /// and nested groups of the same kind flattened into their parent.
    /// Member order is preserved, so the admittance is unchanged.
    pub fn normalised(&self) -> Network {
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
        let (mut num, mut den) = compose(&reduced, v);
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
    /// Same as `self.admittance(v)?.realise()`; see [`Admittance::realise`].
    ///
    /// # Errors
    /// Invalid element values, and the errors of [`Admittance::realise`].
    pub fn realise(&self, v: &ElementValues) -> Result<Realisation, NetworkError> {
        self.admittance(v)?.realise()
    }

    fn check_values(&self, v: &ElementValues) -> Result<(), NetworkError> {
        for e in Element::ALL {
            if self.uses(e) {
                v.check(e)?;
            }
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
        Network::Element(e) => out.push(e.symbol()),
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

// ---------------------------------------------------------------------------
// Parser
// ---------------------------------------------------------------------------

/// Parses a network expression (see the module documentation for the
/// syntax). The result is normalised (see [`Network`]).
pub fn parse(expr: &str) -> Result<Network, NetworkError> {
    let tokens: Vec<(usize, char)> = expr
        .chars()
        .enumerate()
        .filter(|(_, ch)| !ch.is_whitespace())
        .collect();
    let end = expr.chars().count();
    if tokens.is_empty() {
        return Err(NetworkError::Empty {
            expression: expr.to_string(),
            position: end,
        });
    }
    let mut p = Parser {
        expr,
        tokens,
        pos: 0,
        end,
        depth: 0,
    };
    let network = p.parallel()?;
    match p.peek() {
        None => Ok(network),
        Some((position, ')')) => Err(NetworkError::UnmatchedParenthesis {
            position,
            expression: expr.to_string(),
        }),
        Some((position, found)) => Err(NetworkError::UnexpectedCharacter {
            found,
            position,
            expression: expr.to_string(),
            expected: Expected::OperatorOrEnd,
        }),
    }
}

struct Parser<'a> {
    expr: &'a str,
    tokens: Vec<(usize, char)>,
    pos: usize,
    end: usize,
    depth: usize,
}

impl Parser<'_> {
    fn peek(&self) -> Option<(usize, char)> {
        self.tokens.get(self.pos).copied()
    }

    /// parallel := series ('|' series)*
    fn parallel(&mut self) -> Result<Network, NetworkError> {
        let mut members = vec![self.series()?];
        while let Some((position, '|')) = self.peek() {
            self.pos += 1;
            self.require_operand_after('|', position)?;
            members.push(self.series()?);
        }
        Ok(group(members, false))
    }

    /// series := atom ('-' atom)*
    fn series(&mut self) -> Result<Network, NetworkError> {
        let mut members = vec![self.atom()?];
        while let Some((position, '-')) = self.peek() {
            self.pos += 1;
            self.require_operand_after('-', position)?;
            members.push(self.atom()?);
        }
        Ok(group(members, true))
    }

    fn require_operand_after(&self, operator: char, position: usize) -> Result<(), NetworkError> {
        if self.peek().is_none() {
            Err(NetworkError::TrailingOperator {
                operator,
                position,
                expression: self.expr.to_string(),
            })
        } else {
            Ok(())
        }
    }

    /// atom := symbol | '(' parallel ')'
    fn atom(&mut self) -> Result<Network, NetworkError> {
        let (position, ch) = match self.peek() {
            Some(t) => t,
            None => {
                return Err(NetworkError::UnexpectedEnd {
                    position: self.end,
                    expression: self.expr.to_string(),
                    expected: Expected::Operand,
                })
            }
        };
        if let Some(e) = Element::from_symbol(ch) {
            self.pos += 1;
            return Ok(Network::Element(e));
        }
        if ch != '(' {
            return Err(NetworkError::UnexpectedCharacter {
                found: ch,
                position,
                expression: self.expr.to_string(),
                expected: Expected::Operand,
            });
        }
        if self.depth >= MAX_NESTING {
            return Err(NetworkError::TooDeep {
                position,
                limit: MAX_NESTING,
                expression: self.expr.to_string(),
            });
        }
        self.pos += 1;
        self.depth += 1;
        let inner = self.parallel()?;
        self.depth -= 1;
        match self.peek() {
            Some((_, ')')) => {
                self.pos += 1;
                Ok(inner)
            }
            None => Err(NetworkError::UnclosedParenthesis {
                position,
                end: self.end,
                expression: self.expr.to_string(),
            }),
            Some((at, found)) => Err(NetworkError::UnexpectedCharacter {
                found,
                position: at,
                expression: self.expr.to_string(),
                expected: Expected::OperatorOrClose,
            }),
        }
    }
}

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
pub const PRESET_NAMES: [&str; 9] = ["passive", "L1", "L2", "L3", "L4", "L5", "L6", "L7", "L8"];

/// Expressions of the built-in layouts, in the order of [`PRESET_NAMES`].
pub const PRESET_EXPRESSIONS: [&str; 9] = [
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
/// `"l4"`). The returned name is spelled as in [`PRESET_NAMES`].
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

/// All built-in layouts, in the order of [`PRESET_NAMES`].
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
                    name: word.to_string(),
                })
            } else {
                Err(err)
            }
        }
    }
}

// ---------------------------------------------------------------------------
// Admittance
// ---------------------------------------------------------------------------

/// A rational admittance `Y(s) = N(s)/D(s)` in N·s/m. Coefficients are in
/// descending powers of `s`: `[a, b, c]` is `a·s² + b·s + c`.
#[derive(Clone, Debug, PartialEq)]
pub struct Admittance {
    /// Numerator coefficients, descending powers of `s`.
    pub numerator: Vec<f64>,
    /// Denominator coefficients, descending powers of `s`.
    pub denominator: Vec<f64>,
}

impl Admittance {
    /// The admittance of an open circuit: `0/1`.
    pub fn zero() -> Self {
        Admittance {
            numerator: vec![0.0],
            denominator: vec![1.0],
        }
    }

    /// Whether this is identically zero (all numerator coefficients 0).
    pub fn is_zero(&self) -> bool {
        self.numerator.iter().all(|&x| x == 0.0)
    }

    /// `Y(s)` in N·s/m at a complex frequency `s` (rad/s). Not finite at a
    /// pole.
    pub fn eval(&self, s: Complex<f64>) -> Complex<f64> {
        horner(&self.numerator, s) / horner(&self.denominator, s)
    }

    /// A time-domain realisation; see [`Realisation`] for the parts.
    ///
    /// Steps: (a) common roots of `N` and `D` are cancelled numerically
    /// (roots are compared with a relative tolerance, and a cancellation is
    /// kept only if the reduced function still matches the original to 1e-9
    /// relative at test points in the right half plane; where that check
    /// fails the realisation is left non-minimal rather than inexact); (b)
    /// the inertance `e` and feedthrough `d` are split off by polynomial
    /// division; (c) the residue `k0` of the simple pole at `s = 0` is split
    /// off; (d) the strictly proper rest is written in controllable canonical
    /// form and balanced with exact power-of-two diagonal scaling, and `b`
    /// and `c` are brought to comparable magnitude with one more power of
    /// two.
    ///
    /// # Errors
    /// [`NetworkError::ImproperAdmittance`] if the numerator degree exceeds
    /// the denominator degree by more than one,
    /// [`NetworkError::MultiplePoleAtZero`] for a pole of order ≥ 2 at 0,
    /// [`NetworkError::NonFinite`] on overflow. None of these can happen for
    /// an admittance produced by [`Network::admittance`] without overflow.
    pub fn realise(&self) -> Result<Realisation, NetworkError> {
        realise_admittance(self)
    }
}

/// Applies the zero-value reduction. `None` means the network is open.
fn reduce(n: &Network, v: &ElementValues) -> Result<Option<Network>, NetworkError> {
    match n {
        Network::Element(e) => {
            let value = v.check(*e)?;
            Ok(if value == 0.0 {
                None
            } else {
                Some(Network::Element(*e))
            })
        }
        Network::Series(m) => {
            if m.is_empty() {
                return Err(NetworkError::EmptyGroup { kind: "series" });
            }
            let mut kept = Vec::with_capacity(m.len());
            let mut open = false;
            for child in m {
                match reduce(child, v)? {
                    Some(c) => kept.push(c),
                    None => open = true,
                }
            }
            Ok(if open {
                None
            } else {
                Some(single_or(kept, Network::Series))
            })
        }
        Network::Parallel(m) => {
            if m.is_empty() {
                return Err(NetworkError::EmptyGroup { kind: "parallel" });
            }
            let mut kept = Vec::with_capacity(m.len());
            for child in m {
                if let Some(c) = reduce(child, v)? {
                    kept.push(c);
                }
            }
            Ok(if kept.is_empty() {
                None
            } else {
                Some(single_or(kept, Network::Parallel))
            })
        }
    }
}

fn single_or(mut members: Vec<Network>, make: fn(Vec<Network>) -> Network) -> Network {
    if members.len() == 1 {
        if let Some(only) = members.pop() {
            return only;
        }
    }
    make(members)
}

/// Left-fold composition of a reduced (non-open) network. Common powers of
/// `s` are cancelled after every step; because both compositions are
/// bilinear this only removes a power of `s` from the final pair, which the
/// final cancellation would remove anyway, so the coefficients are the same.
fn compose(n: &Network, v: &ElementValues) -> (Vec<f64>, Vec<f64>) {
    match n {
        Network::Element(e) => {
            let x = v.get(*e);
            match e {
                Element::SupportSpring | Element::Spring => (vec![x], vec![1.0, 0.0]),
                Element::Damper => (vec![x], vec![1.0]),
                Element::Inerter => (vec![x, 0.0], vec![1.0]),
            }
        }
        Network::Series(m) | Network::Parallel(m) => {
            let series = matches!(n, Network::Series(_));
            let mut iter = m.iter();
            let (mut num, mut den) = match iter.next() {
                Some(first) => compose(first, v),
                None => (vec![0.0], vec![1.0]),
            };
            for child in iter {
                let (n2, d2) = compose(child, v);
                let (nn, dd) = if series {
                    (
                        poly_mul(&num, &n2),
                        poly_add(&poly_mul(&num, &d2), &poly_mul(&n2, &den)),
                    )
                } else {
                    (
                        poly_add(&poly_mul(&num, &d2), &poly_mul(&n2, &den)),
                        poly_mul(&den, &d2),
                    )
                };
                num = nn;
                den = dd;
                cancel_common_s(&mut num, &mut den);
            }
            (num, den)
        }
    }
}

// ---------------------------------------------------------------------------
// Realisation
// ---------------------------------------------------------------------------

/// A time-domain realisation of an admittance:
///
/// `Y(s) = e·s + d + k0/s + cᵀ (sI − A)⁻¹ b`.
///
/// With `Δv` the relative velocity (m/s), `Δx` the relative displacement (m)
/// and `Δa` the relative acceleration (m/s²), the force on the body is
/// `F = e·Δa + d·Δv + k0·Δx + cᵀx` with internal states `ẋ = A x + b Δv`.
/// The `e·Δa` term belongs in the vehicle's mass matrix. `A` has no
/// eigenvalue at 0 (the integrating part is carried by `k0`), and all its
/// eigenvalues are in the closed left half plane for passive networks.
/// `A`, `b` and `c` are balanced with exact power-of-two scalings so that
/// they are usable in single precision.
#[derive(Clone, Debug)]
pub struct Realisation {
    /// `e`, kg: `Y(s) ~ e·s` as `s → ∞`.
    pub inertance: f64,
    /// `d`, N·s/m: direct feedthrough of the proper remainder.
    pub damping: f64,
    /// `k0`, N/m: residue of the pole at `s = 0` (acts on relative
    /// displacement).
    pub stiffness: f64,
    /// State matrix, 1/s.
    pub a: DMatrix<f64>,
    /// Input vector (state units per m/s of relative velocity).
    pub b: DVector<f64>,
    /// Output vector (N per state unit).
    pub c: DVector<f64>,
}

impl Realisation {
    /// Number of internal states.
    pub fn order(&self) -> usize {
        self.a.nrows()
    }

    /// `e·s + d + k0/s + cᵀ (sI − A)⁻¹ b` in N·s/m at complex frequency `s`
    /// (rad/s). Not finite at a pole (NaN if the fields have inconsistent
    /// sizes).
    pub fn frequency_response(&self, s: Complex<f64>) -> Complex<f64> {
        let mut y = Complex::new(self.damping, 0.0) + s * self.inertance;
        if self.stiffness != 0.0 {
            y += Complex::new(self.stiffness, 0.0) / s;
        }
        let n = self.order();
        if n == 0 {
            return y;
        }
        if self.a.ncols() != n || self.b.len() != n || self.c.len() != n {
            // Inconsistent hand-built realisation.
            return Complex::new(f64::NAN, f64::NAN);
        }
        let m = DMatrix::from_fn(n, n, |i, j| {
            let diag = if i == j { s } else { Complex::new(0.0, 0.0) };
            diag - Complex::new(self.a[(i, j)], 0.0)
        });
        let rhs = DVector::from_fn(n, |i, _| Complex::new(self.b[i], 0.0));
        match m.lu().solve(&rhs) {
            Some(x) => {
                let dynamic: Complex<f64> =
                    x.iter().zip(self.c.iter()).map(|(xi, ci)| xi * *ci).sum();
                y + dynamic
            }
            None => Complex::new(f64::INFINITY, f64::INFINITY),
        }
    }
}

/// Rounding-noise threshold for coefficient subtraction (relative to the sum
/// of the magnitudes of the two terms).
const NOISE: f64 = 64.0 * f64::EPSILON;

fn realise_admittance(y: &Admittance) -> Result<Realisation, NetworkError> {
    let mut num = y.numerator.clone();
    let mut den = y.denominator.clone();
    strip_leading_zeros(&mut num);
    strip_leading_zeros(&mut den);
    cancel_common_s(&mut num, &mut den);
    if num.iter().all(|&x| x == 0.0) {
        return Ok(static_realisation(0.0, 0.0, 0.0));
    }
    if den.iter().all(|&x| x == 0.0) || num.iter().chain(den.iter()).any(|x| !x.is_finite()) {
        return Err(NetworkError::NonFinite {
            what: "an admittance coefficient",
        });
    }

    // D = s^p · D0 with D0(0) ≠ 0.
    let p = den.iter().rev().take_while(|&&x| x == 0.0).count();
    let mut den0 = den[..den.len() - p].to_vec();
    if p > 1 {
        return Err(NetworkError::MultiplePoleAtZero { multiplicity: p });
    }

    // (a) cancel common non-zero roots.
    let (num_r, den0_r) = cancel_common_roots(&num, &den0);
    num = num_r;
    den0 = den0_r;
    strip_leading_zeros(&mut num);
    strip_leading_zeros(&mut den0);

    let mut den = den0.clone();
    den.resize(den.len() + p, 0.0);
    let n_deg = num.len() - 1;
    let m_deg = den.len() - 1;
    if n_deg > m_deg + 1 {
        return Err(NetworkError::ImproperAdmittance {
            numerator_degree: n_deg,
            denominator_degree: m_deg,
        });
    }

    // (b) inertance and feedthrough.
    let lead = den[0];
    let (inertance, mut rem) = if n_deg == m_deg + 1 {
        let e = num[0] / lead;
        let mut ds = den.clone();
        ds.push(0.0);
        let r = sub_scaled(&num, e, &ds);
        (e, r[1..].to_vec())
    } else {
        let mut r = vec![0.0; m_deg + 1 - num.len()];
        r.extend_from_slice(&num);
        (0.0, r)
    };
    // rem has length m_deg + 1.
    let damping = rem[0] / lead;
    rem = sub_scaled(&rem, damping, &den)[1..].to_vec();
    // rem has length m_deg (degree < m_deg).

    // (c) residue at s = 0.
    let (stiffness, rest) = if p == 1 {
        // rem / (s · D0): rem has length m0 + 1 = den0.len().
        let d0_at_0 = den0[den0.len() - 1];
        let k0 = rem[rem.len() - 1] / d0_at_0;
        let mut r = sub_scaled(&rem, k0, &den0);
        r.pop();
        (k0, r)
    } else {
        (0.0, rem)
    };

    if !(inertance.is_finite() && damping.is_finite() && stiffness.is_finite()) {
        return Err(NetworkError::NonFinite {
            what: "a realisation coefficient",
        });
    }

    // (d) strictly proper rest: rest(s) / den0(s), deg rest < deg den0.
    let order = den0.len() - 1;
    if order == 0 || rest.iter().all(|&x| x == 0.0) {
        return Ok(static_realisation(inertance, damping, stiffness));
    }
    let (a, b, c) = controllable_form(&rest, &den0);
    if a.iter()
        .chain(b.iter())
        .chain(c.iter())
        .any(|x| !x.is_finite())
    {
        return Err(NetworkError::NonFinite {
            what: "a state-space matrix entry",
        });
    }
    Ok(Realisation {
        inertance,
        damping,
        stiffness,
        a,
        b,
        c,
    })
}

fn static_realisation(inertance: f64, damping: f64, stiffness: f64) -> Realisation {
    Realisation {
        inertance,
        damping,
        stiffness,
        a: DMatrix::zeros(0, 0),
        b: DVector::zeros(0),
        c: DVector::zeros(0),
    }
}

/// Balanced controllable canonical form of `rest/den0` (strictly proper).
fn controllable_form(rest: &[f64], den0: &[f64]) -> (DMatrix<f64>, DVector<f64>, DVector<f64>) {
    let n = den0.len() - 1;
    let lead = den0[0];
    let mut a = companion(den0);
    // rest padded to length n (coefficients of s^{n-1} … s^0).
    let mut q = vec![0.0; n.saturating_sub(rest.len())];
    q.extend(rest.iter().map(|x| x / lead));
    let scale = balance(&mut a);
    // A' = T⁻¹ A T  ⇒  b' = T⁻¹ b, c' = T c.
    let mut b = DVector::from_fn(n, |i, _| if i == 0 { 1.0 / scale[0] } else { 0.0 });
    let mut c = DVector::from_fn(n, |i, _| q[i] * scale[i]);
    let bmax = b.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    let cmax = c.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    if bmax > 0.0 && cmax > 0.0 {
        let exponent = ((cmax / bmax).log2() / 2.0).round();
        if exponent.is_finite() && exponent.abs() < 1000.0 {
            let alpha = 2.0_f64.powi(exponent as i32);
            b *= alpha;
            c /= alpha;
        }
    }
    (a, b, c)
}

/// Companion matrix (controllable canonical form) of a polynomial of degree
/// ≥ 1: first row `−a₁ … −aₙ` of the monic polynomial, ones below the
/// diagonal. Its eigenvalues are the polynomial's roots.
fn companion(p: &[f64]) -> DMatrix<f64> {
    let n = p.len() - 1;
    let lead = p[0];
    let mut a = DMatrix::zeros(n, n);
    for j in 0..n {
        let x = -p[j + 1] / lead;
        // Store +0.0 rather than -0.0 for absent terms.
        a[(0, j)] = if x == 0.0 { 0.0 } else { x };
    }
    for i in 1..n {
        a[(i, i - 1)] = 1.0;
    }
    a
}

/// Parlett–Reinsch diagonal balancing with powers of two (the scaling part
/// of LAPACK `gebal`). Replaces `a` by `T⁻¹ a T` and returns the diagonal of
/// `T`. Exact in floating point (barring overflow or underflow).
fn balance(a: &mut DMatrix<f64>) -> Vec<f64> {
    const RADIX: f64 = 2.0;
    const RADIX2: f64 = RADIX * RADIX;
    const MAX_SWEEPS: usize = 256;
    const MAX_STEPS: usize = 2200;
    let n = a.nrows();
    let mut scale = vec![1.0; n];
    for _ in 0..MAX_SWEEPS {
        let mut converged = true;
        for i in 0..n {
            let mut col = 0.0;
            let mut row = 0.0;
            for j in 0..n {
                if j != i {
                    col += a[(j, i)].abs();
                    row += a[(i, j)].abs();
                }
            }
            if col == 0.0 || row == 0.0 || !col.is_finite() || !row.is_finite() {
                continue;
            }
            let total = col + row;
            let mut f = 1.0;
            let mut c = col;
            let mut g = row / RADIX;
            let mut steps = 0;
            while c < g && steps < MAX_STEPS {
                f *= RADIX;
                c *= RADIX2;
                steps += 1;
            }
            g = row * RADIX;
            while c >= g && steps < MAX_STEPS {
                f /= RADIX;
                c /= RADIX2;
                steps += 1;
            }
            if (c + row) / f < 0.95 * total && f.is_finite() && f > 0.0 {
                converged = false;
                scale[i] *= f;
                let g = 1.0 / f;
                for j in 0..n {
                    a[(i, j)] *= g;
                }
                for j in 0..n {
                    a[(j, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    scale
}

// ---------------------------------------------------------------------------
// Common-root cancellation
// ---------------------------------------------------------------------------

/// Roots closer than this (relative to their magnitude) are treated as one
/// multiple root. Merging two distinct roots this close changes the
/// polynomial only to second order in their separation.
const CLUSTER_TOL: f64 = 1e-4;
/// Root clusters of `N` and `D` closer than this (relative) are candidates
/// for cancellation.
const MATCH_TOL: f64 = 1e-8;
/// A cancellation is kept only if the reduced function matches the original
/// to this relative accuracy at every test point.
const VERIFY_TOL: f64 = 1e-9;

#[derive(Clone, Copy, Debug)]
enum Factor {
    /// `(s − r)`.
    Real(f64),
    /// `(s − z)(s − z̄)`, `z` in the upper half plane.
    Pair(Complex<f64>),
}

impl Factor {
    fn root(&self) -> Complex<f64> {
        match self {
            Factor::Real(r) => Complex::new(*r, 0.0),
            Factor::Pair(z) => *z,
        }
    }
    fn poly(&self) -> Vec<f64> {
        match self {
            Factor::Real(r) => vec![1.0, -r],
            Factor::Pair(z) => vec![1.0, -2.0 * z.re, z.norm_sqr()],
        }
    }
}

/// A cluster of (numerically) equal roots.
#[derive(Clone, Debug)]
struct Cluster {
    /// The refined common root.
    factor: Factor,
    /// Multiplicity.
    count: usize,
    /// How many copies have been cancelled.
    removed: usize,
    /// The individual roots as computed (for a `Pair`, those in the upper
    /// half plane).
    members: Vec<Complex<f64>>,
}

/// `lead · s^zero_roots · Π clusters`.
#[derive(Clone, Debug)]
struct Factored {
    lead: f64,
    zero_roots: usize,
    clusters: Vec<Cluster>,
}

impl Factored {
    /// The polynomial with the cancelled copies left out. Untouched clusters
    /// are rebuilt from their individual roots, so that distinct but close
    /// roots stay distinct; a cluster that lost copies keeps its remaining
    /// copies at the refined common root.
    fn expand(&self) -> Vec<f64> {
        let one = Complex::new(1.0, 0.0);
        let mut p = vec![Complex::new(self.lead, 0.0)];
        for cl in &self.clusters {
            if cl.removed == 0 {
                for z in &cl.members {
                    p = match cl.factor {
                        Factor::Real(_) => complex_poly_mul(&p, &[one, -*z]),
                        Factor::Pair(_) => {
                            let q = Factor::Pair(*z).poly();
                            complex_poly_mul(
                                &p,
                                &q.iter().map(|x| Complex::new(*x, 0.0)).collect::<Vec<_>>(),
                            )
                        }
                    };
                }
            } else {
                let q: Vec<Complex<f64>> = cl
                    .factor
                    .poly()
                    .iter()
                    .map(|x| Complex::new(*x, 0.0))
                    .collect();
                for _ in 0..(cl.count - cl.removed) {
                    p = complex_poly_mul(&p, &q);
                }
            }
        }
        let mut out: Vec<f64> = p.iter().map(|z| z.re).collect();
        out.resize(out.len() + self.zero_roots, 0.0);
        out
    }
}

fn complex_poly_mul(a: &[Complex<f64>], b: &[Complex<f64>]) -> Vec<Complex<f64>> {
    let mut out = vec![Complex::new(0.0, 0.0); a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

fn factorise(p: &[f64]) -> Option<Factored> {
    let mut p = p.to_vec();
    strip_leading_zeros(&mut p);
    if p.iter().all(|&x| x == 0.0) {
        return None;
    }
    let zero_roots = p.iter().rev().take_while(|&&x| x == 0.0).count();
    let core = &p[..p.len() - zero_roots];
    let roots = poly_roots(core)?;
    let mut used = vec![false; roots.len()];
    let mut clusters = Vec::new();
    let mut degree = 0;
    for i in 0..roots.len() {
        if used[i] {
            continue;
        }
        used[i] = true;
        let mut members = vec![roots[i]];
        for j in (i + 1)..roots.len() {
            if !used[j] && close(roots[i], roots[j], CLUSTER_TOL) {
                used[j] = true;
                members.push(roots[j]);
            }
        }
        let count = members.len();
        let mut centre = members.iter().sum::<Complex<f64>>() / count as f64;
        let real = centre.im.abs() <= CLUSTER_TOL * centre.norm();
        if real {
            centre.im = 0.0;
        }
        if !(real || centre.im > 0.0) {
            continue; // the mirror image of an upper-half-plane cluster
        }
        let refined = refine_root(core, count, centre);
        let factor = if real {
            degree += count;
            Factor::Real(refined.re)
        } else {
            degree += 2 * count;
            Factor::Pair(refined)
        };
        clusters.push(Cluster {
            factor,
            count,
            removed: 0,
            members,
        });
    }
    if degree != roots.len() {
        return None;
    }
    Some(Factored {
        lead: p[0],
        zero_roots,
        clusters,
    })
}

/// Newton refinement of a root of multiplicity `m` of `p`, as a simple root
/// of the derivative `p^(m−1)` (which converges quadratically where Newton on
/// `p` itself would only converge linearly). A real start stays real. The
/// start is returned unchanged if refinement does not improve the residual
/// or wanders outside the cluster.
fn refine_root(p: &[f64], m: usize, start: Complex<f64>) -> Complex<f64> {
    const MAX_ITER: usize = 30;
    let q = derivative(p, m.saturating_sub(1));
    if q.len() < 2 {
        return start;
    }
    let dq = derivative(&q, 1);
    let mut z = start;
    let mut residual = horner(&q, z).norm();
    for _ in 0..MAX_ITER {
        if residual == 0.0 {
            break;
        }
        let slope = horner(&dq, z);
        if slope.norm() == 0.0 {
            break;
        }
        let step = horner(&q, z) / slope;
        let next = z - step;
        let next_residual = horner(&q, next).norm();
        if !next.is_finite() || next_residual >= residual {
            break;
        }
        z = next;
        residual = next_residual;
        if step.norm() <= f64::EPSILON * z.norm() {
            break;
        }
    }
    if close(z, start, CLUSTER_TOL) {
        z
    } else {
        start
    }
}

/// The `order`-th derivative (descending coefficients).
fn derivative(p: &[f64], order: usize) -> Vec<f64> {
    let mut out = p.to_vec();
    for _ in 0..order {
        let n = out.len().saturating_sub(1);
        if n == 0 {
            return vec![0.0];
        }
        out = out[..n]
            .iter()
            .enumerate()
            .map(|(i, c)| c * (n - i) as f64)
            .collect();
    }
    out
}

fn close(a: Complex<f64>, b: Complex<f64>, tol: f64) -> bool {
    (a - b).norm() <= tol * a.norm().max(b.norm())
}

/// Cancels numerically common roots of `num` and `den0` (which has no root
/// at 0). Returns the inputs unchanged if nothing can be cancelled safely.
fn cancel_common_roots(num: &[f64], den0: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let unchanged = (num.to_vec(), den0.to_vec());
    if num.len() < 2 || den0.len() < 2 {
        return unchanged;
    }
    let (fnum, fden) = match (factorise(num), factorise(den0)) {
        (Some(a), Some(b)) => (a, b),
        _ => return unchanged,
    };
    let mut candidates = Vec::new();
    for (i, ca) in fnum.clusters.iter().enumerate() {
        for (j, cb) in fden.clusters.iter().enumerate() {
            let (fa, fb) = (&ca.factor, &cb.factor);
            let same_kind = matches!(
                (fa, fb),
                (Factor::Real(_), Factor::Real(_)) | (Factor::Pair(_), Factor::Pair(_))
            );
            let (ra, rb) = (fa.root(), fb.root());
            if same_kind && close(ra, rb, MATCH_TOL) {
                let dist = (ra - rb).norm() / ra.norm().max(rb.norm());
                candidates.push((dist, i, j));
            }
        }
    }
    if candidates.is_empty() {
        return unchanged;
    }
    candidates.sort_by(|x, y| x.0.total_cmp(&y.0));

    let samples = sample_points(&fnum, &fden);
    let mut cur_num = fnum;
    let mut cur_den = fden;
    let mut changed = false;
    for (_, i, j) in candidates {
        let k = (cur_num.clusters[i].count - cur_num.clusters[i].removed)
            .min(cur_den.clusters[j].count - cur_den.clusters[j].removed);
        if k == 0 {
            continue;
        }
        let mut try_num = cur_num.clone();
        let mut try_den = cur_den.clone();
        try_num.clusters[i].removed += k;
        try_den.clusters[j].removed += k;
        let (pn, pd) = (try_num.expand(), try_den.expand());
        if agrees(num, den0, &pn, &pd, &samples) {
            cur_num = try_num;
            cur_den = try_den;
            changed = true;
        }
    }
    if changed {
        (cur_num.expand(), cur_den.expand())
    } else {
        unchanged
    }
}

/// Test points in the open right half plane (where no root of a passive
/// network's numerator or denominator lies, so evaluation is well
/// conditioned) at the magnitudes of all roots.
fn sample_points(a: &Factored, b: &Factored) -> Vec<Complex<f64>> {
    let mut out = Vec::new();
    for cl in a.clusters.iter().chain(b.clusters.iter()) {
        let rho = cl.factor.root().norm();
        if rho > 0.0 && rho.is_finite() {
            for scale in [0.5, 1.0, 2.0] {
                for angle in [std::f64::consts::FRAC_PI_4, std::f64::consts::FRAC_PI_3] {
                    out.push(Complex::from_polar(rho * scale, angle));
                }
            }
        }
    }
    out.push(Complex::from_polar(1.0, std::f64::consts::FRAC_PI_4));
    out
}

fn agrees(n0: &[f64], d0: &[f64], n1: &[f64], d1: &[f64], samples: &[Complex<f64>]) -> bool {
    samples.iter().all(|&s| {
        let y0 = horner(n0, s) / horner(d0, s);
        let y1 = horner(n1, s) / horner(d1, s);
        y0.is_finite() && y1.is_finite() && (y1 - y0).norm() <= VERIFY_TOL * y0.norm()
    })
}

/// Roots of a polynomial with non-zero constant term (descending
/// coefficients): the eigenvalues of its balanced companion matrix, or, where
/// that eigenvalue iteration stalls (it can for lossless networks, whose
/// roots all lie on the imaginary axis), the Aberth–Ehrlich iteration.
/// `None` if neither converges.
fn poly_roots(p: &[f64]) -> Option<Vec<Complex<f64>>> {
    let n = p.len().saturating_sub(1);
    match n {
        0 => Some(Vec::new()),
        1 => Some(vec![Complex::new(-p[1] / p[0], 0.0)]),
        _ => {
            let mut a = companion(p);
            if a.iter().any(|x| !x.is_finite()) {
                return None;
            }
            balance(&mut a);
            let from_schur = nalgebra::linalg::Schur::try_new(a, f64::EPSILON, 1000 * n)
                .map(|schur| {
                    schur
                        .complex_eigenvalues()
                        .iter()
                        .copied()
                        .collect::<Vec<_>>()
                })
                .filter(|roots| roots.iter().all(|r| r.is_finite()));
            from_schur.or_else(|| aberth_roots(p))
        }
    }
}

/// Aberth–Ehrlich simultaneous root iteration, started from circles whose
/// radii come from the Newton polygon of the coefficients (so that roots of
/// very different magnitudes all start near their own scale).
fn aberth_roots(p: &[f64]) -> Option<Vec<Complex<f64>>> {
    const MAX_ITER: usize = 1000;
    let n = p.len() - 1;
    let top = p.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    if n == 0 || top == 0.0 || p[0] == 0.0 || p[n] == 0.0 {
        return None;
    }
    // Scaled copy, ascending powers for the Newton polygon.
    let desc: Vec<f64> = p.iter().map(|x| x / top).collect();
    let rev: Vec<f64> = desc.iter().rev().copied().collect();
    let mut z = newton_polygon_start(&rev)?;
    let mut done = vec![false; n];
    for _ in 0..MAX_ITER {
        let mut all_done = true;
        for i in 0..n {
            if done[i] {
                continue;
            }
            let ratio = match newton_ratio(&desc, z[i]) {
                Some(r) => r,
                None => {
                    done[i] = true;
                    continue;
                }
            };
            let sum: Complex<f64> = (0..n)
                .filter(|&j| j != i)
                .map(|j| {
                    let d = z[i] - z[j];
                    if d.norm() == 0.0 {
                        Complex::new(0.0, 0.0)
                    } else {
                        d.inv()
                    }
                })
                .sum();
            let denom = Complex::new(1.0, 0.0) - ratio * sum;
            let step = if denom.norm() == 0.0 {
                ratio
            } else {
                ratio / denom
            };
            if !step.is_finite() {
                return None;
            }
            z[i] -= step;
            if step.norm() <= 4.0 * f64::EPSILON * z[i].norm() {
                done[i] = true;
            } else {
                all_done = false;
            }
        }
        if all_done {
            return Some(z);
        }
    }
    // Slow (linear) convergence happens at multiple roots; the iterates are
    // still usable there because only cluster centroids are relied upon.
    if z.iter().all(|r| r.is_finite()) {
        Some(z)
    } else {
        None
    }
}

/// `p(z)/p'(z)` for descending coefficients, evaluated through the reversed
/// polynomial when `|z| > 1` to avoid overflow. `None` at an exact root.
fn newton_ratio(desc: &[f64], z: Complex<f64>) -> Option<Complex<f64>> {
    let n = desc.len() - 1;
    let horner2 = |coeffs: &mut dyn Iterator<Item = f64>, x: Complex<f64>| {
        let mut v = Complex::new(0.0, 0.0);
        let mut dv = Complex::new(0.0, 0.0);
        for c in coeffs {
            dv = dv * x + v;
            v = v * x + c;
        }
        (v, dv)
    };
    if z.norm() <= 1.0 {
        let (v, dv) = horner2(&mut desc.iter().copied(), z);
        if v.norm() == 0.0 {
            return None;
        }
        Some(v / dv)
    } else {
        // p(z) = z^n q(y), y = 1/z, q = reversed p:
        // p/p' = z / (n − y q'(y)/q(y)).
        let y = z.inv();
        let (q, dq) = horner2(&mut desc.iter().rev().copied(), y);
        if q.norm() == 0.0 {
            return None;
        }
        Some(z / (Complex::new(n as f64, 0.0) - y * dq / q))
    }
}

/// Initial approximations on circles given by the upper convex hull of
/// `(i, log|a_i|)` (coefficients in ascending powers).
fn newton_polygon_start(asc: &[f64]) -> Option<Vec<Complex<f64>>> {
    let n = asc.len() - 1;
    let pts: Vec<(usize, f64)> = asc
        .iter()
        .enumerate()
        .filter(|(_, a)| **a != 0.0)
        .map(|(i, a)| (i, a.abs().ln()))
        .collect();
    let mut hull: Vec<(usize, f64)> = Vec::new();
    for &pt in &pts {
        while hull.len() >= 2 {
            let (i1, y1) = hull[hull.len() - 2];
            let (i2, y2) = hull[hull.len() - 1];
            // Remove the middle point if it lies on or below the chord.
            let cross =
                (i2 as f64 - i1 as f64) * (pt.1 - y1) - (y2 - y1) * (pt.0 as f64 - i1 as f64);
            if cross >= 0.0 {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push(pt);
    }
    let mut z = Vec::with_capacity(n);
    let offset = 0.7;
    for w in hull.windows(2) {
        let (i1, y1) = w[0];
        let (i2, y2) = w[1];
        let m = i2 - i1;
        let radius = ((y1 - y2) / m as f64).exp();
        if !radius.is_finite() || radius == 0.0 {
            return None;
        }
        for j in 0..m {
            let angle = 2.0 * std::f64::consts::PI * j as f64 / m as f64 + offset + 0.3 * i1 as f64;
            z.push(Complex::from_polar(radius, angle));
        }
    }
    if z.len() == n {
        Some(z)
    } else {
        None
    }
}

// ---------------------------------------------------------------------------
// Polynomial helpers (coefficients in descending powers of s)
// ---------------------------------------------------------------------------

fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    if a.is_empty() || b.is_empty() {
        return vec![0.0];
    }
    let mut out = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            out[i + j] += x * y;
        }
    }
    out
}

fn poly_add(a: &[f64], b: &[f64]) -> Vec<f64> {
    let n = a.len().max(b.len());
    let mut out = vec![0.0; n];
    for (k, x) in a.iter().enumerate() {
        out[n - a.len() + k] += x;
    }
    for (k, y) in b.iter().enumerate() {
        out[n - b.len() + k] += y;
    }
    out
}

/// `a − f·b` aligned at the constant term; results that are pure rounding
/// noise (below [`NOISE`] times the magnitude of the terms) become 0.
fn sub_scaled(a: &[f64], f: f64, b: &[f64]) -> Vec<f64> {
    let n = a.len().max(b.len());
    let mut out = vec![0.0; n];
    for (k, slot) in out.iter_mut().enumerate() {
        let x = if k + a.len() >= n {
            a[k + a.len() - n]
        } else {
            0.0
        };
        let y = if k + b.len() >= n {
            f * b[k + b.len() - n]
        } else {
            0.0
        };
        let v = x - y;
        *slot = if v.abs() <= NOISE * (x.abs() + y.abs()) {
            0.0
        } else {
            v
        };
    }
    out
}

fn cancel_common_s(num: &mut Vec<f64>, den: &mut Vec<f64>) {
    while num.len() > 1 && den.len() > 1 && num[num.len() - 1] == 0.0 && den[den.len() - 1] == 0.0 {
        num.pop();
        den.pop();
    }
}

fn strip_leading_zeros(p: &mut Vec<f64>) {
    let lead = p.iter().take_while(|&&x| x == 0.0).count();
    let lead = lead.min(p.len().saturating_sub(1));
    p.drain(..lead);
    if p.is_empty() {
        p.push(0.0);
    }
}

fn horner(p: &[f64], s: Complex<f64>) -> Complex<f64> {
    p.iter().fold(Complex::new(0.0, 0.0), |acc, &x| acc * s + x)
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
