//! The time-domain realisation F = e·Δa + d·Δv + k0·Δx + cᵀx of an admittance.

use super::*;
#[cfg(test)]
use nalgebra::Complex;
use nalgebra::{DMatrix, DVector};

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
    pub(crate) fn order(&self) -> usize {
        self.a.nrows()
    }

    /// `e·s + d + k0/s + cᵀ (sI − A)⁻¹ b` in N·s/m at complex frequency `s`
    /// (rad/s). Not finite at a pole (NaN if the fields have inconsistent
    /// sizes).
    #[cfg(test)]
    pub(crate) fn frequency_response(&self, s: Complex<f64>) -> Complex<f64> {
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
pub(super) const NOISE: f64 = 64.0 * f64::EPSILON;

pub(super) fn realise_admittance(y: &Admittance) -> Result<Realisation, NetworkError> {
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

pub(super) fn static_realisation(inertance: f64, damping: f64, stiffness: f64) -> Realisation {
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
pub(super) fn controllable_form(
    rest: &[f64],
    den0: &[f64],
) -> (DMatrix<f64>, DVector<f64>, DVector<f64>) {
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
pub(super) fn companion(p: &[f64]) -> DMatrix<f64> {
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
pub(super) fn balance(a: &mut DMatrix<f64>) -> Vec<f64> {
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
