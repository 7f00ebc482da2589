//! The Monte Carlo engine of every study: N lanes (parameter sets of one
//! configuration) × R realisations of a [`MonteCarlo`] set → per lane, per
//! realisation, typed results. No file I/O: simulate, scan and optimize
//! (and a network search, which pools its islands' calls) all go through
//! it, so a realisation is the same lanes in every command.
//!
//! The backend calls: when nothing is perturbed the realisations differ
//! only by road, so the lanes of a group of realisations share one call
//! (at most `RoadCache::CAPACITY` roads per call, lanes point-major);
//! with perturbed keys each realisation has its own configuration and its
//! own call.

use thiserror::Error;

use crate::config::{Config, ConfigError, SuspensionParams};
use crate::engine::batch::{BatchEvaluator, LaneResult, RoadCache};
use crate::engine::lane::Lane;
use crate::engine::metrics::{Metrics, METRIC_NAMES};
use crate::engine::EngineError;
use crate::model::network::preset;
use crate::studies::montecarlo::{MonteCarlo, Summary};

/// What can go wrong in an ensemble: a bad configuration or Monte Carlo
/// set (a perturbation that draws an invalid vehicle included), or the
/// backend.
#[derive(Debug, Error)]
pub enum EnsembleError {
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Engine(#[from] EngineError),
}

/// One backend call: a configuration and its lanes.
#[derive(Clone, Debug)]
pub(crate) struct LaneRequest {
    pub config: Config,
    pub lanes: Vec<Lane>,
}

/// The backend calls of N lanes on every realisation.
#[derive(Clone, Debug)]
pub(crate) struct Requests {
    pub calls: Vec<LaneRequest>,
    /// Per realisation, the values drawn for the perturbed keys (in
    /// `perturb` order; empty when nothing is perturbed).
    pub drawn: Vec<Vec<f64>>,
}

/// N lanes' results on every realisation.
#[derive(Clone, Debug)]
pub(crate) struct EnsembleResults {
    /// `results[j][r]`: lane j on realisation r.
    pub results: Vec<Vec<LaneResult>>,
    /// Per realisation, the values drawn for the perturbed keys.
    pub drawn: Vec<Vec<f64>>,
}

/// A configuration and its Monte Carlo set, validated.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Ensemble<'a> {
    config: &'a Config,
    mc: &'a MonteCarlo,
}

impl<'a> Ensemble<'a> {
    /// Checks the configuration and the number of realisations.
    pub(crate) fn new(
        config: &'a Config,
        mc: &'a MonteCarlo,
    ) -> Result<Ensemble<'a>, EnsembleError> {
        config.validate()?;
        mc.validate()?;
        Ok(Ensemble { config, mc })
    }

    /// The calls that evaluate `n` lanes on every realisation. `lane(j,
    /// road_seed, base)` builds lane j on a road from the realisation's
    /// suspension values (which a perturbation may change); it puts the
    /// lane's own values on top.
    pub(crate) fn requests(
        &self,
        n: usize,
        lane: impl Fn(usize, u64, &SuspensionParams) -> Lane,
    ) -> Result<Requests, EnsembleError> {
        let mc = self.mc;
        let mut calls = Vec::new();
        let mut drawn = Vec::with_capacity(mc.roads);
        if mc.perturb.is_empty() {
            let base = &self.config.suspension;
            for r0 in (0..mc.roads).step_by(RoadCache::CAPACITY) {
                let r1 = (r0 + RoadCache::CAPACITY).min(mc.roads);
                let mut lanes = Vec::with_capacity(n * (r1 - r0));
                for j in 0..n {
                    for r in r0..r1 {
                        lanes.push(lane(j, mc.road_seed(r), base));
                    }
                }
                calls.push(LaneRequest {
                    config: self.config.clone(),
                    lanes,
                });
            }
            drawn.resize(mc.roads, Vec::new());
        } else {
            for r in 0..mc.roads {
                let real = mc.realisation(self.config, r)?;
                let lanes = (0..n)
                    .map(|j| lane(j, real.road_seed, &real.config.suspension))
                    .collect();
                calls.push(LaneRequest {
                    config: real.config,
                    lanes,
                });
                drawn.push(real.drawn);
            }
        }
        Ok(Requests { calls, drawn })
    }

    /// The results of [`Ensemble::requests`]' calls (in call order) per
    /// lane, in realisation order.
    pub(crate) fn gather(&self, n: usize, results: Vec<Vec<LaneResult>>) -> Vec<Vec<LaneResult>> {
        let mut per_lane: Vec<Vec<LaneResult>> = vec![Vec::with_capacity(self.mc.roads); n];
        for out in results {
            // Point-major within a call: lane j's realisations are
            // consecutive (one of them with perturbed keys).
            let per = (out.len() / n.max(1)).max(1);
            for (k, res) in out.into_iter().enumerate() {
                per_lane[k / per].push(res);
            }
        }
        per_lane
    }

    /// Evaluates `n` lanes on every realisation.
    pub(crate) fn evaluate(
        &self,
        backend: &mut dyn BatchEvaluator,
        n: usize,
        lane: impl Fn(usize, u64, &SuspensionParams) -> Lane,
    ) -> Result<EnsembleResults, EnsembleError> {
        let Requests { calls, drawn } = self.requests(n, lane)?;
        let mut out = Vec::with_capacity(calls.len());
        for call in &calls {
            out.push(backend.evaluate(&call.config, &call.lanes)?);
        }
        Ok(EnsembleResults {
            results: self.gather(n, out),
            drawn,
        })
    }

    /// The passive suspension's metrics at the configuration's values: the
    /// mean over the realisations that did not diverge, and how many did.
    pub(crate) fn passive(
        &self,
        backend: &mut dyn BatchEvaluator,
    ) -> Result<(Metrics, usize), EnsembleError> {
        let passive = std::sync::Arc::new(preset("passive").expect("preset passive exists"));
        let e = self.evaluate(backend, 1, |_, road_seed, base| Lane {
            topology: passive.clone(),
            params: *base,
            road_seed,
        })?;
        let diverged = e.results[0].iter().filter(|r| r.diverged).count();
        Ok((mean_metrics(&e.results[0]), diverged))
    }
}

/// Per-metric summaries ([`METRIC_NAMES`] order) of one lane's
/// realisations, the diverged ones left out.
pub(crate) fn summarise(results: &[LaneResult]) -> Vec<Summary> {
    (0..METRIC_NAMES.len())
        .map(|k| {
            Summary::of(
                results
                    .iter()
                    .filter(|r| !r.diverged)
                    .map(|r| r.metrics.to_array()[k]),
            )
        })
        .collect()
}

/// The means of [`summarise`] as metrics.
pub(crate) fn mean_metrics(results: &[LaneResult]) -> Metrics {
    let s = summarise(results);
    Metrics::from_array(std::array::from_fn(|k| s[k].mean))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::cpu::CpuBackend;
    use crate::studies::montecarlo::Perturbation;
    use std::sync::Arc;

    fn short() -> Config {
        let mut c = Config::default();
        c.maneuver.duration_s = Some(0.3);
        c
    }

    fn passive_lane(j: usize, road_seed: u64, base: &SuspensionParams) -> Lane {
        let mut params = *base;
        params
            .set("cf", params.get("cf").unwrap() + 100.0 * j as f64)
            .unwrap();
        Lane {
            topology: Arc::new(preset("passive").unwrap()),
            params,
            road_seed,
        }
    }

    #[test]
    fn requests_group_roads_point_major_and_gather_undoes_it() {
        let cfg = short();
        let mc = MonteCarlo {
            roads: RoadCache::CAPACITY + 3,
            ..MonteCarlo::single(7)
        };
        let e = Ensemble::new(&cfg, &mc).unwrap();
        let req = e.requests(2, passive_lane).unwrap();
        assert_eq!(req.calls.len(), 2, "two groups of realisations");
        assert_eq!(req.calls[1].lanes.len(), 2 * 3);
        assert_eq!(
            req.calls[1].lanes[3].road_seed,
            7 + RoadCache::CAPACITY as u64
        );
        assert_eq!(req.drawn.len(), mc.roads);
        // Tag each result with its lane's road seed and damping: gather
        // must hand lane j its own realisations in order.
        let results = req
            .calls
            .iter()
            .map(|c| {
                c.lanes
                    .iter()
                    .map(|l| LaneResult {
                        metrics: Metrics::from_array(std::array::from_fn(|k| {
                            if k == 0 {
                                l.road_seed as f64
                            } else {
                                l.params.get("cf").unwrap()
                            }
                        })),
                        diverged: false,
                        diverged_at_s: None,
                    })
                    .collect()
            })
            .collect();
        let per_lane = e.gather(2, results);
        for (j, per_real) in per_lane.iter().enumerate() {
            assert_eq!(per_real.len(), mc.roads);
            for (r, res) in per_real.iter().enumerate() {
                let a = res.metrics.to_array();
                assert_eq!(a[0], (7 + r) as f64, "lane {j} realisation {r}");
                assert_eq!(a[1], cfg.suspension.get("cf").unwrap() + 100.0 * j as f64);
            }
        }
    }

    #[test]
    fn perturbed_realisations_are_one_call_each_with_their_draws() {
        let cfg = short();
        let mc = MonteCarlo {
            roads: 3,
            perturb: vec![Perturbation::parse("vehicle.sprung_mass=normal:1410:70").unwrap()],
            ..MonteCarlo::single(1)
        };
        let e = Ensemble::new(&cfg, &mc).unwrap();
        let req = e.requests(4, passive_lane).unwrap();
        assert_eq!(req.calls.len(), 3);
        for (r, call) in req.calls.iter().enumerate() {
            assert_eq!(call.lanes.len(), 4);
            assert_eq!(call.config.vehicle.sprung_mass, req.drawn[r][0]);
            assert!((req.drawn[r][0] - 1410.0).abs() < 5.0 * 70.0);
        }
        let mut cpu = CpuBackend::new();
        let out = e.evaluate(&mut cpu, 4, passive_lane).unwrap();
        assert_eq!(out.results.len(), 4);
        assert!(out.results.iter().all(|r| r.len() == 3));
        // The same lane on the same realisation: the same numbers as a
        // call of its own.
        let own = cpu
            .evaluate(&req.calls[2].config, &req.calls[2].lanes[1..2])
            .unwrap();
        assert_eq!(out.results[1][2].metrics, own[0].metrics);
    }

    #[test]
    fn bad_sets_are_refused_before_any_lane_runs() {
        let cfg = short();
        let none = MonteCarlo {
            roads: 0,
            ..MonteCarlo::single(1)
        };
        assert!(matches!(
            Ensemble::new(&cfg, &none),
            Err(EnsembleError::Config(ConfigError::OutOfRange { .. }))
        ));
        let mut bad = short();
        bad.integrator.dt = -1.0;
        assert!(Ensemble::new(&bad, &MonteCarlo::single(1)).is_err());
    }
}
