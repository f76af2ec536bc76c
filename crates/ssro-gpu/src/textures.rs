//! Texture creation, upload of a CPU G-buffer, and read-back.

use glam::Vec3;
use ssro_core::GBuffer;

use crate::{GpuContext, GpuError, Result};

pub(crate) fn texture(
    ctx: &GpuContext,
    label: &str,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

pub(crate) fn write(ctx: &GpuContext, tex: &wgpu::Texture, bytes: &[u8], bytes_per_pixel: u32) {
    let size = tex.size();
    ctx.queue.write_texture(
        wgpu::TexelCopyTextureInfo {
            texture: tex,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        bytes,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(size.width * bytes_per_pixel),
            rows_per_image: Some(size.height),
        },
        size,
    );
}

/// Reads a whole 2D texture back as tightly packed rows of `bytes_per_pixel` bytes.
pub fn read_texture(
    ctx: &GpuContext,
    tex: &wgpu::Texture,
    bytes_per_pixel: u32,
) -> Result<Vec<u8>> {
    read_texture_with(&ctx.device, &ctx.queue, tex, bytes_per_pixel)
}

/// [`read_texture`] on any device and queue, such as a renderer's own: submits the copy
/// after the work already submitted and waits for it. The texture needs `COPY_SRC`.
pub fn read_texture_with(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    tex: &wgpu::Texture,
    bytes_per_pixel: u32,
) -> Result<Vec<u8>> {
    let size = tex.size();
    let row = size.width * bytes_per_pixel;
    let padded =
        row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("read-back"),
        size: padded as u64 * size.height as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = device.create_command_encoder(&Default::default());
    enc.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture: tex,
            mip_level: 0,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(size.height),
            },
        },
        size,
    );
    queue.submit([enc.finish()]);
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.slice(..).map_async(wgpu::MapMode::Read, move |r| {
        let _ = tx.send(r);
    });
    crate::context::wait_for(device)?;
    rx.recv()
        .map_err(|e| GpuError::Readback(e.to_string()))?
        .map_err(|e| GpuError::Readback(e.to_string()))?;
    let data = buffer
        .slice(..)
        .get_mapped_range()
        .map_err(|e| GpuError::Readback(e.to_string()))?;
    let mut out = Vec::with_capacity((row * size.height) as usize);
    for y in 0..size.height as usize {
        let start = y * padded as usize;
        out.extend_from_slice(&data[start..start + row as usize]);
    }
    drop(data);
    buffer.unmap();
    Ok(out)
}

/// A CPU G-buffer on the GPU: linear depth (R32Float), view-space normal (Rgba32Float)
/// and material (R32Uint), the formats [`crate::GBufferPass`] writes.
pub struct UploadedGBuffer {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear depth, 0 = no surface.
    pub depth: wgpu::Texture,
    /// View-space normal in `xyz`.
    pub normal: wgpu::Texture,
    /// Material index, `u32::MAX` = none.
    pub material: wgpu::Texture,
    /// Second depth layer (linear, R32Float), when there is one.
    pub depth2: Option<wgpu::Texture>,
}

impl UploadedGBuffer {
    pub(crate) fn new(
        ctx: &GpuContext,
        width: u32,
        height: u32,
        usage: wgpu::TextureUsages,
    ) -> Self {
        Self::with_usages(ctx, width, height, usage, usage)
    }

    /// Textures with `float_usage` for depth and normal and `material_usage` for the
    /// material, each also bindable and copyable both ways.
    pub(crate) fn with_usages(
        ctx: &GpuContext,
        width: u32,
        height: u32,
        float_usage: wgpu::TextureUsages,
        material_usage: wgpu::TextureUsages,
    ) -> Self {
        let all = wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST;
        let (usage, material_usage) = (float_usage | all, material_usage | all);
        UploadedGBuffer {
            width,
            height,
            depth: texture(
                ctx,
                "gbuffer depth",
                width,
                height,
                wgpu::TextureFormat::R32Float,
                usage,
            ),
            normal: texture(
                ctx,
                "gbuffer normal",
                width,
                height,
                wgpu::TextureFormat::Rgba32Float,
                usage,
            ),
            material: texture(
                ctx,
                "gbuffer material",
                width,
                height,
                wgpu::TextureFormat::R32Uint,
                material_usage,
            ),
            depth2: None,
        }
    }

    /// Uploads a validated CPU G-buffer.
    pub fn upload(ctx: &GpuContext, g: &GBuffer) -> Result<Self> {
        g.validate()?;
        let t = Self::new(ctx, g.width, g.height, wgpu::TextureUsages::empty());
        write(ctx, &t.depth, bytemuck::cast_slice(&g.depth), 4);
        let normals: Vec<[f32; 4]> = g.normal.iter().map(|n| [n.x, n.y, n.z, 0.0]).collect();
        write(ctx, &t.normal, bytemuck::cast_slice(&normals), 16);
        write(ctx, &t.material, bytemuck::cast_slice(&g.material), 4);
        let mut t = t;
        if let Some(d2) = &g.depth2 {
            let usage = wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::COPY_DST;
            let tex = texture(
                ctx,
                "gbuffer depth2",
                g.width,
                g.height,
                wgpu::TextureFormat::R32Float,
                usage,
            );
            write(ctx, &tex, bytemuck::cast_slice(d2), 4);
            t.depth2 = Some(tex);
        }
        Ok(t)
    }

    /// Reads the G-buffer back to the CPU.
    pub fn download(&self, ctx: &GpuContext) -> Result<GBuffer> {
        let depth: Vec<f32> = bytemuck::pod_collect_to_vec(&read_texture(ctx, &self.depth, 4)?);
        let n4: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&read_texture(ctx, &self.normal, 16)?);
        let material: Vec<u32> =
            bytemuck::pod_collect_to_vec(&read_texture(ctx, &self.material, 4)?);
        Ok(GBuffer {
            width: self.width,
            height: self.height,
            depth,
            normal: n4
                .into_iter()
                .map(|n| Vec3::new(n[0], n[1], n[2]))
                .collect(),
            material,
            depth2: match &self.depth2 {
                Some(t) => Some(bytemuck::pod_collect_to_vec(&read_texture(ctx, t, 4)?)),
                None => None,
            },
        })
    }
}
