//! The study's results as the rows of its tables: each comparison paired
//! over the roads and judged against the paper's claim. The report prints
//! and writes these rows; nothing here formats.

use crate::engine::metrics::METRIC_NAMES;

use super::paper::{self, Optimum};
use super::{Liu2023Results, Paired, PerRoad, Setup, SetupRuns, PSD_SIGNALS};

/// How isdlab's paired change stands to the paper's claim.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Verdict {
    /// The same direction, with 95 % confidence.
    Reproduces,
    /// The opposite direction, with 95 % confidence.
    Contradicts,
    /// The 95 % interval of the change holds zero.
    Unresolved,
}

impl Verdict {
    /// From the claimed direction (−1 lower, +1 higher) and isdlab's
    /// ([`Paired::direction`]).
    pub(crate) fn of(claimed: i8, found: i8) -> Verdict {
        if found == 0 || claimed == 0 {
            Verdict::Unresolved
        } else if found == claimed {
            Verdict::Reproduces
        } else {
            Verdict::Contradicts
        }
    }

    pub(crate) fn name(&self) -> &'static str {
        match self {
            Verdict::Reproduces => "reproduces",
            Verdict::Contradicts => "contradicts",
            Verdict::Unresolved => "unresolved",
        }
    }
}

/// A metric's position in `METRIC_NAMES`.
fn metric_index(name: &str) -> Option<usize> {
    METRIC_NAMES.iter().position(|(n, _)| *n == name)
}

/// One metric over the roads (NaN for an unknown name).
fn column(per_road: &PerRoad, name: &str) -> Vec<f64> {
    match metric_index(name) {
        Some(k) => per_road.iter().map(|m| m[k]).collect(),
        None => vec![f64::NAN; per_road.len()],
    }
}

/// The paired comparison of candidate `i` (1-based; 0 is passive) with
/// passive in `runs`, for one metric.
fn paired(runs: &[PerRoad], i: usize, name: &str) -> Paired {
    Paired::of(&column(&runs[0], name), &column(&runs[i], name))
}

/// The sign of a claimed change in % (−1 lower, +1 higher, 0 none).
fn sign(change_pct: f64) -> i8 {
    if change_pct < 0.0 {
        -1
    } else if change_pct > 0.0 {
        1
    } else {
        0
    }
}

/// One row of Table 4 on one set-up.
#[derive(Clone, Debug)]
pub(crate) struct Table4Row {
    pub setup: Setup,
    pub network: String,
    /// Index into [`paper::METRICS`].
    pub metric: usize,
    /// The paper's Table 4 RMS and its printed change in %.
    pub paper: Option<(f64, f64)>,
    /// Step-steer-brake, against passive.
    pub isdlab: Paired,
    pub verdict: Option<Verdict>,
}

/// One row of the quarter-car comparison: a metric the quarter-car has.
#[derive(Clone, Debug)]
pub(crate) struct QuarterCarRow {
    pub setup: Setup,
    pub network: String,
    /// Index into [`paper::METRICS`] (BA, SWS or DTL).
    pub metric: usize,
    /// The paper's printed change in %.
    pub paper_change_pct: Option<f64>,
    /// Passive and the network at the front and at the rear corner.
    pub front: (f64, f64),
    pub rear: (f64, f64),
    /// The 14-DOF model on a straight run and in the step-steer-brake.
    pub straight: Paired,
    pub step: Paired,
}

impl QuarterCarRow {
    /// The quarter-car's change in % at the front (`front`) or rear corner.
    pub(crate) fn change_pct(&self, front: bool) -> f64 {
        let (p, n) = if front { self.front } else { self.rear };
        100.0 * (n - p) / p
    }

    /// Whether the quarter-car and the 14-DOF straight run change the
    /// metric the same way: at the corner the metric belongs to (both
    /// corners for BA), with the 14-DOF change resolved at 95 %.
    pub(crate) fn models_agree(&self) -> bool {
        let found = self.straight.direction();
        let qc = |front: bool| sign(self.change_pct(front));
        found != 0 && qc(true) == found && (self.metric != 0 || qc(false) == found)
    }
}

/// One row of the fishhook-brake table.
#[derive(Clone, Debug)]
pub(crate) struct FishhookRow {
    pub setup: Setup,
    pub network: String,
    /// The metric's name in `METRIC_NAMES`, a short label and its unit.
    pub metric: (&'static str, &'static str, &'static str),
    pub isdlab: Paired,
    /// Against the paper's claim that the network lowers it.
    pub verdict: Verdict,
}

/// The three quantities the paper reports for its fishhook.
pub(crate) const FISHHOOK_METRICS: [(&str, &str, &str); 3] = [
    ("roll_acc_peak", "peak roll acc.", "rad/s²"),
    ("ltr_peak", "peak LTR", "-"),
    ("pitch_acc_rms", "PA", "rad/s²"),
];

/// One row of the spectra table.
#[derive(Clone, Debug)]
pub(crate) struct SpectrumRow {
    pub setup: Setup,
    pub network: String,
    /// Index into `PSD_SIGNALS`.
    pub signal: usize,
    /// Power in the 0.4–4 Hz band, against passive.
    pub band: Paired,
    /// The PSD at 1 Hz, against passive.
    pub at_point: Paired,
    /// Against the paper's claim that the network lowers both.
    pub band_verdict: Verdict,
    pub point_verdict: Verdict,
}

impl Liu2023Results {
    /// (set-up runs, candidate index from 1, its name, its paper values).
    fn candidates(&self) -> Vec<(&SetupRuns, usize, String, Option<Optimum>)> {
        let mut out = Vec::new();
        for runs in &self.setups {
            for (k, c) in self.spec.candidates.iter().enumerate() {
                out.push((runs, k + 1, c.name().to_string(), c.paper));
            }
        }
        out
    }

    /// Table 4: every candidate's five RMS metrics against passive.
    pub(crate) fn table4(&self) -> Vec<Table4Row> {
        let mut rows = Vec::new();
        for (runs, i, network, optimum) in self.candidates() {
            for (m, (name, _, _)) in paper::METRICS.iter().enumerate() {
                let isdlab = paired(&runs.step, i, name);
                let paper = optimum.map(|o| (o.rms[m], o.printed_change_pct(m)));
                rows.push(Table4Row {
                    setup: runs.setup,
                    network: network.clone(),
                    metric: m,
                    paper,
                    isdlab,
                    verdict: paper.map(|(_, c)| Verdict::of(sign(c), isdlab.direction())),
                });
            }
        }
        rows
    }

    /// The quarter-car of each corner beside the 14-DOF model's straight
    /// run and step-steer-brake: BA, SWS and DTL.
    pub(crate) fn quarter_car(&self) -> Vec<QuarterCarRow> {
        let mut rows = Vec::new();
        for (runs, i, network, optimum) in self.candidates() {
            for m in [0, 3, 4] {
                let name = paper::METRICS[m].0;
                let qc = |corner: usize| {
                    let pick = |q: &crate::studies::quarter_car::QuarterCarRms| match m {
                        0 => q.body_acc,
                        3 => q.sws,
                        _ => q.dtl_kn,
                    };
                    (
                        pick(&runs.quarter_car[0][corner]),
                        pick(&runs.quarter_car[i][corner]),
                    )
                };
                rows.push(QuarterCarRow {
                    setup: runs.setup,
                    network: network.clone(),
                    metric: m,
                    paper_change_pct: optimum.map(|o| o.printed_change_pct(m)),
                    front: qc(0),
                    rear: qc(1),
                    straight: paired(&runs.straight, i, name),
                    step: paired(&runs.step, i, name),
                });
            }
        }
        rows
    }

    /// The fishhook-brake: peak roll acceleration, peak LTR and RMS pitch
    /// acceleration against passive.
    pub(crate) fn fishhook(&self) -> Vec<FishhookRow> {
        let mut rows = Vec::new();
        for (runs, i, network, _) in self.candidates() {
            for metric in FISHHOOK_METRICS {
                let isdlab = paired(&runs.fishhook, i, metric.0);
                rows.push(FishhookRow {
                    setup: runs.setup,
                    network: network.clone(),
                    metric,
                    isdlab,
                    verdict: Verdict::of(-1, isdlab.direction()),
                });
            }
        }
        rows
    }

    /// The band power over 0.4–4 Hz and the PSD at 1 Hz of the three
    /// accelerations against passive.
    pub(crate) fn spectra(&self) -> Vec<SpectrumRow> {
        let mut rows = Vec::new();
        for (runs, i, network, _) in self.candidates() {
            for signal in 0..PSD_SIGNALS.len() {
                let (p, n) = (&runs.spectra[0], &runs.spectra[i]);
                let band = Paired::of(&p.band_power[signal], &n.band_power[signal]);
                let at_point = Paired::of(&p.at_point[signal], &n.at_point[signal]);
                rows.push(SpectrumRow {
                    setup: runs.setup,
                    network: network.clone(),
                    signal,
                    band,
                    at_point,
                    band_verdict: Verdict::of(-1, band.direction()),
                    point_verdict: Verdict::of(-1, at_point.direction()),
                });
            }
        }
        rows
    }
}
