//! The reproduction of Liu, Shi, Du, Yang and Zhu (2023): its Table 2
//! (passive), its Table 4 (the Table 3 optima of L4, L5, L6 and L8 against
//! passive), the same comparison through the linear quarter-car of each
//! corner, its fishhook-brake results and its 0.4–4 Hz claim, on isdlab's
//! defaults and on the study's own set-up (`configs/liu2023.toml`, built
//! into the library so that the study runs from the binary alone).
//!
//! Every comparison is paired: each suspension drives the same road seeds
//! (`first_seed` … `first_seed + seeds − 1`) as passive, so a network's
//! change is judged by the spread of its per-road differences. Lanes run
//! on the CPU reference backend (f64).
//!
//! `run` returns the data; `crate::report::liu2023` makes tables, files
//! and the plot of it.

pub(crate) mod paper;
pub(crate) mod tables;

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

use rayon::prelude::*;

use crate::config::{Config, SuspensionParams};
use crate::dsp::{welch_psd, Spectrum};
use crate::engine::cpu::{make_road, simulate_lane, step_count, LaneProgress, RunOptions};
use crate::engine::dynamics::ModelContext;
use crate::engine::metrics::METRIC_COUNT;
use crate::engine::{EngineError, Lane};
use crate::model::maneuver::ManeuverKind;
use crate::model::network::{resolve, NetworkError, Topology};
use crate::studies::montecarlo::Summary;
use crate::studies::quarter_car::{body_mode_hz, corner, strut_at, QuarterCarRms, StrutAt};
use crate::validate::ConfigError;

pub(crate) use paper::Optimum;
pub(crate) use tables::{Verdict, FISHHOOK_METRICS};

/// `configs/liu2023.toml`: the paper's conditions as far as it states them.
pub(crate) const LIU2023_TOML: &str = crate::config::BUILTIN_CONFIGS[0].toml;

/// The band of the paper's PSD claim, Hz (bins with lo ≤ f ≤ hi).
pub(crate) const PSD_BAND_HZ: (f64, f64) = (0.4, 4.0);
/// The frequency the paper singles out, Hz.
pub(crate) const PSD_POINT_HZ: f64 = 1.0;
/// The spectra kept for plots and files reach this frequency, Hz.
pub(crate) const PSD_MAX_HZ: f64 = 15.0;
/// The accelerations whose spectra the paper compares, in the order of
/// `TimeSeries::accelerations`: the time-series column, a short name and
/// the PSD's unit.
pub(crate) const PSD_SIGNALS: [(&str, &str, &str); 3] = [
    ("body_acc_mps2", "BA", "(m/s²)²/Hz"),
    ("roll_acc_radps2", "RA", "(rad/s²)²/Hz"),
    ("pitch_acc_radps2", "PA", "(rad/s²)²/Hz"),
];

/// The two set-ups every comparison runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Setup {
    /// isdlab's defaults (complete load transfer, a road in space).
    Defaults,
    /// `configs/liu2023.toml`.
    Liu2023,
}

impl Setup {
    pub(crate) const ALL: [Setup; 2] = [Setup::Defaults, Setup::Liu2023];

    /// A short name for files and JSON.
    pub(crate) fn name(&self) -> &'static str {
        match self {
            Setup::Defaults => "defaults",
            Setup::Liu2023 => "liu2023",
        }
    }

    /// How the report names it.
    pub(crate) fn label(&self) -> &'static str {
        match self {
            Setup::Defaults => "isdlab defaults",
            Setup::Liu2023 => "configs/liu2023.toml",
        }
    }

    /// Its configuration (step-steer-brake, passive).
    pub(crate) fn config(&self) -> Result<Config, ConfigError> {
        let cfg = match self {
            Setup::Defaults => Config::default(),
            Setup::Liu2023 => Config::from_toml_str(LIU2023_TOML)?,
        };
        cfg.validate()?;
        Ok(cfg)
    }
}

/// A suspension compared against passive: a network and the element
/// values that differ from the set-up's.
#[derive(Clone, Debug)]
pub struct Candidate {
    pub topology: Arc<Topology>,
    /// Parameter names (as `simulate --params` takes them) and values.
    pub values: Vec<(String, f64)>,
    /// The paper's Tables 3 and 4 for this network, where these are its
    /// Table 3 values.
    pub paper: Option<Optimum>,
}

impl Candidate {
    /// L4, L5, L6 and L8 with the paper's Table 3 values.
    pub(crate) fn table3() -> Result<Vec<Candidate>, EngineError> {
        paper::OPTIMA
            .iter()
            .map(|o| {
                Ok(Candidate {
                    topology: Arc::new(resolve(o.network).map_err(network_error(o.network))?),
                    values: o.values.iter().map(|(k, v)| (k.to_string(), *v)).collect(),
                    paper: Some(*o),
                })
            })
            .collect()
    }

    /// A network and its values, "TOPOLOGY:NAME=VALUE,…" (a preset or an
    /// expression; the values as `simulate --params` takes them, checked
    /// against their ranges). `field` names the input in errors.
    pub(crate) fn parse(text: &str, field: &str) -> Result<Candidate, EngineError> {
        let bad = |message: String| {
            EngineError::Config(ConfigError::Invalid {
                field: field.to_string(),
                message,
            })
        };
        let (topology, values) = text.split_once(':').unwrap_or((text, ""));
        let topology = topology.trim();
        let topology = Arc::new(resolve(topology).map_err(|e| bad(format!("'{topology}': {e}")))?);
        let mut candidate = Candidate {
            topology,
            values: Vec::new(),
            paper: None,
        };
        for part in values.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (name, value) = part
                .split_once('=')
                .ok_or_else(|| bad(format!("'{part}' is not NAME=VALUE")))?;
            let value: f64 = value.trim().parse().map_err(|_| {
                bad(format!(
                    "{} = '{}' is not a number",
                    name.trim(),
                    value.trim()
                ))
            })?;
            candidate.values.push((name.trim().to_string(), value));
        }
        // Names and ranges, as every set-up will apply them.
        candidate
            .params(&SuspensionParams::default())
            .map_err(|e| bad(e.to_string()))?;
        Ok(candidate)
    }

    /// The network's name.
    pub(crate) fn name(&self) -> &str {
        &self.topology.name
    }

    /// `base` with this candidate's values set.
    pub(crate) fn params(&self, base: &SuspensionParams) -> Result<SuspensionParams, ConfigError> {
        let mut p = *base;
        for (name, value) in &self.values {
            p.set(name, *value)?;
        }
        Ok(p)
    }

    /// "kf=11395, kr=17269, …".
    pub(crate) fn values_text(&self) -> String {
        let v: Vec<String> = self
            .values
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        v.join(", ")
    }
}

/// What to run.
#[derive(Clone, Debug)]
pub struct Liu2023Spec {
    /// Road seeds per comparison.
    pub seeds: usize,
    /// The first road seed.
    pub first_seed: u64,
    /// The suspensions compared against passive.
    pub candidates: Vec<Candidate>,
}

impl Liu2023Spec {
    /// The paper's comparison: 20 road seeds from 1, the Table 3 optima.
    pub(crate) fn paper() -> Result<Liu2023Spec, EngineError> {
        Ok(Liu2023Spec {
            seeds: 20,
            first_seed: 1,
            candidates: Candidate::table3()?,
        })
    }

    /// The road seeds.
    pub(crate) fn road_seeds(&self) -> Vec<u64> {
        (0..self.seeds as u64)
            .map(|k| self.first_seed.wrapping_add(k))
            .collect()
    }

    /// Lanes the study runs (for a progress bar): Table 2's extra rows
    /// and, on each set-up, passive and every candidate in three
    /// manoeuvres.
    pub fn lane_count(&self) -> usize {
        self.seeds * (TABLE2_EXTRA_ROWS + Setup::ALL.len() * 3 * (1 + self.candidates.len()))
    }
}

/// Table 2's rows that the comparisons do not already run.
const TABLE2_EXTRA_ROWS: usize = 4;

/// Per-road metrics of one suspension, in `METRIC_NAMES` order (NaN where
/// a lane diverged).
pub(crate) type PerRoad = Vec<[f64; METRIC_COUNT]>;

/// One metric of one suspension against passive on the same roads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Paired {
    pub passive: Summary,
    pub network: Summary,
    /// The per-road differences network − passive (roads where both are
    /// finite).
    pub difference: Summary,
}

impl Paired {
    /// From per-road values of passive and of the network (same order).
    pub(crate) fn of(passive: &[f64], network: &[f64]) -> Paired {
        let d = passive
            .iter()
            .zip(network)
            .filter(|(a, b)| a.is_finite() && b.is_finite())
            .map(|(a, b)| b - a);
        Paired {
            passive: Summary::of(passive.iter().copied()),
            network: Summary::of(network.iter().copied()),
            difference: Summary::of(d),
        }
    }

    /// The change of the mean in % of passive's mean (negative = lower).
    pub(crate) fn change_pct(&self) -> f64 {
        100.0 * self.difference.mean / self.passive.mean
    }

    /// The 95 % confidence interval of the paired difference's mean, in %
    /// of passive's mean.
    pub(crate) fn change_ci_pct(&self) -> (f64, f64) {
        let s = 100.0 / self.passive.mean;
        (self.difference.ci95_low * s, self.difference.ci95_high * s)
    }

    /// −1 when the network is lower with 95 % confidence, +1 when higher,
    /// 0 when the interval holds zero (or is undefined).
    pub(crate) fn direction(&self) -> i8 {
        let d = &self.difference;
        if d.ci95_high < 0.0 {
            -1
        } else if d.ci95_low > 0.0 {
            1
        } else {
            0
        }
    }
}

/// The spectra of one suspension over the roads.
#[derive(Clone, Debug, Default)]
pub struct Spectra {
    /// The mean over the roads of each acceleration's PSD
    /// (`PSD_SIGNALS` order), 0–`PSD_MAX_HZ`.
    pub mean: [Spectrum; 3],
    /// Per road: each acceleration's power in `PSD_BAND_HZ`, (unit)².
    pub band_power: [Vec<f64>; 3],
    /// Per road: each acceleration's PSD at `PSD_POINT_HZ`.
    pub at_point: [Vec<f64>; 3],
}

/// Passive and every candidate on one set-up.
#[derive(Clone, Debug)]
pub struct SetupRuns {
    pub setup: Setup,
    /// Index 0 passive, then the candidates in order: step-steer-brake.
    pub step: Vec<PerRoad>,
    /// The same in the fishhook-brake.
    pub fishhook: Vec<PerRoad>,
    /// The same on a straight run (no steer, no brake).
    pub straight: Vec<PerRoad>,
    /// The step-steer-brake's acceleration spectra.
    pub spectra: Vec<Spectra>,
    /// The linear quarter-car of the front and the rear corner.
    pub quarter_car: Vec<[QuarterCarRms; 2]>,
}

/// One row of Table 2: a variant of the set-ups and its passive per-road
/// metrics.
#[derive(Clone, Debug)]
pub struct Table2Row {
    pub label: String,
    pub per_road: PerRoad,
}

/// Everything the report shows.
#[derive(Clone, Debug)]
pub struct Liu2023Results {
    pub spec: Liu2023Spec,
    pub road_seeds: Vec<u64>,
    pub table2: Vec<Table2Row>,
    /// The quarter-car of the front corner with passive on the
    /// liu2023 road with isdlab's default 0.2 Hz cut-off, beside the
    /// study's own.
    pub quarter_car_default_cutoff: QuarterCarRms,
    /// The factor on G_d(n₀) that would give the paper's passive BA.
    pub roughness_factor: f64,
    pub setups: Vec<SetupRuns>,
    /// Passive's and each candidate's front and rear strut at that
    /// corner's body mode (its supporting spring on its sprung mass).
    pub struts: Vec<[StrutAt; 2]>,
}

impl Liu2023Results {
    /// The runs of one set-up.
    pub(crate) fn runs(&self, setup: Setup) -> Option<&SetupRuns> {
        self.setups.iter().find(|r| r.setup == setup)
    }
}

/// Counts lanes as they finish.
struct Counter {
    done: AtomicUsize,
    total: usize,
    progress: Option<LaneProgress>,
}

impl Counter {
    fn tick(&self) {
        let done = self.done.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(p) = &self.progress {
            p(done.min(self.total), self.total);
        }
    }
}

/// One lane's metrics and, when asked for, its acceleration spectra.
struct LaneOut {
    metrics: [f64; METRIC_COUNT],
    spectra: Option<[Spectrum; 3]>,
}

/// Runs every suspension of `suspensions` on every road of `seeds` under
/// `cfg`: per suspension, per road (in `seeds` order).
fn run_lanes(
    cfg: &Config,
    suspensions: &[(Arc<Topology>, SuspensionParams)],
    seeds: &[u64],
    with_spectra: bool,
    counter: &Counter,
) -> Result<Vec<Vec<LaneOut>>, EngineError> {
    cfg.validate()?;
    let ctx = ModelContext::new(cfg);
    let roads = seeds
        .par_iter()
        .map(|s| make_road(cfg, &ctx, *s))
        .collect::<Result<Vec<_>, _>>()?;
    let jobs: Vec<(usize, usize)> = (0..suspensions.len())
        .flat_map(|i| (0..seeds.len()).map(move |j| (i, j)))
        .collect();
    // The spectra need only the accelerations a time series keeps at every
    // step: its rows (every state and signal) are kept at the ends alone.
    let record_every = with_spectra.then(|| step_count(cfg).max(1));
    let outs = jobs
        .par_iter()
        .map(|&(i, j)| {
            let (topology, params) = &suspensions[i];
            let lane = Lane {
                topology: topology.clone(),
                params: *params,
                road_seed: seeds[j],
            };
            let (result, ts) = simulate_lane(
                cfg,
                &ctx,
                &lane,
                &roads[j],
                RunOptions {
                    record_every,
                    ..RunOptions::default()
                },
            )?;
            counter.tick();
            let spectra = ts.filter(|_| !result.diverged).map(|ts| {
                // The metrics' window, as the metrics take it.
                let window = ts
                    .accelerations
                    .get(ctx.metrics_first_sample..)
                    .unwrap_or(&[]);
                [0, 1, 2].map(|k| {
                    let x: Vec<f64> = window.iter().map(|a| a[k]).collect();
                    record_psd(&x, 1.0 / cfg.integrator.dt)
                })
            });
            Ok(LaneOut {
                metrics: result.metrics.to_array(),
                spectra,
            })
        })
        .collect::<Result<Vec<_>, EngineError>>()?;
    let mut it = outs.into_iter();
    Ok((0..suspensions.len())
        .map(|_| it.by_ref().take(seeds.len()).collect())
        .collect())
}

/// The PSD of a whole record: one Hann-windowed, detrended segment of an
/// even number of samples (4 000 at 1 ms over 4 s: bins every 0.25 Hz, one
/// at 1 Hz). The average over roads takes the place of Welch's average
/// over segments, which would coarsen the bins below the band's 0.4 Hz.
pub(crate) fn record_psd(x: &[f64], sample_rate: f64) -> Spectrum {
    let n = x.len() - x.len() % 2;
    welch_psd(&x[..n], sample_rate, n)
}

/// Σ PSD·Δf over the bins with lo ≤ f ≤ hi.
pub(crate) fn band_power(s: &Spectrum, lo: f64, hi: f64) -> f64 {
    if s.len() < 2 {
        return f64::NAN;
    }
    let df = s.freq[1] - s.freq[0];
    let tol = 1e-9 * df;
    s.freq
        .iter()
        .zip(&s.value)
        .filter(|(f, _)| **f >= lo - tol && **f <= hi + tol)
        .map(|(_, v)| v * df)
        .sum()
}

/// The PSD at `f`, linear between the neighbouring bins.
pub(crate) fn psd_at(s: &Spectrum, f: f64) -> f64 {
    let k = s.freq.partition_point(|x| *x < f);
    if k == 0 || k >= s.len() {
        return s
            .value
            .get(k.min(s.len().saturating_sub(1)))
            .copied()
            .unwrap_or(f64::NAN);
    }
    let (f0, f1) = (s.freq[k - 1], s.freq[k]);
    let w = (f - f0) / (f1 - f0);
    s.value[k - 1] * (1.0 - w) + s.value[k] * w
}

/// The spectra of one suspension from its lanes.
fn spectra_of(lanes: &[LaneOut]) -> Spectra {
    let mut out = Spectra::default();
    let mut count = 0usize;
    for lane in lanes {
        let Some(sp) = &lane.spectra else {
            for k in 0..3 {
                out.band_power[k].push(f64::NAN);
                out.at_point[k].push(f64::NAN);
            }
            continue;
        };
        count += 1;
        for (k, s) in sp.iter().enumerate() {
            out.band_power[k].push(band_power(s, PSD_BAND_HZ.0, PSD_BAND_HZ.1));
            out.at_point[k].push(psd_at(s, PSD_POINT_HZ));
            let keep = s.freq.partition_point(|f| *f <= PSD_MAX_HZ);
            let mean = &mut out.mean[k];
            if mean.freq.is_empty() {
                mean.freq = s.freq[..keep].to_vec();
                mean.value = vec![0.0; keep];
            }
            for (m, v) in mean.value.iter_mut().zip(&s.value[..keep]) {
                *m += v;
            }
        }
    }
    for m in &mut out.mean {
        m.value.iter_mut().for_each(|v| *v /= count.max(1) as f64);
    }
    out
}

/// Passive and every candidate with `cfg`'s values beneath theirs.
fn suspensions(
    passive: &Arc<Topology>,
    spec: &Liu2023Spec,
    cfg: &Config,
) -> Result<Vec<(Arc<Topology>, SuspensionParams)>, ConfigError> {
    let mut out = vec![(passive.clone(), cfg.suspension)];
    for c in &spec.candidates {
        out.push((c.topology.clone(), c.params(&cfg.suspension)?));
    }
    Ok(out)
}

/// A network error as the engine reports it, naming the topology.
fn network_error(topology: &str) -> impl Fn(NetworkError) -> EngineError + '_ {
    move |source| EngineError::Network {
        topology: topology.to_string(),
        source,
    }
}

/// Runs the study. `progress` is told (lanes done, lanes total).
pub(crate) fn run(
    spec: &Liu2023Spec,
    progress: Option<LaneProgress>,
) -> Result<Liu2023Results, EngineError> {
    let seeds = spec.road_seeds();
    let counter = Counter {
        done: AtomicUsize::new(0),
        total: spec.lane_count(),
        progress,
    };
    let passive = Arc::new(resolve("passive").map_err(network_error("passive"))?);
    let metrics_of = |outs: Vec<Vec<LaneOut>>| -> Vec<PerRoad> {
        outs.into_iter()
            .map(|lanes| lanes.into_iter().map(|l| l.metrics).collect())
            .collect()
    };
    let mut setups = Vec::new();
    for setup in [Setup::Defaults, Setup::Liu2023] {
        let cfg = setup.config()?;
        let suspensions = suspensions(&passive, spec, &cfg)?;
        let step_lanes = run_lanes(&cfg, &suspensions, &seeds, true, &counter)?;
        let spectra = step_lanes.iter().map(|l| spectra_of(l)).collect();
        let step = metrics_of(step_lanes);
        let mut fish = cfg.clone();
        fish.maneuver.kind = ManeuverKind::FishhookBrake;
        let fishhook = metrics_of(run_lanes(&fish, &suspensions, &seeds, false, &counter)?);
        let mut line = cfg.clone();
        line.maneuver.kind = ManeuverKind::Straight;
        let straight = metrics_of(run_lanes(&line, &suspensions, &seeds, false, &counter)?);
        let quarter_car = suspensions
            .iter()
            .map(|(t, p)| {
                let q = |front| corner(&cfg, t, p, front).map_err(network_error(&t.name));
                Ok([q(true)?, q(false)?])
            })
            .collect::<Result<Vec<_>, EngineError>>()?;
        setups.push(SetupRuns {
            setup,
            step,
            fishhook,
            straight,
            spectra,
            quarter_car,
        });
    }
    let (table2, roughness_factor, quarter_car_default_cutoff) =
        table2(&passive, &seeds, &setups[0], &setups[1], &counter)?;
    let cfg = Setup::Defaults.config()?;
    let struts = suspensions(&passive, spec, &cfg)?
        .iter()
        .map(|(t, p)| {
            let at = |front| {
                strut_at(t, p, front, body_mode_hz(&cfg, &cfg.suspension, front))
                    .map_err(network_error(&t.name))
            };
            Ok([at(true)?, at(false)?])
        })
        .collect::<Result<Vec<_>, EngineError>>()?;
    Ok(Liu2023Results {
        spec: spec.clone(),
        road_seeds: seeds,
        table2,
        quarter_car_default_cutoff,
        roughness_factor,
        setups,
        struts,
    })
}

/// Table 2: passive on the defaults, on each of the liu2023 set-up's
/// changes in turn, on the whole set-up, on it with the roughness the
/// paper's BA would need (a diagnostic, not a fit) and on a straight run.
#[allow(clippy::type_complexity)]
fn table2(
    passive: &Arc<Topology>,
    seeds: &[u64],
    defaults: &SetupRuns,
    own: &SetupRuns,
    counter: &Counter,
) -> Result<(Vec<Table2Row>, f64, QuarterCarRms), EngineError> {
    let default = Setup::Defaults.config()?;
    let study = Setup::Liu2023.config()?;
    let run = |cfg: &Config| -> Result<PerRoad, EngineError> {
        let s = [(passive.clone(), cfg.suspension)];
        let outs = run_lanes(cfg, &s, seeds, false, counter)?;
        Ok(outs[0].iter().map(|l| l.metrics).collect())
    };
    let mut time = default.clone();
    time.road.frame = study.road.frame;
    let mut start = time.clone();
    start.road.fade_start_m = study.road.fade_start_m;
    start.road.fade_in_m = study.road.fade_in_m;
    start.road.n_min = study.road.n_min;
    let mut paper_lt = default.clone();
    paper_lt.vehicle.geometric_load_transfer = false;

    let ba = Summary::of(own.step[0].iter().map(|m| m[0])).mean;
    let factor = (paper::TABLE2_PASSIVE[0] / ba).powi(2);
    let mut rough = study.clone();
    rough.road.gd_n0 = Some(study.road.gd_n0_effective() * factor);
    let rows = vec![
        Table2Row {
            label: "isdlab defaults".into(),
            per_road: defaults.step[0].clone(),
        },
        Table2Row {
            label: "defaults + time-frame road".into(),
            per_road: run(&time)?,
        },
        Table2Row {
            label: "… + no fade-in, 0.01 Hz cut-off".into(),
            per_road: run(&start)?,
        },
        Table2Row {
            label: "defaults + the paper's load transfer".into(),
            per_road: run(&paper_lt)?,
        },
        Table2Row {
            label: "configs/liu2023.toml (all of the above)".into(),
            per_road: own.step[0].clone(),
        },
        Table2Row {
            label: format!("liu2023 with G_d(n₀) × {factor:.2} (diagnostic)"),
            per_road: run(&rough)?,
        },
        Table2Row {
            label: "liu2023, straight (no steer, no brake)".into(),
            per_road: own.straight[0].clone(),
        },
    ];
    let mut cutoff = study.clone();
    cutoff.road.n_min = Config::default().road.n_min;
    let q =
        corner(&cutoff, passive, &study.suspension, true).map_err(network_error(&passive.name))?;
    Ok((rows, factor, q))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sine_puts_its_power_in_its_bin_and_the_band() {
        // 0.5 · A² of a 1 Hz sine of amplitude 2 lies in the band, and the
        // PSD at 1 Hz is its bin's.
        let fs = 1000.0;
        let x: Vec<f64> = (0..4001)
            .map(|k| 2.0 * (std::f64::consts::TAU * k as f64 / fs).sin())
            .collect();
        let s = record_psd(&x, fs);
        assert!((s.freq[1] - 0.25).abs() < 1e-12);
        let p = band_power(&s, 0.4, 4.0);
        assert!((p - 2.0).abs() < 0.02, "{p}");
        let at = psd_at(&s, 1.0);
        assert!((at - s.value[4]).abs() < 1e-12 && at > 1.0, "{at}");
        assert!(band_power(&s, 2.0, 4.0) < 1e-3);
    }
}
