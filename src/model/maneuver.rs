//! Driver inputs: front-wheel steer angle δ(t) and brake torques T_b(t)
//! (docs/model.md §5). The defaults are the documented assumptions of the spec;
//! every number is configurable.

use serde::{Deserialize, Serialize};

use crate::validate::{check_range, ConfigError};

/// The manoeuvres isdlab knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ManeuverKind {
    /// Steer step to `steer_deg` (ramp `steer_ramp_s`) and brake, both at `start_s`.
    StepSteerBrake,
    /// NHTSA-style fishhook at `steer_rate_deg_s` with braking from `start_s`.
    FishhookBrake,
    /// Straight-line ride: no steer, no brake.
    Straight,
    /// Straight-line braking until the car stands still.
    BrakeToStop,
    /// Steer step without braking (steady cornering).
    StepSteer,
}

impl ManeuverKind {
    pub const ALL: [ManeuverKind; 5] = [
        ManeuverKind::StepSteerBrake,
        ManeuverKind::FishhookBrake,
        ManeuverKind::Straight,
        ManeuverKind::BrakeToStop,
        ManeuverKind::StepSteer,
    ];

    /// The command-line name.
    pub fn name(&self) -> &'static str {
        match self {
            ManeuverKind::StepSteerBrake => "step-steer-brake",
            ManeuverKind::FishhookBrake => "fishhook-brake",
            ManeuverKind::Straight => "straight",
            ManeuverKind::BrakeToStop => "brake-to-stop",
            ManeuverKind::StepSteer => "step-steer",
        }
    }

    pub fn from_name(s: &str) -> Result<ManeuverKind, ConfigError> {
        ManeuverKind::ALL
            .iter()
            .copied()
            .find(|k| k.name() == s)
            .ok_or_else(|| ConfigError::Invalid {
                field: "maneuver".into(),
                message: format!(
                    "unknown manoeuvre '{s}'; allowed: {}",
                    ManeuverKind::ALL.map(|k| k.name()).join(", ")
                ),
            })
    }

    fn brakes(&self) -> bool {
        matches!(
            self,
            ManeuverKind::StepSteerBrake | ManeuverKind::FishhookBrake | ManeuverKind::BrakeToStop
        )
    }

    /// Default duration, s.
    pub(crate) fn default_duration(&self) -> f64 {
        match self {
            ManeuverKind::BrakeToStop => 8.0,
            _ => 4.0,
        }
    }
}

/// Manoeuvre settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ManeuverSpec {
    pub kind: ManeuverKind,
    /// Initial speed u_0, m/s.
    pub speed: f64,
    /// Time at which steering and braking begin, s.
    pub start_s: f64,
    /// Steer amplitude (front-wheel angle), degrees; positive steers left.
    pub steer_deg: f64,
    /// Step-steer ramp time, s.
    pub steer_ramp_s: f64,
    /// Fishhook steer rate, degrees per second.
    pub steer_rate_deg_s: f64,
    /// Fishhook: hold at +amplitude, s.
    pub fishhook_hold1_s: f64,
    /// Fishhook: hold at −amplitude, s.
    pub fishhook_hold2_s: f64,
    /// Brake torque per front / rear wheel at full application, N·m.
    pub brake_front_nm: f64,
    pub brake_rear_nm: f64,
    /// Brake torque ramp time, s.
    pub brake_ramp_s: f64,
    /// Duration, s. `None`: the manoeuvre's default (4 s; 8 s for brake-to-stop).
    pub duration_s: Option<f64>,
}

impl Default for ManeuverSpec {
    fn default() -> Self {
        ManeuverSpec {
            kind: ManeuverKind::StepSteerBrake,
            speed: 20.0,
            start_s: 0.5,
            steer_deg: 6.0,
            steer_ramp_s: 0.05,
            steer_rate_deg_s: 45.0,
            fishhook_hold1_s: 0.25,
            fishhook_hold2_s: 3.0,
            brake_front_nm: 800.0,
            brake_rear_nm: 400.0,
            brake_ramp_s: 0.2,
            duration_s: None,
        }
    }
}

/// Linear ramp from 0 at `t0` to 1 at `t0 + width` (a step where width = 0).
#[inline]
fn ramp(t: f64, t0: f64, width: f64) -> f64 {
    if t < t0 {
        0.0
    } else if width <= 0.0 || t >= t0 + width {
        1.0
    } else {
        (t - t0) / width
    }
}

/// Driver inputs at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriverInput {
    /// Front-wheel steer angle δ, rad (positive left).
    pub steer: f64,
    /// Brake torque magnitude per front / rear wheel, N·m.
    pub brake_front: f64,
    pub brake_rear: f64,
}

impl ManeuverSpec {
    pub(crate) fn validate(&self) -> Result<(), ConfigError> {
        check_range("maneuver.speed", self.speed, 0.0, 100.0)?;
        check_range("maneuver.start_s", self.start_s, 0.0, 1e4)?;
        check_range("maneuver.steer_deg", self.steer_deg, -45.0, 45.0)?;
        check_range("maneuver.steer_ramp_s", self.steer_ramp_s, 0.0, 100.0)?;
        check_range(
            "maneuver.steer_rate_deg_s",
            self.steer_rate_deg_s,
            1e-3,
            1e4,
        )?;
        check_range("maneuver.fishhook_hold1_s", self.fishhook_hold1_s, 0.0, 1e4)?;
        check_range("maneuver.fishhook_hold2_s", self.fishhook_hold2_s, 0.0, 1e4)?;
        check_range("maneuver.brake_front_nm", self.brake_front_nm, 0.0, 1e5)?;
        check_range("maneuver.brake_rear_nm", self.brake_rear_nm, 0.0, 1e5)?;
        check_range("maneuver.brake_ramp_s", self.brake_ramp_s, 0.0, 100.0)?;
        if let Some(d) = self.duration_s {
            check_range("maneuver.duration_s", d, 1e-3, 1e5)?;
        }
        Ok(())
    }

    /// Simulated duration, s.
    pub(crate) fn duration(&self) -> f64 {
        self.duration_s
            .unwrap_or_else(|| self.kind.default_duration())
    }

    /// Front-wheel steer angle δ(t), rad.
    pub(crate) fn steer_angle(&self, t: f64) -> f64 {
        let amp = self.steer_deg.to_radians();
        let t0 = self.start_s;
        match self.kind {
            ManeuverKind::StepSteerBrake | ManeuverKind::StepSteer => {
                amp * ramp(t, t0, self.steer_ramp_s)
            }
            ManeuverKind::FishhookBrake => {
                let rate = self.steer_rate_deg_s.to_radians();
                let a = amp.abs();
                let sign = amp.signum();
                let t_up = a / rate;
                let t1 = t0 + t_up; // reached +amp
                let t2 = t1 + self.fishhook_hold1_s; // start reversing
                let t3 = t2 + 2.0 * t_up; // reached −amp
                let t4 = t3 + self.fishhook_hold2_s; // start returning
                let t5 = t4 + t_up; // back at 0
                let mag = if t < t0 {
                    0.0
                } else if t < t1 {
                    rate * (t - t0)
                } else if t < t2 {
                    a
                } else if t < t3 {
                    a - rate * (t - t2)
                } else if t < t4 {
                    -a
                } else if t < t5 {
                    -a + rate * (t - t4)
                } else {
                    0.0
                };
                sign * mag
            }
            ManeuverKind::Straight | ManeuverKind::BrakeToStop => 0.0,
        }
    }

    /// All driver inputs at time t.
    pub(crate) fn input(&self, t: f64) -> DriverInput {
        let brake = if self.kind.brakes() {
            ramp(t, self.start_s, self.brake_ramp_s)
        } else {
            0.0
        };
        DriverInput {
            steer: self.steer_angle(t),
            brake_front: brake * self.brake_front_nm,
            brake_rear: brake * self.brake_rear_nm,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fishhook_reaches_both_amplitudes_at_the_stated_rate() {
        let m = ManeuverSpec {
            kind: ManeuverKind::FishhookBrake,
            ..Default::default()
        };
        let amp = 6f64.to_radians();
        let t_up = 6.0 / 45.0;
        assert!((m.steer_angle(0.5 + t_up + 0.1) - amp).abs() < 1e-12);
        let t_neg = 0.5 + t_up + 0.25 + 2.0 * t_up + 0.5;
        assert!((m.steer_angle(t_neg) + amp).abs() < 1e-12);
        assert!((m.steer_angle(0.5 + t_up / 2.0) - amp / 2.0).abs() < 1e-12);
        assert_eq!(m.steer_angle(0.4), 0.0);
    }

    #[test]
    fn step_steer_brake_ramps_steer_and_brake() {
        let m = ManeuverSpec::default();
        let i = m.input(0.525);
        assert!((i.steer - 3f64.to_radians()).abs() < 1e-12);
        assert!((i.brake_front - 800.0 * 0.125).abs() < 1e-9);
        let i = m.input(1.0);
        assert!((i.steer - 6f64.to_radians()).abs() < 1e-12);
        assert_eq!((i.brake_front, i.brake_rear), (800.0, 400.0));
    }
}
