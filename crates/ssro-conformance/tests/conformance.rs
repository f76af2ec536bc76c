//! The conformance suite: every case, every test kind, one test per backend.
//!
//! - `spec`: the backend's SSRO pass on the gold G-buffer against the core functions
//!   evaluated serially, for the paper's parameters and each improvement (thickness,
//!   edge policy, jitter, second depth layer). Mismatches must each be within float margin of flipping
//!   (`ssro_core::ssro::Criticality`), and at most 0.01% of pixels.
//! - `reference`: the backend's own frame against the ray-traced reference; printed, and
//!   no worse than `testdata/conformance-baseline.json`.
//! - `denoise`: the edge-aware filter against the core function evaluated serially.
//! - `frame` (GPU only; the CPU is the gold standard): the GPU's own G-buffer, visibility
//!   and colour against the CPU's, and its peeled second depth layer against the CPU's
//!   second ray hit.

use ssro_conformance::diff::{check, grey_to_rgb, DiffOptions};
use ssro_conformance::run::{self, Backend};
use ssro_conformance::{cases, conformance_test};
use ssro_core::ssro::{denoise_pixel, DenoiseParams};
use ssro_core::{EdgePolicy, SsroConstants, SsroParams};

/// The case, or `None` with a message past the harness's capture when its shared data
/// is missing.
fn case(name: &str) -> Option<ssro_conformance::Case> {
    let c = cases::case(name).expect("known case");
    if !c.scene.starts_with("builtin:") && ssro_core::shared_testdata_dir().is_none() {
        let why = "shared test data not found (set SSRO_TESTDATA)";
        run::say_skipped(name, why);
        return None;
    }
    Some(c)
}

fn tag(b: Backend) -> &'static str {
    match b {
        Backend::Cpu => "cpu",
        Backend::Gpu => "gpu",
    }
}

/// The parameter variants every backend must compute alike: the paper's, and each
/// improvement of `cargo xtask report` (thickness, edge policy, jitter).
fn variants(base: &SsroParams) -> Vec<(&'static str, SsroParams)> {
    let thick = SsroParams {
        thickness: 0.0,
        thickness_per_depth: 0.1,
        ..*base
    };
    vec![
        ("paper", *base),
        ("thickness", thick),
        (
            "edge-fade",
            SsroParams {
                edge: EdgePolicy::Fade,
                ..*base
            },
        ),
        (
            "edge-clamp",
            SsroParams {
                edge: EdgePolicy::Clamp,
                ..*base
            },
        ),
        (
            "jitter",
            SsroParams {
                jitter: true,
                seed: 7,
                ..*base
            },
        ),
        (
            "layer2",
            SsroParams {
                second_layer: true,
                ..*base
            },
        ),
        (
            "thickness+layer2",
            SsroParams {
                second_layer: true,
                ..thick
            },
        ),
        (
            "layer2+clamp",
            SsroParams {
                second_layer: true,
                edge: EdgePolicy::Clamp,
                ..*base
            },
        ),
    ]
}

fn check_spec(backend: Backend, name: &str) {
    let Some(c) = case(name) else { return };
    let gold = run::gold(&c).unwrap();
    let g = &gold.gbuffer;
    for (variant, params) in variants(&gold.prepared.params) {
        let k = SsroConstants::new(&params, &gold.prepared.camera.projection()).unwrap();
        let spec = run::spec(g, &k);
        let Some(got) = run::ssro_with(backend, g, &k).unwrap() else {
            return;
        };
        let m = run::mismatches(&spec, &got, g, &k);
        eprintln!(
            "{name}/{}/{variant}: {} of {} pixels differ from the spec ({:.5}%), {} unexplained",
            tag(backend),
            m.count,
            spec.data.len(),
            100.0 * m.fraction,
            m.unexplained.len()
        );
        if variant == "paper" {
            run::record_metric(
                name,
                backend,
                "spec",
                &serde_json::json!({ "mismatch": m.fraction, "unexplained": m.unexplained.len() }),
            );
        }
        let (w, h) = (spec.width, spec.height);
        let report = check(
            &format!("{name}-spec-{variant}-{}", tag(backend)),
            &grey_to_rgb(w, h, &spec.data),
            &grey_to_rgb(w, h, &got.data),
            DiffOptions {
                tolerance: 0,
                budget: 1e-4,
            },
        );
        assert!(
            m.unexplained.is_empty(),
            "{variant}: mismatches beyond float margin at {:?}",
            &m.unexplained[..m.unexplained.len().min(10)]
        );
        report.unwrap();
    }
}

/// The denoise filter against `ssro_core::ssro::denoise_pixel` evaluated serially.
fn check_denoise(backend: Backend, name: &str) {
    let Some(c) = case(name) else { return };
    let gold = run::gold(&c).unwrap();
    let g = &gold.gbuffer;
    let p = DenoiseParams::default();
    let spec: Vec<f32> = (0..g.len() as u32)
        .map(|i| denoise_pixel(i % g.width, i / g.width, &gold.visibility.data, g, &p))
        .collect();
    let got = match backend {
        Backend::Cpu => ssro_cpu::denoise(g, &gold.visibility, &p).unwrap(),
        Backend::Gpu => {
            let Some(ctx) = run::gpu() else { return };
            let pass = ssro_gpu::DenoisePass::new(&ctx.device).unwrap();
            ssro_gpu::denoise_on_gbuffer(ctx, &pass, g, &gold.visibility, &p).unwrap()
        }
    };
    assert_eq!(got.len(), spec.len(), "one graded value a pixel");
    // A NaN is the largest difference of all (`f32::max` would pass over it).
    let worst = spec
        .iter()
        .zip(&got)
        .map(|(a, b)| {
            if b.is_finite() {
                (a - b).abs()
            } else {
                f32::INFINITY
            }
        })
        .fold(0.0f32, f32::max);
    eprintln!(
        "{name}/{}: denoise differs from the spec by at most {worst:.2e}",
        tag(backend)
    );
    // Same formulas; only the order of a few float operations may differ on a GPU.
    assert!(worst <= 1e-4, "denoise differs by {worst}");
    assert!(
        got.iter().any(|v| *v > 0.0 && *v < 1.0),
        "the filter grades something"
    );
}

fn check_reference(backend: Backend, name: &str) {
    let Some(c) = case(name) else { return };
    let gold = run::gold(&c).unwrap();
    let vis = match backend {
        Backend::Cpu => &gold.visibility,
        Backend::Gpu => match run::gpu_frame(&c).unwrap() {
            Some(f) => &f.visibility,
            None => return,
        },
    };
    let acc = run::accuracy(vis, &gold.reference).unwrap();
    eprintln!(
        "{name}/{}: agreement with the reference {:.4}, false occluded {:.4}, false visible {:.4}, IoU {:.4}",
        tag(backend),
        acc.agreement,
        acc.false_occluded,
        acc.false_visible,
        acc.iou_occluded
    );
    let ssro_ms = match backend {
        Backend::Cpu => gold.ssro_ms,
        Backend::Gpu => run::gpu_frame(&c).unwrap().map_or(0.0, |f| f.ssro_ms),
    };
    let adapter = match backend {
        Backend::Cpu => "cpu (rayon)".to_owned(),
        Backend::Gpu => run::gpu().map(|g| g.adapter_name()).unwrap_or_default(),
    };
    run::record_metric(
        name,
        backend,
        "reference",
        &serde_json::json!({
            "accuracy": acc,
            "ssro_ms": ssro_ms,
            "reference_ms": gold.reference_ms,
            "adapter": adapter,
        }),
    );
    // The verdicts cover the surface: on the gold G-buffer exactly, and on the GPU's own
    // frame but for its silhouettes (as `frame::gpu` holds them).
    let one_sided_budget = match backend {
        Backend::Cpu => 0.0,
        Backend::Gpu => 5e-3,
    };
    assert!(
        acc.one_sided <= one_sided_budget,
        "{name}/{}: {:.4} of the pixels have a verdict in one map only",
        tag(backend),
        acc.one_sided
    );
    if run::recording_baseline() {
        return;
    }
    let baseline = run::baseline().unwrap();
    let Some(base) = baseline.get(name).and_then(|b| b.get(tag(backend))) else {
        panic!(
            "{name}/{}: no baseline in {}; record one with `cargo xtask conformance --record-baseline`",
            tag(backend),
            run::baseline_path().display()
        );
    };
    assert!(
        acc.agreement >= base - run::BASELINE_SLACK,
        "{name}/{}: agreement {:.4} fell below the baseline {base:.4}",
        tag(backend),
        acc.agreement
    );
}

fn check_frame(backend: Backend, name: &str) {
    assert_eq!(backend, Backend::Gpu, "the CPU is the gold standard");
    let Some(c) = case(name) else { return };
    let gold = run::gold(&c).unwrap();
    let Some(f) = run::gpu_frame(&c).unwrap() else {
        return;
    };
    let cmp = run::compare_frames(gold, &f.gbuffer, &f.visibility);
    eprintln!("{name}/gpu frame: {cmp:?}");
    let color = ssro_conformance::diff::diff(
        "colour",
        &gold.color,
        &f.color,
        DiffOptions {
            tolerance: 3,
            budget: 5e-3,
        },
    )
    .unwrap();
    run::record_metric(
        name,
        backend,
        "frame",
        &serde_json::json!({ "frame": cmp, "color_mismatch": color.fraction }),
    );
    // The geometry and visibility rules, each a failure message where it is broken.
    let l2 = cmp
        .layer2_edge_fraction
        .expect("both frames have a second layer");
    let rules = [
        (
            cmp.off_silhouette.is_empty(),
            format!(
                "coverage or depth differs away from silhouettes at {} pixels (first {:?})",
                cmp.off_silhouette.len(),
                cmp.off_silhouette.first()
            ),
        ),
        (
            cmp.silhouette_fraction <= 5e-3,
            format!("silhouette differences {:.4}", cmp.silhouette_fraction),
        ),
        // Depth away from silhouettes is held to DEPTH_REL by `off_silhouette` above.
        (
            cmp.visibility_coverage_errors == 0,
            format!(
                "the visibility and its own G-buffer disagree on where there is a surface at {} pixels",
                cmp.visibility_coverage_errors
            ),
        ),
        (
            cmp.visibility_agreement >= 0.995,
            format!("visibility agreement {:.4}", cmp.visibility_agreement),
        ),
        // The peeled second layer against the CPU's second ray hit: the same rules.
        (
            cmp.layer2_off_edge == 0,
            format!("second layers differ away from edges at {} pixels", cmp.layer2_off_edge),
        ),
        (l2 <= 5e-3, format!("second-layer edge differences {l2:.4}")),
    ];
    let broken: Vec<&String> = rules.iter().filter(|(ok, _)| !ok).map(|(_, m)| m).collect();
    for what in ["visibility", "depth"] {
        ssro_conformance::diff::clear_failure(&format!("{name}-{what}-gpu")).unwrap();
    }
    if !broken.is_empty() {
        // Where to look: the visibility and depth of both frames, and their differences.
        let (w, h) = (gold.gbuffer.width, gold.gbuffer.height);
        let far = gold.gbuffer.depth.iter().copied().fold(0.0f32, f32::max);
        let depth_grey = |g: &ssro_core::GBuffer| -> Vec<u8> {
            let shade = |z: f32| {
                if z > 0.0 {
                    255 - (250.0 * z / far) as u8
                } else {
                    0
                }
            };
            g.depth.iter().map(|&z| shade(z.min(far))).collect()
        };
        let images = [
            (
                "visibility",
                gold.visibility.data.clone(),
                f.visibility.data.clone(),
            ),
            ("depth", depth_grey(&gold.gbuffer), depth_grey(&f.gbuffer)),
        ];
        let mut written = vec![];
        for (what, expected, actual) in images {
            let (e, a) = (grey_to_rgb(w, h, &expected), grey_to_rgb(w, h, &actual));
            let exact = DiffOptions {
                tolerance: 0,
                budget: 0.0,
            };
            let report =
                ssro_conformance::diff::diff(&format!("{name}-{what}-gpu"), &e, &a, exact).unwrap();
            written.push(ssro_conformance::diff::write_failure(&report, &e, &a).unwrap());
        }
        panic!("{name}/gpu frame: {broken:?}\n{}", written.join("\n"));
    }
    // Colour: within 3/255 per channel on at least 99.5% of pixels.
    check(
        &format!("{name}-color-gpu"),
        &gold.color,
        &f.color,
        DiffOptions {
            tolerance: 3,
            budget: 5e-3,
        },
    )
    .unwrap();
}

macro_rules! suite {
    ($($case:ident => $name:literal),* $(,)?) => {
        $(
            mod $case {
                use super::*;
                conformance_test!(spec, [cpu, gpu], |b| check_spec(b, $name));
                conformance_test!(reference, [cpu, gpu], |b| check_reference(b, $name));
                conformance_test!(frame, [gpu], |b| check_frame(b, $name));
                conformance_test!(denoise, [cpu, gpu], |b| check_denoise(b, $name));
            }
        )*
    };
}

suite! {
    nave => "nave",
    knot => "knot",
    boxes => "boxes",
    dragon => "dragon",
    cathedral_nave => "cathedral-nave",
    cathedral_rose => "cathedral-rose",
    bunny => "bunny",
}
