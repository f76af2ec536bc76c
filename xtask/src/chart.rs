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

/// Round values for ticks over `[a, b]` (values, not their logarithms): on a linear axis
/// multiples of 1, 2, 2.5 or 5 times a power of ten, about five of them; on a log axis
/// the powers of ten where there are three, else 1-2-5 in each decade where there are
/// four, else 1-1.5-2-3-5-7, and the linear ticks where even those are fewer than three.
fn ticks(a: f64, b: f64, log: bool) -> Vec<f64> {
    let (a, b) = (a.min(b), a.max(b));
    if !(a.is_finite() && b.is_finite()) || b <= a {
        return vec![a];
    }
    if log && a > 0.0 {
        // The coarsest set that gives enough ticks: three powers of ten, or four of 1-2-5.
        let sets: [(&[f64], usize); 3] = [
            (&[1.0], 3),
            (&[1.0, 2.0, 5.0], 4),
            (&[1.0, 1.5, 2.0, 3.0, 5.0, 7.0], 3),
        ];
        for (mantissas, enough) in sets {
            let v: Vec<f64> = (a.log10().floor() as i32..=b.log10().ceil() as i32)
                .flat_map(|e| mantissas.iter().map(move |m| m * 10f64.powi(e)))
                .filter(|&v| v >= a * (1.0 - 1e-9) && v <= b * (1.0 + 1e-9))
                .collect();
            if v.len() >= enough {
                return v;
            }
        }
    }
    let raw = (b - a) / 5.0;
    let p = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|&s| s >= raw)
        .unwrap_or(10.0 * p);
    let first = (a / step - 1e-9).ceil() as i64;
    let last = (b / step + 1e-9).floor() as i64;
    (first..=last).map(|k| k as f64 * step).collect()
}

/// A tick's label, with as many decimals as the ticks' smallest gap needs (`gap` 0 for
/// a lone tick), thousands as `k` and millions as `M`.
fn fmt_tick(v: f64, gap: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let (v, gap, unit) = if v.abs() >= 1e6 {
        (v / 1e6, gap / 1e6, "M")
    } else if v.abs() >= 1e3 {
        (v / 1e3, gap / 1e3, "k")
    } else {
        (v, gap, "")
    };
    // Decimals enough to tell this tick from its neighbours and to show its own value
    // to two significant digits below 1.
    let by_gap = if gap > 0.0 {
        (-(gap * 0.999).log10().floor()).max(0.0) as usize
    } else {
        0
    };
    let by_size = if v.abs() < 1.0 {
        (1.0 - v.abs().log10().floor()) as usize
    } else {
        0
    };
    let d = by_gap.max(by_size);
    if d > 4 {
        return format!("{v:.2e}");
    }
    let s = format!("{v:.d$}");
    // "1.50" -> "1.5", "2.0" -> "2": trailing zeros say nothing here.
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    format!("{s}{unit}")
}

/// The smallest gap between neighbouring ticks, 0 for fewer than two.
fn min_gap(t: &[f64]) -> f64 {
    if t.len() < 2 {
        return 0.0;
    }
    t.windows(2)
        .map(|w| (w[1] - w[0]).abs())
        .fold(f64::INFINITY, f64::min)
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
        // Grid and ticks at round values within the drawn range.
        let grey = [225, 225, 225];
        let unmap = |v: f64, log: bool| if log { 10f64.powf(v) } else { v };
        let xt = ticks(unmap(x0, self.log_x), unmap(x1, self.log_x), self.log_x);
        let yt = ticks(unmap(y0, self.log_y), unmap(y1, self.log_y), self.log_y);
        let (xg, yg) = (min_gap(&xt), min_gap(&yt));
        for &vx in &xt {
            let px = sx(vx);
            line(&mut img, (px, T as f64), (px, (H - B) as f64), grey, 1);
            let label = fmt_tick(vx, xg);
            text(
                &mut img,
                px as i64 - label.len() as i64 * 4,
                (H - B + 8) as i64,
                &label,
                [60, 60, 60],
                1,
            );
        }
        for &vy in &yt {
            let py = sy(vy);
            line(&mut img, (L as f64, py), ((W - R) as f64, py), grey, 1);
            let label = fmt_tick(vy, yg);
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
            let rt = ticks(r0, r1, false);
            let rg = min_gap(&rt);
            for &v in &rt {
                text(
                    &mut img,
                    xr as i64 + 6,
                    ry(v) as i64 - 4,
                    &fmt_tick(v, rg),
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

#[cfg(test)]
mod tests {
    use super::*;

    // Log ticks are 1, 1.5, 2, 3, 5 or 7 times a power of ten; linear ticks are
    // multiples of one step of 1, 2, 2.5 or 5 times a power of ten.
    fn round_ticks(t: &[f64]) -> bool {
        let mantissa = |v: f64| v.abs() / 10f64.powf(v.abs().log10().floor());
        let near = |m: f64, set: &[f64]| set.iter().any(|r| (m - r).abs() < 1e-6);
        let log_set = [1.0, 1.5, 2.0, 3.0, 5.0, 7.0, 10.0];
        if t.iter().all(|&v| v > 0.0 && near(mantissa(v), &log_set)) {
            return true;
        }
        let step = t[1] - t[0];
        near(mantissa(step), &[1.0, 2.0, 2.5, 5.0, 10.0])
            && t.iter()
                .all(|&v| ((v / step) - (v / step).round()).abs() < 1e-6)
            && t.windows(2)
                .all(|w| ((w[1] - w[0]) - step).abs() < 1e-9 * step)
    }

    #[test]
    fn ticks_are_round_values_inside_the_range_and_labelled_apart() {
        // The ranges of the bench's charts: steps 1-16 px, 0.3-5.2 megapixels, 25-650 ms,
        // 6.4k-2.6M triangles, ratios 0-2.2; and ranges within one decade.
        let ranges = [
            (0.87, 18.0, true),
            (0.29, 6.0, true),
            (25.0, 650.0, true),
            (6.0e3, 2.6e6, true),
            (30.0, 449.0, true),
            (6.4, 3000.0, true),
            (1.2, 1.9, true),
            (0.0, 2.2, false),
            (0.0, 7.0, false),
            (-3.0, 41.0, false),
            (0.0, 1.08e-9, false),
        ];
        for (a, b, log) in ranges {
            let t = ticks(a, b, log);
            assert!(
                (3..=12).contains(&t.len()),
                "{a}..{b} (log {log}): {} ticks {t:?}",
                t.len()
            );
            assert!(t.windows(2).all(|w| w[0] < w[1]), "{t:?} not increasing");
            for &v in &t {
                assert!(v >= a - 1e-12 && v <= b + 1e-12, "{v} outside {a}..{b}");
            }
            assert!(round_ticks(&t), "{t:?} are not round values");
            let g = min_gap(&t);
            let labels: Vec<String> = t.iter().map(|&v| fmt_tick(v, g)).collect();
            let mut seen = labels.clone();
            seen.dedup();
            assert_eq!(seen, labels, "labels repeat for {t:?}");
            for (l, &v) in labels.iter().zip(&t) {
                let parsed: f64 = if let Some(n) = l.strip_suffix('k') {
                    n.parse::<f64>().unwrap() * 1e3
                } else if let Some(n) = l.strip_suffix('M') {
                    n.parse::<f64>().unwrap() * 1e6
                } else {
                    l.parse().unwrap()
                };
                assert!(
                    (parsed - v).abs() <= 1e-9 * v.abs().max(1e-12),
                    "label {l} of tick {v}"
                );
            }
        }
        // Less than a decade and a half gets a tick between 200 and 449 ms.
        assert!(ticks(30.0, 449.0, true).iter().any(|&v| v > 200.0));
        // The old ticks, evenly spaced in the log range, were not round.
        assert!(!round_ticks(&[0.87, 1.6, 2.9, 5.4, 10.0, 18.0]));
    }

    #[test]
    fn a_lone_or_empty_range_gives_a_tick_and_no_panic() {
        assert_eq!(ticks(2.0, 2.0, true), vec![2.0]);
        assert_eq!(ticks(f64::NAN, 1.0, false).len(), 1);
        assert_eq!(fmt_tick(1500.0, 500.0), "1.5k");
        assert_eq!(fmt_tick(0.25, 0.25), "0.25");
        assert_eq!(fmt_tick(2.0, 0.5), "2");
        assert_eq!(fmt_tick(1e6, 9e5), "1M");
    }
}
