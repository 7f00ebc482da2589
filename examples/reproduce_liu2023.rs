//! Reproduction of Liu et al. (2023), Table 2 and the means for Table 4.
//!
//!     cargo run --release --example reproduce_liu2023
//!     cargo run --release --example reproduce_liu2023 -- L4 kf=..,kr=..,cf=..,cr=..,bf=..,br=..
//!
//! Without arguments: the passive metrics (the paper's Table 2) with
//! isdlab's defaults, with `configs/liu2023.toml` and with each of the
//! config's changes on its own, as mean ± standard deviation over road
//! seeds 1–20 (the paper's realisation is unknown), and an independent
//! check: a linear quarter-car of the front corner on the same road,
//! evaluated by frequency response from the network's own admittance Y(s).
//!
//! With a topology and element values (for instance the paper's Table 3
//! optimum of a layout): that suspension against passive, on both models,
//! as the paper's Table 4 compares them.

use std::sync::Arc;

use isdlab::config::{Config, SuspensionParams};
use isdlab::engine::{BatchEvaluator, CpuBackend, Lane};
use isdlab::model::network::{resolve, Topology};

/// The paper's Table 2 (passive): BA m/s², RA rad/s², PA rad/s², SWS m, DTL kN.
const PAPER_TABLE2: [f64; 5] = [0.868, 0.634, 0.489, 0.0395, 0.877];
const NAMES: [&str; 5] = ["BA m/s²", "RA rad/s²", "PA rad/s²", "SWS m", "DTL kN"];
const SEEDS: std::ops::RangeInclusive<u64> = 1..=20;

fn liu2023() -> Config {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("configs/liu2023.toml");
    Config::from_toml_file(&path).unwrap_or_else(|e| panic!("{e}"))
}

/// Mean and standard deviation over the seeds of the five RMS metrics.
fn metrics(cfg: &Config, topology: &Arc<Topology>, params: SuspensionParams) -> [(f64, f64); 5] {
    cfg.validate().unwrap_or_else(|e| panic!("{e}"));
    let lanes: Vec<Lane> = SEEDS
        .map(|road_seed| Lane {
            topology: topology.clone(),
            params,
            road_seed,
        })
        .collect();
    let results = CpuBackend::new().evaluate(cfg, &lanes).expect("evaluate");
    let mut out = [(0.0, 0.0); 5];
    for (k, o) in out.iter_mut().enumerate() {
        let v: Vec<f64> = results.iter().map(|r| r.metrics.to_array()[k]).collect();
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        *o = (mean, sd);
    }
    out
}

fn row(label: &str, m: &[(f64, f64); 5]) {
    let cells: Vec<String> = m.iter().map(|(a, s)| format!("{a:.4} ± {s:.4}")).collect();
    println!("| {label} | {} |", cells.join(" | "));
}

/// [BA m/s², SWS m, DTL kN] of the front corner as a quarter-car.
fn front_quarter_car(cfg: &Config, topology: &Topology, params: &SuspensionParams) -> [f64; 3] {
    let r = isdlab::studies::quarter_car::front_corner(cfg, topology, params)
        .unwrap_or_else(|e| panic!("{e}"));
    [r.body_acc, r.sws, r.dtl_kn]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let passive = Arc::new(resolve("passive").expect("passive"));
    let study = liu2023();
    if let [topo, values] = args.as_slice() {
        compare(&study, &passive, topo, values);
        return;
    }
    let header = format!("| run (20 road seeds) | {} |", NAMES.join(" | "));
    println!("Table 2, passive, step-steer-brake, class B:\n");
    println!("{header}\n|---|---|---|---|---|---|");
    let cells: Vec<String> = PAPER_TABLE2.iter().map(|v| format!("{v}")).collect();
    println!("| paper (Liu et al. 2023) | {} |", cells.join(" | "));
    let default = Config::default();
    let p = default.suspension;
    row("isdlab defaults", &metrics(&default, &passive, p));
    let mut time = default.clone();
    time.road.frame = study.road.frame;
    row("defaults + time-frame road", &metrics(&time, &passive, p));
    let mut start = time.clone();
    start.road.fade_start_m = study.road.fade_start_m;
    start.road.fade_in_m = study.road.fade_in_m;
    start.road.n_min = study.road.n_min;
    row(
        "… + no fade-in, 0.01 Hz cut-off",
        &metrics(&start, &passive, p),
    );
    let mut paper_lt = default.clone();
    paper_lt.vehicle.geometric_load_transfer = false;
    row(
        "defaults + the paper's load transfer",
        &metrics(&paper_lt, &passive, p),
    );
    let liu = metrics(&study, &passive, p);
    row("configs/liu2023.toml (all of the above)", &liu);
    // Diagnostic, not a fit: the roughness the paper's BA would need, and
    // what it does to the other four.
    let factor = (PAPER_TABLE2[0] / liu[0].0).powi(2);
    let mut rough = study.clone();
    rough.road.gd_n0 = Some(study.road.gd_n0_effective() * factor);
    row(
        &format!("liu2023 with G_d(n0) × {factor:.2} (the paper's BA)"),
        &metrics(&rough, &passive, p),
    );
    let mut straight = study.clone();
    straight.maneuver.kind = isdlab::model::maneuver::ManeuverKind::Straight;
    row(
        "liu2023, straight (no steer, no brake)",
        &metrics(&straight, &passive, p),
    );

    println!("\nIndependent check: linear quarter-car of the front corner, same road (class B, 20 m/s):\n");
    let q = front_quarter_car(&study, &passive, &p);
    println!("| model | BA m/s² | SWS m | DTL kN |\n|---|---|---|---|");
    println!(
        "| paper, Table 2 (full car) | {} | {} | {} |",
        PAPER_TABLE2[0], PAPER_TABLE2[3], PAPER_TABLE2[4]
    );
    println!(
        "| quarter-car, frequency response | {:.4} | {:.4} | {:.4} |",
        q[0], q[1], q[2]
    );
    let mut default_road = study.clone();
    default_road.road.n_min = Config::default().road.n_min;
    let qd = front_quarter_car(&default_road, &passive, &p);
    println!(
        "| quarter-car, 0.2 Hz cut-off | {:.4} | {:.4} | {:.4} |",
        qd[0], qd[1], qd[2]
    );
}

/// One suspension against passive, on the full model (liu2023, 20 seeds)
/// and on the quarter-car: the paper's Table 4 for one layout.
fn compare(study: &Config, passive: &Arc<Topology>, topo: &str, values: &str) {
    let topology = Arc::new(resolve(topo).unwrap_or_else(|e| panic!("{topo}: {e}")));
    let mut params = study.suspension;
    for part in values.split(',').filter(|p| !p.trim().is_empty()) {
        let (name, value) = part
            .split_once('=')
            .unwrap_or_else(|| panic!("'{part}' is not NAME=VALUE"));
        let value: f64 = value
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("{name}: '{value}' is not a number"));
        params
            .set(name.trim(), value)
            .unwrap_or_else(|e| panic!("{e}"));
    }
    let base = metrics(study, passive, study.suspension);
    let isd = metrics(study, &topology, params);
    println!(
        "{} at {values}, against passive (configs/liu2023.toml, 20 road seeds):\n",
        topology.name
    );
    println!(
        "| metric | passive | {} | change |\n|---|---|---|---|",
        topology.name
    );
    for k in 0..5 {
        let change = 100.0 * (isd[k].0 - base[k].0) / base[k].0;
        println!(
            "| {} | {:.4} | {:.4} | {change:+.1} % |",
            NAMES[k], base[k].0, isd[k].0
        );
    }
    let qp = front_quarter_car(study, passive, &study.suspension);
    let qi = front_quarter_car(study, &topology, &params);
    println!("\nQuarter-car (front corner, frequency response):\n\n| metric | passive | {} | change |\n|---|---|---|---|", topology.name);
    for (k, name) in ["BA m/s²", "SWS m", "DTL kN"].iter().enumerate() {
        println!(
            "| {name} | {:.4} | {:.4} | {:+.1} % |",
            qp[k],
            qi[k],
            100.0 * (qi[k] - qp[k]) / qp[k]
        );
    }
}
