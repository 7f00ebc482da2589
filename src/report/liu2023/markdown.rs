//! The reproduction's report as Markdown: every table with the paper's
//! values beside isdlab's, and a summary of what reproduces.

use std::fmt::Write;

use crate::report::format::{num, pct};
use crate::studies::liu2023::paper::{self, METRICS, OPTIMA, TABLE2_PASSIVE};
use crate::studies::liu2023::{
    Liu2023Results, Paired, Setup, Verdict, PSD_BAND_HZ, PSD_POINT_HZ, PSD_SIGNALS,
};
use crate::studies::montecarlo::Summary;

/// "mean ± sd".
fn mean_sd(s: &Summary) -> String {
    format!("{} ± {}", num(s.mean), num(s.sd))
}

/// The change and its 95 % interval: "−24.7 % [−26.0, −23.4]".
fn change(p: &Paired) -> String {
    let (lo, hi) = p.change_ci_pct();
    if !lo.is_finite() {
        return pct(p.change_pct());
    }
    format!("{} [{:+.1}, {:+.1}]", pct(p.change_pct()), lo, hi).replace('-', "−")
}

/// "passive mean ± sd | network mean ± sd | change [CI]".
fn paired_cells(p: &Paired) -> String {
    format!(
        "{} | {} | {}",
        mean_sd(&p.passive),
        mean_sd(&p.network),
        change(p)
    )
}

fn verdict(v: Option<Verdict>) -> &'static str {
    v.map(|v| v.name()).unwrap_or("")
}

/// Counts of each verdict.
fn tally<'a>(verdicts: impl Iterator<Item = &'a Verdict>) -> String {
    let (mut r, mut c, mut u) = (0, 0, 0);
    for v in verdicts {
        match v {
            Verdict::Reproduces => r += 1,
            Verdict::Contradicts => c += 1,
            Verdict::Unresolved => u += 1,
        }
    }
    format!("{r} reproduce, {c} contradict, {u} unresolved")
}

/// The whole report.
pub fn markdown(r: &Liu2023Results) -> String {
    let mut s = String::new();
    header(&mut s, r);
    table2(&mut s, r);
    table4(&mut s, r);
    consistency(&mut s);
    quarter_car(&mut s, r);
    struts(&mut s, r);
    fishhook(&mut s, r);
    spectra(&mut s, r);
    summary(&mut s, r);
    s
}

fn header(s: &mut String, r: &Liu2023Results) {
    let seeds = &r.road_seeds;
    let _ = writeln!(
        s,
        "# Liu et al. (2023) reproduced\n\n\
         Liu, Shi, Du, Yang and Zhu (2023), \"Topological Optimization of Vehicle ISD \
         Suspension under Steering Braking Condition\": the paper's values as printed \
         (its Tables 2, 3 and 4) beside isdlab's. `isdlab reproduce liu2023`: {} road seeds \
         ({}–{}), every suspension on the same roads as passive (paired), the CPU reference \
         backend (f64). Mean ± sd over the roads; a change is the paired difference's mean \
         in % of passive's, with its 95 % confidence interval in brackets. Set-ups: isdlab's \
         defaults and `configs/liu2023.toml` (the paper's conditions as far as it states them).\n",
        seeds.len(),
        seeds.first().copied().unwrap_or(0),
        seeds.last().copied().unwrap_or(0)
    );
    let _ = writeln!(s, "The networks and their element values (the paper's Table 3 where so marked; K stays at the vehicle's):\n");
    for c in &r.spec.candidates {
        let mark = if c.paper.is_some() { " (Table 3)" } else { "" };
        let _ = writeln!(
            s,
            "* {} = `{}`: {}{mark}",
            c.name(),
            c.topology.expression,
            c.values_text()
        );
    }
    s.push('\n');
}

fn metric_header() -> String {
    METRICS
        .iter()
        .map(|(_, short, unit)| format!("{short} {unit}"))
        .collect::<Vec<_>>()
        .join(" | ")
}

fn table2(s: &mut String, r: &Liu2023Results) {
    let _ = writeln!(
        s,
        "## Table 2: passive, step-steer-brake\n\n| run | {} |\n|---|---|---|---|---|---|",
        metric_header()
    );
    let paper: Vec<String> = TABLE2_PASSIVE.iter().map(|v| num(*v)).collect();
    let _ = writeln!(s, "| paper, Table 2 | {} |", paper.join(" | "));
    for row in &r.table2 {
        let cells: Vec<String> = (0..5)
            .map(|m| mean_sd(&Summary::of(row.per_road.iter().map(|x| x[m]))))
            .collect();
        let _ = writeln!(s, "| {} | {} |", row.label, cells.join(" | "));
    }
    let _ = writeln!(
        s,
        "\nThe roughness factor on G_d(n₀) that gives the paper's passive BA on \
         `configs/liu2023.toml` is {:.2}.\n",
        r.roughness_factor
    );
    if let Some(own) = r.runs(Setup::Liu2023) {
        let q = &own.quarter_car[0];
        let d = &r.quarter_car_default_cutoff;
        let _ = writeln!(
            s,
            "The linear quarter-car (frequency response from the network's own Y(s), the \
             same road), passive:\n\n| model | BA m/s² | SWS m | DTL kN |\n|---|---|---|---|\n\
             | paper, Table 2 (full car) | {} | {} | {} |\n\
             | quarter-car, front corner | {} | {} | {} |\n\
             | quarter-car, rear corner | {} | {} | {} |\n\
             | quarter-car, front, 0.2 Hz cut-off | {} | {} | {} |\n",
            num(TABLE2_PASSIVE[0]),
            num(TABLE2_PASSIVE[3]),
            num(TABLE2_PASSIVE[4]),
            num(q[0].body_acc),
            num(q[0].sws),
            num(q[0].dtl_kn),
            num(q[1].body_acc),
            num(q[1].sws),
            num(q[1].dtl_kn),
            num(d.body_acc),
            num(d.sws),
            num(d.dtl_kn)
        );
    }
}

fn table4(s: &mut String, r: &Liu2023Results) {
    let rows = r.table4();
    for setup in Setup::ALL {
        let _ = writeln!(
            s,
            "## Table 4 on {}: step-steer-brake against passive\n\n\
             | network | metric | paper RMS | paper change | isdlab passive | isdlab network | isdlab change [95 % CI] | verdict |\n\
             |---|---|---|---|---|---|---|---|",
            setup.label()
        );
        for row in rows.iter().filter(|x| x.setup == setup) {
            let (_, short, unit) = METRICS[row.metric];
            let (prms, pchange) = row.paper.map(|(a, b)| (num(a), pct(b))).unwrap_or_default();
            let _ = writeln!(
                s,
                "| {} | {short} {unit} | {prms} | {pchange} | {} | {} |",
                row.network,
                paired_cells(&row.isdlab),
                verdict(row.verdict)
            );
        }
        let verdicts: Vec<Verdict> = rows
            .iter()
            .filter(|x| x.setup == setup)
            .filter_map(|x| x.verdict)
            .collect();
        let _ = writeln!(
            s,
            "\nAgainst the paper's changes (all lower): {}.\n",
            tally(verdicts.iter())
        );
    }
}

fn consistency(s: &mut String) {
    let _ = writeln!(
        s,
        "## The paper's Table 4 against its own Table 2\n\n\
         The improvements Table 4 prints, against the ones its RMS values imply with \
         Table 2's passive (agreement within {} points is the rounding of four decimals):\n\n\
         | network | metric | printed change | change its RMS implies | passive the printed change implies | Table 2 passive |\n\
         |---|---|---|---|---|---|",
        paper::CONSISTENT_PCT
    );
    let mut agree = 0;
    for o in &OPTIMA {
        for (m, (_, short, unit)) in METRICS.iter().enumerate() {
            if o.consistent(m) {
                agree += 1;
                continue;
            }
            let _ = writeln!(
                s,
                "| {} | {short} {unit} | {} | {} | {} | {} |",
                o.network,
                pct(o.printed_change_pct(m)),
                pct(o.implied_change_pct(m)),
                num(o.implied_passive(m)),
                num(TABLE2_PASSIVE[m])
            );
        }
    }
    let _ = writeln!(
        s,
        "\nThe other {agree} of the {} printed changes agree with their RMS values.\n",
        OPTIMA.len() * METRICS.len()
    );
}

fn quarter_car(s: &mut String, r: &Liu2023Results) {
    let rows = r.quarter_car();
    for setup in Setup::ALL {
        let _ = writeln!(
            s,
            "## The paper's own kind of model on {}: the linear quarter-car\n\n\
             Each corner as a quarter-car with the network's admittance Y(s), by frequency \
             response on the set-up's road at 20 m/s (no steering, no braking, no nonlinearity), \
             beside the 14-DOF model on a straight run (where both apply) and in the \
             step-steer-brake. The 14-DOF SWS and DTL are the front-left corner's; BA is the \
             body centre's, between the corners.\n\n\
             | network | metric | paper change | quarter-car front | quarter-car rear | 14-DOF straight [95 % CI] | 14-DOF step-steer-brake [95 % CI] | models agree |\n\
             |---|---|---|---|---|---|---|---|",
            setup.label()
        );
        let mine: Vec<_> = rows.iter().filter(|x| x.setup == setup).collect();
        for row in &mine {
            let (_, short, unit) = METRICS[row.metric];
            let _ = writeln!(
                s,
                "| {} | {short} {unit} | {} | {} | {} | {} | {} | {} |",
                row.network,
                row.paper_change_pct.map(pct).unwrap_or_default(),
                pct(row.change_pct(true)),
                pct(row.change_pct(false)),
                change(&row.straight),
                change(&row.step),
                if row.models_agree() { "yes" } else { "no" }
            );
        }
        let agree = mine.iter().filter(|x| x.models_agree()).count();
        let with_paper = mine
            .iter()
            .filter(|x| x.models_agree())
            .filter(|x| {
                x.paper_change_pct
                    .is_some_and(|p| (p < 0.0) == (x.straight.direction() < 0))
            })
            .count();
        let against: Vec<String> = mine
            .iter()
            .filter(|x| x.models_agree())
            .filter(|x| {
                x.paper_change_pct
                    .is_some_and(|p| (p < 0.0) != (x.straight.direction() < 0))
            })
            .map(|x| format!("{} {}", x.network, METRICS[x.metric].1))
            .collect();
        let _ = writeln!(
            s,
            "\nThe quarter-car and the 14-DOF straight run change {agree} of the {} \
             metrics the same way; {with_paper} of those {agree} the way the paper's Table 4 \
             says.",
            mine.len()
        );
        if !against.is_empty() {
            let _ = writeln!(
                s,
                "The two models agree with each other and not with Table 4 on {}.",
                against.join(", ")
            );
        }
        s.push('\n');
    }
}

fn struts(s: &mut String, r: &Liu2023Results) {
    let _ = writeln!(
        s,
        "## The struts at the body mode\n\n\
         Each strut's dynamic stiffness Re(s·Y) and damping Re(Y) at s = j2πf, f the \
         corner's body mode with its supporting spring alone (√(K/m)/2π), against passive's \
         K and c. On a random road the body acceleration above the body mode grows with the \
         damping.\n\n\
         | network | corner | f Hz | stiffness N/m | × passive | damping N·s/m | × passive |\n\
         |---|---|---|---|---|---|---|"
    );
    let Some(passive) = r.struts.first() else {
        return;
    };
    for (c, st) in r.spec.candidates.iter().zip(r.struts.iter().skip(1)) {
        for (k, corner) in ["front", "rear"].iter().enumerate() {
            let _ = writeln!(
                s,
                "| {} | {corner} | {:.2} | {:.0} | {:.2} | {:.0} | {:.2} |",
                c.name(),
                st[k].freq_hz,
                st[k].stiffness,
                st[k].stiffness / passive[k].stiffness,
                st[k].damping,
                st[k].damping / passive[k].damping
            );
        }
    }
    s.push('\n');
}

fn fishhook(s: &mut String, r: &Liu2023Results) {
    let rows = r.fishhook();
    for setup in Setup::ALL {
        let _ = writeln!(
            s,
            "## Fishhook-brake on {}\n\n\
             The paper reports these three for its fishhook manoeuvre as improvements; its \
             fishhook numbers are not among the tables this project holds (Tables 2–4), so \
             isdlab's values are judged against the claimed direction (lower than passive).\n\n\
             | network | metric | isdlab passive | isdlab network | isdlab change [95 % CI] | verdict |\n\
             |---|---|---|---|---|---|",
            setup.label()
        );
        for row in rows.iter().filter(|x| x.setup == setup) {
            let (_, label, unit) = row.metric;
            let _ = writeln!(
                s,
                "| {} | {label} {unit} | {} | {} |",
                row.network,
                paired_cells(&row.isdlab),
                row.verdict.name()
            );
        }
        let v: Vec<Verdict> = rows
            .iter()
            .filter(|x| x.setup == setup)
            .map(|x| x.verdict)
            .collect();
        let _ = writeln!(s, "\nAgainst the claim: {}.\n", tally(v.iter()));
    }
}

fn spectra(s: &mut String, r: &Liu2023Results) {
    let rows = r.spectra();
    let (lo, hi) = PSD_BAND_HZ;
    for setup in Setup::ALL {
        let _ = writeln!(
            s,
            "## Acceleration spectra on {}: the {lo}–{hi} Hz claim\n\n\
             The paper claims the four networks lower the body, roll and pitch acceleration \
             PSD across {lo}–{hi} Hz and near {PSD_POINT_HZ} Hz. Each road's PSD is one \
             Hann-windowed segment of the whole step-steer-brake record (bins every 0.25 Hz \
             over 4 s); the band power is Σ PSD·Δf over {lo} ≤ f ≤ {hi} Hz; psd.png shows \
             the mean PSD over the roads (passive black).\n\n\
             | network | signal | band power passive | band power network | band change [95 % CI] | PSD at {PSD_POINT_HZ} Hz passive | PSD at {PSD_POINT_HZ} Hz network | change at {PSD_POINT_HZ} Hz [95 % CI] |\n\
             |---|---|---|---|---|---|---|---|",
            setup.label()
        );
        for row in rows.iter().filter(|x| x.setup == setup) {
            let (_, short, unit) = PSD_SIGNALS[row.signal];
            let power_unit = unit.trim_end_matches("/Hz");
            let _ = writeln!(
                s,
                "| {} | {short} | {} {power_unit} | {} | {} | {} {unit} | {} | {} |",
                row.network,
                num(row.band.passive.mean),
                num(row.band.network.mean),
                change(&row.band),
                num(row.at_point.passive.mean),
                num(row.at_point.network.mean),
                change(&row.at_point)
            );
        }
        let v: Vec<Verdict> = rows
            .iter()
            .filter(|x| x.setup == setup)
            .flat_map(|x| [x.band_verdict, x.point_verdict])
            .collect();
        let _ = writeln!(
            s,
            "\nAgainst the claim (band and {PSD_POINT_HZ} Hz, each network and signal): {}.\n",
            tally(v.iter())
        );
    }
}

fn summary(s: &mut String, r: &Liu2023Results) {
    let _ = writeln!(s, "## What reproduces\n");
    let t4 = r.table4();
    let fh = r.fishhook();
    let sp = r.spectra();
    for setup in Setup::ALL {
        let _ = writeln!(s, "On {}:\n", setup.label());
        for (m, (_, short, _)) in METRICS.iter().enumerate() {
            let v: Vec<Verdict> = t4
                .iter()
                .filter(|x| x.setup == setup && x.metric == m)
                .filter_map(|x| x.verdict)
                .collect();
            let changes: Vec<String> = t4
                .iter()
                .filter(|x| x.setup == setup && x.metric == m)
                .map(|x| {
                    format!(
                        "{} {} (paper {})",
                        x.network,
                        pct(x.isdlab.change_pct()),
                        x.paper.map(|p| pct(p.1)).unwrap_or_default()
                    )
                })
                .collect();
            let _ = writeln!(
                s,
                "* Table 4 {short}: {}; {}.",
                tally(v.iter()),
                changes.join(", ")
            );
        }
        for (name, label, _) in crate::studies::liu2023::FISHHOOK_METRICS {
            let v: Vec<Verdict> = fh
                .iter()
                .filter(|x| x.setup == setup && x.metric.0 == name)
                .map(|x| x.verdict)
                .collect();
            let _ = writeln!(s, "* Fishhook {label}: {}.", tally(v.iter()));
        }
        for (k, (_, short, _)) in PSD_SIGNALS.iter().enumerate() {
            let v: Vec<Verdict> = sp
                .iter()
                .filter(|x| x.setup == setup && x.signal == k)
                .flat_map(|x| [x.band_verdict, x.point_verdict])
                .collect();
            let _ = writeln!(
                s,
                "* {short} spectrum (band and 1 Hz): {}.",
                tally(v.iter())
            );
        }
        s.push('\n');
    }
}
