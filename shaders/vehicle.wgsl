// isdlab GPU engine: the 14-DOF vehicle of the model integrated in f32, one
// invocation per lane. Every function mirrors the Rust reference
// (src/engine/dynamics.rs, src/engine/cpu.rs, src/engine/exponential.rs,
// src/model/tire.rs, src/model/maneuver.rs, src/model/road.rs) and carries
// the same name, so the two can be read side by side. Where the Rust loops
// over the four corners, the shader computes one vec4<f32> (fl, fr, rl, rr).
//
// Shape, for speed on every adapter (lavapipe runs 8 invocations per AVX2
// instruction and turns private arrays indexed at run time into scatter and
// gather; a real GPU spills them to memory):
// * every state and constant is a named scalar or vector, never an array
//   indexed at run time;
// * the pipeline is specialised per network order (the host appends that
//   order's network code, NET_ORDER), so network products are straight-line,
//   and per tracing (TRACING): untraced pipelines carry no trace code, since
//   a store the lanes skip still costs a masked store per lane on lavapipe;
// * per-lane constants (networks, the inerters' mass matrix) are folded on
//   the host and loaded once per submission; metrics accumulate in
//   registers and are written once per submission;
// * the only loop is the step loop, far below llvmpipe's cap on loop
//   iterations, and the kernel counts the samples it really took.
//
// The host prepends the layout (src/engine/gpu/layout.rs): constants, the
// ModelUniform and ChunkUniform structs, the bindings, TRACING and
// WORKGROUP_SIZE; and appends the network code of the pipeline's order.

// The bindings (chunk, model, lanes, road, records, trace) are declared in
// the prelude, from the binding table of src/engine/gpu/layout.rs.

// This lane's constants, loaded once per submission (load_lane).
var<private> lane_road_offset: u32;
var<private> lane_road_len: u32;
var<private> lane_trace_slot: u32;
// The inerters' body coupling (src/engine/lane.rs, BodyCoupling).
var<private> mass_inverse: mat3x3<f32>;
var<private> strut_share: vec4<f32>;
var<private> tire_share: vec4<f32>;
var<private> wheel_mass_inverse: vec4<f32>;

// A float word of the lane buffer (stored as its bits).
fn lf(i: u32) -> f32 {
    return bitcast<f32>(lanes[i]);
}

// An axle pair (front at i, rear at i + stride) as the four corners.
fn axle_pair(i: u32, stride: u32) -> vec4<f32> {
    let f = lf(i);
    let r = lf(i + stride);
    return vec4<f32>(f, f, r, r);
}

fn load_lane(lb: u32) {
    lane_road_offset = lanes[lb + L_ROAD_OFFSET];
    lane_road_len = lanes[lb + L_ROAD_LEN];
    lane_trace_slot = lanes[lb + L_TRACE_SLOT];
    let m = lb + L_MASS_INVERSE;
    mass_inverse = mat3x3<f32>(
        vec3<f32>(lf(m), lf(m + 3u), lf(m + 6u)),
        vec3<f32>(lf(m + 1u), lf(m + 4u), lf(m + 7u)),
        vec3<f32>(lf(m + 2u), lf(m + 5u), lf(m + 8u)),
    );
    strut_share = axle_pair(lb + L_STRUT_SHARE, 1u);
    tire_share = axle_pair(lb + L_TIRE_SHARE, 1u);
    wheel_mass_inverse = axle_pair(lb + L_WHEEL_MASS_INVERSE, 1u);
    load_network(lb);
}

fn sum4(v: vec4<f32>) -> f32 {
    return v.x + v.y + v.z + v.w;
}

// Finite by the exponent bits, which no compiler may assume away (WGSL lets
// it assume that comparisons never meet NaN or infinity).
fn all_finite4(v: vec4<f32>) -> bool {
    let e = bitcast<vec4<u32>>(v) & vec4<u32>(0x7f800000u);
    return all(e != vec4<u32>(0x7f800000u));
}

fn all_finite3(v: vec3<f32>) -> bool {
    let e = bitcast<vec3<u32>>(v) & vec3<u32>(0x7f800000u);
    return all(e != vec3<u32>(0x7f800000u));
}

// tanh that stays finite for large |x| (a naive (e^2x − 1)/(e^2x + 1)
// overflows in f32). |x| is capped at 10, where tanh is already 1 in f32,
// so that e^{−2|x|} never turns subnormal (subnormals cost a microcode
// assist per operation on x86 CPUs, i.e. on lavapipe).
fn tanh_stable(x: vec4<f32>) -> vec4<f32> {
    let e = exp(-2.0 * min(abs(x), vec4<f32>(10.0)));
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

// t is the same for every lane of a dispatch, so these branches are uniform.
fn steer_angle(t: f32) -> f32 {
    let kind = model.maneuver;
    let amp = model.steer;
    let t0 = model.maneuver_start;
    if (kind == MANEUVER_STEP_STEER_BRAKE || kind == MANEUVER_STEP_STEER) {
        return amp * ramp(t, t0, model.steer_ramp);
    }
    if (kind == MANEUVER_FISHHOOK_BRAKE) {
        let rate = model.steer_rate;
        let a = abs(amp);
        let sgn = sign(amp);
        let t_up = a / rate;
        let t1 = t0 + t_up;
        let t2 = t1 + model.fishhook_hold1;
        let t3 = t2 + 2.0 * t_up;
        let t4 = t3 + model.fishhook_hold2;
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
    let kind = model.maneuver;
    var brake = 0.0;
    if (kind == MANEUVER_STEP_STEER_BRAKE || kind == MANEUVER_FISHHOOK_BRAKE || kind == MANEUVER_BRAKE_TO_STOP) {
        brake = ramp(t, model.maneuver_start, model.brake_ramp);
    }
    return DriverInput(steer_angle(t), brake * model.brake_torque.x, brake * model.brake_torque.z);
}

// --------------------------------------------------------------------- tire

// atan of known accuracy on every adapter, mirroring
// src/model/elementary.rs in f32 (the WGSL built-in promises 4096 ulp; on
// lavapipe it costs the GPU–CPU agreement a factor of ten): reduction to
// [0, 1] by atan x = π/2 − atan(1/x), then an odd minimax polynomial of
// degree 17 in Horner form; relative error ≤ 1.7e-7.
//
// Subnormal floats cost a microcode assist per operation on x86 CPUs (and
// so on lavapipe), and a tire rolling without slip feeds atan and sin
// arguments of 1e-13 and less, whose cubes are subnormal (this alone made
// straight driving three times as slow). Below 1e-5, where atan x and
// sin x round to x and cos x to 1 in f32, the square is flushed to 0 and
// the built-ins are fed a harmless 1.
fn atan_f32(x: vec4<f32>) -> vec4<f32> {
    let a = abs(x);
    let big = a > vec4<f32>(1.0);
    let u = min(a, vec4<f32>(1.0)) / max(a, vec4<f32>(1.0));
    let small = u < vec4<f32>(1e-5);
    let us = select(u, vec4<f32>(0.0), small);
    let s = us * us;
    var p = 2.95445486e-03 * s - 1.65580809e-02;
    p = p * s + 4.36340049e-02;
    p = p * s - 7.60018304e-02;
    p = p * s + 1.06959172e-01;
    p = p * s - 1.42211244e-01;
    p = p * s + 1.99954212e-01;
    p = p * s - 3.33332509e-01;
    let r = u + u * (s * p);
    return sign(x) * select(r, 1.5707963 - r, big);
}

fn sin_small_safe(x: vec4<f32>) -> vec4<f32> {
    let small = abs(x) < vec4<f32>(1e-5);
    return select(sin(select(x, vec4<f32>(1.0), small)), x, small);
}

// sin x for |x| ≤ 3π/2, the Magic Formula's range (|C atan ψ| < C π/2 and
// C ≤ 3): one reflection sin x = sin(±π − x) into [−π/2, π/2], then the
// Taylor polynomial to x¹¹ (error < 6e-9 there) in Horner form.
fn sin_mf(x: vec4<f32>) -> vec4<f32> {
    let r = select(x, sign(x) * 3.14159265 - x, abs(x) > vec4<f32>(1.5707963));
    let z = select(r * r, vec4<f32>(0.0), abs(r) < vec4<f32>(1e-5));
    let p = -1.6666667e-1 + z * (8.3333333e-3 + z * (-1.9841270e-4 + z * (2.7557319e-6 + z * -2.5052108e-8)));
    return r + r * (z * p);
}

fn cos_small_safe(x: vec4<f32>) -> vec4<f32> {
    let small = abs(x) < vec4<f32>(1e-5);
    return select(cos(select(x, vec4<f32>(1.0), small)), vec4<f32>(1.0), small);
}

fn magic_formula(x: vec4<f32>, b: f32, c: f32, d: vec4<f32>, e: f32) -> vec4<f32> {
    let bx = b * x;
    return d * sin_mf(c * atan_f32(bx - e * (bx - atan_f32(bx))));
}

struct MagicFormulaSlope {
    value: vec4<f32>,
    slope: vec4<f32>,
}

fn magic_formula_with_slope(x: vec4<f32>, b: f32, c: f32, d: vec4<f32>, e: f32) -> MagicFormulaSlope {
    let bx = b * x;
    let psi = bx - e * (bx - atan_f32(bx));
    let arg = c * atan_f32(psi);
    let dpsi = b * ((1.0 - e) + e / (1.0 + bx * bx));
    return MagicFormulaSlope(d * sin_small_safe(arg), d * c * cos_small_safe(arg) * dpsi / (1.0 + psi * psi));
}

struct Slip {
    kappa: vec4<f32>,
    alpha: vec4<f32>,
    tan_alpha: vec4<f32>,
    v_ref: vec4<f32>,
}

fn tire_slip(vx_wheel: vec4<f32>, vy_wheel: vec4<f32>, omega: vec4<f32>, radius: f32) -> Slip {
    let v_ref = max(abs(vx_wheel), vec4<f32>(model.tire_low_speed));
    // One reciprocal for both slips (a division costs several products).
    let inv_v_ref = 1.0 / v_ref;
    let tan_alpha = vy_wheel * inv_v_ref;
    return Slip((radius * omega - vx_wheel) * inv_v_ref, atan_f32(tan_alpha), tan_alpha, v_ref);
}

struct SlipWeights {
    x: vec4<f32>,
    y: vec4<f32>,
}

fn combined_slip_weights(kappa: vec4<f32>, tan_alpha: vec4<f32>) -> SlipWeights {
    let lambda = -kappa;
    let sigma = sqrt(lambda * lambda + tan_alpha * tan_alpha);
    let some = sigma > vec4<f32>(0.0);
    let inv = 1.0 / select(vec4<f32>(1.0), sigma, some);
    return SlipWeights(select(vec4<f32>(1.0), abs(lambda) * inv, some), select(vec4<f32>(1.0), abs(tan_alpha) * inv, some));
}

struct TireForces {
    fx: vec4<f32>,
    fy: vec4<f32>,
    mz: vec4<f32>,
    // dF_x/dκ (tire_forces_with_slope only; 0 from tire_forces).
    fx_slope: vec4<f32>,
}

fn tire_forces(fz_in: vec4<f32>, slip: Slip) -> TireForces {
    let fz = max(fz_in, vec4<f32>(0.0));
    let fx0 = magic_formula(slip.kappa, model.fx_b, model.fx_c, model.fx_mu * fz, model.fx_e);
    return combined_forces(fz, slip, fx0);
}

fn tire_forces_with_slope(fz_in: vec4<f32>, slip: Slip) -> TireForces {
    let fz = max(fz_in, vec4<f32>(0.0));
    let fx0 = magic_formula_with_slope(slip.kappa, model.fx_b, model.fx_c, model.fx_mu * fz, model.fx_e);
    var f = combined_forces(fz, slip, fx0.value);
    let w = combined_slip_weights(slip.kappa, slip.tan_alpha);
    // dw_x/dκ = sign(κ) tan²α/σ³ = sign(κ) w_y²/σ (no tiny intermediates).
    let sigma = sqrt(slip.kappa * slip.kappa + slip.tan_alpha * slip.tan_alpha);
    let some = sigma > vec4<f32>(0.0);
    let dwx = select(vec4<f32>(0.0), sign(slip.kappa) * w.y * w.y / select(vec4<f32>(1.0), sigma, some), some);
    f.fx_slope = w.x * fx0.slope + fx0.value * dwx;
    return f;
}

// The combined-slip forces from the pure longitudinal force fx0 (the
// lateral force and aligning moment are evaluated here).
fn combined_forces(fz: vec4<f32>, slip: Slip, fx0: vec4<f32>) -> TireForces {
    let fy0 = -magic_formula(slip.alpha, model.fy_b, model.fy_c, model.fy_mu * fz, model.fy_e);
    let mz0 = magic_formula(slip.alpha, model.mz_b, model.mz_c, model.mz_mu * fz, model.mz_e);
    let w = combined_slip_weights(slip.kappa, slip.tan_alpha);
    return TireForces(w.x * fx0, w.y * fy0, w.y * mz0, vec4<f32>(0.0));
}

// --------------------------------------------------------------------- road

// Heights of the left and right tracks at distance x (m): linear
// interpolation, 0 before the start, the last sample beyond the end.
fn road_height(x: f32) -> vec2<f32> {
    let len = lane_road_len;
    let last = max(len, 1u) - 1u;
    let t = max(x, 0.0) * model.inv_road_spacing;
    let i = u32(min(t, f32(last)));
    let f = t - f32(i);
    let r = textureLoad(road, vec2<u32>(i % ROAD_TEXTURE_WIDTH, lane_road_offset + i / ROAD_TEXTURE_WIDTH), 0);
    let z = r.xy + f * r.zw;
    return select(vec2<f32>(0.0), z, x >= 0.0 && len > 0u);
}

// Heights under the four wheels at CG road coordinate `distance`.
fn road_heights(distance: f32) -> vec4<f32> {
    let front = road_height(distance + model.corner_x.x);
    let rear = road_height(distance + model.corner_x.z);
    return vec4<f32>(front, rear);
}

// ------------------------------------------------------------------ vehicle

// The state (layout of src/engine/state.rs, grouped): planar (u, v, r, s),
// body (z_s, θ, φ) and its rate, wheel heights and rates, wheel spins, and
// the networks' internal states.
struct State {
    planar: vec4<f32>,
    body: vec3<f32>,
    body_rate: vec3<f32>,
    wheel: vec4<f32>,
    wheel_rate: vec4<f32>,
    spin: vec4<f32>,
    net: NetState,
}

// Time derivatives of the explicitly integrated states (and their f32
// compensations, which have the same shape).
struct Rates {
    planar: vec4<f32>,
    body: vec3<f32>,
    body_rate: vec3<f32>,
    wheel: vec4<f32>,
    wheel_rate: vec4<f32>,
    spin: vec4<f32>,
}

struct Evaluation {
    rates: Rates,
    strut_velocity: vec4<f32>,
    // Signals (derivatives only; zero from stage_derivatives):
    fx_slope: vec4<f32>,
    slip_speed: vec4<f32>,
    brake_front: f32,
    brake_rear: f32,
    body_acc: vec3<f32>,
    ltr: f32,
    sws_fl: f32,
    tire_dynamic_fl: f32,
}

struct CornerMotion {
    height: vec4<f32>,
    rate: vec4<f32>,
}

// Corner heights Z = z_s − x_i θ + y_i φ and their rates.
fn corner_kinematics(x: State) -> CornerMotion {
    let z = x.body.x - model.corner_x * x.body.y + model.corner_y * x.body.z;
    let zd = x.body_rate.x - model.corner_x * x.body_rate.y + model.corner_y * x.body_rate.z;
    return CornerMotion(z, zd);
}

// Network forces plus the anti-roll bars.
fn suspension_forces(x: State, dx: vec4<f32>, dv: vec4<f32>) -> vec4<f32> {
    let bar_f = model.bar_rate_front * (dx.x - dx.y);
    let bar_r = model.bar_rate_rear * (dx.z - dx.w);
    return network_force(x.net, dv, dx) + vec4<f32>(bar_f, -bar_f, bar_r, -bar_r);
}

// Geometric load transfer P a_x + Q a_y for forces per unit load unit_x,
// unit_y and loads base + transfer: the 2×2 system of the planar equations
// (src/engine/dynamics.rs, geometric_load_transfer).
fn geometric_load_transfer(base: vec4<f32>, unit_x: vec4<f32>, unit_y: vec4<f32>) -> vec4<f32> {
    let p = model.load_transfer_x;
    let q = model.load_transfer_y;
    let m = model.total_mass;
    let a11 = m - dot(p, unit_x);
    let a12 = -dot(q, unit_x);
    let a21 = -dot(p, unit_y);
    let a22 = m - dot(q, unit_y);
    let b1 = dot(base, unit_x);
    let b2 = dot(base, unit_y);
    let inv_det = 1.0 / (a11 * a22 - a12 * a21);
    let ax = (b1 * a22 - a12 * b2) * inv_det;
    let ay = (a11 * b2 - a21 * b1) * inv_det;
    return p * ax + q * ay;
}

struct BodyAccelerations {
    qdd: vec3<f32>,
    zudd: vec4<f32>,
}

// sin_pitch_roll: (sin θ, sin φ).
fn body_accelerations(sin_pitch_roll: vec2<f32>, f0: vec4<f32>, ft: vec4<f32>, ax: f32, ay: f32) -> BodyAccelerations {
    let ms_g_h1 = model.sprung_mass * GRAVITY * model.h1;
    let ftil = strut_share * f0 + tire_share * ft;
    let q = vec3<f32>(
        sum4(ftil),
        -model.total_mass * ax * model.h3 + ms_g_h1 * sin_pitch_roll.x - dot(model.corner_x, ftil),
        model.total_mass * ay * model.h2 + ms_g_h1 * sin_pitch_roll.y + dot(model.corner_y, ftil),
    );
    let qdd = mass_inverse * q;
    let zcdd = qdd.x - model.corner_x * qdd.y + model.corner_y * qdd.z;
    return BodyAccelerations(qdd, wheel_mass_inverse * (ft - f0) + tire_share * zcdd);
}

// The right-hand side; with `with_signals` it also fills in the signals and
// tire slopes (they never change the derivatives). Called with a constant,
// so the compiler keeps only one variant at each call.
fn right_hand_side(t: f32, x: State, with_signals: bool) -> Evaluation {
    var ev: Evaluation;
    let input = driver_input(t);
    let sin_d = sin(input.steer);
    let cos_d = cos(input.steer);
    let u = x.planar.x;
    let vl = x.planar.y;
    let r = x.planar.z;

    let zc = corner_kinematics(x);
    let dx = x.wheel - zc.height;
    let dv = x.wheel_rate - zc.rate;
    let f0 = suspension_forces(x, dx, dv);

    var road_s = x.planar.w;
    if (model.road_time_frame != 0u) {
        road_s = model.road_start + model.road_speed * t;
    }
    let zr = road_heights(road_s);
    // Wheel-centre velocity, body frame, then wheel frame (front wheels steered).
    let vx = u - r * model.corner_y;
    let vy = vl + r * model.corner_x;
    let sd = vec4<f32>(sin_d, sin_d, 0.0, 0.0);
    let cd = vec4<f32>(cos_d, cos_d, 1.0, 1.0);
    let vxw = vx * cd + vy * sd;
    let vyw = -vx * sd + vy * cd;
    let radius = model.wheel_radius;
    let slip = tire_slip(vxw, vyw, x.spin, radius);
    // Forces per unit load (the Magic Formula is proportional to it).
    var unit: TireForces;
    if (with_signals) {
        unit = tire_forces_with_slope(vec4<f32>(1.0), slip);
    } else {
        unit = tire_forces(vec4<f32>(1.0), slip);
    }
    // Vertical loads: static, deflection and geometric transfer.
    let contact = model.tire_stiffness * (zr - x.wheel);
    var geo = vec4<f32>(0.0);
    if (model.geometric_transfer != 0u) {
        let unit_x = unit.fx * cd - unit.fy * sd;
        let unit_y = unit.fx * sd + unit.fy * cd;
        geo = geometric_load_transfer(max(model.static_load + contact, vec4<f32>(0.0)), unit_x, unit_y);
    }
    let ft = max(contact, -(model.static_load + geo));
    let fz = max(model.static_load + geo + ft, vec4<f32>(0.0));
    let tf = TireForces(unit.fx * fz, unit.fy * fz, unit.mz * fz, unit.fx_slope * fz);
    let fxb = tf.fx * cd - tf.fy * sd;
    let fyb = tf.fx * sd + tf.fy * cd;
    let yaw_moment = dot(model.corner_x, fyb) - dot(model.corner_y, fxb) + sum4(tf.mz);
    // Wheel spin: the brake opposes rotation and fades to zero at standstill.
    let tb_mag = vec4<f32>(input.brake_front, input.brake_front, input.brake_rear, input.brake_rear);
    let tb = tb_mag * tanh_stable(x.spin * model.inv_brake_spin_threshold);
    let spin_rate = (-tf.fx * radius - tb) * model.inv_wheel_inertia;

    let ax = sum4(fxb) * model.inv_total_mass;
    let ay = sum4(fyb) * model.inv_total_mass;
    let b = body_accelerations(sin(x.body.yz), f0, ft, ax, ay);
    ev.rates = Rates(
        vec4<f32>(ax + vl * r, ay - u * r, yaw_moment * model.inv_yaw_inertia, u),
        x.body_rate,
        b.qdd,
        x.wheel_rate,
        b.zudd,
        spin_rate,
    );
    ev.strut_velocity = dv;
    if (with_signals) {
        ev.fx_slope = tf.fx_slope;
        ev.slip_speed = slip.v_ref;
        ev.brake_front = input.brake_front;
        ev.brake_rear = input.brake_rear;
        ev.body_acc = b.qdd;
        let total_load = sum4(fz);
        if (total_load > 0.0) {
            ev.ltr = (fz.y + fz.w - fz.x - fz.z) / total_load;
        } else {
            ev.ltr = 0.0;
        }
        ev.sws_fl = -dx.x;
        ev.tire_dynamic_fl = fz.x - model.static_load.x;
    }
    return ev;
}

// The full right-hand side at time t, with every signal.
fn derivatives(t: f32, x: State) -> Evaluation {
    return right_hand_side(t, x, true);
}

// The right-hand side for the inner stages.
fn stage_derivatives(t: f32, x: State) -> Evaluation {
    return right_hand_side(t, x, false);
}

// Stiffness of each wheel's spin λ = ∂ω̇/∂ω (1/s, ≤ 0) at the start of a step.
fn wheel_spin_rates(x: State, ev: Evaluation) -> vec4<f32> {
    let radius = model.wheel_radius;
    let eps = model.brake_spin_threshold;
    let tire_part = -radius * ev.fx_slope * radius / ev.slip_speed;
    let tb_mag = vec4<f32>(ev.brake_front, ev.brake_front, ev.brake_rear, ev.brake_rear);
    let th = tanh_stable(x.spin / eps);
    let brake_part = -tb_mag * (1.0 - th * th) / eps;
    return min((tire_part + brake_part) / model.wheel_inertia, vec4<f32>(0.0));
}

// ------------------------------------------------------------ exponential

// c0 + c1 z + … + c8 z⁸ by Horner.
fn horner9(z: vec4<f32>, c0: f32, c1: f32, c2: f32, c3: f32, c4: f32, c5: f32, c6: f32, c7: f32, c8: f32) -> vec4<f32> {
    return c0 + z * (c1 + z * (c2 + z * (c3 + z * (c4 + z * (c5 + z * (c6 + z * (c7 + z * c8)))))));
}

// φ_k(z) = Σ_j z^j/(j+k)! for |z| < 0.5: nine terms (|z|⁹/10! < 6e-10).
fn phi1_series(z: vec4<f32>) -> vec4<f32> {
    return horner9(z, 1.000000000e+00, 5.000000000e-01, 1.666666667e-01, 4.166666667e-02, 8.333333333e-03, 1.388888889e-03, 1.984126984e-04, 2.480158730e-05, 2.755731922e-06);
}

fn phi2_series(z: vec4<f32>) -> vec4<f32> {
    return horner9(z, 5.000000000e-01, 1.666666667e-01, 4.166666667e-02, 8.333333333e-03, 1.388888889e-03, 1.984126984e-04, 2.480158730e-05, 2.755731922e-06, 2.755731922e-07);
}

fn phi3_series(z: vec4<f32>) -> vec4<f32> {
    return horner9(z, 1.666666667e-01, 4.166666667e-02, 8.333333333e-03, 1.388888889e-03, 1.984126984e-04, 2.480158730e-05, 2.755731922e-06, 2.755731922e-07, 2.505210839e-08);
}

struct ScalarEtd {
    exp_half: vec4<f32>,
    // e^{z} − 1, accurate for small z (= z φ1(z)).
    exp_full_m1: vec4<f32>,
    p_half: vec4<f32>,
    w1: vec4<f32>,
    w2: vec4<f32>,
    w4: vec4<f32>,
}

// Coefficients of the scalar ETDRK4 step for the four wheels' rates λ, from
// one exponential; series where |z| < 0.5, closed forms elsewhere.
fn scalar_etd(lambda: vec4<f32>, h: f32) -> ScalarEtd {
    let z = lambda * h;
    let e_half = exp(0.5 * z);
    let half_m1 = e_half - 1.0;
    let full_m1_closed = half_m1 * (2.0 + half_m1);
    let small = abs(z) < vec4<f32>(0.5);
    let zs = select(z, vec4<f32>(1.0), small);
    let p1h = select(half_m1 / (0.5 * zs), phi1_series(0.5 * z), small);
    let p1 = select(full_m1_closed / zs, phi1_series(z), small);
    let p2 = select((full_m1_closed - zs) / (zs * zs), phi2_series(z), small);
    let p3 = select((full_m1_closed - zs - 0.5 * zs * zs) / (zs * zs * zs), phi3_series(z), small);
    return ScalarEtd(
        e_half,
        select(full_m1_closed, z * p1, small),
        0.5 * h * p1h,
        h * (p1 - 3.0 * p2 + 4.0 * p3),
        h * (2.0 * p2 - 4.0 * p3),
        h * (-p2 + 4.0 * p3),
    );
}

// ------------------------------------------------------------- integrator

fn is_diverged(x: State) -> bool {
    let finite = all_finite4(x.planar) && all_finite3(x.body) && all_finite3(x.body_rate)
        && all_finite4(x.wheel) && all_finite4(x.wheel_rate) && all_finite4(x.spin) && network_is_finite(x.net);
    let outside = abs(x.body.z) > DIVERGED_ANGLE || abs(x.body.y) > DIVERGED_ANGLE || abs(x.body.x) > DIVERGED_HEIGHT
        || any(abs(x.wheel) > vec4<f32>(DIVERGED_HEIGHT))
        || abs(x.planar.x) > DIVERGED_SPEED || abs(x.planar.y) > DIVERGED_SPEED;
    return !finite || outside;
}

// The mechanical states advanced by h·rates (RK4 stages); spins and network
// states are set by the caller.
fn advance_mechanical(x: State, k: Rates, h: f32) -> State {
    var a = x;
    a.planar = x.planar + h * k.planar;
    a.body = x.body + h * k.body;
    a.body_rate = x.body_rate + h * k.body_rate;
    a.wheel = x.wheel + h * k.wheel;
    a.wheel_rate = x.wheel_rate + h * k.wheel_rate;
    return a;
}

// Compensated update x + delta: `comp` keeps the low-order part lost by
// rounding and feeds it into the next update (Kahan). `t * one` with a
// run-time 1.0 keeps a reassociating compiler from simplifying
// (x + y) − x to y, which would discard the compensation.
fn compensated_add4(x: vec4<f32>, delta: vec4<f32>, comp: ptr<function, vec4<f32>>) -> vec4<f32> {
    let y = delta + *comp;
    let t = x + y;
    *comp = y - (t * model.one - x);
    return t;
}

fn compensated_add3(x: vec3<f32>, delta: vec3<f32>, comp: ptr<function, vec3<f32>>) -> vec3<f32> {
    let y = delta + *comp;
    let t = x + y;
    *comp = y - (t * model.one - x);
    return t;
}

// One ETDRK4 step from x at t; k1 is the evaluation at (t, x). `comp` holds
// the compensations of the explicitly integrated states (f32 only; the f64
// reference needs none).
fn step(t: f32, h: f32, x: State, k1: Evaluation, comp: ptr<function, Rates>) -> State {
    let lam = wheel_spin_rates(x, k1);
    let w = scalar_etd(lam, h);
    // N(x) for the wheels: ω̇ − λ ω.
    let n1 = k1.rates.spin - lam * x.spin;

    var a = advance_mechanical(x, k1.rates, 0.5 * h);
    a.spin = w.exp_half * x.spin + w.p_half * n1;
    a.net = network_stage(x.net, k1.strut_velocity);
    let k2 = stage_derivatives(t + 0.5 * h, a);
    let n2 = k2.rates.spin - lam * a.spin;

    var b = advance_mechanical(x, k2.rates, 0.5 * h);
    b.spin = w.exp_half * x.spin + w.p_half * n2;
    b.net = network_stage(x.net, k2.strut_velocity);
    let k3 = stage_derivatives(t + 0.5 * h, b);
    let n3 = k3.rates.spin - lam * b.spin;

    var c = advance_mechanical(x, k3.rates, h);
    c.spin = w.exp_half * a.spin + w.p_half * (2.0 * n3 - n1);
    c.net = network_stage(a.net, 2.0 * k3.strut_velocity - k1.strut_velocity);
    let k4 = stage_derivatives(t + h, c);
    let n4 = k4.rates.spin - lam * c.spin;

    let s = h / 6.0;
    var next: State;
    var cp = (*comp).planar;
    next.planar = compensated_add4(x.planar, s * (k1.rates.planar + 2.0 * k2.rates.planar + 2.0 * k3.rates.planar + k4.rates.planar), &cp);
    var cb = (*comp).body;
    next.body = compensated_add3(x.body, s * (k1.rates.body + 2.0 * k2.rates.body + 2.0 * k3.rates.body + k4.rates.body), &cb);
    var cbr = (*comp).body_rate;
    next.body_rate = compensated_add3(x.body_rate, s * (k1.rates.body_rate + 2.0 * k2.rates.body_rate + 2.0 * k3.rates.body_rate + k4.rates.body_rate), &cbr);
    var cw = (*comp).wheel;
    next.wheel = compensated_add4(x.wheel, s * (k1.rates.wheel + 2.0 * k2.rates.wheel + 2.0 * k3.rates.wheel + k4.rates.wheel), &cw);
    var cwr = (*comp).wheel_rate;
    next.wheel_rate = compensated_add4(x.wheel_rate, s * (k1.rates.wheel_rate + 2.0 * k2.rates.wheel_rate + 2.0 * k3.rates.wheel_rate + k4.rates.wheel_rate), &cwr);
    // e^{λh} ω + ... written as ω + [(e^{λh} − 1) ω + ...] for the compensated sum.
    var cs = (*comp).spin;
    next.spin = compensated_add4(x.spin, w.exp_full_m1 * x.spin + w.w1 * n1 + w.w2 * (n2 + n3) + w.w4 * n4, &cs);
    *comp = Rates(cp, cb, cbr, cw, cwr, cs);
    next.net = network_advance(x.net, k1.strut_velocity, k2.strut_velocity + k3.strut_velocity, k4.strut_velocity);
    return next;
}

// --------------------------------------------------------------- metrics

// Running sums and peaks of one lane, in registers for a submission.
struct Metrics {
    // Kahan sums of squares (heave acc, roll acc, pitch acc, SWS fl) and DTL fl (kN).
    sums: vec4<f32>,
    sum_dtl: f32,
    comps: vec4<f32>,
    comp_dtl: f32,
    // |LTR|, |φ|, |φ̈|.
    peaks: vec3<f32>,
    samples: f32,
}

fn accumulate_metrics(m: ptr<function, Metrics>, ev: Evaluation, roll_angle: f32) {
    let sq = vec4<f32>(ev.body_acc.x * ev.body_acc.x, ev.body_acc.z * ev.body_acc.z, ev.body_acc.y * ev.body_acc.y, ev.sws_fl * ev.sws_fl);
    let y = sq - (*m).comps;
    let t = (*m).sums + y;
    (*m).comps = (t * model.one - (*m).sums) - y;
    (*m).sums = t;
    let dtl_kn = ev.tire_dynamic_fl * 1e-3;
    let yd = dtl_kn * dtl_kn - (*m).comp_dtl;
    let td = (*m).sum_dtl + yd;
    (*m).comp_dtl = (td * model.one - (*m).sum_dtl) - yd;
    (*m).sum_dtl = td;
    (*m).peaks = max((*m).peaks, abs(vec3<f32>(ev.ltr, roll_angle, ev.body_acc.z)));
    (*m).samples += 1.0;
}

// ----------------------------------------------------------- records, trace

// The explicitly integrated states (and their compensations, which have the
// same layout) at records[o …], in the order of src/engine/state.rs.
fn load_rates(o: u32) -> Rates {
    return Rates(
        vec4<f32>(records[o], records[o + 1u], records[o + 2u], records[o + 3u]),
        vec3<f32>(records[o + 4u], records[o + 5u], records[o + 6u]),
        vec3<f32>(records[o + 7u], records[o + 8u], records[o + 9u]),
        vec4<f32>(records[o + 10u], records[o + 11u], records[o + 12u], records[o + 13u]),
        vec4<f32>(records[o + 14u], records[o + 15u], records[o + 16u], records[o + 17u]),
        vec4<f32>(records[o + 18u], records[o + 19u], records[o + 20u], records[o + 21u]),
    );
}

fn store_rates(o: u32, r: Rates) {
    records[o] = r.planar.x;
    records[o + 1u] = r.planar.y;
    records[o + 2u] = r.planar.z;
    records[o + 3u] = r.planar.w;
    records[o + 4u] = r.body.x;
    records[o + 5u] = r.body.y;
    records[o + 6u] = r.body.z;
    records[o + 7u] = r.body_rate.x;
    records[o + 8u] = r.body_rate.y;
    records[o + 9u] = r.body_rate.z;
    records[o + 10u] = r.wheel.x;
    records[o + 11u] = r.wheel.y;
    records[o + 12u] = r.wheel.z;
    records[o + 13u] = r.wheel.w;
    records[o + 14u] = r.wheel_rate.x;
    records[o + 15u] = r.wheel_rate.y;
    records[o + 16u] = r.wheel_rate.z;
    records[o + 17u] = r.wheel_rate.w;
    records[o + 18u] = r.spin.x;
    records[o + 19u] = r.spin.y;
    records[o + 20u] = r.spin.z;
    records[o + 21u] = r.spin.w;
}

// The explicitly integrated part of a state, in the Rates layout.
fn mechanical(x: State) -> Rates {
    return Rates(x.planar, x.body, x.body_rate, x.wheel, x.wheel_rate, x.spin);
}

fn load_state(rb: u32) -> State {
    let m = load_rates(rb + R_X);
    return State(m.planar, m.body, m.body_rate, m.wheel, m.wheel_rate, m.spin, load_network_state(rb));
}

fn store_state(rb: u32, x: State) {
    store_rates(rb + R_X, mechanical(x));
    store_network_state(rb, x.net);
}

fn load_metrics(rb: u32) -> Metrics {
    let s = rb + R_SUMS;
    let c = rb + R_COMPS;
    let p = rb + R_PEAKS;
    return Metrics(
        vec4<f32>(records[s], records[s + 1u], records[s + 2u], records[s + 3u]),
        records[s + 4u],
        vec4<f32>(records[c], records[c + 1u], records[c + 2u], records[c + 3u]),
        records[c + 4u],
        vec3<f32>(records[p], records[p + 1u], records[p + 2u]),
        records[rb + R_SAMPLES],
    );
}

fn store_metrics(rb: u32, m: Metrics) {
    let s = rb + R_SUMS;
    let c = rb + R_COMPS;
    let p = rb + R_PEAKS;
    records[s] = m.sums.x;
    records[s + 1u] = m.sums.y;
    records[s + 2u] = m.sums.z;
    records[s + 3u] = m.sums.w;
    records[s + 4u] = m.sum_dtl;
    records[c] = m.comps.x;
    records[c + 1u] = m.comps.y;
    records[c + 2u] = m.comps.z;
    records[c + 3u] = m.comps.w;
    records[c + 4u] = m.comp_dtl;
    records[p] = m.peaks.x;
    records[p + 1u] = m.peaks.y;
    records[p + 2u] = m.peaks.z;
    records[rb + R_SAMPLES] = m.samples;
}

// Writes the state of step k into the lane's trace row, if it is traced.
fn record_trace(k: u32, x: State) {
    if (lane_trace_slot == NO_TRACE || chunk.trace_every == 0u) {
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
    let o = (lane_trace_slot * chunk.trace_rows + row) * N_STATE;
    // Explicit stores, no loop: loops inside the step loop would share
    // llvmpipe's budget of loop iterations.
    trace[o] = x.planar.x;
    trace[o + 1u] = x.planar.y;
    trace[o + 2u] = x.planar.z;
    trace[o + 3u] = x.planar.w;
    trace[o + 4u] = x.body.x;
    trace[o + 5u] = x.body.y;
    trace[o + 6u] = x.body.z;
    trace[o + 7u] = x.body_rate.x;
    trace[o + 8u] = x.body_rate.y;
    trace[o + 9u] = x.body_rate.z;
    trace[o + 10u] = x.wheel.x;
    trace[o + 11u] = x.wheel.y;
    trace[o + 12u] = x.wheel.z;
    trace[o + 13u] = x.wheel.w;
    trace[o + 14u] = x.wheel_rate.x;
    trace[o + 15u] = x.wheel_rate.y;
    trace[o + 16u] = x.wheel_rate.z;
    trace[o + 17u] = x.wheel_rate.w;
    trace[o + 18u] = x.spin.x;
    trace[o + 19u] = x.spin.y;
    trace[o + 20u] = x.spin.z;
    trace[o + 21u] = x.spin.w;
    trace_network_state(o, x.net);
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
    load_lane(lane * L_STRIDE);
    let h = model.dt;
    var x = load_state(rb);
    var comp = load_rates(rb + R_COMP_X);
    var m = load_metrics(rb);
    var diverged_at = 0u;
    let last = min(chunk.first_step + chunk.n_steps, chunk.total_steps + 1u);
    for (var k = chunk.first_step; k < last; k++) {
        let t = f32(k) * h;
        let ev = derivatives(t, x);
        if (k >= chunk.metrics_first_sample) {
            accumulate_metrics(&m, ev, x.body.z);
        }
        if (TRACING) {
            record_trace(k, x);
        }
        if (k == chunk.total_steps) {
            break;
        }
        let next = step(t, h, x, ev, &comp);
        if (is_diverged(next)) {
            diverged_at = k + 1u;
            break;
        }
        x = next;
    }
    store_state(rb, x);
    store_rates(rb + R_COMP_X, comp);
    store_metrics(rb, m);
    if (diverged_at != 0u) {
        records[rb + R_DIVERGED] = 1.0;
        records[rb + R_DIVERGED_STEP] = f32(diverged_at);
    }
}
