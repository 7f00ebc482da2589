//! The brake: a friction torque that holds a stopped wheel (docs/model.md §1,
//! "Wheel spin and brake").
//!
//! A dry-friction brake applies whatever torque keeps the wheel from slipping
//! relative to the disc, up to its capacity T (N·m); beyond that it slips and
//! applies T against the rotation. With the wheel equation
//! `I_w ω̇ = −R_w F_x − T_b`, the torque that keeps a wheel at rest is
//! `−R_w F_x`. The model regularises this stick–slip law smoothly:
//!
//! ```text
//! T_b = T · sat(x),   x = ω/ω_ε − R_w F_x / T,   sat(x) = x / (1 + |x|⁸)^{1/8}
//! ```
//!
//! * Sliding (|x| ≫ 1, e.g. a wheel spinning at speed): T_b = ±T against the
//!   rotation, the kinetic friction torque.
//! * Holding (|x| < 1): T_b ≈ T ω/ω_ε − R_w F_x, i.e. the torque that cancels
//!   the tire's and, on top, a stiff viscous term, so that
//!   `ω̇ ≈ −(T/(I_w ω_ε)) ω`: the spin decays exponentially to zero and never
//!   changes sign (no reversal, no creep but the small residual of sat's
//!   rounding, |x|⁹/8 of T). A wheel whose tire pulls harder than the brake
//!   can hold (|R_w F_x| > T) slips.
//! * No brake (T = 0): no torque.
//!
//! ω_ε (`vehicle.brake_spin_threshold`, rad/s) is the width of the holding
//! band: a wheel turning slower than about ω_ε is held. `sat` is smooth
//! (C^∞ away from the branch point at |x| = 1, where both branches agree to
//! all orders), so the torque and its slope are continuous in every input.

/// `sat(x) = x / (1 + |x|⁸)^{1/8}` and its slope `sat'(x) = (1 + |x|⁸)^{−9/8}`,
/// evaluated without overflow for any x: for |x| > 1 through 1/|x|.
#[inline(always)]
pub(crate) fn hold_saturation(x: f64) -> (f64, f64) {
    let a = x.abs();
    if a <= 1.0 {
        let a2 = a * a;
        let a4 = a2 * a2;
        let q = 1.0 + a4 * a4;
        let r = q.sqrt().sqrt().sqrt();
        (x / r, 1.0 / (q * r))
    } else {
        let b = 1.0 / a;
        let b2 = b * b;
        let b4 = b2 * b2;
        let b8 = b4 * b4;
        let q = 1.0 + b8;
        let r = q.sqrt().sqrt().sqrt();
        // sat = sign(x)/q^{1/8}; sat' = b⁹ / q^{9/8}
        (x.signum() / r, b8 * b / (q * r))
    }
}

/// Brake torque `T_b` (N·m, positive opposing forward rotation) of a brake
/// of capacity `capacity` (N·m, ≥ 0) on a wheel spinning at `omega` (rad/s)
/// whose tire pushes with `fx` (N) at radius `radius` (m), with holding band
/// `threshold` (rad/s); and `sat'(x)`, the share of the holding term in the
/// torque's slope (0 without brake).
#[inline(always)]
pub(crate) fn brake_torque(
    capacity: f64,
    omega: f64,
    threshold: f64,
    radius: f64,
    fx: f64,
) -> (f64, f64) {
    if capacity <= 0.0 {
        return (0.0, 0.0);
    }
    let x = omega / threshold - radius * fx / capacity;
    let (s, slope) = hold_saturation(x);
    (capacity * s, slope)
}

/// `∂ω̇/∂ω` (1/s) of a wheel of inertia `inertia` (kg·m²) with the brake of
/// [`brake_torque`] (its `sat'`, `hold`) and a tire whose force changes with
/// the spin by `dfx_domega` (N·s/rad): the tire's part is cancelled by the
/// brake inside the holding band, where the brake's own viscous term
/// `T/ω_ε` takes over.
#[inline(always)]
pub(crate) fn spin_stiffness(
    capacity: f64,
    hold: f64,
    threshold: f64,
    radius: f64,
    inertia: f64,
    dfx_domega: f64,
) -> f64 {
    (-(1.0 - hold) * radius * dfx_domega - hold * capacity / threshold) / inertia
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saturation_is_odd_bounded_and_continuous_at_the_branch_point() {
        for &x in &[0.0, 1e-9, 0.3, 0.9, 1.0, 1.5, 40.0, 1e30] {
            let (s, d) = hold_saturation(x);
            let (sn, dn) = hold_saturation(-x);
            assert_eq!((s, d), (-sn, dn), "odd at {x}");
            assert!(
                s.abs() <= 1.0 && s.abs() <= x.abs() * (1.0 + 1e-15),
                "x {x}: sat {s}"
            );
            assert!((0.0..=1.0).contains(&d), "x {x}: slope {d}");
        }
        let below = hold_saturation(1.0 - 1e-12);
        let above = hold_saturation(1.0 + 1e-12);
        assert!((below.0 - above.0).abs() < 1e-11 && (below.1 - above.1).abs() < 1e-11);
        assert!((hold_saturation(1.0).0 - 2f64.powf(-0.125)).abs() < 1e-15);
        // The slope is the derivative (central difference, step 1e-6).
        for &x in &[-3.0, -1.0, -0.7, 0.0, 0.2, 0.95, 1.05, 2.0] {
            let fd = (hold_saturation(x + 1e-6).0 - hold_saturation(x - 1e-6).0) / 2e-6;
            assert!(
                (fd - hold_saturation(x).1).abs() < 1e-8,
                "x {x}: {fd} vs {}",
                hold_saturation(x).1
            );
        }
    }

    #[test]
    fn a_held_wheel_gets_the_torque_that_cancels_its_tire() {
        // Tire pushes back with R F_x = −300 N·m on a stopped wheel; an
        // 800 N·m brake answers with +300 N·m to within sat's residual
        // |x|⁹/8 of T, x = 0.375: 0.0146 N·m.
        let (tb, hold) = brake_torque(800.0, 0.0, 0.5, 0.345, -300.0 / 0.345);
        assert!((tb - 300.0).abs() < 0.02 && tb < 300.0, "T_b = {tb}");
        assert!(hold > 0.99, "holding: sat' = {hold}");
        // A fast wheel: the full capacity against the rotation, either way.
        let (tb, _) = brake_torque(800.0, 50.0, 0.5, 0.345, -2000.0);
        assert!((tb - 800.0).abs() < 1e-9, "{tb}");
        let (tb, _) = brake_torque(800.0, -50.0, 0.5, 0.345, 2000.0);
        assert!((tb + 800.0).abs() < 1e-9, "{tb}");
        // More than the capacity pulls: the brake slips at its capacity.
        let (tb, hold) = brake_torque(400.0, 0.0, 0.5, 0.345, -3000.0);
        assert!(
            tb > 0.0 && tb < 400.0 && hold < 0.01,
            "T_b {tb}, sat' {hold}"
        );
        assert_eq!(brake_torque(0.0, 3.0, 0.5, 0.345, -100.0), (0.0, 0.0));
    }

    #[test]
    fn inside_the_band_the_spin_decays_at_the_brakes_rate() {
        // Holding: ∂ω̇/∂ω → −T/(I ω_ε) whatever the tire's slope.
        let (_, hold) = brake_torque(800.0, 0.01, 0.5, 0.345, 0.0);
        let k = spin_stiffness(800.0, hold, 0.5, 0.345, 0.99, 5.0e4);
        let want = -800.0 / (0.99 * 0.5);
        assert!((k / want - 1.0).abs() < 1e-6, "{k} vs {want}");
        // Free wheel: the tire's slope alone.
        let k = spin_stiffness(0.0, 0.0, 0.5, 0.345, 0.99, 5.0e4);
        assert!((k + 0.345 * 5.0e4 / 0.99).abs() < 1e-9);
    }
}
