//! Random road profiles after ISO 8608, with correlated left and right tracks.
//!
//! # Why this module exists
//!
//! Ride comfort and road holding of a suspension are judged against the road
//! it is driven on, so the excitation must be reproducible, statistically
//! correct and cheap to evaluate inside the time integrator. This module turns
//! a small, serialisable [`RoadSpec`] into a sampled [`RoadProfile`] whose
//! displacement spectrum is the one ISO 8608 prescribes for the chosen road
//! class, whose two wheel tracks are partly coherent like real roads, and which
//! starts perfectly flat so that the vehicle can begin at static equilibrium.
//!
//! # Spectrum
//!
//! ISO 8608 gives the one-sided displacement PSD over spatial frequency `n`
//! (cycle/m) as `G_d(n) = G_d(n0)·(n/n0)^-2` with `n0 = 0.1` cycle/m and
//! `G_d(n0)` set by the class (`RoadClass::gd_n0`). The pure power law has
//! unbounded variance at low `n`, so the target used here is flattened below
//! a cut-off `n_min`:
//!
//! ```text
//! G(n) = G_d(n0)·n0² / (n² + n_min²)      0 < n <= n_max
//! G(n) = 0                                 otherwise
//! ```
//!
//! `n_max` defaults to the Nyquist frequency `1/(2·spacing)` of the sampling.
//! `RoadSpec::psd` evaluates this target (m³, i.e. m² per cycle/m).
//!
//! # Synthesis
//!
//! Random-phase spectral synthesis: with `N` the next power of two at or
//! above the number of samples, and `Δn = 1/(N·spacing)`, every bin
//! `n_k = k·Δn`, `1 <= k < N/2`, gets the deterministic amplitude
//! `A_k = sqrt(2·G(n_k)·Δn)` and a uniformly random phase, and one inverse FFT
//! turns the bins into heights. The variance `Σ A_k²/2` is therefore the
//! integral of the target PSD. The DC and Nyquist bins are left empty. The
//! generator is `ChaCha8Rng::seed_from_u64(seed)`; three phase sets are drawn
//! in order (all bins of set 1, then set 2, then set 3), always for every bin,
//! so the phases depend only on the seed and `N`. Consequently, changing only
//! the class rescales the same profile by `sqrt` of the `G_d(n0)` ratio.
//!
//! # Left/right coherence
//!
//! With unit-amplitude random-phase spectra `X1`, `X2`, `X3` (times `A_k`):
//!
//! ```text
//! left  = a(n)·X1 + s(n)·X2
//! right = a(n)·X1 + s(n)·X3
//! a(n)² = 1/(1 + (n/n_c)²),   s(n)² = 1 − a(n)²
//! ```
//!
//! Both tracks then have the class PSD (in expectation over the phases) and
//! their magnitude-squared coherence is `a(n)⁴` (`RoadSpec::coherence_target`).
//! For the default corner `n_c = 0.2` cycle/m that is above 0.88 below
//! 0.05 cycle/m (long waves lift both wheels together) and below 0.0015 above
//! 1 cycle/m (short waves are independent between the tracks, which excites
//! roll); an estimated coherence above 1 cycle/m is dominated by the
//! estimator's own bias (about `1/K` for `K` averaged segments).
//!
//! # Fade-in
//!
//! Each track is shifted by its own height at the first sample at or after
//! `fade_start_m` (so it leaves 0 continuously: a constant offset changes
//! no spectrum above DC) and multiplied by a window that is 0 before
//! `fade_start_m`, rises as a raised cosine and is 1 from the fade end on
//! (`fade_start_m + fade_in_m` when `fade_in_m` is given, else
//! `fade_end_m`). With `fade_in_m = 0` the road is fully rough from
//! `fade_start_m` on, with no step. Interpolated heights are exactly 0.0 for
//! every `x < fade_start_m`: a vehicle whose wheels all stand there starts
//! exactly at rest.
//!
//! # Roughness
//!
//! `gd_n0` (m³), when given, replaces the class's `G_d(n0)`, so that
//! roughness can be set continuously; the class then only says the road is
//! rough (a flat road, class `none`, takes no `gd_n0`).
//!
//! # Reproducibility
//!
//! The same [`RoadSpec`] always gives a bit-identical profile with the same
//! build on the same platform (the FFT uses the scalar, non-SIMD code path so
//! that the CPU's instruction-set extensions do not change the rounding).
//! Different platforms' math libraries may differ in the last bits of
//! `sin`/`cos`.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rustfft::num_complex::Complex;
use rustfft::FftPlannerScalar;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Reference spatial frequency of ISO 8608, cycle/m.
pub(crate) const N0: f64 = 0.1;

/// Largest number of samples per track a [`RoadSpec`] may ask for
/// (`length_m / spacing_m + 1`); 419.4 km at the default 0.05 m spacing.
pub(crate) const MAX_SAMPLES: usize = 1 << 23;

/// Error from validating a [`RoadSpec`] or parsing a [`RoadClass`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RoadError {
    /// A numeric field is out of its allowed range.
    #[error("invalid road spec: {field} = {value} is out of range (allowed: {allowed})")]
    OutOfRange {
        /// Name of the offending `RoadSpec` field.
        field: &'static str,
        /// The rejected value.
        value: f64,
        /// Human-readable description of the allowed range.
        allowed: String,
    },
    /// A road frame is neither `path` nor `time`.
    #[error("invalid road spec: frame = {value:?} is not a road frame (allowed: path, time)")]
    UnknownFrame {
        /// The rejected text.
        value: String,
    },
    /// A road class letter is not one of A–H.
    #[error("invalid road spec: class = {value:?} is not an ISO 8608 road class (allowed: A, B, C, D, E, F, G, H, case-insensitive)")]
    UnknownClass {
        /// The rejected text.
        value: String,
    },
}

/// ISO 8608 road class, from A (very good) to H (very poor).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum RoadClass {
    A,
    B,
    C,
    D,
    E,
    F,
    G,
    H,
}

impl RoadClass {
    /// All classes, best first.
    pub const ALL: [RoadClass; 8] = [
        RoadClass::A,
        RoadClass::B,
        RoadClass::C,
        RoadClass::D,
        RoadClass::E,
        RoadClass::F,
        RoadClass::G,
        RoadClass::H,
    ];

    /// Displacement PSD at the reference frequency `n0 = 0.1` cycle/m, in m³
    /// (m² per cycle/m): the geometric mean of the class's ISO 8608 range,
    /// `16e-6 · 4^i` for class index `i` (A = 0).
    pub(crate) fn gd_n0(&self) -> f64 {
        match self {
            RoadClass::A => 16e-6,
            RoadClass::B => 64e-6,
            RoadClass::C => 256e-6,
            RoadClass::D => 1024e-6,
            RoadClass::E => 4096e-6,
            RoadClass::F => 16384e-6,
            RoadClass::G => 65536e-6,
            RoadClass::H => 262144e-6,
        }
    }

    /// Parses a class letter, case-insensitively, ignoring surrounding
    /// whitespace (`"b"`, `" B "` → `B`).
    pub(crate) fn from_letter(s: &str) -> Result<RoadClass, RoadError> {
        let t = s.trim();
        let mut chars = t.chars();
        let (Some(c), None) = (chars.next(), chars.next()) else {
            return Err(RoadError::UnknownClass {
                value: s.to_string(),
            });
        };
        RoadClass::ALL
            .into_iter()
            .find(|class| class.letter() == c.to_ascii_uppercase())
            .ok_or_else(|| RoadError::UnknownClass {
                value: s.to_string(),
            })
    }

    /// The class letter, upper case.
    pub fn letter(&self) -> char {
        match self {
            RoadClass::A => 'A',
            RoadClass::B => 'B',
            RoadClass::C => 'C',
            RoadClass::D => 'D',
            RoadClass::E => 'E',
            RoadClass::F => 'F',
            RoadClass::G => 'G',
            RoadClass::H => 'H',
        }
    }
}

impl std::fmt::Display for RoadClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.letter())
    }
}

impl std::str::FromStr for RoadClass {
    type Err = RoadError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        RoadClass::from_letter(s)
    }
}

/// Everything that defines a road profile. Missing fields take their
/// defaults when deserialised; unknown fields are rejected.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RoadSpec {
    /// ISO 8608 class; `None` is a perfectly flat road (all heights 0).
    /// In TOML: a letter `"A"`…`"H"` or `"none"`.
    #[serde(with = "class_serde")]
    pub class: Option<RoadClass>,
    /// Seed of the phase generator.
    pub seed: u64,
    /// Length of the profile, m (> 0). The profile covers at least this
    /// length: `ceil(length_m / spacing_m) + 1` samples.
    pub length_m: f64,
    /// Distance between samples, m (> 0, at most `length_m`).
    pub spacing_m: f64,
    /// Distance up to which the road is exactly flat, m (>= 0).
    pub fade_start_m: f64,
    /// Distance from which the road has its full roughness, m
    /// (>= `fade_start_m`).
    pub fade_end_m: f64,
    /// Low-frequency cut-off of the PSD, cycle/m (>= 0, below `n_max`).
    pub n_min: f64,
    /// Upper limit of the PSD, cycle/m; `None` is the Nyquist frequency
    /// `1/(2·spacing_m)`. If given: above `n_min`, at most the Nyquist
    /// frequency.
    pub n_max: Option<f64>,
    /// Corner `n_c` of the left/right coherence, cycle/m (> 0; `+inf` makes
    /// both tracks identical).
    pub coherence_corner: f64,
    /// Length of the fade-in ramp, m (>= 0): when given, the road reaches
    /// full roughness at `fade_start_m + fade_in_m` (it replaces
    /// `fade_end_m`); 0 is no ramp at all, the road rough from
    /// `fade_start_m` on (still continuous, see the module documentation).
    pub fade_in_m: Option<f64>,
    /// Roughness G_d(n0), m³ (m² per cycle/m): when given, it replaces the
    /// class's value, so roughness is continuous rather than in steps of 4.
    /// Needs a class (a flat road has no roughness).
    pub gd_n0: Option<f64>,
    /// How the wheels read the profile: along the travelled path (default)
    /// or at the fixed initial speed (the paper's time signal).
    pub frame: RoadFrame,
}

/// How the wheels read the road profile.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RoadFrame {
    /// Each wheel reads the height at its own travelled position (front
    /// axle at s + l_f, rear at s − l_r): the rear lag of wheelbase/speed
    /// follows by itself, also while braking slows the car.
    #[default]
    Path,
    /// Each wheel reads the height at its start position plus u_0·t: the
    /// excitation is the fixed-speed time signal of the paper (its eq. 27),
    /// with the rear delayed by L/u_0 whatever the braking does.
    Time,
}

impl RoadFrame {
    /// Parses `path` or `time` (case-insensitive).
    pub fn from_name(s: &str) -> Result<RoadFrame, RoadError> {
        match s.trim().to_ascii_lowercase().as_str() {
            "path" => Ok(RoadFrame::Path),
            "time" => Ok(RoadFrame::Time),
            _ => Err(RoadError::UnknownFrame {
                value: s.to_string(),
            }),
        }
    }

    pub(crate) fn name(&self) -> &'static str {
        match self {
            RoadFrame::Path => "path",
            RoadFrame::Time => "time",
        }
    }
}

/// `class` as text: a letter, or "none" (also "flat") for a flat road.
mod class_serde {
    use super::RoadClass;
    use serde::{Deserialize, Deserializer, Serializer};

    pub(crate) fn serialize<S: Serializer>(c: &Option<RoadClass>, s: S) -> Result<S::Ok, S::Error> {
        match c {
            Some(c) => s.serialize_str(&c.letter().to_string()),
            None => s.serialize_str("none"),
        }
    }

    pub(crate) fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Option<RoadClass>, D::Error> {
        let text = String::deserialize(d)?;
        if text.trim().eq_ignore_ascii_case("none") || text.trim().eq_ignore_ascii_case("flat") {
            Ok(None)
        } else {
            RoadClass::from_letter(&text)
                .map(Some)
                .map_err(serde::de::Error::custom)
        }
    }
}

impl Default for RoadSpec {
    fn default() -> Self {
        RoadSpec {
            class: Some(RoadClass::B),
            seed: 1,
            length_m: 400.0,
            spacing_m: 0.05,
            fade_start_m: 5.0,
            fade_end_m: 25.0,
            n_min: 0.01,
            n_max: None,
            coherence_corner: 0.2,
            fade_in_m: None,
            gd_n0: None,
            frame: RoadFrame::Path,
        }
    }
}

fn out_of_range(field: &'static str, value: f64, allowed: String) -> RoadError {
    RoadError::OutOfRange {
        field,
        value,
        allowed,
    }
}

impl RoadSpec {
    /// Checks every field; the error names the first offending field, its
    /// value and the allowed range.
    pub(crate) fn validate(&self) -> Result<(), RoadError> {
        let s = self.spacing_m;
        if !(s.is_finite() && s > 0.0) {
            return Err(out_of_range("spacing_m", s, "finite, > 0 m".into()));
        }
        let l = self.length_m;
        if !(l.is_finite() && l > 0.0) {
            return Err(out_of_range("length_m", l, "finite, > 0 m".into()));
        }
        if s > l {
            return Err(out_of_range(
                "spacing_m",
                s,
                format!("> 0 m and at most length_m = {l} m"),
            ));
        }
        if sample_count(l, s) > MAX_SAMPLES {
            let max_len = (MAX_SAMPLES - 1) as f64 * s;
            return Err(out_of_range(
                "length_m",
                l,
                format!(
                    "> 0 m and at most {max_len:.3} m at spacing_m = {s} m \
                     ({MAX_SAMPLES} samples)"
                ),
            ));
        }
        let fs = self.fade_start_m;
        if !(fs.is_finite() && fs >= 0.0) {
            return Err(out_of_range("fade_start_m", fs, "finite, >= 0 m".into()));
        }
        if let Some(fi) = self.fade_in_m {
            if !(fi.is_finite() && (0.0..=1e6).contains(&fi)) {
                return Err(out_of_range("fade_in_m", fi, "finite, 0 to 1e6 m".into()));
            }
        }
        if let Some(g) = self.gd_n0 {
            if !(g.is_finite() && g > 0.0 && g <= 1.0) {
                return Err(out_of_range("gd_n0", g, "finite, > 0 and ≤ 1 m³".into()));
            }
            if self.class.is_none() {
                return Err(out_of_range(
                    "gd_n0",
                    g,
                    "only with a road class (class = \"none\" is a flat road)".into(),
                ));
            }
        }
        let fe = self.fade_end_m;
        if self.fade_in_m.is_none() && !(fe.is_finite() && fe >= fs) {
            return Err(out_of_range(
                "fade_end_m",
                fe,
                format!("finite, >= fade_start_m = {fs} m"),
            ));
        }
        let nyquist = 0.5 / s;
        let n_max = match self.n_max {
            None => nyquist,
            Some(v) => {
                if !(v.is_finite() && v > 0.0 && v <= nyquist) {
                    return Err(out_of_range(
                        "n_max",
                        v,
                        format!("> 0 and at most the Nyquist frequency {nyquist} cycle/m"),
                    ));
                }
                v
            }
        };
        let nm = self.n_min;
        if !(nm.is_finite() && nm >= 0.0 && nm < n_max) {
            return Err(out_of_range(
                "n_min",
                nm,
                format!(">= 0 and below n_max = {n_max} cycle/m"),
            ));
        }
        let nc = self.coherence_corner;
        if nc.is_nan() || nc <= 0.0 {
            return Err(out_of_range(
                "coherence_corner",
                nc,
                "> 0 cycle/m (+inf for identical tracks)".into(),
            ));
        }
        Ok(())
    }

    /// Where the road reaches full roughness, m: `fade_start_m + fade_in_m`
    /// when the ramp length is given, else `fade_end_m`.
    pub(crate) fn fade_end_effective(&self) -> f64 {
        match self.fade_in_m {
            Some(len) => self.fade_start_m + len,
            None => self.fade_end_m,
        }
    }

    /// Roughness G_d(n0) in m³: `gd_n0` if given, else the class's; 0 for a
    /// flat road.
    pub(crate) fn gd_n0_effective(&self) -> f64 {
        match self.class {
            None => 0.0,
            Some(c) => self.gd_n0.unwrap_or(c.gd_n0()),
        }
    }

    /// Effective upper limit of the PSD, cycle/m.
    pub(crate) fn n_max_effective(&self) -> f64 {
        self.n_max.unwrap_or(0.5 / self.spacing_m)
    }

    /// Target one-sided displacement PSD `G(n)` at spatial frequency `n`
    /// (cycle/m), in m³ (m² per cycle/m). Zero for a flat road, for `n <= 0`,
    /// for non-finite `n` and above `n_max`.
    pub(crate) fn psd(&self, n: f64) -> f64 {
        if self.class.is_none() {
            return 0.0;
        }
        if !(n > 0.0 && n.is_finite()) || n > self.n_max_effective() {
            return 0.0;
        }
        self.gd_n0_effective() * N0 * N0 / (n * n + self.n_min * self.n_min)
    }

    /// Target magnitude-squared coherence `a(n)⁴ = 1/(1 + (n/n_c)²)²` between
    /// the left and right tracks at spatial frequency `n` (cycle/m);
    /// dimensionless, 1 at `n = 0`.
    #[cfg(test)]
    pub(crate) fn coherence_target(&self, n: f64) -> f64 {
        let a2 = coherent_share(n.abs(), self.coherence_corner).0.powi(2);
        a2 * a2
    }
}

/// Returns `(a, s)` with `a² = 1/(1 + r²)`, `s² = 1 − a²`, `r = n/n_c`,
/// computed without cancellation.
fn coherent_share(n: f64, corner: f64) -> (f64, f64) {
    let r = n / corner;
    if !r.is_finite() {
        return (0.0, 1.0);
    }
    let h = (1.0 + r * r).sqrt();
    (1.0 / h, r / h)
}

/// Samples per track for a profile of (at least) `length` at `spacing`.
/// Lengths within 1e-9 samples of a whole number of spacings are not
/// rounded up to one more sample.
fn sample_count(length: f64, spacing: f64) -> usize {
    let r = length / spacing;
    if !r.is_finite() || r >= MAX_SAMPLES as f64 {
        return usize::MAX;
    }
    let whole = r.round();
    let steps = if (r - whole).abs() <= 1e-9 * whole.max(1.0) {
        whole
    } else {
        r.ceil()
    };
    steps as usize + 1
}

/// Which wheel track of the road.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Track {
    Left,
    Right,
}

/// A sampled two-track road: heights in m at `x = i·spacing_m`, `i = 0, 1, …`.
#[derive(Clone, Debug)]
pub struct RoadProfile {
    spacing: f64,
    left: Vec<f64>,
    right: Vec<f64>,
}

impl RoadProfile {
    /// The profile with `f` applied to each track's samples (the f32
    /// roundoff ensemble rounds them as the kernel's road texture does).
    pub(crate) fn with_samples_mapped(&self, mut f: impl FnMut(&mut [f64])) -> RoadProfile {
        let mut out = self.clone();
        f(&mut out.left);
        f(&mut out.right);
        out
    }

    /// Generates the profile described by `spec` (see the module
    /// documentation for the method). A flat spec (`class: None`) gives
    /// all-zero tracks of the same length. Fails only if `spec` does not
    /// validate.
    pub(crate) fn generate(spec: &RoadSpec) -> Result<RoadProfile, RoadError> {
        spec.validate()?;
        let spacing = spec.spacing_m;
        let len = sample_count(spec.length_m, spacing);
        let (mut left, mut right) = match spec.class {
            None => (vec![0.0; len], vec![0.0; len]),
            Some(_) => synthesize(spec, len),
        };
        let fade_end = spec.fade_end_effective();
        apply_fade(&mut left, spacing, spec.fade_start_m, fade_end);
        apply_fade(&mut right, spacing, spec.fade_start_m, fade_end);
        Ok(RoadProfile {
            spacing,
            left,
            right,
        })
    }

    /// A profile from given samples (heights in m at `x = i·spacing_m`), e.g.
    /// a measured road or a test bump. Both tracks must have the same,
    /// non-zero length and finite heights.
    #[cfg(test)]
    pub(crate) fn from_samples(
        spacing_m: f64,
        left: Vec<f64>,
        right: Vec<f64>,
    ) -> Result<RoadProfile, RoadError> {
        if !(spacing_m.is_finite() && spacing_m > 0.0) {
            return Err(RoadError::OutOfRange {
                field: "spacing_m",
                value: spacing_m,
                allowed: "finite, > 0 m".into(),
            });
        }
        if left.is_empty() || left.len() != right.len() {
            return Err(RoadError::OutOfRange {
                field: "samples",
                value: right.len() as f64,
                allowed: format!(
                    "as many right samples as left ({}), at least one",
                    left.len()
                ),
            });
        }
        if let Some(bad) = left.iter().chain(right.iter()).find(|v| !v.is_finite()) {
            return Err(RoadError::OutOfRange {
                field: "samples",
                value: *bad,
                allowed: "finite heights".into(),
            });
        }
        Ok(RoadProfile {
            spacing: spacing_m,
            left,
            right,
        })
    }

    /// Height of `track` at distance `x` (m), in m, by linear interpolation
    /// between samples. `x < 0` (and NaN) gives 0.0; `x` at or beyond the last
    /// sample gives the last sample's height.
    pub(crate) fn height(&self, track: Track, x: f64) -> f64 {
        let s = self.track(track);
        if s.is_empty() || x.is_nan() || x < 0.0 {
            return 0.0;
        }
        let last = s.len() - 1;
        let t = x / self.spacing;
        if t >= last as f64 {
            return s[last];
        }
        let i = t as usize;
        let f = t - i as f64;
        s[i] + f * (s[i + 1] - s[i])
    }

    /// Heights of `track`, m.
    pub(crate) fn track(&self, track: Track) -> &[f64] {
        match track {
            Track::Left => &self.left,
            Track::Right => &self.right,
        }
    }

    /// Distance between samples, m.
    #[cfg(test)]
    pub(crate) fn spacing_m(&self) -> f64 {
        self.spacing
    }

    /// Samples per track.
    pub(crate) fn len_samples(&self) -> usize {
        self.left.len()
    }

    /// Distance covered from the first to the last sample, m (at least the
    /// spec's `length_m`).
    #[cfg(test)]
    pub(crate) fn length_m(&self) -> f64 {
        self.left.len().saturating_sub(1) as f64 * self.spacing
    }

    /// Left-track heights, m.
    pub(crate) fn left(&self) -> &[f64] {
        &self.left
    }

    /// Right-track heights, m.
    pub(crate) fn right(&self) -> &[f64] {
        &self.right
    }

    /// Left-track heights rounded to `f32`, m (the layout device kernels read).
    #[cfg(test)]
    pub(crate) fn left_f32(&self) -> Vec<f32> {
        self.left.iter().map(|&v| v as f32).collect()
    }

    /// Right-track heights rounded to `f32`, m.
    #[cfg(test)]
    pub(crate) fn right_f32(&self) -> Vec<f32> {
        self.right.iter().map(|&v| v as f32).collect()
    }
}

/// Random-phase synthesis of both tracks; returns the first `len` samples.
fn synthesize(spec: &RoadSpec, len: usize) -> (Vec<f64>, Vec<f64>) {
    let n_fft = len.next_power_of_two().max(2);
    let half = n_fft / 2;
    let dn = 1.0 / (n_fft as f64 * spec.spacing_m);

    // Phases for bins 1..half, three sets drawn one after another.
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let bins = half.saturating_sub(1);
    let mut draw = || -> Vec<f64> { (0..bins).map(|_| rng.random::<f64>() * TAU).collect() };
    let p1 = draw();
    let p2 = draw();
    let p3 = draw();

    // Pack both real tracks into one complex signal `left + i·right`, whose
    // spectrum is L_k + i·R_k with L and R Hermitian; one inverse FFT then
    // yields left in the real and right in the imaginary part.
    let mut buf = vec![Complex::new(0.0, 0.0); n_fft];
    let i_unit = Complex::new(0.0, 1.0);
    for k in 1..half {
        let n = k as f64 * dn;
        let g = spec.psd(n);
        if g <= 0.0 {
            continue;
        }
        // Cosine amplitude A_k = sqrt(2·G·Δn); each of the two conjugate
        // bins carries half of it.
        let c = 0.5 * (2.0 * g * dn).sqrt();
        let (a, s) = coherent_share(n, spec.coherence_corner);
        let e1 = Complex::from_polar(1.0, p1[k - 1]);
        let e2 = Complex::from_polar(1.0, p2[k - 1]);
        let e3 = Complex::from_polar(1.0, p3[k - 1]);
        let lk = (e1 * a + e2 * s) * c;
        let rk = (e1 * a + e3 * s) * c;
        buf[k] = lk + i_unit * rk;
        buf[n_fft - k] = lk.conj() + i_unit * rk.conj();
    }
    let fft = FftPlannerScalar::new().plan_fft_inverse(n_fft);
    fft.process(&mut buf);
    let left = buf[..len].iter().map(|z| z.re).collect();
    let right = buf[..len].iter().map(|z| z.im).collect();
    (left, right)
}

/// Zeroes `h` up to `fade_start`, shifts the rest by the height at the
/// ramp's first sample (so the road leaves 0 continuously, with or without
/// a ramp) and multiplies it by the raised-cosine fade-in window.
fn apply_fade(h: &mut [f64], spacing: f64, fade_start: f64, fade_end: f64) {
    // First sample at or after fade_start, found exactly in floating point so
    // that interpolation below fade_start only ever touches zeroed samples.
    let mut i0 = (fade_start / spacing).ceil().max(0.0).min(h.len() as f64) as usize;
    while i0 > 0 && (i0 - 1) as f64 * spacing >= fade_start {
        i0 -= 1;
    }
    while i0 < h.len() && (i0 as f64) * spacing < fade_start {
        i0 += 1;
    }
    let x0 = i0 as f64 * spacing;
    let ramp = fade_end - x0;
    let base = h.get(i0).copied().unwrap_or(0.0);
    for (i, v) in h.iter_mut().enumerate() {
        if i <= i0 {
            *v = 0.0;
            continue;
        }
        *v -= base;
        let x = i as f64 * spacing;
        if x < fade_end {
            *v *= 0.5 * (1.0 - (PI * (x - x0) / ramp).cos());
        }
    }
}
