//! One simulation end to end, as `isdlab simulate` runs it: configuration,
//! topology and road seed in; metrics, optional time series and a report out.

use std::sync::Arc;
use std::time::Instant;

use serde_json::{json, Value};

use crate::config::{Config, SUSPENSION_PARAM_NAMES};
use crate::engine::batch::BatchEvaluator;
use crate::engine::batch::LaneResult;
use crate::engine::cpu::{make_road, simulate_lane, RunOptions};
use crate::engine::dynamics::ModelContext;
use crate::engine::error::EngineError;
use crate::engine::gpu::{AdapterSummary, GpuBackend};
use crate::engine::lane::Lane;
use crate::engine::metrics::{METRICS, METRIC_NAMES};
use crate::engine::timeseries::TimeSeries;
use crate::json::json_number;
use crate::model::network::Topology;
use crate::model::suspension::SuspensionParam;
use crate::studies::design::fixed;
use crate::studies::ensemble::{summarise, Ensemble, EnsembleError};
use crate::studies::montecarlo::{MonteCarlo, Summary};
use crate::studies::scan::csv_number;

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
    /// Statistics over road realisations and perturbed parameters, when
    /// asked for (`--roads`, `--perturb`).
    /// The config file the run's settings came from, if any (for the
    /// table's header).
    pub config_file: Option<String>,
    pub monte_carlo: Option<MonteCarloResult>,
    /// The same run with another topology (`--compare`), e.g. passive.
    pub compare: Option<Box<SimulationOutput>>,
    /// Where the element values came from, for the header: "the
    /// configuration's", "--params", "the design's", …
    pub values_from: String,
    /// The design id of the run ([`crate::studies::design`]): its network,
    /// values and conditions.
    pub design_id: String,
    /// With `--design`: the re-run against the design's recorded values.
    pub rerun: Option<crate::studies::design::RerunCheck>,
}

/// The design id of a run of `topology` at `config`'s values under the
/// Monte Carlo set `mc`; `on_top` names the values set over each
/// realisation's (a design's), the others follow the configuration.
pub(crate) fn simulation_design_id(
    config: &Config,
    topology: &Topology,
    mc: &MonteCarlo,
    on_top: &[&'static SuspensionParam],
) -> String {
    let ids = crate::studies::design::DesignIds::new(&crate::studies::design::Conditions::new(
        config, mc,
    ));
    let drawn = ids.drawn(&topology.network, on_top);
    ids.id(&topology.network, &config.suspension, &drawn)
}

/// One topology and parameter set over the realisations of a Monte Carlo
/// set.
#[derive(Clone, Debug)]
pub struct MonteCarloResult {
    pub mc: MonteCarlo,
    /// Per realisation.
    pub results: Vec<LaneResult>,
    /// Per realisation, the values drawn for the perturbed keys.
    pub drawn: Vec<Vec<f64>>,
    /// Per metric ([`METRIC_NAMES`] order), over the realisations that did
    /// not diverge.
    pub summaries: Vec<Summary>,
}

/// Evaluates one lane's topology and parameters on every realisation:
/// each realisation's suspension values (the configuration's, with any
/// perturbed key drawn), with `on_top` set over them (a design's own
/// values, as the row they came from set them).
pub(crate) fn run_monte_carlo(
    config: &Config,
    topology: Arc<Topology>,
    mc: &MonteCarlo,
    on_top: &[(&'static SuspensionParam, f64)],
    backend: &mut dyn BatchEvaluator,
) -> Result<MonteCarloResult, EnsembleError> {
    let mut out = Ensemble::new(config, mc)?.evaluate(backend, 1, |_, road_seed, base| {
        let mut params = *base;
        for (p, v) in on_top {
            p.assign(&mut params, *v);
        }
        Lane {
            topology: topology.clone(),
            params,
            road_seed,
        }
    })?;
    let results = out.results.remove(0);
    Ok(MonteCarloResult {
        mc: mc.clone(),
        summaries: summarise(&results),
        results,
        drawn: out.drawn,
    })
}

impl MonteCarloResult {
    /// The `monte_carlo` object of `simulate --json`.
    pub(crate) fn to_json(&self) -> Value {
        let pick = |f: &dyn Fn(&Summary) -> f64| {
            let mut m = serde_json::Map::new();
            for ((name, _), s) in METRIC_NAMES.iter().zip(&self.summaries) {
                m.insert(name.to_string(), json_number(f(s)));
            }
            Value::Object(m)
        };
        let diverged = self.results.iter().filter(|r| r.diverged).count();
        json!({
            "roads": self.mc.roads,
            "road_seed_base": self.mc.road_seed_base,
            "perturb": self.mc.perturb,
            "perturb_seed": self.mc.perturb_seed,
            "realisations": self.results.len() - diverged,
            "diverged": diverged,
            "mean": pick(&|s| s.mean),
            "sd": pick(&|s| s.sd),
            "ci95_low": pick(&|s| s.ci95_low),
            "ci95_high": pick(&|s| s.ci95_high),
        })
    }

    /// samples.csv: one row per realisation, each with the design id of
    /// the run (`design`).
    pub(crate) fn samples_csv(&self, design: &str) -> String {
        let mut cols = vec!["realisation".to_string(), "road_seed".to_string()];
        cols.extend(self.mc.perturb.iter().map(|p| p.key.clone()));
        cols.extend(METRIC_NAMES.iter().map(|(n, _)| n.to_string()));
        cols.push("diverged".into());
        cols.push("design".into());
        let mut s = cols.join(",") + "\n";
        for (r, res) in self.results.iter().enumerate() {
            let mut row = vec![r.to_string(), self.mc.road_seed(r).to_string()];
            row.extend(self.drawn[r].iter().map(|v| csv_number(*v)));
            row.extend(res.metrics.to_array().map(csv_number));
            row.push((res.diverged as u8).to_string());
            row.push(design.to_string());
            s.push_str(&row.join(","));
            s.push('\n');
        }
        s
    }
}

/// Runs one simulation on the CPU reference backend.
pub(crate) fn run_simulation(req: SimulationRequest) -> Result<SimulationOutput, EngineError> {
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
            ..RunOptions::default()
        },
    )?;
    Ok(SimulationOutput {
        request: req,
        result,
        timeseries,
        backend: "cpu",
        adapter: None,
        wall_time_s: start.elapsed().as_secs_f64(),
        config_file: None,
        monte_carlo: None,
        compare: None,
        values_from: String::new(),
        design_id: String::new(),
        rerun: None,
    })
}

/// The most steps a GPU time series traces at every step (about 70 MB of
/// states); longer runs trace every `--every` steps.
pub(crate) const FULL_RATE_TRACE_STEPS: usize = 200_000;

/// Runs one simulation on the GPU backend. With a time series requested,
/// the lane's states come from the GPU and its derived signals are
/// evaluated from them on the host.
pub(crate) fn run_simulation_gpu(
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
    // Every step where the trace stays small, so that the spectra see the
    // full-rate signal whatever `every` is; beyond, every `every` steps.
    let trace_every = if req.config.step_count() <= FULL_RATE_TRACE_STEPS {
        1
    } else {
        every
    };
    let (results, traces) = gpu.evaluate_traced(&req.config, &lanes, &traced, trace_every)?;
    let timeseries = match traces.get(&0) {
        Some(rows) => Some(GpuBackend::trace_to_timeseries(
            &req.config,
            &lane,
            rows,
            trace_every,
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
        config_file: None,
        monte_carlo: None,
        compare: None,
        values_from: String::new(),
        design_id: String::new(),
        rerun: None,
    })
}

impl SimulationOutput {
    /// Every suspension value of the run (`Kf` … `br`, and the network's
    /// indexed ones), as `params` of the JSON holds them.
    fn params_json(&self) -> Value {
        let cfg = &self.request.config;
        let mut params = serde_json::Map::new();
        for name in SUSPENSION_PARAM_NAMES {
            params.insert(
                name.to_string(),
                json_number(cfg.suspension.get(name).unwrap_or(f64::NAN)),
            );
        }
        // The indexed elements' values of the network (k1f, …), as used.
        for p in crate::model::suspension::network_params(&self.request.topology.network) {
            if p.is_indexed() {
                params.insert(p.name.to_string(), json_number(p.value(&cfg.suspension)));
            }
        }
        Value::Object(params)
    }

    /// The network's own values, as `--params` takes them.
    pub(crate) fn values_text(&self) -> String {
        let v = crate::studies::design::network_values(
            &self.request.topology.network,
            &self.request.config.suspension,
        );
        crate::studies::design::params_text(v.iter().map(|(n, v)| (n.as_str(), *v)))
    }

    /// The JSON report (the `simulate --json` contract plus context fields).
    pub fn to_json(&self) -> Value {
        let cfg = &self.request.config;
        let params = self.params_json();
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
            "values": self.values_text(),
            "values_from": self.values_from,
            "design": self.design_id,
            "metrics": self.result.metrics.to_json(),
            "diverged": self.result.diverged,
            "diverged_at_s": self.result.diverged_at_s,
            "wall_time_s": self.wall_time_s,
        });
        if let Some(a) = &self.adapter {
            v["adapter"] = serde_json::to_value(a).unwrap_or(Value::Null);
        }
        if let Some(mc) = &self.monte_carlo {
            v["monte_carlo"] = mc.to_json();
        }
        if let Some(r) = &self.rerun {
            v["design_check"] = r.to_json();
        }
        if let Some(c) = &self.compare {
            v["compare"] = json!({
                "topology": c.request.topology.name,
                "expression": c.request.topology.expression,
                "params": c.params_json(),
                "values": c.values_text(),
                "values_from": c.values_from,
                "design": c.design_id,
                "metrics": c.result.metrics.to_json(),
                "diverged": c.result.diverged,
                "monte_carlo": c.monte_carlo.as_ref().map(|m| m.to_json()),
            });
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
        if let Some(f) = &self.config_file {
            s.push_str(&format!("config: {f}\n"));
        }
        s.push_str(&format!(
            "values: {} ({}); design {}\n",
            self.values_text(),
            self.values_from,
            self.design_id
        ));
        if let Some(c) = &self.compare {
            s.push_str(&format!(
                "compare: {} ({}) at {} ({})\n",
                c.request.topology.name,
                c.request.topology.expression,
                c.values_text(),
                c.values_from
            ));
        }
        let differs = cfg.differences_from_default();
        if !differs.is_empty() {
            let d: Vec<String> = differs.iter().map(|(k, v)| format!("{k} = {v}")).collect();
            s.push_str(&format!("differs from the defaults: {}\n", d.join(", ")));
        }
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
        let compare = self.compare.as_ref().map(|c| c.result.metrics.to_array());
        if let Some(c) = &self.compare {
            s.push_str(&format!(
                "{:<18} {:>14}  {:<8} {:>14} {:>9}\n",
                "metric", self.request.topology.name, "unit", c.request.topology.name, "change"
            ));
        } else {
            s.push_str(&format!("{:<18} {:>14}  {}\n", "metric", "value", "unit"));
        }
        for (k, ((name, unit), v)) in METRIC_NAMES
            .iter()
            .zip(self.result.metrics.to_array())
            .enumerate()
        {
            match compare {
                // A change is reported where lower is better (a change
                // relative to a speed near rest means nothing).
                Some(c) if !METRICS[k].lower_is_better || c[k].abs() < 1e-9 => {
                    s.push_str(&format!(
                        "{name:<18} {:>14}  {unit:<8} {:>14} {:>9}\n",
                        fixed(v),
                        fixed(c[k]),
                        "-"
                    ))
                }
                Some(c) => s.push_str(&format!(
                    "{name:<18} {:>14}  {unit:<8} {:>14} {:>+8.1}%\n",
                    fixed(v),
                    fixed(c[k]),
                    100.0 * (v / c[k] - 1.0)
                )),
                None => s.push_str(&format!("{name:<18} {:>14}  {unit}\n", fixed(v))),
            }
        }
        if !self.result.diverged {
            let av = self.result.metrics.av;
            s.push_str(&format!(
                "comfort (ISO 2631-1 Annex C): a_v = {} m/s² at the seat ({}, {}, {}) m: {}\n",
                fixed(av),
                cfg.comfort.seat_x_m,
                cfg.comfort.seat_y_m,
                cfg.comfort.seat_z_m,
                crate::dsp::iso2631::comfort_reaction(av)
            ));
        }
        if let Some(mc) = &self.monte_carlo {
            let diverged = mc.results.iter().filter(|r| r.diverged).count();
            s.push_str(&format!(
                "over {} realisations ({} diverged; roads from seed {}, {} perturbed key(s)):\n{:<18} {:>14} {:>14} {:>30}\n",
                mc.results.len(),
                diverged,
                mc.mc.road_seed_base,
                mc.mc.perturb.len(),
                "metric",
                "mean",
                "sd",
                "95 % CI of the mean"
            ));
            for ((name, _), sm) in METRIC_NAMES.iter().zip(&mc.summaries) {
                s.push_str(&format!(
                    "{name:<18} {:>14} {:>14}   [{}, {}]\n",
                    fixed(sm.mean),
                    fixed(sm.sd),
                    fixed(sm.ci95_low),
                    fixed(sm.ci95_high)
                ));
            }
        }
        if let Some(r) = &self.rerun {
            s.push_str(&r.table());
        }
        s.push_str(&format!("wall time {:.3} s\n", self.wall_time_s));
        s
    }
}
