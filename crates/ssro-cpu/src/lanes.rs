//! The CPU's SSRO pass, [`LANES`] pixels at once (16 with AVX2 or AVX-512, else 8), a block
//! [`BLOCK_W`] wide and [`BAND`] high: their set-up on the lanes, then their marches in
//! lockstep, one pixel per lane.
//!
//! [`visibility_band`] computes exactly what [`ssro_core::ssro::visibility_with`] computes,
//! bit for bit: per pixel the operations of [`march_start`] (in `march_starts`), per
//! sample the same float operations in the same order, only laid out as lanes ([`F32s`],
//! the `wide` crate's `f32x16` or `f32x8`). What differs is the order of *work*, never of
//! results:
//! - step `i` of `march_group` reads and tests sample `i` of each of the block's pixels;
//!   a lane stops at its pixel's first blocking sample, at its first sample outside the
//!   image and after its last, as the scalar loop does, and the group stops when every
//!   lane has. Neighbours march along nearly the same line, so one step's reads are near
//!   each other in the image (why this is faster than marching eight samples of one
//!   pixel is my reading; only the times were measured). A square block keeps its
//!   pixels closer together than a row of 16: their marches end and pass the
//!   empty-space test more alike, so fewer steps are taken with lanes idle or for one
//!   lane's sake (nave: 2.37M group steps in rows of 16, 1.71M in blocks of 4 x 4);
//! - a sample that falls on the pixel's own texel is tested where the scalar loop passes
//!   over it: its `w` is exactly zero (the same operations give `P`), so it never blocks;
//! - a step's samples first meet a cheaper, wider form of the blocked test (`Screen`),
//!   which every sample that blocks passes; the exact test runs on the steps where some
//!   lane passes it;
//! - a blocking sample with a known back is handed to [`passes_behind`], the very function
//!   the scalar march calls;
//! - runs of steps in which no lane's sample can block are not taken: for every lane, the
//!   nearest depth over the texels of its next [`WINDOW`] samples ([`MinDepthTiles`])
//!   lies behind its pixel's [`ssro::SkipPlane`], deeper than its radius reaches, or,
//!   along every ray of their box, beyond the ball of that radius ([`ssro::SkipBall`]);
//!   after such a run, the next test covers [`LONG_WINDOW`] samples first;
//! - before a group's first step, its lanes are *probed*: each tests the one sample at
//!   the step just past where the same lane of the block to its left, and then of the
//!   block above, found its blocker ([`Guesses`]), and then the step after the latest at
//!   which these probes found one. A lane whose probed sample blocks is occluded and
//!   marches no further. Where no sample has a known back and the edge
//!   policy is [`ssro_core::EdgePolicy::Visible`], a pixel is occluded exactly when some
//!   sample of its march blocks, whichever is tested first (see [`ssro::march`]): the
//!   scalar march would have stopped at that sample or before it. Neighbours' blockers
//!   lie at nearly the same steps, and a ray that goes behind a surface usually stays
//!   behind it for several samples, so the guess one step later rarely misses (nave:
//!   0.69M group steps with the probes, 1.27M without).
//!
//! The G-buffer's per-pixel check ([`GBuffer::pixel_is_valid`]) is made on the values the
//! set-up reads, not in a pass of its own; a band that fails it is handed back for
//! [`GBuffer::validate_pixels`] to name the pixel.
//!
//! Edge policies other than [`ssro_core::EdgePolicy::Visible`] read beyond the image and
//! go to the scalar march.
//!
//! Scattered reads are in `mod gather`, the workspace's one `unsafe` code. A step's
//! depths (`Texels::read`) are one masked gather (one `vgatherdps` with AVX-512, two with
//! AVX2) or [`LANES`] reads without bounds checks, as [`DepthReads`] says: the march is
//! compiled once for each, and the pass chooses one per CPU as measured (the gather on
//! CPUs with AVX-512 not made by AMD, lane reads elsewhere). Each lies in the image by
//! construction (a position inside the image has a texel inside it), and lanes that do
//! not march or whose sample is outside the image give 0.0. The empty-space tests' tile
//! minima are one masked gather (indexed reads without AVX2), every index checked against
//! the slice (`gather_masked`). The set-up's own reads (a block's depths, pixel rays and
//! normals) are rows of [`BLOCK_W`] values, not gathers (`block_values`). The lane count
//! is fixed when the crate is compiled, by `target_feature = "avx2"`: the workspace
//! builds for the CPU that builds it (`.cargo/config.toml`).
//!
//! Why each choice was made, with the numbers, and what was measured and dropped:
//! `crates/ssro-cpu/PERFORMANCE.md`. In short, on the 2-core VMs we measure on, cache
//! misses on the depth are about a quarter of a group step, and the first [`WINDOW`]
//! steps of each march, which no empty-space test precedes, are 38-77% of the steps.

use glam::{Vec2, Vec3};
use ssro_core::ssro::{
    self, cone_half_space, march_start, passes_behind, reconstruct_with, DepthLayers, MarchStart,
    RayTable,
};
use ssro_core::{GBuffer, SsroConstants, Visibility};

/// [`LANES`] `f32`s: the `wide` crate's sixteen lanes where the build has AVX2 (one
/// AVX-512 register, or two AVX ones), else its eight (one AVX register, or two SSE ones).
#[cfg(target_feature = "avx2")]
pub type F32s = wide::f32x16;
/// [`LANES`] `i32`s, as [`F32s`].
#[cfg(target_feature = "avx2")]
pub type I32s = wide::i32x16;
/// [`LANES`] `f32`s: the `wide` crate's sixteen lanes where the build has AVX2 (one
/// AVX-512 register, or two AVX ones), else its eight (one AVX register, or two SSE ones).
#[cfg(not(target_feature = "avx2"))]
pub type F32s = wide::f32x8;
/// [`LANES`] `i32`s, as [`F32s`].
#[cfg(not(target_feature = "avx2"))]
pub type I32s = wide::i32x8;

use crate::hiz::{MinDepthTiles, SPAN};

/// Pixels marched together: 16 with AVX2 or AVX-512, else 8. Sixteen lanes take about
/// half the group steps of eight. In one AVX-512 register they beat eight in one AVX
/// register on both AVX-512 VMs we measured on (the cathedral 59-72 against 90-99 ms on
/// the EPYC); in two AVX registers, on an AVX2 EPYC (Zen 3), they took 0.88-0.91 of
/// eight lanes' time on the dragon, 0.94-0.99 on the cathedral and 0.91-1.05 on the nave
/// (medians of 10 to 14 process pairs, four runs; PERFORMANCE.md, "Lanes and blocks").
#[cfg(target_feature = "avx2")]
pub const LANES: usize = 16;
/// Pixels marched together: 16 with AVX2 or AVX-512, else 8 (in two SSE registers, or
/// one AVX register where the build has AVX but not AVX2). A 4-lane SSE build was slower
/// than eight lanes (PERFORMANCE.md, "Lanes and blocks").
#[cfg(not(target_feature = "avx2"))]
pub const LANES: usize = 8;

/// How the march reads a step's depths: the same values either way, at different costs
/// on different CPUs. [`DepthReads::for_this_cpu`] (the default) chooses by what was
/// measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DepthReads {
    /// One masked gather: one `vgatherdps` with AVX-512, two (a half each) with AVX2,
    /// indexed reads without them.
    Gather,
    /// Lane by lane, the values put into the vector in registers.
    Lanes,
}

impl DepthReads {
    /// [`DepthReads::Gather`] with AVX-512 on a CPU not made by AMD, else
    /// [`DepthReads::Lanes`]. What was measured (PERFORMANCE.md, "A step's depths", has
    /// the runs):
    /// - AVX-512 (16 lanes in one register): on an AMD EPYC (Zen 4), lane reads took
    ///   0.84-0.93 of the gather's time (median per-rep ratios, four runs of 21 reps in
    ///   both orders); on a Xeon the gather was 7-13% faster, measured before lane reads
    ///   were made in registers.
    /// - AVX2 (16 lanes in two registers): on an AMD EPYC (Zen 3), the two gathers took
    ///   1.01-1.06 of the lane reads' time (21 reps in both orders). Intel CPUs with AVX2
    ///   only have lane reads too, unmeasured either way.
    pub fn for_this_cpu() -> Self {
        if cfg!(target_feature = "avx512f") && !gather::made_by_amd() {
            DepthReads::Gather
        } else {
            DepthReads::Lanes
        }
    }
}

impl Default for DepthReads {
    /// [`DepthReads::for_this_cpu`].
    fn default() -> Self {
        Self::for_this_cpu()
    }
}

/// Consecutive samples of each lane that one empty-space test covers (`SkipWindow`,
/// [`ssro::SKIP_WINDOW`]).
pub const WINDOW: u32 = ssro::SKIP_WINDOW;

/// The samples of the test that follows one that passed: twice [`WINDOW`], on tiles sized
/// for it ([`SkipTiles::long`]); where it fails, the [`WINDOW`] test follows at once.
/// Empty space comes in long runs: against [`WINDOW`] tests alone the nave took 0.91 of
/// the time. Checked again against a copy of the pass without them, beside an A/A
/// control, the nave's gain was 5-7%; the cathedral's (0.94-0.96 at first) was within
/// the control's bias (PERFORMANCE.md, "Empty-space tests").
pub const LONG_WINDOW: u32 = ssro::SKIP_LONG_WINDOW;

/// [`LANES`] values made one by one, as one vector. With AVX2 they are inserted in
/// registers (in halves of eight, which AVX-512 then joins): going through memory
/// (`F32s::new` of an array) stalled on store forwarding when this was written.
#[inline(always)]
fn lanes_of(v: [f32; LANES]) -> F32s {
    #[cfg(all(target_arch = "x86_64", target_feature = "avx512f"))]
    {
        use safe_arch::{cast_m256d_to_m512d, insert_m256d_to_m512d, m256d, set_m256};
        let lo = set_m256(v[7], v[6], v[5], v[4], v[3], v[2], v[1], v[0]);
        let hi = set_m256(v[15], v[14], v[13], v[12], v[11], v[10], v[9], v[8]);
        // As doubles only to join the halves (`vinsertf64x4` needs no AVX-512DQ).
        let lo = cast_m256d_to_m512d(wide::bytemuck::cast::<_, m256d>(lo));
        let both = insert_m256d_to_m512d::<1>(lo, wide::bytemuck::cast(hi));
        wide::bytemuck::cast(both)
    }
    #[cfg(all(
        target_arch = "x86_64",
        target_feature = "avx2",
        not(target_feature = "avx512f")
    ))]
    {
        // `wide`'s `f32x16` is then two AVX registers, the low half first.
        let lo = safe_arch::set_m256(v[7], v[6], v[5], v[4], v[3], v[2], v[1], v[0]);
        let hi = safe_arch::set_m256(v[15], v[14], v[13], v[12], v[11], v[10], v[9], v[8]);
        wide::bytemuck::cast([lo, hi])
    }
    #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
    {
        F32s::new(v)
    }
}

/// The positions of sample `i` (a vector of exact sample indices) of marches from `s`
/// along `d` with start offsets `j`: `s + (i + j) step d`, as [`MarchStart::position`]
/// computes it.
#[inline(always)]
fn sample_points(i: F32s, s: [F32s; 2], d: [F32s; 2], j: F32s, c: &SsroConstants) -> [F32s; 2] {
    let a = (i + j) * F32s::splat(c.step_px);
    [s[0] + a * d[0], s[1] + a * d[1]]
}

/// The texels of sample `i`: the floors of [`sample_points`].
#[inline(always)]
fn sample_texels(i: F32s, s: [F32s; 2], d: [F32s; 2], j: F32s, c: &SsroConstants) -> [F32s; 2] {
    let [x, y] = sample_points(i, s, d, j, c);
    [x.floor(), y.floor()]
}

/// Lanes whose texel `(floor(tx), floor(ty))` lies in the image. The same lanes whether
/// or not `tx` and `ty` are floored first: the image's bounds are whole numbers, and a
/// NaN is outside either way. Counts cut at the first sample outside the image, saving
/// this test, were no better (PERFORMANCE.md, "Dropped: other reads and checks of a
/// step").
#[inline(always)]
fn in_image(tx: F32s, ty: F32s, c: &SsroConstants) -> F32s {
    let side = |n: u32| F32s::splat(n as f32);
    gather::in_bounds(tx, ty, side(c.width), side(c.height))
}

/// The pixel rays `(u tx, v ty)` of texel columns `x` and rows `y`, operation for
/// operation as `pixel_center_ndc` and the [`RayTable`] compute them (cheaper here than
/// reading the tables with two more gathers).
#[inline(always)]
fn pixel_rays(x: F32s, y: F32s, c: &SsroConstants) -> (F32s, F32s) {
    let splat = F32s::splat;
    let (one, two, half) = (splat(1.0), splat(2.0), splat(0.5));
    (
        ((two * (x + half)) / splat(c.width as f32) - one) * splat(c.tx),
        (one - (two * (y + half)) / splat(c.height as f32)) * splat(c.ty),
    )
}

/// Columns of a group of lanes: [`LANES`] pixels in a block [`BLOCK_W`] wide and
/// [`BAND`] high, lane `l` at column `l % BLOCK_W` and row `l / BLOCK_W`. With 16 lanes
/// in one AVX-512 register, 4 x 4 was faster than 16 x 1, 8 x 2 and 2 x 8 (0.80-0.83 of
/// 16 x 1's time on the nave; PERFORMANCE.md, "Lanes and blocks"); in two AVX registers
/// it is kept, not measured against other shapes.
#[cfg(target_feature = "avx2")]
pub const BLOCK_W: usize = 4;
/// Columns of a group of lanes: [`LANES`] pixels in a block [`BLOCK_W`] wide and
/// [`BAND`] high, lane `l` at column `l % BLOCK_W` and row `l / BLOCK_W`. With 8 lanes,
/// 2 x 4 takes fewer group steps than 4 x 2, in times within the noise
/// (PERFORMANCE.md, "Lanes and blocks").
#[cfg(not(target_feature = "avx2"))]
pub const BLOCK_W: usize = 2;
/// Rows of a group of lanes, and of the band of rows that [`visibility_band`] computes.
pub const BAND: usize = LANES / BLOCK_W;

/// Blocks whose set-ups [`visibility_band`] makes, one after another, before they march:
/// 8 gained most, up to 9% on the dragon (PERFORMANCE.md, "Set-up").
pub const SETUP_BATCH: usize = 8;

/// Rows `y0..y0 + out.len() / width` (at most [`BAND`]) of the SSRO pass:
/// `out[r * width + x]` is the [`Visibility`] code of pixel `(x, y0 + r)`, as
/// [`ssro::visibility_with`] gives it. A block of [`LANES`] pixels at a time: their
/// set-up on the lanes (`march_starts`), then their marches in lockstep (`march_group`).
/// The set-ups of [`SETUP_BATCH`] blocks are made one after another before those blocks
/// march, so that the chains of divisions and square roots of several blocks, which do
/// not depend on each other, run at once.
/// What the marches read is added to `tally`: [`MarchWork`] counts it, `()` ignores it
/// (the same code as without counting). A step's depths are read by one gather with
/// `GATHER`, else lane by lane ([`DepthReads`]): the same values either way.
///
/// With `above` (one [`Guesses`] vector per block column, [`Guesses::NONE`] in every lane
/// before a frame's first band, or the vectors that the band above left), each group is
/// probed before it marches: its lanes test the samples a step past those at which the
/// block to their left and then the block above found their blockers, and each group
/// leaves its own there.
/// Without it, nothing is probed. The verdicts are the same either way.
///
/// # Panics
///
/// If `above` holds fewer vectors than the image has block columns
/// (`width.div_ceil(BLOCK_W)`).
///
/// Returns whether every pixel of the band passed [`GBuffer::pixel_is_valid`], checked on
/// the values the set-up reads anyway (as a pass of its own it cost 6% of the dragon's
/// pass).
/// Where one did not, the band's codes mean nothing and [`GBuffer::validate_pixels`]
/// says what is wrong.
#[must_use = "a band whose pixels failed the check holds no verdicts"]
#[allow(clippy::too_many_arguments)]
pub fn visibility_band<T: Tally, const GATHER: bool>(
    y0: u32,
    layers: DepthLayers,
    normals: &[Vec3],
    c: &SsroConstants,
    rays: &RayTable,
    hiz: Option<SkipTiles>,
    out: &mut [u8],
    tally: &mut T,
    mut above: Option<&mut [F32s]>,
) -> bool {
    let w = c.width as usize;
    let rows = out.len() / w;
    let first = y0 as usize * w;
    let depth = layers.first;
    if c.edge != ssro::EDGE_VISIBLE {
        // The other edge policies read beyond the image: the scalar march.
        let mut valid = true;
        for (k, o) in out.iter_mut().enumerate() {
            let (x, y) = ((k % w) as u32, y0 + (k / w) as u32);
            let (z, n) = (depth[first + k], normals[first + k]);
            valid &= GBuffer::pixel_is_valid(z, n);
            *o = ssro::visibility_with(x, y, layers, n, c, rays).code();
        }
        return valid;
    }
    if let Some(a) = &above {
        assert!(
            a.len() >= w.div_ceil(BLOCK_W),
            "{} guesses for {} block columns",
            a.len(),
            w.div_ceil(BLOCK_W)
        );
    }
    let hiz = hiz.filter(|h| !h.window.is_empty());
    // The frame's straight-line pixel rays, for every group's screen and ball.
    let lines = ssro::ray_lines(c);
    let planes = hiz.is_some();
    let whole = rows == BAND;
    // Lane `l`'s pixel in the block from column `x0`, as an index into `out`.
    let at = |x0: usize, l: usize| (l / BLOCK_W) * w + x0 + l % BLOCK_W;
    // What the block from column `x0` needs: nothing but its check if it shows only
    // background, else its set-up, made in `st`.
    let prepare = |x0: usize, st: &mut Starts| {
        let bw = (w - x0).min(BLOCK_W);
        if bw == BLOCK_W && whole {
            // A whole block: its depths as one vector, for the sky test and the set-up.
            // The block's first pixel, as an index into the image.
            let k = first + x0;
            let z = block_values(depth, k, w);
            if z.simd_gt(F32s::splat(ssro::NO_SURFACE)).to_bitmask() == 0 {
                // Background only (30% of the dragon's blocks): no set-up to make, and
                // `GBuffer::pixel_is_valid` asks no more than the depth's check.
                let valid = depth_ok(z).to_bitmask() == (1 << LANES) - 1;
                return Block::Background { valid };
            }
            if planes {
                march_starts::<true>(x0 as u32, y0, k, z, normals, c, rays, st);
            } else {
                march_starts::<false>(x0 as u32, y0, k, z, normals, c, rays, st);
            }
            Block::March
        } else {
            let k = |l| first + at(x0, l);
            if block_lanes(bw, rows).all(|l| !(depth[k(l)] > ssro::NO_SURFACE)) {
                let valid = block_lanes(bw, rows)
                    .all(|l| GBuffer::pixel_is_valid(depth[k(l)], normals[k(l)]));
                return Block::Background { valid };
            }
            Starts::partial(x0 as u32, y0, bw, rows, depth, normals, c, rays, planes, st);
            Block::March
        }
    };
    let mut valid = true;
    // Made once a band and reused: the next blocks and their set-ups, made in place
    // and marched by reference.
    let mut batch = [Block::March; SETUP_BATCH];
    let mut starts: [Starts; SETUP_BATCH] = std::array::from_fn(|_| Starts::empty());
    let mut x0 = 0usize;
    // The guesses of the block to the left ([`Guesses`]); none at the band's start.
    let mut left = F32s::splat(Guesses::NONE);
    while x0 < w {
        let mut n = 0;
        for (k, (b, st)) in batch.iter_mut().zip(&mut starts).enumerate() {
            let x = x0 + k * BLOCK_W;
            if x >= w {
                break;
            }
            *b = prepare(x, st);
            n += 1;
        }
        for (k, (b, starts)) in batch[..n].iter().zip(&starts).enumerate() {
            let x = x0 + k * BLOCK_W;
            let bw = (w - x).min(BLOCK_W);
            let v = match *b {
                Block::Background { valid: ok } => {
                    valid &= ok;
                    [Visibility::NoSurface.code(); LANES]
                }
                Block::March => {
                    valid &= starts.valid;
                    let guesses = above.as_deref_mut().map(|a| Guesses {
                        left: &mut left,
                        above: &mut a[x / BLOCK_W],
                    });
                    march_group::<T, GATHER>(starts, hiz, layers, c, &lines, rays, tally, guesses)
                }
            };
            if bw == BLOCK_W && whole {
                // Row by row, BLOCK_W codes at a time.
                for (r, codes) in v.chunks_exact(BLOCK_W).enumerate() {
                    out[r * w + x..r * w + x + BLOCK_W].copy_from_slice(codes);
                }
            } else {
                for l in block_lanes(bw, rows) {
                    out[at(x, l)] = v[l];
                }
            }
        }
        x0 += SETUP_BATCH * BLOCK_W;
    }
    valid
}

/// What a block of pixels needs before it marches.
#[derive(Clone, Copy)]
enum Block {
    /// It shows only background; whether its pixels passed [`GBuffer::pixel_is_valid`].
    Background { valid: bool },
    /// Its set-up, which is made in place.
    March,
}

/// The set-up of a block of pixels, lane `l` for pixel `(x0 + l % BLOCK_W, y0 + l /
/// BLOCK_W)`: the fields of their [`MarchStart`]s and [`SkipPlane`]s as vectors.
struct Starts {
    /// Each lane's pixel.
    x: [u32; LANES],
    y: [u32; LANES],
    p: [F32s; 3],
    n: [F32s; 3],
    cos_t: F32s,
    d: [F32s; 2],
    j: F32s,
    /// Samples to visit at most, as `u32` bits.
    count: I32s,
    /// Bits of the lanes that march; the others' verdict is in `verdict`, as
    /// [`Visibility::code`]s.
    march: u32,
    verdict: I32s,
    /// The [`SkipPlane`] `m`, `limit` and `far`, for the lanes in the bits of `plane`.
    m: [F32s; 3],
    limit: F32s,
    far: F32s,
    plane: u32,
    /// Whether every pixel passed [`GBuffer::pixel_is_valid`].
    valid: bool,
}

impl Starts {
    /// The set-up of the block of `bw` columns from `x0` and `rows` rows from `y0`
    /// (at most [`BLOCK_W`] and [`BAND`]) at the image's right or bottom edge, of the
    /// image whose depths and normals these are: one by one, by the scalar
    /// [`march_start`] and [`cone_half_space`]; the lanes past them do not march.
    /// Without `planes` (no skip) no lane has a [`SkipPlane`].
    #[allow(clippy::too_many_arguments)]
    fn partial(
        x0: u32,
        y0: u32,
        bw: usize,
        rows: usize,
        depth: &[f32],
        normals: &[Vec3],
        c: &SsroConstants,
        rays: &RayTable,
        planes: bool,
        out: &mut Starts,
    ) {
        let (x, y) = block_xy(x0, y0);
        let mut f = [[0.0f32; LANES]; 15];
        let (mut count, mut march, mut plane) = ([0i32; LANES], 0u32, 0u32);
        let mut verdict = [Visibility::NoSurface.code() as i32; LANES];
        let mut valid = true;
        for l in block_lanes(bw, rows) {
            let k = (y[l] * c.width + x[l]) as usize;
            let (z, nrm) = (depth[k], normals[k]);
            valid &= GBuffer::pixel_is_valid(z, nrm);
            match march_start(x[l], y[l], z, nrm, c, rays, &mut ()) {
                Err(v) => verdict[l] = v.code() as i32,
                Ok(m) => {
                    march |= 1 << l;
                    count[l] = m.count as i32;
                    let v = [m.p.x, m.p.y, m.p.z, m.n.x, m.n.y, m.n.z, m.cos_t];
                    let v2 = [m.d.x, m.d.y, m.j];
                    for (k, v) in v.into_iter().chain(v2).enumerate() {
                        f[k][l] = v;
                    }
                    let sp = planes.then(|| cone_half_space(m.p, m.n, m.cos_t, c.radius));
                    if let Some(sp) = sp.flatten() {
                        plane |= 1 << l;
                        let v = [sp.m.x, sp.m.y, sp.m.z, sp.limit, sp.far];
                        for (k, v) in v.into_iter().enumerate() {
                            f[10 + k][l] = v;
                        }
                    }
                }
            }
        }
        let v = f.map(F32s::new);
        *out = Starts {
            x,
            y,
            p: [v[0], v[1], v[2]],
            n: [v[3], v[4], v[5]],
            cos_t: v[6],
            d: [v[7], v[8]],
            j: v[9],
            count: I32s::new(count),
            march,
            verdict: I32s::new(verdict),
            m: [v[10], v[11], v[12]],
            limit: v[13],
            far: v[14],
            plane,
            valid,
        };
    }

    /// A set-up of no pixels, to be overwritten.
    fn empty() -> Self {
        let zero = F32s::ZERO;
        Starts {
            x: [0; LANES],
            y: [0; LANES],
            p: [zero; 3],
            n: [zero; 3],
            cos_t: zero,
            d: [zero; 2],
            j: zero,
            count: I32s::ZERO,
            march: 0,
            verdict: I32s::ZERO,
            m: [zero; 3],
            limit: zero,
            far: zero,
            plane: 0,
            valid: true,
        }
    }

    /// Lane `l`'s [`MarchStart`] (of a lane that marches).
    fn lane(&self, l: usize) -> MarchStart {
        let at = |v: F32s| v.to_array()[l];
        MarchStart {
            p: Vec3::new(at(self.p[0]), at(self.p[1]), at(self.p[2])),
            n: Vec3::new(at(self.n[0]), at(self.n[1]), at(self.n[2])),
            cos_t: at(self.cos_t),
            d: Vec2::new(at(self.d[0]), at(self.d[1])),
            s: Vec2::new(self.x[l] as f32 + 0.5, self.y[l] as f32 + 0.5),
            j: at(self.j),
            count: self.count.to_array()[l] as u32,
        }
    }
}

/// The marches of the pixels of `st` (a block) in lockstep: step `i` reads sample `i`
/// of every pixel still marching, one pixel per lane. Each
/// lane visits its own samples in order and stops at the first that blocks (unless the
/// ray passes behind it, [`passes_behind`]), at the first outside the image and after
/// its `count`, as the scalar loop does; the group stops when no lane marches.
///
/// Neighbouring pixels march along nearly the same line, so one step's reads lie
/// near each other in the image, and no lane waits for another pixel's set-up. The reads
/// of step `i + 1` are made before the arithmetic of step `i`, so that their latency
/// overlaps it (one step ahead beat none and two; prefetching further was slower).
///
/// Every [`WINDOW`]th step from the [`WINDOW`]th on, if the tiles are given, the next
/// [`WINDOW`] samples of every marching lane are tested at once ([`SkipWindow`]); when
/// none of them can block, in any lane, those steps are not taken. After such a skip the
/// next test covers [`LONG_WINDOW`] samples first, and the [`WINDOW`] ones only where
/// that fails. No test precedes the first window, which holds the pixel's own surface:
/// there the tiles' box nearly always fails, and the tests tried in its place cost what
/// they saved.
///
/// PERFORMANCE.md has the numbers: "The march's steps", "Empty-space tests", and
/// under "Tried and dropped", prefetching, other tests and "a test for the first window".
#[inline]
#[allow(clippy::too_many_arguments)]
fn march_group<T: Tally, const GATHER: bool>(
    st: &Starts,
    hiz: Option<SkipTiles>,
    layers: DepthLayers,
    c: &SsroConstants,
    lines: &ssro::RayLines,
    rays: &RayTable,
    tally: &mut T,
    guesses: Option<Guesses>,
) -> [u8; LANES] {
    if st.march == 0 {
        return codes_of(st.verdict);
    }
    // Bits of the marching lanes found occluded; the others that march are visible.
    let mut occluded = 0u32;
    let depth = layers.first;
    let second = if c.layer2 != 0 { layers.second } else { None };
    // Without slabs or a second layer no sample has a known back ([`passes_behind`] is
    // `false`): every blocking sample decides, all lanes of a step at once, without the
    // lane-by-lane loop (up to 3.8% faster).
    let backs = second.is_some() || ssro::has_slabs(c);
    let splat = F32s::splat;
    let half = splat(0.5);
    let lane = F32s::new(std::array::from_fn(|l| l as f32));
    // Pixel columns and rows, exact in f32; `s = (x + 0.5, y + 0.5)` as `MarchStart::s`.
    let (xf, yf) = (
        F32s::new(st.x.map(|x| x as f32)),
        F32s::new(st.y.map(|y| y as f32)),
    );
    let s = [xf + half, yf + half];
    let count = st.count;
    let ends = lanes_in(st.march)
        .select(count, I32s::ZERO)
        .to_array()
        .into_iter()
        .fold(0u32, |m, n| m.max(n as u32));
    // The window test, and the ball that it tries where its plane fails.
    let window = hiz
        .and_then(|h| SkipWindow::new(st, h.window, WINDOW))
        .map(|w| (w, BallLanes::new(st.p, c, lines)));
    let long = hiz
        .and_then(|h| h.long)
        .and_then(|t| SkipWindow::new(st, t, LONG_WINDOW));
    // Whether the last test let its steps be skipped: then the next tries a long window
    // first (empty space comes in long runs: on the nave 90% of the tests that pass
    // follow one that passed).
    let mut chained = false;
    let screen = Screen::new(st.p, c, lines);
    // Lanes still marching, as a mask.
    let mut live: F32s = wide::bytemuck::cast(lanes_in(st.march));
    let texels = gather::Texels::new(depth, c.width, c.height);
    let fetch =
        |i: u32, mask: F32s| Fetched::of::<GATHER>(&texels, splat(i as f32), s, st, c, mask);
    let exists = |i: u32| wide::bytemuck::cast::<I32s, F32s>(I32s::splat(i as i32).simd_lt(count));
    // Step `i`'s texels, read one step ahead so that the gather's latency overlaps the
    // previous step's arithmetic. They were read for the lanes marching before that
    // step's verdicts, a superset of those marching now.
    let mut ahead: Option<Fetched> = None;
    let mut i = 0u32;
    // The step of the next empty-space test: every WINDOW steps from the WINDOW-th, and
    // at once again after one that passed. Counted rather than found by `i % WINDOW` at
    // every step: 2.9% fewer instructions, up to 6% faster.
    let mut next_test = if window.is_some() { WINDOW } else { u32::MAX };
    // The step at which each lane was found blocked, or -1: the next groups' guesses.
    let mut found = splat(Guesses::NONE);
    // Probes only where any blocking sample decides: with a known back the ray may pass
    // behind a blocking sample, which the probe does not test.
    let probing = guesses.filter(|_| !backs);
    // Only where every marching lane has a guess: where one has none (its neighbours
    // found no blocker), it is likely to march to its end anyway, and the group with it.
    // On the dragon, where most marches find no blocker, probing wherever any lane had a
    // guess made 30% more probes for no fewer group steps.
    if let Some(g) = probing.as_ref().filter(|g| g.cover(live)) {
        let counts = count.round_float();
        let [left, above] = [*g.left, *g.above].map(|v| Guesses::next(v, counts));
        // The block above's guess only where it is not the one tested first.
        let above = above.simd_ne(left).select(above, splat(Guesses::NONE));
        let at = [left, above];
        occluded |= probe::<T, GATHER>(
            st, s, c, &texels, &screen, at, counts, &mut live, &mut found, tally,
        );
        if live.to_bitmask() == 0 {
            // Every lane found blocked: no step to take.
            i = ends;
        }
    }
    while i < ends {
        // Lanes past their last sample are done.
        live &= exists(i);
        if let Some((win, ball)) = &window {
            if i == next_test {
                // After a test that passed, the long window first; then the usual one.
                let first = if chained { long.as_ref() } else { None };
                chained = false;
                for w in first.into_iter().chain([win]) {
                    let (pass, leave, read) = w.test(st, ball, s, count, c, i);
                    let bits = live.to_bitmask();
                    tally.window(read, bits & !pass == 0);
                    if w.samples == LONG_WINDOW {
                        tally.long_window(bits & !pass == 0);
                    }
                    if bits & !pass == 0 {
                        // No sample of any lane can block in steps i..i + w.samples; the
                        // lanes whose march leaves the image there are done.
                        live &= !leave;
                        i += w.samples;
                        chained = true;
                        break;
                    }
                }
                if chained {
                    if live.to_bitmask() == 0 {
                        break;
                    }
                    next_test = i;
                    ahead = None;
                    continue;
                }
                next_test = i + WINDOW;
            }
        }
        let cur = match ahead.take() {
            Some(f) => f,
            None => {
                let f = fetch(i, live);
                tally.reads(f.read);
                f
            }
        };
        tally.step();
        live &= cur.inside;
        if live.to_bitmask() == 0 {
            break;
        }
        // Reading ahead at the last step as well (no test of `i + 1 < ends`) was no
        // faster, and would count reads that no sample uses.
        if i + 1 < ends {
            // Lanes past their last sample by then read too: the loop's head drops them.
            let f = fetch(i + 1, live);
            tally.reads(f.read);
            ahead = Some(f);
        }
        // A sample on the pixel's own texel is read and tested where the scalar loop
        // passes over it: its `w` is exactly zero (the same operations give `P`), so it
        // never blocks.
        let hit = screen.blocked(&cur, live, st, c);
        let Fetched {
            tx, ty, texel, z, ..
        } = cur;
        let mut blocked = hit.to_bitmask();
        if blocked == 0 {
            i += 1;
            continue;
        }
        if !backs {
            occluded |= blocked;
            live &= !hit;
            found = hit.select(splat(i as f32), found);
        } else {
            // A lane's blocking sample decides, unless the ray passes behind it.
            while blocked != 0 {
                let l = blocked.trailing_zeros() as usize;
                blocked &= blocked - 1;
                let (bx, by) = (tx.to_array()[l] as u32, ty.to_array()[l] as u32);
                let at = |zz: f32| reconstruct_with(rays, bx, by, zz);
                let m = st.lane(l);
                let t = texel.to_array()[l] as usize;
                if !passes_behind(&m, z.to_array()[l], t, second, c, at, &mut ()) {
                    occluded |= 1 << l;
                    live &= lane.simd_ne(splat(l as f32));
                }
            }
        }
        i += 1;
    }
    if let Some(g) = probing {
        (*g.left, *g.above) = (found, found);
    }
    let marched = lanes_in(occluded).select(code(Visibility::Occluded), code(Visibility::Visible));
    codes_of(lanes_in(st.march).select(marched, st.verdict))
}

/// The lanes of `may` whose samples at texels `(x, y)` (whole numbers) with depth `z`
/// block: [`ssro::is_blocked`] on `reconstruct_with(..) - p`, operation for operation, but
/// for `w.z = -z - p.z`, which is `-(z + p.z)` exactly (rounding is symmetric), so
/// `wz_neg = z + p.z` gives the same `w.z * w.z`, and `-n.z * wz_neg` the same
/// `n.z * w.z`, up to the sign of a zero, which no comparison sees.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn blocked_lanes(
    x: F32s,
    y: F32s,
    z: F32s,
    may: F32s,
    [px, py, pz]: [F32s; 3],
    [nx, ny, nz]: [F32s; 3],
    cos_t: F32s,
    c: &SsroConstants,
) -> F32s {
    let (ux, vy) = pixel_rays(x, y, c);
    let wx = ux * z - px;
    let wy = vy * z - py;
    let wz_neg = z + pz;
    let len = (wx * wx + wy * wy + wz_neg * wz_neg).sqrt();
    let dot = nx * wx + ny * wy + (-nz) * wz_neg;
    may & z.simd_gt(F32s::ZERO) & len.simd_le(F32s::splat(c.radius)) & dot.simd_gt(cos_t * len)
}

/// The probes of a group ([`Guesses`]): its lanes in `live` test the samples `at[0]`,
/// then those still marching `at[1]`, and then, where these found some lane blocked,
/// the step after the latest at which they did (on the nave 5% and on the cathedral 10%
/// fewer group steps, the dragon's the same); the lanes found blocked leave `live`,
/// their steps go to `found`, and their bits are returned. Out of line, to keep it apart
/// from the march's loop (inline, the times were the same within noise).
#[inline(never)]
#[allow(clippy::too_many_arguments)]
fn probe<T: Tally, const GATHER: bool>(
    st: &Starts,
    s: [F32s; 2],
    c: &SsroConstants,
    texels: &gather::Texels,
    screen: &Screen,
    at: [F32s; 2],
    counts: F32s,
    live: &mut F32s,
    found: &mut F32s,
    tally: &mut T,
) -> u32 {
    let zero = F32s::ZERO;
    let mut occluded = 0;
    for k in 0..3 {
        let at = match k {
            0 | 1 => at[k],
            // Then the step after the latest at which these probes found a lane blocked,
            // where they found one.
            _ if occluded == 0 => break,
            _ => Guesses::later(F32s::splat(Guesses::latest(*found)), counts),
        };
        let want = *live & at.simd_ge(zero);
        if want.to_bitmask() == 0 {
            continue;
        }
        let f = Fetched::of::<GATHER>(texels, at, s, st, c, want);
        let hit = screen.blocked(&f, want & f.inside, st, c);
        *live &= !hit;
        *found = hit.select(at, *found);
        tally.step();
        tally.reads(f.read);
        tally.probe(hit.to_bitmask());
        occluded |= hit.to_bitmask();
        if live.to_bitmask() == 0 {
            break;
        }
    }
    occluded
}

/// Where the lanes of a group's neighbours found their blockers: per lane, the step
/// index (a whole number in `f32`), or -1 where that lane's march found none. A group
/// probes its lanes at these steps before it marches ([`visibility_band`]'s docs), and
/// leaves its own in their place for the groups to its right and below.
pub struct Guesses<'a> {
    /// The block to the left, in the same band.
    pub left: &'a mut F32s,
    /// The block above, in the band before (reused from band to band, one per block
    /// column).
    pub above: &'a mut F32s,
}

impl Guesses<'_> {
    /// No guesses: -1 in every lane.
    pub const NONE: f32 = -1.0;

    /// Whether every lane of `live` has a guess from the left or from above.
    #[inline(always)]
    fn cover(&self, live: F32s) -> bool {
        let had = self.left.simd_ge(F32s::ZERO) | self.above.simd_ge(F32s::ZERO);
        live.to_bitmask() & !had.to_bitmask() == 0
    }

    /// The steps a group probes, from its neighbour's blockers `v`: one step later
    /// (blocking samples come in runs, and a step later was found more often than the
    /// same step: on the cathedral 1.06M group steps against 1.20M, probing the left
    /// block alone), and where a lane's neighbour found none, the latest step of any
    /// lane's. -1 where none is below the lane's `counts`.
    #[inline(always)]
    fn next(v: F32s, counts: F32s) -> F32s {
        let had = v.simd_ge(F32s::ZERO);
        if had.to_bitmask() == 0 {
            return F32s::splat(Self::NONE);
        }
        let v = if had.all() {
            v
        } else {
            had.select(v, F32s::splat(Self::latest(v)))
        };
        Self::later(v, counts)
    }

    /// The step after each lane's step `v`, or -1 where `v` is -1 or the next step is
    /// not below `counts`.
    #[inline(always)]
    fn later(v: F32s, counts: F32s) -> F32s {
        let at = v + F32s::splat(1.0);
        (v.simd_ge(F32s::ZERO) & at.simd_lt(counts)).select(at, F32s::splat(Self::NONE))
    }

    /// The latest step of any lane, or -1 where none has one.
    #[inline(always)]
    fn latest(v: F32s) -> f32 {
        v.to_array().into_iter().fold(Self::NONE, f32::max)
    }
}

/// The min-depth tiles of a frame that the march's empty-space tests read.
#[derive(Clone, Copy, Debug)]
pub struct SkipTiles<'a> {
    /// Tiles that hold a window of [`WINDOW`] samples.
    pub window: &'a MinDepthTiles,
    /// Tiles that hold a window of [`LONG_WINDOW`] samples, where the step allows.
    pub long: Option<&'a MinDepthTiles>,
}

/// What the lanes' marches do, told as they do it: [`MarchWork`] counts it, `()`
/// ignores it (its methods are empty).
pub trait Tally: Default + Send {
    /// A step taken (sample `i` of every marching lane).
    #[inline(always)]
    fn step(&mut self) {}
    /// Depth texels read, by the lanes in the bits of `lanes`.
    #[inline(always)]
    fn reads(&mut self, _lanes: u32) {}
    /// An empty-space test, whose tiles were read by the lanes in the bits of `lanes`,
    /// and whether its steps were skipped.
    #[inline(always)]
    fn window(&mut self, _lanes: u32, _skipped: bool) {}
    /// Of those, a test of [`LONG_WINDOW`] samples (also told as a `window`).
    #[inline(always)]
    fn long_window(&mut self, _skipped: bool) {}
    /// A probe (also told as a `step` and its `reads`), which found the lanes in the bits
    /// of `found` blocked.
    #[inline(always)]
    fn probe(&mut self, _found: u32) {}
    /// The sum of two tallies.
    fn merge(self, other: Self) -> Self;
}

impl Tally for () {
    fn merge(self, _: ()) {}
}

/// The work of a frame's lane marches ([`crate::CpuSsro::run_tallied`]): what the
/// benchmark divides the pass's time by.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MarchWork {
    /// Steps taken by groups of [`LANES`] pixels.
    pub group_steps: u64,
    /// Depth texels read (one per reading lane and step, the read-ahead included).
    pub depth_reads: u64,
    /// Empty-space tests made.
    pub window_tests: u64,
    /// Empty-space tests whose steps were skipped.
    pub windows_skipped: u64,
    /// Tile minima read by those tests (one per reading lane).
    pub tile_reads: u64,
    /// Of the empty-space tests, those of [`LONG_WINDOW`] samples.
    pub long_window_tests: u64,
    /// Of those, the ones whose steps were skipped.
    pub long_windows_skipped: u64,
    /// Probes made before groups marched ([`Guesses`]; counted among the group steps).
    pub probes: u64,
    /// Lanes that a probe found blocked, which then marched no further.
    pub probed_occluded: u64,
}

impl Tally for MarchWork {
    #[inline(always)]
    fn step(&mut self) {
        self.group_steps += 1;
    }
    #[inline(always)]
    fn reads(&mut self, lanes: u32) {
        self.depth_reads += u64::from(lanes.count_ones());
    }
    #[inline(always)]
    fn window(&mut self, lanes: u32, skipped: bool) {
        self.window_tests += 1;
        self.windows_skipped += u64::from(skipped);
        self.tile_reads += u64::from(lanes.count_ones());
    }
    #[inline(always)]
    fn long_window(&mut self, skipped: bool) {
        self.long_window_tests += 1;
        self.long_windows_skipped += u64::from(skipped);
    }
    #[inline(always)]
    fn probe(&mut self, found: u32) {
        self.probes += 1;
        self.probed_occluded += u64::from(found.count_ones());
    }
    fn merge(self, o: Self) -> Self {
        MarchWork {
            probes: self.probes + o.probes,
            probed_occluded: self.probed_occluded + o.probed_occluded,
            long_window_tests: self.long_window_tests + o.long_window_tests,
            long_windows_skipped: self.long_windows_skipped + o.long_windows_skipped,
            group_steps: self.group_steps + o.group_steps,
            depth_reads: self.depth_reads + o.depth_reads,
            window_tests: self.window_tests + o.window_tests,
            windows_skipped: self.windows_skipped + o.windows_skipped,
            tile_reads: self.tile_reads + o.tile_reads,
        }
    }
}

/// One step's reads: texels, their index and depth, and which lanes' samples are inside
/// the image.
#[derive(Clone, Copy)]
struct Fetched {
    tx: I32s,
    ty: I32s,
    texel: I32s,
    z: F32s,
    inside: F32s,
    /// Bits of the lanes that read.
    read: u32,
}

impl Fetched {
    /// Sample `i` of every lane in `mask` (whole numbers, exact in f32; each lane its
    /// own). Inside the image a position is not negative, so truncation is its floor:
    /// the texel the scalar march reads. Outside, column, row and index are meaningless
    /// and never read or tested.
    #[inline(always)]
    fn of<const GATHER: bool>(
        texels: &gather::Texels,
        i: F32s,
        s: [F32s; 2],
        st: &Starts,
        c: &SsroConstants,
        mask: F32s,
    ) -> Self {
        let [x, y] = sample_points(i, s, st.d, st.j, c);
        let (tx, ty, texel, z, inside) = texels.read::<GATHER>(x, y, mask);
        Fetched {
            tx,
            ty,
            texel,
            z,
            inside,
            read: (mask & inside).to_bitmask(),
        }
    }
}

/// The [`Screen`]'s margin in units of `u = 2^-24` of its scale (below). A test finds
/// 4 enough and 0 too little; the analysis asks for about 26. Its multiply-adds may be
/// fused or not (`F32s` fuses them where the CPU has FMA): the margin allows for either.
const SCREEN_ULPS: f32 = 256.0;

/// Magnitudes up to which the screen's arithmetic cannot overflow where the exact test's
/// does not: samples (`z` times the widest pixel ray) and pixel positions beyond it are
/// let through to the exact test.
const SCREEN_LIMIT: f32 = 1e15;

/// A necessary condition of the blocked test, cheaper than the test itself: the sample's
/// `w` from pixel rays made by one multiply-add each (no division) and one multiply-add
/// per product, and the test's two comparisons widened by a margin that covers the
/// difference, so that every sample the exact test blocks passes the screen, and few
/// others: on the nave 604,584 lanes pass it for 594,305 blocked, in 7% of the steps
/// (121,591 of 1,654,129), and the exact test runs only on those steps (7-13% faster
/// than the exact test on every step; PERFORMANCE.md, "The march's steps").
///
/// The margin: the screen's pixel ray differs from the exact one by about `11 u |t|`
/// (`u = 2^-24`, `t` the projection's `tx` or `ty`), so `w` differs by about
/// `13 u (|tx| + |ty|) z + 4 u |w|`; `|w|` and `n . w` carry about `3 u |w|` of
/// rounding each, on both sides. `e = 256 u ((|tx| + |ty| + 1) z + |w|)` is some 10
/// times all of that, and the screen lets a lane through where
/// `|w| <= radius + e` and `n . w > cos_t |w| - 2 e` (and `z > 0`). Those two comparisons
/// let a NaN through. Above [`SCREEN_LIMIT`] (where `|w|^2` could overflow in one computation
/// and not in the other) every sample is let through.
struct Screen {
    /// `u = x a + b` for texel column `x` (`2 tx / W`, `tx / W - tx`); `v` likewise.
    au: F32s,
    bu: F32s,
    av: F32s,
    bv: F32s,
    /// `|tx| + |ty| + 1`, or infinity where a lane's pixel lies beyond the limit.
    kt: F32s,
    radius: F32s,
}

impl Screen {
    /// The screen of marches from the view-space points `p`.
    fn new(p: [F32s; 3], c: &SsroConstants, l: &ssro::RayLines) -> Self {
        let splat = F32s::splat;
        let far = p.iter().fold(F32s::ZERO, |m, v| m.max(v.abs()));
        let beyond = !far.simd_lt(splat(SCREEN_LIMIT));
        let kt = c.tx.abs() + c.ty.abs() + 1.0;
        Screen {
            au: splat(l.au),
            bu: splat(l.bu),
            av: splat(l.av),
            bv: splat(l.bv),
            kt: beyond.select(splat(f32::INFINITY), splat(kt)),
            radius: splat(c.radius),
        }
    }

    /// The lanes whose samples at texels `(x, y)` (whole numbers) with depth `z` may
    /// block ([`ssro::is_blocked`] on `reconstruct_with(..) - p` with `n` and `cos_t`);
    /// `p` as given to [`Screen::new`].
    #[inline(always)]
    fn may_block(
        &self,
        x: F32s,
        y: F32s,
        z: F32s,
        [px, py, pz]: [F32s; 3],
        [nx, ny, nz]: [F32s; 3],
        cos_t: F32s,
    ) -> F32s {
        let splat = F32s::splat;
        let ux = x.mul_add(self.au, self.bu);
        let vy = y.mul_add(self.av, self.bv);
        let wx = ux.mul_add(z, -px);
        let wy = vy.mul_add(z, -py);
        let wz = -(z + pz);
        let len = wx.mul_add(wx, wy.mul_add(wy, wz * wz)).sqrt();
        let dot = nx.mul_add(wx, ny.mul_add(wy, nz * wz));
        let zt = z * self.kt;
        let ulps = splat(SCREEN_ULPS * f32::EPSILON * 0.5);
        let e = zt.mul_add(ulps, len * ulps);
        let near = !len.simd_gt(e + self.radius);
        let cone = !dot.simd_le(cos_t.mul_add(len, -(e + e)));
        z.simd_gt(F32s::ZERO) & (near & cone | !zt.simd_lt(splat(SCREEN_LIMIT)))
    }

    /// The lanes of `reads` whose samples `f` block ([`blocked_lanes`]), with `st`'s
    /// point, normal and cone: the exact test only where the screen lets a lane through
    /// (few steps), else none.
    #[inline(always)]
    fn blocked(&self, f: &Fetched, reads: F32s, st: &Starts, c: &SsroConstants) -> F32s {
        let (x, y, z) = (f.tx.round_float(), f.ty.round_float(), f.z);
        let may = reads & self.may_block(x, y, z, st.p, st.n, st.cos_t);
        if may.to_bitmask() == 0 {
            return F32s::ZERO;
        }
        blocked_lanes(x, y, z, may, st.p, st.n, st.cos_t, c)
    }
}

/// The empty-space test of every lane's next [`WINDOW`] samples at once: for each lane,
/// whether none of samples `i..i + WINDOW` can block ([`SkipPlane::region_cannot_block`]
/// over the tiles that hold their texels, [`MinDepthTiles::min_over`], the same
/// arithmetic on the lanes, and where that fails [`ssro::SkipBall::region_outside`]),
/// and whether the last of them that exists is outside the image (the march ends
/// there).
struct SkipWindow<'a> {
    /// Samples per window.
    samples: u32,
    /// The tiles' size as a power of two, their width in tiles, the values in one plane
    /// (one run size) and all planes' values ([`MinDepthTiles::layout`]).
    shift: i32,
    tiles_w: i32,
    plane: i32,
    tiles: &'a [f32],
}

impl<'a> SkipWindow<'a> {
    /// `None` where a marching lane has no [`SkipPlane`].
    fn new(st: &Starts, t: &'a MinDepthTiles, samples: u32) -> Option<Self> {
        if st.march & !st.plane != 0 {
            return None;
        }
        let (shift, tiles_w, tiles_h, tiles) = t.layout();
        Some(SkipWindow {
            samples,
            shift: shift as i32,
            tiles_w: tiles_w as i32,
            plane: (tiles_w * tiles_h) as i32,
            tiles,
        })
    }

    /// Bits of `pass`, the mask of `leave` and the bits of the lanes that read a tile,
    /// per lane, for its samples `i..i + WINDOW`; `s` and `count` are the lanes' march
    /// origins and sample counts.
    ///
    /// A test costs about 110 cycles with its reads cached, a fifth to a quarter of the
    /// pass on the nave and cathedral. Its tiles could be read ahead (it depends on
    /// nothing the steps change), or once for the whole group; neither was faster
    /// (PERFORMANCE.md, "Empty-space tests", "Dropped: other empty-space tests").
    #[inline]
    fn test(
        &self,
        st: &Starts,
        ball: &BallLanes,
        s: [F32s; 2],
        count: I32s,
        c: &SsroConstants,
        i: u32,
    ) -> (u32, F32s, u32) {
        let splat = F32s::splat;
        let (zero, one) = (splat(0.0), splat(1.0));
        let first = splat(i as f32);
        let countf = count.round_float();
        let exist = first.simd_lt(countf);
        let last = (first + splat((self.samples - 1) as f32)).min(countf - one);
        // First and last positions, as the march computes them: the samples between lie
        // in their bounding box (positions are monotone).
        let [ax, ay] = sample_texels(first, s, st.d, st.j, c);
        let [bx, by] = sample_texels(last, s, st.d, st.j, c);
        let (wm, hm) = (splat((c.width - 1) as f32), splat((c.height - 1) as f32));
        let inside = in_image(bx, by, c);
        // The box clamped to the image: the texels in it that the samples read.
        let (lx, ly) = (ax.min(bx).max(zero), ay.min(by).max(zero));
        let (hx, hy) = (ax.max(bx).min(wm), ay.max(by).min(hm));
        let nonempty = exist & lx.simd_le(hx) & ly.simd_le(hy);
        // Its tiles: the first, and how many more across and down (`MinDepthTiles::min_over`).
        let tile = |v: F32s| v.fast_trunc_int() >> self.shift;
        let (tx, ty) = (tile(lx), tile(ly));
        let (a, b) = (tile(hx) - tx, tile(hy) - ty);
        let span = I32s::splat(SPAN as i32);
        let fits: F32s = wide::bytemuck::cast(a.simd_lt(span) & b.simd_lt(span));
        let read = nonempty & fits;
        let at = (a * span + b) * I32s::splat(self.plane) + ty * I32s::splat(self.tiles_w) + tx;
        // Boxes that are empty or span too many tiles read nothing and do not pass.
        let zmin = gather::gather_masked(self.tiles, at, read);
        // The box corner of the largest m.q, its pixel ray computed as the `RayTable`'s.
        let [mx, my, mz] = st.m;
        let (qx, qy) = pixel_rays(
            mx.simd_gt(zero).select(hx, lx),
            my.simd_gt(zero).select(ly, hy),
            c,
        );
        let mq = mx * qx + my * qy - mz;
        let behind = mq.simd_le(zero) & (zmin * mq).simd_lt(st.limit);
        let mut pass = read & (zmin.simd_eq(splat(f32::MAX)) | zmin.simd_gt(st.far) | behind);
        // The ball only where the plane left a lane that read: computed at every test,
        // without the branch, the pass was up to 4% slower.
        let fail = read & !pass;
        if fail.to_bitmask() != 0 {
            pass |= fail & ball.region_outside(zmin, (lx, hx), (ly, hy));
        }
        (pass.to_bitmask(), exist & !inside, read.to_bitmask())
    }
}

/// [`ssro::SkipBall`] and [`ssro::RayLines`] on the lanes, for a group's empty-space
/// tests: [`BallLanes::region_outside`] is [`ssro::SkipBall::region_outside`], operation
/// for operation.
struct BallLanes {
    kx: F32s,
    ky: F32s,
    k0: F32s,
    cc: F32s,
    /// Lanes whose `kx` (`ky`) is positive: their largest `q.P` is at the last column
    /// (row).
    kx_up: F32s,
    ky_up: F32s,
    au: F32s,
    bu: F32s,
    av: F32s,
    bv: F32s,
    x0: F32s,
    y0: F32s,
    shrink: F32s,
}

impl BallLanes {
    /// [`ssro::skip_ball`] of the lanes' points `p`, with the frame's lines `l`.
    fn new([px, py, pz]: [F32s; 3], c: &SsroConstants, l: &ssro::RayLines) -> Self {
        let splat = F32s::splat;
        let slack = splat(l.slack) * (px.abs() + py.abs() + pz.abs());
        let (kx, ky) = (splat(l.au) * px, splat(l.av) * py);
        let sigma = ssro::SKIP_BALL_SLACK;
        let p2 = px * px + py * py + pz * pz;
        let r2 = c.radius * c.radius;
        BallLanes {
            kx,
            ky,
            k0: (splat(l.bu) * px + splat(l.bv) * py - pz) + slack,
            cc: splat(1.0 - sigma) * p2 - splat((1.0 + sigma) * r2),
            kx_up: kx.simd_gt(F32s::ZERO),
            ky_up: ky.simd_gt(F32s::ZERO),
            au: splat(l.au),
            bu: splat(l.bu),
            av: splat(l.av),
            bv: splat(l.bv),
            x0: splat(l.x0),
            y0: splat(l.y0),
            shrink: splat(l.shrink),
        }
    }

    /// The lanes whose boxes of columns `x.0..=x.1` and rows `y.0..=y.1`, at depths from
    /// `zmin` on, lie outside their balls ([`ssro::SkipBall::region_outside`]).
    #[inline(always)]
    fn region_outside(&self, zmin: F32s, x: (F32s, F32s), y: (F32s, F32s)) -> F32s {
        let cu = self.x0.max(x.0).min(x.1).mul_add(self.au, self.bu);
        let cv = self.y0.max(y.0).min(y.1).mul_add(self.av, self.bv);
        let a = cv.mul_add(cv, cu.mul_add(cu, F32s::splat(1.0))) * self.shrink;
        let bx = self.kx_up.select(x.1, x.0);
        let by = self.ky_up.select(y.1, y.0);
        let b = bx.mul_add(self.kx, by.mul_add(self.ky, self.k0));
        let t = zmin * a;
        t.simd_gt(b) & (t - (b + b)).mul_add(zmin, self.cc).simd_gt(F32s::ZERO)
    }
}

/// The lanes whose bits are set in `bits`, as a mask.
#[inline(always)]
fn lanes_in(bits: u32) -> I32s {
    let bit = I32s::new(std::array::from_fn(|l| 1 << l));
    (I32s::splat(bits as i32) & bit).simd_eq(bit)
}

/// `v`'s [`Visibility::code`] on every lane.
#[inline(always)]
fn code(v: Visibility) -> I32s {
    I32s::splat(i32::from(v.code()))
}

/// The lanes' codes (each below 256) as bytes.
#[inline(always)]
fn codes_of(v: I32s) -> [u8; LANES] {
    v.to_array().map(|c| c as u8)
}

/// The lanes of a block that hold a pixel, when it is `bw` columns wide and `rows` high.
#[inline(always)]
fn block_lanes(bw: usize, rows: usize) -> impl Iterator<Item = usize> {
    (0..LANES).filter(move |l| l % BLOCK_W < bw && l / BLOCK_W < rows)
}

/// Each lane's pixel column and row in the block from `(x0, y0)`.
#[inline(always)]
fn block_xy(x0: u32, y0: u32) -> ([u32; LANES], [u32; LANES]) {
    (
        std::array::from_fn(|l| x0 + (l % BLOCK_W) as u32),
        std::array::from_fn(|l| y0 + (l / BLOCK_W) as u32),
    )
}

/// The values of the block whose first pixel has index `first` in an image stored row
/// by row, `stride` values a row: its [`BAND`] rows of [`BLOCK_W`] values each, read as
/// rows. Panics where the block's last row does not fit in `data`.
///
/// The set-up reads rows, not gathers: against the six gathers this replaced, the dragon
/// took 0.94 of the time and the nave 0.955 (PERFORMANCE.md, "Set-up").
#[inline(always)]
fn block_values(data: &[f32], first: usize, stride: usize) -> F32s {
    let rows = block_rows(data, first, stride);
    F32s::new(std::array::from_fn(|l| rows[l / BLOCK_W][l % BLOCK_W]))
}

/// The [`BAND`] rows of [`BLOCK_W`] items of the block, as [`block_values`] reads them.
#[inline(always)]
fn block_rows<T: Copy>(data: &[T], first: usize, stride: usize) -> [[T; BLOCK_W]; BAND] {
    std::array::from_fn(|r| {
        let from = first + r * stride;
        data[from..from + BLOCK_W]
            .try_into()
            .expect("a row of the block")
    })
}

/// The pixel rays of the block from `(x0, y0)`: column `x0 + l % BLOCK_W` of `columns`
/// and row `y0 + l / BLOCK_W` of `rows` for lane `l` ([`ssro::RayTable`]).
#[inline(always)]
fn block_rays(columns: &[f32], rows: &[f32], x0: usize, y0: usize) -> (F32s, F32s) {
    let u: [f32; BLOCK_W] = columns[x0..x0 + BLOCK_W]
        .try_into()
        .expect("the block's columns");
    let v: [f32; BAND] = rows[y0..y0 + BAND].try_into().expect("the block's rows");
    (
        F32s::new(std::array::from_fn(|l| u[l % BLOCK_W])),
        F32s::new(std::array::from_fn(|l| v[l / BLOCK_W])),
    )
}

/// [`block_values`] of an image of vectors: their `x`, `y` and `z` as vectors.
#[inline(always)]
fn block_vectors(data: &[Vec3], first: usize, stride: usize) -> [F32s; 3] {
    let rows = block_rows(data, first, stride);
    let at = |l: usize| rows[l / BLOCK_W][l % BLOCK_W];
    [
        F32s::new(std::array::from_fn(|l| at(l).x)),
        F32s::new(std::array::from_fn(|l| at(l).y)),
        F32s::new(std::array::from_fn(|l| at(l).z)),
    ]
}

/// Lanes whose depth passes [`GBuffer::pixel_is_valid`]'s depth check: finite and not
/// negative.
#[inline(always)]
fn depth_ok(z: F32s) -> F32s {
    z.simd_ge(F32s::ZERO) & z.simd_lt(F32s::splat(f32::INFINITY))
}

/// [`march_start`] and, with `PLANES`, [`cone_half_space`] of the block of pixels from
/// `(x0, y0)` at once: every operation of the scalar functions, in their order, on the
/// lanes (a test holds them equal bit for bit), but for those whose result is known
/// exactly (below). `k` is the index of the block's first pixel in the image, `z` the
/// block's depths; `normals` are the image's.
///
/// Of its 15 divisions and square roots, 3 are the plane's: without the skip
/// (`skip_empty` off, or steps too long for the tiles) they are not made. This set-up is
/// a fifth to a quarter of the dragon's pass. The start offsets' PCG hash is made per
/// lane: on the lanes it gained nothing (PERFORMANCE.md, "Where the time goes",
/// "Dropped: set-up").
#[inline]
#[allow(clippy::too_many_arguments)]
fn march_starts<const PLANES: bool>(
    x0: u32,
    y0: u32,
    k: usize,
    z: F32s,
    normals: &[Vec3],
    c: &SsroConstants,
    rays: &RayTable,
    st: &mut Starts,
) {
    let splat = F32s::splat;
    let (zero, one, two) = (splat(0.0), splat(1.0), splat(2.0));
    // `f32::max(v, 0.0)` for what these lanes can hold (NaN gives 0 as there).
    let max0 = |v: F32s| v.simd_gt(zero).select(v, zero);
    let (x, y) = block_xy(x0, y0);
    let surface = z.simd_gt(splat(ssro::NO_SURFACE));
    // reconstruct_with: the pixel rays `q` (as march_direction and march_limit take
    // them), and `p` on them.
    let (qx, qy) = block_rays(rays.columns(), rays.rows(), x0 as usize, y0 as usize);
    let (px, py, pz) = (qx * z, qy * z, -z);
    // n = normal.normalize()
    let [nx, ny, nz] = block_vectors(normals, k, c.width as usize);
    let len2 = nx * nx + ny * ny + nz * nz;
    // GBuffer::pixel_is_valid, on the values read here: `len2` is its `length_squared`.
    let inf = splat(f32::INFINITY);
    let finite = |v: F32s| v.abs().simd_lt(inf);
    let normal_ok = finite(nx) & finite(ny) & finite(nz) & len2.simd_gt(splat(1e-12));
    let valid = (depth_ok(z) & (!surface | normal_ok)).to_bitmask() == (1 << LANES) - 1;
    let r = one / len2.sqrt();
    let (nx, ny, nz) = (nx * r, ny * r, nz * r);
    // v = (-p).normalize(), cos_a = n.v; `|-p|` is `|p|` bit for bit (the same
    // squares), march_limit's `len`.
    let len = (px * px + py * py + pz * pz).sqrt();
    let (vx, vy, vz) = (-px, -py, -pz);
    let r = one / len;
    let (vx, vy, vz) = (vx * r, vy * r, vz * r);
    let cos_a = nx * vx + ny * vy + nz * vz;
    // blocking_threshold
    let occluded = !cos_a.simd_gt(zero);
    let within_bias = cos_a.simd_ge(splat(c.cos_bias));
    let sin_a = max0(one - cos_a * cos_a).sqrt();
    let cos_t = cos_a * splat(c.cos_bias) + sin_a * splat(c.sin_bias);
    // march_direction
    let zz = -pz;
    let dx = nx + nz * qx;
    let dy = -(ny + nz * qy);
    let dlen = (dx * dx + dy * dy).sqrt();
    let no_dir = dlen.simd_lt(splat(ssro::MIN_MARCH_DIR));
    let r = one / dlen;
    let (dx, dy) = (dx * r, dy * r);
    // start_offset (integer hashing: per pixel)
    let j = lanes_of(std::array::from_fn(|l| ssro::start_offset(x[l], y[l], c)));
    // march_limit
    let sin_delta = splat(c.radius) / len;
    let mut unbounded = !sin_delta.simd_lt(one);
    let cos_delta = (one - sin_delta * sin_delta).sqrt();
    let cos_lim = cos_delta * splat(c.cos_margin) - sin_delta * splat(c.sin_margin);
    unbounded |= !cos_lim.simd_gt(zero);
    // `x0 = (q, -1)` and `e`'s z is 0, so that their z terms below are `1`, `-0` and
    // `+0`: adding `-0` changes no value, nor adding `+0` to a sum of squares (never
    // `-0`).
    let ex = dx * splat(2.0 * c.tx / c.width as f32);
    let ey = dy * splat(-2.0 * c.ty / c.height as f32);
    let a = qx * qx + qy * qy + one;
    let b = qx * ex + qy * ey;
    let ee = ex * ex + ey * ey;
    let s2 = one - cos_lim * cos_lim;
    let qa = b * b - cos_lim * cos_lim * a * ee;
    unbounded |= !qa.simd_lt(zero);
    let qb = two * a * b * s2;
    let qc = a * a * s2;
    let t_max = (-qb - max0(qb * qb - splat(4.0) * qa * qc).sqrt()) / (two * qa);
    let n = (t_max / splat(c.step_px) - j).floor() + two;
    unbounded |= !n.simd_lt(splat(c.max_samples as f32));
    let unbounded: I32s = wide::bytemuck::cast(unbounded);
    // `u32` bits: `max_samples` may not fit an `i32`, the bounded counts below it do.
    let count = unbounded.select(I32s::splat(c.max_samples as i32), max0(n).fast_trunc_int());
    let surface = surface.to_bitmask();
    let occluded = occluded.to_bitmask();
    let settled = (within_bias | no_dir).to_bitmask();
    *st = Starts {
        x,
        y,
        p: [px, py, pz],
        n: [nx, ny, nz],
        cos_t,
        d: [dx, dy],
        j,
        count,
        march: surface & !occluded & !settled,
        verdict: lanes_in(surface).select(
            lanes_in(occluded).select(code(Visibility::Occluded), code(Visibility::Visible)),
            code(Visibility::NoSurface),
        ),
        m: [zero; 3],
        limit: zero,
        far: zero,
        plane: 0,
        valid,
    };
    if !PLANES {
        return;
    }
    // cone_half_space
    let tx = nx * cos_a - vx;
    let ty = ny * cos_a - vy;
    let tz = nz * cos_a - vz;
    let tl = (tx * tx + ty * ty + tz * tz).sqrt();
    let flat = !tl.simd_gt(splat(1e-6));
    let r = one / tl;
    let (tx, ty, tz) = (tx * r, ty * r, tz * r);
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
    let far = (zz + splat(c.radius)) * splat(1.0 + ssro::SKIP_FAR_MARGIN);
    (st.m, st.limit, st.far) = ([mx, my, mz], limit, far);
    st.plane = !no_plane.to_bitmask() & ((1 << LANES) - 1);
}

/// [`LANES`] reads from a slice at once.
mod gather {
    use super::{F32s, I32s};

    /// `[data[idx[0]], .., data[idx[LANES - 1]]]`; panics if an index is out of bounds,
    /// as indexing does.
    #[cfg(test)]
    pub fn gather(data: &[f32], idx: I32s) -> F32s {
        gather_masked(data, idx, wide::bytemuck::cast(I32s::splat(-1)))
    }

    /// Lane `l` is `data[idx[l]]` where `mask` is set (all bits) in lane `l`, else 0.0;
    /// panics if one of those indices is out of bounds, as indexing does. The other
    /// lanes' indices may be anything: they are not read. One masked gather after checking
    /// the indices at once (`read_lanes`). For the tiles of the empty-space tests, lane
    /// reads as in `Texels::read` instead were within noise on the EPYC VMs.
    #[inline(always)]
    pub fn gather_masked(data: &[f32], idx: I32s, mask: F32s) -> F32s {
        let len = i32::try_from(data.len()).expect("fewer than 2^31 texels");
        let ok = idx.simd_ge(I32s::ZERO) & idx.simd_lt(I32s::splat(len));
        let read: I32s = wide::bytemuck::cast(mask);
        assert!((read & !ok).none(), "gather index out of bounds");
        // SAFETY: every index whose lane is in `mask` was just checked to lie in
        // `0..data.len()`.
        #[allow(unsafe_code)]
        unsafe {
            read_lanes(data, idx, mask)
        }
    }

    /// Whether the CPU says it was made by AMD (`cpuid` leaf 0: "AuthenticAMD"), whose
    /// gathers are slow against lane reads on some of its CPUs ([`super::DepthReads`]).
    /// `false` off x86_64.
    pub fn made_by_amd() -> bool {
        #[cfg(target_arch = "x86_64")]
        {
            // SAFETY: every x86_64 CPU has `cpuid`, and leaf 0 (the vendor) always
            // exists. (Safe to call in newer Rust, hence `unused_unsafe`.)
            #[allow(unsafe_code, unused_unsafe)]
            let r = unsafe { std::arch::x86_64::__cpuid(0) };
            let vendor = [r.ebx, r.edx, r.ecx].map(u32::to_le_bytes);
            vendor.concat() == b"AuthenticAMD"
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    }

    /// Lanes whose positions `(x, y)` lie in an image `width` by `height` (both given
    /// on every lane): `0 <= x < width` and `0 <= y < height` (a NaN does not).
    #[inline(always)]
    pub fn in_bounds(x: F32s, y: F32s, width: F32s, height: F32s) -> F32s {
        let zero = F32s::ZERO;
        x.simd_ge(zero) & y.simd_ge(zero) & x.simd_lt(width) & y.simd_lt(height)
    }

    /// A `width x height` image stored row by row, checked once so that its reads
    /// ([`Texels::read`]) need no check of their own: made once per group of lanes, the
    /// checks left the march's step (with indices read as `u32`, which needs no sign
    /// extension, 5% fewer instructions in the cathedral's pass).
    pub struct Texels<'a> {
        image: &'a [f32],
        width: I32s,
        w: F32s,
        h: F32s,
    }

    impl<'a> Texels<'a> {
        /// Panics where `image` holds fewer than `width * height` values, or none, or the
        /// image has more than 2^31 - 1 texels or a side over 2^24.
        pub fn new(image: &'a [f32], width: u32, height: u32) -> Self {
            const EXACT: u32 = 1 << 24;
            let texels = u64::from(width) * u64::from(height);
            assert!(
                width <= EXACT && height <= EXACT && texels <= i32::MAX as u64,
                "image of {width}x{height} texels"
            );
            assert!(texels <= image.len() as u64, "image slice too short");
            assert!(!image.is_empty(), "an empty image");
            Texels {
                image,
                width: I32s::splat(width as i32),
                w: F32s::splat(width as f32),
                h: F32s::splat(height as f32),
            }
        }

        /// The texels at positions `(x, y)`: for each lane, its texel column and row (the
        /// truncations of `x` and `y`, their floors inside the image), the texel's index,
        /// whether the position lies in the image ([`in_bounds`]), and the texel's value
        /// where it does and `mask` is set, else 0.0. Outside the image column, row and
        /// index are meaningless.
        ///
        /// The indices it reads need no check of their own: a lane in the image has
        /// `0 <= x < width`, so its column `0 <= tx <= width - 1` (both exact in `f32`, at
        /// most 2^24), likewise its row, and its index `ty width + tx` lies in
        /// `0..width * height`, which fits an `i32` and the slice (checked by
        /// [`Texels::new`]).
        ///
        /// With `GATHER` the values are one masked gather (one `vgatherdps` with AVX-512,
        /// two with AVX2), else they are read lane by lane ([`super::DepthReads`]). Other
        /// ways to make or read the indices (in floats, through memory, off the live
        /// lanes) were no faster, and a window of 16 x 8 texels loaded by rows was
        /// 1.34-1.43 times as long (PERFORMANCE.md, "A step's depths", "Dropped: other
        /// reads and checks of a step").
        #[inline(always)]
        pub fn read<const GATHER: bool>(
            &self,
            x: F32s,
            y: F32s,
            mask: F32s,
        ) -> (I32s, I32s, I32s, F32s, F32s) {
            let inside = in_bounds(x, y, self.w, self.h);
            let (tx, ty) = (x.fast_trunc_int(), y.fast_trunc_int());
            let texel = ty * self.width + tx;
            let read = mask & inside;
            let z = if GATHER {
                // SAFETY: every lane in `read` lies in the image, so its index lies in
                // `0..width * height` and in `image` (see above).
                #[allow(unsafe_code)]
                unsafe {
                    read_lanes(self.image, texel, read)
                }
            } else {
                // Lanes that do not read read index 0 (no branch per lane), then give 0.0.
                let reads: I32s = wide::bytemuck::cast(read);
                let at = (texel & reads).to_array();
                let image = self.image;
                // SAFETY: every lane in `read` lies in the image, so its index lies in
                // `0..width * height` and in `image` (see above); the other lanes read
                // index 0, which lies in `image` (not empty, checked). Indices are not
                // negative, so `as u32` keeps them.
                #[allow(unsafe_code)]
                let v = super::lanes_of(std::array::from_fn(|l| unsafe {
                    *image.get_unchecked(at[l] as u32 as usize)
                }));
                read.select(v, F32s::ZERO)
            };
            (tx, ty, texel, z, inside)
        }
    }

    /// Lane `l` is `data[idx[l]]` where `mask` is set (all bits) in lane `l`, else 0.0.
    /// With AVX-512 one masked `vgatherdps`, with AVX2 two (a half each), else indexed
    /// reads.
    ///
    /// # Safety
    ///
    /// Every index whose lane is in `mask` lies in `0..data.len()`; the other lanes'
    /// indices may be anything: they are not read.
    #[inline(always)]
    #[allow(unsafe_code)]
    unsafe fn read_lanes(data: &[f32], idx: I32s, mask: F32s) -> F32s {
        #[cfg(all(target_arch = "x86_64", target_feature = "avx512f"))]
        {
            let v: safe_arch::m512i = wide::bytemuck::cast(idx);
            let k = mask.to_bitmask() as u16;
            // SAFETY: AVX-512F is enabled at compile time, and every index whose lane
            // is in `k` lies in `0..data.len()` (the caller's promise), so each 4-byte
            // read is inside `data`; the lanes not in `k` read nothing.
            let r = unsafe {
                std::arch::x86_64::_mm512_mask_i32gather_ps::<4>(
                    std::arch::x86_64::_mm512_setzero_ps(),
                    k,
                    v.0,
                    data.as_ptr(),
                )
            };
            wide::bytemuck::cast(safe_arch::m512(r))
        }
        #[cfg(all(
            target_arch = "x86_64",
            target_feature = "avx2",
            not(target_feature = "avx512f")
        ))]
        {
            // Sixteen lanes in two AVX registers: a gather for each half.
            let v: [safe_arch::m256i; 2] = wide::bytemuck::cast(idx);
            let m: [safe_arch::m256; 2] = wide::bytemuck::cast(mask);
            let r = [0, 1].map(|h| {
                // SAFETY: AVX2 is enabled at compile time, and every index whose lane
                // has its sign bit set in `m` (mask lanes are all ones or all zeros) lies
                // in `0..data.len()` (the caller's promise), so each 4-byte read is
                // inside `data`; the other lanes read nothing.
                let r = unsafe {
                    std::arch::x86_64::_mm256_mask_i32gather_ps::<4>(
                        std::arch::x86_64::_mm256_setzero_ps(),
                        data.as_ptr(),
                        v[h].0,
                        m[h].0,
                    )
                };
                safe_arch::m256(r)
            });
            wide::bytemuck::cast(r)
        }
        #[cfg(not(all(target_arch = "x86_64", target_feature = "avx2")))]
        {
            let (i, r) = (
                idx.to_array(),
                wide::bytemuck::cast::<F32s, I32s>(mask).to_array(),
            );
            F32s::new(std::array::from_fn(|l| {
                if r[l] != 0 {
                    data[i[l] as usize]
                } else {
                    0.0
                }
            }))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::gather::{gather, gather_masked, Texels};
    use super::{gather, BallLanes, DepthReads, F32s, I32s, Screen, LANES};
    use glam::Vec3;
    use ssro_core::camera::Projection;
    use ssro_core::ssro::{self, reconstruct_with, RayTable};
    use ssro_core::{SsroConstants, SsroParams};

    /// The lanes in the bits of `bits`, as a mask.
    fn lanes(bits: u32) -> F32s {
        wide::bytemuck::cast(I32s::new(std::array::from_fn(|l| {
            -((bits >> l & 1) as i32)
        })))
    }

    /// Indices `0..LANES` with lane `k` set to `v`.
    fn with(k: usize, v: i32) -> I32s {
        I32s::new(std::array::from_fn(|l| if l == k { v } else { l as i32 }))
    }

    /// Image sizes and fields of view the lane tests run at: ordinary, small and wide,
    /// and long and narrow.
    const FRAMES: [(u32, u32, f32); 3] = [(1280, 1024, 60.0), (333, 77, 120.0), (4096, 16, 10.0)];

    /// A vector whose lane `l` is `f(l)`.
    fn by_lane(f: &dyn Fn(usize) -> f32) -> F32s {
        F32s::new(std::array::from_fn(f))
    }

    /// A small deterministic generator (PCG hashes of a counter), uniform in `[0, 1)`.
    struct Rng(u32);

    impl Rng {
        fn unit(&mut self) -> f32 {
            self.0 = self.0.wrapping_add(1);
            (ssro::pcg_hash(self.0) >> 8) as f32 / (1u32 << 24) as f32
        }
        /// A pixel of a `w x h` image, uniform.
        fn pixel(&mut self, w: u32, h: u32) -> (u32, u32) {
            (
                (self.unit() * w as f32) as u32,
                (self.unit() * h as f32) as u32,
            )
        }
        /// Log-uniform in `[lo, hi)`.
        fn log(&mut self, lo: f32, hi: f32) -> f32 {
            lo * (hi / lo).powf(self.unit())
        }
        /// `v` moved by up to `k` ulps either way.
        fn ulps(&mut self, v: f32, k: u32) -> f32 {
            let d = (self.unit() * (2 * k + 1) as f32) as i32 - k as i32;
            if v == 0.0 || !v.is_finite() {
                return v;
            }
            f32::from_bits((v.to_bits() as i32 + d) as u32)
        }
    }

    /// The lanes' ball test gives, lane by lane, the core's
    /// [`ssro::SkipBall::region_outside`] on the same box and depth, on boxes about the
    /// depths where it decides (the far side of each lane's ball along the box's
    /// nearest ray), at several image sizes and fields of view; and both pass and fail.
    #[test]
    fn the_lanes_ball_test_is_the_cores() {
        let mut rng = Rng(3);
        let (mut passed, mut failed, mut differ) = (0u32, 0u32, 0u32);
        for (w, h, fov) in FRAMES {
            let proj = Projection::new(w, h, fov);
            let rays = RayTable::new(&proj);
            let params = SsroParams {
                radius: 3.0,
                ..SsroParams::default()
            };
            let c = SsroConstants::new(&params, &proj).unwrap();
            let lines = ssro::ray_lines(&c);
            for _ in 0..500 {
                let mut lanes = Vec::new();
                for _ in 0..LANES {
                    let (x0, y0) = rng.pixel(w, h);
                    let p = reconstruct_with(&rays, x0, y0, rng.log(0.5, 50.0));
                    let mut at = |v: u32, n: u32| {
                        (v as f32 + (rng.unit() - 0.5) * 40.0)
                            .clamp(0.0, (n - 1) as f32)
                            .floor()
                    };
                    let (xa, xb, ya, yb) = (at(x0, w), at(x0, w), at(y0, h), at(y0, h));
                    let (x, y) = ((xa.min(xb), xa.max(xb)), (ya.min(yb), ya.max(yb)));
                    let z = -p.z * rng.log(0.5, 2.0);
                    lanes.push((p, x, y, z));
                }
                let v = by_lane;
                let p = [0, 1, 2].map(|k| v(&|l| lanes[l].0[k]));
                let ball = BallLanes::new(p, &c, &lines);
                let got = ball
                    .region_outside(
                        v(&|l| lanes[l].3),
                        (v(&|l| lanes[l].1 .0), v(&|l| lanes[l].1 .1)),
                        (v(&|l| lanes[l].2 .0), v(&|l| lanes[l].2 .1)),
                    )
                    .to_bitmask();
                for (l, &(p, x, y, z)) in lanes.iter().enumerate() {
                    let want = ssro::skip_ball(p, c.radius, &lines).region_outside(z, x, y, &lines);
                    // Without FMA the lanes' multiply-adds round twice, the core's once.
                    if cfg!(target_feature = "fma") {
                        assert_eq!(
                            got >> l & 1 == 1,
                            want,
                            "lane {l}: P {p} box {x:?} {y:?} z {z}"
                        );
                    } else if (got >> l & 1 == 1) != want {
                        differ += 1;
                    }
                    if want {
                        passed += 1;
                    } else {
                        failed += 1;
                    }
                }
            }
        }
        assert!(
            passed > 1000 && failed > 1000,
            "{passed} passed, {failed} failed"
        );
        assert!(differ * 1000 <= passed + failed, "{differ} lanes differ");
    }

    /// Every sample the exact blocked test blocks passes the screen, on samples placed
    /// within a few ulps of both of the test's thresholds (where rounding decides), at
    /// several image sizes, fields of view and radii; and the screen is not a pass-all:
    /// it rejects nearly every sample far from the thresholds that the test rejects.
    #[test]
    fn the_screen_lets_through_every_sample_that_blocks() {
        let mut rng = Rng(7);
        let (mut blocked, mut far_misses, mut far_passed) = (0u32, 0u32, 0u32);
        for (w, h, fov) in FRAMES {
            let proj = Projection::new(w, h, fov);
            let rays = RayTable::new(&proj);
            for radius in [0.5f32, 6.0, 1e4, f32::INFINITY] {
                let params = SsroParams {
                    radius,
                    ..SsroParams::default()
                };
                let mut c = SsroConstants::new(&params, &proj).unwrap();
                for _ in 0..400 {
                    // Lane `l`: own pixel and depth, a sample texel and depth, a normal and
                    // a threshold; `near` lanes put the sample at the radius and on the cone.
                    let near = rng.unit() < 0.75;
                    let mut lanes = Vec::new();
                    for _ in 0..LANES {
                        let (x0, y0) = rng.pixel(w, h);
                        let z0 = rng.log(0.01, 1e4);
                        let p = reconstruct_with(&rays, x0, y0, z0);
                        let (x, y) = (
                            (x0 as f32 + (rng.unit() - 0.5) * 64.0).clamp(0.0, (w - 1) as f32)
                                as u32,
                            (y0 as f32 + (rng.unit() - 0.5) * 64.0).clamp(0.0, (h - 1) as f32)
                                as u32,
                        );
                        let z = z0 * rng.log(0.5, 2.0);
                        let wv = reconstruct_with(&rays, x, y, z) - p;
                        let n = Vec3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5)
                            .normalize_or(Vec3::Z);
                        let len = wv.length();
                        let cos_t = if near && len > 0.0 {
                            rng.ulps(n.dot(wv) / len, 4).clamp(-1.0, 1.0)
                        } else {
                            rng.unit() * 2.0 - 1.0
                        };
                        lanes.push((p, n, cos_t, x, y, z, wv, len));
                    }
                    // One radius for the whole vector: at one lane's `|w|`, give or take
                    // ulps, for the near trials.
                    c.radius = if near {
                        rng.ulps(lanes[0].7, 4).max(f32::MIN_POSITIVE)
                    } else {
                        radius.min(f32::MAX)
                    };
                    let v = by_lane;
                    let p = [0, 1, 2].map(|k| v(&|l| lanes[l].0[k]));
                    let n = [0, 1, 2].map(|k| v(&|l| lanes[l].1[k]));
                    let screen = Screen::new(p, &c, &ssro::ray_lines(&c));
                    let may = screen
                        .may_block(
                            v(&|l| lanes[l].3 as f32),
                            v(&|l| lanes[l].4 as f32),
                            v(&|l| lanes[l].5),
                            p,
                            n,
                            v(&|l| lanes[l].2),
                        )
                        .to_bitmask();
                    let kt = c.tx.abs() + c.ty.abs() + 1.0;
                    for (l, &(_, n, cos_t, .., z, wv, len)) in lanes.iter().enumerate() {
                        let hit = ssro::is_blocked(n, wv, cos_t, c.radius);
                        let passed = may >> l & 1 != 0;
                        assert!(
                            !hit || passed,
                            "lane {l} of {:?}: blocked, screened out",
                            lanes[l]
                        );
                        blocked += hit as u32;
                        // Misses by far more than the screen's margin, whose scale is
                        // `kt z + |w|` (the rounding of `w`'s parts).
                        let s = 1e-3 * (kt * z + len);
                        let clear = len > c.radius + s || n.dot(wv) < cos_t * len - s;
                        if !near && clear {
                            far_misses += 1;
                            far_passed += passed as u32;
                        }
                    }
                }
            }
        }
        assert!(
            blocked > 5_000,
            "only {blocked} samples blocked: the trials miss the thresholds"
        );
        assert!(far_misses > 5_000, "only {far_misses} clear misses");
        assert!(
            far_passed == 0,
            "{far_passed} of {far_misses} clear misses passed the screen"
        );
    }

    #[test]
    fn gather_reads_what_indexing_reads() {
        let data: Vec<f32> = (0..101).map(|i| i as f32 * 0.5).collect();
        let idx: [i32; LANES] =
            std::array::from_fn(|l| [0, 99, 3, 3, 50, 7, 98, 1][l % 8] + l as i32 / 8);
        let got = gather(&data, I32s::new(idx)).to_array();
        assert_eq!(got, idx.map(|i| data[i as usize]));
    }

    #[test]
    #[should_panic(expected = "out of bounds")]
    fn gather_past_the_end_panics() {
        let data = [1.0f32; LANES];
        gather(&data, with(LANES - 1, LANES as i32));
    }

    #[test]
    fn a_masked_gather_reads_only_its_lanes() {
        let data: Vec<f32> = (1..=LANES).map(|i| i as f32).collect();
        // The odd lanes hold indices far out of bounds, and are not read.
        let idx = I32s::new(std::array::from_fn(|l| {
            if l % 2 == 0 {
                (LANES - 1 - l) as i32
            } else {
                i32::MIN + l as i32
            }
        }));
        let even = (0..LANES).step_by(2).fold(0, |b, l| b | 1 << l);
        let got = gather_masked(&data, idx, lanes(even)).to_array();
        let want: [f32; LANES] =
            std::array::from_fn(|l| if l % 2 == 0 { data[LANES - 1 - l] } else { 0.0 });
        assert_eq!(got, want);
    }

    #[test]
    #[should_panic(expected = "out of bounds")]
    fn a_masked_gather_checks_the_lanes_it_reads() {
        let data = [1.0f32; LANES];
        gather_masked(&data, with(5, LANES as i32), lanes(1 << 5));
    }

    #[test]
    #[should_panic(expected = "out of bounds")]
    fn gather_below_zero_panics() {
        let data = [1.0f32; LANES];
        gather(&data, with(3, -1));
    }

    #[test]
    fn texel_reads_are_the_texels_of_positions_inside_the_image() {
        let (w, h) = (7u32, 5u32);
        let image: Vec<f32> = (0..w * h).map(|i| 1.0 + i as f32).collect();
        // Inside, on the edges, just outside each edge, far outside and NaN.
        let pos: [(f32, f32); 16] = [
            (0.0, 0.0),
            (6.99, 4.99),
            (3.5, 2.25),
            (0.0, 4.5),
            (6.5, 0.0),
            (-0.01, 2.0),
            (2.0, -0.01),
            (7.0, 2.0),
            (2.0, 5.0),
            (-1e9, 3.0),
            (3.0, 1e9),
            (f32::NAN, 1.0),
            (1.0, f32::NAN),
            (f32::INFINITY, 1.0),
            (5.0, 3.0),
            (1.0, 1.0),
        ];
        let x = F32s::new(std::array::from_fn(|l| pos[l % 16].0));
        let y = F32s::new(std::array::from_fn(|l| pos[l % 16].1));
        // Every lane but 15 reads.
        let all: u32 = (1 << LANES) - 1;
        let mask = lanes(all & !(1 << 15));
        let texels = Texels::new(&image, w, h);
        // Both ways of reading a step's depths (`DepthReads`).
        for got in [
            texels.read::<true>(x, y, mask),
            texels.read::<false>(x, y, mask),
        ] {
            check_texel_reads(&image, w, h, &pos, got);
        }
    }

    /// What `Texels::read` gave for the positions `pos` (lane `l` at `pos[l % 16]`), every
    /// lane but 15 reading, checked against indexing.
    fn check_texel_reads(
        image: &[f32],
        w: u32,
        h: u32,
        pos: &[(f32, f32); 16],
        (tx, ty, texel, z, inside): (I32s, I32s, I32s, F32s, F32s),
    ) {
        let (tx, ty, texel, z) = (tx.to_array(), ty.to_array(), texel.to_array(), z.to_array());
        let inside = inside.to_bitmask();
        for l in 0..LANES {
            let (px, py) = pos[l % 16];
            let want_in = px >= 0.0 && py >= 0.0 && px < w as f32 && py < h as f32;
            assert_eq!(inside >> l & 1 == 1, want_in, "lane {l} at ({px}, {py})");
            if want_in {
                let (fx, fy) = (px.floor() as i32, py.floor() as i32);
                assert_eq!((tx[l], ty[l], texel[l]), (fx, fy, fy * w as i32 + fx));
                let read = l != 15;
                let want = if read { image[texel[l] as usize] } else { 0.0 };
                assert_eq!(z[l], want, "lane {l}");
            } else {
                assert_eq!(z[l], 0.0, "lane {l} outside the image reads nothing");
            }
        }
    }

    #[test]
    fn depth_reads_follow_the_vendor_and_the_lanes() {
        // What `for_this_cpu` must give, from what std says of this CPU (the vendor
        // string read another way: AMD's CPUs are the ones with SSE4a).
        #[cfg(target_arch = "x86_64")]
        assert_eq!(
            gather::made_by_amd(),
            std::arch::is_x86_feature_detected!("sse4a"),
            "vendor string and SSE4a disagree (a Hygon CPU has SSE4a and another name)"
        );
        let want = if cfg!(target_feature = "avx512f") && !gather::made_by_amd() {
            DepthReads::Gather
        } else {
            DepthReads::Lanes
        };
        // Sixteen lanes with AVX2 (one register with AVX-512, two without), else eight.
        assert_eq!(LANES, if cfg!(target_feature = "avx2") { 16 } else { 8 });
        assert_eq!(DepthReads::for_this_cpu(), want);
        assert_eq!(DepthReads::default(), want);
    }

    #[test]
    #[should_panic(expected = "an empty image")]
    fn texel_reads_refuse_an_empty_image() {
        // Lane reads (`DepthReads::Lanes`) read index 0 for the lanes that read nothing,
        // which an empty slice does not have; both ways refuse it alike.
        let zero = F32s::ZERO;
        Texels::new(&[], 0, 5).read::<false>(zero, zero, lanes(1));
    }

    #[test]
    #[should_panic(expected = "image slice too short")]
    fn texel_reads_check_the_image_size() {
        let image = [1.0f32; 34];
        let zero = F32s::ZERO;
        Texels::new(&image, 7, 5).read::<true>(zero, zero, lanes(1));
    }
}
