//! The image differ: a per-channel tolerance and a budget of differing pixels. On failure
//! it writes `expected.png | difference.png | actual.png` and `report.json` under
//! `target/conformance/failures/<name>/` and names them in its error.

use std::path::PathBuf;

use anyhow::{bail, Result};
use image::{Rgb, RgbImage};
use serde::Serialize;

/// How strict a comparison is.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct DiffOptions {
    /// Largest per-channel difference (0..=255) that still counts as equal.
    pub tolerance: u8,
    /// Largest fraction of pixels allowed to differ by more than `tolerance`.
    pub budget: f64,
}

/// The outcome of one comparison.
#[derive(Clone, Debug, Serialize)]
pub struct DiffReport {
    /// What was compared.
    pub name: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The options used.
    pub options: DiffOptions,
    /// Pixels differing by more than the tolerance in any channel.
    pub differing: u64,
    /// `differing / pixels`.
    pub fraction: f64,
    /// Largest per-channel difference anywhere.
    pub max_channel_diff: u8,
    /// `fraction <= budget`.
    pub passed: bool,
}

/// Compares two images of the same size.
pub fn diff(
    name: &str,
    expected: &RgbImage,
    actual: &RgbImage,
    options: DiffOptions,
) -> Result<DiffReport> {
    if expected.dimensions() != actual.dimensions() {
        bail!(
            "{name}: sizes differ: expected {:?}, actual {:?}",
            expected.dimensions(),
            actual.dimensions()
        );
    }
    let (mut differing, mut max) = (0u64, 0u8);
    for (e, a) in expected.pixels().zip(actual.pixels()) {
        let d = channel_diff(e, a);
        max = max.max(d);
        differing += (d > options.tolerance) as u64;
    }
    let n = expected.width() as u64 * expected.height() as u64;
    let fraction = differing as f64 / n.max(1) as f64;
    Ok(DiffReport {
        name: name.to_owned(),
        width: expected.width(),
        height: expected.height(),
        options,
        differing,
        fraction,
        max_channel_diff: max,
        passed: fraction <= options.budget,
    })
}

fn channel_diff(e: &Rgb<u8>, a: &Rgb<u8>) -> u8 {
    e.0.iter()
        .zip(a.0)
        .map(|(x, y)| x.abs_diff(y))
        .max()
        .unwrap_or(0)
}

/// A heat map a person can read at a glance: the expected image as dim grey for context,
/// and every differing pixel in full colour by size (blue for 1 level, through cyan and
/// yellow, to red from 32 levels up), grown to 3x3 so that single pixels show at any
/// zoom. Differences within `tolerance` are drawn smaller (the pixel alone).
pub fn heatmap(expected: &RgbImage, actual: &RgbImage, tolerance: u8) -> RgbImage {
    let (w, h) = expected.dimensions();
    let mut out = RgbImage::from_fn(w, h, |x, y| {
        let p = expected.get_pixel(x, y).0;
        let l = (0.2126 * p[0] as f32 + 0.7152 * p[1] as f32 + 0.0722 * p[2] as f32) * 0.3;
        Rgb([l as u8; 3])
    });
    let mut marks = vec![];
    for y in 0..h {
        for x in 0..w {
            let d = channel_diff(expected.get_pixel(x, y), actual.get_pixel(x, y));
            if d > 0 {
                marks.push((x, y, d));
            }
        }
    }
    // Small differences first, so the large ones are drawn on top.
    marks.sort_by_key(|m| m.2);
    for (x, y, d) in marks {
        let c = ramp(d);
        let r = if d > tolerance { 1 } else { 0 };
        for yy in y.saturating_sub(r)..=(y + r).min(h - 1) {
            for xx in x.saturating_sub(r)..=(x + r).min(w - 1) {
                out.put_pixel(xx, yy, c);
            }
        }
    }
    out
}

/// Colour of a difference of `d` levels: blue, cyan, yellow, red on a log scale.
pub fn ramp(d: u8) -> Rgb<u8> {
    let t = ((d as f32).log2() / 5.0).clamp(0.0, 1.0); // 1 -> 0, 32+ -> 1
    let stops = [
        [40.0, 90.0, 255.0],
        [0.0, 230.0, 255.0],
        [255.0, 235.0, 0.0],
        [255.0, 30.0, 30.0],
    ];
    let f = t * 3.0;
    let i = (f as usize).min(2);
    let a = f - i as f32;
    let c: Vec<u8> = (0..3)
        .map(|k| (stops[i][k] + (stops[i + 1][k] - stops[i][k]) * a) as u8)
        .collect();
    Rgb([c[0], c[1], c[2]])
}

/// Where the suite writes its images: `$CARGO_TARGET_DIR` or the workspace's `target/`,
/// then `conformance/`.
pub fn output_dir() -> PathBuf {
    let target = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../target"));
    target.join("conformance")
}

/// Writes `path` whole or not at all (`ssro_core::files::write_whole`), making its
/// directory; errors name the file.
fn write_file(
    path: &std::path::Path,
    write: impl FnOnce(&std::path::Path) -> Result<()>,
) -> Result<()> {
    let named = |e: anyhow::Error| e.context(format!("writing {}", path.display()));
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).map_err(|e| named(e.into()))?;
    }
    ssro_core::files::write_whole(path, write, |e| e.into()).map_err(named)
}

/// Writes a PNG whole or not at all.
pub fn save_png(img: &RgbImage, path: &std::path::Path) -> Result<()> {
    write_file(path, |tmp| {
        Ok(img.save_with_format(tmp, image::ImageFormat::Png)?)
    })
}

/// Compares and, on failure, writes expected | difference | actual and the report, and
/// returns an error naming those files.
pub fn check(
    name: &str,
    expected: &RgbImage,
    actual: &RgbImage,
    options: DiffOptions,
) -> Result<DiffReport> {
    let report = diff(name, expected, actual, options)?;
    clear_failure(name)?;
    if report.passed {
        return Ok(report);
    }
    let msg = write_failure(&report, expected, actual)?;
    eprintln!("{msg}");
    bail!(msg)
}

/// Removes what an earlier failure of `name` wrote: a failure's files are its run's
/// alone, and with a pass none is left on disk.
pub fn clear_failure(name: &str) -> Result<()> {
    let dir = output_dir().join("failures").join(name);
    if dir.exists() {
        std::fs::remove_dir_all(&dir)
            .map_err(|e| anyhow::Error::new(e).context(format!("clearing {}", dir.display())))?;
    }
    Ok(())
}

/// Writes `expected.png | difference.png | actual.png` and `report.json` of a
/// comparison under `failures/<report.name>/` (whatever its verdict: for a check that
/// failed on other grounds too), and returns a message naming them.
pub fn write_failure(
    report: &DiffReport,
    expected: &RgbImage,
    actual: &RgbImage,
) -> Result<String> {
    let dir = output_dir().join("failures").join(&report.name);
    let options = report.options;
    save_png(expected, &dir.join("expected.png"))?;
    save_png(
        &heatmap(expected, actual, options.tolerance),
        &dir.join("difference.png"),
    )?;
    save_png(actual, &dir.join("actual.png"))?;
    let json = serde_json::to_string_pretty(report)? + "\n";
    write_file(&dir.join("report.json"), |tmp| {
        Ok(std::fs::write(tmp, &json)?)
    })?;
    Ok(format!(
        "{}: {} pixels ({:.4}%) differ by more than {} (budget {:.4}%), max difference {}.\n  expected:   {}\n  difference: {}\n  actual:     {}\n  report:     {}",
        report.name,
        report.differing,
        100.0 * report.fraction,
        options.tolerance,
        100.0 * options.budget,
        report.max_channel_diff,
        dir.join("expected.png").display(),
        dir.join("difference.png").display(),
        dir.join("actual.png").display(),
        dir.join("report.json").display(),
    ))
}

/// A visibility map (or any grey image) as RGB for the differ.
pub fn grey_to_rgb(width: u32, height: u32, grey: &[u8]) -> RgbImage {
    RgbImage::from_fn(width, height, |x, y| {
        let g = grey[(y * width + x) as usize];
        Rgb([g, g, g])
    })
}
