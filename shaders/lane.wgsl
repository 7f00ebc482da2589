// One lane's constants, loaded once per submission: the twin of
// src/engine/lane.rs (LaneModel, BodyCoupling) as packed by
// src/engine/gpu/pack.rs.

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
