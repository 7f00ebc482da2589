//! Ride comfort at the seat as ISO 2631-1 measures it: the seat point's
//! acceleration (docs/model.md §7.2), weighted by the standard's filters
//! ([`crate::dsp::iso2631`]) in the batch.
//!
//! **The seat's acceleration** is what an accelerometer fixed to the body
//! at r = (x, y, z) from the centre of gravity reads (body axes, x forward,
//! y left, z up; small angles, so the body axes are the vehicle's):
//!
//! ```text
//! a_P = a_G + α × r + ω × (ω × r) + g_body
//! a_G = (a_x, a_y, z̈_s),  ω = (φ̇, θ̇, r),  α = (φ̈, θ̈, ṙ),  g_body = (−g θ, g φ, 0)
//! ```
//!
//! The gravity term is the tilt a body-fixed accelerometer sees on its
//! horizontal axes (positive θ lowers the nose, positive φ raises the left
//! side); vertically the static 1 g is left out (the high-pass removes a
//! constant). The rotational axes are φ̈, θ̈, ṙ.
//!
//! **The filters** run on the samples the metrics take, one per step
//! boundary, from t = 0 (so their transients settle before a metrics
//! window that starts later). Between two samples the input is taken as
//! linear, and each filter's step is the exact solution of its linear
//! system for that input (the first-order hold, with the φ-functions of
//! the networks' exponential step, [`crate::engine::exponential`]):
//!
//! ```text
//! x_{k+1} = e^{hA} x_k + h φ1(hA) B u_k + h φ2(hA) B (u_{k+1} − u_k),   y_k = C x_k + D u_k
//! ```

use std::sync::{Arc, Mutex, OnceLock};

use crate::dsp::iso2631::Weighting;
use crate::engine::dynamics::Evaluation;
use crate::engine::exponential::hold_step;
use crate::engine::state::{State, PHI, PHI_DOT, R, THETA, THETA_DOT};
use crate::model::vehicle::GRAVITY;

/// The seat's axes, in the order of every array here: x, y, z, roll,
/// pitch, yaw.
pub(crate) const AXES: [&str; 6] = ["x", "y", "z", "roll", "pitch", "yaw"];

/// The weighting of each axis (ISO 2631-1 Table 1, seated, comfort).
pub(crate) const AXIS_WEIGHTING: [Weighting; 6] = [
    Weighting::Wd,
    Weighting::Wd,
    Weighting::Wk,
    Weighting::We,
    Weighting::We,
    Weighting::We,
];

/// The most states one axis's weighting has (Wk's four sections).
pub(crate) const MAX_AXIS_STATES: usize = 8;

/// The filters' states over the six axes.
pub(crate) const SEAT_STATES: usize = {
    let mut n = 0;
    let mut k = 0;
    while k < 6 {
        n += AXIS_WEIGHTING[k].states();
        k += 1;
    }
    n
};

/// The words of one seat's filters in the kernel's record: the states,
/// then the last sample of each axis.
pub(crate) const SEAT_WORDS: usize = SEAT_STATES + 6;

/// The coefficients of the six axes' steps in the kernel's order: per
/// axis Φ − I (row-major), g0, g1, C, D ([`SeatWeightings::kernel_coefficients`]).
pub(crate) const SEAT_COEFFICIENTS: usize = {
    let mut n = 0;
    let mut k = 0;
    while k < 6 {
        let s = AXIS_WEIGHTING[k].states();
        n += s * s + 3 * s + 1;
        k += 1;
    }
    n
};

/// One weighting's exact step for a linearly interpolated input:
/// x_{k+1} = Φ x_k + g0 u_k + g1 u_{k+1}, y_k = C x_k + D u_k. Padded with
/// zeros to [`MAX_AXIS_STATES`], so that a step is the same fixed-size
/// product on every axis.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct HeldWeighting {
    pub n: usize,
    /// Φ = e^{hA}, by rows.
    pub phi: [[f64; MAX_AXIS_STATES]; MAX_AXIS_STATES],
    /// g0 = h φ1(hA) B − g1.
    pub g0: [f64; MAX_AXIS_STATES],
    /// g1 = h φ2(hA) B.
    pub g1: [f64; MAX_AXIS_STATES],
    pub c: [f64; MAX_AXIS_STATES],
    pub d: f64,
}

impl HeldWeighting {
    /// The step of `w` for samples `h` s apart.
    pub(crate) fn new(w: Weighting, h: f64) -> HeldWeighting {
        let sys = w.state_space();
        let n = sys.n;
        let (phi, hp1, hp2) = hold_step(n, &sys.a, &sys.b, h);
        let pad = |v: &[f64]| std::array::from_fn(|i| if i < n { v[i] } else { 0.0 });
        HeldWeighting {
            n,
            phi: std::array::from_fn(|i| {
                std::array::from_fn(|j| if i < n && j < n { phi[i * n + j] } else { 0.0 })
            }),
            g0: std::array::from_fn(|i| if i < n { hp1[i] - hp2[i] } else { 0.0 }),
            g1: pad(&hp2),
            c: pad(&sys.c),
            d: sys.d,
        }
    }

    /// The columns row i of Φ can have non-zero: Φ of a cascade is block
    /// lower-triangular (a section sees only itself and those before it).
    pub(crate) fn row_width(i: usize) -> usize {
        2 * (i / 2 + 1)
    }

    /// Advances `x` from the sample u0 to the sample u1.
    pub(crate) fn advance(&self, x: &mut [f64; MAX_AXIS_STATES], u0: f64, u1: f64) {
        match self.n {
            6 => self.advance_n::<6>(x, u0, u1),
            8 => self.advance_n::<8>(x, u0, u1),
            _ => self.advance_n::<MAX_AXIS_STATES>(x, u0, u1),
        }
    }

    /// The step of an `N`-state weighting, over Φ's block lower triangle
    /// only (the rest is zero), unrolled for its size.
    #[inline(always)]
    fn advance_n<const N: usize>(&self, x: &mut [f64; MAX_AXIS_STATES], u0: f64, u1: f64) {
        let mut next = [0.0; MAX_AXIS_STATES];
        for i in 0..N {
            let w = HeldWeighting::row_width(i).min(N);
            let mut acc = self.g0[i] * u0 + self.g1[i] * u1;
            for j in 0..w {
                acc += self.phi[i][j] * x[j];
            }
            next[i] = acc;
        }
        *x = next;
    }

    /// The weighted value y = C x + D u.
    pub(crate) fn output(&self, x: &[f64; MAX_AXIS_STATES], u: f64) -> f64 {
        let mut y = self.d * u;
        for (c, v) in self.c.iter().zip(x.iter()) {
            y += c * v;
        }
        y
    }
}

/// The six axes' steps for one step size.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct SeatWeightings {
    pub axes: [HeldWeighting; 6],
}

impl SeatWeightings {
    pub(crate) fn new(h: f64) -> SeatWeightings {
        SeatWeightings {
            axes: AXIS_WEIGHTING.map(|w| HeldWeighting::new(w, h)),
        }
    }

    /// The steps for `h`, computed once per step size: every lane's run
    /// asks for them, and six matrix exponentials are worth keeping (the
    /// last few step sizes are kept).
    pub(crate) fn for_step(h: f64) -> Arc<SeatWeightings> {
        /// (step size's bits, its steps), oldest first.
        type Kept = Mutex<Vec<(u64, Arc<SeatWeightings>)>>;
        static KEPT: OnceLock<Kept> = OnceLock::new();
        let kept = KEPT.get_or_init(|| Mutex::new(Vec::new()));
        let mut kept = kept.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        if let Some((_, w)) = kept.iter().find(|(bits, _)| *bits == h.to_bits()) {
            return w.clone();
        }
        let w = Arc::new(SeatWeightings::new(h));
        if kept.len() >= 8 {
            kept.remove(0);
        }
        kept.push((h.to_bits(), w.clone()));
        w
    }

    /// The coefficients as the kernel reads them ([`SEAT_COEFFICIENTS`]):
    /// per axis Φ − I (row-major; the kernel adds the increment to the
    /// state, which keeps an f32 state's slow change), g0, g1, C, D.
    pub(crate) fn kernel_coefficients(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(SEAT_COEFFICIENTS);
        for a in &self.axes {
            let n = a.n;
            for (i, row) in a.phi.iter().enumerate().take(n) {
                out.extend(
                    row[..n]
                        .iter()
                        .enumerate()
                        .map(|(j, p)| if i == j { p - 1.0 } else { *p }),
                );
            }
            out.extend(&a.g0[..n]);
            out.extend(&a.g1[..n]);
            out.extend(&a.c[..n]);
            out.push(a.d);
        }
        out
    }
}

/// One seat's filters: their states and the last sample.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SeatFilter {
    x: [[f64; MAX_AXIS_STATES]; 6],
    last: Option<[f64; 6]>,
}

impl Default for SeatFilter {
    fn default() -> SeatFilter {
        SeatFilter {
            x: [[0.0; MAX_AXIS_STATES]; 6],
            last: None,
        }
    }
}

impl SeatFilter {
    /// Takes the next sample of the seat's acceleration and returns its
    /// weighted values (the first sample starts the filters at rest).
    pub(crate) fn sample(&mut self, w: &SeatWeightings, u: [f64; 6]) -> [f64; 6] {
        if let Some(last) = self.last {
            for (k, f) in w.axes.iter().enumerate() {
                f.advance(&mut self.x[k], last[k], u[k]);
            }
        }
        self.last = Some(u);
        std::array::from_fn(|k| w.axes[k].output(&self.x[k], u[k]))
    }
}

/// The running RMS's integration time τ, s (ISO 2631-1 §6.3.1, MTVV).
pub(crate) const RUNNING_RMS_S: f64 = 1.0;

/// The most blocks the running RMS's window holds.
pub(crate) const RUN_RING: usize = 100;

/// The words of the running RMS in the kernel's record: the block's sum,
/// the window's sum, then the ring of block sums.
pub(crate) const RUN_WORDS: usize = 2 + RUN_RING;

/// The running RMS of one signal by linear integration over τ
/// ([`RUNNING_RMS_S`]), ISO 2631-1 §6.3.1, for MTVV: the samples' squares
/// are summed in blocks of `block` samples and the window is the last
/// `blocks` blocks, so the running RMS at the end of each block is exact
/// (the rectangle rule of the other RMS values) without keeping every
/// sample. Before τ has passed the window holds zeros: the seat at rest
/// before t = 0.
#[derive(Clone, Debug)]
pub(crate) struct RunningRms {
    block: usize,
    blocks: usize,
    acc: f64,
    ring: [f64; RUN_RING],
}

impl RunningRms {
    /// The blocks of τ in steps of `dt`: (samples per block, blocks). The
    /// window, blocks × block × dt, is within half a block and half a step
    /// of τ, and is τ exactly where τ / dt is a whole number of blocks
    /// (1, 0.5, 2, 5, 10 ms, …).
    pub(crate) fn shape(dt: f64) -> (usize, usize) {
        let w = ((RUNNING_RMS_S / dt).round() as usize).max(1);
        let block = w.div_ceil(RUN_RING);
        let blocks = ((w as f64 / block as f64).round() as usize).clamp(1, RUN_RING);
        (block, blocks)
    }

    pub(crate) fn new(dt: f64) -> RunningRms {
        let (block, blocks) = RunningRms::shape(dt);
        RunningRms {
            block,
            blocks,
            acc: 0.0,
            ring: [0.0; RUN_RING],
        }
    }

    /// Takes sample k (k = 0, 1, … at every step boundary) and returns
    /// the running RMS where the sample ends a block, else 0 (MTVV is the
    /// largest of these).
    pub(crate) fn sample(&mut self, k: usize, x: f64) -> f64 {
        self.acc += x * x;
        if !(k + 1).is_multiple_of(self.block) {
            return 0.0;
        }
        self.ring[(k / self.block) % self.blocks] = self.acc;
        self.acc = 0.0;
        let total: f64 = self.ring[..self.blocks].iter().sum();
        (total / (self.blocks * self.block) as f64).sqrt()
    }
}

/// The acceleration a body-fixed accelerometer at `r` (m from the centre
/// of gravity) reads: x, y, z in m/s², roll, pitch, yaw in rad/s².
pub(crate) fn seat_acceleration(r: [f64; 3], x: &State, ev: &Evaluation) -> [f64; 6] {
    let s = &ev.signals;
    let w = [x[PHI_DOT], x[THETA_DOT], x[R]];
    let al = [s.roll_acc, s.pitch_acc, ev.deriv[R]];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let tangential = cross(al, r);
    let centripetal = cross(w, cross(w, r));
    let gravity = [-GRAVITY * x[THETA], GRAVITY * x[PHI], 0.0];
    let a = [s.ax, s.ay, s.heave_acc];
    [
        a[0] + tangential[0] + centripetal[0] + gravity[0],
        a[1] + tangential[1] + centripetal[1] + gravity[1],
        a[2] + tangential[2] + centripetal[2] + gravity[2],
        al[0],
        al[1],
        al[2],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The weighted RMS and VDV of a unit sine after the filter's
    /// transient: (RMS, VDV over the measured span, span).
    fn weighted_sine(w: Weighting, f: f64, h: f64) -> (f64, f64, f64) {
        let held = HeldWeighting::new(w, h);
        let mut x = [0.0; MAX_AXIS_STATES];
        let settle = 20.0f64.max(10.0 / f);
        let periods = (20.0 * f).round().max(20.0);
        let span = periods / f;
        let n_settle = (settle / h).round() as usize;
        let n_span = (span / h).round() as usize;
        let u = |k: usize| (std::f64::consts::TAU * f * k as f64 * h).sin();
        let (mut sq, mut quad) = (0.0, 0.0);
        for k in 0..n_settle + n_span {
            if k > 0 {
                held.advance(&mut x, u(k - 1), u(k));
            }
            if k >= n_settle {
                let y = held.output(&x, u(k));
                sq += y * y;
                quad += y * y * y * y;
            }
        }
        ((sq / n_span as f64).sqrt(), (quad * h).powf(0.25), span)
    }

    #[test]
    fn each_steps_matrix_is_block_lower_triangular_and_the_kernels_list_is_complete() {
        let w = SeatWeightings::new(1e-3);
        for a in &w.axes {
            for i in 0..a.n {
                for j in HeldWeighting::row_width(i)..MAX_AXIS_STATES {
                    assert_eq!(a.phi[i][j], 0.0, "Φ[{i}][{j}]");
                }
            }
        }
        assert_eq!(w.kernel_coefficients().len(), SEAT_COEFFICIENTS);
        assert_eq!(SEAT_STATES, 38);
    }

    #[test]
    fn a_unit_sine_through_wk_gives_the_filters_gain() {
        // a_w of a 1 m/s² sine is |H(f)| / √2 (its RMS times the gain);
        // VDV = |H| (3T/8)^¼ for a sine of amplitude |H| over T.
        for f in [1.0, 4.0, 8.0, 16.0] {
            let gain = Weighting::Wk.magnitude(f);
            let (rms, vdv, span) = weighted_sine(Weighting::Wk, f, 1e-3);
            let want = gain / std::f64::consts::SQRT_2;
            assert!(
                (rms / want - 1.0).abs() < 5e-3,
                "{f} Hz: a_w {rms}, the gain gives {want}"
            );
            let closed = gain * (3.0 * span / 8.0).powf(0.25);
            assert!(
                (vdv / closed - 1.0).abs() < 5e-3,
                "{f} Hz: VDV {vdv}, closed form {closed}"
            );
        }
    }

    #[test]
    fn the_running_rms_is_the_linear_mean_over_the_last_second() {
        // Every usual step makes τ = 1 s exactly; an odd one within half a
        // block and half a step.
        for dt in [1e-3, 5e-4, 2e-3, 5e-3, 1e-2, 1e-4, 1e-5] {
            let (b, n) = RunningRms::shape(dt);
            assert!(((b * n) as f64 * dt - 1.0).abs() < 1e-9, "{dt}: {b} × {n}");
            assert!(n <= RUN_RING);
        }
        for dt in [3e-4, 7e-3, 6.7e-3] {
            let (b, n) = RunningRms::shape(dt);
            let tau = (b * n) as f64 * dt;
            assert!(
                (tau - 1.0).abs() <= 0.5 * (b + 1) as f64 * dt + 1e-12,
                "{dt}: τ {tau}"
            );
        }
        // Against the mean over the last 1000 samples, at every block end.
        let dt = 1e-3;
        let x = |k: usize| (0.37 * k as f64).sin() * (1.0 + (k as f64 * 1e-3).powi(2));
        let mut r = RunningRms::new(dt);
        let (b, _) = RunningRms::shape(dt);
        for k in 0..5000 {
            let v = r.sample(k, x(k));
            if (k + 1) % b != 0 {
                assert_eq!(v, 0.0);
                continue;
            }
            let from = (k + 1).saturating_sub(1000);
            let ms: f64 = (from..=k).map(|j| x(j) * x(j)).sum::<f64>() / 1000.0;
            assert!(
                (v - ms.sqrt()).abs() < 1e-12 * ms.sqrt().max(1.0),
                "{k}: {v} against {}",
                ms.sqrt()
            );
        }
    }

    #[test]
    fn the_horizontal_and_rotational_weightings_give_their_gains_too() {
        for (w, f) in [
            (Weighting::Wd, 0.5),
            (Weighting::Wd, 2.0),
            (Weighting::We, 1.0),
            (Weighting::We, 8.0),
        ] {
            let (rms, _, _) = weighted_sine(w, f, 1e-3);
            let want = w.magnitude(f) / std::f64::consts::SQRT_2;
            assert!(
                (rms / want - 1.0).abs() < 5e-3,
                "{} at {f} Hz: {rms} against {want}",
                w.name()
            );
        }
    }

    #[test]
    fn an_accelerometer_reads_the_rigid_bodys_acceleration_and_the_tilt() {
        // At rest, rolled 0.01 rad (left up) and pitched 0.02 rad (nose
        // down): a seat reads g φ on y and −g θ on x, nothing else.
        let mut x: State = [0.0; crate::engine::state::N_STATE];
        x[PHI] = 0.01;
        x[THETA] = 0.02;
        let ev = Evaluation::default();
        let a = seat_acceleration([0.3, 0.4, 0.1], &x, &ev);
        assert_eq!(a, [-GRAVITY * 0.02, GRAVITY * 0.01, 0.0, 0.0, 0.0, 0.0]);
        // A pitch acceleration lowers a point ahead of the centre of
        // gravity (as the corner heights Z = z − x θ say) and moves a point
        // above it forward; a roll acceleration lifts a point on the left.
        let mut ev = Evaluation::default();
        ev.signals.pitch_acc = 2.0;
        ev.signals.roll_acc = 3.0;
        let x0: State = [0.0; crate::engine::state::N_STATE];
        let a = seat_acceleration([0.5, 0.4, 0.2], &x0, &ev);
        assert!((a[2] - (-2.0 * 0.5 + 3.0 * 0.4)).abs() < 1e-15, "{a:?}");
        assert!((a[0] - 2.0 * 0.2).abs() < 1e-15 && (a[1] - (-3.0 * 0.2)).abs() < 1e-15);
        assert_eq!((a[3], a[4], a[5]), (3.0, 2.0, 0.0));
        // Yawing at r: the centripetal term pulls a point ahead of the
        // centre of gravity back towards it, −r² x.
        let mut x1: State = [0.0; crate::engine::state::N_STATE];
        x1[R] = 0.5;
        let a = seat_acceleration([1.0, 0.0, 0.0], &x1, &Evaluation::default());
        assert!((a[0] + 0.25).abs() < 1e-15 && a[1].abs() < 1e-15, "{a:?}");
    }
}
