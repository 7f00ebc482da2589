// The vehicle's right-hand side, the twin of src/engine/dynamics.rs.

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
    fx_stiffness: vec4<f32>,
    brake_hold: vec4<f32>,
    slip_speed: vec4<f32>,
    brake_front: f32,
    brake_rear: f32,
    body_acc: vec3<f32>,
    // a_x, a_y of the CG, m/s².
    planar_acc: vec2<f32>,
    ltr: f32,
    // Strut deflection and dynamic tire load of every corner, m and N.
    sws: vec4<f32>,
    tire_dynamic: vec4<f32>,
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
        sum(ftil),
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
    let input = input(t);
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
    let unit = tire_forces(vec4<f32>(1.0), slip);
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
    let tf = TireForces(unit.fx * fz, unit.fy * fz, unit.mz * fz);
    let fxb = tf.fx * cd - tf.fy * sd;
    let fyb = tf.fx * sd + tf.fy * cd;
    let yaw_moment = dot(model.corner_x, fyb) - dot(model.corner_y, fxb) + sum(tf.mz);
    // Wheel spin: the brake holds a stopped wheel up to its capacity.
    let capacity = vec4<f32>(input.brake_front, input.brake_front, input.brake_rear, input.brake_rear);
    let brake = brake_torque(capacity, x.spin, radius, tf.fx);
    let tb = brake.torque;
    let spin_rate = (-tf.fx * radius - tb) * model.inv_wheel_inertia;

    let ax = sum(fxb) * model.inv_total_mass;
    let ay = sum(fyb) * model.inv_total_mass;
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
        ev.brake_hold = brake.hold;
        ev.fx_stiffness = secant_stiffness(unit.fx, slip.kappa, slip.tan_alpha) * fz;
        ev.slip_speed = slip.v_ref;
        ev.brake_front = input.brake_front;
        ev.brake_rear = input.brake_rear;
        ev.body_acc = b.qdd;
        ev.planar_acc = vec2<f32>(ax, ay);
        let total_load = sum(fz);
        if (total_load > 0.0) {
            ev.ltr = (fz.y + fz.w - fz.x - fz.z) / total_load;
        } else {
            ev.ltr = 0.0;
        }
        ev.sws = -dx;
        ev.tire_dynamic = fz - model.static_load;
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

// Stiffness of each wheel's spin λ ≈ ∂ω̇/∂ω (1/s, ≤ 0) at the start of a
// step, from the tire's secant stiffness and the brake's holding share.
fn wheel_spin_rates(ev: Evaluation) -> vec4<f32> {
    let radius = model.wheel_radius;
    let capacity = vec4<f32>(ev.brake_front, ev.brake_front, ev.brake_rear, ev.brake_rear);
    let dfx_domega = ev.fx_stiffness * radius / ev.slip_speed;
    return min(spin_stiffness(capacity, ev.brake_hold, radius, dfx_domega), vec4<f32>(0.0));
}

// Heights under the four wheels at CG road coordinate `distance`.
fn road_heights(distance: f32) -> vec4<f32> {
    let front = height(distance + model.corner_x.x);
    let rear = height(distance + model.corner_x.z);
    return vec4<f32>(front, rear);
}
