//! The files of `isdlab simulate --out DIR`: `timeseries.csv` and `psd.csv`
//! (when a time series was recorded) and `metrics.json`.

use std::path::Path;

use crate::files::write_atomic;
use crate::studies::simulate::SimulationOutput;

/// Welch power spectral densities of the body heave, roll and pitch
/// accelerations over 0–15 Hz (docs/model.md §7), from the recorded time
/// series: CSV text with a header, or None without a time series.
pub fn acceleration_psd_csv(out: &SimulationOutput) -> Option<String> {
    let ts = out.timeseries.as_ref()?;
    let sample_rate = 1.0 / (out.request.config.integrator.dt * ts.every as f64);
    let cols = ["body_acc_mps2", "roll_acc_radps2", "pitch_acc_radps2"]
        .map(|c| ts.column(c).unwrap_or_default());
    let n = cols[0].len();
    // Segments of about a quarter of the record (at least 16 samples,
    // a power of two) give ~7 averages with 50 % overlap.
    let seg = (n / 4).max(16).next_power_of_two().min(n.max(1));
    let spectra = cols.map(|c| crate::dsp::welch_psd(&c, sample_rate, seg));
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
    Some(csv)
}

/// Writes `timeseries.csv` and `psd.csv` (when recorded) and
/// `metrics.json` into `dir`.
pub fn write_simulation(out: &SimulationOutput, dir: &Path) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    if let Some(ts) = &out.timeseries {
        write_atomic(&dir.join("timeseries.csv"), ts.to_csv().as_bytes())?;
    }
    if let Some(psd) = acceleration_psd_csv(out) {
        write_atomic(&dir.join("psd.csv"), psd.as_bytes())?;
    }
    let text = serde_json::to_string_pretty(&out.to_json()).unwrap_or_default() + "\n";
    write_atomic(&dir.join("metrics.json"), text.as_bytes())
}
