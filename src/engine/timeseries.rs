//! Recorded time series of one lane: time, every state and every signal,
//! with units in the column names.

use crate::engine::dynamics::Signals;
use crate::engine::state::{state_names, State, N_STATE};
use crate::model::vehicle::CORNERS;

/// Rows of (time, states, signals), and the three body accelerations at
/// every step.
#[derive(Clone, Debug)]
pub struct TimeSeries {
    /// Recording interval in steps.
    pub every: usize,
    /// The integration step, s.
    pub dt: f64,
    pub rows: Vec<Vec<f64>>,
    /// Heave, roll and pitch acceleration (m/s², rad/s², rad/s²) at every
    /// step, whatever `every` is: the input of spectra.
    pub accelerations: Vec<[f64; 3]>,
}

fn signal_names() -> Vec<String> {
    let mut n: Vec<String> = [
        "steer_rad",
        "body_acc_mps2",
        "pitch_acc_radps2",
        "roll_acc_radps2",
        "ax_mps2",
        "ay_mps2",
        "ltr",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let per_corner: [(&str, &str); 12] = [
        ("sws", "m"),
        ("strut_force", "N"),
        ("tire_dynamic", "N"),
        ("tire_load", "N"),
        ("road_height", "m"),
        ("kappa", "1"),
        ("alpha", "rad"),
        ("fx", "N"),
        ("fy", "N"),
        ("mz", "Nm"),
        ("brake_torque", "Nm"),
        ("slip_speed", "mps"),
    ];
    for (name, unit) in per_corner {
        for c in CORNERS {
            n.push(format!("{name}_{c}_{unit}"));
        }
    }
    n.push("dtl_fl_kN".into());
    // Appended last, so that earlier columns keep their positions.
    for c in CORNERS {
        n.push(format!("load_transfer_{c}_N"));
    }
    // The seat's acceleration (unweighted), then its ISO 2631-1 weighted
    // values (docs/model.md §7.2).
    for name in SEAT_COLUMNS {
        n.push(name.to_string());
    }
    n
}

/// The seat's columns: its acceleration on x, y, z, roll, pitch and yaw,
/// then the weighted values.
const SEAT_COLUMNS: [&str; 12] = [
    "seat_ax_mps2",
    "seat_ay_mps2",
    "seat_az_mps2",
    "seat_roll_acc_radps2",
    "seat_pitch_acc_radps2",
    "seat_yaw_acc_radps2",
    "aw_x_mps2",
    "aw_y_mps2",
    "aw_z_mps2",
    "aw_roll_radps2",
    "aw_pitch_radps2",
    "aw_yaw_radps2",
];

fn signal_values(s: &Signals) -> Vec<f64> {
    let mut v = vec![
        s.input.steer,
        s.heave_acc,
        s.pitch_acc,
        s.roll_acc,
        s.ax,
        s.ay,
        s.ltr,
    ];
    for arr in [
        &s.sws,
        &s.strut_force,
        &s.tire_dynamic,
        &s.tire_load,
        &s.road_height,
        &s.kappa,
        &s.alpha,
        &s.fx,
        &s.fy,
        &s.mz,
        &s.brake_torque,
        &s.slip_speed,
    ] {
        v.extend_from_slice(arr);
    }
    v.push(s.tire_dynamic[0] * 1e-3);
    v.extend_from_slice(&s.load_transfer);
    v
}

impl TimeSeries {
    pub(crate) fn new(every: usize, dt: f64) -> TimeSeries {
        TimeSeries {
            every,
            dt,
            rows: Vec::new(),
            accelerations: Vec::new(),
        }
    }

    /// Records the accelerations of one step (every step).
    pub(crate) fn push_accelerations(&mut self, s: &Signals) {
        self.accelerations
            .push([s.heave_acc, s.roll_acc, s.pitch_acc]);
    }

    /// Column names with units.
    pub(crate) fn header() -> Vec<String> {
        let mut h = vec!["time_s".to_string()];
        h.extend(state_names());
        h.extend(signal_names());
        h
    }

    /// Records a row: time, state, signals, and the seat's acceleration
    /// and weighted values.
    pub(crate) fn push(
        &mut self,
        t: f64,
        x: &State,
        s: &Signals,
        seat: &[f64; 6],
        weighted: &[f64; 6],
    ) {
        let mut row = Vec::with_capacity(1 + N_STATE + 80);
        row.push(t);
        row.extend_from_slice(x);
        row.extend(signal_values(s));
        row.extend_from_slice(seat);
        row.extend_from_slice(weighted);
        self.rows.push(row);
    }

    /// Column by name.
    pub(crate) fn column(&self, name: &str) -> Option<Vec<f64>> {
        let idx = Self::header().iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|r| r[idx]).collect())
    }

    /// The columns by name, in timeseries.csv's order (its header): what
    /// the Python package's `simulate(trace=True)` returns.
    pub fn columns(&self) -> Vec<(String, Vec<f64>)> {
        Self::header()
            .into_iter()
            .enumerate()
            .map(|(i, h)| (h, self.rows.iter().map(|r| r[i]).collect()))
            .collect()
    }

    /// CSV text. The time is the step index times dt, with as many
    /// decimals as dt needs (1 ms: three), the same in every row.
    pub(crate) fn to_csv(&self) -> String {
        let mut out = Self::header().join(",");
        out.push('\n');
        let decimals = decimals_of(self.dt);
        for r in &self.rows {
            let mut line: Vec<String> = Vec::with_capacity(r.len());
            if let Some(t) = r.first() {
                let step = if self.dt > 0.0 {
                    (t / self.dt).round()
                } else {
                    0.0
                };
                line.push(format!("{:.*}", decimals, step * self.dt));
            }
            line.extend(r.iter().skip(1).map(|v| format!("{v}")));
            out.push_str(&line.join(","));
            out.push('\n');
        }
        out
    }
}

/// The decimals a time step needs to be written exactly (at most 9).
fn decimals_of(dt: f64) -> usize {
    (0..=9)
        .find(|&d| {
            let scaled = dt * 10f64.powi(d as i32);
            (scaled - scaled.round()).abs() < 1e-6 * scaled.abs().max(1.0)
        })
        .unwrap_or(9)
}
