//! The 14-DOF vehicle's right-hand side (docs/model.md §1–3), in f64: the CPU
//! reference that every other backend mirrors function for function.
//!
//! Forces: `F_i` is the total suspension force on the body at corner i
//! (network + anti-roll bar), positive up. A parallel inerter across the
//! strut (inertance e_i) couples body and wheel accelerations; it is kept in
//! the mass matrix: eliminating each wheel's acceleration leaves a 3×3
//! symmetric positive-definite system for heave, pitch and roll
//! (`body_accelerations`). Nothing is differentiated numerically.

use crate::config::Config;
use crate::engine::lane::LaneModel;
use crate::engine::roundoff::{round_numbers, Rounding};
use crate::engine::state::*;
use crate::model::brake::{brake_torque, spin_stiffness};
use crate::model::elementary::{sin, sin_cos};
use crate::model::maneuver::{DriverInput, ManeuverSpec};
use crate::model::road::{RoadFrame, RoadProfile, Track};
use crate::model::tire::{secant_stiffness, tire_forces, tire_slip, TireForces, TireParams};
use crate::model::vec4::Vec4;
use crate::model::vehicle::{VehicleParams, GRAVITY};

/// Constants of one run shared by all its lanes.
#[derive(Clone, Debug)]
pub struct ModelContext {
    pub vehicle: VehicleParams,
    pub tire: TireParams,
    pub maneuver: ManeuverSpec,
    /// Static tire loads per corner, N.
    pub static_load: [f64; 4],
    /// Unsprung mass per corner, kg.
    pub unsprung_mass: [f64; 4],
    /// Corner x (forward, from the CG), m: also the pitch arm with the
    /// opposite sign (corner height gains −x·θ).
    pub corner_x: [f64; 4],
    /// Corner y (left, from the CG), m: also the roll arm.
    pub corner_y: [f64; 4],
    /// Road coordinate of the CG at t = 0 (rear axle at 0), m.
    pub start_distance: f64,
    /// Geometric load transfer per corner, N per m/s² of a_x and of a_y
    /// (`VehicleParams::load_transfer_x`, `VehicleParams::load_transfer_y`);
    /// zeros when it is switched off.
    pub load_transfer_x: [f64; 4],
    pub load_transfer_y: [f64; 4],
    /// How the wheels read the road.
    pub road_frame: RoadFrame,
    /// First sample (step index) inside the metrics' window.
    pub metrics_first_sample: usize,
    /// The comfort metrics' seat point, m from the CG (forward, left, up),
    /// and k-factors (x, y, z, roll, pitch, yaw).
    pub seat: [f64; 3],
    pub comfort_k: [f64; 6],
}

impl ModelContext {
    pub fn new(cfg: &Config) -> ModelContext {
        let v = cfg.vehicle;
        ModelContext {
            vehicle: v,
            tire: cfg.tire,
            maneuver: cfg.maneuver,
            static_load: v.static_loads(),
            unsprung_mass: v.unsprung_masses(),
            corner_x: v.corner_x(),
            corner_y: v.corner_y(),
            start_distance: v.cg_to_rear,
            load_transfer_x: v.load_transfer_x(),
            load_transfer_y: v.load_transfer_y(),
            road_frame: cfg.road.frame,
            metrics_first_sample: cfg
                .metrics
                .first_sample(cfg.integrator.dt)
                .min(cfg.step_count()),
            seat: cfg.comfort.seat(),
            comfort_k: cfg.comfort.k(),
        }
    }

    /// The context with every constant rounded as `r` says (the vehicle,
    /// tire and manoeuvre parameters and the derived loads, masses and
    /// positions, which the f32 kernel stores in f32;
    /// [`crate::engine::roundoff`]).
    pub(crate) fn rounded<R: Rounding>(&self, r: &mut R) -> ModelContext {
        let mut c = self.clone();
        c.vehicle = round_numbers(&self.vehicle, r);
        c.tire = round_numbers(&self.tire, r);
        c.maneuver = round_numbers(&self.maneuver, r);
        for v in [
            &mut c.static_load,
            &mut c.unsprung_mass,
            &mut c.corner_x,
            &mut c.corner_y,
            &mut c.load_transfer_x,
            &mut c.load_transfer_y,
        ] {
            r.state(v);
        }
        r.state(&mut c.seat);
        c.start_distance *= {
            let mut one = [1.0];
            r.state(&mut one);
            one[0]
        };
        c
    }

    /// Road coordinate of the CG that the wheels read at time `t` with
    /// travelled distance `s`: `s` on the path frame, `s_0 + u_0 t` on the
    /// time frame.
    #[inline(always)]
    pub(crate) fn road_distance(&self, t: f64, s: f64) -> f64 {
        match self.road_frame {
            RoadFrame::Path => s,
            RoadFrame::Time => self.start_distance + self.maneuver.speed * t,
        }
    }

    /// Whether any load goes through the pitch and roll centres.
    pub(crate) fn has_geometric_transfer(&self) -> bool {
        self.load_transfer_x
            .iter()
            .chain(&self.load_transfer_y)
            .any(|&p| p != 0.0)
    }

    /// Road length needed to cover the run with margin, m.
    pub(crate) fn required_road_length(&self) -> f64 {
        self.start_distance
            + self.vehicle.cg_to_front
            + self.maneuver.speed * self.maneuver.duration()
            + 20.0
    }
}

/// Everything the right-hand side computes at the start of a step:
/// derivatives, the signals the metrics and the time series use, and the
/// slopes the wheel-spin integration freezes.
#[derive(Clone, Copy, Debug, Default)]
pub struct Evaluation {
    /// Time derivatives of the mechanical and wheel-spin states.
    pub deriv: [f64; N_DERIV],
    /// Strut relative velocity Δv_i = ż_u,i − Ż_s,i (m/s): the networks' input.
    pub strut_velocity: [f64; 4],
    /// Secant stiffness of each tire's combined longitudinal force, F_x/κ
    /// (N per unit slip, ≥ 0; `secant_stiffness`), for `wheel_spin_rates`.
    pub fx_stiffness: [f64; 4],
    /// The brake's holding share sat′(x) per wheel (`brake_torque`), for
    /// `wheel_spin_rates`.
    pub brake_hold: [f64; 4],
    pub signals: Signals,
}

/// What the inner Runge–Kutta stages need: derivatives and the networks'
/// input, nothing that only the metrics or the time series use.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageEvaluation {
    pub deriv: [f64; N_DERIV],
    pub strut_velocity: [f64; 4],
}

/// Physical signals at one instant.
#[derive(Clone, Copy, Debug, Default)]
pub struct Signals {
    pub input: DriverInput,
    /// Body heave / pitch / roll accelerations: m/s², rad/s², rad/s².
    pub heave_acc: f64,
    pub pitch_acc: f64,
    pub roll_acc: f64,
    /// Longitudinal / lateral acceleration of the CG, m/s².
    pub ax: f64,
    pub ay: f64,
    /// Strut deflection Z_s,i − z_u,i (m, positive extended).
    pub sws: [f64; 4],
    /// Suspension force on the body (network + bar + inerter), N.
    pub strut_force: [f64; 4],
    /// Dynamic tire load F_z,i − F_z0,i (N): the tire's deflection force
    /// plus the geometric load transfer; vertical tire load F_z,i, N.
    pub tire_dynamic: [f64; 4],
    pub tire_load: [f64; 4],
    /// Geometric load transfer ΔF_geo,i, N (through the pitch and roll
    /// centres; 0 when switched off).
    pub load_transfer: [f64; 4],
    /// Road height under each wheel, m.
    pub road_height: [f64; 4],
    /// Slip ratio, slip angle (rad), slip denominator (m/s).
    pub kappa: [f64; 4],
    pub alpha: [f64; 4],
    pub slip_speed: [f64; 4],
    /// Tire forces in the wheel frame, N, and aligning moments, N·m.
    pub fx: [f64; 4],
    pub fy: [f64; 4],
    pub mz: [f64; 4],
    /// Brake torque actually applied (signed, opposing spin), N·m.
    pub brake_torque: [f64; 4],
    /// Lateral load transfer ratio (F_z,right − F_z,left)/ΣF_z.
    pub ltr: f64,
}

/// Corner heights of the sprung mass (paper eq. 7) and their rates:
/// `Z = z_s − x_i θ + y_i φ`.
#[inline]
pub(crate) fn corner_kinematics(ctx: &ModelContext, x: &State, i: usize) -> (f64, f64) {
    let arm_pitch = -ctx.corner_x[i];
    let arm_roll = ctx.corner_y[i];
    let z = x[ZS] + arm_pitch * x[THETA] + arm_roll * x[PHI];
    let zd = x[ZS_DOT] + arm_pitch * x[THETA_DOT] + arm_roll * x[PHI_DOT];
    (z, zd)
}

/// Suspension forces on the body without the inerter-across part:
/// network `d Δv + k0 Δx + cᵀ x` plus the anti-roll bars.
#[inline]
pub(crate) fn suspension_forces(
    ctx: &ModelContext,
    lane: &LaneModel,
    x: &State,
    dx: &[f64; 4],
    dv: &[f64; 4],
) -> [f64; 4] {
    let mut f = [0.0; 4];
    for i in 0..4 {
        let o = NET + i * NET_MAX;
        f[i] = lane.corners[i].force(&x[o..o + NET_MAX], dv[i], dx[i]);
    }
    // Anti-roll bars: with deflection d_i = Z_s,i − z_u,i = −Δx_i the front
    // bar adds −(k_1/w_f²)(d_fl − d_fr) to F_fl and the opposite to F_fr,
    // i.e. a roll moment −k_1 φ for a pure body roll.
    let v = &ctx.vehicle;
    let bar_f = v.roll_stiffness_front / (v.track_front * v.track_front) * (dx[0] - dx[1]);
    let bar_r = v.roll_stiffness_rear / (v.track_rear * v.track_rear) * (dx[2] - dx[3]);
    f[0] += bar_f;
    f[1] -= bar_f;
    f[2] += bar_r;
    f[3] -= bar_r;
    f
}

/// Geometric load transfer `ΔF_geo = P a_x + Q a_y` per corner (N) for
/// tire forces that are `unit_x`, `unit_y` (body frame, N per N of load)
/// times the loads `F_z = base + ΔF_geo`: the planar equations
/// `m_t a = Σ F_z u` and the transfer are linear in (a_x, a_y), so the
/// algebraic loop between load, force and acceleration is a 2×2 linear
/// system, solved exactly (no lag, no iteration). Exact while no tire has
/// left the road; the caller passes `base` (static load plus deflection
/// force) clamped at 0, so a wheel already off the road adds no force to
/// the solve, and the forces applied are those of the final, clamped loads.
#[inline(always)]
pub(crate) fn geometric_load_transfer(
    ctx: &ModelContext,
    base: Vec4,
    unit_x: Vec4,
    unit_y: Vec4,
) -> Vec4 {
    let (p, q) = (Vec4(ctx.load_transfer_x), Vec4(ctx.load_transfer_y));
    let m = ctx.vehicle.total_mass;
    let a11 = m - (p * unit_x).sum();
    let a12 = -(q * unit_x).sum();
    let a21 = -(p * unit_y).sum();
    let a22 = m - (q * unit_y).sum();
    let b1 = (base * unit_x).sum();
    let b2 = (base * unit_y).sum();
    let inv_det = 1.0 / (a11 * a22 - a12 * a21);
    let ax = (b1 * a22 - a12 * b2) * inv_det;
    let ay = (a11 * b2 - a21 * b1) * inv_det;
    p * ax + q * ay
}

/// Heave, pitch and roll accelerations with the inerters across the struts
/// in the mass matrix ([`crate::engine::lane::BodyCoupling`], folded per
/// lane), each wheel's vertical acceleration, and the total strut force on
/// the body `F_i = F0_i + e_i (z̈_u,i − Z̈_s,i)`.
#[inline]
pub(crate) fn body_accelerations(
    ctx: &ModelContext,
    lane: &LaneModel,
    x: &State,
    f0: &[f64; 4],
    ft: &[f64; 4],
    ax: f64,
    ay: f64,
) -> ([f64; 3], [f64; 4], [f64; 4]) {
    let v = &ctx.vehicle;
    let b = &lane.body;
    let ms_g_h1 = v.sprung_mass * GRAVITY * v.h1;
    let mut q = [
        0.0,
        -v.total_mass * ax * v.h3 + ms_g_h1 * sin(x[THETA]),
        v.total_mass * ay * v.h2 + ms_g_h1 * sin(x[PHI]),
    ];
    for i in 0..4 {
        let ftil = b.strut_share[i] * f0[i] + b.tire_share[i] * ft[i];
        q[0] += ftil;
        q[1] -= ctx.corner_x[i] * ftil;
        q[2] += ctx.corner_y[i] * ftil;
    }
    let m = &b.mass_inverse;
    let qdd = [
        m[0][0] * q[0] + m[0][1] * q[1] + m[0][2] * q[2],
        m[1][0] * q[0] + m[1][1] * q[1] + m[1][2] * q[2],
        m[2][0] * q[0] + m[2][1] * q[1] + m[2][2] * q[2],
    ];
    let mut zudd = [0.0; 4];
    let mut force = [0.0; 4];
    for i in 0..4 {
        let zcdd = qdd[0] - ctx.corner_x[i] * qdd[1] + ctx.corner_y[i] * qdd[2];
        zudd[i] = b.wheel_mass_inverse[i] * (ft[i] - f0[i]) + b.tire_share[i] * zcdd;
        force[i] = f0[i] + lane.corners[i].inertance * (zudd[i] - zcdd);
    }
    (qdd, zudd, force)
}

/// The full right-hand side at time `t`, with every signal: the first
/// evaluation of each step (and each time-series row).
pub fn derivatives(
    ctx: &ModelContext,
    lane: &LaneModel,
    road: &RoadProfile,
    t: f64,
    x: &State,
) -> Evaluation {
    let mut ev = Evaluation::default();
    let stage = right_hand_side(ctx, lane, road, t, x, Some(&mut ev));
    ev.deriv = stage.deriv;
    ev.strut_velocity = stage.strut_velocity;
    ev
}

/// The right-hand side for the inner stages: derivatives and strut
/// velocities only (the same numbers as [`derivatives`]).
pub fn stage_derivatives(
    ctx: &ModelContext,
    lane: &LaneModel,
    road: &RoadProfile,
    t: f64,
    x: &State,
) -> StageEvaluation {
    right_hand_side(ctx, lane, road, t, x, None)
}

/// Road heights under the four wheels (left track for fl and rl, right
/// for fr and rr) when the CG stands at road coordinate `distance`, m.
#[inline(always)]
pub(crate) fn road_heights(ctx: &ModelContext, road: &RoadProfile, distance: f64) -> Vec4 {
    let mut zr = Vec4::default();
    for i in 0..4 {
        let track = if i % 2 == 0 {
            Track::Left
        } else {
            Track::Right
        };
        zr[i] = road.height(track, distance + ctx.corner_x[i]);
    }
    zr
}

/// The right-hand side; with `full` it also fills in the signals and tire
/// slopes of an [`Evaluation`] (they never change the derivatives).
#[inline(always)]
fn right_hand_side(
    ctx: &ModelContext,
    lane: &LaneModel,
    road: &RoadProfile,
    t: f64,
    x: &State,
    mut full: Option<&mut Evaluation>,
) -> StageEvaluation {
    let v = &ctx.vehicle;
    let input = ctx.maneuver.input(t);
    let (sin_d, cos_d) = sin_cos(input.steer);
    let (u, vl, r) = (x[U], x[V], x[R]);

    let mut dx = [0.0; 4];
    let mut dv = [0.0; 4];
    for i in 0..4 {
        let (zc, zcd) = corner_kinematics(ctx, x, i);
        dx[i] = x[ZU + i] - zc;
        dv[i] = x[ZU_DOT + i] - zcd;
    }
    let f0 = suspension_forces(ctx, lane, x, &dx, &dv);

    let mut ev = StageEvaluation::default();
    // Road heights under the wheels, each at its own position.
    let zr = road_heights(ctx, road, ctx.road_distance(t, x[S]));
    // The four tires at once.
    let corner = |k: usize| Vec4([x[k], x[k + 1], x[k + 2], x[k + 3]]);
    // Wheel-centre velocities, body frame, then wheel frame (front steered).
    let (cx, cy) = (Vec4(ctx.corner_x), Vec4(ctx.corner_y));
    let vx = u - r * cy;
    let vy = vl + r * cx;
    let sd = Vec4([sin_d, sin_d, 0.0, 0.0]);
    let cd = Vec4([cos_d, cos_d, 1.0, 1.0]);
    let vxw = vx * cd + vy * sd;
    let vyw = -vx * sd + vy * cd;
    let omega = corner(OMEGA);
    let slip = tire_slip(&ctx.tire, vxw, vyw, omega, v.wheel_radius);
    // Forces per unit load: the Magic Formula is proportional to the load
    // (D = μ F_z), which lets the load transfer be solved for first.
    let one = Vec4::splat(1.0);
    let unit = tire_forces(&ctx.tire, one, &slip);
    if let Some(f) = full.as_deref_mut() {
        f.fx_stiffness = secant_stiffness(&ctx.tire, unit.fx, slip.kappa, slip.tan_alpha).0;
    }
    // Vertical loads: static, deflection k_t (z_r − z_u) and geometric
    // transfer; the tire leaves the road (F_z = 0) rather than pull.
    let static_load = Vec4(ctx.static_load);
    let contact = v.tire_stiffness * (zr - corner(ZU));
    let geo = if ctx.has_geometric_transfer() {
        let unit_x = unit.fx * cd - unit.fy * sd;
        let unit_y = unit.fx * sd + unit.fy * cd;
        geometric_load_transfer(
            ctx,
            (static_load + contact).max(Vec4::splat(0.0)),
            unit_x,
            unit_y,
        )
    } else {
        Vec4::splat(0.0)
    };
    // The tire's vertical force on the wheel, limited where it lifts off.
    let ft = contact.max(-(static_load + geo));
    let fz = (static_load + geo + ft).max(Vec4::splat(0.0));
    let tf = TireForces {
        fx: unit.fx * fz,
        fy: unit.fy * fz,
        mz: unit.mz * fz,
    };
    if let Some(f) = full.as_deref_mut() {
        f.fx_stiffness = (Vec4(f.fx_stiffness) * fz).0;
        f.signals.load_transfer = geo.0;
        f.signals.tire_dynamic = (fz - static_load).0;
    }
    let fxb = tf.fx * cd - tf.fy * sd;
    let fyb = tf.fx * sd + tf.fy * cd;
    let fx_body = fxb.sum();
    let fy_body = fyb.sum();
    let yaw_moment = (cx * fyb - cy * fxb + tf.mz).sum();
    // Wheel spin: the brake holds a stopped wheel with the torque its tire
    // needs, up to its capacity, and slips at its capacity against the
    // rotation otherwise (model::brake).
    let capacity = Vec4::axles(input.brake_front, input.brake_rear);
    let mut tb = Vec4::default();
    let mut hold = [0.0; 4];
    for i in 0..4 {
        (tb[i], hold[i]) = brake_torque(
            capacity[i],
            omega[i],
            v.brake_spin_threshold,
            v.wheel_radius,
            tf.fx[i],
        );
    }
    let spin_rate = (-tf.fx * v.wheel_radius - tb) / v.wheel_inertia;
    ev.deriv[OMEGA..OMEGA + 4].copy_from_slice(&spin_rate.0);
    if let Some(f) = full.as_deref_mut() {
        let s = &mut f.signals;
        s.road_height = zr.0;
        s.tire_load = fz.0;
        s.kappa = slip.kappa.0;
        s.alpha = slip.alpha.0;
        s.slip_speed = slip.v_ref.0;
        s.fx = tf.fx.0;
        s.fy = tf.fy.0;
        s.mz = tf.mz.0;
        s.brake_torque = tb.0;
        f.brake_hold = hold;
    }
    let ax = fx_body / v.total_mass;
    let ay = fy_body / v.total_mass;
    let deriv = &mut ev.deriv;
    deriv[U] = ax + vl * r;
    deriv[V] = ay - u * r;
    deriv[R] = yaw_moment / v.yaw_inertia;
    deriv[S] = u;

    let (qdd, zudd, force) = body_accelerations(ctx, lane, x, &f0, &ft.0, ax, ay);
    deriv[ZS] = x[ZS_DOT];
    deriv[THETA] = x[THETA_DOT];
    deriv[PHI] = x[PHI_DOT];
    deriv[ZS_DOT] = qdd[0];
    deriv[THETA_DOT] = qdd[1];
    deriv[PHI_DOT] = qdd[2];
    for i in 0..4 {
        deriv[ZU + i] = x[ZU_DOT + i];
        deriv[ZU_DOT + i] = zudd[i];
    }
    ev.strut_velocity = dv;

    if let Some(f) = full {
        let s = &mut f.signals;
        s.input = input;
        s.sws = dx.map(|d| -d);
        let total_load: f64 = s.tire_load.iter().sum();
        s.ltr = if total_load > 0.0 {
            (s.tire_load[1] + s.tire_load[3] - s.tire_load[0] - s.tire_load[2]) / total_load
        } else {
            0.0
        };
        s.heave_acc = qdd[0];
        s.pitch_acc = qdd[1];
        s.roll_acc = qdd[2];
        s.ax = ax;
        s.ay = ay;
        s.strut_force = force;
    }
    ev
}

/// Stiffness of each wheel's spin, `λ_i ≈ ∂ω̇_i/∂ω_i` (1/s, ≤ 0), from the
/// tire's longitudinal secant stiffness F_x/κ ([`secant_stiffness`]) and the
/// brake ([`spin_stiffness`]: inside its holding band the brake cancels the
/// tire), at the start of a step. The integrator treats ω_i's dynamics
/// exponentially with this rate. The secant, not the tangent: it is the
/// tangent in the tire's linear range, stays positive and smooth where the
/// tangent falls through zero at the force peak, and so the rate is a
/// smooth function of the state and the stiff wheel (|λ| dt up to about 20
/// at low speed) relaxes monotonically towards its slip equilibrium, or
/// locks, instead of overshooting across the peak.
pub(crate) fn wheel_spin_rates(ctx: &ModelContext, ev: &Evaluation) -> [f64; 4] {
    let v = &ctx.vehicle;
    let s = &ev.signals;
    let capacity = [
        s.input.brake_front,
        s.input.brake_front,
        s.input.brake_rear,
        s.input.brake_rear,
    ];
    std::array::from_fn(|i| {
        // dF_x/dω ≈ (F_x/κ) · dκ/dω, dκ/dω = R_w / v_ref
        let dfx_domega = ev.fx_stiffness[i] * v.wheel_radius / s.slip_speed[i];
        spin_stiffness(
            capacity[i],
            ev.brake_hold[i],
            v.brake_spin_threshold,
            v.wheel_radius,
            v.wheel_inertia,
            dfx_domega,
        )
        .min(0.0)
    })
}

/// The initial state: static equilibrium, straight at the manoeuvre's speed,
/// wheels rolling freely, network states at rest; optional initial
/// displacements for free-decay studies.
pub fn initial_state(ctx: &ModelContext, init: &crate::config::InitialState) -> State {
    let mut x = [0.0; N_STATE];
    let u0 = ctx.maneuver.speed;
    x[U] = u0;
    x[S] = ctx.start_distance;
    x[ZS] = init.heave_m;
    x[THETA] = init.pitch_rad;
    x[PHI] = init.roll_rad;
    for i in 0..4 {
        x[ZU + i] = init.wheel_m[i];
        x[OMEGA + i] = u0 / ctx.vehicle.wheel_radius;
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::InitialState;

    fn context() -> ModelContext {
        ModelContext::new(&Config::default())
    }

    #[test]
    fn road_heights_read_each_side_at_its_corner() {
        let ctx = context();
        // Two different linear ramps, so that the side and the position of
        // every corner show in the height: left 0.01 x, right 0.05 − 0.02 x.
        let spacing = 0.05;
        let n = 1000;
        let left: Vec<f64> = (0..n).map(|i| 0.01 * (i as f64 * spacing)).collect();
        let right: Vec<f64> = (0..n).map(|i| 0.05 - 0.02 * (i as f64 * spacing)).collect();
        let road = RoadProfile::from_samples(spacing, left, right).unwrap();
        for distance in [3.0, 10.0, 17.3] {
            let zr = road_heights(&ctx, &road, distance);
            for i in 0..4 {
                let x = distance + ctx.corner_x[i];
                let (track, exact) = if i == 0 || i == 2 {
                    (Track::Left, 0.01 * x)
                } else {
                    (Track::Right, 0.05 - 0.02 * x)
                };
                assert_eq!(
                    zr[i],
                    road.height(track, x),
                    "corner {i} at distance {distance}: want the {track:?} track at {x} m exactly"
                );
                assert!(
                    (zr[i] - exact).abs() <= 1e-12,
                    "corner {i} at distance {distance}: {} vs ramp {exact} (tol 1e-12 m)",
                    zr[i]
                );
            }
        }
    }

    #[test]
    fn corner_kinematics_follow_heave_pitch_and_roll() {
        let ctx = context();
        let v = &ctx.vehicle;
        let (lf, lr) = (v.cg_to_front, v.cg_to_rear);
        let (wf, wr) = (v.track_front, v.track_rear);
        // Pure heave: every corner moves with z_s.
        let mut x = [0.0; N_STATE];
        x[ZS] = 0.03;
        x[ZS_DOT] = -0.2;
        for i in 0..4 {
            let (z, zd) = corner_kinematics(&ctx, &x, i);
            assert!(
                (z - 0.03).abs() <= 1e-15 && (zd + 0.2).abs() <= 1e-15,
                "heave, corner {i}: ({z}, {zd}) vs (0.03, -0.2) (tol 1e-15)"
            );
        }
        // Pure pitch, positive = nose down: Z_front = −l_f θ, Z_rear = +l_r θ
        // (docs/model.md §1), and the rates alike.
        let mut x = [0.0; N_STATE];
        x[THETA] = 0.02;
        x[THETA_DOT] = 0.5;
        let want = [-lf, -lf, lr, lr];
        for i in 0..4 {
            let (z, zd) = corner_kinematics(&ctx, &x, i);
            assert!(
                (z - want[i] * 0.02).abs() <= 1e-15 && (zd - want[i] * 0.5).abs() <= 1e-15,
                "pitch, corner {i}: ({z}, {zd}) vs ({}, {}) (tol 1e-15)",
                want[i] * 0.02,
                want[i] * 0.5
            );
        }
        assert!(
            corner_kinematics(&ctx, &x, 0).0 < 0.0 && corner_kinematics(&ctx, &x, 2).0 > 0.0,
            "positive pitch must lower the front and raise the rear"
        );
        // Pure roll, positive = left side up: Z = ±(w/2) φ.
        let mut x = [0.0; N_STATE];
        x[PHI] = 0.01;
        x[PHI_DOT] = -0.3;
        let want = [0.5 * wf, -0.5 * wf, 0.5 * wr, -0.5 * wr];
        for i in 0..4 {
            let (z, zd) = corner_kinematics(&ctx, &x, i);
            assert!(
                (z - want[i] * 0.01).abs() <= 1e-15 && (zd + want[i] * 0.3).abs() <= 1e-15,
                "roll, corner {i}: ({z}, {zd}) vs ({}, {}) (tol 1e-15)",
                want[i] * 0.01,
                -want[i] * 0.3
            );
        }
    }

    #[test]
    fn geometric_load_transfer_solves_the_planar_load_loop() {
        let ctx = context();
        assert!(ctx.has_geometric_transfer(), "on by default");
        let (p, q) = (Vec4(ctx.load_transfer_x), Vec4(ctx.load_transfer_y));
        let m = ctx.vehicle.total_mass;
        // Braking in a left turn: forces per unit load, body frame.
        let base = Vec4(ctx.static_load) + Vec4([150.0, -80.0, 40.0, -20.0]);
        let unit_x = Vec4([-0.8, -0.7, -0.6, -0.5]);
        let unit_y = Vec4([0.3, 0.4, 0.2, 0.35]);
        let geo = geometric_load_transfer(&ctx, base, unit_x, unit_y);
        // P ⊥ Q (front/rear against left/right), so the accelerations the
        // transfer was built from are its projections.
        assert!((p * q).sum().abs() <= 1e-9, "P·Q = {}", (p * q).sum());
        let ax = (geo * p).sum() / (p * p).sum();
        let ay = (geo * q).sum() / (q * q).sum();
        let rebuilt = p * ax + q * ay;
        for i in 0..4 {
            assert!(
                (geo[i] - rebuilt[i]).abs() <= 1e-9,
                "corner {i}: transfer {} is not P a_x + Q a_y = {} (tol 1e-9 N)",
                geo[i],
                rebuilt[i]
            );
        }
        // The loads F_z = base + ΔF_geo give the accelerations back:
        // m_t a = Σ F_z u.
        let fz = base + geo;
        let (rx, ry) = ((fz * unit_x).sum() / m, (fz * unit_y).sum() / m);
        assert!(
            (ax - rx).abs() <= 1e-12 * rx.abs() && (ay - ry).abs() <= 1e-12 * ry.abs(),
            "a = ({ax}, {ay}) vs Σ F_z u / m_t = ({rx}, {ry}) (rel tol 1e-12)"
        );
        assert!(ax < 0.0 && ay > 0.0, "braking left turn: a = ({ax}, {ay})");
        // Braking loads the front, the left turn the right side; nothing is
        // created: Σ ΔF_geo = 0.
        assert!(
            geo.sum().abs() <= 1e-9,
            "Σ ΔF_geo = {} (tol 1e-9 N)",
            geo.sum()
        );
        assert!(
            geo[0] + geo[1] > 0.0 && geo[1] + geo[3] > geo[0] + geo[2],
            "transfer {geo:?}: front and right should gain load"
        );

        // Switched off: no transfer at all, whatever the forces.
        let mut off = ctx.clone();
        off.load_transfer_x = [0.0; 4];
        off.load_transfer_y = [0.0; 4];
        assert!(!off.has_geometric_transfer());
        let none = geometric_load_transfer(&off, base, unit_x, unit_y);
        assert_eq!(none, Vec4::splat(0.0), "zero coefficients: zero transfer");
        let mut cfg = Config::default();
        cfg.vehicle.geometric_load_transfer = false;
        let ctx_off = ModelContext::new(&cfg);
        assert_eq!(ctx_off.load_transfer_x, [0.0; 4]);
        assert_eq!(ctx_off.load_transfer_y, [0.0; 4]);
    }

    #[test]
    fn initial_state_rolls_straight_at_the_configured_speed() {
        let mut cfg = Config::default();
        cfg.maneuver.speed = 17.5;
        let ctx = ModelContext::new(&cfg);
        let init = InitialState {
            heave_m: 0.02,
            pitch_rad: -0.01,
            roll_rad: 0.005,
            wheel_m: [0.001, -0.002, 0.003, -0.004],
        };
        let x = initial_state(&ctx, &init);
        let omega = 17.5 / cfg.vehicle.wheel_radius;
        let mut want = [0.0; N_STATE];
        want[U] = 17.5;
        want[S] = cfg.vehicle.cg_to_rear;
        want[ZS] = 0.02;
        want[THETA] = -0.01;
        want[PHI] = 0.005;
        for i in 0..4 {
            want[ZU + i] = init.wheel_m[i];
            want[OMEGA + i] = omega;
        }
        // Everything else (v, r, rates, wheel velocities, network states) is 0.
        for k in 0..N_STATE {
            assert_eq!(x[k], want[k], "state {k}: exact");
        }
        assert!(
            (x[OMEGA] * cfg.vehicle.wheel_radius - 17.5).abs() <= 1e-12,
            "wheels roll freely: ω R = u (tol 1e-12 m/s)"
        );
    }
}
