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
    /// Largest |x_k|.
    Peak,
    /// A state's value at the end of the run.
    Final,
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
/// metrics come first, then peaks (of |sample|), then final values; the
/// GPU record keeps its sums and peaks in the same order.
///
/// Each RMS or peak entry names the f64 value it samples from the CPU's
/// `Signals` `$s` and roll angle `$phi` (rad) (`cpu:`), and the WGSL
/// expression of the same value from the kernel's `Evaluation` `ev` and
/// `roll_angle` (`gpu:`). A final value names its state index (`state:`),
/// which both backends read at the end.
macro_rules! metric_schema {
    (
        samples($s:ident, $phi:ident);
        rms { $($(#[doc = $rdoc:literal])* $rms:ident {
            unit: $runit:literal, label: $rlabel:literal, lower_is_better: $rlower:literal,
            tolerance: $rtol:expr, continuity: $rcont:expr,
            cpu: $rsample:expr, gpu: $rgpu:literal $(,)?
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
    ) => {
        /// The metrics of one simulation. Units: see each field.
        #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
        pub struct Metrics {
            $($(#[doc = $rdoc])* pub $rms: f64,)*
            $($(#[doc = $pdoc])* pub $peak: f64,)*
            $($(#[doc = $ldoc])* pub $last: f64,)*
        }

        /// Number of RMS metrics.
        pub(crate) const RMS_METRIC_COUNT: usize = [$(stringify!($rms)),*].len();
        /// Number of peak metrics.
        pub(crate) const PEAK_METRIC_COUNT: usize = [$(stringify!($peak)),*].len();
        /// Number of final values.
        pub(crate) const FINAL_METRIC_COUNT: usize = [$(stringify!($last)),*].len();
        /// Number of metrics.
        pub const METRIC_COUNT: usize = RMS_METRIC_COUNT + PEAK_METRIC_COUNT + FINAL_METRIC_COUNT;

        /// Every metric in output order: the schema.
        pub const METRICS: [MetricSpec; METRIC_COUNT] = [
            $(MetricSpec {
                name: stringify!($rms), unit: $runit, label: $rlabel, kind: MetricKind::Rms,
                lower_is_better: $rlower, tolerance: $rtol, continuity: $rcont,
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
        ];

        /// Metric names in output order, with units.
        pub const METRIC_NAMES: [(&str, &str); METRIC_COUNT] = [
            $((stringify!($rms), $runit),)*
            $((stringify!($peak), $punit),)*
            $((stringify!($last), $lunit),)*
        ];

        /// The WGSL expressions of the values the RMS metrics square, in
        /// schema order (of the kernel's `ev: Evaluation` and `roll_angle`).
        pub(crate) const GPU_RMS_SAMPLES: [&str; RMS_METRIC_COUNT] = [$($rgpu),*];
        /// The WGSL expressions of the values whose magnitudes the peaks track.
        pub(crate) const GPU_PEAK_SAMPLES: [&str; PEAK_METRIC_COUNT] = [$($pgpu),*];
        /// The state index each final value reads.
        pub(crate) const FINAL_STATES: [usize; FINAL_METRIC_COUNT] = [$($lstate),*];

        /// The values whose squares the RMS metrics average, at one sample
        /// (signals and roll angle φ, rad).
        fn rms_samples($s: &Signals, $phi: f64) -> [f64; RMS_METRIC_COUNT] {
            let _ = $phi;
            [$($rsample),*]
        }

        /// The values whose magnitudes the peak metrics track.
        fn peak_samples($s: &Signals, $phi: f64) -> [f64; PEAK_METRIC_COUNT] {
            let _ = $s;
            [$($psample),*]
        }

        impl Metrics {
            /// The metrics in [`METRIC_NAMES`] order.
            pub fn to_array(&self) -> [f64; METRIC_COUNT] {
                [$(self.$rms,)* $(self.$peak,)* $(self.$last,)*]
            }

            /// Metrics from values in [`METRIC_NAMES`] order.
            pub(crate) fn from_array(a: [f64; METRIC_COUNT]) -> Metrics {
                let [$($rms,)* $($peak,)* $($last,)*] = a;
                Metrics { $($rms,)* $($peak,)* $($last,)* }
            }

            /// Metrics from their parts: RMS values, peaks and final values.
            pub(crate) fn from_parts(
                rms: [f64; RMS_METRIC_COUNT],
                peaks: [f64; PEAK_METRIC_COUNT],
                finals: [f64; FINAL_METRIC_COUNT],
            ) -> Metrics {
                let [$($rms),*] = rms;
                let [$($peak),*] = peaks;
                let [$($last),*] = finals;
                Metrics { $($rms,)* $($peak,)* $($last,)* }
            }
        }
    };
}

metric_schema! {
    samples(s, phi);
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
            cpu: s.sws[0], gpu: "ev.sws_fl",
        }
        /// RMS dynamic tire load of the front-left wheel, kN.
        dtl_rms {
            unit: "kN", label: "Dynamic tire load RMS, front left", lower_is_better: true,
            tolerance: RMS_TOLERANCE, continuity: Some(1e-4),
            cpu: s.tire_dynamic[0] * 1e-3, gpu: "ev.tire_dynamic_fl * 1e-3",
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
    }
    last {
        /// Longitudinal speed at the end, m/s.
        final_speed {
            unit: "m/s", label: "Final speed", lower_is_better: false,
            tolerance: RMS_TOLERANCE, continuity: None,
            initial_speed_floor: Some(0.01), state: U,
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

/// Running sums of squares and peaks, in schema order.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct MetricAccumulator {
    count: u64,
    sums: [f64; RMS_METRIC_COUNT],
    peaks: [f64; PEAK_METRIC_COUNT],
}

impl MetricAccumulator {
    pub(crate) fn add(&mut self, s: &Signals, roll_angle: f64) {
        self.count += 1;
        for (sum, x) in self.sums.iter_mut().zip(rms_samples(s, roll_angle)) {
            *sum += x * x;
        }
        for (peak, x) in self.peaks.iter_mut().zip(peak_samples(s, roll_angle)) {
            *peak = peak.max(x.abs());
        }
    }

    /// The metrics, with the final values read from the last state.
    pub(crate) fn finish(&self, last: &State) -> Metrics {
        let n = self.count.max(1) as f64;
        Metrics::from_parts(
            self.sums.map(|x| (x / n).sqrt()),
            self.peaks,
            FINAL_STATES.map(|i| last[i]),
        )
    }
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
        assert_eq!(kinds, sorted, "RMS, then peaks, then final values");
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
    fn the_accumulator_gives_the_rms_peaks_and_final_values_of_known_samples() {
        // Heave acceleration 3 then 4 m/s²: RMS sqrt((9 + 16)/2); LTR −0.7
        // then 0.5: peak 0.7; roll angle 0.02 then −0.05 rad: peak 0.05;
        // dynamic tire load 2 000 then −2 000 N: RMS 2 kN.
        let mut acc = MetricAccumulator::default();
        for (heave, ltr, phi, dtl) in [(3.0, -0.7, 0.02, 2000.0), (4.0, 0.5, -0.05, -2000.0)] {
            let s = Signals {
                heave_acc: heave,
                ltr,
                tire_dynamic: [dtl, 0.0, 0.0, 0.0],
                ..Signals::default()
            };
            acc.add(&s, phi);
        }
        let mut last: State = [0.0; crate::engine::state::N_STATE];
        last[U] = 12.5;
        let m = acc.finish(&last);
        assert!((m.body_acc_rms - 12.5f64.sqrt()).abs() < 1e-15);
        assert!((m.dtl_rms - 2.0).abs() < 1e-15);
        assert_eq!(
            (m.ltr_peak, m.roll_angle_peak, m.roll_acc_peak),
            (0.7, 0.05, 0.0)
        );
        assert_eq!((m.roll_acc_rms, m.final_speed), (0.0, 12.5));
        assert_eq!(Metrics::from_array(m.to_array()), m);
    }
}
