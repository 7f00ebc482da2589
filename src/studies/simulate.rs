//! One simulation end to end, as `isdlab simulate` runs it: configuration,
//! topology and road seed in; metrics, optional time series and a report out.

use std::sync::Arc;
use std::time::Instant;

use serde_json::{json, Value};

use crate::config::{Config, SUSPENSION_PARAM_NAMES};
use crate::engine::batch::LaneResult;
use crate::engine::cpu::{make_road, simulate_lane, RunOptions};
use crate::engine::dynamics::ModelContext;
use crate::engine::error::EngineError;
use crate::engine::gpu::{AdapterSummary, GpuBackend};
use crate::engine::lane::Lane;
use crate::engine::metrics::METRIC_NAMES;
use crate::engine::timeseries::TimeSeries;
use crate::json::json_number;
use crate::model::network::Topology;

/// What to simulate.
#[derive(Clone, Debug)]
pub struct SimulationRequest {
    pub config: Config,
    pub topology: Arc<Topology>,
    pub road_seed: u64,
    /// Record a time series every this many steps.
    pub record_every: Option<usize>,
}

/// What came out.
#[derive(Clone, Debug)]
pub struct SimulationOutput {
    pub request: SimulationRequest,
    pub result: LaneResult,
    pub timeseries: Option<TimeSeries>,
    pub backend: &'static str,
    /// The GPU adapter, when the GPU backend ran it.
    pub adapter: Option<AdapterSummary>,
    pub wall_time_s: f64,
}

/// Runs one simulation on the CPU reference backend.
pub fn run_simulation(req: SimulationRequest) -> Result<SimulationOutput, EngineError> {
    req.config.validate()?;
    let start = Instant::now();
    let ctx = ModelContext::new(&req.config);
    let road = make_road(&req.config, &ctx, req.road_seed)?;
    let lane = Lane {
        topology: req.topology.clone(),
        params: req.config.suspension,
        road_seed: req.road_seed,
    };
    let (result, timeseries) = simulate_lane(
        &req.config,
        &ctx,
        &lane,
        &road,
        RunOptions {
            record_every: req.record_every,
        },
    )?;
    Ok(SimulationOutput {
        request: req,
        result,
        timeseries,
        backend: "cpu",
        adapter: None,
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}

/// Runs one simulation on the GPU backend. With a time series requested,
/// the lane's states come from the GPU and its derived signals are
/// evaluated from them on the host.
pub fn run_simulation_gpu(
    req: SimulationRequest,
    gpu: &mut GpuBackend,
) -> Result<SimulationOutput, EngineError> {
    req.config.validate()?;
    let start = Instant::now();
    let lane = Lane {
        topology: req.topology.clone(),
        params: req.config.suspension,
        road_seed: req.road_seed,
    };
    let lanes = [lane.clone()];
    let every = req.record_every.unwrap_or(1).max(1);
    let traced: Vec<usize> = if req.record_every.is_some() {
        vec![0]
    } else {
        vec![]
    };
    let (results, traces) = gpu.evaluate_traced(&req.config, &lanes, &traced, every)?;
    let timeseries = match traces.get(&0) {
        Some(rows) => Some(GpuBackend::trace_to_timeseries(
            &req.config,
            &lane,
            rows,
            every,
        )?),
        None => None,
    };
    Ok(SimulationOutput {
        request: req,
        result: results[0],
        timeseries,
        backend: "gpu",
        adapter: Some(gpu.adapter().clone()),
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}

impl SimulationOutput {
    /// The JSON report (the `simulate --json` contract plus context fields).
    pub fn to_json(&self) -> Value {
        let cfg = &self.request.config;
        let mut params = serde_json::Map::new();
        for name in SUSPENSION_PARAM_NAMES {
            params.insert(
                name.to_string(),
                json_number(cfg.suspension.get(name).unwrap_or(f64::NAN)),
            );
        }
        let mut v = json!({
            "topology": self.request.topology.name,
            "expression": self.request.topology.expression,
            "maneuver": cfg.maneuver.kind.name(),
            "backend": self.backend,
            "road_seed": self.request.road_seed,
            "road_class": cfg.road.class.map(|c| c.letter().to_string()).unwrap_or_else(|| "none".into()),
            "road_frame": cfg.road.frame.name(),
            "road_gd_n0": cfg.road.gd_n0_effective(),
            "geometric_load_transfer": cfg.vehicle.geometric_load_transfer,
            "metrics_start_s": cfg.metrics.start_s,
            "dt": cfg.integrator.dt,
            "duration": cfg.maneuver.duration(),
            "params": params,
            "metrics": self.result.metrics.to_json(),
            "diverged": self.result.diverged,
            "diverged_at_s": self.result.diverged_at_s,
            "wall_time_s": self.wall_time_s,
        });
        if let Some(a) = &self.adapter {
            v["adapter"] = serde_json::to_value(a).unwrap_or(Value::Null);
        }
        v
    }

    /// A readable table.
    pub fn table(&self) -> String {
        let cfg = &self.request.config;
        let mut s = String::new();
        s.push_str(&format!(
            "isdlab simulate: topology {} ({}), manoeuvre {}, road class {} seed {}, dt {} s, {} s, backend {}\n",
            self.request.topology.name,
            self.request.topology.expression,
            cfg.maneuver.kind.name(),
            cfg.road.class.map(|c| c.letter().to_string()).unwrap_or_else(|| "none".into()),
            self.request.road_seed,
            cfg.integrator.dt,
            cfg.maneuver.duration(),
            self.backend
        ));
        if let Some(a) = &self.adapter {
            s.push_str(&format!(
                "adapter: {} ({}, {}, {})\n",
                a.name, a.driver, a.backend, a.device_type
            ));
        }
        if self.result.diverged {
            s.push_str(&format!(
                "DIVERGED at t = {:.3} s: the lane left the valid state region; no metrics\n",
                self.result.diverged_at_s.unwrap_or(f64::NAN)
            ));
        }
        s.push_str(&format!("{:<18} {:>14}  {}\n", "metric", "value", "unit"));
        for ((name, unit), v) in METRIC_NAMES.iter().zip(self.result.metrics.to_array()) {
            s.push_str(&format!("{name:<18} {v:>14.6}  {unit}\n"));
        }
        s.push_str(&format!("wall time {:.3} s\n", self.wall_time_s));
        s
    }
}
