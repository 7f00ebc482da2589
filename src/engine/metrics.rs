//! Per-lane metrics (docs/model.md §7), accumulated sample by sample.
//!
//! Samples are taken at every step boundary t_k = k·dt, k = k_0..N (both
//! ends included; k_0 = 0 unless `metrics.start_s` moves the window's
//! start, see `crate::config::MetricsSpec::first_sample`); an RMS is
//! sqrt(Σ x_k² / (N + 1 − k_0)).

use serde::{Deserialize, Serialize};

use crate::engine::dynamics::Signals;

/// Declares [`Metrics`], [`METRIC_NAMES`], the array conversions and what
/// each metric samples, from one list: the metric schema is written once.
/// RMS metrics come first, then peaks (of |sample|), then the final value;
/// the GPU record keeps its sums and peaks in the same order.
macro_rules! metric_schema {
    (
        rms($s:ident, $phi:ident) { $($(#[doc = $rdoc:literal])* $rms:ident: $runit:literal = $rsample:expr,)* }
        peak { $($(#[doc = $pdoc:literal])* $peak:ident: $punit:literal = $psample:expr,)* }
        last { $(#[doc = $ldoc:literal])* $last:ident: $lunit:literal, }
    ) => {
        /// The metrics of one simulation. Units: see each field.
        #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
        pub struct Metrics {
            $($(#[doc = $rdoc])* pub $rms: f64,)*
            $($(#[doc = $pdoc])* pub $peak: f64,)*
            $(#[doc = $ldoc])* pub $last: f64,
        }

        /// Number of RMS metrics.
        pub(crate) const RMS_METRIC_COUNT: usize = [$(stringify!($rms)),*].len();
        /// Number of peak metrics.
        pub(crate) const PEAK_METRIC_COUNT: usize = [$(stringify!($peak)),*].len();
        /// Number of metrics.
        pub const METRIC_COUNT: usize = RMS_METRIC_COUNT + PEAK_METRIC_COUNT + 1;

        /// Metric names in output order, with units.
        pub const METRIC_NAMES: [(&str, &str); METRIC_COUNT] = [
            $((stringify!($rms), $runit),)*
            $((stringify!($peak), $punit),)*
            (stringify!($last), $lunit),
        ];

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
                [$(self.$rms,)* $(self.$peak,)* self.$last]
            }

            /// Metrics from values in [`METRIC_NAMES`] order.
            pub fn from_array(a: [f64; METRIC_COUNT]) -> Metrics {
                let [$($rms,)* $($peak,)* $last] = a;
                Metrics { $($rms,)* $($peak,)* $last }
            }

            /// Metrics from their parts: RMS values, peaks and the final value.
            pub(crate) fn from_parts(
                rms: [f64; RMS_METRIC_COUNT],
                peaks: [f64; PEAK_METRIC_COUNT],
                $last: f64,
            ) -> Metrics {
                let [$($rms),*] = rms;
                let [$($peak),*] = peaks;
                Metrics { $($rms,)* $($peak,)* $last }
            }

            /// The metrics as a JSON object keyed by metric name (null
            /// where a value is not finite).
            pub(crate) fn to_json(self) -> serde_json::Value {
                let mut map = serde_json::Map::new();
                for ((name, _), v) in METRIC_NAMES.iter().zip(self.to_array()) {
                    map.insert(name.to_string(), crate::json::json_number(v));
                }
                serde_json::Value::Object(map)
            }
        }
    };
}

metric_schema! {
    rms(s, phi) {
        /// RMS body vertical (heave) acceleration BA, m/s².
        body_acc_rms: "m/s²" = s.heave_acc,
        /// RMS roll angular acceleration RA, rad/s².
        roll_acc_rms: "rad/s²" = s.roll_acc,
        /// RMS pitch angular acceleration PA, rad/s².
        pitch_acc_rms: "rad/s²" = s.pitch_acc,
        /// RMS suspension working space of the front-left corner, m.
        sws_rms: "m" = s.sws[0],
        /// RMS dynamic tire load of the front-left wheel, kN.
        dtl_rms: "kN" = s.tire_dynamic[0] * 1e-3,
    }
    peak {
        /// Peak |LTR|, -.
        ltr_peak: "-" = s.ltr,
        /// Peak |φ|, rad.
        roll_angle_peak: "rad" = phi,
        /// Peak |φ̈|, rad/s².
        roll_acc_peak: "rad/s²" = s.roll_acc,
    }
    last {
        /// Longitudinal speed at the end, m/s.
        final_speed: "m/s",
    }
}

impl Metrics {
    /// All metrics NaN (a lane that could not be evaluated).
    pub fn nan() -> Metrics {
        Metrics::from_array([f64::NAN; METRIC_COUNT])
    }

    /// Value by name.
    pub fn get(&self, name: &str) -> Option<f64> {
        METRIC_NAMES
            .iter()
            .position(|(n, _)| *n == name)
            .map(|i| self.to_array()[i])
    }
}

/// Readable descriptions of the metrics, in [`METRIC_NAMES`] order
/// (without units).
pub(crate) const METRIC_LABELS: [&str; METRIC_COUNT] = [
    "Body acceleration RMS",
    "Roll acceleration RMS",
    "Pitch acceleration RMS",
    "Suspension working space RMS, front left",
    "Dynamic tire load RMS, front left",
    "Peak load transfer ratio",
    "Peak roll angle",
    "Peak roll acceleration",
    "Final speed",
];

/// "Body acceleration RMS (m/s²)" for `body_acc_rms`; the name itself
/// for anything else.
pub(crate) fn metric_label(name: &str) -> String {
    match METRIC_NAMES.iter().position(|(n, _)| *n == name) {
        Some(k) => format!("{} ({})", METRIC_LABELS[k], METRIC_NAMES[k].1),
        None => name.to_string(),
    }
}

/// Whether less of a metric is better: every metric but the final speed,
/// which says how far the car got, not how well it rode.
pub(crate) fn lower_is_better(name: &str) -> bool {
    name != "final_speed"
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

    pub(crate) fn finish(&self, final_speed: f64) -> Metrics {
        let n = self.count.max(1) as f64;
        Metrics::from_parts(self.sums.map(|x| (x / n).sqrt()), self.peaks, final_speed)
    }
}
