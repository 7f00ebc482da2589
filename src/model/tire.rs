//! Magic Formula tire (Pacejka), pure and combined slip, as specified in
//! docs/model.md §2.
//!
//! Sign conventions (ISO 8855, wheel frame: x along the wheel heading, y to
//! its left, z up):
//! * slip ratio `kappa = (R_w·ω − V_x,w) / V_x,w`; braking gives `kappa < 0`
//!   and the paper's braking slip is `lambda = −kappa ≥ 0`;
//! * slip angle `alpha = atan(V_y,w / V_x,w)` (rad);
//! * `F_x0 = +Y_x(kappa)`: braking (`kappa < 0`) gives a retarding force;
//! * `F_y0 = −Y_y(alpha)`: the lateral force opposes the side slip;
//! * `M_z0 = +Y_z(alpha)`: with `alpha < 0` (a left turn) the lateral force
//!   points left and `M_z < 0` turns the wheel back to the right, towards its
//!   direction of travel — a self-aligning moment (pneumatic trail behind
//!   the contact centre).
//!
//! Arc tangent and sine are [`crate::model::elementary`]'s (1–2 ulp, the
//! same bits on every platform).
//!
//! Low speed: both slips use the guarded denominator [`slip_speed`], |V_x,w|
//! above `2·low_speed` and a smooth parabola below (never under
//! `low_speed`), so they stay finite and smooth down to standstill. There
//! the tire behaves like a stiff viscous damper on the slip velocities,
//! which brings the vehicle to rest without chatter. The stiff
//! wheel-spin mode this creates is integrated exponentially by the engine
//! (ETDRK4, `engine::exponential`), so the fixed step stays stable at any speed.

use serde::{Deserialize, Serialize};

use crate::model::elementary::{atan4, sin4};
use crate::model::vec4::Vec4;
use crate::validate::{check_range, ConfigError};

/// One Magic Formula curve `Y(x) = D sin{C atan[B x − E (B x − atan(B x))]}`
/// with `D = mu · F_z`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagicFormula {
    /// Stiffness factor B (1 per unit of slip).
    pub b: f64,
    /// Shape factor C (-).
    pub c: f64,
    /// Curvature factor E (-).
    pub e: f64,
    /// Peak factor per unit load: D = mu · F_z. For F_x and F_y this is the
    /// friction coefficient (-); for M_z it is a length (m).
    pub mu: f64,
}

impl MagicFormula {
    /// `Y(x)` at vertical loads `fz` (N), four corners at once.
    #[inline(always)]
    pub(crate) fn eval(&self, x: Vec4, fz: Vec4) -> Vec4 {
        magic_formula(x, self.b, self.c, self.mu * fz, self.e)
    }

    /// Slope at the origin per unit load, `B·C·mu` (N per unit slip per N).
    pub(crate) fn stiffness_per_load(&self) -> f64 {
        self.b * self.c * self.mu
    }

    fn validate(&self, name: &str) -> Result<(), ConfigError> {
        check_range(&format!("{name}.b"), self.b, 1e-6, 1e3)?;
        check_range(&format!("{name}.c"), self.c, 1e-3, 3.0)?;
        check_range(&format!("{name}.e"), self.e, -20.0, 1.0)?;
        check_range(&format!("{name}.mu"), self.mu, 0.0, 10.0)?;
        Ok(())
    }
}

/// The Magic Formula itself, four corners at once.
#[inline(never)]
pub(crate) fn magic_formula(x: Vec4, b: f64, c: f64, d: Vec4, e: f64) -> Vec4 {
    let bx = b * x;
    d * sin4(c * atan4(bx - e * (bx - atan4(bx))))
}

/// Tire parameters. Defaults: docs/model.md §2 (205/60R15 class, Pacejka 2006
/// Table A3.1 at nominal load).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TireParams {
    /// Longitudinal force as a function of slip ratio kappa.
    pub fx: MagicFormula,
    /// Lateral force as a function of slip angle alpha (rad).
    pub fy: MagicFormula,
    /// Aligning moment as a function of slip angle alpha (rad); `mu` in m.
    pub mz: MagicFormula,
    /// Low-speed guard of the slip denominators ([`slip_speed`]), m/s.
    pub low_speed: f64,
}

impl Default for TireParams {
    fn default() -> Self {
        TireParams {
            fx: MagicFormula {
                b: 10.5,
                c: 1.685,
                e: 0.344,
                mu: 1.21,
            },
            fy: MagicFormula {
                b: 9.7,
                c: 1.193,
                e: -1.0,
                mu: 0.99,
            },
            mz: MagicFormula {
                b: 8.96,
                c: 1.18,
                e: -1.0,
                mu: 0.03,
            },
            low_speed: 2.0,
        }
    }
}

impl TireParams {
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        self.fx.validate("tire.fx")?;
        self.fy.validate("tire.fy")?;
        self.mz.validate("tire.mz")?;
        check_range("tire.low_speed", self.low_speed, 0.05, 5.0)?;
        Ok(())
    }
}

/// Slip of the four wheels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Slip {
    /// Slip ratio kappa (-), negative when braking.
    pub kappa: Vec4,
    /// Slip angle alpha (rad).
    pub alpha: Vec4,
    /// tan(alpha) = V_y,w / v_ref, kept so that the combined-slip weights
    /// need no tangent of the angle just taken.
    pub tan_alpha: Vec4,
    /// The guarded denominator [`slip_speed`], m/s.
    pub v_ref: Vec4,
}

/// The slip denominator `V_ref` (m/s) at wheel-frame speed `vx` (m/s), with
/// the low-speed guard `v_low`: `|V_x|` from `2 v_low` up, and below it the
/// parabola `v_low + V_x²/(4 v_low)`, which meets `|V_x|` with the same slope
/// at `2 v_low` and is smooth through standstill (minimum `v_low`). So the
/// slips, and the tire forces, are continuously differentiable in the
/// velocities at every speed.
#[inline(always)]
pub(crate) fn slip_speed(vx: Vec4, v_low: f64) -> Vec4 {
    let a = vx.abs();
    let blend = v_low + vx * vx * (0.25 / v_low);
    Vec4::select(a.gt(Vec4::splat(2.0 * v_low)), a, blend)
}

/// Slip from the wheel-centre velocities in the wheel frames (m/s) and the
/// wheels' spins (rad/s) and rolling radius (m).
#[inline(always)]
pub(crate) fn tire_slip(
    p: &TireParams,
    vx_wheel: Vec4,
    vy_wheel: Vec4,
    omega: Vec4,
    radius: f64,
) -> Slip {
    let v_ref = slip_speed(vx_wheel, p.low_speed);
    let tan_alpha = vy_wheel / v_ref;
    Slip {
        kappa: (radius * omega - vx_wheel) / v_ref,
        alpha: atan4(tan_alpha),
        tan_alpha,
        v_ref,
    }
}

/// Tire forces in the wheel frames.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct TireForces {
    /// Longitudinal force, N (positive forward).
    pub fx: Vec4,
    /// Lateral force, N (positive left).
    pub fy: Vec4,
    /// Aligning moment, N·m (positive turns left).
    pub mz: Vec4,
}

/// Combined-slip weights of the paper's eqs. 17–18:
/// `sigma_x = −lambda/(1+lambda)`, `sigma_y = −tan(alpha)/(1+lambda)`,
/// weights `|sigma_x|/sigma` and `|sigma_y|/sigma`; the common factor
/// `1/(1+lambda)` cancels, so the weights are computed from lambda and
/// tan(alpha) directly, which also stays defined for driving slip. Both are 1
/// where sigma = 0. Returns (w_x, w_y, sigma).
#[inline(always)]
pub(crate) fn combined_slip_weights(kappa: Vec4, tan_alpha: Vec4) -> (Vec4, Vec4, Vec4) {
    let lambda = -kappa;
    let sigma = (lambda * lambda + tan_alpha * tan_alpha).sqrt();
    let some = sigma.gt(Vec4::splat(0.0));
    let one = Vec4::splat(1.0);
    let inv = one / Vec4::select(some, sigma, one);
    (
        Vec4::select(some, lambda.abs() * inv, one),
        Vec4::select(some, tan_alpha.abs() * inv, one),
        sigma,
    )
}

/// Tire forces at vertical loads `fz` (N, ≥ 0) and the given slips.
#[inline(always)]
pub(crate) fn tire_forces(p: &TireParams, fz: Vec4, slip: &Slip) -> TireForces {
    let fz = fz.max(Vec4::splat(0.0));
    combined_forces(p, fz, slip, p.fx.eval(slip.kappa, fz))
}

/// The combined-slip forces from the pure longitudinal force `fx0` (the
/// lateral force and aligning moment are evaluated here).
#[inline(always)]
fn combined_forces(p: &TireParams, fz: Vec4, slip: &Slip, fx0: Vec4) -> TireForces {
    let fy0 = -p.fy.eval(slip.alpha, fz);
    let mz0 = p.mz.eval(slip.alpha, fz);
    let (wx, wy, _) = combined_slip_weights(slip.kappa, slip.tan_alpha);
    TireForces {
        fx: wx * fx0,
        fy: wy * fy0,
        mz: wy * mz0,
    }
}

/// Below this |κ| the secant `F_x/κ` is taken at its limit (the Magic
/// Formula's secant differs from its slope at the origin by a relative
/// O((Bκ)²), about 1e-6 here; f32 keeps F_x/κ accurate down to it).
pub(crate) const SECANT_KAPPA_MIN: f64 = 1e-4;

/// The longitudinal secant stiffness `F_x/κ` per unit load (N per unit slip
/// per N of load) of the combined force `fx` (per unit load) at slip ratio
/// `kappa` and `tan_alpha`: what the wheel-spin integration takes as its
/// stiffness. Unlike the tangent it is never negative (beyond the force
/// peak the tangent is, and a wheel there is locking), never above
/// `B·C·μ` times the combined-slip weight, and smooth in κ; at κ → 0 it is
/// the weight times `B·C·μ`.
#[inline(always)]
pub(crate) fn secant_stiffness(p: &TireParams, fx: Vec4, kappa: Vec4, tan_alpha: Vec4) -> Vec4 {
    let small = kappa.abs().lt(Vec4::splat(SECANT_KAPPA_MIN));
    let (wx, _, _) = combined_slip_weights(kappa, tan_alpha);
    let safe = Vec4::select(small, Vec4::splat(1.0), kappa);
    Vec4::select(small, wx * p.fx.stiffness_per_load(), fx / safe)
}

/// The forces of one wheel at load `fz` (N), slip ratio `kappa` and slip
/// angle `alpha` (rad), for checks and plots: (F_x, F_y, M_z).
#[cfg(test)]
pub(crate) fn wheel_forces(p: &TireParams, fz: f64, kappa: f64, alpha: f64) -> (f64, f64, f64) {
    let slip = Slip {
        kappa: Vec4::splat(kappa),
        alpha: Vec4::splat(alpha),
        tan_alpha: Vec4::splat(alpha.tan()),
        v_ref: Vec4::splat(1.0),
    };
    let f = tire_forces(p, Vec4::splat(fz), &slip);
    (f.fx[0], f.fy[0], f.mz[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn slip(kappa: f64, alpha: f64) -> Slip {
        Slip {
            kappa: Vec4::splat(kappa),
            alpha: Vec4::splat(alpha),
            tan_alpha: Vec4::splat(alpha.tan()),
            v_ref: Vec4::splat(20.0),
        }
    }

    #[test]
    fn braking_slip_gives_retarding_force_and_side_slip_is_opposed() {
        let p = TireParams::default();
        let (fx, fy, _) = wheel_forces(&p, 4000.0, -0.05, 0.0);
        assert!(fx < -1000.0, "fx = {fx}");
        assert_eq!(fy, 0.0);
        let (_, fy, mz) = wheel_forces(&p, 4000.0, 0.0, -0.02);
        assert!(fy > 100.0, "negative slip angle must push left: {fy}");
        assert!(mz < 0.0, "aligning moment turns the wheel back: {mz}");
    }

    #[test]
    fn combined_force_never_exceeds_the_larger_friction_limit() {
        let p = TireParams::default();
        let fz = 5000.0;
        let limit = fz * p.fx.mu.max(p.fy.mu);
        for i in 0..=40 {
            for j in -20..=20 {
                let kappa = -(i as f64) / 40.0;
                let alpha = j as f64 * 0.03;
                let (fx, fy, _) = wheel_forces(&p, fz, kappa, alpha);
                assert!(fx.hypot(fy) <= limit * (1.0 + 1e-12));
            }
        }
    }

    #[test]
    fn corners_are_independent_lanes() {
        let p = TireParams::default();
        let s = Slip {
            kappa: Vec4([-0.05, 0.0, -0.3, 0.01]),
            alpha: Vec4([0.0, -0.02, 0.1, 0.0]),
            tan_alpha: Vec4([0.0, (-0.02f64).tan(), 0.1f64.tan(), 0.0]),
            v_ref: Vec4::splat(20.0),
        };
        let fz = Vec4([4000.0, 3000.0, 2500.0, 100.0]);
        let f = tire_forces(&p, fz, &s);
        for i in 0..4 {
            let (fx, fy, mz) = wheel_forces(&p, fz[i], s.kappa[i], s.alpha[i]);
            assert_eq!((f.fx[i], f.fy[i], f.mz[i]), (fx, fy, mz), "corner {i}");
        }
    }

    #[test]
    fn secant_stiffness_is_bcd_at_the_origin_and_the_force_over_the_slip_elsewhere() {
        let p = TireParams::default();
        let bcd = p.fx.stiffness_per_load();
        let at = |kappa: f64, alpha: f64| {
            let s = slip(kappa, alpha);
            let f = tire_forces(&p, Vec4::splat(1.0), &s);
            secant_stiffness(&p, f.fx, s.kappa, s.tan_alpha)[0]
        };
        // Straight: the limit B·C·μ, continuous across the switch at
        // SECANT_KAPPA_MIN to the Magic Formula's O((Bκ)²) = 1e-6.
        assert_eq!(at(0.0, 0.0), bcd);
        for k in [
            0.99 * SECANT_KAPPA_MIN,
            1.01 * SECANT_KAPPA_MIN,
            -1.01 * SECANT_KAPPA_MIN,
        ] {
            assert!(
                (at(k, 0.0) / bcd - 1.0).abs() < 2e-6,
                "κ {k}: {} vs {bcd}",
                at(k, 0.0)
            );
        }
        // Elsewhere F_x/κ: never negative (also far beyond the peak, where
        // the tangent is), never above B·C·μ, falling with the slip.
        let mut last = bcd;
        for i in 1..=100 {
            let k = -(i as f64) / 100.0;
            let s = at(k, 0.0);
            let want = wheel_forces(&p, 1.0, k, 0.0).0 / k;
            assert!(
                (s - want).abs() <= 1e-12 * want.abs(),
                "κ {k}: {s} vs {want}"
            );
            assert!(
                s > 0.0 && s <= last * (1.0 + 1e-12),
                "κ {k}: {s} after {last}"
            );
            last = s;
        }
        // With side slip the combined weight scales it.
        let (wx, _, _) = combined_slip_weights(Vec4::splat(-0.05), Vec4::splat(0.1f64.tan()));
        assert!((at(-0.05, 0.1) - wheel_forces(&p, 1.0, -0.05, 0.1).0 / -0.05).abs() < 1e-12);
        assert!(at(-0.05, 0.1) < wx[0] * bcd);
    }

    #[test]
    fn slip_speed_is_the_speed_from_twice_the_guard_and_smooth_below() {
        let v_low = 2.0;
        let at = |v: f64| slip_speed(Vec4::splat(v), v_low)[0];
        assert_eq!(at(0.0), v_low);
        for v in [4.0, 4.0 + 1e-12, 7.5, 20.0, -20.0] {
            assert_eq!(at(v), v.abs(), "|V| from 2 v_low up");
        }
        // Value and slope meet at 2 v_low (the parabola v_low + V²/(4 v_low)
        // has value 2 v_low and slope 1 there) and it is even.
        let below = at(4.0 - 1e-9);
        assert!((below - 4.0).abs() < 2e-9, "{below}");
        let slope = (at(4.0 - 1e-6) - at(4.0 - 2e-6)) / 1e-6;
        assert!((slope - 1.0).abs() < 1e-5, "slope {slope}");
        assert_eq!(at(1.3), at(-1.3));
        assert!((at(1.0) - (2.0 + 1.0 / 8.0)).abs() < 1e-15);
    }
}
