//! A linear quarter-car evaluated by frequency response: an independent
//! check of the full model's vertical dynamics and of published numbers.
//!
//! One corner: sprung mass m_s (its share of the body), unsprung mass m_u,
//! tire stiffness k_t, and the strut's admittance Y(s) (force per relative
//! velocity ż_u − ż_s) from the network's own expression. On a road of
//! displacement PSD G(n) = G_d(n0)·n0²/(n² + n_min²) driven at speed u, the
//! road's PSD in time is G(f/u)/u, and each RMS is
//! sqrt(∫ |H(f)|² G(f/u)/u df) over 0.001–100 Hz (log-spaced midpoints).
//! No time stepping, no nonlinearity: what a linear model of the paper's
//! own kind gives.

use nalgebra::Complex;

use crate::config::{Config, SuspensionParams};
use crate::model::network::{Element, NetworkError, Topology};
use crate::model::road::N0;
use crate::model::suspension::{Axle, ElementKey};

/// RMS responses of a quarter-car.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuarterCarRms {
    /// Body (sprung mass) acceleration, m/s².
    pub body_acc: f64,
    /// Suspension working space z_s − z_u, m.
    pub sws: f64,
    /// Dynamic tire load k_t (z_r − z_u), kN.
    pub dtl_kn: f64,
}

/// The RMS responses of a quarter-car with sprung mass `ms` (kg), unsprung
/// mass `mu` (kg), tire stiffness `kt` (N/m) and strut admittance `y`, on a
/// road of roughness `gd_n0` (m³) and cut-off `n_min` (cycle/m) at speed
/// `speed` (m/s).
pub(crate) fn quarter_car_rms(
    ms: f64,
    mu: f64,
    kt: f64,
    y: &dyn Fn(Complex<f64>) -> Complex<f64>,
    gd_n0: f64,
    n_min: f64,
    speed: f64,
) -> QuarterCarRms {
    let (mut ba, mut sws, mut dtl) = (0.0, 0.0, 0.0);
    let (f_lo, f_hi, steps) = (1e-3f64, 100.0f64, 200_000);
    let r = (f_hi / f_lo).ln() / steps as f64;
    for i in 0..steps {
        let f = f_lo * ((i as f64 + 0.5) * r).exp();
        let df = f * r;
        let s = Complex::new(0.0, std::f64::consts::TAU * f);
        // Force per relative displacement, then the two equations of motion
        // m_s s² Z_s = Q (Z_u − Z_s), m_u s² Z_u = k_t (Z_r − Z_u) − Q (Z_u − Z_s).
        let q = s * y(s);
        let body = ms * s * s + q;
        let zu = kt / (mu * s * s + kt + q * ms * s * s / body);
        let zs = q * zu / body;
        let g = gd_n0 * N0 * N0 * speed / (f * f + (n_min * speed).powi(2));
        ba += (s * s * zs).norm_sqr() * g * df;
        sws += (zs - zu).norm_sqr() * g * df;
        dtl += (kt * (1.0 - zu)).norm_sqr() * g * df;
    }
    QuarterCarRms {
        body_acc: ba.sqrt(),
        sws: sws.sqrt(),
        dtl_kn: dtl.sqrt() * 1e-3,
    }
}

/// The front corner of `cfg`'s vehicle as a quarter-car (sprung mass
/// m_s l_r/(2L)) with `topology` at `params`, on `cfg`'s road at its
/// manoeuvre's initial speed.
#[cfg(test)]
pub(crate) fn front_corner(
    cfg: &Config,
    topology: &Topology,
    params: &SuspensionParams,
) -> Result<QuarterCarRms, NetworkError> {
    corner(cfg, topology, params, true)
}

/// A front (`front`) or rear corner of `cfg`'s vehicle as a quarter-car:
/// the axle's share of the sprung mass over its two corners (m_s l_r/(2L)
/// in front, m_s l_f/(2L) behind), that axle's unsprung mass and strut
/// values, with `topology` at `params`, on `cfg`'s road at its manoeuvre's
/// initial speed.
pub(crate) fn corner(
    cfg: &Config,
    topology: &Topology,
    params: &SuspensionParams,
    front: bool,
) -> Result<QuarterCarRms, NetworkError> {
    let v = &cfg.vehicle;
    let adm = topology
        .network
        .admittance(&params.axle_values(Axle::of(front)))?;
    let y = |s: Complex<f64>| adm.eval(s);
    let (arm, unsprung) = if front {
        (v.cg_to_rear, v.unsprung_mass_front)
    } else {
        (v.cg_to_front, v.unsprung_mass_rear)
    };
    Ok(quarter_car_rms(
        v.sprung_mass * arm / (2.0 * v.wheelbase()),
        unsprung,
        v.tire_stiffness,
        &y,
        cfg.road.gd_n0_effective(),
        cfg.road.n_min,
        cfg.maneuver.speed,
    ))
}

/// A strut at one frequency: its dynamic stiffness Re(s·Y(s)) (N/m) and
/// damping Re(Y(s)) (N·s/m) at s = j2πf.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StrutAt {
    pub freq_hz: f64,
    pub stiffness: f64,
    pub damping: f64,
}

/// The body-mode frequency of a corner of `cfg`'s vehicle with its
/// supporting spring alone, Hz: √(K/m)/(2π), m the corner's sprung mass
/// as [`corner`] takes it (the tire in series ignored).
pub(crate) fn body_mode_hz(cfg: &Config, params: &SuspensionParams, front: bool) -> f64 {
    let v = &cfg.vehicle;
    let arm = if front { v.cg_to_rear } else { v.cg_to_front };
    let k = params.value(ElementKey::plain(Axle::of(front), Element::SupportSpring));
    let m = v.sprung_mass * arm / (2.0 * v.wheelbase());
    (k / m).sqrt() / std::f64::consts::TAU
}

/// A front (`front`) or rear strut of `topology` at `params`, at `freq_hz`.
pub(crate) fn strut_at(
    topology: &Topology,
    params: &SuspensionParams,
    front: bool,
    freq_hz: f64,
) -> Result<StrutAt, NetworkError> {
    let adm = topology
        .network
        .admittance(&params.axle_values(Axle::of(front)))?;
    let s = Complex::new(0.0, std::f64::consts::TAU * freq_hz);
    let y = adm.eval(s);
    Ok(StrutAt {
        freq_hz,
        stiffness: (s * y).re,
        damping: y.re,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    // The full model's straight run checks the numbers themselves
    // (src/tests/physics.rs); here, the scaling laws.
    #[test]
    fn a_passive_strut_is_its_spring_and_its_damper_at_every_frequency() {
        let cfg = Config::default();
        let passive = crate::model::network::resolve("passive").expect("preset");
        let p = &cfg.suspension;
        for f in [0.3, 1.2, 9.0] {
            let s = strut_at(&passive, p, true, f).expect("admittance");
            let (kf, cf) = (p.get("Kf").unwrap(), p.get("cf").unwrap());
            assert!((s.stiffness - kf).abs() < 1e-6 * kf);
            assert!((s.damping - cf).abs() < 1e-9 * cf);
        }
        // 25 kN/m on 1410 · 1.430 / (2 · 2.708) kg = 372.3 kg: 1.304 Hz.
        assert!((body_mode_hz(&cfg, p, true) - 1.3043).abs() < 1e-3);
    }

    #[test]
    fn the_response_scales_with_the_square_root_of_the_roughness() {
        let y = |s: Complex<f64>| (Complex::new(1800.0, 0.0) * s + 25_000.0) / s;
        let a = quarter_car_rms(350.0, 26.5, 192_000.0, &y, 64e-6, 0.01, 20.0);
        let b = quarter_car_rms(350.0, 26.5, 192_000.0, &y, 256e-6, 0.01, 20.0);
        for (p, q) in [
            (a.body_acc, b.body_acc),
            (a.sws, b.sws),
            (a.dtl_kn, b.dtl_kn),
        ] {
            assert!((q / p - 2.0).abs() < 1e-9, "{p} {q}");
        }
    }

    #[test]
    fn the_dynamic_tire_load_and_body_acceleration_grow_with_speed() {
        // The road's time PSD is proportional to the speed below the
        // cut-off: at twice the speed every RMS grows, by about √2 when the
        // response lies well above n_min·u.
        let y = |s: Complex<f64>| (Complex::new(1800.0, 0.0) * s + 25_000.0) / s;
        let a = quarter_car_rms(350.0, 26.5, 192_000.0, &y, 64e-6, 0.0, 10.0);
        let b = quarter_car_rms(350.0, 26.5, 192_000.0, &y, 64e-6, 0.0, 20.0);
        for (p, q) in [(a.body_acc, b.body_acc), (a.dtl_kn, b.dtl_kn)] {
            assert!((q / p - 2f64.sqrt()).abs() < 1e-3, "{p} {q}");
        }
    }
}
