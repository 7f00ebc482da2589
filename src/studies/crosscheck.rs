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
use crate::engine::gpu::{AdapterSummary, GpuBackend};
use crate::engine::metrics::METRIC_NAMES;
use crate::engine::sampling::random_lanes;
use crate::engine::CpuBackend;
use crate::model::maneuver::ManeuverKind;
use crate::model::network::{presets, PRESET_NAMES};

/// Relative tolerance of RMS metrics and final values.
pub const RMS_TOLERANCE: f64 = 1e-3;
/// Relative tolerance of peak metrics.
pub const PEAK_TOLERANCE: f64 = 2e-3;

/// Relative change of the initial speed, and of the brake torques, with
/// which the f64 reference is run twice more to measure each lane's
/// conditioning (about f32's unit roundoff).
pub const PERTURBATION: f64 = 1e-7;
/// A lane is ill-conditioned when either perturbation alone moves one of
/// its metrics by more than `1/SENSITIVITY_FACTOR` of the metric's
/// tolerance: in practice a lane that slides to rest with locked wheels,
/// where the instant of standstill and the body's rocking after it depend
/// on the last digits (the f64 reference disagrees with itself by up to
/// 1e-1 there). Such lanes are reported, with the largest ratio of their
/// GPU difference to their own sensitivity, but cannot be judged by a
/// fixed tolerance; the check fails if they are more than half the lanes.
pub const SENSITIVITY_FACTOR: f64 = 10.0;

/// Tolerance of one metric.
pub fn tolerance_of(metric: &str) -> f64 {
    if metric.ends_with("_peak") {
        PEAK_TOLERANCE
    } else {
        RMS_TOLERANCE
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct MetricDiff {
    pub max_rel: f64,
    pub median_rel: f64,
    pub tolerance: f64,
    /// Lane index of the maximum.
    pub worst_lane: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct CrosscheckReport {
    pub lanes: usize,
    pub seed: u64,
    pub adapter: AdapterSummary,
    pub topologies: Vec<String>,
    pub maneuvers: Vec<String>,
    /// Per metric, in output order.
    pub metrics: Vec<(String, MetricDiff)>,
    pub max_rel: f64,
    /// Lanes where exactly one backend diverged.
    pub divergence_mismatches: usize,
    /// Lanes that diverged on both (excluded from the statistics).
    pub diverged_both: usize,
    /// Lanes whose reference is ill-conditioned (see [`PERTURBATION`] and
    /// [`SENSITIVITY_FACTOR`]): excluded from the per-metric statistics and
    /// reported apart.
    pub ill_conditioned: usize,
    /// Largest ratio of GPU difference to the lane's own sensitivity among
    /// the ill-conditioned lanes' metrics that differ by more than their
    /// tolerance (0 if none does).
    pub ill_conditioned_worst_ratio: f64,
    pub cpu_wall_s: f64,
    pub gpu_wall_s: f64,
    pub pass: bool,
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
/// rest ends at a speed of 1e-5 m/s or so, whose relative value means
/// nothing).
pub fn metric_diff(k: usize, gpu: f64, cpu: f64, u0: f64) -> f64 {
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

/// Runs `lanes` random lanes (half step-steer-brake, half fishhook-brake)
/// on both backends.
pub fn run_crosscheck(
    gpu: &mut GpuBackend,
    base: &Config,
    lanes: usize,
    seed: u64,
) -> Result<CrosscheckReport, EngineError> {
    let topologies: Vec<_> = presets().into_iter().map(Arc::new).collect();
    let road_seeds: Vec<u64> = (1..=8).map(|s| s + seed * 1000).collect();
    let maneuvers = [ManeuverKind::StepSteerBrake, ManeuverKind::FishhookBrake];
    let mut cpu = CpuBackend::new();
    let mut cpu_all: Vec<LaneResult> = Vec::new();
    let mut cpu_perturbed: Vec<[LaneResult; 2]> = Vec::new();
    let mut gpu_all: Vec<LaneResult> = Vec::new();
    let (mut cpu_wall, mut gpu_wall) = (0.0, 0.0);
    for (m, kind) in maneuvers.iter().enumerate() {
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
        let t = Instant::now();
        cpu_all.extend(cpu.evaluate(&cfg, &batch)?);
        cpu_wall += t.elapsed().as_secs_f64();
        // Two probes, the initial speed and the brake torques, each changed
        // by PERTURBATION: the lane's sensitivity is the larger response.
        let mut by_speed = cfg.clone();
        by_speed.maneuver.speed *= 1.0 + PERTURBATION;
        let mut by_brake = cfg.clone();
        by_brake.maneuver.brake_front_nm *= 1.0 + PERTURBATION;
        by_brake.maneuver.brake_rear_nm *= 1.0 + PERTURBATION;
        let probes = [
            cpu.evaluate(&by_speed, &batch)?,
            cpu.evaluate(&by_brake, &batch)?,
        ];
        cpu_perturbed.extend((0..batch.len()).map(|i| [probes[0][i], probes[1][i]]));
        let t = Instant::now();
        gpu_all.extend(gpu.evaluate(&cfg, &batch)?);
        gpu_wall += t.elapsed().as_secs_f64();
    }
    let u0 = base.maneuver.speed;
    let mut mismatches = 0;
    let mut both = 0;
    let (mut ill, mut ill_worst) = (0usize, 0.0f64);
    let mut diffs: Vec<Vec<(f64, usize)>> = vec![Vec::new(); METRIC_NAMES.len()];
    for (i, (c, g)) in cpu_all.iter().zip(&gpu_all).enumerate() {
        match (c.diverged, g.diverged) {
            (true, true) => both += 1,
            (false, false) => {
                let (cv, gv) = (c.metrics.to_array(), g.metrics.to_array());
                let probes = &cpu_perturbed[i];
                let lane: Vec<(f64, f64, f64)> = (0..cv.len())
                    .map(|k| {
                        let sens = probes
                            .iter()
                            .map(|p| {
                                if p.diverged {
                                    f64::INFINITY
                                } else {
                                    metric_diff(k, p.metrics.to_array()[k], cv[k], u0)
                                }
                            })
                            .fold(0.0, f64::max);
                        (
                            metric_diff(k, gv[k], cv[k], u0),
                            sens,
                            tolerance_of(METRIC_NAMES[k].0),
                        )
                    })
                    .collect();
                if lane
                    .iter()
                    .any(|&(_, sens, tol)| sens * SENSITIVITY_FACTOR > tol)
                {
                    ill += 1;
                    for &(d, sens, tol) in &lane {
                        if d > tol {
                            ill_worst =
                                ill_worst.max(if sens > 0.0 { d / sens } else { f64::INFINITY });
                        }
                    }
                } else {
                    for (k, &(d, _, _)) in lane.iter().enumerate() {
                        diffs[k].push((d, i));
                    }
                }
            }
            _ => mismatches += 1,
        }
    }
    let mut metrics = Vec::new();
    let mut max_rel: f64 = 0.0;
    let mut pass = mismatches == 0 && 2 * ill <= cpu_all.len();
    for (k, (name, _)) in METRIC_NAMES.iter().enumerate() {
        let (max, worst) =
            diffs[k].iter().fold(
                (0.0f64, 0usize),
                |acc, &(d, i)| if d > acc.0 { (d, i) } else { acc },
            );
        let vals: Vec<f64> = diffs[k].iter().map(|d| d.0).collect();
        let tol = tolerance_of(name);
        pass &= max <= tol && vals.iter().all(|v| v.is_finite());
        max_rel = max_rel.max(max);
        metrics.push((
            name.to_string(),
            MetricDiff {
                max_rel: max,
                median_rel: median(&vals),
                tolerance: tol,
                worst_lane: worst,
            },
        ));
    }
    Ok(CrosscheckReport {
        lanes: cpu_all.len(),
        seed,
        adapter: gpu.adapter().clone(),
        topologies: PRESET_NAMES.iter().map(|s| s.to_string()).collect(),
        maneuvers: maneuvers.iter().map(|k| k.name().to_string()).collect(),
        metrics,
        max_rel,
        divergence_mismatches: mismatches,
        diverged_both: both,
        ill_conditioned: ill,
        ill_conditioned_worst_ratio: ill_worst,
        cpu_wall_s: cpu_wall,
        gpu_wall_s: gpu_wall,
        pass,
    })
}

impl CrosscheckReport {
    /// The `crosscheck --json` object.
    pub fn to_json(&self) -> serde_json::Value {
        let mut m = serde_json::Map::new();
        for (name, d) in &self.metrics {
            m.insert(name.clone(), serde_json::json!({"max_rel": d.max_rel, "median_rel": d.median_rel, "tolerance": d.tolerance, "worst_lane": d.worst_lane}));
        }
        serde_json::json!({
            "lanes": self.lanes,
            "seed": self.seed,
            "adapter": self.adapter,
            "topologies": self.topologies,
            "maneuvers": self.maneuvers,
            "metrics": m,
            "max_rel": self.max_rel,
            "tolerance": {"rms": RMS_TOLERANCE, "peak": PEAK_TOLERANCE},
            "divergence_mismatches": self.divergence_mismatches,
            "diverged_both": self.diverged_both,
            "ill_conditioned": {"lanes": self.ill_conditioned,
                "worst_ratio_to_sensitivity": self.ill_conditioned_worst_ratio,
                "perturbation": PERTURBATION, "sensitivity_factor": SENSITIVITY_FACTOR},
            "cpu_wall_s": self.cpu_wall_s,
            "gpu_wall_s": self.gpu_wall_s,
            "pass": self.pass,
        })
    }

    /// A readable table.
    pub fn table(&self) -> String {
        let mut s = format!(
            "isdlab crosscheck: {} lanes (seed {}), topologies {}, manoeuvres {}\nadapter: {} ({}, {}, {})\n",
            self.lanes,
            self.seed,
            self.topologies.join(" "),
            self.maneuvers.join(", "),
            self.adapter.name,
            self.adapter.driver,
            self.adapter.backend,
            self.adapter.device_type
        );
        s.push_str(&format!(
            "{:<18} {:>12} {:>12} {:>10}  {}\n",
            "metric", "max rel", "median rel", "tolerance", ""
        ));
        for (name, d) in &self.metrics {
            let ok = if d.max_rel <= d.tolerance {
                "ok"
            } else {
                "FAIL"
            };
            s.push_str(&format!(
                "{name:<18} {:>12.3e} {:>12.3e} {:>10.0e}  {ok}\n",
                d.max_rel, d.median_rel, d.tolerance
            ));
        }
        s.push_str(&format!(
            "ill-conditioned lanes {} of {} (a {PERTURBATION:.0e} change of the initial speed or the \
             brake torques moves a metric by over a tenth of its tolerance; not in the table): \
             worst GPU difference beyond tolerance {:.1}× the lane's own sensitivity\n",
            self.ill_conditioned, self.lanes, self.ill_conditioned_worst_ratio
        ));
        s.push_str(&format!(
            "divergence mismatches {}, diverged on both {}; cpu {:.2} s, gpu {:.2} s\n{}\n",
            self.divergence_mismatches,
            self.diverged_both,
            self.cpu_wall_s,
            self.gpu_wall_s,
            if self.pass { "PASS" } else { "FAIL" }
        ));
        s
    }
}
