//! The edge-aware denoise pass (`denoise.wgsl`).

use bytemuck::{Pod, Zeroable};
use ssro_core::ssro::{DenoiseParams, VisibilityMap};
use ssro_core::GBuffer;

use crate::error::scoped;
use crate::layout;
use crate::textures::{check_views, read_texture, texture, write, UploadedGBuffer};
use crate::uniform::KeptUniform;
use crate::{DepthInput, GpuContext, GpuError, InputDecode, NormalInput, Result};

/// `struct DenoiseUniform` in `denoise.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct DenoiseUniform {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Window half-size.
    pub radius_px: u32,
    /// Relative depth sigma.
    pub sigma_depth: f32,
    /// Squarings of the normal weight.
    pub normal_squarings: u32,
    /// Padding.
    pub _pad: [u32; 3],
}

/// A renderer's own textures for one filter: depth and normals as an [`InputDecode`]
/// describes them (as the SSRO pass reads them, [`crate::SsroInputs`]), the visibility the
/// SSRO pass wrote (an `R32Float` texture of Visibility codes / 255), and an `R32Float`
/// storage output of one level. The filter covers the output texture; the other views'
/// textures must have a level of its size.
pub struct DenoiseInputs<'a> {
    /// Depth, decoded as [`InputDecode`]'s [`DepthInput`] says.
    pub depth: &'a wgpu::TextureView,
    /// Normals in `xyz`, decoded as [`InputDecode`]'s [`NormalInput`] and unorm flag say.
    pub normal: &'a wgpu::TextureView,
    /// The SSRO pass's output.
    pub visibility: &'a wgpu::TextureView,
    /// Graded visibility in [0, 1], -1 where there is no surface.
    pub output: &'a wgpu::TextureView,
}

/// The denoise compute pipeline.
pub struct DenoisePass {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
}

impl DenoisePass {
    /// Builds the pipeline on `device`.
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        let module = crate::shaders::create(device, "denoise")?;
        scoped(device, "denoise pipeline", || {
            use crate::layout::{compute_pipeline, float_texture, storage_texture, uniform};
            let (pipeline, layout) = compute_pipeline(
                device,
                "denoise",
                &module,
                "denoise_main",
                &[
                    uniform(0, wgpu::ShaderStages::COMPUTE),
                    float_texture(1),
                    float_texture(2),
                    float_texture(3),
                    storage_texture(4, wgpu::TextureFormat::R32Float),
                    uniform(5, wgpu::ShaderStages::COMPUTE),
                ],
            );
            DenoisePass { pipeline, layout }
        })
    }

    /// Records the filter of `visibility` (an `R32Float` texture of Visibility codes / 255,
    /// as [`crate::SsroPass`] writes) into `output` (`R32Float`, storage), on a G-buffer
    /// of this crate's formats.
    ///
    /// This makes a uniform buffer and a bind group each call; to filter the same
    /// textures every frame, make them once with [`DenoisePass::bind`] and record with
    /// [`DenoisePass::dispatch`], which makes nothing.
    pub fn record(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        gbuffer: &UploadedGBuffer,
        visibility: &wgpu::TextureView,
        output: &wgpu::TextureView,
        params: &DenoiseParams,
    ) -> Result<()> {
        let binding = self.bind(device, gbuffer, visibility, output, params)?;
        self.dispatch(encoder, &binding);
        Ok(())
    }

    /// Makes the resources of a filter of these textures that later frames reuse: the
    /// uniforms (written from `params`) and the bind group. The G-buffer is this crate's
    /// (linear depth, view-space normals); [`DenoisePass::bind_inputs`] takes your own.
    pub fn bind(
        &self,
        device: &wgpu::Device,
        gbuffer: &UploadedGBuffer,
        visibility: &wgpu::TextureView,
        output: &wgpu::TextureView,
        params: &DenoiseParams,
    ) -> Result<DenoiseBinding> {
        // `bind_inputs` holds every view, the G-buffer's among them, to the output's size.
        let d = gbuffer.depth.create_view(&Default::default());
        let n = gbuffer.normal.create_view(&Default::default());
        let inputs = DenoiseInputs {
            depth: &d,
            normal: &n,
            visibility,
            output,
        };
        let decode = InputDecode::new(DepthInput::Linear, NormalInput::View, false)?;
        self.bind_inputs(device, &inputs, &decode, params)
    }

    /// [`DenoisePass::bind`] on a renderer's own depth and normals, decoded as `decode`
    /// says (as [`crate::SsroPass::bind`] takes them). The decoding is the binding's:
    /// for other clip planes or another view rotation, make another.
    pub fn bind_inputs(
        &self,
        device: &wgpu::Device,
        inputs: &DenoiseInputs,
        decode: &InputDecode,
        params: &DenoiseParams,
    ) -> Result<DenoiseBinding> {
        params.validate()?;
        // The filter covers the output, which is a storage view of one level: of a
        // texture of one level, its size is known.
        let out = inputs.output.texture();
        if out.mip_level_count() != 1 {
            return Err(GpuError::Core(ssro_core::Error::param(
                "output",
                format!(
                    "a texture of {} levels; the filter's output needs one",
                    out.mip_level_count()
                ),
            )));
        }
        let (w, h) = (out.width(), out.height());
        let views = [
            ("depth", Some(inputs.depth)),
            ("normal", Some(inputs.normal)),
            ("visibility", Some(inputs.visibility)),
        ];
        check_views(&views, w, h, "the output is")?;
        let uniform = DenoiseUniform::new(w, h, params);
        scoped(device, "denoise bind group", || {
            let uniform = KeptUniform::new(device, "denoise uniform", uniform);
            let decode = KeptUniform::new(device, "denoise input decode", *decode);
            let view = wgpu::BindingResource::TextureView;
            let group = layout::bind_group(
                device,
                "denoise",
                &self.layout,
                vec![
                    (0, uniform.resource()),
                    (1, view(inputs.depth)),
                    (2, view(inputs.normal)),
                    (3, view(inputs.visibility)),
                    (4, view(inputs.output)),
                    (5, decode.resource()),
                ],
            );
            DenoiseBinding {
                group,
                uniform,
                _decode: decode,
            }
        })
    }

    /// Brings `binding` to this frame's `params`, writing its uniform (with
    /// `Queue::write_buffer`) only where they changed; parameters that
    /// [`DenoiseParams::validate`] refuses are an error, and leave the binding as it was.
    pub fn update(
        &self,
        queue: &wgpu::Queue,
        binding: &mut DenoiseBinding,
        params: &DenoiseParams,
    ) -> Result<()> {
        params.validate()?;
        let u = binding.uniform.get();
        let uniform = DenoiseUniform::new(u.width, u.height, params);
        binding.uniform.set(queue, uniform);
        Ok(())
    }

    /// Records `binding`'s filter into `encoder`, making no resource.
    pub fn dispatch(&self, encoder: &mut wgpu::CommandEncoder, binding: &DenoiseBinding) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("denoise"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &binding.group, &[]);
        let u = binding.uniform.get();
        pass.dispatch_workgroups(u.width.div_ceil(8), u.height.div_ceil(8), 1);
    }
}

impl DenoiseUniform {
    /// The uniform of a `width x height` image filtered with `params`.
    fn new(width: u32, height: u32, params: &DenoiseParams) -> Self {
        DenoiseUniform {
            width,
            height,
            radius_px: params.radius_px,
            sigma_depth: params.sigma_depth,
            normal_squarings: params.normal_squarings,
            _pad: [0; 3],
        }
    }
}

/// One denoise filter's resources, kept from frame to frame ([`DenoisePass::bind`]): its
/// uniform and its bind group on the textures' views. [`DenoisePass::dispatch`] records
/// it without making anything.
pub struct DenoiseBinding {
    group: wgpu::BindGroup,
    uniform: KeptUniform<DenoiseUniform>,
    /// Kept for the bind group, which reads it; written once.
    _decode: KeptUniform<InputDecode>,
}

/// Runs the GPU denoise on a CPU G-buffer and visibility map and reads the graded result.
pub fn denoise_on_gbuffer(
    ctx: &GpuContext,
    pass: &DenoisePass,
    g: &GBuffer,
    vis: &VisibilityMap,
    params: &DenoiseParams,
) -> Result<Vec<f32>> {
    // The checks of the CPU's `denoise`, before anything is made.
    vis.validate_for(g.width, g.height, "the G-buffer")?;
    params.validate()?;
    let up = UploadedGBuffer::upload(ctx, g)?;
    let usage = wgpu::TextureUsages::TEXTURE_BINDING
        | wgpu::TextureUsages::COPY_DST
        | wgpu::TextureUsages::STORAGE_BINDING
        | wgpu::TextureUsages::COPY_SRC;
    let vtex = texture(
        ctx,
        "visibility in",
        g.width,
        g.height,
        wgpu::TextureFormat::R32Float,
        usage,
    )?;
    let codes: Vec<f32> = vis.data.iter().map(|&c| c as f32 / 255.0).collect();
    write(ctx, &vtex, bytemuck::cast_slice(&codes), 4)?;
    let out = texture(
        ctx,
        "graded",
        g.width,
        g.height,
        wgpu::TextureFormat::R32Float,
        usage,
    )?;
    let (vv, ov) = (
        vtex.create_view(&Default::default()),
        out.create_view(&Default::default()),
    );
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    pass.record(&ctx.device, &mut enc, &up, &vv, &ov, params)?;
    ctx.queue.submit([enc.finish()]);
    Ok(bytemuck::pod_collect_to_vec(&read_texture(ctx, &out, 4)?))
}
