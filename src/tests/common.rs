//! Shared helpers of the unit tests of src/tests: a preset's topology,
//! one lane run with every step recorded, a time series' columns, free
//! decays, and whether the tests run under CI.

use std::sync::Arc;

use crate::config::Config;
use crate::engine::cpu::{make_road, simulate_lane, RunOptions};
use crate::engine::dynamics::ModelContext;
use crate::engine::timeseries::TimeSeries;
use crate::engine::{Lane, LaneResult};
use crate::model::maneuver::ManeuverKind;
use crate::model::network::{resolve, Topology};
use crate::model::road::RoadProfile;

pub(super) fn topology(name: &str) -> Arc<Topology> {
    Arc::new(resolve(name).expect("preset"))
}

/// A config on a flat road with the given manoeuvre.
pub(super) fn flat(kind: ManeuverKind) -> Config {
    let mut cfg = Config::default();
    cfg.road.class = None;
    cfg.maneuver.kind = kind;
    cfg
}

/// Runs one lane and records every step.
pub(super) fn run(cfg: &Config, topo: &str) -> (LaneResult, TimeSeries) {
    let ctx = ModelContext::new(cfg);
    let road = make_road(cfg, &ctx, cfg.road.seed).expect("road");
    run_on(cfg, topo, &road)
}

pub(super) fn run_on(cfg: &Config, topo: &str, road: &RoadProfile) -> (LaneResult, TimeSeries) {
    cfg.validate().expect("valid config");
    let ctx = ModelContext::new(cfg);
    let lane = Lane {
        topology: topology(topo),
        params: cfg.suspension,
        road_seed: cfg.road.seed,
    };
    let (r, ts) = simulate_lane(
        cfg,
        &ctx,
        &lane,
        road,
        RunOptions {
            record_every: Some(1),
            ..RunOptions::default()
        },
    )
    .expect("simulate");
    (r, ts.expect("time series"))
}

/// Column of a time series; panics with the name if missing.
pub(super) fn col(ts: &TimeSeries, name: &str) -> Vec<f64> {
    ts.column(name)
        .unwrap_or_else(|| panic!("no column {name}"))
}

/// Value of a column at time t (nearest sample).
pub(super) fn at(ts: &TimeSeries, name: &str, t: f64) -> f64 {
    let time = col(ts, "time_s");
    let v = col(ts, name);
    let i = time
        .iter()
        .position(|&x| x >= t - 1e-9)
        .unwrap_or(time.len() - 1);
    v[i]
}

/// Damped frequency (Hz) and damping ratio of a free decay x(t) (from
/// rest at a displaced position), from successive peaks.
pub(super) fn free_decay(t: &[f64], x: &[f64]) -> (f64, f64) {
    // Peaks of |x| with alternating sign: half-period spacing.
    let mut peaks: Vec<(f64, f64)> = Vec::new();
    for i in 1..x.len() - 1 {
        if (x[i] > x[i - 1] && x[i] >= x[i + 1]) || (x[i] < x[i - 1] && x[i] <= x[i + 1]) {
            // Parabola through the three samples (uniform spacing).
            let (a, b, c) = (x[i - 1], x[i], x[i + 1]);
            let denom = a - 2.0 * b + c;
            let off = if denom != 0.0 {
                0.5 * (a - c) / denom
            } else {
                0.0
            };
            let dt = t[i + 1] - t[i];
            peaks.push((t[i] + off * dt, b - 0.25 * (a - c) * off));
        }
    }
    assert!(peaks.len() >= 3, "too few peaks: {peaks:?}");
    let half_period = (peaks[2].0 - peaks[0].0) / 2.0;
    let fd = 1.0 / (2.0 * half_period);
    // Logarithmic decrement over one full period.
    let delta = (peaks[0].1 / peaks[2].1).abs().ln();
    let zeta = delta / (4.0 * std::f64::consts::PI * std::f64::consts::PI + delta * delta).sqrt();
    (fd, zeta)
}

/// True under CI (CI set, and not "false" or "0"): a GPU test that finds
/// no adapter must fail there, not skip.
pub(super) fn under_ci() -> bool {
    std::env::var("CI")
        .map(|v| !v.is_empty() && v != "false" && v != "0")
        .unwrap_or(false)
}
