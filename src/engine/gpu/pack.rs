//! Packing for the kernel: the model-constants uniform, one lane's words,
//! a road's texels; and the decoding of a lane's record into its metrics.
//! Every offset comes from [`super::layout`].

use crate::config::Config;
use crate::engine::batch::LaneResult;
use crate::engine::comfort::SeatWeightings;
use crate::engine::dynamics::ModelContext;
use crate::engine::lane::{CornerNetwork, LaneModel};
use crate::engine::metrics::{finish_sums, Metrics, FINAL_STATES};
use crate::engine::state::NET_MAX;
use crate::model::road::RoadProfile;

use super::layout::{
    lane as lix, maneuver_code, net as nix, record as rix, ModelUniform, SeatCoefficients,
    ROAD_TEXTURE_WIDTH,
};

/// The network order a lane's pipeline needs: the larger of its axles'.
pub(super) fn model_order(m: &LaneModel) -> usize {
    m.corners.iter().map(|c| c.order).max().unwrap_or(0)
}

/// Metrics of one lane from its record (samples `dt` s apart; `k`: the
/// comfort k-factors).
pub(super) fn decode_record(r: &[f32], dt: f64, k: &[f64; 6]) -> LaneResult {
    if r[rix::DIVERGED] != 0.0 {
        return LaneResult {
            metrics: Metrics::nan(),
            diverged: true,
            diverged_at_s: Some(r[rix::DIVERGED_STEP] as f64 * dt),
        };
    }
    let sums = std::array::from_fn(|j| r[rix::SUMS + j] as f64);
    LaneResult {
        metrics: Metrics::from_parts(
            finish_sums(sums, r[rix::SAMPLES] as f64, dt),
            std::array::from_fn(|j| r[rix::PEAKS + j] as f64),
            FINAL_STATES.map(|i| r[rix::X + i] as f64),
            k,
        ),
        diverged: false,
        diverged_at_s: None,
    }
}

/// A road as the kernel reads it: per station (left, right, next left −
/// left, next right − right), the differences taken in f64 (0 at the last
/// station, beyond which the height stays), in whole rows of
/// [`ROAD_TEXTURE_WIDTH`] stations (zero-padded).
pub(crate) fn pack_road(r: &RoadProfile) -> Vec<f32> {
    let (left, right) = (r.left(), r.right());
    let n = left.len();
    let width = ROAD_TEXTURE_WIDTH as usize;
    let mut out = Vec::with_capacity(4 * n.div_ceil(width).max(1) * width);
    for i in 0..n {
        let j = (i + 1).min(n - 1);
        out.extend([
            left[i] as f32,
            right[i] as f32,
            (left[j] - left[i]) as f32,
            (right[j] - right[i]) as f32,
        ]);
    }
    out.resize(4 * n.div_ceil(width).max(1) * width, 0.0);
    out
}

/// The model-constants uniform of a run.
pub(crate) fn pack_model(ctx: &ModelContext, cfg: &Config) -> ModelUniform {
    let v = &ctx.vehicle;
    let t = &ctx.tire;
    let m = &ctx.maneuver;
    let f4 = |a: [f64; 4]| a.map(|x| x as f32);
    ModelUniform {
        corner_x: f4(ctx.corner_x),
        corner_y: f4(ctx.corner_y),
        static_load: f4(ctx.static_load),
        brake_torque: f4([
            m.brake_front_nm,
            m.brake_front_nm,
            m.brake_rear_nm,
            m.brake_rear_nm,
        ]),
        dt: cfg.integrator.dt as f32,
        total_mass: v.total_mass as f32,
        inv_total_mass: (1.0 / v.total_mass) as f32,
        inv_yaw_inertia: (1.0 / v.yaw_inertia) as f32,
        inv_wheel_inertia: (1.0 / v.wheel_inertia) as f32,
        inv_brake_spin_threshold: (1.0 / v.brake_spin_threshold) as f32,
        sprung_mass: v.sprung_mass as f32,
        h1: v.h1 as f32,
        h2: v.h2 as f32,
        h3: v.h3 as f32,
        yaw_inertia: v.yaw_inertia as f32,
        wheel_inertia: v.wheel_inertia as f32,
        wheel_radius: v.wheel_radius as f32,
        tire_stiffness: v.tire_stiffness as f32,
        bar_rate_front: (v.roll_stiffness_front / (v.track_front * v.track_front)) as f32,
        bar_rate_rear: (v.roll_stiffness_rear / (v.track_rear * v.track_rear)) as f32,
        brake_spin_threshold: v.brake_spin_threshold as f32,
        fx_b: t.fx.b as f32,
        fx_c: t.fx.c as f32,
        fx_e: t.fx.e as f32,
        fx_mu: t.fx.mu as f32,
        fy_b: t.fy.b as f32,
        fy_c: t.fy.c as f32,
        fy_e: t.fy.e as f32,
        fy_mu: t.fy.mu as f32,
        mz_b: t.mz.b as f32,
        mz_c: t.mz.c as f32,
        mz_e: t.mz.e as f32,
        mz_mu: t.mz.mu as f32,
        tire_low_speed: t.low_speed as f32,
        maneuver: maneuver_code(m.kind),
        maneuver_start: m.start_s as f32,
        steer: m.steer_deg.to_radians() as f32,
        steer_ramp: m.steer_ramp_s as f32,
        steer_rate: m.steer_rate_deg_s.to_radians() as f32,
        fishhook_hold1: m.fishhook_hold1_s as f32,
        fishhook_hold2: m.fishhook_hold2_s as f32,
        brake_ramp: m.brake_ramp_s as f32,
        road_spacing: cfg.road.spacing_m as f32,
        inv_road_spacing: (1.0 / cfg.road.spacing_m) as f32,
        one: 1.0,
        load_transfer_x: f4(ctx.load_transfer_x),
        load_transfer_y: f4(ctx.load_transfer_y),
        geometric_transfer: ctx.has_geometric_transfer() as u32,
        road_time_frame: (ctx.road_frame == crate::model::road::RoadFrame::Time) as u32,
        road_start: ctx.start_distance as f32,
        road_speed: m.speed as f32,
        seat: [
            ctx.seat[0] as f32,
            ctx.seat[1] as f32,
            ctx.seat[2] as f32,
            super::seat::running_rms_shape(cfg.integrator.dt),
        ],
        comfort: seat_coefficients(cfg.integrator.dt),
        ..Default::default()
    }
}

/// The seat filters' coefficients for steps of `dt`, four to a vec4.
fn seat_coefficients(dt: f64) -> SeatCoefficients {
    let c = SeatWeightings::for_step(dt).kernel_coefficients();
    std::array::from_fn(|v| std::array::from_fn(|k| c[4 * v + k] as f32))
}

fn pack_network(n: &CornerNetwork, out: &mut [u32]) {
    let f = |v: f64| (v as f32).to_bits();
    out[nix::ORDER] = f(n.order as f64);
    out[nix::INERTANCE] = f(n.inertance);
    out[nix::DAMPING] = f(n.damping);
    out[nix::STIFFNESS] = f(n.stiffness);
    for r in 0..NET_MAX {
        out[nix::OUTPUT + r] = f(n.output[r]);
        out[nix::P_HALF_B + r] = f(n.p_half_b[r]);
        out[nix::W1_B + r] = f(n.w1_b[r]);
        out[nix::W2_B + r] = f(n.w2_b[r]);
        out[nix::W4_B + r] = f(n.w4_b[r]);
        for c in 0..NET_MAX {
            out[nix::EXP_FULL + r * NET_MAX + c] = f(n.exp_full[r][c]);
            out[nix::EXP_HALF + r * NET_MAX + c] = f(n.exp_half[r][c]);
        }
    }
}

/// One lane's packed words for a pipeline of network order `order`.
pub(super) fn pack_lane(
    model: &LaneModel,
    order: usize,
    road_offset: u32,
    road_len: u32,
    trace_slot: u32,
    out: &mut [u32],
) {
    let f = |v: f64| (v as f32).to_bits();
    out[lix::ROAD_OFFSET] = road_offset;
    out[lix::ROAD_LEN] = road_len;
    out[lix::TRACE_SLOT] = trace_slot;
    out[lix::ORDER] = order as u32;
    let b = &model.body;
    for r in 0..3 {
        for c in 0..3 {
            out[lix::MASS_INVERSE + 3 * r + c] = f(b.mass_inverse[r][c]);
        }
    }
    for (k, corner) in [0usize, 2].into_iter().enumerate() {
        out[lix::STRUT_SHARE + k] = f(b.strut_share[corner]);
        out[lix::TIRE_SHARE + k] = f(b.tire_share[corner]);
        out[lix::WHEEL_MASS_INVERSE + k] = f(b.wheel_mass_inverse[corner]);
    }
    pack_network(
        &model.corners[0],
        &mut out[lix::NETS..lix::NETS + nix::STRIDE],
    );
    pack_network(
        &model.corners[2],
        &mut out[lix::NETS + nix::STRIDE..lix::NETS + 2 * nix::STRIDE],
    );
}
