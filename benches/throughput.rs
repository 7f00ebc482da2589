//! Criterion benchmarks. Numbers go in the README's performance section;
//! tests never assert speed.
//!
//! * `cpu_model`: one right-hand-side evaluation (with signals, and as an
//!   inner Runge–Kutta stage), one ETDRK4 step, one lane's whole manoeuvre
//!   (L4, step-steer-brake, 4 s at 1 ms);
//! * `batch_16384`: a 16 384-lane batch on the cpu backend and on the gpu
//!   backend (when an adapter is present), 0.25 s of simulated time each so
//!   that criterion's ten samples stay short; throughput in lane-steps;
//! * `batch_preparation`: what a backend prepares for one NSGA-II
//!   generation of 200 L4 lanes on one road, from a cold [`BatchCache`]
//!   (validation, context, road, 200 realisations), with the config and road
//!   cached but new parameter sets (the next generation), and with
//!   everything cached (the same lanes again, as a crosscheck's probes);
//! * `nsga2`: non-dominated sorting and crowding of one generation's merged
//!   population (2N points, 3 objectives) at N = 200 and 2000.
//!
//! `cargo bench`; `ISDLAB_BENCH_SKIP_GPU=1` leaves the gpu backend out.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use isdlab::config::Config;
use isdlab::engine::batch::{make_road, step_count, BatchCache};
use isdlab::engine::cpu::{simulate_lane, step, RunOptions};
use isdlab::engine::dynamics::{derivatives, initial_state, stage_derivatives, ModelContext};
use isdlab::engine::gpu::GpuBackend;
use isdlab::engine::lane::LaneModel;
use isdlab::engine::sampling::random_lanes;
use isdlab::engine::{BatchEvaluator, CpuBackend, Lane};
use isdlab::model::network::{preset, presets};
use isdlab::opt::nsga2::{crowding_distance, non_dominated_fronts};

fn cpu_model(c: &mut Criterion) {
    let cfg = Config::default();
    let ctx = ModelContext::new(&cfg);
    let road = make_road(&cfg, &ctx, 1).expect("road");
    let lane = Lane {
        topology: Arc::new(preset("L4").expect("preset")),
        params: cfg.suspension,
        road_seed: 1,
    };
    let h = cfg.integrator.dt;
    let model = LaneModel::build(&lane, &cfg.vehicle, h).expect("model");
    // A state one second in: steering and braking active.
    let mut x = initial_state(&ctx, &cfg.initial);
    for k in 0..1000 {
        let t = k as f64 * h;
        let ev = derivatives(&ctx, &model, &road, t, &x);
        x = step(&ctx, &model, &road, t, h, &x, &ev);
    }
    let mut group = c.benchmark_group("cpu_model");
    group.bench_function("derivatives", |b| {
        b.iter(|| derivatives(&ctx, &model, &road, black_box(1.0), black_box(&x)))
    });
    group.bench_function("stage_derivatives", |b| {
        b.iter(|| stage_derivatives(&ctx, &model, &road, black_box(1.0), black_box(&x)))
    });
    let ev = derivatives(&ctx, &model, &road, 1.0, &x);
    group.bench_function("step", |b| {
        b.iter(|| step(&ctx, &model, &road, 1.0, h, black_box(&x), black_box(&ev)))
    });
    group.throughput(Throughput::Elements(step_count(&cfg) as u64));
    group.sample_size(20);
    group.bench_function("lane_step_steer_brake_4s", |b| {
        b.iter(|| simulate_lane(&cfg, &ctx, &lane, &road, RunOptions::default()).expect("lane"))
    });
    group.finish();
}

fn batch_16384(c: &mut Criterion) {
    let mut cfg = Config::default();
    cfg.maneuver.duration_s = Some(0.25);
    let topologies: Vec<_> = presets().into_iter().map(Arc::new).collect();
    let lanes = random_lanes(
        16_384,
        1,
        &cfg.suspension,
        &topologies,
        &[1, 2, 3, 4, 5, 6, 7, 8],
    );
    let mut group = c.benchmark_group("batch_16384");
    group.sample_size(10);
    group.throughput(Throughput::Elements(
        lanes.len() as u64 * step_count(&cfg) as u64,
    ));
    let mut cpu = CpuBackend::new();
    cpu.evaluate(&cfg, &lanes[..64]).expect("warm-up");
    group.bench_function("cpu", |b| {
        b.iter(|| cpu.evaluate(&cfg, &lanes).expect("cpu batch"))
    });
    if std::env::var_os("ISDLAB_BENCH_SKIP_GPU").is_none() {
        match GpuBackend::new() {
            Ok(mut gpu) => {
                gpu.evaluate(&cfg, &lanes[..256]).expect("warm-up");
                let name = format!("gpu ({})", gpu.adapter().name);
                group.bench_function(name, |b| {
                    b.iter(|| gpu.evaluate(&cfg, &lanes).expect("gpu batch"))
                });
            }
            Err(e) => eprintln!("batch_16384/gpu skipped: {e}"),
        }
    }
    group.finish();
}

fn batch_preparation(c: &mut Criterion) {
    let cfg = Config::default();
    let topology = vec![Arc::new(preset("L4").expect("preset"))];
    let generation = |seed: u64| random_lanes(200, seed, &cfg.suspension, &topology, &[1]);
    let lanes = generation(1);
    let mut group = c.benchmark_group("batch_preparation_200_lanes");
    group.bench_function("cold", |b| {
        b.iter(|| {
            let mut cache = BatchCache::default();
            let roads = cache.roads(&cfg, &lanes).expect("roads");
            let models = cache.models(&cfg, &lanes).expect("models");
            black_box((roads.roads.len(), models.models.len()))
        })
    });
    let mut warm = BatchCache::default();
    warm.roads(&cfg, &lanes).expect("roads");
    let mut next = 2u64;
    group.bench_function("next_generation", |b| {
        b.iter_batched(
            || {
                next += 1;
                generation(next)
            },
            |fresh| {
                let roads = warm.roads(&cfg, &fresh).expect("roads");
                let models = warm.models(&cfg, &fresh).expect("models");
                black_box((roads.roads.len(), models.models.len()))
            },
            criterion::BatchSize::SmallInput,
        )
    });
    warm.models(&cfg, &lanes).expect("models");
    group.bench_function("same_lanes", |b| {
        b.iter(|| {
            let roads = warm.roads(&cfg, &lanes).expect("roads");
            let models = warm.models(&cfg, &lanes).expect("models");
            black_box((roads.roads.len(), models.models.len()))
        })
    });
    group.finish();
}

fn nsga2(c: &mut Criterion) {
    let mut group = c.benchmark_group("nsga2_sort_and_crowding");
    for n in [200usize, 2000] {
        // A merged population (parents and offspring) of random points on
        // and above a convex front: a realistic mix of fronts.
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let pts: Vec<Vec<f64>> = (0..2 * n)
            .map(|_| {
                let a: f64 = rng.random();
                let b: f64 = rng.random();
                let lift = 1.0 + 0.3 * rng.random::<f64>();
                vec![lift * a, lift * b * (1.0 - a), lift * (1.0 - a) * (1.0 - b)]
            })
            .collect();
        group.bench_with_input(BenchmarkId::from_parameter(n), &pts, |b, pts| {
            b.iter(|| {
                let f: Vec<&[f64]> = pts.iter().map(|p| p.as_slice()).collect();
                let fronts = non_dominated_fronts(&f);
                let mut d = 0.0;
                for front in &fronts {
                    let members: Vec<&[f64]> = front.iter().map(|&i| f[i]).collect();
                    d += crowding_distance(&members)
                        .iter()
                        .filter(|v| v.is_finite())
                        .sum::<f64>();
                }
                black_box(d)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, cpu_model, batch_16384, batch_preparation, nsga2);
criterion_main!(benches);
