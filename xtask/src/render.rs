//! `cargo xtask render`: one scene, one backend, every image and number of the frame.

use std::path::PathBuf;

use anyhow::Result;
use clap::{Args, ValueEnum};
use glam::Vec3;
use serde_json::json;

use ssro_core::shading::tonemap;
use ssro_core::ssro::VisibilityMap;
use ssro_core::{GBuffer, SsroConstants};
use ssro_cpu::SceneBvh;

use crate::common::{bar, timed, Loaded, OutDir, SceneArgs};

/// Which backend renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The rayon CPU backend (G-buffer by primary rays).
    Cpu,
    /// The wgpu backend (G-buffer by rasterization) on the adapter `WGPU_BACKEND` and
    /// `WGPU_ADAPTER_NAME` select.
    Gpu,
}

/// Flags of `render`.
#[derive(Args, Clone, Debug)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// The backend to render with.
    #[arg(long, value_enum, default_value = "cpu")]
    pub backend: Backend,
    /// Also trace the ray-traced reference visibility.
    #[arg(long)]
    pub reference: bool,
    /// Output directory.
    #[arg(long, default_value = "out")]
    pub out: PathBuf,
}

/// Depth for inspection: near surfaces bright, far dark, no surface black.
pub fn depth_png(g: &GBuffer) -> Vec<u8> {
    let (mut lo, mut hi) = (f32::MAX, 0.0f32);
    for &z in g.depth.iter().filter(|&&z| z > 0.0) {
        lo = lo.min(z);
        hi = hi.max(z);
    }
    let span = (hi - lo).max(1e-12);
    g.depth
        .iter()
        .map(|&z| {
            if z > 0.0 {
                (255.0 - 235.0 * (z - lo) / span) as u8
            } else {
                0
            }
        })
        .collect()
}

/// View-space normal mapped to RGB as `n * 0.5 + 0.5`.
pub fn normal_png(g: &GBuffer) -> Vec<u8> {
    g.normal
        .iter()
        .flat_map(|n| {
            (*n * 0.5 + Vec3::splat(0.5))
                .to_array()
                .map(|c| (c * 255.0 + 0.5) as u8)
        })
        .collect()
}

/// One backend's frame.
pub struct Rendered {
    pub gbuffer: GBuffer,
    pub visibility: VisibilityMap,
    /// Linear RGB.
    pub color: Vec<Vec3>,
    /// Wall time of each stage in ms (GPU stages fenced: submit and wait).
    pub timings: serde_json::Value,
    /// The adapter, for the GPU.
    pub adapter: Option<String>,
}

/// Renders G-buffer, SSRO and composite with `backend`.
pub fn render_frame(
    backend: Backend,
    l: &Loaded,
    constants: &SsroConstants,
    bvh: &SceneBvh,
) -> Result<Rendered> {
    let h = l.camera.height;
    match backend {
        Backend::Cpu => {
            let pb = bar(h as u64, "G-buffer");
            let (g, t_gbuffer) = timed(|| {
                ssro_cpu::render_gbuffer_layers(
                    bvh,
                    &l.camera,
                    l.params.second_layer,
                    Some(&|n| pb.inc(n)),
                )
            });
            pb.finish();
            let g = g?;
            let (vis, t_ssro) = timed(|| ssro_cpu::ssro_pass(&g, constants));
            let vis = vis?;
            let sh = l.env.irradiance_sh9();
            let dark = Vec3::from_array(l.params.dark);
            let (color, t_composite) = timed(|| {
                ssro_cpu::composite(&g, &vis, &l.scene.materials, &l.camera, &l.env, &sh, dark)
            });
            Ok(Rendered {
                gbuffer: g,
                visibility: vis,
                color: color?,
                timings: json!({ "gbuffer": t_gbuffer, "ssro": t_ssro, "composite": t_composite }),
                adapter: None,
            })
        }
        Backend::Gpu => {
            let (ctx, t_device) = timed(ssro_gpu::GpuContext::new);
            let ctx = ctx?;
            eprintln!("GPU adapter: {}", ctx.adapter_name());
            let (r, t_setup) = timed(|| ssro_gpu::Renderer::new(&ctx, &l.scene, &l.env));
            let r = r?;
            let f = r.render(&ctx, &l.camera, constants)?;
            Ok(Rendered {
                gbuffer: f.gbuffer,
                visibility: f.visibility,
                color: f.color,
                timings: json!({
                    "device": t_device,
                    "upload_and_pipelines": t_setup,
                    "gbuffer": f.timings.gbuffer,
                    "ssro": f.timings.ssro,
                    "composite": f.timings.composite,
                }),
                adapter: Some(ctx.adapter_name()),
            })
        }
    }
}

/// Traces the reference for a frame's G-buffer, with a progress bar.
pub fn trace_reference(l: &Loaded, bvh: &SceneBvh, g: &GBuffer) -> Result<(VisibilityMap, f64)> {
    let pb = bar(l.camera.height as u64, "reference");
    let (r, t) = timed(|| {
        ssro_cpu::reference_visibility(bvh, g, &l.camera, l.params.radius, Some(&|n| pb.inc(n)))
    });
    pb.finish();
    Ok((r?, t))
}

/// Tone-maps linear RGB to 8-bit sRGB bytes.
pub fn rgb8(color: &[Vec3], exposure: f32) -> Vec<u8> {
    color.iter().flat_map(|c| tonemap(*c, exposure)).collect()
}

pub fn run(args: &RenderArgs) -> Result<()> {
    let l = args.scene.load()?;
    let constants = SsroConstants::new(&l.params, &l.camera.projection())?;
    let (w, h) = (l.camera.width, l.camera.height);
    // Made before the work, so that an unwritable directory fails at once. The report
    // goes last: without it the directory holds an unfinished run.
    let out = OutDir::create(&args.out)?;
    out.remove_stale("render.json")?;
    if !args.reference {
        out.remove_stale("reference_visibility.png")?;
    }
    eprintln!(
        "{}: {} triangles, {w}x{h}, step {} px, radius {}",
        args.scene.scene,
        l.scene.triangle_count(),
        l.params.step_px,
        l.params.radius
    );
    // The BVH serves the CPU G-buffer and the reference; the GPU frame needs it only
    // for the reference.
    let (bvh, t_bvh) = timed(|| SceneBvh::build(&l.scene));
    let bvh = bvh?;
    let f = render_frame(args.backend, &l, &constants, &bvh)?;
    let reference = if args.reference {
        Some(trace_reference(&l, &bvh, &f.gbuffer)?)
    } else {
        None
    };

    let g = &f.gbuffer;
    out.png_rgb("color.png", w, h, rgb8(&f.color, l.exposure))?;
    out.png_gray("visibility.png", w, h, f.visibility.data.clone())?;
    out.png_gray("depth.png", w, h, depth_png(g))?;
    out.png_rgb("normal.png", w, h, normal_png(g))?;
    out.write("depth.exr", |p| Ok(g.write_depth_exr(p)?))?;
    out.write("normal.exr", |p| Ok(g.write_normal_exr(p)?))?;

    let counts = f.visibility.counts();
    let mut timings = f.timings.clone();
    timings["bvh_build"] = json!(t_bvh);
    let mut report = json!({
        "scene": args.scene.scene,
        "environment": args.scene.env,
        "backend": args.backend,
        "adapter": f.adapter,
        "width": w,
        "height": h,
        "triangles": l.scene.triangle_count(),
        "camera": {
            "eye": l.camera.eye.to_array(),
            "target": l.camera.target.to_array(),
            "fov_y_deg": l.camera.fov_y_deg,
            "near": l.camera.near,
            "far": l.camera.far,
        },
        "params": l.params,
        "exposure": l.exposure,
        "counts": counts,
        "timings_ms": timings,
    });
    let mut summary = format!(
        "surface {} px: visible {}, occluded {} ({:.1}%); ssro {:.1} ms",
        counts.surface,
        counts.visible,
        counts.occluded,
        100.0 * counts.occluded as f64 / counts.surface.max(1) as f64,
        f.timings["ssro"].as_f64().unwrap_or(0.0)
    );
    if let Some((r, t)) = &reference {
        out.png_gray("reference_visibility.png", w, h, r.data.clone())?;
        let a = f.visibility.agreement(r)?;
        let rc = r.counts();
        report["reference"] = json!({
            "counts": rc,
            "agreement": a.fraction(),
            "false_occluded": a.false_occluded as f64 / a.surface.max(1) as f64,
            "false_visible": a.false_visible as f64 / a.surface.max(1) as f64,
        });
        report["timings_ms"]["reference"] = json!(t);
        summary += &format!(
            "; reference occluded {} ({:.1}%), agreement {:.2}%, reference {:.1} ms",
            rc.occluded,
            100.0 * rc.occluded as f64 / rc.surface.max(1) as f64,
            100.0 * a.fraction(),
            t
        );
    }
    out.json("render.json", &report)?;
    eprintln!("{summary}");
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
