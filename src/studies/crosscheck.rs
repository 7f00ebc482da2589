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
use crate::engine::metrics::{METRIC_COUNT, METRIC_NAMES};
use crate::engine::sampling::random_lanes;
use crate::engine::CpuBackend;
use crate::model::maneuver::ManeuverKind;
use crate::model::network::{presets, PRESET_NAMES};

/// Relative tolerance of RMS metrics and final values.
pub const RMS_TOLERANCE: f64 = 1e-3;
/// Relative tolerance of peak metrics.
pub const PEAK_TOLERANCE: f64 = 2e-3;

/// Relative change (either sign) of the initial speed, and separately of
/// the brake torques, with which the f64 reference is run four times more
/// to measure each lane's own sensitivity (about f32's unit roundoff).
pub const PERTURBATION: f64 = 1e-7;
/// The sensitivity allowance C: a metric passes when its difference is
/// within `max(tolerance, C · sensitivity)`, where the sensitivity is the
/// metric's own response to ±[`PERTURBATION`] (the largest of the four
/// probes of [`sensitivities`]). An f32 run differs from the f64 one as if
/// its inputs were perturbed by a few units of roundoff, so a well-built
/// kernel stays within a few times its lane's sensitivity wherever that
/// exceeds the tolerance; beyond C times it, the difference is a bug, not
/// conditioning.
pub const SENSITIVITY_FACTOR: f64 = 10.0;

/// The continuity bound of one metric: the largest relative response to a
/// ±[`PERTURBATION`] change of the speed or the brake torques that a smooth
/// model gives (10⁻⁴ for RMS metrics, 10⁻³ for peaks); `None` for the final
/// speed, which a car at rest leaves at about 10⁻⁵⁰ m/s.
pub fn continuity_bound(metric: &str) -> Option<f64> {
    if metric == "final_speed" {
        None
    } else if metric.ends_with("_peak") {
        Some(1e-3)
    } else {
        Some(1e-4)
    }
}

/// Tolerance of one metric.
pub fn tolerance_of(metric: &str) -> f64 {
    if metric.ends_with("_peak") {
        PEAK_TOLERANCE
    } else {
        RMS_TOLERANCE
    }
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
    /// Largest sensitivity of the reference (relative response to
    /// ±[`PERTURBATION`], largest probe) over the lanes.
    pub max_sensitivity: f64,
    /// Lanes beyond the tolerance but within `C · sensitivity`: those that
    /// needed the sensitivity allowance.
    pub allowance_lanes: usize,
    /// Lanes beyond `max(tolerance, C · sensitivity)`, or not finite.
    pub failed_lanes: usize,
    /// Largest ratio of the difference to the lane's threshold
    /// `max(tolerance, C · sensitivity)` (≤ 1 passes).
    pub worst_ratio: f64,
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
    /// The verdict on every lane and metric.
    pub verdict: Verdict,
    pub cpu_wall_s: f64,
    pub gpu_wall_s: f64,
}

fn rel_diff(gpu: f64, cpu: f64) -> f64 {
    if gpu == cpu {
        0.0
    } else {
        (gpu - cpu).abs() / cpu.abs().max(1e-300)
    }
}

/// Relative difference of metric `k` (index into [`METRIC_NAMES`]) of a
/// result against a reference; the final speed relative to the
/// larger of itself and 1 % of the initial speed `u0` (a car that comes to
/// rest ends at a speed of 1e-50 m/s or so, whose relative value means
/// nothing). Not finite where `gpu` is not finite and `cpu` is.
pub fn metric_diff(k: usize, gpu: f64, cpu: f64, u0: f64) -> f64 {
    if !gpu.is_finite() && cpu.is_finite() {
        return f64::INFINITY;
    }
    if METRIC_NAMES[k].0 == "final_speed" {
        if gpu == cpu {
            0.0
        } else {
            (gpu - cpu).abs() / cpu.abs().max(0.01 * u0.abs()).max(1e-300)
        }
    } else {
        rel_diff(gpu, cpu)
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
pub const CROSSCHECK_MANEUVERS: [ManeuverKind; 2] =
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

/// The verdict on a candidate's results against the reference's, lane by
/// lane and metric by metric: each passes when its difference is within
/// `max(tolerance, C · sensitivity)`; a non-finite candidate where the
/// reference is finite fails, and so does a lane where exactly one of the
/// two diverged. No lane is left out.
#[derive(Clone, Debug, Serialize)]
pub struct Verdict {
    pub metrics: Vec<(String, MetricDiff)>,
    pub max_rel: f64,
    pub divergence_mismatches: usize,
    pub diverged_both: usize,
    pub probe_divergences: usize,
    /// Lanes where at least one metric needed the sensitivity allowance.
    pub allowance_lanes: usize,
    /// Largest ratio of a difference beyond the tolerance to its lane's own
    /// sensitivity (0 if none is beyond the tolerance).
    pub worst_ratio_to_sensitivity: f64,
    pub pass: bool,
}

/// Judges `candidate` against `reference` with the reference's
/// `sensitivity` per lane (see [`Verdict`]); `u0` is the initial speed.
pub fn judge(
    reference: &[LaneResult],
    sensitivity: &[[f64; METRIC_COUNT]],
    candidate: &[LaneResult],
    u0: f64,
) -> Verdict {
    let mut mismatches = 0;
    let mut both = 0;
    let mut probe_divergences = 0;
    let mut allowance_lanes = 0;
    let mut worst_ratio_to_sensitivity: f64 = 0.0;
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
                    max_sensitivity: 0.0,
                    allowance_lanes: 0,
                    failed_lanes: 0,
                    worst_ratio: 0.0,
                },
            )
        })
        .collect();
    for (i, (c, g)) in reference.iter().zip(candidate).enumerate() {
        match (c.diverged, g.diverged) {
            (true, true) => both += 1,
            (false, false) => {
                let (cv, gv) = (c.metrics.to_array(), g.metrics.to_array());
                if sensitivity[i].iter().any(|s| s.is_infinite()) {
                    probe_divergences += 1;
                }
                let mut needed_allowance = false;
                for (k, (_, m)) in metrics.iter_mut().enumerate() {
                    let d = metric_diff(k, gv[k], cv[k], u0);
                    let sens = sensitivity[i][k];
                    let threshold = m.tolerance.max(SENSITIVITY_FACTOR * sens);
                    m.max_sensitivity = m.max_sensitivity.max(sens);
                    let ok = d.is_finite() && d <= threshold;
                    if !ok {
                        m.failed_lanes += 1;
                    } else if d > m.tolerance {
                        m.allowance_lanes += 1;
                        needed_allowance = true;
                    }
                    if d > m.tolerance {
                        worst_ratio_to_sensitivity = worst_ratio_to_sensitivity
                            .max(if sens > 0.0 { d / sens } else { f64::INFINITY });
                    }
                    let ratio = if d.is_finite() {
                        d / threshold
                    } else {
                        f64::INFINITY
                    };
                    m.worst_ratio = m.worst_ratio.max(ratio);
                    diffs[k].push((if d.is_nan() { f64::INFINITY } else { d }, i));
                }
                if needed_allowance {
                    allowance_lanes += 1;
                }
            }
            _ => mismatches += 1,
        }
    }
    let mut max_rel: f64 = 0.0;
    let mut pass = mismatches == 0;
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
        diverged_both: both,
        probe_divergences,
        allowance_lanes,
        worst_ratio_to_sensitivity,
        pass,
    }
}

/// Runs `lanes` random lanes ([`crosscheck_batches`]) on the CPU reference
/// and on `candidate` (the GPU, or any evaluator), and judges every lane
/// ([`judge`]). `adapter` describes the candidate's device.
pub fn run_crosscheck(
    candidate: &mut dyn BatchEvaluator,
    adapter: AdapterSummary,
    base: &Config,
    lanes: usize,
    seed: u64,
) -> Result<CrosscheckReport, EngineError> {
    let mut cpu = CpuBackend::new();
    let mut cpu_all: Vec<LaneResult> = Vec::new();
    let mut sens_all: Vec<[f64; METRIC_COUNT]> = Vec::new();
    let mut gpu_all: Vec<LaneResult> = Vec::new();
    let (mut cpu_wall, mut gpu_wall) = (0.0, 0.0);
    for (cfg, batch) in crosscheck_batches(base, lanes, seed) {
        let t = Instant::now();
        let reference = cpu.evaluate(&cfg, &batch)?;
        cpu_wall += t.elapsed().as_secs_f64();
        sens_all.extend(sensitivities(&mut cpu, &cfg, &batch, &reference)?);
        cpu_all.extend(reference);
        let t = Instant::now();
        gpu_all.extend(candidate.evaluate(&cfg, &batch)?);
        gpu_wall += t.elapsed().as_secs_f64();
    }
    let v = judge(&cpu_all, &sens_all, &gpu_all, base.maneuver.speed);
    Ok(CrosscheckReport {
        lanes: cpu_all.len(),
        seed,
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
        verdict: v,
        cpu_wall_s: cpu_wall,
        gpu_wall_s: gpu_wall,
    })
}

impl CrosscheckReport {
    /// The `crosscheck --json` object.
    pub fn to_json(&self) -> serde_json::Value {
        let mut m = serde_json::Map::new();
        for (name, d) in &self.verdict.metrics {
            m.insert(
                name.clone(),
                serde_json::json!({
                    "max_rel": crate::json::json_number(d.max_rel),
                    "median_rel": crate::json::json_number(d.median_rel),
                    "tolerance": d.tolerance,
                    "worst_lane": d.worst_lane,
                    "max_sensitivity": crate::json::json_number(d.max_sensitivity),
                    "allowance_lanes": d.allowance_lanes,
                    "failed_lanes": d.failed_lanes,
                    "worst_ratio": crate::json::json_number(d.worst_ratio),
                }),
            );
        }
        serde_json::json!({
            "lanes": self.lanes,
            "seed": self.seed,
            "adapter": self.adapter,
            "backend": self.backend,
            "topologies": self.topologies,
            "maneuvers": self.maneuvers,
            "road": self.road,
            "metrics": m,
            "max_rel": crate::json::json_number(self.verdict.max_rel),
            "tolerance": {"rms": RMS_TOLERANCE, "peak": PEAK_TOLERANCE},
            "threshold": {
                "rule": "|candidate - cpu| <= max(tolerance, sensitivity_factor * sensitivity), relative",
                "perturbation": PERTURBATION,
                "sensitivity_factor": SENSITIVITY_FACTOR,
            },
            "divergence_mismatches": self.verdict.divergence_mismatches,
            "diverged_both": self.verdict.diverged_both,
            "probe_divergences": self.verdict.probe_divergences,
            // Kept from the releases that left such lanes out: now the lanes
            // that needed the allowance (judged, not excluded).
            "ill_conditioned": {
                "lanes": self.verdict.allowance_lanes,
                "worst_ratio_to_sensitivity": crate::json::json_number(self.verdict.worst_ratio_to_sensitivity),
                "perturbation": PERTURBATION,
                "sensitivity_factor": SENSITIVITY_FACTOR,
            },
            "cpu_wall_s": self.cpu_wall_s,
            "gpu_wall_s": self.gpu_wall_s,
            "pass": self.verdict.pass,
        })
    }

    /// A readable table.
    pub fn table(&self) -> String {
        let mut s = format!(
            "isdlab crosscheck: {} lanes (seed {}), topologies {}, manoeuvres {}, road {}\n\
             adapter: {} ({}, {}, {})\n\
             threshold per lane and metric: max(tolerance, {SENSITIVITY_FACTOR} × sensitivity), \
             sensitivity = largest relative response of the f64 reference to a ±{PERTURBATION:.0e} change \
             of the initial speed or the brake torques\n",
            self.lanes,
            self.seed,
            self.topologies.join(" "),
            self.maneuvers.join(", "),
            self.road,
            self.adapter.name,
            self.adapter.driver,
            self.adapter.backend,
            self.adapter.device_type
        );
        s.push_str(&format!(
            "{:<16} {:>10} {:>10} {:>9} {:>10} {:>9} {:>6} {:>9}  {}\n",
            "metric",
            "max rel",
            "median rel",
            "tolerance",
            "max sens",
            "allowance",
            "failed",
            "worst/thr",
            ""
        ));
        for (name, d) in &self.verdict.metrics {
            let ok = if d.failed_lanes == 0 { "ok" } else { "FAIL" };
            s.push_str(&format!(
                "{name:<16} {:>10.3e} {:>10.3e} {:>9.0e} {:>10.2e} {:>9} {:>6} {:>9.3}  {ok}\n",
                d.max_rel,
                d.median_rel,
                d.tolerance,
                d.max_sensitivity,
                d.allowance_lanes,
                d.failed_lanes,
                d.worst_ratio
            ));
        }
        s.push_str(&format!(
            "lanes that needed the sensitivity allowance {} of {} (the worst difference beyond the tolerance is {:.1}× its lane's own \
             sensitivity; the threshold is {SENSITIVITY_FACTOR}×)\n\
             divergence mismatches {}, diverged on both {}, perturbed reference diverged {}; cpu {:.2} s, {} {:.2} s\n{}\n",
            self.verdict.allowance_lanes,
            self.lanes,
            self.verdict.worst_ratio_to_sensitivity,
            self.verdict.divergence_mismatches,
            self.verdict.diverged_both,
            self.verdict.probe_divergences,
            self.cpu_wall_s,
            self.backend,
            self.gpu_wall_s,
            if self.verdict.pass { "PASS" } else { "FAIL" }
        ));
        s
    }
}
