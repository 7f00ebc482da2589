// Magic Formula tires, the twin of src/model/tire.rs.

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

// sin x for |x| ≤ 3π/2, the Magic Formula's range (|C atan ψ| < C π/2 and
// C ≤ 3): one reflection sin x = sin(±π − x) into [−π/2, π/2], then the
// Taylor polynomial to x¹¹ (error < 6e-9 there) in Horner form.
fn sin_mf(x: vec4<f32>) -> vec4<f32> {
    let r = select(x, sign(x) * 3.14159265 - x, abs(x) > vec4<f32>(1.5707963));
    let z = select(r * r, vec4<f32>(0.0), abs(r) < vec4<f32>(1e-5));
    let p = -1.6666667e-1 + z * (8.3333333e-3 + z * (-1.9841270e-4 + z * (2.7557319e-6 + z * -2.5052108e-8)));
    return r + r * (z * p);
}

fn magic_formula(x: vec4<f32>, b: f32, c: f32, d: vec4<f32>, e: f32) -> vec4<f32> {
    let bx = b * x;
    return d * sin_mf(c * atan_f32(bx - e * (bx - atan_f32(bx))));
}

struct Slip {
    kappa: vec4<f32>,
    alpha: vec4<f32>,
    tan_alpha: vec4<f32>,
    v_ref: vec4<f32>,
}

// The slip denominator: |V_x| from 2 v_low up, the parabola
// v_low + V_x²/(4 v_low) below (value and slope meet at 2 v_low).
fn slip_speed(vx: vec4<f32>, v_low: f32) -> vec4<f32> {
    let a = abs(vx);
    return select(v_low + vx * vx * (0.25 / v_low), a, a > vec4<f32>(2.0 * v_low));
}

fn tire_slip(vx_wheel: vec4<f32>, vy_wheel: vec4<f32>, omega: vec4<f32>, radius: f32) -> Slip {
    let v_ref = slip_speed(vx_wheel, model.tire_low_speed);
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
}

fn tire_forces(fz_in: vec4<f32>, slip: Slip) -> TireForces {
    let fz = max(fz_in, vec4<f32>(0.0));
    let fx0 = magic_formula(slip.kappa, model.fx_b, model.fx_c, model.fx_mu * fz, model.fx_e);
    return combined_forces(fz, slip, fx0);
}

// The longitudinal secant stiffness F_x/κ per unit load of the combined
// force fx (per unit load); at |κ| < SECANT_KAPPA_MIN its limit, the
// combined-slip weight times B·C·μ.
fn secant_stiffness(fx: vec4<f32>, kappa: vec4<f32>, tan_alpha: vec4<f32>) -> vec4<f32> {
    let small = abs(kappa) < vec4<f32>(SECANT_KAPPA_MIN);
    let w = combined_slip_weights(kappa, tan_alpha);
    return select(fx / select(kappa, vec4<f32>(1.0), small), w.x * (model.fx_b * model.fx_c * model.fx_mu), small);
}

// The combined-slip forces from the pure longitudinal force fx0 (the
// lateral force and aligning moment are evaluated here).
fn combined_forces(fz: vec4<f32>, slip: Slip, fx0: vec4<f32>) -> TireForces {
    let fy0 = -magic_formula(slip.alpha, model.fy_b, model.fy_c, model.fy_mu * fz, model.fy_e);
    let mz0 = magic_formula(slip.alpha, model.mz_b, model.mz_c, model.mz_mu * fz, model.mz_e);
    let w = combined_slip_weights(slip.kappa, slip.tan_alpha);
    return TireForces(w.x * fx0, w.y * fy0, w.y * mz0);
}
