//! `isdlab reproduce liu2023`: the paper's Tables 2 and 4, the quarter-car,
//! the fishhook and the 0.4–4 Hz spectra beside isdlab's, as Markdown on
//! stdout and, with `--out`, as files.

use std::path::PathBuf;
use std::time::Instant;

use clap::{Args, ValueEnum};

use isdlab::studies::liu2023::{self, Candidate, Liu2023Spec};

use super::failure::{cpu_progress, Failure};

/// The studies `reproduce` knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Study {
    /// Liu, Shi, Du, Yang and Zhu (2023), "Topological Optimization of Vehicle ISD Suspension under Steering Braking Condition".
    Liu2023,
}

#[derive(Args, Debug)]
pub struct ReproduceArgs {
    /// The study to reproduce.
    #[arg(value_enum)]
    pub study: Study,
    /// Road seeds per comparison (every suspension drives the same ones).
    #[arg(long, default_value_t = 20)]
    pub seeds: usize,
    /// The first road seed.
    #[arg(long, default_value_t = 1)]
    pub first_seed: u64,
    /// A network and its element values to compare with passive instead of the paper's Table 3 optima (repeatable), e.g. --network "L4:kf=15500,kr=11900,cf=1380,cr=1000,bf=225,br=109".
    #[arg(long)]
    pub network: Vec<String>,
    /// Directory for report.md, the tables as CSV, psd_mean.csv, psd.png and run.json.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Road seeds a comparison may take.
const SEEDS: (usize, usize) = (2, 1000);

pub fn reproduce(args: ReproduceArgs) -> Result<(), Failure> {
    let Study::Liu2023 = args.study;
    if !(SEEDS.0..=SEEDS.1).contains(&args.seeds) {
        return Err(Failure::input(format!(
            "--seeds {} is out of range: allowed {} to {} (a confidence interval needs two roads)",
            args.seeds, SEEDS.0, SEEDS.1
        )));
    }
    let mut spec = Liu2023Spec {
        seeds: args.seeds,
        first_seed: args.first_seed,
        ..Liu2023Spec::paper()?
    };
    if !args.network.is_empty() {
        spec.candidates = args
            .network
            .iter()
            .map(|n| Candidate::parse(n, "--network"))
            .collect::<Result<_, _>>()?;
    }
    let start = Instant::now();
    let progress = if args.quiet {
        None
    } else {
        cpu_progress("reproduce liu2023")
    };
    let results = liu2023::run(&spec, progress)?;
    let wall = start.elapsed().as_secs_f64();
    if let Some(dir) = &args.out {
        isdlab::report::liu2023::write_reproduction(&results, dir, wall).map_err(|e| Failure {
            code: 1,
            message: format!("writing {e}"),
        })?;
    }
    print!("{}", isdlab::report::liu2023::markdown(&results));
    if !args.quiet {
        eprintln!(
            "isdlab: {} lanes in {wall:.1} s{}",
            spec.lane_count(),
            args.out
                .as_ref()
                .map(|d| format!("; files in {}", d.display()))
                .unwrap_or_default()
        );
    }
    Ok(())
}
