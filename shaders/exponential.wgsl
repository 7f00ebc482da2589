// Exponential-integrator coefficients, the twin of
// src/engine/exponential.rs.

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
