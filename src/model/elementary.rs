//! `atan`, `sin` and `sin_cos` in f64 for the tire model, after the Cephes
//! library (S. L. Moshier): the same rational and polynomial
//! approximations, accurate to 1 ulp (atan) and 2 ulp (sin, cos) against
//! the correctly rounded values.
//!
//! Why not the platform's libm: the Magic Formula calls atan seven and sin
//! three times per tire and evaluation, over half of the CPU reference's
//! instructions with glibc (whose paths for the last bit cost about twice
//! these); and these are plain arithmetic, so the reference gives the same
//! bits on every platform, where libm implementations differ in the last
//! bit. The tests compare them with `std` over wide ranges. [`atan4`] and
//! [`sin_cos4`] are the same formulas on four corners at once, branch-free.

// The coefficients are quoted as published.
#![allow(clippy::excessive_precision)]

use crate::model::vec4::{Mask4, Vec4};

/// tan(3π/8)
const T3P8: f64 = 2.414_213_562_373_095_048_80;
/// The part of π/2 that an f64 cannot hold (π/2 − f64(π/2)).
const MOREBITS: f64 = 6.123_233_995_736_765_886_130e-17;
const PIO2: f64 = std::f64::consts::FRAC_PI_2;
const PIO4: f64 = std::f64::consts::FRAC_PI_4;
const ATAN_P: [f64; 5] = [
    -8.750_608_600_031_904_122_785e-1,
    -1.615_753_718_733_365_076_637e1,
    -7.500_855_792_314_704_667_340e1,
    -1.228_866_684_490_136_173_410e2,
    -6.485_021_904_942_025_371_773e1,
];
/// Denominator coefficients after its leading 1.
const ATAN_Q: [f64; 5] = [
    2.485_846_490_142_306_297_962e1,
    1.650_270_098_316_988_542_046e2,
    4.328_810_604_912_902_668_951e2,
    4.853_903_996_359_136_964_868e2,
    1.945_506_571_482_613_964_425e2,
];

/// Arc tangent, rad, in (−π/2, π/2). The argument is reduced to
/// |x| ≤ 0.66 by atan x = π/4 + atan((x − 1)/(x + 1)) or
/// π/2 + atan(−1/x), then atan x = x + x z P(z)/Q(z), z = x².
#[cfg(test)]
#[inline]
pub(crate) fn atan(x: f64) -> f64 {
    let a = x.abs();
    let (base, r, extra) = if a > T3P8 {
        (PIO2, -1.0 / a, MOREBITS)
    } else if a > 0.66 {
        (PIO4, (a - 1.0) / (a + 1.0), 0.5 * MOREBITS)
    } else {
        (0.0, a, 0.0)
    };
    let z = r * r;
    let p = (((ATAN_P[0] * z + ATAN_P[1]) * z + ATAN_P[2]) * z + ATAN_P[3]) * z + ATAN_P[4];
    let q = ((((z + ATAN_Q[0]) * z + ATAN_Q[1]) * z + ATAN_Q[2]) * z + ATAN_Q[3]) * z + ATAN_Q[4];
    let y = base + (r * (z * p / q) + r + extra);
    if x.is_nan() {
        x
    } else {
        y.copysign(x)
    }
}

const SIN_C: [f64; 6] = [
    1.589_623_015_765_465_680_60e-10,
    -2.505_074_776_285_780_728_66e-8,
    2.755_731_362_138_572_452_13e-6,
    -1.984_126_982_958_953_859_96e-4,
    8.333_333_333_322_118_588_78e-3,
    -1.666_666_666_666_663_072_95e-1,
];
const COS_C: [f64; 6] = [
    -1.135_853_652_138_768_173_00e-11,
    2.087_570_084_197_473_167_78e-9,
    -2.755_731_417_929_673_881_12e-7,
    2.480_158_728_885_170_453_48e-5,
    -1.388_888_888_887_305_641_16e-3,
    4.166_666_666_666_659_292_18e-2,
];
/// π/4 in three parts (Cody–Waite), so that the reduction is exact for
/// the arguments met here.
const DP1: f64 = 7.853_981_256_484_985_351_56e-1;
const DP2: f64 = 3.774_894_707_930_798_176_68e-8;
const DP3: f64 = 2.695_151_429_079_059_526_45e-15;
const FOUR_OVER_PI: f64 = 1.273_239_544_735_162_686_15;

#[inline(always)]
fn sin_poly(z: f64, zz: f64) -> f64 {
    let p = ((((SIN_C[0] * zz + SIN_C[1]) * zz + SIN_C[2]) * zz + SIN_C[3]) * zz + SIN_C[4]) * zz
        + SIN_C[5];
    z + z * zz * p
}

#[inline(always)]
fn cos_poly(zz: f64) -> f64 {
    let p = ((((COS_C[0] * zz + COS_C[1]) * zz + COS_C[2]) * zz + COS_C[3]) * zz + COS_C[4]) * zz
        + COS_C[5];
    1.0 - 0.5 * zz + zz * zz * p
}

/// π/2 in three parts (Cody–Waite): the first two have trailing zeros, so
/// q·PIO2_1 and q·PIO2_2 are exact for the quadrant counts met here.
const PIO2_1: f64 = 2.0 * DP1;
const PIO2_2: f64 = 2.0 * DP2;
const PIO2_3: f64 = 2.0 * DP3;
const TWO_OVER_PI: f64 = 0.5 * FOUR_OVER_PI;
/// 1.5·2⁵²: adding and subtracting it rounds an f64 below 2⁵¹ to the
/// nearest integer (ties to even) without a library call.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

/// Largest |x| the reduction here serves; beyond it (and for non-finite x)
/// `std` takes over.
const REDUCE_MAX: f64 = 1_048_576.0;

/// x = r + q·π/2 with r ∈ [−π/4, π/4] (to rounding): (r, q mod 4). No
/// branch: the tire model's arguments change quadrant unpredictably.
#[inline(always)]
fn reduce(x: f64) -> (f64, u64) {
    let q = (x * TWO_OVER_PI + ROUND_MAGIC) - ROUND_MAGIC;
    let r = ((x - q * PIO2_1) - q * PIO2_2) - q * PIO2_3;
    (r, (q as i64 as u64) & 3)
}

/// sin x, accurate to 2 ulp.
#[inline(always)]
pub(crate) fn sin(x: f64) -> f64 {
    if x.is_nan() || x.abs() >= REDUCE_MAX {
        return x.sin();
    }
    let (r, q) = reduce(x);
    let rr = r * r;
    let (s, c) = (sin_poly(r, rr), cos_poly(rr));
    let v = if q & 1 == 0 { s } else { c };
    if q & 2 == 0 {
        v
    } else {
        -v
    }
}

/// (sin x, cos x), each accurate to 2 ulp.
#[inline(always)]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() >= REDUCE_MAX {
        return x.sin_cos();
    }
    let (r, q) = reduce(x);
    let rr = r * r;
    let (s, c) = (sin_poly(r, rr), cos_poly(rr));
    // Quadrant q: (sin, cos) of x is (s, c), (c, −s), (−s, −c), (−c, s).
    let (sin_x, cos_x) = if q & 1 == 0 { (s, c) } else { (c, -s) };
    if q & 2 == 0 {
        (sin_x, cos_x)
    } else {
        (-sin_x, -cos_x)
    }
}

/// [`atan`] of four values at once, branch-free (the same operations,
/// hence the same bits, lane by lane).
#[inline(never)]
pub(crate) fn atan4(x: Vec4) -> Vec4 {
    let a = x.abs();
    let big = a.gt(Vec4::splat(T3P8));
    let mid = a.gt(Vec4::splat(0.66));
    let num = Vec4::select(big, Vec4::splat(-1.0), Vec4::select(mid, a - 1.0, a));
    let den = Vec4::select(big, a, Vec4::select(mid, a + 1.0, Vec4::splat(1.0)));
    let base = Vec4::select(
        big,
        Vec4::splat(PIO2),
        Vec4::select(mid, Vec4::splat(PIO4), Vec4::splat(0.0)),
    );
    let extra = Vec4::select(
        big,
        Vec4::splat(MOREBITS),
        Vec4::select(mid, Vec4::splat(0.5 * MOREBITS), Vec4::splat(0.0)),
    );
    let r = num / den;
    let z = r * r;
    let p = (((ATAN_P[0] * z + ATAN_P[1]) * z + ATAN_P[2]) * z + ATAN_P[3]) * z + ATAN_P[4];
    let q = ((((z + ATAN_Q[0]) * z + ATAN_Q[1]) * z + ATAN_Q[2]) * z + ATAN_Q[3]) * z + ATAN_Q[4];
    let y = base + (r * (z * p / q) + r + extra);
    y.copysign(x)
}

/// [`sin_cos`] of four values at once, branch-free, for |x| < 2²⁰ (the
/// tire model's arguments are below 5). The quadrant is read from the low
/// bits of the rounding sum (1.5·2⁵² + q has q's low bits), so no lane
/// leaves the vector registers.
#[inline(always)]
pub(crate) fn sin_cos4(x: Vec4) -> (Vec4, Vec4) {
    let t = x * TWO_OVER_PI + ROUND_MAGIC;
    let q = t - ROUND_MAGIC;
    let r = ((x - q * PIO2_1) - q * PIO2_2) - q * PIO2_3;
    let rr = r * r;
    let ps = ((((SIN_C[0] * rr + SIN_C[1]) * rr + SIN_C[2]) * rr + SIN_C[3]) * rr + SIN_C[4]) * rr
        + SIN_C[5];
    let s = r + r * rr * ps;
    let pc = ((((COS_C[0] * rr + COS_C[1]) * rr + COS_C[2]) * rr + COS_C[3]) * rr + COS_C[4]) * rr
        + COS_C[5];
    let c = 1.0 - 0.5 * rr + rr * rr * pc;
    // Quadrant k = q mod 4: (sin, cos) = (s, c), (c, −s), (−s, −c), (−c, s).
    let k = t.0.map(|v| v.to_bits());
    let odd = Mask4(k.map(|b| (b & 1).wrapping_neg()));
    let upper = k.map(|b| ((b >> 1) & 1) << 63);
    let sin_x = Vec4::select(odd, c, s);
    let cos_x = Vec4::select(odd, -s, c);
    let flip = |v: Vec4| {
        Vec4(std::array::from_fn(|i| {
            f64::from_bits(v.0[i].to_bits() ^ upper[i])
        }))
    };
    (flip(sin_x), flip(cos_x))
}

/// [`sin`] of four values at once (see [`sin_cos4`]).
#[inline(always)]
pub(crate) fn sin4(x: Vec4) -> Vec4 {
    sin_cos4(x).0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place.
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        let (ia, ib) = (a.to_bits() as i64, b.to_bits() as i64);
        if (ia < 0) != (ib < 0) {
            return u64::MAX;
        }
        (ia - ib).unsigned_abs()
    }

    /// Deterministic samples: uniform over ±range and log-spaced magnitudes.
    fn samples(range: f64, n: usize) -> Vec<f64> {
        let mut v = Vec::with_capacity(2 * n);
        for k in 0..n {
            let f = (k as f64 + 0.5) / n as f64;
            v.push(range * (2.0 * f - 1.0));
            let mag = (-30.0 + 60.0 * f).exp();
            v.push(if k % 2 == 0 { mag } else { -mag });
        }
        v
    }

    #[test]
    fn atan_is_within_one_ulp_of_std_everywhere() {
        for x in samples(10.0, 200_000) {
            let (a, b) = (atan(x), x.atan());
            assert!(ulps(a, b) <= 1, "atan({x:e}) = {a:e}, std {b:e}");
        }
        assert_eq!(atan(0.0), 0.0);
        assert_eq!(atan(f64::INFINITY), PIO2);
        assert_eq!(atan(f64::NEG_INFINITY), -PIO2);
        assert!(atan(f64::NAN).is_nan());
    }

    #[test]
    fn sin_and_cos_are_within_two_ulp_of_std_on_the_tire_range() {
        for x in samples(8.0, 200_000) {
            let (s, c) = sin_cos(x);
            assert_eq!(s, sin(x));
            // Near a zero of sin or cos compare absolutely (2⁻⁵³ of the
            // argument's scale), elsewhere in ulps.
            for (got, want) in [(s, x.sin()), (c, x.cos())] {
                let ok = ulps(got, want) <= 2 || (got - want).abs() <= 2.3e-16;
                assert!(ok, "x = {x:e}: {got:e} vs std {want:e}");
            }
        }
        assert!(sin(f64::NAN).is_nan());
        assert_eq!(sin(1e300), 1e300f64.sin());
    }

    #[test]
    fn the_four_lane_versions_give_the_scalar_bits() {
        let xs = samples(6.0, 50_000);
        for c in xs.chunks_exact(4) {
            let v = Vec4([c[0], c[1], c[2], c[3]]);
            let a = atan4(v);
            let (s, co) = sin_cos4(v);
            for i in 0..4 {
                assert_eq!(a[i].to_bits(), atan(c[i]).to_bits(), "atan({:e})", c[i]);
                if c[i].abs() < 1e6 {
                    let (ss, cc) = sin_cos(c[i]);
                    assert_eq!(s[i].to_bits(), ss.to_bits(), "sin({:e})", c[i]);
                    assert_eq!(co[i].to_bits(), cc.to_bits(), "cos({:e})", c[i]);
                }
            }
        }
    }
}
