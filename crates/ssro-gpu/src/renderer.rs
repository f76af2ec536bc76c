//! A whole frame on the GPU: G-buffer, SSRO and composite, read back for comparison.

use std::time::Instant;

use glam::Vec3;
use ssro_core::ssro::VisibilityMap;
use ssro_core::{Camera, EnvMap, GBuffer, Scene, SsroConstants};

use crate::ssro::{read_visibility, visibility_texture};
use crate::textures::{read_texture, texture};
use crate::{
    CompositeBinding, CompositeInputs, CompositePass, DepthInput, GBufferBinding, GBufferPass,
    GBufferTargets, GpuContext, GpuMesh, InputDecode, NormalInput, Result, SsroBinding, SsroInputs,
    SsroPass,
};

/// Wall times of one frame's stages in milliseconds, each fenced (submit and wait).
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameTimings {
    /// G-buffer raster.
    pub gbuffer: f64,
    /// SSRO compute pass.
    pub ssro: f64,
    /// Composite compute pass.
    pub composite: f64,
}

/// What [`Renderer::render_back_to_back`] measured, in ms a frame.
#[derive(Clone, Copy, Debug)]
pub struct BackToBack {
    /// The whole time over the frames: a renderer's throughput.
    pub ms: f64,
    /// The CPU's part of it before each submit: updating the bindings, recording the
    /// three passes and finishing the command buffer. The GPU runs the frames before
    /// meanwhile; on a software adapter (lavapipe) it shares the CPU's cores.
    pub recording_ms: f64,
}

/// Everything one GPU frame produced, read back to the CPU.
pub struct Frame {
    /// The G-buffer the GPU rasterized.
    pub gbuffer: GBuffer,
    /// SSRO visibility codes.
    pub visibility: VisibilityMap,
    /// Linear RGB.
    pub color: Vec<Vec3>,
    /// Fenced wall times.
    pub timings: FrameTimings,
}

/// The three passes of the GPU backend over one scene and environment.
pub struct Renderer {
    mesh: GpuMesh,
    gbuffer: GBufferPass,
    ssro: SsroPass,
    composite: CompositePass,
}

impl Renderer {
    /// Uploads the scene and environment and builds the pipelines.
    pub fn new(ctx: &GpuContext, scene: &Scene, env: &EnvMap) -> Result<Self> {
        Ok(Renderer {
            mesh: GpuMesh::new(ctx, scene)?,
            gbuffer: GBufferPass::new(&ctx.device, ctx.gbuffer_formats)?,
            ssro: SsroPass::new(&ctx.device)?,
            composite: CompositePass::new(ctx, env, env.irradiance_sh9(), &scene.materials)?,
        })
    }

    /// The SSRO pass, for running it on other inputs.
    pub fn ssro_pass(&self) -> &SsroPass {
        &self.ssro
    }

    /// Renders one whole frame (G-buffer, SSRO, composite) in one submission and waits
    /// for it, reading nothing back: the latency of one frame, in ms. Its targets and
    /// the passes' bindings are made before the clock starts, as a renderer makes them once.
    pub fn render_timed(
        &self,
        ctx: &GpuContext,
        camera: &Camera,
        constants: &SsroConstants,
    ) -> Result<f64> {
        Ok(self.render_back_to_back(ctx, camera, constants, 1)?.ms)
    }

    /// Renders `frames` whole frames (at least 1), each recorded and submitted on its
    /// own, all of them back to back with one wait after the last, reading nothing back:
    /// ms a frame. That is the throughput of a renderer that records a frame while the
    /// GPU runs the one before (1000 over it is its frames per second), where
    /// [`Renderer::render_timed`] gives one frame's latency, a wait included.
    ///
    /// As a renderer does, it makes the frame's [`FrameBinding`] once, before the clock
    /// starts; each frame then updates it (the camera does not move, so nothing is
    /// written) and draws from it, making no wgpu resource. That CPU work is timed, as it
    /// is part of a renderer's frame, and is also returned alone.
    pub fn render_back_to_back(
        &self,
        ctx: &GpuContext,
        camera: &Camera,
        constants: &SsroConstants,
        frames: u32,
    ) -> Result<BackToBack> {
        if frames == 0 {
            return Err(ssro_core::Error::param("frames", "0: time at least one frame").into());
        }
        let layer2 = constants.layer2 != 0;
        let mut frame = self.bind(ctx, camera, constants, layer2, wgpu::TextureUsages::empty())?;
        // Everything the previous frames left queued is done before the clock starts.
        ctx.wait()?;
        let t = Instant::now();
        let mut recording = 0.0;
        for _ in 0..frames {
            let r = Instant::now();
            self.update(ctx, &mut frame, camera, constants)?;
            let mut enc = ctx.device.create_command_encoder(&Default::default());
            self.draw(&mut enc, &frame);
            let commands = enc.finish();
            recording += r.elapsed().as_secs_f64();
            ctx.queue.submit([commands]);
        }
        ctx.wait()?;
        let per_frame = |s: f64| s * 1e3 / f64::from(frames);
        Ok(BackToBack {
            ms: per_frame(t.elapsed().as_secs_f64()),
            recording_ms: per_frame(recording),
        })
    }

    /// Renders one frame and reads back G-buffer, visibility and colour. The second depth
    /// layer is peeled when the constants use it.
    pub fn render(
        &self,
        ctx: &GpuContext,
        camera: &Camera,
        constants: &SsroConstants,
    ) -> Result<Frame> {
        self.render_layers(ctx, camera, constants, constants.layer2 != 0)
    }

    /// [`Renderer::render`], peeling the second depth layer (into `Frame::gbuffer.depth2`)
    /// when `second_layer` is set even if the SSRO pass does not use it.
    pub fn render_layers(
        &self,
        ctx: &GpuContext,
        camera: &Camera,
        constants: &SsroConstants,
        second_layer: bool,
    ) -> Result<Frame> {
        let frame = self.bind(
            ctx,
            camera,
            constants,
            second_layer,
            wgpu::TextureUsages::COPY_SRC,
        )?;
        // Each pass submitted and waited for on its own, for its wall time.
        let stage = |f: &dyn Fn(&mut wgpu::CommandEncoder)| -> Result<f64> {
            let t = Instant::now();
            let mut enc = ctx.device.create_command_encoder(&Default::default());
            f(&mut enc);
            ctx.queue.submit([enc.finish()]);
            ctx.wait()?;
            Ok(t.elapsed().as_secs_f64() * 1e3)
        };
        let timings = FrameTimings {
            gbuffer: stage(&|enc| self.gbuffer.draw(enc, &frame.raster))?,
            ssro: stage(&|enc| self.ssro.dispatch(enc, &frame.ssro, None))?,
            composite: stage(&|enc| self.composite.dispatch(enc, &frame.shade))?,
        };
        let rgba: Vec<[f32; 4]> =
            bytemuck::pod_collect_to_vec(&read_texture(ctx, &frame.color, 16)?);
        Ok(Frame {
            gbuffer: frame.targets.gbuffer.download(ctx)?,
            visibility: read_visibility(ctx, &frame.visibility)?,
            color: rgba
                .into_iter()
                .map(|c| Vec3::new(c[0], c[1], c[2]))
                .collect(),
            timings,
        })
    }

    /// Makes a frame's targets and the three passes' bindings on them, for `camera` and
    /// `constants` (whose sizes must agree), once: a renderer then moves the camera with
    /// [`Renderer::update`] and records each frame with [`Renderer::draw`], which makes
    /// nothing. The second depth layer is peeled where `second_layer` is set (the SSRO
    /// pass reads it where the constants use it, and then it must be set); the colour
    /// target has `color_usage` beside its storage use, for example `TEXTURE_BINDING` to
    /// sample it or `COPY_SRC` to copy it.
    pub fn bind(
        &self,
        ctx: &GpuContext,
        camera: &Camera,
        constants: &SsroConstants,
        second_layer: bool,
        color_usage: wgpu::TextureUsages,
    ) -> Result<FrameBinding> {
        let dev = &ctx.device;
        let (targets, visibility, color) =
            frame_targets(ctx, camera, constants, second_layer, color_usage)?;
        let g = &targets.gbuffer;
        let views = [&g.depth, &g.normal, &visibility].map(|t| t.create_view(&Default::default()));
        let d2 = g
            .depth2
            .as_ref()
            .map(|t| t.create_view(&Default::default()));
        let decode = InputDecode::new(DepthInput::Linear, NormalInput::View, false)?;
        let inputs = SsroInputs {
            depth: &views[0],
            normal: &views[1],
            output: &views[2],
            depth2: d2.as_ref(),
        };
        let io = CompositeInputs {
            gbuffer: g,
            visibility: &visibility,
            output: &color,
        };
        let raster = self.gbuffer.bind(dev, &self.mesh, camera, &targets)?;
        let ssro = self.ssro.bind(dev, &inputs, constants, &decode)?;
        let shade = self.composite.bind(dev, &io, camera, constants)?;
        Ok(FrameBinding {
            raster,
            ssro,
            shade,
            decode,
            targets,
            visibility,
            color,
        })
    }

    /// Brings `frame` to this frame's `camera` and `constants`, writing only the uniforms
    /// that changed (with `Queue::write_buffer`): a frame whose camera and constants did
    /// not change writes nothing. Their size must be the binding's. All of it is checked
    /// before anything is written, so an error leaves `frame` as it was.
    pub fn update(
        &self,
        ctx: &GpuContext,
        frame: &mut FrameBinding,
        camera: &Camera,
        constants: &SsroConstants,
    ) -> Result<()> {
        check_sizes(camera, constants)?;
        // The SSRO update checks its constants against its binding before it writes;
        // the other two can fail only on the camera, checked above.
        self.ssro.update(
            &ctx.device,
            &ctx.queue,
            &mut frame.ssro,
            constants,
            &frame.decode,
        )?;
        self.gbuffer.update(&ctx.queue, &mut frame.raster, camera)?;
        self.composite
            .update(&ctx.queue, &mut frame.shade, camera, constants)
    }

    /// Records `frame`'s three passes (G-buffer, SSRO, composite) into `encoder`, making
    /// no resource. Submitted, they leave the frame's colour in [`FrameBinding::color`].
    pub fn draw(&self, encoder: &mut wgpu::CommandEncoder, frame: &FrameBinding) {
        self.gbuffer.draw(encoder, &frame.raster);
        self.ssro.dispatch(encoder, &frame.ssro, None);
        self.composite.dispatch(encoder, &frame.shade);
    }
}

/// A whole frame's GPU resources, kept from frame to frame ([`Renderer::bind`]): the
/// G-buffer, visibility and colour targets, and the three passes' bindings on them.
/// [`Renderer::draw`] records it without making anything. It belongs to the renderer
/// that made it.
pub struct FrameBinding {
    raster: GBufferBinding,
    ssro: SsroBinding,
    shade: CompositeBinding,
    decode: InputDecode,
    targets: GBufferTargets,
    visibility: wgpu::Texture,
    color: wgpu::Texture,
}

impl FrameBinding {
    /// The G-buffer the raster writes (linear depth, view-space normal, material).
    pub fn gbuffer(&self) -> &GBufferTargets {
        &self.targets
    }

    /// The SSRO pass's visibility ([`crate::VISIBILITY_FORMAT`]).
    pub fn visibility(&self) -> &wgpu::Texture {
        &self.visibility
    }

    /// The composite's linear RGB (`Rgba32Float`, alpha unused).
    pub fn color(&self) -> &wgpu::Texture {
        &self.color
    }

    /// The SSRO constants its uniforms hold.
    pub fn constants(&self) -> &SsroConstants {
        self.ssro.constants()
    }
}

/// A `camera` that can be rendered, of the `constants`' size.
fn check_sizes(camera: &Camera, constants: &SsroConstants) -> Result<()> {
    camera.validate()?;
    if (camera.width, camera.height) != (constants.width, constants.height) {
        return Err(ssro_core::Error::SizeMismatch(
            "camera and SSRO constants sizes differ".into(),
        )
        .into());
    }
    Ok(())
}

/// A frame's targets (G-buffer, visibility, colour, `color_usage` added to the colour's
/// storage use) for `camera`, whose size must be the constants'.
fn frame_targets(
    ctx: &GpuContext,
    camera: &Camera,
    constants: &SsroConstants,
    second_layer: bool,
    color_usage: wgpu::TextureUsages,
) -> Result<(GBufferTargets, wgpu::Texture, wgpu::Texture)> {
    check_sizes(camera, constants)?;
    let (w, h) = (camera.width, camera.height);
    let targets = GBufferTargets::with_layers(ctx, w, h, second_layer)?;
    let vis = visibility_texture(ctx, w, h)?;
    let color = texture(
        ctx,
        "color",
        w,
        h,
        wgpu::TextureFormat::Rgba32Float,
        wgpu::TextureUsages::STORAGE_BINDING | color_usage,
    )?;
    Ok((targets, vis, color))
}
