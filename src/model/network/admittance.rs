//! The exact admittance Y(s) = N(s)/D(s) of a network at given element values.

use super::*;
use nalgebra::Complex;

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
    pub(crate) fn zero() -> Self {
        Admittance {
            numerator: vec![0.0],
            denominator: vec![1.0],
        }
    }

    /// Whether this is identically zero (all numerator coefficients 0).
    #[cfg(test)]
    pub(crate) fn is_zero(&self) -> bool {
        self.numerator.iter().all(|&x| x == 0.0)
    }

    /// `Y(s)` in N·s/m at a complex frequency `s` (rad/s). Not finite at a
    /// pole.
    pub(crate) fn eval(&self, s: Complex<f64>) -> Complex<f64> {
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
    pub(crate) fn realise(&self) -> Result<Realisation, NetworkError> {
        realise_admittance(self)
    }
}

/// Applies the zero-value reduction. `None` means the network is open.
pub(super) fn reduce(n: &Network, v: &ElementValues) -> Result<Option<Network>, NetworkError> {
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

pub(super) fn single_or(mut members: Vec<Network>, make: fn(Vec<Network>) -> Network) -> Network {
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
///
/// # Errors
/// [`NetworkError::TooLarge`] as soon as a polynomial's degree exceeds
/// [`MAX_DEGREE`]: each step costs the product of the degrees, so the
/// bound keeps the composition linear in the network's size (a chain of
/// 100 000 `(b | c)` groups is refused at its 65th).
pub(super) fn compose(
    n: &Network,
    v: &ElementValues,
) -> Result<(Vec<f64>, Vec<f64>), NetworkError> {
    Ok(match n {
        Network::Element(e) => {
            let x = v.value(*e);
            match e.element {
                Element::SupportSpring | Element::Spring => (vec![x], vec![1.0, 0.0]),
                Element::Damper => (vec![x], vec![1.0]),
                Element::Inerter => (vec![x, 0.0], vec![1.0]),
            }
        }
        Network::Series(m) | Network::Parallel(m) => {
            let series = matches!(n, Network::Series(_));
            let mut iter = m.iter();
            let (mut num, mut den) = match iter.next() {
                Some(first) => compose(first, v)?,
                None => (vec![0.0], vec![1.0]),
            };
            for child in iter {
                let (n2, d2) = compose(child, v)?;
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
                rescale_if_extreme(&mut num, &mut den);
                let degree = num.len().max(den.len()) - 1;
                if degree > MAX_DEGREE {
                    return Err(NetworkError::TooLarge {
                        degree,
                        limit: MAX_DEGREE,
                    });
                }
            }
            (num, den)
        }
    })
}

/// Scales numerator and denominator together by a power of two (exact:
/// Y(s) and every later product and sum are unchanged bit for bit) when
/// their coefficients leave [2⁻⁴⁰⁰, 2⁴⁰⁰]: a long chain (100 dampers in
/// series is c¹⁰⁰ / (100 c⁹⁹)) would otherwise overflow f64. Ordinary
/// networks never reach that range, so their printed coefficients keep
/// their unnormalised form.
pub(super) fn rescale_if_extreme(num: &mut [f64], den: &mut [f64]) {
    let m = num
        .iter()
        .chain(den.iter())
        .filter(|x| x.is_finite())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    if m == 0.0 || (m <= 2f64.powi(400) && m >= 2f64.powi(-400)) {
        return;
    }
    // Within f64's exponent range in two steps at most.
    let e = (m.log2().round() as i32).clamp(-2000, 2000);
    let (a, b) = (-e / 2, -e - (-e / 2));
    let factor = 2f64.powi(a) * 2f64.powi(b);
    if !factor.is_finite() || factor == 0.0 {
        return;
    }
    for x in num.iter_mut().chain(den.iter_mut()) {
        *x *= factor;
    }
}
