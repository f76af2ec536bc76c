//! `cargo xtask report`: how close SSRO gets to ray tracing, the paper's method against
//! the variants that beat it, on both backends, as one HTML page with its images.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use clap::Args;
use glam::Vec3;
use image::RgbImage;
use serde::Serialize;
use serde_json::json;
use ssro_conformance::cases::{case, Case, Prepared};
use ssro_conformance::run::{accuracy, Accuracy};
use ssro_core::ssro::{DenoiseParams, Visibility, VisibilityMap, GRADED_NO_SURFACE};
use ssro_core::{EdgePolicy, GBuffer, SsroConstants, SsroParams};
use ssro_cpu::SceneBvh;

use crate::chart::{Chart, Series, COLORS};
use crate::common::{bar, OutDir};
use crate::compare::error_map;

/// Flags of `report`.
#[derive(Args, Clone, Debug)]
pub struct ReportArgs {
    /// Output directory (the page is `index.html` inside it).
    #[arg(long, default_value = "out/report")]
    pub out: PathBuf,
    /// Image width of every case.
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    /// Image height of every case.
    #[arg(long, default_value_t = 512)]
    pub height: u32,
}

/// One way of running SSRO.
#[derive(Clone, Debug, Serialize)]
struct Variant {
    name: &'static str,
    what: &'static str,
    thickness_per_depth: f32,
    edge: EdgePolicy,
    jitter: bool,
    denoise: bool,
    second_layer: bool,
}

/// The variants, paper first. The thickness is 10% of the sample's depth: scale-free, so
/// one setting serves every scene (the report's thickness sweep shows the alternatives).
/// "best" is one combination for every case, chosen from these measurements.
fn variants() -> Vec<Variant> {
    let v = |name, what, t: f32, edge, jitter, denoise| Variant {
        name,
        what,
        thickness_per_depth: t,
        edge,
        jitter,
        denoise,
        second_layer: false,
    };
    vec![
        v("paper", "the paper's method: infinitely thick height field, plain start, visible at the image edge", 0.0, EdgePolicy::Visible, false, false),
        v("thickness", "each depth sample a slab 10% of its depth thick", 0.1, EdgePolicy::Visible, false, false),
        v("edge-fade", "rays leaving the image with over half their radius ahead count as occluded", 0.0, EdgePolicy::Fade, false, false),
        v("edge-clamp", "beyond the image the border texel's depth goes on", 0.0, EdgePolicy::Clamp, false, false),
        Variant { second_layer: true, ..v("layer2+clamp", "second layer and clamp-to-border", 0.0, EdgePolicy::Clamp, false, false) },
        v("jitter+denoise", "hashed start offset, then the edge-aware 5x5 filter (graded; binary at 0.5)", 0.0, EdgePolicy::Visible, true, true),
        v("thickness+denoise", "thickness with jitter and the filter", 0.1, EdgePolicy::Visible, true, true),
        Variant { second_layer: true, ..v("layer2", "the second depth layer (depth peeling) as the back of every sample", 0.0, EdgePolicy::Visible, false, false) },
        Variant { second_layer: true, ..v("thickness+layer2", "thickness and the second layer, the nearer back wins", 0.1, EdgePolicy::Visible, false, false) },
        Variant { second_layer: true, ..v("best", "the second depth layer alone: the best single combination measured here", 0.0, EdgePolicy::Visible, false, false) },
    ]
}

fn report_cases() -> Vec<Case> {
    let mut v = vec![
        case("nave").expect("built in"),
        case("knot").expect("built in"),
        case("boxes").expect("built in"),
    ];
    if ssro_core::shared_testdata_dir().is_some() {
        let dragon = case("dragon").expect("known");
        v.push(dragon.clone());
        v.push(Case {
            name: "dragon-front",
            view: Some(([0.0, 5.0, 17.0], [0.0, 4.8, 0.0], 45.0)),
            ..dragon
        });
        v.push(case("cathedral-nave").expect("known"));
        v.push(case("cathedral-rose").expect("known"));
        v.push(case("bunny").expect("known"));
    } else {
        eprintln!("note: shared test data not found: built-in cases only");
    }
    v
}

fn params_of(base: &SsroParams, v: &Variant) -> SsroParams {
    SsroParams {
        thickness: if v.thickness_per_depth > 0.0 {
            0.0
        } else {
            f32::INFINITY
        },
        thickness_per_depth: v.thickness_per_depth,
        edge: v.edge,
        jitter: v.jitter,
        second_layer: v.second_layer,
        ..*base
    }
}

/// What one variant gives on one backend.
#[derive(Clone, Debug, Serialize)]
struct Outcome {
    accuracy: Accuracy,
    /// Mean absolute error of the (graded or binary) visibility against the reference.
    mae: f64,
    ms: f64,
}

fn graded_of(vis: &VisibilityMap) -> Vec<f32> {
    vis.data
        .iter()
        .map(|&c| match Visibility::from_code(c) {
            Some(Visibility::Visible) => 1.0,
            Some(Visibility::Occluded) => 0.0,
            _ => GRADED_NO_SURFACE,
        })
        .collect()
}

fn binary_of(graded: &[f32], w: u32, h: u32) -> VisibilityMap {
    VisibilityMap {
        width: w,
        height: h,
        data: graded
            .iter()
            .map(|&g| {
                if g < 0.0 {
                    Visibility::NoSurface
                } else if g >= 0.5 {
                    Visibility::Visible
                } else {
                    Visibility::Occluded
                }
                .code()
            })
            .collect(),
    }
}

fn mae(graded: &[f32], reference: &VisibilityMap) -> f64 {
    let (mut s, mut n) = (0.0f64, 0u64);
    for (g, &r) in graded.iter().zip(&reference.data) {
        let want = match Visibility::from_code(r) {
            Some(Visibility::Visible) => 1.0,
            Some(Visibility::Occluded) => 0.0,
            _ => continue,
        };
        if *g < 0.0 {
            continue;
        }
        s += (*g as f64 - want).abs();
        n += 1;
    }
    s / n.max(1) as f64
}

fn run_cpu(g: &GBuffer, k: &SsroConstants, v: &Variant) -> Result<(Vec<f32>, f64)> {
    let t = Instant::now();
    let vis = ssro_cpu::ssro_pass(g, k)?;
    let graded = if v.denoise {
        ssro_cpu::denoise(g, &vis, &DenoiseParams::default())?
    } else {
        graded_of(&vis)
    };
    Ok((graded, t.elapsed().as_secs_f64() * 1e3))
}

fn run_gpu(gpu: &Gpu, g: &GBuffer, k: &SsroConstants, v: &Variant) -> Result<(Vec<f32>, f64)> {
    let t = Instant::now();
    let vis = ssro_gpu::ssro_on_gbuffer(&gpu.ctx, &gpu.ssro, g, k)?;
    let graded = if v.denoise {
        ssro_gpu::denoise_on_gbuffer(&gpu.ctx, &gpu.denoise, g, &vis, &DenoiseParams::default())?
    } else {
        graded_of(&vis)
    };
    Ok((graded, t.elapsed().as_secs_f64() * 1e3))
}

struct Gpu {
    ctx: ssro_gpu::GpuContext,
    ssro: ssro_gpu::SsroPass,
    denoise: ssro_gpu::DenoisePass,
}

fn outcome(graded: &[f32], reference: &VisibilityMap, ms: f64, w: u32, h: u32) -> Result<Outcome> {
    Ok(Outcome {
        accuracy: accuracy(&binary_of(graded, w, h), reference)?,
        mae: mae(graded, reference),
        ms,
    })
}

/// A grey image of graded visibility (no surface mid-grey).
fn graded_png(graded: &[f32], w: u32, h: u32) -> RgbImage {
    RgbImage::from_fn(w, h, |x, y| {
        let g = graded[(y * w + x) as usize];
        let v = if g < 0.0 {
            128
        } else {
            (g * 255.0).round() as u8
        };
        image::Rgb([v, v, v])
    })
}

fn rgb(color: &[Vec3], w: u32, h: u32) -> RgbImage {
    RgbImage::from_raw(w, h, crate::render::rgb8(color, 1.0)).expect("size")
}

pub fn run(args: &ReportArgs) -> Result<()> {
    let (w, h) = (args.width, args.height);
    let out = OutDir::create(&args.out)?;
    let gpu = match ssro_gpu::GpuContext::new() {
        Ok(ctx) => Some(Gpu {
            ssro: ssro_gpu::SsroPass::new(&ctx.device)?,
            denoise: ssro_gpu::DenoisePass::new(&ctx.device)?,
            ctx,
        }),
        Err(e) => {
            eprintln!("!!!! no GPU adapter, GPU columns stay empty: {e}");
            None
        }
    };
    let adapter = gpu.as_ref().map(|g| g.ctx.adapter_name());
    let cases = report_cases();
    let vars = variants();
    let pb = bar((cases.len() * (vars.len() + 1)) as u64, "report");
    let mut rows = vec![];
    let mut sweeps = vec![];
    for c in &cases {
        let p: Prepared = c.prepare(w, h)?;
        let bvh = SceneBvh::build(&p.scene)?;
        let g = ssro_cpu::render_gbuffer_layers(&bvh, &p.camera, true, None)?;
        let t = Instant::now();
        let reference = ssro_cpu::reference_visibility(&bvh, &g, &p.camera, p.params.radius, None)?;
        let reference_ms = t.elapsed().as_secs_f64() * 1e3;
        pb.inc(1);
        let mut per_variant = vec![];
        let mut images: Vec<(String, Vec<f32>)> = vec![];
        for v in &vars {
            let params = params_of(&p.params, v);
            let k = SsroConstants::new(&params, &p.camera.projection())?;
            // Median of three CPU runs: the time is part of the target.
            let mut runs = vec![];
            let mut graded = vec![];
            for _ in 0..3 {
                let (gr, ms) = run_cpu(&g, &k, v)?;
                runs.push(ms);
                graded = gr;
            }
            runs.sort_by(f64::total_cmp);
            let cpu = outcome(&graded, &reference, runs[1], w, h)?;
            let gpu_o = match &gpu {
                Some(gp) => {
                    let (gg, ms) = run_gpu(gp, &g, &k, v)?;
                    Some(outcome(&gg, &reference, ms, w, h)?)
                }
                None => None,
            };
            if v.name == "paper" || v.name == "best" {
                images.push((v.name.to_owned(), graded.clone()));
            }
            per_variant.push(json!({ "variant": v.name, "cpu": cpu, "gpu": gpu_o }));
            pb.inc(1);
        }
        // Images: colour with SSRO (best) and with the reference, visibilities, errors.
        let dir = format!("{}/", c.name);
        let sh = p.env.irradiance_sh9();
        let best = binary_of(&images[1].1, w, h);
        let paper = binary_of(&images[0].1, w, h);
        let col = |vis: &VisibilityMap| {
            ssro_cpu::composite(
                &g,
                vis,
                &p.scene.materials,
                &p.camera,
                &p.env,
                &sh,
                Vec3::ZERO,
            )
        };
        let files = [
            ("color_ssro.png", rgb(&col(&best)?, w, h)),
            ("color_reference.png", rgb(&col(&reference)?, w, h)),
            ("visibility_paper.png", graded_png(&images[0].1, w, h)),
            ("visibility_best.png", graded_png(&images[1].1, w, h)),
            (
                "visibility_reference.png",
                graded_png(&graded_of(&reference), w, h),
            ),
            ("error_paper.png", error_map(&paper, &reference)),
            ("error_best.png", error_map(&best, &reference)),
        ];
        for (name, img) in &files {
            out.write(&format!("{dir}{name}"), |path| {
                Ok(img.save_with_format(path, image::ImageFormat::Png)?)
            })?;
        }
        // The thickness sweep behind the choice of 10%.
        let mut thick = vec![];
        for t in [0.02f32, 0.05, 0.1, 0.2, 0.5] {
            let v = Variant {
                thickness_per_depth: t,
                ..vars[1].clone()
            };
            let k = SsroConstants::new(&params_of(&p.params, &v), &p.camera.projection())?;
            let (gr, ms) = run_cpu(&g, &k, &v)?;
            thick.push(json!({ "thickness_per_depth": t, "agreement": outcome(&gr, &reference, ms, w, h)?.accuracy.agreement }));
        }
        // Sweeps on the paper's method: step, then radius.
        if ["dragon", "cathedral-nave", "nave", "knot"].contains(&c.name)
            && (c.name.starts_with("dragon")
                || c.name.starts_with("cathedral")
                || ssro_core::shared_testdata_dir().is_none())
        {
            let mut steps = vec![];
            for step in [1.0f32, 2.0, 4.0, 8.0, 12.0, 16.0] {
                let k = SsroConstants::new(
                    &SsroParams {
                        step_px: step,
                        ..p.params
                    },
                    &p.camera.projection(),
                )?;
                let (gr, ms) = run_cpu(&g, &k, &vars[0])?;
                steps.push(json!({ "step": step, "agreement": outcome(&gr, &reference, ms, w, h)?.accuracy.agreement, "cpu_ms": ms }));
            }
            let mut radii = vec![];
            for scale in [0.25f32, 0.5, 1.0, 2.0, 4.0] {
                let r = p.params.radius * scale;
                let k = SsroConstants::new(
                    &SsroParams {
                        radius: r,
                        ..p.params
                    },
                    &p.camera.projection(),
                )?;
                let reference_r = ssro_cpu::reference_visibility(&bvh, &g, &p.camera, r, None)?;
                let (gr, ms) = run_cpu(&g, &k, &vars[0])?;
                radii.push(json!({ "radius": r, "agreement": outcome(&gr, &reference_r, ms, w, h)?.accuracy.agreement, "cpu_ms": ms }));
            }
            sweeps.push(json!({ "case": c.name, "steps": steps, "radii": radii }));
        }
        rows.push(json!({
            "case": c.name,
            "scene": c.scene,
            "step_px": p.params.step_px,
            "radius": p.params.radius,
            "reference_ms": reference_ms,
            "variants": per_variant,
            "thickness_sweep": thick,
        }));
    }
    pb.finish();

    // Charts: agreement against step (time dashed, right axis), and against radius.
    let mut step_chart = Chart {
        title: "PAPER'S METHOD: AGREEMENT VS STEP".into(),
        x_label: "sample step (px)".into(),
        y_label: "agreement %".into(),
        log_x: true,
        log_y: false,
        series: vec![],
        series_right: vec![],
        y_right_label: "CPU ms".into(),
    };
    let mut radius_chart = Chart {
        title: "PAPER'S METHOD: AGREEMENT VS RADIUS".into(),
        x_label: "radius / case radius".into(),
        y_label: "agreement %".into(),
        log_x: true,
        log_y: false,
        series: vec![],
        series_right: vec![],
        y_right_label: String::new(),
    };
    for (k, s) in sweeps.iter().enumerate() {
        let name = s["case"].as_str().unwrap_or("?").to_uppercase();
        let pts = |key: &str, x: &str, y: &str, scale: f64| -> Vec<(f64, f64)> {
            s[key]
                .as_array()
                .into_iter()
                .flatten()
                .map(|e| {
                    (
                        e[x].as_f64().unwrap_or(f64::NAN),
                        e[y].as_f64().unwrap_or(f64::NAN) * scale,
                    )
                })
                .collect()
        };
        step_chart.series.push(Series {
            name: name.clone(),
            color: COLORS[k % 5],
            points: pts("steps", "step", "agreement", 100.0),
        });
        step_chart.series_right.push(Series {
            name: format!("{name} MS"),
            color: COLORS[k % 5],
            points: pts("steps", "step", "cpu_ms", 1.0),
        });
        let r0 = s["radii"][2]["radius"].as_f64().unwrap_or(1.0);
        radius_chart.series.push(Series {
            name,
            color: COLORS[k % 5],
            points: pts("radii", "radius", "agreement", 100.0)
                .into_iter()
                .map(|(x, y)| (x / r0, y))
                .collect(),
        });
    }
    for (name, chart) in [
        ("sweep_step.png", &step_chart),
        ("sweep_radius.png", &radius_chart),
    ] {
        let img = chart.render();
        out.write(name, |p| {
            Ok(img.save_with_format(p, image::ImageFormat::Png)?)
        })?;
    }

    // The summary: paper vs best per case, and whether the target holds.
    let mut summary = vec![];
    for r in &rows {
        let find = |n: &str| {
            r["variants"]
                .as_array()
                .and_then(|a| a.iter().find(|v| v["variant"] == n))
                .cloned()
                .unwrap_or_default()
        };
        let (paper, best) = (find("paper"), find("best"));
        let err = |v: &serde_json::Value, b: &str| {
            1.0 - v[b]["accuracy"]["agreement"].as_f64().unwrap_or(0.0)
        };
        let ms = |v: &serde_json::Value| v["cpu"]["ms"].as_f64().unwrap_or(0.0);
        let pass = err(&best, "cpu") <= 0.5 * err(&paper, "cpu") && ms(&best) <= 2.0 * ms(&paper);
        summary.push(json!({
            "case": r["case"],
            "paper_error": err(&paper, "cpu"),
            "best_error": err(&best, "cpu"),
            "paper_gpu_error": paper["gpu"].is_object().then(|| err(&paper, "gpu")),
            "best_gpu_error": best["gpu"].is_object().then(|| err(&best, "gpu")),
            "paper_cpu_ms": ms(&paper),
            "best_cpu_ms": ms(&best),
            "best_mae": best["cpu"]["mae"],
            "target_met": pass,
        }));
    }
    let report = json!({ "width": w, "height": h, "gpu_adapter": adapter, "variants": vars, "summary": summary, "cases": rows, "sweeps": sweeps });
    out.json("report.json", &report)?;
    let html = html(&report);
    out.write("index.html", |p| Ok(std::fs::write(p, html)?))?;
    println!("{}", markdown_summary(&report));
    eprintln!("wrote {}", args.out.join("index.html").display());
    Ok(())
}

fn pct(v: &serde_json::Value) -> String {
    v.as_f64()
        .map_or("-".into(), |x| format!("{:.2}%", 100.0 * x))
}

fn markdown_summary(r: &serde_json::Value) -> String {
    let mut s = String::from("| case | paper error (CPU) | best error (CPU) | paper error (GPU) | best error (GPU) | best MAE | paper ms | best ms | target |\n|---|---|---|---|---|---|---|---|---|\n");
    for row in r["summary"].as_array().into_iter().flatten() {
        s += &format!(
            "| {} | {} | {} | {} | {} | {:.4} | {:.1} | {:.1} | {} |\n",
            row["case"].as_str().unwrap_or(""),
            pct(&row["paper_error"]),
            pct(&row["best_error"]),
            pct(&row["paper_gpu_error"]),
            pct(&row["best_gpu_error"]),
            row["best_mae"].as_f64().unwrap_or(f64::NAN),
            row["paper_cpu_ms"].as_f64().unwrap_or(0.0),
            row["best_cpu_ms"].as_f64().unwrap_or(0.0),
            if row["target_met"].as_bool() == Some(true) {
                "met"
            } else {
                "NOT met"
            }
        );
    }
    s
}

fn html(r: &serde_json::Value) -> String {
    let esc = |s: &str| s.replace('&', "&amp;").replace('<', "&lt;");
    let mut body = String::new();
    body += "<h1>SSRO against ray-traced reflection occlusion</h1>";
    body += &format!(
        "<p>{}x{} per case. GPU: {}. Error = 1 - agreement on surface pixels. Target: best variant at most half the paper's error at no more than twice its CPU time.</p>",
        r["width"], r["height"],
        esc(r["gpu_adapter"].as_str().unwrap_or("none"))
    );
    body += "<h2>Summary</h2><table><tr><th>case</th><th>paper error CPU</th><th>best error CPU</th><th>paper error GPU</th><th>best error GPU</th><th>best MAE</th><th>paper ms</th><th>best ms</th><th>target</th></tr>";
    for row in r["summary"].as_array().into_iter().flatten() {
        let met = row["target_met"].as_bool() == Some(true);
        body += &format!(
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.4}</td><td>{:.1}</td><td>{:.1}</td><td class=\"{}\">{}</td></tr>",
            esc(row["case"].as_str().unwrap_or("")),
            pct(&row["paper_error"]), pct(&row["best_error"]), pct(&row["paper_gpu_error"]), pct(&row["best_gpu_error"]),
            row["best_mae"].as_f64().unwrap_or(f64::NAN),
            row["paper_cpu_ms"].as_f64().unwrap_or(0.0), row["best_cpu_ms"].as_f64().unwrap_or(0.0),
            if met { "ok" } else { "bad" }, if met { "met" } else { "not met" }
        );
    }
    body += "</table><h2>Variants</h2><ul>";
    for v in r["variants"].as_array().into_iter().flatten() {
        body += &format!(
            "<li><b>{}</b>: {}</li>",
            esc(v["name"].as_str().unwrap_or("")),
            esc(v["what"].as_str().unwrap_or(""))
        );
    }
    body += "</ul><h2>Sweeps of the paper's method</h2><img src=\"sweep_step.png\" width=\"600\"> <img src=\"sweep_radius.png\" width=\"600\">";
    for c in r["cases"].as_array().into_iter().flatten() {
        let name = c["case"].as_str().unwrap_or("");
        body += &format!(
            "<h2>{}</h2><p>scene {}, step {} px, radius {}, reference {:.1} ms</p>",
            esc(name),
            esc(c["scene"].as_str().unwrap_or("")),
            c["step_px"],
            c["radius"],
            c["reference_ms"].as_f64().unwrap_or(0.0)
        );
        body += "<div class=\"row\">";
        for (f, cap) in [
            ("color_ssro.png", "colour, SSRO (best)"),
            ("color_reference.png", "colour, reference"),
            ("visibility_paper.png", "SSRO, paper"),
            ("visibility_best.png", "SSRO, best"),
            ("visibility_reference.png", "reference"),
            ("error_paper.png", "error, paper"),
            ("error_best.png", "error, best"),
        ] {
            body += &format!(
                "<figure><img src=\"{}/{}\"><figcaption>{}</figcaption></figure>",
                esc(name),
                f,
                cap
            );
        }
        body += "</div><table><tr><th>variant</th><th>backend</th><th>agreement</th><th>false occluded</th><th>false visible</th><th>IoU occluded</th><th>MAE</th><th>ms</th></tr>";
        for v in c["variants"].as_array().into_iter().flatten() {
            for b in ["cpu", "gpu"] {
                let o = &v[b];
                if !o.is_object() {
                    continue;
                }
                let a = &o["accuracy"];
                body += &format!(
                    "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.3}</td><td>{:.4}</td><td>{:.1}</td></tr>",
                    esc(v["variant"].as_str().unwrap_or("")), b,
                    pct(&a["agreement"]), pct(&a["false_occluded"]), pct(&a["false_visible"]),
                    a["iou_occluded"].as_f64().unwrap_or(0.0), o["mae"].as_f64().unwrap_or(0.0), o["ms"].as_f64().unwrap_or(0.0)
                );
            }
        }
        body += "</table>";
    }
    format!(
        "<!doctype html><html><head><meta charset=\"utf-8\"><title>ssro report</title><style>body{{font-family:sans-serif;margin:2em;color:#222}}table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:right}}th{{background:#eee}}.row{{display:flex;flex-wrap:wrap;gap:6px}}figure{{margin:0}}figure img{{width:230px}}figcaption{{font-size:12px;text-align:center}}.ok{{color:#070}}.bad{{color:#b00;font-weight:bold}}</style></head><body>{body}</body></html>\n"
    )
}
