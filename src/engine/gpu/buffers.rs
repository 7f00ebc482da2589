//! Buffers and textures: a pool reused by every batch (an NSGA-II run
//! calls the backend once per generation), the road texture, and the
//! read-back of results through one staging buffer.

use std::collections::HashMap;
use std::sync::mpsc;
use std::time::Duration;

use super::device::Device;
use super::error::GpuError;
use super::layout::ROAD_TEXTURE_WIDTH;

/// One buffer of the pool.
struct PooledBuffer {
    buffer: wgpu::Buffer,
    size: u64,
}

/// Buffers by (name, block slot) and road textures by block slot; each
/// grows when a batch needs more and is reused otherwise.
#[derive(Default)]
pub(super) struct Pool {
    buffers: HashMap<(&'static str, usize), PooledBuffer>,
    /// Road textures by block slot, with their rows.
    road_textures: HashMap<usize, (wgpu::Texture, u32)>,
}

impl Pool {
    /// Drops every buffer and texture.
    #[cfg(test)]
    pub(crate) fn clear(&mut self) {
        self.buffers.clear();
        self.road_textures.clear();
    }

    /// A pooled buffer of at least `size` bytes (reused across batches).
    pub(crate) fn buffer(
        &mut self,
        dev: &Device,
        name: &'static str,
        slot: usize,
        size: u64,
        usage: wgpu::BufferUsages,
    ) -> wgpu::Buffer {
        let size = size.max(16).next_multiple_of(16);
        if let Some(b) = self.buffers.get(&(name, slot)) {
            if b.size >= size {
                return b.buffer.clone();
            }
        }
        let buffer = dev.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(name),
            size,
            usage,
            mapped_at_creation: false,
        });
        self.buffers.insert(
            (name, slot),
            PooledBuffer {
                buffer: buffer.clone(),
                size,
            },
        );
        buffer
    }

    /// The pooled road texture of a block slot with at least `rows` rows,
    /// filled with `data` (rows × [`ROAD_TEXTURE_WIDTH`] texels).
    pub(crate) fn road_texture(
        &mut self,
        dev: &Device,
        slot: usize,
        rows: u32,
        data: &[f32],
    ) -> wgpu::TextureView {
        let rows = rows.max(1);
        let fits = self
            .road_textures
            .get(&slot)
            .is_some_and(|(_, r)| *r >= rows);
        if !fits {
            let texture = dev.device.create_texture(&wgpu::TextureDescriptor {
                label: Some("roads"),
                size: wgpu::Extent3d {
                    width: ROAD_TEXTURE_WIDTH,
                    height: rows,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: wgpu::TextureFormat::Rgba32Float,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            });
            self.road_textures.insert(slot, (texture, rows));
        }
        let texture = &self.road_textures[&slot].0;
        let data_rows = (data.len() / (4 * ROAD_TEXTURE_WIDTH as usize)) as u32;
        if data_rows > 0 {
            dev.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d::ZERO,
                    aspect: wgpu::TextureAspect::All,
                },
                bytemuck::cast_slice(data),
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(ROAD_TEXTURE_WIDTH * 16),
                    rows_per_image: Some(data_rows),
                },
                wgpu::Extent3d {
                    width: ROAD_TEXTURE_WIDTH,
                    height: data_rows,
                    depth_or_array_layers: 1,
                },
            );
        }
        texture.create_view(&wgpu::TextureViewDescriptor::default())
    }

    /// Copies `(buffer, bytes)` pieces into one staging buffer and reads
    /// them back as f32, piece by piece.
    pub(crate) fn read_back(
        &mut self,
        dev: &Device,
        pieces: &[(wgpu::Buffer, u64)],
        timeout: Duration,
    ) -> Result<Vec<Vec<f32>>, GpuError> {
        let total: u64 = pieces.iter().map(|(_, b)| b.next_multiple_of(16)).sum();
        let staging = self.buffer(
            dev,
            "readback",
            0,
            total,
            wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        );
        let mut enc = dev
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("readback"),
            });
        let mut offset = 0;
        for (src, bytes) in pieces {
            enc.copy_buffer_to_buffer(src, 0, &staging, offset, *bytes);
            offset += bytes.next_multiple_of(16);
        }
        let idx = dev.queue.submit([enc.finish()]);
        dev.wait(idx, timeout)?;
        let slice = staging.slice(0..total.max(16));
        let (tx, rx) = mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        let idx = dev.queue.submit([]);
        dev.wait(idx, timeout)?;
        match rx.recv_timeout(timeout) {
            Ok(Ok(())) => {}
            Ok(Err(e)) => return Err(GpuError::Readback(e.to_string())),
            Err(_) => {
                return Err(GpuError::Timeout {
                    timeout_s: timeout.as_secs_f64(),
                })
            }
        }
        let data = {
            let view = slice
                .get_mapped_range()
                .map_err(|e| GpuError::Readback(e.to_string()))?;
            let all: &[f32] = bytemuck::cast_slice(&view);
            let mut out = Vec::with_capacity(pieces.len());
            let mut at = 0usize;
            for (_, bytes) in pieces {
                let n = (*bytes / 4) as usize;
                out.push(all[at..at + n].to_vec());
                at += (bytes.next_multiple_of(16) / 4) as usize;
            }
            out
        };
        staging.unmap();
        Ok(data)
    }
}

/// A bind-group entry of a whole buffer of `size` bytes.
pub(super) fn entry(binding: u32, b: &wgpu::Buffer, size: u64) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: b,
            offset: 0,
            size: std::num::NonZeroU64::new(size),
        }),
    }
}
