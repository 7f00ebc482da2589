//! Random lanes over the optimisation box of docs/model.md §7, for cross-checks,
//! benchmarks and Monte Carlo studies. Seeded: the same seed gives the same
//! lanes on every machine.

use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::SuspensionParams;
use crate::engine::lane::Lane;
use crate::model::network::Topology;

use crate::model::suspension::network_params;
/// Bounds of the optimisation variables [k_f, k_r, c_f, c_r, b_f, b_r]:
/// (name, lower, upper, unit), from the suspension-parameter table.
use crate::model::suspension::OPT_BOX;

/// `n` lanes with parameters drawn uniformly over [`OPT_BOX`] (and, for a
/// network of indexed elements, its own parameters over their boxes after
/// those), topologies taken in turn from `topologies`, road seeds in turn
/// from `road_seeds`.
pub fn random_lanes(
    n: usize,
    seed: u64,
    base: &SuspensionParams,
    topologies: &[Arc<Topology>],
    road_seeds: &[u64],
) -> Vec<Lane> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n)
        .map(|i| {
            let mut p = *base;
            for (name, lo, hi, _) in OPT_BOX {
                let v = lo + (hi - lo) * rng.random::<f64>();
                // Names and ranges are fixed above, so this cannot fail.
                let _ = p.set(name, v);
            }
            let topology = topologies[i % topologies.len().max(1)].clone();
            for param in network_params(&topology.network) {
                if let (true, Some((lo, hi))) = (param.is_indexed(), param.box_range) {
                    param.assign(&mut p, lo + (hi - lo) * rng.random::<f64>());
                }
            }
            Lane {
                topology,
                params: p,
                road_seed: road_seeds[i % road_seeds.len().max(1)],
            }
        })
        .collect()
}
