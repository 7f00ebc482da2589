//! Batches: the evaluator contract every backend implements (a batch of
//! lanes in, one result per lane out, in the same order; optimisers, scans
//! and benchmarks only ever see this trait), and what both backends share
//! about a batch: its step count, the divergence test, its roads, and a
//! cache that prepares each of these once per configuration.

use std::collections::HashMap;
use std::sync::Arc;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::config::Config;
use crate::engine::dynamics::ModelContext;
use crate::engine::error::EngineError;
use crate::engine::lane::{Lane, LaneModel};
use crate::engine::metrics::Metrics;
use crate::engine::state::*;
use crate::model::road::{RoadProfile, RoadSpec};
use crate::model::suspension::Axle;

/// The outcome of one lane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct LaneResult {
    /// Metrics over the whole run (NaN where the lane diverged).
    pub metrics: Metrics,
    /// The lane left the valid state region (see `is_diverged`).
    pub diverged: bool,
    /// When it did, s.
    pub diverged_at_s: Option<f64>,
}

/// Evaluates whole batches of lanes that share one configuration.
pub trait BatchEvaluator {
    /// "cpu" or "gpu".
    fn backend_name(&self) -> &'static str;
    /// Simulates every lane; results are in lane order. A lane that diverges
    /// is a result (`diverged = true`), not an error; errors are bad input or
    /// a backend failure.
    fn evaluate(&mut self, cfg: &Config, lanes: &[Lane]) -> Result<Vec<LaneResult>, EngineError>;
    /// A flag that, once set, stops the batches that follow (and the one
    /// running) early with [`EngineError::Interrupted`]: the cpu backend
    /// checks it before every lane, the gpu backend after every
    /// submission (at most about half a second). None: never stop.
    fn set_stop(&mut self, stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>) {
        let _ = stop;
    }
}

/// Whether `stop` says to stop.
pub(crate) fn stop_requested(stop: &Option<std::sync::Arc<std::sync::atomic::AtomicBool>>) -> bool {
    stop.as_ref()
        .is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
}

/// Number of steps of a run (its samples are the step boundaries 0..=N):
/// `Config::step_count`.
pub fn step_count(cfg: &Config) -> usize {
    cfg.step_count()
}

/// Limits beyond which a lane counts as diverged (the vehicle has rolled
/// over or the integration has blown up); the GPU kernel uses the same
/// (emitted into its prelude).
pub(crate) mod divergence {
    /// |φ|, |θ| above this, rad.
    pub(crate) const ANGLE_RAD: f64 = 1.0;
    /// |z_s|, |z_u| above this, m.
    pub(crate) const HEIGHT_M: f64 = 2.0;
    /// |u|, |v| above this, m/s.
    pub(crate) const SPEED_MPS: f64 = 200.0;
}

/// True when the state is outside the `divergence` limits or any state is
/// not finite.
pub(crate) fn is_diverged(x: &State) -> bool {
    use divergence::*;
    if x.iter().any(|v| !v.is_finite()) {
        return true;
    }
    x[PHI].abs() > ANGLE_RAD
        || x[THETA].abs() > ANGLE_RAD
        || x[ZS].abs() > HEIGHT_M
        || (0..4).any(|i| x[ZU + i].abs() > HEIGHT_M)
        || x[U].abs() > SPEED_MPS
        || x[V].abs() > SPEED_MPS
}

/// The road spec of a run for a seed: the config's road, long enough for the
/// manoeuvre.
pub(crate) fn road_spec_for(cfg: &Config, ctx: &ModelContext, seed: u64) -> RoadSpec {
    let mut spec = cfg.road.clone();
    spec.seed = seed;
    spec.length_m = spec.length_m.max(ctx.required_road_length());
    spec
}

/// Generates the road of one seed.
pub fn make_road(cfg: &Config, ctx: &ModelContext, seed: u64) -> Result<RoadProfile, EngineError> {
    RoadProfile::generate(&road_spec_for(cfg, ctx, seed)).map_err(EngineError::from)
}

/// Generated roads by spec (a spec fixes a road bit for bit). Bounded: past
/// [`RoadCache::CAPACITY`] roads it starts afresh.
#[derive(Debug, Default)]
pub(crate) struct RoadCache {
    roads: HashMap<String, Arc<RoadProfile>>,
}

impl RoadCache {
    /// Most roads kept (a class-B road of the default run is 0.13 MB).
    pub(crate) const CAPACITY: usize = 256;

    /// The roads of `seeds` (sorted, distinct) for `cfg`, generating the
    /// missing ones in parallel. Past [`RoadCache::CAPACITY`] the cache
    /// starts afresh; a batch of more roads than that is served uncached.
    pub(crate) fn roads(
        &mut self,
        cfg: &Config,
        ctx: &ModelContext,
        seeds: &[u64],
    ) -> Result<Vec<Arc<RoadProfile>>, EngineError> {
        let specs: Vec<RoadSpec> = seeds.iter().map(|&s| road_spec_for(cfg, ctx, s)).collect();
        let keys: Vec<String> = specs.iter().map(spec_key).collect();
        let missing: Vec<usize> = (0..specs.len())
            .filter(|&i| !self.roads.contains_key(&keys[i]))
            .collect();
        if self.roads.len() + missing.len() > Self::CAPACITY {
            self.roads.clear();
        }
        let made: Vec<RoadProfile> = missing
            .par_iter()
            .map(|&i| RoadProfile::generate(&specs[i]).map_err(EngineError::from))
            .collect::<Result<_, _>>()?;
        let mut fresh: HashMap<usize, Arc<RoadProfile>> = HashMap::with_capacity(made.len());
        for (i, road) in missing.into_iter().zip(made) {
            fresh.insert(i, Arc::new(road));
        }
        let out = (0..keys.len())
            .map(|i| {
                fresh
                    .get(&i)
                    .unwrap_or_else(|| &self.roads[&keys[i]])
                    .clone()
            })
            .collect();
        // A batch with more roads than the cache holds is served, not cached.
        if fresh.len() <= Self::CAPACITY {
            for (i, road) in fresh {
                self.roads.insert(keys[i].clone(), road);
            }
        }
        Ok(out)
    }
}

/// A key that identifies a spec exactly (floats by their bits).
fn spec_key(spec: &RoadSpec) -> String {
    serde_json::to_string(spec).unwrap_or_else(|_| format!("{spec:?}"))
}

/// Distinct road seeds of a batch, sorted.
pub(crate) fn distinct_seeds(seeds: impl Iterator<Item = u64>) -> Vec<u64> {
    let mut v: Vec<u64> = seeds.collect();
    v.sort_unstable();
    v.dedup();
    v
}

/// The roads of a batch: the run's context, its distinct seeds (sorted),
/// their roads and each lane's road.
#[derive(Clone, Debug)]
pub struct BatchRoads {
    pub ctx: Arc<ModelContext>,
    pub seeds: Vec<u64>,
    pub roads: Vec<Arc<RoadProfile>>,
    /// Per lane, its index into `roads`.
    pub road_of: Vec<usize>,
}

/// The distinct lane models of a batch (lanes that share a topology and
/// parameters, as in Monte Carlo over road seeds, share one realisation)
/// and each lane's model.
#[derive(Clone, Debug)]
pub struct BatchModels {
    pub models: Vec<Arc<LaneModel>>,
    /// Per lane, its index into `models`.
    pub model_of: Vec<usize>,
}

/// What identifies a lane model beyond the vehicle and step: the network
/// expression and the bits of both axles' element values as the model is
/// built from them (`SuspensionParams::axle_values`, the indexed elements' included), so
/// that two lanes share a model only when those are the same bit for bit
/// and a value the model reads can never be left out of its key (a lane
/// is validated when its model is built).
type ModelKey = (String, Vec<u64>);

fn model_key(l: &Lane) -> ModelKey {
    let (front, rear) = (
        l.params.axle_values(Axle::Front),
        l.params.axle_values(Axle::Rear),
    );
    let bits = front.key_bits().chain(rear.key_bits()).collect();
    (l.topology.expression.clone(), bits)
}

/// A backend's memory of the batches it ran: the configuration last
/// validated, its model context, the roads by spec and the lane models by
/// vehicle and step. Repeated batches on one configuration (every NSGA-II
/// generation, every benchmark repetition, a crosscheck's perturbed runs)
/// validate it once, generate each road once and realise each distinct
/// lane model once.
#[derive(Debug, Default)]
pub struct BatchCache {
    /// The last configuration that passed validation (its JSON) and its
    /// context.
    config: Option<(String, Arc<ModelContext>)>,
    roads: RoadCache,
    /// The vehicle and step the cached models were built for (JSON).
    models_for: String,
    models: HashMap<ModelKey, Arc<LaneModel>>,
}

impl BatchCache {
    /// Most lane models kept (about 3.6 kB each, 30 MB in all).
    pub(crate) const MODEL_CAPACITY: usize = 8192;

    /// The validated configuration's model context: validation and the
    /// context are computed only when the configuration changes.
    pub(crate) fn context(&mut self, cfg: &Config) -> Result<Arc<ModelContext>, EngineError> {
        let key = serde_json::to_string(cfg).unwrap_or_else(|_| format!("{cfg:?}"));
        if let Some((k, ctx)) = &self.config {
            if *k == key {
                return Ok(ctx.clone());
            }
        }
        cfg.validate()?;
        let ctx = Arc::new(ModelContext::new(cfg));
        self.config = Some((key, ctx.clone()));
        Ok(ctx)
    }

    /// The context and roads of a batch (missing roads are generated in
    /// parallel).
    pub fn roads(&mut self, cfg: &Config, lanes: &[Lane]) -> Result<BatchRoads, EngineError> {
        let ctx = self.context(cfg)?;
        let seeds = distinct_seeds(lanes.iter().map(|l| l.road_seed));
        let roads = self.roads.roads(cfg, &ctx, &seeds)?;
        let index: HashMap<u64, usize> = seeds.iter().enumerate().map(|(i, s)| (*s, i)).collect();
        let road_of = lanes.iter().map(|l| index[&l.road_seed]).collect();
        Ok(BatchRoads {
            ctx,
            seeds,
            roads,
            road_of,
        })
    }

    /// The distinct lane models of a batch; the ones not cached are built
    /// in parallel.
    pub fn models(&mut self, cfg: &Config, lanes: &[Lane]) -> Result<BatchModels, EngineError> {
        let models_for = serde_json::to_string(&(&cfg.vehicle, cfg.integrator.dt))
            .unwrap_or_else(|_| format!("{:?}", (&cfg.vehicle, cfg.integrator.dt)));
        if models_for != self.models_for {
            self.models.clear();
            self.models_for = models_for;
        }
        let mut model_of: Vec<usize> = Vec::with_capacity(lanes.len());
        let mut keys: Vec<ModelKey> = Vec::new();
        let mut first_lane: Vec<usize> = Vec::new();
        let mut seen: HashMap<ModelKey, usize> = HashMap::new();
        for (i, l) in lanes.iter().enumerate() {
            let key = model_key(l);
            let next = keys.len();
            let id = *seen.entry(key.clone()).or_insert(next);
            if id == next {
                keys.push(key);
                first_lane.push(i);
            }
            model_of.push(id);
        }
        let missing: Vec<usize> = (0..keys.len())
            .filter(|&m| !self.models.contains_key(&keys[m]))
            .collect();
        let h = cfg.integrator.dt;
        let built: Vec<LaneModel> = missing
            .par_iter()
            .map(|&m| LaneModel::build(&lanes[first_lane[m]], &cfg.vehicle, h))
            .collect::<Result<_, _>>()?;
        let mut fresh: HashMap<usize, Arc<LaneModel>> = HashMap::with_capacity(built.len());
        for (m, model) in missing.iter().zip(built) {
            fresh.insert(*m, Arc::new(model));
        }
        let models: Vec<Arc<LaneModel>> = (0..keys.len())
            .map(|m| {
                fresh
                    .get(&m)
                    .unwrap_or_else(|| &self.models[&keys[m]])
                    .clone()
            })
            .collect();
        if self.models.len() + fresh.len() > Self::MODEL_CAPACITY {
            self.models.clear();
        }
        if fresh.len() <= Self::MODEL_CAPACITY {
            for (m, model) in fresh {
                self.models.insert(keys[m].clone(), model);
            }
        }
        Ok(BatchModels { models, model_of })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::network::preset;

    fn lanes(n: usize, seeds: &[u64]) -> Vec<Lane> {
        let topology = Arc::new(preset("L4").expect("preset"));
        let base = Config::default().suspension;
        (0..n)
            .map(|i| {
                let mut params = base;
                params
                    .set("cf", base.get("cf").unwrap() * (1.0 + (i % 3) as f64))
                    .unwrap();
                Lane {
                    topology: topology.clone(),
                    params,
                    road_seed: seeds[i % seeds.len()],
                }
            })
            .collect()
    }

    /// Every key of the suspension's value map (axle, kind, index; its
    /// `--params` name) moves the lane model's key: no value can make two
    /// lanes share a model they should not.
    #[test]
    fn every_suspension_parameter_changes_the_model_key() {
        use crate::model::suspension::ElementKey;
        let base = lanes(1, &[1]).remove(0);
        let key = model_key(&base);
        let names: Vec<String> = ElementKey::all().map(|k| k.name()).collect();
        assert_eq!(names.len(), 2 * (1 + 3 * 10));
        let mut keys = std::collections::HashSet::new();
        for name in &names {
            let mut lane = base.clone();
            lane.params
                .set(name, 1234.5)
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let k = model_key(&lane);
            assert_ne!(k, key, "{name} does not change the model key");
            keys.insert(k);
        }
        assert_eq!(keys.len(), names.len(), "two parameters share a key");
    }

    #[test]
    fn lanes_that_differ_only_in_an_indexed_element_get_models_of_their_own() {
        let cfg = Config::default();
        let topology = Arc::new(crate::model::network::resolve("K | b1 - (k1 | c1)").unwrap());
        let mut batch = Vec::new();
        for k1f in [12_000.0, 24_000.0, 24_000.0] {
            let mut params = cfg.suspension;
            params.set("k1f", k1f).unwrap();
            batch.push(Lane {
                topology: topology.clone(),
                params,
                road_seed: 1,
            });
        }
        let models = BatchCache::default().models(&cfg, &batch).unwrap();
        assert_eq!(models.models.len(), 2, "two distinct k1f values");
        assert_ne!(models.model_of[0], models.model_of[1]);
        assert_eq!(models.model_of[1], models.model_of[2]);
        let front = |i: usize| models.models[models.model_of[i]].corners[0];
        assert!(front(0) != front(1), "the front network follows k1f");
        assert!(
            models.models[models.model_of[0]].corners[2]
                == models.models[models.model_of[1]].corners[2],
            "the rear network does not"
        );
    }

    #[test]
    fn lanes_with_equal_parameters_share_one_model_and_lanes_of_a_seed_one_road() {
        let cfg = Config::default();
        let batch = lanes(12, &[5, 3]);
        let mut cache = BatchCache::default();
        let models = cache.models(&cfg, &batch).unwrap();
        assert_eq!(models.models.len(), 3, "three distinct dampers");
        for (i, l) in batch.iter().enumerate() {
            let j = models
                .model_of
                .iter()
                .position(|&m| m == models.model_of[i])
                .unwrap();
            assert_eq!(
                l.params, batch[j].params,
                "lane {i} shares lane {j}'s model"
            );
        }
        let roads = cache.roads(&cfg, &batch).unwrap();
        assert_eq!(roads.seeds, vec![3, 5]);
        for (i, l) in batch.iter().enumerate() {
            assert_eq!(roads.seeds[roads.road_of[i]], l.road_seed);
        }
        let fresh = make_road(&cfg, &roads.ctx, 5).unwrap();
        assert_eq!(
            roads.roads[1].left(),
            fresh.left(),
            "the cached road is the seed's road"
        );
    }

    #[test]
    fn a_repeated_batch_reuses_its_context_roads_and_models() {
        let cfg = Config::default();
        let batch = lanes(6, &[1]);
        let mut cache = BatchCache::default();
        let (r1, m1) = (
            cache.roads(&cfg, &batch).unwrap(),
            cache.models(&cfg, &batch).unwrap(),
        );
        let (r2, m2) = (
            cache.roads(&cfg, &batch).unwrap(),
            cache.models(&cfg, &batch).unwrap(),
        );
        assert!(Arc::ptr_eq(&r1.ctx, &r2.ctx));
        assert!(Arc::ptr_eq(&r1.roads[0], &r2.roads[0]));
        for (a, b) in m1.models.iter().zip(&m2.models) {
            assert!(Arc::ptr_eq(a, b));
        }
    }

    #[test]
    fn a_new_step_rebuilds_the_models_and_a_new_speed_the_context() {
        let cfg = Config::default();
        let batch = lanes(3, &[1]);
        let mut cache = BatchCache::default();
        let m1 = cache.models(&cfg, &batch).unwrap();
        let c1 = cache.context(&cfg).unwrap();
        let mut finer = cfg.clone();
        finer.integrator.dt = cfg.integrator.dt / 2.0;
        let m2 = cache.models(&finer, &batch).unwrap();
        assert_ne!(
            m1.models[0].corners[0].exp_full, m2.models[0].corners[0].exp_full,
            "the coefficients depend on the step"
        );
        let mut faster = cfg.clone();
        faster.maneuver.speed += 1.0;
        let c2 = cache.context(&faster).unwrap();
        assert!(!Arc::ptr_eq(&c1, &c2));
        assert_eq!(c2.maneuver.speed, faster.maneuver.speed);
    }

    #[test]
    fn an_invalid_configuration_is_an_error_even_after_a_valid_one() {
        let cfg = Config::default();
        let mut cache = BatchCache::default();
        cache.context(&cfg).unwrap();
        let mut bad = cfg.clone();
        bad.integrator.dt = -1.0;
        let err = cache.context(&bad).unwrap_err();
        assert!(err.to_string().contains("dt"), "{err}");
        assert!(cache.roads(&bad, &lanes(1, &[1])).is_err());
    }

    #[test]
    fn is_diverged_flags_non_finite_states_and_states_beyond_the_limits() {
        let x = [0.0; N_STATE];
        assert!(!is_diverged(&x));
        let mut y = x;
        y[PHI] = divergence::ANGLE_RAD * 1.01;
        assert!(is_diverged(&y));
        let mut z = x;
        z[ZU + 3] = f64::NAN;
        assert!(is_diverged(&z));
        let mut w = x;
        w[U] = divergence::SPEED_MPS * 0.99;
        assert!(!is_diverged(&w));
    }

    #[test]
    fn a_batch_of_more_roads_than_the_cache_holds_is_served_uncached() {
        let mut cfg = Config::default();
        cfg.maneuver.duration_s = Some(0.05);
        cfg.road.length_m = 20.0;
        let seeds: Vec<u64> = (0..(RoadCache::CAPACITY as u64 + 44)).collect();
        let batch = lanes(seeds.len(), &seeds);
        let mut cache = BatchCache::default();
        let roads = cache.roads(&cfg, &batch).unwrap();
        assert_eq!(roads.roads.len(), seeds.len());
        let again = cache.roads(&cfg, &batch[..3]).unwrap();
        assert_eq!(again.roads[2].left(), roads.roads[2].left());
    }
}
