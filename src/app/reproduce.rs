//! `isdlab reproduce liu2023`: the seed study's Tables 3 and 4 on many
//! roads, with confidence intervals ([`crate::studies::liu2023`]).

use super::AppError;
use crate::engine::cpu::LaneProgress;
use crate::studies::liu2023::{self, Candidate, Liu2023Results, Liu2023Spec};

/// Road seeds a reproduction takes: two at least (a confidence interval
/// needs two roads).
pub const SEEDS: (usize, usize) = (2, 1000);

/// A reproduction to run.
pub struct ReproduceRequest {
    /// Road seeds per comparison, [`SEEDS`].
    pub seeds: usize,
    pub first_seed: u64,
    /// The candidates (`NAME=EXPR:b=…`, `--network`); empty: the paper's
    /// Table 3.
    pub networks: Vec<String>,
    pub progress: Option<LaneProgress>,
}

/// Checks `request` and runs it on the f64 reference; returns its spec
/// (its lane count) and results.
pub fn run(request: ReproduceRequest) -> Result<(Liu2023Spec, Liu2023Results), AppError> {
    if !(SEEDS.0..=SEEDS.1).contains(&request.seeds) {
        return Err(AppError::Input(format!(
            "--seeds {} is out of range: allowed {} to {} (a confidence interval needs two roads)",
            request.seeds, SEEDS.0, SEEDS.1
        )));
    }
    let mut spec = Liu2023Spec {
        seeds: request.seeds,
        first_seed: request.first_seed,
        ..Liu2023Spec::paper()?
    };
    if !request.networks.is_empty() {
        spec.candidates = request
            .networks
            .iter()
            .map(|n| Candidate::parse(n, "--network"))
            .collect::<Result<_, _>>()?;
    }
    let results = liu2023::run(&spec, request.progress)?;
    Ok((spec, results))
}
