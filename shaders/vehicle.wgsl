// isdlab GPU engine: the 14-DOF vehicle of MODEL.md integrated in f32, one
// invocation per lane. Every function mirrors the Rust reference
// (src/engine/dynamics.rs, src/engine/cpu.rs, src/engine/exponential.rs,
// src/model/tire.rs, src/model/maneuver.rs, src/model/road.rs) and carries
// the same name, so the two can be read side by side.
//
// The host prepends the layout constants (src/engine/gpu_layout.rs):
// N_STATE, S_* state indices, C_* model constants, NT_* network fields,
// L_* lane fields and R_* record fields.

struct Chunk {
    first_step: u32,
    n_steps: u32,
    total_steps: u32,
    lane_count: u32,
    trace_every: u32,
    trace_rows: u32,
    lanes_per_row: u32,
    pad: u32,
}

@group(0) @binding(0) var<uniform> chunk: Chunk;
@group(0) @binding(1) var<storage, read> ctx: array<f32>;
@group(0) @binding(2) var<storage, read> lanes: array<u32>;
@group(0) @binding(3) var<storage, read> road: array<f32>;
@group(0) @binding(4) var<storage, read_write> records: array<f32>;
@group(0) @binding(5) var<storage, read_write> trace: array<f32>;

const GRAVITY: f32 = 9.81;

// A float field of the lane buffer (stored as its bits).
fn lf(i: u32) -> f32 {
    return bitcast<f32>(lanes[i]);
}

// tanh that stays finite for large |x| (a naive (e^2x − 1)/(e^2x + 1)
// overflows in f32); same values as Rust's f64::tanh to f32 rounding.
fn tanh_stable(x: f32) -> f32 {
    let e = exp(-2.0 * abs(x));
    return sign(x) * (1.0 - e) / (1.0 + e);
}

// ---------------------------------------------------------------- manoeuvre

struct DriverInput {
    steer: f32,
    brake_front: f32,
    brake_rear: f32,
}

fn ramp(t: f32, t0: f32, width: f32) -> f32 {
    if (t < t0) {
        return 0.0;
    }
    if (width <= 0.0 || t >= t0 + width) {
        return 1.0;
    }
    return (t - t0) / width;
}

// kinds: 0 step-steer-brake, 1 fishhook-brake, 2 straight, 3 brake-to-stop, 4 step-steer
fn steer_angle(t: f32) -> f32 {
    let kind = u32(ctx[C_MAN_KIND]);
    let amp = ctx[C_MAN_STEER];
    let t0 = ctx[C_MAN_START];
    if (kind == 0u || kind == 4u) {
        return amp * ramp(t, t0, ctx[C_MAN_STEER_RAMP]);
    }
    if (kind == 1u) {
        let rate = ctx[C_MAN_STEER_RATE];
        let a = abs(amp);
        let sgn = sign(amp);
        let t_up = a / rate;
        let t1 = t0 + t_up;
        let t2 = t1 + ctx[C_MAN_HOLD1];
        let t3 = t2 + 2.0 * t_up;
        let t4 = t3 + ctx[C_MAN_HOLD2];
        let t5 = t4 + t_up;
        var mag = 0.0;
        if (t < t0) {
            mag = 0.0;
        } else if (t < t1) {
            mag = rate * (t - t0);
        } else if (t < t2) {
            mag = a;
        } else if (t < t3) {
            mag = a - rate * (t - t2);
        } else if (t < t4) {
            mag = -a;
        } else if (t < t5) {
            mag = -a + rate * (t - t4);
        } else {
            mag = 0.0;
        }
        return sgn * mag;
    }
    return 0.0;
}

fn driver_input(t: f32) -> DriverInput {
    let kind = u32(ctx[C_MAN_KIND]);
    var brake = 0.0;
    if (kind == 0u || kind == 1u || kind == 3u) {
        brake = ramp(t, ctx[C_MAN_START], ctx[C_MAN_BRAKE_RAMP]);
    }
    return DriverInput(steer_angle(t), brake * ctx[C_MAN_BRAKE_FRONT], brake * ctx[C_MAN_BRAKE_REAR]);
}

// --------------------------------------------------------------------- tire

fn magic_formula(x: f32, b: f32, c: f32, d: f32, e: f32) -> f32 {
    let bx = b * x;
    return d * sin(c * atan(bx - e * (bx - atan(bx))));
}

// One Magic Formula curve of the constants block at `base` (b, c, e, mu).
fn mf_eval(base: u32, x: f32, fz: f32) -> f32 {
    return magic_formula(x, ctx[base], ctx[base + 1u], ctx[base + 3u] * fz, ctx[base + 2u]);
}

struct Slip {
    kappa: f32,
    alpha: f32,
    v_ref: f32,
}

fn tire_slip(vx_wheel: f32, vy_wheel: f32, omega: f32, radius: f32) -> Slip {
    let v_ref = max(abs(vx_wheel), ctx[C_TIRE_LOW_SPEED]);
    return Slip((radius * omega - vx_wheel) / v_ref, atan(vy_wheel / v_ref), v_ref);
}

fn combined_slip_weights(kappa: f32, alpha: f32) -> vec2<f32> {
    let lambda = -kappa;
    let tan_alpha = tan(alpha);
    let sigma = sqrt(lambda * lambda + tan_alpha * tan_alpha);
    if (sigma > 0.0) {
        return vec2<f32>(abs(lambda) / sigma, abs(tan_alpha) / sigma);
    }
    return vec2<f32>(1.0, 1.0);
}

struct TireForces {
    fx: f32,
    fy: f32,
    mz: f32,
}

fn tire_forces(fz_in: f32, kappa: f32, alpha: f32) -> TireForces {
    let fz = max(fz_in, 0.0);
    let fx0 = mf_eval(C_TIRE_FX, kappa, fz);
    let fy0 = -mf_eval(C_TIRE_FY, alpha, fz);
    let mz0 = mf_eval(C_TIRE_MZ, alpha, fz);
    let w = combined_slip_weights(kappa, alpha);
    return TireForces(w.x * fx0, w.y * fy0, w.y * mz0);
}

fn tire_longitudinal_force(fz: f32, kappa: f32, alpha: f32) -> f32 {
    let w = combined_slip_weights(kappa, alpha);
    return w.x * mf_eval(C_TIRE_FX, kappa, max(fz, 0.0));
}

fn tire_longitudinal_slope(fz: f32, kappa: f32, alpha: f32) -> f32 {
    let step = 1e-3;
    return (tire_longitudinal_force(fz, kappa + step, alpha) - tire_longitudinal_force(fz, kappa - step, alpha)) / (2.0 * step);
}

// --------------------------------------------------------------------- road

// Height of track 0 (left) or 1 (right) at distance x (m): linear
// interpolation, 0 before the start, the last sample beyond the end.
fn road_height(lb: u32, track: u32, x: f32) -> f32 {
    let len = lanes[lb + L_ROAD_LEN];
    let base = lanes[lb + L_ROAD_OFFSET] + track * len;
    if (len == 0u || !(x >= 0.0)) {
        return 0.0;
    }
    let last = len - 1u;
    let t = x / ctx[C_ROAD_SPACING];
    if (t >= f32(last)) {
        return road[base + last];
    }
    let i = u32(t);
    let f = t - f32(i);
    return road[base + i] + f * (road[base + i + 1u] - road[base + i]);
}

// ---------------------------------------------------------------- network

fn net_base(lb: u32, corner: u32) -> u32 {
    return lb + L_NETS + select(NT_STRIDE, 0u, corner < 2u);
}

fn net_order(lb: u32, corner: u32) -> u32 {
    return u32(lf(net_base(lb, corner) + NT_ORDER));
}

fn network_force(lb: u32, corner: u32, x: ptr<function, array<f32, N_STATE>>, strut_velocity: f32, strut_displacement: f32) -> f32 {
    let nb = net_base(lb, corner);
    var f = lf(nb + NT_DAMPING) * strut_velocity + lf(nb + NT_STIFFNESS) * strut_displacement;
    let n = u32(lf(nb + NT_ORDER));
    let o = S_NET + corner * NET_MAX;
    // Constant trip counts (guarded by the order) so that the compiler
    // unrolls these loops: some drivers (llvmpipe) cap the number of
    // dynamic loop iterations an invocation may run.
    for (var j = 0u; j < NET_MAX; j++) {
        if (j < n) {
            f += lf(nb + NT_OUTPUT + j) * (*x)[o + j];
        }
    }
    return f;
}

// out[net] = e^{A h/2} base[net] + (h/2) φ1(A h/2) b · input
fn network_stage(lb: u32, corner: u32, base: ptr<function, array<f32, N_STATE>>, out: ptr<function, array<f32, N_STATE>>, input: f32) {
    let nb = net_base(lb, corner);
    let n = u32(lf(nb + NT_ORDER));
    let o = S_NET + corner * NET_MAX;
    for (var r = 0u; r < NET_MAX; r++) {
        if (r < n) {
            var acc = lf(nb + NT_P_HALF_B + r) * input;
            for (var c = 0u; c < NET_MAX; c++) {
                if (c < n) {
                    acc += lf(nb + NT_EXP_HALF + r * NET_MAX + c) * (*base)[o + c];
                }
            }
            (*out)[o + r] = acc;
        }
    }
}

// out[net] = e^{A h} x[net] + h [w1 b v1 + w2 b (v2 + v3) + w4 b v4]
fn network_advance(lb: u32, corner: u32, x: ptr<function, array<f32, N_STATE>>, out: ptr<function, array<f32, N_STATE>>, v: vec4<f32>) {
    let nb = net_base(lb, corner);
    let n = u32(lf(nb + NT_ORDER));
    let o = S_NET + corner * NET_MAX;
    for (var r = 0u; r < NET_MAX; r++) {
        if (r < n) {
            var acc = lf(nb + NT_W1_B + r) * v.x + lf(nb + NT_W2_B + r) * (v.y + v.z) + lf(nb + NT_W4_B + r) * v.w;
            for (var c = 0u; c < NET_MAX; c++) {
                if (c < n) {
                    acc += lf(nb + NT_EXP_FULL + r * NET_MAX + c) * (*x)[o + c];
                }
            }
            (*out)[o + r] = acc;
        }
    }
}

// ------------------------------------------------------------------ vehicle

struct Evaluation {
    deriv: array<f32, N_DERIV>,
    strut_velocity: array<f32, 4>,
    heave_acc: f32,
    pitch_acc: f32,
    roll_acc: f32,
    ltr: f32,
    sws_fl: f32,
    tire_dynamic_fl: f32,
    tire_load: array<f32, 4>,
    kappa: array<f32, 4>,
    alpha: array<f32, 4>,
    slip_speed: array<f32, 4>,
    brake_front: f32,
    brake_rear: f32,
}

// Corner height Z = z_s − x_i θ + y_i φ and its rate.
fn corner_kinematics(x: ptr<function, array<f32, N_STATE>>, i: u32) -> vec2<f32> {
    let arm_pitch = -ctx[C_CORNER_X + i];
    let arm_roll = ctx[C_CORNER_Y + i];
    let z = (*x)[S_ZS] + arm_pitch * (*x)[S_THETA] + arm_roll * (*x)[S_PHI];
    let zd = (*x)[S_ZS_DOT] + arm_pitch * (*x)[S_THETA_DOT] + arm_roll * (*x)[S_PHI_DOT];
    return vec2<f32>(z, zd);
}

fn suspension_forces(lb: u32, x: ptr<function, array<f32, N_STATE>>, dx: array<f32, 4>, dv: array<f32, 4>) -> array<f32, 4> {
    var f: array<f32, 4>;
    for (var i = 0u; i < 4u; i++) {
        f[i] = network_force(lb, i, x, dv[i], dx[i]);
    }
    let tf = ctx[C_TRACK_FRONT];
    let tr = ctx[C_TRACK_REAR];
    let bar_f = ctx[C_ROLL_STIFFNESS_FRONT] / (tf * tf) * (dx[0] - dx[1]);
    let bar_r = ctx[C_ROLL_STIFFNESS_REAR] / (tr * tr) * (dx[2] - dx[3]);
    f[0] += bar_f;
    f[1] -= bar_f;
    f[2] += bar_r;
    f[3] -= bar_r;
    return f;
}

fn tire_vertical_force(road_h: f32, wheel_h: f32, i: u32) -> f32 {
    return max(ctx[C_TIRE_STIFFNESS] * (road_h - wheel_h), -ctx[C_STATIC_LOAD + i]);
}

fn solve3(m: array<array<f32, 3>, 3>, rhs: vec3<f32>) -> vec3<f32> {
    let l00 = sqrt(m[0][0]);
    let l10 = m[1][0] / l00;
    let l20 = m[2][0] / l00;
    let l11 = sqrt(m[1][1] - l10 * l10);
    let l21 = (m[2][1] - l20 * l10) / l11;
    let l22 = sqrt(m[2][2] - l20 * l20 - l21 * l21);
    let y0 = rhs.x / l00;
    let y1 = (rhs.y - l10 * y0) / l11;
    let y2 = (rhs.z - l20 * y0 - l21 * y1) / l22;
    let q2 = y2 / l22;
    let q1 = (y1 - l21 * q2) / l11;
    let q0 = (y0 - l10 * q1 - l20 * q2) / l00;
    return vec3<f32>(q0, q1, q2);
}

struct BodyAccelerations {
    qdd: vec3<f32>,
    zudd: array<f32, 4>,
}

fn body_accelerations(lb: u32, x: ptr<function, array<f32, N_STATE>>, f0: array<f32, 4>, ft: array<f32, 4>, ax: f32, ay: f32) -> BodyAccelerations {
    var m: array<array<f32, 3>, 3>;
    m[0][0] = ctx[C_SPRUNG_MASS];
    m[1][1] = ctx[C_PITCH_INERTIA];
    m[2][2] = ctx[C_ROLL_INERTIA];
    let ms_g_h1 = ctx[C_SPRUNG_MASS] * GRAVITY * ctx[C_H1];
    var q = vec3<f32>(
        0.0,
        -ctx[C_TOTAL_MASS] * ax * ctx[C_H3] + ms_g_h1 * sin((*x)[S_THETA]),
        ctx[C_TOTAL_MASS] * ay * ctx[C_H2] + ms_g_h1 * sin((*x)[S_PHI]),
    );
    for (var i = 0u; i < 4u; i++) {
        let e = lf(net_base(lb, i) + NT_INERTANCE);
        let mu_mass = ctx[C_UNSPRUNG_MASS + i];
        let mu = e * mu_mass / (mu_mass + e);
        let ftil = (mu_mass * f0[i] + e * ft[i]) / (mu_mass + e);
        var j = array<f32, 3>(1.0, -ctx[C_CORNER_X + i], ctx[C_CORNER_Y + i]);
        q += vec3<f32>(j[0], j[1], j[2]) * ftil;
        for (var r = 0u; r < 3u; r++) {
            for (var c = 0u; c < 3u; c++) {
                m[r][c] += mu * j[r] * j[c];
            }
        }
    }
    let qdd = solve3(m, q);
    var zudd: array<f32, 4>;
    for (var i = 0u; i < 4u; i++) {
        let e = lf(net_base(lb, i) + NT_INERTANCE);
        let mu_mass = ctx[C_UNSPRUNG_MASS + i];
        let zcdd = qdd.x - ctx[C_CORNER_X + i] * qdd.y + ctx[C_CORNER_Y + i] * qdd.z;
        zudd[i] = (ft[i] - f0[i] + e * zcdd) / (mu_mass + e);
    }
    return BodyAccelerations(qdd, zudd);
}

fn derivatives(lb: u32, t: f32, x: ptr<function, array<f32, N_STATE>>) -> Evaluation {
    var ev: Evaluation;
    let input = driver_input(t);
    let sin_d = sin(input.steer);
    let cos_d = cos(input.steer);
    let u = (*x)[S_U];
    let vl = (*x)[S_V];
    let r = (*x)[S_R];

    var dx: array<f32, 4>;
    var dv: array<f32, 4>;
    for (var i = 0u; i < 4u; i++) {
        let zc = corner_kinematics(x, i);
        dx[i] = (*x)[S_ZU + i] - zc.x;
        dv[i] = (*x)[S_ZU_DOT + i] - zc.y;
    }
    let f0 = suspension_forces(lb, x, dx, dv);

    var ft: array<f32, 4>;
    var fx_body = 0.0;
    var fy_body = 0.0;
    var yaw_moment = 0.0;
    let radius = ctx[C_WHEEL_RADIUS];
    for (var i = 0u; i < 4u; i++) {
        let front = i < 2u;
        let track = i % 2u;
        let zr = road_height(lb, track, (*x)[S_S] + ctx[C_CORNER_X + i]);
        ft[i] = tire_vertical_force(zr, (*x)[S_ZU + i], i);
        let fz = ctx[C_STATIC_LOAD + i] + ft[i];
        let vx = u - r * ctx[C_CORNER_Y + i];
        let vy = vl + r * ctx[C_CORNER_X + i];
        let sd = select(0.0, sin_d, front);
        let cd = select(1.0, cos_d, front);
        let vxw = vx * cd + vy * sd;
        let vyw = -vx * sd + vy * cd;
        let omega = (*x)[S_OMEGA + i];
        let slip = tire_slip(vxw, vyw, omega, radius);
        let tf = tire_forces(fz, slip.kappa, slip.alpha);
        let fxb = tf.fx * cd - tf.fy * sd;
        let fyb = tf.fx * sd + tf.fy * cd;
        fx_body += fxb;
        fy_body += fyb;
        yaw_moment += ctx[C_CORNER_X + i] * fyb - ctx[C_CORNER_Y + i] * fxb + tf.mz;
        let tb_mag = select(input.brake_rear, input.brake_front, front);
        let tb = tb_mag * tanh_stable(omega / ctx[C_BRAKE_SPIN_THRESHOLD]);
        ev.deriv[S_OMEGA + i] = (-tf.fx * radius - tb) / ctx[C_WHEEL_INERTIA];
        ev.tire_load[i] = fz;
        ev.kappa[i] = slip.kappa;
        ev.alpha[i] = slip.alpha;
        ev.slip_speed[i] = slip.v_ref;
    }
    let ax = fx_body / ctx[C_TOTAL_MASS];
    let ay = fy_body / ctx[C_TOTAL_MASS];
    ev.deriv[S_U] = ax + vl * r;
    ev.deriv[S_V] = ay - u * r;
    ev.deriv[S_R] = yaw_moment / ctx[C_YAW_INERTIA];
    ev.deriv[S_S] = u;

    let b = body_accelerations(lb, x, f0, ft, ax, ay);
    ev.deriv[S_ZS] = (*x)[S_ZS_DOT];
    ev.deriv[S_THETA] = (*x)[S_THETA_DOT];
    ev.deriv[S_PHI] = (*x)[S_PHI_DOT];
    ev.deriv[S_ZS_DOT] = b.qdd.x;
    ev.deriv[S_THETA_DOT] = b.qdd.y;
    ev.deriv[S_PHI_DOT] = b.qdd.z;
    for (var i = 0u; i < 4u; i++) {
        ev.deriv[S_ZU + i] = (*x)[S_ZU_DOT + i];
        ev.deriv[S_ZU_DOT + i] = b.zudd[i];
        ev.strut_velocity[i] = dv[i];
    }
    let total_load = ev.tire_load[0] + ev.tire_load[1] + ev.tire_load[2] + ev.tire_load[3];
    if (total_load > 0.0) {
        ev.ltr = (ev.tire_load[1] + ev.tire_load[3] - ev.tire_load[0] - ev.tire_load[2]) / total_load;
    } else {
        ev.ltr = 0.0;
    }
    ev.heave_acc = b.qdd.x;
    ev.pitch_acc = b.qdd.y;
    ev.roll_acc = b.qdd.z;
    ev.sws_fl = -dx[0];
    ev.tire_dynamic_fl = ft[0];
    ev.brake_front = input.brake_front;
    ev.brake_rear = input.brake_rear;
    return ev;
}

fn wheel_spin_rates(x: ptr<function, array<f32, N_STATE>>, ev: ptr<function, Evaluation>) -> array<f32, 4> {
    var rates: array<f32, 4>;
    let radius = ctx[C_WHEEL_RADIUS];
    let eps = ctx[C_BRAKE_SPIN_THRESHOLD];
    for (var i = 0u; i < 4u; i++) {
        let slope = tire_longitudinal_slope((*ev).tire_load[i], (*ev).kappa[i], (*ev).alpha[i]);
        let tire_part = -radius * slope * radius / (*ev).slip_speed[i];
        let tb_mag = select((*ev).brake_rear, (*ev).brake_front, i < 2u);
        let th = tanh_stable((*x)[S_OMEGA + i] / eps);
        let brake_part = -tb_mag * (1.0 - th * th) / eps;
        rates[i] = min((tire_part + brake_part) / ctx[C_WHEEL_INERTIA], 0.0);
    }
    return rates;
}

// ------------------------------------------------------------ exponential

fn phi123(z: f32) -> vec3<f32> {
    if (abs(z) < 0.5) {
        var p1 = 0.0;
        var p2 = 0.0;
        var p3 = 0.0;
        var zj = 1.0;
        var f1 = 1.0;
        var f2 = 0.5;
        var f3 = 1.0 / 6.0;
        for (var j = 0u; j < 14u; j++) {
            p1 += zj * f1;
            p2 += zj * f2;
            p3 += zj * f3;
            zj *= z;
            let jf = f32(j);
            f1 /= jf + 2.0;
            f2 /= jf + 3.0;
            f3 /= jf + 4.0;
        }
        return vec3<f32>(p1, p2, p3);
    }
    let ez = exp(z);
    return vec3<f32>((ez - 1.0) / z, (ez - 1.0 - z) / (z * z), (ez - 1.0 - z - 0.5 * z * z) / (z * z * z));
}

struct ScalarEtd {
    exp_half: f32,
    exp_full: f32,
    // e^{z} − 1, accurate for small z (= z φ1(z)).
    exp_full_m1: f32,
    p_half: f32,
    w1: f32,
    w2: f32,
    w4: f32,
}

fn scalar_etd(lambda: f32, h: f32) -> ScalarEtd {
    let z = lambda * h;
    let ph = phi123(0.5 * z);
    let p = phi123(z);
    return ScalarEtd(
        exp(0.5 * z),
        exp(z),
        z * p.x,
        0.5 * h * ph.x,
        h * (p.x - 3.0 * p.y + 4.0 * p.z),
        h * (2.0 * p.y - 4.0 * p.z),
        h * (-p.y + 4.0 * p.z),
    );
}

// ------------------------------------------------------------- integrator

fn is_diverged(x: ptr<function, array<f32, N_STATE>>) -> bool {
    for (var k = 0u; k < N_STATE; k++) {
        let v = (*x)[k];
        // NaN fails every comparison; ±inf exceeds the bound.
        if (!(abs(v) <= 3.0e38)) {
            return true;
        }
    }
    var wheels_out = false;
    for (var i = 0u; i < 4u; i++) {
        wheels_out = wheels_out || abs((*x)[S_ZU + i]) > 2.0;
    }
    return abs((*x)[S_PHI]) > 1.0 || abs((*x)[S_THETA]) > 1.0 || abs((*x)[S_ZS]) > 2.0 || wheels_out
        || abs((*x)[S_U]) > 200.0 || abs((*x)[S_V]) > 200.0;
}

fn n_wheel(ev: ptr<function, Evaluation>, st: ptr<function, array<f32, N_STATE>>, lam: f32, i: u32) -> f32 {
    return (*ev).deriv[S_OMEGA + i] - lam * (*st)[S_OMEGA + i];
}

// Compensated update x + delta: `comp` keeps the low-order part lost by
// rounding and feeds it into the next update (Kahan).
// `t * one` with a run-time 1.0 keeps a reassociating compiler from
// simplifying (x + y) − x to y, which would discard the compensation.
fn compensated_add(x: f32, delta: f32, comp: ptr<function, f32>) -> f32 {
    let y = delta + *comp;
    let t = x + y;
    *comp = y - (t * ctx[C_ONE] - x);
    return t;
}

// One ETDRK4 step from x at t; k1 is the evaluation at (t, x). Writes the
// new state into `next`; `comp` holds the compensations of the explicitly
// integrated states (f32 only; the f64 reference needs none).
fn step(lb: u32, t: f32, h: f32, x: ptr<function, array<f32, N_STATE>>, k1: ptr<function, Evaluation>, next: ptr<function, array<f32, N_STATE>>, comp: ptr<function, array<f32, N_DERIV>>) {
    let lam = wheel_spin_rates(x, k1);
    var w: array<ScalarEtd, 4>;
    for (var i = 0u; i < 4u; i++) {
        w[i] = scalar_etd(lam[i], h);
    }

    var a = *x;
    for (var k = 0u; k < N_MECH; k++) {
        a[k] = (*x)[k] + 0.5 * h * (*k1).deriv[k];
    }
    for (var i = 0u; i < 4u; i++) {
        a[S_OMEGA + i] = w[i].exp_half * (*x)[S_OMEGA + i] + w[i].p_half * n_wheel(k1, x, lam[i], i);
        network_stage(lb, i, x, &a, (*k1).strut_velocity[i]);
    }
    var k2 = derivatives(lb, t + 0.5 * h, &a);

    var b = *x;
    for (var k = 0u; k < N_MECH; k++) {
        b[k] = (*x)[k] + 0.5 * h * k2.deriv[k];
    }
    for (var i = 0u; i < 4u; i++) {
        b[S_OMEGA + i] = w[i].exp_half * (*x)[S_OMEGA + i] + w[i].p_half * n_wheel(&k2, &a, lam[i], i);
        network_stage(lb, i, x, &b, k2.strut_velocity[i]);
    }
    var k3 = derivatives(lb, t + 0.5 * h, &b);

    var c = *x;
    for (var k = 0u; k < N_MECH; k++) {
        c[k] = (*x)[k] + h * k3.deriv[k];
    }
    for (var i = 0u; i < 4u; i++) {
        let n1 = n_wheel(k1, x, lam[i], i);
        let n3 = n_wheel(&k3, &b, lam[i], i);
        c[S_OMEGA + i] = w[i].exp_half * a[S_OMEGA + i] + w[i].p_half * (2.0 * n3 - n1);
        network_stage(lb, i, &a, &c, 2.0 * k3.strut_velocity[i] - (*k1).strut_velocity[i]);
    }
    var k4 = derivatives(lb, t + h, &c);

    *next = *x;
    for (var k = 0u; k < N_MECH; k++) {
        let delta = h / 6.0 * ((*k1).deriv[k] + 2.0 * k2.deriv[k] + 2.0 * k3.deriv[k] + k4.deriv[k]);
        var ck = (*comp)[k];
        (*next)[k] = compensated_add((*x)[k], delta, &ck);
        (*comp)[k] = ck;
    }
    for (var i = 0u; i < 4u; i++) {
        let n1 = n_wheel(k1, x, lam[i], i);
        let n2 = n_wheel(&k2, &a, lam[i], i);
        let n3 = n_wheel(&k3, &b, lam[i], i);
        let n4 = n_wheel(&k4, &c, lam[i], i);
        // e^{λh} ω + ... written as ω + [(e^{λh} − 1) ω + ...] for the compensated sum.
        let delta = w[i].exp_full_m1 * (*x)[S_OMEGA + i] + w[i].w1 * n1 + w[i].w2 * (n2 + n3) + w[i].w4 * n4;
        var cw = (*comp)[S_OMEGA + i];
        (*next)[S_OMEGA + i] = compensated_add((*x)[S_OMEGA + i], delta, &cw);
        (*comp)[S_OMEGA + i] = cw;
        let v = vec4<f32>((*k1).strut_velocity[i], k2.strut_velocity[i], k3.strut_velocity[i], k4.strut_velocity[i]);
        network_advance(lb, i, x, next, v);
    }
}

// --------------------------------------------------------------- metrics

// Compensated (Kahan) accumulation of v into records[rb + SUMS + k].
fn kahan_add(rb: u32, k: u32, v: f32) {
    let s = records[rb + R_SUMS + k];
    let y = v - records[rb + R_COMPS + k];
    let t = s + y;
    records[rb + R_COMPS + k] = (t * ctx[C_ONE] - s) - y;
    records[rb + R_SUMS + k] = t;
}

fn accumulate_metrics(rb: u32, ev: ptr<function, Evaluation>, roll_angle: f32) {
    kahan_add(rb, 0u, (*ev).heave_acc * (*ev).heave_acc);
    kahan_add(rb, 1u, (*ev).roll_acc * (*ev).roll_acc);
    kahan_add(rb, 2u, (*ev).pitch_acc * (*ev).pitch_acc);
    kahan_add(rb, 3u, (*ev).sws_fl * (*ev).sws_fl);
    let dtl_kn = (*ev).tire_dynamic_fl * 1e-3;
    kahan_add(rb, 4u, dtl_kn * dtl_kn);
    records[rb + R_PEAKS] = max(records[rb + R_PEAKS], abs((*ev).ltr));
    records[rb + R_PEAKS + 1u] = max(records[rb + R_PEAKS + 1u], abs(roll_angle));
    records[rb + R_PEAKS + 2u] = max(records[rb + R_PEAKS + 2u], abs((*ev).roll_acc));
    records[rb + R_SAMPLES] += 1.0;
}

fn record_trace(lb: u32, k: u32, x: ptr<function, array<f32, N_STATE>>) {
    let slot = lanes[lb + L_TRACE_SLOT];
    if (slot == NO_TRACE || chunk.trace_every == 0u) {
        return;
    }
    var row = 0u;
    if (k == chunk.total_steps) {
        row = chunk.trace_rows - 1u;
    } else if (k % chunk.trace_every == 0u) {
        row = k / chunk.trace_every;
    } else {
        return;
    }
    let base = (slot * chunk.trace_rows + row) * N_STATE;
    for (var j = 0u; j < N_STATE; j++) {
        trace[base + j] = (*x)[j];
    }
}

// ----------------------------------------------------------------- kernel

// Advances every lane by up to `chunk.n_steps` steps from `chunk.first_step`.
// The per-lane record keeps the state between submissions.
@compute @workgroup_size(WORKGROUP_SIZE)
fn integrate(@builtin(global_invocation_id) gid: vec3<u32>) {
    let lane = gid.x + gid.y * chunk.lanes_per_row;
    if (lane >= chunk.lane_count) {
        return;
    }
    let rb = lane * R_STRIDE;
    if (records[rb + R_DIVERGED] != 0.0) {
        return;
    }
    let lb = lane * L_STRIDE;
    let h = ctx[C_DT];
    var x: array<f32, N_STATE>;
    for (var j = 0u; j < N_STATE; j++) {
        x[j] = records[rb + R_X + j];
    }
    var comp: array<f32, N_DERIV>;
    for (var j = 0u; j < N_DERIV; j++) {
        comp[j] = records[rb + R_COMP_X + j];
    }
    let last = min(chunk.first_step + chunk.n_steps, chunk.total_steps + 1u);
    for (var k = chunk.first_step; k < last; k++) {
        let t = f32(k) * h;
        var ev = derivatives(lb, t, &x);
        accumulate_metrics(rb, &ev, x[S_PHI]);
        record_trace(lb, k, &x);
        if (k == chunk.total_steps) {
            break;
        }
        var next: array<f32, N_STATE>;
        var comp_next = comp;
        step(lb, t, h, &x, &ev, &next, &comp_next);
        if (is_diverged(&next)) {
            records[rb + R_DIVERGED] = 1.0;
            records[rb + R_DIVERGED_STEP] = f32(k + 1u);
            break;
        }
        x = next;
        comp = comp_next;
    }
    for (var j = 0u; j < N_STATE; j++) {
        records[rb + R_X + j] = x[j];
    }
    for (var j = 0u; j < N_DERIV; j++) {
        records[rb + R_COMP_X + j] = comp[j];
    }
}
