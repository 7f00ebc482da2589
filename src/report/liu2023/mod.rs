//! The files of `isdlab reproduce liu2023 --out DIR`:
//!
//! * `report.md`: every table, the paper's values beside isdlab's (what the
//!   command prints);
//! * `table2.csv`, `table4.csv`, `quarter_car.csv`, `struts.csv`,
//!   `fishhook.csv`, `psd_band.csv`: the tables' numbers, one row per
//!   comparison;
//! * `psd_mean.csv` and `psd.png`: the mean acceleration PSDs over the
//!   roads, per set-up and suspension (passive black);
//! * `run.json`: what ran.
//!
//! Written as one set: all of them or, on a failure, none.

pub(crate) mod markdown;

use std::path::Path;

use serde_json::{json, Value};

use crate::files::{FileSet, WriteError};
use crate::json::json_number;
use crate::report::plots::{panels_plot, Panel, Series, YAxis};
use crate::studies::liu2023::paper::{METRICS, TABLE2_PASSIVE};
use crate::studies::liu2023::{
    Liu2023Results, Paired, Setup, PSD_BAND_HZ, PSD_POINT_HZ, PSD_SIGNALS,
};
use crate::studies::montecarlo::Summary;
use crate::studies::scan::{csv_number, csv_text};

pub use markdown::markdown;

/// The paired comparison's CSV fields: passive and network mean and sd,
/// change %, its 95 % interval, roads.
const PAIRED_FIELDS: &str = "passive_mean,passive_sd,network_mean,network_sd,change_pct,change_ci95_low_pct,change_ci95_high_pct,roads";

fn paired_fields(p: &Paired) -> String {
    let (lo, hi) = p.change_ci_pct();
    [
        p.passive.mean,
        p.passive.sd,
        p.network.mean,
        p.network.sd,
        p.change_pct(),
        lo,
        hi,
    ]
    .map(csv_number)
    .join(",")
        + &format!(",{}", p.difference.n)
}

fn table2_csv(r: &Liu2023Results) -> String {
    let mut s = String::from("run,metric,unit,paper,mean,sd,roads\n");
    for row in &r.table2 {
        for (m, (name, _, unit)) in METRICS.iter().enumerate() {
            let sum = Summary::of(row.per_road.iter().map(|x| x[m]));
            s.push_str(&format!(
                "{},{name},{unit},{},{},{},{}\n",
                csv_text(&row.label),
                csv_number(TABLE2_PASSIVE[m]),
                csv_number(sum.mean),
                csv_number(sum.sd),
                sum.n
            ));
        }
    }
    s
}

fn table4_csv(r: &Liu2023Results) -> String {
    let mut s =
        format!("setup,network,metric,unit,paper_rms,paper_change_pct,{PAIRED_FIELDS},verdict\n");
    for row in r.table4() {
        let (name, _, unit) = METRICS[row.metric];
        let (a, b) = row.paper.unwrap_or((f64::NAN, f64::NAN));
        s.push_str(&format!(
            "{},{},{name},{unit},{},{},{},{}\n",
            row.setup.name(),
            csv_text(&row.network),
            csv_number(a),
            csv_number(b),
            paired_fields(&row.isdlab),
            row.verdict.map(|v| v.name()).unwrap_or("")
        ));
    }
    s
}

fn quarter_car_csv(r: &Liu2023Results) -> String {
    let mut s = String::from(
        "setup,network,metric,unit,paper_change_pct,qc_front_passive,qc_front_network,qc_front_change_pct,\
         qc_rear_passive,qc_rear_network,qc_rear_change_pct,straight_change_pct,straight_ci95_low_pct,\
         straight_ci95_high_pct,step_change_pct,step_ci95_low_pct,step_ci95_high_pct,models_agree\n",
    );
    for row in r.quarter_car() {
        let (name, _, unit) = METRICS[row.metric];
        let (sl, sh) = row.straight.change_ci_pct();
        let (tl, th) = row.step.change_ci_pct();
        let nums = [
            row.paper_change_pct.unwrap_or(f64::NAN),
            row.front.0,
            row.front.1,
            row.change_pct(true),
            row.rear.0,
            row.rear.1,
            row.change_pct(false),
            row.straight.change_pct(),
            sl,
            sh,
            row.step.change_pct(),
            tl,
            th,
        ]
        .map(csv_number)
        .join(",");
        s.push_str(&format!(
            "{},{},{name},{unit},{nums},{}\n",
            row.setup.name(),
            csv_text(&row.network),
            row.models_agree()
        ));
    }
    s
}

fn struts_csv(r: &Liu2023Results) -> String {
    let mut s = String::from(
        "network,corner,freq_hz,stiffness_n_per_m,damping_ns_per_m,stiffness_ratio,damping_ratio\n",
    );
    for (name, st) in names(r).iter().zip(&r.struts) {
        for (k, corner) in ["front", "rear"].iter().enumerate() {
            let p = &r.struts[0][k];
            let nums = [
                st[k].freq_hz,
                st[k].stiffness,
                st[k].damping,
                st[k].stiffness / p.stiffness,
                st[k].damping / p.damping,
            ]
            .map(csv_number)
            .join(",");
            s.push_str(&format!("{},{corner},{nums}\n", csv_text(name)));
        }
    }
    s
}

fn fishhook_csv(r: &Liu2023Results) -> String {
    let mut s = format!("setup,network,metric,unit,{PAIRED_FIELDS},verdict\n");
    for row in r.fishhook() {
        let (name, _, unit) = row.metric;
        s.push_str(&format!(
            "{},{},{name},{unit},{},{}\n",
            row.setup.name(),
            csv_text(&row.network),
            paired_fields(&row.isdlab),
            row.verdict.name()
        ));
    }
    s
}

fn psd_band_csv(r: &Liu2023Results) -> String {
    let mut s = String::from("setup,network,signal,quantity,unit,band_lo_hz,band_hi_hz,point_hz,");
    s.push_str(PAIRED_FIELDS);
    s.push_str(",verdict\n");
    let (lo, hi) = PSD_BAND_HZ;
    for row in r.spectra() {
        let (column, _, unit) = PSD_SIGNALS[row.signal];
        for (quantity, p, v, u) in [
            (
                "band_power",
                &row.band,
                row.band_verdict,
                unit.trim_end_matches("/Hz"),
            ),
            ("psd_at_point", &row.at_point, row.point_verdict, unit),
        ] {
            s.push_str(&format!(
                "{},{},{column},{quantity},{},{lo},{hi},{PSD_POINT_HZ},{},{}\n",
                row.setup.name(),
                csv_text(&row.network),
                csv_text(u),
                paired_fields(p),
                v.name()
            ));
        }
    }
    s
}

/// The suspensions' names, passive first.
fn names(r: &Liu2023Results) -> Vec<String> {
    let mut v = vec!["passive".to_string()];
    v.extend(r.spec.candidates.iter().map(|c| c.name().to_string()));
    v
}

fn psd_mean_csv(r: &Liu2023Results) -> String {
    let mut s = String::from("setup,network,freq_hz,body_acc_psd_m2ps4_per_hz,roll_acc_psd_rad2ps4_per_hz,pitch_acc_psd_rad2ps4_per_hz\n");
    let names = names(r);
    for runs in &r.setups {
        for (name, sp) in names.iter().zip(&runs.spectra) {
            for (i, f) in sp.mean[0].freq.iter().enumerate() {
                let v = sp
                    .mean
                    .each_ref()
                    .map(|m| m.value.get(i).copied().unwrap_or(f64::NAN));
                s.push_str(&format!(
                    "{},{},{},{}\n",
                    runs.setup.name(),
                    csv_text(name),
                    csv_number(*f),
                    v.map(csv_number).join(",")
                ));
            }
        }
    }
    s
}

/// The mean PSDs: a row of three panels per set-up, 0–10 Hz, passive
/// black (dashed), the networks in colour.
fn psd_plot(r: &Liu2023Results, path: &Path) -> Result<(), String> {
    let names = names(r);
    let mut panels = Vec::new();
    for runs in &r.setups {
        for (k, (_, short, unit)) in PSD_SIGNALS.iter().enumerate() {
            let series = names
                .iter()
                .zip(&runs.spectra)
                .enumerate()
                .map(|(i, (name, sp))| Series {
                    name: name.clone(),
                    points: sp.mean[k]
                        .freq
                        .iter()
                        .zip(&sp.mean[k].value)
                        .filter(|(f, _)| **f <= 10.0)
                        .map(|(f, v)| (*f, *v))
                        .collect(),
                    dashed: i == 0,
                    ..Series::default()
                })
                .collect();
            panels.push(Panel {
                title: format!("{}: {short} PSD", runs.setup.name()),
                x_desc: "frequency (Hz)".into(),
                y_desc: format!("PSD ({unit})"),
                series,
                y_axis: YAxis::Log,
            });
        }
    }
    panels_plot(
        path,
        &format!(
            "Mean acceleration PSDs over {} roads, step-steer-brake (claim: lower over {}–{} Hz)",
            r.road_seeds.len(),
            PSD_BAND_HZ.0,
            PSD_BAND_HZ.1
        ),
        &panels,
        3,
    )
}

/// run.json: the study, its roads and networks, the set-ups, the files.
pub(crate) fn run_json(r: &Liu2023Results, wall_time_s: f64) -> Value {
    let candidates: Vec<Value> = r
        .spec
        .candidates
        .iter()
        .map(|c| {
            json!({
                "network": c.name(),
                "expression": c.topology.expression,
                "values": c.values.iter().map(|(k, v)| (k.clone(), json_number(*v))).collect::<serde_json::Map<_, _>>(),
                "table3": c.paper.is_some(),
            })
        })
        .collect();
    json!({
        "study": "liu2023",
        "isdlab_version": env!("CARGO_PKG_VERSION"),
        "backend": "cpu",
        "road_seeds": r.road_seeds,
        "setups": Setup::ALL.map(|s| s.name()),
        "candidates": candidates,
        "lanes": r.spec.lane_count(),
        "psd": {"band_hz": [PSD_BAND_HZ.0, PSD_BAND_HZ.1], "point_hz": PSD_POINT_HZ},
        "wall_time_s": json_number(wall_time_s),
        "files": FILES,
    })
}

/// The files [`write_reproduction`] writes.
pub const FILES: [&str; 10] = [
    "report.md",
    "table2.csv",
    "table4.csv",
    "quarter_car.csv",
    "struts.csv",
    "fishhook.csv",
    "psd_band.csv",
    "psd_mean.csv",
    "psd.png",
    "run.json",
];

/// Writes the reproduction's files into `dir`.
pub fn write_reproduction(
    r: &Liu2023Results,
    dir: &Path,
    wall_time_s: f64,
) -> Result<(), WriteError> {
    let mut set = FileSet::new(dir)?;
    set.bytes("report.md", markdown(r).as_bytes())?;
    set.bytes("table2.csv", table2_csv(r).as_bytes())?;
    set.bytes("table4.csv", table4_csv(r).as_bytes())?;
    set.bytes("quarter_car.csv", quarter_car_csv(r).as_bytes())?;
    set.bytes("struts.csv", struts_csv(r).as_bytes())?;
    set.bytes("fishhook.csv", fishhook_csv(r).as_bytes())?;
    set.bytes("psd_band.csv", psd_band_csv(r).as_bytes())?;
    set.bytes("psd_mean.csv", psd_mean_csv(r).as_bytes())?;
    set.drawn("psd.png", |p| psd_plot(r, p))?;
    let text = serde_json::to_string_pretty(&run_json(r, wall_time_s)).unwrap_or_default() + "\n";
    set.bytes("run.json", text.as_bytes())?;
    set.commit()
}
