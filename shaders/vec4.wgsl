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

