//! The CPU pass's fast march (8 or 16 lanes, batched set-up, empty-space skipping) against
//! the core's scalar march: the same verdict at every pixel, bit for bit, whatever the
//! parameters; and the pieces it rests on: the skip plane and depth bound hold every
//! blocking sample, the tiles' minimum is never above the true one, storage is reused.

use glam::Vec3;
use ssro_core::builtin;
use ssro_core::ssro::{
    self, cone_half_space, is_blocked, DepthLayers, VisibilityMap, SKIP_CONE_MARGIN, SKIP_COS,
    SKIP_SIN,
};
use ssro_core::{EdgePolicy, GBuffer, SsroConstants, SsroParams};
use ssro_cpu::hiz::{MinDepthTiles, SPAN};
use ssro_cpu::lanes::{DepthReads, BAND, BLOCK_W, LANES, LONG_WINDOW};
use ssro_cpu::{render_gbuffer_layers, CpuSsro, SceneBvh};

/// The core's scalar march over every pixel: the definition.
fn scalar(g: &GBuffer, c: &SsroConstants) -> Vec<u8> {
    let proj = c.projection();
    (0..g.height)
        .flat_map(|y| (0..g.width).map(move |x| (x, y)))
        .map(|(x, y)| {
            let n = g.normal[(y * g.width + x) as usize];
            ssro::visibility_with(x, y, DepthLayers::of(g), n, c, &proj).code()
        })
        .collect()
}

fn variants(radius: f32) -> Vec<(&'static str, SsroParams)> {
    let base = SsroParams {
        radius,
        ..SsroParams::default()
    };
    vec![
        ("paper", base),
        (
            "infinite radius",
            SsroParams {
                radius: f32::INFINITY,
                ..base
            },
        ),
        (
            "step 1",
            SsroParams {
                step_px: 1.0,
                ..base
            },
        ),
        (
            "step 12, 7 samples",
            SsroParams {
                step_px: 12.0,
                max_samples: 7,
                ..base
            },
        ),
        (
            "step 2.5, no bias",
            SsroParams {
                step_px: 2.5,
                bias_deg: 0.0,
                ..base
            },
        ),
        (
            "jitter",
            SsroParams {
                jitter: true,
                seed: 7,
                ..base
            },
        ),
        (
            "thickness",
            SsroParams {
                thickness: 0.3,
                thickness_per_depth: 0.05,
                ..base
            },
        ),
        (
            "second layer",
            SsroParams {
                second_layer: true,
                ..base
            },
        ),
        (
            "fade",
            SsroParams {
                edge: EdgePolicy::Fade,
                ..base
            },
        ),
        (
            "clamp",
            SsroParams {
                edge: EdgePolicy::Clamp,
                ..base
            },
        ),
    ]
}

#[test]
fn the_fast_pass_equals_the_scalar_march_bit_for_bit() {
    // Neither size a multiple of a block's (4 x 4 or 2 x 4), so the blocks at the right
    // and bottom edges, set up one pixel at a time, run too.
    let (w, h) = (203, 157);
    let (mut checked, mut background) = (0, 0);
    for name in builtin::SCENES {
        let b = builtin::scene(name).unwrap();
        let cam = b.scene.default_camera(w, h).unwrap();
        let bvh = SceneBvh::build(&b.scene).unwrap();
        let g = render_gbuffer_layers(&bvh, &cam, true, None).unwrap();
        // Blocks with no surface at all take their own path.
        background += (0..h as usize / BAND)
            .flat_map(|by| (0..w as usize / BLOCK_W).map(move |bx| (bx, by)))
            .filter(|&(bx, by)| {
                (0..LANES).all(|l| {
                    let (x, y) = (bx * BLOCK_W + l % BLOCK_W, by * BAND + l / BLOCK_W);
                    g.depth[y * w as usize + x] == ssro::NO_SURFACE
                })
            })
            .count();
        for (what, params) in variants(b.radius) {
            let c = SsroConstants::new(&params, &cam.projection()).unwrap();
            let expected = scalar(&g, &c);
            // Each way of reading the depths, whichever this CPU would choose, with and
            // without the skip and the probes.
            let ways = [DepthReads::Gather, DepthReads::Lanes];
            let switches = [(true, true), (true, false), (false, true), (false, false)];
            for ((skip, probes), reads) in switches.into_iter().flat_map(|s| ways.map(|r| (s, r))) {
                let mut pass = CpuSsro::new();
                pass.skip_empty = skip;
                pass.probes = probes;
                pass.depth_reads = reads;
                let mut out = VisibilityMap::default();
                pass.run(&g, &c, &mut out).unwrap();
                let differ = out
                    .data
                    .iter()
                    .zip(&expected)
                    .filter(|(a, b)| a != b)
                    .count();
                assert_eq!(
                    differ, 0,
                    "{name}, {what}, skip {skip}, probes {probes}, {reads:?}: {differ} pixels differ from the scalar march"
                );
                checked += 1;
            }
            // Not a vacuous comparison: every case has both verdicts.
            assert!(
                expected.contains(&0) && expected.contains(&255),
                "{name}, {what}"
            );
        }
    }
    assert_eq!(checked, 3 * 10 * 4 * 2);
    assert!(background > 0, "no group of background pixels");
}

#[test]
fn the_skip_constants_are_the_sine_and_cosine_of_the_margin() {
    let (s, c) = SKIP_CONE_MARGIN.sin_cos();
    assert_eq!(SKIP_SIN, s);
    assert_eq!(SKIP_COS, c);
}

/// A small deterministic generator for the property tests.
struct Rng(u32);
impl Rng {
    fn next(&mut self) -> f32 {
        self.0 = ssro::pcg_hash(self.0);
        self.0 as f32 / u32::MAX as f32
    }
    fn unit(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(self.next(), self.next(), self.next()) * 2.0 - 1.0;
            if v.length_squared() > 0.01 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }
    /// A pixel's `P` (`x` and `y` within `half` of the axis, depth from `near` to
    /// `near + span`), a unit normal facing the camera, and the blocked-test cosine for
    /// a bias of up to `max_bias` radians.
    fn pixel(&mut self, half: f32, near: f32, span: f32, max_bias: f32) -> (Vec3, Vec3, f32) {
        let p = Vec3::new(
            self.next() * 2.0 * half - half,
            self.next() * 2.0 * half - half,
            -near - span * self.next(),
        );
        let mut n = self.unit();
        if n.dot(-p) < 0.0 {
            n = -n;
        }
        let cos_a = n.dot((-p).normalize());
        let bias = self.next() * max_bias;
        (p, n, (cos_a.acos() - bias).max(0.0).cos())
    }
}

#[test]
fn every_sample_the_blocked_test_blocks_lies_in_the_skip_half_space() {
    let mut rng = Rng(1);
    let (mut blocked, mut planes, mut beyond) = (0, 0, 0);
    for k in 0..20_000 {
        let (p, n, cos_t) = rng.pixel(4.0, 0.5, 20.0, 0.1);
        // Every other case has a finite radius, for the skip's depth bound.
        let radius = if k % 2 == 0 {
            f32::INFINITY
        } else {
            0.01 + 8.0 * rng.next()
        };
        let Some(sp) = cone_half_space(p, n, cos_t, radius) else {
            continue;
        };
        planes += 1;
        for s in 0..20 {
            // Samples near the cone's surface, where rounding decides; with a finite
            // radius half of them within a millionth of the radius, where the depth
            // bound decides.
            let len = if radius.is_finite() && s % 2 == 0 {
                radius * (1.0 + 2e-6 * (rng.next() - 0.5))
            } else {
                0.001 + 10.0 * rng.next()
            };
            let w = rng.unit() * len;
            let q = (p + w) / -(p + w).z;
            let z = -(p + w).z;
            if is_blocked(n, w, cos_t, radius) {
                blocked += 1;
                assert!(sp.m.dot(w) > 0.0, "p {p} n {n} cos_t {cos_t} w {w}");
                // And the region test never skips a region that holds it.
                assert!(
                    !sp.region_cannot_block(z, (q.x, q.x), (q.y, q.y)),
                    "p {p} n {n} cos_t {cos_t} radius {radius} w {w}"
                );
            } else if z > sp.far {
                beyond += 1;
                assert!(sp.region_cannot_block(z, (q.x, q.x), (q.y, q.y)));
            }
        }
    }
    assert!(
        planes > 10_000 && blocked > 10_000 && beyond > 10_000,
        "{planes} planes, {blocked} blocked, {beyond} beyond the depth bound"
    );
}

#[test]
fn the_depth_bound_holds_samples_straight_behind_the_pixel_at_the_radius() {
    // Where the bound is tight: a sample deeper than `P` by nearly the radius, along
    // the view axis, so that its depth difference is almost its distance.
    let mut rng = Rng(5);
    let mut blocked = 0;
    for _ in 0..200_000 {
        let (p, n, cos_t) = rng.pixel(8.0, 0.2, 4.0, 0.0);
        let radius = 0.01 + 8.0 * rng.next();
        let Some(sp) = cone_half_space(p, n, cos_t, radius) else {
            continue;
        };
        let dir = (Vec3::NEG_Z + 1e-4 * rng.unit()).normalize();
        let w = dir * radius * (1.0 - 1e-7 * rng.next());
        if is_blocked(n, w, cos_t, radius) {
            blocked += 1;
            let (q, z) = ((p + w) / -(p + w).z, -(p + w).z);
            assert!(
                !sp.region_cannot_block(z, (q.x, q.x), (q.y, q.y)),
                "p {p} n {n} radius {radius} w {w}: far {} z {z}",
                sp.far
            );
        }
    }
    assert!(blocked > 1_000, "{blocked} blocked");
}

/// The ball test ([`ssro::SkipBall::region_outside`]) never lets a box skip where a texel
/// in it, at a depth from the box's `zmin` on, is within the radius as the march computes
/// it (`reconstruct_with` of the table's ray, less `P`, no longer than the radius), and
/// it does let boxes skip: at the depths where it is tightest (within a millionth of
/// the far side of the ball, along a texel's own ray), on boxes of one texel and wider,
/// across image sizes and fields of view.
#[test]
fn the_ball_test_never_skips_a_texel_within_the_radius() {
    let mut rng = Rng(11);
    let (mut within, mut outside) = (0u32, 0u32);
    for k in 0..20_000 {
        let (w, h) = (
            64 + (rng.next() * 2000.0) as u32,
            64 + (rng.next() * 1500.0) as u32,
        );
        let fov = 20.0 + 130.0 * rng.next();
        let proj = ssro_core::Projection::new(w, h, fov);
        let params = SsroParams {
            radius: 0.01 + 8.0 * rng.next(),
            ..SsroParams::default()
        };
        let c = SsroConstants::new(&params, &proj).expect("valid constants");
        let rays = ssro::RayTable::new(&proj);
        let lines = ssro::ray_lines(&c);
        // The pixel's point, on a random texel's ray.
        let (px, py) = (
            (rng.next() * w as f32) as u32 % w,
            (rng.next() * h as f32) as u32 % h,
        );
        let zp = 0.2 + 30.0 * rng.next();
        let p = ssro::reconstruct_with(&rays, px, py, zp);
        let ball = ssro::skip_ball(p, c.radius, &lines);
        for _ in 0..20 {
            // A texel near the pixel (most boxes the march tests lie within a few
            // windows of it), and a box around it.
            let reach = if k % 2 == 0 { 8.0 } else { 200.0 };
            let at = |v: u32, n: u32, r: &mut Rng| {
                (v as f32 + (r.next() * 2.0 - 1.0) * reach).clamp(0.0, (n - 1) as f32) as u32
            };
            let (x, y) = (at(px, w, &mut rng), at(py, h, &mut rng));
            let grow = |v: u32, n: u32, r: &mut Rng| {
                let e = (r.next() * 12.0) as u32;
                (
                    v.saturating_sub(e) as f32,
                    (v + (r.next() * 12.0) as u32).min(n - 1) as f32,
                )
            };
            let (bx, by) = if rng.next() < 0.3 {
                ((x as f32, x as f32), (y as f32, y as f32))
            } else {
                (grow(x, w, &mut rng), grow(y, h, &mut rng))
            };
            // Depths about the far side of the ball along this texel's ray (in f64),
            // where the test is tightest, and some anywhere beyond the pixel.
            let q = ssro::PixelRays::ray(&rays, x, y);
            let qv = glam::DVec3::new(q.x as f64, q.y as f64, -1.0);
            let pd = p.as_dvec3();
            let (a, b, cc) = (
                qv.length_squared(),
                qv.dot(pd),
                pd.length_squared() - (c.radius as f64).powi(2),
            );
            let disc = b * b - a * cc;
            let z = if disc > 0.0 && rng.next() < 0.8 {
                let far = (b + disc.sqrt()) / a;
                (far * (1.0 + 2e-6 * (rng.next() as f64 - 0.5))) as f32
            } else {
                zp * (0.5 + 3.0 * rng.next())
            };
            if !(z > 0.0) {
                continue;
            }
            let len = (ssro::reconstruct_with(&rays, x, y, z) - p).length();
            let skips = ball.region_outside(z, bx, by, &lines);
            if len <= c.radius {
                within += 1;
                assert!(
                    !skips,
                    "{w}x{h} fov {fov} radius {}: P {p}, texel ({x}, {y}) at {z} is {len} away, box {bx:?} {by:?}",
                    c.radius
                );
            } else if skips {
                outside += 1;
            }
        }
    }
    assert!(
        within > 50_000 && outside > 50_000,
        "{within} within, {outside} skipped"
    );
}

/// Images fewer tiles wide or high than the longest run (here 3 x 2 tiles of 8 px): the
/// runs that would leave them are clamped, and every box is still bounded, exactly on the
/// whole image.
#[test]
fn tiles_build_on_images_narrower_than_their_runs() {
    let (w, h) = (20u32, 12u32);
    let depth: Vec<f32> = (0..w * h).map(|i| 1.0 + (i * 7 % 13) as f32).collect();
    let depth = &depth;
    let mut tiles = MinDepthTiles::new();
    tiles.build(depth, w, h, ssro::SKIP_MIN_SHIFT);
    let truth = |x0: u32, y0: u32, x1: u32, y1: u32| {
        (y0..=y1)
            .flat_map(|y| (x0..=x1).map(move |x| depth[(y * w + x) as usize]))
            .fold(f32::MAX, f32::min)
    };
    for (x0, y0) in (0..h).flat_map(|y| (0..w).map(move |x| (x, y))) {
        for (x1, y1) in (y0..h).flat_map(|y| (x0..w).map(move |x| (x, y))) {
            let got = tiles
                .min_over(x0, y0, x1, y1)
                .expect("a box in 3 x 2 tiles");
            assert!(got <= truth(x0, y0, x1, y1), "{x0} {y0} {x1} {y1}");
        }
    }
    assert_eq!(
        tiles.min_over(0, 0, w - 1, h - 1),
        Some(truth(0, 0, w - 1, h - 1))
    );
    // And the pass on such a frame (it panicked there once) gives the scalar march's.
    let b = builtin::scene("boxes").unwrap();
    let cam = b.scene.default_camera(w, h).unwrap();
    let g = ssro_cpu::render_gbuffer(&SceneBvh::build(&b.scene).unwrap(), &cam, None).unwrap();
    let c = SsroConstants::new(&SsroParams::default(), &cam.projection()).unwrap();
    let mut out = VisibilityMap::default();
    CpuSsro::new().run(&g, &c, &mut out).unwrap();
    assert_eq!(out.data, scalar(&g, &c));
}

#[test]
fn the_tiles_minimum_is_never_above_the_true_minimum_and_storage_is_reused() {
    let (w, h) = (61u32, 37u32);
    let mut rng = Rng(9);
    let depth: Vec<f32> = (0..w * h)
        .map(|_| {
            if rng.next() < 0.2 {
                ssro::NO_SURFACE
            } else {
                1.0 + 10.0 * rng.next()
            }
        })
        .collect();
    let depth = &depth;
    let truth = |x0: u32, y0: u32, x1: u32, y1: u32| {
        (y0..=y1)
            .flat_map(|y| (x0..=x1).map(move |x| depth[(y * w + x) as usize]))
            .filter(|&z| z > ssro::NO_SURFACE)
            .fold(f32::MAX, f32::min)
    };
    let mut tiles = MinDepthTiles::new();
    let min_shift = ssro::SKIP_MIN_SHIFT;
    for shift in [min_shift, min_shift + 1] {
        tiles.build(depth, w, h, shift);
        let t = 1u32 << shift;
        let (mut tight, mut bounded, mut wide) = (0, 0, 0);
        for _ in 0..5_000 {
            let mut draw = |n: u32| {
                let mut at = || ((rng.next() * n as f32) as u32).min(n - 1);
                let (a, b) = (at(), at());
                (a.min(b), a.max(b))
            };
            let ((x0, x1), (y0, y1)) = (draw(w), draw(h));
            let want = truth(x0, y0, x1, y1);
            match tiles.min_over(x0, y0, x1, y1) {
                Some(got) => {
                    assert!(
                        got <= want,
                        "shift {shift}, rect {x0}..={x1} x {y0}..={y1}: {got} > {want}"
                    );
                    bounded += 1;
                    tight += (got == want) as u32;
                }
                None => {
                    // Only boxes over more than SPAN tiles along an axis are refused.
                    let span = |a: u32, b: u32| (b >> shift) - (a >> shift) + 1;
                    assert!(span(x0, x1).max(span(y0, y1)) > SPAN, "{x0} {x1} {y0} {y1}");
                    wide += 1;
                }
            }
        }
        // A bound that is never attained would pass the test above trivially.
        assert!(tight > 500, "shift {shift}: tight {tight} of {bounded}");
        assert!(wide > 0 || SPAN * t >= w, "shift {shift}: no box too wide");
        // On a whole run of tiles it is exact.
        for (a, b) in [(1, 1), (2, 1), (1, 3), (SPAN, SPAN)] {
            let (x1, y1) = ((a * t - 1).min(w - 1), (b * t - 1).min(h - 1));
            assert_eq!(
                tiles.min_over(0, 0, x1, y1),
                Some(truth(0, 0, x1, y1)),
                "shift {shift}, {a} x {b} tiles"
            );
        }
    }
    // Boxes whose texels a window of samples spans lie in at most SPAN x SPAN tiles of
    // the size chosen for their step, wherever they start, and not in half as wide ones.
    let most_tiles = |span: u32, shift: u32| {
        (0..1u32 << shift)
            .map(|x| ((x + span) >> shift) - (x >> shift) + 1)
            .max()
            .unwrap()
    };
    for step in [1.0f32, 2.5, 4.0, 7.3, 12.0, 40.0] {
        let span = ssro::skip_window_span(step);
        assert_eq!(span, ssro::skip_span(ssro::SKIP_WINDOW, step));
        let shift = ssro::skip_tile_shift(span).unwrap();
        assert_eq!(ssro::skip_tile_shift_for_step(step), Some(shift));
        // The long windows' tiles likewise.
        let long = ssro::skip_span(LONG_WINDOW, step);
        assert!(long > span, "step {step}");
        let long_shift = ssro::skip_tile_shift(long).unwrap();
        assert_eq!(ssro::skip_long_tile_shift_for_step(step), Some(long_shift));
        for (span, shift) in [(span, shift), (long, long_shift)] {
            assert!(most_tiles(span, shift) <= SPAN, "step {step}: span {span}");
            assert!(
                shift == min_shift || most_tiles(span, shift - 1) > SPAN,
                "step {step}"
            );
        }
    }
    assert_eq!(ssro::skip_tile_shift(10_000), None);
    // The same size again: the pass keeps its storage.
    let b = builtin::scene("boxes").unwrap();
    let cam = b.scene.default_camera(96, 64).unwrap();
    let g = ssro_cpu::render_gbuffer(&SceneBvh::build(&b.scene).unwrap(), &cam, None).unwrap();
    let c = SsroConstants::new(&SsroParams::default(), &cam.projection()).unwrap();
    let mut pass = CpuSsro::new();
    let mut out = VisibilityMap::default();
    pass.run(&g, &c, &mut out).unwrap();
    let (ptr, first) = (out.data.as_ptr(), out.clone());
    pass.run(&g, &c, &mut out).unwrap();
    assert_eq!(out.data.as_ptr(), ptr);
    assert_eq!(out, first);
}

/// The pass checks the pixels as its rows read them (`GBuffer::pixel_is_valid`) and asks
/// `GBuffer::validate_pixels` for the message: every bad value must be caught wherever it
/// sits: in a block of sky only (no set-up), in a full block of lanes, in the blocks at
/// the right and bottom edges (set up one by one), and on the scalar path of the other
/// edge policies.
#[test]
fn the_pass_checks_every_pixel_of_the_gbuffer_wherever_it_sits() {
    let b = builtin::scene("knot").unwrap();
    // Neither size a multiple of a block's: the last column of blocks is half a block
    // wide and the last band 1 high.
    let (w, h) = (
        (LANES * 4 + BLOCK_W + BLOCK_W / 2) as u32,
        4 * BAND as u32 * 3 + 1,
    );
    let cam = b.scene.default_camera(w, h).unwrap();
    let g = ssro_cpu::render_gbuffer(&SceneBvh::build(&b.scene).unwrap(), &cam, None).unwrap();
    let (w, h) = (w as usize, h as usize);
    let (full_w, full_h) = (w / BLOCK_W * BLOCK_W, h / BAND * BAND);
    let in_full = |i: usize| i % w < full_w && i / w < full_h;
    let block_is_sky = |i: usize| {
        let (x0, y0) = (i % w / BLOCK_W * BLOCK_W, i / w / BAND * BAND);
        in_full(i) && (0..LANES).all(|l| !g.has_surface((y0 + l / BLOCK_W) * w + x0 + l % BLOCK_W))
    };
    let sky_group = (0..g.len())
        .find(|&i| block_is_sky(i))
        .expect("a block of sky");
    let surface_full = (0..g.len())
        .find(|&i| g.has_surface(i) && in_full(i))
        .unwrap();
    // The right edge's blocks and the bottom band's.
    let right = |i: usize| i % w >= full_w;
    let bottom = |i: usize| i / w >= full_h;
    let surface_tail = (0..g.len())
        .rfind(|&i| g.has_surface(i) && right(i))
        .unwrap();
    let sky_tail = (0..g.len())
        .find(|&i| !g.has_surface(i) && right(i))
        .unwrap();
    // A surface pixel of the bottom band.
    let surface_bottom = (0..g.len())
        .find(|&i| g.has_surface(i) && bottom(i) && !right(i))
        .unwrap();
    let mut bad: Vec<(&str, GBuffer)> = vec![];
    for i in [
        sky_group,
        surface_full,
        surface_tail,
        sky_tail,
        surface_bottom,
    ] {
        for z in [f32::NAN, -1.0, f32::INFINITY, -f32::INFINITY] {
            let mut g = g.clone();
            g.depth[i] = z;
            bad.push(("depth", g));
        }
    }
    for i in [surface_full, surface_tail, surface_bottom] {
        for n in [Vec3::NAN, Vec3::new(0.0, f32::INFINITY, 0.0), Vec3::ZERO] {
            let mut g = g.clone();
            g.normal[i] = n;
            bad.push(("normal", g));
        }
    }
    for edge in [EdgePolicy::Visible, EdgePolicy::Fade, EdgePolicy::Clamp] {
        let params = SsroParams {
            edge,
            radius: b.radius,
            ..SsroParams::default()
        };
        let c = SsroConstants::new(&params, &cam.projection()).unwrap();
        for skip in [true, false] {
            let mut pass = CpuSsro::new();
            pass.skip_empty = skip;
            let mut out = VisibilityMap::default();
            for (k, (what, g)) in bad.iter().enumerate() {
                let err = pass.run(g, &c, &mut out).unwrap_err().to_string();
                assert!(err.contains(what), "{edge:?}, skip {skip}, case {k}: {err}");
            }
            pass.run(&g, &c, &mut out).unwrap();
            // A normal off a surface is never read: any value is allowed there.
            let mut sky_nan = g.clone();
            sky_nan.normal[sky_group] = Vec3::NAN;
            sky_nan.normal[sky_tail] = Vec3::NAN;
            pass.run(&sky_nan, &c, &mut out).unwrap();
        }
    }
}

/// Counts the scalar march's sample positions and its blocked tests within the radius
/// (not the tests of a slab's back, which pass an infinite radius).
#[derive(Default)]
struct Counted {
    positions: u64,
    tested: u64,
}

impl ssro::MarchObserver for Counted {
    fn position(&mut self, _q: glam::Vec2) {
        self.positions += 1;
    }
    fn tested(&mut self, _n: Vec3, _w: Vec3, _cos_t: f32, radius: f32) {
        self.tested += u64::from(radius < f32::MAX);
    }
}

#[test]
fn the_tallied_pass_counts_what_the_marches_read_and_changes_nothing() {
    let (w, h) = (203, 157);
    for name in builtin::SCENES {
        let b = builtin::scene(name).unwrap();
        let cam = b.scene.default_camera(w, h).unwrap();
        let bvh = SceneBvh::build(&b.scene).unwrap();
        let g = render_gbuffer_layers(&bvh, &cam, true, None).unwrap();
        let (_, params) = variants(b.radius)[0];
        let c = SsroConstants::new(&params, &cam.projection()).unwrap();
        let proj = c.projection();
        let mut scalar_work = Counted::default();
        let mut marching = 0u64;
        for y in 0..h {
            for x in 0..w {
                let i = (y * w + x) as usize;
                let before = scalar_work.positions;
                ssro::march(
                    x,
                    y,
                    DepthLayers::of(&g),
                    g.normal[i],
                    &c,
                    &proj,
                    &mut scalar_work,
                );
                marching += u64::from(scalar_work.positions > before);
            }
        }
        // In this order: the plain march, the skip, then the skip and the probes.
        let mut plain = ssro_cpu::lanes::MarchWork::default();
        let mut skipping = plain;
        for (skip, probes) in [(false, false), (true, false), (true, true)] {
            let mut pass = CpuSsro::new();
            pass.skip_empty = skip;
            pass.probes = probes;
            let (mut out, mut tallied) = (VisibilityMap::default(), VisibilityMap::default());
            pass.run(&g, &c, &mut out).unwrap();
            let work: ssro_cpu::lanes::MarchWork = pass.run_tallied(&g, &c, &mut tallied).unwrap();
            let what = format!("{name}, skip {skip}, probes {probes}");
            assert_eq!(out, tallied, "{what}: counting changed the output");
            // The guesses start afresh each frame: the same frame, the same work.
            let again: ssro_cpu::lanes::MarchWork = pass.run_tallied(&g, &c, &mut tallied).unwrap();
            assert_eq!(work, again, "{what}: the work depends on the last frame");
            assert!(
                work.group_steps > 0 && work.depth_reads > 0,
                "{what}: {work:?}"
            );
            assert!(
                work.windows_skipped <= work.window_tests,
                "{what}: {work:?}"
            );
            assert!(
                work.tile_reads <= work.window_tests * LANES as u64,
                "{what}: {work:?}"
            );
            assert!(
                work.long_window_tests <= work.window_tests
                    && work.long_windows_skipped
                        <= work.long_window_tests.min(work.windows_skipped),
                "{what}: {work:?}"
            );
            assert!(
                work.probes <= work.group_steps
                    && work.probed_occluded <= work.probes * LANES as u64,
                "{what}: {work:?}"
            );
            match (skip, probes) {
                (false, false) => {
                    // Every sample the scalar march tests is read by its lane; lanes also
                    // read their own texel's samples, and at most two more per march (the
                    // read ahead past a blocking sample, and past the last).
                    assert_eq!(work.window_tests, 0, "{what}: {work:?}");
                    assert!(
                        work.depth_reads >= scalar_work.tested
                            && work.depth_reads <= scalar_work.positions + 2 * marching,
                        "{what}: {} depth reads for {} tested samples, {} positions, {marching} marches",
                        work.depth_reads,
                        scalar_work.tested,
                        scalar_work.positions
                    );
                    plain = work;
                }
                (true, false) => {
                    assert_eq!(work.probes, 0, "{what}: {work:?}");
                    assert!(
                        work.windows_skipped > 0,
                        "{what}: nothing skipped: {work:?}"
                    );
                    // The long windows are tried, and let some steps be skipped.
                    assert!(
                        work.long_windows_skipped > 0,
                        "{what}: no long window skipped: {work:?}"
                    );
                    assert!(
                        work.depth_reads < plain.depth_reads
                            && work.group_steps < plain.group_steps,
                        "{what}: the skip reads no less: {work:?} vs {plain:?}"
                    );
                    skipping = work;
                }
                _ => {
                    // The probes are made, find blocked lanes, and read less than they
                    // save. On the nave, where most marches stop at a blocker, they save
                    // steps too (at this size 7%, at 1280x1024 45%).
                    assert!(
                        work.probes > 0 && work.probed_occluded > 0,
                        "{what}: no probe found a blocker: {work:?}"
                    );
                    assert!(
                        work.depth_reads < skipping.depth_reads,
                        "{what}: the probes save no reads: {work:?} vs {skipping:?}"
                    );
                    if name == "nave" {
                        assert!(
                            work.group_steps < skipping.group_steps,
                            "{what}: the probes save few steps: {work:?} vs {skipping:?}"
                        );
                    }
                }
            }
        }
    }
}
