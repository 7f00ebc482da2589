//! What can go wrong with a network expression or its realisation, and
//! what the parser expected where it went wrong.

use std::fmt;

use super::*;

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
            Expected::Operand => {
                f.write_str("one of K, k, c, b (k, c, b may carry an index 1-9) or '('")
            }
            Expected::OperatorOrEnd => f.write_str("'|', '-' or the end of the expression"),
            Expected::OperatorOrClose => f.write_str("'|', '-' or ')'"),
        }
    }
}

/// Everything that can go wrong while parsing, evaluating or realising a
/// network. Positions are 0-based character (not byte) indices into the
/// expression as given; an expression longer than 80 characters is quoted
/// as the 80 around the position (see `NetworkError::shortened`).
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

    /// Parentheses nested deeper than `MAX_NESTING`.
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

    /// An index that is not 1-9, or an index after `K`.
    #[error("bad index {found:?} after '{symbol}' at position {position} in {expression:?}; allowed: k1…k9, c1…c9, b1…b9 (K takes no index)")]
    BadIndex {
        /// The element symbol before the index.
        symbol: char,
        /// The offending digit.
        found: char,
        /// Its 0-based character index.
        position: usize,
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
    #[error("invalid value {value} for element '{element}' ({}, {}); allowed range: finite and >= 0", .element.element.name(), .element.element.unit())]
    InvalidValue {
        /// The element whose value is invalid.
        element: Symbol,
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

    /// An admittance of a degree above `MAX_DEGREE`.
    #[error("the network's admittance reaches degree {degree}, above the {limit} isdlab composes: a network this large (its springs and inerters in long chains) is not simulated; simplify it")]
    TooLarge {
        /// The degree reached.
        degree: usize,
        /// `MAX_DEGREE`.
        limit: usize,
    },

    /// A computation overflowed (network too large or values too extreme).
    #[error("{what} is not finite (network too large or element values too extreme)")]
    NonFinite {
        /// What overflowed.
        what: &'static str,
    },
}

impl NetworkError {
    /// The error with a long expression cut to the 80 characters around
    /// its position (`…` where cut, and the whole length named), so that a
    /// message stays readable whatever was typed.
    pub(crate) fn shortened(self) -> NetworkError {
        use NetworkError::*;
        let mut e = self;
        match &mut e {
            Empty {
                expression,
                position,
            }
            | UnexpectedCharacter {
                expression,
                position,
                ..
            }
            | TrailingOperator {
                expression,
                position,
                ..
            }
            | UnexpectedEnd {
                expression,
                position,
                ..
            }
            | UnclosedParenthesis {
                expression,
                position,
                ..
            }
            | UnmatchedParenthesis {
                expression,
                position,
            }
            | TooDeep {
                expression,
                position,
                ..
            }
            | BadIndex {
                expression,
                position,
                ..
            } => {
                *expression = crate::validate::around(expression, *position, 80);
            }
            _ => {}
        }
        e
    }
}
