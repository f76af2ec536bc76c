//! Line charts as PNG, drawn with `image` and an 8x8 bitmap font: enough for the
//! benchmark's scaling plots, with no plotting dependency.

use font8x8::UnicodeFonts;
use image::{Rgb, RgbImage};

/// One line of a chart.
pub struct Series {
    pub name: String,
    pub color: [u8; 3],
    pub points: Vec<(f64, f64)>,
}

/// A chart with logarithmic or linear axes.
pub struct Chart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub log_x: bool,
    pub log_y: bool,
    pub series: Vec<Series>,
    /// Series on a second, linear y axis at the right (empty for none).
    pub series_right: Vec<Series>,
    pub y_right_label: String,
}

/// Distinct, colour-blind-friendly line colours.
pub const COLORS: [[u8; 3]; 7] = [
    [0, 114, 178],
    [213, 94, 0],
    [0, 158, 115],
    [204, 121, 167],
    [230, 159, 0],
    [86, 180, 233],
    [120, 120, 120],
];

const W: u32 = 900;
const H: u32 = 560;
const L: u32 = 90;
const R: u32 = 200;
const T: u32 = 50;
const B: u32 = 70;

fn text(img: &mut RgbImage, x: i64, y: i64, s: &str, color: [u8; 3], scale: u32) {
    for (k, ch) in s.chars().enumerate() {
        let Some(glyph) = font8x8::BASIC_FONTS.get(ch) else {
            continue;
        };
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    for dx in 0..scale {
                        let px = x + (k as i64 * 8 + col) * scale as i64 + dx as i64;
                        let py = y + row as i64 * scale as i64 + dy as i64;
                        if px >= 0
                            && py >= 0
                            && (px as u32) < img.width()
                            && (py as u32) < img.height()
                        {
                            img.put_pixel(px as u32, py as u32, Rgb(color));
                        }
                    }
                }
            }
        }
    }
}

fn line(
    img: &mut RgbImage,
    (x0, y0): (f64, f64),
    (x1, y1): (f64, f64),
    color: [u8; 3],
    width: i64,
) {
    let n = ((x1 - x0).abs().max((y1 - y0).abs()) as usize).max(1);
    for i in 0..=n {
        let t = i as f64 / n as f64;
        let (x, y) = ((x0 + (x1 - x0) * t) as i64, (y0 + (y1 - y0) * t) as i64);
        for dy in -width / 2..=width / 2 {
            for dx in -width / 2..=width / 2 {
                let (px, py) = (x + dx, y + dy);
                if px >= 0 && py >= 0 && (px as u32) < img.width() && (py as u32) < img.height() {
                    img.put_pixel(px as u32, py as u32, Rgb(color));
                }
            }
        }
    }
}

fn fmt_tick(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.abs() >= 1000.0 {
        format!("{:.0}k", v / 1000.0)
    } else if v.abs() >= 10.0 {
        format!("{v:.0}")
    } else if v.abs() >= 1.0 {
        format!("{v:.1}")
    } else {
        format!("{v:.2}")
    }
}

impl Chart {
    /// Draws the chart.
    pub fn render(&self) -> RgbImage {
        let mut img = RgbImage::from_pixel(W, H, Rgb([255, 255, 255]));
        let pts: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        let map = |v: f64, log: bool| if log { v.max(1e-9).log10() } else { v };
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(x, y) in &pts {
            x0 = x0.min(map(x, self.log_x));
            x1 = x1.max(map(x, self.log_x));
            y0 = y0.min(map(y, self.log_y));
            y1 = y1.max(map(y, self.log_y));
        }
        if pts.is_empty() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if !self.log_y {
            y0 = y0.min(0.0);
        }
        let pad = |a: f64, b: f64| {
            if (b - a).abs() < 1e-12 {
                (a - 0.5, b + 0.5)
            } else {
                (a - 0.05 * (b - a), b + 0.05 * (b - a))
            }
        };
        let ((x0, x1), (y0, y1)) = (pad(x0, x1), pad(y0, y1));
        let (pw, ph) = ((W - L - R) as f64, (H - T - B) as f64);
        let sx = |x: f64| L as f64 + (map(x, self.log_x) - x0) / (x1 - x0) * pw;
        let sy = |y: f64| (H - B) as f64 - (map(y, self.log_y) - y0) / (y1 - y0) * ph;
        // Grid and ticks: 6 per axis, at round values of the mapped range.
        let grey = [225, 225, 225];
        for k in 0..=5 {
            let fx = x0 + (x1 - x0) * k as f64 / 5.0;
            let fy = y0 + (y1 - y0) * k as f64 / 5.0;
            let (vx, vy) = (
                if self.log_x { 10f64.powf(fx) } else { fx },
                if self.log_y { 10f64.powf(fy) } else { fy },
            );
            let (px, py) = (sx(vx), sy(vy));
            line(&mut img, (px, T as f64), (px, (H - B) as f64), grey, 1);
            line(&mut img, (L as f64, py), ((W - R) as f64, py), grey, 1);
            let label = fmt_tick(vx);
            text(
                &mut img,
                px as i64 - label.len() as i64 * 4,
                (H - B + 8) as i64,
                &label,
                [60, 60, 60],
                1,
            );
            let label = fmt_tick(vy);
            text(
                &mut img,
                L as i64 - 8 - label.len() as i64 * 8,
                py as i64 - 4,
                &label,
                [60, 60, 60],
                1,
            );
        }
        let black = [0, 0, 0];
        line(
            &mut img,
            (L as f64, T as f64),
            (L as f64, (H - B) as f64),
            black,
            2,
        );
        line(
            &mut img,
            (L as f64, (H - B) as f64),
            ((W - R) as f64, (H - B) as f64),
            black,
            2,
        );
        for (k, s) in self.series.iter().enumerate() {
            let mut prev = None;
            for &(x, y) in s
                .points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
            {
                let p = (sx(x), sy(y));
                if let Some(q) = prev {
                    line(&mut img, q, p, s.color, 3);
                }
                line(&mut img, (p.0 - 4.0, p.1), (p.0 + 4.0, p.1), s.color, 5);
                prev = Some(p);
            }
            let ly = T as i64 + 10 + 22 * k as i64;
            line(
                &mut img,
                ((W - R + 15) as f64, ly as f64 + 4.0),
                ((W - R + 40) as f64, ly as f64 + 4.0),
                s.color,
                4,
            );
            text(&mut img, (W - R + 46) as i64, ly, &s.name, black, 1);
        }
        if !self.series_right.is_empty() {
            let rp: Vec<f64> = self
                .series_right
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.1))
                .filter(|v| v.is_finite())
                .collect();
            let (r0, r1) = (
                0.0f64,
                rp.iter().copied().fold(0.0, f64::max).max(1e-9) * 1.08,
            );
            let ry = |y: f64| (H - B) as f64 - (y - r0) / (r1 - r0) * ph;
            let xr = (W - R) as f64;
            line(&mut img, (xr, T as f64), (xr, (H - B) as f64), black, 2);
            for k in 0..=5 {
                let v = r0 + (r1 - r0) * k as f64 / 5.0;
                text(
                    &mut img,
                    xr as i64 + 6,
                    ry(v) as i64 - 4,
                    &fmt_tick(v),
                    [60, 60, 60],
                    1,
                );
            }
            for (k, s) in self.series_right.iter().enumerate() {
                let mut prev: Option<(f64, f64)> = None;
                for &(x, y) in s
                    .points
                    .iter()
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                {
                    let p = (sx(x), ry(y));
                    if let Some(q) = prev {
                        // Dashed: every other 8-pixel stretch.
                        let n = ((p.0 - q.0).hypot(p.1 - q.1) / 8.0).max(1.0) as usize;
                        for i in (0..n).step_by(2) {
                            let (a, b) =
                                (i as f64 / n as f64, ((i + 1) as f64 / n as f64).min(1.0));
                            line(
                                &mut img,
                                (q.0 + (p.0 - q.0) * a, q.1 + (p.1 - q.1) * a),
                                (q.0 + (p.0 - q.0) * b, q.1 + (p.1 - q.1) * b),
                                s.color,
                                3,
                            );
                        }
                    }
                    line(&mut img, (p.0 - 4.0, p.1), (p.0 + 4.0, p.1), s.color, 5);
                    prev = Some(p);
                }
                let ly = T as i64 + 10 + 22 * (self.series.len() + k) as i64;
                line(
                    &mut img,
                    ((W - R + 45) as f64, ly as f64 + 4.0),
                    ((W - R + 60) as f64, ly as f64 + 4.0),
                    s.color,
                    4,
                );
                text(&mut img, (W - R + 64) as i64, ly, &s.name, black, 1);
            }
            // Right-aligned to the image edge, so that a long label is not cut off.
            let rl = format!("{} (dashed, right)", self.y_right_label);
            text(
                &mut img,
                W as i64 - 8 - rl.len() as i64 * 8,
                (T - 18) as i64,
                &rl,
                black,
                1,
            );
        }
        text(&mut img, L as i64, 15, &self.title, black, 2);
        let xl = format!("{}{}", self.x_label, if self.log_x { " (log)" } else { "" });
        text(
            &mut img,
            (L + (W - L - R) / 2) as i64 - xl.len() as i64 * 4,
            (H - 30) as i64,
            &xl,
            black,
            1,
        );
        let yl = format!("{}{}", self.y_label, if self.log_y { " (log)" } else { "" });
        text(&mut img, 8, (T - 18) as i64, &yl, black, 1);
        img
    }
}
