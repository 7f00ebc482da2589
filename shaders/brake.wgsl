// The brake that holds a stopped wheel, the twin of src/model/brake.rs.

struct Saturation {
    value: vec4<f32>,
    slope: vec4<f32>,
}

// sat(x) = x / (1 + |x|⁸)^{1/8} and its slope (1 + |x|⁸)^{−9/8}, through
// 1/|x| beyond |x| = 1 so that nothing overflows. Powers of |x| or 1/|x|
// below 1e-4 are flushed to 0 (their eighth power would be subnormal, which
// costs a microcode assist per operation on lavapipe; sat is x or ±1 there
// to f32's precision).
fn hold_saturation(x: vec4<f32>) -> Saturation {
    let a = abs(x);
    let big = a > vec4<f32>(1.0);
    let u0 = select(a, 1.0 / max(a, vec4<f32>(1.0)), big);
    let u = select(u0, vec4<f32>(0.0), u0 < vec4<f32>(1e-4));
    let u2 = u * u;
    let u4 = u2 * u2;
    let u8 = u4 * u4;
    let q = 1.0 + u8;
    let r = sqrt(sqrt(sqrt(q)));
    let value = select(x / r, sign(x) / r, big);
    let slope = select(1.0 / (q * r), u8 * u / (q * r), big);
    return Saturation(value, slope);
}

struct BrakeTorque {
    // N·m, positive opposing forward rotation.
    torque: vec4<f32>,
    // sat'(x): the holding share of the torque's slope (0 without brake).
    hold: vec4<f32>,
}

// T_b = T · sat(ω/ω_ε − R_w F_x / T) for capacity T ≥ 0 (0 where T = 0).
fn brake_torque(capacity: vec4<f32>, omega: vec4<f32>, radius: f32, fx: vec4<f32>) -> BrakeTorque {
    let on = capacity > vec4<f32>(0.0);
    let x = omega * model.inv_brake_spin_threshold - radius * fx / select(vec4<f32>(1.0), capacity, on);
    let s = hold_saturation(select(vec4<f32>(0.0), x, on));
    return BrakeTorque(select(vec4<f32>(0.0), capacity * s.value, on), select(vec4<f32>(0.0), s.slope, on));
}

// ∂ω̇/∂ω (1/s) with the brake's holding share `hold` and the tire's
// dF_x/dω: inside the holding band the brake cancels the tire.
fn spin_stiffness(capacity: vec4<f32>, hold: vec4<f32>, radius: f32, dfx_domega: vec4<f32>) -> vec4<f32> {
    return (-(1.0 - hold) * radius * dfx_domega - hold * capacity * model.inv_brake_spin_threshold) * model.inv_wheel_inertia;
}
