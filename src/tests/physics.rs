//! Physics checks of the CPU reference: signs, natural frequencies, the
//! linear single-track yaw gain, braking to rest, and stability over the
//! corners of the optimisation box.

use super::common;
use common::*;

use crate::config::Config;
use crate::engine::{BatchEvaluator, CpuBackend, Lane};
use crate::model::maneuver::ManeuverKind;
use crate::model::network::PRESET_NAMES;
use crate::model::road::RoadProfile;

#[test]
fn braking_pitches_the_nose_down() {
    let mut cfg = flat(ManeuverKind::BrakeToStop);
    cfg.maneuver.duration_s = Some(2.0);
    let (r, ts) = run(&cfg, "passive");
    assert!(!r.diverged);
    let pitch = at(&ts, "pitch_rad", 1.5);
    let ax = at(&ts, "ax_mps2", 1.5);
    // Deceleration about (2·800 + 2·400)/R_w/m_t = 4.2 m/s².
    assert!((-4.6..-3.6).contains(&ax), "ax = {ax}");
    // Positive pitch lowers the front: nose down, of a plausible size
    // (m_t a h3 / pitch stiffness ≈ 1659·4.2·0.25 / 1.5e5 ≈ 0.01 rad).
    eprintln!("braking: ax {ax:.3} m/s², pitch {pitch:.5} rad");
    assert!(pitch > 0.002 && pitch < 0.03, "pitch = {pitch} rad");
    let front = at(&ts, "sws_fl_m", 1.5);
    let rear = at(&ts, "sws_rl_m", 1.5);
    assert!(
        front < 0.0 && rear > 0.0,
        "front compresses ({front}), rear extends ({rear})"
    );
}

#[test]
fn a_left_step_steer_turns_left_and_rolls_the_body_to_the_outside() {
    let mut cfg = flat(ManeuverKind::StepSteer);
    cfg.maneuver.steer_deg = 2.0;
    cfg.maneuver.duration_s = Some(3.0);
    let (r, ts) = run(&cfg, "passive");
    assert!(!r.diverged);
    let yaw_rate = at(&ts, "yaw_rate_radps", 2.5);
    let ay = at(&ts, "ay_mps2", 2.5);
    let roll = at(&ts, "roll_rad", 2.5);
    assert!(yaw_rate > 0.1, "turns left: r = {yaw_rate}");
    assert!(ay > 2.0, "lateral acceleration to the left: {ay}");
    // φ > 0 raises the left side: the right (outside) side goes down.
    assert!(roll > 0.005, "roll = {roll}");
    let sws_right = at(&ts, "sws_fr_m", 2.5);
    let sws_left = at(&ts, "sws_fl_m", 2.5);
    assert!(
        sws_right < 0.0 && sws_left > 0.0,
        "outside compresses: fr {sws_right}, fl {sws_left}"
    );
    // The outside wheels carry more load.
    assert!(at(&ts, "ltr", 2.5) > 0.1);
}

#[test]
fn a_bump_under_one_wheel_pushes_that_corner_up() {
    let mut cfg = flat(ManeuverKind::Straight);
    cfg.maneuver.duration_s = Some(1.5);
    cfg.maneuver.speed = 10.0;
    // A 3 cm, 1 m long cosine bump under the left track at 12 m.
    let spacing = 0.05;
    let n = 2000;
    let left: Vec<f64> = (0..n)
        .map(|i| {
            let x = i as f64 * spacing;
            if (12.0..13.0).contains(&x) {
                0.015 * (1.0 - (2.0 * std::f64::consts::PI * (x - 12.0)).cos())
            } else {
                0.0
            }
        })
        .collect();
    let right = vec![0.0; n];
    let road = RoadProfile::from_samples(spacing, left, right).expect("road");
    let (r, ts) = run_on(&cfg, "passive", &road);
    assert!(!r.diverged);
    // Front-left wheel reaches the bump at t ≈ (12 − l_f − l_r)/10 s ≈ 0.93 s.
    let t = col(&ts, "time_s");
    let zu_fl = col(&ts, "z_u_fl_m");
    let zu_fr = col(&ts, "z_u_fr_m");
    let peak_idx = (0..t.len())
        .max_by(|&a, &b| zu_fl[a].total_cmp(&zu_fl[b]))
        .unwrap();
    assert!(zu_fl[peak_idx] > 0.01, "wheel lifted: {}", zu_fl[peak_idx]);
    assert!((0.9..1.1).contains(&t[peak_idx]), "at {}", t[peak_idx]);
    assert!(zu_fr[peak_idx].abs() < 0.2 * zu_fl[peak_idx]);
    // Body corner heights: fl rises above fr.
    let heave = at(&ts, "heave_m", t[peak_idx] + 0.03);
    let roll = at(&ts, "roll_rad", t[peak_idx] + 0.03);
    let pitch = at(&ts, "pitch_rad", t[peak_idx] + 0.03);
    let v = cfg.vehicle;
    let z_fl = heave - v.cg_to_front * pitch + 0.5 * v.track_front * roll;
    let z_fr = heave - v.cg_to_front * pitch - 0.5 * v.track_front * roll;
    assert!(z_fl > 0.0 && z_fl > z_fr + 1e-4, "fl {z_fl} fr {z_fr}");
}

#[test]
fn passive_body_bounce_is_between_1_and_1_5_hz() {
    let mut cfg = flat(ManeuverKind::Straight);
    cfg.maneuver.duration_s = Some(3.0);
    cfg.initial.heave_m = 0.02;
    let (_, ts) = run(&cfg, "passive");
    let (fd, zeta) = free_decay(&col(&ts, "time_s"), &col(&ts, "heave_m"));
    let fn_hz = fd / (1.0 - zeta * zeta).sqrt();
    eprintln!("body bounce: damped {fd:.4} Hz, zeta {zeta:.4}, natural {fn_hz:.4} Hz");
    // Estimate: sqrt(Σ K k_t/(K+k_t) / m_s)/2π ≈ 1.23 Hz, ζ ≈ 0.3.
    assert!(
        (1.0..1.5).contains(&fn_hz),
        "body bounce {fn_hz} Hz (damped {fd}, zeta {zeta})"
    );
    assert!((0.15..0.45).contains(&zeta), "zeta {zeta}");
}

#[test]
fn passive_wheel_hop_is_between_10_and_16_hz() {
    let mut cfg = flat(ManeuverKind::Straight);
    cfg.maneuver.duration_s = Some(0.6);
    cfg.initial.wheel_m = [0.01; 4];
    let (_, ts) = run(&cfg, "passive");
    for corner in ["fl", "rl"] {
        let t = col(&ts, "time_s");
        // Wheel velocity relative to the body: the slow body motion is
        // suppressed by the ratio of the two frequencies.
        let z = col(&ts, &format!("z_u_dot_{corner}_mps"));
        let zs = col(&ts, "heave_rate_mps");
        let rel: Vec<f64> = z.iter().zip(&zs).map(|(a, b)| a - b).collect();
        let (fd, zeta) = free_decay(&t, &rel);
        let fn_hz = fd / (1.0 - zeta * zeta).sqrt();
        eprintln!("wheel hop {corner}: damped {fd:.4} Hz, zeta {zeta:.4}, natural {fn_hz:.4} Hz");
        // Estimate: sqrt((K + k_t)/m_u)/2π ≈ 14.4 Hz front, 14.9 Hz rear.
        assert!(
            (10.0..16.0).contains(&fn_hz),
            "{corner}: wheel hop {fn_hz} Hz (damped {fd}, zeta {zeta})"
        );
        // Estimate: c / (2 sqrt((K + k_t) m_u)) ≈ 0.37.
        assert!((0.2..0.5).contains(&zeta), "{corner}: zeta {zeta}");
    }
}

#[test]
fn steady_cornering_matches_the_linear_single_track_yaw_gain() {
    let mut cfg = flat(ManeuverKind::StepSteer);
    let delta = 0.01_f64; // rad
    cfg.maneuver.steer_deg = delta.to_degrees();
    cfg.maneuver.duration_s = Some(6.0);
    let (r, ts) = run(&cfg, "passive");
    assert!(!r.diverged);
    let u = at(&ts, "u_mps", 6.0);
    let yaw_rate = at(&ts, "yaw_rate_radps", 6.0);
    let ay = at(&ts, "ay_mps2", 6.0);
    assert!(ay.abs() < 2.0, "small lateral acceleration: {ay}");
    let v = cfg.vehicle;
    let l = v.wheelbase();
    let cf = 2.0 * cfg.tire.fy.stiffness_per_load() * v.static_load_front();
    let cr = 2.0 * cfg.tire.fy.stiffness_per_load() * v.static_load_rear();
    let k_us = v.total_mass * (v.cg_to_rear / cf - v.cg_to_front / cr) / (l * l);
    let expected = u / (l * (1.0 + k_us * u * u)) * delta;
    let rel = (yaw_rate - expected).abs() / expected;
    eprintln!("yaw rate {yaw_rate:.5} rad/s vs single-track {expected:.5} (K_us {k_us:.3e}, u {u:.3}, ay {ay:.3}): rel {rel:.4}");
    assert!(
        rel < 0.10,
        "yaw rate {yaw_rate} vs single-track {expected} (rel {rel})"
    );
}

#[test]
fn braking_to_standstill_stays_finite_and_ends_at_rest() {
    let mut cfg = Config::default();
    cfg.maneuver.kind = ManeuverKind::BrakeToStop;
    cfg.maneuver.duration_s = Some(8.0);
    let (r, ts) = run(&cfg, "passive");
    assert!(!r.diverged);
    let u_end = at(&ts, "u_mps", 8.0);
    assert!(u_end.abs() < 0.01, "final speed {u_end}");
    assert!((r.metrics.final_speed - u_end).abs() < 1e-12);
    for c in ["fl", "fr", "rl", "rr"] {
        let w = col(&ts, &format!("omega_{c}_radps"));
        assert!(w.iter().all(|x| x.is_finite()));
        // The brake never reverses the wheel.
        assert!(
            w.iter().all(|&x| x > -0.05),
            "{c}: min spin {}",
            w.iter().cloned().fold(f64::MAX, f64::min)
        );
        assert!(w.last().unwrap().abs() < 0.05);
    }
    let pitch = col(&ts, "pitch_rad");
    assert!(pitch.iter().all(|p| p.abs() < 0.05));
}

#[test]
fn no_network_at_the_corners_of_the_optimisation_box_diverges() {
    let cfg = Config::default(); // step-steer-brake on class B
    let mut lanes = Vec::new();
    for name in PRESET_NAMES {
        for corner in 0..64u32 {
            let pick = |bit: u32, hi: f64| if corner & (1 << bit) != 0 { hi } else { 0.0 };
            let mut p = cfg.suspension;
            p.set("kf", pick(0, 30_000.0)).unwrap();
            p.set("kr", pick(1, 30_000.0)).unwrap();
            p.set("cf", pick(2, 5000.0)).unwrap();
            p.set("cr", pick(3, 5000.0)).unwrap();
            p.set("bf", pick(4, 5000.0)).unwrap();
            p.set("br", pick(5, 5000.0)).unwrap();
            lanes.push(Lane {
                topology: topology(name),
                params: p,
                road_seed: 1,
            });
        }
    }
    let results = CpuBackend::new().evaluate(&cfg, &lanes).expect("batch");
    for (lane, r) in lanes.iter().zip(&results) {
        assert!(
            !r.diverged,
            "{} {:?} diverged at {:?}",
            lane.topology.name, lane.params, r.diverged_at_s
        );
        assert!(r.metrics.to_array().iter().all(|v| v.is_finite()));
        // The steer step rolls every corner of the box: measured 0.056 to
        // 0.199 rad (3.2° to 11.4°) over the 576 lanes; the bounds leave
        // a quarter on either side for a change of the model.
        assert!(
            r.metrics.roll_angle_peak > 0.042 && r.metrics.roll_angle_peak < 0.25,
            "{} {:?}: roll {} rad",
            lane.topology.name,
            lane.params,
            r.metrics.roll_angle_peak
        );
    }
}
