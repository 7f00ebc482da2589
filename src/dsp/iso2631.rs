//! ISO 2631-1:1997 frequency weightings, as ISO 8041:2005 defines their
//! filters (ISO 2631-1 Annex A, Table A.2), and the comfort reactions of
//! ISO 2631-1 Annex C.
//!
//! Each weighting is the product of four sections, ω_i = 2π f_i:
//!
//! ```text
//! band-limiting high-pass   H_h = s² / (s² + √2 ω1 s + ω1²)
//! band-limiting low-pass    H_l = ω2² / (s² + √2 ω2 s + ω2²)
//! a–v transition            H_t = (1 + s/ω3) / (1 + s/(Q4 ω4) + s²/ω4²)   (numerator 1 for f3 = ∞)
//! upward step               H_s = (s² + ω5 s/Q5 + ω5²) / (s² + ω6 s/Q6 + ω6²)   (absent for f5 = f6 = ∞)
//! ```
//!
//! with the parameters of [`Weighting::params`] (ISO 2631-1 Table A.2). The
//! upward step's gain is (f5/f6)² at low frequency and 1 at high
//! frequency. Realised as a cascade of second-order sections in a balanced
//! controllable form ([`Weighting::state_space`]), whose exact
//! discretisation (`crate::engine::comfort`) the engine integrates with the
//! vehicle.

#[cfg(test)]
use rustfft::num_complex::Complex;

/// An ISO 2631-1 frequency weighting.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Weighting {
    /// Vertical (z) whole-body vibration, seated, for comfort and health.
    Wk,
    /// Horizontal (x, y) whole-body vibration.
    Wd,
    /// Rotational (roll, pitch, yaw) vibration of the seat.
    We,
    /// Vertical vibration for motion sickness (defined and checked against
    /// the standard; no metric uses it yet).
    #[cfg_attr(not(test), allow(dead_code))]
    Wf,
}

/// The filter parameters of one weighting (Hz; `None` for ∞).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct WeightingParams {
    pub f1: f64,
    pub f2: f64,
    pub f3: Option<f64>,
    pub f4: f64,
    pub q4: f64,
    /// The upward step (f5, Q5, f6, Q6), where the weighting has one.
    pub step: Option<(f64, f64, f64, f64)>,
}

/// A second-order section (b2 s² + b1 s + b0) / (s² + a1 s + a0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Section {
    pub b: [f64; 3],
    pub a1: f64,
    pub a0: f64,
}

/// A continuous linear system ẋ = A x + B u, y = C x + D u (A row-major,
/// n × n).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct StateSpace {
    pub n: usize,
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub c: Vec<f64>,
    pub d: f64,
}

const TAU: f64 = 2.0 * std::f64::consts::PI;

impl Weighting {
    /// Every weighting.
    #[cfg(test)]
    pub(crate) const ALL: [Weighting; 4] =
        [Weighting::Wk, Weighting::Wd, Weighting::We, Weighting::Wf];

    /// The states of its realisation: two per section.
    pub(crate) const fn states(self) -> usize {
        match self {
            Weighting::Wk | Weighting::Wf => 8,
            Weighting::Wd | Weighting::We => 6,
        }
    }

    pub(crate) fn name(self) -> &'static str {
        match self {
            Weighting::Wk => "Wk",
            Weighting::Wd => "Wd",
            Weighting::We => "We",
            Weighting::Wf => "Wf",
        }
    }

    /// ISO 2631-1:1997 Table A.2 (the parameters of ISO 8041's filters).
    pub(crate) fn params(self) -> WeightingParams {
        let p = |f1, f2, f3, f4, q4, step| WeightingParams {
            f1,
            f2,
            f3,
            f4,
            q4,
            step,
        };
        match self {
            Weighting::Wk => p(
                0.4,
                100.0,
                Some(12.5),
                12.5,
                0.63,
                Some((2.37, 0.91, 3.35, 0.91)),
            ),
            Weighting::Wd => p(0.4, 100.0, Some(2.0), 2.0, 0.63, None),
            Weighting::We => p(0.4, 100.0, Some(1.0), 1.0, 0.63, None),
            Weighting::Wf => p(
                0.08,
                0.63,
                None,
                0.25,
                0.86,
                Some((0.0625, 0.80, 0.10, 0.80)),
            ),
        }
    }

    /// The weighting's sections, in cascade order.
    pub(crate) fn sections(self) -> Vec<Section> {
        let p = self.params();
        let (w1, w2, w4) = (TAU * p.f1, TAU * p.f2, TAU * p.f4);
        let sqrt2 = std::f64::consts::SQRT_2;
        let mut out = vec![
            Section {
                b: [1.0, 0.0, 0.0],
                a1: sqrt2 * w1,
                a0: w1 * w1,
            },
            Section {
                b: [0.0, 0.0, w2 * w2],
                a1: sqrt2 * w2,
                a0: w2 * w2,
            },
            Section {
                // (1 + s/ω3) ω4² / (s² + ω4 s/Q4 + ω4²)
                b: [0.0, p.f3.map_or(0.0, |f3| w4 * w4 / (TAU * f3)), w4 * w4],
                a1: w4 / p.q4,
                a0: w4 * w4,
            },
        ];
        if let Some((f5, q5, f6, q6)) = p.step {
            let (w5, w6) = (TAU * f5, TAU * f6);
            out.push(Section {
                b: [1.0, w5 / q5, w5 * w5],
                a1: w6 / q6,
                a0: w6 * w6,
            });
        }
        out
    }

    /// H(s) at a complex frequency s (rad/s).
    #[cfg(test)]
    pub(crate) fn response(self, s: Complex<f64>) -> Complex<f64> {
        self.sections()
            .iter()
            .map(|q| (q.b[0] * s * s + q.b[1] * s + q.b[2]) / (s * s + q.a1 * s + q.a0))
            .product()
    }

    /// |H(j 2π f)|: the weighting factor at f Hz.
    #[cfg(test)]
    pub(crate) fn magnitude(self, f_hz: f64) -> f64 {
        self.response(Complex::new(0.0, TAU * f_hz)).norm()
    }

    /// The cascade as one linear system. Each section is realised in the
    /// balanced controllable form (states x₁ ω₀ and x₂, ω₀ = √a0), so that
    /// its two states are of the same size:
    /// ẋ₁ = ω₀ x₂, ẋ₂ = −ω₀ x₁ − a1 x₂ + u, y = (b0 − b2 a0)/ω₀ x₁ + (b1 − b2 a1) x₂ + b2 u.
    pub(crate) fn state_space(self) -> StateSpace {
        let mut sys = StateSpace {
            n: 0,
            a: Vec::new(),
            b: Vec::new(),
            c: Vec::new(),
            d: 1.0,
        };
        for q in self.sections() {
            let w0 = q.a0.sqrt();
            let section = StateSpace {
                n: 2,
                a: vec![0.0, w0, -w0, -q.a1],
                b: vec![0.0, 1.0],
                c: vec![(q.b[2] - q.b[0] * q.a0) / w0, q.b[1] - q.b[0] * q.a1],
                d: q.b[0],
            };
            sys = sys.then(&section);
        }
        sys
    }
}

impl StateSpace {
    /// This system followed by `next` (u → self → next → y):
    /// A = [[A₁, 0], [B₂C₁, A₂]], B = [B₁; B₂D₁], C = [D₂C₁, C₂], D = D₂D₁.
    pub(crate) fn then(&self, next: &StateSpace) -> StateSpace {
        let (n1, n2) = (self.n, next.n);
        let n = n1 + n2;
        let mut a = vec![0.0; n * n];
        for i in 0..n1 {
            for j in 0..n1 {
                a[i * n + j] = self.a[i * n1 + j];
            }
        }
        for i in 0..n2 {
            for j in 0..n1 {
                a[(n1 + i) * n + j] = next.b[i] * self.c[j];
            }
            for j in 0..n2 {
                a[(n1 + i) * n + n1 + j] = next.a[i * n2 + j];
            }
        }
        let mut b = self.b.clone();
        b.extend(next.b.iter().map(|x| x * self.d));
        let mut c: Vec<f64> = self.c.iter().map(|x| x * next.d).collect();
        c.extend(&next.c);
        StateSpace {
            n,
            a,
            b,
            c,
            d: self.d * next.d,
        }
    }

    /// C (jωI − A)⁻¹ B + D at ω rad/s (by Gaussian elimination), for tests.
    #[cfg(test)]
    pub(crate) fn response(&self, omega: f64) -> Complex<f64> {
        let n = self.n;
        let mut m: Vec<Complex<f64>> = (0..n * n)
            .map(|k| {
                let (i, j) = (k / n, k % n);
                let diag = if i == j {
                    Complex::new(0.0, omega)
                } else {
                    Complex::new(0.0, 0.0)
                };
                diag - self.a[k]
            })
            .collect();
        let mut x: Vec<Complex<f64>> = self.b.iter().map(|&v| Complex::new(v, 0.0)).collect();
        for col in 0..n {
            let piv = (col..n)
                .max_by(|&p, &q| m[p * n + col].norm().total_cmp(&m[q * n + col].norm()))
                .unwrap_or(col);
            for j in 0..n {
                m.swap(col * n + j, piv * n + j);
            }
            x.swap(col, piv);
            for r in col + 1..n {
                let f = m[r * n + col] / m[col * n + col];
                for j in col..n {
                    let v = m[col * n + j];
                    m[r * n + j] -= f * v;
                }
                let v = x[col];
                x[r] -= f * v;
            }
        }
        for col in (0..n).rev() {
            let mut v = x[col];
            for j in col + 1..n {
                v -= m[col * n + j] * x[j];
            }
            x[col] = v / m[col * n + col];
        }
        x.iter()
            .zip(&self.c)
            .map(|(xi, ci)| xi * ci)
            .sum::<Complex<f64>>()
            + self.d
    }
}

/// ISO 2631-1:1997 Annex C: the likely comfort reaction to a point
/// vibration total value a_v (m/s²). The standard's bands overlap; each
/// value gets the highest band whose lower bound it reaches
/// (0.315, 0.5, 0.8, 1.25, 2 m/s²).
pub(crate) fn comfort_reaction(av: f64) -> &'static str {
    if !av.is_finite() {
        return "unknown (not a finite value)";
    }
    const BANDS: [(f64, &str); 5] = [
        (2.0, "extremely uncomfortable"),
        (1.25, "very uncomfortable"),
        (0.8, "uncomfortable"),
        (0.5, "fairly uncomfortable"),
        (0.315, "a little uncomfortable"),
    ];
    BANDS
        .iter()
        .find(|(lo, _)| av >= *lo)
        .map_or("not uncomfortable", |(_, name)| name)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ISO 2631-1:1997 Table 3 (principal weightings Wk, Wd) and Table 4
    /// (We, Wf): the weighting factors at one-third-octave centre
    /// frequencies, ×1000 in the standard, here as factors.
    const TABLE: [(f64, [f64; 4]); 12] = [
        (0.1, [0.031, 0.062, 0.063, 0.695]),
        (0.2, [0.121, 0.243, 0.245, 0.992]),
        (0.5, [0.418, 0.853, 0.862, 0.224]),
        (1.0, [0.482, 1.011, 0.880, 0.024]),
        (2.0, [0.531, 0.890, 0.512, 0.002]),
        (4.0, [0.967, 0.512, 0.253, 0.000]),
        (5.0, [1.039, 0.409, 0.202, 0.000]),
        (8.0, [1.036, 0.253, 0.125, 0.000]),
        (10.0, [0.988, 0.202, 0.100, 0.000]),
        (16.0, [0.769, 0.125, 0.063, 0.000]),
        (31.5, [0.405, 0.063, 0.032, 0.000]),
        (63.0, [0.186, 0.030, 0.015, 0.000]),
    ];

    #[test]
    fn each_weighting_has_the_standards_factors_within_a_tenth_of_a_decibel() {
        // The table prints three decimals: a factor agrees where it is
        // within 0.1 dB or within the half unit of its last decimal.
        for (f, row) in TABLE {
            for (w, want) in Weighting::ALL.into_iter().zip(row) {
                let got = w.magnitude(f);
                let db = 20.0 * (got / want).log10();
                assert!(
                    db.abs() <= 0.1 || (got - want).abs() <= 0.0005,
                    "{} at {f} Hz: {got:.4}, the standard {want} ({db:+.3} dB)",
                    w.name()
                );
            }
        }
    }

    #[test]
    fn the_state_space_cascade_is_the_transfer_function() {
        for w in Weighting::ALL {
            let sys = w.state_space();
            assert_eq!(sys.n, 2 * w.sections().len());
            assert_eq!(sys.n, w.states());
            for f in [0.05, 0.3, 1.0, 4.0, 12.5, 40.0, 150.0] {
                let want = w.response(Complex::new(0.0, TAU * f));
                let got = sys.response(TAU * f);
                assert!(
                    (got - want).norm() <= 1e-9 * want.norm().max(1e-6),
                    "{} at {f} Hz: {got} against {want}",
                    w.name()
                );
            }
        }
    }

    #[test]
    fn the_comfort_reactions_follow_annex_c() {
        let cases = [
            (0.0, "not uncomfortable"),
            (0.3149, "not uncomfortable"),
            (0.315, "a little uncomfortable"),
            (0.6, "fairly uncomfortable"),
            (1.0, "uncomfortable"),
            (1.3, "very uncomfortable"),
            (2.5, "extremely uncomfortable"),
        ];
        for (av, band) in cases {
            assert_eq!(comfort_reaction(av), band, "{av}");
        }
        assert!(comfort_reaction(f64::NAN).starts_with("unknown"));
    }
}
