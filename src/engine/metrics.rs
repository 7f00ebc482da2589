//! Per-lane metrics (docs/model.md §7), accumulated sample by sample, and
//! the metric schema: every metric is declared once, in
//! `metric_schema!` below, with its name, unit, label, kind, cross-check
//! tolerance, continuity bound, direction and what it samples on each
//! backend. [`METRICS`], [`METRIC_NAMES`], the [`Metrics`] struct, the CPU
//! accumulator, the GPU record's layout and the kernel's accumulation code
//! (`crate::engine::gpu::layout::metrics_wgsl`) all follow from it.
//!
//! Samples are taken at every step boundary t_k = k·dt, k = k_0..N (both
//! ends included; k_0 = 0 unless `metrics.start_s` moves the window's
//! start, see `crate::config::MetricsSpec::first_sample`); an RMS is
//! sqrt(Σ x_k² / (N + 1 − k_0)).

use serde::{Deserialize, Serialize};

use crate::engine::dynamics::Signals;
use crate::engine::state::{State, U};

/// Relative cross-check tolerance of the RMS metrics and the final values.
pub(crate) const RMS_TOLERANCE: f64 = 1e-3;
/// Relative cross-check tolerance of the peak metrics.
pub(crate) const PEAK_TOLERANCE: f64 = 2e-3;

/// How a metric is accumulated over the samples of its window.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum MetricKind {
    /// Root mean square of a signal, sqrt(Σ x_k² / n).
    Rms,
    /// A vibration dose value, (Σ x_k⁴ Δt)^¼ (ISO 2631-1 §6.3.2).
    Dose,
    /// Largest |x_k|.
    Peak,
    /// A state's value at the end of the run.
    Final,
    /// A value computed from the others (and the comfort k-factors).
    Derived,
}

/// One metric, as the schema declares it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MetricSpec {
    /// Name in every output (CSV column, JSON field, `--objectives`).
    pub name: &'static str,
    /// SI unit (or "-").
    pub unit: &'static str,
    /// Readable description without unit, for plots and reports.
    pub label: &'static str,
    pub kind: MetricKind,
    /// Whether less is better (a comfort or handling measure, whose change
    /// against a baseline is reported in %); false for a value that says
    /// how far the car got, not how well it rode.
    pub lower_is_better: bool,
    /// Relative tolerance of the GPU (f32) against the CPU reference (f64)
    /// in `isdlab crosscheck`, before the roundoff ensemble's allowance.
    pub tolerance: f64,
    /// The largest relative response to a ±1e-7 change of the speed or the
    /// brake torques that a smooth model gives; `None` where the value
    /// means nothing relative (the speed of a car at rest, about 1e-50 m/s).
    pub continuity: Option<f64>,
    /// For a speed: differences are taken relative to the larger of the
    /// reference and this fraction of the initial speed (a car that comes
    /// to rest ends at 1e-50 m/s or so, whose relative value means
    /// nothing). `None`: relative to the reference.
    pub initial_speed_floor: Option<f64>,
}

impl MetricSpec {
    /// "Body acceleration RMS (m/s²)".
    pub(crate) fn label_with_unit(&self) -> String {
        format!("{} ({})", self.label, self.unit)
    }
}

/// Declares [`METRICS`], [`Metrics`], [`METRIC_NAMES`], the array
/// conversions, what each metric samples on the CPU and the GPU sample
/// expressions, from one list: the metric schema is written once. RMS
/// metrics come first, then doses, peaks (of |sample|), final values and
/// derived values; the GPU record keeps its sums (of squares, then of
/// fourth powers) and peaks in the same order.
///
/// Each RMS, dose or peak entry names the f64 value it samples from the
/// CPU's `Signals` `$s`, roll angle `$phi` (rad) and the seat's weighted
/// accelerations `$w` (x, y, z, roll, pitch, yaw; [`crate::engine::comfort`])
/// (`cpu:`), and the WGSL expression of the same value from the kernel's
/// `Evaluation` `ev`, `roll_angle` and `aw_lin`, `aw_rot` (`gpu:`). A final
/// value names its state index (`state:`), which both backends read at
/// the end. A derived value is an expression of the other metrics `$m`
/// and the comfort k-factors `$k` (x, y, z, roll, pitch, yaw), computed
/// once from the decoded metrics on either backend.
macro_rules! metric_schema {
    (
        samples($s:ident, $phi:ident, $w:ident, $r:ident);
        derived_from($m:ident, $k:ident);
        rms { $($(#[doc = $rdoc:literal])* $rms:ident {
            unit: $runit:literal, label: $rlabel:literal, lower_is_better: $rlower:literal,
            tolerance: $rtol:expr, continuity: $rcont:expr,
            cpu: $rsample:expr, gpu: $rgpu:literal $(,)?
        })* }
        dose { $($(#[doc = $ddoc:literal])* $dose:ident {
            unit: $dunit:literal, label: $dlabel:literal, lower_is_better: $dlower:literal,
            tolerance: $dtol:expr, continuity: $dcont:expr,
            cpu: $dsample:expr, gpu: $dgpu:literal $(,)?
        })* }
        peak { $($(#[doc = $pdoc:literal])* $peak:ident {
            unit: $punit:literal, label: $plabel:literal, lower_is_better: $plower:literal,
            tolerance: $ptol:expr, continuity: $pcont:expr,
            cpu: $psample:expr, gpu: $pgpu:literal $(,)?
        })* }
        last { $($(#[doc = $ldoc:literal])* $last:ident {
            unit: $lunit:literal, label: $llabel:literal, lower_is_better: $llower:literal,
            tolerance: $ltol:expr, continuity: $lcont:expr,
            initial_speed_floor: $lfloor:expr, state: $lstate:expr $(,)?
        })* }
        derived { $($(#[doc = $xdoc:literal])* $derived:ident {
            unit: $xunit:literal, label: $xlabel:literal, lower_is_better: $xlower:literal,
            tolerance: $xtol:expr, continuity: $xcont:expr,
            value: $xvalue:expr $(,)?
        })* }
    ) => {
        /// The metrics of one simulation. Units: see each field.
        #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
        pub struct Metrics {
            $($(#[doc = $rdoc])* pub $rms: f64,)*
            $($(#[doc = $ddoc])* pub $dose: f64,)*
            $($(#[doc = $pdoc])* pub $peak: f64,)*
            $($(#[doc = $ldoc])* pub $last: f64,)*
            $($(#[doc = $xdoc])* pub $derived: f64,)*
        }

        /// Number of RMS metrics.
        pub(crate) const RMS_METRIC_COUNT: usize = [$(stringify!($rms)),*].len();
        /// Number of dose metrics.
        pub(crate) const DOSE_METRIC_COUNT: usize = [$(stringify!($dose)),*].len();
        /// Number of sums the accumulators keep: the RMS metrics' squares,
        /// then the doses' fourth powers.
        pub(crate) const SUM_METRIC_COUNT: usize = RMS_METRIC_COUNT + DOSE_METRIC_COUNT;
        /// Number of peak metrics.
        pub(crate) const PEAK_METRIC_COUNT: usize = [$(stringify!($peak)),*].len();
        /// Number of final values.
        pub(crate) const FINAL_METRIC_COUNT: usize = [$(stringify!($last)),*].len();
        /// Number of derived values.
        pub(crate) const DERIVED_METRIC_COUNT: usize = [$(stringify!($derived)),*].len();
        /// Number of metrics.
        pub const METRIC_COUNT: usize =
            SUM_METRIC_COUNT + PEAK_METRIC_COUNT + FINAL_METRIC_COUNT + DERIVED_METRIC_COUNT;

        /// Every metric in output order: the schema.
        pub const METRICS: [MetricSpec; METRIC_COUNT] = [
            $(MetricSpec {
                name: stringify!($rms), unit: $runit, label: $rlabel, kind: MetricKind::Rms,
                lower_is_better: $rlower, tolerance: $rtol, continuity: $rcont,
                initial_speed_floor: None,
            },)*
            $(MetricSpec {
                name: stringify!($dose), unit: $dunit, label: $dlabel, kind: MetricKind::Dose,
                lower_is_better: $dlower, tolerance: $dtol, continuity: $dcont,
                initial_speed_floor: None,
            },)*
            $(MetricSpec {
                name: stringify!($peak), unit: $punit, label: $plabel, kind: MetricKind::Peak,
                lower_is_better: $plower, tolerance: $ptol, continuity: $pcont,
                initial_speed_floor: None,
            },)*
            $(MetricSpec {
                name: stringify!($last), unit: $lunit, label: $llabel, kind: MetricKind::Final,
                lower_is_better: $llower, tolerance: $ltol, continuity: $lcont,
                initial_speed_floor: $lfloor,
            },)*
            $(MetricSpec {
                name: stringify!($derived), unit: $xunit, label: $xlabel, kind: MetricKind::Derived,
                lower_is_better: $xlower, tolerance: $xtol, continuity: $xcont,
                initial_speed_floor: None,
            },)*
        ];

        /// Metric names in output order, with units.
        pub const METRIC_NAMES: [(&str, &str); METRIC_COUNT] = [
            $((stringify!($rms), $runit),)*
            $((stringify!($dose), $dunit),)*
            $((stringify!($peak), $punit),)*
            $((stringify!($last), $lunit),)*
            $((stringify!($derived), $xunit),)*
        ];

        /// The WGSL expressions of the values the sums accumulate, in
        /// schema order: the RMS metrics' (squared), then the doses'
        /// (to the fourth power), of the kernel's `ev: Evaluation`,
        /// `roll_angle`, `aw_lin` and `aw_rot`.
        pub(crate) const GPU_SUM_SAMPLES: [&str; SUM_METRIC_COUNT] = [$($rgpu,)* $($dgpu,)*];
        /// The WGSL expressions of the values whose magnitudes the peaks track.
        pub(crate) const GPU_PEAK_SAMPLES: [&str; PEAK_METRIC_COUNT] = [$($pgpu),*];
        /// The state index each final value reads.
        pub(crate) const FINAL_STATES: [usize; FINAL_METRIC_COUNT] = [$($lstate),*];

        /// The values the sums accumulate at one sample (signals, roll
        /// angle φ, rad, the seat's weighted accelerations and the running
        /// RMS of a_wz, 0 where it is not taken).
        fn sum_samples($s: &Signals, $phi: f64, $w: &[f64; 6], $r: f64) -> [f64; SUM_METRIC_COUNT] {
            let _ = ($phi, $w, $r);
            [$($rsample,)* $($dsample,)*]
        }

        /// The values whose magnitudes the peak metrics track.
        fn peak_samples($s: &Signals, $phi: f64, $w: &[f64; 6], $r: f64) -> [f64; PEAK_METRIC_COUNT] {
            let _ = ($s, $w, $r);
            [$($psample),*]
        }

        impl Metrics {
            /// The metrics in [`METRIC_NAMES`] order.
            pub fn to_array(&self) -> [f64; METRIC_COUNT] {
                [$(self.$rms,)* $(self.$dose,)* $(self.$peak,)* $(self.$last,)* $(self.$derived,)*]
            }

            /// Metrics from values in [`METRIC_NAMES`] order.
            pub(crate) fn from_array(a: [f64; METRIC_COUNT]) -> Metrics {
                let [$($rms,)* $($dose,)* $($peak,)* $($last,)* $($derived,)*] = a;
                Metrics { $($rms,)* $($dose,)* $($peak,)* $($last,)* $($derived,)* }
            }

            /// Metrics from their parts: the finished sums (RMS values,
            /// then doses), peaks and final values; the derived values are
            /// computed from them with the comfort k-factors.
            pub(crate) fn from_parts(
                sums: [f64; SUM_METRIC_COUNT],
                peaks: [f64; PEAK_METRIC_COUNT],
                finals: [f64; FINAL_METRIC_COUNT],
                $k: &[f64; 6],
            ) -> Metrics {
                let [$($rms,)* $($dose,)*] = sums;
                let [$($peak),*] = peaks;
                let [$($last),*] = finals;
                let $m = Metrics { $($rms,)* $($dose,)* $($peak,)* $($last,)* $($derived: f64::NAN,)* };
                let _ = $k;
                Metrics { $($derived: $xvalue,)* ..$m }
            }
        }
    };
}

metric_schema! {
    samples(s, phi, w, r);
    derived_from(m, k);
    rms {
        /// RMS body vertical (heave) acceleration BA, m/s².
        body_acc_rms {
            unit: "m/s²", label: "Body acceleration RMS", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: s.heave_acc, gpu: "ev.body_acc.x",
        }
        /// RMS roll angular acceleration RA, rad/s².
        roll_acc_rms {
            unit: "rad/s²", label: "Roll acceleration RMS", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: s.roll_acc, gpu: "ev.body_acc.z",
        }
        /// RMS pitch angular acceleration PA, rad/s².
        pitch_acc_rms {
            unit: "rad/s²", label: "Pitch acceleration RMS", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: s.pitch_acc, gpu: "ev.body_acc.y",
        }
        /// RMS suspension working space of the front-left corner, m.
        sws_rms {
            unit: "m", label: "Suspension working space RMS, front left", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: s.sws[0], gpu: "ev.sws.x",
        }
        /// RMS dynamic tire load of the front-left wheel, kN.
        dtl_rms {
            unit: "kN", label: "Dynamic tire load RMS, front left", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: s.tire_dynamic[0] * 1e-3, gpu: "ev.tire_dynamic.x * 1e-3",
        }
        /// RMS suspension working space of the front-right corner, m.
        sws_rms_fr {
            unit: "m", label: "Suspension working space RMS, front right", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: s.sws[1], gpu: "ev.sws.y",
        }
        /// RMS suspension working space of the rear-left corner, m.
        sws_rms_rl {
            unit: "m", label: "Suspension working space RMS, rear left", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: s.sws[2], gpu: "ev.sws.z",
        }
        /// RMS suspension working space of the rear-right corner, m.
        sws_rms_rr {
            unit: "m", label: "Suspension working space RMS, rear right", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: s.sws[3], gpu: "ev.sws.w",
        }
        /// RMS dynamic tire load of the front-right wheel, kN.
        dtl_rms_fr {
            unit: "kN", label: "Dynamic tire load RMS, front right", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: s.tire_dynamic[1] * 1e-3, gpu: "ev.tire_dynamic.y * 1e-3",
        }
        /// RMS dynamic tire load of the rear-left wheel, kN.
        dtl_rms_rl {
            unit: "kN", label: "Dynamic tire load RMS, rear left", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: s.tire_dynamic[2] * 1e-3, gpu: "ev.tire_dynamic.z * 1e-3",
        }
        /// RMS dynamic tire load of the rear-right wheel, kN.
        dtl_rms_rr {
            unit: "kN", label: "Dynamic tire load RMS, rear right", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: s.tire_dynamic[3] * 1e-3, gpu: "ev.tire_dynamic.w * 1e-3",
        }
        /// ISO 2631-1 frequency-weighted RMS acceleration at the seat,
        /// fore-aft (x, Wd), m/s².
        aw_x {
            unit: "m/s²", label: "Seat weighted acceleration RMS, x (Wd)", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: w[0], gpu: "aw_lin.x",
        }
        /// Weighted RMS acceleration at the seat, lateral (y, Wd), m/s².
        aw_y {
            unit: "m/s²", label: "Seat weighted acceleration RMS, y (Wd)", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: w[1], gpu: "aw_lin.y",
        }
        /// Weighted RMS acceleration at the seat, vertical (z, Wk), m/s².
        aw_z {
            unit: "m/s²", label: "Seat weighted acceleration RMS, z (Wk)", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: w[2], gpu: "aw_lin.z",
        }
        /// Weighted RMS roll acceleration at the seat (We), rad/s².
        aw_roll {
            unit: "rad/s²", label: "Seat weighted roll acceleration RMS (We)", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: w[3], gpu: "aw_rot.x",
        }
        /// Weighted RMS pitch acceleration at the seat (We), rad/s².
        aw_pitch {
            unit: "rad/s²", label: "Seat weighted pitch acceleration RMS (We)", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: w[4], gpu: "aw_rot.y",
        }
        /// Weighted RMS yaw acceleration at the seat (We), rad/s².
        aw_yaw {
            unit: "rad/s²", label: "Seat weighted yaw acceleration RMS (We)", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: w[5], gpu: "aw_rot.z",
        }
    }
    dose {
        /// Vibration dose value of the seat's weighted vertical
        /// acceleration (Wk), m/s^1.75.
        vdv_z {
            unit: "m/s^1.75", label: "Seat vibration dose value, z (Wk)", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: w[2], gpu: "aw_lin.z",
        }
    }
    peak {
        /// Peak |LTR|, -.
        ltr_peak {
            unit: "-", label: "Peak load transfer ratio", lower_is_better: true,
            tolerance: PEAK_TOLERANCE, continuity: Some(1e-3),
            cpu: s.ltr, gpu: "ev.ltr",
        }
        /// Peak |φ|, rad.
        roll_angle_peak {
            unit: "rad", label: "Peak roll angle", lower_is_better: true,
            tolerance: PEAK_TOLERANCE, continuity: Some(1e-3),
            cpu: phi, gpu: "roll_angle",
        }
        /// Peak |φ̈|, rad/s².
        roll_acc_peak {
            unit: "rad/s²", label: "Peak roll acceleration", lower_is_better: true,
            tolerance: PEAK_TOLERANCE, continuity: Some(1e-3),
            cpu: s.roll_acc, gpu: "ev.body_acc.z",
        }
        /// Peak |a_wz| of the seat's weighted vertical acceleration, m/s².
        aw_z_peak {
            unit: "m/s²", label: "Seat weighted acceleration peak, z (Wk)", lower_is_better: true,
            tolerance: PEAK_TOLERANCE, continuity: Some(1e-3),
            cpu: w[2], gpu: "aw_lin.z",
        }
        /// Maximum transient vibration value of the seat's weighted
        /// vertical acceleration, the largest running RMS (τ = 1 s, linear
        /// integration, ISO 2631-1 §6.3.1), m/s².
        mtvv_z {
            unit: "m/s²", label: "Seat maximum transient vibration value, z (Wk)", lower_is_better: true,
            tolerance: PEAK_TOLERANCE, continuity: Some(1e-3),
            cpu: r, gpu: "aw_run",
        }
    }
    last {
        /// Longitudinal speed at the end, m/s.
        final_speed {
            unit: "m/s", label: "Final speed", lower_is_better: false,
            tolerance: RMS_TOLERANCE, continuity: None,
            initial_speed_floor: Some(0.01), state: U,
        }
    }
    derived {
        /// ISO 2631-1 point vibration total value at the seat,
        /// a_v = (Σ k_i² a_w,i²)^½ with the configured k-factors, m/s².
        av {
            unit: "m/s²", label: "Seat vibration total value", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            value: (k[0] * k[0] * m.aw_x * m.aw_x
                + k[1] * k[1] * m.aw_y * m.aw_y
                + k[2] * k[2] * m.aw_z * m.aw_z
                + k[3] * k[3] * m.aw_roll * m.aw_roll
                + k[4] * k[4] * m.aw_pitch * m.aw_pitch
                + k[5] * k[5] * m.aw_yaw * m.aw_yaw)
                .sqrt(),
        }
        /// RMS suspension working space of the front-left corner (the
        /// same value as `sws_rms`, under its corner's name), m.
        sws_rms_fl {
            unit: "m", label: "Suspension working space RMS, front left", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            value: m.sws_rms,
        }
        /// The largest of the four corners' working-space RMS values, m.
        sws_rms_max {
            unit: "m", label: "Suspension working space RMS, worst corner", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            value: m.sws_rms.max(m.sws_rms_fr).max(m.sws_rms_rl).max(m.sws_rms_rr),
        }
        /// RMS dynamic tire load of the front-left wheel (the same value as
        /// `dtl_rms`, under its corner's name), kN.
        dtl_rms_fl {
            unit: "kN", label: "Dynamic tire load RMS, front left", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            value: m.dtl_rms,
        }
        /// The largest of the four wheels' dynamic tire load RMS values, kN.
        dtl_rms_max {
            unit: "kN", label: "Dynamic tire load RMS, worst wheel", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            value: m.dtl_rms.max(m.dtl_rms_fr).max(m.dtl_rms_rl).max(m.dtl_rms_rr),
        }
        /// Crest factor of the seat's weighted vertical acceleration,
        /// peak |a_wz| / a_wz, -.
        crest_z {
            unit: "-", label: "Seat crest factor, z (Wk)", lower_is_better: true,
            tolerance: PEAK_TOLERANCE, continuity: Some(1e-3),
            value: m.aw_z_peak / m.aw_z,
        }
    }
}

impl Metrics {
    /// All metrics NaN (a lane that could not be evaluated).
    pub(crate) fn nan() -> Metrics {
        Metrics::from_array([f64::NAN; METRIC_COUNT])
    }

    /// Value by name.
    pub fn get(&self, name: &str) -> Option<f64> {
        METRIC_NAMES
            .iter()
            .position(|(n, _)| *n == name)
            .map(|i| self.to_array()[i])
    }

    /// The metrics as a JSON object keyed by metric name (null where a
    /// value is not finite).
    pub fn to_json(self) -> serde_json::Value {
        let mut map = serde_json::Map::new();
        for ((name, _), v) in METRIC_NAMES.iter().zip(self.to_array()) {
            map.insert(name.to_string(), crate::json::json_number(v));
        }
        serde_json::Value::Object(map)
    }
}

/// The schema's entry of a metric name.
pub fn metric(name: &str) -> Option<&'static MetricSpec> {
    METRICS.iter().find(|m| m.name == name)
}

/// "Body acceleration RMS (m/s²)" for `body_acc_rms`; the name itself
/// for anything else.
pub(crate) fn metric_label(name: &str) -> String {
    metric(name).map_or_else(|| name.to_string(), MetricSpec::label_with_unit)
}

/// Running sums (of squares, then of fourth powers) and peaks, in schema
/// order.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct MetricAccumulator {
    count: u64,
    sums: [f64; SUM_METRIC_COUNT],
    peaks: [f64; PEAK_METRIC_COUNT],
}

impl MetricAccumulator {
    /// Adds one sample: the signals, the roll angle (rad), the seat's
    /// weighted accelerations and the running RMS of a_wz at the sample
    /// (0 where it is not taken).
    pub(crate) fn add(&mut self, s: &Signals, roll_angle: f64, weighted: &[f64; 6], running: f64) {
        self.count += 1;
        for (k, (sum, x)) in self
            .sums
            .iter_mut()
            .zip(sum_samples(s, roll_angle, weighted, running))
            .enumerate()
        {
            let x2 = x * x;
            *sum += if k < RMS_METRIC_COUNT { x2 } else { x2 * x2 };
        }
        for (peak, x) in self
            .peaks
            .iter_mut()
            .zip(peak_samples(s, roll_angle, weighted, running))
        {
            *peak = peak.max(x.abs());
        }
    }

    /// The metrics, with the final values read from the last state; `dt`
    /// (s) is the samples' spacing and `k` the comfort k-factors.
    pub(crate) fn finish(&self, last: &State, dt: f64, k: &[f64; 6]) -> Metrics {
        Metrics::from_parts(
            finish_sums(self.sums, self.count as f64, dt),
            self.peaks,
            FINAL_STATES.map(|i| last[i]),
            k,
        )
    }
}

/// The RMS values and doses of their sums over `n` samples `dt` s apart:
/// sqrt(Σ x² / n) and (Σ x⁴ dt)^¼. One function for both backends.
pub(crate) fn finish_sums(
    sums: [f64; SUM_METRIC_COUNT],
    n: f64,
    dt: f64,
) -> [f64; SUM_METRIC_COUNT] {
    let n = n.max(1.0);
    std::array::from_fn(|k| {
        if k < RMS_METRIC_COUNT {
            (sums[k] / n).sqrt()
        } else {
            (sums[k] * dt).powf(0.25)
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_schema_lists_each_metric_once_in_kind_order() {
        let names: std::collections::BTreeSet<&str> = METRICS.iter().map(|m| m.name).collect();
        assert_eq!(names.len(), METRIC_COUNT, "metric names are unique");
        let kinds: Vec<MetricKind> = METRICS.iter().map(|m| m.kind).collect();
        let mut sorted = kinds.clone();
        sorted.sort_by_key(|k| *k as u8);
        assert_eq!(kinds, sorted, "RMS, doses, peaks, final and derived values");
        for (m, (name, unit)) in METRICS.iter().zip(METRIC_NAMES) {
            assert_eq!((m.name, m.unit), (name, unit));
            assert!(!m.label.is_empty() && m.tolerance > 0.0, "{}", m.name);
            assert_eq!(metric(m.name), Some(m));
        }
        assert_eq!(metric("no_such_metric"), None);
        assert_eq!(
            metric_label("dtl_rms"),
            "Dynamic tire load RMS, front left (kN)"
        );
        assert_eq!(metric_label("no_such_metric"), "no_such_metric");
    }

    #[test]
    fn the_accumulator_gives_the_rms_doses_peaks_final_and_derived_values_of_known_samples() {
        // Heave acceleration 3 then 4 m/s²: RMS sqrt((9 + 16)/2); LTR −0.7
        // then 0.5: peak 0.7; roll angle 0.02 then −0.05 rad: peak 0.05;
        // dynamic tire load 2 000 then −2 000 N: RMS 2 kN. The seat's
        // weighted z 1 then −2 m/s² 0.5 s apart: a_wz sqrt(5/2), VDV
        // ((1 + 16) 0.5)^¼, peak 2, crest 2/a_wz; weighted x 2 then 2: a_v
        // with k = (1, 1, 1, 0, 0, 0) is sqrt(4 + 5/2); running RMS 0.8
        // then none: MTVV 0.8.
        let mut acc = MetricAccumulator::default();
        for (heave, ltr, phi, dtl, wz, run) in [
            (3.0, -0.7, 0.02, 2000.0, 1.0, 0.8),
            (4.0, 0.5, -0.05, -2000.0, -2.0, 0.0),
        ] {
            let s = Signals {
                heave_acc: heave,
                ltr,
                tire_dynamic: [dtl, 0.0, 0.0, -3.0 * dtl],
                sws: [0.01, 0.03, 0.0, 0.0],
                ..Signals::default()
            };
            acc.add(&s, phi, &[2.0, 0.0, wz, 9.0, 0.0, 0.0], run);
        }
        let mut last: State = [0.0; crate::engine::state::N_STATE];
        last[U] = 12.5;
        let m = acc.finish(&last, 0.5, &[1.0, 1.0, 1.0, 0.0, 0.0, 0.0]);
        assert!((m.body_acc_rms - 12.5f64.sqrt()).abs() < 1e-15);
        assert!((m.dtl_rms - 2.0).abs() < 1e-15);
        assert_eq!(
            (m.ltr_peak, m.roll_angle_peak, m.roll_acc_peak),
            (0.7, 0.05, 0.0)
        );
        assert_eq!((m.roll_acc_rms, m.final_speed), (0.0, 12.5));
        assert!((m.aw_z - 2.5f64.sqrt()).abs() < 1e-15 && m.aw_roll == 9.0);
        assert!((m.vdv_z - 8.5f64.powf(0.25)).abs() < 1e-15);
        assert!((m.crest_z - 2.0 / 2.5f64.sqrt()).abs() < 1e-15);
        assert_eq!(m.mtvv_z, 0.8);
        assert!((m.av - 6.5f64.sqrt()).abs() < 1e-15, "{}", m.av);
        // Every corner, and the worst: the rear right's 6 kN, the front
        // right's 3 cm.
        assert_eq!((m.sws_rms_fl, m.dtl_rms_fl), (m.sws_rms, m.dtl_rms));
        assert!((m.dtl_rms_rr - 6.0).abs() < 1e-12 && m.dtl_rms_max == m.dtl_rms_rr);
        assert!((m.sws_rms_max - 0.03).abs() < 1e-15 && m.sws_rms_max == m.sws_rms_fr);
        assert_eq!(Metrics::from_array(m.to_array()), m);
    }
}
