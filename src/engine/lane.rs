//! Lanes and their packed per-lane model: a lane is one parameter set on one
//! road realisation; its [`LaneModel`] holds each corner's network realised
//! and discretised for the step size, ready for any backend.

use std::sync::Arc;

use crate::config::SuspensionParams;
use crate::engine::error::EngineError;
use crate::engine::exponential::matrix_etd;
use crate::engine::state::NET_MAX;
use crate::model::network::{ElementValues, Topology};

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
pub struct CornerNetwork {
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
            .map_err(|e| EngineError::Network {
                topology: topology.name.clone(),
                message: e.to_string(),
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
            return Err(EngineError::Network {
                topology: topology.name.clone(),
                message: "the realisation has non-finite coefficients".into(),
            });
        }
        Ok(net)
    }
}

impl CornerNetwork {
    /// Force on the body without the inertance-across part (N):
    /// `d·Δv + k0·Δx + cᵀx`.
    #[inline]
    pub fn force(&self, x: &[f64], strut_velocity: f64, strut_displacement: f64) -> f64 {
        let mut f = self.damping * strut_velocity + self.stiffness * strut_displacement;
        for j in 0..self.order {
            f += self.output[j] * x[j];
        }
        f
    }

    /// ETDRK4 half-step stage: `out = e^{A h/2} base + (h/2) φ1(A h/2) b · input`.
    #[inline]
    pub fn stage(&self, base: &[f64], input: f64, out: &mut [f64]) {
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
    pub fn advance(&self, x: &[f64], inputs: [f64; 4], out: &mut [f64]) {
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

/// Element values of one axle's corner, from the two-axle parameters.
pub fn axle_values(p: &SuspensionParams, front: bool) -> ElementValues {
    if front {
        ElementValues {
            support_spring: p.support_spring_front,
            spring: p.spring_front(),
            damper: p.damper_front,
            inerter: p.inerter_front,
        }
    } else {
        ElementValues {
            support_spring: p.support_spring_rear,
            spring: p.spring_rear(),
            damper: p.damper_rear,
            inerter: p.inerter_rear,
        }
    }
}

/// A lane's packed model: the four corners' networks (fl, fr, rl, rr).
#[derive(Clone, Debug, PartialEq)]
pub struct LaneModel {
    pub corners: [CornerNetwork; 4],
}

impl LaneModel {
    pub fn build(lane: &Lane, dt: f64) -> Result<LaneModel, EngineError> {
        lane.params.validate().map_err(EngineError::Config)?;
        let front = CornerNetwork::build(&lane.topology, &axle_values(&lane.params, true), dt)?;
        let rear = CornerNetwork::build(&lane.topology, &axle_values(&lane.params, false), dt)?;
        Ok(LaneModel {
            corners: [front, front, rear, rear],
        })
    }
}
