// isdlab GPU engine: the 14-DOF vehicle of the model integrated in f32, one
// invocation per lane. The kernel is written by subject, one file per Rust
// twin named at each file's top (tire.wgsl mirrors src/model/tire.rs, and
// so on), and every function carries its Rust twin's name unless it is
// GPU-only (buffer I/O, f32 approximations and compensated sums), so the two
// can be read side by side; tests/shaders.rs checks both. Where the Rust
// loops over the four corners, the shader computes one vec4<f32> (fl, fr,
// rl, rr).
//
// Shape, for speed on every adapter (lavapipe runs 8 invocations per AVX2
// instruction and turns private arrays indexed at run time into scatter and
// gather; a real GPU spills them to memory):
// * every state and constant is a named scalar or vector, never an array
//   indexed at run time;
// * the pipeline is specialised per network order (the host appends that
//   order's network code, NET_ORDER), so network products are straight-line,
//   and per tracing (TRACING): untraced pipelines carry no trace code, since
//   a store the lanes skip still costs a masked store per lane on lavapipe;
// * per-lane constants (networks, the inerters' mass matrix) are folded on
//   the host and loaded once per submission; metrics accumulate in
//   registers and are written once per submission;
// * the only loop is the step loop, far below llvmpipe's cap on loop
//   iterations, and the kernel counts the samples it really took.
//
// The host prepends the layout (src/engine/gpu/layout.rs): constants, the
// ModelUniform and ChunkUniform structs, the bindings, TRACING and
// WORKGROUP_SIZE; and appends the network code of the pipeline's order.
//
// The kernel is the concatenation of the prelude and shaders/*.wgsl (see
// SHADER_FILES in src/engine/gpu/layout.rs); WGSL declarations may come in
// any order.

// Advances every lane by up to `chunk.n_steps` steps from `chunk.first_step`.
// The per-lane record keeps the state between submissions.
@compute @workgroup_size(WORKGROUP_SIZE)
fn integrate(@builtin(global_invocation_id) gid: vec3<u32>) {
    let lane = gid.x + gid.y * chunk.lanes_per_row;
    if (lane >= chunk.lane_count) {
        return;
    }
    let rb = lane * R_STRIDE;
    if (records[rb + R_DIVERGED] != 0.0) {
        return;
    }
    load_lane(lane * L_STRIDE);
    let h = model.dt;
    var x = load_state(rb);
    var comp = load_rates(rb + R_COMP_X);
    var m = load_metrics(rb);
    var seat = load_seat(rb);
    var run = load_run(rb);
    var diverged_at = 0u;
    let last = min(chunk.first_step + chunk.n_steps, chunk.total_steps + 1u);
    for (var k = chunk.first_step; k < last; k++) {
        let t = f32(k) * h;
        let ev = derivatives(t, x);
        // The seat's filters run from t = 0; the metrics take the window.
        let aw = seat_weighting(&seat, seat_acceleration(x, ev), k > 0u);
        let aw_run = running_rms(rb, &run, k, aw.lin.z);
        if (k >= chunk.metrics_first_sample) {
            add(&m, ev, x.body.z, aw.lin, aw.rot, aw_run);
        }
        if (TRACING) {
            record_trace(k, x);
        }
        if (k == chunk.total_steps) {
            break;
        }
        let next = step(t, h, x, ev, &comp);
        if (is_diverged(next)) {
            diverged_at = k + 1u;
            break;
        }
        x = next;
    }
    store_state(rb, x);
    store_rates(rb + R_COMP_X, comp);
    store_metrics(rb, m);
    store_seat(rb, seat);
    store_run(rb, run);
    if (diverged_at != 0u) {
        records[rb + R_DIVERGED] = 1.0;
        records[rb + R_DIVERGED_STEP] = f32(diverged_at);
    }
}
