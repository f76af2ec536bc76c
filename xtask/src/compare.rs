//! `cargo xtask compare`: both backends and the reference on one scene, with the images
//! and numbers that show where they differ.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use image::{Rgb, RgbImage};
use serde_json::json;
use ssro_conformance::diff::{diff, heatmap, DiffOptions};
use ssro_core::ssro::{Visibility, VisibilityMap};
use ssro_core::SsroConstants;
use ssro_cpu::SceneBvh;

use crate::common::{timed, OutDir, SceneArgs};
use crate::render::{render_frame, rgb8, trace_reference, Backend};

/// Flags of `compare`.
#[derive(Args, Clone, Debug)]
pub struct CompareArgs {
    #[command(flatten)]
    pub scene: SceneArgs,
    /// Output directory.
    #[arg(long, default_value = "out/compare")]
    pub out: PathBuf,
}

/// Per-channel tolerance (of 255) under which two colour pixels count as equal.
pub const COLOR_TOLERANCE: u8 = 3;

/// Red where SSRO occludes and the reference does not, blue the other way; agreeing
/// pixels in dim grey (brighter where visible), no surface black.
pub fn error_map(ssro: &VisibilityMap, reference: &VisibilityMap) -> RgbImage {
    let (v, o) = (Visibility::Visible.code(), Visibility::Occluded.code());
    RgbImage::from_fn(ssro.width, ssro.height, |x, y| {
        let i = (y * ssro.width + x) as usize;
        match (ssro.data[i], reference.data[i]) {
            (a, b) if a == o && b == v => Rgb([230, 30, 30]),
            (a, b) if a == v && b == o => Rgb([40, 90, 255]),
            (a, _) if a == v => Rgb([110, 110, 110]),
            (a, _) if a == o => Rgb([45, 45, 45]),
            _ => Rgb([0, 0, 0]),
        }
    })
}

fn fraction(n: u64, d: u64) -> f64 {
    n as f64 / d.max(1) as f64
}

pub fn run(args: &CompareArgs) -> Result<()> {
    let l = args.scene.load()?;
    let constants = SsroConstants::new(&l.params, &l.camera.projection())?;
    let (w, h) = (l.camera.width, l.camera.height);
    // As `render`: the directory first, and the metrics, written last, gone until then.
    let out = OutDir::create(&args.out)?;
    out.remove_stale("metrics.json")?;
    let (bvh, _) = timed(|| SceneBvh::build(&l.scene));
    let bvh = bvh?;
    let cpu = render_frame(Backend::Cpu, &l, &constants, &bvh)?;
    let gpu = render_frame(Backend::Gpu, &l, &constants, &bvh)?;
    let (reference, t_ref) = trace_reference(&l, &bvh, &cpu.gbuffer)?;

    let (cpu_rgb, gpu_rgb) = (rgb8(&cpu.color, l.exposure), rgb8(&gpu.color, l.exposure));
    for (name, f, rgb) in [("cpu", &cpu, &cpu_rgb), ("gpu", &gpu, &gpu_rgb)] {
        out.png_rgb(&format!("{name}/color.png"), w, h, rgb.clone())?;
        out.png_gray(
            &format!("{name}/visibility.png"),
            w,
            h,
            f.visibility.data.clone(),
        )?;
    }
    out.png_gray("reference_visibility.png", w, h, reference.data.clone())?;
    let cpu_img = RgbImage::from_raw(w, h, cpu_rgb).expect("size");
    let gpu_img = RgbImage::from_raw(w, h, gpu_rgb).expect("size");
    // The heat map of colour differences; visibility mismatches show in magenta on top.
    let mut heat = heatmap(&cpu_img, &gpu_img, COLOR_TOLERANCE);
    let vis_mismatch = cpu.visibility.agreement(&gpu.visibility)?;
    for (i, (a, b)) in cpu
        .visibility
        .data
        .iter()
        .zip(&gpu.visibility.data)
        .enumerate()
    {
        // Visibility mismatches as magenta 5x5 squares on top, so that even a handful
        // shows at full-image zoom.
        if a != b {
            let (x, y) = (i as u32 % w, i as u32 / w);
            for yy in y.saturating_sub(2)..=(y + 2).min(h - 1) {
                for xx in x.saturating_sub(2)..=(x + 2).min(w - 1) {
                    heat.put_pixel(xx, yy, Rgb([255, 0, 255]));
                }
            }
        }
    }
    out.write("diff_cpu_gpu.png", |p| {
        Ok(heat.save_with_format(p, image::ImageFormat::Png)?)
    })?;
    let err = error_map(&cpu.visibility, &reference);
    out.write("error_vs_reference.png", |p| {
        Ok(err.save_with_format(p, image::ImageFormat::Png)?)
    })?;
    let gpu_err = error_map(&gpu.visibility, &reference);
    out.write("gpu/error_vs_reference.png", |p| {
        Ok(gpu_err.save_with_format(p, image::ImageFormat::Png)?)
    })?;

    let color = diff(
        "cpu-gpu colour",
        &cpu_img,
        &gpu_img,
        DiffOptions {
            tolerance: COLOR_TOLERANCE,
            budget: 5e-3,
        },
    )?;
    let a_cpu = cpu.visibility.agreement(&reference)?;
    let a_gpu = gpu.visibility.agreement(&reference)?;
    let coverage = cpu
        .gbuffer
        .depth
        .iter()
        .zip(&gpu.gbuffer.depth)
        .filter(|(a, b)| (**a > 0.0) != (**b > 0.0))
        .count();
    let metrics = json!({
        "scene": args.scene.scene,
        "width": w,
        "height": h,
        "params": l.params,
        "adapter": gpu.adapter,
        "surface_pixels": a_cpu.surface,
        "cpu_gpu_visibility_mismatch": 1.0 - vis_mismatch.fraction(),
        "cpu_gpu_coverage_mismatch": fraction(coverage as u64, (w * h) as u64),
        "cpu_gpu_color_mismatch": color.fraction,
        "cpu_gpu_color_max_channel_diff": color.max_channel_diff,
        "color_tolerance": COLOR_TOLERANCE,
        "agreement_cpu_vs_reference": a_cpu.fraction(),
        "agreement_gpu_vs_reference": a_gpu.fraction(),
        "false_occluded": fraction(a_cpu.false_occluded, a_cpu.surface),
        "false_visible": fraction(a_cpu.false_visible, a_cpu.surface),
        "gpu_false_occluded": fraction(a_gpu.false_occluded, a_gpu.surface),
        "gpu_false_visible": fraction(a_gpu.false_visible, a_gpu.surface),
        "timings_ms": { "cpu": cpu.timings, "gpu": gpu.timings, "reference": t_ref },
    });
    out.json("metrics.json", &metrics)?;
    println!("{}", serde_json::to_string_pretty(&metrics)?);
    eprintln!("wrote {}", args.out.display());
    Ok(())
}
