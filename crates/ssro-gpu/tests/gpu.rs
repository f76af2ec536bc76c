//! The GPU SSRO pass on every input encoding it documents, against the CPU backend.

use glam::Vec3;
use ssro_core::{builtin, GBuffer, SsroConstants, SsroParams};
use ssro_gpu::testing::context_or_skip;
use ssro_gpu::{DepthInput, GpuContext, GpuError, InputDecode, NormalInput, SsroInputs, SsroPass};

/// A CPU G-buffer of the knot, and SSRO constants for it.
fn knot(w: u32, h: u32) -> (GBuffer, ssro_core::Camera, SsroConstants) {
    let b = builtin::scene("knot").unwrap();
    let mut cam = b.scene.default_camera(w, h).unwrap();
    cam.near = 0.1;
    let bvh = ssro_cpu::SceneBvh::build(&b.scene).unwrap();
    let g = ssro_cpu::render_gbuffer(&bvh, &cam, None).unwrap();
    let c = SsroConstants::new(
        &SsroParams {
            radius: b.radius,
            step_px: 2.0,
            ..Default::default()
        },
        &cam.projection(),
    )
    .unwrap();
    (g, cam, c)
}

fn tex(
    ctx: &GpuContext,
    w: u32,
    h: u32,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> wgpu::Texture {
    ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: None,
        size: wgpu::Extent3d {
            width: w,
            height: h,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: usage
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_DST
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    })
}

fn upload(ctx: &GpuContext, t: &wgpu::Texture, bytes: &[u8], bpp: u32) {
    let s = t.size();
    ctx.queue.write_texture(
        t.as_image_copy(),
        bytes,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(s.width * bpp),
            rows_per_image: None,
        },
        s,
    );
}

/// Runs the pass on raw textures and returns the Visibility codes.
fn run(
    ctx: &GpuContext,
    pass: &SsroPass,
    depth: &wgpu::Texture,
    normal: &wgpu::Texture,
    c: &SsroConstants,
    decode: &InputDecode,
) -> Result<Vec<u8>, GpuError> {
    let out = tex(
        ctx,
        c.width,
        c.height,
        wgpu::TextureFormat::R32Float,
        wgpu::TextureUsages::STORAGE_BINDING,
    );
    let v = [depth, normal, &out].map(|t| t.create_view(&Default::default()));
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    pass.record(
        &ctx.device,
        &mut enc,
        &SsroInputs {
            depth: &v[0],
            normal: &v[1],
            output: &v[2],
            depth2: None,
        },
        c,
        decode,
    )?;
    ctx.queue.submit([enc.finish()]);
    let raw: Vec<f32> = bytemuck::pod_collect_to_vec(&ssro_gpu::read_texture(ctx, &out, 4)?);
    Ok(raw.iter().map(|x| (x * 255.0).round() as u8).collect())
}

/// `g`'s depths as a hardware depth buffer would hold them, encoded in f64 the way a
/// wgpu perspective projection with `cam`'s clip planes would (the far one infinite if
/// asked), the cleared value where there is no surface.
fn hardware_depth(
    g: &GBuffer,
    cam: &ssro_core::Camera,
    reversed: bool,
    infinite: bool,
) -> Vec<f32> {
    let (near, far) = (cam.near as f64, cam.far as f64);
    let encode = |z: f32| -> f32 {
        if z <= 0.0 {
            return if reversed { 0.0 } else { 1.0 };
        }
        let z = z as f64;
        let d = match (reversed, infinite) {
            (false, false) => far * (z - near) / (z * (far - near)),
            (true, false) => near * (far - z) / (z * (far - near)),
            (false, true) => 1.0 - near / z,
            (true, true) => near / z,
        };
        d as f32
    };
    g.depth.iter().map(|&z| encode(z)).collect()
}

fn mismatch(a: &[u8], b: &[u8]) -> f64 {
    a.iter().zip(b).filter(|(x, y)| x != y).count() as f64 / a.len() as f64
}

fn f32_tex(ctx: &GpuContext, w: u32, h: u32, v: &[f32]) -> wgpu::Texture {
    let t = tex(
        ctx,
        w,
        h,
        wgpu::TextureFormat::R32Float,
        wgpu::TextureUsages::empty(),
    );
    upload(ctx, &t, bytemuck::cast_slice(v), 4);
    t
}

fn vec4_tex(ctx: &GpuContext, w: u32, h: u32, v: impl Iterator<Item = [f32; 4]>) -> wgpu::Texture {
    let data: Vec<[f32; 4]> = v.collect();
    let t = tex(
        ctx,
        w,
        h,
        wgpu::TextureFormat::Rgba32Float,
        wgpu::TextureUsages::empty(),
    );
    upload(ctx, &t, bytemuck::cast_slice(&data), 16);
    t
}

#[test]
fn gpu_pass_matches_cpu_pass_on_the_same_gbuffer() {
    let Some(ctx) = context_or_skip("gpu_pass_matches_cpu_pass_on_the_same_gbuffer") else {
        return;
    };
    let (g, _, c) = knot(320, 240);
    let pass = SsroPass::new(&ctx.device).unwrap();
    let gpu = ssro_gpu::ssro_on_gbuffer(&ctx, &pass, &g, &c).unwrap();
    let cpu = ssro_cpu::ssro_pass(&g, &c).unwrap();
    let m = mismatch(&gpu.data, &cpu.data);
    assert!(cpu.counts().occluded > 1000);
    assert!(m <= 1e-4, "mismatch {m}");
}

#[test]
fn every_depth_and_normal_encoding_gives_the_linear_view_space_answer() {
    let Some(ctx) =
        context_or_skip("every_depth_and_normal_encoding_gives_the_linear_view_space_answer")
    else {
        return;
    };
    let (g, cam, c) = knot(320, 240);
    let (w, h) = (g.width, g.height);
    let pass = SsroPass::new(&ctx.device).unwrap();
    let view_normals = vec4_tex(&ctx, w, h, g.normal.iter().map(|n| [n.x, n.y, n.z, 0.0]));
    let linear = f32_tex(&ctx, w, h, &g.depth);
    let base = run(
        &ctx,
        &pass,
        &linear,
        &view_normals,
        &c,
        &InputDecode::new(DepthInput::Linear, NormalInput::View, false).unwrap(),
    )
    .unwrap();
    assert!(mismatch(&base, &ssro_cpu::ssro_pass(&g, &c).unwrap().data) <= 1e-4);

    for (reversed, infinite) in [(false, false), (true, false), (false, true), (true, true)] {
        let d = hardware_depth(&g, &cam, reversed, infinite);
        let hw = f32_tex(&ctx, w, h, &d);
        let decode = InputDecode::new(
            DepthInput::Hardware {
                near: cam.near,
                far: if infinite { f32::INFINITY } else { cam.far },
                reversed,
            },
            NormalInput::View,
            false,
        )
        .unwrap();
        let got = run(&ctx, &pass, &hw, &view_normals, &c, &decode).unwrap();
        let m = mismatch(&got, &base);
        // Standard Z keeps ~1e-4 relative depth precision at this range: a few pixels move.
        assert!(
            m < 5e-3,
            "reversed {reversed} infinite {infinite}: mismatch {m}"
        );
        let empty = got.iter().filter(|&&v| v == 128).count();
        assert_eq!(
            empty,
            base.iter().filter(|&&v| v == 128).count(),
            "no-surface pixels decoded"
        );
    }

    // World-space normals rotated back by the view matrix.
    let to_world = cam.view_to_world_rotation();
    let world = vec4_tex(
        &ctx,
        w,
        h,
        g.normal
            .iter()
            .map(|n| (to_world * *n).extend(0.0).to_array()),
    );
    let decode = InputDecode::new(
        DepthInput::Linear,
        NormalInput::World {
            view_from_world: to_world.transpose(),
        },
        false,
    )
    .unwrap();
    let m = mismatch(
        &run(&ctx, &pass, &linear, &world, &c, &decode).unwrap(),
        &base,
    );
    assert!(m < 1e-3, "world normals: mismatch {m}");

    // Normals packed in [0, 1].
    let packed = vec4_tex(
        &ctx,
        w,
        h,
        g.normal
            .iter()
            .map(|n| (*n * 0.5 + Vec3::splat(0.5)).extend(0.0).to_array()),
    );
    let decode = InputDecode::new(DepthInput::Linear, NormalInput::View, true).unwrap();
    let m = mismatch(
        &run(&ctx, &pass, &linear, &packed, &c, &decode).unwrap(),
        &base,
    );
    assert!(m < 1e-3, "unorm normals: mismatch {m}");
}

#[test]
fn a_real_depth32float_buffer_can_be_the_depth_input() {
    let Some(ctx) = context_or_skip("a_real_depth32float_buffer_can_be_the_depth_input") else {
        return;
    };
    let b = builtin::scene("knot").unwrap();
    let (_, cam, c) = knot(320, 240);
    let mesh = ssro_gpu::GpuMesh::new(&ctx, &b.scene).unwrap();
    let gp = ssro_gpu::GBufferPass::new(&ctx.device, ctx.gbuffer_formats).unwrap();
    let targets = ssro_gpu::GBufferTargets::new(&ctx, 320, 240).unwrap();
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    gp.record(&ctx.device, &mut enc, &mesh, &cam, &targets)
        .unwrap();
    ctx.queue.submit([enc.finish()]);
    let pass = SsroPass::new(&ctx.device).unwrap();
    let g = &targets.gbuffer;
    let linear = run(
        &ctx,
        &pass,
        &g.depth,
        &g.normal,
        &c,
        &InputDecode::new(DepthInput::Linear, NormalInput::View, false).unwrap(),
    )
    .unwrap();
    let decode = InputDecode::new(
        DepthInput::Hardware {
            near: cam.near,
            far: cam.far,
            reversed: true,
        },
        NormalInput::View,
        false,
    )
    .unwrap();
    let hw = run(&ctx, &pass, &targets.zbuffer, &g.normal, &c, &decode).unwrap();
    let m = mismatch(&hw, &linear);
    let count = |v: &[u8], k: u8| v.iter().filter(|&&x| x == k).count();
    assert_eq!(
        count(&hw, 128),
        count(&linear, 128),
        "the cleared far plane decodes to no surface"
    );
    assert!(linear.iter().filter(|&&v| v == 0).count() > 1000);
    assert!(m < 5e-3, "mismatch {m}");
}

#[test]
fn a_wrong_output_format_is_an_error_not_a_panic() {
    let Some(ctx) = context_or_skip("a_wrong_output_format_is_an_error_not_a_panic") else {
        return;
    };
    let (g, _, c) = knot(64, 48);
    let pass = SsroPass::new(&ctx.device).unwrap();
    let depth = f32_tex(&ctx, 64, 48, &g.depth);
    let bad_out = tex(
        &ctx,
        64,
        48,
        wgpu::TextureFormat::Rgba8Unorm,
        wgpu::TextureUsages::STORAGE_BINDING,
    );
    let v = [&depth, &bad_out].map(|t| t.create_view(&Default::default()));
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    let r = pass.record(
        &ctx.device,
        &mut enc,
        &SsroInputs {
            depth: &v[0],
            normal: &v[0],
            output: &v[1],
            depth2: None,
        },
        &c,
        &InputDecode::new(DepthInput::Linear, NormalInput::View, false).unwrap(),
    );
    assert!(
        matches!(r, Err(GpuError::Validation { .. })),
        "{:?}",
        r.err()
    );
    assert!(InputDecode::new(
        DepthInput::Hardware {
            near: 0.0,
            far: 1.0,
            reversed: false
        },
        NormalInput::View,
        false
    )
    .is_err());
}

#[test]
fn skipping_empty_space_and_testing_sparse_samples_first_change_no_pixel() {
    let Some(ctx) =
        context_or_skip("skipping_empty_space_and_testing_sparse_samples_first_change_no_pixel")
    else {
        return;
    };
    // The pass as made (both on), each alone, and the plain march in order.
    let pass = |skip_empty, sparse_first| {
        let mut p = SsroPass::new(&ctx.device).unwrap();
        (p.skip_empty, p.sparse_first) = (skip_empty, sparse_first);
        p
    };
    let made = SsroPass::new(&ctx.device).unwrap();
    assert!(made.skip_empty, "the skip is on by default");
    assert!(
        made.sparse_first,
        "the sparse samples are tested first by default"
    );
    let variants = [
        ("both", made),
        ("skip", pass(true, false)),
        ("sparse", pass(false, true)),
    ];
    let plain = pass(false, false);
    // A width that is no multiple of the tiles, and steps that build 8, 16 and 32 px
    // tiles, or none (the fade and clamp edge policies, where the march in order decides
    // at the first sample outside the image, after the sparse ones); slabs and the second
    // layer, where the sparse samples are not tested first (a blocked sample may be
    // passed behind).
    let (w, h) = (203, 157);
    let mut compared = 0;
    for name in builtin::SCENES {
        let b = builtin::scene(name).unwrap();
        let cam = b.scene.default_camera(w, h).unwrap();
        let bvh = ssro_cpu::SceneBvh::build(&b.scene).unwrap();
        let g = ssro_cpu::render_gbuffer_layers(&bvh, &cam, true, None).unwrap();
        use ssro_core::EdgePolicy::{Clamp, Fade, Visible};
        let inf = f32::INFINITY;
        for (step_px, edge, thickness, second_layer) in [
            (1.0, Visible, inf, false),
            (4.0, Visible, inf, false),
            (8.0, Visible, inf, false),
            (12.0, Visible, inf, false),
            (4.0, Fade, inf, false),
            (4.0, Clamp, inf, false),
            (4.0, Visible, 0.05 * b.radius, false),
            (4.0, Visible, inf, true),
            (4.0, Clamp, 0.05 * b.radius, true),
        ] {
            let params = SsroParams {
                radius: b.radius,
                step_px,
                edge,
                thickness,
                second_layer,
                ..Default::default()
            };
            let c = SsroConstants::new(&params, &cam.projection()).unwrap();
            let p = ssro_gpu::ssro_on_gbuffer(&ctx, &plain, &g, &c).unwrap();
            assert!(
                p.counts().occluded > 100,
                "{name}, step {step_px}: too few occluded"
            );
            for (variant, pass) in &variants {
                let a = ssro_gpu::ssro_on_gbuffer(&ctx, pass, &g, &c).unwrap();
                let differ = a.data.iter().zip(&p.data).filter(|(a, b)| a != b).count();
                assert_eq!(
                    differ, 0,
                    "{variant}: {name}, step {step_px}, {edge:?}, thickness {thickness}, second layer {second_layer}: {differ} pixels differ"
                );
                compared += 1;
            }
        }
    }
    assert_eq!(compared, 3 * 9 * 3);
}

/// The knot's G-buffer, both layers, as the G-buffer pass writes it with `formats`.
fn raster(ctx: &GpuContext, formats: ssro_gpu::GBufferFormats) -> GBuffer {
    let b = builtin::scene("knot").unwrap();
    let (_, cam, _) = knot(320, 240);
    let mesh = ssro_gpu::GpuMesh::new(ctx, &b.scene).unwrap();
    let gp = ssro_gpu::GBufferPass::new(&ctx.device, formats).unwrap();
    let targets = ssro_gpu::GBufferTargets::with_formats(ctx, 320, 240, true, formats).unwrap();
    assert_eq!(targets.formats(), formats);
    assert_eq!(gp.formats(), formats);
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    gp.record(&ctx.device, &mut enc, &mesh, &cam, &targets)
        .unwrap();
    ctx.queue.submit([enc.finish()]);
    targets.gbuffer.download(ctx).unwrap()
}

#[test]
fn the_gbuffer_rendered_as_bits_is_the_float_one_bit_for_bit() {
    let name = "the_gbuffer_rendered_as_bits_is_the_float_one_bit_for_bit";
    let Some(ctx) = context_or_skip(name) else {
        return;
    };
    let bits = raster(&ctx, ssro_gpu::GBufferFormats::Bits);
    // Something was drawn, in both layers.
    let surfaces = bits.depth.iter().filter(|&&z| z > 0.0).count();
    let behind = bits.depth2.as_ref().unwrap().iter().filter(|&&z| z > 0.0);
    assert!(surfaces > 5000, "{surfaces} surface pixels");
    assert!(behind.count() > 1000, "second layer");
    if ctx.gbuffer_formats != ssro_gpu::GBufferFormats::Float {
        eprintln!(
            "NOTE {name}: {} cannot render to float targets; the bits path alone was run",
            ctx.adapter_name()
        );
        return;
    }
    let float = raster(&ctx, ssro_gpu::GBufferFormats::Float);
    let words = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let normals = |g: &GBuffer| {
        g.normal
            .iter()
            .flat_map(|n| n.to_array())
            .collect::<Vec<_>>()
    };
    assert!(words(&bits.depth) == words(&float.depth), "depth");
    assert!(words(&normals(&bits)) == words(&normals(&float)), "normals");
    assert!(bits.material == float.material, "material");
    assert!(
        words(bits.depth2.as_ref().unwrap()) == words(float.depth2.as_ref().unwrap()),
        "second layer"
    );
}

#[test]
fn targets_of_other_formats_are_an_error_not_a_panic() {
    use ssro_gpu::GBufferFormats::{Bits, Float};
    let name = "targets_of_other_formats_are_an_error_not_a_panic";
    let Some(ctx) = context_or_skip(name) else {
        return;
    };
    let b = builtin::scene("knot").unwrap();
    let (_, cam, _) = knot(64, 48);
    let mesh = ssro_gpu::GpuMesh::new(&ctx, &b.scene).unwrap();
    let gp = ssro_gpu::GBufferPass::new(&ctx.device, ctx.gbuffer_formats).unwrap();
    let other = if ctx.gbuffer_formats == Float {
        Bits
    } else {
        Float
    };
    let is_validation =
        |e: &GpuError, s: &str| matches!(e, GpuError::Validation { stage, .. } if *stage == s);
    match ssro_gpu::GBufferTargets::with_formats(&ctx, 64, 48, false, other) {
        Ok(targets) => {
            // Targets of the other formats given to this pass.
            let mut enc = ctx.device.create_command_encoder(&Default::default());
            let e = gp.record(&ctx.device, &mut enc, &mesh, &cam, &targets);
            let e = e.expect_err("mismatched targets were accepted");
            assert!(is_validation(&e, "gbuffer targets"), "{e:?}");
        }
        Err(e) => {
            // Only float targets on an adapter that cannot render them are refused.
            assert_eq!(other, Float);
            assert!(is_validation(&e, "gbuffer targets"), "{e:?}");
        }
    }
    if ctx.gbuffer_formats == Bits {
        // Nor can a pass that renders floats be made there.
        let e = ssro_gpu::GBufferPass::new(&ctx.device, Float).err();
        assert!(e.is_some_and(|e| is_validation(&e, "gbuffer pipeline")));
    }
}

#[test]
fn frames_timed_back_to_back_take_their_arguments_as_errors_not_panics() {
    let name = "frames_timed_back_to_back_take_their_arguments_as_errors_not_panics";
    let Some(ctx) = context_or_skip(name) else {
        return;
    };
    let b = builtin::scene("knot").unwrap();
    let (_, cam, c) = knot(96, 64);
    let env = builtin::sky(64, 32).unwrap();
    let r = ssro_gpu::Renderer::new(&ctx, &b.scene, &env).unwrap();
    let is_param = |e: &GpuError, n: &str| matches!(e, GpuError::Core(ssro_core::Error::InvalidParameter { name, .. }) if *name == n);
    let e = r.render_back_to_back(&ctx, &cam, &c, 0).unwrap_err();
    assert!(is_param(&e, "frames"), "{e}");
    let (_, other, _) = knot(64, 48);
    let e = r.render_back_to_back(&ctx, &other, &c, 2).unwrap_err();
    assert!(
        matches!(e, GpuError::Core(ssro_core::Error::SizeMismatch(_))),
        "{e}"
    );
    let b2b = r.render_back_to_back(&ctx, &cam, &c, 3).unwrap();
    for ms in [
        r.render_timed(&ctx, &cam, &c).unwrap(),
        b2b.ms,
        b2b.recording_ms,
    ] {
        assert!(ms.is_finite() && ms > 0.0, "{ms} ms a frame");
    }
    assert!(
        b2b.recording_ms < b2b.ms,
        "{b2b:?}: recording is part of the frame"
    );
}

#[test]
fn a_context_on_your_own_device_renders_the_frame_ours_does() {
    let name = "a_context_on_your_own_device_renders_the_frame_ours_does";
    let Some(ours) = context_or_skip(name) else {
        return;
    };
    // The same adapter, and a device made as a renderer of its own might: no optional
    // feature, default limits.
    let adapter = GpuContext::adapter_from_env().unwrap();
    assert_eq!(adapter.get_info(), ours.adapter_info);
    let (device, queue) =
        pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default())).unwrap();
    assert!(device.features().is_empty());
    let yours = GpuContext::from_device(&adapter, device, queue);
    assert_eq!(yours.adapter_info, ours.adapter_info);
    assert!(yours.features.is_empty(), "{:?}", yours.features);
    // Both devices render the G-buffer the same way here: on Vulkan float targets are
    // WebGPU's guaranteed formats, and GL's are its adapter's whatever the features.
    assert_eq!(yours.gbuffer_formats, ours.gbuffer_formats);
    let b = builtin::scene("knot").unwrap();
    let (_, cam, c) = knot(96, 64);
    let env = builtin::sky(64, 32).unwrap();
    let frame = |ctx: &GpuContext| {
        let f = ssro_gpu::Renderer::new(ctx, &b.scene, &env)
            .unwrap()
            .render(ctx, &cam, &c)
            .unwrap();
        let bits: Vec<u32> = f
            .color
            .iter()
            .flat_map(|c| c.to_array())
            .map(f32::to_bits)
            .collect();
        (bits, f.visibility)
    };
    let (a, y) = (frame(&ours), frame(&yours));
    assert!(a.0.iter().any(|&x| x != 0), "a black frame");
    assert!(a == y, "the frame on your device differs from ours");
}

/// Textures of a size the constants do not describe: a `SizeMismatch`, where the pass
/// would otherwise write part of its output, or read past its inputs, without a word.
#[test]
fn textures_of_another_size_than_the_constants_are_an_error() {
    let name = "textures_of_another_size_than_the_constants_are_an_error";
    let Some(ctx) = context_or_skip(name) else {
        return;
    };
    let (g, _, c) = knot(64, 48);
    let pass = SsroPass::new(&ctx.device).unwrap();
    let decode = InputDecode::new(DepthInput::Linear, NormalInput::View, false).unwrap();
    let depth = f32_tex(&ctx, 64, 48, &g.depth);
    let normal = vec4_tex(&ctx, 64, 48, g.normal.iter().map(|n| n.extend(0.0).into()));
    let storage = wgpu::TextureUsages::STORAGE_BINDING;
    let out = tex(&ctx, 64, 48, wgpu::TextureFormat::R32Float, storage);
    let small = tex(&ctx, 32, 48, wgpu::TextureFormat::R32Float, storage);
    let [depth, normal, out, small] =
        [&depth, &normal, &out, &small].map(|t| t.create_view(&Default::default()));
    let inputs = |depth, normal, output, depth2| SsroInputs {
        depth,
        normal,
        output,
        depth2,
    };
    // The right sizes bind: what follows fails for its size alone.
    pass.bind(
        &ctx.device,
        &inputs(&depth, &normal, &out, None),
        &c,
        &decode,
    )
    .unwrap();
    for (what, i) in [
        ("depth", inputs(&small, &normal, &out, None)),
        ("normal", inputs(&depth, &small, &out, None)),
        ("output", inputs(&depth, &normal, &small, None)),
        (
            "second depth layer",
            inputs(&depth, &normal, &out, Some(&small)),
        ),
    ] {
        match pass.bind(&ctx.device, &i, &c, &decode) {
            Err(GpuError::Core(ssro_core::Error::SizeMismatch(m))) => {
                assert!(m.contains(what), "{what}: {m}")
            }
            r => panic!("a {what} of 32x48 for 64x48 constants: {:?}", r.err()),
        }
    }
}

/// A device with small limits, as a renderer may make for a downlevel target: what
/// passes them is an error naming the limit, where wgpu would panic.
#[test]
fn what_passes_the_device_s_limits_is_an_error_naming_the_limit() {
    let name = "what_passes_the_device_s_limits_is_an_error_naming_the_limit";
    if context_or_skip(name).is_none() {
        return;
    }
    let adapter = GpuContext::adapter_from_env().unwrap();
    let limits = wgpu::Limits {
        max_texture_dimension_2d: 2048,
        max_buffer_size: 1 << 16,
        ..wgpu::Limits::downlevel_defaults()
    };
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        required_limits: limits,
        ..Default::default()
    }))
    .unwrap();
    let ctx = GpuContext::from_device(&adapter, device, queue);
    let limit_of = |r: Result<(), GpuError>| match r {
        Err(GpuError::Limit { limit, .. }) => limit,
        r => panic!("not a limit's error: {r:?}"),
    };
    // A G-buffer wider than 2048 texels.
    let wide = GBuffer::empty(2049, 1).unwrap();
    let r = ssro_gpu::upload_gbuffer(&ctx, &wide).map(drop);
    assert_eq!(limit_of(r), "max_texture_dimension_2d");
    let r = ssro_gpu::GBufferTargets::new(&ctx, 8, 4096).map(drop);
    assert_eq!(limit_of(r), "max_texture_dimension_2d");
    // No pixels at all is the caller's error, not the device's.
    let r = ssro_gpu::GBufferTargets::new(&ctx, 0, 480);
    assert!(matches!(r, Err(GpuError::Core(_))), "{:?}", r.err());
    // The knot's vertices (28 bytes each, three a triangle) pass 64 KiB.
    let knot = builtin::scene("knot").unwrap().scene;
    assert!(knot.triangle_count() * 3 * 28 > 1 << 16);
    let r = ssro_gpu::GpuMesh::new(&ctx, &knot).map(drop);
    assert_eq!(limit_of(r), "max_buffer_size");
    // Reading back 128 x 128 texels of 16 bytes (256 KiB) needs a buffer above 64 KiB;
    // 32 x 32 of them (16 KiB) reads back.
    let usage = wgpu::TextureUsages::COPY_SRC;
    let big = tex(&ctx, 128, 128, wgpu::TextureFormat::Rgba32Float, usage);
    let r = ssro_gpu::read_texture(&ctx, &big, 16).map(drop);
    assert_eq!(limit_of(r), "max_buffer_size");
    let fits = tex(&ctx, 32, 32, wgpu::TextureFormat::Rgba32Float, usage);
    assert_eq!(
        ssro_gpu::read_texture(&ctx, &fits, 16).unwrap().len(),
        32 * 32 * 16
    );
}

/// The GPU filter refuses what the CPU's refuses: parameters out of range and a
/// visibility map of another size.
#[test]
fn the_gpu_filter_refuses_what_the_cpu_filter_refuses() {
    let name = "the_gpu_filter_refuses_what_the_cpu_filter_refuses";
    let Some(ctx) = context_or_skip(name) else {
        return;
    };
    use ssro_core::ssro::{DenoiseParams, VisibilityMap};
    let (g, _, c) = knot(32, 24);
    let vis = ssro_cpu::ssro_pass(&g, &c).unwrap();
    let filter = ssro_gpu::DenoisePass::new(&ctx.device).unwrap();
    let good = DenoiseParams::default();
    let wide = DenoiseParams {
        radius_px: DenoiseParams::MAX_RADIUS_PX + 1,
        ..good
    };
    let short = VisibilityMap {
        data: vis.data[..10].to_vec(),
        ..vis.clone()
    };
    let run = |v: &VisibilityMap, p: &DenoiseParams| {
        (
            ssro_cpu::denoise(&g, v, p).is_ok(),
            ssro_gpu::denoise_on_gbuffer(&ctx, &filter, &g, v, p).is_ok(),
        )
    };
    assert_eq!(run(&vis, &good), (true, true));
    assert_eq!(
        run(&vis, &wide),
        (false, false),
        "a radius above the largest"
    );
    assert_eq!(run(&short, &good), (false, false), "a short visibility map");
    // A kept binding refuses the radius in `update` as `bind` does, and `bind` a view of
    // another size.
    let up = ssro_gpu::upload_gbuffer(&ctx, &g).unwrap();
    let storage = wgpu::TextureUsages::STORAGE_BINDING;
    let t = |w| tex(&ctx, w, 24, wgpu::TextureFormat::R32Float, storage);
    let [v, o, small] = [t(32), t(32), t(16)].map(|t| t.create_view(&Default::default()));
    let mut binding = filter.bind(&ctx.device, &up, &v, &o, &good).unwrap();
    assert!(filter.update(&ctx.queue, &mut binding, &wide).is_err());
    assert!(filter.bind(&ctx.device, &up, &v, &o, &wide).is_err());
    assert!(filter.bind(&ctx.device, &up, &v, &small, &good).is_err());
}

/// The filter on a renderer's own depth and normals (a reversed-Z infinite depth buffer's
/// values, world-space normals packed as `n * 0.5 + 0.5`) grades as it does on this
/// crate's linear depth and view-space normals: the decoding is the SSRO pass's. (The
/// normals' space alone changes no weight, which takes dot products of two normals; the
/// packing does.)
#[test]
fn the_filter_reads_your_depth_and_normals_as_the_ssro_pass_does() {
    let name = "the_filter_reads_your_depth_and_normals_as_the_ssro_pass_does";
    let Some(ctx) = context_or_skip(name) else {
        return;
    };
    use ssro_core::ssro::DenoiseParams;
    let (g, cam, c) = knot(160, 120);
    let (w, h) = (g.width, g.height);
    let vis = ssro_cpu::ssro_pass(&g, &c).unwrap();
    let params = DenoiseParams::default();
    let want = ssro_cpu::denoise(&g, &vis, &params).unwrap();
    let filter = ssro_gpu::DenoisePass::new(&ctx.device).unwrap();
    let depth = f32_tex(&ctx, w, h, &hardware_depth(&g, &cam, true, true));
    let to_world = cam.view_to_world_rotation();
    let normal = vec4_tex(
        &ctx,
        w,
        h,
        g.normal
            .iter()
            .map(|n| (to_world * *n * 0.5 + Vec3::splat(0.5)).extend(0.0).into()),
    );
    let codes: Vec<f32> = vis.data.iter().map(|&v| f32::from(v) / 255.0).collect();
    let visibility = f32_tex(&ctx, w, h, &codes);
    let storage = wgpu::TextureUsages::STORAGE_BINDING;
    let out = tex(&ctx, w, h, wgpu::TextureFormat::R32Float, storage);
    let [depth, normal, visibility, out_view] =
        [&depth, &normal, &visibility, &out].map(|t| t.create_view(&Default::default()));
    let inputs = ssro_gpu::DenoiseInputs {
        depth: &depth,
        normal: &normal,
        visibility: &visibility,
        output: &out_view,
    };
    let decode = InputDecode::new(
        DepthInput::Hardware {
            near: cam.near,
            far: f32::INFINITY,
            reversed: true,
        },
        NormalInput::World {
            view_from_world: to_world.transpose(),
        },
        true,
    )
    .unwrap();
    // The filter of these textures, read as `decode` says.
    let graded = |decode: &InputDecode| -> Vec<f32> {
        let binding = filter
            .bind_inputs(&ctx.device, &inputs, decode, &params)
            .unwrap();
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        filter.dispatch(&mut enc, &binding);
        ctx.queue.submit([enc.finish()]);
        bytemuck::pod_collect_to_vec(&ssro_gpu::read_texture(&ctx, &out, 4).unwrap())
    };
    let got = graded(&decode);
    assert_eq!(got.len(), want.len());
    // No surface exactly where the G-buffer has none; elsewhere the decoded depth and
    // normal differ from the linear ones by rounding alone.
    let mut worst = 0.0f32;
    for (i, (a, b)) in want.iter().zip(&got).enumerate() {
        assert_eq!(*a < 0.0, *b < 0.0, "pixel {i}: {a} against {b}");
        worst = worst.max(if b.is_finite() {
            (a - b).abs()
        } else {
            f32::INFINITY
        });
    }
    assert!(worst < 1e-3, "graded values differ by up to {worst}");
    assert!(
        got.iter().any(|v| *v > 0.0 && *v < 1.0),
        "the filter grades something"
    );
    // Without the decoding (read as linear depth and view normals) they do not agree.
    let plain = InputDecode::new(DepthInput::Linear, NormalInput::View, false).unwrap();
    let raw = graded(&plain);
    let off = want
        .iter()
        .zip(&raw)
        .filter(|(a, b)| (*a - *b).abs() > 1e-3)
        .count();
    assert!(off > 0, "the decoding changed nothing");
}

/// What the docs say of depth views: a format with stencil binds through a view of its
/// depth aspect, not through one of both aspects, and a multisampled depth buffer does
/// not bind (resolve it first). Each refusal is an error, not a panic.
#[test]
fn depth_views_bind_as_the_docs_say() {
    let Some(ctx) = context_or_skip("depth_views_bind_as_the_docs_say") else {
        return;
    };
    let (g, cam, c) = knot(64, 48);
    let pass = SsroPass::new(&ctx.device).unwrap();
    let decode = InputDecode::new(
        DepthInput::Hardware {
            near: cam.near,
            far: f32::INFINITY,
            reversed: true,
        },
        NormalInput::View,
        false,
    )
    .unwrap();
    let normal = vec4_tex(&ctx, 64, 48, g.normal.iter().map(|n| n.extend(0.0).into()));
    let storage = wgpu::TextureUsages::STORAGE_BINDING;
    let out = tex(&ctx, 64, 48, wgpu::TextureFormat::R32Float, storage);
    let [normal, out] = [&normal, &out].map(|t| t.create_view(&Default::default()));
    let depth_buffer = |format, sample_count| {
        ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("depth buffer"),
            size: wgpu::Extent3d {
                width: 64,
                height: 48,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
    };
    let bind = |depth: &wgpu::TextureView| {
        let inputs = SsroInputs {
            depth,
            normal: &normal,
            output: &out,
            depth2: None,
        };
        pass.bind(&ctx.device, &inputs, &c, &decode).map(drop)
    };
    let stencil = depth_buffer(wgpu::TextureFormat::Depth24PlusStencil8, 1);
    let depth_only = stencil.create_view(&wgpu::TextureViewDescriptor {
        aspect: wgpu::TextureAspect::DepthOnly,
        ..Default::default()
    });
    bind(&depth_only).unwrap();
    let both = bind(&stencil.create_view(&Default::default()));
    assert!(matches!(both, Err(GpuError::Validation { .. })), "{both:?}");
    let msaa = depth_buffer(wgpu::TextureFormat::Depth32Float, 4);
    let r = bind(&msaa.create_view(&Default::default()));
    assert!(matches!(r, Err(GpuError::Validation { .. })), "{r:?}");
}
