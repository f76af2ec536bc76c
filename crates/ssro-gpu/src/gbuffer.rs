//! The G-buffer raster pass.

use bytemuck::{Pod, Zeroable};
use ssro_core::{Camera, Scene};
use wgpu::util::DeviceExt;

use crate::error::scoped;
use crate::textures::{texture, UploadedGBuffer};
use crate::{GpuContext, Result};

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
}

impl GBufferTargets {
    /// Allocates targets of `width x height`, with a second depth layer if asked.
    pub fn with_layers(ctx: &GpuContext, width: u32, height: u32, second_layer: bool) -> Self {
        let mut t = Self::new(ctx, width, height);
        if second_layer {
            let usage = wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC;
            t.gbuffer.depth2 = Some(texture(
                ctx,
                "gbuffer depth2",
                width,
                height,
                wgpu::TextureFormat::R32Float,
                usage,
            ));
            t.zbuffer2 = Some(texture(
                ctx,
                "z-buffer 2",
                width,
                height,
                wgpu::TextureFormat::Depth32Float,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            ));
        }
        t
    }

    /// Allocates targets of `width x height`.
    pub fn new(ctx: &GpuContext, width: u32, height: u32) -> Self {
        GBufferTargets {
            zbuffer2: None,
            gbuffer: UploadedGBuffer::new(
                ctx,
                width,
                height,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            ),
            zbuffer: texture(
                ctx,
                "z-buffer",
                width,
                height,
                wgpu::TextureFormat::Depth32Float,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            ),
        }
    }
}

/// The raster pipeline that fills a [`GBufferTargets`].
pub struct GBufferPass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    peel: wgpu::RenderPipeline,
    peel_layout: wgpu::BindGroupLayout,
}

impl GBufferPass {
    /// Builds the pipelines (G-buffer and depth peeling) on `device`.
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        use crate::layout::{layouts, storage, texture, uniform};
        let module = crate::shaders::create(device, "gbuffer")?;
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
                "gbuffer_fs",
                &[
                    target(wgpu::TextureFormat::R32Float),
                    target(wgpu::TextureFormat::Rgba32Float),
                    target(wgpu::TextureFormat::R32Uint),
                ],
            );
            let float = wgpu::TextureSampleType::Float { filterable: false };
            let (peel_layout, peel_pl) = layouts(
                device,
                "gbuffer peel",
                &[
                    uniform(0, wgpu::ShaderStages::VERTEX),
                    texture(2, wgpu::ShaderStages::FRAGMENT, float),
                ],
            );
            let peel = raster(
                "gbuffer peel",
                &peel_pl,
                "gbuffer_peel_fs",
                &[target(wgpu::TextureFormat::R32Float)],
            );
            GBufferPass {
                pipeline,
                layout,
                peel,
                peel_layout,
            }
        })
    }

    /// Records the raster of `mesh` seen by `camera` into `targets` (cleared first), and the
    /// depth-peeling pass for the second layer when `targets` has one.
    pub fn record(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        mesh: &GpuMesh,
        camera: &Camera,
        targets: &GBufferTargets,
    ) -> Result<()> {
        camera.validate()?;
        let uniform = GBufferUniform {
            view: camera.view().to_cols_array_2d(),
            clip_from_view: camera.clip_from_view_reversed_z().to_cols_array_2d(),
        };
        let g = &targets.gbuffer;
        let views = [&g.depth, &g.normal, &g.material, &targets.zbuffer]
            .map(|t| t.create_view(&Default::default()));
        // One uniform buffer serves both passes.
        let (bind_group, buf) = scoped(device, "gbuffer bind group", || {
            let buf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("gbuffer uniform"),
                contents: bytemuck::bytes_of(&uniform),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("gbuffer"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: buf.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: mesh.double_sided.as_entire_binding(),
                    },
                ],
            });
            (group, buf)
        })?;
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
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.draw(0..mesh.vertex_count, 0..1);
        };
        let colors = [
            attach(&views[0], 0.0),
            attach(&views[1], 0.0),
            attach(&views[2], u32::MAX as f64),
        ];
        draw("gbuffer", &self.pipeline, &bind_group, &colors, &views[3]);
        if let (Some(d2), Some(z2)) = (&g.depth2, &targets.zbuffer2) {
            // Depth peeling: the nearest surface behind the first layer.
            let first = g.depth.create_view(&Default::default());
            let (d2v, z2v) = (
                d2.create_view(&Default::default()),
                z2.create_view(&Default::default()),
            );
            let peel_group = scoped(device, "gbuffer peel bind group", || {
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("gbuffer peel"),
                    layout: &self.peel_layout,
                    entries: &[
                        wgpu::BindGroupEntry {
                            binding: 0,
                            resource: buf.as_entire_binding(),
                        },
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: wgpu::BindingResource::TextureView(&first),
                        },
                    ],
                })
            })?;
            draw(
                "gbuffer peel",
                &self.peel,
                &peel_group,
                &[attach(&d2v, 0.0)],
                &z2v,
            );
        }
        Ok(())
    }
}
