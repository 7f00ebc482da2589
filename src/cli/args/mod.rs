//! The command line's arguments (clap): one struct per command, the run
//! flags that simulate, scan and optimize share ([`RunArgs`]), and the
//! closed sets of names as value enums (clap lists them and refuses any
//! other, with exit status 2).

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

#[derive(Parser, Debug)]
#[command(name = "isdlab", version, about = "Inerter-spring-damper suspension lab: batched 14-DOF vehicle simulation", long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

impl Cli {
    /// Bare `isdlab`: `isdlab simulate` with every default, parsed from the
    /// same definitions.
    pub fn bare() -> Command {
        Cli::parse_from(["isdlab", "simulate"])
            .command
            .expect("`isdlab simulate` is a command")
    }
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Simulate one vehicle run and print its metrics.
    Simulate(SimulateArgs),
    /// Print a network's admittance Y(s) = F / (ż_u − ż_s).
    Topology(TopologyArgs),
    /// Measure lane throughput at several batch sizes.
    Bench(BenchArgs),
    /// NSGA-II: a benchmark problem (--problem), the suspension problem (--topology), or a topology search over many networks (--networks).
    Optimize(OptimizeArgs),
    /// List every distinct series-parallel network within an element budget.
    Networks(NetworksArgs),
    /// Run random lanes on both backends and compare every metric (exit 0 only when within tolerance).
    Crosscheck(CrosscheckArgs),
    /// Print the full default configuration as TOML (a starting point for --config), list the built-in configurations (--list) or print one (--show NAME).
    Config(ConfigArgs),
    /// Pick one design of a result directory (optimize, a network search, scan; merged ones too): its network, values, metrics against passive and run conditions; --out writes a design file that simulate --design re-runs.
    Design(DesignArgs),
    /// Scan parameter grids (the inertance sweep, any grid, or a list of points) over topologies, with Monte Carlo and shards.
    Scan(ScanArgs),
    /// Combine the output directories of a sharded scan or network search into what a single run writes.
    Merge(MergeArgs),
    /// Write a Slurm job-array batch script that runs a scan (or a network search) in shards.
    SlurmScript(SlurmScriptArgs),
    /// Reproduce a published study beside its printed values: liu2023 (Tables 2 and 4, the quarter-car, the fishhook, the 0.4–4 Hz spectra).
    Reproduce(ReproduceArgs),
    /// Verify a result directory: finish (or roll back) a write a crash interrupted, then check every file of its set against the SHA-256 its .isdlab-files records (exit 0 only when the set is whole).
    Check(CheckArgs),
}

#[derive(Args, Debug)]
pub struct CheckArgs {
    /// The result directory (of simulate --out, scan, merge, optimize, reproduce).
    pub dir: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct ConfigArgs {
    /// Print this built-in configuration (e.g. liu2023), or `default`.
    #[arg(long, conflicts_with = "list")]
    pub show: Option<String>,
    /// List the built-in configurations, one per line.
    #[arg(long)]
    pub list: bool,
}

#[derive(Args, Debug)]
pub struct DesignArgs {
    /// The result directory: of optimize --topology, optimize --networks, scan, or a merge of their shards.
    pub dir: PathBuf,
    /// The design id (the `design` column; any unique prefix of 4 or more hex digits).
    #[arg(long, conflicts_with = "knee")]
    pub id: Option<String>,
    /// The front's knee: the recommended compromise.
    #[arg(long)]
    pub knee: bool,
    /// Write the design file (TOML) that `isdlab simulate --design FILE` re-runs.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug, Clone)]
pub struct ScanArgs {
    /// The inertance sweep: b_f = b_r from START to END in COUNT values, e.g. 0:5000:51 (kg); START > END sweeps downward.
    #[arg(long)]
    pub inertance: Option<String>,
    /// Topologies, comma separated: presets or network expressions [default: passive,L1,...,L8].
    #[arg(long)]
    pub topology: Option<String>,
    /// A cartesian grid over parameter names of simulate --params, e.g. bf=0:5000:101,br=0:5000:101.
    #[arg(long)]
    pub grid: Option<String>,
    /// A CSV file of parameter sets: a header of parameter names (as in --params), one row per set.
    #[arg(long)]
    pub points: Option<PathBuf>,
    /// Fixed element values of every point, e.g. cf=1500 (names: kf kr cf cr bf br Kf Kr).
    #[arg(long)]
    pub params: Option<String>,
    #[command(flatten)]
    pub run: RunArgs,
    #[command(flatten)]
    pub goals: ProblemFlags,
    /// Evaluate the I-th of N deterministic, disjoint parts, e.g. --shard 2/4 (I from 1; in a Slurm array, --shard ${SLURM_ARRAY_TASK_ID}/4).
    #[arg(long)]
    pub shard: Option<String>,
    /// Output directory (scan.csv, scan.json, plots).
    #[arg(long)]
    pub out: PathBuf,
    /// Continue an interrupted scan in --out from its last finished batch.
    #[arg(long)]
    pub resume: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Lanes per batch [default: 16384 on a GPU adapter, 512 per CPU thread].
    #[arg(long)]
    pub batch: Option<usize>,
    /// Worker threads of the cpu backend (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

#[derive(Args, Debug)]
pub struct NetworksArgs {
    /// Element budget: at most this many inerters (b), springs (k) and dampers (c), each 0-9, e.g. b=1,k=2,c=2.
    #[arg(long)]
    pub elements: String,
    /// Networks on their own, without the supporting spring K in parallel.
    #[arg(long)]
    pub no_support: bool,
    /// Print JSON.
    #[arg(long, conflicts_with = "csv")]
    pub json: bool,
    /// Print CSV.
    #[arg(long)]
    pub csv: bool,
    /// Most networks a listing may hold.
    #[arg(long, default_value_t = isdlab::model::network::MAX_NETWORKS)]
    pub max: usize,
}

#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The shard output directories (any order).
    #[arg(required = true)]
    pub dirs: Vec<PathBuf>,
    /// Output directory of the merged scan.
    #[arg(long)]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct SlurmScriptArgs {
    /// Number of shards (array tasks 1..N).
    #[arg(long)]
    pub shards: u64,
    /// Directory under which shard I writes shard-I/ (and the merge goes).
    #[arg(long)]
    pub out: PathBuf,
    /// Job name.
    #[arg(long, default_value = "isdlab-scan")]
    pub job_name: String,
    /// Slurm partition (default: the cluster's default).
    #[arg(long)]
    pub partition: Option<String>,
    /// Time limit per task, e.g. 02:00:00.
    #[arg(long)]
    pub time: Option<String>,
    /// CPUs per task.
    #[arg(long)]
    pub cpus_per_task: Option<u32>,
    /// Most tasks running at once (the array's %N throttle).
    #[arg(long)]
    pub max_parallel: Option<u64>,
    /// The isdlab binary the tasks run [default: this one].
    #[arg(long)]
    pub isdlab: Option<PathBuf>,
    /// Write the script here instead of printing it.
    #[arg(long)]
    pub write: Option<PathBuf>,
    /// What the tasks run: scan, or optimize (a network search, --networks).
    #[arg(long, default_value = "scan")]
    pub command: String,
    /// The scan's (or the search's) arguments (after --), e.g. -- --inertance 0:5000:51 --backend cpu.
    #[arg(last = true)]
    pub scan_args: Vec<String>,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Backends to measure side by side, comma separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "cpu,gpu")]
    pub backend: Vec<BackendName>,
    /// Batch sizes, comma separated.
    #[arg(long, default_value = "1024,16384")]
    pub lanes: String,
    /// Worker threads of the cpu backend (default: all cores; at most 4× the cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Manoeuvre to simulate.
    #[arg(long, value_enum, default_value = "step-steer-brake")]
    pub maneuver: Maneuver,
    /// Simulated duration, s (default: the manoeuvre's).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Integration step, s (default: the config's, 0.001).
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// The networks the lanes take in turn, as optimize --networks takes them (a budget such as b=1,k=2,c=2 or a list) [default: passive, L1–L8].
    #[arg(long)]
    pub networks: Option<String>,
    /// Repetitions per backend and size; the median is reported.
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,
    /// Seed of the random parameter sets.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct OptimizeArgs {
    /// Benchmark problem: zdt1, zdt2, zdt3, dtlz2, bnh, tnk, osy.
    #[arg(long)]
    pub problem: Option<String>,
    /// Suspension problem for this topology (preset or expression).
    #[arg(long)]
    pub topology: Option<String>,
    /// Topology search: every network within an element budget (b=1,k=2,c=2, as `isdlab networks --elements`), or a comma-separated list of presets and expressions; each network is an island, all evaluated as one batch per generation.
    #[arg(long)]
    pub networks: Option<String>,
    /// With a --networks budget: networks without the supporting spring K.
    #[arg(long)]
    pub no_support: bool,
    /// With --networks: run the I-th of N deterministic, disjoint parts of the networks, e.g. --shard 2/4 (combine with isdlab merge).
    #[arg(long)]
    pub shard: Option<String>,
    /// Population size (default 100 for benchmarks, 200 for the suspension problem).
    #[arg(long)]
    pub pop: Option<usize>,
    /// Generations, the random initial population counting as the first
    /// (default 250 for benchmarks, 100 for the suspension problem).
    #[arg(long)]
    pub gens: Option<usize>,
    /// Seed of the optimiser.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output directory.
    #[arg(long)]
    pub out: PathBuf,
    /// Continue from DIR/checkpoint.json.
    #[arg(long)]
    pub resume: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// SBX distribution index.
    #[arg(long, default_value_t = 15.0)]
    pub sbx_eta: f64,
    /// Crossover probability per mating.
    #[arg(long, default_value_t = 0.9)]
    pub sbx_prob: f64,
    /// Polynomial-mutation distribution index.
    #[arg(long, default_value_t = 20.0)]
    pub pm_eta: f64,
    /// Per-variable mutation probability (default min(0.5, 1/n)).
    #[arg(long)]
    pub pm_prob_var: Option<f64>,
    /// With --backend gpu: write the front without confirming it on the cpu f64 reference (no reference columns).
    #[arg(long)]
    pub no_confirm: bool,
    /// The suspension problem's vehicle, road and backend (robust design
    /// with --roads and --perturb: objectives and constraints on the means).
    #[command(flatten)]
    pub run: RunArgs,
    #[command(flatten)]
    pub goals: ProblemFlags,
}

#[derive(Args, Debug)]
pub struct CrosscheckArgs {
    /// Random lanes over the optimisation box (half per manoeuvre).
    #[arg(long, default_value_t = 512)]
    pub lanes: usize,
    /// Seed of the random parameter sets.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// TOML file overriding the defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// ISO 8608 road class of every lane, replacing the config's: A..H, or none for a flat road.
    #[arg(long, value_enum, ignore_case = true, hide_possible_values = true)]
    pub road_class: Option<RoadClass>,
    /// Members K of the f32 roundoff ensemble: the f64 reference run K more times rounding as f32 would (8 to 256).
    #[arg(long, default_value_t = 8)]
    pub ensemble: usize,
    /// Skip the input probes (four more reference runs; a diagnostic printed beside the spread).
    #[arg(long)]
    pub no_probes: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

#[derive(Args, Debug)]
pub struct SimulateArgs {
    /// Topology: passive, L1..L8, or a network expression such as "K | b - (k | c)".
    #[arg(long)]
    pub topology: Option<String>,
    /// Element values, e.g. kf=20000,cf=1500,bf=300 (names: kf kr cf cr bf br Kf Kr).
    #[arg(long)]
    pub params: Option<String>,
    #[command(flatten)]
    pub run: RunArgs,
    /// Directory for timeseries.csv and metrics.json.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Time-series decimation: one row every N steps (with --out).
    #[arg(long, default_value_t = 1)]
    pub every: usize,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Also simulate this topology on the same vehicle and road (e.g. passive), at the configuration's own values (those every optimisation and scan compares against), not at --params: metrics side by side, plots overlaid.
    #[arg(long)]
    pub compare: Option<String>,
    /// Element values of the --compare run, on top of the configuration's (e.g. cf=1500).
    #[arg(long, requires = "compare")]
    pub compare_params: Option<String>,
    /// A design file (`isdlab design DIR --out FILE.toml`): simulate that design on the conditions, road realisations and backend it was found under, and check the result against its recorded values.
    #[arg(long, conflicts_with_all = ["topology", "params"])]
    pub design: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct TopologyArgs {
    /// Preset name (passive, L1..L8) or network expression.
    pub name: String,
    /// Element values K=..,k=..,c=..,b=.. (defaults: front axle of docs/model.md §6, b = 500 kg).
    #[arg(long)]
    pub params: Option<String>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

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

mod flags;
pub use flags::*;

#[cfg(test)]
mod tests;
