// common.wgsl: the conventions and per-pixel functions of ssro, mirroring
// crates/ssro-core/src/{ssro,envmap,shading}.rs function for function, name for name.
// Every pass that includes this file also defines `fn load_depth(x: u32, y: u32) -> f32`
// (linear depth, NO_SURFACE where empty), `fn load_depth2(x: u32, y: u32) -> f32` (the
// second depth layer, read only when c.layer2 is set), `fn skip_tiles() -> bool` (whether
// the pass has min-depth tiles), `fn skip_window(s, d, j, i, count, sp, sb, lines, c) -> u32`
// (called only where it has) and `fn sparse_stride() -> u32` (the stride of the samples
// tested first, 0 for none), which `visibility` calls.

// Same fields, order and layout as ssro_core::params::SsroConstants (96 bytes).
struct SsroConstants {
    width: u32,
    height: u32,
    tx: f32,
    ty: f32,
    step_px: f32,
    max_samples: u32,
    radius: f32,
    cos_bias: f32,
    sin_bias: f32,
    jitter: u32,
    seed: u32,
    cos_margin: f32,
    sin_margin: f32,
    thickness: f32,
    thickness_per_depth: f32,
    edge: u32,
    dark: vec4<f32>,
    layer2: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// ssro_core::camera::Projection
struct Projection {
    width: u32,
    height: u32,
    tx: f32,
    ty: f32,
}

const NO_SURFACE: f32 = 0.0;
const MIN_MARCH_DIR: f32 = 1e-5;
// ssro_core::ssro::Visibility codes.
const VIS_OCCLUDED: u32 = 0u;
const VIS_NO_SURFACE: u32 = 128u;
const VIS_VISIBLE: u32 = 255u;
// ssro_core::ssro::Threshold, as the x of blocking_threshold's result.
const THRESHOLD_OCCLUDED: f32 = 0.0;
const THRESHOLD_VISIBLE: f32 = 1.0;
const THRESHOLD_TEST: f32 = 2.0;
const PI: f32 = 3.14159265358979;
const F32_MAX: f32 = 3.40282347e38;

// SsroConstants::projection
fn constants_projection(c: SsroConstants) -> Projection {
    return Projection(c.width, c.height, c.tx, c.ty);
}

// Projection::focal_px
fn focal_px(proj: Projection) -> f32 {
    return f32(proj.height) / (2.0 * proj.ty);
}

fn pixel_center_ndc(x: u32, y: u32, proj: Projection) -> vec2<f32> {
    let u = 2.0 * (f32(x) + 0.5) / f32(proj.width) - 1.0;
    let v = 1.0 - 2.0 * (f32(y) + 0.5) / f32(proj.height);
    return vec2<f32>(u, v);
}

// PixelRays::ray of a Projection: the view ray of pixel (x, y) at depth 1.
fn pixel_ray(x: u32, y: u32, proj: Projection) -> vec2<f32> {
    let uv = pixel_center_ndc(x, y, proj);
    return vec2<f32>(uv.x * proj.tx, uv.y * proj.ty);
}

// ssro_core::ssro::on_pixel_ray: the point at depth z on pixel ray q.
fn on_pixel_ray(q: vec2<f32>, z: f32) -> vec3<f32> {
    return vec3<f32>(q.x * z, q.y * z, -z);
}

fn reconstruct(x: u32, y: u32, z: f32, proj: Projection) -> vec3<f32> {
    return on_pixel_ray(pixel_ray(x, y, proj), z);
}

fn project(p: vec3<f32>, proj: Projection) -> vec2<f32> {
    let z = -p.z;
    let u = p.x / (z * proj.tx);
    let v = p.y / (z * proj.ty);
    return vec2<f32>((u + 1.0) * 0.5 * f32(proj.width), (1.0 - v) * 0.5 * f32(proj.height));
}

// The two rows of the projection's Jacobian, in pixels per view-space unit.
fn projection_jacobian(p: vec3<f32>, proj: Projection) -> array<vec3<f32>, 2> {
    let z = -p.z;
    let s = focal_px(proj) / z;
    return array<vec3<f32>, 2>(vec3<f32>(s, 0.0, s * p.x / z), vec3<f32>(0.0, -s, -s * p.y / z));
}

fn reflection_dir(p: vec3<f32>, n: vec3<f32>) -> vec3<f32> {
    let v = normalize(-p);
    return 2.0 * dot(n, v) * n - v;
}

// Option<Vec2> as vec3: xy the unit direction, z = 1 when it exists, 0 for None.
// q is the point's pixel ray (pixel_ray).
fn march_direction(q: vec2<f32>, n: vec3<f32>) -> vec3<f32> {
    let d = vec2<f32>(n.x + n.z * q.x, -(n.y + n.z * q.y));
    let len = length(d);
    if (len < MIN_MARCH_DIR) {
        return vec3<f32>(0.0, 0.0, 0.0);
    }
    return vec3<f32>(d * (1.0 / len), 1.0);
}

// Threshold as vec2: x the kind (THRESHOLD_*), y = cos_t for THRESHOLD_TEST.
fn blocking_threshold(cos_a: f32, c: SsroConstants) -> vec2<f32> {
    // Written so that NaN falls into the first branch.
    if (!(cos_a > 0.0)) {
        return vec2<f32>(THRESHOLD_OCCLUDED, 0.0);
    }
    if (cos_a >= c.cos_bias) {
        return vec2<f32>(THRESHOLD_VISIBLE, 0.0);
    }
    let sin_a = sqrt(max(1.0 - cos_a * cos_a, 0.0));
    return vec2<f32>(THRESHOLD_TEST, cos_a * c.cos_bias + sin_a * c.sin_bias);
}

fn is_blocked(n: vec3<f32>, w: vec3<f32>, cos_t: f32, radius: f32) -> bool {
    let len = length(w);
    return len <= radius && dot(n, w) > cos_t * len;
}

fn pcg_hash(input: u32) -> u32 {
    let state = input * 747796405u + 2891336453u;
    let word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
    return (word >> 22u) ^ word;
}

fn start_offset(x: u32, y: u32, c: SsroConstants) -> f32 {
    if (c.jitter == 0u) {
        return 1.0;
    }
    let h = pcg_hash(x + pcg_hash(y + pcg_hash(c.seed)));
    return f32((h >> 8u) + 1u) * (1.0 / 16777216.0);
}

// ssro_core::ssro::march_limit: samples of the march that can lie within the radius.
fn march_limit(p: vec3<f32>, q: vec2<f32>, d: vec2<f32>, j: f32, c: SsroConstants) -> u32 {
    let len = length(p);
    let sin_delta = c.radius / len;
    if (!(sin_delta < 1.0)) {
        return c.max_samples;
    }
    let cos_delta = sqrt(1.0 - sin_delta * sin_delta);
    let cos_lim = cos_delta * c.cos_margin - sin_delta * c.sin_margin;
    if (!(cos_lim > 0.0)) {
        return c.max_samples;
    }
    let x0 = vec3<f32>(q, -1.0);
    let e = vec3<f32>(d.x * (2.0 * c.tx / f32(c.width)), d.y * (-2.0 * c.ty / f32(c.height)), 0.0);
    let a = dot(x0, x0);
    let b = dot(x0, e);
    let ee = dot(e, e);
    let s2 = 1.0 - cos_lim * cos_lim;
    let qa = b * b - cos_lim * cos_lim * a * ee;
    if (!(qa < 0.0)) {
        return c.max_samples;
    }
    let qb = 2.0 * a * b * s2;
    let qc = a * a * s2;
    let t_max = (-qb - sqrt(max(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa);
    let n = floor(t_max / c.step_px - j) + 2.0;
    if (!(n < f32(c.max_samples))) {
        return c.max_samples;
    }
    return u32(max(n, 0.0));
}

// ssro_core::ssro::MarchStart::position, floored: the texel of sample i (its top-left
// corner; outside the image where the march has left it).
fn sample_texel(s: vec2<f32>, d: vec2<f32>, j: f32, i: u32, c: SsroConstants) -> vec2<f32> {
    return floor(s + (f32(i) + j) * c.step_px * d);
}

fn outside_image(t: vec2<f32>, c: SsroConstants) -> bool {
    return t.x < 0.0 || t.y < 0.0 || t.x >= f32(c.width) || t.y >= f32(c.height);
}

// ssro_core::ssro::passes_behind: whether the ray passes behind the blocking sample of
// depth zi read at texel (tx, ty) for the march's texel t (floored; beyond the image
// where outside, read at the border texel), which stands for a surface that ends at its
// slab's back or at the second layer, whichever is nearer. False where the sample has no
// known back (the plain method).
fn passes_behind(p: vec3<f32>, n: vec3<f32>, cos_t: f32, zi: f32, t: vec2<f32>, tx: u32, ty: u32, outside: bool, proj: Projection, c: SsroConstants) -> bool {
    var back = F32_MAX;
    if (has_slabs(c)) {
        back = slab_back_depth(zi, c);
    }
    if (c.layer2 != 0u) {
        let z2 = load_depth2(tx, ty);
        if (z2 > NO_SURFACE) {
            back = min(back, z2);
        }
    }
    if (!(back < F32_MAX)) {
        return false;
    }
    var pb: vec3<f32>;
    if (outside) {
        pb = reconstruct_virtual(t, back, proj);
    } else {
        pb = reconstruct(tx, ty, back, proj);
    }
    return is_blocked(n, pb - p, cos_t, F32_MAX);
}

// ssro_cpu::lanes::march_group's empty-space tests, for the march in order from sample
// *i of a march of count samples (from s along d, start offset j): every SKIP_WINDOW-th
// sample from the SKIP_WINDOW-th on, where the tiles are (sp.valid), the samples ahead are
// tested, the long window first after a test that passed (*chained), then the usual one,
// and those that cannot block are left out. Returns the end of the next run of samples to
// visit, from the new *i to the next test, or 0 where the march has no samples left, or
// leaves the image among those skipped. A skip moves on by whole windows, so every test
// comes at a multiple of SKIP_WINDOW.
fn next_run(i: ptr<function, u32>, chained: ptr<function, bool>, count: u32, s: vec2<f32>, d: vec2<f32>, j: f32, sp: SkipPlane, sb: SkipBall, lines: RayLines, c: SsroConstants) -> u32 {
    loop {
        if (*i >= count) {
            return 0u;
        }
        if (!sp.valid || *i < SKIP_WINDOW) {
            break;
        }
        var k = SKIP_NONE;
        var n = SKIP_WINDOW;
        if (*chained && long_tiles()) {
            k = skip_window(s, d, j, *i, count, SKIP_LONG_WINDOW, long_table(), sp, sb, lines, c);
            n = SKIP_LONG_WINDOW;
        }
        if (k == SKIP_NONE) {
            k = skip_window(s, d, j, *i, count, SKIP_WINDOW, window_table(), sp, sb, lines, c);
            n = SKIP_WINDOW;
        }
        *chained = k != SKIP_NONE;
        if (k == SKIP_LEAVES) {
            return 0u;
        }
        if (k == SKIP_NONE) {
            break;
        }
        *i += n;
    }
    return min(*i + SKIP_WINDOW, count);
}

// Sample i of the march of pixel (x, y) (from s along d, start offset j; point p, normal
// n, cone cos_t) where every blocking sample decides and the march ends at the image's
// edge: SAMPLE_OUTSIDE where it lies outside the image, SAMPLE_BLOCKS where it blocks,
// else SAMPLE_FREE (on the pixel's own texel, or on no surface, too).
const SAMPLE_FREE: u32 = 0u;
const SAMPLE_BLOCKS: u32 = 1u;
const SAMPLE_OUTSIDE: u32 = 2u;
fn sample_in_image(x: u32, y: u32, s: vec2<f32>, d: vec2<f32>, j: f32, i: u32, p: vec3<f32>, n: vec3<f32>, cos_t: f32, proj: Projection, c: SsroConstants) -> u32 {
    let t = sample_texel(s, d, j, i, c);
    if (outside_image(t, c)) {
        return SAMPLE_OUTSIDE;
    }
    let tx = u32(t.x);
    let ty = u32(t.y);
    if (tx == x && ty == y) {
        return SAMPLE_FREE;
    }
    let zi = load_depth(tx, ty);
    if (zi > NO_SURFACE && is_blocked(n, reconstruct(tx, ty, zi, proj) - p, cos_t, c.radius)) {
        return SAMPLE_BLOCKS;
    }
    return SAMPLE_FREE;
}

// Whether the march in order leaves out sample k: tested first, at stride sparse (a power
// of two), below tested_below.
fn tested_first(k: u32, tested_below: u32, sparse: u32) -> bool {
    return k < tested_below && (k & (sparse - 1u)) == sparse - 1u;
}

// ssro_core::ssro::visibility: the Visibility code of pixel (x, y).
fn visibility(x: u32, y: u32, normal: vec3<f32>, c: SsroConstants) -> u32 {
    let z = load_depth(x, y);
    if (!(z > NO_SURFACE)) {
        return VIS_NO_SURFACE;
    }
    let proj = constants_projection(c);
    // reconstruct, keeping the ray for march_direction and march_limit.
    let q = pixel_ray(x, y, proj);
    let p = on_pixel_ray(q, z);
    let n = normalize(normal);
    let cos_a = dot(n, normalize(-p));
    let threshold = blocking_threshold(cos_a, c);
    if (threshold.x == THRESHOLD_OCCLUDED) {
        return VIS_OCCLUDED;
    }
    if (threshold.x == THRESHOLD_VISIBLE) {
        return VIS_VISIBLE;
    }
    let cos_t = threshold.y;
    let dir = march_direction(q, n);
    if (dir.z == 0.0) {
        return VIS_VISIBLE;
    }
    let d = dir.xy;
    let s = vec2<f32>(f32(x) + 0.5, f32(y) + 0.5);
    let j = start_offset(x, y, c);
    let count = march_limit(p, q, d, j, c);
    // ssro_cpu::lanes: every SKIP_WINDOW-th sample a pass with min-depth tiles may skip
    // the next SKIP_WINDOW (SKIP_LONG_WINDOW after a skip), which cannot block (the
    // same results).
    var sp = SkipPlane(vec3<f32>(0.0), 0.0, 0.0, false);
    var sb = SkipBall(0.0, 0.0, 0.0, 0.0);
    // Made only where the tiles are: passes without them are spared its divisions.
    var lines = RayLines(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    if (c.edge == EDGE_VISIBLE && skip_tiles()) {
        sp = cone_half_space(p, n, cos_t, c.radius);
        lines = ray_lines(c);
        sb = skip_ball(p, c.radius, lines);
    }
    // A sample inside the image that blocks, where the ray does not pass behind it,
    // makes the verdict Occluded under every edge policy, and any other sample changes
    // nothing (ssro_core::ssro::march). Where no sample has a known back (no slabs, no
    // second layer), samples sparse - 1, 2 sparse - 1, ... inside the image are then
    // tested first (sparse_stride(), a power of two, or 0 for none): a blocker is usually
    // a run of samples, which they find in a fraction of the steps. The march below
    // leaves out those they tested (i below tested_below). With passes_behind in this
    // loop as well, the pass took 5-14% longer on lavapipe where no sample has a back.
    let sparse = sparse_stride();
    let backs = has_slabs(c) || c.layer2 != 0u;
    var tested_below = 0u;
    if (sparse > 1u && !backs) {
        var i = sparse - 1u;
        loop {
            if (i >= count) {
                break;
            }
            let k = sample_in_image(x, y, s, d, j, i, p, n, cos_t, proj, c);
            if (k == SAMPLE_OUTSIDE) {
                break;
            }
            if (k == SAMPLE_BLOCKS) {
                return VIS_OCCLUDED;
            }
            i += sparse;
        }
        tested_below = i;
    }
    // The march in order, leaving out the samples tested first, in runs between the
    // empty-space tests (next_run), each an inner loop of its own. Lavapipe, which runs
    // lanes in lockstep, runs the code on both sides of a branch under a mask (by my
    // reading of its timings): with the tests inside the loop over samples, their code
    // ran at every sample.
    var i = 0u;
    // Whether the last test let its samples be skipped (next_run).
    var chained = false;
    if (c.edge == EDGE_VISIBLE && !backs) {
        // Occluded exactly where some sample inside the image blocks
        // (ssro_core::ssro::march): the march ends at the first sample outside, and this
        // loop has neither the other policies' code nor passes_behind. On lavapipe the
        // loop below, which has them, took 1.13-1.29 times as long.
        loop {
            let end = next_run(&i, &chained, count, s, d, j, sp, sb, lines, c);
            if (end == 0u) {
                break;
            }
            for (; i < end; i++) {
                if (tested_first(i, tested_below, sparse)) {
                    continue;
                }
                let k = sample_in_image(x, y, s, d, j, i, p, n, cos_t, proj, c);
                if (k == SAMPLE_OUTSIDE) {
                    return VIS_VISIBLE;
                }
                if (k == SAMPLE_BLOCKS) {
                    return VIS_OCCLUDED;
                }
            }
        }
        return VIS_VISIBLE;
    }
    loop {
        let end = next_run(&i, &chained, count, s, d, j, sp, sb, lines, c);
        if (end == 0u) {
            break;
        }
        for (; i < end; i++) {
            if (tested_first(i, tested_below, sparse)) {
                continue;
            }
            let t = sample_texel(s, d, j, i, c);
            let outside = outside_image(t, c);
            if (outside) {
                if (c.edge == EDGE_FADE && exit_distance(p, reflection_dir(p, n), d, (f32(i) + j) * c.step_px, proj) < 0.5 * c.radius) {
                    return VIS_OCCLUDED;
                }
                if (c.edge != EDGE_CLAMP) {
                    return VIS_VISIBLE;
                }
            }
            let tx = u32(clamp(t.x, 0.0, f32(c.width - 1u)));
            let ty = u32(clamp(t.y, 0.0, f32(c.height - 1u)));
            if (!outside && tx == x && ty == y) {
                continue;
            }
            let zi = load_depth(tx, ty);
            if (!(zi > NO_SURFACE)) {
                continue;
            }
            var pi: vec3<f32>;
            if (outside) {
                pi = reconstruct_virtual(t, zi, proj);
            } else {
                pi = reconstruct(tx, ty, zi, proj);
            }
            if (is_blocked(n, pi - p, cos_t, c.radius)) {
                // Behind the sample's surface the ray is free.
                if (passes_behind(p, n, cos_t, zi, t, tx, ty, outside, proj, c)) {
                    continue;
                }
                return VIS_OCCLUDED;
            }
        }
    }
    return VIS_VISIBLE;
}

const EDGE_VISIBLE: u32 = 0u;
const EDGE_FADE: u32 = 1u;
const EDGE_CLAMP: u32 = 2u;

// ssro_core::ssro::SKIP_* and the results of skip_window.
const SKIP_WINDOW: u32 = 8u;
const SKIP_LONG_WINDOW: u32 = 16u;
const SKIP_TILE_SPAN: u32 = 5u;
const SKIP_SIN: f32 = 0.0019999987;
const SKIP_COS: f32 = 0.999998;
const SKIP_FAR_MARGIN: f32 = 1e-5;
// One table of ssro_cpu::hiz::MinDepthTiles in the SSRO pass's `tiles`, from `offset`:
// for tiles of 2^shift texels and every run of a x b of them (a, b in 1..=SKIP_TILE_SPAN)
// from tile (tx, ty), the nearest depth over the run (F32_MAX where none has a surface),
// at offset + ((a - 1) SKIP_TILE_SPAN + b - 1) plane + ty tiles_w + tx.
struct TileTable {
    shift: u32,
    tiles_w: u32,
    tiles_h: u32,
    offset: u32,
}
// A window's samples: tested; skipped; skipped, and the march leaves the image.
const SKIP_NONE: u32 = 0u;
const SKIP_TAKEN: u32 = 1u;
const SKIP_LEAVES: u32 = 2u;

// ssro_core::ssro::SkipPlane; `valid` false for None.
struct SkipPlane {
    m: vec3<f32>,
    limit: f32,
    far: f32,
    valid: bool,
}

// ssro_core::ssro::cone_half_space
fn cone_half_space(p: vec3<f32>, n: vec3<f32>, cos_t: f32, radius: f32) -> SkipPlane {
    let none = SkipPlane(vec3<f32>(0.0), 0.0, 0.0, false);
    let v = normalize(-p);
    let t = dot(n, v) * n - v;
    let tl = length(t);
    if (!(tl > 1e-6)) {
        return none;
    }
    let tu = t * (1.0 / tl);
    let sin_t = sqrt(max(1.0 - cos_t * cos_t, 0.0));
    let cos_w = cos_t * SKIP_COS - sin_t * SKIP_SIN;
    let sin_w = sin_t * SKIP_COS + cos_t * SKIP_SIN;
    if (!(cos_w > 0.01)) {
        return none;
    }
    let m = sin_w * n - cos_w * tu;
    return SkipPlane(m, dot(m, p) - 1e-4 * length(p), (-p.z + radius) * (1.0 + SKIP_FAR_MARGIN), true);
}

// ssro_core::ssro::SkipPlane::region_cannot_block
fn region_cannot_block(sp: SkipPlane, zmin: f32, ux: vec2<f32>, vy: vec2<f32>) -> bool {
    if (zmin == F32_MAX || zmin > sp.far) {
        return true;
    }
    let m = sp.m;
    var qx = ux.x;
    if (m.x > 0.0) {
        qx = ux.y;
    }
    var qy = vy.x;
    if (m.y > 0.0) {
        qy = vy.y;
    }
    let mq = m.x * qx + m.y * qy - m.z;
    return mq <= 0.0 && zmin * mq < sp.limit;
}

// ssro_core::ssro::SKIP_BALL_SLACK
const SKIP_BALL_SLACK: f32 = 0.00006103515625;

// ssro_core::ssro::RayLines: u = x au + bu and v = y av + bv for texel column x, row y.
struct RayLines {
    au: f32,
    bu: f32,
    av: f32,
    bv: f32,
    x0: f32,
    y0: f32,
    shrink: f32,
    slack: f32,
}

// ssro_core::ssro::ray_lines
fn ray_lines(c: SsroConstants) -> RayLines {
    let w = f32(c.width);
    let h = f32(c.height);
    let k = 1.0 + abs(c.tx) + abs(c.ty);
    return RayLines(
        2.0 * c.tx / w,
        c.tx / w - c.tx,
        -2.0 * c.ty / h,
        c.ty - c.ty / h,
        0.5 * w - 0.5,
        0.5 * h - 0.5,
        (1.0 - SKIP_BALL_SLACK) * (1.0 - k * k * (1.0 / 8192.0)),
        k * (1.0 / 65536.0),
    );
}

// ssro_core::ssro::SkipBall
struct SkipBall {
    kx: f32,
    ky: f32,
    k0: f32,
    cc: f32,
}

// ssro_core::ssro::skip_ball
fn skip_ball(p: vec3<f32>, radius: f32, lines: RayLines) -> SkipBall {
    let slack = lines.slack * (abs(p.x) + abs(p.y) + abs(p.z));
    return SkipBall(
        lines.au * p.x,
        lines.av * p.y,
        (lines.bu * p.x + lines.bv * p.y - p.z) + slack,
        (1.0 - SKIP_BALL_SLACK) * dot(p, p) - (1.0 + SKIP_BALL_SLACK) * (radius * radius),
    );
}

// ssro_core::ssro::SkipBall::region_outside: columns x.x..=x.y, rows y.x..=y.y. The
// margins hold whether or not the compiler fuses these multiply-adds.
fn region_outside(sb: SkipBall, zmin: f32, x: vec2<f32>, y: vec2<f32>, lines: RayLines) -> bool {
    let cu = fma(min(max(lines.x0, x.x), x.y), lines.au, lines.bu);
    let cv = fma(min(max(lines.y0, y.x), y.y), lines.av, lines.bv);
    let a = fma(cv, cv, fma(cu, cu, 1.0)) * lines.shrink;
    let bx = select(x.x, x.y, sb.kx > 0.0);
    let by = select(y.x, y.y, sb.ky > 0.0);
    let b = fma(bx, sb.kx, fma(by, sb.ky, sb.k0));
    let t = zmin * a;
    return t > b && fma(t - (b + b), zmin, sb.cc) > 0.0;
}

fn reconstruct_virtual(t: vec2<f32>, z: f32, proj: Projection) -> vec3<f32> {
    let u = 2.0 * (t.x + 0.5) / f32(proj.width) - 1.0;
    let v = 1.0 - 2.0 * (t.y + 0.5) / f32(proj.height);
    return vec3<f32>(u * proj.tx * z, v * proj.ty * z, -z);
}

// Whether depth samples are slabs of finite thickness (slab_back_depth) rather than the
// paper's infinitely deep height field.
fn has_slabs(c: SsroConstants) -> bool {
    return c.thickness < F32_MAX || c.thickness_per_depth > 0.0;
}

fn slab_back_depth(z: f32, c: SsroConstants) -> f32 {
    return z + c.thickness + c.thickness_per_depth * z;
}

fn exit_distance(p: vec3<f32>, r: vec3<f32>, d: vec2<f32>, t: f32, proj: Projection) -> f32 {
    let z0 = -p.z;
    let a = d.x * p.x - d.y * p.y;
    let b = d.x * r.x - d.y * r.y;
    let den = focal_px(proj) * (b * z0 + a * r.z) + t * z0 * r.z;
    if (!(den > 0.0)) {
        return F32_MAX;
    }
    return t * z0 * z0 / den;
}

// ---- ssro_core::envmap --------------------------------------------------------------

fn env_uv(dir: vec3<f32>) -> vec2<f32> {
    let u = 0.5 + atan2(dir.x, -dir.z) * (0.5 / PI);
    let v = acos(clamp(dir.y, -1.0, 1.0)) * (1.0 / PI);
    return vec2<f32>(u, v);
}

fn sh9_basis(d: vec3<f32>) -> array<f32, 9> {
    return array<f32, 9>(
        0.282095,
        0.488603 * d.y,
        0.488603 * d.z,
        0.488603 * d.x,
        1.092548 * d.x * d.y,
        1.092548 * d.y * d.z,
        0.315392 * (3.0 * d.z * d.z - 1.0),
        1.092548 * d.x * d.z,
        0.546274 * (d.x * d.x - d.y * d.y),
    );
}

// Sh9::irradiance
fn sh_irradiance(coeffs: array<vec4<f32>, 9>, n: vec3<f32>) -> vec3<f32> {
    let b = sh9_basis(n);
    var e = vec3<f32>(0.0);
    for (var i = 0u; i < 9u; i++) {
        e += coeffs[i].xyz * b[i];
    }
    return max(e, vec3<f32>(0.0));
}

// ---- ssro_core::shading -------------------------------------------------------------

fn fresnel_schlick(f0: vec3<f32>, cos_theta: f32) -> vec3<f32> {
    let m = pow(1.0 - clamp(cos_theta, 0.0, 1.0), 5.0);
    return f0 + (vec3<f32>(1.0) - f0) * m;
}

fn shade_surface(
    albedo: vec3<f32>,
    f0: vec3<f32>,
    cos_nv: f32,
    irradiance: vec3<f32>,
    reflected: vec3<f32>,
    visible: bool,
    dark: vec3<f32>,
) -> vec3<f32> {
    let f = fresnel_schlick(f0, cos_nv);
    var specular = dark;
    if (visible) {
        specular = reflected;
    }
    return (vec3<f32>(1.0) - f) * albedo * irradiance + f * specular;
}
