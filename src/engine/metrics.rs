//! Per-lane metrics (docs/model.md §7), accumulated sample by sample.
//!
//! Samples are taken at every step boundary t_k = k·dt, k = k_0..N (both
//! ends included; k_0 = 0 unless `metrics.start_s` moves the window's
//! start, see [`crate::config::MetricsSpec::first_sample`]); an RMS is
//! sqrt(Σ x_k² / (N + 1 − k_0)).

use serde::{Deserialize, Serialize};

use crate::engine::dynamics::Signals;

/// Declares [`Metrics`], [`METRIC_NAMES`] and the array conversions from
/// one list: the metric schema is written once.
macro_rules! metric_schema {
    ($($(#[doc = $doc:literal])* $field:ident: $unit:literal,)*) => {
        /// The metrics of one simulation. Units: see each field.
        #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
        pub struct Metrics {
            $($(#[doc = $doc])* pub $field: f64,)*
        }

        /// Number of metrics.
        pub const METRIC_COUNT: usize = [$(stringify!($field)),*].len();

        /// Metric names in output order, with units.
        pub const METRIC_NAMES: [(&str, &str); METRIC_COUNT] = [$((stringify!($field), $unit)),*];

        impl Metrics {
            /// The metrics in [`METRIC_NAMES`] order.
            pub fn to_array(&self) -> [f64; METRIC_COUNT] {
                [$(self.$field),*]
            }

            /// The metrics as a JSON object keyed by metric name (null
            /// where a value is not finite).
            pub fn to_json(&self) -> serde_json::Value {
                let mut map = serde_json::Map::new();
                $(map.insert(stringify!($field).to_string(), crate::json::json_number(self.$field));)*
                serde_json::Value::Object(map)
            }

            /// Metrics from values in [`METRIC_NAMES`] order.
            pub fn from_array(a: [f64; METRIC_COUNT]) -> Metrics {
                let [$($field),*] = a;
                Metrics { $($field),* }
            }
        }
    };
}

metric_schema! {
    /// RMS body vertical (heave) acceleration BA, m/s².
    body_acc_rms: "m/s²",
    /// RMS roll angular acceleration RA, rad/s².
    roll_acc_rms: "rad/s²",
    /// RMS pitch angular acceleration PA, rad/s².
    pitch_acc_rms: "rad/s²",
    /// RMS suspension working space of the front-left corner, m.
    sws_rms: "m",
    /// RMS dynamic tire load of the front-left wheel, kN.
    dtl_rms: "kN",
    /// Peak |LTR|, -.
    ltr_peak: "-",
    /// Peak |φ|, rad.
    roll_angle_peak: "rad",
    /// Peak |φ̈|, rad/s².
    roll_acc_peak: "rad/s²",
    /// Longitudinal speed at the end, m/s.
    final_speed: "m/s",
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

/// Running sums and peaks.
#[derive(Clone, Copy, Debug, Default)]
pub struct MetricAccumulator {
    count: u64,
    sum_body_acc2: f64,
    sum_roll_acc2: f64,
    sum_pitch_acc2: f64,
    sum_sws2: f64,
    sum_dtl2: f64,
    ltr_peak: f64,
    roll_angle_peak: f64,
    roll_acc_peak: f64,
}

impl MetricAccumulator {
    pub fn add(&mut self, s: &Signals, roll_angle: f64) {
        self.count += 1;
        self.sum_body_acc2 += s.heave_acc * s.heave_acc;
        self.sum_roll_acc2 += s.roll_acc * s.roll_acc;
        self.sum_pitch_acc2 += s.pitch_acc * s.pitch_acc;
        self.sum_sws2 += s.sws[0] * s.sws[0];
        let dtl_kn = s.tire_dynamic[0] * 1e-3;
        self.sum_dtl2 += dtl_kn * dtl_kn;
        self.ltr_peak = self.ltr_peak.max(s.ltr.abs());
        self.roll_angle_peak = self.roll_angle_peak.max(roll_angle.abs());
        self.roll_acc_peak = self.roll_acc_peak.max(s.roll_acc.abs());
    }

    pub fn finish(&self, final_speed: f64) -> Metrics {
        let n = self.count.max(1) as f64;
        Metrics {
            body_acc_rms: (self.sum_body_acc2 / n).sqrt(),
            roll_acc_rms: (self.sum_roll_acc2 / n).sqrt(),
            pitch_acc_rms: (self.sum_pitch_acc2 / n).sqrt(),
            sws_rms: (self.sum_sws2 / n).sqrt(),
            dtl_rms: (self.sum_dtl2 / n).sqrt(),
            ltr_peak: self.ltr_peak,
            roll_angle_peak: self.roll_angle_peak,
            roll_acc_peak: self.roll_acc_peak,
            final_speed,
        }
    }
}
