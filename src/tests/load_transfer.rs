//! Weight and load transfer (docs/model.md §1 and §4): static loads that
//! carry the whole mass, and steady-state tire-load moments that equal
//! m_t·a·h₁ plus the weight shift of the pitched or rolled body.

use super::common;
use common::*;

use crate::config::Config;
use crate::model::maneuver::ManeuverKind;
use crate::model::vehicle::GRAVITY;

const CORNERS: [&str; 4] = ["fl", "fr", "rl", "rr"];

fn loads(ts: &crate::engine::timeseries::TimeSeries, t: f64) -> [f64; 4] {
    CORNERS.map(|c| at(ts, &format!("tire_load_{c}_N"), t))
}

#[test]
fn the_static_tire_loads_carry_the_whole_mass_split_by_the_cg() {
    let v = Config::default().vehicle;
    let f = v.static_loads();
    let total: f64 = f.iter().sum();
    let weight = v.total_mass * GRAVITY;
    assert!(
        (total - weight).abs() <= 1e-9 * weight,
        "Σ F_z0 = {total} N, m_t g = {weight} N"
    );
    // Moment balance about the CG: l_f · front = l_r · rear.
    let front = f[0] + f[1];
    let rear = f[2] + f[3];
    assert!((front * v.cg_to_front - rear * v.cg_to_rear).abs() <= 1e-9 * weight);
    // And the simulated car at rest on a flat road carries them.
    let mut cfg = flat(ManeuverKind::Straight);
    cfg.maneuver.duration_s = Some(0.5);
    let (_, ts) = run(&cfg, "passive");
    let sum: f64 = loads(&ts, 0.5).iter().sum();
    assert!((sum - weight).abs() <= 1e-6 * weight, "Σ F_z = {sum} N");
}

/// Steady braking on a flat road, straight: l_f ΣF_z,front − l_r ΣF_z,rear
/// against −m_t a_x h₁ + m_s g h₁ sin θ (nose-down moments positive).
fn braking_moment(geometric: bool) -> (f64, f64, f64) {
    let mut cfg = flat(ManeuverKind::BrakeToStop);
    cfg.vehicle.geometric_load_transfer = geometric;
    cfg.maneuver.duration_s = Some(3.0);
    let (r, ts) = run(&cfg, "passive");
    assert!(!r.diverged);
    let v = cfg.vehicle;
    let t = 2.5; // 2 s after the brakes apply: the pitch has settled
    let fz = loads(&ts, t);
    let ax = at(&ts, "ax_mps2", t);
    let theta = at(&ts, "pitch_rad", t);
    let tire_moment = v.cg_to_front * (fz[0] + fz[1]) - v.cg_to_rear * (fz[2] + fz[3]);
    let expected = -v.total_mass * ax * v.h1 + v.sprung_mass * GRAVITY * v.h1 * theta.sin();
    let elastic = -v.total_mass * ax * v.h3 + v.sprung_mass * GRAVITY * v.h1 * theta.sin();
    eprintln!(
        "braking (geometric {geometric}): a_x {ax:.3} m/s², θ {theta:.5} rad, tire moment {tire_moment:.1} N·m, \
         m_t a h1 + weight shift {expected:.1} N·m, paper's (h3) {elastic:.1} N·m"
    );
    (tire_moment, expected, elastic)
}

#[test]
fn in_steady_braking_the_tire_loads_carry_m_t_a_h1_plus_the_pitched_body_weight_shift() {
    let (moment, expected, _) = braking_moment(true);
    // Measured 0.14 % (3496.2 against 3491.2 N·m); the bound is about 3×.
    assert!(
        (moment - expected).abs() <= 0.005 * expected.abs(),
        "tire-load moment {moment} N·m, expected {expected} N·m (0.5 %)"
    );
}

#[test]
fn without_geometric_transfer_braking_moves_only_the_papers_elastic_share() {
    let (moment, expected, elastic) = braking_moment(false);
    // Measured 0.29 % (1790.7 against 1785.6 N·m); the bound is about 3×.
    assert!(
        (moment - elastic).abs() <= 0.009 * elastic.abs(),
        "tire-load moment {moment} N·m, the paper's m_t a h3 + weight shift {elastic} N·m"
    );
    assert!(moment < 0.8 * expected, "{moment} vs complete {expected}");
}

/// Steady cornering on a flat road: Σ y_i F_z,i (left positive) against
/// −(m_t a_y h₁ + m_s g h₁ sin φ).
fn cornering_moment(geometric: bool) -> (f64, f64, f64) {
    let mut cfg = flat(ManeuverKind::StepSteer);
    cfg.vehicle.geometric_load_transfer = geometric;
    cfg.maneuver.steer_deg = 1.5;
    cfg.maneuver.duration_s = Some(3.5);
    let (r, ts) = run(&cfg, "passive");
    assert!(!r.diverged);
    let v = cfg.vehicle;
    let t = 3.5;
    let fz = loads(&ts, t);
    let ay = at(&ts, "ay_mps2", t);
    let phi = at(&ts, "roll_rad", t);
    let y = v.corner_y();
    let tire_moment: f64 = (0..4).map(|i| y[i] * fz[i]).sum();
    let expected = -(v.total_mass * ay * v.h1 + v.sprung_mass * GRAVITY * v.h1 * phi.sin());
    let elastic = -(v.total_mass * ay * v.h2 + v.sprung_mass * GRAVITY * v.h1 * phi.sin());
    eprintln!(
        "cornering (geometric {geometric}): a_y {ay:.3} m/s², φ {phi:.5} rad, tire moment {tire_moment:.1} N·m, \
         expected {expected:.1} N·m, paper's (h2) {elastic:.1} N·m"
    );
    assert!(ay > 3.0, "a real corner: a_y = {ay}");
    (tire_moment, expected, elastic)
}

#[test]
fn in_steady_cornering_the_tire_loads_carry_m_t_a_h1_plus_the_rolled_body_weight_shift() {
    let (moment, expected, _) = cornering_moment(true);
    // Measured 0.25 % (3103.3 against 3111.1 N·m); the bound is about 3×.
    assert!(
        (moment - expected).abs() <= 0.0075 * expected.abs(),
        "tire-load moment {moment} N·m, expected {expected} N·m (0.75 %)"
    );
}

#[test]
fn without_geometric_transfer_cornering_moves_only_the_papers_elastic_share() {
    let (moment, _, elastic) = cornering_moment(false);
    // Measured 0.31 % (2508.7 against 2516.5 N·m); the bound is about 3×.
    assert!(
        (moment - elastic).abs() <= 0.01 * elastic.abs(),
        "tire-load moment {moment} N·m, the paper's share {elastic} N·m"
    );
}

#[test]
fn the_lateral_geometric_transfer_is_shared_between_the_axles_by_roll_stiffness() {
    let v = Config::default().vehicle;
    let q = v.load_transfer_y();
    // Moment shares per axle: q_j · w_j (both wheels of the axle).
    let front = q[1] * v.track_front;
    let rear = q[3] * v.track_rear;
    let share = front / (front + rear);
    let expected = v.roll_stiffness_front / (v.roll_stiffness_front + v.roll_stiffness_rear);
    assert!((share - expected).abs() < 1e-12, "{share} vs {expected}");
    // Total: m_t (h1 − h2) per m/s².
    let total = front + rear;
    assert!((total - v.total_mass * (v.h1 - v.h2)).abs() < 1e-9 * total);
    assert_eq!(q[0], -q[1]);
    assert_eq!(q[2], -q[3]);
}

#[test]
fn a_geometric_transfer_beyond_what_friction_can_balance_is_bad_input() {
    let mut cfg = Config::default();
    cfg.vehicle.h1 = 3.0;
    let e = cfg.validate().expect_err("h1 = 3 m");
    assert!(e.to_string().contains("vehicle.h1"), "{e}");
    cfg.vehicle.geometric_load_transfer = false;
    cfg.validate()
        .expect("accepted with the paper's load transfer");
}

#[test]
fn the_time_series_carries_the_geometric_transfer_and_the_loads_add_it() {
    let mut cfg = flat(ManeuverKind::BrakeToStop);
    cfg.maneuver.duration_s = Some(2.0);
    let (_, ts) = run(&cfg, "passive");
    let t = 1.5;
    let ax = at(&ts, "ax_mps2", t);
    let p = cfg.vehicle.load_transfer_x();
    for (i, c) in CORNERS.iter().enumerate() {
        let geo = at(&ts, &format!("load_transfer_{c}_N"), t);
        assert!(
            (geo - p[i] * ax).abs() <= 1e-6 * p[i].abs() * ax.abs() + 1e-9,
            "{c}: {geo} vs {}",
            p[i] * ax
        );
        // F_z − F_z0 = deflection force + transfer: the dynamic load.
        let dynamic = at(&ts, &format!("tire_dynamic_{c}_N"), t);
        let load = at(&ts, &format!("tire_load_{c}_N"), t);
        let f0 = cfg.vehicle.static_loads()[i];
        assert!((load - f0 - dynamic).abs() < 1e-9 * load, "{c}");
    }
    // Braking loads the front.
    assert!(at(&ts, "load_transfer_fl_N", t) > 100.0);
}
