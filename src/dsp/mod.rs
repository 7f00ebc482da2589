//! Welch spectral estimates: power spectral density, cross spectral density,
//! magnitude-squared coherence and octave-band averaging.
//!
//! # Why this module exists
//!
//! The simulator has to show that what it feeds the vehicle is what it claims
//! to feed it: a road profile must have the ISO 8608 displacement PSD of its
//! class, the left and right tracks must have the intended coherence, and
//! body accelerations are judged by their spectra. All of these checks need
//! the same small toolbox, implemented once, with one documented scaling
//! convention so that numbers from different parts of the code compare.
//!
//! # Conventions
//!
//! * Welch's method: the input is cut into segments of `segment_len` samples
//!   with 50 % overlap (hop `segment_len - segment_len / 2`); samples after
//!   the last complete segment are not used. Each segment is linearly
//!   detrended (least-squares line removed, which includes mean removal),
//!   multiplied by a periodic Hann window and transformed; the squared
//!   magnitudes are averaged over the segments.
//! * Spectra are **one-sided** and in **density** units: for a signal in
//!   unit `u` sampled at `sample_rate` samples per unit `t`, a PSD is in
//!   `u²·t` (that is `u²/Hz` for time signals, `m³` — m² per cycle/m — for a
//!   road profile sampled per metre). The bins run from 0 to the Nyquist
//!   frequency in steps of `sample_rate / segment_len`; every bin except DC
//!   and (for even `segment_len`) Nyquist is doubled, so that the rectangle
//!   sum `Σ value·Δf` ([`Spectrum::integral`]) approximates the variance of
//!   the detrended signal.
//! * Cross spectra follow the common `S_xy = conj(X)·Y` convention, with the
//!   same one-sided density scaling.
//!
//! # Robustness
//!
//! None of the functions panic. `segment_len` larger than the input is
//! clamped to the input length. Empty input, a segment shorter than two
//! samples, or a non-finite or non-positive `sample_rate` produce an empty
//! result. For two-signal functions, the longer input is truncated to the
//! length of the shorter one.

pub(crate) mod iso2631;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// A sampled one-sided spectrum: `value[i]` belongs to frequency `freq[i]`.
///
/// The unit of `freq` is cycles per unit of the sample spacing (Hz for time
/// signals, cycle/m for road profiles). The unit of `value` depends on the
/// producing function: signal² per frequency unit for a PSD, dimensionless for
/// a coherence.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Spectrum {
    /// Bin frequencies, ascending, in cycles per unit of the sample spacing.
    pub freq: Vec<f64>,
    /// Value at each bin.
    pub value: Vec<f64>,
}

impl Spectrum {
    /// Number of bins (the shorter of `freq` and `value`).
    pub(crate) fn len(&self) -> usize {
        self.freq.len().min(self.value.len())
    }

    /// True when the spectrum has no bins.
    #[cfg(test)]
    pub(crate) fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Rectangle-rule integral `Σ value·Δf` with `Δf` the spacing of the
    /// first two bins. For a PSD from [`welch_psd`] this approximates the
    /// variance of the (detrended) signal. Returns 0 for fewer than two bins.
    #[cfg(test)]
    pub(crate) fn integral(&self) -> f64 {
        if self.len() < 2 {
            return 0.0;
        }
        let df = self.freq[1] - self.freq[0];
        self.value[..self.len()].iter().sum::<f64>() * df
    }

    /// Arithmetic mean of the values of all bins with `f_lo <= freq < f_hi`,
    /// or `None` when no bin lies in that range.
    #[cfg(test)]
    pub(crate) fn band_mean(&self, f_lo: f64, f_hi: f64) -> Option<f64> {
        let (sum, count) = self
            .freq
            .iter()
            .zip(&self.value)
            .filter(|(f, _)| **f >= f_lo && **f < f_hi)
            .fold((0.0, 0usize), |(s, c), (_, v)| (s + v, c + 1));
        (count > 0).then(|| sum / count as f64)
    }
}

/// One-sided power spectral density by Welch's method.
///
/// * `x` — the signal, in any unit `u`.
/// * `sample_rate` — samples per unit of the independent variable (per
///   second for time signals, per metre for road profiles).
/// * `segment_len` — samples per segment; clamped to `x.len()`. The bin
///   spacing is `sample_rate / segment_len`.
///
/// Returns bins `k·sample_rate/segment_len` for `k = 0..=segment_len/2` with
/// values in `u²` per frequency unit, scaled so that
/// [`Spectrum::integral`] ≈ the variance of `x`. See the module documentation
/// for the windowing, overlap, detrending and edge cases.
pub(crate) fn welch_psd(x: &[f64], sample_rate: f64, segment_len: usize) -> Spectrum {
    match welch_core(x, x, sample_rate, segment_len, false) {
        Some(acc) => Spectrum {
            freq: acc.freq,
            value: acc.sxx,
        },
        None => Spectrum::default(),
    }
}

/// One-sided cross spectral density `S_xy = conj(X)·Y` by Welch's method.
///
/// Same segmenting, windowing and density scaling as [`welch_psd`], so that
/// `welch_csd(x, x, ..)` equals `welch_psd(x, ..)` (with zero imaginary
/// part). Units: `u_x·u_y` per frequency unit. Returns `(freq, csd)`; both
/// vectors are empty for unusable input. Inputs of unequal length are
/// truncated to the shorter one.
#[cfg(test)]
pub(crate) fn welch_csd(
    x: &[f64],
    y: &[f64],
    sample_rate: f64,
    segment_len: usize,
) -> (Vec<f64>, Vec<Complex<f64>>) {
    match welch_core(x, y, sample_rate, segment_len, true) {
        Some(acc) => (acc.freq, acc.sxy),
        None => (Vec::new(), Vec::new()),
    }
}

/// Magnitude-squared coherence `|S_xy|² / (S_xx·S_yy)` by Welch's method.
///
/// Dimensionless, in `[0, 1]`; bins where either auto spectrum is zero get 0.
/// Same segmenting as [`welch_psd`]. Note the estimator's bias: with `K`
/// averaged segments, two independent signals show a coherence of roughly
/// `1/K`, so use segments short enough to average many of them.
#[cfg(test)]
pub(crate) fn coherence(x: &[f64], y: &[f64], sample_rate: f64, segment_len: usize) -> Spectrum {
    let Some(acc) = welch_core(x, y, sample_rate, segment_len, true) else {
        return Spectrum::default();
    };
    let value = acc
        .sxx
        .iter()
        .zip(&acc.syy)
        .zip(&acc.sxy)
        .map(|((&pxx, &pyy), pxy)| {
            let den = pxx * pyy;
            if den > 0.0 && den.is_finite() {
                (pxy.norm_sqr() / den).clamp(0.0, 1.0)
            } else {
                0.0
            }
        })
        .collect();
    Spectrum {
        freq: acc.freq,
        value,
    }
}

/// Averages a spectrum over octave bands.
///
/// Bands are `[f, 2f)` for `f = f_lo, 2·f_lo, 4·f_lo, …` while `f < f_hi`;
/// the last band is clipped to `[f, f_hi)` when `2f` would pass `f_hi`. For
/// each band that contains at least one bin, returns `(centre, mean)` where
/// `centre = sqrt(lower·upper)` (the geometric centre, `f·√2` for a full
/// band) and `mean` is the arithmetic mean of the values of the bins in the
/// band. Bands without bins are left out, so two spectra with the same
/// `freq` always give bands that line up.
///
/// Returns an empty vector when `f_lo` is not finite and positive or
/// `f_hi <= f_lo`.
#[cfg(test)]
pub(crate) fn octave_band_average(s: &Spectrum, f_lo: f64, f_hi: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    if !(f_lo.is_finite() && f_lo > 0.0) || f_hi.is_nan() || f_hi <= f_lo {
        return out;
    }
    let mut lo = f_lo;
    while lo < f_hi && lo.is_finite() {
        let hi = (2.0 * lo).min(f_hi);
        if let Some(mean) = s.band_mean(lo, hi) {
            out.push(((lo * hi).sqrt(), mean));
        }
        lo *= 2.0;
    }
    out
}

/// Accumulated one-sided, density-scaled Welch spectra.
struct WelchAcc {
    freq: Vec<f64>,
    sxx: Vec<f64>,
    // Read by the cross spectra (`welch_csd`, `coherence`), which only the
    // unit tests use.
    #[cfg_attr(not(test), allow(dead_code))]
    syy: Vec<f64>,
    #[cfg_attr(not(test), allow(dead_code))]
    sxy: Vec<Complex<f64>>,
}

/// Shared Welch engine. Both signals of a pair go through one complex FFT per
/// segment (`x + i·y`), and are separated with the conjugate symmetry of real
/// signals' spectra. Returns `None` for unusable input.
fn welch_core(
    x: &[f64],
    y: &[f64],
    sample_rate: f64,
    segment_len: usize,
    pair: bool,
) -> Option<WelchAcc> {
    let n = if pair { x.len().min(y.len()) } else { x.len() };
    let m = segment_len.min(n);
    if m < 2 || !(sample_rate.is_finite() && sample_rate > 0.0) {
        return None;
    }
    let hop = m - m / 2;
    let segments = (n - m) / hop + 1;
    let bins = m / 2 + 1;

    // Periodic (DFT-even) Hann window.
    let window: Vec<f64> = (0..m)
        .map(|i| 0.5 - 0.5 * (std::f64::consts::TAU * i as f64 / m as f64).cos())
        .collect();
    let w_power: f64 = window.iter().map(|w| w * w).sum();

    let fft: Arc<dyn Fft<f64>> = FftPlanner::new().plan_fft_forward(m);
    let mut buf = vec![Complex::new(0.0, 0.0); m];
    let mut scratch = vec![Complex::new(0.0, 0.0); fft.get_inplace_scratch_len()];
    let mut dx = vec![0.0; m];
    let mut dy = vec![0.0; m];

    let mut sxx = vec![0.0; bins];
    let mut syy = vec![0.0; if pair { bins } else { 0 }];
    let mut sxy = vec![Complex::new(0.0, 0.0); if pair { bins } else { 0 }];

    for seg in 0..segments {
        let start = seg * hop;
        detrend_into(&x[start..start + m], &mut dx);
        if pair {
            detrend_into(&y[start..start + m], &mut dy);
        }
        for i in 0..m {
            let im = if pair { dy[i] } else { 0.0 };
            buf[i] = Complex::new(dx[i], im) * window[i];
        }
        fft.process_with_scratch(&mut buf, &mut scratch);
        for k in 0..bins {
            let zk = buf[k];
            if pair {
                let zc = buf[(m - k) % m].conj();
                let xk = (zk + zc) * 0.5;
                let yk = (zk - zc) * Complex::new(0.0, -0.5);
                sxx[k] += xk.norm_sqr();
                syy[k] += yk.norm_sqr();
                sxy[k] += xk.conj() * yk;
            } else {
                sxx[k] += zk.norm_sqr();
            }
        }
    }

    let base = 1.0 / (sample_rate * w_power * segments as f64);
    let scale = |k: usize| {
        if k == 0 || (m % 2 == 0 && k == m / 2) {
            base
        } else {
            2.0 * base
        }
    };
    for k in 0..bins {
        let c = scale(k);
        sxx[k] *= c;
        if pair {
            syy[k] *= c;
            sxy[k] *= c;
        }
    }
    let df = sample_rate / m as f64;
    Some(WelchAcc {
        freq: (0..bins).map(|k| k as f64 * df).collect(),
        sxx,
        syy,
        sxy,
    })
}

/// Writes `src` minus its least-squares straight line into `dst`.
fn detrend_into(src: &[f64], dst: &mut [f64]) {
    let m = src.len();
    let c = (m as f64 - 1.0) / 2.0;
    let mean = src.iter().sum::<f64>() / m as f64;
    let sxx = (m as f64) * ((m as f64) * (m as f64) - 1.0) / 12.0;
    let slope = if sxx > 0.0 {
        src.iter()
            .enumerate()
            .map(|(i, v)| (i as f64 - c) * v)
            .sum::<f64>()
            / sxx
    } else {
        0.0
    };
    for (i, (d, s)) in dst.iter_mut().zip(src).enumerate() {
        *d = s - mean - slope * (i as f64 - c);
    }
}

/// Median of a sample (the mean of the middle two for an even count; 0 for
/// none). NaN sorts last.
pub(crate) fn median(values: &[f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let mut v = values.to_vec();
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
