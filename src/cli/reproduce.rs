//! `isdlab reproduce liu2023`: the paper's Tables 2 and 4, the quarter-car,
//! the fishhook and the 0.4–4 Hz spectra beside isdlab's, as Markdown on
//! stdout and, with `--out`, as files.

use super::out::out;
use std::time::Instant;

use isdlab::app::reproduce::{run, ReproduceRequest};

use super::args::{ReproduceArgs, Study};
use isdlab::app::take_out;

use super::backend::cpu_progress;
use super::failure::Failure;

/// Road seeds a comparison may take.
pub fn reproduce(args: ReproduceArgs) -> Result<(), Failure> {
    let Study::Liu2023 = args.study;
    let start = Instant::now();
    let progress = if args.quiet {
        None
    } else {
        cpu_progress("reproduce liu2023")
    };
    let (spec, results) = run(ReproduceRequest {
        seeds: args.seeds,
        first_seed: args.first_seed,
        networks: args.network.clone(),
        progress,
    })?;
    let wall = start.elapsed().as_secs_f64();
    if let Some(dir) = &args.out {
        let _lock = take_out(dir, None)?;
        isdlab::report::liu2023::write_reproduction(&results, dir, wall)
            .map_err(|e| Failure::failed(format!("writing {e}")))?;
    }
    out!("{}", isdlab::report::liu2023::markdown(&results))?;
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
