//! The 14-DOF vehicle's right-hand side (MODEL.md §1–3), in f64: the CPU
//! reference that every other backend mirrors function for function.
//!
//! Forces: `F_i` is the total suspension force on the body at corner i
//! (network + anti-roll bar), positive up. A parallel inerter across the
//! strut (inertance e_i) couples body and wheel accelerations; it is kept in
//! the mass matrix: eliminating each wheel's acceleration leaves a 3×3
//! symmetric positive-definite system for heave, pitch and roll
//! ([`body_accelerations`]). Nothing is differentiated numerically.

use crate::config::Config;
use crate::engine::lane::LaneModel;
use crate::engine::state::*;
use crate::model::maneuver::{DriverInput, ManeuverSpec};
use crate::model::road::{RoadProfile, Track};
use crate::model::tire::{tire_forces, tire_slip, TireParams};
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
        }
    }

    /// Road length needed to cover the run with margin, m.
    pub fn required_road_length(&self) -> f64 {
        self.start_distance
            + self.vehicle.cg_to_front
            + self.maneuver.speed * self.maneuver.duration()
            + 20.0
    }
}

/// Everything the right-hand side computes at one state: derivatives and
/// the signals the metrics and the time series use.
#[derive(Clone, Copy, Debug, Default)]
pub struct Evaluation {
    /// Time derivatives of the mechanical and wheel-spin states.
    pub deriv: [f64; N_DERIV],
    /// Strut relative velocity Δv_i = ż_u,i − Ż_s,i (m/s): the networks' input.
    pub strut_velocity: [f64; 4],
    pub signals: Signals,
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
    /// Dynamic tire force F_t,i, N; vertical tire load F_z,i, N.
    pub tire_dynamic: [f64; 4],
    pub tire_load: [f64; 4],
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
pub fn corner_kinematics(ctx: &ModelContext, x: &State, i: usize) -> (f64, f64) {
    let arm_pitch = -ctx.corner_x[i];
    let arm_roll = ctx.corner_y[i];
    let z = x[ZS] + arm_pitch * x[THETA] + arm_roll * x[PHI];
    let zd = x[ZS_DOT] + arm_pitch * x[THETA_DOT] + arm_roll * x[PHI_DOT];
    (z, zd)
}

/// Suspension forces on the body without the inerter-across part:
/// network `d Δv + k0 Δx + cᵀ x` plus the anti-roll bars.
#[inline]
pub fn suspension_forces(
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

/// Dynamic tire force `k_t (z_r − z_u)`, limited below by −F_z0 (the tire
/// leaves the road and cannot pull).
#[inline]
pub fn tire_vertical_force(
    ctx: &ModelContext,
    road_height: f64,
    wheel_height: f64,
    i: usize,
) -> f64 {
    (ctx.vehicle.tire_stiffness * (road_height - wheel_height)).max(-ctx.static_load[i])
}

/// Solves the symmetric positive-definite 3×3 system `m q = rhs` by Cholesky.
#[inline]
pub fn solve3(m: &[[f64; 3]; 3], rhs: &[f64; 3]) -> [f64; 3] {
    let l00 = m[0][0].sqrt();
    let l10 = m[1][0] / l00;
    let l20 = m[2][0] / l00;
    let l11 = (m[1][1] - l10 * l10).sqrt();
    let l21 = (m[2][1] - l20 * l10) / l11;
    let l22 = (m[2][2] - l20 * l20 - l21 * l21).sqrt();
    let y0 = rhs[0] / l00;
    let y1 = (rhs[1] - l10 * y0) / l11;
    let y2 = (rhs[2] - l20 * y0 - l21 * y1) / l22;
    let q2 = y2 / l22;
    let q1 = (y1 - l21 * q2) / l11;
    let q0 = (y0 - l10 * q1 - l20 * q2) / l00;
    [q0, q1, q2]
}

/// Heave, pitch and roll accelerations with the inerters across the struts
/// in the mass matrix, and each wheel's vertical acceleration.
///
/// With `F_i = F0_i + e_i (z̈_u,i − Z̈_s,i)` and `m_u z̈_u = F_t − F_i`:
/// `F_i = F̃_i − μ_i Z̈_s,i`, `F̃_i = (m_u F0_i + e_i F_t,i)/(m_u + e_i)`,
/// `μ_i = e_i m_u/(m_u + e_i)`, and
/// `(diag(m_s, I_y, I_x) + Σ μ_i J_i J_iᵀ) q̈ = Q + Σ J_i F̃_i`
/// with `J_i = (1, −x_i, y_i)` and q = (z_s, θ, φ).
#[inline]
pub fn body_accelerations(
    ctx: &ModelContext,
    lane: &LaneModel,
    x: &State,
    f0: &[f64; 4],
    ft: &[f64; 4],
    ax: f64,
    ay: f64,
) -> ([f64; 3], [f64; 4], [f64; 4]) {
    let v = &ctx.vehicle;
    let mut m = [[0.0; 3]; 3];
    m[0][0] = v.sprung_mass;
    m[1][1] = v.pitch_inertia;
    m[2][2] = v.roll_inertia;
    let mut q = [
        0.0,
        -v.total_mass * ax * v.h3 + v.sprung_mass * GRAVITY * v.h1 * x[THETA].sin(),
        v.total_mass * ay * v.h2 + v.sprung_mass * GRAVITY * v.h1 * x[PHI].sin(),
    ];
    let mut ftil = [0.0; 4];
    for i in 0..4 {
        let e = lane.corners[i].inertance;
        let mu_mass = ctx.unsprung_mass[i];
        let mu = e * mu_mass / (mu_mass + e);
        ftil[i] = (mu_mass * f0[i] + e * ft[i]) / (mu_mass + e);
        let j = [1.0, -ctx.corner_x[i], ctx.corner_y[i]];
        for r in 0..3 {
            q[r] += j[r] * ftil[i];
            for c in 0..3 {
                m[r][c] += mu * j[r] * j[c];
            }
        }
    }
    let qdd = solve3(&m, &q);
    let mut zudd = [0.0; 4];
    let mut force = [0.0; 4];
    for i in 0..4 {
        let e = lane.corners[i].inertance;
        let mu_mass = ctx.unsprung_mass[i];
        let zcdd = qdd[0] - ctx.corner_x[i] * qdd[1] + ctx.corner_y[i] * qdd[2];
        zudd[i] = (ft[i] - f0[i] + e * zcdd) / (mu_mass + e);
        force[i] = f0[i] + e * (zudd[i] - zcdd);
    }
    (qdd, zudd, force)
}

/// The full right-hand side at time `t`.
pub fn derivatives(
    ctx: &ModelContext,
    lane: &LaneModel,
    road: &RoadProfile,
    t: f64,
    x: &State,
) -> Evaluation {
    let v = &ctx.vehicle;
    let input = ctx.maneuver.input(t);
    let (sin_d, cos_d) = input.steer.sin_cos();
    let (u, vl, r) = (x[U], x[V], x[R]);

    let mut dx = [0.0; 4];
    let mut dv = [0.0; 4];
    let mut sws = [0.0; 4];
    for i in 0..4 {
        let (zc, zcd) = corner_kinematics(ctx, x, i);
        dx[i] = x[ZU + i] - zc;
        dv[i] = x[ZU_DOT + i] - zcd;
        sws[i] = -dx[i];
    }
    let f0 = suspension_forces(ctx, lane, x, &dx, &dv);

    let mut s = Signals {
        input,
        sws,
        ..Default::default()
    };
    let mut fx_body = 0.0;
    let mut fy_body = 0.0;
    let mut yaw_moment = 0.0;
    let mut deriv = [0.0; N_DERIV];
    for i in 0..4 {
        let front = i < 2;
        let track = if i % 2 == 0 {
            Track::Left
        } else {
            Track::Right
        };
        // Road height under the wheel at its own path position.
        let zr = road.height(track, x[S] + ctx.corner_x[i]);
        let ft = tire_vertical_force(ctx, zr, x[ZU + i], i);
        let fz = ctx.static_load[i] + ft;
        // Wheel-centre velocity, body frame, then wheel frame.
        let vx = u - r * ctx.corner_y[i];
        let vy = vl + r * ctx.corner_x[i];
        let (sd, cd) = if front { (sin_d, cos_d) } else { (0.0, 1.0) };
        let vxw = vx * cd + vy * sd;
        let vyw = -vx * sd + vy * cd;
        let omega = x[OMEGA + i];
        let slip = tire_slip(&ctx.tire, vxw, vyw, omega, v.wheel_radius);
        let tf = tire_forces(&ctx.tire, fz, slip.kappa, slip.alpha);
        let fxb = tf.fx * cd - tf.fy * sd;
        let fyb = tf.fx * sd + tf.fy * cd;
        fx_body += fxb;
        fy_body += fyb;
        yaw_moment += ctx.corner_x[i] * fyb - ctx.corner_y[i] * fxb + tf.mz;
        // Wheel spin: the brake opposes rotation and fades to zero at
        // standstill, so it never reverses the wheel.
        let tb_mag = if front {
            input.brake_front
        } else {
            input.brake_rear
        };
        let tb = tb_mag * (omega / v.brake_spin_threshold).tanh();
        deriv[OMEGA + i] = (-tf.fx * v.wheel_radius - tb) / v.wheel_inertia;

        s.road_height[i] = zr;
        s.tire_dynamic[i] = ft;
        s.tire_load[i] = fz;
        s.kappa[i] = slip.kappa;
        s.alpha[i] = slip.alpha;
        s.slip_speed[i] = slip.v_ref;
        s.fx[i] = tf.fx;
        s.fy[i] = tf.fy;
        s.mz[i] = tf.mz;
        s.brake_torque[i] = tb;
    }
    let ax = fx_body / v.total_mass;
    let ay = fy_body / v.total_mass;
    deriv[U] = ax + vl * r;
    deriv[V] = ay - u * r;
    deriv[R] = yaw_moment / v.yaw_inertia;
    deriv[S] = u;

    let (qdd, zudd, force) = body_accelerations(ctx, lane, x, &f0, &s.tire_dynamic, ax, ay);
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
    Evaluation {
        deriv,
        strut_velocity: dv,
        signals: s,
    }
}

/// Stiffness of each wheel's spin, `λ_i = ∂ω̇_i/∂ω_i` (1/s, ≤ 0), from the
/// tire's local slip slope and the brake's fade-out slope, at an evaluated
/// state. The integrator treats ω_i's dynamics exponentially with this rate.
pub fn wheel_spin_rates(ctx: &ModelContext, x: &State, s: &Signals) -> [f64; 4] {
    let v = &ctx.vehicle;
    let mut rates = [0.0; 4];
    for i in 0..4 {
        let slope = crate::model::tire::tire_longitudinal_slope(
            &ctx.tire,
            s.tire_load[i],
            s.kappa[i],
            s.alpha[i],
        );
        // dκ/dω = R_w / v_ref
        let tire_part = -v.wheel_radius * slope * v.wheel_radius / s.slip_speed[i];
        let tb_mag = if i < 2 {
            s.input.brake_front
        } else {
            s.input.brake_rear
        };
        let th = (x[OMEGA + i] / v.brake_spin_threshold).tanh();
        let brake_part = -tb_mag * (1.0 - th * th) / v.brake_spin_threshold;
        rates[i] = ((tire_part + brake_part) / v.wheel_inertia).min(0.0);
    }
    rates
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
