//! Tests of the ISD network parser, admittance and realisation.

use crate::model::network::*;
use nalgebra::{Complex, DMatrix};

type C = Complex<f64>;

// ---------------------------------------------------------------------------
// helpers
// ---------------------------------------------------------------------------

/// SplitMix64: a tiny deterministic generator, enough for test values.
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

/// `n` random value sets: K, k in [1, 30000) N/m; c in [1, 5000) N·s/m;
/// b in [1, 5000) kg.
fn random_values(seed: u64, n: usize) -> Vec<ElementValues> {
    let mut rng = SplitMix(seed);
    (0..n)
        .map(|_| {
            ElementValues::new(
                rng.uniform(1.0, 30000.0),
                rng.uniform(1.0, 30000.0),
                rng.uniform(1.0, 5000.0),
                rng.uniform(1.0, 5000.0),
            )
        })
        .collect()
}

fn rel_err(got: C, want: C) -> f64 {
    (got - want).norm() / want.norm()
}

fn scalar_rel_err(got: f64, want: f64) -> f64 {
    if want == 0.0 {
        got.abs()
    } else {
        (got - want).abs() / want.abs()
    }
}

/// Complex frequencies (rad/s) used to compare admittances: five on the
/// imaginary axis and five off it.
fn test_frequencies() -> Vec<C> {
    vec![
        C::new(0.0, 0.3),
        C::new(0.0, 2.0),
        C::new(0.0, 11.0),
        C::new(0.0, 70.0),
        C::new(0.0, 400.0),
        C::new(0.5, 0.7),
        C::new(2.0, 3.0),
        C::new(1.0, 15.0),
        C::new(20.0, 45.0),
        C::new(100.0, 250.0),
    ]
}

const OMEGAS: [f64; 5] = [0.5, 3.0, 10.0, 60.0, 300.0];

fn preset_network(name: &str) -> Network {
    preset(name).expect("preset exists").network
}

fn eigenvalues(a: &DMatrix<f64>) -> Vec<C> {
    if a.nrows() == 0 {
        return Vec::new();
    }
    nalgebra::linalg::Schur::try_new(a.clone(), f64::EPSILON, 10_000)
        .expect("Schur decomposition converges")
        .complex_eigenvalues()
        .iter()
        .copied()
        .collect()
}

/// Asserts that `network`'s realisation matches its admittance to 1e-6
/// relative at s = iω for the standard ω set, and that A is stable or
/// marginally stable (Re λ ≤ 1e-9 · spectral radius).
fn assert_realisation_matches(network: &Network, v: &ElementValues, label: &str) -> Realisation {
    let y = network
        .admittance(v)
        .unwrap_or_else(|e| panic!("{label}: admittance failed: {e}"));
    let r = network
        .realise(v)
        .unwrap_or_else(|e| panic!("{label}: realisation failed: {e}"));
    assert_eq!(r.a.nrows(), r.a.ncols(), "{label}: A is square");
    assert_eq!(r.b.len(), r.order(), "{label}: b length");
    assert_eq!(r.c.len(), r.order(), "{label}: c length");
    let eig = eigenvalues(&r.a);
    let radius = eig.iter().fold(0.0_f64, |m, z| m.max(z.norm()));
    for z in &eig {
        assert!(
            z.re <= 1e-9 * radius,
            "{label}: eigenvalue {z} is in the right half plane (radius {radius})"
        );
        assert!(z.norm() > 0.0, "{label}: A has an eigenvalue at 0");
    }
    for w in OMEGAS {
        let s = C::new(0.0, w);
        let want = y.eval(s);
        if want.norm() == 0.0 {
            continue;
        }
        let got = r.frequency_response(s);
        let err = rel_err(got, want);
        assert!(
            err < 1e-6,
            "{label}: at ω = {w} realisation gives {got}, admittance {want} (rel err {err:e}); {r:?}"
        );
    }
    r
}

type Formula = fn(f64, f64, f64, f64, C) -> C;

/// Compares a preset's composed admittance against the paper's closed form
/// for 20 random value sets at ten complex frequencies (rel err < 1e-9).
fn assert_matches_paper(name: &str, formula: Formula) {
    let network = preset_network(name);
    for (i, v) in random_values(0x5EED_0000 + name.len() as u64, 20)
        .iter()
        .enumerate()
    {
        let y = network.admittance(v).expect("admittance");
        let (kk, k, c, b) = (
            v.get(Element::SupportSpring),
            v.get(Element::Spring),
            v.get(Element::Damper),
            v.get(Element::Inerter),
        );
        for s in test_frequencies() {
            let got = y.eval(s);
            let want = formula(kk, k, c, b, s);
            let err = rel_err(got, want);
            assert!(
                err < 1e-9,
                "{name} set {i} {v:?} at s = {s}: got {got}, paper {want}, rel err {err:e}"
            );
        }
    }
}

// ---------------------------------------------------------------------------
// admittance vs the paper's closed forms
// ---------------------------------------------------------------------------

#[test]
fn passive_admittance_matches_paper_formula() {
    assert_matches_paper("passive", |kk, _k, c, _b, s| (s * c + kk) / s);
}

#[test]
fn l1_admittance_matches_paper_formula() {
    assert_matches_paper("L1", |kk, k, c, b, s| {
        ((kk + k) * b * c * s * s + kk * k * b * s + kk * k * c)
            / (b * c * s * s * s + k * b * s * s + k * c * s)
    });
}

#[test]
fn l2_admittance_matches_paper_formula() {
    assert_matches_paper("L2", |kk, _k, c, b, s| (b * s * s + c * s + kk) / s);
}

#[test]
fn l3_admittance_matches_paper_formula() {
    assert_matches_paper("L3", |kk, k, c, b, s| {
        (b * (kk + k) * s * s + c * (kk + k) * s + kk * k) / (b * s * s * s + c * s * s + k * s)
    });
}

#[test]
fn l4_admittance_matches_paper_eq_22() {
    assert_matches_paper("L4", |kk, k, c, b, s| {
        (b * c * s * s * s + b * (kk + k) * s * s + c * kk * s + kk * k)
            / (b * s * s * s + c * s * s + k * s)
    });
}

#[test]
fn l5_admittance_matches_paper_formula() {
    assert_matches_paper("L5", |kk, k, c, b, s| {
        (b * c * s * s * s + b * kk * s * s + c * (kk + k) * s + kk * k)
            / (b * s * s * s + c * s * s + k * s)
    });
}

#[test]
fn l6_admittance_matches_paper_formula() {
    assert_matches_paper("L6", |kk, _k, c, b, s| {
        (b * c * s * s + b * kk * s + kk * c) / (b * s * s + c * s)
    });
}

#[test]
fn l7_admittance_matches_paper_formula() {
    assert_matches_paper("L7", |kk, k, c, b, s| {
        (b * c * s * s * s + b * k * s * s + c * (kk + k) * s + kk * k) / (c * s * s + k * s)
    });
}

#[test]
fn l8_admittance_matches_paper_formula() {
    assert_matches_paper("L8", |kk, k, c, b, s| {
        (b * c * s * s * s + b * (kk + k) * s * s + c * k * s + kk * k) / (b * s * s * s + k * s)
    });
}

fn assert_coefficients(got: &[f64], want: &[f64], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: {got:?} vs {want:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            scalar_rel_err(*g, *w) < 1e-12,
            "{what}: {got:?} vs {want:?} (tolerance 1e-12 relative)"
        );
    }
}

#[test]
fn l1_coefficients_have_the_printed_unnormalised_form() {
    for v in random_values(11, 20) {
        let (kk, k, c, b) = (
            v.get(Element::SupportSpring),
            v.get(Element::Spring),
            v.get(Element::Damper),
            v.get(Element::Inerter),
        );
        let y = preset_network("L1").admittance(&v).expect("admittance");
        assert_coefficients(
            &y.numerator,
            &[(kk + k) * b * c, kk * k * b, kk * k * c],
            "L1 N",
        );
        assert_coefficients(&y.denominator, &[b * c, k * b, k * c, 0.0], "L1 D");
    }
}

#[test]
fn l4_coefficients_have_the_printed_unnormalised_form() {
    for v in random_values(12, 20) {
        let (kk, k, c, b) = (
            v.get(Element::SupportSpring),
            v.get(Element::Spring),
            v.get(Element::Damper),
            v.get(Element::Inerter),
        );
        let y = preset_network("L4").admittance(&v).expect("admittance");
        assert_coefficients(&y.numerator, &[b * c, b * (kk + k), c * kk, kk * k], "L4 N");
        assert_coefficients(&y.denominator, &[b, c, k, 0.0], "L4 D");
    }
}

// ---------------------------------------------------------------------------
// zero-element reduction
// ---------------------------------------------------------------------------

#[test]
fn l1_with_zero_inerter_is_exactly_k_over_s() {
    let v = ElementValues::new(25000.0, 30000.0, 5000.0, 0.0);
    let y = preset_network("L1").admittance(&v).expect("admittance");
    assert_eq!(y.numerator, vec![25000.0]);
    assert_eq!(y.denominator, vec![1.0, 0.0]);
}

#[test]
fn l2_with_zero_inerter_equals_passive_exactly() {
    for v in random_values(13, 20) {
        let v = v.with(Element::Inerter, 0.0);
        let l2 = preset_network("L2").admittance(&v).expect("admittance");
        let passive = preset_network("passive")
            .admittance(&v)
            .expect("admittance");
        assert_eq!(l2, passive);
    }
}

#[test]
fn fully_open_network_has_zero_admittance_and_zero_realisation() {
    let v = ElementValues::new(0.0, 1.0, 0.0, 1.0);
    let y = preset_network("passive")
        .admittance(&v)
        .expect("admittance");
    assert_eq!(
        y,
        Admittance {
            numerator: vec![0.0],
            denominator: vec![1.0]
        }
    );
    assert!(y.is_zero());
    let r = preset_network("passive").realise(&v).expect("realisation");
    assert_eq!(r.order(), 0);
    assert_eq!((r.inertance, r.damping, r.stiffness), (0.0, 0.0, 0.0));
    assert_eq!(r.frequency_response(C::new(0.0, 3.0)), C::new(0.0, 0.0));
}

#[test]
fn l4_with_zero_damper_is_k_parallel_inerter_spring_of_order_2() {
    for v in random_values(14, 20) {
        let v = v.with(Element::Damper, 0.0);
        let r = assert_realisation_matches(&preset_network("L4"), &v, "L4 c=0");
        assert_eq!(r.order(), 2);
        let direct = parse("K | b - k")
            .expect("parse")
            .admittance(&v)
            .expect("admittance");
        assert_eq!(
            preset_network("L4").admittance(&v).expect("admittance"),
            direct
        );
    }
}

#[test]
fn l4_with_zero_inerter_is_the_support_spring_alone() {
    let v = ElementValues::new(25000.0, 30000.0, 5000.0, 0.0);
    let r = preset_network("L4").realise(&v).expect("realisation");
    assert_eq!(r.order(), 0);
    assert_eq!(r.stiffness, 25000.0, "k0 = K exactly");
    assert_eq!(r.inertance, 0.0);
    assert_eq!(r.damping, 0.0);
}

#[test]
fn negative_or_non_finite_values_are_rejected_with_symbol_and_value() {
    let l4 = preset_network("L4");
    let err = l4
        .admittance(&ElementValues::new(25000.0, 30000.0, -2.5, 100.0))
        .expect_err("negative damper");
    assert_eq!(
        err,
        NetworkError::InvalidValue {
            element: Element::Damper.into(),
            value: -2.5
        }
    );
    let msg = err.to_string();
    assert!(msg.contains("'c'") && msg.contains("-2.5"), "{msg}");

    let err = l4
        .realise(&ElementValues::new(25000.0, 30000.0, 10.0, f64::NAN))
        .expect_err("NaN inerter");
    assert!(
        err.to_string().contains("'b'") && err.to_string().contains("NaN"),
        "{err}"
    );

    let err = l4
        .admittance(&ElementValues::new(f64::INFINITY, 1.0, 1.0, 1.0))
        .expect_err("infinite K");
    assert!(
        err.to_string().contains("'K'") && err.to_string().contains("inf"),
        "{err}"
    );

    // A value the network does not use is not checked.
    let y = preset_network("passive")
        .admittance(&ElementValues::new(1.0, -1.0, 2.0, f64::NAN))
        .expect("unused values ignored");
    assert_eq!(y.numerator, vec![2.0, 1.0]);
}

// ---------------------------------------------------------------------------
// realisation
// ---------------------------------------------------------------------------

#[test]
fn realisation_matches_admittance_for_every_preset_and_random_values() {
    for name in PRESET_NAMES {
        let network = preset_network(name);
        for (i, v) in random_values(0xABCD + name.len() as u64, 20)
            .iter()
            .enumerate()
        {
            assert_realisation_matches(&network, v, &format!("{name} set {i}"));
        }
    }
}

#[test]
fn realisation_matches_admittance_on_the_extreme_value_grid() {
    let ks = [0.0, 1e-3, 30000.0];
    let cs = [0.0, 1e-3, 5000.0];
    let bs = [0.0, 1e-3, 5000.0];
    for name in PRESET_NAMES {
        let network = preset_network(name);
        for &k in &ks {
            for &c in &cs {
                for &b in &bs {
                    let v = ElementValues::new(25000.0, k, c, b);
                    assert_realisation_matches(&network, &v, &format!("{name} {v:?}"));
                }
            }
        }
    }
}

#[test]
fn realisation_orders_follow_the_preset_structure() {
    let expected = [
        ("passive", 0),
        ("L1", 2),
        ("L2", 0),
        ("L3", 2),
        ("L4", 2),
        ("L5", 2),
        ("L6", 1),
        ("L7", 1),
        ("L8", 2),
    ];
    for (name, order) in expected {
        for v in random_values(21, 20) {
            let r = preset_network(name).realise(&v).expect("realisation");
            assert_eq!(r.order(), order, "{name} {v:?}");
        }
    }
}

#[test]
fn l2_realisation_has_e_b_d_c_and_k0_k() {
    for v in random_values(22, 20) {
        let r = preset_network("L2").realise(&v).expect("realisation");
        assert!(
            scalar_rel_err(r.inertance, v.get(Element::Inerter)) < 1e-12,
            "e {} vs b {}",
            r.inertance,
            v.get(Element::Inerter)
        );
        assert!(
            scalar_rel_err(r.damping, v.get(Element::Damper)) < 1e-12,
            "d {} vs c {}",
            r.damping,
            v.get(Element::Damper)
        );
        assert!(
            scalar_rel_err(r.stiffness, v.get(Element::SupportSpring)) < 1e-12,
            "k0 {} vs K {}",
            r.stiffness,
            v.get(Element::SupportSpring)
        );
    }
}

#[test]
fn passive_realisation_has_no_inertance_d_c_and_k0_k() {
    for v in random_values(23, 20) {
        let r = preset_network("passive").realise(&v).expect("realisation");
        assert_eq!(r.inertance, 0.0);
        assert!(scalar_rel_err(r.damping, v.get(Element::Damper)) < 1e-12);
        assert!(scalar_rel_err(r.stiffness, v.get(Element::SupportSpring)) < 1e-12);
    }
}

#[test]
fn l7_realisation_inertance_is_b_and_k0_is_k() {
    for v in random_values(24, 20) {
        let r = preset_network("L7").realise(&v).expect("realisation");
        assert!(
            scalar_rel_err(r.inertance, v.get(Element::Inerter)) < 1e-12,
            "e {} vs b {}",
            r.inertance,
            v.get(Element::Inerter)
        );
        assert!(scalar_rel_err(r.stiffness, v.get(Element::SupportSpring)) < 1e-12);
        assert!(
            r.damping.abs() < 1e-9 * v.get(Element::Damper),
            "L7 has no direct damping: d = {}",
            r.damping
        );
    }
}

#[test]
fn user_network_with_repeated_symbols_realises_and_matches_its_admittance() {
    let network = parse("K | (k - c) | (b - (k | c))").expect("parse");
    for (i, v) in random_values(25, 20).iter().enumerate() {
        let r = assert_realisation_matches(&network, v, &format!("user set {i}"));
        assert_eq!(r.order(), 3, "D0 = (c s + k)(b s² + c s + k)");
    }
}

#[test]
fn identical_series_halves_cancel_to_a_minimal_realisation() {
    // (k | c) - (k | c) = (c s + k) / (2 s): a spring k/2 with a damper c/2.
    let network = parse("(k | c) - (k | c)").expect("parse");
    for v in random_values(26, 20) {
        let r = assert_realisation_matches(&network, &v, "(k | c) - (k | c)");
        assert_eq!(r.order(), 0);
        assert!(scalar_rel_err(r.stiffness, v.get(Element::Spring) / 2.0) < 1e-9);
        assert!(scalar_rel_err(r.damping, v.get(Element::Damper) / 2.0) < 1e-9);
    }
}

#[test]
fn identical_parallel_branches_cancel_a_double_pole() {
    // (b - c) | (b - c) = 2 b c s / (b s + c): first order.
    let network = parse("(b - c) | (b - c)").expect("parse");
    for v in random_values(27, 20) {
        let r = assert_realisation_matches(&network, &v, "(b - c) | (b - c)");
        assert_eq!(r.order(), 1);
        assert!(scalar_rel_err(r.damping, 2.0 * v.get(Element::Damper)) < 1e-9);
        assert_eq!(r.stiffness, 0.0);
        assert_eq!(r.inertance, 0.0);
    }
}

#[test]
fn realisation_scaling_uses_powers_of_two_and_balances_b_and_c() {
    let v = ElementValues::new(25000.0, 30000.0, 1e-3, 1e-3);
    for name in ["L1", "L3", "L4", "L5", "L8"] {
        let r = preset_network(name).realise(&v).expect("realisation");
        assert_eq!(r.order(), 2, "{name}");
        assert_eq!(r.b[1], 0.0, "{name}: b = {}", r.b);
        // b is a scaled unit vector: a single power of two.
        let b0 = r.b[0];
        assert_eq!(b0.abs().log2().fract(), 0.0, "{name}: b = {}", r.b);
        let cmax = r.c.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
        let ratio = cmax / b0.abs();
        assert!(
            (0.5..=2.0).contains(&ratio),
            "{name}: |c|max / |b| = {ratio}"
        );
    }
}

mod parser;
