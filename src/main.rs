//! The `isdlab` command line: parse, call the library, print.
//!
//! Exit status: 0 success, 2 bad input (unknown name, value out of range,
//! unreadable config), 1 any other failure.

mod cli;

use std::process::ExitCode;

use clap::Parser;

use cli::args::{Cli, Command, SimulateArgs};
use cli::commands::{bench, crosscheck, optimize, simulate, topology};
use cli::failure::Failure;
use isdlab::config::Config;

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        None => simulate(SimulateArgs {
            backend: "cpu".into(),
            every: 1,
            roads: 1,
            perturb_seed: 1,
            ..Default::default()
        }),
        Some(Command::Simulate(a)) => simulate(a),
        Some(Command::Topology(a)) => topology(a),
        Some(Command::Bench(a)) => bench(a),
        Some(Command::Crosscheck(a)) => crosscheck(a),
        Some(Command::Optimize(a)) => optimize(a),
        Some(Command::Scan(a)) => cli::scan::scan(a),
        Some(Command::Merge(a)) => cli::scan::merge(a),
        Some(Command::SlurmScript(a)) => cli::scan::slurm_script(a),
        Some(Command::Config) => match toml::to_string_pretty(&Config::default()) {
            Ok(text) => {
                print!("{text}");
                Ok(())
            }
            Err(e) => Err(Failure {
                code: 1,
                message: format!("serialising the default config: {e}"),
            }),
        },
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            eprintln!("isdlab: error: {}", f.message);
            ExitCode::from(f.code)
        }
    }
}
