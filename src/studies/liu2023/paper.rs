//! The published values of Liu, Shi, Du, Yang and Zhu (2023), "Topological
//! Optimization of Vehicle ISD Suspension under Steering Braking Condition",
//! as printed: Table 2 (passive), Table 3 (each network's NSGA-II optimum)
//! and Table 4 (each optimum's RMS values and improvement over passive).
//! The paper's conditions: step-steer-brake at 20 m/s, 6° front-wheel
//! step, class-B road, passive = K ∥ c.

/// The five RMS metrics of the paper's Tables 2 and 4, in isdlab's metric
/// order (`body_acc_rms` … `dtl_rms`), with the paper's units.
pub(crate) const METRICS: [(&str, &str, &str); 5] = [
    ("body_acc_rms", "BA", "m/s²"),
    ("roll_acc_rms", "RA", "rad/s²"),
    ("pitch_acc_rms", "PA", "rad/s²"),
    ("sws_rms", "SWS", "m"),
    ("dtl_rms", "DTL", "kN"),
];

/// Table 2: the passive suspension's RMS values (m/s², rad/s², rad/s², m, kN).
pub(crate) const TABLE2_PASSIVE: [f64; 5] = [0.8684, 0.6338, 0.4885, 0.0395, 0.8771];

/// How far (percentage points) a printed improvement may lie from the one
/// its four-decimal RMS values imply and still agree with them: the
/// rounding of the values moves the SWS changes by up to 0.26 points.
pub(crate) const CONSISTENT_PCT: f64 = 0.3;

/// One network of Tables 3 and 4.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Optimum {
    /// The network (a preset name).
    pub network: &'static str,
    /// Table 3: its element values (N/m, N·s/m, kg) under isdlab's
    /// parameter names. The supporting springs K stay at the vehicle's
    /// (Table 1); L6 has no auxiliary spring ("/" in the table).
    pub values: &'static [(&'static str, f64)],
    /// Table 4: the RMS values with these elements, in [`METRICS`] order.
    pub rms: [f64; 5],
    /// Table 4: the improvement over passive as printed (a fraction;
    /// positive = lower than passive), in [`METRICS`] order.
    pub improvement: [f64; 5],
}

/// Tables 3 and 4 for L4, L5, L6 and L8.
pub(crate) const OPTIMA: [Optimum; 4] = [
    Optimum {
        network: "L4",
        values: &[
            ("kf", 11395.0),
            ("kr", 17269.0),
            ("cf", 2213.0),
            ("cr", 2895.0),
            ("bf", 376.0),
            ("br", 4514.0),
        ],
        rms: [0.6542, 0.5972, 0.3951, 0.0389, 0.7188],
        improvement: [0.2467, 0.1261, 0.1912, 0.0144, 0.1805],
    },
    Optimum {
        network: "L5",
        values: &[
            ("kf", 28708.0),
            ("kr", 8310.0),
            ("cf", 2860.0),
            ("cr", 3406.0),
            ("bf", 1023.0),
            ("br", 3484.0),
        ],
        rms: [0.6089, 0.6126, 0.3776, 0.0383, 0.8033],
        improvement: [0.2988, 0.1035, 0.1035, 0.0278, 0.0842],
    },
    Optimum {
        network: "L6",
        values: &[
            ("cf", 2815.0),
            ("cr", 3425.0),
            ("bf", 3168.0),
            ("br", 3614.0),
        ],
        rms: [0.6230, 0.6107, 0.4077, 0.0394, 0.7905],
        improvement: [0.2751, 0.1064, 0.1654, 0.0020, 0.0988],
    },
    Optimum {
        network: "L8",
        values: &[
            ("kf", 8583.0),
            ("kr", 16313.0),
            ("cf", 2971.0),
            ("cr", 2421.0),
            ("bf", 102.0),
            ("br", 2180.0),
        ],
        rms: [0.5604, 0.5859, 0.4567, 0.0368, 0.7465],
        improvement: [0.3547, 0.1426, 0.0652, 0.0692, 0.1490],
    },
];

impl Optimum {
    /// The paper's change against passive in % (negative = lower), as
    /// printed in Table 4.
    pub(crate) fn printed_change_pct(&self, metric: usize) -> f64 {
        -100.0 * self.improvement[metric]
    }

    /// The change in % that Table 4's RMS value implies against Table 2's
    /// passive value.
    pub(crate) fn implied_change_pct(&self, metric: usize) -> f64 {
        100.0 * (self.rms[metric] - TABLE2_PASSIVE[metric]) / TABLE2_PASSIVE[metric]
    }

    /// Whether the printed improvement agrees with the one its RMS value
    /// implies, to within [`CONSISTENT_PCT`].
    pub(crate) fn consistent(&self, metric: usize) -> bool {
        (self.implied_change_pct(metric) - self.printed_change_pct(metric)).abs() < CONSISTENT_PCT
    }

    /// The passive value against which the printed improvement was taken:
    /// rms / (1 − improvement).
    pub(crate) fn implied_passive(&self, metric: usize) -> f64 {
        self.rms[metric] / (1.0 - self.improvement[metric])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table4_improvements_match_its_rms_values_except_four_kinds() {
        // The printed improvements agree with (passive − rms)/passive to
        // within the printed digits (0.3 points), except RA throughout
        // (taken against a passive RA of 0.683, not Table 2's 0.634), L5's
        // PA (printed equal to its RA) and L6's BA (0.75 points off).
        for o in &OPTIMA {
            for m in 0..5 {
                let gap = (o.implied_change_pct(m) - o.printed_change_pct(m)).abs();
                let odd = m == 1 || (o.network, m) == ("L5", 2) || (o.network, m) == ("L6", 0);
                if odd {
                    assert!(gap > 0.5, "{} {m}: {gap}", o.network);
                } else {
                    assert!(gap < CONSISTENT_PCT, "{} {m}: {gap}", o.network);
                }
            }
            assert!((o.implied_passive(1) - 0.6834).abs() < 2e-4);
        }
    }
}
