// The lane's record and trace rows in their buffers (layouts from
// src/engine/gpu/layout.rs): state and compensations. The metrics' record
// I/O is generated with their code (layout.rs, metrics_wgsl).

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
