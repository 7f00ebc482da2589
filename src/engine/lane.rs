//! Lanes and their packed per-lane model: a lane is one parameter set on one
//! road realisation; its [`LaneModel`] holds each corner's network realised
//! and discretised for the step size, ready for any backend.

use std::sync::Arc;

use nalgebra::{Matrix3, Vector3};

use crate::config::SuspensionParams;
use crate::engine::error::EngineError;
use crate::engine::exponential::matrix_etd;
use crate::engine::roundoff::Rounding;
use crate::engine::state::NET_MAX;
use crate::model::network::{ElementValues, Topology};
use crate::model::suspension::Axle;
use crate::model::vehicle::VehicleParams;

/// One simulation of a batch: a topology, its element values and a road seed.
#[derive(Clone, Debug)]
pub struct Lane {
    pub topology: Arc<Topology>,
    pub params: SuspensionParams,
    pub road_seed: u64,
}

/// One corner's network, realised as
/// `F = e·Δa + d·Δv + k0·Δx + cᵀx`, `x' = A x + b Δv`
/// (Δ = wheel minus body corner), with the ETDRK4 coefficients of step `dt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CornerNetwork {
    /// Number of internal states.
    pub order: usize,
    /// Inertance across the strut, kg (goes into the mass matrix).
    pub inertance: f64,
    /// Direct damping, N·s/m.
    pub damping: f64,
    /// Static stiffness, N/m.
    pub stiffness: f64,
    /// Output row cᵀ (force per unit state).
    pub output: [f64; NET_MAX],
    /// e^{A dt} and e^{A dt/2}, row-major.
    pub exp_full: [[f64; NET_MAX]; NET_MAX],
    pub exp_half: [[f64; NET_MAX]; NET_MAX],
    /// (dt/2) φ1(A dt/2) b.
    pub p_half_b: [f64; NET_MAX],
    /// dt·w_k(A dt) b for the final ETDRK4 combination.
    pub w1_b: [f64; NET_MAX],
    pub w2_b: [f64; NET_MAX],
    pub w4_b: [f64; NET_MAX],
}

impl CornerNetwork {
    /// Realises `topology` with `values` and discretises it for step `dt`.
    pub fn build(
        topology: &Topology,
        values: &ElementValues,
        dt: f64,
    ) -> Result<CornerNetwork, EngineError> {
        let real = topology
            .network
            .realise(values)
            .map_err(|source| EngineError::Network {
                topology: topology.name.clone(),
                source,
            })?;
        let n = real.order();
        if n > NET_MAX {
            return Err(EngineError::NetworkOrder {
                topology: topology.name.clone(),
                order: n,
                max: NET_MAX,
            });
        }
        let mut net = CornerNetwork {
            order: n,
            inertance: real.inertance,
            damping: real.damping,
            stiffness: real.stiffness,
            output: [0.0; NET_MAX],
            exp_full: [[0.0; NET_MAX]; NET_MAX],
            exp_half: [[0.0; NET_MAX]; NET_MAX],
            p_half_b: [0.0; NET_MAX],
            w1_b: [0.0; NET_MAX],
            w2_b: [0.0; NET_MAX],
            w4_b: [0.0; NET_MAX],
        };
        if n > 0 {
            let b: Vec<f64> = real.b.iter().copied().collect();
            let etd = matrix_etd(&real.a, &b, dt);
            for i in 0..n {
                net.output[i] = real.c[i];
                net.p_half_b[i] = etd.p_half_b[i];
                net.w1_b[i] = etd.w1_b[i];
                net.w2_b[i] = etd.w2_b[i];
                net.w4_b[i] = etd.w4_b[i];
                for j in 0..n {
                    net.exp_full[i][j] = etd.exp_full[(i, j)];
                    net.exp_half[i][j] = etd.exp_half[(i, j)];
                }
            }
        }
        let all_finite = [net.inertance, net.damping, net.stiffness]
            .iter()
            .chain(net.output.iter())
            .chain(net.exp_full.iter().flatten())
            .chain(net.w1_b.iter())
            .all(|v| v.is_finite());
        if !all_finite {
            return Err(EngineError::NetworkNotFinite {
                topology: topology.name.clone(),
            });
        }
        Ok(net)
    }
}

impl CornerNetwork {
    /// Force on the body without the inertance-across part (N):
    /// `d·Δv + k0·Δx + cᵀx`.
    #[inline]
    pub(crate) fn force(&self, x: &[f64], strut_velocity: f64, strut_displacement: f64) -> f64 {
        let mut f = self.damping * strut_velocity + self.stiffness * strut_displacement;
        for j in 0..self.order {
            f += self.output[j] * x[j];
        }
        f
    }

    /// ETDRK4 half-step stage: `out = e^{A h/2} base + (h/2) φ1(A h/2) b · input`.
    #[inline]
    pub(crate) fn stage(&self, base: &[f64], input: f64, out: &mut [f64]) {
        for r in 0..self.order {
            let mut acc = self.p_half_b[r] * input;
            for c in 0..self.order {
                acc += self.exp_half[r][c] * base[c];
            }
            out[r] = acc;
        }
    }

    /// ETDRK4 full step from `x` with the inputs of the four stages:
    /// `out = e^{A h} x + h [w1 b v1 + w2 b (v2 + v3) + w4 b v4]`.
    #[inline]
    pub(crate) fn advance(&self, x: &[f64], inputs: [f64; 4], out: &mut [f64]) {
        let [v1, v2, v3, v4] = inputs;
        for r in 0..self.order {
            let mut acc = self.w1_b[r] * v1 + self.w2_b[r] * (v2 + v3) + self.w4_b[r] * v4;
            for c in 0..self.order {
                acc += self.exp_full[r][c] * x[c];
            }
            out[r] = acc;
        }
    }
}

/// How the inerters across the struts couple the body and the wheels,
/// folded once per lane (it depends only on the inertances and the
/// vehicle). With `F_i = F0_i + e_i (z̈_u,i − Z̈_s,i)` and
/// `m_u z̈_u = F_t − F_i`, eliminating the wheel accelerations gives
/// `F_i = F̃_i − μ_i Z̈_s,i` with `F̃_i = (m_u F0_i + e_i F_t,i)/(m_u + e_i)`
/// and `μ_i = e_i m_u/(m_u + e_i)`, and the body's heave, pitch and roll
/// accelerations solve `M q̈ = Q + Σ J_i F̃_i` with the symmetric
/// positive-definite `M = diag(m_s, I_y, I_x) + Σ μ_i J_i J_iᵀ`,
/// `J_i = (1, −x_i, y_i)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct BodyCoupling {
    /// M⁻¹ (heave, pitch, roll), from its Cholesky factor.
    pub mass_inverse: [[f64; 3]; 3],
    /// m_u/(m_u + e_i): the strut force's share of F̃_i.
    pub strut_share: [f64; 4],
    /// e_i/(m_u + e_i): the tire force's share of F̃_i, and the body
    /// corner acceleration's share of the wheel's.
    pub tire_share: [f64; 4],
    /// 1/(m_u + e_i), 1/kg.
    pub wheel_mass_inverse: [f64; 4],
}

impl BodyCoupling {
    pub(crate) fn new(vehicle: &VehicleParams, inertance: [f64; 4]) -> BodyCoupling {
        let mu_mass = vehicle.unsprung_masses();
        let (cx, cy) = (vehicle.corner_x(), vehicle.corner_y());
        let mut m = Matrix3::from_diagonal(&Vector3::new(
            vehicle.sprung_mass,
            vehicle.pitch_inertia,
            vehicle.roll_inertia,
        ));
        let mut c = BodyCoupling {
            mass_inverse: [[0.0; 3]; 3],
            strut_share: [0.0; 4],
            tire_share: [0.0; 4],
            wheel_mass_inverse: [0.0; 4],
        };
        for i in 0..4 {
            let e = inertance[i];
            let total = mu_mass[i] + e;
            c.strut_share[i] = mu_mass[i] / total;
            c.tire_share[i] = e / total;
            c.wheel_mass_inverse[i] = 1.0 / total;
            let j = Vector3::new(1.0, -cx[i], cy[i]);
            m += (e * mu_mass[i] / total) * j * j.transpose();
        }
        // M is symmetric positive definite for every valid vehicle (its
        // diagonal part alone is); the fallback never triggers in practice.
        let inv = m
            .cholesky()
            .map(|ch| ch.inverse())
            .unwrap_or_else(|| m.try_inverse().unwrap_or_else(Matrix3::zeros));
        for r in 0..3 {
            for k in 0..3 {
                c.mass_inverse[r][k] = inv[(r, k)];
            }
        }
        c
    }
}

/// A lane's packed model: the four corners' networks (fl, fr, rl, rr) and
/// the body coupling of their inerters.
#[derive(Clone, Debug, PartialEq)]
pub struct LaneModel {
    pub(crate) corners: [CornerNetwork; 4],
    pub(crate) body: BodyCoupling,
}

impl LaneModel {
    /// Rounds every constant of the model as `r` says: the per-lane
    /// constants the f32 kernel folds on the host and stores in f32
    /// ([`crate::engine::roundoff`]).
    pub(crate) fn round_constants<R: Rounding>(&mut self, r: &mut R) {
        for c in self.corners.iter_mut() {
            let mut scalars = [c.inertance, c.damping, c.stiffness];
            r.state(&mut scalars);
            [c.inertance, c.damping, c.stiffness] = scalars;
            r.state(&mut c.output);
            for row in c.exp_full.iter_mut().chain(c.exp_half.iter_mut()) {
                r.state(row);
            }
            for v in [&mut c.p_half_b, &mut c.w1_b, &mut c.w2_b, &mut c.w4_b] {
                r.state(v);
            }
        }
        let b = &mut self.body;
        for row in b.mass_inverse.iter_mut() {
            r.state(row);
        }
        for v in [
            &mut b.strut_share,
            &mut b.tire_share,
            &mut b.wheel_mass_inverse,
        ] {
            r.state(v);
        }
    }

    pub fn build(lane: &Lane, vehicle: &VehicleParams, dt: f64) -> Result<LaneModel, EngineError> {
        lane.params.validate().map_err(EngineError::Config)?;
        let front =
            CornerNetwork::build(&lane.topology, &lane.params.axle_values(Axle::Front), dt)?;
        let rear = CornerNetwork::build(&lane.topology, &lane.params.axle_values(Axle::Rear), dt)?;
        let corners = [front, front, rear, rear];
        Ok(LaneModel {
            corners,
            body: BodyCoupling::new(vehicle, corners.map(|c| c.inertance)),
        })
    }
}

#[cfg(test)]
mod tests {
    //! The time-domain network used by the integrator (realisation +
    //! ETDRK4 coefficients at the default step) reproduces Y(s): driven by a
    //! sinusoidal strut velocity from its exact steady state, its force follows
    //! Im(Y(iω) e^{iωt}) step after step.
    //!
    //! [`BodyCoupling`] folds the inertances as its doc comment says.

    use super::*;
    use crate::model::network::{preset, resolve, PRESET_NAMES};
    use nalgebra::{Complex, DMatrix, DVector};

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// Maximum |F_sim − F_exact| / |Y(iω)| over `periods` periods, with input
    /// Δv = sin ωt (Δx = (1 − cos ωt)/ω, Δa = ω cos ωt).
    fn worst_force_error(expr: &str, v: &ElementValues, omega: f64, h: f64, periods: f64) -> f64 {
        let topo = resolve(expr).unwrap();
        let real = topo.network.realise(v).unwrap();
        let net = CornerNetwork::build(&topo, v, h).unwrap();
        let n = real.order();
        let s = Complex::new(0.0, omega);
        let y = topo.network.admittance(v).unwrap().eval(s);
        // Exact steady state of x' = A x + b sin ωt: x = Im(X e^{iωt}), X = (iωI − A)^{-1} b.
        let mut x = [0.0; NET_MAX];
        let big_x: Vec<Complex<f64>> = if n > 0 {
            let a = DMatrix::from_fn(n, n, |r, c| Complex::new(real.a[(r, c)], 0.0));
            let m = DMatrix::from_diagonal_element(n, n, s) - a;
            let b = DVector::from_fn(n, |r, _| Complex::new(real.b[r], 0.0));
            let sol = m.lu().solve(&b).unwrap();
            sol.iter().copied().collect()
        } else {
            vec![]
        };
        for r in 0..n {
            x[r] = big_x[r].im;
        }
        // The spring part k0/s of Y acts on Δx; with Δx = (1 − cos ωt)/ω its
        // constant offset k0/ω is not part of the sinusoidal response.
        let k0_offset = real.stiffness / omega;
        let steps = (periods * 2.0 * std::f64::consts::PI / omega / h).round() as usize;
        let mut worst: f64 = 0.0;
        for k in 0..=steps {
            let t = k as f64 * h;
            let dv = (omega * t).sin();
            let dx = (1.0 - (omega * t).cos()) / omega;
            let da = omega * (omega * t).cos();
            let f = net.force(&x, dv, dx) + real.inertance * da - k0_offset;
            let exact = (y * Complex::new(0.0, omega * t).exp()).im;
            worst = worst.max((f - exact).abs() / y.norm());
            let vin = |tt: f64| (omega * tt).sin();
            let (v1, v2, v4) = (vin(t), vin(t + 0.5 * h), vin(t + h));
            let mut a = [0.0; NET_MAX];
            let mut b = [0.0; NET_MAX];
            let mut c = [0.0; NET_MAX];
            let mut next = [0.0; NET_MAX];
            net.stage(&x, v1, &mut a);
            net.stage(&x, v2, &mut b);
            net.stage(&a, 2.0 * v2 - v1, &mut c);
            net.advance(&x, [v1, v2, v2, v4], &mut next);
            let _ = (b, c);
            x = next;
        }
        worst
    }

    #[test]
    fn every_preset_in_the_time_domain_follows_its_admittance() {
        let mut rng = Lcg(42);
        for name in PRESET_NAMES {
            let expr = preset(name).unwrap().expression;
            for _ in 0..5 {
                let v = ElementValues::new(
                    10_000.0 + 20_000.0 * rng.next(),
                    1.0 + 30_000.0 * rng.next(),
                    1.0 + 5000.0 * rng.next(),
                    1.0 + 5000.0 * rng.next(),
                );
                for omega in [2.0, 10.0, 60.0] {
                    let err = worst_force_error(&expr, &v, omega, 1e-3, 3.0);
                    // ETDRK4 at ω h ≤ 0.06: local error O((ω h)^5), far below 1e-6.
                    if omega == 60.0 {
                        eprintln!("{name} ω=60: {err:.2e}");
                    }
                    assert!(
                        err < 1e-6,
                        "{name} {v:?} ω = {omega}: relative force error {err:.3e}"
                    );
                }
            }
        }
    }

    #[test]
    fn stiff_series_branches_stay_exact_at_the_default_step() {
        // k = 30 000 N/m in series with c = 1 N·s/m: an internal mode at −30 000 1/s,
        // 30 times faster than the step. Plain RK4 would blow up here.
        let v = ElementValues::new(25_000.0, 30_000.0, 1.0, 1e-3);
        for expr in [
            "K | k - c",
            "K | k - b - c",
            "K | b - (k | c)",
            "K | c | b - k",
            "K | k - (b | c)",
        ] {
            let err = worst_force_error(expr, &v, 10.0, 1e-3, 2.0);
            eprintln!("stiff {expr}: {err:.2e}");
            assert!(err < 1e-5, "{expr}: relative force error {err:.3e}");
        }
    }

    /// The mass matrix of the doc comment of [`BodyCoupling`],
    /// `diag(m_s, I_y, I_x) + Σ μ_i J_i J_iᵀ`, built independently.
    fn coupled_mass_matrix(vehicle: &VehicleParams, inertance: [f64; 4]) -> Matrix3<f64> {
        let mu_mass = vehicle.unsprung_masses();
        let (cx, cy) = (vehicle.corner_x(), vehicle.corner_y());
        let mut m = Matrix3::zeros();
        m[(0, 0)] = vehicle.sprung_mass;
        m[(1, 1)] = vehicle.pitch_inertia;
        m[(2, 2)] = vehicle.roll_inertia;
        for i in 0..4 {
            let e = inertance[i];
            let mu = e * mu_mass[i] / (mu_mass[i] + e);
            let j = [1.0, -cx[i], cy[i]];
            for r in 0..3 {
                for k in 0..3 {
                    m[(r, k)] += mu * j[r] * j[k];
                }
            }
        }
        m
    }

    #[test]
    fn body_coupling_shares_and_wheel_masses_follow_the_inertances() {
        let vehicle = VehicleParams::default();
        let mu_mass = vehicle.unsprung_masses();
        let inertance = [120.0, 80.0, 45.0, 300.0];
        let c = BodyCoupling::new(&vehicle, inertance);
        for i in 0..4 {
            let (m_u, e) = (mu_mass[i], inertance[i]);
            let sum = c.strut_share[i] + c.tire_share[i];
            assert!(
                (sum - 1.0).abs() <= 1e-12,
                "corner {i}: strut_share + tire_share = {sum}, want 1 to 1e-12"
            );
            let want_strut = m_u / (m_u + e);
            assert!(
                (c.strut_share[i] - want_strut).abs() <= 1e-12,
                "corner {i}: strut_share {} vs m_u/(m_u + e) = {want_strut} (tol 1e-12)",
                c.strut_share[i]
            );
            let want_inv = 1.0 / (m_u + e);
            assert!(
                (c.wheel_mass_inverse[i] - want_inv).abs() <= 1e-12 * want_inv,
                "corner {i}: wheel_mass_inverse {} vs 1/(m_u + e) = {want_inv} (rel tol 1e-12)",
                c.wheel_mass_inverse[i]
            );
        }
        // mass_inverse is the inverse of diag(m_s, I_y, I_x) + Σ μ_i J_i J_iᵀ.
        let m = coupled_mass_matrix(&vehicle, inertance);
        let inv = Matrix3::from_fn(|r, k| c.mass_inverse[r][k]);
        let err = (inv * m - Matrix3::identity()).abs().max();
        assert!(err <= 1e-12, "|M⁻¹ M − I|_max = {err:.3e}, want ≤ 1e-12");
        // The inerters couple heave and pitch: the off-diagonal term is non-zero.
        assert!(
            c.mass_inverse[0][1].abs() > 0.0,
            "unequal front/rear inertances must couple heave and pitch"
        );

        // A lane whose network has an inerter across the strut (L2: K | b | c)
        // folds its corners' inertances the same way.
        let lane = Lane {
            topology: Arc::new(preset("L2").unwrap()),
            params: SuspensionParams::default(),
            road_seed: 1,
        };
        let model = LaneModel::build(&lane, &vehicle, 1e-3).unwrap();
        for i in 0..4 {
            let e = model.corners[i].inertance;
            assert!(e > 0.0, "L2 corner {i}: inertance {e} should be > 0");
            let want = 1.0 / (mu_mass[i] + e);
            assert!(
                (model.body.wheel_mass_inverse[i] - want).abs() <= 1e-12 * want,
                "L2 corner {i}: wheel_mass_inverse {} vs 1/(m_u + e) = {want} (rel tol 1e-12)",
                model.body.wheel_mass_inverse[i]
            );
        }
    }

    #[test]
    fn without_inertance_the_body_coupling_is_the_rigid_body() {
        let vehicle = VehicleParams::default();
        let c = BodyCoupling::new(&vehicle, [0.0; 4]);
        let mu_mass = vehicle.unsprung_masses();
        for i in 0..4 {
            assert_eq!(
                c.tire_share[i], 0.0,
                "corner {i}: tire_share, want exactly 0"
            );
            assert_eq!(
                c.strut_share[i], 1.0,
                "corner {i}: strut_share, want exactly 1"
            );
            let want = 1.0 / mu_mass[i];
            assert!(
                (c.wheel_mass_inverse[i] - want).abs() <= 1e-12 * want,
                "corner {i}: wheel_mass_inverse {} vs 1/m_u = {want} (rel tol 1e-12)",
                c.wheel_mass_inverse[i]
            );
        }
        let diag = [
            vehicle.sprung_mass,
            vehicle.pitch_inertia,
            vehicle.roll_inertia,
        ];
        for r in 0..3 {
            for k in 0..3 {
                let want = if r == k { 1.0 / diag[r] } else { 0.0 };
                assert!(
                    (c.mass_inverse[r][k] - want).abs() <= 1e-12 * (1.0 / diag[r]),
                    "mass_inverse[{r}][{k}] = {} vs {want} (rel tol 1e-12 of 1/M_rr)",
                    c.mass_inverse[r][k]
                );
            }
        }

        // The passive network (K | c) has no inerter across the strut.
        let lane = Lane {
            topology: Arc::new(preset("passive").unwrap()),
            params: SuspensionParams::default(),
            road_seed: 1,
        };
        let model = LaneModel::build(&lane, &vehicle, 1e-3).unwrap();
        assert_eq!(
            model.body, c,
            "passive lane: body coupling of zero inertance"
        );
    }
}
