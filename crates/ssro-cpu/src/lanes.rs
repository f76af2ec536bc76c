//! The CPU's SSRO pass: the set-up on eight pixels and the march on eight samples at once.
//!
//! [`visibility_row`] computes exactly what [`ssro_core::ssro::visibility_with`] computes,
//! bit for bit: per pixel the operations of [`march_start`] (in [`march_starts`], eight
//! pixels to a vector), per sample the same float operations in the same order, only laid
//! out as eight lanes (the `wide` crate's `f32x8`). What differs is the order of *work*,
//! never of results:
//! - a chunk of eight samples is read and tested at once, and the first blocking one in
//!   sample order decides; the samples after it are thrown away. The sample positions of
//!   one march are monotone along its direction (a product and a sum of monotone
//!   roundings), so the samples inside the image are a prefix of the march and the first
//!   one outside ends it, as in the scalar loop;
//! - a blocking sample with a known back is handed to [`passes_behind`], the very function
//!   the scalar march calls;
//! - runs of samples that provably cannot block are not read at all: the nearest depth
//!   over their texels ([`MinDepthPyramid`]) lies behind the pixel's
//!   [`ssro::SkipPlane`].
//!
//! Edge policies other than [`ssro_core::EdgePolicy::Visible`] read beyond the image and
//! go to the scalar march.
//!
//! The eight depth reads of a chunk are one AVX2 gather (`gather`, the workspace's one
//! `unsafe` block, after checking all eight indices against the slice); without AVX2
//! they are eight indexed reads.

use glam::{Vec2, Vec3};
use ssro_core::ssro::{
    self, cone_half_space, march_start, passes_behind, reconstruct_with, DepthLayers, MarchStart,
    RayTable, SkipPlane,
};
use ssro_core::{SsroConstants, Visibility};
use wide::{f32x8, i32x8};

use crate::hiz::MinDepthPyramid;

/// Samples per chunk: one AVX register of `f32`.
pub const LANES: usize = 8;

/// Eight values read one by one, as one vector. With AVX they are inserted in registers:
/// going through memory (`f32x8::new` of an array) stalls on store forwarding, the
/// hottest instruction of the pass in a profile.
#[inline(always)]
fn lanes_of(v: [f32; LANES]) -> f32x8 {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx"))]
    {
        wide::bytemuck::cast(safe_arch::set_m256(
            v[7], v[6], v[5], v[4], v[3], v[2], v[1], v[0],
        ))
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx")))]
    {
        f32x8::new(v)
    }
}

/// The widest pyramid tiles the skip reads, in pixels: chunks of eight samples at steps up
/// to about 4.3 px (6 px along a diagonal). With coarser tiles a box of 2 x 2 tiles
/// rarely lies behind the plane and the tests cost more than they save: measured here on
/// the dragon at step 12, 8-15% slower with the skip than without.
pub const MAX_SKIP_TILE_PX: f32 = 32.0;

/// How many texels a chunk's box spans at most along either axis, for a march at
/// `step_px` whose unit direction has largest component `d_max`: eight samples span
/// `7 step d_max` pixels, and their texels at most two more.
pub fn chunk_extent(step_px: f32, d_max: f32) -> f32 {
    7.0 * step_px * d_max + 2.0
}

/// One row of the SSRO pass: `out[x]` is the [`Visibility`] code of pixel `(x, y)`, as
/// [`ssro::visibility_with`] gives it. The per-pixel set-up runs on eight pixels at once
/// ([`march_starts`]), the march on eight samples at once ([`march_samples`]).
pub fn visibility_row(
    y: u32,
    layers: DepthLayers,
    normals: &[Vec3],
    c: &SsroConstants,
    rays: &RayTable,
    hiz: Option<&MinDepthPyramid>,
    out: &mut [u8],
) {
    let w = c.width;
    let row = (y * w) as usize..((y + 1) * w) as usize;
    let depth = &layers.first[row.clone()];
    let normals = &normals[row];
    if c.edge != ssro::EDGE_VISIBLE {
        // The other edge policies read beyond the image: the scalar march.
        for (x, o) in out.iter_mut().enumerate() {
            *o = ssro::visibility_with(x as u32, y, layers, normals[x], c, rays).code();
        }
        return;
    }
    let hiz = hiz.filter(|h| !h.is_empty());
    let mut x0 = 0usize;
    while x0 < w as usize {
        let n = (w as usize - x0).min(LANES);
        let starts: [Start; LANES] = if n == LANES {
            march_starts(
                x0 as u32,
                y,
                &depth[x0..x0 + LANES],
                &normals[x0..x0 + LANES],
                c,
                rays,
            )
        } else {
            std::array::from_fn(|l| {
                let x = (x0 + l.min(n - 1)) as u32;
                let m = march_start(
                    x,
                    y,
                    depth[x as usize],
                    normals[x as usize],
                    c,
                    rays,
                    &mut (),
                );
                m.map(|m| {
                    let skip = cone_half_space(m.p, m.n, m.cos_t);
                    (m, skip)
                })
            })
        };
        for (l, start) in starts.iter().take(n).enumerate() {
            let x = (x0 + l) as u32;
            out[x as usize] = match start {
                Err(v) => *v,
                Ok((m, skip)) => march_samples(x, y, m, hiz.zip(*skip), layers, c, rays),
            }
            .code();
        }
        x0 += n;
    }
}

/// A pixel's [`MarchStart`] and [`ssro::SkipPlane`], or its verdict.
type Start = Result<(MarchStart, Option<SkipPlane>), Visibility>;

/// The march of one pixel from its start, eight samples at a time, skipping runs of
/// samples that the pyramid shows cannot block.
#[inline]
fn march_samples(
    x: u32,
    y: u32,
    m: &MarchStart,
    skip: Option<(&MinDepthPyramid, SkipPlane)>,
    layers: DepthLayers,
    c: &SsroConstants,
    rays: &RayTable,
) -> Visibility {
    let w = c.width;
    let depth = layers.first;
    let second = if c.layer2 != 0 { layers.second } else { None };
    let splat = f32x8::splat;
    let (wf, hf) = (splat(w as f32), splat(c.height as f32));
    let (xf, yf) = (splat(x as f32), splat(y as f32));
    let zero = splat(0.0);
    let (sx, sy, dx, dy) = (splat(m.s.x), splat(m.s.y), splat(m.d.x), splat(m.d.y));
    let (jv, step) = (splat(m.j), splat(c.step_px));
    let (px, py, pz) = (splat(m.p.x), splat(m.p.y), splat(m.p.z));
    let (nx, ny, nz) = (splat(m.n.x), splat(m.n.y), splat(m.n.z));
    let (cos_t, radius) = (splat(m.cos_t), splat(c.radius));
    let (one, two, half) = (splat(1.0), splat(2.0), splat(0.5));
    let (ptx, pty) = (splat(c.tx), splat(c.ty));
    let lane = f32x8::new([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
    let wi = i32x8::splat(w as i32);
    let window = skip.and_then(|(h, sp)| SkipWindow::new(m, c, h, sp));
    let (mut pass_bits, mut leave_bits, mut win_end) = (0u32, 0u32, 0u32);
    let mut i0 = 0u32;
    while i0 < m.count {
        // Empty space: the next eight chunks are tested at once (one chunk per lane), so
        // that whether to read a chunk is a bit ready long before it is needed, not a
        // branch on a long chain of arithmetic. The first chunk holds the pixel's own
        // neighbourhood and rarely passes: it is read without a test.
        if let Some(win) = &window {
            if i0 >= LANES as u32 {
                if i0 >= win_end {
                    (pass_bits, leave_bits) = win.test(m, c, i0);
                    win_end = i0 + (LANES * LANES) as u32;
                }
                let k = (i0 + (LANES * LANES) as u32 - win_end) / LANES as u32;
                if pass_bits >> k & 1 != 0 {
                    if leave_bits >> k & 1 != 0 {
                        break;
                    }
                    i0 += LANES as u32;
                    continue;
                }
            }
        }
        // Sample positions `s + (i + j) step d` (`i` is exact in f32) and their texels.
        let a = (splat(i0 as f32) + lane + jv) * step;
        let tx = (sx + a * dx).floor();
        let ty = (sy + a * dy).floor();
        let inside = tx.simd_ge(zero) & ty.simd_ge(zero) & tx.simd_lt(wf) & ty.simd_lt(hf);
        let own = tx.simd_eq(xf) & ty.simd_eq(yf);
        let reads = inside & !own;
        // The reads (lanes that read nothing read the own pixel, and are masked below).
        let (fx, fy) = (reads.select(tx, xf), reads.select(ty, yf));
        let (cx, cy) = (fx.fast_trunc_int(), fy.fast_trunc_int());
        let texel = (cy * wi + cx).to_array();
        let (cxa, cya) = (cx.to_array(), cy.to_array());
        let z = gather::gather(depth, cy * wi + cx);
        // The texels' pixel rays, operation for operation as `pixel_center_ndc` and the
        // `RayTable` compute them (cheaper here than 16 more reads).
        let ux = ((two * (fx + half)) / wf - one) * ptx;
        let vy = (one - (two * (fy + half)) / hf) * pty;
        // `reconstruct_with(..) - p` and `is_blocked`, operation for operation.
        let wx = ux * z - px;
        let wy = vy * z - py;
        let wz = -z - pz;
        let len = (wx * wx + wy * wy + wz * wz).sqrt();
        let dot = nx * wx + ny * wy + nz * wz;
        let hit = reads & z.simd_gt(zero) & len.simd_le(radius) & dot.simd_gt(cos_t * len);
        // Only samples `i < count` exist.
        let left = m.count - i0;
        let exist = if left >= LANES as u32 {
            0xff
        } else {
            (1u32 << left) - 1
        };
        let mut blocked = hit.to_bitmask() & exist;
        // The first blocking sample decides, unless the ray passes behind it.
        while blocked != 0 {
            let l = blocked.trailing_zeros() as usize;
            blocked &= blocked - 1;
            let (bx, by) = (cxa[l] as u32, cya[l] as u32);
            let at = |zz: f32| reconstruct_with(rays, bx, by, zz);
            if !passes_behind(
                m,
                z.to_array()[l],
                texel[l] as usize,
                second,
                c,
                at,
                &mut (),
            ) {
                return Visibility::Occluded;
            }
        }
        // Samples inside the image are a prefix of the march: past the border, done.
        if inside.to_bitmask() != 0xff {
            break;
        }
        i0 += LANES as u32;
    }
    Visibility::Visible
}

/// The empty-space test of eight chunks of one pixel's march at once: for each, whether
/// none of its samples can block ([`SkipPlane::region_cannot_block`] over the pyramid
/// tiles that hold its texels, the same arithmetic on eight lanes), and whether its last
/// sample is outside the image (the march ends there).
struct SkipWindow<'a> {
    /// The pyramid level whose tiles are at least as wide as any chunk's texel box, so
    /// that a box spans at most 2 x 2 tiles, its storage and width in tiles.
    level: i32,
    tiles: &'a [f32],
    tiles_w: i32,
    plane: SkipPlane,
}

impl<'a> SkipWindow<'a> {
    /// `None` where a chunk's box needs tiles wider than [`MAX_SKIP_TILE_PX`].
    fn new(
        m: &MarchStart,
        c: &SsroConstants,
        h: &'a MinDepthPyramid,
        plane: SkipPlane,
    ) -> Option<Self> {
        let extent = chunk_extent(c.step_px, m.d.x.abs().max(m.d.y.abs()));
        if extent > MAX_SKIP_TILE_PX {
            return None;
        }
        let level = h.level_for(extent);
        let (tiles, tiles_w) = h.level(level);
        Some(SkipWindow {
            level: level as i32,
            tiles,
            tiles_w: tiles_w as i32,
            plane,
        })
    }

    /// Bits `k` of `(pass, leave)` for the chunk of samples `i0 + 8k ..= i0 + 8k + 7`.
    #[inline]
    fn test(&self, m: &MarchStart, c: &SsroConstants, i0: u32) -> (u32, u32) {
        let splat = f32x8::splat;
        let (zero, one, two, half) = (splat(0.0), splat(1.0), splat(2.0), splat(0.5));
        let k = f32x8::new([0.0, 8.0, 16.0, 24.0, 32.0, 40.0, 48.0, 56.0]);
        let first = splat(i0 as f32) + k;
        let exist = first.simd_lt(splat(m.count as f32));
        let last = (first + splat(7.0)).min(splat((m.count - 1) as f32));
        // First and last positions, as the lanes compute them: the samples between lie
        // in their bounding box (positions are monotone).
        let (jv, step) = (splat(m.j), splat(c.step_px));
        let (sx, sy, dx, dy) = (splat(m.s.x), splat(m.s.y), splat(m.d.x), splat(m.d.y));
        let (a, b) = ((first + jv) * step, (last + jv) * step);
        let (ax, ay) = ((sx + a * dx).floor(), (sy + a * dy).floor());
        let (bx, by) = ((sx + b * dx).floor(), (sy + b * dy).floor());
        let (wm, hm) = (splat((c.width - 1) as f32), splat((c.height - 1) as f32));
        let inside = bx.simd_ge(zero) & by.simd_ge(zero) & bx.simd_le(wm) & by.simd_le(hm);
        // The box clamped to the image: the texels in it that the samples read.
        let (lx, ly) = (ax.min(bx).max(zero), ay.min(by).max(zero));
        let (hx, hy) = (ax.max(bx).min(wm), ay.max(by).min(hm));
        let nonempty = lx.simd_le(hx) & ly.simd_le(hy);
        let (lxi, lyi) = (
            lx.fast_trunc_int() >> self.level,
            ly.fast_trunc_int() >> self.level,
        );
        let (hxi, hyi) = (
            hx.fast_trunc_int() >> self.level,
            hy.fast_trunc_int() >> self.level,
        );
        let tw = i32x8::splat(self.tiles_w);
        let (r0, r1) = (lyi * tw, hyi * tw);
        // Empty boxes read tile 0 and are masked below.
        let ok: i32x8 = wide::bytemuck::cast(nonempty);
        let at = |r: i32x8, cc: i32x8| gather::gather(self.tiles, ok & (r + cc));
        let zmin = at(r0, lxi)
            .min(at(r0, hxi))
            .min(at(r1, lxi).min(at(r1, hxi)));
        // The box corner of the largest m.q, its pixel ray computed as the `RayTable`'s.
        let sp = &self.plane;
        let ux = |x: f32x8| ((two * (x + half)) / splat(c.width as f32) - one) * splat(c.tx);
        let vy = |y: f32x8| (one - (two * (y + half)) / splat(c.height as f32)) * splat(c.ty);
        let qx = ux(if sp.m.x > 0.0 { hx } else { lx });
        let qy = vy(if sp.m.y > 0.0 { ly } else { hy });
        let mq = splat(sp.m.x) * qx + splat(sp.m.y) * qy - splat(sp.m.z);
        let behind = mq.simd_le(zero) & (zmin * mq).simd_lt(splat(sp.limit));
        let pass = exist & nonempty & (zmin.simd_eq(splat(f32::MAX)) | behind);
        (pass.to_bitmask(), (!inside).to_bitmask())
    }
}

/// [`march_start`] and [`cone_half_space`] of the eight pixels `x0..x0 + 8` of row `y`
/// at once: every operation of the scalar functions, in their order, on eight lanes
/// (a test holds them equal bit for bit). `depth` and `normals` are those eight pixels'.
#[inline]
fn march_starts(
    x0: u32,
    y: u32,
    depth: &[f32],
    normals: &[Vec3],
    c: &SsroConstants,
    rays: &RayTable,
) -> [Start; LANES] {
    let splat = f32x8::splat;
    let (zero, one, two) = (splat(0.0), splat(1.0), splat(2.0));
    // `f32::max(v, 0.0)` for what these lanes can hold (NaN gives 0 as there).
    let max0 = |v: f32x8| v.simd_gt(zero).select(v, zero);
    let z = f32x8::new(depth[..LANES].try_into().expect("eight pixels"));
    let surface = z.simd_gt(splat(ssro::NO_SURFACE));
    // reconstruct_with
    let cols = &rays.columns()[x0 as usize..x0 as usize + LANES];
    let ux = f32x8::new(cols.try_into().expect("eight columns"));
    let (px, py, pz) = (ux * z, splat(rays.rows()[y as usize]) * z, -z);
    // n = normal.normalize()
    let flat: &[f32] = wide::bytemuck::cast_slice(&normals[..LANES]);
    let xyz = i32x8::new([0, 3, 6, 9, 12, 15, 18, 21]);
    let nx = gather::gather(flat, xyz);
    let ny = gather::gather(flat, xyz + i32x8::splat(1));
    let nz = gather::gather(flat, xyz + i32x8::splat(2));
    let r = one / (nx * nx + ny * ny + nz * nz).sqrt();
    let (nx, ny, nz) = (nx * r, ny * r, nz * r);
    // v = (-p).normalize(), cos_a = n.v
    let (vx, vy, vz) = (-px, -py, -pz);
    let r = one / (vx * vx + vy * vy + vz * vz).sqrt();
    let (vx, vy, vz) = (vx * r, vy * r, vz * r);
    let cos_a = nx * vx + ny * vy + nz * vz;
    // blocking_threshold
    let occluded = !cos_a.simd_gt(zero);
    let within_bias = cos_a.simd_ge(splat(c.cos_bias));
    let sin_a = max0(one - cos_a * cos_a).sqrt();
    let cos_t = cos_a * splat(c.cos_bias) + sin_a * splat(c.sin_bias);
    // march_direction
    let zz = -pz;
    let dx = nx + nz * px / zz;
    let dy = -(ny + nz * py / zz);
    let dlen = (dx * dx + dy * dy).sqrt();
    let no_dir = dlen.simd_lt(splat(ssro::MIN_MARCH_DIR));
    let (dx, dy) = (dx / dlen, dy / dlen);
    // start_offset (integer hashing: per pixel)
    let j = lanes_of(std::array::from_fn(|l| {
        ssro::start_offset(x0 + l as u32, y, c)
    }));
    // march_limit
    let len = (px * px + py * py + pz * pz).sqrt();
    let sin_delta = splat(c.radius) / len;
    let mut unbounded = !sin_delta.simd_lt(one);
    let cos_delta = (one - sin_delta * sin_delta).sqrt();
    let cos_lim = cos_delta * splat(c.cos_margin) - sin_delta * splat(c.sin_margin);
    unbounded |= !cos_lim.simd_gt(zero);
    let (x0x, x0y, x0z) = (px / zz, py / zz, pz / zz);
    let ex = two * dx * splat(c.tx) / splat(c.width as f32);
    let ey = splat(-2.0) * dy * splat(c.ty) / splat(c.height as f32);
    let a = x0x * x0x + x0y * x0y + x0z * x0z;
    let b = x0x * ex + x0y * ey + x0z * zero;
    let ee = ex * ex + ey * ey + zero * zero;
    let s2 = one - cos_lim * cos_lim;
    let qa = b * b - cos_lim * cos_lim * a * ee;
    unbounded |= !qa.simd_lt(zero);
    let qb = two * a * b * s2;
    let qc = a * a * s2;
    let t_max = (-qb - max0(qb * qb - splat(4.0) * qa * qc).sqrt()) / (two * qa);
    let n = (t_max / splat(c.step_px) - j).floor() + two;
    unbounded |= !n.simd_lt(splat(c.max_samples as f32));
    let count = max0(n).fast_trunc_int().to_array();
    // cone_half_space
    let tx = nx * cos_a - vx;
    let ty = ny * cos_a - vy;
    let tz = nz * cos_a - vz;
    let tl = (tx * tx + ty * ty + tz * tz).sqrt();
    let flat = !tl.simd_gt(splat(1e-6));
    let (tx, ty, tz) = (tx / tl, ty / tl, tz / tl);
    let sin_t = max0(one - cos_t * cos_t).sqrt();
    let (se, ce) = (splat(ssro::SKIP_SIN), splat(ssro::SKIP_COS));
    let cos_w = cos_t * ce - sin_t * se;
    let sin_w = sin_t * ce + cos_t * se;
    let no_plane = flat | !cos_w.simd_gt(splat(0.01));
    let (mx, my, mz) = (
        sin_w * nx - cos_w * tx,
        sin_w * ny - cos_w * ty,
        sin_w * nz - cos_w * tz,
    );
    let limit = (mx * px + my * py + mz * pz) - splat(1e-4) * len;

    let arr = |v: f32x8| v.to_array();
    let (px, py, pz, nx, ny, nz) = (arr(px), arr(py), arr(pz), arr(nx), arr(ny), arr(nz));
    let (cos_t, dx, dy, j) = (arr(cos_t), arr(dx), arr(dy), arr(j));
    let (mx, my, mz, limit) = (arr(mx), arr(my), arr(mz), arr(limit));
    let (surface, occluded, within_bias, no_dir, unbounded, no_plane) = (
        surface.to_bitmask(),
        occluded.to_bitmask(),
        within_bias.to_bitmask(),
        no_dir.to_bitmask(),
        unbounded.to_bitmask(),
        no_plane.to_bitmask(),
    );
    std::array::from_fn(|l| {
        let bit = |mask: u32| mask >> l & 1 != 0;
        if !bit(surface) {
            return Err(Visibility::NoSurface);
        }
        if bit(occluded) {
            return Err(Visibility::Occluded);
        }
        if bit(within_bias) || bit(no_dir) {
            return Err(Visibility::Visible);
        }
        let x = x0 + l as u32;
        let p = Vec3::new(px[l], py[l], pz[l]);
        let m = MarchStart {
            p,
            n: Vec3::new(nx[l], ny[l], nz[l]),
            cos_t: cos_t[l],
            d: Vec2::new(dx[l], dy[l]),
            s: Vec2::new(x as f32 + 0.5, y as f32 + 0.5),
            j: j[l],
            count: if bit(unbounded) {
                c.max_samples
            } else {
                count[l] as u32
            },
        };
        let skip = (!bit(no_plane)).then(|| SkipPlane {
            m: Vec3::new(mx[l], my[l], mz[l]),
            limit: limit[l],
        });
        Ok((m, skip))
    })
}

/// Eight reads from a slice at once.
mod gather {
    use wide::{f32x8, i32x8};

    /// `[data[idx[0]], .., data[idx[7]]]`; panics if an index is out of bounds, as
    /// indexing does. With AVX2 one `vgatherdps` after checking all eight indices at once.
    #[inline(always)]
    #[allow(unsafe_code)]
    pub fn gather(data: &[f32], idx: i32x8) -> f32x8 {
        #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
        {
            let len = i32::try_from(data.len()).expect("fewer than 2^31 texels");
            let ok = idx.simd_ge(i32x8::ZERO) & idx.simd_lt(i32x8::splat(len));
            assert!(ok.all(), "gather index out of bounds");
            let v: safe_arch::m256i = wide::bytemuck::cast(idx);
            // SAFETY: AVX2 is enabled at compile time, and every one of the eight indices
            // was just checked to lie in `0..data.len()`, so each 4-byte read is inside
            // `data`.
            let r = unsafe { std::arch::x86_64::_mm256_i32gather_ps::<4>(data.as_ptr(), v.0) };
            wide::bytemuck::cast(safe_arch::m256(r))
        }
        #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
        {
            let i = idx.to_array();
            f32x8::new(std::array::from_fn(|l| data[i[l] as usize]))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::gather::gather;
    use wide::i32x8;

    #[test]
    fn gather_reads_what_indexing_reads() {
        let data: Vec<f32> = (0..100).map(|i| i as f32 * 0.5).collect();
        let idx = [0, 99, 3, 3, 50, 7, 98, 1];
        let got = gather(&data, i32x8::new(idx)).to_array();
        assert_eq!(got, idx.map(|i| data[i as usize]));
    }

    #[test]
    #[should_panic(expected = "out of bounds")]
    fn gather_past_the_end_panics() {
        let data = [1.0f32; 8];
        gather(&data, i32x8::new([0, 1, 2, 3, 4, 5, 6, 8]));
    }

    #[test]
    #[should_panic(expected = "out of bounds")]
    fn gather_below_zero_panics() {
        let data = [1.0f32; 8];
        gather(&data, i32x8::new([0, 1, 2, -1, 4, 5, 6, 7]));
    }
}
