//! The network parser, presets and `resolve`.

use super::*;

// ---------------------------------------------------------------------------
// parser
// ---------------------------------------------------------------------------

fn el(e: Element) -> Network {
    Network::Element(e.into())
}

#[test]
fn series_binds_tighter_than_parallel() {
    let n = parse("K | k - c").expect("parse");
    assert_eq!(
        n,
        Network::Parallel(vec![
            el(Element::SupportSpring),
            Network::Series(vec![el(Element::Spring), el(Element::Damper)]),
        ])
    );
}

#[test]
fn parentheses_override_precedence() {
    let n = parse("(K | k) - c").expect("parse");
    assert_eq!(
        n,
        Network::Series(vec![
            Network::Parallel(vec![el(Element::SupportSpring), el(Element::Spring)]),
            el(Element::Damper),
        ])
    );
    assert_eq!(parse("((b))").expect("parse"), el(Element::Inerter));
}

#[test]
fn whitespace_is_ignored() {
    let a = parse("K|b-(k|c)").expect("parse");
    let b = parse("  K |\tb -\n( k | c )  ").expect("parse");
    assert_eq!(a, b);
    assert_eq!(a.to_expression(), "K | b - (k | c)");
}

#[test]
fn nested_groups_of_the_same_kind_are_flattened() {
    assert_eq!(
        parse("(K | c) | b").expect("parse"),
        parse("K | c | b").expect("parse")
    );
    assert_eq!(
        parse("k - (b - c)").expect("parse"),
        parse("k - b - c").expect("parse")
    );
    let hand = Network::Parallel(vec![
        Network::Parallel(vec![el(Element::SupportSpring), el(Element::Damper)]),
        Network::Series(vec![el(Element::Inerter)]),
    ]);
    assert_eq!(hand.to_expression(), "K | c | b");
    assert_eq!(
        parse(&hand.to_expression()).expect("parse"),
        hand.normalised()
    );
}

#[test]
fn presets_round_trip_through_their_canonical_expression() {
    for (name, expr) in PRESET_NAMES.iter().zip(PRESET_EXPRESSIONS) {
        let t = preset(name).expect("preset");
        assert_eq!(t.expression, expr);
        assert_eq!(
            t.network.to_expression(),
            expr,
            "{name} is printed canonically"
        );
        assert_eq!(parse(&t.network.to_expression()).expect("parse"), t.network);
    }
}

#[test]
fn user_networks_round_trip_through_their_canonical_expression() {
    for (input, canonical) in [
        ("(K | c) - (k | b) | c - b", "(K | c) - (k | b) | c - b"),
        ("K | (k - c) | (b - (k | c))", "K | k - c | b - (k | c)"),
        ("((K|c)-(k|(b-c)))", "(K | c) - (k | b - c)"),
        ("b - b", "b - b"),
    ] {
        let n = parse(input).expect("parse");
        assert_eq!(n.to_expression(), canonical);
        assert_eq!(parse(&n.to_expression()).expect("parse"), n, "{input}");
    }
}

#[test]
fn uses_reports_the_elements_present() {
    let l6 = preset_network("L6");
    assert!(l6.uses(Element::SupportSpring));
    assert!(l6.uses(Element::Inerter));
    assert!(l6.uses(Element::Damper));
    assert!(!l6.uses(Element::Spring));
}

fn parse_error(expr: &str) -> NetworkError {
    parse(expr).expect_err(expr)
}

#[test]
fn empty_expression_is_an_error_with_a_position() {
    let err = parse_error("");
    assert!(
        matches!(err, NetworkError::Empty { position: 0, .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("position 0"), "{err}");
    let err = parse_error("   ");
    assert!(
        err.to_string().contains("empty") && err.to_string().contains("position 3"),
        "{err}"
    );
}

#[test]
fn trailing_operator_is_an_error_with_a_position() {
    let err = parse_error("K |");
    assert_eq!(
        err,
        NetworkError::TrailingOperator {
            operator: '|',
            position: 2,
            expression: "K |".into()
        }
    );
    assert!(err.to_string().contains("position 2"), "{err}");
    let err = parse_error("k - c -");
    assert!(
        matches!(
            err,
            NetworkError::TrailingOperator {
                operator: '-',
                position: 6,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn unclosed_parenthesis_is_an_error_with_a_position() {
    let err = parse_error("K | (c");
    assert!(
        matches!(err, NetworkError::UnclosedParenthesis { position: 4, .. }),
        "{err:?}"
    );
    assert!(
        err.to_string().contains("position 4") && err.to_string().contains("unbalanced"),
        "{err}"
    );
    let err = parse_error("K | c)");
    assert!(
        matches!(err, NetworkError::UnmatchedParenthesis { position: 5, .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("position 5"), "{err}");
}

#[test]
fn unexpected_characters_are_errors_naming_position_and_expectation() {
    let err = parse_error("K x");
    assert!(
        matches!(
            err,
            NetworkError::UnexpectedCharacter {
                found: 'x',
                position: 2,
                expected: Expected::OperatorOrEnd,
                ..
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("position 2"), "{err}");

    let err = parse_error("K || c");
    assert!(
        matches!(
            err,
            NetworkError::UnexpectedCharacter {
                found: '|',
                position: 3,
                ..
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("position 3"), "{err}");

    assert_eq!(
        parse_error("K | x").to_string(),
        "unexpected character 'x' at position 4 in \"K | x\"; expected one of K, k, c, b (k, c, b may carry an index 1-9) or '('"
    );

    let err = parse_error("(K c)");
    assert!(
        matches!(
            err,
            NetworkError::UnexpectedCharacter {
                found: 'c',
                position: 3,
                expected: Expected::OperatorOrClose,
                ..
            }
        ),
        "{err:?}"
    );
    let err = parse_error("()");
    assert!(
        matches!(
            err,
            NetworkError::UnexpectedCharacter {
                found: ')',
                position: 1,
                expected: Expected::Operand,
                ..
            }
        ),
        "{err:?}"
    );
    // Positions count characters, not bytes.
    let err = parse_error("K | µ");
    assert!(
        matches!(
            err,
            NetworkError::UnexpectedCharacter {
                found: 'µ',
                position: 4,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn excessive_nesting_is_an_error_not_a_crash() {
    let deep = format!("{}K{}", "(".repeat(10_000), ")".repeat(10_000));
    assert!(matches!(parse_error(&deep), NetworkError::TooDeep { .. }));
    let ok = format!("{}K{}", "(".repeat(MAX_NESTING), ")".repeat(MAX_NESTING));
    assert_eq!(
        parse(&ok).expect("within the limit"),
        el(Element::SupportSpring)
    );
}

// ---------------------------------------------------------------------------
// presets and resolve
// ---------------------------------------------------------------------------

#[test]
fn preset_lookup_is_case_insensitive() {
    for query in ["L4", "l4", " L4 "] {
        let t = preset(query).expect("found");
        assert_eq!(t.name, "L4");
        assert_eq!(t.expression, "K | b - (k | c)");
    }
    assert_eq!(preset("PASSIVE").expect("found").name, "passive");
    assert!(preset("L9").is_none());
    assert_eq!(presets().len(), 9);
}

#[test]
fn resolve_accepts_presets_and_expressions() {
    assert_eq!(resolve("l7").expect("preset").name, "L7");
    let t = resolve("K|(k-c)").expect("expression");
    assert_eq!(t.name, "K | k - c");
    assert_eq!(t.expression, "K | k - c");
    assert_eq!(t.network, parse("K | k - c").expect("parse"));
    assert!(matches!(
        resolve("L9"),
        Err(NetworkError::UnknownTopology { .. })
    ));
    assert!(matches!(
        resolve("K | x"),
        Err(NetworkError::UnexpectedCharacter { position: 4, .. })
    ));
}

#[test]
fn element_symbols_round_trip() {
    for e in Element::ALL {
        assert_eq!(Element::from_symbol(e.symbol()), Some(e));
    }
    assert_eq!(Element::from_symbol('B'), None);
}

#[test]
fn a_chain_of_a_hundred_elements_in_series_has_a_finite_correct_admittance() {
    let v = ElementValues::new(25_000.0, 20_000.0, 1500.0, 300.0);
    // 100 dampers: Y = c / 100.
    let dampers = vec!["c"; 100].join(" - ");
    let n = parse(&dampers).expect("parse");
    let y = n.admittance(&v).expect("finite admittance");
    let s = C::new(0.0, 2.0 * std::f64::consts::PI);
    assert!(y
        .numerator
        .iter()
        .chain(&y.denominator)
        .all(|x| x.is_finite()));
    assert!(
        scalar_rel_err(y.eval(s).re, 15.0) < 1e-12,
        "{:?}",
        y.eval(s)
    );
    // 50 springs and 50 dampers alternating: 1/Y = 50 s/k + 50/c.
    let mixed = (0..100)
        .map(|i| if i % 2 == 0 { "k" } else { "c" })
        .collect::<Vec<_>>()
        .join(" - ");
    let n = parse(&mixed).expect("parse");
    let y = n.admittance(&v).expect("finite admittance");
    for f in [0.1, 1.0, 10.0] {
        let s = C::new(0.0, 2.0 * std::f64::consts::PI * f);
        let want = C::new(1.0, 0.0) / (s * (50.0 / 20_000.0) + C::new(50.0 / 1500.0, 0.0));
        assert!(
            rel_err(y.eval(s), want) < 1e-9,
            "{f} Hz: {:?} vs {want:?}",
            y.eval(s)
        );
    }
    // And it realises: a spring in series with a damper, scaled.
    let r = n.realise(&v).expect("realisation");
    assert_eq!(r.order(), 1);
}

#[test]
fn indexed_symbols_are_elements_with_values_of_their_own() {
    // K | k1 - c1 | k2 - c2: two spring-damper branches with their own
    // values; Y = K/s + Σ k_i c_i / (c_i s + k_i).
    let n = parse("K | k1 - c1 | k2 - c2").expect("parse");
    assert_eq!(n.to_expression(), "K | k1 - c1 | k2 - c2");
    assert_eq!(n.symbols().len(), 5);
    let mut v = ElementValues::new(25_000.0, 1.0, 1.0, 0.0);
    let k1 = Symbol::indexed(Element::Spring, 1).unwrap();
    let k2 = Symbol::indexed(Element::Spring, 2).unwrap();
    let c1 = Symbol::indexed(Element::Damper, 1).unwrap();
    let c2 = Symbol::indexed(Element::Damper, 2).unwrap();
    for (s, x) in [(k1, 12_000.0), (k2, 30_000.0), (c1, 800.0), (c2, 2500.0)] {
        v.set(s, x);
    }
    let y = n.admittance(&v).expect("admittance");
    for s in test_frequencies() {
        let want = C::new(25_000.0, 0.0) / s
            + C::new(12_000.0 * 800.0, 0.0) / (s * 800.0 + 12_000.0)
            + C::new(30_000.0 * 2500.0, 0.0) / (s * 2500.0 + 30_000.0);
        assert!(rel_err(y.eval(s), want) < 1e-12, "s = {s}");
    }
    // An indexed symbol that is not set takes its kind's value: with none
    // set, k1 - c1 | k2 - c2 is the same as k - c | k - c (two equal
    // branches, Y doubled).
    let plain = ElementValues::new(25_000.0, 20_000.0, 1500.0, 0.0);
    let a = n.admittance(&plain).unwrap();
    let b = parse("K | k - c | k - c")
        .unwrap()
        .admittance(&plain)
        .unwrap();
    for s in test_frequencies() {
        assert!(rel_err(a.eval(s), b.eval(s)) < 1e-12);
    }
    // A bad indexed value is named with its index.
    let mut bad = plain;
    bad.set(c2, -1.0);
    let err = n.admittance(&bad).unwrap_err();
    assert!(err.to_string().contains("'c2'"), "{err}");
}

#[test]
fn bad_indices_are_errors_naming_the_symbol_and_position() {
    for (expr, found, position) in [
        ("K | k0", '0', 5),
        ("K1 | c", '1', 1),
        ("K | b - c0", '0', 9),
    ] {
        match parse(expr) {
            Err(NetworkError::BadIndex {
                found: f,
                position: p,
                ..
            }) => {
                assert_eq!((f, p), (found, position), "{expr}");
            }
            other => panic!("{expr}: {other:?}"),
        }
    }
    // Two digits: the second is an unexpected character.
    assert!(matches!(
        parse("k12"),
        Err(NetworkError::UnexpectedCharacter {
            found: '2',
            position: 2,
            ..
        })
    ));
    // A digit apart from its symbol is not an index.
    assert!(matches!(
        parse("k 1"),
        Err(NetworkError::UnexpectedCharacter { found: '1', .. })
    ));
}

#[test]
fn a_chain_of_100_000_groups_is_refused_by_its_degree_not_composed() {
    // Each (b | c) adds one to the degree of a chain's polynomials, which
    // composing multiplies at every step: the composition stops at degree
    // 64 (MAX_DEGREE) instead of costing 100 000² products.
    let v = ElementValues::new(25_000.0, 20_000.0, 1500.0, 300.0);
    let chain = |n: usize| parse(&vec!["(b | c)"; n].join(" - ")).expect("parse");
    let y = chain(60).admittance(&v).expect("degree 60 composes");
    assert_eq!(y.denominator.len(), 60);
    for n in [65, 100_000] {
        match chain(n).admittance(&v) {
            Err(NetworkError::TooLarge { degree, limit }) => {
                assert_eq!((degree, limit), (65, MAX_DEGREE), "{n} groups")
            }
            other => panic!("{n} groups: {other:?}"),
        }
    }
}
