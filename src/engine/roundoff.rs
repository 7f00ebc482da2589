//! Monte Carlo arithmetic for the f64 reference: a run that rounds as the
//! f32 kernel does, so that the spread of several such runs measures how
//! much f32 roundoff alone moves each metric of a lane (Parker, Pierce and
//! Eggert 2000, "Monte Carlo arithmetic"; the random-rounding model of
//! Verificarlo and CADNA).
//!
//! A perturbed value is `x · (1 + δ)` with `δ` uniform in ±[`UNIT_ROUNDOFF`]
//! (2⁻²⁴, f32's unit roundoff), drawn from the run's own seeded stream.
//! Where it is applied follows what the kernel (shaders/integrator.wgsl)
//! holds in f32 and rounds:
//!
//! * once per run, every constant the kernel stores in f32: the lane's
//!   network realisation and ETDRK4 coefficients and its folded mass
//!   matrix (`crate::engine::lane::LaneModel::round_constants`), the
//!   vehicle, tire and manoeuvre parameters and the derived loads, masses
//!   and positions (`crate::engine::dynamics::ModelContext::rounded`),
//!   the road's samples (the kernel's road texture) and the initial state;
//! * every state a derivative is evaluated at: the step's start state (the
//!   kernel evaluates at the f32 value of its compensated state) and the
//!   three ETDRK4 stage states a, b, c (plain f32 in the kernel), every
//!   component;
//! * the time of every evaluation (the kernel's `f32(k) · h`);
//! * the carried state after the step's final combination, for the
//!   components the kernel keeps in plain f32 (the network states). The
//!   mechanical states and the wheel spins are carried with a Kahan
//!   compensation in the kernel, so their carried value keeps about twice
//!   f32's precision; perturbing it every step would model an error the
//!   kernel does not make.
//!
//! The arithmetic inside a derivative evaluation is not perturbed: its
//! largest roundoff effects are the cancellations of nearly equal states
//! (a slip speed ωR − u, a strut deflection), and those are the
//! perturbations of the states it is evaluated at (perturbing the
//! derivatives' outputs as well changes nothing measurable). The rounded
//! constants matter most: without them the kernel's deviation from the
//! reference was 1.9–2.8 times a member's, and on a few lanes 10–70 times
//! (L1 with a 3 300 kg front inerter, for one), a systematic difference
//! that the per-step rounding alone does not sample; with them it is
//! 0.7–1.3 times
//! (`cargo run --release --example roundoff_ensemble`).

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::Value;

/// f32's unit roundoff, 2⁻²⁴: the largest relative rounding error of one
/// f32 operation rounded to nearest.
pub const UNIT_ROUNDOFF: f64 = 1.0 / 16_777_216.0;

/// How a run rounds: not at all (the f64 reference, [`Exact`]) or as f32
/// would ([`F32Roundoff`]).
pub(crate) trait Rounding {
    /// True where every call is the identity (the run needs no copies).
    const EXACT: bool;
    /// Rounds the state components `x` (in place).
    fn state(&mut self, x: &mut [f64]);
    /// The time `t` as rounded.
    fn time(&mut self, t: f64) -> f64;
}

/// The f64 reference: no perturbation (every call is the identity, so a
/// run with it is bit for bit the plain reference).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Exact;

impl Rounding for Exact {
    const EXACT: bool = true;

    #[inline(always)]
    fn state(&mut self, _x: &mut [f64]) {}

    #[inline(always)]
    fn time(&mut self, t: f64) -> f64 {
        t
    }
}

/// Random rounding at f32's unit roundoff from a seeded SplitMix64 stream
/// (the same seed gives the same run on every machine).
#[derive(Clone, Copy, Debug)]
pub(crate) struct F32Roundoff {
    stream: u64,
}

impl F32Roundoff {
    /// A stream for `seed`.
    pub(crate) fn new(seed: u64) -> F32Roundoff {
        F32Roundoff {
            // Mixed once so that neighbouring seeds start far apart.
            stream: splitmix64(&mut seed.wrapping_add(0x243F_6A88_85A3_08D3)),
        }
    }

    /// The seed of ensemble member `member` (0-based) of lane `lane` in a
    /// study seeded `seed`: distinct for every (seed, lane, member).
    pub(crate) fn member_seed(seed: u64, lane: usize, member: usize) -> u64 {
        let mut s = seed ^ 0x9E37_79B9_7F4A_7C15;
        let a = splitmix64(&mut s) ^ lane as u64;
        let mut s = a;
        splitmix64(&mut s) ^ ((member as u64) << 32 | member as u64)
    }

    /// One factor `1 + δ`, `δ` uniform in ±[`UNIT_ROUNDOFF`].
    #[inline]
    pub(crate) fn factor(&mut self) -> f64 {
        // 53 random bits → u in [0, 1); δ = (2u − 1)·2⁻²⁴.
        let u = (splitmix64(&mut self.stream) >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0);
        1.0 + (2.0 * u - 1.0) * UNIT_ROUNDOFF
    }
}

impl Rounding for F32Roundoff {
    const EXACT: bool = false;

    #[inline]
    fn state(&mut self, x: &mut [f64]) {
        for v in x.iter_mut() {
            *v *= self.factor();
        }
    }

    #[inline]
    fn time(&mut self, t: f64) -> f64 {
        t * self.factor()
    }
}

/// `value` with every floating-point number of its serde form rounded by
/// `r` (integers, booleans, strings and enum tags kept): the parameter
/// structs the kernel stores in f32. Returned unchanged should the rounded
/// form not deserialise (it always does for the model's parameters, whose
/// rounded values keep their signs).
pub(crate) fn round_numbers<T, R>(value: &T, r: &mut R) -> T
where
    T: Serialize + DeserializeOwned + Clone,
    R: Rounding,
{
    fn walk<R: Rounding>(v: &mut Value, r: &mut R) {
        match v {
            Value::Number(n) if n.is_f64() => {
                let mut x = [n.as_f64().unwrap_or(0.0)];
                r.state(&mut x);
                if let Some(m) = serde_json::Number::from_f64(x[0]) {
                    *n = m;
                }
            }
            Value::Array(a) => a.iter_mut().for_each(|x| walk(x, r)),
            Value::Object(o) => o.values_mut().for_each(|x| walk(x, r)),
            _ => {}
        }
    }
    let Ok(mut v) = serde_json::to_value(value) else {
        return value.clone();
    };
    walk(&mut v, r);
    serde_json::from_value(v).unwrap_or_else(|_| value.clone())
}

/// SplitMix64 (Steele, Lea and Flood 2014): advances `state` and returns
/// the next output.
#[inline]
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_are_uniform_within_the_unit_roundoff() {
        let mut r = F32Roundoff::new(7);
        let n = 200_000;
        let (mut lo, mut hi, mut sum, mut sq) = (f64::INFINITY, f64::NEG_INFINITY, 0.0, 0.0);
        for _ in 0..n {
            let d = (r.factor() - 1.0) / UNIT_ROUNDOFF;
            lo = lo.min(d);
            hi = hi.max(d);
            sum += d;
            sq += d * d;
        }
        // Within ±1; mean 0 and variance 1/3 of a uniform on [−1, 1]
        // (standard errors 1.3e-3 and 6.7e-4 at n = 200 000).
        assert!(lo >= -1.0 && hi <= 1.0, "{lo} {hi}");
        assert!(lo < -0.999 && hi > 0.999, "{lo} {hi}");
        let mean = sum / n as f64;
        assert!(mean.abs() < 6e-3, "{mean}");
        assert!((sq / n as f64 - 1.0 / 3.0).abs() < 4e-3);
    }

    #[test]
    fn member_seeds_differ_and_repeat() {
        let mut seen = std::collections::HashSet::new();
        for lane in 0..64 {
            for member in 0..16 {
                assert!(seen.insert(F32Roundoff::member_seed(1, lane, member)));
            }
        }
        assert_eq!(
            F32Roundoff::member_seed(3, 5, 2),
            F32Roundoff::member_seed(3, 5, 2)
        );
        assert_ne!(
            F32Roundoff::member_seed(3, 5, 2),
            F32Roundoff::member_seed(4, 5, 2)
        );
    }

    #[test]
    fn round_numbers_moves_every_float_within_the_roundoff_and_nothing_else() {
        #[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
        struct P {
            mass: f64,
            radii: [f64; 2],
            count: u32,
            name: String,
            spring: Option<f64>,
            absent: Option<f64>,
        }
        let p = P {
            mass: 1500.0,
            radii: [0.3, -0.31],
            count: 7,
            name: "car".into(),
            spring: Some(2.5e4),
            absent: None,
        };
        assert_eq!(round_numbers(&p, &mut Exact), p);
        let q = round_numbers(&p, &mut F32Roundoff::new(3));
        let close = |a: f64, b: f64| a != b && ((a - b) / b).abs() <= UNIT_ROUNDOFF;
        assert!(close(q.mass, p.mass), "{q:?}");
        assert!(close(q.radii[0], p.radii[0]) && close(q.radii[1], p.radii[1]));
        assert!(close(q.spring.unwrap(), p.spring.unwrap()));
        assert_eq!((q.count, q.name.as_str(), q.absent), (7, "car", None));
        // Every parameter struct of the model goes through.
        let v = crate::model::vehicle::VehicleParams::default();
        let w = round_numbers(&v, &mut F32Roundoff::new(4));
        assert_ne!(w, v);
        let (mv, mw) = (v.total_mass, w.total_mass);
        assert!(((mw - mv) / mv).abs() <= UNIT_ROUNDOFF);
    }

    #[test]
    fn exact_changes_nothing() {
        let mut x = [1.25, -3.0, 1e-300];
        Exact.state(&mut x);
        assert_eq!(x, [1.25, -3.0, 1e-300]);
        assert_eq!(Exact.time(0.1), 0.1);
    }
}
