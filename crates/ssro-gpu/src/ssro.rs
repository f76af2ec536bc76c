//! The SSRO compute pass, embeddable in a user's own wgpu renderer.

use bytemuck::{Pod, Zeroable};
use glam::Mat3;
use ssro_core::ssro::{Visibility, VisibilityMap};
use ssro_core::{GBuffer, SsroConstants};

use crate::error::scoped;
use crate::layout;
use crate::textures::{check_views, read_texture, texture, UploadedGBuffer};
use crate::uniform::KeptUniform;
use crate::{GpuContext, GpuError, Result};

/// How the depth texture given to [`SsroPass::record`] encodes depth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DepthInput {
    /// Linear depth (distance along -Z) in the red channel of a float texture
    /// (`R32Float`, `R16Float`, `Rgba32Float`, ...), `0.0` where there is no surface.
    Linear,
    /// A hardware depth buffer (`Depth32Float`, `Depth24Plus`, `Depth16Unorm`) written
    /// with a wgpu-style perspective projection (depth in [0, 1]) with these clip planes.
    /// `far = f32::INFINITY` for an infinite far plane. The cleared value (1.0, or 0.0
    /// reversed) means no surface.
    Hardware {
        /// Near plane distance.
        near: f32,
        /// Far plane distance (may be infinite).
        far: f32,
        /// Reversed Z: near maps to 1, far to 0.
        reversed: bool,
    },
}

/// The space of the normals given to [`SsroPass::record`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NormalInput {
    /// View-space normals in `xyz` of a float texture (`Rgba32Float`, `Rgba16Float`,
    /// `Rgba8Snorm`, ...).
    View,
    /// World-space normals, rotated to view space by `view_from_world` (the rotation part
    /// of your view matrix).
    World {
        /// World-to-view rotation.
        view_from_world: Mat3,
    },
}

/// GPU twin of the input decoding (`struct InputDecode` in `shaders/ssro.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct InputDecode {
    /// 0 linear depth, 1 hardware depth.
    pub depth_mode: u32,
    /// 1 for reversed Z.
    pub reversed_z: u32,
    /// Near plane.
    pub near: f32,
    /// Far plane, 0 for infinite.
    pub far: f32,
    /// 0 view-space normals, 1 world-space normals.
    pub normal_space: u32,
    /// 1 when normals are packed as `n * 0.5 + 0.5` (unorm formats).
    pub normal_unorm: u32,
    /// Padding.
    pub _pad0: [u32; 2],
    /// Columns of the world-to-view rotation, `w` unused.
    pub view_from_world: [[f32; 4]; 3],
    /// Padding to a 16-byte multiple.
    pub _pad1: [f32; 4],
}

impl InputDecode {
    /// Encodes the input description, rejecting impossible clip planes.
    pub fn new(depth: DepthInput, normal: NormalInput, normal_unorm: bool) -> Result<Self> {
        let (depth_mode, reversed_z, near, far) = match depth {
            DepthInput::Linear => (0, 0, 0.0, 0.0),
            DepthInput::Hardware {
                near,
                far,
                reversed,
            } => {
                if !(near > 0.0 && far > near) {
                    return Err(ssro_core::Error::param(
                        "near/far",
                        format!("need 0 < near < far, got {near} and {far}"),
                    )
                    .into());
                }
                (
                    1,
                    reversed as u32,
                    near,
                    if far.is_finite() { far } else { 0.0 },
                )
            }
        };
        let (normal_space, m) = match normal {
            NormalInput::View => (0, Mat3::IDENTITY),
            NormalInput::World { view_from_world } => (1, view_from_world),
        };
        let col = |c: glam::Vec3| [c.x, c.y, c.z, 0.0];
        Ok(InputDecode {
            depth_mode,
            reversed_z,
            near,
            far,
            normal_space,
            normal_unorm: normal_unorm as u32,
            _pad0: [0; 2],
            view_from_world: [col(m.x_axis), col(m.y_axis), col(m.z_axis)],
            _pad1: [0.0; 4],
        })
    }
}

/// The user's textures for one dispatch: 2D views (`TextureViewDimension::D2`, one array
/// layer) of the size the [`SsroConstants`] describe, single-sampled (resolve a
/// multisampled depth buffer first; wgpu binds no multisampled texture here). The
/// inputs need `TextureUsages::TEXTURE_BINDING`, and are read with `textureLoad` at the
/// view's first mip level.
pub struct SsroInputs<'a> {
    /// Depth, as [`InputDecode`]'s [`DepthInput`] says it is encoded; bound as an
    /// unfilterable float texture. A depth format with stencil (`Depth24PlusStencil8`,
    /// `Depth32FloatStencil8`) needs a view of its depth aspect alone
    /// (`TextureAspect::DepthOnly`).
    pub depth: &'a wgpu::TextureView,
    /// Normals, as [`InputDecode`]'s [`NormalInput`] and unorm flag say they are encoded,
    /// in `xyz`.
    pub normal: &'a wgpu::TextureView,
    /// Output: a [`VISIBILITY_FORMAT`] (`R32Float`) texture with `STORAGE_BINDING` usage
    /// (add `TEXTURE_BINDING` to read it in your own passes), a view of one mip level.
    /// Receives `Visibility::code() / 255`: 1.0 visible, 0.0 occluded, 128/255 no
    /// surface.
    pub output: &'a wgpu::TextureView,
    /// The second depth layer (linear depth of the next surface behind the first, 0 where
    /// none; any float format), required when the constants ask for it
    /// (`SsroParams::second_layer`).
    pub depth2: Option<&'a wgpu::TextureView>,
}

/// GPU twin of `struct TileTable` in `shaders/common.wgsl`: one table of min-depth
/// tiles (as `ssro_cpu::hiz::MinDepthTiles`) in the tiles buffer, from `offset` floats.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
struct TileTable {
    shift: u32,
    tiles_w: u32,
    tiles_h: u32,
    offset: u32,
}

impl TileTable {
    /// Tiles of `2^shift` px over a `width x height` image, from `offset` floats.
    fn new(width: u32, height: u32, shift: u32, offset: u32) -> Self {
        TileTable {
            shift,
            tiles_w: width.div_ceil(1 << shift),
            tiles_h: height.div_ceil(1 << shift),
            offset,
        }
    }

    /// Floats the table holds: one plane per run size.
    fn floats(&self) -> u64 {
        let span = ssro_core::ssro::SKIP_TILE_SPAN as u64;
        self.tiles_w as u64 * self.tiles_h as u64 * span * span
    }
}

/// GPU twin of `struct SkipTiles` in `shaders/ssro.wgsl`: the tables of the usual windows
/// and of the long ones, as `ssro_cpu::lanes::SkipTiles`.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
struct SkipTiles {
    enabled: u32,
    long_enabled: u32,
    /// The stride of the samples tested first; 0 for none.
    sparse: u32,
    _pad: u32,
    window: TileTable,
    long: TileTable,
}

const _: () = assert!(std::mem::size_of::<SkipTiles>() == 48);

/// The stride of the samples a march tests first where [`SsroPass::sparse_first`] is set:
/// samples `SPARSE_STRIDE - 1`, `2 SPARSE_STRIDE - 1`, ... inside the image, before the
/// march in order, which leaves them out; only where no sample has a known back (no slabs,
/// no second layer).
///
/// A sample inside the image that blocks, where the ray does not pass behind it, makes the
/// pixel occluded under every edge policy, and any other sample changes nothing
/// (`ssro_core::ssro::march`), so the order changes no result. A blocker is usually a run
/// of samples, and a GPU's threads march in groups that take as long as their longest
/// march: the sparse samples end an occluded march in a fraction of the steps. The CPU
/// pass gets the same from its neighbours' blockers (`ssro_cpu::CpuSsro::probes`), which a
/// GPU thread does not know.
/// A power of two: the shader finds the samples it has tested by a mask.
pub const SPARSE_STRIDE: u32 = 8;
const _: () = assert!(SPARSE_STRIDE.is_power_of_two());

/// The SSRO compute pipeline, made once per device and reused for every frame and size.
///
/// Like the CPU pass, it skips runs of samples that cannot block: two small dispatches
/// before the march build min-depth tiles (as `ssro_cpu::hiz::MinDepthTiles`) into a
/// buffer the pass keeps, and every `ssro::SKIP_WINDOW`th sample a march reads one of
/// them. After a test that passed, the next tries `ssro::SKIP_LONG_WINDOW` samples first,
/// on a second table sized for them. The results are the same; `skip_empty = false`
/// marches every sample (on lavapipe at 1280x1024, the skip takes the pass to 0.39 of its
/// time without on the nave, 0.80 on the dragon and 0.46 on the cathedral).
///
/// Before the march in order, each pixel tests every [`SPARSE_STRIDE`]th sample where
/// that changes no result (`sparse_first`; on lavapipe at 1280x1024, 0.77 of the time
/// without on the cathedral, 1.01-1.09 on the nave and the dragon). The README's "Using
/// the GPU pass" has how these were measured, and the figures from before the march in
/// order ran in runs between its tests and in 4x2 blocks.
pub struct SsroPass {
    pipeline: wgpu::ComputePipeline,
    tiles_base: wgpu::ComputePipeline,
    tiles_runs: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    /// Bound as the second layer when there is none (never read then).
    no_layer2: wgpu::TextureView,
    /// The tiles, grown to the largest frame so far.
    tiles: std::sync::Mutex<Option<wgpu::Buffer>>,
    /// Skip empty space with min-depth tiles (on by default).
    pub skip_empty: bool,
    /// Test every [`SPARSE_STRIDE`]th sample of a march first (on by default; the same
    /// results).
    pub sparse_first: bool,
}

/// The storage format of the visibility output. `R32Float` is not filterable unless the
/// device enables `Features::FLOAT32_FILTERABLE`: read it with `textureLoad`, or copy it
/// into a filterable format, to upsample or blur it with a sampler.
pub const VISIBILITY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;

impl SsroPass {
    /// Builds the pipeline on `device`.
    pub fn new(device: &wgpu::Device) -> Result<Self> {
        let module = crate::shaders::create(device, "ssro")?;
        scoped(device, "ssro pipeline", || {
            use crate::layout::{float_texture, layouts, storage_rw, storage_texture, uniform};
            let stage = wgpu::ShaderStages::COMPUTE;
            // One layout for the three entry points, so that one bind group serves them.
            let (layout, pipeline_layout) = layouts(
                device,
                "ssro",
                &[
                    uniform(0, stage),
                    uniform(1, stage),
                    float_texture(2),
                    float_texture(3),
                    storage_texture(4, VISIBILITY_FORMAT),
                    float_texture(5),
                    storage_rw(6, stage),
                    uniform(7, stage),
                ],
            );
            let make = |entry: &str| {
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(&pipeline_layout),
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                })
            };
            let no_layer2 = device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some("no second layer"),
                    size: wgpu::Extent3d {
                        width: 1,
                        height: 1,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: wgpu::TextureFormat::R32Float,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                })
                .create_view(&Default::default());
            SsroPass {
                pipeline: make("ssro_main"),
                tiles_base: make("tiles_base"),
                tiles_runs: make("tiles_runs"),
                layout,
                no_layer2,
                tiles: std::sync::Mutex::new(None),
                skip_empty: true,
                sparse_first: true,
            }
        })
    }

    /// Records the SSRO dispatch into `encoder`. `constants` (from
    /// [`SsroConstants::new`]) fixes the image size; a texture of `inputs` with no mip
    /// level of that size is a `SizeMismatch`, and a wrong format or usage a
    /// [`GpuError::Validation`].
    ///
    /// Each call makes its own three small uniform buffers and bind group, so any number
    /// of dispatches can be recorded before one submit. A renderer that dispatches on the
    /// same textures every frame makes them once with [`SsroPass::bind`] and records with
    /// [`SsroPass::dispatch`], which makes nothing.
    pub fn record(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        inputs: &SsroInputs,
        constants: &SsroConstants,
        decode: &InputDecode,
    ) -> Result<()> {
        self.record_timed(device, encoder, inputs, constants, decode, None)
    }

    /// [`SsroPass::record`], writing GPU timestamps at the start and end of the compute
    /// pass (the device needs `Features::TIMESTAMP_QUERY`).
    pub fn record_timed(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        inputs: &SsroInputs,
        constants: &SsroConstants,
        decode: &InputDecode,
        timestamps: Option<wgpu::ComputePassTimestampWrites>,
    ) -> Result<()> {
        let binding = self.bind(device, inputs, constants, decode)?;
        self.dispatch(encoder, &binding, timestamps);
        Ok(())
    }

    /// Makes the resources of a dispatch on `inputs` that later frames reuse: the
    /// uniforms (written from `constants` and `decode`), the bind group, and the
    /// min-depth tiles' buffer (shared with the pass's other dispatches, which each
    /// rebuild the tiles before their march). [`SsroPass::dispatch`] then records it,
    /// and [`SsroPass::update`] rewrites what a frame changes.
    ///
    /// The uniforms are this binding's own: dispatches of one binding recorded before one
    /// submit all read what the last [`SsroPass::update`] before it wrote (the rule of
    /// `Queue::write_buffer`). Use a binding per dispatch in a submit, or
    /// [`SsroPass::record`].
    pub fn bind(
        &self,
        device: &wgpu::Device,
        inputs: &SsroInputs,
        constants: &SsroConstants,
        decode: &InputDecode,
    ) -> Result<SsroBinding> {
        // A view of another size would give a partial or stretched output, not an error.
        let views = [
            ("depth", Some(inputs.depth)),
            ("normal", Some(inputs.normal)),
            ("output", Some(inputs.output)),
            ("second depth layer", inputs.depth2),
        ];
        let (w, h) = (constants.width, constants.height);
        check_views(&views, w, h, "the SSRO constants describe")?;
        let plan = self.plan(device, inputs.depth2.is_some(), constants)?;
        let tiles = self.tiles(device, plan.floats)?;
        let views = [
            inputs.depth.clone(),
            inputs.normal.clone(),
            inputs.output.clone(),
            inputs.depth2.unwrap_or(&self.no_layer2).clone(),
        ];
        scoped(device, "ssro bind group", || {
            let uniforms = SsroUniforms {
                constants: KeptUniform::new(device, "ssro constants", *constants),
                decode: KeptUniform::new(device, "ssro input decode", *decode),
                skip: KeptUniform::new(device, "ssro skip tiles", plan.skip),
            };
            SsroBinding {
                bind_group: self.bind_group(device, &uniforms, &tiles, &views),
                uniforms,
                tiles,
                views,
                has_depth2: inputs.depth2.is_some(),
            }
        })
    }

    /// Brings `binding` to this frame's `constants` and `decode`, and to the pass's
    /// [`SsroPass::skip_empty`] and [`SsroPass::sparse_first`] as they are now: it
    /// writes only the uniforms that changed (with `Queue::write_buffer`), so a frame
    /// whose parameters did not change writes nothing. The image size and whether a
    /// second layer is bound are the binding's: for other textures make another one.
    /// Where a shorter step needs more min-depth tiles than its buffer holds, the buffer
    /// grows, and the bind group with it.
    pub fn update(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        binding: &mut SsroBinding,
        constants: &SsroConstants,
        decode: &InputDecode,
    ) -> Result<()> {
        let (w, h) = (binding.constants().width, binding.constants().height);
        if (constants.width, constants.height) != (w, h) {
            return Err(ssro_core::Error::SizeMismatch(format!(
                "the binding's textures are {w}x{h} but the SSRO constants describe {}x{}",
                constants.width, constants.height
            ))
            .into());
        }
        let plan = self.plan(device, binding.has_depth2, constants)?;
        if binding.tiles.size() < plan.floats * 4 {
            // Both made before either is kept: an error leaves the binding as it was.
            let tiles = self.tiles(device, plan.floats)?;
            binding.bind_group = scoped(device, "ssro bind group", || {
                self.bind_group(device, &binding.uniforms, &tiles, &binding.views)
            })?;
            binding.tiles = tiles;
        }
        let u = &mut binding.uniforms;
        u.constants.set(queue, *constants);
        u.decode.set(queue, *decode);
        u.skip.set(queue, plan.skip);
        Ok(())
    }

    /// Records `binding`'s dispatch into `encoder`, making no resource: the min-depth
    /// tiles' two small dispatches where the march skips, then the march, in one compute
    /// pass (with GPU timestamps at its start and end where `timestamps` is given; the
    /// device needs `Features::TIMESTAMP_QUERY`).
    pub fn dispatch(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        binding: &SsroBinding,
        timestamps: Option<wgpu::ComputePassTimestampWrites>,
    ) {
        let (skip, constants) = (binding.uniforms.skip.get(), binding.constants());
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("ssro"),
            timestamp_writes: timestamps,
        });
        pass.set_bind_group(0, &binding.bind_group, &[]);
        if skip.enabled != 0 {
            // Layer z of each dispatch builds table z: the usual windows', then the long.
            let (tw, th) = (
                skip.window.tiles_w.max(skip.long.tiles_w),
                skip.window.tiles_h.max(skip.long.tiles_h),
            );
            for p in [&self.tiles_base, &self.tiles_runs] {
                pass.set_pipeline(p);
                pass.dispatch_workgroups(tw.div_ceil(8), th.div_ceil(8), 1 + skip.long_enabled);
            }
        }
        pass.set_pipeline(&self.pipeline);
        // A workgroup per 8x8 tile of pixels (ssro_main: 64 invocations in 4x2 blocks).
        pass.dispatch_workgroups(constants.width.div_ceil(8), constants.height.div_ceil(8), 1);
    }

    /// The skip uniform for `constants` and the floats its tables take (at least 1),
    /// after checking that a second layer is bound where the constants read one.
    fn plan(
        &self,
        device: &wgpu::Device,
        has_depth2: bool,
        constants: &SsroConstants,
    ) -> Result<SkipPlan> {
        if constants.layer2 != 0 && !has_depth2 {
            return Err(
                ssro_core::Error::param("second_layer", "no second depth layer given").into(),
            );
        }
        // The tiles for this step, where the march can skip, and those of the long
        // windows where the step allows them (as the CPU pass decides).
        use ssro_core::ssro::{skip_long_tile_shift_for_step, skip_tile_shift_for_step};
        let step = constants.step_px;
        let shift = skip_tile_shift_for_step(step)
            .filter(|_| self.skip_empty && constants.edge == ssro_core::ssro::EDGE_VISIBLE);
        let (w, h) = (constants.width, constants.height);
        let mut skip = SkipTiles::zeroed();
        if let Some(shift) = shift {
            skip.enabled = 1;
            skip.window = TileTable::new(w, h, shift, 0);
            let long = skip_long_tile_shift_for_step(step);
            if let (Some(s), Ok(offset)) = (long, u32::try_from(skip.window.floats())) {
                skip.long_enabled = 1;
                skip.long = TileTable::new(w, h, s, offset);
            }
        }
        let mut floats = skip.window.floats() + skip.long.floats();
        if floats * 4 > device.limits().max_storage_buffer_binding_size {
            // Tiles too large for one binding (images of some 10k x 10k and more): no skip.
            (skip, floats) = (SkipTiles::zeroed(), 0);
        }
        if self.sparse_first {
            skip.sparse = SPARSE_STRIDE;
        }
        Ok(SkipPlan {
            skip,
            floats: floats.max(1),
        })
    }

    /// The pass's tiles buffer, grown to hold `floats` where it is smaller.
    fn tiles(&self, device: &wgpu::Device, floats: u64) -> Result<wgpu::Buffer> {
        // A panic elsewhere cannot leave the cached buffer half made.
        let mut cached = self.tiles.lock().unwrap_or_else(|e| e.into_inner());
        if cached.as_ref().is_none_or(|b| b.size() < floats * 4) {
            *cached = Some(scoped(device, "ssro tiles", || {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("ssro min-depth tiles"),
                    size: floats * 4,
                    usage: wgpu::BufferUsages::STORAGE,
                    mapped_at_creation: false,
                })
            })?);
        }
        Ok(cached.clone().expect("just made"))
    }

    /// The bind group of a binding's uniforms, tiles and views (depth, normal, output,
    /// second layer).
    fn bind_group(
        &self,
        device: &wgpu::Device,
        uniforms: &SsroUniforms,
        tiles: &wgpu::Buffer,
        views: &[wgpu::TextureView; 4],
    ) -> wgpu::BindGroup {
        let [depth, normal, output, depth2] = views;
        let view = wgpu::BindingResource::TextureView;
        layout::bind_group(
            device,
            "ssro",
            &self.layout,
            vec![
                (0, uniforms.constants.resource()),
                (1, uniforms.decode.resource()),
                (2, view(depth)),
                (3, view(normal)),
                (4, view(output)),
                (5, view(depth2)),
                (6, tiles.as_entire_binding()),
                (7, uniforms.skip.resource()),
            ],
        )
    }
}

/// The skip uniform of a dispatch and the floats of its tiles.
struct SkipPlan {
    skip: SkipTiles,
    floats: u64,
}

/// One SSRO dispatch's resources, kept from frame to frame ([`SsroPass::bind`]): its
/// uniforms, its bind group on the inputs' views, and the tiles' buffer.
/// [`SsroPass::dispatch`] records it without making anything. It belongs to the pass
/// that made it, and holds its textures' views (so keeps them alive).
pub struct SsroBinding {
    bind_group: wgpu::BindGroup,
    uniforms: SsroUniforms,
    tiles: wgpu::Buffer,
    /// Depth, normal, output and second layer (the pass's placeholder where none).
    views: [wgpu::TextureView; 4],
    has_depth2: bool,
}

/// The uniforms of one dispatch.
struct SsroUniforms {
    constants: KeptUniform<SsroConstants>,
    decode: KeptUniform<InputDecode>,
    skip: KeptUniform<SkipTiles>,
}

impl SsroBinding {
    /// The constants the uniforms hold.
    pub fn constants(&self) -> &SsroConstants {
        self.uniforms.constants.get()
    }
}

/// Uploads a CPU G-buffer (see [`UploadedGBuffer::upload`]).
pub fn upload_gbuffer(ctx: &GpuContext, g: &GBuffer) -> Result<UploadedGBuffer> {
    UploadedGBuffer::upload(ctx, g)
}

/// Makes an `R32Float` visibility target of the given size.
pub(crate) fn visibility_texture(
    ctx: &GpuContext,
    width: u32,
    height: u32,
) -> Result<wgpu::Texture> {
    texture(
        ctx,
        "visibility",
        width,
        height,
        VISIBILITY_FORMAT,
        wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
    )
}

/// Reads an `R32Float` visibility texture back as Visibility codes.
pub(crate) fn read_visibility(ctx: &GpuContext, tex: &wgpu::Texture) -> Result<VisibilityMap> {
    let v: Vec<f32> = bytemuck::pod_collect_to_vec(&read_texture(ctx, tex, 4)?);
    let data = v
        .iter()
        .map(|&x| {
            let code = (x * 255.0).round() as u8;
            Visibility::from_code(code)
                .map(Visibility::code)
                .ok_or_else(|| {
                    GpuError::Readback(format!("visibility value {x} is no Visibility code"))
                })
        })
        .collect::<Result<Vec<u8>>>()?;
    let size = tex.size();
    Ok(VisibilityMap {
        width: size.width,
        height: size.height,
        data,
    })
}

/// Runs the GPU SSRO pass on a CPU G-buffer and reads the visibility back: the same
/// input the CPU backend's `ssro_pass` takes.
pub fn ssro_on_gbuffer(
    ctx: &GpuContext,
    pass: &SsroPass,
    g: &GBuffer,
    constants: &SsroConstants,
) -> Result<VisibilityMap> {
    if (g.width, g.height) != (constants.width, constants.height) {
        return Err(ssro_core::Error::SizeMismatch(format!(
            "G-buffer is {}x{} but the SSRO constants describe {}x{}",
            g.width, g.height, constants.width, constants.height
        ))
        .into());
    }
    let up = UploadedGBuffer::upload(ctx, g)?;
    let out = visibility_texture(ctx, g.width, g.height)?;
    let views = [&up.depth, &up.normal, &out].map(|t| t.create_view(&Default::default()));
    let d2 = up
        .depth2
        .as_ref()
        .map(|t| t.create_view(&Default::default()));
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    pass.record(
        &ctx.device,
        &mut enc,
        &SsroInputs {
            depth: &views[0],
            normal: &views[1],
            output: &views[2],
            depth2: d2.as_ref(),
        },
        constants,
        &InputDecode::new(DepthInput::Linear, NormalInput::View, false)?,
    )?;
    ctx.queue.submit([enc.finish()]);
    read_visibility(ctx, &out)
}
