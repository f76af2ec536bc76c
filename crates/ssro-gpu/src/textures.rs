//! Texture creation, upload of a CPU G-buffer, and read-back.

use glam::Vec3;
use ssro_core::GBuffer;

use crate::{GpuContext, GpuError, Result};

/// A 2D texture of one level, `width x height`: an error where the size is empty or
/// beyond the device's `max_texture_dimension_2d` (wgpu would panic).
pub(crate) fn texture(
    ctx: &GpuContext,
    label: &str,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> Result<wgpu::Texture> {
    check_texture_size(&ctx.device, label, width, height)?;
    Ok(ctx.device.create_texture(&wgpu::TextureDescriptor {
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
    }))
}

/// Whether `device` can make a 2D texture `width x height` (`what` names it in the
/// error): neither side 0, neither above `max_texture_dimension_2d`.
fn check_texture_size(device: &wgpu::Device, what: &str, width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(ssro_core::Error::param(
            "resolution",
            format!("{what}: {width}x{height} has no pixels"),
        )
        .into());
    }
    let max = device.limits().max_texture_dimension_2d;
    if width.max(height) > max {
        return Err(GpuError::Limit {
            what: format!("{what} of {width}x{height}"),
            needed: width.max(height).into(),
            limit: "max_texture_dimension_2d",
            max: max.into(),
        });
    }
    Ok(())
}

/// Whether each of `views` (named, for the error; `None` is skipped) can be
/// `width x height`, the size that `what` gives ("the constants describe"): its texture
/// has a level of that size. (A view's own level is not readable from wgpu's
/// `TextureView`; a view of a level of another size passes where another level fits.)
pub(crate) fn check_views(
    views: &[(&str, Option<&wgpu::TextureView>)],
    width: u32,
    height: u32,
    what: &str,
) -> Result<()> {
    for &(name, view) in views {
        let Some(t) = view.map(wgpu::TextureView::texture) else {
            continue;
        };
        let s = t.size();
        let level = |l: u32| ((s.width >> l).max(1), (s.height >> l).max(1));
        if !(0..t.mip_level_count()).any(|l| level(l) == (width, height)) {
            return Err(ssro_core::Error::SizeMismatch(format!(
                "the {name} texture is {}x{} ({} levels), but {what} {width}x{height}",
                s.width,
                s.height,
                t.mip_level_count()
            ))
            .into());
        }
    }
    Ok(())
}

/// Writes the whole of `tex` from `bytes`, rows of `bytes_per_pixel` a texel, packed:
/// an error, not wgpu's panic, where `bytes` is not exactly that long.
pub(crate) fn write(
    ctx: &GpuContext,
    tex: &wgpu::Texture,
    bytes: &[u8],
    bytes_per_pixel: u32,
) -> Result<()> {
    let size = tex.size();
    let need = u64::from(size.width) * u64::from(size.height) * u64::from(bytes_per_pixel);
    if bytes.len() as u64 != need {
        return Err(ssro_core::Error::SizeMismatch(format!(
            "{}x{} texels of {bytes_per_pixel} bytes need {need} bytes, got {}",
            size.width,
            size.height,
            bytes.len()
        ))
        .into());
    }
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
    Ok(())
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
    // In u64: a row of a texture at the largest sizes, padded, can pass u32.
    let row = u64::from(size.width) * u64::from(bytes_per_pixel);
    let align = u64::from(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
    let padded = row.div_ceil(align) * align;
    let bytes = padded * u64::from(size.height);
    let max = device.limits().max_buffer_size;
    if bytes > max {
        return Err(GpuError::Limit {
            what: format!("reading back a {}x{} texture", size.width, size.height),
            needed: bytes,
            limit: "max_buffer_size",
            max,
        });
    }
    // The copy's bytes per row are a u32: at most 2^32 - 1, and checked above only where
    // the device's buffers are smaller.
    let padded_row = u32::try_from(padded).map_err(|_| GpuError::Limit {
        what: format!("a read-back row of a {}-texel-wide texture", size.width),
        needed: padded,
        limit: "bytes_per_row (u32)",
        max: u32::MAX.into(),
    })?;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("read-back"),
        size: bytes,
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
                bytes_per_row: Some(padded_row),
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
    let (row, padded) = (row as usize, padded as usize);
    let mut out = Vec::with_capacity(row * size.height as usize);
    for y in 0..size.height as usize {
        let start = y * padded;
        out.extend_from_slice(&data[start..start + row]);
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
    ) -> Result<Self> {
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
    ) -> Result<Self> {
        let all = wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST;
        let (usage, material_usage) = (float_usage | all, material_usage | all);
        let make = |label, format, usage| texture(ctx, label, width, height, format, usage);
        Ok(UploadedGBuffer {
            width,
            height,
            depth: make("gbuffer depth", wgpu::TextureFormat::R32Float, usage)?,
            normal: make("gbuffer normal", wgpu::TextureFormat::Rgba32Float, usage)?,
            material: make(
                "gbuffer material",
                wgpu::TextureFormat::R32Uint,
                material_usage,
            )?,
            depth2: None,
        })
    }

    /// Uploads a validated CPU G-buffer.
    pub fn upload(ctx: &GpuContext, g: &GBuffer) -> Result<Self> {
        g.validate()?;
        let mut t = Self::new(ctx, g.width, g.height, wgpu::TextureUsages::empty())?;
        write(ctx, &t.depth, bytemuck::cast_slice(&g.depth), 4)?;
        let normals: Vec<[f32; 4]> = g.normal.iter().map(|n| [n.x, n.y, n.z, 0.0]).collect();
        write(ctx, &t.normal, bytemuck::cast_slice(&normals), 16)?;
        write(ctx, &t.material, bytemuck::cast_slice(&g.material), 4)?;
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
            )?;
            write(ctx, &tex, bytemuck::cast_slice(d2), 4)?;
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
