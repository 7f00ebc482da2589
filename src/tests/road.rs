//! Statistical and behavioural checks of the ISO 8608 road generator and the
//! Welch estimators it is verified with.

use crate::dsp::*;
use crate::model::road::*;

/// Samples from `fade_end_m` on, where the road has its full roughness.
fn stationary(profile: &RoadProfile, spec: &RoadSpec, track: Track) -> Vec<f64> {
    let first = (spec.fade_end_m / spec.spacing_m).ceil() as usize;
    profile.track(track)[first..].to_vec()
}

fn long_spec(class: RoadClass, seed: u64) -> RoadSpec {
    RoadSpec {
        class: Some(class),
        seed,
        length_m: 4096.0,
        ..RoadSpec::default()
    }
}

/// Octave-band averages of the estimated PSD and of the target over the same
/// bins, for bands from 0.05 to 5 cycle/m, with each band's statistical
/// bound: (centre, estimate/target, bound on |ratio − 1|).
///
/// The bound is four standard errors of a Welch estimate averaged over a
/// band: each periodogram bin of a Gaussian process is χ²₂/2, relative
/// standard deviation 1; averaging M bins of K independent segments gives
/// 1/√(K·M). K counts only non-overlapping segments (the 50 %-overlapped
/// Hann segments add less than that), so the bound is conservative.
fn band_ratios(spec: &RoadSpec, x: &[f64]) -> Vec<(f64, f64, f64)> {
    let fs = 1.0 / spec.spacing_m;
    const SEGMENT: usize = 4096;
    // 4096 samples = 204.8 m segments, bin spacing 0.0049 cycle/m.
    let est = welch_psd(x, fs, SEGMENT);
    let target = Spectrum {
        freq: est.freq.clone(),
        value: est.freq.iter().map(|&n| spec.psd(n)).collect(),
    };
    let e = octave_band_average(&est, 0.05, 5.0);
    let t = octave_band_average(&target, 0.05, 5.0);
    assert_eq!(e.len(), t.len());
    assert_eq!(e.len(), 7, "bands 0.05-0.1-…-3.2-5 cycle/m");
    let independent = (x.len() / SEGMENT) as f64;
    e.iter()
        .zip(&t)
        .map(|(&(c, ev), &(ct, tv))| {
            assert_eq!(c, ct);
            // The band [lo, hi) with geometric centre c: hi = 2 lo, or 5 at the top.
            let lo = if c > 4.0 { 3.2 } else { c / 2f64.sqrt() };
            let hi = if c > 4.0 { 5.0 } else { 2.0 * lo };
            let bins = est.freq.iter().filter(|&&f| f >= lo && f < hi).count() as f64;
            (c, ev / tv, 4.0 / (independent * bins).sqrt())
        })
        .collect()
}

#[test]
fn class_b_psd_matches_iso_8608_within_four_standard_errors() {
    for (class, seed) in [(RoadClass::B, 1), (RoadClass::B, 7), (RoadClass::D, 3)] {
        let spec = long_spec(class, seed);
        let road = RoadProfile::generate(&spec).unwrap();
        for track in [Track::Left, Track::Right] {
            let ratios = band_ratios(&spec, &stationary(&road, &spec, track));
            for (centre, ratio, bound) in &ratios {
                println!(
                    "class {} seed {seed} {track:?}: band {centre:.3} cycle/m estimate/target = {ratio:.3} (bound ±{bound:.3})",
                    class.letter()
                );
                assert!(
                    (ratio - 1.0).abs() <= *bound,
                    "class {class:?} seed {seed} {track:?} band {centre}: ratio {ratio}, bound ±{bound}"
                );
            }
        }
    }
}

#[test]
fn class_scaling_follows_gd_n0() {
    // Same seed, same phases: class D is class B scaled by sqrt(1024/64) = 4.
    let b = RoadProfile::generate(&long_spec(RoadClass::B, 11)).unwrap();
    let d = RoadProfile::generate(&long_spec(RoadClass::D, 11)).unwrap();
    let ratio = RoadClass::D.gd_n0() / RoadClass::B.gd_n0();
    assert_eq!(ratio, 16.0);
    for (hb, hd) in b.left().iter().zip(d.left()) {
        assert!((hd - 4.0 * hb).abs() <= 1e-12 + 1e-9 * hd.abs());
    }
    // Variance of the stationary part against the integral of the target
    // (within 15 %: one realisation, dominated by the longest waves).
    let spec = long_spec(RoadClass::D, 11);
    let x = stationary(&d, &spec, Track::Left);
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64;
    let dn = 1e-5;
    let target: f64 = (1..(10.0 / dn) as usize)
        .map(|k| spec.psd(k as f64 * dn) * dn)
        .sum();
    println!("class D variance {var:.4e} m², target integral {target:.4e} m²");
    assert!(
        (var / target - 1.0).abs() < 0.15,
        "var {var}, target {target}"
    );
}

#[test]
fn left_right_coherence_falls_from_high_to_low() {
    let spec = long_spec(RoadClass::C, 5);
    let road = RoadProfile::generate(&spec).unwrap();
    let l = stationary(&road, &spec, Track::Left);
    let r = stationary(&road, &spec, Track::Right);
    let coh = coherence(&l, &r, 1.0 / spec.spacing_m, 4096);
    let low = coh.band_mean(1e-9, 0.05).unwrap();
    let high = coh.band_mean(1.0, 10.0).unwrap();
    let target_low = Spectrum {
        freq: coh.freq.clone(),
        value: coh.freq.iter().map(|&n| spec.coherence_target(n)).collect(),
    }
    .band_mean(1e-9, 0.05)
    .unwrap();
    println!("coherence below 0.05 cycle/m: {low:.3} (target {target_low:.3}); above 1 cycle/m: {high:.4}");
    assert!(low > 0.8, "low-frequency coherence {low}");
    assert!(high < 0.2, "high-frequency coherence {high}");
    assert!(
        (low - target_low).abs() < 0.08,
        "low {low} vs target {target_low}"
    );
    // The documented target values themselves.
    assert!(spec.coherence_target(0.05) > 0.8);
    assert!(spec.coherence_target(1.0) < 0.2);
    assert_eq!(spec.coherence_target(0.0), 1.0);
}

#[test]
fn same_seed_same_road_different_seed_different_road() {
    let spec = RoadSpec {
        seed: 42,
        ..RoadSpec::default()
    };
    let a = RoadProfile::generate(&spec).unwrap();
    let b = RoadProfile::generate(&spec.clone()).unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(a.left()), bits(b.left()));
    assert_eq!(bits(a.right()), bits(b.right()));

    let c = RoadProfile::generate(&RoadSpec { seed: 43, ..spec }).unwrap();
    assert_eq!(c.len_samples(), a.len_samples());
    let differing = a
        .left()
        .iter()
        .zip(c.left())
        .filter(|(p, q)| p != q)
        .count();
    // All samples past the fade start differ.
    assert!(
        differing > a.len_samples() - 200,
        "only {differing} samples differ"
    );
    assert_ne!(
        bits(a.left()),
        bits(a.right()),
        "tracks must not be identical"
    );
}

#[test]
fn fade_in_starts_at_rest() {
    let spec = RoadSpec {
        class: Some(RoadClass::E),
        fade_start_m: 5.02, // deliberately between two samples
        ..RoadSpec::default()
    };
    let road = RoadProfile::generate(&spec).unwrap();
    for track in [Track::Left, Track::Right] {
        let mut x = -1.0;
        while x < spec.fade_start_m {
            assert_eq!(road.height(track, x), 0.0, "{track:?} at x = {x}");
            x += 0.0013;
        }
        assert_eq!(road.height(track, 5.0199999), 0.0);
        let after: Vec<f64> = (0..2000)
            .map(|i| road.height(track, spec.fade_end_m + 0.1 * i as f64))
            .collect();
        let mean = after.iter().sum::<f64>() / after.len() as f64;
        let rms =
            (after.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / after.len() as f64).sqrt();
        println!("{track:?}: rms after fade-in {rms:.4e} m");
        assert!(rms > 1e-4, "rms {rms}");
    }
}

#[test]
fn lookup_interpolates_and_clamps() {
    let road = RoadProfile::generate(&RoadSpec::default()).unwrap();
    assert_eq!(road.len_samples(), 8001);
    assert!((road.length_m() - 400.0).abs() < 1e-9);
    assert_eq!(road.spacing_m(), 0.05);
    let h = road.left();
    let i = 1000;
    let mid = road.height(Track::Left, (i as f64 + 0.25) * 0.05);
    let expect = h[i] + 0.25 * (h[i + 1] - h[i]);
    assert!((mid - expect).abs() < 1e-12);
    assert_eq!(road.height(Track::Left, -3.0), 0.0);
    assert_eq!(road.height(Track::Left, f64::NAN), 0.0);
    assert_eq!(
        road.height(Track::Right, 1e6),
        *road.right().last().unwrap()
    );
    assert_eq!(
        road.height(Track::Right, f64::INFINITY),
        *road.right().last().unwrap()
    );
    let f = road.left_f32();
    assert_eq!(f.len(), h.len());
    assert!(f
        .iter()
        .zip(h)
        .all(|(a, b)| (*a as f64 - b).abs() <= 1e-7 * b.abs().max(1e-3)));
    assert_eq!(road.right_f32().len(), road.right().len());
}

#[test]
fn flat_road_is_all_zero_with_the_right_length() {
    let spec = RoadSpec {
        class: None,
        length_m: 100.0,
        spacing_m: 0.1,
        ..RoadSpec::default()
    };
    let road = RoadProfile::generate(&spec).unwrap();
    assert_eq!(road.len_samples(), 1001);
    assert!(road.left().iter().chain(road.right()).all(|&v| v == 0.0));
    assert_eq!(spec.psd(0.1), 0.0);
}

#[test]
fn psd_formula_and_class_letters() {
    let spec = RoadSpec::default();
    // G(n0) = 64e-6 · 0.01 / (0.01 + 0.0001)
    assert!((spec.psd(0.1) - 64e-6 / 1.01).abs() < 1e-15);
    // Far above n_min the power law n^-2 holds.
    assert!((spec.psd(1.0) / spec.psd(2.0) - 4.0).abs() < 1e-3);
    assert_eq!(spec.psd(10.5), 0.0);
    assert_eq!(spec.psd(0.0), 0.0);
    assert_eq!(spec.psd(-1.0), 0.0);
    // Below n_min the spectrum levels off at G_d(n0)·(n0/n_min)².
    let plateau = 64e-6 * (0.1f64 / 0.01).powi(2);
    assert!((spec.psd(0.0001) / plateau - 1.0).abs() < 1e-3);
    for (i, class) in RoadClass::ALL.iter().enumerate() {
        assert_eq!(class.gd_n0(), 16e-6 * 4f64.powi(i as i32));
        let lower = class.letter().to_ascii_lowercase().to_string();
        assert_eq!(RoadClass::from_letter(&lower).unwrap(), *class);
    }
}

#[test]
fn validation_errors_name_the_field() {
    let check = |spec: RoadSpec, field: &str| {
        let err = spec.validate().unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains(field), "{msg:?} lacks {field}");
        assert!(RoadProfile::generate(&spec).is_err());
        println!("{msg}");
    };
    let d = RoadSpec::default();
    check(
        RoadSpec {
            length_m: -1.0,
            ..d.clone()
        },
        "length_m",
    );
    check(
        RoadSpec {
            spacing_m: 0.0,
            ..d.clone()
        },
        "spacing_m",
    );
    check(
        RoadSpec {
            spacing_m: f64::NAN,
            ..d.clone()
        },
        "spacing_m",
    );
    check(
        RoadSpec {
            fade_end_m: 4.0,
            ..d.clone()
        },
        "fade_end_m",
    );
    check(
        RoadSpec {
            fade_start_m: -1.0,
            ..d.clone()
        },
        "fade_start_m",
    );
    check(
        RoadSpec {
            n_min: -0.1,
            ..d.clone()
        },
        "n_min",
    );
    check(
        RoadSpec {
            n_max: Some(20.0),
            ..d.clone()
        },
        "n_max",
    );
    check(
        RoadSpec {
            coherence_corner: 0.0,
            ..d.clone()
        },
        "coherence_corner",
    );
    check(
        RoadSpec {
            length_m: 1e9,
            ..d.clone()
        },
        "length_m",
    );
    let err = RoadClass::from_letter("Z").unwrap_err().to_string();
    assert!(
        err.contains("class") && err.contains("\"Z\"") && err.contains("A, B"),
        "{err}"
    );
    assert!(RoadClass::from_letter("").is_err());
    assert!(RoadClass::from_letter("BB").is_err());
    assert!(d.validate().is_ok());
}

#[test]
fn welch_psd_of_a_sine_integrates_to_half_the_squared_amplitude() {
    let fs = 100.0;
    let amp = 1.7;
    let f0 = 12.3;
    let x: Vec<f64> = (0..20_000)
        .map(|i| amp * (std::f64::consts::TAU * f0 * i as f64 / fs + 0.4).sin())
        .collect();
    let s = welch_psd(&x, fs, 1024);
    assert_eq!(s.len(), 513);
    assert!((s.freq[1] - fs / 1024.0).abs() < 1e-12);
    let power = s.integral();
    let expect = amp * amp / 2.0;
    println!("sine power {power:.5} vs {expect:.5}");
    assert!((power / expect - 1.0).abs() < 0.02, "power {power}");
    // The peak sits at f0.
    let peak = s
        .value
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .unwrap()
        .0;
    assert!((s.freq[peak] - f0).abs() <= fs / 1024.0);
}

#[test]
fn welch_psd_of_white_noise_is_flat_at_two_sigma_squared_over_fs() {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let sigma: f64 = 0.5;
    let fs = 200.0;
    // Uniform noise with standard deviation sigma.
    let half_width = sigma * 3f64.sqrt();
    let x: Vec<f64> = (0..200_000)
        .map(|_| (rng.random::<f64>() * 2.0 - 1.0) * half_width)
        .collect();
    let s = welch_psd(&x, fs, 512);
    let level = 2.0 * sigma * sigma / fs;
    let mean = s.band_mean(5.0, 95.0).unwrap();
    println!("white noise level {mean:.5e} vs {level:.5e}");
    assert!((mean / level - 1.0).abs() < 0.03, "mean {mean}");
    for (centre, v) in octave_band_average(&s, 1.0, 100.0) {
        assert!((v / level - 1.0).abs() < 0.1, "band {centre}: {v}");
    }
    let var = s.integral();
    assert!((var / (sigma * sigma) - 1.0).abs() < 0.03, "var {var}");
}

#[test]
fn cross_spectrum_and_coherence_of_identical_signals() {
    let x: Vec<f64> = (0..5000).map(|i| ((i * i) % 97) as f64 * 0.01).collect();
    let p = welch_psd(&x, 10.0, 256);
    let (f, c) = welch_csd(&x, &x, 10.0, 256);
    assert_eq!(f, p.freq);
    for (a, b) in p.value.iter().zip(&c) {
        assert!((a - b.re).abs() <= 1e-9 * a.abs().max(1e-12));
        assert!(b.im.abs() <= 1e-9 * a.abs().max(1e-12));
    }
    let coh = coherence(&x, &x, 10.0, 256);
    assert!(coh.value[1..].iter().all(|&v| (v - 1.0).abs() < 1e-9));
    // A scaled copy is fully coherent too.
    let y: Vec<f64> = x.iter().map(|v| -3.0 * v).collect();
    let coh = coherence(&x, &y, 10.0, 256);
    assert!(coh.value[1..].iter().all(|&v| (v - 1.0).abs() < 1e-9));
}

#[test]
fn spectral_functions_handle_degenerate_input() {
    assert!(welch_psd(&[], 1.0, 64).is_empty());
    assert!(welch_psd(&[1.0], 1.0, 64).is_empty());
    assert!(welch_psd(&[1.0, 2.0, 3.0], 0.0, 64).is_empty());
    assert!(welch_psd(&[1.0, 2.0, 3.0], f64::NAN, 64).is_empty());
    assert!(welch_psd(&[1.0, 2.0, 3.0], 1.0, 0).is_empty());
    // Segment clamped to the input length.
    let s = welch_psd(&[1.0, -2.0, 0.5, 3.0, 0.0], 1.0, 1000);
    assert_eq!(s.len(), 3);
    assert!(s.value.iter().all(|v| v.is_finite()));
    let (f, c) = welch_csd(&[1.0, 2.0], &[], 1.0, 8);
    assert!(f.is_empty() && c.is_empty());
    let coh = coherence(&[1.0, 2.0, 3.0, 5.0], &[0.0; 4], 1.0, 4);
    assert!(coh.value.iter().all(|&v| v == 0.0));
    let coh = coherence(
        &[1.0, 2.0, 4.0, 1.0, 0.0, 3.0],
        &[2.0, 1.0, 0.0, 3.0],
        1.0,
        100,
    );
    assert_eq!(coh.len(), 3);
    assert!(octave_band_average(&Spectrum::default(), 0.1, 1.0).is_empty());
    assert!(octave_band_average(&s, 0.0, 1.0).is_empty());
    assert!(octave_band_average(&s, 1.0, 0.5).is_empty());
    assert!(octave_band_average(&s, 1e-300, f64::INFINITY).len() <= s.len());
    let odd = Spectrum {
        freq: vec![0.1, 0.2, 0.3],
        value: vec![1.0],
    };
    assert_eq!(odd.len(), 1);
    assert_eq!(
        octave_band_average(&odd, 0.1, 0.2),
        vec![((0.1f64 * 0.2).sqrt(), 1.0)]
    );
}
