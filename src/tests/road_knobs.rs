//! The road and metric knobs of docs/model.md §4 and §7: the time frame,
//! the fade-in length, a continuous roughness and the metrics' window.

use super::common;
use common::*;

use crate::config::Config;
use crate::model::maneuver::ManeuverKind;
use crate::model::road::{RoadFrame, RoadProfile, RoadSpec, Track};

fn rough_brake_to_stop(frame: RoadFrame) -> Config {
    let mut cfg = Config::default();
    cfg.maneuver.kind = ManeuverKind::BrakeToStop;
    cfg.maneuver.duration_s = Some(3.0);
    cfg.road.frame = frame;
    cfg
}

#[test]
fn on_the_time_frame_the_rear_wheels_read_the_front_track_delayed_by_wheelbase_over_initial_speed()
{
    let cfg = rough_brake_to_stop(RoadFrame::Time);
    let ctx = crate::engine::dynamics::ModelContext::new(&cfg);
    let road = crate::engine::cpu::make_road(&cfg, &ctx, cfg.road.seed).unwrap();
    let (_, ts) = run_on(&cfg, "passive", &road);
    let v = cfg.vehicle;
    let u0 = cfg.maneuver.speed;
    let delay = v.wheelbase() / u0;
    // Braking has slowed the car well below u0 by t = 2.5 s.
    assert!(
        at(&ts, "u_mps", 2.5) < 13.0,
        "u = {}",
        at(&ts, "u_mps", 2.5)
    );
    for t in [1.0, 1.7, 2.5] {
        let rear = at(&ts, "road_height_rl_m", t);
        // Where the front wheel stood `delay` earlier on the time frame.
        let x_front = ctx.start_distance + u0 * (t - delay) + v.cg_to_front;
        let front = road.height(Track::Left, x_front);
        assert!(
            (rear - front).abs() <= 1e-9 * front.abs().max(1e-6),
            "t = {t}: rear {rear} m, front {delay} s earlier {front} m"
        );
    }
    // On the path frame the same road is read at the travelled distance,
    // so the two frames part as soon as the car slows.
    let (_, path) = run(&rough_brake_to_stop(RoadFrame::Path), "passive");
    let (p, q) = (
        at(&path, "road_height_fl_m", 0.4),
        at(&ts, "road_height_fl_m", 0.4),
    );
    assert!(
        (p - q).abs() <= 1e-12,
        "before braking the frames agree: {p} vs {q}"
    );
    assert!((at(&path, "road_height_fl_m", 2.5) - at(&ts, "road_height_fl_m", 2.5)).abs() > 1e-5);
}

#[test]
fn the_time_frame_reads_the_height_at_the_start_position_plus_initial_speed_times_time() {
    let cfg = rough_brake_to_stop(RoadFrame::Time);
    let ctx = crate::engine::dynamics::ModelContext::new(&cfg);
    let road = crate::engine::cpu::make_road(&cfg, &ctx, cfg.road.seed).unwrap();
    let (_, ts) = run_on(&cfg, "passive", &road);
    let t = 2.2;
    let x = ctx.start_distance + cfg.maneuver.speed * t + cfg.vehicle.cg_to_front;
    let expected = road.height(Track::Right, x);
    let got = at(&ts, "road_height_fr_m", t);
    assert!((got - expected).abs() <= 1e-12, "{got} vs {expected}");
}

fn spec(fade_in: Option<f64>) -> RoadSpec {
    RoadSpec {
        fade_in_m: fade_in,
        ..RoadSpec::default()
    }
}

#[test]
fn no_fade_in_means_full_roughness_from_the_fade_start_without_a_step() {
    let ramp = RoadProfile::generate(&spec(None)).unwrap();
    let none = RoadProfile::generate(&spec(Some(0.0))).unwrap();
    let s = none.spacing_m();
    let start = RoadSpec::default().fade_start_m;
    // Flat before the start, continuous at it: the first step is of the
    // size of any other step of the road, not of its height.
    assert_eq!(none.height(Track::Left, start - 0.01), 0.0);
    let step = (none.height(Track::Left, start + s) - none.height(Track::Left, start)).abs();
    let typical: f64 = none
        .left()
        .windows(2)
        .skip(1000)
        .take(2000)
        .map(|w| (w[1] - w[0]).abs())
        .sum::<f64>()
        / 2000.0;
    assert!(
        step < 6.0 * typical,
        "first step {step} m, typical {typical} m"
    );
    // Without the ramp, the road is rough from the start: between 6 and
    // 20 m the default ramp still damps it, the unramped road not.
    let rms = |p: &RoadProfile, a: f64, b: f64| {
        let v: Vec<f64> = p.left()[(a / s) as usize..(b / s) as usize].to_vec();
        let m = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
    };
    let (hp_ramp, hp_none) = {
        // High-pass by first differences: roughness regardless of offset.
        let d = |p: &RoadProfile| -> f64 {
            let v = &p.left()[(6.0 / s) as usize..(10.0 / s) as usize];
            (v.windows(2).map(|w| (w[1] - w[0]).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
        };
        (d(&ramp), d(&none))
    };
    assert!(
        hp_none > 2.0 * hp_ramp,
        "roughness at 6–10 m: {hp_none} vs ramped {hp_ramp}"
    );
    // Beyond the ramp both are the same road up to a constant offset.
    let a = ramp.height(Track::Left, 100.0) - ramp.height(Track::Left, 60.0);
    let b = none.height(Track::Left, 100.0) - none.height(Track::Left, 60.0);
    assert!((a - b).abs() <= 1e-12, "{a} vs {b}");
    assert!(rms(&none, 30.0, 300.0) > 0.0);
    // A given fade_in_m replaces fade_end_m.
    let s2 = spec(Some(7.0));
    assert_eq!(
        s2.fade_end_effective(),
        RoadSpec::default().fade_start_m + 7.0
    );
}

#[test]
fn a_continuous_roughness_scales_the_profile_by_the_square_root_of_gd_n0() {
    let base = RoadProfile::generate(&RoadSpec::default()).unwrap();
    let gd = 1e-4; // between class B (6.4e-5) and C (2.56e-4)
    let rough = RoadProfile::generate(&RoadSpec {
        gd_n0: Some(gd),
        ..RoadSpec::default()
    })
    .unwrap();
    let ratio = (gd / 64e-6f64).sqrt();
    for i in [700usize, 2000, 5000] {
        let (a, b) = (base.left()[i], rough.left()[i]);
        assert!(
            (b - ratio * a).abs() <= 1e-12 * a.abs().max(1e-9),
            "sample {i}: {b} vs {ratio}·{a}"
        );
    }
    let spec = RoadSpec {
        gd_n0: Some(gd),
        ..RoadSpec::default()
    };
    let n_min = spec.n_min;
    assert!((spec.psd(0.1) - gd * 0.01 / (0.01 + n_min * n_min)).abs() <= 1e-15);
}

#[test]
fn a_roughness_on_a_flat_road_or_out_of_range_is_bad_input_naming_the_field() {
    for (class, gd) in [
        (None, 1e-4),
        (Some(crate::model::road::RoadClass::B), -1.0),
        (Some(crate::model::road::RoadClass::B), 2.0),
    ] {
        let e = RoadSpec {
            class,
            gd_n0: Some(gd),
            ..RoadSpec::default()
        }
        .validate()
        .expect_err("bad");
        assert!(e.to_string().contains("gd_n0"), "{e}");
    }
    let e = RoadSpec {
        fade_in_m: Some(-1.0),
        ..RoadSpec::default()
    }
    .validate()
    .expect_err("bad");
    assert!(e.to_string().contains("fade_in_m"), "{e}");
}

#[test]
fn the_metrics_window_takes_rms_values_and_peaks_from_its_start_on() {
    let mut cfg = Config::default();
    cfg.maneuver.duration_s = Some(2.0);
    cfg.metrics.start_s = 0.5;
    let (r, ts) = run(&cfg, "passive");
    let t = col(&ts, "time_s");
    let acc = col(&ts, "body_acc_mps2");
    let roll = col(&ts, "roll_acc_radps2");
    let inside: Vec<usize> = (0..t.len()).filter(|&k| t[k] >= 0.5 - 1e-12).collect();
    assert_eq!(inside.len(), 1501, "samples 0.5, 0.501, …, 2.0 s");
    let rms = (inside.iter().map(|&k| acc[k] * acc[k]).sum::<f64>() / inside.len() as f64).sqrt();
    let peak = inside.iter().map(|&k| roll[k].abs()).fold(0.0, f64::max);
    assert!(
        (r.metrics.body_acc_rms - rms).abs() <= 1e-12 * rms,
        "{} vs {rms}",
        r.metrics.body_acc_rms
    );
    assert_eq!(r.metrics.roll_acc_peak, peak);
    // The whole run's RMS differs.
    let (whole, _) = run(
        &Config {
            metrics: Default::default(),
            ..cfg.clone()
        },
        "passive",
    );
    assert!((whole.metrics.body_acc_rms - rms).abs() > 1e-6);
    // A window that starts at or after the end is bad input.
    cfg.metrics.start_s = 2.0;
    let e = cfg.validate().expect_err("start at the end");
    assert!(e.to_string().contains("metrics.start_s"), "{e}");
}

#[test]
fn the_shipped_study_config_loads_and_sets_the_papers_conditions() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/liu2023.toml");
    let cfg = Config::from_toml_file(&path).expect("configs/liu2023.toml");
    cfg.validate().expect("valid");
    assert_eq!(cfg.road.frame, RoadFrame::Time);
    assert_eq!(cfg.road.fade_in_m, Some(0.0));
    assert!(!cfg.vehicle.geometric_load_transfer);
    assert!((cfg.road.fade_start_m - cfg.vehicle.wheelbase()).abs() < 1e-9);
    assert_eq!(cfg.maneuver.speed, 20.0);
}
