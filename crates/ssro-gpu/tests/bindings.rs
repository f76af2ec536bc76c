//! The passes' kept bindings (`bind`, `update`, then `dispatch` or `draw` every frame):
//! the same pixels as a fresh `record` with the frame's values, after updates too, and no
//! wgpu resource made per frame (counted with wgpu's `counters` feature).

use ssro_core::ssro::DenoiseParams;
use ssro_core::{builtin, Camera, GBuffer, SsroConstants, SsroParams};
use ssro_gpu::testing::context_or_skip;
use ssro_gpu::{
    CompositeInputs, CompositePass, DenoisePass, GBufferPass, GBufferTargets, GpuContext, GpuError,
    GpuMesh, InputDecode, Renderer, SsroInputs, SsroPass, UploadedGBuffer,
};

const W: u32 = 160;
const H: u32 = 120;

/// The knot, its camera at `W x H`, and its CPU G-buffer.
fn knot() -> (ssro_core::Scene, Camera, GBuffer, f32) {
    let b = builtin::scene("knot").unwrap();
    let mut cam = b.scene.default_camera(W, H).unwrap();
    cam.near = 0.1;
    let bvh = ssro_cpu::SceneBvh::build(&b.scene).unwrap();
    let g = ssro_cpu::render_gbuffer(&bvh, &cam, None).unwrap();
    (b.scene, cam, g, b.radius)
}

fn constants(cam: &Camera, radius: f32, step_px: f32) -> SsroConstants {
    let params = SsroParams {
        radius,
        step_px,
        ..Default::default()
    };
    SsroConstants::new(&params, &cam.projection()).unwrap()
}

fn target(ctx: &GpuContext, format: wgpu::TextureFormat) -> wgpu::Texture {
    ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: None,
        size: wgpu::Extent3d {
            width: W,
            height: H,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::STORAGE_BINDING
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

fn view(t: &wgpu::Texture) -> wgpu::TextureView {
    t.create_view(&Default::default())
}

/// Submits `enc` and reads `t` back.
fn submit_and_read(ctx: &GpuContext, enc: wgpu::CommandEncoder, t: &wgpu::Texture) -> Vec<u8> {
    ctx.queue.submit([enc.finish()]);
    let bpp = t.format().block_copy_size(None).unwrap();
    ssro_gpu::read_texture(ctx, t, bpp).unwrap()
}

/// The G-buffer's views and an output texture, as the SSRO pass takes them.
struct SsroTargets {
    views: [wgpu::TextureView; 3],
    out: wgpu::Texture,
}

impl SsroTargets {
    fn new(ctx: &GpuContext, up: &UploadedGBuffer) -> Self {
        let out = target(ctx, ssro_gpu::VISIBILITY_FORMAT);
        let views = [&up.depth, &up.normal, &out].map(view);
        SsroTargets { views, out }
    }

    fn inputs(&self) -> SsroInputs<'_> {
        SsroInputs {
            depth: &self.views[0],
            normal: &self.views[1],
            output: &self.views[2],
            depth2: None,
        }
    }
}

/// The decoding of a linear depth and view-space normals, as a CPU G-buffer has them.
fn linear_view() -> InputDecode {
    InputDecode::new(
        ssro_gpu::DepthInput::Linear,
        ssro_gpu::NormalInput::View,
        false,
    )
    .unwrap()
}

/// A CPU G-buffer uploaded, with an SSRO pass and its targets on it.
fn on_gpu(ctx: &GpuContext, g: &GBuffer) -> (UploadedGBuffer, SsroPass, SsroTargets) {
    let up = UploadedGBuffer::upload(ctx, g).unwrap();
    let pass = SsroPass::new(&ctx.device).unwrap();
    let t = SsroTargets::new(ctx, &up);
    (up, pass, t)
}

/// The visibility a fresh `record` writes with `c`.
fn recorded(ctx: &GpuContext, pass: &SsroPass, t: &SsroTargets, c: &SsroConstants) -> Vec<u8> {
    let decode = linear_view();
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    pass.record(&ctx.device, &mut enc, &t.inputs(), c, &decode)
        .unwrap();
    submit_and_read(ctx, enc, &t.out)
}

fn occluded(bytes: &[u8]) -> usize {
    let v: Vec<f32> = bytemuck::pod_collect_to_vec(bytes);
    v.iter().filter(|&&x| x == 0.0).count()
}

/// `cam` moved a little: another view of the same scene.
fn moved(cam: &Camera) -> Camera {
    Camera {
        eye: cam.eye + glam::Vec3::new(0.6, 0.3, 0.0),
        ..*cam
    }
}

/// `cam` with a NaN eye, which no pass takes.
fn nan_eye(cam: &Camera) -> Camera {
    Camera {
        eye: glam::Vec3::NAN,
        ..*cam
    }
}

fn assert_invalid_parameter(e: &GpuError) {
    assert!(
        matches!(e, GpuError::Core(ssro_core::Error::InvalidParameter { .. })),
        "{e}"
    );
}

fn assert_size_mismatch(e: &GpuError) {
    assert!(
        matches!(e, GpuError::Core(ssro_core::Error::SizeMismatch(_))),
        "{e}"
    );
}

#[test]
fn an_ssro_binding_gives_what_record_gives_after_every_update() {
    let name = "an_ssro_binding_gives_what_record_gives_after_every_update";
    let Some(ctx) = context_or_skip(name) else {
        return;
    };
    let (_, cam, g, radius) = knot();
    let (_up, pass, t) = on_gpu(&ctx, &g);
    let decode = linear_view();
    // A long step first, whose min-depth tiles are few, then shorter ones whose tiles
    // outgrow that buffer, a shorter radius, and a repeat that writes nothing.
    let frames = [
        constants(&cam, radius, 12.0),
        constants(&cam, radius, 12.0),
        constants(&cam, radius, 1.0),
        constants(&cam, radius * 0.25, 1.0),
        constants(&cam, radius, 2.0),
    ];
    let mut binding = pass
        .bind(&ctx.device, &t.inputs(), &frames[0], &decode)
        .unwrap();
    let mut seen = Vec::new();
    for (i, c) in frames.iter().enumerate() {
        pass.update(&ctx.device, &ctx.queue, &mut binding, c, &decode)
            .unwrap();
        assert_eq!(binding.constants(), c);
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        pass.dispatch(&mut enc, &binding, None);
        let bound = submit_and_read(&ctx, enc, &t.out);
        let fresh = recorded(&ctx, &pass, &t, c);
        assert!(
            bound == fresh,
            "frame {i} ({c:?}): the binding's pixels differ"
        );
        seen.push(occluded(&bound));
    }
    // The updates took effect: the frames' answers differ where their constants do.
    eprintln!("{name}: occluded pixels by frame {seen:?}");
    assert!(seen[0] > 100, "{seen:?}");
    assert_eq!(seen[0], seen[1]);
    assert!(
        seen[2] != seen[0] && seen[3] != seen[2] && seen[4] != seen[3],
        "{seen:?}"
    );

    // What a binding cannot take is an error, and leaves it as it was.
    let small = Camera {
        width: W / 2,
        ..cam
    };
    let e = pass
        .update(
            &ctx.device,
            &ctx.queue,
            &mut binding,
            &constants(&small, radius, 2.0),
            &decode,
        )
        .unwrap_err();
    assert_size_mismatch(&e);
    let mut two = frames[4];
    two.layer2 = 1;
    let e = pass
        .update(&ctx.device, &ctx.queue, &mut binding, &two, &decode)
        .unwrap_err();
    assert_invalid_parameter(&e);
    assert_eq!(binding.constants(), &frames[4]);
}

#[test]
fn gbuffer_and_composite_bindings_follow_the_camera() {
    let name = "gbuffer_and_composite_bindings_follow_the_camera";
    let Some(ctx) = context_or_skip(name) else {
        return;
    };
    let (scene, a, g, radius) = knot();
    // The same camera moved a little.
    let b = moved(&a);
    let c = constants(&a, radius, 2.0);
    let mesh = GpuMesh::new(&ctx, &scene).unwrap();
    let raster = GBufferPass::new(&ctx.device, ctx.gbuffer_formats).unwrap();
    let words = |g: &GBuffer| {
        let mut v: Vec<u32> = g.depth.iter().map(|x| x.to_bits()).collect();
        v.extend(g.normal.iter().flat_map(|n| n.to_array()).map(f32::to_bits));
        v.extend(&g.material);
        v
    };
    let targets = GBufferTargets::new(&ctx, W, H).unwrap();
    let drawn = |cam: &Camera| {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        raster
            .record(&ctx.device, &mut enc, &mesh, cam, &targets)
            .unwrap();
        ctx.queue.submit([enc.finish()]);
        words(&targets.gbuffer.download(&ctx).unwrap())
    };
    let (fresh_a, fresh_b) = (drawn(&a), drawn(&b));
    assert!(fresh_a != fresh_b, "the two cameras see the same G-buffer");
    let mut binding = raster.bind(&ctx.device, &mesh, &a, &targets).unwrap();
    for (cam, fresh) in [
        (&a, &fresh_a),
        (&b, &fresh_b),
        (&b, &fresh_b),
        (&a, &fresh_a),
    ] {
        raster.update(&ctx.queue, &mut binding, cam).unwrap();
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        raster.draw(&mut enc, &binding);
        ctx.queue.submit([enc.finish()]);
        let got = words(&targets.gbuffer.download(&ctx).unwrap());
        assert!(&got == fresh, "the bound raster differs from a fresh one");
    }
    // A camera the pass cannot take is an error, and leaves the binding drawing `a`.
    let bad = nan_eye(&a);
    let e = raster.update(&ctx.queue, &mut binding, &bad).unwrap_err();
    assert_invalid_parameter(&e);
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    raster.draw(&mut enc, &binding);
    ctx.queue.submit([enc.finish()]);
    assert!(words(&targets.gbuffer.download(&ctx).unwrap()) == fresh_a);

    // The composite of the CPU G-buffer and its visibility.
    let env = builtin::sky(64, 32).unwrap();
    let shade = CompositePass::new(&ctx, &env, env.irradiance_sh9(), &scene.materials).unwrap();
    let (up, pass, t) = on_gpu(&ctx, &g);
    recorded(&ctx, &pass, &t, &c);
    let color = target(&ctx, wgpu::TextureFormat::Rgba32Float);
    let io = CompositeInputs {
        gbuffer: &up,
        visibility: &t.out,
        output: &color,
    };
    let composited = |cam: &Camera| {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        shade.record(&ctx.device, &mut enc, &io, cam, &c).unwrap();
        submit_and_read(&ctx, enc, &color)
    };
    // Only the camera's rotation reaches the composite: turn it.
    let turned = Camera {
        target: a.target + glam::Vec3::new(1.0, 0.0, 0.0),
        ..a
    };
    let (fresh_a, fresh_t) = (composited(&a), composited(&turned));
    assert!(
        fresh_a != fresh_t,
        "the turned camera shades the same colours"
    );
    let mut binding = shade.bind(&ctx.device, &io, &a, &c).unwrap();
    for (cam, fresh) in [(&turned, &fresh_t), (&a, &fresh_a)] {
        shade.update(&ctx.queue, &mut binding, cam, &c).unwrap();
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        shade.dispatch(&mut enc, &binding);
        assert!(
            &submit_and_read(&ctx, enc, &color) == fresh,
            "the bound composite differs"
        );
    }
    let e = shade
        .update(&ctx.queue, &mut binding, &bad, &c)
        .unwrap_err();
    assert_invalid_parameter(&e);
}

#[test]
fn a_denoise_binding_follows_its_params() {
    let name = "a_denoise_binding_follows_its_params";
    let Some(ctx) = context_or_skip(name) else {
        return;
    };
    let (_, cam, g, radius) = knot();
    let (up, pass, t) = on_gpu(&ctx, &g);
    recorded(&ctx, &pass, &t, &constants(&cam, radius, 2.0));
    let filter = DenoisePass::new(&ctx.device).unwrap();
    let graded = target(&ctx, wgpu::TextureFormat::R32Float);
    let (vis_view, graded_view) = (view(&t.out), view(&graded));
    let filtered = |p: &DenoiseParams| {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        filter
            .record(&ctx.device, &mut enc, &up, &vis_view, &graded_view, p)
            .unwrap();
        submit_and_read(&ctx, enc, &graded)
    };
    let a = DenoiseParams::default();
    let b = DenoiseParams {
        radius_px: 4,
        sigma_depth: 0.05,
        ..a
    };
    let (fresh_a, fresh_b) = (filtered(&a), filtered(&b));
    assert!(fresh_a != fresh_b, "the two filters grade alike");
    let mut binding = filter
        .bind(&ctx.device, &up, &vis_view, &graded_view, &a)
        .unwrap();
    for (p, fresh) in [(&a, &fresh_a), (&b, &fresh_b), (&a, &fresh_a)] {
        filter.update(&ctx.queue, &mut binding, p).unwrap();
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        filter.dispatch(&mut enc, &binding);
        assert!(
            &submit_and_read(&ctx, enc, &graded) == fresh,
            "{p:?}: the bound filter differs"
        );
    }
}

#[test]
fn a_frame_binding_draws_what_render_reads_back() {
    let name = "a_frame_binding_draws_what_render_reads_back";
    let Some(ctx) = context_or_skip(name) else {
        return;
    };
    let (scene, a, _, radius) = knot();
    let env = builtin::sky(64, 32).unwrap();
    let r = Renderer::new(&ctx, &scene, &env).unwrap();
    let b = moved(&a);
    // Step 1 needs more min-depth tiles than step 2's binding holds.
    let (c, fine) = (constants(&a, radius, 2.0), constants(&a, radius, 1.0));
    let bits = |rgb: &mut dyn Iterator<Item = f32>| rgb.map(f32::to_bits).collect::<Vec<u32>>();
    let rendered = |cam: &Camera, k: &SsroConstants| {
        let f = r.render(&ctx, cam, k).unwrap();
        bits(&mut f.color.iter().flat_map(|c| c.to_array()))
    };
    let fresh = [rendered(&a, &c), rendered(&b, &c), rendered(&a, &fine)];
    assert!(
        fresh[0] != fresh[1] && fresh[0] != fresh[2],
        "the frames look alike"
    );
    let mut frame = r
        .bind(&ctx, &a, &c, false, wgpu::TextureUsages::COPY_SRC)
        .unwrap();
    let drawn = |frame: &ssro_gpu::FrameBinding| {
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        r.draw(&mut enc, frame);
        let rgba: Vec<f32> =
            bytemuck::pod_collect_to_vec(&submit_and_read(&ctx, enc, frame.color()));
        bits(&mut rgba.chunks(4).flat_map(|p| p[..3].to_vec()))
    };
    for (i, (cam, k, want)) in [
        (&a, &c, 0),
        (&b, &c, 1),
        (&b, &c, 1),
        (&a, &fine, 2),
        (&a, &c, 0),
    ]
    .into_iter()
    .enumerate()
    {
        r.update(&ctx, &mut frame, cam, k).unwrap();
        assert!(
            drawn(&frame) == fresh[want],
            "frame {i}: the bound frame differs from render's"
        );
    }
    // What the binding cannot take is an error, and it goes on drawing `a` with `c`.
    let bad = nan_eye(&a);
    let e = r.update(&ctx, &mut frame, &bad, &c).unwrap_err();
    assert_invalid_parameter(&e);
    let small = Camera {
        width: W / 2,
        height: H / 2,
        ..b
    };
    let e = r
        .update(&ctx, &mut frame, &small, &constants(&small, radius, 1.0))
        .unwrap_err();
    assert_size_mismatch(&e);
    let e = r.update(&ctx, &mut frame, &small, &c).unwrap_err();
    assert_size_mismatch(&e);
    assert!(
        drawn(&frame) == fresh[0],
        "a refused update changed the binding"
    );
    assert_eq!(frame.constants(), &c);
}

/// wgpu's live buffers, bind groups, textures and views on `ctx`'s device.
fn live(ctx: &GpuContext) -> [isize; 4] {
    let h = ctx.device.get_internal_counters().hal;
    [
        h.buffers.read(),
        h.bind_groups.read(),
        h.textures.read(),
        h.texture_views.read(),
    ]
}

#[test]
fn frames_recorded_from_bindings_make_no_gpu_resources() {
    let name = "frames_recorded_from_bindings_make_no_gpu_resources";
    let Some(ctx) = context_or_skip(name) else {
        return;
    };
    let (scene, cam, _, radius) = knot();
    let c = constants(&cam, radius, 2.0);
    let mesh = GpuMesh::new(&ctx, &scene).unwrap();
    let raster = GBufferPass::new(&ctx.device, ctx.gbuffer_formats).unwrap();
    let pass = SsroPass::new(&ctx.device).unwrap();
    let env = builtin::sky(64, 32).unwrap();
    let shade = CompositePass::new(&ctx, &env, env.irradiance_sh9(), &scene.materials).unwrap();
    let targets = GBufferTargets::with_layers(&ctx, W, H, false).unwrap();
    let t = SsroTargets::new(&ctx, &targets.gbuffer);
    let color = target(&ctx, wgpu::TextureFormat::Rgba32Float);
    let io = CompositeInputs {
        gbuffer: &targets.gbuffer,
        visibility: &t.out,
        output: &color,
    };
    let decode = linear_view();
    let dev = &ctx.device;
    let filter = DenoisePass::new(dev).unwrap();
    let graded = target(&ctx, wgpu::TextureFormat::R32Float);
    let (vis_view, graded_view) = (view(&t.out), view(&graded));
    let dp = DenoiseParams::default();
    let whole = Renderer::new(&ctx, &scene, &env).unwrap();
    let mut frame = whole
        .bind(&ctx, &cam, &c, false, wgpu::TextureUsages::empty())
        .unwrap();
    let mut bound = (
        raster.bind(dev, &mesh, &cam, &targets).unwrap(),
        pass.bind(dev, &t.inputs(), &c, &decode).unwrap(),
        shade.bind(dev, &io, &cam, &c).unwrap(),
        filter
            .bind(dev, &targets.gbuffer, &vis_view, &graded_view, &dp)
            .unwrap(),
    );
    if live(&ctx) == [0; 4] {
        // Only a backend that keeps no counters (or wgpu built without them) reads 0 here.
        eprintln!(
            "\n!!!! SKIPPED {name}: {} keeps no resource counters\n",
            ctx.adapter_name()
        );
        assert!(
            !ssro_gpu::testing::gpu_required(),
            "{name}: no counters on the CI adapter"
        );
        return;
    }
    // Three frames into one encoder, nothing submitted: whatever a frame makes stays
    // alive in the encoder, so the live counts show it.
    let mut frames = |per_call: bool, bound: &mut (_, _, _, _)| {
        let before = live(&ctx);
        let mut enc = dev.create_command_encoder(&Default::default());
        for _ in 0..3 {
            if per_call {
                raster.record(dev, &mut enc, &mesh, &cam, &targets).unwrap();
                pass.record(dev, &mut enc, &t.inputs(), &c, &decode)
                    .unwrap();
                shade.record(dev, &mut enc, &io, &cam, &c).unwrap();
                filter
                    .record(
                        dev,
                        &mut enc,
                        &targets.gbuffer,
                        &vis_view,
                        &graded_view,
                        &dp,
                    )
                    .unwrap();
            } else {
                let (r, s, k, d) = bound;
                raster.update(&ctx.queue, r, &cam).unwrap();
                pass.update(dev, &ctx.queue, s, &c, &decode).unwrap();
                shade.update(&ctx.queue, k, &cam, &c).unwrap();
                raster.draw(&mut enc, r);
                pass.dispatch(&mut enc, s, None);
                shade.dispatch(&mut enc, k);
                filter.update(&ctx.queue, d, &dp).unwrap();
                filter.dispatch(&mut enc, d);
                // And a whole frame from the renderer's binding.
                whole.update(&ctx, &mut frame, &cam, &c).unwrap();
                whole.draw(&mut enc, &frame);
            }
        }
        let after = live(&ctx);
        ctx.queue.submit([enc.finish()]);
        ctx.wait().unwrap();
        std::array::from_fn::<isize, 4, _>(|i| after[i] - before[i])
    };
    // The control: `record` makes buffers, bind groups and views each call, and the
    // counts show them.
    let control = frames(true, &mut bound);
    eprintln!(
        "{name}: three frames by record made {control:?} (buffers, bind groups, textures, views)"
    );
    assert!(
        control[0] >= 3 * 6 && control[1] >= 3 * 4 && control[3] > 0,
        "{control:?}"
    );
    let kept = frames(false, &mut bound);
    assert_eq!(
        kept, [0; 4],
        "three frames from bindings made (buffers, bind groups, textures, views)"
    );
}
