//! Monte Carlo over road realisations and uncertain vehicle parameters.
//!
//! A study with R realisations evaluates every parameter set on the same R
//! realisations (paired comparisons): realisation r drives on the road of
//! seed `base + r` and, where parameters are perturbed, on a configuration
//! whose perturbed keys are drawn from a generator seeded by
//! (`perturb_seed`, r) alone. A realisation is therefore the same in every
//! batch, shard and resumed run.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::config::{Config, ConfigError};

/// A distribution of an uncertain parameter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Distribution {
    /// Normal with mean and standard deviation.
    Normal { mean: f64, sd: f64 },
    /// Uniform on [low, high].
    Uniform { low: f64, high: f64 },
    /// Lognormal: ln X is normal with mean `mu` and standard deviation
    /// `sigma` (numpy's convention; the median is e^mu).
    Lognormal { mu: f64, sigma: f64 },
}

impl Distribution {
    /// Parses `normal:MEAN:SD`, `uniform:LOW:HIGH` or `lognormal:MU:SIGMA`.
    pub(crate) fn parse(text: &str, field: &str) -> Result<Distribution, ConfigError> {
        let bad = |message: String| ConfigError::Invalid {
            field: field.to_string(),
            message,
        };
        let parts: Vec<&str> = text.split(':').map(str::trim).collect();
        let nums: Vec<f64> = parts
            .iter()
            .skip(1)
            .map(|p| {
                p.parse::<f64>()
                    .ok()
                    .filter(|v| v.is_finite())
                    .ok_or_else(|| bad(format!("'{p}' in '{text}' is not a finite number")))
            })
            .collect::<Result<_, _>>()?;
        if nums.len() != 2 {
            return Err(bad(format!(
                "'{text}' is not KIND:A:B; allowed normal:MEAN:SD, uniform:LOW:HIGH, lognormal:MU:SIGMA"
            )));
        }
        let (a, b) = (nums[0], nums[1]);
        match parts[0] {
            "normal" if b >= 0.0 => Ok(Distribution::Normal { mean: a, sd: b }),
            "uniform" if b >= a => Ok(Distribution::Uniform { low: a, high: b }),
            "lognormal" if b >= 0.0 => Ok(Distribution::Lognormal { mu: a, sigma: b }),
            "normal" | "lognormal" => Err(bad(format!(
                "the standard deviation {b} is out of range: allowed ≥ 0"
            ))),
            "uniform" => Err(bad(format!(
                "the upper bound {b} is below the lower bound {a}"
            ))),
            other => Err(bad(format!(
                "unknown distribution '{other}'; allowed normal, uniform, lognormal"
            ))),
        }
    }

    /// One draw.
    pub(crate) fn sample(&self, rng: &mut ChaCha8Rng) -> f64 {
        match *self {
            Distribution::Normal { mean, sd } => mean + sd * standard_normal(rng),
            Distribution::Uniform { low, high } => low + (high - low) * rng.random::<f64>(),
            Distribution::Lognormal { mu, sigma } => (mu + sigma * standard_normal(rng)).exp(),
        }
    }
}

/// A standard normal draw (Box–Muller on two uniforms; the first of the
/// pair, so every draw consumes exactly two uniforms).
fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// An uncertain configuration key and its distribution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Perturbation {
    /// A numeric config key, e.g. `vehicle.sprung_mass`.
    pub key: String,
    pub distribution: Distribution,
}

impl Perturbation {
    /// Parses `KEY=DIST` (the `--perturb` flag) and checks that KEY is a
    /// numeric key of the configuration.
    pub(crate) fn parse(text: &str) -> Result<Perturbation, ConfigError> {
        let (key, dist) = text.split_once('=').ok_or_else(|| ConfigError::Invalid {
            field: "--perturb".into(),
            message: format!("'{text}' is not KEY=DIST (e.g. vehicle.sprung_mass=normal:1410:70)"),
        })?;
        let key = key.trim().to_string();
        let distribution = Distribution::parse(dist, &format!("--perturb {key}"))?;
        let probe = serde_json::to_value(Config::default()).unwrap_or(Value::Null);
        match lookup(&probe, &key) {
            Some(Value::Number(n)) if n.is_f64() => Ok(Perturbation { key, distribution }),
            Some(Value::Number(_)) => Err(ConfigError::Invalid {
                field: format!("--perturb {key}"),
                message: "is an integer key (a seed or a count): it cannot be drawn from a continuous distribution; perturb a real-valued key".into(),
            }),
            Some(_) => Err(ConfigError::Invalid {
                field: format!("--perturb {key}"),
                message: "not a numeric config key".into(),
            }),
            None => Err(ConfigError::Invalid {
                field: format!("--perturb {key}"),
                message: "no such config key (see `isdlab config`)".into(),
            }),
        }
    }
}

fn lookup<'a>(v: &'a Value, key: &str) -> Option<&'a Value> {
    key.split('.').try_fold(v, |node, part| node.get(part))
}

/// The Monte Carlo set of a study: R realisations, the base road seed and
/// the perturbations.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MonteCarlo {
    pub roads: usize,
    pub road_seed_base: u64,
    pub perturb: Vec<Perturbation>,
    pub perturb_seed: u64,
}

/// One realisation: its road seed, its configuration and the values drawn
/// for the perturbed keys (in `perturb` order).
#[derive(Clone, Debug)]
pub(crate) struct Realisation {
    pub road_seed: u64,
    pub config: Config,
    pub drawn: Vec<f64>,
}

/// Most realisations of a study.
pub(crate) const MAX_ROADS: usize = 100_000;

/// A Monte Carlo set as the flags give it (`--roads`, `--perturb`,
/// `--perturb-seed`), before the seed of its first road is known.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MonteCarloFlags {
    /// Realisations (1 where not given).
    pub roads: Option<usize>,
    /// `KEY=DIST` each.
    pub perturb: Vec<String>,
    /// The perturbations' seed (1 where not given).
    pub perturb_seed: Option<u64>,
}

impl MonteCarloFlags {
    /// Whether any of them is given.
    pub(crate) fn given(&self) -> bool {
        self.roads.is_some() || !self.perturb.is_empty() || self.perturb_seed.is_some()
    }

    /// The set, its first road `road_seed`, checked.
    pub fn at(&self, road_seed: u64) -> Result<MonteCarlo, ConfigError> {
        let roads = self.roads.unwrap_or(1);
        let mc = MonteCarlo {
            roads,
            road_seed_base: road_seed,
            perturb: self
                .perturb
                .iter()
                .map(|p| Perturbation::parse(p))
                .collect::<Result<_, _>>()?,
            perturb_seed: self.perturb_seed.unwrap_or(1),
        };
        mc.validate()?;
        if !mc.perturb.is_empty() && roads < 2 {
            return Err(ConfigError::Invalid {
                field: "--perturb".into(),
                message: format!(
                    "draws the uncertain parameters once per realisation; with --roads {roads} \
                     there is one draw and no spread to report: add --roads R (R ≥ 2)"
                ),
            });
        }
        Ok(mc)
    }
}

impl MonteCarlo {
    /// One realisation on the configured road seed, nothing perturbed.
    pub(crate) fn single(road_seed: u64) -> MonteCarlo {
        MonteCarlo {
            roads: 1,
            road_seed_base: road_seed,
            perturb: Vec::new(),
            perturb_seed: 1,
        }
    }

    /// True when there is more than one realisation or a perturbation:
    /// outputs then carry statistics.
    pub(crate) fn is_statistical(&self) -> bool {
        self.roads > 1 || !self.perturb.is_empty()
    }

    /// Checks the number of realisations.
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        if self.roads == 0 || self.roads > MAX_ROADS {
            return Err(ConfigError::OutOfRange {
                field: "--roads".into(),
                value: self.roads as f64,
                allowed: format!("1 to {MAX_ROADS}"),
            });
        }
        // The realisations' roads are seeds base, base + 1, …: none wraps.
        let last = self.road_seed_base.checked_add(self.roads as u64 - 1);
        if last.is_none() {
            return Err(ConfigError::Invalid {
                field: "--road-seed".into(),
                message: format!(
                    "{} is out of range: allowed 0 to {} with --roads {} (realisation r drives on seed + r, which must not pass {})",
                    self.road_seed_base,
                    u64::MAX - (self.roads as u64 - 1),
                    self.roads,
                    u64::MAX
                ),
            });
        }
        let mut keys = std::collections::BTreeSet::new();
        if let Some(p) = self.perturb.iter().find(|p| !keys.insert(p.key.as_str())) {
            return Err(ConfigError::Invalid {
                field: format!("--perturb {}", p.key),
                message: "is perturbed twice; give each key one distribution".into(),
            });
        }
        Ok(())
    }

    /// The road seed of realisation `r`: the base + r. The one place it is
    /// computed; [`MonteCarlo::validate`] holds that no realisation's
    /// passes `u64::MAX`, so it never wraps (it saturates where a set was
    /// not validated).
    pub(crate) fn road_seed(&self, r: usize) -> u64 {
        self.road_seed_base.saturating_add(r as u64)
    }

    /// Realisation `r` of `base`: road seed base + r, perturbed keys drawn
    /// from (perturb_seed, r). A perturbed configuration that fails
    /// validation is an error naming the key and the drawn value.
    pub(crate) fn realisation(&self, base: &Config, r: usize) -> Result<Realisation, ConfigError> {
        let road_seed = self.road_seed(r);
        let mut config = base.clone();
        config.road.seed = road_seed;
        let mut drawn = Vec::with_capacity(self.perturb.len());
        if !self.perturb.is_empty() {
            let mut rng = ChaCha8Rng::seed_from_u64(self.perturb_seed);
            rng.set_stream(r as u64);
            let mut v = serde_json::to_value(&config).map_err(|e| ConfigError::Invalid {
                field: "config".into(),
                message: e.to_string(),
            })?;
            for p in &self.perturb {
                let x = p.distribution.sample(&mut rng);
                if !x.is_finite() {
                    return Err(ConfigError::Invalid {
                        field: format!("--perturb {}", p.key),
                        message: format!(
                            "realisation {r} drew {x}: the distribution {:?} overflows; give a smaller mean or spread",
                            p.distribution
                        ),
                    });
                }
                drawn.push(x);
                let slot = p
                    .key
                    .split('.')
                    .try_fold(&mut v, |node, part| node.get_mut(part))
                    .ok_or_else(|| ConfigError::Invalid {
                        field: format!("--perturb {}", p.key),
                        message: "no such config key".into(),
                    })?;
                *slot = serde_json::json!(x);
            }
            config = serde_json::from_value(v).map_err(|e| ConfigError::Invalid {
                field: "--perturb".into(),
                message: format!("realisation {r}: {e}"),
            })?;
            config.validate().map_err(|e| ConfigError::Invalid {
                field: "--perturb".into(),
                message: format!(
                    "realisation {r} drew {}: {e}",
                    self.perturb
                        .iter()
                        .zip(&drawn)
                        .map(|(p, x)| format!("{} = {x}", p.key))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            })?;
        }
        Ok(Realisation {
            road_seed,
            config,
            drawn,
        })
    }
}

/// Mean, sample standard deviation and the 95 % confidence interval of the
/// mean (Student's t) of the finite values; NaN where undefined (no value;
/// one value for the spread).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Summary {
    pub n: usize,
    pub mean: f64,
    pub sd: f64,
    pub ci95_low: f64,
    pub ci95_high: f64,
}

impl Summary {
    pub(crate) fn of(values: impl IntoIterator<Item = f64>) -> Summary {
        let v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        let n = v.len();
        if n == 0 {
            return Summary {
                n,
                mean: f64::NAN,
                sd: f64::NAN,
                ci95_low: f64::NAN,
                ci95_high: f64::NAN,
            };
        }
        let mean = v.iter().sum::<f64>() / n as f64;
        if n == 1 {
            return Summary {
                n,
                mean,
                sd: f64::NAN,
                ci95_low: f64::NAN,
                ci95_high: f64::NAN,
            };
        }
        let var = v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
        let sd = var.sqrt();
        let half = student_t_975(n - 1) * sd / (n as f64).sqrt();
        Summary {
            n,
            mean,
            sd,
            ci95_low: mean - half,
            ci95_high: mean + half,
        }
    }
}

/// The 97.5 % quantile of Student's t with `df` degrees of freedom (the
/// half-width factor of a two-sided 95 % interval): exact to 3 decimals
/// from a table up to 30, then the Cornish–Fisher expansion (error below
/// 1e-4 there).
pub(crate) fn student_t_975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    if df == 0 {
        return f64::NAN;
    }
    if df <= 30 {
        return TABLE[df - 1];
    }
    let z: f64 = 1.959_963_984_540_054;
    let v = df as f64;
    let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
    z + (z3 + z) / (4.0 * v)
        + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * v * v)
        + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * v * v * v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn realisations_are_reproducible_by_seed_and_differ_between_realisations() {
        let mc = MonteCarlo {
            roads: 4,
            road_seed_base: 10,
            perturb: vec![
                Perturbation::parse("vehicle.sprung_mass=normal:1410:70").unwrap(),
                Perturbation::parse("vehicle.h1=uniform:0.45:0.55").unwrap(),
            ],
            perturb_seed: 7,
        };
        let base = Config::default();
        let a = mc.realisation(&base, 2).unwrap();
        let b = mc.realisation(&base, 2).unwrap();
        assert_eq!(a.drawn, b.drawn);
        assert_eq!(a.road_seed, 12);
        assert_eq!(a.config.vehicle.sprung_mass, a.drawn[0]);
        assert_eq!(a.config.vehicle.h1, a.drawn[1]);
        assert!((0.45..=0.55).contains(&a.drawn[1]));
        let c = mc.realisation(&base, 3).unwrap();
        assert_ne!(a.drawn, c.drawn);
        let other_seed = MonteCarlo {
            perturb_seed: 8,
            ..mc.clone()
        };
        assert_ne!(other_seed.realisation(&base, 2).unwrap().drawn, a.drawn);
    }

    #[test]
    fn normal_draws_have_the_requested_mean_and_spread() {
        let d = Distribution::parse("normal:1410:70", "x").unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let s = Summary::of((0..20_000).map(|_| d.sample(&mut rng)));
        // Standard errors: 70/√20000 = 0.49 for the mean, ≈ 0.35 for the sd.
        assert!((s.mean - 1410.0).abs() < 2.5, "{}", s.mean);
        assert!((s.sd - 70.0).abs() < 2.0, "{}", s.sd);
        let l = Distribution::parse("lognormal:0:0.1", "x").unwrap();
        let mut logs: Vec<f64> = (0..20_000).map(|_| l.sample(&mut rng).ln()).collect();
        logs.sort_by(f64::total_cmp);
        assert!(
            logs[10_000].abs() < 0.005,
            "median of ln X {}",
            logs[10_000]
        );
    }

    #[test]
    fn bad_perturbations_name_the_key_and_the_allowed_forms() {
        for (text, needle) in [
            ("vehicle.sprung_mass", "KEY=DIST"),
            ("vehicle.mass_of_moon=normal:1:1", "no such config key"),
            ("road.frame=uniform:0:1", "not a numeric"),
            ("vehicle.h1=gamma:1:1", "unknown distribution"),
            ("vehicle.h1=normal:1:-1", "≥ 0"),
            ("vehicle.h1=uniform:2:1", "below the lower bound"),
            ("vehicle.h1=normal:x:1", "not a finite number"),
        ] {
            let err = Perturbation::parse(text).unwrap_err().to_string();
            assert!(err.contains(needle), "{text}: {err}");
        }
    }

    #[test]
    fn a_perturbed_value_outside_the_valid_range_is_an_error_naming_it() {
        let mc = MonteCarlo {
            roads: 1,
            road_seed_base: 1,
            perturb: vec![Perturbation::parse("vehicle.sprung_mass=uniform:-20:-10").unwrap()],
            perturb_seed: 1,
        };
        let err = mc
            .realisation(&Config::default(), 0)
            .unwrap_err()
            .to_string();
        assert!(err.contains("vehicle.sprung_mass = -1"), "{err}");
    }

    #[test]
    fn the_summary_matches_hand_computed_statistics() {
        let s = Summary::of([1.0, 2.0, 3.0, 4.0, f64::NAN]);
        assert_eq!(s.n, 4);
        assert_eq!(s.mean, 2.5);
        let sd = (5.0f64 / 3.0).sqrt();
        assert!((s.sd - sd).abs() < 1e-15);
        let half = 3.182 * sd / 2.0;
        assert!((s.ci95_high - 2.5 - half).abs() < 1e-12);
        assert!(Summary::of([1.0]).sd.is_nan());
        // The expansion joins the table: t(30) = 2.042, t(31) ≈ 2.0395.
        assert!((student_t_975(31) - 2.0395).abs() < 2e-4);
        assert!((student_t_975(120) - 1.9799).abs() < 2e-4);
    }
}
