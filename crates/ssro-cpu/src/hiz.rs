//! Min-depth tiles: for tiles of `2^s x 2^s` texels and every run of up to [`SPAN`] x
//! [`SPAN`] of them, the nearest surface depth over the run. The lane march bounds the
//! depth over any box of texels with one read, and skips stretches of samples that cannot
//! block ([`ssro_core::ssro::SkipPlane`]).
//!
//! A box is bounded by the tiles that hold it, rounded out to whole tiles, rather than by
//! the 2 x 2 tiles of a coarser level that a min-depth pyramid reads: more tests pass
//! (on the nave 74% against 64%, when the tiles replaced the pyramid), and a test is one
//! gather instead of four. The tiles are `f32` and hold only the nearest depth: tiles in
//! 16 bits, shorter runs and farthest-depth tiles beside them were each no faster
//! (`crates/ssro-cpu/PERFORMANCE.md`, "Empty-space tests" and "Dropped: layout and
//! memory").
//!
//! The GPU pass builds the same tiles (`tiles_base` and `tiles_runs` in
//! `shaders/ssro.wgsl`) and reads them in `skip_window`.

use rayon::prelude::*;
use ssro_core::ssro::{self, NO_SURFACE};

/// The most tiles, along either axis, of a box that [`MinDepthTiles::min_over`] bounds
/// ([`ssro::SKIP_TILE_SPAN`]).
pub const SPAN: u32 = ssro::SKIP_TILE_SPAN;

/// The largest tiles, as a power of two ([`ssro::SKIP_MAX_SHIFT`]).
pub const MAX_SHIFT: u32 = ssro::SKIP_MAX_SHIFT;

/// For tiles of `2^shift` texels and every run of `a x b` of them (`a, b` in `1..=SPAN`)
/// that starts at tile `(tx, ty)`: the nearest surface depth over those texels, or
/// `f32::MAX` where none has a surface. Built again for every frame into the same storage.
#[derive(Clone, Debug, Default)]
pub struct MinDepthTiles {
    shift: u32,
    tiles_w: u32,
    tiles_h: u32,
    /// `SPAN * SPAN` planes of `tiles_w * tiles_h` values; plane `(a - 1) * SPAN + b - 1`
    /// holds the runs of `a` tiles across and `b` down.
    data: Vec<f32>,
}

/// Depth as the tiles count it.
#[inline(always)]
fn surface_or_max(z: f32) -> f32 {
    if z > NO_SURFACE {
        z
    } else {
        f32::MAX
    }
}

impl MinDepthTiles {
    /// Empty tiles; [`MinDepthTiles::build`] sizes them.
    pub fn new() -> Self {
        Self::default()
    }

    /// Fills the tiles of `2^shift` texels (`shift` at most [`MAX_SHIFT`], as
    /// [`ssro::skip_tile_shift`] gives it) from a `width x height` depth image. Storage
    /// is allocated only when it grows.
    pub fn build(&mut self, depth: &[f32], width: u32, height: u32, shift: u32) {
        assert_eq!(depth.len(), (width * height) as usize, "depth image size");
        assert!(shift <= MAX_SHIFT, "tiles of 2^{shift} texels");
        let t = 1usize << shift;
        let (tw, th) = (width.div_ceil(t as u32), height.div_ceil(t as u32));
        (self.shift, self.tiles_w, self.tiles_h) = (shift, tw, th);
        let plane = (tw * th) as usize;
        self.data.resize(plane * (SPAN * SPAN) as usize, f32::MAX);
        let (tw, th, w) = (tw as usize, th as usize, width as usize);
        let span = SPAN as usize;
        // Plane (1, 1): each tile's own minimum.
        self.data[..plane]
            .par_chunks_mut(tw)
            .enumerate()
            .for_each(|(ty, row)| {
                let rows = ty * t..((ty + 1) * t).min(height as usize);
                // Columns in blocks of whole tiles: first the minimum down each column
                // (elementwise, so it vectorizes), then across each tile.
                const BLOCK: usize = 1 << MAX_SHIFT;
                for (bx, out) in row.chunks_mut(BLOCK / t).enumerate() {
                    let x0 = bx * BLOCK;
                    let n = BLOCK.min(w - x0);
                    let mut col = [f32::MAX; BLOCK];
                    for y in rows.clone() {
                        let line = &depth[y * w + x0..y * w + x0 + n];
                        for (c, &z) in col.iter_mut().zip(line) {
                            *c = c.min(surface_or_max(z));
                        }
                    }
                    for (o, tile) in out.iter_mut().zip(col[..n].chunks(t)) {
                        *o = tile.iter().copied().fold(f32::MAX, f32::min);
                    }
                }
            });
        // Runs across: plane (a, 1) from (a - 1, 1) and the tile a - 1 further right.
        // Runs down: plane (a, b) from (a, b - 1) and plane (a, 1) b - 1 rows lower. Runs
        // that would leave the image are clamped to it; no box in the image reads them.
        let at = |a: usize, b: usize| ((a - 1) * span + b - 1) * plane;
        for a in 1..=span {
            for b in 1..=span {
                if a == 1 && b == 1 {
                    continue;
                }
                let (src, dst) = self.data.split_at_mut(at(a, b));
                let dst = &mut dst[..plane];
                let (prev, one, di, dj) = if b == 1 {
                    (at(a - 1, 1), at(1, 1), a - 1, 0)
                } else {
                    (at(a, b - 1), at(a, 1), 0, b - 1)
                };
                let (prev, one) = (&src[prev..prev + plane], &src[one..one + plane]);
                // Serial: the planes are small, and one rayon task per row cost more
                // than the work.
                for (ty, out) in dst.chunks_mut(tw).enumerate() {
                    let prev = &prev[ty * tw..(ty + 1) * tw];
                    let oy = (ty + dj).min(th - 1);
                    let one = &one[oy * tw..(oy + 1) * tw];
                    // Images fewer than `di` tiles wide have no such tile: all clamp.
                    let n = tw.saturating_sub(di);
                    for ((o, &p), &q) in out[..n].iter_mut().zip(prev).zip(&one[di.min(tw)..]) {
                        *o = p.min(q);
                    }
                    for (o, &p) in out[n..].iter_mut().zip(&prev[n..]) {
                        *o = p.min(one[tw - 1]);
                    }
                }
            }
        }
    }

    /// Whether nothing is built yet.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// The tile size as a power of two, the width in tiles and all planes' values, as
    /// the lanes read them (`lanes::SkipWindow`): a run of `a x b` tiles from `(tx, ty)`
    /// is at `((a - 1) SPAN + b - 1) plane + ty tiles_w + tx`, `plane` being
    /// `tiles_w * tiles_h`.
    pub fn layout(&self) -> (u32, u32, u32, &[f32]) {
        (self.shift, self.tiles_w, self.tiles_h, &self.data)
    }

    /// The smallest depth over the tiles that hold the texel box `x0..=x1`, `y0..=y1`
    /// (`f32::MAX` where none has a surface), a bound of the box's own minimum; `None`
    /// where the box spans more than [`SPAN`] tiles along an axis.
    #[inline]
    pub fn min_over(&self, x0: u32, y0: u32, x1: u32, y1: u32) -> Option<f32> {
        let s = self.shift;
        let (tx, ty) = (x0 >> s, y0 >> s);
        let (a, b) = ((x1 >> s) - tx, (y1 >> s) - ty);
        if a >= SPAN || b >= SPAN {
            return None;
        }
        let plane = self.tiles_w * self.tiles_h;
        Some(self.data[((a * SPAN + b) * plane + ty * self.tiles_w + tx) as usize])
    }
}
