//! The composite pass: shading with the SSRO visibility into linear RGB.

use bytemuck::{Pod, Zeroable};
use ssro_core::{Camera, EnvMap, Material, Sh9, SsroConstants};
use wgpu::util::DeviceExt;

use crate::error::scoped;
use crate::layout;
use crate::textures::{texture, write, UploadedGBuffer};
use crate::uniform::KeptUniform;
use crate::{GpuContext, Result};

/// One material as the shader reads it (`struct MaterialGpu` in `composite.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct MaterialGpu {
    albedo: [f32; 4],
    f0: [f32; 4],
}

/// `struct CompositeUniform` in `composite.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct CompositeUniform {
    c: SsroConstants,
    world_from_view: [[f32; 4]; 3],
    sh: [[f32; 4]; 9],
    env_width: u32,
    env_height: u32,
    _pad: [u32; 2],
}

/// The textures one composite reads and writes.
pub struct CompositeInputs<'a> {
    /// Linear depth, view-space normal and material.
    pub gbuffer: &'a UploadedGBuffer,
    /// An `R32Float` visibility texture from [`crate::SsroPass`].
    pub visibility: &'a wgpu::Texture,
    /// `Rgba32Float` storage texture for the linear RGB result.
    pub output: &'a wgpu::Texture,
}

/// The composite compute pipeline, with the environment map and materials it shades with.
pub struct CompositePass {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    env: wgpu::Texture,
    sh: Sh9,
    materials: wgpu::Buffer,
}

impl CompositePass {
    /// Builds the pipeline and uploads the environment (as `Rgba32Float`, read with
    /// `textureLoad` and filtered in the shader exactly as `EnvMap::sample` does) and the
    /// materials.
    pub fn new(ctx: &GpuContext, env: &EnvMap, sh: Sh9, materials: &[Material]) -> Result<Self> {
        env.validate()?;
        let device = &ctx.device;
        let module = crate::shaders::create(device, "composite")?;
        let env_tex = texture(
            ctx,
            "environment",
            env.width,
            env.height,
            wgpu::TextureFormat::Rgba32Float,
            wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        )?;
        let texels: Vec<[f32; 4]> = env.texels.iter().map(|t| [t.x, t.y, t.z, 1.0]).collect();
        write(ctx, &env_tex, bytemuck::cast_slice(&texels), 16)?;
        let mats: Vec<MaterialGpu> = materials
            .iter()
            .map(|m| {
                let (a, f) = (m.albedo(), m.f0());
                MaterialGpu {
                    albedo: [a.x, a.y, a.z, 0.0],
                    f0: [f.x, f.y, f.z, 0.0],
                }
            })
            .collect();
        scoped(device, "composite pipeline", || {
            use crate::layout::{
                compute_pipeline, float_texture, storage, storage_texture, texture, uniform,
            };
            let stage = wgpu::ShaderStages::COMPUTE;
            let (pipeline, layout) = compute_pipeline(
                device,
                "composite",
                &module,
                "composite_main",
                &[
                    uniform(0, stage),
                    float_texture(1),
                    float_texture(2),
                    texture(3, stage, wgpu::TextureSampleType::Uint),
                    float_texture(4),
                    float_texture(5),
                    storage(6, stage),
                    storage_texture(7, wgpu::TextureFormat::Rgba32Float),
                ],
            );
            let materials = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("materials"),
                contents: bytemuck::cast_slice(&mats),
                usage: wgpu::BufferUsages::STORAGE,
            });
            CompositePass {
                pipeline,
                layout,
                env: env_tex,
                sh,
                materials,
            }
        })
    }

    /// Records the composite of `io.gbuffer` and `io.visibility` into `io.output`.
    ///
    /// This makes a uniform buffer and a bind group each call; a renderer that shades
    /// the same textures every frame makes them once with [`CompositePass::bind`],
    /// moves the camera with [`CompositePass::update`] and records with
    /// [`CompositePass::dispatch`], which makes nothing.
    pub fn record(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        io: &CompositeInputs,
        camera: &Camera,
        constants: &SsroConstants,
    ) -> Result<()> {
        let binding = self.bind(device, io, camera, constants)?;
        self.dispatch(encoder, &binding);
        Ok(())
    }

    /// Makes the resources of a composite of `io` that later frames reuse: the uniform
    /// (written from `camera` and `constants`) and the bind group.
    pub fn bind(
        &self,
        device: &wgpu::Device,
        io: &CompositeInputs,
        camera: &Camera,
        constants: &SsroConstants,
    ) -> Result<CompositeBinding> {
        let CompositeInputs {
            gbuffer,
            visibility,
            output,
        } = io;
        let uniform = self.uniform(camera, constants)?;
        let views = [
            &gbuffer.depth,
            &gbuffer.normal,
            &gbuffer.material,
            visibility,
            &self.env,
            output,
        ]
        .map(|t| t.create_view(&Default::default()));
        scoped(device, "composite bind group", || {
            let uniform = KeptUniform::new(device, "composite uniform", uniform);
            let [depth, normal, material, visibility, env, output] = &views;
            let view = wgpu::BindingResource::TextureView;
            let group = layout::bind_group(
                device,
                "composite",
                &self.layout,
                vec![
                    (0, uniform.resource()),
                    (1, view(depth)),
                    (2, view(normal)),
                    (3, view(material)),
                    (4, view(visibility)),
                    (5, view(env)),
                    (6, self.materials.as_entire_binding()),
                    (7, view(output)),
                ],
            );
            CompositeBinding { group, uniform }
        })
    }

    /// Brings `binding` to this frame's `camera` and `constants`, writing its uniform
    /// (with `Queue::write_buffer`) only where they changed.
    pub fn update(
        &self,
        queue: &wgpu::Queue,
        binding: &mut CompositeBinding,
        camera: &Camera,
        constants: &SsroConstants,
    ) -> Result<()> {
        binding.uniform.set(queue, self.uniform(camera, constants)?);
        Ok(())
    }

    /// Records `binding`'s composite into `encoder`, making no resource.
    pub fn dispatch(&self, encoder: &mut wgpu::CommandEncoder, binding: &CompositeBinding) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("composite"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &binding.group, &[]);
        let c = &binding.uniform.get().c;
        pass.dispatch_workgroups(c.width.div_ceil(8), c.height.div_ceil(8), 1);
    }

    /// The uniform of one frame, for a valid `camera`.
    fn uniform(&self, camera: &Camera, constants: &SsroConstants) -> Result<CompositeUniform> {
        camera.validate()?;
        let r = camera.view_to_world_rotation();
        let col = |c: glam::Vec3| [c.x, c.y, c.z, 0.0];
        Ok(CompositeUniform {
            c: *constants,
            world_from_view: [col(r.x_axis), col(r.y_axis), col(r.z_axis)],
            sh: self.sh.to_gpu(),
            env_width: self.env.width(),
            env_height: self.env.height(),
            _pad: [0; 2],
        })
    }
}

/// One composite's resources, kept from frame to frame ([`CompositePass::bind`]): its
/// uniform and its bind group on the inputs' views. [`CompositePass::dispatch`] records
/// it without making anything.
pub struct CompositeBinding {
    group: wgpu::BindGroup,
    uniform: KeptUniform<CompositeUniform>,
}
