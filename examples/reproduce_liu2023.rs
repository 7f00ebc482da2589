//! The reproduction of Liu et al. (2023): the report of
//! `isdlab reproduce liu2023` (Tables 2 and 4 beside the paper's values,
//! the quarter-car, the fishhook-brake and the 0.4–4 Hz spectra).
//!
//!     cargo run --release --example reproduce_liu2023
//!     cargo run --release --example reproduce_liu2023 -- L4 kf=..,kr=..,cf=..,cr=..,bf=..,br=..
//!
//! With a topology and element values: that suspension in place of the
//! paper's Table 3 optima, through the same comparisons.

use std::process::ExitCode;

use isdlab::app::reproduce::{run, ReproduceRequest};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let networks = match args.as_slice() {
        [topology, values] => vec![format!("{topology}:{values}")],
        _ => Vec::new(),
    };
    // The paper's comparison: 20 road seeds from 1.
    let request = ReproduceRequest {
        seeds: 20,
        first_seed: 1,
        networks,
        progress: None,
    };
    match run(request) {
        Ok((_, results)) => {
            print!("{}", isdlab::report::liu2023::markdown(&results));
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("reproduce_liu2023: {e}");
            ExitCode::from(2)
        }
    }
}
