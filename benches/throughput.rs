//! Lane throughput of the CPU reference backend (criterion). Numbers go in
//! the README's performance section; tests never assert speed.

use std::sync::Arc;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

use isdlab::config::Config;
use isdlab::engine::sampling::random_lanes;
use isdlab::engine::{BatchEvaluator, CpuBackend};
use isdlab::model::network::presets;

fn cpu_throughput(c: &mut Criterion) {
    let cfg = Config::default();
    let topologies: Vec<_> = presets().into_iter().map(Arc::new).collect();
    let mut group = c.benchmark_group("cpu_step_steer_brake_4s");
    group.sample_size(10);
    for lanes in [1usize, 16, 64] {
        let batch = random_lanes(lanes, 1, &cfg.suspension, &topologies, &[1, 2, 3, 4]);
        group.throughput(Throughput::Elements(lanes as u64));
        group.bench_with_input(BenchmarkId::from_parameter(lanes), &batch, |b, batch| {
            let mut backend = CpuBackend::new();
            b.iter(|| backend.evaluate(&cfg, batch).expect("batch"))
        });
    }
    group.finish();
}

criterion_group!(benches, cpu_throughput);
criterion_main!(benches);
