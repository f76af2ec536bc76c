//! The G-buffer raster pass.

use bytemuck::{Pod, Zeroable};
use ssro_core::{Camera, Scene};
use wgpu::util::DeviceExt;

use crate::error::scoped;
use crate::layout;
use crate::textures::{texture, UploadedGBuffer};
use crate::uniform::KeptUniform;
use crate::{GpuContext, GpuError, Result};

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct Vertex {
    position: [f32; 3],
    normal: [f32; 3],
    material: u32,
}

/// A scene's triangles on the GPU: one vertex buffer (position, normal, material) for
/// every mesh, and each material's double-sided flag.
pub struct GpuMesh {
    vertices: wgpu::Buffer,
    vertex_count: u32,
    double_sided: wgpu::Buffer,
}

impl GpuMesh {
    /// Uploads every triangle of a validated scene.
    pub fn new(ctx: &GpuContext, scene: &Scene) -> Result<Self> {
        scene.validate()?;
        let mut verts = Vec::with_capacity(scene.triangle_count() * 3);
        for m in &scene.meshes {
            for &i in &m.indices {
                verts.push(Vertex {
                    position: m.positions[i as usize].to_array(),
                    normal: m.normals[i as usize].to_array(),
                    material: m.material,
                });
            }
        }
        let flags: Vec<u32> = scene
            .materials
            .iter()
            .map(|m| m.double_sided as u32)
            .collect();
        // wgpu panics on a buffer it cannot make from contents; say which limit instead.
        let bytes = std::mem::size_of_val(verts.as_slice()) as u64;
        let max = ctx.device.limits().max_buffer_size;
        if bytes > max {
            return Err(GpuError::Limit {
                what: format!("the vertices of {} triangles", scene.triangle_count()),
                needed: bytes,
                limit: "max_buffer_size",
                max,
            });
        }
        scoped(&ctx.device, "mesh upload", || GpuMesh {
            vertices: ctx
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("vertices"),
                    contents: bytemuck::cast_slice(&verts),
                    usage: wgpu::BufferUsages::VERTEX,
                }),
            vertex_count: verts.len() as u32,
            double_sided: ctx
                .device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("double-sided flags"),
                    contents: bytemuck::cast_slice(&flags),
                    usage: wgpu::BufferUsages::STORAGE,
                }),
        })
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct GBufferUniform {
    view: [[f32; 4]; 4],
    clip_from_view: [[f32; 4]; 4],
}

/// How [`GBufferPass`] writes the G-buffer's float targets (linear depth, `R32Float`, and
/// normal, `Rgba32Float`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GBufferFormats {
    /// Straight into float colour targets.
    Float,
    /// As their bits into `R32Uint` / `Rgba32Uint` targets, then a compute pass
    /// (`gbuffer_unpack.wgsl`) copies the bits into the float textures: the same values
    /// bit for bit. For adapters that cannot render to 32-bit float targets, such as
    /// wgpu's GL backend on a desktop GL context (Mesa's llvmpipe among them: wgpu finds
    /// float colour buffers there only through extensions that such a context does not
    /// list).
    Bits,
}

impl GBufferFormats {
    /// [`GBufferFormats::Float`] where `adapter` can render to `R32Float` and
    /// `Rgba32Float`, else [`GBufferFormats::Bits`]: right for a device that enables
    /// `TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES` (as [`GpuContext::new`] does where the
    /// adapter has it); for any other, [`GBufferFormats::for_device`].
    pub fn for_adapter(adapter: &wgpu::Adapter) -> Self {
        Self::rendering(|f| adapter.get_texture_format_features(f).allowed_usages)
    }

    /// What `device`, made from `adapter`, can render: it may use the adapter's own
    /// format features only where it enables `TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES`
    /// or the adapter is below WebGPU's format support (GL), and otherwise WebGPU's
    /// guaranteed ones, as wgpu itself decides.
    pub fn for_device(adapter: &wgpu::Adapter, device: &wgpu::Device) -> Self {
        let features = device.features();
        let own = features.contains(wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES)
            || !adapter
                .get_downlevel_capabilities()
                .flags
                .contains(wgpu::DownlevelFlags::WEBGPU_TEXTURE_FORMAT_SUPPORT);
        if own {
            Self::for_adapter(adapter)
        } else {
            Self::rendering(|f| f.guaranteed_format_features(features).allowed_usages)
        }
    }

    /// `Float` where both float formats have `RENDER_ATTACHMENT` in `usages`.
    fn rendering(usages: impl Fn(wgpu::TextureFormat) -> wgpu::TextureUsages) -> Self {
        let renders = |f| usages(f).contains(wgpu::TextureUsages::RENDER_ATTACHMENT);
        if renders(wgpu::TextureFormat::R32Float) && renders(wgpu::TextureFormat::Rgba32Float) {
            GBufferFormats::Float
        } else {
            GBufferFormats::Bits
        }
    }

    /// The peel pass's binding of the first layer's depth: the floats at 2, their bits
    /// at 3 (`first_depth` and `first_depth_bits` in `gbuffer.wgsl`).
    fn first_layer_binding(self) -> u32 {
        match self {
            GBufferFormats::Float => 2,
            GBufferFormats::Bits => 3,
        }
    }
}

/// [`layout::bind_group`], its validation scoped as `stage`.
fn scoped_group(
    device: &wgpu::Device,
    stage: &'static str,
    layout: &wgpu::BindGroupLayout,
    entries: Vec<(u32, wgpu::BindingResource)>,
) -> Result<wgpu::BindGroup> {
    scoped(device, stage, || {
        layout::bind_group(device, stage, layout, entries)
    })
}

/// The integer targets of [`GBufferFormats::Bits`]: the bits of depth, normal and the
/// second layer's depth, as rendered.
struct BitTargets {
    depth: wgpu::Texture,
    normal: wgpu::Texture,
    depth2: Option<wgpu::Texture>,
}

/// The G-buffer targets of one size: the three colour targets of [`UploadedGBuffer`]
/// plus the hardware depth buffer used for the z-test, and optionally the second layer
/// (`gbuffer.depth2`) with its own z-buffer.
pub struct GBufferTargets {
    /// Linear depth, normal and material (and the second layer's depth).
    pub gbuffer: UploadedGBuffer,
    /// The peel pass's z-buffer, when there is a second layer.
    pub zbuffer2: Option<wgpu::Texture>,
    /// `Depth32Float` z-buffer with reversed Z (near = 1, far = 0, cleared to 0): a
    /// float depth buffer keeps its precision at every distance only this way round.
    pub zbuffer: wgpu::Texture,
    /// With [`GBufferFormats::Bits`], what the raster writes before the unpack.
    bits: Option<BitTargets>,
}

impl GBufferTargets {
    /// Allocates targets of `width x height`, with a second depth layer if asked, in
    /// the formats of `ctx`'s adapter ([`GpuContext::gbuffer_formats`]).
    /// An error where the size is empty or beyond the device's texture limit.
    pub fn with_layers(
        ctx: &GpuContext,
        width: u32,
        height: u32,
        second_layer: bool,
    ) -> Result<Self> {
        // The adapter renders its own formats: only the size can fail, and is checked.
        Self::allocate(ctx, width, height, second_layer, ctx.gbuffer_formats)
    }

    /// Allocates targets of `width x height` in the formats of `ctx`'s adapter.
    pub fn new(ctx: &GpuContext, width: u32, height: u32) -> Result<Self> {
        Self::with_layers(ctx, width, height, false)
    }

    /// [`GBufferTargets::with_layers`] for a [`GBufferPass`] made with `formats`; an
    /// error where the adapter cannot make them ([`GBufferFormats::Float`] on an adapter
    /// that cannot render to float targets).
    pub fn with_formats(
        ctx: &GpuContext,
        width: u32,
        height: u32,
        second_layer: bool,
        formats: GBufferFormats,
    ) -> Result<Self> {
        scoped(&ctx.device, "gbuffer targets", || {
            Self::allocate(ctx, width, height, second_layer, formats)
        })?
    }

    fn allocate(
        ctx: &GpuContext,
        width: u32,
        height: u32,
        second_layer: bool,
        formats: GBufferFormats,
    ) -> Result<Self> {
        use wgpu::TextureUsages as U;
        let bits = formats == GBufferFormats::Bits;
        // The float textures are render targets, or with bits the unpack's output.
        let float_usage = if bits {
            U::STORAGE_BINDING
        } else {
            U::RENDER_ATTACHMENT
        };
        let gbuffer =
            UploadedGBuffer::with_usages(ctx, width, height, float_usage, U::RENDER_ATTACHMENT)?;
        let raw = |label, format| {
            texture(
                ctx,
                label,
                width,
                height,
                format,
                U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
            )
        };
        let mut t = GBufferTargets {
            gbuffer,
            zbuffer2: None,
            zbuffer: texture(
                ctx,
                "z-buffer",
                width,
                height,
                wgpu::TextureFormat::Depth32Float,
                U::RENDER_ATTACHMENT | U::TEXTURE_BINDING,
            )?,
            bits: match bits {
                true => Some(BitTargets {
                    depth: raw("gbuffer depth bits", wgpu::TextureFormat::R32Uint)?,
                    normal: raw("gbuffer normal bits", wgpu::TextureFormat::Rgba32Uint)?,
                    depth2: None,
                }),
                false => None,
            },
        };
        if second_layer {
            t.gbuffer.depth2 = Some(texture(
                ctx,
                "gbuffer depth2",
                width,
                height,
                wgpu::TextureFormat::R32Float,
                float_usage | U::TEXTURE_BINDING | U::COPY_SRC,
            )?);
            if let Some(b) = &mut t.bits {
                b.depth2 = Some(raw("gbuffer depth2 bits", wgpu::TextureFormat::R32Uint)?);
            }
            t.zbuffer2 = Some(texture(
                ctx,
                "z-buffer 2",
                width,
                height,
                wgpu::TextureFormat::Depth32Float,
                U::RENDER_ATTACHMENT,
            )?);
        }
        Ok(t)
    }

    /// The formats these targets were made for.
    pub fn formats(&self) -> GBufferFormats {
        if self.bits.is_some() {
            GBufferFormats::Bits
        } else {
            GBufferFormats::Float
        }
    }
}

/// The raster pipeline that fills a [`GBufferTargets`].
pub struct GBufferPass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    peel: wgpu::RenderPipeline,
    peel_layout: wgpu::BindGroupLayout,
    /// With [`GBufferFormats::Bits`] (and only then): the unpack of one channel and of
    /// four, and their layouts.
    unpack: Option<[(wgpu::ComputePipeline, wgpu::BindGroupLayout); 2]>,
}

impl GBufferPass {
    /// Builds the pipelines (G-buffer and depth peeling) on `device`, writing its float
    /// targets as `formats` says: [`GpuContext::gbuffer_formats`] for a
    /// [`GpuContext`]'s device, [`GBufferFormats::for_device`] for your own.
    pub fn new(device: &wgpu::Device, formats: GBufferFormats) -> Result<Self> {
        use crate::layout::{
            compute_pipeline, layouts, storage, storage_texture, texture, uniform,
        };
        let module = crate::shaders::create(device, "gbuffer")?;
        let bits = formats == GBufferFormats::Bits;
        let (depth_format, normal_format) = if bits {
            (
                wgpu::TextureFormat::R32Uint,
                wgpu::TextureFormat::Rgba32Uint,
            )
        } else {
            (
                wgpu::TextureFormat::R32Float,
                wgpu::TextureFormat::Rgba32Float,
            )
        };
        let suffix = if bits { "_bits" } else { "" };
        let (fs, peel_fs) = (
            format!("gbuffer_fs{suffix}"),
            format!("gbuffer_peel_fs{suffix}"),
        );
        let unpack = if bits {
            let module = crate::shaders::create(device, "gbuffer_unpack")?;
            let uint = wgpu::TextureSampleType::Uint;
            let input = texture(0, wgpu::ShaderStages::COMPUTE, uint);
            Some(scoped(device, "gbuffer unpack pipeline", || {
                [
                    compute_pipeline(
                        device,
                        "gbuffer unpack r",
                        &module,
                        "gbuffer_unpack_r",
                        &[input, storage_texture(1, wgpu::TextureFormat::R32Float)],
                    ),
                    compute_pipeline(
                        device,
                        "gbuffer unpack rgba",
                        &module,
                        "gbuffer_unpack_rgba",
                        &[input, storage_texture(2, wgpu::TextureFormat::Rgba32Float)],
                    ),
                ]
            })?)
        } else {
            None
        };
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };
        // Both passes rasterize the same vertices the same way: no culling, reversed Z.
        let raster = |label,
                      pl: &wgpu::PipelineLayout,
                      fs: &str,
                      targets: &[Option<wgpu::ColorTargetState>]| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(label),
                layout: Some(pl),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("gbuffer_vs"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: std::mem::size_of::<Vertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Uint32],
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    front_face: wgpu::FrontFace::Ccw,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: wgpu::TextureFormat::Depth32Float,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Greater),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some(fs),
                    compilation_options: Default::default(),
                    targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        scoped(device, "gbuffer pipeline", || {
            let (layout, pl) = layouts(
                device,
                "gbuffer",
                &[
                    uniform(0, wgpu::ShaderStages::VERTEX),
                    storage(1, wgpu::ShaderStages::FRAGMENT),
                ],
            );
            let pipeline = raster(
                "gbuffer",
                &pl,
                &fs,
                &[
                    target(depth_format),
                    target(normal_format),
                    target(wgpu::TextureFormat::R32Uint),
                ],
            );
            // The first layer's depth: floats, or their bits.
            let first = texture(
                formats.first_layer_binding(),
                wgpu::ShaderStages::FRAGMENT,
                if bits {
                    wgpu::TextureSampleType::Uint
                } else {
                    wgpu::TextureSampleType::Float { filterable: false }
                },
            );
            let (peel_layout, peel_pl) = layouts(
                device,
                "gbuffer peel",
                &[uniform(0, wgpu::ShaderStages::VERTEX), first],
            );
            let peel = raster("gbuffer peel", &peel_pl, &peel_fs, &[target(depth_format)]);
            GBufferPass {
                pipeline,
                layout,
                peel,
                peel_layout,
                unpack,
            }
        })
    }

    /// The formats this pass writes.
    pub fn formats(&self) -> GBufferFormats {
        if self.unpack.is_some() {
            GBufferFormats::Bits
        } else {
            GBufferFormats::Float
        }
    }

    /// Records the raster of `mesh` seen by `camera` into `targets` (cleared first), and the
    /// depth-peeling pass for the second layer when `targets` has one.
    ///
    /// This makes a uniform buffer and the bind groups each call; a renderer that draws
    /// into the same targets every frame makes them once with [`GBufferPass::bind`],
    /// moves the camera with [`GBufferPass::update`] and records with
    /// [`GBufferPass::draw`], which makes nothing.
    pub fn record(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        mesh: &GpuMesh,
        camera: &Camera,
        targets: &GBufferTargets,
    ) -> Result<()> {
        let binding = self.bind(device, mesh, camera, targets)?;
        self.draw(encoder, &binding);
        Ok(())
    }

    /// Makes the resources of a raster of `mesh` into `targets` that later frames reuse:
    /// the camera's uniform (written from `camera`), the views and the bind groups.
    pub fn bind(
        &self,
        device: &wgpu::Device,
        mesh: &GpuMesh,
        camera: &Camera,
        targets: &GBufferTargets,
    ) -> Result<GBufferBinding> {
        let uniform = GBufferUniform::new(camera)?;
        if targets.formats() != self.formats() {
            return Err(GpuError::Validation {
                stage: "gbuffer targets",
                message: format!(
                    "targets made for {:?} given to a G-buffer pass made for {:?}",
                    targets.formats(),
                    self.formats()
                ),
            });
        }
        let g = &targets.gbuffer;
        let view = |t: &wgpu::Texture| t.create_view(&Default::default());
        // What the raster writes: the float textures, or their bits' targets.
        let (depth, normal, depth2) = match &targets.bits {
            Some(b) => (&b.depth, &b.normal, b.depth2.as_ref()),
            None => (&g.depth, &g.normal, g.depth2.as_ref()),
        };
        let views = [depth, normal, &g.material, &targets.zbuffer].map(view);
        // One uniform buffer serves both passes.
        let (group, uniform) = scoped(device, "gbuffer bind group", || {
            let uniform = KeptUniform::new(device, "gbuffer uniform", uniform);
            let group = layout::bind_group(
                device,
                "gbuffer",
                &self.layout,
                vec![
                    (0, uniform.resource()),
                    (1, mesh.double_sided.as_entire_binding()),
                ],
            );
            (group, uniform)
        })?;
        let peel = match (depth2, &targets.zbuffer2) {
            (Some(d2), Some(z2)) => {
                // Depth peeling: the nearest surface behind the first layer.
                let group = scoped_group(
                    device,
                    "gbuffer peel bind group",
                    &self.peel_layout,
                    vec![
                        (0, uniform.resource()),
                        (
                            self.formats().first_layer_binding(),
                            wgpu::BindingResource::TextureView(&view(depth)),
                        ),
                    ],
                )?;
                Some((group, [view(d2), view(z2)]))
            }
            _ => None,
        };
        let mut unpack = Vec::new();
        if let (Some(b), Some(layouts)) = (&targets.bits, &self.unpack) {
            // The bits into the float textures, each pair the same size: depth and the
            // second layer with the one-channel unpack, normal with the four-channel.
            let mut jobs = vec![(&b.depth, &g.depth, 0), (&b.normal, &g.normal, 1)];
            if let (Some(from), Some(to)) = (&b.depth2, &g.depth2) {
                jobs.push((from, to, 0));
            }
            for (from, to, which) in jobs {
                let out = [1, 2][which];
                let group = scoped_group(
                    device,
                    "gbuffer unpack bind group",
                    &layouts[which].1,
                    vec![
                        (0, wgpu::BindingResource::TextureView(&view(from))),
                        (out, wgpu::BindingResource::TextureView(&view(to))),
                    ],
                )?;
                unpack.push((which, group));
            }
        }
        Ok(GBufferBinding {
            uniform,
            group,
            vertices: mesh.vertices.clone(),
            vertex_count: mesh.vertex_count,
            views,
            peel,
            unpack,
            size: (g.width, g.height),
        })
    }

    /// Points `binding` at `camera`, writing its uniform (with `Queue::write_buffer`) only
    /// where the view or projection changed.
    pub fn update(
        &self,
        queue: &wgpu::Queue,
        binding: &mut GBufferBinding,
        camera: &Camera,
    ) -> Result<()> {
        binding.uniform.set(queue, GBufferUniform::new(camera)?);
        Ok(())
    }

    /// Records `binding`'s raster (and its peel and unpack passes) into `encoder`, making
    /// no resource.
    pub fn draw(&self, encoder: &mut wgpu::CommandEncoder, binding: &GBufferBinding) {
        let attach = |view, c: f64| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color {
                        r: c,
                        g: 0.0,
                        b: 0.0,
                        a: 0.0,
                    }),
                    store: wgpu::StoreOp::Store,
                },
            })
        };
        // Both passes: cleared colour targets, a reversed-Z depth buffer cleared to 0, the
        // whole mesh drawn once.
        let mut draw = |label,
                        pipeline: &wgpu::RenderPipeline,
                        group: &wgpu::BindGroup,
                        colors: &[Option<wgpu::RenderPassColorAttachment>],
                        zbuffer| {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(label),
                color_attachments: colors,
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: zbuffer,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, group, &[]);
            pass.set_vertex_buffer(0, binding.vertices.slice(..));
            pass.draw(0..binding.vertex_count, 0..1);
        };
        let views = &binding.views;
        let colors = [
            attach(&views[0], 0.0),
            attach(&views[1], 0.0),
            attach(&views[2], u32::MAX as f64),
        ];
        draw(
            "gbuffer",
            &self.pipeline,
            &binding.group,
            &colors,
            &views[3],
        );
        if let Some((group, [d2, z2])) = &binding.peel {
            draw("gbuffer peel", &self.peel, group, &[attach(d2, 0.0)], z2);
        }
        if let Some(pipelines) = &self.unpack {
            let (w, h) = binding.size;
            for (which, group) in &binding.unpack {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("gbuffer unpack"),
                    timestamp_writes: None,
                });
                pass.set_pipeline(&pipelines[*which].0);
                pass.set_bind_group(0, group, &[]);
                pass.dispatch_workgroups(w.div_ceil(8), h.div_ceil(8), 1);
            }
        }
    }
}

impl GBufferUniform {
    /// The view and reversed-Z projection of a validated `camera`.
    fn new(camera: &Camera) -> Result<Self> {
        camera.validate()?;
        Ok(GBufferUniform {
            view: camera.view().to_cols_array_2d(),
            clip_from_view: camera.clip_from_view_reversed_z().to_cols_array_2d(),
        })
    }
}

/// One G-buffer raster's resources, kept from frame to frame ([`GBufferPass::bind`]): the
/// camera's uniform, the targets' views and the bind groups. [`GBufferPass::draw`]
/// records it without making anything.
pub struct GBufferBinding {
    /// The camera's view and projection, which both passes read.
    uniform: KeptUniform<GBufferUniform>,
    group: wgpu::BindGroup,
    vertices: wgpu::Buffer,
    vertex_count: u32,
    /// Depth (or its bits), normal (or its bits), material and the z-buffer.
    views: [wgpu::TextureView; 4],
    /// The peel pass's bind group and its targets (second depth, its z-buffer).
    peel: Option<(wgpu::BindGroup, [wgpu::TextureView; 2])>,
    /// The unpack passes: which pipeline (one channel or four) and its bind group.
    unpack: Vec<(usize, wgpu::BindGroup)>,
    size: (u32, u32),
}
