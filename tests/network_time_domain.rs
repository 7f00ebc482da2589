//! The time-domain network used by the integrator (realisation +
//! ETDRK4 coefficients at the default step) reproduces Y(s): driven by a
//! sinusoidal strut velocity from its exact steady state, its force follows
//! Im(Y(iω) e^{iωt}) step after step.

use isdlab::engine::lane::CornerNetwork;
use isdlab::engine::state::NET_MAX;
use isdlab::model::network::{preset, resolve, ElementValues, PRESET_NAMES};
use nalgebra::{Complex, DMatrix, DVector};

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Maximum |F_sim − F_exact| / |Y(iω)| over `periods` periods, with input
/// Δv = sin ωt (Δx = (1 − cos ωt)/ω, Δa = ω cos ωt).
fn worst_force_error(expr: &str, v: &ElementValues, omega: f64, h: f64, periods: f64) -> f64 {
    let topo = resolve(expr).unwrap();
    let real = topo.network.realise(v).unwrap();
    let net = CornerNetwork::build(&topo, v, h).unwrap();
    let n = real.order();
    let s = Complex::new(0.0, omega);
    let y = topo.network.admittance(v).unwrap().eval(s);
    // Exact steady state of x' = A x + b sin ωt: x = Im(X e^{iωt}), X = (iωI − A)^{-1} b.
    let mut x = [0.0; NET_MAX];
    let big_x: Vec<Complex<f64>> = if n > 0 {
        let a = DMatrix::from_fn(n, n, |r, c| Complex::new(real.a[(r, c)], 0.0));
        let m = DMatrix::from_diagonal_element(n, n, s) - a;
        let b = DVector::from_fn(n, |r, _| Complex::new(real.b[r], 0.0));
        let sol = m.lu().solve(&b).unwrap();
        sol.iter().copied().collect()
    } else {
        vec![]
    };
    for r in 0..n {
        x[r] = big_x[r].im;
    }
    // The spring part k0/s of Y acts on Δx; with Δx = (1 − cos ωt)/ω its
    // constant offset k0/ω is not part of the sinusoidal response.
    let k0_offset = real.stiffness / omega;
    let steps = (periods * 2.0 * std::f64::consts::PI / omega / h).round() as usize;
    let mut worst: f64 = 0.0;
    for k in 0..=steps {
        let t = k as f64 * h;
        let dv = (omega * t).sin();
        let dx = (1.0 - (omega * t).cos()) / omega;
        let da = omega * (omega * t).cos();
        let f = net.force(&x, dv, dx) + real.inertance * da - k0_offset;
        let exact = (y * Complex::new(0.0, omega * t).exp()).im;
        worst = worst.max((f - exact).abs() / y.norm());
        let vin = |tt: f64| (omega * tt).sin();
        let (v1, v2, v4) = (vin(t), vin(t + 0.5 * h), vin(t + h));
        let mut a = [0.0; NET_MAX];
        let mut b = [0.0; NET_MAX];
        let mut c = [0.0; NET_MAX];
        let mut next = [0.0; NET_MAX];
        net.stage(&x, v1, &mut a);
        net.stage(&x, v2, &mut b);
        net.stage(&a, 2.0 * v2 - v1, &mut c);
        net.advance(&x, [v1, v2, v2, v4], &mut next);
        let _ = (b, c);
        x = next;
    }
    worst
}

#[test]
fn every_preset_in_the_time_domain_follows_its_admittance() {
    let mut rng = Lcg(42);
    for name in PRESET_NAMES {
        let expr = preset(name).unwrap().expression;
        for _ in 0..5 {
            let v = ElementValues {
                support_spring: 10_000.0 + 20_000.0 * rng.next(),
                spring: 1.0 + 30_000.0 * rng.next(),
                damper: 1.0 + 5000.0 * rng.next(),
                inerter: 1.0 + 5000.0 * rng.next(),
            };
            for omega in [2.0, 10.0, 60.0] {
                let err = worst_force_error(&expr, &v, omega, 1e-3, 3.0);
                // ETDRK4 at ω h ≤ 0.06: local error O((ω h)^5), far below 1e-6.
                if omega == 60.0 {
                    eprintln!("{name} ω=60: {err:.2e}");
                }
                assert!(
                    err < 1e-6,
                    "{name} {v:?} ω = {omega}: relative force error {err:.3e}"
                );
            }
        }
    }
}

#[test]
fn stiff_series_branches_stay_exact_at_the_default_step() {
    // k = 30 000 N/m in series with c = 1 N·s/m: an internal mode at −30 000 1/s,
    // 30 times faster than the step. Plain RK4 would blow up here.
    let v = ElementValues {
        support_spring: 25_000.0,
        spring: 30_000.0,
        damper: 1.0,
        inerter: 1e-3,
    };
    for expr in [
        "K | k - c",
        "K | k - b - c",
        "K | b - (k | c)",
        "K | c | b - k",
        "K | k - (b | c)",
    ] {
        let err = worst_force_error(expr, &v, 10.0, 1e-3, 2.0);
        eprintln!("stiff {expr}: {err:.2e}");
        assert!(err < 1e-5, "{expr}: relative force error {err:.3e}");
    }
}
