// The road under a wheel, the twin of src/model/road.rs.

// Heights of the left and right tracks at distance x (m): linear
// interpolation, 0 before the start, the last sample beyond the end.
fn height(x: f32) -> vec2<f32> {
    let len = lane_road_len;
    let last = max(len, 1u) - 1u;
    let t = max(x, 0.0) * model.inv_road_spacing;
    let i = u32(min(t, f32(last)));
    let f = t - f32(i);
    let r = textureLoad(road, vec2<u32>(i % ROAD_TEXTURE_WIDTH, lane_road_offset + i / ROAD_TEXTURE_WIDTH), 0);
    let z = r.xy + f * r.zw;
    return select(vec2<f32>(0.0), z, x >= 0.0 && len > 0u);
}
