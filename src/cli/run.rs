//! The run flags ([`RunArgs`]) as the library takes them: config
//! overrides, the configuration and the Monte Carlo set.

use isdlab::config::{parse_assignments, Config, Overrides};
use isdlab::studies::montecarlo::{MonteCarlo, MonteCarloFlags};

use super::args::{ProblemFlags, RunArgs};
use super::failure::Failure;

/// The `NAME=VALUE,…` of `flag` (none where it is not given).
pub fn assignments(text: Option<&str>, flag: &str) -> Result<Vec<(String, f64)>, Failure> {
    Ok(text
        .map(|t| parse_assignments(t, flag))
        .transpose()?
        .unwrap_or_default())
}

impl RunArgs {
    /// The config overrides of these flags, with element values
    /// (`--params`) where the command takes them.
    pub fn overrides(&self, params: Option<&str>) -> Result<Overrides, Failure> {
        Ok(Overrides {
            maneuver: self.maneuver.map(|m| m.kind()),
            params: assignments(params, "--params")?,
            road_class: self.road_class.map(|c| c.class()),
            road_seed: self.road_seed,
            dt: self.dt,
            duration: self.duration,
            speed: self.speed,
            ..self.model.overrides()
        })
    }

    /// The configuration: the defaults, the `--config` file, these flags
    /// on top (not yet validated); with `goals`, the objectives and
    /// constraints of optimize and scan.
    pub fn load_config(
        &self,
        params: Option<&str>,
        goals: Option<&ProblemFlags>,
    ) -> Result<Config, Failure> {
        let mut o = self.overrides(params)?;
        if let Some(g) = goals {
            (o.objectives, o.constraints) = (g.objectives.clone(), g.constraints.clone());
        }
        Ok(Config::load(self.config.as_deref(), &o)?)
    }

    /// The Monte Carlo flags (`--roads`, `--perturb`, `--perturb-seed`).
    pub fn monte_carlo_flags(&self) -> MonteCarloFlags {
        MonteCarloFlags {
            roads: self.roads,
            perturb: self.perturb.clone(),
            perturb_seed: self.perturb_seed,
        }
    }

    /// The Monte Carlo set of `--roads`, `--perturb` and `--perturb-seed`,
    /// its first road `road_seed`.
    pub fn monte_carlo(&self, road_seed: u64) -> Result<MonteCarlo, Failure> {
        Ok(self.monte_carlo_flags().at(road_seed)?)
    }

    /// The flags given that set the vehicle's run (configuration,
    /// manoeuvre, road, integration), by name.
    pub fn vehicle_flags_given(&self) -> Vec<&'static str> {
        let m = &self.model;
        [
            ("--maneuver", self.maneuver.is_some()),
            ("--road-class", self.road_class.is_some()),
            ("--road-seed", self.road_seed.is_some()),
            ("--config", self.config.is_some()),
            ("--dt", self.dt.is_some()),
            ("--duration", self.duration.is_some()),
            ("--speed", self.speed.is_some()),
            ("--road-frame", m.road_frame.is_some()),
            ("--fade-in", m.fade_in.is_some()),
            ("--gd-n0", m.gd_n0.is_some()),
            ("--metrics-start", m.metrics_start.is_some()),
            (
                "--geometric-load-transfer",
                m.geometric_load_transfer.is_some(),
            ),
        ]
        .into_iter()
        .filter_map(|(flag, given)| given.then_some(flag))
        .collect()
    }

    /// The validated configuration and its Monte Carlo set (the
    /// suspension problem's, of `--topology` and `--networks` alike).
    pub fn setup(&self, goals: &ProblemFlags) -> Result<(Config, MonteCarlo), Failure> {
        let config = self.load_config(None, Some(goals))?;
        config.validate()?;
        let mc = self.monte_carlo(config.road.seed)?;
        Ok((config, mc))
    }
}
