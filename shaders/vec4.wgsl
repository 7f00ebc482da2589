// Helpers over the four corners (fl, fr, rl, rr): the twin of
// src/model/vec4.rs.

fn sum(v: vec4<f32>) -> f32 {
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
