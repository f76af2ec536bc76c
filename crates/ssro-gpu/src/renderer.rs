//! A whole frame on the GPU: G-buffer, SSRO and composite, read back for comparison.

use std::time::Instant;

use glam::Vec3;
use ssro_core::ssro::VisibilityMap;
use ssro_core::{Camera, EnvMap, GBuffer, Scene, SsroConstants};

use crate::ssro::{read_visibility, visibility_texture};
use crate::textures::{read_texture, texture};
use crate::{
    CompositeInputs, CompositePass, DepthInput, GBufferPass, GBufferTargets, GpuContext, GpuMesh,
    InputDecode, NormalInput, Result, SsroInputs, SsroPass,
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
    /// As a renderer does, it makes the targets and the passes' bindings once, before
    /// the clock starts; each frame then updates the bindings (the camera does not move,
    /// so nothing is written) and records from them, making no wgpu resource. That CPU
    /// work is timed, as it is part of a renderer's frame, and is also returned alone.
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
        let dev = &ctx.device;
        let (targets, vis, color) = frame_targets(
            ctx,
            camera,
            constants,
            constants.layer2 != 0,
            wgpu::TextureUsages::empty(),
        )?;
        let g = &targets.gbuffer;
        let views = [&g.depth, &g.normal, &vis].map(|t| t.create_view(&Default::default()));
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
            visibility: &vis,
            output: &color,
        };
        // A renderer's resources for its targets, made once.
        let mut raster = self.gbuffer.bind(dev, &self.mesh, camera, &targets)?;
        let mut ssro = self.ssro.bind(dev, &inputs, constants, &decode)?;
        let mut shade = self.composite.bind(dev, &io, camera, constants)?;
        // Everything the previous frames left queued is done before the clock starts.
        ctx.wait()?;
        let t = Instant::now();
        let mut recording = 0.0;
        for _ in 0..frames {
            let r = Instant::now();
            // A frame's uniforms (written only where they changed), then its passes.
            self.gbuffer.update(&ctx.queue, &mut raster, camera)?;
            self.ssro
                .update(dev, &ctx.queue, &mut ssro, constants, &decode)?;
            self.composite
                .update(&ctx.queue, &mut shade, camera, constants)?;
            let mut enc = dev.create_command_encoder(&Default::default());
            self.gbuffer.draw(&mut enc, &raster);
            self.ssro.dispatch(&mut enc, &ssro, None);
            self.composite.dispatch(&mut enc, &shade);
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
        let dev = &ctx.device;
        let (targets, vis, color) = frame_targets(
            ctx,
            camera,
            constants,
            second_layer,
            wgpu::TextureUsages::COPY_SRC,
        )?;
        let mut timings = FrameTimings::default();
        let stage = |f: &mut dyn FnMut(&mut wgpu::CommandEncoder) -> Result<()>| -> Result<f64> {
            let t = Instant::now();
            let mut enc = dev.create_command_encoder(&Default::default());
            f(&mut enc)?;
            ctx.queue.submit([enc.finish()]);
            ctx.wait()?;
            Ok(t.elapsed().as_secs_f64() * 1e3)
        };
        timings.gbuffer =
            stage(&mut |enc| self.gbuffer.record(dev, enc, &self.mesh, camera, &targets))?;
        let g = &targets.gbuffer;
        let (dv, nv, ov) = (
            g.depth.create_view(&Default::default()),
            g.normal.create_view(&Default::default()),
            vis.create_view(&Default::default()),
        );
        let decode = InputDecode::new(DepthInput::Linear, NormalInput::View, false)?;
        let d2v = g
            .depth2
            .as_ref()
            .map(|t| t.create_view(&Default::default()));
        timings.ssro = stage(&mut |enc| {
            self.ssro.record(
                dev,
                enc,
                &SsroInputs {
                    depth: &dv,
                    normal: &nv,
                    output: &ov,
                    depth2: d2v.as_ref(),
                },
                constants,
                &decode,
            )
        })?;
        let io = CompositeInputs {
            gbuffer: g,
            visibility: &vis,
            output: &color,
        };
        timings.composite =
            stage(&mut |enc| self.composite.record(dev, enc, &io, camera, constants))?;
        let rgba: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&read_texture(ctx, &color, 16)?);
        Ok(Frame {
            gbuffer: g.download(ctx)?,
            visibility: read_visibility(ctx, &vis)?,
            color: rgba
                .into_iter()
                .map(|c| Vec3::new(c[0], c[1], c[2]))
                .collect(),
            timings,
        })
    }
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
    camera.validate()?;
    let (w, h) = (camera.width, camera.height);
    if (w, h) != (constants.width, constants.height) {
        return Err(ssro_core::Error::SizeMismatch(
            "camera and SSRO constants sizes differ".into(),
        )
        .into());
    }
    let targets = GBufferTargets::with_layers(ctx, w, h, second_layer);
    let vis = visibility_texture(ctx, w, h);
    let color = texture(
        ctx,
        "color",
        w,
        h,
        wgpu::TextureFormat::Rgba32Float,
        wgpu::TextureUsages::STORAGE_BINDING | color_usage,
    );
    Ok((targets, vis, color))
}
