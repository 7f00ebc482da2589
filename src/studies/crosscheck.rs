//! `isdlab crosscheck`: the GPU (f32) against the CPU reference (f64) on the
//! same random lanes and roads, every preset topology and both braking
//! manoeuvres, metric by metric.

use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use crate::config::Config;
use crate::dsp::median;
use crate::engine::batch::{BatchEvaluator, LaneResult};
use crate::engine::error::EngineError;
use crate::engine::gpu::AdapterSummary;
use crate::engine::lane::Lane;
use crate::engine::metrics::{metric, METRICS, METRIC_COUNT, METRIC_NAMES};
pub(crate) use crate::engine::metrics::{PEAK_TOLERANCE, RMS_TOLERANCE};
use crate::engine::sampling::random_lanes;
use crate::engine::CpuBackend;
use crate::model::maneuver::ManeuverKind;
use crate::model::network::{presets, PRESET_NAMES};

/// Relative change (either sign) of the initial speed, and separately of
/// the brake torques, of the input probes ([`sensitivities`]): a diagnostic
/// printed beside the ensemble's spread, not part of the rule.
pub const PERTURBATION: f64 = 1e-7;

/// The default size K of the f32 roundoff ensemble, and the smallest
/// allowed: the f64 reference run K more times rounding as f32 would
/// ([`crate::engine::roundoff`]).
pub(crate) const ENSEMBLE: usize = 8;
/// The largest ensemble `--ensemble` takes.
pub(crate) const ENSEMBLE_MAX: usize = 256;

/// Lanes whose ensemble members are run (and held) at once: 2 048 lanes ×
/// K members is parallel enough for any CPU and, at K = 256, half a
/// million results (about 60 MB).
pub(crate) const ENSEMBLE_CHUNK_LANES: usize = 2048;

/// The spread allowance C: a metric passes when its difference is within
/// `max(tolerance, C · spread)`, where the spread is the largest deviation
/// of the lane's K ensemble members from the unperturbed reference.
///
/// C = 20 = 10 × 2, from the ensemble size and from how closely the
/// ensemble rounds as the kernel does:
///
/// * 10 from K = 8. Were the GPU's f32 run one more draw of the
///   distribution the members sample, normal with one σ, the chance that
///   it exceeds C₀ times the largest of K others is
///   E[(2Φ(|g|/C₀) − 1)^K] ≈ (2/π)^{K/2} E|g|^K / C₀^K = 17.3 / C₀⁸ for
///   K = 8: 1.7·10⁻⁷ at C₀ = 10, below 10⁻³ over the 4 608 lane-metrics of
///   a 512-lane check (and 5.5·10⁻¹² for K = 16).
/// * 2 for the kernel. The ensemble rounds the states, times and constants
///   the kernel holds in f32, not every operation; the GPU's deviation is
///   0.7 to 1.3 times a held-out member's (median ratio ρ over the
///   lane-metrics whose spread exceeds 10⁻⁵, roads F and G, defaults and
///   configs/liu2023.toml; `cargo run --release --example
///   roundoff_ensemble`). With σ_GPU = 2σ the chance per lane-metric is
///   17.3 · 2⁸ / 20⁸ = 1.7·10⁻⁷, as above.
///
/// A larger difference is a bug, not roundoff.
pub(crate) const SPREAD_FACTOR: f64 = 20.0;

/// Tolerance of one metric, from the schema
/// ([`crate::engine::metrics::MetricSpec::tolerance`]; the RMS tolerance
/// for a name the schema does not know).
pub(crate) fn tolerance_of(metric_name: &str) -> f64 {
    metric(metric_name).map_or(RMS_TOLERANCE, |m| m.tolerance)
}

/// How one metric fared over every lane.
#[derive(Clone, Debug, Serialize)]
pub struct MetricDiff {
    /// Largest relative difference over the judged lanes (∞ where the
    /// candidate is not finite and the reference is).
    pub max_rel: f64,
    pub median_rel: f64,
    pub tolerance: f64,
    /// Lane index of the maximum.
    pub worst_lane: usize,
    /// Largest spread of the f32 roundoff ensemble over the judged lanes
    /// (relative, as the difference).
    pub spread: f64,
    /// Lanes where `C · spread` exceeded the tolerance, i.e. where the
    /// spread set the threshold.
    pub spread_lanes: usize,
    /// Largest threshold `max(tolerance, C · spread)` of any lane (finite
    /// by construction).
    pub max_threshold: f64,
    /// Largest response of the reference to the input probes
    /// ([`sensitivities`]; a diagnostic, None where they were not run).
    pub max_sensitivity: Option<f64>,
    /// Lanes beyond the tolerance but within `C · spread`: those that
    /// needed the spread allowance.
    pub allowance_lanes: usize,
    /// Lanes beyond `max(tolerance, C · spread)`, not finite, or whose
    /// ensemble spread is not finite.
    pub failed_lanes: usize,
    /// Largest ratio of the difference to the lane's threshold (≤ 1
    /// passes).
    pub worst_ratio: f64,
}

/// How long each part of a crosscheck took, seconds.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct CrosscheckWalls {
    /// The candidate (the GPU).
    pub gpu_s: f64,
    /// The unperturbed f64 reference.
    pub reference_s: f64,
    /// The K roundoff members of every lane.
    pub ensemble_s: f64,
    /// The input probes (0 where they were not run).
    pub probes_s: f64,
}

/// What a crosscheck runs.
#[derive(Clone, Copy, Debug)]
pub(crate) struct CrosscheckOptions {
    /// Random lanes, half per manoeuvre.
    pub lanes: usize,
    /// Seed of the lanes' parameter sets and of the ensemble's streams.
    pub seed: u64,
    /// Members K of the f32 roundoff ensemble ([`ENSEMBLE`] to
    /// [`ENSEMBLE_MAX`]).
    pub ensemble: usize,
    /// Also run the input probes (four more reference runs) and report
    /// their sensitivities beside the spread.
    pub probes: bool,
}

impl CrosscheckOptions {
    /// `lanes` lanes from `seed`, the default ensemble, probes run.
    #[cfg(test)]
    pub fn new(lanes: usize, seed: u64) -> CrosscheckOptions {
        CrosscheckOptions {
            lanes,
            seed,
            ensemble: ENSEMBLE,
            probes: true,
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct CrosscheckReport {
    pub lanes: usize,
    pub seed: u64,
    pub adapter: AdapterSummary,
    /// The candidate backend's name.
    pub backend: String,
    pub topologies: Vec<String>,
    pub maneuvers: Vec<String>,
    /// The road class of every lane (A–H, or "flat").
    pub road: String,
    /// Members K of the roundoff ensemble.
    pub ensemble: usize,
    /// Whether the input probes ran.
    pub probes: bool,
    /// The verdict on every lane and metric.
    pub verdict: Verdict,
    pub walls: CrosscheckWalls,
}

fn rel_diff(gpu: f64, cpu: f64) -> f64 {
    if gpu == cpu {
        0.0
    } else {
        (gpu - cpu).abs() / cpu.abs().max(1e-300)
    }
}

/// Relative difference of metric `k` (index into [`METRIC_NAMES`]) of a
/// result against a reference; a speed with an
/// [`initial_speed_floor`](crate::engine::metrics::MetricSpec::initial_speed_floor)
/// (the final speed) relative to the larger of itself and that fraction of
/// the initial speed `u0` (a car that comes to rest ends at a speed of
/// 1e-50 m/s or so, whose relative value means nothing). Not finite where
/// `gpu` is not finite and `cpu` is.
pub fn metric_diff(k: usize, gpu: f64, cpu: f64, u0: f64) -> f64 {
    if !gpu.is_finite() && cpu.is_finite() {
        return f64::INFINITY;
    }
    match METRICS[k].initial_speed_floor {
        Some(_) if gpu == cpu => 0.0,
        Some(floor) => (gpu - cpu).abs() / cpu.abs().max(floor * u0.abs()).max(1e-300),
        None => rel_diff(gpu, cpu),
    }
}

/// The lanes of a crosscheck: `lanes` random parameter sets over the
/// optimisation box, every preset topology in turn, eight road seeds, half
/// step-steer-brake and half fishhook-brake; each half with its config.
pub fn crosscheck_batches(base: &Config, lanes: usize, seed: u64) -> Vec<(Config, Vec<Lane>)> {
    let topologies: Vec<_> = presets().into_iter().map(Arc::new).collect();
    let road_seeds: Vec<u64> = (1..=8).map(|s| s + seed * 1000).collect();
    let mut out = Vec::new();
    for (m, kind) in CROSSCHECK_MANEUVERS.iter().enumerate() {
        let n = lanes / 2 + if m == 0 { lanes % 2 } else { 0 };
        if n == 0 {
            continue;
        }
        let mut cfg = base.clone();
        cfg.maneuver.kind = *kind;
        let batch = random_lanes(
            n,
            seed.wrapping_mul(31).wrapping_add(m as u64),
            &cfg.suspension,
            &topologies,
            &road_seeds,
        );
        out.push((cfg, batch));
    }
    out
}

/// The manoeuvres a crosscheck runs.
pub(crate) const CROSSCHECK_MANEUVERS: [ManeuverKind; 2] =
    [ManeuverKind::StepSteerBrake, ManeuverKind::FishhookBrake];

/// Each lane's sensitivity per metric ([`METRIC_NAMES`] order): the largest
/// relative response of its metrics to a change of ±[`PERTURBATION`] of the
/// initial speed and, separately, of both brake torques (four probes; ∞
/// where a perturbed run diverges and the reference does not). Both signs,
/// because near an event (a wheel that just leaves the road, or just does
/// not) the response can be one-sided: a lane measured at +10⁻⁷ only
/// responded 20 times less than at −10⁻⁷.
pub fn sensitivities(
    reference: &mut dyn BatchEvaluator,
    cfg: &Config,
    lanes: &[Lane],
    results: &[LaneResult],
) -> Result<Vec<[f64; METRIC_COUNT]>, EngineError> {
    let mut probes = Vec::new();
    for sign in [1.0, -1.0] {
        let mut by_speed = cfg.clone();
        by_speed.maneuver.speed *= 1.0 + sign * PERTURBATION;
        probes.push(reference.evaluate(&by_speed, lanes)?);
        let mut by_brake = cfg.clone();
        by_brake.maneuver.brake_front_nm *= 1.0 + sign * PERTURBATION;
        by_brake.maneuver.brake_rear_nm *= 1.0 + sign * PERTURBATION;
        probes.push(reference.evaluate(&by_brake, lanes)?);
    }
    let u0 = cfg.maneuver.speed;
    Ok(results
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let base = r.metrics.to_array();
            std::array::from_fn(|k| {
                probes
                    .iter()
                    .map(|p| {
                        if r.diverged {
                            0.0
                        } else if p[i].diverged {
                            f64::INFINITY
                        } else {
                            metric_diff(k, p[i].metrics.to_array()[k], base[k], u0)
                        }
                    })
                    .fold(0.0, f64::max)
            })
        })
        .collect())
}

/// What a lane's f32 roundoff ensemble says ([`ensemble_spread`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LaneSpread {
    /// Per metric ([`METRIC_NAMES`] order), the largest deviation of a
    /// member that did not diverge from the unperturbed reference
    /// ([`metric_diff`]); 0 where none is comparable.
    pub spread: [f64; METRIC_COUNT],
    /// Members that diverged.
    pub diverged: usize,
    /// Members run.
    pub members: usize,
}

impl LaneSpread {
    /// Whether every member agrees with the reference on diverging or not.
    pub(crate) fn agrees_with(&self, reference: &LaneResult) -> bool {
        if reference.diverged {
            self.diverged == self.members
        } else {
            self.diverged == 0
        }
    }
}

/// Each lane's spread over its ensemble `members` (K results per lane,
/// [`CpuBackend::evaluate_roundoff`]) against the unperturbed `reference`;
/// `u0` is the initial speed.
pub fn ensemble_spread(
    reference: &[LaneResult],
    members: &[Vec<LaneResult>],
    u0: f64,
) -> Vec<LaneSpread> {
    reference
        .iter()
        .zip(members)
        .map(|(r, ms)| {
            let base = r.metrics.to_array();
            let mut spread = [0.0f64; METRIC_COUNT];
            let mut diverged = 0;
            for m in ms {
                if m.diverged {
                    diverged += 1;
                    continue;
                }
                if r.diverged {
                    continue;
                }
                let v = m.metrics.to_array();
                for (k, s) in spread.iter_mut().enumerate() {
                    let d = metric_diff(k, v[k], base[k], u0);
                    // NaN propagates (f64::max would drop it): a member
                    // whose metric is not comparable makes the spread so.
                    *s = if d.is_nan() || s.is_nan() {
                        f64::NAN
                    } else {
                        s.max(d)
                    };
                }
            }
            LaneSpread {
                spread,
                diverged,
                members: ms.len(),
            }
        })
        .collect()
}

/// The seed of the roundoff streams of batch `batch` (0-based, in
/// [`crosscheck_batches`] order) of a crosscheck seeded `seed`.
pub(crate) fn roundoff_stream(seed: u64, batch: usize) -> u64 {
    seed.wrapping_mul(31).wrapping_add(batch as u64)
}

/// The threshold of one metric of one lane: `max(tolerance, C · spread)`,
/// or None where the spread is not finite (the lane then fails: no
/// threshold is ever infinite or NaN).
pub(crate) fn threshold_of(tolerance: f64, spread: f64) -> Option<f64> {
    (spread.is_finite() && spread >= 0.0).then(|| tolerance.max(SPREAD_FACTOR * spread))
}

/// The verdict on a candidate's results against the reference's, lane by
/// lane and metric by metric: each passes when its difference is within
/// `max(tolerance, C · spread)` (`threshold_of`); a non-finite candidate
/// where the reference is finite fails, so does a lane where the reference
/// and the candidate disagree on diverging, and so does one where a member
/// of the ensemble disagrees with the reference on it. No lane is left out.
#[derive(Clone, Debug, Serialize)]
pub struct Verdict {
    pub metrics: Vec<(String, MetricDiff)>,
    pub max_rel: f64,
    /// Lanes where exactly one of the reference and the candidate diverged.
    pub divergence_mismatches: usize,
    /// Lanes where the reference and the candidate agree on diverging and a
    /// member of the ensemble does not.
    pub ensemble_divergences: usize,
    /// Lanes where the reference, every member and the candidate diverged.
    pub diverged_both: usize,
    /// Lanes where a probe diverged and the reference did not (diagnostic).
    pub probe_divergences: usize,
    /// Lanes where at least one metric needed the spread allowance.
    pub allowance_lanes: usize,
    /// Lanes where the spread set the threshold of at least one metric.
    pub spread_lanes: usize,
    /// Largest ratio of a difference beyond the tolerance to its lane's
    /// spread (0 if none is beyond the tolerance; ∞ where the spread is 0).
    pub worst_ratio_to_spread: f64,
    pub pass: bool,
}

/// Judges `candidate` against `reference` with each lane's ensemble
/// `spread` (see [`Verdict`]); `sensitivity` holds the probes' responses
/// where they ran (reported, not judged); `u0` is the initial speed.
pub(crate) fn judge(
    reference: &[LaneResult],
    spread: &[LaneSpread],
    sensitivity: Option<&[[f64; METRIC_COUNT]]>,
    candidate: &[LaneResult],
    u0: f64,
) -> Verdict {
    let mut mismatches = 0;
    let mut ensemble_divergences = 0;
    let mut both = 0;
    let mut probe_divergences = 0;
    let mut allowance_lanes = 0;
    let mut spread_lanes = 0;
    let mut worst_ratio_to_spread: f64 = 0.0;
    let mut diffs: Vec<Vec<(f64, usize)>> = vec![Vec::new(); METRIC_COUNT];
    let mut metrics: Vec<(String, MetricDiff)> = METRIC_NAMES
        .iter()
        .map(|(name, _)| {
            (
                name.to_string(),
                MetricDiff {
                    max_rel: 0.0,
                    median_rel: 0.0,
                    tolerance: tolerance_of(name),
                    worst_lane: 0,
                    spread: 0.0,
                    spread_lanes: 0,
                    max_threshold: tolerance_of(name),
                    max_sensitivity: sensitivity.map(|_| 0.0),
                    allowance_lanes: 0,
                    failed_lanes: 0,
                    worst_ratio: 0.0,
                },
            )
        })
        .collect();
    for (i, (c, g)) in reference.iter().zip(candidate).enumerate() {
        if let Some(sens) = sensitivity {
            if !c.diverged && sens[i].iter().any(|s| s.is_infinite()) {
                probe_divergences += 1;
            }
            for (k, (_, m)) in metrics.iter_mut().enumerate() {
                m.max_sensitivity = m.max_sensitivity.map(|x| x.max(sens[i][k]));
            }
        }
        if c.diverged != g.diverged {
            mismatches += 1;
            continue;
        }
        if !spread[i].agrees_with(c) {
            ensemble_divergences += 1;
            continue;
        }
        if c.diverged {
            both += 1;
            continue;
        }
        let (cv, gv) = (c.metrics.to_array(), g.metrics.to_array());
        let (mut needed_allowance, mut spread_set) = (false, false);
        for (k, (_, m)) in metrics.iter_mut().enumerate() {
            let d = metric_diff(k, gv[k], cv[k], u0);
            let sp = spread[i].spread[k];
            let threshold = threshold_of(m.tolerance, sp);
            if sp.is_finite() {
                m.spread = m.spread.max(sp);
            }
            let ok = match threshold {
                Some(t) => d.is_finite() && d <= t,
                None => false,
            };
            if let Some(t) = threshold {
                m.max_threshold = m.max_threshold.max(t);
                if t > m.tolerance {
                    m.spread_lanes += 1;
                    spread_set = true;
                }
            }
            if !ok {
                m.failed_lanes += 1;
            } else if d > m.tolerance {
                m.allowance_lanes += 1;
                needed_allowance = true;
            }
            if d > m.tolerance {
                worst_ratio_to_spread =
                    worst_ratio_to_spread.max(if sp > 0.0 { d / sp } else { f64::INFINITY });
            }
            let ratio = match threshold {
                Some(t) if d.is_finite() => d / t,
                _ => f64::INFINITY,
            };
            m.worst_ratio = m.worst_ratio.max(ratio);
            diffs[k].push((if d.is_nan() { f64::INFINITY } else { d }, i));
        }
        allowance_lanes += needed_allowance as usize;
        spread_lanes += spread_set as usize;
    }
    let mut max_rel: f64 = 0.0;
    let mut pass = mismatches == 0 && ensemble_divergences == 0;
    for (k, (_, m)) in metrics.iter_mut().enumerate() {
        let (max, worst) =
            diffs[k].iter().fold(
                (0.0f64, 0usize),
                |acc, &(d, i)| if d > acc.0 { (d, i) } else { acc },
            );
        let vals: Vec<f64> = diffs[k].iter().map(|d| d.0).collect();
        m.max_rel = max;
        m.worst_lane = worst;
        m.median_rel = median(&vals);
        max_rel = max_rel.max(max);
        pass &= m.failed_lanes == 0;
    }
    Verdict {
        metrics,
        max_rel,
        divergence_mismatches: mismatches,
        ensemble_divergences,
        diverged_both: both,
        probe_divergences,
        allowance_lanes,
        spread_lanes,
        worst_ratio_to_spread,
        pass,
    }
}

/// Runs `opts.lanes` random lanes ([`crosscheck_batches`]) on the CPU
/// reference, its f32 roundoff ensemble and on `candidate` (the GPU, or
/// any evaluator), and judges every lane ([`judge`]). `adapter` describes
/// the candidate's device.
#[cfg(test)]
pub(crate) fn run_crosscheck(
    candidate: &mut dyn BatchEvaluator,
    adapter: AdapterSummary,
    base: &Config,
    opts: CrosscheckOptions,
) -> Result<CrosscheckReport, EngineError> {
    let mut cpu = CpuBackend::new();
    run_crosscheck_with(&mut cpu, candidate, adapter, base, opts)
}

/// [`run_crosscheck`] with the reference backend given (its threads, its
/// progress).
pub(crate) fn run_crosscheck_with(
    cpu: &mut CpuBackend,
    candidate: &mut dyn BatchEvaluator,
    adapter: AdapterSummary,
    base: &Config,
    opts: CrosscheckOptions,
) -> Result<CrosscheckReport, EngineError> {
    let mut cpu_all: Vec<LaneResult> = Vec::new();
    let mut spread_all: Vec<LaneSpread> = Vec::new();
    let mut sens_all: Vec<[f64; METRIC_COUNT]> = Vec::new();
    let mut gpu_all: Vec<LaneResult> = Vec::new();
    let mut walls = CrosscheckWalls::default();
    let u0 = base.maneuver.speed;
    for (m, (cfg, batch)) in crosscheck_batches(base, opts.lanes, opts.seed)
        .into_iter()
        .enumerate()
    {
        let t = Instant::now();
        let reference = cpu.evaluate(&cfg, &batch)?;
        walls.reference_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        // Chunk by chunk, so that the members held at once stay bounded
        // whatever --lanes and --ensemble are (the spreads are the same).
        for (c, chunk) in batch.chunks(ENSEMBLE_CHUNK_LANES).enumerate() {
            let first = c * ENSEMBLE_CHUNK_LANES;
            let members = cpu.evaluate_roundoff_at(
                &cfg,
                chunk,
                first,
                opts.ensemble,
                roundoff_stream(opts.seed, m),
            )?;
            spread_all.extend(ensemble_spread(
                &reference[first..first + chunk.len()],
                &members,
                u0,
            ));
        }
        walls.ensemble_s += t.elapsed().as_secs_f64();
        if opts.probes {
            let t = Instant::now();
            sens_all.extend(sensitivities(cpu, &cfg, &batch, &reference)?);
            walls.probes_s += t.elapsed().as_secs_f64();
        }
        cpu_all.extend(reference);
        let t = Instant::now();
        gpu_all.extend(candidate.evaluate(&cfg, &batch)?);
        walls.gpu_s += t.elapsed().as_secs_f64();
    }
    let sens = opts.probes.then_some(sens_all.as_slice());
    let v = judge(&cpu_all, &spread_all, sens, &gpu_all, u0);
    Ok(CrosscheckReport {
        lanes: cpu_all.len(),
        seed: opts.seed,
        adapter,
        backend: candidate.backend_name().to_string(),
        topologies: PRESET_NAMES.iter().map(|s| s.to_string()).collect(),
        maneuvers: CROSSCHECK_MANEUVERS
            .iter()
            .map(|k| k.name().to_string())
            .collect(),
        road: match base.road.class {
            Some(c) => format!("{c:?}"),
            None => "flat".to_string(),
        },
        ensemble: opts.ensemble,
        probes: opts.probes,
        verdict: v,
        walls,
    })
}

/// The rule, in words (the table's and the JSON's).
pub(crate) const RULE: &str =
    "|candidate - cpu| <= max(tolerance, spread_factor * spread), relative; \
spread = largest deviation from the f64 reference of its K runs rounding as f32 \
(the constants, road and initial state once, every evaluated state and time and the carried \
network states every step, times 1 + U(-2^-24, 2^-24))";

impl CrosscheckReport {
    /// The `crosscheck --json` object.
    pub fn to_json(&self) -> serde_json::Value {
        use crate::json::json_number;
        let mut m = serde_json::Map::new();
        for (name, d) in &self.verdict.metrics {
            m.insert(
                name.clone(),
                serde_json::json!({
                    "max_rel": json_number(d.max_rel),
                    "median_rel": json_number(d.median_rel),
                    "tolerance": d.tolerance,
                    "worst_lane": d.worst_lane,
                    "spread": json_number(d.spread),
                    "spread_lanes": d.spread_lanes,
                    "max_threshold": json_number(d.max_threshold),
                    "max_sensitivity": d.max_sensitivity.map(json_number),
                    "allowance_lanes": d.allowance_lanes,
                    "failed_lanes": d.failed_lanes,
                    "worst_ratio": json_number(d.worst_ratio),
                }),
            );
        }
        let v = &self.verdict;
        serde_json::json!({
            "lanes": self.lanes,
            "seed": self.seed,
            "adapter": self.adapter,
            "backend": self.backend,
            "topologies": self.topologies,
            "maneuvers": self.maneuvers,
            "road": self.road,
            "ensemble": self.ensemble,
            "rule": RULE,
            "metrics": m,
            "max_rel": json_number(v.max_rel),
            "tolerance": {"rms": RMS_TOLERANCE, "peak": PEAK_TOLERANCE},
            "threshold": {
                "rule": RULE,
                "spread_factor": SPREAD_FACTOR,
                "unit_roundoff": crate::engine::roundoff::UNIT_ROUNDOFF,
                "ensemble": self.ensemble,
            },
            "probes": {
                "run": self.probes,
                "perturbation": PERTURBATION,
                "divergences": v.probe_divergences,
            },
            "divergence_mismatches": v.divergence_mismatches,
            "ensemble_divergences": v.ensemble_divergences,
            "diverged_both": v.diverged_both,
            "probe_divergences": v.probe_divergences,
            "spread_lanes": v.spread_lanes,
            // Kept from the releases that left such lanes out: now the lanes
            // that needed the allowance (judged, not excluded).
            "ill_conditioned": {
                "lanes": v.allowance_lanes,
                "worst_ratio_to_spread": json_number(v.worst_ratio_to_spread),
                "spread_factor": SPREAD_FACTOR,
            },
            "cpu_wall_s": self.walls.reference_s,
            "ensemble_wall_s": self.walls.ensemble_s,
            "probes_wall_s": self.walls.probes_s,
            "gpu_wall_s": self.walls.gpu_s,
            "pass": v.pass,
        })
    }

    /// A readable table.
    pub fn table(&self) -> String {
        let v = &self.verdict;
        let mut s = format!(
            "isdlab crosscheck: {} lanes (seed {}), topologies {}, manoeuvres {}, road {}\n\
             adapter: {} ({}, {}, {})\n\
             threshold per lane and metric: max(tolerance, {SPREAD_FACTOR} × spread), spread = largest \
             deviation of {} runs of the f64 reference rounding as f32 (Monte Carlo arithmetic, ±2⁻²⁴)\n",
            self.lanes,
            self.seed,
            self.topologies.join(" "),
            self.maneuvers.join(", "),
            self.road,
            self.adapter.name,
            self.adapter.driver,
            self.adapter.backend,
            self.adapter.device_type,
            self.ensemble,
        );
        s.push_str(&format!(
            "{:<16} {:>10} {:>10} {:>9} {:>10} {:>7} {:>10} {:>6} {:>9}  {}\n",
            "metric",
            "max diff",
            "median",
            "tolerance",
            "max spread",
            "set thr",
            "probe sens",
            "failed",
            "worst/thr",
            ""
        ));
        for (name, d) in &v.metrics {
            let ok = if d.failed_lanes == 0 { "ok" } else { "FAIL" };
            let sens = d
                .max_sensitivity
                .map(|x| format!("{x:.2e}"))
                .unwrap_or_else(|| "-".into());
            s.push_str(&format!(
                "{name:<16} {:>10.3e} {:>10.3e} {:>9.0e} {:>10.2e} {:>7} {:>10} {:>6} {:>9.3}  {ok}\n",
                d.max_rel,
                d.median_rel,
                d.tolerance,
                d.spread,
                d.spread_lanes,
                sens,
                d.failed_lanes,
                d.worst_ratio
            ));
        }
        s.push_str(&format!(
            "lanes where the spread set a threshold {} of {}; beyond the tolerance within the allowance {} \
             (the worst difference beyond the tolerance is {:.1}× its lane's spread; the threshold is {SPREAD_FACTOR}×)\n\
             divergence mismatches {}, ensemble member disagreeing on divergence {}, diverged on all {}{}\n\
             wall: gpu ({}) {:.2} s, reference {:.2} s, ensemble {:.2} s{}\n{}\n",
            v.spread_lanes,
            self.lanes,
            v.allowance_lanes,
            v.worst_ratio_to_spread,
            v.divergence_mismatches,
            v.ensemble_divergences,
            v.diverged_both,
            if self.probes {
                format!(", probe diverged {}", v.probe_divergences)
            } else {
                String::new()
            },
            self.backend,
            self.walls.gpu_s,
            self.walls.reference_s,
            self.walls.ensemble_s,
            if self.probes {
                format!(", probes {:.2} s", self.walls.probes_s)
            } else {
                String::new()
            },
            if v.pass { "PASS" } else { "FAIL" }
        ));
        s
    }
}
