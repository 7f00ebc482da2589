//! The GPU backend: the model of `shaders/vehicle.wgsl` integrated in f32,
//! one invocation per lane, behind the same [`BatchEvaluator`] trait as the
//! CPU reference.
//!
//! One long-lived [`GpuBackend`] owns the device, queue, pipeline and a pool
//! of buffers, built once and reused by every batch (an NSGA-II run calls it
//! once per generation). A batch is split
//! * in lanes, so that no storage binding exceeds the adapter's
//!   `max_storage_buffer_binding_size` (128 MiB on lavapipe) and no dispatch
//!   exceeds 65 535 workgroups per dimension;
//! * in time, `steps_per_submit` steps per submission, with the state kept
//!   on the GPU in between, so no single dispatch runs long (watchdogs) and
//!   progress can be reported.
//!
//! Every wait has a timeout; a lost device, a validation error or a timeout
//! is a typed [`GpuError`], never a hang or a panic. Roads are generated on
//! the host by the same generator as the CPU path, once per seed, and shared
//! by every lane of that seed. Only metrics come back, plus the state
//! history of lanes chosen for tracing.

use std::collections::HashMap;
use std::sync::{mpsc, Arc, Mutex};
use std::time::Duration;

use rayon::prelude::*;
use serde::Serialize;
use thiserror::Error;
use wgpu::util::DeviceExt;

use crate::config::Config;
use crate::engine::batch::{BatchEvaluator, LaneResult};
use crate::engine::cpu::{make_road, step_count};
use crate::engine::dynamics::{derivatives, initial_state, ModelContext};
use crate::engine::error::EngineError;
use crate::engine::gpu_layout::{
    ctx as cix, lane as lix, net as nix, record as rix, vehicle_shader_source, WORKGROUP_SIZE,
};
use crate::engine::lane::{CornerNetwork, Lane, LaneModel};
use crate::engine::metrics::Metrics;
use crate::engine::state::{State, NET_MAX, N_STATE, U};
use crate::engine::timeseries::TimeSeries;
use crate::model::maneuver::ManeuverKind;
use crate::model::road::RoadProfile;

/// What can go wrong on the GPU.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GpuError {
    #[error("no GPU adapter found{0}")]
    NoAdapter(String),
    #[error("requesting a device from {adapter}: {message}")]
    RequestDevice { adapter: String, message: String },
    #[error("shader compilation failed: {0}")]
    Shader(String),
    #[error("GPU validation error: {0}")]
    Validation(String),
    #[error("the GPU device was lost: {0}")]
    DeviceLost(String),
    #[error("GPU did not finish a submission within {timeout_s} s")]
    Timeout { timeout_s: f64 },
    #[error("reading results back: {0}")]
    Readback(String),
    #[error("batch too large: {0}")]
    TooLarge(String),
}

/// The adapter in use, as reported by the driver.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AdapterSummary {
    pub name: String,
    pub driver: String,
    pub driver_info: String,
    pub backend: String,
    pub device_type: String,
}

impl AdapterSummary {
    fn from_info(info: &wgpu::AdapterInfo) -> AdapterSummary {
        AdapterSummary {
            name: info.name.clone(),
            driver: info.driver.clone(),
            driver_info: info.driver_info.clone(),
            backend: format!("{:?}", info.backend).to_lowercase(),
            device_type: format!("{:?}", info.device_type),
        }
    }

    /// True for a software adapter (lavapipe / llvmpipe and the like).
    pub fn is_cpu(&self) -> bool {
        self.device_type == "Cpu"
    }
}

/// Preference order of adapter types: a real GPU beats a CPU adapter.
fn device_type_rank(t: wgpu::DeviceType) -> u32 {
    match t {
        wgpu::DeviceType::DiscreteGpu => 0,
        wgpu::DeviceType::IntegratedGpu => 1,
        wgpu::DeviceType::VirtualGpu => 2,
        wgpu::DeviceType::Other => 3,
        wgpu::DeviceType::Cpu => 4,
    }
}

/// Progress of a batch: steps done of steps total (summed over lane chunks).
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub lane_steps_done: u64,
    pub lane_steps_total: u64,
}

type ProgressFn = Box<dyn FnMut(Progress) + Send>;

/// Traced lanes' state histories: lane index → (time s, state) rows.
pub type Traces = HashMap<usize, Vec<(f64, State)>>;

/// Host-side copy of one buffer of the pool.
struct PooledBuffer {
    buffer: wgpu::Buffer,
    size: u64,
}

/// The GPU backend.
pub struct GpuBackend {
    _instance: wgpu::Instance,
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    adapter: AdapterSummary,
    limits: wgpu::Limits,
    lost: Arc<Mutex<Option<String>>>,
    errors: Arc<Mutex<Vec<String>>>,
    pool: HashMap<&'static str, PooledBuffer>,
    /// Steps per submission (default 250).
    pub steps_per_submit: u32,
    /// Longest wait for one submission (default 600 s).
    pub timeout: Duration,
    /// Upper limit of lanes per chunk (default 65 536), below the binding limits.
    pub max_lanes_per_chunk: usize,
    progress: Option<ProgressFn>,
}

impl std::fmt::Debug for GpuBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GpuBackend")
            .field("adapter", &self.adapter)
            .finish()
    }
}

impl GpuBackend {
    /// Opens the preferred adapter: `WGPU_BACKEND` limits the backends,
    /// `WGPU_ADAPTER_NAME` (a case-insensitive substring) picks one by name;
    /// otherwise a discrete GPU beats an integrated one, which beats a CPU
    /// adapter.
    pub fn new() -> Result<GpuBackend, GpuError> {
        // Without WGPU_BACKEND: the primary backends (Vulkan, Metal, DX12);
        // the GL backend has no use for compute here and its probing is noisy.
        let backends = wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY);
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        desc.backends = backends;
        let instance = wgpu::Instance::new(desc);
        let adapters = pollster::block_on(instance.enumerate_adapters(backends));
        let wanted = std::env::var("WGPU_ADAPTER_NAME")
            .ok()
            .map(|s| s.to_lowercase())
            .filter(|s| !s.is_empty());
        let names: Vec<String> = adapters.iter().map(|a| a.get_info().name).collect();
        let mut candidates: Vec<wgpu::Adapter> = adapters
            .into_iter()
            .filter(|a| {
                wanted
                    .as_ref()
                    .is_none_or(|w| a.get_info().name.to_lowercase().contains(w))
            })
            .collect();
        candidates.sort_by_key(|a| device_type_rank(a.get_info().device_type));
        let adapter = candidates.into_iter().next().ok_or_else(|| {
            let mut why = String::new();
            if let Some(w) = &wanted {
                why.push_str(&format!(" matching WGPU_ADAPTER_NAME='{w}'"));
            }
            if let Ok(b) = std::env::var("WGPU_BACKEND") {
                why.push_str(&format!(" on WGPU_BACKEND='{b}'"));
            }
            why.push_str(&format!(
                " (adapters seen: {}); install a Vulkan driver, e.g. mesa-vulkan-drivers for the lavapipe software adapter",
                if names.is_empty() { "none".to_string() } else { names.join(", ") }
            ));
            GpuError::NoAdapter(why)
        })?;
        let info = adapter.get_info();
        let summary = AdapterSummary::from_info(&info);
        let limits = adapter.limits();
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("isdlab device"),
            required_features: wgpu::Features::empty(),
            required_limits: limits.clone(),
            experimental_features: wgpu::ExperimentalFeatures::disabled(),
            memory_hints: wgpu::MemoryHints::Performance,
            trace: wgpu::Trace::Off,
        }))
        .map_err(|e| GpuError::RequestDevice {
            adapter: summary.name.clone(),
            message: e.to_string(),
        })?;

        let lost = Arc::new(Mutex::new(None));
        {
            let lost = lost.clone();
            device.set_device_lost_callback(move |reason, message| {
                if let Ok(mut l) = lost.lock() {
                    *l = Some(format!("{reason:?}: {message}"));
                }
            });
        }
        let errors = Arc::new(Mutex::new(Vec::new()));
        {
            let errors = errors.clone();
            device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
                if let Ok(mut v) = errors.lock() {
                    v.push(e.to_string());
                }
            }));
        }

        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let source = vehicle_shader_source();
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("vehicle.wgsl"),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        });
        let storage = |binding: u32, read_only: bool| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("isdlab bindings"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage(1, true),
                storage(2, true),
                storage(3, true),
                storage(4, false),
                storage(5, false),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("isdlab pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("isdlab integrate"),
            layout: Some(&pipeline_layout),
            module: &module,
            entry_point: Some("integrate"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            cache: None,
        });
        if let Some(err) = pollster::block_on(scope.pop()) {
            return Err(GpuError::Shader(err.to_string()));
        }
        Ok(GpuBackend {
            _instance: instance,
            device,
            queue,
            pipeline,
            layout,
            adapter: summary,
            limits,
            lost,
            errors,
            pool: HashMap::new(),
            steps_per_submit: 250,
            timeout: Duration::from_secs(600),
            max_lanes_per_chunk: 65_536,
            progress: None,
        })
    }

    /// Destroys the device (releases the GPU); every later call returns
    /// [`GpuError::DeviceLost`].
    pub fn destroy(&mut self) {
        self.pool.clear();
        self.device.destroy();
        if let Ok(mut l) = self.lost.lock() {
            if l.is_none() {
                *l = Some("the device was destroyed".into());
            }
        }
    }

    /// The adapter in use.
    pub fn adapter(&self) -> &AdapterSummary {
        &self.adapter
    }

    /// Reports progress after every submission.
    pub fn set_progress(&mut self, f: Option<ProgressFn>) {
        self.progress = f;
    }

    fn check_health(&self) -> Result<(), GpuError> {
        if let Some(msg) = self.lost.lock().ok().and_then(|l| l.clone()) {
            return Err(GpuError::DeviceLost(msg));
        }
        if let Ok(mut errs) = self.errors.lock() {
            if !errs.is_empty() {
                let msg = errs.join("; ");
                errs.clear();
                return Err(GpuError::Validation(msg));
            }
        }
        Ok(())
    }

    fn wait(&self, index: wgpu::SubmissionIndex) -> Result<(), GpuError> {
        match self.device.poll(wgpu::PollType::Wait {
            submission_index: Some(index),
            timeout: Some(self.timeout),
        }) {
            Ok(_) => self.check_health(),
            Err(wgpu::PollError::Timeout) => {
                self.check_health()?;
                Err(GpuError::Timeout {
                    timeout_s: self.timeout.as_secs_f64(),
                })
            }
            Err(e) => {
                self.check_health()?;
                Err(GpuError::Validation(e.to_string()))
            }
        }
    }

    /// A pooled buffer of at least `size` bytes (reused across batches).
    fn buffer(&mut self, name: &'static str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
        let size = size.max(16).next_multiple_of(16);
        if let Some(b) = self.pool.get(name) {
            if b.size >= size {
                return b.buffer.clone();
            }
        }
        let buffer = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(name),
            size,
            usage,
            mapped_at_creation: false,
        });
        self.pool.insert(
            name,
            PooledBuffer {
                buffer: buffer.clone(),
                size,
            },
        );
        buffer
    }

    fn read_back(&mut self, src: &wgpu::Buffer, bytes: u64) -> Result<Vec<f32>, GpuError> {
        let staging = self.buffer(
            "readback",
            bytes,
            wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        );
        let mut enc = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("readback"),
            });
        enc.copy_buffer_to_buffer(src, 0, &staging, 0, bytes);
        let idx = self.queue.submit([enc.finish()]);
        self.wait(idx)?;
        let slice = staging.slice(0..bytes);
        let (tx, rx) = mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        let idx = self.queue.submit([]);
        self.wait(idx)?;
        match rx.recv_timeout(self.timeout) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(GpuError::Readback(e.to_string())),
            Err(_) => {
                return Err(GpuError::Timeout {
                    timeout_s: self.timeout.as_secs_f64(),
                })
            }
        }
        let data = {
            let view = slice
                .get_mapped_range()
                .map_err(|e| GpuError::Readback(e.to_string()))?;
            bytemuck::cast_slice::<u8, f32>(&view).to_vec()
        };
        staging.unmap();
        Ok(data)
    }

    /// Evaluates a batch; `traced` lanes (indices) also return their state
    /// every `trace_every` steps.
    pub fn evaluate_traced(
        &mut self,
        cfg: &Config,
        lanes: &[Lane],
        traced: &[usize],
        trace_every: usize,
    ) -> Result<(Vec<LaneResult>, Traces), EngineError> {
        cfg.validate()?;
        self.check_health()?;
        let ctx = ModelContext::new(cfg);
        let total_steps = step_count(cfg);
        if total_steps >= (1 << 24) {
            return Err(GpuError::TooLarge(format!(
                "{total_steps} steps; the GPU path counts steps in f32, at most 16 777 215"
            ))
            .into());
        }
        let h = cfg.integrator.dt;
        // Lanes that share a topology and parameters (Monte Carlo over road
        // seeds) share one realisation: build each distinct model once.
        let mut model_of: Vec<usize> = Vec::with_capacity(lanes.len());
        let mut distinct: Vec<usize> = Vec::new();
        {
            let mut seen: HashMap<(String, [u64; 8]), usize> = HashMap::new();
            for (i, l) in lanes.iter().enumerate() {
                let p = &l.params;
                let key = (
                    l.topology.expression.clone(),
                    [
                        p.support_spring_front.to_bits(),
                        p.support_spring_rear.to_bits(),
                        p.spring_front().to_bits(),
                        p.spring_rear().to_bits(),
                        p.damper_front.to_bits(),
                        p.damper_rear.to_bits(),
                        p.inerter_front.to_bits(),
                        p.inerter_rear.to_bits(),
                    ],
                );
                let next = distinct.len();
                let id = *seen.entry(key).or_insert(next);
                if id == next {
                    distinct.push(i);
                }
                model_of.push(id);
            }
        }
        let models: Vec<LaneModel> = distinct
            .par_iter()
            .map(|&i| LaneModel::build(&lanes[i], h))
            .collect::<Result<_, _>>()?;
        let mut seeds: Vec<u64> = lanes.iter().map(|l| l.road_seed).collect();
        seeds.sort_unstable();
        seeds.dedup();
        let roads: Vec<RoadProfile> = seeds
            .par_iter()
            .map(|&s| make_road(cfg, &ctx, s))
            .collect::<Result<_, _>>()?;
        let road_of: HashMap<u64, usize> = seeds.iter().enumerate().map(|(i, s)| (*s, i)).collect();
        let ctx_data = pack_context(&ctx, cfg);
        let x0 = initial_state(&ctx, &cfg.initial);

        // Lane chunks: bounded by the binding limit for lanes, records and roads.
        let max_binding = self
            .limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size);
        let lanes_cap = (max_binding / (lix::STRIDE as u64 * 4))
            .min(max_binding / (rix::STRIDE as u64 * 4))
            .min(self.max_lanes_per_chunk as u64)
            .min(65_535 * WORKGROUP_SIZE as u64 * 64)
            .max(1) as usize;
        let trace_rows = total_steps / trace_every.max(1) + 2;
        let trace_lane_bytes = (trace_rows * N_STATE * 4) as u64;
        let mut chunks: Vec<std::ops::Range<usize>> = Vec::new();
        {
            let mut start = 0;
            let mut road_bytes = 0u64;
            let mut trace_bytes = 0u64;
            let mut seen: std::collections::HashSet<u64> = std::collections::HashSet::new();
            for i in 0..lanes.len() {
                let seed = lanes[i].road_seed;
                let road_size = (roads[road_of[&seed]].len_samples() * 2 * 4) as u64;
                let rb = if seen.contains(&seed) { 0 } else { road_size };
                let tb = if traced.contains(&i) {
                    trace_lane_bytes
                } else {
                    0
                };
                if rb > max_binding || tb > max_binding {
                    return Err(GpuError::TooLarge(format!(
                        "lane {i}: its road or trace exceeds the {max_binding}-byte binding limit"
                    ))
                    .into());
                }
                if i > start
                    && (i - start >= lanes_cap
                        || road_bytes + rb > max_binding
                        || trace_bytes + tb > max_binding)
                {
                    chunks.push(start..i);
                    start = i;
                    road_bytes = 0;
                    trace_bytes = 0;
                    seen.clear();
                }
                if seen.insert(seed) {
                    road_bytes += road_size;
                }
                trace_bytes += tb;
            }
            if start < lanes.len() {
                chunks.push(start..lanes.len());
            }
        }

        let total_work = lanes.len() as u64 * (total_steps as u64 + 1);
        let mut done_work = 0u64;
        let mut results = Vec::with_capacity(lanes.len());
        let mut traces = HashMap::new();
        let ctx_buf = self
            .device
            .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("model constants"),
                contents: bytemuck::cast_slice(&ctx_data),
                usage: wgpu::BufferUsages::STORAGE,
            });
        for range in chunks {
            let n = range.len();
            // Roads of this chunk.
            let mut road_data: Vec<f32> = Vec::new();
            let mut road_offset: HashMap<u64, (u32, u32)> = HashMap::new();
            for l in &lanes[range.clone()] {
                if let std::collections::hash_map::Entry::Vacant(e) = road_offset.entry(l.road_seed)
                {
                    let r = &roads[road_of[&l.road_seed]];
                    e.insert((road_data.len() as u32, r.len_samples() as u32));
                    road_data.extend(r.left_f32());
                    road_data.extend(r.right_f32());
                }
            }
            // Lanes and initial records.
            let chunk_traced: Vec<usize> = traced
                .iter()
                .copied()
                .filter(|t| range.contains(t))
                .collect();
            let mut lane_data = vec![0u32; n * lix::STRIDE];
            let mut record_data = vec![0f32; n * rix::STRIDE];
            for (j, li) in range.clone().enumerate() {
                let (off, len) = road_offset[&lanes[li].road_seed];
                let slot = chunk_traced
                    .iter()
                    .position(|&t| t == li)
                    .map(|p| p as u32)
                    .unwrap_or(lix::NO_TRACE);
                pack_lane(
                    &models[model_of[li]],
                    off,
                    len,
                    slot,
                    &mut lane_data[j * lix::STRIDE..(j + 1) * lix::STRIDE],
                );
                for (k, v) in x0.iter().enumerate() {
                    record_data[j * rix::STRIDE + rix::X + k] = *v as f32;
                }
            }
            let trace_len = (chunk_traced.len() * trace_rows * N_STATE).max(4);
            let lanes_bytes = (lane_data.len() * 4) as u64;
            let records_bytes = (record_data.len() * 4) as u64;
            let road_bytes = (road_data.len().max(4) * 4) as u64;
            let trace_bytes = (trace_len * 4) as u64;
            let storage_dst = wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST;
            let lanes_buf = self.buffer("lanes", lanes_bytes, storage_dst);
            let road_buf = self.buffer("roads", road_bytes, storage_dst);
            let records_buf = self.buffer(
                "records",
                records_bytes,
                storage_dst | wgpu::BufferUsages::COPY_SRC,
            );
            let trace_buf = self.buffer(
                "trace",
                trace_bytes,
                storage_dst | wgpu::BufferUsages::COPY_SRC,
            );
            let chunk_buf = self.buffer(
                "chunk uniform",
                32,
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            );
            self.queue
                .write_buffer(&lanes_buf, 0, bytemuck::cast_slice(&lane_data));
            if !road_data.is_empty() {
                self.queue
                    .write_buffer(&road_buf, 0, bytemuck::cast_slice(&road_data));
            }
            self.queue
                .write_buffer(&records_buf, 0, bytemuck::cast_slice(&record_data));
            let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("isdlab chunk"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: bind(&chunk_buf, 32),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: bind(&ctx_buf, (ctx_data.len() * 4) as u64),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: bind(&lanes_buf, lanes_bytes),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: bind(&road_buf, road_bytes),
                    },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: bind(&records_buf, records_bytes),
                    },
                    wgpu::BindGroupEntry {
                        binding: 5,
                        resource: bind(&trace_buf, trace_bytes),
                    },
                ],
            });
            let groups = (n as u32).div_ceil(WORKGROUP_SIZE);
            let gx = groups.min(self.limits.max_compute_workgroups_per_dimension.max(1));
            let gy = groups.div_ceil(gx);
            let lanes_per_row = gx * WORKGROUP_SIZE;
            let spp = self.steps_per_submit.max(1) as usize;
            let mut first = 0usize;
            while first <= total_steps {
                let info: [u32; 8] = [
                    first as u32,
                    spp as u32,
                    total_steps as u32,
                    n as u32,
                    if chunk_traced.is_empty() {
                        0
                    } else {
                        trace_every.max(1) as u32
                    },
                    trace_rows as u32,
                    lanes_per_row,
                    0,
                ];
                self.queue
                    .write_buffer(&chunk_buf, 0, bytemuck::cast_slice(&info));
                let mut enc = self
                    .device
                    .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                        label: Some("integrate"),
                    });
                {
                    let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                        label: Some("integrate"),
                        timestamp_writes: None,
                    });
                    pass.set_pipeline(&self.pipeline);
                    pass.set_bind_group(0, &bind_group, &[]);
                    pass.dispatch_workgroups(gx, gy, 1);
                }
                let idx = self.queue.submit([enc.finish()]);
                self.wait(idx)?;
                let steps_now = spp.min(total_steps + 1 - first);
                done_work += n as u64 * steps_now as u64;
                if let Some(p) = self.progress.as_mut() {
                    p(Progress {
                        lane_steps_done: done_work,
                        lane_steps_total: total_work,
                    });
                }
                first += spp;
            }
            let rec = self.read_back(&records_buf, records_bytes)?;
            for j in 0..n {
                let r = &rec[j * rix::STRIDE..(j + 1) * rix::STRIDE];
                // Every step must have run: a driver that cuts a loop short
                // (llvmpipe caps dynamic loop iterations) is an error, not a
                // silently wrong result.
                if r[rix::DIVERGED] == 0.0 && r[rix::SAMPLES] as usize != total_steps + 1 {
                    return Err(GpuError::Validation(format!(
                        "lane {}: the GPU ran {} of {} samples; the driver ended the integration loop early (try fewer steps per submission)",
                        range.start + j,
                        r[rix::SAMPLES],
                        total_steps + 1
                    ))
                    .into());
                }
                results.push(decode_record(r, h));
            }
            if !chunk_traced.is_empty() {
                let tr = self.read_back(&trace_buf, trace_bytes)?;
                for (slot, &li) in chunk_traced.iter().enumerate() {
                    let res = results[li];
                    let last_step = res
                        .diverged_at_s
                        .map(|t| (t / h).round() as usize - 1)
                        .unwrap_or(total_steps);
                    let mut rows = Vec::new();
                    for k in (0..=total_steps)
                        .filter(|k| k % trace_every.max(1) == 0 || *k == total_steps)
                    {
                        if k > last_step {
                            break;
                        }
                        let row = if k == total_steps {
                            trace_rows - 1
                        } else {
                            k / trace_every.max(1)
                        };
                        let base = (slot * trace_rows + row) * N_STATE;
                        let mut x = [0.0; N_STATE];
                        for (q, v) in x.iter_mut().enumerate() {
                            *v = tr[base + q] as f64;
                        }
                        rows.push((k as f64 * h, x));
                    }
                    traces.insert(li, rows);
                }
            }
        }
        Ok((results, traces))
    }

    /// A lane's time series from its GPU state history: the states are the
    /// GPU's (f32), the derived signals are evaluated from them on the host.
    pub fn trace_to_timeseries(
        cfg: &Config,
        lane: &Lane,
        rows: &[(f64, State)],
        every: usize,
    ) -> Result<TimeSeries, EngineError> {
        let ctx = ModelContext::new(cfg);
        let model = LaneModel::build(lane, cfg.integrator.dt)?;
        let road = make_road(cfg, &ctx, lane.road_seed)?;
        let mut ts = TimeSeries::new(every.max(1));
        for (t, x) in rows {
            let ev = derivatives(&ctx, &model, &road, *t, x);
            ts.push(*t, x, &ev.signals);
        }
        Ok(ts)
    }
}

fn bind(b: &wgpu::Buffer, size: u64) -> wgpu::BindingResource<'_> {
    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
        buffer: b,
        offset: 0,
        size: std::num::NonZeroU64::new(size),
    })
}

/// Metrics of one lane from its record.
fn decode_record(r: &[f32], dt: f64) -> LaneResult {
    if r[rix::DIVERGED] != 0.0 {
        return LaneResult {
            metrics: Metrics::nan(),
            diverged: true,
            diverged_at_s: Some(r[rix::DIVERGED_STEP] as f64 * dt),
        };
    }
    let n = (r[rix::SAMPLES] as f64).max(1.0);
    let rms = |k: usize| ((r[rix::SUMS + k] as f64) / n).sqrt();
    LaneResult {
        metrics: Metrics {
            body_acc_rms: rms(0),
            roll_acc_rms: rms(1),
            pitch_acc_rms: rms(2),
            sws_rms: rms(3),
            dtl_rms: rms(4),
            ltr_peak: r[rix::PEAKS] as f64,
            roll_angle_peak: r[rix::PEAKS + 1] as f64,
            roll_acc_peak: r[rix::PEAKS + 2] as f64,
            final_speed: r[rix::X + U] as f64,
        },
        diverged: false,
        diverged_at_s: None,
    }
}

/// Manoeuvre kind code of the shader.
fn maneuver_code(k: ManeuverKind) -> f32 {
    match k {
        ManeuverKind::StepSteerBrake => 0.0,
        ManeuverKind::FishhookBrake => 1.0,
        ManeuverKind::Straight => 2.0,
        ManeuverKind::BrakeToStop => 3.0,
        ManeuverKind::StepSteer => 4.0,
    }
}

/// The model-constants buffer.
pub fn pack_context(ctx: &ModelContext, cfg: &Config) -> Vec<f32> {
    let v = &ctx.vehicle;
    let t = &ctx.tire;
    let m = &ctx.maneuver;
    let mut c = vec![0f32; cix::LEN];
    c[cix::DT] = cfg.integrator.dt as f32;
    c[cix::TOTAL_MASS] = v.total_mass as f32;
    c[cix::SPRUNG_MASS] = v.sprung_mass as f32;
    for i in 0..4 {
        c[cix::UNSPRUNG_MASS + i] = ctx.unsprung_mass[i] as f32;
        c[cix::CORNER_X + i] = ctx.corner_x[i] as f32;
        c[cix::CORNER_Y + i] = ctx.corner_y[i] as f32;
        c[cix::STATIC_LOAD + i] = ctx.static_load[i] as f32;
    }
    c[cix::H1] = v.h1 as f32;
    c[cix::H2] = v.h2 as f32;
    c[cix::H3] = v.h3 as f32;
    c[cix::ROLL_INERTIA] = v.roll_inertia as f32;
    c[cix::PITCH_INERTIA] = v.pitch_inertia as f32;
    c[cix::YAW_INERTIA] = v.yaw_inertia as f32;
    c[cix::WHEEL_INERTIA] = v.wheel_inertia as f32;
    c[cix::WHEEL_RADIUS] = v.wheel_radius as f32;
    c[cix::TIRE_STIFFNESS] = v.tire_stiffness as f32;
    c[cix::ROLL_STIFFNESS_FRONT] = v.roll_stiffness_front as f32;
    c[cix::ROLL_STIFFNESS_REAR] = v.roll_stiffness_rear as f32;
    c[cix::TRACK_FRONT] = v.track_front as f32;
    c[cix::TRACK_REAR] = v.track_rear as f32;
    c[cix::BRAKE_SPIN_THRESHOLD] = v.brake_spin_threshold as f32;
    for (base, mf) in [
        (cix::TIRE_FX, &t.fx),
        (cix::TIRE_FY, &t.fy),
        (cix::TIRE_MZ, &t.mz),
    ] {
        c[base] = mf.b as f32;
        c[base + 1] = mf.c as f32;
        c[base + 2] = mf.e as f32;
        c[base + 3] = mf.mu as f32;
    }
    c[cix::TIRE_LOW_SPEED] = t.low_speed as f32;
    c[cix::MAN_KIND] = maneuver_code(m.kind);
    c[cix::MAN_START] = m.start_s as f32;
    c[cix::MAN_STEER] = m.steer_deg.to_radians() as f32;
    c[cix::MAN_STEER_RAMP] = m.steer_ramp_s as f32;
    c[cix::MAN_STEER_RATE] = m.steer_rate_deg_s.to_radians() as f32;
    c[cix::MAN_HOLD1] = m.fishhook_hold1_s as f32;
    c[cix::MAN_HOLD2] = m.fishhook_hold2_s as f32;
    c[cix::MAN_BRAKE_FRONT] = m.brake_front_nm as f32;
    c[cix::MAN_BRAKE_REAR] = m.brake_rear_nm as f32;
    c[cix::MAN_BRAKE_RAMP] = m.brake_ramp_s as f32;
    c[cix::ROAD_SPACING] = cfg.road.spacing_m as f32;
    c[cix::ONE] = 1.0;
    c
}

fn pack_network(n: &CornerNetwork, out: &mut [u32]) {
    let f = |v: f64| (v as f32).to_bits();
    out[nix::ORDER] = f(n.order as f64);
    out[nix::INERTANCE] = f(n.inertance);
    out[nix::DAMPING] = f(n.damping);
    out[nix::STIFFNESS] = f(n.stiffness);
    for r in 0..NET_MAX {
        out[nix::OUTPUT + r] = f(n.output[r]);
        out[nix::P_HALF_B + r] = f(n.p_half_b[r]);
        out[nix::W1_B + r] = f(n.w1_b[r]);
        out[nix::W2_B + r] = f(n.w2_b[r]);
        out[nix::W4_B + r] = f(n.w4_b[r]);
        for c in 0..NET_MAX {
            out[nix::EXP_FULL + r * NET_MAX + c] = f(n.exp_full[r][c]);
            out[nix::EXP_HALF + r * NET_MAX + c] = f(n.exp_half[r][c]);
        }
    }
}

/// One lane's packed words.
fn pack_lane(model: &LaneModel, road_offset: u32, road_len: u32, trace_slot: u32, out: &mut [u32]) {
    out[lix::ROAD_OFFSET] = road_offset;
    out[lix::ROAD_LEN] = road_len;
    out[lix::TRACE_SLOT] = trace_slot;
    pack_network(
        &model.corners[0],
        &mut out[lix::NETS..lix::NETS + nix::STRIDE],
    );
    pack_network(
        &model.corners[2],
        &mut out[lix::NETS + nix::STRIDE..lix::NETS + 2 * nix::STRIDE],
    );
}

impl BatchEvaluator for GpuBackend {
    fn backend_name(&self) -> &'static str {
        "gpu"
    }

    fn evaluate(&mut self, cfg: &Config, lanes: &[Lane]) -> Result<Vec<LaneResult>, EngineError> {
        let (r, _) = self.evaluate_traced(cfg, lanes, &[], 1)?;
        Ok(r)
    }
}
