//! The GPU backend: the model of `shaders/` integrated in f32, one
//! invocation per lane, behind the same [`BatchEvaluator`] trait as the
//! CPU reference.
//!
//! One long-lived [`GpuBackend`] owns the device, queue, pipelines and a
//! pool of buffers, built once and reused by every batch (an NSGA-II run
//! calls it once per generation). A batch is split (`plan`)
//! * in lanes, so that no storage binding exceeds the adapter's
//!   `max_storage_buffer_binding_size` (128 MiB on lavapipe) and no dispatch
//!   exceeds 65 535 workgroups per dimension;
//! * in time, a few hundred to `MAX_STEPS_PER_SUBMIT` steps per
//!   submission (grown towards half a second each), with the state kept on
//!   the GPU in between, so no single dispatch runs long (watchdogs) and
//!   progress can be reported;
//! * by network order: one pipeline per order (compiled on first use), so
//!   the kernel's network code is straight-line for exactly that order.
//!   Blocks of different orders run side by side in one submission.
//!
//! Every wait has a timeout; a lost device, a validation error or a timeout
//! is a typed `GpuError`, never a hang or a panic. Roads are generated on
//! the host by the same generator as the CPU path, once per seed, and shared
//! by every lane of that seed; distinct lane models are realised once and
//! cached ([`BatchCache`]). Only metrics come back, plus the state history
//! of lanes chosen for tracing.
//!
//! Files by concern: `device` (adapter choice, device, health and waits),
//! `buffers` (the pool, the road texture, read-back), `plan` (blocks and
//! waves), `layout` (everything host and kernel share), `pack` (uniforms,
//! lane words, road texels, record decoding) and `error`.

mod accumulate;
mod buffers;
pub(crate) mod device;
pub(crate) mod error;
pub(crate) mod layout;
mod pack;
mod plan;
mod seat;

use std::collections::HashMap;
use std::sync::Arc;
use std::time::{Duration, Instant};

use crate::config::Config;
use crate::engine::batch::{
    make_road, BatchCache, BatchEvaluator, BatchModels, BatchRoads, LaneResult,
};
use crate::engine::dynamics::{derivatives, initial_state, ModelContext};
use crate::engine::error::EngineError;
use crate::engine::lane::{Lane, LaneModel};
use crate::engine::metrics::Metrics;
use crate::engine::state::{State, N_STATE};
use crate::engine::timeseries::TimeSeries;

use crate::engine::comfort::{seat_acceleration, SeatFilter, SeatWeightings};
use buffers::{entry, Pool};
use device::Device;
use layout::{
    binding, lane as lix, record as rix, vehicle_shader_source, ChunkUniform, ModelUniform,
    Variant, ROAD_TEXTURE_WIDTH, WORKGROUP_SIZE_CPU, WORKGROUP_SIZE_GPU,
};
use pack::{decode_record, model_order, pack_lane, pack_model, pack_road};
use plan::{plan_blocks, plan_waves, Block, Caps, LaneNeeds};

pub(crate) use device::AdapterSummary;
pub(crate) use error::GpuError;

/// Progress of a batch: steps done of steps total (summed over lane chunks).
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub lane_steps_done: u64,
    pub lane_steps_total: u64,
}

/// Called after every submission.
pub(crate) type ProgressFn = Box<dyn FnMut(Progress) + Send>;

/// Traced lanes' state histories: lane index → (time s, state) rows.
pub(crate) type Traces = HashMap<usize, Vec<(f64, State)>>;

/// Most steps one submission runs: far below llvmpipe's cap of 65 535
/// iterations per loop, and short enough for a watchdog.
pub(crate) const MAX_STEPS_PER_SUBMIT: u32 = 16_384;

/// The GPU backend.
pub struct GpuBackend {
    dev: Device,
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    /// One pipeline per variant (network order, tracing), compiled on first use.
    pipelines: HashMap<Variant, wgpu::ComputePipeline>,
    pool: Pool,
    cache: BatchCache,
    /// Steps of the first submission of a batch (default 256) until a
    /// submission has been timed; after that, adaptive batches size their
    /// first submission from the measured rate.
    pub steps_per_submit: u32,
    /// Lane-steps per second of the last timed submission.
    measured_rate: Option<f64>,
    /// Grow or shrink later submissions towards [`Self::target_submission`]
    /// (default true); the split never changes a result.
    pub adaptive_submissions: bool,
    /// Aimed-for duration of one submission (default 0.5 s): long enough
    /// that submission overhead vanishes, short enough for progress and
    /// watchdogs.
    pub target_submission: Duration,
    /// Longest wait for one submission (default 600 s).
    pub timeout: Duration,
    /// Upper limit of lanes per block (default 65 536), below the binding limits.
    pub max_lanes_per_chunk: usize,
    /// Invocations per workgroup: [`WORKGROUP_SIZE_CPU`] on a CPU adapter,
    /// [`WORKGROUP_SIZE_GPU`] otherwise.
    workgroup_size: u32,
    progress: Option<ProgressFn>,
    /// Stops a batch after the submission running ([`BatchEvaluator::set_stop`]).
    stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl std::fmt::Debug for GpuBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuBackend")
            .field("adapter", &self.dev.adapter)
            .finish()
    }
}

/// Everything about one batch that the waves share.
struct RunPlan {
    ctx: Arc<ModelContext>,
    roads: BatchRoads,
    models: BatchModels,
    total_steps: usize,
    /// Step, s.
    h: f64,
    trace_every: usize,
    trace_rows: usize,
    x0: State,
    waves: Vec<Vec<Block>>,
}

/// One block's resources on the GPU.
struct BoundBlock {
    pipeline: wgpu::ComputePipeline,
    bind_group: wgpu::BindGroup,
    chunk_buf: wgpu::Buffer,
    records_buf: wgpu::Buffer,
    records_bytes: u64,
    trace_buf: wgpu::Buffer,
    trace_bytes: u64,
    grid: (u32, u32),
}

impl GpuBackend {
    /// Opens the preferred adapter (see `Device::open`).
    pub fn new() -> Result<GpuBackend, GpuError> {
        let dev = Device::open()?;
        let layout = dev
            .device
            .create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("isdlab bindings"),
                entries: &layout::bind_group_layout_entries(),
            });
        let pipeline_layout = dev
            .device
            .create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("isdlab pipeline layout"),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            });
        let workgroup_size = if dev.adapter.is_cpu() {
            WORKGROUP_SIZE_CPU
        } else {
            WORKGROUP_SIZE_GPU
        };
        Ok(GpuBackend {
            dev,
            layout,
            pipeline_layout,
            pipelines: HashMap::new(),
            pool: Pool::default(),
            cache: BatchCache::default(),
            steps_per_submit: 256,
            measured_rate: None,
            adaptive_submissions: true,
            target_submission: Duration::from_millis(500),
            timeout: Duration::from_secs(600),
            max_lanes_per_chunk: 65_536,
            workgroup_size,
            progress: None,
            stop: None,
        })
    }

    /// Destroys the device (releases the GPU); every later call returns
    /// [`GpuError::DeviceLost`].
    #[cfg(test)]
    pub(crate) fn destroy(&mut self) {
        self.pool.clear();
        self.pipelines.clear();
        self.dev.destroy();
    }

    /// The adapter in use.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.dev.adapter
    }

    /// Reports progress after every submission.
    pub(crate) fn set_progress(&mut self, f: Option<ProgressFn>) {
        self.progress = f;
    }

    /// Compiles the untraced pipelines of the given network orders now (each
    /// is otherwise compiled on its first batch).
    pub fn prepare(&mut self, orders: &[usize]) -> Result<(), GpuError> {
        for &order in orders {
            self.pipeline(Variant {
                order,
                traced: false,
                workgroup_size: self.workgroup_size,
            })?;
        }
        Ok(())
    }

    /// The pipeline of a variant.
    fn pipeline(&mut self, n: Variant) -> Result<wgpu::ComputePipeline, GpuError> {
        if let Some(p) = self.pipelines.get(&n) {
            return Ok(p.clone());
        }
        self.dev.check_health()?;
        let device = &self.dev.device;
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("isdlab kernel"),
            source: wgpu::ShaderSource::Wgsl(vehicle_shader_source(n).into()),
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("isdlab integrate"),
            layout: Some(&self.pipeline_layout),
            module: &module,
            entry_point: Some("integrate"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            cache: None,
        });
        if let Some(err) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Shader(format!(
                "network order {}, traced {}: {err}",
                n.order, n.traced
            )));
        }
        self.pipelines.insert(n, pipeline.clone());
        Ok(pipeline)
    }

    /// Evaluates a batch; `traced` lanes (indices) also return their state
    /// every `trace_every` steps.
    pub(crate) fn evaluate_traced(
        &mut self,
        cfg: &Config,
        lanes: &[Lane],
        traced: &[usize],
        trace_every: usize,
    ) -> Result<(Vec<LaneResult>, Traces), EngineError> {
        let plan = self.plan(cfg, lanes, traced, trace_every)?;
        let model_buf = self.pool.buffer(
            &self.dev,
            "model uniform",
            0,
            std::mem::size_of::<ModelUniform>() as u64,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        self.dev.queue.write_buffer(
            &model_buf,
            0,
            bytemuck::bytes_of(&pack_model(&plan.ctx, cfg)),
        );
        let total_work = lanes.len() as u64 * (plan.total_steps as u64 + 1);
        let mut done_work = 0u64;
        let mut results: Vec<Option<LaneResult>> = vec![None; lanes.len()];
        let mut traces = HashMap::new();
        for wave in &plan.waves {
            let bound = wave
                .iter()
                .enumerate()
                .map(|(slot, block)| self.upload_block(slot, block, &plan, &model_buf))
                .collect::<Result<Vec<_>, GpuError>>()?;
            self.integrate_wave(wave, &bound, &plan, &mut done_work, total_work)?;
            self.read_records(wave, &bound, &plan, &mut results)?;
            self.read_traces(wave, &bound, &plan, &results, &mut traces)?;
        }
        let results = results
            .into_iter()
            .enumerate()
            .map(|(i, r)| {
                r.ok_or_else(|| {
                    EngineError::from(GpuError::Readback(format!("lane {i} has no result")))
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok((results, traces))
    }

    /// Prepares a batch (context, roads, distinct models, from the cache
    /// where the configuration repeats) and splits it into waves of blocks.
    fn plan(
        &mut self,
        cfg: &Config,
        lanes: &[Lane],
        traced: &[usize],
        trace_every: usize,
    ) -> Result<RunPlan, EngineError> {
        self.dev.check_health()?;
        let total_steps = cfg.step_count();
        if total_steps >= (1 << 24) {
            return Err(GpuError::TooLarge(format!(
                "{total_steps} steps; the GPU path counts steps in f32, at most 16 777 215"
            ))
            .into());
        }
        let roads = self.cache.roads(cfg, lanes)?;
        let models = self.cache.models(cfg, lanes)?;
        let trace_every = trace_every.max(1);
        let trace_rows = total_steps / trace_every + 2;
        let trace_lane_bytes = (trace_rows * N_STATE * 4) as u64;
        let needs: Vec<LaneNeeds> = (0..lanes.len())
            .map(|i| LaneNeeds {
                order: model_order(&models.models[models.model_of[i]]),
                traced: traced.contains(&i),
                road_seed: lanes[i].road_seed,
                road_rows: (roads.roads[roads.road_of[i]].len_samples() as u64)
                    .div_ceil(ROAD_TEXTURE_WIDTH as u64),
            })
            .collect();
        let caps = Caps::of(
            &self.dev.limits,
            self.max_lanes_per_chunk,
            self.workgroup_size,
        );
        let blocks = plan_blocks(&needs, trace_lane_bytes, self.workgroup_size, &caps)?;
        Ok(RunPlan {
            x0: initial_state(&roads.ctx, &cfg.initial),
            ctx: roads.ctx.clone(),
            roads,
            models,
            total_steps,
            h: cfg.integrator.dt,
            trace_every,
            trace_rows,
            waves: plan_waves(blocks, trace_lane_bytes, &caps),
        })
    }

    /// Uploads one block of a wave into the pool's buffers of `slot`: its
    /// roads, lane words, initial records and a zeroed trace.
    fn upload_block(
        &mut self,
        slot: usize,
        block: &Block,
        plan: &RunPlan,
        model_buf: &wgpu::Buffer,
    ) -> Result<BoundBlock, GpuError> {
        let pipeline = self.pipeline(block.variant)?;
        let n = block.lanes.len();
        let BlockData {
            road_data,
            lane_data,
            record_data,
        } = pack_block(block, plan);
        let trace_len = (block.traced.len() * plan.trace_rows * N_STATE).max(4);
        let lanes_bytes = (lane_data.len() * 4) as u64;
        let records_bytes = (record_data.len() * 4) as u64;
        let trace_bytes = (trace_len * 4) as u64;
        let storage_dst = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
        let copy_src = wgpu::BufferUsages::COPY_SRC;
        let dev = &self.dev;
        let lanes_buf = self
            .pool
            .buffer(dev, "lanes", slot, lanes_bytes, storage_dst);
        let records_buf =
            self.pool
                .buffer(dev, "records", slot, records_bytes, storage_dst | copy_src);
        let trace_buf = self
            .pool
            .buffer(dev, "trace", slot, trace_bytes, storage_dst | copy_src);
        let chunk_bytes = std::mem::size_of::<ChunkUniform>() as u64;
        let chunk_buf = self.pool.buffer(
            dev,
            "chunk uniform",
            slot,
            chunk_bytes,
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        dev.queue
            .write_buffer(&lanes_buf, 0, bytemuck::cast_slice(&lane_data));
        let road_rows = (road_data.len() / (4 * ROAD_TEXTURE_WIDTH as usize)) as u32;
        let road_view = self.pool.road_texture(dev, slot, road_rows, &road_data);
        dev.queue
            .write_buffer(&records_buf, 0, bytemuck::cast_slice(&record_data));
        if !block.traced.is_empty() {
            // Untouched rows and padded network states read as 0.
            dev.queue
                .write_buffer(&trace_buf, 0, bytemuck::cast_slice(&vec![0f32; trace_len]));
        }
        let bind_group = dev.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("isdlab block"),
            layout: &self.layout,
            entries: &[
                entry(binding::CHUNK, &chunk_buf, chunk_bytes),
                entry(
                    binding::MODEL,
                    model_buf,
                    std::mem::size_of::<ModelUniform>() as u64,
                ),
                entry(binding::LANES, &lanes_buf, lanes_bytes),
                wgpu::BindGroupEntry {
                    binding: binding::ROAD,
                    resource: wgpu::BindingResource::TextureView(&road_view),
                },
                entry(binding::RECORDS, &records_buf, records_bytes),
                entry(binding::TRACE, &trace_buf, trace_bytes),
            ],
        });
        let groups = (n as u32).div_ceil(self.workgroup_size);
        let gx = groups.min(dev.limits.max_compute_workgroups_per_dimension.max(1));
        let gy = groups.div_ceil(gx);
        Ok(BoundBlock {
            pipeline,
            bind_group,
            chunk_buf,
            records_buf,
            records_bytes,
            trace_buf,
            trace_bytes,
            grid: (gx, gy),
        })
    }

    /// Integrates a wave through every step, every block in each
    /// submission, sizing submissions towards [`Self::target_submission`].
    fn integrate_wave(
        &mut self,
        wave: &[Block],
        bound: &[BoundBlock],
        plan: &RunPlan,
        done_work: &mut u64,
        total_work: u64,
    ) -> Result<(), GpuError> {
        let total_steps = plan.total_steps;
        let wave_lanes: usize = wave.iter().map(|b| b.lanes.len()).sum();
        // The first submission: the fixed count, or, once a rate is known,
        // what fills the target duration (an NSGA-II generation of 200 lanes
        // then runs in one submission, with no stop for the slowest
        // workgroup in between).
        let fixed = self.steps_per_submit.clamp(1, MAX_STEPS_PER_SUBMIT) as usize;
        let mut steps_per_submit = match (self.adaptive_submissions, self.measured_rate) {
            (true, Some(rate)) => ((self.target_submission.as_secs_f64() * rate
                / wave_lanes.max(1) as f64) as usize)
                .clamp(16, MAX_STEPS_PER_SUBMIT as usize),
            _ => fixed,
        };
        let mut first = 0usize;
        while first <= total_steps {
            let steps_now = steps_per_submit.min(total_steps + 1 - first);
            for (block, b) in wave.iter().zip(bound) {
                let info = ChunkUniform {
                    first_step: first as u32,
                    n_steps: steps_now as u32,
                    total_steps: total_steps as u32,
                    lane_count: block.lanes.len() as u32,
                    trace_every: if block.traced.is_empty() {
                        0
                    } else {
                        plan.trace_every as u32
                    },
                    trace_rows: plan.trace_rows as u32,
                    lanes_per_row: b.grid.0 * self.workgroup_size,
                    metrics_first_sample: plan.ctx.metrics_first_sample as u32,
                };
                self.dev
                    .queue
                    .write_buffer(&b.chunk_buf, 0, bytemuck::bytes_of(&info));
            }
            let mut enc = self
                .dev
                .device
                .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("integrate"),
                });
            {
                let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("integrate"),
                    timestamp_writes: None,
                });
                for b in bound {
                    pass.set_pipeline(&b.pipeline);
                    pass.set_bind_group(0, &b.bind_group, &[]);
                    pass.dispatch_workgroups(b.grid.0, b.grid.1, 1);
                }
            }
            let started = Instant::now();
            let idx = self.dev.queue.submit([enc.finish()]);
            self.dev.wait(idx, self.timeout)?;
            let took = started.elapsed();
            *done_work += wave_lanes as u64 * steps_now as u64;
            if took.as_secs_f64() > 0.02 {
                self.measured_rate = Some((wave_lanes * steps_now) as f64 / took.as_secs_f64());
            }
            if let Some(p) = self.progress.as_mut() {
                p(Progress {
                    lane_steps_done: *done_work,
                    lane_steps_total: total_work,
                });
            }
            if crate::engine::batch::stop_requested(&self.stop) {
                return Err(GpuError::Interrupted);
            }
            first += steps_now;
            if self.adaptive_submissions && steps_now == steps_per_submit {
                let ratio = self.target_submission.as_secs_f64() / took.as_secs_f64().max(1e-6);
                let next = (steps_per_submit as f64 * ratio.clamp(0.25, 4.0)).round();
                steps_per_submit = (next as usize).clamp(16, MAX_STEPS_PER_SUBMIT as usize);
            }
        }
        Ok(())
    }

    /// Reads a wave's records back into `results`.
    fn read_records(
        &mut self,
        wave: &[Block],
        bound: &[BoundBlock],
        plan: &RunPlan,
        results: &mut [Option<LaneResult>],
    ) -> Result<(), GpuError> {
        let pieces: Vec<(wgpu::Buffer, u64)> = bound
            .iter()
            .map(|b| (b.records_buf.clone(), b.records_bytes))
            .collect();
        let recs = self.pool.read_back(&self.dev, &pieces, self.timeout)?;
        let window = plan.total_steps + 1 - plan.ctx.metrics_first_sample;
        for (block, rec) in wave.iter().zip(&recs) {
            for (j, &li) in block.lanes.iter().enumerate() {
                let r = &rec[j * rix::STRIDE..(j + 1) * rix::STRIDE];
                // Every step must have run: a driver that cuts a loop short
                // (llvmpipe caps loop iterations) is an error, not a
                // silently wrong result.
                if r[rix::DIVERGED] == 0.0 && r[rix::SAMPLES] as usize != window {
                    return Err(GpuError::Validation(format!(
                        "lane {li}: the GPU ran {} of {window} samples; the driver ended the integration loop early",
                        r[rix::SAMPLES],
                    )));
                }
                results[li] = Some(decode_record(r, plan.h, &plan.ctx.comfort_k));
            }
        }
        Ok(())
    }

    /// Reads a wave's traces back into `traces`: the rows up to the step
    /// before a lane diverged.
    fn read_traces(
        &mut self,
        wave: &[Block],
        bound: &[BoundBlock],
        plan: &RunPlan,
        results: &[Option<LaneResult>],
        traces: &mut Traces,
    ) -> Result<(), GpuError> {
        let traced: Vec<usize> = (0..wave.len())
            .filter(|&k| !wave[k].traced.is_empty())
            .collect();
        if traced.is_empty() {
            return Ok(());
        }
        let pieces: Vec<(wgpu::Buffer, u64)> = traced
            .iter()
            .map(|&k| (bound[k].trace_buf.clone(), bound[k].trace_bytes))
            .collect();
        let data = self.pool.read_back(&self.dev, &pieces, self.timeout)?;
        let (total_steps, h, every, rows_per_lane) =
            (plan.total_steps, plan.h, plan.trace_every, plan.trace_rows);
        for (&k, tr) in traced.iter().zip(&data) {
            for (slot, &li) in wave[k].traced.iter().enumerate() {
                let res = results[li].unwrap_or(LaneResult {
                    metrics: Metrics::nan(),
                    diverged: true,
                    diverged_at_s: Some(0.0),
                });
                let last_step = res
                    .diverged_at_s
                    .map(|t| ((t / h).round() as usize).saturating_sub(1))
                    .unwrap_or(total_steps);
                let mut rows = Vec::new();
                for step in (0..=total_steps).filter(|s| s % every == 0 || *s == total_steps) {
                    if step > last_step {
                        break;
                    }
                    let row = if step == total_steps {
                        rows_per_lane - 1
                    } else {
                        step / every
                    };
                    let base = (slot * rows_per_lane + row) * N_STATE;
                    let mut x = [0.0; N_STATE];
                    for (q, v) in x.iter_mut().enumerate() {
                        *v = tr[base + q] as f64;
                    }
                    rows.push((step as f64 * h, x));
                }
                traces.insert(li, rows);
            }
        }
        Ok(())
    }

    /// A lane's time series from its GPU state history (`rows`, recorded
    /// every `traced` steps): the states are the GPU's (f32), the derived
    /// signals are evaluated from them on the host. Every row's
    /// accelerations are kept; the rows themselves every `every` steps
    /// (a multiple of `traced`) and the last.
    pub(crate) fn trace_to_timeseries(
        cfg: &Config,
        lane: &Lane,
        rows: &[(f64, State)],
        traced: usize,
        every: usize,
    ) -> Result<TimeSeries, EngineError> {
        let ctx = ModelContext::new(cfg);
        let model = LaneModel::build(lane, &cfg.vehicle, cfg.integrator.dt)?;
        let road = make_road(cfg, &ctx, lane.road_seed)?;
        let traced = traced.max(1);
        let keep = (every.max(1) / traced).max(1);
        let mut ts = TimeSeries::new(keep * traced, cfg.integrator.dt);
        // The seat's weighted values, filtered on the host over the rows
        // (at the recorded spacing: every step unless the trace is sparser).
        let weightings = SeatWeightings::new(traced as f64 * cfg.integrator.dt);
        let mut seat = SeatFilter::default();
        for (i, (t, x)) in rows.iter().enumerate() {
            let ev = derivatives(&ctx, &model, &road, *t, x);
            let at_seat = seat_acceleration(ctx.seat, x, &ev);
            let weighted = seat.sample(&weightings, at_seat);
            ts.push_accelerations(&ev.signals);
            if i % keep == 0 || i + 1 == rows.len() {
                ts.push(*t, x, &ev.signals, &at_seat, &weighted);
            }
        }
        Ok(ts)
    }
}

impl BatchEvaluator for GpuBackend {
    fn backend_name(&self) -> &'static str {
        "gpu"
    }

    fn evaluate(&mut self, cfg: &Config, lanes: &[Lane]) -> Result<Vec<LaneResult>, EngineError> {
        let (r, _) = self.evaluate_traced(cfg, lanes, &[], 1)?;
        Ok(r)
    }

    fn set_stop(&mut self, stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>) {
        self.stop = stop;
    }
}

/// One block's words for the kernel, packed on the host.
struct BlockData {
    /// The block's roads, each once, row after row of the road texture.
    road_data: Vec<f32>,
    /// Per lane, its [`lix::STRIDE`] words.
    lane_data: Vec<u32>,
    /// Per lane, its initial record (the initial state).
    record_data: Vec<f32>,
}

/// Packs a block: its roads (each once), every lane's words (its road's
/// row and length, its trace slot) and the initial records.
fn pack_block(block: &Block, plan: &RunPlan) -> BlockData {
    let n = block.lanes.len();
    let mut road_data: Vec<f32> = Vec::new();
    let mut road_at: HashMap<usize, (u32, u32)> = HashMap::new();
    for &li in &block.lanes {
        let road = plan.roads.road_of[li];
        road_at.entry(road).or_insert_with(|| {
            let r = &plan.roads.roads[road];
            let row = road_data.len() / (4 * ROAD_TEXTURE_WIDTH as usize);
            road_data.extend(pack_road(r));
            (row as u32, r.len_samples() as u32)
        });
    }
    let mut lane_data = vec![0u32; n * lix::STRIDE];
    let mut record_data = vec![0f32; n * rix::STRIDE];
    for (j, &li) in block.lanes.iter().enumerate() {
        let (off, len) = road_at[&plan.roads.road_of[li]];
        let trace_slot = block
            .traced
            .iter()
            .position(|&t| t == li)
            .map(|p| p as u32)
            .unwrap_or(layout::NO_TRACE);
        pack_lane(
            &plan.models.models[plan.models.model_of[li]],
            block.variant.order,
            off,
            len,
            trace_slot,
            &mut lane_data[j * lix::STRIDE..(j + 1) * lix::STRIDE],
        );
        for (k, v) in plan.x0.iter().enumerate() {
            record_data[j * rix::STRIDE + rix::X + k] = *v as f32;
        }
    }
    BlockData {
        road_data,
        lane_data,
        record_data,
    }
}
