//! Tests of the series-parallel network enumeration (`network::enumerate`).

use std::collections::{BTreeSet, HashSet};

use crate::model::network::*;

fn budget(b: usize, k: usize, c: usize) -> Budget {
    Budget {
        inerters: b,
        springs: k,
        dampers: c,
    }
}

fn list(b: usize, k: usize, c: usize, support: bool) -> Vec<Enumerated> {
    enumerate(budget(b, k, c), support, MAX_NETWORKS).expect("enumerates")
}

fn keys(l: &[Enumerated]) -> BTreeSet<String> {
    l.iter().map(|e| canonical_key(&e.network)).collect()
}

fn set(items: &[&str]) -> BTreeSet<String> {
    items.iter().map(|s| s.to_string()).collect()
}

#[test]
fn one_spring_one_damper_gives_four() {
    // k, c, k - c, k | c.
    let l = list(0, 1, 1, false);
    assert_eq!(l.len(), 4);
    assert_eq!(count_networks(budget(0, 1, 1), false), 4);
    assert_eq!(keys(&l), set(&["k", "c", "k - c", "k | c"]));
    // Stable order: by element count, then key (byte order).
    let listed: Vec<&str> = l.iter().map(|e| e.expression.as_str()).collect();
    assert_eq!(listed, ["c1", "k1", "k1 - c1", "k1 | c1"]);
}

#[test]
fn one_of_each_gives_seventeen() {
    // Singles: b, k, c → 3. Pairs: 3 pairs × {series, parallel} → 6.
    // Triples: x - y - z 1, x | y | z 1, x - (y | z) 3, x | y - z 3 → 8.
    // Total 3 + 6 + 8 = 17.
    let l = list(1, 1, 1, false);
    assert_eq!(l.len(), 17);
    assert_eq!(count_networks(budget(1, 1, 1), false), 17);
    let triples: BTreeSet<String> = l
        .iter()
        .filter(|e| e.elements == 3)
        .map(|e| canonical_key(&e.network))
        .collect();
    assert_eq!(
        triples,
        set(&[
            "k - c - b",
            "k | c | b",
            "k - (c | b)",
            "c - (k | b)",
            "b - (k | c)",
            "k | c - b",
            "c | k - b",
            "b | k - c",
        ])
    );
}

#[test]
fn equal_members_are_redundant() {
    // k = 2 only: k; k - k and k | k have two equal members → 1.
    assert_eq!(list(0, 2, 0, false).len(), 1);
    assert_eq!(count_networks(budget(0, 2, 0), false), 1);
    assert_eq!(count_networks(budget(0, 9, 0), false), 1);
    // k = 2, c = 1: vector (k) 1, (c) 1, (k,c): k - c, k | c → 2, (2k) 0,
    // (2k,c): series needs distinct non-series members summing to 2k + c:
    // {k, k | c} (the only way; {k, k, c} repeats k) → k - (k | c); dually
    // k | k - c → 2. Total 1 + 1 + 2 + 0 + 2 = 6.
    let l = list(0, 2, 1, false);
    assert_eq!(l.len(), 6);
    assert_eq!(count_networks(budget(0, 2, 1), false), 6);
    assert_eq!(
        keys(&l),
        set(&["k", "c", "k - c", "k | c", "k - (k | c)", "k | k - c"])
    );
    // With K: the lone k and the parallel groups with a k member (k | c,
    // k | k - c) merge into K, leaving c, k - c, k - (k | c) → 3.
    let l = list(0, 2, 1, true);
    assert_eq!(l.len(), 3);
    assert_eq!(count_networks(budget(0, 2, 1), true), 3);
    assert_eq!(keys(&l), set(&["K | c", "K | k - c", "K | k - (k | c)"]));
}

#[test]
fn one_of_each_with_support_lists_every_preset_once() {
    // N from the 17 above, less the lone k and the parallel groups with a
    // k member (k | c, k | b, k | c | b, k | c - b): 17 − 5 = 12:
    //   K | c (passive)      K | b
    //   K | c - b (L6)       K | c | b (L2)      K | k - c      K | k - b
    //   K | k - c - b (L1)   K | k - (c | b) (L3)
    //   K | b - (k | c) (L4) K | c - (k | b) (L5)
    //   K | b | k - c (L7)   K | c | k - b (L8)
    let l = list(1, 1, 1, true);
    assert_eq!(l.len(), 12);
    assert_eq!(count_networks(budget(1, 1, 1), true), 12);
    for (name, expr) in PRESET_NAMES.iter().zip(PRESET_EXPRESSIONS.iter()) {
        let key = canonical_key(&parse(expr).unwrap());
        let hits: Vec<&Enumerated> = l
            .iter()
            .filter(|e| canonical_key(&e.network) == key)
            .collect();
        assert_eq!(hits.len(), 1, "{name} ({expr}) listed {} times", hits.len());
        assert_eq!(hits[0].preset, Some(*name));
        assert_eq!(preset_of(&parse(expr).unwrap()), Some(*name));
    }
    let others: BTreeSet<String> = l
        .iter()
        .filter(|e| e.preset.is_none())
        .map(|e| canonical_key(&e.network))
        .collect();
    assert_eq!(others, set(&["K | b", "K | k - c", "K | k - b"]));
    // No K-merge duplicate: no member of the top parallel group is a spring.
    for e in &l {
        if let Network::Parallel(m) = &e.network {
            assert!(
                !m.iter()
                    .any(|x| matches!(x, Network::Element(s) if s.element == Element::Spring)),
                "{}",
                e.expression
            );
        }
        assert_eq!(e.network.element_count(), e.elements);
    }
    // Indexing and orders (states) of a few.
    let by_preset = |p: &str| l.iter().find(|e| e.preset == Some(p)).unwrap();
    assert_eq!(by_preset("L4").expression, "K | b1 - (k1 | c1)");
    assert_eq!(by_preset("L7").expression, "K | b1 | k1 - c1");
    assert_eq!(by_preset("passive").order, 0);
    assert_eq!(by_preset("L2").order, 0);
    assert_eq!(by_preset("L6").order, 1);
    assert_eq!(by_preset("L1").order, 2);
}

#[test]
fn counts_match_enumeration_for_small_budgets() {
    let mut budgets: Vec<(usize, usize, usize)> = Vec::new();
    for b in 0..=2 {
        for k in 0..=2 {
            for c in 0..=2 {
                budgets.push((b, k, c));
            }
        }
    }
    budgets.push((1, 2, 2));
    for (b, k, c) in budgets {
        for support in [false, true] {
            let n = count_networks(budget(b, k, c), support);
            let l = list(b, k, c, support);
            assert_eq!(n, l.len() as u128, "b={b},k={k},c={c} support {support}");
        }
    }
    // Duality (series ↔ parallel) and kind symmetry of the unsupported counts.
    assert_eq!(
        count_networks(budget(2, 1, 0), false),
        count_networks(budget(0, 1, 2), false)
    );
    assert_eq!(count_networks(budget(0, 0, 0), false), 0);
    assert_eq!(count_networks(budget(0, 0, 0), true), 0);
    // b=1,k=1,c=0 with support: N ∈ {b, k - b} (k and k | b merge) → 2.
    assert_eq!(count_networks(budget(1, 1, 0), true), 2);
}

fn check_node(n: &Network, expr: &str) {
    match n {
        Network::Element(_) => {}
        Network::Series(m) | Network::Parallel(m) => {
            assert!(m.len() >= 2, "{expr}: group with {} members", m.len());
            let ks: HashSet<String> = m.iter().map(canonical_key).collect();
            assert_eq!(ks.len(), m.len(), "{expr}: equal members");
            for c in m {
                let same = matches!(
                    (n, c),
                    (Network::Series(_), Network::Series(_))
                        | (Network::Parallel(_), Network::Parallel(_))
                );
                assert!(!same, "{expr}: not flattened");
                check_node(c, expr);
            }
        }
    }
}

#[test]
fn listings_are_canonical_round_trip_and_have_unique_ids() {
    let mut ids_across: std::collections::HashMap<String, String> = Default::default();
    for (b, k, c) in [(1, 2, 2), (2, 2, 2)] {
        for support in [false, true] {
            let l = list(b, k, c, support);
            let mut ids = HashSet::new();
            let mut last: Option<(usize, String)> = None;
            for e in &l {
                check_node(&e.network, &e.expression);
                assert_eq!(e.network.to_expression(), e.expression);
                let key = canonical_key(&e.network);
                let back = parse(&e.expression).unwrap();
                assert_eq!(back, e.network, "{}", e.expression);
                assert_eq!(canonical_key(&back), key);
                assert_eq!(e.id.len(), 12);
                assert!(e
                    .id
                    .chars()
                    .all(|ch| ch.is_ascii_hexdigit() && !ch.is_ascii_uppercase()));
                assert!(ids.insert(e.id.clone()), "duplicate id {}", e.id);
                // Same network, same id in every budget.
                let prev = ids_across
                    .entry(e.id.clone())
                    .or_insert_with(|| key.clone());
                assert_eq!(*prev, key);
                assert!(e.support_ok(support), "{}", e.expression);
                let this = (e.elements, key);
                if let Some(prev) = &last {
                    assert!(*prev < this, "order: {prev:?} then {this:?}");
                }
                last = Some(this);
            }
        }
    }
}

trait SupportOk {
    fn support_ok(&self, support: bool) -> bool;
}

impl SupportOk for Enumerated {
    /// With support, K is the first member of the top parallel group, once;
    /// without, K is absent. Indices run 1, 2, … per kind, left to right.
    fn support_ok(&self, support: bool) -> bool {
        let symbols = symbols_in_order(&self.network);
        let ks = symbols
            .iter()
            .filter(|s| s.element == Element::SupportSpring)
            .count();
        let first_is_k = matches!(&self.network, Network::Parallel(m) if m[0] == Network::Element(Symbol::plain(Element::SupportSpring)));
        let mut next = [0u8; 4];
        let indices_ok = symbols.iter().all(|s| {
            if s.element == Element::SupportSpring {
                return s.index == 0;
            }
            let slot = &mut next[s.element as usize];
            *slot += 1;
            s.index == *slot
        });
        indices_ok
            && if support {
                ks == 1 && first_is_k
            } else {
                ks == 0
            }
    }
}

fn symbols_in_order(n: &Network) -> Vec<Symbol> {
    match n {
        Network::Element(s) => vec![*s],
        Network::Series(m) | Network::Parallel(m) => m.iter().flat_map(symbols_in_order).collect(),
    }
}

#[test]
fn canonical_key_ignores_order_indices_and_nesting() {
    let a = parse("(c1 | k2) - b | K").unwrap();
    assert_eq!(canonical_key(&a), "K | b - (k | c)");
    assert_eq!(preset_of(&a), Some("L4"));
    let b = parse("K | (b | (k - c))").unwrap();
    assert_eq!(canonical_key(&b), "K | b | k - c");
    assert_eq!(preset_of(&parse("b - c").unwrap()), None);
}

#[test]
fn over_the_bound_is_too_many_with_the_exact_count() {
    // 1 439 548 (and 1 723 561 without K), and 10 332 / 12 621 for
    // b=2,k=3,c=3: cross-checked with an independent brute force that builds
    // every network by binary series/parallel splits of smaller ones,
    // flattens, sorts, drops groups with equal members and de-duplicates.
    let big = budget(3, 4, 4);
    let n = count_networks(big, true);
    assert_eq!(n, 1_439_548);
    assert_eq!(count_networks(big, false), 1_723_561);
    assert_eq!(count_networks(budget(2, 3, 3), true), 10_332);
    assert_eq!(count_networks(budget(2, 3, 3), false), 12_621);
    match enumerate(big, true, MAX_NETWORKS) {
        Err(err @ EnumerateError::TooMany { .. }) => {
            assert_eq!(
                err,
                EnumerateError::TooMany {
                    count: n,
                    bound: MAX_NETWORKS,
                    budget: "b=3,k=4,c=4".to_string()
                }
            );
            let msg = err.to_string();
            assert!(
                msg.contains(&n.to_string())
                    && msg.contains("10000")
                    && msg.contains("b=3,k=4,c=4"),
                "{msg}"
            );
        }
        other => panic!("expected TooMany, got {:?}", other.map(|l| l.len())),
    }
    match enumerate(budget(1, 1, 1), false, 5) {
        Err(EnumerateError::TooMany { count, bound, .. }) => assert_eq!((count, bound), (17, 5)),
        other => panic!("expected TooMany, got {:?}", other.map(|l| l.len())),
    }
    assert_eq!(enumerate(budget(1, 1, 1), false, 17).unwrap().len(), 17);
    // The largest budget is counted without panicking (and is far too many).
    assert!(count_networks(budget(9, 9, 9), true) > 1_000_000_000_000);
    assert!(matches!(
        enumerate(budget(10, 0, 0), false, MAX_NETWORKS),
        Err(EnumerateError::BadCount { field: 'b', .. })
    ));
}

#[test]
fn budget_parses_and_prints() {
    let b = Budget::parse("c=2, b=1 ,k=2").unwrap();
    assert_eq!(b, budget(1, 2, 2));
    assert_eq!(b.to_text(), "b=1,k=2,c=2");
    assert_eq!(Budget::parse("k=3").unwrap(), budget(0, 3, 0));
    assert_eq!(
        Budget::parse(&budget(9, 0, 9).to_text()).unwrap(),
        budget(9, 0, 9)
    );
    let cases: [(&str, &str); 7] = [
        ("b=10", "field b"),
        ("x=1", "\"x\""),
        ("b=1,b=2", "field b"),
        ("", "b (inerters)"),
        ("b=0,k=0,c=0", "b, k, c"),
        ("k", "\"k\""),
        ("c=-1", "field c"),
    ];
    for (text, names) in cases {
        let err = Budget::parse(text).expect_err(text).to_string();
        assert!(err.contains(names), "{text:?}: {err}");
        assert!(
            err.contains("0..=9") || err.contains("1..=9"),
            "{text:?}: {err}"
        );
    }
    assert!(matches!(
        Budget::parse("b=1,b=2"),
        Err(EnumerateError::DuplicateField { field: 'b', .. })
    ));
    assert!(matches!(
        Budget::parse("x=1"),
        Err(EnumerateError::UnknownField { .. })
    ));
    assert!(matches!(
        Budget::parse("K=1"),
        Err(EnumerateError::UnknownField { .. })
    ));
}

#[test]
fn report_numbers() {
    // Counts quoted in the hand-over; printed with --nocapture.
    for (b, k, c) in [(1, 1, 1), (1, 2, 2), (2, 2, 2)] {
        println!(
            "b={b},k={k},c={c}: no support {}, support {}",
            count_networks(budget(b, k, c), false),
            count_networks(budget(b, k, c), true)
        );
    }
    let l = list(1, 2, 2, true);
    let max = l.iter().map(|e| e.order).max().unwrap();
    println!("max order b=1,k=2,c=2 support: {max}");
    assert!(max >= 2);
}
