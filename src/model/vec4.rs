//! [`Vec4`]: one f64 per corner (fl, fr, rl, rr), the twin of the shader's
//! `vec4<f32>`. The tire model runs on all four corners at once through it.
//!
//! Every operation is elementwise and branch-free (comparisons give a
//! [`Mask4`], [`Vec4::select`] picks per lane), so the compiler turns it
//! into SIMD instructions: SSE2 on any x86-64, AVX2 where the engine runs
//! its AVX2 path. The results are the same bits either way: every
//! operation is IEEE-exact, in the same order, and never fused.

use std::ops::{Add, AddAssign, Div, Index, IndexMut, Mul, Neg, Sub};

/// Four f64, one per corner.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub(crate) struct Vec4(pub [f64; 4]);

/// Four lane masks, one per corner: all bits set (true) or clear (false),
/// so that selecting is bitwise and vectorises like the arithmetic.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Mask4(pub [u64; 4]);

macro_rules! elementwise {
    ($trait:ident, $method:ident, $op:tt) => {
        impl $trait for Vec4 {
            type Output = Vec4;
            #[inline(always)]
            fn $method(self, o: Vec4) -> Vec4 {
                let (a, b) = (self.0, o.0);
                Vec4([a[0] $op b[0], a[1] $op b[1], a[2] $op b[2], a[3] $op b[3]])
            }
        }
        impl $trait<f64> for Vec4 {
            type Output = Vec4;
            #[inline(always)]
            fn $method(self, o: f64) -> Vec4 {
                self $op Vec4::splat(o)
            }
        }
        impl $trait<Vec4> for f64 {
            type Output = Vec4;
            #[inline(always)]
            fn $method(self, o: Vec4) -> Vec4 {
                Vec4::splat(self) $op o
            }
        }
    };
}

elementwise!(Add, add, +);
elementwise!(Sub, sub, -);
elementwise!(Mul, mul, *);
elementwise!(Div, div, /);

impl Neg for Vec4 {
    type Output = Vec4;
    #[inline(always)]
    fn neg(self) -> Vec4 {
        Vec4(self.0.map(|x| -x))
    }
}

impl AddAssign for Vec4 {
    #[inline(always)]
    fn add_assign(&mut self, o: Vec4) {
        *self = *self + o;
    }
}

impl Index<usize> for Vec4 {
    type Output = f64;
    #[inline(always)]
    fn index(&self, i: usize) -> &f64 {
        &self.0[i]
    }
}

impl IndexMut<usize> for Vec4 {
    #[inline(always)]
    fn index_mut(&mut self, i: usize) -> &mut f64 {
        &mut self.0[i]
    }
}

impl From<[f64; 4]> for Vec4 {
    #[inline(always)]
    fn from(a: [f64; 4]) -> Vec4 {
        Vec4(a)
    }
}

const SIGN: u64 = 1 << 63;

impl Vec4 {
    #[inline(always)]
    pub(crate) const fn splat(v: f64) -> Vec4 {
        Vec4([v; 4])
    }

    /// (front, front, rear, rear).
    #[inline(always)]
    pub(crate) const fn axles(front: f64, rear: f64) -> Vec4 {
        Vec4([front, front, rear, rear])
    }

    /// |x| (clears the sign bit).
    #[inline(always)]
    pub(crate) fn abs(self) -> Vec4 {
        Vec4(self.0.map(|x| f64::from_bits(x.to_bits() & !SIGN)))
    }

    #[inline(always)]
    pub(crate) fn sqrt(self) -> Vec4 {
        Vec4(self.0.map(f64::sqrt))
    }

    /// Elementwise minimum (of non-NaN values).
    #[cfg(test)]
    #[inline(always)]
    pub(crate) fn min(self, o: Vec4) -> Vec4 {
        Vec4::select(self.lt(o), self, o)
    }

    /// Elementwise maximum (of non-NaN values).
    #[inline(always)]
    pub(crate) fn max(self, o: Vec4) -> Vec4 {
        Vec4::select(self.gt(o), self, o)
    }

    /// |self| with the sign of `sign`.
    #[inline(always)]
    pub(crate) fn copysign(self, sign: Vec4) -> Vec4 {
        let (a, s) = (self.0, sign.0);
        Vec4(std::array::from_fn(|i| {
            f64::from_bits((a[i].to_bits() & !SIGN) | (s[i].to_bits() & SIGN))
        }))
    }

    /// Sign of each lane: −1, 0 or +1 (0 for ±0).
    #[cfg(test)]
    #[inline(always)]
    pub(crate) fn sign(self) -> Vec4 {
        let one = Vec4::splat(1.0).copysign(self);
        Vec4::select(self.eq(Vec4::splat(0.0)), Vec4::splat(0.0), one)
    }

    #[inline(always)]
    pub(crate) fn sum(self) -> f64 {
        let a = self.0;
        ((a[0] + a[1]) + a[2]) + a[3]
    }

    #[cfg(test)]
    #[inline(always)]
    pub(crate) fn dot(self, o: Vec4) -> f64 {
        (self * o).sum()
    }

    #[inline(always)]
    pub(crate) fn gt(self, o: Vec4) -> Mask4 {
        let (a, b) = (self.0, o.0);
        Mask4(std::array::from_fn(|i| lane_mask(a[i] > b[i])))
    }

    #[inline(always)]
    pub(crate) fn lt(self, o: Vec4) -> Mask4 {
        o.gt(self)
    }

    #[cfg(test)]
    #[inline(always)]
    pub(crate) fn eq(self, o: Vec4) -> Mask4 {
        let (a, b) = (self.0, o.0);
        Mask4(std::array::from_fn(|i| lane_mask(a[i] == b[i])))
    }

    /// Per lane: `yes` where the mask is set, `no` elsewhere.
    #[inline(always)]
    pub(crate) fn select(m: Mask4, yes: Vec4, no: Vec4) -> Vec4 {
        let (m, y, n) = (m.0, yes.0, no.0);
        Vec4(std::array::from_fn(|i| {
            f64::from_bits((m[i] & y[i].to_bits()) | (!m[i] & n[i].to_bits()))
        }))
    }
}

#[inline(always)]
fn lane_mask(b: bool) -> u64 {
    (b as u64).wrapping_neg()
}

impl Mask4 {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn operations_are_elementwise() {
        let a = Vec4([1.0, -2.0, 3.0, -0.0]);
        let b = Vec4([4.0, 5.0, -6.0, 7.0]);
        assert_eq!((a + b).0, [5.0, 3.0, -3.0, 7.0]);
        assert_eq!((a * 2.0).0, [2.0, -4.0, 6.0, -0.0]);
        assert_eq!(a.abs().0, [1.0, 2.0, 3.0, 0.0]);
        assert_eq!(a.sign().0, [1.0, -1.0, 1.0, 0.0]);
        assert_eq!(b.copysign(a).0, [4.0, -5.0, 6.0, -7.0]);
        assert_eq!(a.max(b).0, [4.0, 5.0, 3.0, 7.0]);
        assert_eq!(a.min(b).0, [1.0, -2.0, -6.0, -0.0]);
        assert_eq!(a.dot(b), 4.0 - 10.0 - 18.0 + 0.0);
    }
}
