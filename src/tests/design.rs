//! Fronts confirmed on the reference: points within tolerance of passive
//! are reported so, whatever the GPU says (the rest of the way from a
//! result to a design goes through the binary: tests/design.rs).
//! Under CI (CI=true) a missing GPU adapter fails; elsewhere the test says
//! loudly that it was skipped.

use super::common::under_ci;

#[test]
fn points_within_tolerance_of_passive_are_reported_so_whatever_the_gpu_says() {
    use crate::engine::gpu::GpuBackend;
    use crate::studies::confirm::confirm_fronts;
    use crate::studies::optimize::{passive_metrics, SuspensionModel};
    let gpu = GpuBackend::new();
    let Ok(mut gpu) = gpu else {
        assert!(!under_ci(), "CI: no GPU adapter");
        eprintln!("SKIPPED (no GPU adapter)");
        return;
    };
    let mut cfg = crate::config::Config::default();
    cfg.maneuver.duration_s = Some(2.0);
    let passive = std::sync::Arc::new(crate::model::network::preset("passive").unwrap());
    let p = passive_metrics(&cfg, 1, &mut gpu).unwrap();
    // The passive island's points near its own values: on the GPU their
    // "wins" over passive are f32 roundoff.
    let model = SuspensionModel::new(cfg.clone(), passive, 1, p, "gpu").unwrap();
    let xs: Vec<Vec<f64>> = (-2..=2)
        .map(|k| {
            vec![
                1800.0 * (1.0 + k as f64 * 1e-6),
                1500.0 * (1.0 - k as f64 * 1e-6),
                500.0,
                500.0,
            ]
        })
        .collect();
    let mut cpu = crate::CpuBackend::new();
    let c = confirm_fronts(&[&model], std::slice::from_ref(&xs), &mut cpu)
        .unwrap()
        .remove(0);
    assert_eq!(c.points.len(), xs.len());
    for point in &c.points {
        // Every constraint's margin on the reference is below 1e-3 of
        // passive: every one is decided within tolerance.
        assert_eq!(
            point.within_tolerance(model.goals()).len(),
            model.goals().n_constraints(),
            "{:?}",
            point.g
        );
        for g in &point.g {
            assert!(g.abs() < 1e-4, "{g}");
        }
    }
    // The point at passive's own values is not a win on the reference.
    assert!(
        !c.points[2].confirmed(),
        "equal is not better: {:?}",
        c.points[2].g
    );
}
