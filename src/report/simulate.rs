//! The files of `isdlab simulate --out DIR`: `timeseries.csv`, `psd.csv`,
//! `metrics.json`, `samples.csv` (with `--roads` or `--perturb`), and two
//! plots, `timeseries.png` (body, roll and pitch acceleration, LTR, steer
//! angle, speed) and `psd.png` (the three accelerations' PSDs over
//! 0–15 Hz), each with the `--compare` topology dashed beside the run's.

use std::path::Path;

use crate::dsp::Spectrum;
use crate::engine::timeseries::TimeSeries;
use crate::files::{FileSet, WriteError};
use crate::report::plots::{panels_plot, Panel, Series, YAxis};
use crate::studies::simulate::SimulationOutput;

/// The three accelerations' PSD columns.
const PSD_SIGNALS: [(&str, &str, &str); 3] = [
    ("body_acc_mps2", "body (heave) acceleration", "(m/s²)²/Hz"),
    ("roll_acc_radps2", "roll acceleration", "(rad/s²)²/Hz"),
    ("pitch_acc_radps2", "pitch acceleration", "(rad/s²)²/Hz"),
];

/// The finest bin spacing the spectra may have, Hz.
pub(crate) const PSD_RESOLUTION_HZ: f64 = 0.25;

/// Welch PSDs of the three accelerations of a time series, from their
/// full-rate samples (every step, whatever `every` is): segments of the
/// power of two that resolves [`PSD_RESOLUTION_HZ`] (4096 samples at 1 ms),
/// or the whole record where it is shorter (0.25 Hz over 4 s).
fn spectra(ts: &TimeSeries) -> [Spectrum; 3] {
    let sample_rate = 1.0 / ts.dt;
    let seg = ((sample_rate / PSD_RESOLUTION_HZ).ceil() as usize)
        .next_power_of_two()
        .max(16);
    let n = ts.accelerations.len();
    let seg = seg.min(n.max(1));
    [0, 1, 2].map(|k| {
        let x: Vec<f64> = ts.accelerations.iter().map(|a| a[k]).collect();
        crate::dsp::welch_psd(&x, sample_rate, seg)
    })
}

/// The three accelerations' PSDs of a run with a time series.
fn spectra_of(o: &SimulationOutput) -> Option<[Spectrum; 3]> {
    Some(spectra(o.timeseries.as_ref()?))
}

/// psd.csv of the three spectra, 0–15 Hz.
fn psd_csv(spectra: &[Spectrum; 3]) -> String {
    let mut csv = String::from("freq_hz,body_acc_psd_m2ps4_per_hz,roll_acc_psd_rad2ps4_per_hz,pitch_acc_psd_rad2ps4_per_hz\n");
    for (i, f) in spectra[0].freq.iter().enumerate() {
        if *f > 15.0 {
            break;
        }
        csv.push_str(&format!(
            "{f},{},{},{}\n",
            spectra[0].value[i], spectra[1].value[i], spectra[2].value[i]
        ));
    }
    csv
}

/// Writes `timeseries.csv` and `psd.csv` (when recorded) and
/// `metrics.json` into `dir`.
pub fn write_simulation(out: &SimulationOutput, dir: &Path) -> Result<(), WriteError> {
    // One set: on a full disk nothing changes, not a new timeseries.csv
    // beside an old psd.csv.
    let mut set = FileSet::new(dir)?;
    if let Some(ts) = &out.timeseries {
        set.bytes("timeseries.csv", ts.to_csv().as_bytes())?;
    }
    // The run's spectra, once: for psd.csv and for psd.png.
    let own = spectra_of(out);
    if let Some(sp) = &own {
        set.bytes("psd.csv", psd_csv(sp).as_bytes())?;
    }
    if let Some(mc) = &out.monte_carlo {
        set.bytes("samples.csv", mc.samples_csv(&out.design_id).as_bytes())?;
    }
    if let Some(sp) = own {
        set.drawn("timeseries.png", |p| time_histories(out, p))?;
        set.drawn("psd.png", |p| psd_plot(out, sp, p))?;
    }
    let text = serde_json::to_string_pretty(&out.to_json()).unwrap_or_default() + "\n";
    set.bytes("metrics.json", text.as_bytes())?;
    set.commit()
}

/// The runs to draw: the run itself and, dashed, the comparison.
fn runs(out: &SimulationOutput) -> Vec<(&SimulationOutput, bool)> {
    let mut v = vec![(out, false)];
    if let Some(c) = &out.compare {
        if c.timeseries.is_some() {
            v.push((c.as_ref(), true));
        }
    }
    v
}

fn label(o: &SimulationOutput) -> String {
    o.request.topology.name.clone()
}

fn time_histories(out: &SimulationOutput, path: &Path) -> Result<(), String> {
    let signals: [(&str, &str, &str, f64); 6] = [
        ("body_acc_mps2", "body (heave) acceleration", "m/s²", 1.0),
        ("roll_acc_radps2", "roll acceleration", "rad/s²", 1.0),
        ("pitch_acc_radps2", "pitch acceleration", "rad/s²", 1.0),
        ("ltr", "load transfer ratio", "-", 1.0),
        (
            "steer_rad",
            "steer angle",
            "deg",
            180.0 / std::f64::consts::PI,
        ),
        ("u_mps", "speed", "m/s", 1.0),
    ];
    let panels: Vec<Panel> = signals
        .iter()
        .map(|(col, what, unit, scale)| Panel {
            title: what.to_string(),
            x_desc: "time (s)".into(),
            y_desc: format!("{what} ({unit})"),
            series: runs(out)
                .into_iter()
                .filter_map(|(o, dashed)| {
                    let ts = o.timeseries.as_ref()?;
                    let t = ts.column("time_s")?;
                    let y = ts.column(col)?;
                    Some(Series {
                        name: label(o),
                        points: t.into_iter().zip(y).map(|(t, y)| (t, y * scale)).collect(),
                        dashed,
                        ..Series::default()
                    })
                })
                .collect(),
            ..Panel::default()
        })
        .collect();
    let cfg = &out.request.config;
    let title = format!(
        "{}: {}, road {}, seed {}",
        label(out),
        cfg.maneuver.kind.name(),
        cfg.road
            .class
            .map(|c| c.letter().to_string())
            .unwrap_or_else(|| "none".into()),
        out.request.road_seed
    );
    panels_plot(path, &title, &panels, 2)
}

fn psd_plot(out: &SimulationOutput, own: [Spectrum; 3], path: &Path) -> Result<(), String> {
    let mut per_run: Vec<(String, bool, [Spectrum; 3])> = vec![(label(out), false, own)];
    if let Some(c) = &out.compare {
        if let Some(sp) = spectra_of(c) {
            per_run.push((label(c), true, sp));
        }
    }
    let panels: Vec<Panel> = PSD_SIGNALS
        .iter()
        .enumerate()
        .map(|(k, (_, what, unit))| Panel {
            title: format!("PSD of the {what}"),
            x_desc: "frequency (Hz)".into(),
            y_desc: format!("PSD ({unit})"),
            series: per_run
                .iter()
                .map(|(name, dashed, sp)| Series {
                    name: name.clone(),
                    points: sp[k]
                        .freq
                        .iter()
                        .zip(&sp[k].value)
                        .filter(|(f, _)| **f <= 15.0)
                        .map(|(f, v)| (*f, *v))
                        .collect(),
                    dashed: *dashed,
                    ..Series::default()
                })
                .collect(),
            y_axis: YAxis::Log,
        })
        .collect();
    panels_plot(
        path,
        &format!("{}: acceleration PSDs, 0–15 Hz", label(out)),
        &panels,
        3,
    )
}
