//! The paper's suspension optimisation (docs/model.md §7) as a [`Problem`]: one
//! batch of lanes per generation through any [`BatchEvaluator`].
//!
//! Variables: the front and rear values of the network's elements within
//! the box (`network_params`: [k_f, k_r, c_f, c_r, b_f, b_r] for the
//! paper's layouts, c and b only without an auxiliary spring; k1f, k1r, …
//! for indexed elements); objectives and constraints by metric name
//! (`[problem]`, [`Goals`]), by default the seed study's: BA, RA, PA
//! minimised; BA < BA_p, RA < RA_p, PA < PA_p, DTL ≤ DTL_p, SWS ≤ SWS_p
//! against the passive suspension on the same vehicle and road, written as
//! g = metric/passive − 1 ≤ 0 (relative, so they are comparable). A strict
//! inequality is met by requiring g ≤ −1e-9. A lane that diverges is
//! infeasible (violation 1e3 per constraint) with objectives 1e9.

use std::sync::Arc;

use crate::config::Config;
use crate::engine::batch::{BatchEvaluator, LaneResult};
use crate::engine::lane::Lane;
use crate::engine::metrics::Metrics;
use crate::model::network::Topology;
use crate::model::suspension::{network_params, SuspensionParam};

use crate::engine::metrics::METRIC_NAMES;
use crate::opt::{Evaluated, OptError, Problem};
use crate::studies::ensemble::{summarise, Ensemble, EnsembleError, LaneRequest};
pub(crate) use crate::studies::goals::Goals;
use crate::studies::montecarlo::MonteCarlo;

/// An ensemble's error inside the optimiser: engine errors keep their
/// kind, a bad configuration is the engine's configuration error.
impl From<EnsembleError> for OptError {
    fn from(e: EnsembleError) -> OptError {
        match e {
            EnsembleError::Engine(e) => OptError::Engine(e),
            EnsembleError::Config(c) => OptError::Engine(c.into()),
        }
    }
}

/// Everything that defines the suspension problem of one network except
/// the backend that evaluates it: the configuration, network, road,
/// passive reference, optimised parameters and Monte Carlo set. Islands of
/// a network search share one backend, so each holds a model and the
/// search evaluates their lanes together (`SuspensionModel::lane_requests`,
/// `SuspensionModel::evaluations`).
#[derive(Clone, Debug)]
pub struct SuspensionModel {
    pub config: Config,
    pub topology: Arc<Topology>,
    pub road_seed: u64,
    pub passive: Metrics,
    /// The backend's name ("cpu" or "gpu"), part of the fingerprint.
    pub backend_name: &'static str,
    /// The optimised parameters' table entries ([`network_params`]),
    /// resolved once: a decision vector goes straight into the lane's
    /// parameters.
    setters: Vec<&'static SuspensionParam>,
    /// Robust design: objectives and constraints on the means over these
    /// realisations (None: the one road of `road_seed`).
    monte_carlo: Option<MonteCarlo>,
    /// The objectives and constraints (`config.problem`, resolved).
    goals: Goals,
}

/// The suspension problem of one network on a backend: `isdlab optimize
/// --topology`'s variables, box, objectives and constraints against its
/// passive reference, as an [`crate::opt::Problem`] any optimiser can
/// drive (`app::optimize::suspension_problem` builds one that owns its
/// backend).
pub struct SuspensionProblem<'a> {
    model: SuspensionModel,
    backend: Evaluator<'a>,
}

/// The backend a problem evaluates on: borrowed, or its own.
enum Evaluator<'a> {
    Borrowed(&'a mut dyn BatchEvaluator),
    Owned(Box<crate::engine::open::Backend>),
}

impl<'a> std::ops::Deref for Evaluator<'a> {
    type Target = dyn BatchEvaluator + 'a;
    fn deref(&self) -> &Self::Target {
        match self {
            Evaluator::Borrowed(b) => &**b,
            Evaluator::Owned(b) => b.as_ref(),
        }
    }
}

impl std::ops::DerefMut for Evaluator<'_> {
    fn deref_mut(&mut self) -> &mut Self::Target {
        match self {
            Evaluator::Borrowed(b) => &mut **b,
            Evaluator::Owned(b) => b.as_mut(),
        }
    }
}

impl std::ops::Deref for SuspensionProblem<'_> {
    type Target = SuspensionModel;
    fn deref(&self) -> &SuspensionModel {
        &self.model
    }
}

/// The passive reference on one road: one lane.
pub(crate) fn passive_metrics(
    config: &Config,
    road_seed: u64,
    backend: &mut dyn BatchEvaluator,
) -> Result<Metrics, OptError> {
    config
        .validate()
        .map_err(crate::engine::EngineError::from)?;
    let passive_topology =
        Arc::new(crate::model::network::preset("passive").expect("preset passive exists"));
    let lane = Lane {
        topology: passive_topology,
        params: config.suspension,
        road_seed,
    };
    let r = backend.evaluate(config, &[lane])?;
    if r[0].diverged {
        return Err(OptError::Setting {
            field: "passive reference".into(),
            value: "diverged".into(),
            allowed: "a passive run that stays stable (check the manoeuvre and vehicle)".into(),
        });
    }
    Ok(r[0].metrics)
}

/// The passive reference of robust design: the mean over the realisations.
pub(crate) fn passive_mean(
    config: &Config,
    mc: &MonteCarlo,
    backend: &mut dyn BatchEvaluator,
) -> Result<Metrics, OptError> {
    let (passive, diverged) = Ensemble::new(config, mc)?.passive(backend)?;
    if diverged > 0 || passive.to_array().iter().any(|v| !v.is_finite()) {
        return Err(OptError::Setting {
            field: "passive reference".into(),
            value: "diverged".into(),
            allowed: "a passive run that stays stable on every realisation".into(),
        });
    }
    Ok(passive)
}

/// The passive reference of every study against `mc`: the mean over its
/// realisations for a statistical set ([`passive_mean`]), else the one
/// run on its road ([`passive_metrics`]).
pub(crate) fn passive_reference(
    config: &Config,
    mc: &MonteCarlo,
    backend: &mut dyn BatchEvaluator,
) -> Result<Metrics, OptError> {
    if mc.is_statistical() {
        passive_mean(config, mc, backend)
    } else {
        passive_metrics(config, mc.road_seed_base, backend)
    }
}

impl<'a> SuspensionProblem<'a> {
    /// Builds the problem and simulates the passive reference.
    pub(crate) fn new(
        config: Config,
        topology: Arc<Topology>,
        road_seed: u64,
        backend: &'a mut dyn BatchEvaluator,
    ) -> Result<SuspensionProblem<'a>, OptError> {
        Self::on(config, topology, road_seed, Evaluator::Borrowed(backend))
    }

    /// The problem on `backend`, its passive reference simulated there.
    fn on(
        config: Config,
        topology: Arc<Topology>,
        road_seed: u64,
        mut backend: Evaluator<'a>,
    ) -> Result<SuspensionProblem<'a>, OptError> {
        Goals::of_config(&config).map_err(crate::engine::EngineError::from)?;
        let passive = passive_metrics(&config, road_seed, &mut *backend)?;
        let model =
            SuspensionModel::new(config, topology, road_seed, passive, backend.backend_name())?;
        Ok(SuspensionProblem { model, backend })
    }

    /// A problem of a model built before (an island of a network search).
    pub(crate) fn of_model(model: SuspensionModel, backend: &'a mut dyn BatchEvaluator) -> Self {
        SuspensionProblem {
            model,
            backend: Evaluator::Borrowed(backend),
        }
    }

    /// Robust design over a Monte Carlo set: the passive reference becomes
    /// the mean over the realisations, every point is evaluated on all of
    /// them, objectives and constraints apply to the means, and each
    /// point's spread (sd) is reported. A point that diverges on any
    /// realisation is infeasible.
    pub(crate) fn with_monte_carlo(mut self, mc: MonteCarlo) -> Result<Self, OptError> {
        if !mc.is_statistical() {
            return Ok(self);
        }
        let passive = passive_mean(&self.model.config, &mc, &mut *self.backend)?;
        self.model = self.model.with_monte_carlo(mc, passive);
        Ok(self)
    }
}

impl SuspensionProblem<'static> {
    /// Builds the problem on a backend of its own and simulates the
    /// passive reference.
    pub(crate) fn owning(
        config: Config,
        topology: Arc<Topology>,
        road_seed: u64,
        backend: crate::engine::open::Backend,
    ) -> Result<SuspensionProblem<'static>, OptError> {
        Self::on(
            config,
            topology,
            road_seed,
            Evaluator::Owned(Box::new(backend)),
        )
    }
}

impl SuspensionModel {
    /// The problem of `topology` against a passive reference simulated
    /// before ([`passive_metrics`]); an error where `config.problem` names
    /// no metric of the schema.
    pub(crate) fn new(
        config: Config,
        topology: Arc<Topology>,
        road_seed: u64,
        passive: Metrics,
        backend_name: &'static str,
    ) -> Result<SuspensionModel, OptError> {
        let setters = network_params(&topology.network);
        let goals = Goals::of_config(&config).map_err(crate::engine::EngineError::from)?;
        Ok(SuspensionModel {
            passive,
            config,
            topology,
            road_seed,
            backend_name,
            setters,
            monte_carlo: None,
            goals,
        })
    }

    /// The objectives and constraints.
    pub(crate) fn goals(&self) -> &Goals {
        &self.goals
    }

    /// Robust design on `mc` (statistical) against its passive mean
    /// ([`passive_mean`]); a non-statistical set changes nothing.
    pub(crate) fn with_monte_carlo(
        mut self,
        mc: MonteCarlo,
        passive_mean: Metrics,
    ) -> SuspensionModel {
        if mc.is_statistical() {
            self.passive = passive_mean;
            self.monte_carlo = Some(mc);
        }
        self
    }

    /// The lane of decision vector `x` on a road, from base parameters.
    fn lane(&self, x: &[f64], road_seed: u64, base: &crate::config::SuspensionParams) -> Lane {
        let mut p = *base;
        for (param, &v) in self.setters.iter().zip(x) {
            // Inside the box (the optimiser bounds it); the lane's build
            // validates the whole set.
            param.assign(&mut p, v);
        }
        Lane {
            topology: self.topology.clone(),
            params: p,
            road_seed,
        }
    }

    /// The backend calls that evaluate `xs`: one call on the problem's road;
    /// with Monte Carlo, one call per group of road realisations (point
    /// major) or, with perturbed keys, one per realisation. Two models of
    /// the same configuration, road and Monte Carlo set give requests of the
    /// same configurations in the same order, so their lanes can share the
    /// calls.
    pub(crate) fn lane_requests(&self, xs: &[Vec<f64>]) -> Result<Vec<LaneRequest>, OptError> {
        let base = &self.config.suspension;
        let Some(mc) = &self.monte_carlo else {
            return Ok(vec![LaneRequest {
                config: self.config.clone(),
                lanes: xs
                    .iter()
                    .map(|x| self.lane(x, self.road_seed, base))
                    .collect(),
            }]);
        };
        let requests = Ensemble::new(&self.config, mc)?
            .requests(xs.len(), |j, road_seed, base| {
                self.lane(&xs[j], road_seed, base)
            })?;
        Ok(requests.calls)
    }

    /// The evaluations of `n` points from the results of their
    /// [`SuspensionModel::lane_requests`], in request order.
    pub(crate) fn evaluations(
        &self,
        n: usize,
        results: Vec<Vec<LaneResult>>,
    ) -> Result<Vec<Evaluated>, OptError> {
        let Some(mc) = &self.monte_carlo else {
            return Ok(results
                .first()
                .map(|r| r.iter().map(|r| self.evaluated(r)).collect())
                .unwrap_or_default());
        };
        // Every point's results on every realisation, in realisation order.
        let per_point = Ensemble::new(&self.config, mc)?.gather(n, results);
        Ok(per_point
            .iter()
            .map(|per_real| {
                let diverged = per_real.iter().any(|r| r.diverged);
                let s = summarise(per_real);
                let mean = LaneResult {
                    metrics: Metrics::from_array(std::array::from_fn(|k| s[k].mean)),
                    diverged,
                    diverged_at_s: None,
                };
                let mut e = self.evaluated(&mean);
                e.extra.extend(self.spread_metrics().iter().map(|n| {
                    if diverged {
                        f64::NAN
                    } else {
                        let k = METRIC_NAMES.iter().position(|(m, _)| m == n).unwrap_or(0);
                        s[k].sd
                    }
                }));
                e
            })
            .collect())
    }

    fn evaluated(&self, r: &LaneResult) -> Evaluated {
        let g = &self.goals;
        let extra = g.constrained();
        if r.diverged {
            return Evaluated {
                f: vec![1e9; g.objectives().len()],
                g: vec![1e3; g.n_constraints()],
                extra: vec![f64::NAN; extra.len()],
            };
        }
        let m = &r.metrics;
        Evaluated {
            f: g.objective_values(m),
            g: g.constraint_values(m, &self.passive),
            extra: extra.iter().map(|n| m.get(n).unwrap_or(f64::NAN)).collect(),
        }
    }

    /// The metrics whose spread over the realisations a robust run reports
    /// per point (extra columns `{name}_sd`): the objectives and the
    /// constrained metrics.
    fn spread_metrics(&self) -> Vec<&'static str> {
        self.goals.reported()
    }

    /// The hypervolume reference point: the passive objectives.
    pub(crate) fn reference_point(&self) -> Vec<f64> {
        self.goals.objective_values(&self.passive)
    }

    /// The run.json context of this problem (`isdlab optimize --topology`
    /// and every island of a network search write the same): topology,
    /// expression, manoeuvre, road seed, `backend` as given, and the Monte
    /// Carlo set of robust design.
    pub(crate) fn run_context(&self, backend: &serde_json::Value) -> serde_json::Value {
        let mut c = serde_json::json!({
            "kind": "suspension",
            "topology": self.topology.name,
            "expression": self.topology.expression,
            "maneuver": self.config.maneuver.kind.name(),
            "road_seed": self.road_seed,
            "backend": backend,
            "objectives": self.goals.objectives(),
            "constraints": self.goals.constraint_texts(),
            "config": self.config,
        });
        if let Some(mc) = &self.monte_carlo {
            c["monte_carlo"] = serde_json::json!(mc);
        }
        c
    }

    /// The Monte Carlo set of robust design (None: the one road).
    pub(crate) fn monte_carlo(&self) -> Option<&MonteCarlo> {
        self.monte_carlo.as_ref()
    }

    /// The Monte Carlo set the model's points are evaluated on: robust
    /// design's, or the single road of `road_seed`.
    pub(crate) fn evaluation_set(&self) -> MonteCarlo {
        self.monte_carlo
            .clone()
            .unwrap_or_else(|| MonteCarlo::single(self.road_seed))
    }

    /// The same problem judged against another passive reference on
    /// another backend (the f64 reference's, to confirm a GPU front).
    pub(crate) fn with_reference(mut self, passive: Metrics, backend_name: &'static str) -> Self {
        self.passive = passive;
        self.backend_name = backend_name;
        self
    }
}

/// Evaluates the decision vectors of several models together: the k-th
/// request of every model shares one backend call (the models of one
/// search have the same configuration by construction; a request that
/// does not is evaluated on its own).
pub(crate) fn evaluate_together(
    models: &[&SuspensionModel],
    xs: &[Vec<Vec<f64>>],
    backend: &mut dyn BatchEvaluator,
) -> Result<Vec<Vec<Evaluated>>, OptError> {
    let requests: Vec<Vec<LaneRequest>> = models
        .iter()
        .zip(xs)
        .map(|(m, x)| m.lane_requests(x))
        .collect::<Result<_, _>>()?;
    let calls = requests.first().map(Vec::len).unwrap_or(0);
    let mut results: Vec<Vec<Vec<LaneResult>>> = vec![Vec::with_capacity(calls); models.len()];
    for k in 0..calls {
        let config = &requests[0][k].config;
        let (shared, alone): (Vec<usize>, Vec<usize>) = (0..models.len())
            .partition(|&i| requests[i].len() == calls && requests[i][k].config == *config);
        let lanes: Vec<_> = shared
            .iter()
            .flat_map(|&i| requests[i][k].lanes.iter().cloned())
            .collect();
        let mut out = backend.evaluate(config, &lanes)?.into_iter();
        for &i in &shared {
            results[i].push(out.by_ref().take(requests[i][k].lanes.len()).collect());
        }
        for i in alone {
            if let Some(r) = requests[i].get(k) {
                results[i].push(backend.evaluate(&r.config, &r.lanes)?);
            }
        }
    }
    models
        .iter()
        .zip(xs)
        .zip(results)
        .map(|((m, x), r)| {
            let e = m.evaluations(x.len(), r)?;
            if e.len() != x.len() {
                return Err(OptError::EvaluationCount {
                    returned: e.len(),
                    points: x.len(),
                });
            }
            Ok(e)
        })
        .collect()
}

impl SuspensionModel {
    /// The objectives' axis labels (see [`objective_labels`]).
    pub(crate) fn objective_labels(&self) -> Vec<String> {
        objective_labels(
            self.goals.objectives(),
            self.monte_carlo
                .as_ref()
                .map(|mc| (mc.roads, !mc.perturb.is_empty())),
        )
    }
}

/// The objectives' axis labels: "Body acceleration RMS (m/s²)", with
/// ", mean over R roads" on a robust problem of R roads (", mean over R
/// realisations" where parameters are perturbed too).
pub(crate) fn objective_labels(objectives: &[&str], robust: Option<(usize, bool)>) -> Vec<String> {
    let over = match robust {
        Some((roads, false)) => format!(", mean over {roads} roads"),
        Some((roads, true)) => format!(", mean over {roads} realisations"),
        None => String::new(),
    };
    objectives
        .iter()
        .map(|o| format!("{}{over}", crate::engine::metrics::metric_label(o)))
        .collect()
}

impl Problem for SuspensionProblem<'_> {
    fn obj_labels(&self) -> Vec<String> {
        self.objective_labels()
    }
    fn obj_errors(&self, extra: &[f64]) -> Option<Vec<f64>> {
        let mc = self.monte_carlo.as_ref().filter(|mc| mc.roads >= 2)?;
        let names = self.extra_names();
        let t = crate::studies::montecarlo::student_t_975(mc.roads - 1);
        self.goals
            .objectives()
            .iter()
            .map(|o| {
                let k = names.iter().position(|n| *n == format!("{o}_sd"))?;
                let sd = *extra.get(k)?;
                sd.is_finite().then(|| t * sd / (mc.roads as f64).sqrt())
            })
            .collect()
    }
    fn obj_units(&self) -> Vec<String> {
        self.goals
            .objectives()
            .iter()
            .map(|n| {
                crate::engine::metrics::METRIC_NAMES
                    .iter()
                    .find(|(m, _)| m == n)
                    .map(|(_, u)| u.to_string())
                    .unwrap_or_default()
            })
            .collect()
    }
    fn reference_objectives(&self) -> Option<Vec<f64>> {
        Some(self.reference_point())
    }
    fn name(&self) -> String {
        format!("suspension:{}", self.topology.name)
    }
    fn var_names(&self) -> Vec<String> {
        self.setters.iter().map(|p| p.name.to_string()).collect()
    }
    fn obj_names(&self) -> Vec<String> {
        self.goals
            .objectives()
            .iter()
            .map(|s| s.to_string())
            .collect()
    }
    fn n_constr(&self) -> usize {
        self.goals.n_constraints()
    }
    fn constraint_names(&self) -> Vec<String> {
        self.goals.constraint_texts()
    }
    fn extra_names(&self) -> Vec<String> {
        let mut names: Vec<String> = self
            .goals
            .constrained()
            .iter()
            .map(|s| s.to_string())
            .collect();
        if self.monte_carlo.is_some() {
            names.extend(self.spread_metrics().iter().map(|s| format!("{s}_sd")));
        }
        names
    }
    fn fingerprint(&self) -> String {
        let mut v = serde_json::json!({
            "problem": self.name(),
            "expression": self.topology.expression,
            "road_seed": self.road_seed,
            "backend": self.backend_name,
            "config": self.config,
        });
        if let Some(mc) = &self.monte_carlo {
            v["monte_carlo"] = serde_json::json!(mc);
        }
        v.to_string()
    }
    fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        let range = |p: &&SuspensionParam| p.box_range.unwrap_or((0.0, 0.0));
        (
            self.setters.iter().map(|p| range(p).0).collect(),
            self.setters.iter().map(|p| range(p).1).collect(),
        )
    }
    fn evaluate(&mut self, xs: &[Vec<f64>]) -> Result<Vec<Evaluated>, OptError> {
        let requests = self.model.lane_requests(xs)?;
        let mut results = Vec::with_capacity(requests.len());
        for r in &requests {
            results.push(self.backend.evaluate(&r.config, &r.lanes)?);
        }
        self.model.evaluations(xs.len(), results)
    }
}
