//! Exponential time differencing, fourth order (ETDRK4, Cox & Matthews 2002).
//!
//! The state splits as x' = L x + N(x, t) with L linear and possibly stiff:
//! each network's internal dynamics (L = A, its state matrix) and each wheel's
//! spin (L = λ, the local slip stiffness, frozen over one step). For the
//! mechanical states L = 0 and the scheme is exactly classical RK4. The
//! φ-functions make the scheme exact for the linear part at any stiffness and
//! exact for constant forcing (it reaches the quasi-steady state of a fast
//! mode without overshoot), which plain RK4 or the Lawson integrating-factor
//! scheme are not.
//!
//! Stages, with E = e^{Lh}, E_2 = e^{Lh/2}, P = (h/2) φ1(Lh/2):
//! ```text
//! a = E_2 x + P N(x)          b = E_2 x + P N(a)
//! c = E_2 a + P (2 N(b) − N(x))
//! x' = E x + h [w1 N(x) + w2 (N(a) + N(b)) + w4 N(c)]
//! w1 = φ1 − 3φ2 + 4φ3,  w2 = 2φ2 − 4φ3,  w4 = −φ2 + 4φ3   (at Lh)
//! ```

use nalgebra::DMatrix;

/// Coefficients of one scalar ETDRK4 step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ScalarEtd {
    /// e^{z/2}
    pub exp_half: f64,
    /// e^{z}
    pub exp_full: f64,
    /// e^{z} − 1, accurate for small z (= z φ1(z)).
    pub exp_full_m1: f64,
    /// (h/2) φ1(z/2)
    pub p_half: f64,
    /// h w1(z), h w2(z), h w4(z)
    pub w1: f64,
    pub w2: f64,
    pub w4: f64,
}

/// φ1, φ2, φ3 of a scalar z, accurate for every z ≤ 0 (and moderate z > 0):
/// a Taylor series near 0 (where the closed forms cancel), closed forms
/// elsewhere.
pub(crate) fn phi123(z: f64) -> (f64, f64, f64) {
    if z.abs() < 0.5 {
        // φ_k(z) = Σ_j z^j / (j+k)!, 14 terms (|z|¹⁴/15! < 5e-17), by Horner.
        let series = |k: usize| {
            let mut acc = 0.0;
            for j in (0..14).rev() {
                acc = acc * z + INV_FACTORIAL[j + k];
            }
            acc
        };
        (series(1), series(2), series(3))
    } else {
        let ez = z.exp();
        let p1 = (ez - 1.0) / z;
        let p2 = (ez - 1.0 - z) / (z * z);
        let p3 = (ez - 1.0 - z - 0.5 * z * z) / (z * z * z);
        (p1, p2, p3)
    }
}

/// 1/n! for n = 0..=16.
const INV_FACTORIAL: [f64; 17] = {
    let mut t = [1.0; 17];
    let mut n = 1;
    while n < 17 {
        t[n] = t[n - 1] / n as f64;
        n += 1;
    }
    t
};

/// Scalar step coefficients for rate λ (1/s) and step h (s), from one
/// exponential: e^{z/2} − 1 by `exp_m1`, e^{z} − 1 = (e^{z/2} − 1)(e^{z/2} + 1).
/// For |z| < 0.5 the φ-functions come from their series (the closed forms
/// cancel there), otherwise from the closed forms.
pub(crate) fn scalar_etd(lambda: f64, h: f64) -> ScalarEtd {
    let z = lambda * h;
    let half_m1 = (0.5 * z).exp_m1();
    let full_m1 = half_m1 * (2.0 + half_m1);
    let (p1h, p1, p2, p3) = if z.abs() < 0.5 {
        let (p1h, _, _) = phi123(0.5 * z);
        let (p1, p2, p3) = phi123(z);
        (p1h, p1, p2, p3)
    } else {
        (
            half_m1 / (0.5 * z),
            full_m1 / z,
            (full_m1 - z) / (z * z),
            (full_m1 - z - 0.5 * z * z) / (z * z * z),
        )
    };
    ScalarEtd {
        exp_half: 1.0 + half_m1,
        exp_full: 1.0 + full_m1,
        exp_full_m1: full_m1,
        p_half: 0.5 * h * p1h,
        w1: h * (p1 - 3.0 * p2 + 4.0 * p3),
        w2: h * (2.0 * p2 - 4.0 * p3),
        w4: h * (-p2 + 4.0 * p3),
    }
}

/// Matrix step coefficients for x' = A x + b·v(t), scalar input v:
/// `(E, E_2, P·b, h w1 b, h w2 b, h w4 b)`.
pub(crate) struct MatrixEtd {
    pub exp_full: DMatrix<f64>,
    pub exp_half: DMatrix<f64>,
    pub p_half_b: Vec<f64>,
    pub w1_b: Vec<f64>,
    pub w2_b: Vec<f64>,
    pub w4_b: Vec<f64>,
}

/// e^{hA} and h φ_k(hA) b for k = 1..3 from one exponential of the
/// augmented matrix [[hA, h b, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1], [0, 0, 0, 0]]
/// (Al-Mohy & Higham): its last three columns hold h φ1 b, h φ2 b, h φ3 b.
fn phi_columns(a: &DMatrix<f64>, b: &[f64], h: f64) -> (DMatrix<f64>, [Vec<f64>; 3]) {
    let n = a.nrows();
    let mut m = DMatrix::<f64>::zeros(n + 3, n + 3);
    for i in 0..n {
        for j in 0..n {
            m[(i, j)] = h * a[(i, j)];
        }
        m[(i, n)] = h * b[i];
    }
    m[(n, n + 1)] = 1.0;
    m[(n + 1, n + 2)] = 1.0;
    let e = m.exp();
    let exp_a = e.view((0, 0), (n, n)).into_owned();
    let col = |k: usize| (0..n).map(|i| e[(i, n + k)]).collect::<Vec<f64>>();
    (exp_a, [col(0), col(1), col(2)])
}

/// The exact step of x' = A x + b u(t) for an input linear over the step
/// (a first-order hold): e^{hA} (row-major), h φ1(hA) b and h φ2(hA) b,
/// so that x(h) = e^{hA} x(0) + h φ1 b u(0) + h φ2 b (u(h) − u(0)). `a` is
/// row-major n × n.
pub(crate) fn hold_step(n: usize, a: &[f64], b: &[f64], h: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let a = DMatrix::from_row_slice(n, n, a);
    let (e, [hp1, hp2, _]) = phi_columns(&a, b, h);
    let rows = (0..n * n).map(|k| e[(k / n, k % n)]).collect();
    (rows, hp1, hp2)
}

/// ETDRK4 coefficients of a linear system with step h.
pub(crate) fn matrix_etd(a: &DMatrix<f64>, b: &[f64], h: f64) -> MatrixEtd {
    let (exp_full, [hp1, hp2, hp3]) = phi_columns(a, b, h);
    let (exp_half, [hp1_half, _, _]) = phi_columns(a, b, 0.5 * h);
    let n = a.nrows();
    let comb = |c1: f64, c2: f64, c3: f64| -> Vec<f64> {
        (0..n)
            .map(|i| c1 * hp1[i] + c2 * hp2[i] + c3 * hp3[i])
            .collect()
    };
    MatrixEtd {
        w1_b: comb(1.0, -3.0, 4.0),
        w2_b: comb(0.0, 2.0, -4.0),
        w4_b: comb(0.0, -1.0, 4.0),
        p_half_b: hp1_half,
        exp_full,
        exp_half,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phi_functions_are_continuous_across_the_series_switch() {
        for &z in &[0.4999999, 0.5000001, -0.4999999, -0.5000001] {
            let (a1, a2, a3) = phi123(z);
            let ez: f64 = z.exp();
            let c1 = (ez - 1.0) / z;
            let c2 = (ez - 1.0 - z) / (z * z);
            let c3 = (ez - 1.0 - z - 0.5 * z * z) / (z * z * z);
            assert!((a1 - c1).abs() < 1e-12 && (a2 - c2).abs() < 1e-12 && (a3 - c3).abs() < 1e-11);
        }
        let (p1, p2, p3) = phi123(0.0);
        assert_eq!((p1, p2, p3), (1.0, 0.5, 1.0 / 6.0));
    }

    #[test]
    fn matrix_coefficients_reduce_to_the_scalar_ones() {
        for &lambda in &[-3.0e4, -50.0, -1.0, 0.0, 2.0] {
            let h = 1e-3;
            let a = DMatrix::from_element(1, 1, lambda);
            let m = matrix_etd(&a, &[1.0], h);
            let s = scalar_etd(lambda, h);
            let close = |x: f64, y: f64| (x - y).abs() <= 1e-10 * (1.0 + y.abs()) * h.max(1.0);
            assert!(close(m.exp_full[(0, 0)], s.exp_full), "{lambda}");
            assert!(close(m.exp_half[(0, 0)], s.exp_half));
            assert!(close(m.p_half_b[0], s.p_half));
            assert!(close(m.w1_b[0], s.w1) && close(m.w2_b[0], s.w2) && close(m.w4_b[0], s.w4));
        }
    }

    #[test]
    fn stiff_scalar_step_reaches_the_quasi_steady_state() {
        // x' = λ (x − 1) with λ h = −40: one step from 0 must land on 1.
        let (lambda, h) = (-4.0e4, 1e-3);
        let s = scalar_etd(lambda, h);
        let n = -lambda; // N(x) = f − λ x = −λ (constant)
        let a = s.exp_half * 0.0 + s.p_half * n;
        let b = s.exp_half * 0.0 + s.p_half * n;
        let _c = s.exp_half * a + s.p_half * (2.0 * n - n);
        let _ = b;
        let x1 = s.exp_full * 0.0 + s.w1 * n + s.w2 * 2.0 * n + s.w4 * n;
        assert!((x1 - 1.0).abs() < 1e-12, "x1 = {x1}");
    }
}
