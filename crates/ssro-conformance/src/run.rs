//! Frames from either backend, the ray-traced reference, and the comparisons the suite
//! asserts on. Frames are made once per process and shared between tests.

use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};
use std::time::Instant;

use anyhow::{anyhow, Result};
use image::RgbImage;
use serde::Serialize;
use ssro_core::shading::tonemap;
use ssro_core::ssro::{criticality, visibility_with, DepthLayers, Visibility, VisibilityMap};
use ssro_core::{GBuffer, SsroConstants};
use ssro_cpu::SceneBvh;
use ssro_gpu::GpuContext;

use crate::cases::{Case, Prepared, HEIGHT, WIDTH};

/// A backend under test.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// `ssro-cpu`, the gold standard.
    Cpu,
    /// `ssro-gpu` on whatever adapter [`GpuContext::new`] finds.
    Gpu,
}

/// The backend a [`crate::conformance_test!`] variant is named after.
pub fn backend_from_name(name: &str) -> Backend {
    match name {
        "cpu" => Backend::Cpu,
        "gpu" => Backend::Gpu,
        _ => panic!("unknown backend `{name}`"),
    }
}

/// Margins within which two backends may disagree because of float rounding alone
/// (see [`ssro_core::ssro::Criticality`]): cosine units, pixels, relative radius.
pub const MARGIN_COSINE: f32 = 1e-4;
/// See [`MARGIN_COSINE`].
pub const MARGIN_TEXEL: f32 = 1e-3;
/// See [`MARGIN_COSINE`].
pub const MARGIN_RADIUS: f32 = 1e-4;

/// Says on the terminal, past the test harness's capture of what passing tests print,
/// that `test` did not run and why: a skipped test shows as `ok` in the harness's list.
pub fn say_skipped(test: &str, why: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "!!!! SKIPPED {test}: {why}");
}

/// The one GPU context of this process, or `None` (after a loud message) without an
/// adapter; with `SSRO_REQUIRE_GPU=1` a missing adapter panics instead.
pub fn gpu() -> Option<&'static GpuContext> {
    static CTX: OnceLock<Option<GpuContext>> = OnceLock::new();
    CTX.get_or_init(|| ssro_gpu::testing::context_or_skip("conformance (GPU variants)"))
        .as_ref()
}

/// Tone-maps linear RGB into the 8-bit image both backends are compared on.
pub fn to_rgb8(color: &[glam::Vec3], width: u32, height: u32) -> RgbImage {
    let bytes = color.iter().flat_map(|c| tonemap(*c, 1.0)).collect();
    RgbImage::from_raw(width, height, bytes).expect("size matches")
}

/// What the CPU backend makes of a case, and the ray-traced reference.
pub struct Gold {
    /// The case.
    pub case: Case,
    /// Its scene, environment, camera and parameters.
    pub prepared: Prepared,
    /// The scene's BVH.
    pub bvh: SceneBvh,
    /// The frame's SSRO constants.
    pub constants: SsroConstants,
    /// The CPU G-buffer (primary rays).
    pub gbuffer: GBuffer,
    /// CPU SSRO visibility.
    pub visibility: VisibilityMap,
    /// CPU colour, tone-mapped.
    pub color: RgbImage,
    /// The ray-traced visibility.
    pub reference: VisibilityMap,
    /// CPU SSRO pass time in ms.
    pub ssro_ms: f64,
    /// Reference time in ms.
    pub reference_ms: f64,
}

/// What the GPU backend makes of a case, end to end.
pub struct GpuFrame {
    /// The G-buffer it rasterized.
    pub gbuffer: GBuffer,
    /// Its SSRO visibility.
    pub visibility: VisibilityMap,
    /// Its colour, tone-mapped.
    pub color: RgbImage,
    /// Fenced SSRO pass time in ms.
    pub ssro_ms: f64,
}

// Leaked once per key: frames live for the whole test process anyway.
type Slot<T> = &'static OnceLock<Result<T, String>>;

/// Computes a value once per key for the whole process, letting other keys proceed.
fn cached<T: Send + Sync + 'static>(
    map: &'static OnceLock<Mutex<HashMap<&'static str, Slot<T>>>>,
    key: &'static str,
    make: impl FnOnce() -> Result<T>,
) -> Result<&'static T> {
    let slot = {
        let mut m = map
            .get_or_init(Default::default)
            .lock()
            .expect("not poisoned");
        *m.entry(key).or_insert_with(|| Box::leak(Box::default()))
    };
    slot.get_or_init(|| make().map_err(|e| format!("{e:#}")))
        .as_ref()
        .map_err(|e| anyhow!("{key}: {e}"))
}

/// The gold frame of a case (computed once per process).
pub fn gold(case: &Case) -> Result<&'static Gold> {
    static MAP: OnceLock<Mutex<HashMap<&'static str, Slot<Gold>>>> = OnceLock::new();
    cached(&MAP, case.name, || {
        let prepared = case.prepare(WIDTH, HEIGHT)?;
        let bvh = SceneBvh::build(&prepared.scene)?;
        let cam = &prepared.camera;
        let constants = SsroConstants::new(&prepared.params, &cam.projection())?;
        let gbuffer = ssro_cpu::render_gbuffer_layers(&bvh, cam, true, None)?;
        let t = Instant::now();
        let visibility = ssro_cpu::ssro_pass(&gbuffer, &constants)?;
        let ssro_ms = t.elapsed().as_secs_f64() * 1e3;
        let sh = prepared.env.irradiance_sh9();
        let dark = glam::Vec3::from_array(prepared.params.dark);
        let color = ssro_cpu::composite(
            &gbuffer,
            &visibility,
            &prepared.scene.materials,
            cam,
            &prepared.env,
            &sh,
            dark,
        )?;
        let t = Instant::now();
        let reference =
            ssro_cpu::reference_visibility(&bvh, &gbuffer, cam, prepared.params.radius, None)?;
        let reference_ms = t.elapsed().as_secs_f64() * 1e3;
        let gold = Gold {
            case: case.clone(),
            color: to_rgb8(&color, WIDTH, HEIGHT),
            prepared,
            bvh,
            constants,
            gbuffer,
            visibility,
            reference,
            ssro_ms,
            reference_ms,
        };
        // The gold standard alone writes reference images, for people to look at.
        let dir = crate::diff::output_dir().join("gold").join(case.name);
        crate::diff::save_png(&gold.color, &dir.join("color.png"))?;
        for (name, v) in [
            ("visibility.png", &gold.visibility),
            ("reference_visibility.png", &gold.reference),
        ] {
            crate::diff::save_png(
                &crate::diff::grey_to_rgb(WIDTH, HEIGHT, &v.data),
                &dir.join(name),
            )?;
        }
        Ok(gold)
    })
}

/// The GPU frame of a case, or `None` without an adapter.
pub fn gpu_frame(case: &Case) -> Result<Option<&'static GpuFrame>> {
    static MAP: OnceLock<Mutex<HashMap<&'static str, Slot<GpuFrame>>>> = OnceLock::new();
    let Some(ctx) = gpu() else { return Ok(None) };
    let g = gold(case)?;
    cached(&MAP, case.name, || {
        let r = ssro_gpu::Renderer::new(ctx, &g.prepared.scene, &g.prepared.env)?;
        // Peel the second layer too, for comparison with the gold one; SSRO uses the
        // paper's parameters.
        let f = r.render_layers(ctx, &g.prepared.camera, &g.constants, true)?;
        Ok(GpuFrame {
            color: to_rgb8(&f.color, WIDTH, HEIGHT),
            gbuffer: f.gbuffer,
            visibility: f.visibility,
            ssro_ms: f.timings.ssro,
        })
    })
    .map(Some)
}

/// A backend's SSRO pass on a given G-buffer; `None` for the GPU without an adapter.
pub fn ssro_with(
    backend: Backend,
    g: &GBuffer,
    c: &SsroConstants,
) -> Result<Option<VisibilityMap>> {
    Ok(match backend {
        Backend::Cpu => Some(ssro_cpu::ssro_pass(g, c)?),
        Backend::Gpu => match gpu() {
            None => None,
            Some(ctx) => {
                let pass = ssro_gpu::SsroPass::new(&ctx.device)?;
                Some(ssro_gpu::ssro_on_gbuffer(ctx, &pass, g, c)?)
            }
        },
    })
}

/// The specification: `ssro_core::ssro::visibility` (on both depth layers) evaluated
/// pixel by pixel, serially, computing every pixel ray from the projection.
pub fn spec(g: &GBuffer, c: &SsroConstants) -> VisibilityMap {
    let mut data = Vec::with_capacity(g.len());
    for y in 0..g.height {
        for x in 0..g.width {
            let i = (y * g.width + x) as usize;
            data.push(
                visibility_with(x, y, DepthLayers::of(g), g.normal[i], c, &c.projection()).code(),
            );
        }
    }
    VisibilityMap {
        width: g.width,
        height: g.height,
        data,
    }
}

/// Pixels where a backend's visibility differs from the specification's on the same input.
#[derive(Clone, Debug, Serialize)]
pub struct Mismatches {
    /// All differing pixels.
    pub count: u64,
    /// `count / pixels`.
    pub fraction: f64,
    /// Differing pixels whose verdict is not within float margin of flipping
    /// (`(x, y)`); must be empty.
    pub unexplained: Vec<(u32, u32)>,
}

/// Finds the mismatches of `got` against `expected` on G-buffer `g` and checks each
/// against the margins ([`MARGIN_COSINE`] and friends).
pub fn mismatches(
    expected: &VisibilityMap,
    got: &VisibilityMap,
    g: &GBuffer,
    c: &SsroConstants,
) -> Mismatches {
    let mut m = Mismatches {
        count: 0,
        fraction: 0.0,
        unexplained: vec![],
    };
    for (i, (a, b)) in expected.data.iter().zip(&got.data).enumerate() {
        if a == b {
            continue;
        }
        m.count += 1;
        let (x, y) = (i as u32 % g.width, i as u32 / g.width);
        if !criticality(x, y, DepthLayers::of(g), g.normal[i], c).within(
            MARGIN_COSINE,
            MARGIN_TEXEL,
            MARGIN_RADIUS,
        ) {
            m.unexplained.push((x, y));
        }
    }
    m.fraction = m.count as f64 / expected.data.len().max(1) as f64;
    m
}

/// How a backend's own frame compares with the gold frame.
#[derive(Clone, Debug, Serialize)]
pub struct FrameComparison {
    /// Pixels where only one of the two has a surface, or both have but at depths more
    /// than [`DEPTH_REL`] apart, as a fraction of all pixels.
    pub silhouette_fraction: f64,
    /// Of those, pixels that are not on a silhouette of either frame: must be none.
    pub off_silhouette: Vec<(u32, u32)>,
    /// Largest relative depth difference over pixels where both have a surface within
    /// [`DEPTH_REL`] of each other and the pixel is not a silhouette pixel: reported, not
    /// checked (what passes `DEPTH_REL` counts in `off_silhouette`).
    pub depth_max_rel: f64,
    /// Visibility agreement on pixels where both have a surface.
    pub visibility_agreement: f64,
    /// Pixels where the frame's visibility and its own G-buffer disagree on whether there
    /// is a surface (a verdict without a surface, or no verdict on one): must be none.
    pub visibility_coverage_errors: u64,
    /// The same count as `silhouette_fraction` for the second depth layers, when both
    /// frames have one.
    pub layer2_edge_fraction: Option<f64>,
    /// Second-layer differences off edges of either layer.
    pub layer2_off_edge: u64,
}

/// Relative depth difference beyond which two depths are different surfaces.
pub const DEPTH_REL: f32 = 1e-4;

/// Whether pixel `i` of `g` lies on a geometric edge: a neighbour (8-connected) without a
/// surface where it has one or the reverse, at a depth more than 2% away, or with a
/// normal more than about 25 degrees away (a crease or an intersection of two surfaces,
/// where a rounding may pick either).
fn silhouette(g: &GBuffer, i: usize) -> bool {
    let (w, h) = (g.width as i64, g.height as i64);
    let (x, y) = (i as i64 % w, i as i64 / w);
    let z = g.depth[i];
    for dy in -1..=1 {
        for dx in -1..=1 {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx >= w || ny >= h {
                continue;
            }
            let zn = g.depth[(ny * w + nx) as usize];
            let nn = g.normal[(ny * w + nx) as usize];
            let crease = g.normal[i].dot(nn) < 0.9;
            if (zn > 0.0) != (z > 0.0) || (z > 0.0 && ((zn - z).abs() > 0.02 * z.max(zn) || crease))
            {
                return true;
            }
        }
    }
    false
}

/// Whether pixel `i`'s depth in `a` continues the surface of an 8-neighbour in `b`
/// (equal within 10 times [`DEPTH_REL`]), or both have no surface there.
fn neighbours_surface(a: &GBuffer, b: &GBuffer, i: usize) -> bool {
    let (w, h) = (a.width as i64, a.height as i64);
    let (x, y) = (i as i64 % w, i as i64 / w);
    let z = a.depth[i];
    (-1..=1).any(|dy| {
        (-1..=1).any(|dx| {
            let (nx, ny) = (x + dx, y + dy);
            if (dx, dy) == (0, 0) || nx < 0 || ny < 0 || nx >= w || ny >= h {
                return false;
            }
            let zn = b.depth[(ny * w + nx) as usize];
            (z > 0.0) == (zn > 0.0) && (z - zn).abs() <= 10.0 * DEPTH_REL * zn.max(z)
        })
    })
}

/// Pixels where two depth images differ (coverage, or depth beyond [`DEPTH_REL`]), those
/// of them that are not edge pixels of either, and the largest relative difference away
/// from edges.
fn depth_differences(gg: &GBuffer, g: &GBuffer) -> (u64, Vec<(u32, u32)>, f64) {
    let (mut sil, mut off, mut max_rel) = (0u64, vec![], 0f64);
    for i in 0..gg.len() {
        let (a, b) = (gg.depth[i], g.depth[i]);
        let both = a > 0.0 && b > 0.0;
        let rel = if both {
            ((a - b).abs() / a) as f64
        } else {
            0.0
        };
        if (a > 0.0) != (b > 0.0) || rel > DEPTH_REL as f64 {
            sil += 1;
            // A silhouette of either frame (a sub-pixel sliver or crack can show in one
            // only), or a pixel that took the surface of a neighbour in the other frame:
            // the backends only put its centre on different sides of an edge.
            if !silhouette(gg, i)
                && !silhouette(g, i)
                && !neighbours_surface(g, gg, i)
                && !neighbours_surface(gg, g, i)
            {
                off.push((i as u32 % gg.width, i as u32 / gg.width));
            }
        } else if both && !silhouette(gg, i) && !silhouette(g, i) {
            max_rel = max_rel.max(rel);
        }
    }
    (sil, off, max_rel)
}

/// Compares a frame's G-buffer (both layers) and visibility with the gold frame's.
pub fn compare_frames(gold: &Gold, g: &GBuffer, vis: &VisibilityMap) -> FrameComparison {
    let gg = &gold.gbuffer;
    let (sil, off, max_rel) = depth_differences(gg, g);
    // The second layers, as depth images of their own (normals play no part there).
    let layer = |x: &GBuffer| -> Option<GBuffer> {
        x.depth2.as_ref().map(|d2| GBuffer {
            depth: d2.clone(),
            normal: vec![glam::Vec3::Z; x.len()],
            depth2: None,
            ..x.clone()
        })
    };
    let (sil2, off2) = match (layer(gg), layer(g)) {
        (Some(a), Some(b)) => {
            let (s2, o2, _) = depth_differences(&a, &b);
            (Some(s2 as f64 / gg.len() as f64), o2.len() as u64)
        }
        _ => (None, 0),
    };
    let agreement = gold
        .visibility
        .agreement(vis)
        .map(|a| a.fraction())
        .unwrap_or(0.0);
    let verdict = |c: u8| c == Visibility::Visible.code() || c == Visibility::Occluded.code();
    let coverage_errors = (0..g.len().min(vis.data.len()))
        .filter(|&i| verdict(vis.data[i]) != g.has_surface(i))
        .count()
        + g.len().abs_diff(vis.data.len());
    FrameComparison {
        silhouette_fraction: sil as f64 / gg.len() as f64,
        off_silhouette: off,
        depth_max_rel: max_rel,
        visibility_agreement: agreement,
        visibility_coverage_errors: coverage_errors as u64,
        layer2_edge_fraction: sil2,
        layer2_off_edge: off2,
    }
}

/// SSRO against the ray-traced reference on one frame.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Accuracy {
    /// Fraction of surface pixels with the reference's verdict.
    pub agreement: f64,
    /// SSRO occludes, the reference does not (fraction of surface pixels).
    pub false_occluded: f64,
    /// SSRO sees the environment, the reference is blocked.
    pub false_visible: f64,
    /// Intersection over union of the occluded sets.
    pub iou_occluded: f64,
    /// Pixels with a verdict in one map only, over all pixels (`Agreement::one_sided`):
    /// 0 on one G-buffer, silhouettes alone for a frame against another's reference.
    pub one_sided: f64,
}

/// Compares an SSRO visibility with the reference.
pub fn accuracy(ssro: &VisibilityMap, reference: &VisibilityMap) -> Result<Accuracy> {
    let a = ssro.agreement(reference)?;
    let s = a.surface.max(1) as f64;
    let both_occ = ssro
        .data
        .iter()
        .zip(&reference.data)
        .filter(|(x, y)| **x == Visibility::Occluded.code() && **y == Visibility::Occluded.code())
        .count() as f64;
    let union = both_occ + a.false_occluded as f64 + a.false_visible as f64;
    Ok(Accuracy {
        agreement: a.fraction(),
        false_occluded: a.false_occluded as f64 / s,
        false_visible: a.false_visible as f64 / s,
        iou_occluded: if union > 0.0 { both_occ / union } else { 1.0 },
        one_sided: a.one_sided as f64 / ssro.data.len().max(1) as f64,
    })
}

/// The recorded agreement with the reference per case and backend
/// (`testdata/conformance-baseline.json`), which the suite must not fall below.
pub fn baseline() -> Result<HashMap<String, HashMap<String, f64>>> {
    let path = baseline_path();
    let text = std::fs::read_to_string(&path).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    Ok(serde_json::from_str(&text)?)
}

/// Where the baseline lives.
pub fn baseline_path() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../testdata/conformance-baseline.json")
}

/// How far below the baseline agreement may fall (float noise between adapters).
pub const BASELINE_SLACK: f64 = 1e-3;

/// Where the suite's tests leave their numbers for `cargo xtask conformance` to tabulate.
pub fn metrics_dir() -> std::path::PathBuf {
    crate::diff::output_dir().join("metrics")
}

/// Records one test's numbers as `metrics/<case>.<backend>.<kind>.json`.
pub fn record_metric(case: &str, backend: Backend, kind: &str, value: &impl Serialize) {
    let dir = metrics_dir();
    let b = match backend {
        Backend::Cpu => "cpu",
        Backend::Gpu => "gpu",
    };
    let write = || -> Result<()> {
        std::fs::create_dir_all(&dir)?;
        let path = dir.join(format!("{case}.{b}.{kind}.json"));
        let json = serde_json::to_string_pretty(value)? + "\n";
        ssro_core::files::write_whole(&path, |tmp| std::fs::write(tmp, &json), |e| e)?;
        Ok(())
    };
    if let Err(e) = write() {
        eprintln!("warning: could not record metrics of {case}/{b}/{kind}: {e:#}");
    }
}

/// Whether the suite runs to record a new baseline (`SSRO_RECORD_BASELINE=1`), in which
/// case the reference tests measure without comparing.
pub fn recording_baseline() -> bool {
    std::env::var("SSRO_RECORD_BASELINE").is_ok_and(|v| v == "1")
}
