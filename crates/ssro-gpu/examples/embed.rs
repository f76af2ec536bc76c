//! The SSRO pass inside your own wgpu renderer.
//!
//! ```sh
//! cargo run --release -p ssro-gpu --example embed            # writes out/embed.png
//! cargo run --release -p ssro-gpu --example embed -- my.png
//! ```
//!
//! Everything but the SSRO pass is the kind of code a renderer already has, written here
//! with plain wgpu: the device, and a raster pass (`embed.wgsl`) that draws a floor and
//! a wall into a reversed-Z `Depth32Float` depth buffer (infinite far plane) and
//! world-space normals in `Rgba16Float`. The SSRO pass is made once from that device and
//! bound once to those two textures as they are; each frame it records into the same
//! command encoder right after the raster. Its output, one `R32Float` texture of
//! visibility, would normally feed your composite. Here it is read back
//! (`ssro_gpu::read_texture_with`, which takes any device and queue), checked where the
//! answer is plain (the floor just in front of the wall is occluded, the floor near the
//! eye is not), and written as a grey PNG: white visible, black occluded, grey no surface.
//!
//! It runs on any adapter, `WGPU_BACKEND` picking the backend: seen on Mesa's lavapipe
//! (`vulkan`) and llvmpipe (`gl`), with the same counts.

use anyhow::{ensure, Context, Result};
use glam::{Mat3, Mat4, Vec3};
use ssro_core::{Projection, SsroConstants, SsroParams};
use ssro_gpu::{DepthInput, InputDecode, NormalInput, SsroInputs, SsroPass};
use wgpu::util::DeviceExt;

const WIDTH: u32 = 640;
const HEIGHT: u32 = 480;
const FOV_Y_DEG: f32 = 60.0;
const NEAR: f32 = 0.1;

fn main() -> Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "out/embed.png".into());

    // Your device.
    let instance =
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))
        .context("no wgpu adapter (set WGPU_BACKEND to choose a backend)")?;
    let (device, queue) = pollster::block_on(adapter.request_device(&Default::default()))?;
    println!("adapter: {}", adapter.get_info().name);

    // Your camera: right-handed view, a standard perspective with reversed Z and no far
    // plane. The SSRO pass needs only the image size, the vertical field of view and,
    // to decode the depth buffer, the near plane.
    let eye = Vec3::new(0.0, 1.5, 5.0);
    let view = glam::camera::rh::view::look_at_mat4(eye, Vec3::new(0.0, 1.0, -3.0), Vec3::Y);
    let aspect = WIDTH as f32 / HEIGHT as f32;
    // wgpu's clip space (the `directx` convention: y up, depth in [0, 1]).
    let proj = glam::camera::rh::proj::directx::perspective_infinite_reverse(
        FOV_Y_DEG.to_radians(),
        aspect,
        NEAR,
    );
    let clip_from_world = proj * view;

    // Your G-buffer.
    let target = |label, format, usage| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width: WIDTH,
                height: HEIGHT,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage,
            view_formats: &[],
        })
    };
    let attachment = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
    let depth = target("depth", wgpu::TextureFormat::Depth32Float, attachment);
    let normal = target("normal", wgpu::TextureFormat::Rgba16Float, attachment);
    let visibility = target(
        "visibility",
        ssro_gpu::VISIBILITY_FORMAT,
        wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::COPY_SRC,
    );
    let [depth_view, normal_view, visibility_view] =
        [&depth, &normal, &visibility].map(|t| t.create_view(&Default::default()));
    let raster = Raster::new(&device, &clip_from_world);

    // The SSRO pass: made once, reused for every frame and size.
    let pass = SsroPass::new(&device)?;
    let params = SsroParams {
        step_px: 4.0,
        radius: 2.0,
        ..Default::default()
    };
    let constants = SsroConstants::new(&params, &Projection::new(WIDTH, HEIGHT, FOV_Y_DEG))?;
    let decode = InputDecode::new(
        DepthInput::Hardware {
            near: NEAR,
            far: f32::INFINITY,
            reversed: true,
        },
        NormalInput::World {
            view_from_world: Mat3::from_mat4(view),
        },
        false,
    )?;

    // Its binding to your textures: uniforms and a bind group, made once.
    let inputs = SsroInputs {
        depth: &depth_view,
        normal: &normal_view,
        output: &visibility_view,
        depth2: None,
    };
    let mut binding = pass.bind(&device, &inputs, &constants, &decode)?;

    // A frame: your raster, then SSRO, in one encoder and one submit. `update` writes the
    // uniforms that changed (the view rotation, if the camera turned), and `dispatch`
    // records without making any wgpu resource.
    let mut encoder = device.create_command_encoder(&Default::default());
    raster.record(&mut encoder, &depth_view, &normal_view);
    pass.update(&device, &queue, &mut binding, &constants, &decode)?;
    pass.dispatch(&mut encoder, &binding, None);
    queue.submit([encoder.finish()]);
    let codes: Vec<u8> = ssro_gpu::read_texture_with(&device, &queue, &visibility, 4)?
        .chunks_exact(4)
        .map(|b| (f32::from_le_bytes(b.try_into().unwrap()) * 255.0).round() as u8)
        .collect();

    // What a reflection there sees, where the answer is plain.
    let at = |p: Vec3| {
        let ndc = clip_from_world.project_point3(p);
        let x = ((ndc.x + 1.0) * 0.5 * WIDTH as f32) as usize;
        let y = ((1.0 - ndc.y) * 0.5 * HEIGHT as f32) as usize;
        codes[y * WIDTH as usize + x]
    };
    let count = |code: u8| codes.iter().filter(|&&c| c == code).count();
    let (visible, occluded, empty) = (count(255), count(0), count(128));
    println!("{visible} visible, {occluded} occluded, {empty} without a surface");
    ensure!(
        visible + occluded + empty == codes.len(),
        "a code that is none of the three"
    );
    ensure!(empty > 0, "the sky above the wall should have no surface");
    ensure!(
        at(Vec3::new(0.0, 0.0, -2.7)) == 0,
        "the floor just in front of the wall should be occluded"
    );
    ensure!(
        at(Vec3::new(0.0, 0.0, 2.0)) == 255,
        "the floor near the eye should be visible"
    );

    if let Some(dir) = std::path::Path::new(&out).parent() {
        std::fs::create_dir_all(dir)?;
    }
    image::GrayImage::from_raw(WIDTH, HEIGHT, codes)
        .context("image size")?
        .save(&out)?;
    println!("wrote {out}");
    Ok(())
}

/// The stand-in for your renderer's G-buffer pass: a floor (y = 0) and a wall facing +z
/// (z = -3), drawn into a reversed-Z depth buffer and world-space normals.
struct Raster {
    pipeline: wgpu::RenderPipeline,
    group: wgpu::BindGroup,
    vertices: wgpu::Buffer,
    count: u32,
}

impl Raster {
    fn new(device: &wgpu::Device, clip_from_world: &Mat4) -> Self {
        let quad = |corners: [Vec3; 4], n: Vec3| {
            [0, 1, 2, 0, 2, 3].map(|i| {
                let p = corners[i];
                [p.x, p.y, p.z, n.x, n.y, n.z]
            })
        };
        let floor = quad(
            [
                [-8.0, 0.0, 8.0],
                [8.0, 0.0, 8.0],
                [8.0, 0.0, -8.0],
                [-8.0, 0.0, -8.0],
            ]
            .map(Vec3::from),
            Vec3::Y,
        );
        let wall = quad(
            [
                [-3.0, 0.0, -3.0],
                [3.0, 0.0, -3.0],
                [3.0, 2.5, -3.0],
                [-3.0, 2.5, -3.0],
            ]
            .map(Vec3::from),
            Vec3::Z,
        );
        let data: Vec<[f32; 6]> = floor.into_iter().chain(wall).collect();
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("scene"),
            contents: bytemuck::cast_slice(&data),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let camera = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some("camera"),
            contents: bytemuck::bytes_of(&clip_from_world.to_cols_array()),
            usage: wgpu::BufferUsages::UNIFORM,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("embed"),
            source: wgpu::ShaderSource::Wgsl(include_str!("embed.wgsl").into()),
        });
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("raster"),
            layout: None,
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs"),
                compilation_options: Default::default(),
                buffers: &[Some(wgpu::VertexBufferLayout {
                    array_stride: 24,
                    step_mode: wgpu::VertexStepMode::Vertex,
                    attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
                })],
            },
            primitive: Default::default(),
            depth_stencil: Some(wgpu::DepthStencilState {
                format: wgpu::TextureFormat::Depth32Float,
                depth_write_enabled: Some(true),
                // Reversed Z: nearer is greater.
                depth_compare: Some(wgpu::CompareFunction::Greater),
                stencil: Default::default(),
                bias: Default::default(),
            }),
            multisample: Default::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::TextureFormat::Rgba16Float.into())],
            }),
            multiview_mask: None,
            cache: None,
        });
        let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("camera"),
            layout: &pipeline.get_bind_group_layout(0),
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: camera.as_entire_binding(),
            }],
        });
        Raster {
            pipeline,
            group,
            vertices,
            count: data.len() as u32,
        }
    }

    /// Clears depth to 0 (reversed Z: infinitely far, which the SSRO pass reads as no
    /// surface) and draws the scene.
    fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        depth: &wgpu::TextureView,
        normal: &wgpu::TextureView,
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("raster"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: normal,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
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
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.group, &[]);
        pass.set_vertex_buffer(0, self.vertices.slice(..));
        pass.draw(0..self.count, 0..1);
    }
}
