// One ETDRK4 step and the divergence test, the twin of src/engine/cpu.rs
// and src/engine/batch.rs.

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
    let lam = wheel_spin_rates(k1);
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
