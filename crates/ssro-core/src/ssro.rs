//! The per-pixel SSRO math: the one definition that the CPU backend calls and
//! `shaders/common.wgsl` mirrors function for function, name for name.
//!
//! All positions and normals are in view space (camera at the origin, looking down -Z).

use glam::{Vec2, Vec3};

use crate::camera::Projection;
use crate::params::SsroConstants;

/// Linear depth stored for pixels without a surface. WGSL does not promise
/// infinities, and `0.0` is never a valid linear depth, so every backend can
/// store and test it exactly.
pub const NO_SURFACE: f32 = 0.0;

/// Below this length of the dimensionless screen direction (see
/// [`march_direction`]) the reflection heads straight back to the eye and nothing
/// on screen can block it.
pub const MIN_MARCH_DIR: f32 = 1e-5;

/// Result of the visibility test for one pixel. The discriminants are the 8-bit
/// grey levels of `visibility.png`.
#[repr(u8)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Visibility {
    /// The reflection ray is blocked: shade with DARK.
    Occluded = 0,
    /// No surface at this pixel.
    NoSurface = 128,
    /// The reflection ray reaches the environment.
    Visible = 255,
}

impl Visibility {
    /// Decodes an 8-bit grey level written by [`Visibility::code`].
    pub fn from_code(c: u8) -> Option<Self> {
        match c {
            0 => Some(Visibility::Occluded),
            128 => Some(Visibility::NoSurface),
            255 => Some(Visibility::Visible),
            _ => None,
        }
    }

    /// The 8-bit grey level: 255 visible, 0 occluded, 128 no surface.
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// Normalized device coordinates `(u, v)` of pixel `(x, y)`'s centre:
/// `u = 2(x+0.5)/W - 1`, `v = 1 - 2(y+0.5)/H`.
#[inline]
pub fn pixel_center_ndc(x: u32, y: u32, proj: &Projection) -> Vec2 {
    let u = 2.0 * (x as f32 + 0.5) / proj.width as f32 - 1.0;
    let v = 1.0 - 2.0 * (y as f32 + 0.5) / proj.height as f32;
    Vec2::new(u, v)
}

/// View-space position of the surface seen at pixel `(x, y)`'s centre at linear depth `z`:
/// `P = z * (u*tx, v*ty, -1)`.
#[inline]
pub fn reconstruct(x: u32, y: u32, z: f32, proj: &Projection) -> Vec3 {
    let uv = pixel_center_ndc(x, y, proj);
    Vec3::new(uv.x * proj.tx * z, uv.y * proj.ty * z, -z)
}

/// Continuous pixel coordinates (y down, centres at `+0.5`) of a view-space point in
/// front of the camera. The inverse of [`reconstruct`].
#[inline]
pub fn project(p: Vec3, proj: &Projection) -> Vec2 {
    let z = -p.z;
    let u = p.x / (z * proj.tx);
    let v = p.y / (z * proj.ty);
    Vec2::new(
        (u + 1.0) * 0.5 * proj.width as f32,
        (1.0 - v) * 0.5 * proj.height as f32,
    )
}

/// The 2x3 Jacobian of [`project`] at `p`, as its two rows, in pixels per view-space unit:
/// `(f/z) * [[1, 0, px/z], [0, -1, -py/z]]` with `f` the focal length in pixels.
///
/// Its null space is the line through the eye, so `J v = 0` and `J n`, `J (n - v)` and
/// `J r` all point the same way.
#[inline]
pub fn projection_jacobian(p: Vec3, proj: &Projection) -> [Vec3; 2] {
    let z = -p.z;
    let s = proj.focal_px() / z;
    [
        Vec3::new(s, 0.0, s * p.x / z),
        Vec3::new(0.0, -s, -s * p.y / z),
    ]
}

/// Mirror reflection of the view ray at `p` about the unit normal `n`:
/// `r = 2 (n.v) n - v` with `v = normalize(-p)` pointing to the eye.
#[inline]
pub fn reflection_dir(p: Vec3, n: Vec3) -> Vec3 {
    let v = (-p).normalize();
    2.0 * n.dot(v) * n - v
}

/// The pixel ray through view-space point `p`, `(p.x, p.y) / -p.z`: the point of the
/// image plane `z = -1` on `p`'s view ray. For `p` = [`reconstruct`]`(x, y, z)` it is, up
/// to rounding, the [`PixelRays::ray`] of pixel `(x, y)` that `reconstruct` scales by `z`;
/// the march takes that ray itself, exact, rather than divide it back out of `p`.
#[inline]
pub fn image_plane(p: Vec3) -> Vec2 {
    Vec2::new(p.x, p.y) / -p.z
}

/// Unit screen direction `d` of the march from a point with pixel ray `q` (its
/// [`image_plane`] point, [`PixelRays::ray`] of its pixel) and normal `n`: the direction
/// of `J n` (see [`projection_jacobian`]), which for `n.v > 0` is the screen direction of
/// the reflection ray. `None` when it is shorter than [`MIN_MARCH_DIR`] (the reflection
/// heads back to the eye).
///
/// `J n` is computed without its common factor `f/z`, so the length compared with the
/// threshold is dimensionless: `|(nx + nz qx, -(ny + nz qy))|`. Written in `q`
/// (`px / z = qx`) and normalized by one reciprocal, it needs one division, not four.
#[inline]
pub fn march_direction(q: Vec2, n: Vec3) -> Option<Vec2> {
    let d = screen_normal(q, n);
    let len = d.length();
    if len < MIN_MARCH_DIR {
        None
    } else {
        Some(d * (1.0 / len))
    }
}

/// What the bias and the viewing angle leave of the blocked test at one pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Threshold {
    /// `n.v <= 0` (an interpolated normal facing away from the eye, or NaN): the
    /// reflection ray starts into the surface, so the pixel is occluded. The
    /// ray-traced reference agrees: such a ray runs into the surface it leaves.
    Occluded,
    /// `alpha <= bias`: no sample can have an angle below `alpha - bias`.
    Visible,
    /// March, and block where `dot(n, w) > cos_t * |w|`, `cos_t = cos(alpha - bias)`.
    Test(f32),
}

/// The cosine threshold of the blocked test for `cos_a = n.v`:
/// `cos(alpha - bias) = cos_a cos_b + sin_a sin_b`, no `acos` needed.
#[inline]
pub fn blocking_threshold(cos_a: f32, c: &SsroConstants) -> Threshold {
    // Written so that NaN falls into the first branch.
    if !(cos_a > 0.0) {
        return Threshold::Occluded;
    }
    if cos_a >= c.cos_bias {
        return Threshold::Visible;
    }
    let sin_a = (1.0 - cos_a * cos_a).max(0.0).sqrt();
    Threshold::Test(cos_a * c.cos_bias + sin_a * c.sin_bias)
}

/// The blocked test of one sample (DESIGN.md section 3.4): `w = P_i - P` blocks iff it
/// lies within the radius and its angle to `n` is below the threshold angle,
/// i.e. `dot(n, w) > cos_t * |w|`.
#[inline]
pub fn is_blocked(n: Vec3, w: Vec3, cos_t: f32, radius: f32) -> bool {
    let len = w.length();
    len <= radius && n.dot(w) > cos_t * len
}

/// Signed margin of the blocked test, `dot(n, w) - cos_t |w|`, divided by `|w|`: the
/// cosine distance from the threshold. Used to tell genuine disagreements between
/// backends from float rounding at the threshold.
#[inline]
pub fn blocked_margin(n: Vec3, w: Vec3, cos_t: f32) -> f32 {
    let len = w.length();
    if len > 0.0 {
        n.dot(w) / len - cos_t
    } else {
        -cos_t
    }
}

/// The PCG hash (Jarzynski & Olano 2020), the integer hash every backend uses.
#[inline]
pub fn pcg_hash(input: u32) -> u32 {
    let state = input.wrapping_mul(747796405).wrapping_add(2891336453);
    let word = ((state >> ((state >> 28).wrapping_add(4))) ^ state).wrapping_mul(277803737);
    (word >> 22) ^ word
}

/// Start offset `j` in (0, 1] of pixel `(x, y)`'s march: 1 for the plain method, a
/// 24-bit hash of pixel and seed with jitter on. The values are exact in f32.
#[inline]
pub fn start_offset(x: u32, y: u32, c: &SsroConstants) -> f32 {
    if c.jitter == 0 {
        return 1.0;
    }
    let h = pcg_hash(x.wrapping_add(pcg_hash(y.wrapping_add(pcg_hash(c.seed)))));
    ((h >> 8) + 1) as f32 * (1.0 / 16_777_216.0)
}

/// How many samples of pixel `p`'s march along `d` (unit, pixels) can lie within the
/// occlusion radius: `max_samples`, or fewer when the radius is finite. `q` is `p`'s
/// pixel ray, as [`march_direction`] takes it.
///
/// Every point within `R` of `P` is seen from the eye within the cone of half-angle
/// `delta = asin(R / |P|)` around `P`. Along the march line the angle between the view
/// ray of `q(t) = s + t d` and `P` grows with `t`, so once it exceeds `delta` plus the
/// angle one pixel subtends (the texel centre read is within a pixel of `q`), no later
/// sample can block. The bound is solved per pixel as a quadratic in `t` in the image
/// plane, so the march itself pays nothing; it changes no result.
#[inline]
pub fn march_limit(p: Vec3, q: Vec2, d: Vec2, j: f32, c: &SsroConstants) -> u32 {
    let len = p.length();
    let sin_delta = c.radius / len;
    if !(sin_delta < 1.0) {
        return c.max_samples; // the eye lies within the radius: no bound
    }
    let cos_delta = (1.0 - sin_delta * sin_delta).sqrt();
    // cos(delta + margin); beyond a right angle the cone covers the half-space: no bound.
    let cos_lim = cos_delta * c.cos_margin - sin_delta * c.sin_margin;
    if !(cos_lim > 0.0) {
        return c.max_samples;
    }
    // Image-plane (z = -1) point of P and the change of the view ray per pixel along d
    // (per pixel, the ray moves by 2 tx / W across and -2 ty / H down).
    let x0 = Vec3::new(q.x, q.y, -1.0);
    let e = Vec3::new(
        d.x * (2.0 * c.tx / c.width as f32),
        d.y * (-2.0 * c.ty / c.height as f32),
        0.0,
    );
    let (a, b, ee) = (x0.dot(x0), x0.dot(e), e.dot(e));
    let s2 = 1.0 - cos_lim * cos_lim;
    // cos(angle)^2 >= cos_lim^2  <=>  qa t^2 + qb t + qc >= 0.
    let qa = b * b - cos_lim * cos_lim * a * ee;
    if !(qa < 0.0) {
        return c.max_samples; // the line never leaves the cone
    }
    let qb = 2.0 * a * b * s2;
    let qc = a * a * s2;
    let t_max = (-qb - (qb * qb - 4.0 * qa * qc).max(0.0).sqrt()) / (2.0 * qa);
    // Samples i = 0.. sit at (i + j) step; keep every one with (i + j) step <= t_max,
    // plus one for rounding.
    let n = (t_max / c.step_px - j).floor() + 2.0;
    if !(n < c.max_samples as f32) {
        return c.max_samples;
    }
    n.max(0.0) as u32
}

/// Screen-space reflection-occlusion visibility of pixel `(x, y)` (DESIGN.md section 3).
///
/// `depth` is the whole linear-depth image (row-major, `width * height`, [`NO_SURFACE`]
/// where empty) and `normal` this pixel's view-space normal. Samples
/// `q_i = s + (i - 1 + j) step d`, `i = 1..=max_samples`, read the texel `floor(q_i)`;
/// the march stops at the image border, at the first blocking sample (equation (1) of
/// the paper: visible iff no sample blocks), and where [`march_limit`] shows that no
/// further sample lies within the radius.
#[inline]
pub fn visibility(x: u32, y: u32, depth: &[f32], normal: Vec3, c: &SsroConstants) -> Visibility {
    march(
        x,
        y,
        DepthLayers::one(depth),
        normal,
        c,
        &c.projection(),
        &mut (),
    )
}

/// The depth a march reads: the first layer, and optionally the second (the next surface
/// behind the first along each pixel's view ray, [`NO_SURFACE`] where there is none).
#[derive(Clone, Copy, Debug)]
pub struct DepthLayers<'a> {
    /// Linear depth of the visible surface.
    pub first: &'a [f32],
    /// Linear depth of the next surface behind it, if the G-buffer has it.
    pub second: Option<&'a [f32]>,
}

impl<'a> DepthLayers<'a> {
    /// One layer only.
    pub fn one(first: &'a [f32]) -> Self {
        DepthLayers {
            first,
            second: None,
        }
    }

    /// The layers of a G-buffer.
    pub fn of(g: &'a crate::GBuffer) -> Self {
        DepthLayers {
            first: &g.depth,
            second: g.depth2.as_deref(),
        }
    }
}

/// Where the march gets `(u tx, v ty)`, the view ray of a pixel centre at depth 1, that
/// [`reconstruct`] scales by depth: computed per call from the [`Projection`] (the
/// definition), or read from a [`RayTable`] that holds the very same values.
pub trait PixelRays {
    /// `(u tx, v ty)` of pixel `(x, y)`, bit for bit what [`reconstruct`] multiplies by `z`.
    fn ray(&self, x: u32, y: u32) -> Vec2;
}

impl PixelRays for Projection {
    #[inline(always)]
    fn ray(&self, x: u32, y: u32) -> Vec2 {
        let uv = pixel_center_ndc(x, y, self);
        Vec2::new(uv.x * self.tx, uv.y * self.ty)
    }
}

/// Per-frame tables of `u tx` per column and `v ty` per row: [`reconstruct`] without its
/// two divisions per sample, and with exactly its results.
#[derive(Clone, Debug)]
pub struct RayTable {
    ux: Vec<f32>,
    vy: Vec<f32>,
}

impl RayTable {
    /// Fills the tables for `proj`.
    pub fn new(proj: &Projection) -> Self {
        RayTable {
            ux: (0..proj.width).map(|x| proj.ray(x, 0).x).collect(),
            vy: (0..proj.height).map(|y| proj.ray(0, y).y).collect(),
        }
    }

    /// `u tx` of every column.
    pub fn columns(&self) -> &[f32] {
        &self.ux
    }

    /// `v ty` of every row.
    pub fn rows(&self) -> &[f32] {
        &self.vy
    }
}

impl PixelRays for RayTable {
    #[inline(always)]
    fn ray(&self, x: u32, y: u32) -> Vec2 {
        Vec2::new(self.ux[x as usize], self.vy[y as usize])
    }
}

/// The point at linear depth `z` on pixel ray `q` ([`PixelRays::ray`]): `(q z, -z)`.
#[inline(always)]
pub fn on_pixel_ray(q: Vec2, z: f32) -> Vec3 {
    Vec3::new(q.x * z, q.y * z, -z)
}

/// [`reconstruct`] through a [`PixelRays`].
#[inline(always)]
pub fn reconstruct_with<R: PixelRays>(rays: &R, x: u32, y: u32, z: f32) -> Vec3 {
    on_pixel_ray(rays.ray(x, y), z)
}

/// [`visibility`] on both depth layers (the second used where
/// [`crate::SsroParams::second_layer`] is on), reading pixel rays from `rays` (a
/// [`RayTable`] in the CPU backend, or the [`Projection`] itself).
#[inline]
pub fn visibility_with<R: PixelRays>(
    x: u32,
    y: u32,
    layers: DepthLayers,
    normal: Vec3,
    c: &SsroConstants,
    rays: &R,
) -> Visibility {
    march(x, y, layers, normal, c, rays, &mut ())
}

/// Watches a march step by step without changing it: how [`criticality`] and
/// [`MarchStats`] see what [`visibility`] does. Every method defaults to nothing, and
/// `()` observes nothing at no cost.
pub trait MarchObserver {
    /// The pixel has a surface; `cos_a = n.v`.
    #[inline(always)]
    fn start(&mut self, _cos_a: f32) {}
    /// The march begins: `raw_dir_len` is the length compared with [`MIN_MARCH_DIR`],
    /// `limit` the sample count from [`march_limit`].
    #[inline(always)]
    fn direction(&mut self, _raw_dir_len: f32, _limit: u32) {}
    /// Sample position `q` (continuous pixels) is about to be read.
    #[inline(always)]
    fn position(&mut self, _q: Vec2) {}
    /// A sample with a surface was tested: `w = P_i - P` (and again for the back of its
    /// slab when it blocked and has a thickness, with an infinite radius).
    #[inline(always)]
    fn tested(&mut self, _n: Vec3, _w: Vec3, _cos_t: f32, _radius: f32) {}
    /// The march left the image `distance` along the ray, compared with `threshold`
    /// ([`crate::EdgePolicy::Fade`] only).
    #[inline(always)]
    fn exit(&mut self, _distance: f32, _threshold: f32) {}
}

impl MarchObserver for () {}

/// What a march needs of its pixel, worked out once before the first sample: see
/// [`march_start`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarchStart {
    /// View-space position of the pixel's surface.
    pub p: Vec3,
    /// Its unit normal.
    pub n: Vec3,
    /// The cosine threshold of the blocked test ([`Threshold::Test`]).
    pub cos_t: f32,
    /// Unit screen direction of the march.
    pub d: Vec2,
    /// The pixel centre, where the march line starts.
    pub s: Vec2,
    /// Start offset ([`start_offset`]).
    pub j: f32,
    /// Samples to visit at most ([`march_limit`]).
    pub count: u32,
}

impl MarchStart {
    /// Continuous pixel position of sample `i`: `s + (i + j) step d`.
    #[inline(always)]
    pub fn position(&self, i: u32, c: &SsroConstants) -> Vec2 {
        self.s + (i as f32 + self.j) * c.step_px * self.d
    }
}

/// Everything [`march`] decides before its first sample: `Err` with the verdict where no
/// sample needs to be read (no surface, a normal facing away, an angle within the bias, a
/// reflection back to the eye), else the [`MarchStart`].
#[inline(always)]
pub fn march_start<R: PixelRays, O: MarchObserver>(
    x: u32,
    y: u32,
    z: f32,
    normal: Vec3,
    c: &SsroConstants,
    rays: &R,
    obs: &mut O,
) -> Result<MarchStart, Visibility> {
    if !(z > NO_SURFACE) {
        return Err(Visibility::NoSurface);
    }
    // reconstruct_with, keeping the ray for march_direction and march_limit.
    let q = rays.ray(x, y);
    let p = on_pixel_ray(q, z);
    let n = normal.normalize();
    let cos_a = n.dot((-p).normalize());
    obs.start(cos_a);
    let cos_t = match blocking_threshold(cos_a, c) {
        Threshold::Occluded => return Err(Visibility::Occluded),
        Threshold::Visible => return Err(Visibility::Visible),
        Threshold::Test(t) => t,
    };
    let Some(d) = march_direction(q, n) else {
        obs.direction(0.0, 0);
        return Err(Visibility::Visible);
    };
    let s = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
    let j = start_offset(x, y, c);
    let count = march_limit(p, q, d, j, c);
    obs.direction(raw_march_length(q, n), count);
    Ok(MarchStart {
        p,
        n,
        cos_t,
        d,
        s,
        j,
        count,
    })
}

/// Whether the ray passes behind a sample that blocked it: the sample at `at(zi)` (depth
/// `zi`, at index `texel` of the depth layers) stands for a surface that ends at its slab's back or at the
/// second layer, whichever is nearer, and a ray that is not blocked by that back point
/// runs behind it, free. `false` when the sample has no known back (the plain method).
#[inline(always)]
pub fn passes_behind<O: MarchObserver>(
    m: &MarchStart,
    zi: f32,
    texel: usize,
    second: Option<&[f32]>,
    c: &SsroConstants,
    at: impl Fn(f32) -> Vec3,
    obs: &mut O,
) -> bool {
    let mut back = f32::MAX;
    if has_slabs(c) {
        back = slab_back_depth(zi, c);
    }
    if let Some(d2) = second {
        let z2 = d2[texel];
        if z2 > NO_SURFACE {
            back = back.min(z2);
        }
    }
    if back < f32::MAX {
        let wb = at(back) - m.p;
        obs.tested(m.n, wb, m.cos_t, f32::MAX);
        is_blocked(m.n, wb, m.cos_t, f32::MAX)
    } else {
        false
    }
}

/// Angle in radians by which [`cone_half_space`] widens the blocking cone: more than
/// the float blocked test can err by (about `sqrt(2 * 2^-23)` where `cos_t` is near 1,
/// far less elsewhere), so that a skip never drops a sample the test would block.
pub const SKIP_CONE_MARGIN: f32 = 0.002;

/// `sin(SKIP_CONE_MARGIN)`, rounded to f32 (a test checks it).
pub const SKIP_SIN: f32 = 0.001_999_998_7;
/// `cos(SKIP_CONE_MARGIN)`, rounded to f32 (a test checks it).
pub const SKIP_COS: f32 = 0.999_998;

/// Relative margin by which [`SkipPlane::far`] lies beyond `z_P + radius`: far more
/// than the float `|w|` can fall short of `|w.z|` (a few units of `2^-24`), so that a
/// skip never drops a sample within the radius.
pub const SKIP_FAR_MARGIN: f32 = 1e-5;

/// Consecutive samples of a march that one empty-space test covers, in the CPU's lanes
/// and in the GPU pass: every `SKIP_WINDOW`th sample from the `SKIP_WINDOW`th on, the
/// next `SKIP_WINDOW` are skipped when [`SkipPlane::region_cannot_block`] (or else
/// [`SkipBall::region_outside`]) holds over the
/// min-depth tiles that hold their texels. On the CPU, windows of 4 were slower and
/// windows of 16 no faster (nave and cathedral).
pub const SKIP_WINDOW: u32 = 8;

/// Samples of the test that follows one that passed, in the CPU's lanes and in the GPU
/// pass: twice [`SKIP_WINDOW`], on min-depth tiles sized for that many; where it fails,
/// the [`SKIP_WINDOW`] test follows at once. Empty space comes in long runs (the
/// measurements: `crates/ssro-cpu/PERFORMANCE.md` for the CPU, `SsroPass` for the GPU).
pub const SKIP_LONG_WINDOW: u32 = 2 * SKIP_WINDOW;

/// The most min-depth tiles, along either axis, of a box that one read bounds: the
/// tiles hold the nearest depth over every run of up to `SKIP_TILE_SPAN` x
/// `SKIP_TILE_SPAN` tiles.
pub const SKIP_TILE_SPAN: u32 = 5;

/// The smallest min-depth tiles, as a power of two (8 px). With [`SKIP_TILE_SPAN`] 5 they
/// hold the windows of steps up to 4 px; finer tiles with a span of 9, so that they hold
/// those too, were no faster on the CPU for the nave and cathedral (81 planes to build,
/// 26 MB at 1280x1024).
pub const SKIP_MIN_SHIFT: u32 = 3;

/// The largest min-depth tiles, as a power of two (256 px), for steps up to about 146 px.
pub const SKIP_MAX_SHIFT: u32 = 8;

/// The largest difference between the texel columns (or rows) of `samples` consecutive
/// samples of a march at `step_px`: their positions differ by at most
/// `(samples - 1) step_px` along an axis, and their floors by at most one more.
pub fn skip_span(samples: u32, step_px: f32) -> u32 {
    // Saturating: a step of 1e9 px is valid, and its span is then "wider than any tile".
    ((samples.saturating_sub(1) as f32 * step_px).ceil() as u32).saturating_add(1)
}

/// [`skip_span`] of [`SKIP_WINDOW`] samples.
pub fn skip_window_span(step_px: f32) -> u32 {
    skip_span(SKIP_WINDOW, step_px)
}

/// The min-depth tile size as a power of two, from [`SKIP_MIN_SHIFT`] to
/// [`SKIP_MAX_SHIFT`], for boxes whose texel columns and rows differ by at most `span`:
/// the finest at which such a box lies in at most [`SKIP_TILE_SPAN`] tiles along either
/// axis, wherever it starts. `None` where that needs tiles wider than
/// `2^SKIP_MAX_SHIFT`.
pub fn skip_tile_shift(span: u32) -> Option<u32> {
    // A box of columns `x..=x + span` covers `(x mod t + span) / t + 1` tiles of
    // width `t`, at most `SKIP_TILE_SPAN` wherever it starts when
    // `span <= (SKIP_TILE_SPAN - 1) t`.
    let t = span.div_ceil(SKIP_TILE_SPAN - 1).max(1);
    let shift = t
        .checked_next_power_of_two()?
        .trailing_zeros()
        .max(SKIP_MIN_SHIFT);
    (shift <= SKIP_MAX_SHIFT).then_some(shift)
}

/// The min-depth tile size, as a power of two, for the windows of a march at `step_px`
/// ([`skip_tile_shift`] of [`skip_window_span`]), as both backends build the tiles;
/// `None` where the step is too long for any.
pub fn skip_tile_shift_for_step(step_px: f32) -> Option<u32> {
    skip_tile_shift(skip_window_span(step_px))
}

/// [`skip_tile_shift_for_step`] for the long windows ([`SKIP_LONG_WINDOW`] samples), as
/// both backends build their second table; `None` where the step is too long for it.
pub fn skip_long_tile_shift_for_step(step_px: f32) -> Option<u32> {
    skip_tile_shift(skip_span(SKIP_LONG_WINDOW, step_px))
}

/// A half-space that holds every sample the blocked test of one pixel can block, and a
/// depth beyond which none can, for skipping empty space; see [`cone_half_space`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkipPlane {
    /// Normal `m` of the plane through `P`: a sample `w = P_i - P` can block only if
    /// `m.w > 0`.
    pub m: Vec3,
    /// `m.P` less a margin of `1e-4 |P|` that covers the rounding of the skip test.
    pub limit: f32,
    /// `(z_P + radius) (1 + SKIP_FAR_MARGIN)`: a sample at a depth `z` beyond it is
    /// outside the radius, because `|w| >= |w.z| = z - z_P` (its view ray's `z`
    /// component is exactly `-1`), so it cannot block.
    pub far: f32,
}

/// The [`SkipPlane`] of a pixel at `p` with unit normal `n`, blocked-test cosine
/// `cos_t` and blocking radius `radius`: the plane through `P` tangent to the blocking
/// cone (axis `n`, half-angle `acos(cos_t)` widened by [`SKIP_CONE_MARGIN`]) along its
/// generator on the side of the reflection ray. `None` where the widened cone reaches a
/// right angle (no such plane) or the view ray is along `n`.
///
/// Why it holds the cone: with `t` the unit tangent toward the reflection and `theta`
/// the widened half-angle, `m = sin(theta) n - cos(theta) t`, and a direction `u` at
/// angle `phi <= theta` from `n` has `m.u >= sin(theta - phi) >= 0`.
#[inline]
pub fn cone_half_space(p: Vec3, n: Vec3, cos_t: f32, radius: f32) -> Option<SkipPlane> {
    let v = (-p).normalize();
    let t = n.dot(v) * n - v; // toward the reflection r = 2 (n.v) n - v
    let tl = t.length();
    if !(tl > 1e-6) {
        return None;
    }
    let t = t * (1.0 / tl);
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let (se, ce) = (SKIP_SIN, SKIP_COS);
    let cos_w = cos_t * ce - sin_t * se;
    let sin_w = sin_t * ce + cos_t * se;
    if !(cos_w > 0.01) {
        return None;
    }
    let m = sin_w * n - cos_w * t;
    Some(SkipPlane {
        m,
        limit: m.dot(p) - 1e-4 * p.length(),
        far: (-p.z + radius) * (1.0 + SKIP_FAR_MARGIN),
    })
}

impl SkipPlane {
    /// Whether no texel of a region can block, from the region's smallest depth `zmin`
    /// (`f32::MAX` where it has no surface) and the ranges of its texels' pixel rays
    /// (`ux` over its columns, `vy` over its rows, low then high, as [`PixelRays`] gives
    /// them).
    ///
    /// A texel with ray `q = (ux, vy, -1)` and depth `z >= zmin` stands at `z q`. None
    /// of them is within the radius when `zmin > far`; and `m.(z q - P) < 0` for every
    /// one of them when `m.q <= 0` over the region (its largest value over the box is at
    /// a corner) and `zmin (m.q) < m.P`.
    #[inline]
    pub fn region_cannot_block(&self, zmin: f32, ux: (f32, f32), vy: (f32, f32)) -> bool {
        if zmin == f32::MAX || zmin > self.far {
            return true;
        }
        let m = self.m;
        let mq = m.x * if m.x > 0.0 { ux.1 } else { ux.0 }
            + m.y * if m.y > 0.0 { vy.1 } else { vy.0 }
            - m.z;
        mq <= 0.0 && zmin * mq < self.limit
    }
}

/// [`SkipBall`]'s relative slack `sigma` (`2^-14`): the ball test asks of every texel
/// it lets a window skip that `|w|^2 - R^2 > sigma S`, with `S = z^2 |q|^2 + |P|^2 + R^2`.
/// That is far more than the float blocked test's `|w|` can err by (about `9 u (|z q| +
/// |P|)`, `u = 2^-24`, which asks for `27 u S`, below `2^-19 S`) plus the rounding of
/// the test's own few operations (about `12 u S`).
pub const SKIP_BALL_SLACK: f32 = 1.0 / 16384.0;

/// The pixel rays of texel columns and rows as straight lines, for [`SkipBall`] and the
/// CPU's screen test: the texel at column `x` and row `y` has the ray `(u, v, -1)` with
/// `u = x au + bu` and `v = y av + bv`, which are the [`RayTable`]'s values up to
/// rounding (`2(x + 0.5)/W - 1` times `tx`, and likewise `v`): `au = 2 tx / W`,
/// `bu = tx / W - tx`, `av = -2 ty / H`, `bv = ty - ty / H`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayLines {
    /// Slope and offset of `u` in the column.
    pub au: f32,
    /// See [`RayLines::au`].
    pub bu: f32,
    /// Slope and offset of `v` in the row.
    pub av: f32,
    /// See [`RayLines::av`].
    pub bv: f32,
    /// The column and row where `u` and `v` are zero, `W/2 - 0.5` and `H/2 - 0.5`.
    pub x0: f32,
    /// See [`RayLines::x0`].
    pub y0: f32,
    /// `(1 - sigma)(1 - (1 + |tx| + |ty|)^2 2^-13)`, `sigma` being [`SKIP_BALL_SLACK`]:
    /// the factor by which [`SkipBall::region_outside`] lowers its bound of `|q|^2`, so
    /// that the lines' rounding (a few units of `2^-24 (1 + |tx|)` in `u`, relative to
    /// `|q|^2 >= 1` far less than the `2^-13` this allows) keeps it a bound of the
    /// table's rays. At or below zero for very wide fields of view, where the test then
    /// never passes.
    pub shrink: f32,
    /// `(1 + |tx| + |ty|) 2^-16`: [`skip_ball`]'s slack on [`SkipBall::k0`] per unit of
    /// `|P.x| + |P.y| + |P.z|`, for the lines' rounding and that of its sum.
    pub slack: f32,
}

/// The [`RayLines`] of a frame.
#[inline]
pub fn ray_lines(c: &SsroConstants) -> RayLines {
    let (w, h) = (c.width as f32, c.height as f32);
    let k = 1.0 + c.tx.abs() + c.ty.abs();
    RayLines {
        au: 2.0 * c.tx / w,
        bu: c.tx / w - c.tx,
        av: -2.0 * c.ty / h,
        bv: c.ty - c.ty / h,
        x0: 0.5 * w - 0.5,
        y0: 0.5 * h - 0.5,
        shrink: (1.0 - SKIP_BALL_SLACK) * (1.0 - k * k * (1.0 / 8192.0)),
        slack: k * (1.0 / 65536.0),
    }
}

/// The blocking radius around a pixel's point `P` as an empty-space test: a region of
/// texels whose depths are all at least `zmin` cannot block when every one of them lies
/// outside the ball of radius `R` around `P`, beyond it as seen along its ray. See
/// [`skip_ball`] and [`SkipBall::region_outside`].
///
/// It finds what [`SkipPlane`] misses: samples in front of the plane and within the
/// depths `z_P +- R`, but too far to the side. With it the CPU pass takes 26% fewer
/// group steps on the nave (2.29M against 3.09M), 17% on the cathedral (3.05M against
/// 3.70M) and 0.5% on the dragon, and on the EPYC VM it was 11-13% faster on the nave,
/// 6-8% on the cathedral and no faster on the dragon (median per-rep ratios, with and
/// without it in one process, both orders). Skipping where the texels are all nearer
/// than the ball instead cost more than it saved (`ssro_cpu::hiz`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SkipBall {
    /// `q.P <= x kx + y ky + k0` for the ray `q` of every texel `(x, y)`: the [`RayLines`]
    /// in `q.P = u P.x + v P.y - P.z`, `k0` raised by [`RayLines::slack`] times
    /// `|P.x| + |P.y| + |P.z|`.
    pub kx: f32,
    /// See [`SkipBall::kx`].
    pub ky: f32,
    /// See [`SkipBall::kx`].
    pub k0: f32,
    /// `(1 - sigma) |P|^2 - (1 + sigma) R^2`, `sigma` being [`SKIP_BALL_SLACK`].
    pub cc: f32,
}

/// The [`SkipBall`] of a pixel at `p`, for blocking radius `radius`, with the frame's
/// [`RayLines`].
#[inline]
pub fn skip_ball(p: Vec3, radius: f32, lines: &RayLines) -> SkipBall {
    let slack = lines.slack * (p.x.abs() + p.y.abs() + p.z.abs());
    SkipBall {
        kx: lines.au * p.x,
        ky: lines.av * p.y,
        k0: (lines.bu * p.x + lines.bv * p.y - p.z) + slack,
        cc: (1.0 - SKIP_BALL_SLACK) * p.dot(p) - (1.0 + SKIP_BALL_SLACK) * (radius * radius),
    }
}

impl SkipBall {
    /// Whether no texel of the box of columns `x.0..=x.1` and rows `y.0..=y.1` can
    /// block, from the smallest depth `zmin` over it: each lies outside the ball, beyond
    /// it along its ray.
    ///
    /// A texel with ray `q` at depth `z` is at `|z q - P|^2 - R^2 = A z^2 - 2 B z + C`
    /// from the ball (`A = |q|^2`, `B = q.P`, `C = |P|^2 - R^2`). Over the box,
    /// `A >= a` (the texel nearest the image centre, times [`RayLines::shrink`]) and
    /// `B <= b` (the corner that [`SkipBall::kx`] and [`SkipBall::ky`] point to), so for
    /// `z > 0` it is at least `a z^2 - 2 b z + cc` less the slack, a parabola that
    /// rises beyond its vertex `b / a`. So if `zmin a > b` and the parabola is positive
    /// at `zmin`, every texel of the box, at whatever depth from `zmin` on, lies outside
    /// the ball.
    #[inline]
    pub fn region_outside(
        &self,
        zmin: f32,
        x: (f32, f32),
        y: (f32, f32),
        lines: &RayLines,
    ) -> bool {
        let cu = lines.x0.max(x.0).min(x.1).mul_add(lines.au, lines.bu);
        let cv = lines.y0.max(y.0).min(y.1).mul_add(lines.av, lines.bv);
        let a = cv.mul_add(cv, cu.mul_add(cu, 1.0)) * lines.shrink;
        let bx = if self.kx > 0.0 { x.1 } else { x.0 };
        let by = if self.ky > 0.0 { y.1 } else { y.0 };
        let b = bx.mul_add(self.kx, by.mul_add(self.ky, self.k0));
        let t = zmin * a;
        t > b && (t - (b + b)).mul_add(zmin, self.cc) > 0.0
    }
}

/// The march of [`visibility`], reporting to an observer.
///
/// Under every edge policy, a sample inside the image that blocks, where the ray does not
/// pass behind it ([`passes_behind`], which asks nothing of the other samples), makes the
/// verdict Occluded: the samples inside the image are a prefix of the march (positions
/// are monotone along a line and the image is convex), so the loop meets it before the
/// first sample outside, where the other policies decide, unless it has returned Occluded
/// before. Any other sample changes nothing. So a march may test samples inside the image
/// first, return Occluded where one decides so, and leave out of the march in order those
/// that did not. Where no sample has a known back (no slabs, no second layer:
/// [`has_slabs`] false and `layer2` off), every blocking sample decides, and with
/// [`EDGE_VISIBLE`] the verdict is Occluded exactly when some sample `i < count` inside
/// the image blocks. The CPU pass then tests guessed samples first
/// (`ssro_cpu::lanes::Guesses`), the GPU pass every `ssro_gpu::SPARSE_STRIDE`th, and the
/// GPU's march in order, with [`EDGE_VISIBLE`], runs a loop that ends at the first sample
/// outside, without the other policies' code or [`passes_behind`].
#[inline(always)]
pub fn march<R: PixelRays, O: MarchObserver>(
    x: u32,
    y: u32,
    layers: DepthLayers,
    normal: Vec3,
    c: &SsroConstants,
    rays: &R,
    obs: &mut O,
) -> Visibility {
    let (w, h) = (c.width, c.height);
    let depth = layers.first;
    let second = if c.layer2 != 0 { layers.second } else { None };
    let m = match march_start(x, y, depth[(y * w + x) as usize], normal, c, rays, obs) {
        Ok(m) => m,
        Err(v) => return v,
    };
    for i in 0..m.count {
        let q = m.position(i, c);
        obs.position(q);
        let t = q.floor();
        let outside = t.x < 0.0 || t.y < 0.0 || t.x >= w as f32 || t.y >= h as f32;
        if outside {
            if c.edge == EDGE_FADE {
                let dist = exit_distance(
                    m.p,
                    reflection_dir(m.p, m.n),
                    m.d,
                    (i as f32 + m.j) * c.step_px,
                    &c.projection(),
                );
                obs.exit(dist, 0.5 * c.radius);
                if dist < 0.5 * c.radius {
                    return Visibility::Occluded;
                }
            }
            if c.edge != EDGE_CLAMP {
                break;
            }
        }
        // The texel read; beyond the image (EdgePolicy::Clamp) the nearest border texel.
        let (tx, ty) = if outside {
            (
                t.x.clamp(0.0, (w - 1) as f32) as u32,
                t.y.clamp(0.0, (h - 1) as f32) as u32,
            )
        } else {
            (t.x as u32, t.y as u32)
        };
        if !outside && tx == x && ty == y {
            continue;
        }
        let texel = (ty * w + tx) as usize;
        let zi = depth[texel];
        if !(zi > NO_SURFACE) {
            continue;
        }
        // Where the sample stands: its texel centre, or beyond the image the centre of
        // the virtual texel the march reached, at the border texel's depth.
        let at = |z: f32| {
            if outside {
                reconstruct_virtual(t, z, &c.projection())
            } else {
                reconstruct_with(rays, tx, ty, z)
            }
        };
        let wv = at(zi) - m.p;
        obs.tested(m.n, wv, m.cos_t, c.radius);
        if is_blocked(m.n, wv, m.cos_t, c.radius) {
            // Behind the sample's surface the ray is free.
            if passes_behind(&m, zi, texel, second, c, at, obs) {
                continue;
            }
            return Visibility::Occluded;
        }
    }
    Visibility::Visible
}

/// `SsroConstants::edge` of [`crate::EdgePolicy::Visible`].
pub const EDGE_VISIBLE: u32 = 0;
/// `SsroConstants::edge` of [`crate::EdgePolicy::Fade`].
pub const EDGE_FADE: u32 = 1;
/// `SsroConstants::edge` of [`crate::EdgePolicy::Clamp`].
pub const EDGE_CLAMP: u32 = 2;

/// [`reconstruct`] at a texel `t` (its top-left corner, as `floor(q)` gives it) that may
/// lie outside the image: the view ray through its centre at depth `z`.
#[inline]
pub fn reconstruct_virtual(t: Vec2, z: f32, proj: &Projection) -> Vec3 {
    let u = 2.0 * (t.x + 0.5) / proj.width as f32 - 1.0;
    let v = 1.0 - 2.0 * (t.y + 0.5) / proj.height as f32;
    Vec3::new(u * proj.tx * z, v * proj.ty * z, -z)
}

/// Whether depth samples are slabs of finite thickness ([`slab_back_depth`]) rather than
/// the paper's infinitely deep height field.
#[inline]
pub fn has_slabs(c: &SsroConstants) -> bool {
    c.thickness < f32::MAX || c.thickness_per_depth > 0.0
}

/// Linear depth of the back of the slab a depth sample at `z` stands for:
/// `z + thickness + thickness_per_depth * z` ([`SsroParams::thickness`](crate::SsroParams)).
#[inline]
pub fn slab_back_depth(z: f32, c: &SsroConstants) -> f32 {
    z + c.thickness + c.thickness_per_depth * z
}

/// How far along the reflection ray `p + l r` the ray has come when its projection is `t`
/// pixels along the screen direction `d` from `p`'s: the projection of a ray is a
/// projective map of `l`, `t = f l (B z0 + A r_z) / (z0 (z0 - l r_z))`, solved for `l`
/// (`A`, `B`: `p` and `r` dotted with `d` in screen axes, `z0` the depth of `p`).
/// Infinite when the ray never gets that far on screen (it reaches its vanishing point
/// first).
#[inline]
pub fn exit_distance(p: Vec3, r: Vec3, d: Vec2, t: f32, proj: &Projection) -> f32 {
    let z0 = -p.z;
    let a = d.x * p.x - d.y * p.y;
    let b = d.x * r.x - d.y * r.y;
    let den = proj.focal_px() * (b * z0 + a * r.z) + t * z0 * r.z;
    if !(den > 0.0) {
        return f32::INFINITY;
    }
    t * z0 * z0 / den
}

/// `J n` without its factor `f/z`, for the pixel ray `q`: what [`march_direction`]
/// normalizes.
#[inline(always)]
fn screen_normal(q: Vec2, n: Vec3) -> Vec2 {
    Vec2::new(n.x + n.z * q.x, -(n.y + n.z * q.y))
}

/// The length [`march_direction`] compares with [`MIN_MARCH_DIR`].
#[inline(always)]
fn raw_march_length(q: Vec2, n: Vec3) -> f32 {
    screen_normal(q, n).length()
}

/// What one march did, for the benchmark's per-sample costs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MarchStats {
    /// Sample positions visited (including those that read no surface or the own pixel).
    pub positions: u64,
    /// Samples that read a surface and ran the blocked test.
    pub tested: u64,
    /// Pixels with a surface that face away from the eye (`cos_a` not above 0): occluded
    /// by [`blocking_threshold`] without a march.
    pub facing_away: u64,
}

impl MarchObserver for MarchStats {
    #[inline(always)]
    fn start(&mut self, cos_a: f32) {
        // Written as `blocking_threshold` is, so that NaN counts.
        self.facing_away += u64::from(!(cos_a > 0.0));
    }
    #[inline(always)]
    fn position(&mut self, _q: Vec2) {
        self.positions += 1;
    }
    #[inline(always)]
    fn tested(&mut self, _n: Vec3, _w: Vec3, _cos_t: f32, _radius: f32) {
        self.tested += 1;
    }
}

/// A whole image of [`Visibility`] codes, row-major, one byte per pixel: exactly the
/// grey levels of `visibility.png`. The default is an empty 0x0 map, for passes that
/// size their output.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct VisibilityMap {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// One [`Visibility::code`] per pixel.
    pub data: Vec<u8>,
}

/// Pixel counts of a [`VisibilityMap`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct VisibilityCounts {
    /// Pixels with a surface.
    pub surface: u64,
    /// Surface pixels whose reflection is visible.
    pub visible: u64,
    /// Surface pixels whose reflection is occluded.
    pub occluded: u64,
}

/// How two visibility maps of the same G-buffer compare on the pixels where both have
/// a surface.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Agreement {
    /// Pixels where both maps have a surface.
    pub surface: u64,
    /// Of those, pixels with the same verdict.
    pub agree: u64,
    /// Occluded in `self`, visible in the other (for SSRO vs reference: false occlusion).
    pub false_occluded: u64,
    /// Visible in `self`, occluded in the other (false visibility).
    pub false_visible: u64,
    /// Pixels with a verdict in one map only (the other has no surface there, or a
    /// value that is no [`Visibility`] code): left out of `surface`, and 0 for two maps
    /// of one G-buffer. A map that lost its verdicts shows here, not in `fraction`.
    pub one_sided: u64,
}

impl Agreement {
    /// `agree / surface` (1 when there is no surface).
    pub fn fraction(&self) -> f64 {
        if self.surface == 0 {
            1.0
        } else {
            self.agree as f64 / self.surface as f64
        }
    }
}

impl VisibilityMap {
    /// Checks that the map is `width x height` (the size of `what`, named in the error)
    /// with one code per pixel: its fields are public, so a map built by hand may not be.
    pub fn validate_for(&self, width: u32, height: u32, what: &str) -> crate::Result<()> {
        if (self.width, self.height) != (width, height) {
            return Err(crate::Error::SizeMismatch(format!(
                "visibility {}x{} against {what} {width}x{height}",
                self.width, self.height
            )));
        }
        let n = width as usize * height as usize;
        if self.data.len() != n {
            return Err(crate::Error::SizeMismatch(format!(
                "visibility {width}x{height} needs {n} codes, got {}",
                self.data.len()
            )));
        }
        Ok(())
    }

    /// Counts surface, visible and occluded pixels.
    pub fn counts(&self) -> VisibilityCounts {
        let mut c = VisibilityCounts::default();
        for &v in &self.data {
            match Visibility::from_code(v) {
                Some(Visibility::Visible) => c.visible += 1,
                Some(Visibility::Occluded) => c.occluded += 1,
                _ => continue,
            }
            c.surface += 1;
        }
        c
    }

    /// Compares with another map of the same size, pixel by pixel.
    pub fn agreement(&self, other: &VisibilityMap) -> crate::Result<Agreement> {
        self.validate_for(self.width, self.height, "its own size")?;
        other.validate_for(self.width, self.height, "the other map")?;
        let mut a = Agreement::default();
        for (&x, &y) in self.data.iter().zip(&other.data) {
            let (x, y) = (Visibility::from_code(x), Visibility::from_code(y));
            use Visibility::{Occluded, Visible};
            let verdict = |v: Option<Visibility>| matches!(v, Some(Visible | Occluded));
            match (x, y) {
                (Some(Visible), Some(Visible)) | (Some(Occluded), Some(Occluded)) => a.agree += 1,
                (Some(Occluded), Some(Visible)) => a.false_occluded += 1,
                (Some(Visible), Some(Occluded)) => a.false_visible += 1,
                _ => {
                    a.one_sided += u64::from(verdict(x) != verdict(y));
                    continue;
                }
            }
            a.surface += 1;
        }
        Ok(a)
    }
}

/// How close pixel `(x, y)`'s verdict is to flipping under float rounding: the smallest
/// distances to a decision boundary met along its march (the same march as
/// [`visibility`], stopping where it stops). Two backends that evaluate the same
/// formulas with different rounding can only disagree on pixels where one of these is tiny.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Criticality {
    /// Smallest cosine distance to a threshold: `|cos_a|`, `|cos_a - cos_bias|`, and
    /// [`blocked_margin`] of every sample tested.
    pub cosine: f32,
    /// Smallest distance in pixels from a sample position to a texel edge (where
    /// `floor` may round the other way), and of the march direction's length to
    /// [`MIN_MARCH_DIR`].
    pub texel: f32,
    /// Smallest relative distance `| |w| - R | / R` of a sample to the radius.
    pub radius: f32,
}

impl Criticality {
    /// Whether any distance is below the given margins.
    pub fn within(&self, cosine: f32, texel: f32, radius: f32) -> bool {
        self.cosine < cosine || self.texel < texel || self.radius < radius
    }
}

/// [`Criticality`] of pixel `(x, y)`, observed along the very march of [`visibility`].
pub fn criticality(
    x: u32,
    y: u32,
    layers: DepthLayers,
    normal: Vec3,
    c: &SsroConstants,
) -> Criticality {
    struct Watch {
        k: Criticality,
        cos_bias: f32,
        finite_radius: bool,
    }
    impl MarchObserver for Watch {
        fn start(&mut self, cos_a: f32) {
            self.k.cosine = cos_a.abs().min((cos_a - self.cos_bias).abs());
        }
        fn direction(&mut self, raw: f32, _limit: u32) {
            self.k.texel = self.k.texel.min((raw - MIN_MARCH_DIR).abs());
        }
        fn position(&mut self, q: Vec2) {
            self.k.texel = self.k.texel.min((q - q.round()).abs().min_element());
        }
        fn tested(&mut self, n: Vec3, w: Vec3, cos_t: f32, radius: f32) {
            let len = w.length();
            if self.finite_radius {
                self.k.radius = self.k.radius.min((len - radius).abs() / radius);
            }
            if len <= radius {
                self.k.cosine = self.k.cosine.min(blocked_margin(n, w, cos_t).abs());
            }
        }
        fn exit(&mut self, distance: f32, threshold: f32) {
            if threshold < f32::MAX {
                self.k.radius = self.k.radius.min((distance - threshold).abs() / threshold);
            }
        }
    }
    let mut watch = Watch {
        k: Criticality {
            cosine: f32::MAX,
            texel: f32::MAX,
            radius: f32::MAX,
        },
        cos_bias: c.cos_bias,
        finite_radius: c.radius < f32::MAX,
    };
    march(x, y, layers, normal, c, &c.projection(), &mut watch);
    watch.k
}

/// Settings of the edge-aware denoise filter of a binary visibility map (jitter's
/// companion): a square window of surface pixels weighted by depth and normal
/// similarity, giving a graded visibility in [0, 1].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DenoiseParams {
    /// Window half-size in pixels (the window is `2r+1` wide).
    pub radius_px: u32,
    /// Depth tolerance relative to the centre depth: neighbours farther than
    /// `sigma_depth * z` in depth get no weight.
    pub sigma_depth: f32,
    /// The normal weight is `max(0, n_c . n_j)` squared this many times (3: power 8).
    pub normal_squarings: u32,
}

impl Default for DenoiseParams {
    fn default() -> Self {
        DenoiseParams {
            radius_px: 2,
            sigma_depth: 0.02,
            normal_squarings: 3,
        }
    }
}

impl DenoiseParams {
    /// The largest window half-size, [`DenoiseParams::validate`]'s: a window of 129 x 129
    /// is already far wider than jitter's noise needs, and the work grows with its area.
    pub const MAX_RADIUS_PX: u32 = 64;

    /// Rejects what has no meaning or would not end in reasonable time: a radius above
    /// [`DenoiseParams::MAX_RADIUS_PX`], a depth tolerance that is not positive (or NaN),
    /// more than 8 squarings (power 256).
    pub fn validate(&self) -> crate::Result<()> {
        if self.radius_px > Self::MAX_RADIUS_PX
            || !(self.sigma_depth > 0.0)
            || self.normal_squarings > 8
        {
            return Err(crate::Error::param(
                "denoise",
                format!(
                    "{self:?}: need radius <= {}, sigma > 0, squarings <= 8",
                    Self::MAX_RADIUS_PX
                ),
            ));
        }
        Ok(())
    }
}

/// Graded value stored for pixels without a surface.
pub const GRADED_NO_SURFACE: f32 = -1.0;

/// Weight of neighbour `j` for centre `c` in [`denoise_pixel`]: `(1 - dz^2)^2` for the
/// relative depth difference `dz` (0 beyond 1), times the repeatedly squared normal
/// agreement. No transcendental functions, so it costs little per tap.
#[inline]
pub fn denoise_weight(z_c: f32, n_c: Vec3, z_j: f32, n_j: Vec3, p: &DenoiseParams) -> f32 {
    let dz = (z_j - z_c) / (p.sigma_depth * z_c);
    let wz = (1.0 - dz * dz).max(0.0);
    let mut wn = n_c.dot(n_j).max(0.0);
    for _ in 0..p.normal_squarings {
        wn *= wn;
    }
    wz * wz * wn
}

/// The denoised, graded visibility of pixel `(x, y)`: the weighted mean of the binary
/// visibility (1 visible, 0 occluded) of the surface pixels in its window.
pub fn denoise_pixel(x: u32, y: u32, vis: &[u8], g: &crate::GBuffer, p: &DenoiseParams) -> f32 {
    let (width, height, depth, normal) = (g.width, g.height, &g.depth, &g.normal);
    let i = (y * width + x) as usize;
    let z_c = depth[i];
    if !(z_c > NO_SURFACE) {
        return GRADED_NO_SURFACE;
    }
    let n_c = normal[i].normalize();
    let r = p.radius_px as i64;
    let (mut sum, mut wsum) = (0.0f32, 0.0f32);
    for dy in -r..=r {
        for dx in -r..=r {
            let (xx, yy) = (x as i64 + dx, y as i64 + dy);
            if xx < 0 || yy < 0 || xx >= width as i64 || yy >= height as i64 {
                continue;
            }
            let j = (yy as u32 * width + xx as u32) as usize;
            let z_j = depth[j];
            if !(z_j > NO_SURFACE) {
                continue;
            }
            let wgt = denoise_weight(z_c, n_c, z_j, normal[j].normalize(), p);
            let v = if vis[j] == Visibility::Visible.code() {
                1.0
            } else {
                0.0
            };
            sum += wgt * v;
            wsum += wgt;
        }
    }
    if wsum > 0.0 {
        sum / wsum
    } else if vis[i] == Visibility::Visible.code() {
        1.0
    } else {
        0.0
    }
}
