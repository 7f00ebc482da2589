//! The run flags ([`RunArgs`]) as the library takes them: config
//! overrides, the configuration and the Monte Carlo set.

use isdlab::config::{Config, Overrides};
use isdlab::studies::montecarlo::{MonteCarlo, MonteCarloFlags};

use super::args::RunArgs;
use super::failure::Failure;

/// Parses "a=1,b=2" into (name, value) pairs; values must be finite numbers.
pub fn parse_assignments(text: &str, flag: &str) -> Result<Vec<(String, f64)>, Failure> {
    let mut out: Vec<(String, f64)> = Vec::new();
    if text.trim().is_empty() {
        return Err(Failure::input(format!(
            "{flag}: no NAME=VALUE given (e.g. {flag} kf=90000,bf=500)"
        )));
    }
    for (k, part) in text.split(',').map(str::trim).enumerate() {
        if part.is_empty() {
            return Err(Failure::input(format!(
                "{flag}: assignment {} is empty (a comma too many in '{}')",
                k + 1,
                isdlab::validate::excerpt(text, 80)
            )));
        }
        let (name, value) = part.split_once('=').ok_or_else(|| {
            Failure::input(format!(
                "{flag}: '{}' is not NAME=VALUE",
                isdlab::validate::excerpt(part, 80)
            ))
        })?;
        let name = name.trim();
        if name.is_empty() {
            return Err(Failure::input(format!(
                "{flag}: '{}' has no NAME before '=' (e.g. {flag} kf=90000,bf=500)",
                isdlab::validate::excerpt(part, 80)
            )));
        }
        if let Some((_, first)) = out.iter().find(|(n, _)| n == name) {
            return Err(Failure::input(format!(
                "{flag}: {name} is given twice ({first} and {}); give each name once",
                value.trim()
            )));
        }
        let value: f64 = value.trim().parse().map_err(|_| {
            Failure::input(format!(
                "{flag}: {name} = '{}' is not a number",
                value.trim()
            ))
        })?;
        if !value.is_finite() || value < 0.0 {
            return Err(Failure::input(format!(
                "{flag}: {name} = {value} is out of range: allowed finite, ≥ 0"
            )));
        }
        out.push((name.to_string(), value));
    }
    Ok(out)
}

impl RunArgs {
    /// The config overrides of these flags, with element values
    /// (`--params`) where the command takes them.
    pub fn overrides(&self, params: Option<&str>) -> Result<Overrides, Failure> {
        let params = match params {
            Some(p) => parse_assignments(p, "--params")?,
            None => Vec::new(),
        };
        Ok(Overrides {
            maneuver: self.maneuver.map(|m| m.kind().name().to_string()),
            params,
            road_class: self.road_class.map(|c| c.name().to_string()),
            road_seed: self.road_seed,
            dt: self.dt,
            duration: self.duration,
            speed: self.speed,
            ..self.model.overrides()
        })
    }

    /// The configuration: the defaults, the `--config` file, these flags
    /// on top (not yet validated).
    pub fn load_config(&self, params: Option<&str>) -> Result<Config, Failure> {
        Ok(Config::load(
            self.config.as_deref(),
            &self.overrides(params)?,
        )?)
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
    pub fn setup(&self, params: Option<&str>) -> Result<(Config, MonteCarlo), Failure> {
        let config = self.load_config(params)?;
        config.validate()?;
        let mc = self.monte_carlo(config.road.seed)?;
        Ok((config, mc))
    }
}
