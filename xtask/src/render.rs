//! `cargo xtask render`: one scene, one backend, every image and number of the frame.

use std::path::PathBuf;

use anyhow::{bail, Result};
use clap::{Args, ValueEnum};
use glam::Vec3;
use serde_json::json;

use ssro_core::shading::tonemap;
use ssro_core::{GBuffer, SsroConstants};
use ssro_cpu::SceneBvh;

use crate::common::{bar, timed, OutDir, SceneArgs};

/// Which backend renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Backend {
    /// The rayon CPU backend.
    Cpu,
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

pub fn run(args: &RenderArgs) -> Result<()> {
    let l = args.scene.load()?;
    let constants = SsroConstants::new(&l.params, &l.camera.projection())?;
    if args.backend != Backend::Cpu {
        bail!("backend {:?} is not available", args.backend);
    }
    let out = OutDir::create(&args.out)?;
    let (w, h) = (l.camera.width, l.camera.height);
    eprintln!(
        "{}: {} triangles, {w}x{h}, step {} px, radius {}",
        args.scene.scene,
        l.scene.triangle_count(),
        l.params.step_px,
        l.params.radius
    );

    let (bvh, t_bvh) = timed(|| SceneBvh::build(&l.scene));
    let bvh = bvh?;
    let pb = bar(h as u64, "G-buffer");
    let (g, t_gbuffer) = timed(|| ssro_cpu::render_gbuffer(&bvh, &l.camera, Some(&|n| pb.inc(n))));
    pb.finish();
    let g = g?;
    let (vis, t_ssro) = timed(|| ssro_cpu::ssro_pass(&g, &constants));
    let vis = vis?;
    let sh = l.env.irradiance_sh9();
    let dark = Vec3::from_array(l.params.dark);
    let (color, t_composite) =
        timed(|| ssro_cpu::composite(&g, &vis, &l.scene.materials, &l.camera, &l.env, &sh, dark));
    let color = color?;

    let reference = if args.reference {
        let pb = bar(h as u64, "reference");
        let (r, t) = timed(|| {
            ssro_cpu::reference_visibility(
                &bvh,
                &g,
                &l.camera,
                l.params.radius,
                Some(&|n| pb.inc(n)),
            )
        });
        pb.finish();
        Some((r?, t))
    } else {
        None
    };

    let rgb: Vec<u8> = color.iter().flat_map(|c| tonemap(*c, l.exposure)).collect();
    out.png_rgb("color.png", w, h, rgb)?;
    out.png_gray("visibility.png", w, h, vis.data.clone())?;
    out.png_gray("depth.png", w, h, depth_png(&g))?;
    out.png_rgb("normal.png", w, h, normal_png(&g))?;
    out.write("depth.exr", |p| Ok(g.write_depth_exr(p)?))?;
    out.write("normal.exr", |p| Ok(g.write_normal_exr(p)?))?;

    let counts = vis.counts();
    let mut report = json!({
        "scene": args.scene.scene,
        "environment": args.scene.env,
        "backend": "cpu",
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
        "timings_ms": {
            "bvh_build": t_bvh,
            "gbuffer": t_gbuffer,
            "ssro": t_ssro,
            "composite": t_composite,
        },
    });
    let mut summary = format!(
        "surface {} px: visible {}, occluded {} ({:.1}%); ssro {:.1} ms",
        counts.surface,
        counts.visible,
        counts.occluded,
        100.0 * counts.occluded as f64 / counts.surface.max(1) as f64,
        t_ssro
    );
    if let Some((r, t)) = &reference {
        out.png_gray("reference_visibility.png", w, h, r.data.clone())?;
        let a = vis.agreement(r)?;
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
