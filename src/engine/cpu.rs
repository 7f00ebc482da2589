//! The CPU reference backend: f64, one lane per rayon task.
//!
//! Integration: fixed step ETDRK4 (`crate::engine::exponential`) over the
//! whole state. Mechanical states see L = 0, i.e. classical RK4; network
//! states use their exact e^{A dt} and φ-functions; wheel spins use the
//! local slip stiffness λ_i frozen at the start of each step.

use std::sync::Arc;

use rayon::prelude::*;

use crate::config::Config;
use crate::engine::batch::{BatchCache, BatchEvaluator, BatchRoads, LaneResult};
use crate::engine::comfort::{seat_acceleration, RunningRms, SeatFilter, SeatWeightings};
use crate::engine::dynamics::{
    derivatives, initial_state, stage_derivatives, wheel_spin_rates, Evaluation, ModelContext,
    StageEvaluation,
};
use crate::engine::error::EngineError;
use crate::engine::exponential::scalar_etd;
use crate::engine::lane::{Lane, LaneModel};
use crate::engine::metrics::MetricAccumulator;
use crate::engine::roundoff::{Exact, F32Roundoff, Rounding};
use crate::engine::state::*;
use crate::engine::timeseries::TimeSeries;
use crate::model::road::RoadProfile;

/// One ETDRK4 step from `x` at time `t`; `k1` is the evaluation at (t, x).
pub fn step(
    ctx: &ModelContext,
    lane: &LaneModel,
    road: &RoadProfile,
    t: f64,
    h: f64,
    x: &State,
    k1: &Evaluation,
) -> State {
    step_with(ctx, lane, road, t, h, x, k1, &mut Exact)
}

/// [`step`] rounding as `rounding` says: the stage states a, b, c and the
/// times they are evaluated at, and the carried network states (see
/// [`crate::engine::roundoff`]). With [`Exact`] it is [`step`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn step_with<R: Rounding>(
    ctx: &ModelContext,
    lane: &LaneModel,
    road: &RoadProfile,
    t: f64,
    h: f64,
    x: &State,
    k1: &Evaluation,
    rounding: &mut R,
) -> State {
    let lam = wheel_spin_rates(ctx, k1);
    let w = lam.map(|l| scalar_etd(l, h));
    // N(x) for the wheels: ω̇ − λ ω.
    let n_wheel =
        |deriv: &[f64; N_DERIV], st: &State, i: usize| deriv[OMEGA + i] - lam[i] * st[OMEGA + i];

    // Stage a
    let mut a = *x;
    for k in 0..N_MECH {
        a[k] = x[k] + 0.5 * h * k1.deriv[k];
    }
    for i in 0..4 {
        a[OMEGA + i] = w[i].exp_half * x[OMEGA + i] + w[i].p_half * n_wheel(&k1.deriv, x, i);
        let o = NET + i * NET_MAX;
        lane.corners[i].stage(
            &x[o..o + NET_MAX],
            k1.strut_velocity[i],
            &mut a[o..o + NET_MAX],
        );
    }
    rounding.state(&mut a);
    let k2: StageEvaluation = stage_derivatives(ctx, lane, road, rounding.time(t + 0.5 * h), &a);

    // Stage b
    let mut b = *x;
    for k in 0..N_MECH {
        b[k] = x[k] + 0.5 * h * k2.deriv[k];
    }
    for i in 0..4 {
        b[OMEGA + i] = w[i].exp_half * x[OMEGA + i] + w[i].p_half * n_wheel(&k2.deriv, &a, i);
        let o = NET + i * NET_MAX;
        lane.corners[i].stage(
            &x[o..o + NET_MAX],
            k2.strut_velocity[i],
            &mut b[o..o + NET_MAX],
        );
    }
    rounding.state(&mut b);
    let k3 = stage_derivatives(ctx, lane, road, rounding.time(t + 0.5 * h), &b);

    // Stage c
    let mut c = *x;
    for k in 0..N_MECH {
        c[k] = x[k] + h * k3.deriv[k];
    }
    for i in 0..4 {
        let n1 = n_wheel(&k1.deriv, x, i);
        let n3 = n_wheel(&k3.deriv, &b, i);
        c[OMEGA + i] = w[i].exp_half * a[OMEGA + i] + w[i].p_half * (2.0 * n3 - n1);
        let o = NET + i * NET_MAX;
        let input = 2.0 * k3.strut_velocity[i] - k1.strut_velocity[i];
        lane.corners[i].stage(&a[o..o + NET_MAX], input, &mut c[o..o + NET_MAX]);
    }
    rounding.state(&mut c);
    let k4 = stage_derivatives(ctx, lane, road, rounding.time(t + h), &c);

    // Combination
    let mut next = *x;
    for k in 0..N_MECH {
        next[k] =
            x[k] + h / 6.0 * (k1.deriv[k] + 2.0 * k2.deriv[k] + 2.0 * k3.deriv[k] + k4.deriv[k]);
    }
    for i in 0..4 {
        let n1 = n_wheel(&k1.deriv, x, i);
        let n2 = n_wheel(&k2.deriv, &a, i);
        let n3 = n_wheel(&k3.deriv, &b, i);
        let n4 = n_wheel(&k4.deriv, &c, i);
        // e^{λh} ω + ... written as ω + [(e^{λh} − 1) ω + ...], the form the
        // f32 shader needs for its compensated update.
        next[OMEGA + i] = x[OMEGA + i]
            + (w[i].exp_full_m1 * x[OMEGA + i] + w[i].w1 * n1 + w[i].w2 * (n2 + n3) + w[i].w4 * n4);
        let o = NET + i * NET_MAX;
        let inputs = [
            k1.strut_velocity[i],
            k2.strut_velocity[i],
            k3.strut_velocity[i],
            k4.strut_velocity[i],
        ];
        lane.corners[i].advance(&x[o..o + NET_MAX], inputs, &mut next[o..o + NET_MAX]);
    }
    // The kernel carries the network states in plain f32; the others with
    // a compensation (not rounded here).
    rounding.state(&mut next[NET..]);
    next
}

/// Options of a single run.
#[derive(Clone, Copy, Debug, Default)]
pub struct RunOptions {
    /// Record a time-series row every this many steps (None: no time series).
    pub record_every: Option<usize>,
    /// Round as f32 would, from this seed (`F32Roundoff`; None: the f64
    /// reference, exactly).
    pub roundoff: Option<u64>,
}

pub(crate) use crate::engine::batch::make_road;
pub(crate) use crate::engine::batch::{is_diverged, step_count};

/// Simulates one lane on a given road.
pub fn simulate_lane(
    cfg: &Config,
    ctx: &ModelContext,
    lane: &Lane,
    road: &RoadProfile,
    opts: RunOptions,
) -> Result<(LaneResult, Option<TimeSeries>), EngineError> {
    match opts.roundoff {
        None => simulate_lane_with(cfg, ctx, lane, road, opts, &mut Exact),
        Some(seed) => simulate_lane_with(cfg, ctx, lane, road, opts, &mut F32Roundoff::new(seed)),
    }
}

fn simulate_lane_with<R: Rounding>(
    cfg: &Config,
    ctx: &ModelContext,
    lane: &Lane,
    road: &RoadProfile,
    opts: RunOptions,
    rounding: &mut R,
) -> Result<(LaneResult, Option<TimeSeries>), EngineError> {
    let h = cfg.integrator.dt;
    let mut model = LaneModel::build(lane, &ctx.vehicle, h)?;
    // The kernel's constants, road and initial state are f32, rounded once.
    let (rounded_ctx, rounded_road);
    let (ctx, road) = if R::EXACT {
        (ctx, road)
    } else {
        model.round_constants(rounding);
        rounded_ctx = ctx.rounded(rounding);
        rounded_road = road.with_samples_mapped(|v| rounding.state(v));
        (&rounded_ctx, &rounded_road)
    };
    let n = step_count(cfg);
    let mut x = initial_state(ctx, &cfg.initial);
    rounding.state(&mut x);
    let mut acc = MetricAccumulator::default();
    let weightings = SeatWeightings::for_step(h);
    let mut seat = SeatFilter::default();
    let mut running = RunningRms::new(h);
    let mut ts = opts
        .record_every
        .map(|every| TimeSeries::new(every.max(1), h));
    let mut diverged_at = None;
    for k in 0..=n {
        let t = k as f64 * h;
        // The state the step's first evaluation sees (the kernel's f32
        // value of its compensated state).
        let seen;
        let xe: &State = if R::EXACT {
            &x
        } else {
            let mut c = x;
            rounding.state(&mut c);
            seen = c;
            &seen
        };
        let ev = derivatives(ctx, &model, road, rounding.time(t), xe);
        // The seat's filters run from t = 0; the metrics take the window.
        let at_seat = seat_acceleration(ctx.seat, xe, &ev);
        let weighted = seat.sample(&weightings, at_seat);
        let run = running.sample(k, weighted[2]);
        if k >= ctx.metrics_first_sample {
            acc.add(&ev.signals, xe[PHI], &weighted, run);
        }
        if let Some(ts) = ts.as_mut() {
            ts.push_accelerations(&ev.signals);
            if k % ts.every == 0 || k == n {
                ts.push(t, &x, &ev.signals, &at_seat, &weighted);
            }
        }
        if k == n {
            break;
        }
        let next = step_with(ctx, &model, road, t, h, &x, &ev, rounding);
        if is_diverged(&next) {
            diverged_at = Some(t + h);
            break;
        }
        x = next;
    }
    let result = match diverged_at {
        Some(td) => LaneResult {
            metrics: crate::engine::metrics::Metrics::nan(),
            diverged: true,
            diverged_at_s: Some(td),
        },
        None => LaneResult {
            metrics: acc.finish(&x, h, &ctx.comfort_k),
            diverged: false,
            diverged_at_s: None,
        },
    };
    Ok((result, ts))
}

/// Called with (lanes done, lanes total) as a batch progresses.
pub type LaneProgress = Arc<dyn Fn(usize, usize) + Send + Sync>;

/// The CPU backend.
#[derive(Default)]
pub struct CpuBackend {
    /// Worker threads (None: rayon's default, all cores).
    pool: Option<Arc<rayon::ThreadPool>>,
    progress: Option<LaneProgress>,
    stop: Option<Arc<std::sync::atomic::AtomicBool>>,
    cache: BatchCache,
}

impl std::fmt::Debug for CpuBackend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CpuBackend")
            .field(
                "threads",
                &self.pool.as_ref().map(|p| p.current_num_threads()),
            )
            .finish()
    }
}

impl CpuBackend {
    pub fn new() -> CpuBackend {
        CpuBackend {
            pool: None,
            progress: None,
            stop: None,
            cache: BatchCache::default(),
        }
    }

    /// Reports progress after every finished lane.
    pub(crate) fn set_progress(&mut self, progress: Option<LaneProgress>) {
        self.progress = progress;
    }

    /// A backend limited to `threads` worker threads.
    pub(crate) fn with_threads(threads: usize) -> Result<CpuBackend, EngineError> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads.max(1))
            .build()
            .map_err(|e| EngineError::BackendUnavailable {
                backend: "cpu".into(),
                reason: e.to_string(),
            })?;
        Ok(CpuBackend {
            pool: Some(Arc::new(pool)),
            progress: None,
            stop: None,
            cache: BatchCache::default(),
        })
    }

    /// The number of worker threads batches run on.
    pub(crate) fn threads(&self) -> usize {
        self.pool
            .as_ref()
            .map(|p| p.current_num_threads())
            .unwrap_or_else(rayon::current_num_threads)
    }

    /// Runs `jobs` (a lane index into `lanes`, and the run's rounding
    /// seed: None for the reference) in parallel, in order.
    fn run(
        &self,
        cfg: &Config,
        lanes: &[Lane],
        batch: &BatchRoads,
        jobs: &[(usize, Option<u64>)],
    ) -> Result<Vec<LaneResult>, EngineError> {
        let done = std::sync::atomic::AtomicUsize::new(0);
        jobs.par_iter()
            .map(|&(i, roundoff)| {
                if crate::engine::batch::stop_requested(&self.stop) {
                    return Err(EngineError::Interrupted);
                }
                let r = simulate_lane(
                    cfg,
                    &batch.ctx,
                    &lanes[i],
                    &batch.roads[batch.road_of[i]],
                    RunOptions {
                        roundoff,
                        ..RunOptions::default()
                    },
                )
                .map(|(r, _)| r);
                if let Some(p) = &self.progress {
                    p(
                        done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                        jobs.len(),
                    );
                }
                r
            })
            .collect()
    }

    fn evaluate_jobs(
        &mut self,
        cfg: &Config,
        lanes: &[Lane],
        jobs: &[(usize, Option<u64>)],
    ) -> Result<Vec<LaneResult>, EngineError> {
        let batch = match self.pool.clone() {
            Some(pool) => pool.install(|| self.cache.roads(cfg, lanes))?,
            None => self.cache.roads(cfg, lanes)?,
        };
        match &self.pool {
            Some(pool) => pool.install(|| self.run(cfg, lanes, &batch, jobs)),
            None => self.run(cfg, lanes, &batch, jobs),
        }
    }

    /// The f32 roundoff ensemble of `lanes`: each lane run `members` times
    /// rounding as f32 would ([`crate::engine::roundoff`]), member `j` of
    /// lane `i` from the stream `F32Roundoff::member_seed(seed, i, j)`.
    /// Every run of the ensemble is one job of one parallel batch. Returns
    /// `members` results per lane, lane by lane.
    pub fn evaluate_roundoff(
        &mut self,
        cfg: &Config,
        lanes: &[Lane],
        members: usize,
        seed: u64,
    ) -> Result<Vec<Vec<LaneResult>>, EngineError> {
        self.evaluate_roundoff_at(cfg, lanes, 0, members, seed)
    }

    /// [`Self::evaluate_roundoff`] of `lanes` as lanes `first ..` of a
    /// larger batch (member `j` of `lanes[i]` from the stream of lane
    /// `first + i`): a batch's ensemble evaluated chunk by chunk is the same
    /// as evaluated whole, bit for bit.
    pub(crate) fn evaluate_roundoff_at(
        &mut self,
        cfg: &Config,
        lanes: &[Lane],
        first: usize,
        members: usize,
        seed: u64,
    ) -> Result<Vec<Vec<LaneResult>>, EngineError> {
        let jobs: Vec<(usize, Option<u64>)> = (0..lanes.len())
            .flat_map(|i| {
                (0..members).map(move |j| (i, Some(F32Roundoff::member_seed(seed, first + i, j))))
            })
            .collect();
        let mut flat = self.evaluate_jobs(cfg, lanes, &jobs)?.into_iter();
        Ok((0..lanes.len())
            .map(|_| flat.by_ref().take(members).collect())
            .collect())
    }
}

impl BatchEvaluator for CpuBackend {
    fn backend_name(&self) -> &'static str {
        "cpu"
    }

    /// Lane models are realised inside each lane's task, not cached: a
    /// realisation costs about 0.3 % of a 4 s lane, and a batch's models
    /// held at once would cost 3.6 kB a lane.
    fn evaluate(&mut self, cfg: &Config, lanes: &[Lane]) -> Result<Vec<LaneResult>, EngineError> {
        let jobs: Vec<(usize, Option<u64>)> = (0..lanes.len()).map(|i| (i, None)).collect();
        self.evaluate_jobs(cfg, lanes, &jobs)
    }

    fn set_stop(&mut self, stop: Option<Arc<std::sync::atomic::AtomicBool>>) {
        self.stop = stop;
    }
}
