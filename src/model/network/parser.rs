//! The expression parser: text to a [`Network`] tree.

use super::*;

// ---------------------------------------------------------------------------
// Parser
// ---------------------------------------------------------------------------

/// Parses a network expression (see the module documentation for the
/// syntax). The result is normalised (see [`Network`]).
pub fn parse(expr: &str) -> Result<Network, NetworkError> {
    parse_whole(expr).map_err(NetworkError::shortened)
}

fn parse_whole(expr: &str) -> Result<Network, NetworkError> {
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

pub(super) struct Parser<'a> {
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
            let mut symbol = Symbol::plain(e);
            if let Some((at, digit)) = self
                .peek()
                .filter(|(at, d)| d.is_ascii_digit() && *at == position + 1)
            {
                let index = digit as u8 - b'0';
                symbol = Symbol::indexed(e, index).ok_or_else(|| NetworkError::BadIndex {
                    symbol: ch,
                    found: digit,
                    position: at,
                    expression: self.expr.to_string(),
                })?;
                self.pos += 1;
            }
            return Ok(Network::Element(symbol));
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
