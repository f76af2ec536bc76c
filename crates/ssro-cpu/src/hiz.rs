//! A min-depth pyramid: per tile of `2^L x 2^L` texels the nearest surface depth, for the
//! lane march to skip stretches of samples that cannot block
//! ([`ssro_core::ssro::SkipPlane`]).

use rayon::prelude::*;
use ssro_core::ssro::NO_SURFACE;

/// Levels 1.. of a min-depth pyramid over a depth image (level 0 is the image). Texels
/// without a surface count as `f32::MAX`. Built again for every frame into the same
/// storage.
#[derive(Clone, Debug, Default)]
pub struct MinDepthPyramid {
    /// `(offset, width, height)` of level `L` at index `L - 1`.
    levels: Vec<(usize, u32, u32)>,
    data: Vec<f32>,
    size: (u32, u32),
}

/// Depth as the pyramid counts it.
#[inline(always)]
fn surface_or_max(z: f32) -> f32 {
    if z > NO_SURFACE {
        z
    } else {
        f32::MAX
    }
}

impl MinDepthPyramid {
    /// An empty pyramid; [`MinDepthPyramid::build`] sizes it.
    pub fn new() -> Self {
        Self::default()
    }

    /// Fills the pyramid from a `width x height` depth image, down to one texel. Storage
    /// is allocated only when the size changes.
    pub fn build(&mut self, depth: &[f32], width: u32, height: u32) {
        assert_eq!(depth.len(), (width * height) as usize, "depth image size");
        if self.size != (width, height) {
            self.levels.clear();
            let (mut w, mut h, mut total) = (width, height, 0usize);
            while w > 1 || h > 1 {
                w = w.div_ceil(2);
                h = h.div_ceil(2);
                self.levels.push((total, w, h));
                total += (w * h) as usize;
            }
            self.data = vec![f32::MAX; total];
            self.size = (width, height);
        }
        let (mut src_w, mut src_h) = (width as usize, height as usize);
        for l in 0..self.levels.len() {
            let (off, w, _) = self.levels[l];
            let w = w as usize;
            let (done, rest) = self.data.split_at_mut(off);
            let dst = &mut rest[..w * self.levels[l].2 as usize];
            // Level 1 reads the image, the others the level above.
            let src: &[f32] = if l == 0 {
                depth
            } else {
                let (poff, pw, ph) = self.levels[l - 1];
                &done[poff..poff + (pw * ph) as usize]
            };
            let first = l == 0;
            dst.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
                let (y0, y1) = (2 * y, (2 * y + 1).min(src_h - 1));
                for (x, out) in row.iter_mut().enumerate() {
                    let (x0, x1) = (2 * x, (2 * x + 1).min(src_w - 1));
                    let v = [
                        src[y0 * src_w + x0],
                        src[y0 * src_w + x1],
                        src[y1 * src_w + x0],
                        src[y1 * src_w + x1],
                    ];
                    let v = if first { v.map(surface_or_max) } else { v };
                    *out = v[0].min(v[1]).min(v[2].min(v[3]));
                }
            });
            (src_w, src_h) = (w, self.levels[l].2 as usize);
        }
    }

    /// Number of levels above the image (level 0).
    pub fn levels(&self) -> usize {
        self.levels.len()
    }

    /// Level `l` (`1..=levels()`): its texels, row-major, and its width.
    pub fn level(&self, l: usize) -> (&[f32], u32) {
        let (off, w, h) = self.levels[l - 1];
        (&self.data[off..off + (w * h) as usize], w)
    }

    /// Whether there are no levels (a one-texel image).
    pub fn is_empty(&self) -> bool {
        self.levels.is_empty()
    }

    /// The finest level (at least 1, at most [`MinDepthPyramid::levels`]) whose tiles are
    /// at least `extent` texels wide, so that a box of up to `extent` x `extent` texels
    /// lies in at most 2 x 2 of its tiles.
    pub fn level_for(&self, extent: f32) -> usize {
        (extent.log2().ceil().max(1.0) as usize).min(self.levels.len())
    }

    /// The smallest depth over the 2 x 2 tiles of `level` that hold the corners of the
    /// texel box `x0..=x1`, `y0..=y1` (`f32::MAX` where none has a surface): a bound of
    /// the box's own minimum when `level` is at least [`MinDepthPyramid::level_for`] of
    /// its extent. The lane march reads the same four tiles with gathers
    /// (`lanes::SkipWindow`). Not for an empty pyramid.
    #[inline]
    pub fn min_over(&self, level: usize, x0: u32, y0: u32, x1: u32, y1: u32) -> f32 {
        let (off, w, _) = self.levels[level - 1];
        let (a, b) = ((x0 >> level) as usize, (x1 >> level) as usize);
        let (r0, r1) = (
            off + (y0 >> level) as usize * w as usize,
            off + (y1 >> level) as usize * w as usize,
        );
        let d = &self.data;
        d[r0 + a].min(d[r0 + b]).min(d[r1 + a].min(d[r1 + b]))
    }
}
