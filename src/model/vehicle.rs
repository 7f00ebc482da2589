//! Vehicle parameters (docs/model.md §6, the paper's Table 1) and derived
//! quantities: static wheel loads and corner geometry.
//!
//! Coordinates (ISO 8855): x forward, y left, z up. Positive roll φ raises
//! the left side, positive pitch θ lowers the front. Corner order everywhere
//! is fl, fr, rl, rr.

use serde::{Deserialize, Serialize};

use crate::validate::{check_positive, check_range, ConfigError};

/// Standard gravity, m/s².
pub(crate) const GRAVITY: f64 = 9.81;

/// Corner names in storage order.
pub(crate) const CORNERS: [&str; 4] = ["fl", "fr", "rl", "rr"];

/// Vehicle parameters. Field names carry no units; each doc comment does.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VehicleParams {
    /// Total mass m_t, kg (used in the planar equations and the
    /// acceleration moments, as the paper writes them).
    pub total_mass: f64,
    /// Sprung mass m_s, kg.
    pub sprung_mass: f64,
    /// Unsprung mass per front / rear wheel, kg.
    pub unsprung_mass_front: f64,
    pub unsprung_mass_rear: f64,
    /// Track width front / rear, m.
    pub track_front: f64,
    pub track_rear: f64,
    /// Distance of the CG to the front / rear axle, m.
    pub cg_to_front: f64,
    pub cg_to_rear: f64,
    /// h_1: height used in the gravity (roll/pitch destabilising) terms, m.
    pub h1: f64,
    /// h_2: roll moment arm of the lateral acceleration, m.
    pub h2: f64,
    /// h_3: pitch moment arm of the longitudinal acceleration, m.
    pub h3: f64,
    /// Roll / pitch / yaw inertia, kg·m².
    pub roll_inertia: f64,
    pub pitch_inertia: f64,
    pub yaw_inertia: f64,
    /// Wheel spin inertia, kg·m².
    pub wheel_inertia: f64,
    /// Rolling radius, m.
    pub wheel_radius: f64,
    /// Tire radial stiffness, N/m.
    pub tire_stiffness: f64,
    /// Anti-roll bar roll stiffness front (k_1) / rear (k_2), N·m/rad.
    pub roll_stiffness_front: f64,
    pub roll_stiffness_rear: f64,
    /// Width ω_ε of the brake's holding band, rad/s: a wheel turning slower
    /// than about this is held with the torque its tire needs, up to the
    /// brake's capacity (`crate::model::brake`).
    pub brake_spin_threshold: f64,
    /// Geometric load transfer through the pitch and roll centres (on by
    /// default): the part of the steady-state transfer m_t·a·h_1 that the
    /// body moments (arms h_2, h_3) do not carry goes to the tire loads
    /// directly. Off: the paper's equations, where the tire loads carry
    /// only m_t·a·h_3 and m_t·a·h_2 (docs/model.md §1).
    pub geometric_load_transfer: bool,
}

impl Default for VehicleParams {
    fn default() -> Self {
        VehicleParams {
            total_mass: 1659.0,
            sprung_mass: 1410.0,
            unsprung_mass_front: 26.5,
            unsprung_mass_rear: 24.4,
            track_front: 1.574,
            track_rear: 1.593,
            cg_to_front: 1.278,
            cg_to_rear: 1.430,
            h1: 0.50,
            h2: 0.40,
            h3: 0.25,
            roll_inertia: 925.0,
            pitch_inertia: 2577.0,
            yaw_inertia: 2603.0,
            wheel_inertia: 0.99,
            wheel_radius: 0.345,
            tire_stiffness: 192_000.0,
            roll_stiffness_front: 47_298.0,
            roll_stiffness_rear: 37_311.0,
            brake_spin_threshold: 0.5,
            geometric_load_transfer: true,
        }
    }
}

impl VehicleParams {
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        check_positive("vehicle.total_mass", self.total_mass, 1e5)?;
        check_positive("vehicle.sprung_mass", self.sprung_mass, 1e5)?;
        check_positive("vehicle.unsprung_mass_front", self.unsprung_mass_front, 1e4)?;
        check_positive("vehicle.unsprung_mass_rear", self.unsprung_mass_rear, 1e4)?;
        check_positive("vehicle.track_front", self.track_front, 10.0)?;
        check_positive("vehicle.track_rear", self.track_rear, 10.0)?;
        check_positive("vehicle.cg_to_front", self.cg_to_front, 20.0)?;
        check_positive("vehicle.cg_to_rear", self.cg_to_rear, 20.0)?;
        check_range("vehicle.h1", self.h1, 0.0, 5.0)?;
        check_range("vehicle.h2", self.h2, 0.0, 5.0)?;
        check_range("vehicle.h3", self.h3, 0.0, 5.0)?;
        check_positive("vehicle.roll_inertia", self.roll_inertia, 1e6)?;
        check_positive("vehicle.pitch_inertia", self.pitch_inertia, 1e6)?;
        check_positive("vehicle.yaw_inertia", self.yaw_inertia, 1e6)?;
        check_positive("vehicle.wheel_inertia", self.wheel_inertia, 1e3)?;
        check_positive("vehicle.wheel_radius", self.wheel_radius, 5.0)?;
        check_positive("vehicle.tire_stiffness", self.tire_stiffness, 1e8)?;
        check_range(
            "vehicle.roll_stiffness_front",
            self.roll_stiffness_front,
            0.0,
            1e7,
        )?;
        check_range(
            "vehicle.roll_stiffness_rear",
            self.roll_stiffness_rear,
            0.0,
            1e7,
        )?;
        check_positive(
            "vehicle.brake_spin_threshold",
            self.brake_spin_threshold,
            100.0,
        )?;
        Ok(())
    }

    /// Wheelbase L = l_f + l_r, m.
    pub(crate) fn wheelbase(&self) -> f64 {
        self.cg_to_front + self.cg_to_rear
    }

    /// Static vertical tire load per front wheel, F_z0,f = m_t g l_r / (2L),
    /// N: the weight of the total mass m_t that the planar equations
    /// accelerate, split by the CG position, so that Σ F_z0 = m_t g.
    pub(crate) fn static_load_front(&self) -> f64 {
        self.total_mass * GRAVITY * self.cg_to_rear / (2.0 * self.wheelbase())
    }

    /// Static vertical tire load per rear wheel, F_z0,r = m_t g l_f / (2L), N.
    pub(crate) fn static_load_rear(&self) -> f64 {
        self.total_mass * GRAVITY * self.cg_to_front / (2.0 * self.wheelbase())
    }

    /// Static loads per corner (fl, fr, rl, rr), N.
    pub(crate) fn static_loads(&self) -> [f64; 4] {
        let f = self.static_load_front();
        let r = self.static_load_rear();
        [f, f, r, r]
    }

    /// Geometric longitudinal load transfer per corner, N per m/s² of a_x:
    /// ΔF_geo,i = P_i a_x with P = m_t (h_1 − h_3)/(2L) · (−1, −1, +1, +1)
    /// (braking, a_x < 0, loads the front). Zero when
    /// [`VehicleParams::geometric_load_transfer`] is off.
    pub(crate) fn load_transfer_x(&self) -> [f64; 4] {
        if !self.geometric_load_transfer {
            return [0.0; 4];
        }
        let p = self.total_mass * (self.h1 - self.h3) / (2.0 * self.wheelbase());
        [-p, -p, p, p]
    }

    /// Geometric lateral load transfer per corner, N per m/s² of a_y:
    /// ΔF_geo,i = Q_i a_y, the moment m_t a_y (h_1 − h_2) shared between the
    /// axles by roll stiffness (s_f = k_1/(k_1+k_2), s_r = k_2/(k_1+k_2)):
    /// Q = m_t (h_1 − h_2) · (−s_f/w_f, +s_f/w_f, −s_r/w_r, +s_r/w_r) (a left
    /// turn, a_y > 0, loads the right side). With no roll stiffness at all
    /// the axles share by track. Zero when the switch is off.
    pub(crate) fn load_transfer_y(&self) -> [f64; 4] {
        if !self.geometric_load_transfer {
            return [0.0; 4];
        }
        let total = self.roll_stiffness_front + self.roll_stiffness_rear;
        let (sf, sr) = if total > 0.0 {
            (
                self.roll_stiffness_front / total,
                self.roll_stiffness_rear / total,
            )
        } else {
            let t = self.track_front + self.track_rear;
            (self.track_front / t, self.track_rear / t)
        };
        let m = self.total_mass * (self.h1 - self.h2);
        let qf = m * sf / self.track_front;
        let qr = m * sr / self.track_rear;
        [-qf, qf, -qr, qr]
    }

    /// Unsprung masses per corner, kg.
    pub(crate) fn unsprung_masses(&self) -> [f64; 4] {
        let f = self.unsprung_mass_front;
        let r = self.unsprung_mass_rear;
        [f, f, r, r]
    }

    /// Longitudinal position of each corner relative to the CG, m (x forward).
    pub(crate) fn corner_x(&self) -> [f64; 4] {
        let f = self.cg_to_front;
        let r = -self.cg_to_rear;
        [f, f, r, r]
    }

    /// Lateral position of each corner relative to the CG, m (y left).
    pub(crate) fn corner_y(&self) -> [f64; 4] {
        let f = 0.5 * self.track_front;
        let r = 0.5 * self.track_rear;
        [f, -f, r, -r]
    }
}
