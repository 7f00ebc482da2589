// Metrics accumulated sample by sample, the twin of src/engine/metrics.rs.

// Running sums and peaks of one lane, in registers for a submission.
struct Metrics {
    // Kahan sums of squares (heave acc, roll acc, pitch acc, SWS fl) and DTL fl (kN).
    sums: vec4<f32>,
    sum_dtl: f32,
    comps: vec4<f32>,
    comp_dtl: f32,
    // |LTR|, |φ|, |φ̈|.
    peaks: vec3<f32>,
    samples: f32,
}

fn add(m: ptr<function, Metrics>, ev: Evaluation, roll_angle: f32) {
    let sq = vec4<f32>(ev.body_acc.x * ev.body_acc.x, ev.body_acc.z * ev.body_acc.z, ev.body_acc.y * ev.body_acc.y, ev.sws_fl * ev.sws_fl);
    let y = sq - (*m).comps;
    let t = (*m).sums + y;
    (*m).comps = (t * model.one - (*m).sums) - y;
    (*m).sums = t;
    let dtl_kn = ev.tire_dynamic_fl * 1e-3;
    let yd = dtl_kn * dtl_kn - (*m).comp_dtl;
    let td = (*m).sum_dtl + yd;
    (*m).comp_dtl = (td * model.one - (*m).sum_dtl) - yd;
    (*m).sum_dtl = td;
    (*m).peaks = max((*m).peaks, abs(vec3<f32>(ev.ltr, roll_angle, ev.body_acc.z)));
    (*m).samples += 1.0;
}
