//! The seat of the ISO 2631-1 comfort metrics: where on the body they are
//! measured, and the k-factors of the point vibration total value
//! (docs/model.md §7.2; `[comfort]` in the configuration).

use serde::{Deserialize, Serialize};

use crate::validate::{check_range, ConfigError};

/// The seat point of the ISO 2631-1 comfort metrics (`aw_*`, `vdv_z`,
/// `av`, docs/model.md §7.2) and the k-factors of its point vibration
/// total value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ComfortSpec {
    /// The seat point from the centre of gravity, m: forward, left, up.
    /// Default (−0.2, 0.37, 0.0): the driver's seat surface of a
    /// left-hand-drive saloon, just behind the centre of gravity and at
    /// its height (an assumed value; set the car's own).
    pub seat_x_m: f64,
    pub seat_y_m: f64,
    pub seat_z_m: f64,
    /// k-factors of a_v = (Σ k_i² a_w,i²)^½ (ISO 2631-1 §8.2, comfort,
    /// seat surface): 1 on x, y and z; on roll, pitch and yaw (m/s² per
    /// rad/s²) 0, so a_v is over the translational axes as §8.2.2 takes
    /// it; ISO's 0.63, 0.4 and 0.2 include the rotations.
    pub k_x: f64,
    pub k_y: f64,
    pub k_z: f64,
    pub k_roll: f64,
    pub k_pitch: f64,
    pub k_yaw: f64,
}

impl Default for ComfortSpec {
    fn default() -> ComfortSpec {
        ComfortSpec {
            seat_x_m: -0.2,
            seat_y_m: 0.37,
            seat_z_m: 0.0,
            k_x: 1.0,
            k_y: 1.0,
            k_z: 1.0,
            k_roll: 0.0,
            k_pitch: 0.0,
            k_yaw: 0.0,
        }
    }
}

impl ComfortSpec {
    pub(crate) fn is_default(&self) -> bool {
        *self == ComfortSpec::default()
    }

    /// The seat point (m from the centre of gravity).
    pub(crate) fn seat(&self) -> [f64; 3] {
        [self.seat_x_m, self.seat_y_m, self.seat_z_m]
    }

    /// The k-factors: x, y, z, roll, pitch, yaw.
    pub(crate) fn k(&self) -> [f64; 6] {
        [
            self.k_x,
            self.k_y,
            self.k_z,
            self.k_roll,
            self.k_pitch,
            self.k_yaw,
        ]
    }

    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        check_range("comfort.seat_x_m", self.seat_x_m, -3.0, 3.0)?;
        check_range("comfort.seat_y_m", self.seat_y_m, -1.5, 1.5)?;
        check_range("comfort.seat_z_m", self.seat_z_m, -1.5, 1.5)?;
        for (name, k) in [
            ("comfort.k_x", self.k_x),
            ("comfort.k_y", self.k_y),
            ("comfort.k_z", self.k_z),
            ("comfort.k_roll", self.k_roll),
            ("comfort.k_pitch", self.k_pitch),
            ("comfort.k_yaw", self.k_yaw),
        ] {
            check_range(name, k, 0.0, 2.0)?;
        }
        Ok(())
    }
}
