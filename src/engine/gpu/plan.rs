//! Chunk planning: how a batch is split into blocks (lanes of one pipeline
//! variant that fit one binding of each kind) and waves (blocks that run
//! side by side within a memory budget and one read-back buffer). Pure
//! functions of the lanes' needs and the adapter's limits.

use super::error::GpuError;
use super::layout::{lane as lix, record as rix, Variant};
use crate::engine::state::NET_MAX;

/// A set of lanes of one pipeline variant that fits one binding of each kind.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Block {
    pub variant: Variant,
    /// Lane indices into the batch, in batch order.
    pub lanes: Vec<usize>,
    /// Of these, the traced ones.
    pub traced: Vec<usize>,
}

/// What one lane needs from a block.
#[derive(Clone, Copy, Debug)]
pub(super) struct LaneNeeds {
    /// Network order of its pipeline.
    pub order: usize,
    pub traced: bool,
    pub road_seed: u64,
    /// Texture rows of its road.
    pub road_rows: u64,
}

/// What a block and a wave may hold.
#[derive(Clone, Copy, Debug)]
pub(super) struct Caps {
    /// Lanes per block.
    pub lanes: usize,
    /// Road texture rows per block.
    pub road_rows: u64,
    /// Bytes of one storage binding.
    pub binding_bytes: u64,
    /// Bytes of every block of a wave together.
    pub wave_bytes: u64,
    /// Bytes of one read-back buffer.
    pub readback_bytes: u64,
    /// Blocks per wave.
    pub wave_blocks: usize,
}

impl Caps {
    /// The caps of an adapter: no storage binding beyond its
    /// `max_storage_buffer_binding_size` (128 MiB on lavapipe), no dispatch
    /// beyond its workgroups per dimension (a 2-D grid of up to 64 rows),
    /// at most `max_lanes` lanes a block, waves within 4 bindings (at most
    /// 1 GiB) and 32 blocks.
    pub(crate) fn of(limits: &wgpu::Limits, max_lanes: usize, workgroup_size: u32) -> Caps {
        let binding_bytes = limits
            .max_storage_buffer_binding_size
            .min(limits.max_buffer_size);
        let lanes = (binding_bytes / (lix::STRIDE as u64 * 4))
            .min(binding_bytes / (rix::STRIDE as u64 * 4))
            .min(max_lanes as u64)
            .min(limits.max_compute_workgroups_per_dimension as u64 * workgroup_size as u64 * 64)
            .max(1) as usize;
        let wave_bytes = (4 * binding_bytes).min(1 << 30);
        Caps {
            lanes,
            road_rows: limits.max_texture_dimension_2d as u64,
            binding_bytes,
            wave_bytes,
            readback_bytes: limits.max_buffer_size.min(wave_bytes),
            wave_blocks: 32,
        }
    }
}

/// Groups lanes into blocks by pipeline variant (network order, tracing),
/// in batch order within a variant, each block within `caps`. A lane whose
/// road or trace alone exceeds them is an error.
pub(super) fn plan_blocks(
    lanes: &[LaneNeeds],
    trace_lane_bytes: u64,
    workgroup_size: u32,
    caps: &Caps,
) -> Result<Vec<Block>, GpuError> {
    let mut blocks: Vec<Block> = Vec::new();
    for variant in (0..=NET_MAX).flat_map(|order| {
        [false, true].map(|traced| Variant {
            order,
            traced,
            workgroup_size,
        })
    }) {
        let mut current: Option<Block> = None;
        let mut road_rows = 0u64;
        let mut trace_bytes = 0u64;
        let mut seen: std::collections::HashSet<u64> = std::collections::HashSet::new();
        for (i, lane) in lanes
            .iter()
            .enumerate()
            .filter(|(_, l)| l.order == variant.order && l.traced == variant.traced)
        {
            let tb = if lane.traced { trace_lane_bytes } else { 0 };
            if lane.road_rows > caps.road_rows || tb > caps.binding_bytes {
                return Err(GpuError::TooLarge(format!(
                    "lane {i}: its road ({} texture rows, at most {}) or trace ({tb} bytes, at most {}) is too large",
                    lane.road_rows, caps.road_rows, caps.binding_bytes
                )));
            }
            let rb = if seen.contains(&lane.road_seed) {
                0
            } else {
                lane.road_rows
            };
            let full = current.as_ref().is_some_and(|b| {
                b.lanes.len() >= caps.lanes
                    || road_rows + rb > caps.road_rows
                    || trace_bytes + tb > caps.binding_bytes
            });
            if full {
                blocks.extend(current.take());
                road_rows = 0;
                trace_bytes = 0;
                seen.clear();
            }
            let b = current.get_or_insert_with(|| Block {
                variant,
                lanes: Vec::new(),
                traced: Vec::new(),
            });
            if seen.insert(lane.road_seed) {
                road_rows += lane.road_rows;
            }
            trace_bytes += tb;
            b.lanes.push(i);
            if lane.traced {
                b.traced.push(i);
            }
        }
        blocks.extend(current);
    }
    Ok(blocks)
}

/// Device bytes of a block: lane words, records and traces.
pub(super) fn block_bytes(b: &Block, trace_lane_bytes: u64) -> u64 {
    (b.lanes.len() * (lix::STRIDE + rix::STRIDE) * 4) as u64
        + b.traced.len() as u64 * trace_lane_bytes
}

/// Read-back bytes of a block: the larger of its records and its traces
/// (they are read back one after the other).
pub(super) fn readback_bytes(b: &Block, trace_lane_bytes: u64) -> u64 {
    ((b.lanes.len() * rix::STRIDE * 4) as u64)
        .max(b.traced.len() as u64 * trace_lane_bytes)
        .next_multiple_of(16)
}

/// Groups blocks, in order, into waves within `caps`.
pub(super) fn plan_waves(
    blocks: Vec<Block>,
    trace_lane_bytes: u64,
    caps: &Caps,
) -> Vec<Vec<Block>> {
    let mut waves: Vec<Vec<Block>> = Vec::new();
    let (mut wave_bytes, mut wave_readback) = (0u64, 0u64);
    for b in blocks {
        let (bytes, readback) = (
            block_bytes(&b, trace_lane_bytes),
            readback_bytes(&b, trace_lane_bytes),
        );
        match waves.last_mut() {
            Some(w)
                if wave_bytes + bytes <= caps.wave_bytes
                    && wave_readback + readback <= caps.readback_bytes
                    && w.len() < caps.wave_blocks =>
            {
                wave_bytes += bytes;
                wave_readback += readback;
                w.push(b);
            }
            _ => {
                wave_bytes = bytes;
                wave_readback = readback;
                waves.push(vec![b]);
            }
        }
    }
    waves
}

#[cfg(test)]
mod tests {
    use super::*;

    fn caps(lanes: usize, road_rows: u64, binding_bytes: u64, wave_bytes: u64) -> Caps {
        Caps {
            lanes,
            road_rows,
            binding_bytes,
            wave_bytes,
            readback_bytes: wave_bytes,
            wave_blocks: 32,
        }
    }

    fn needs(n: usize) -> Vec<LaneNeeds> {
        (0..n)
            .map(|i| LaneNeeds {
                order: i % 3,
                traced: i % 7 == 0,
                road_seed: (i % 5) as u64,
                road_rows: 2,
            })
            .collect()
    }

    #[test]
    fn every_lane_lands_in_exactly_one_block_of_its_variant() {
        let lanes = needs(200);
        let blocks = plan_blocks(&lanes, 1000, 16, &caps(17, 6, 1 << 20, 1 << 30)).unwrap();
        let mut seen = vec![0; lanes.len()];
        for b in &blocks {
            for &i in &b.lanes {
                seen[i] += 1;
                assert_eq!(lanes[i].order, b.variant.order);
                assert_eq!(lanes[i].traced, b.variant.traced);
            }
            let traced: Vec<usize> = b
                .lanes
                .iter()
                .copied()
                .filter(|&i| lanes[i].traced)
                .collect();
            assert_eq!(b.traced, traced);
            assert!(b.lanes.windows(2).all(|w| w[0] < w[1]), "batch order");
        }
        assert!(seen.iter().all(|&n| n == 1), "{seen:?}");
    }

    #[test]
    fn blocks_respect_the_lane_road_and_trace_caps() {
        let lanes = needs(300);
        let c = caps(17, 6, 3000, 1 << 30);
        let blocks = plan_blocks(&lanes, 1000, 16, &c).unwrap();
        for b in &blocks {
            assert!(b.lanes.len() <= c.lanes);
            let mut seeds: Vec<u64> = b.lanes.iter().map(|&i| lanes[i].road_seed).collect();
            seeds.sort_unstable();
            seeds.dedup();
            assert!(
                seeds.len() as u64 * 2 <= c.road_rows,
                "{} roads",
                seeds.len()
            );
            assert!(b.traced.len() as u64 * 1000 <= c.binding_bytes);
        }
    }

    #[test]
    fn a_road_larger_than_the_texture_is_an_error_naming_the_lane() {
        let mut lanes = needs(4);
        lanes[3].road_rows = 100;
        let err = plan_blocks(&lanes, 0, 16, &caps(64, 50, 1 << 20, 1 << 30)).unwrap_err();
        assert!(
            matches!(err, GpuError::TooLarge(ref m) if m.starts_with("lane 3:")),
            "{err}"
        );
    }

    #[test]
    fn waves_keep_block_order_and_stay_within_their_budget() {
        let lanes = needs(500);
        let c = caps(20, 1000, 1 << 20, 60_000);
        let blocks = plan_blocks(&lanes, 4000, 16, &c).unwrap();
        let waves = plan_waves(blocks.clone(), 4000, &c);
        let flat: Vec<Block> = waves.iter().flatten().cloned().collect();
        assert_eq!(flat, blocks);
        assert!(waves.len() > 1);
        for w in &waves {
            let bytes: u64 = w.iter().map(|b| block_bytes(b, 4000)).sum();
            assert!(w.len() == 1 || bytes <= c.wave_bytes, "{bytes}");
        }
    }
}
