//! The SSRO math against cases solved by hand.

use approx::assert_relative_eq;
use glam::Vec3;
use ssro_core::ssro::*;
use ssro_core::{GBuffer, Projection, SsroConstants, SsroParams};

/// A small deterministic generator (tests must not depend on a random crate's stream).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 40) as f32) / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next()
    }
    fn unit(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            if v.length_squared() > 0.01 && v.length_squared() <= 1.0 {
                return v.normalize();
            }
        }
    }
}

#[test]
fn reconstruction_round_trips_through_projection() {
    let proj = Projection::new(640, 480, 50.0);
    let mut rng = Lcg(1);
    for _ in 0..1000 {
        let x = (rng.next() * 640.0) as u32;
        let y = (rng.next() * 480.0) as u32;
        let z = rng.range(0.1, 500.0);
        let p = reconstruct(x, y, z, &proj);
        assert_relative_eq!(-p.z, z);
        let q = project(p, &proj);
        assert_relative_eq!(q.x, x as f32 + 0.5, epsilon = 1e-3);
        assert_relative_eq!(q.y, y as f32 + 0.5, epsilon = 1e-3);
    }
    // The corners of the image lie on the frustum's edges.
    let p = reconstruct(0, 0, 1.0, &proj);
    assert_relative_eq!(p.x, -proj.tx * (1.0 - 1.0 / 640.0), epsilon = 1e-6);
    assert_relative_eq!(p.y, proj.ty * (1.0 - 1.0 / 480.0), epsilon = 1e-6);
}

#[test]
fn jacobian_matches_finite_differences() {
    let proj = Projection::new(800, 600, 60.0);
    let mut rng = Lcg(2);
    for _ in 0..200 {
        let p = Vec3::new(
            rng.range(-3.0, 3.0),
            rng.range(-3.0, 3.0),
            rng.range(-20.0, -1.0),
        );
        let j = projection_jacobian(p, &proj);
        let h = 1e-3;
        for (axis, e) in [Vec3::X, Vec3::Y, Vec3::Z].into_iter().enumerate() {
            let fd = (project(p + e * h, &proj) - project(p - e * h, &proj)) / (2.0 * h);
            assert_relative_eq!(j[0][axis], fd.x, epsilon = 0.05, max_relative = 1e-2);
            assert_relative_eq!(j[1][axis], fd.y, epsilon = 0.05, max_relative = 1e-2);
        }
        // Moving along the view ray does not move the projection.
        let v = (-p).normalize();
        assert!(j[0].dot(v).abs() < 1e-3 * j[0].length());
        assert!(j[1].dot(v).abs() < 1e-3 * j[1].length());
    }
}

#[test]
fn march_direction_is_the_screen_direction_of_the_reflection_ray() {
    let proj = Projection::new(1280, 1024, 45.0);
    let mut rng = Lcg(3);
    let mut checked = 0;
    while checked < 500 {
        let p = Vec3::new(
            rng.range(-4.0, 4.0),
            rng.range(-3.0, 3.0),
            rng.range(-30.0, -2.0),
        );
        let n = rng.unit();
        if n.dot((-p).normalize()) <= 0.05 {
            continue;
        }
        let Some(d) = march_direction(image_plane(p), n) else {
            continue;
        };
        let r = reflection_dir(p, n);
        // A short step along the true reflection ray, projected.
        let t = 1e-3 * p.length();
        if -(p + r * t).z <= 0.0 {
            continue;
        }
        let screen = project(p + r * t, &proj) - project(p, &proj);
        if screen.length() < 1e-3 {
            continue; // the ray heads straight at the eye
        }
        let want = screen.normalize();
        assert!(
            d.dot(want) > 0.9999,
            "p {p} n {n}: march {d} vs reflection {want}"
        );
        checked += 1;
    }
}

#[test]
fn reflection_makes_the_view_angle_with_the_normal() {
    let mut rng = Lcg(4);
    for _ in 0..100 {
        let p = Vec3::new(
            rng.range(-4.0, 4.0),
            rng.range(-3.0, 3.0),
            rng.range(-30.0, -2.0),
        );
        let n = rng.unit();
        let v = (-p).normalize();
        let r = reflection_dir(p, n);
        assert_relative_eq!(r.length(), 1.0, epsilon = 1e-5);
        assert_relative_eq!(r.dot(n), v.dot(n), epsilon = 1e-5);
    }
}

#[test]
fn blocked_test_matches_the_angle_comparison() {
    let c = SsroConstants::new(
        &SsroParams {
            bias_deg: 0.0,
            ..Default::default()
        },
        &Projection::new(8, 8, 45.0),
    )
    .unwrap();
    let mut rng = Lcg(5);
    let mut both = [0; 2];
    for _ in 0..5000 {
        let n = rng.unit();
        let w = rng.unit() * rng.range(0.1, 10.0);
        let cos_a = rng.range(0.01, 1.0);
        let Threshold::Test(cos_t) = blocking_threshold(cos_a, &c) else {
            assert!(cos_a >= c.cos_bias);
            continue;
        };
        let theta = (n.dot(w) / w.length()).clamp(-1.0, 1.0).acos();
        let alpha = cos_a.acos();
        if (theta - alpha).abs() < 1e-4 {
            continue; // too close to call in f32
        }
        let blocked = is_blocked(n, w, cos_t, f32::MAX);
        assert_eq!(blocked, theta < alpha, "theta {theta} alpha {alpha}");
        both[blocked as usize] += 1;
        // Beyond the radius nothing blocks.
        assert!(!is_blocked(n, w, cos_t, w.length() * 0.99));
    }
    assert!(
        both[0] > 100 && both[1] > 100,
        "both outcomes exercised: {both:?}"
    );
}

#[test]
fn bias_lowers_the_threshold_angle_exactly() {
    let params = SsroParams {
        bias_deg: 10.0,
        ..Default::default()
    };
    let c = SsroConstants::new(&params, &Projection::new(8, 8, 45.0)).unwrap();
    for alpha_deg in [15.0f32, 30.0, 60.0, 89.0] {
        let Threshold::Test(t) = blocking_threshold(alpha_deg.to_radians().cos(), &c) else {
            panic!("alpha {alpha_deg} should march");
        };
        assert_relative_eq!(t, (alpha_deg - 10.0).to_radians().cos(), epsilon = 1e-6);
    }
    assert_eq!(
        blocking_threshold(5f32.to_radians().cos(), &c),
        Threshold::Visible
    );
    assert_eq!(blocking_threshold(-0.2, &c), Threshold::Occluded);
    assert_eq!(blocking_threshold(f32::NAN, &c), Threshold::Occluded);
}

#[test]
fn march_stats_count_as_facing_away_what_the_threshold_occludes() {
    let c = SsroConstants::new(&SsroParams::default(), &Projection::new(8, 8, 45.0)).unwrap();
    for cos_a in [-1.0f32, -0.2, -0.0, 0.0, 1e-30, 0.3, 1.0, f32::NAN] {
        let mut s = MarchStats::default();
        s.start(cos_a);
        let occluded = blocking_threshold(cos_a, &c) == Threshold::Occluded;
        assert_eq!(s.facing_away, u64::from(occluded), "cos_a {cos_a}");
    }
}

#[test]
fn start_offset_is_in_unit_interval_and_plain_without_jitter() {
    let proj = Projection::new(64, 64, 45.0);
    let plain = SsroConstants::new(&SsroParams::default(), &proj).unwrap();
    let jit = SsroConstants::new(
        &SsroParams {
            jitter: true,
            seed: 7,
            ..Default::default()
        },
        &proj,
    )
    .unwrap();
    let mut sum = 0.0;
    for y in 0..64 {
        for x in 0..64 {
            assert_eq!(start_offset(x, y, &plain), 1.0);
            let j = start_offset(x, y, &jit);
            assert!(j > 0.0 && j <= 1.0);
            sum += j;
        }
    }
    let mean = sum / 4096.0;
    assert!(
        (mean - 0.5).abs() < 0.02,
        "hash offsets are uniform, mean {mean}"
    );
    // Known values pin the hash so that every backend can be checked against it.
    assert_eq!(pcg_hash(0), 129708002);
    assert_eq!(pcg_hash(1), 2831084092);
}

/// An analytic G-buffer: a camera at height `h` looking horizontally down -Z over a
/// mirror floor (y = 0), with optionally a wall at distance `wall_d` of height `wall_h`
/// facing the camera.
fn floor_and_wall(proj: &Projection, h: f32, wall: Option<(f32, f32)>) -> GBuffer {
    let mut g = GBuffer::empty(proj.width, proj.height).unwrap();
    for y in 0..proj.height {
        for x in 0..proj.width {
            let i = (y * proj.width + x) as usize;
            let uv = pixel_center_ndc(x, y, proj);
            let dir_y = uv.y * proj.ty; // view-space y per unit of depth
            let floor_z = if dir_y < 0.0 {
                -h / dir_y
            } else {
                f32::INFINITY
            };
            let wall_z = wall.and_then(|(d, wh)| {
                let yw = h + d * dir_y; // world height where the pixel ray meets the wall
                (yw >= 0.0 && yw <= wh).then_some(d)
            });
            match (floor_z, wall_z) {
                (f, Some(d)) if d <= f => {
                    g.depth[i] = d;
                    g.normal[i] = Vec3::Z;
                    g.material[i] = 0;
                }
                (f, _) if f.is_finite() => {
                    g.depth[i] = f;
                    g.normal[i] = Vec3::Y;
                    g.material[i] = 0;
                }
                _ => {}
            }
        }
    }
    g.validate().unwrap();
    g
}

fn run(g: &GBuffer, c: &SsroConstants) -> Vec<Visibility> {
    (0..g.len())
        .map(|i| {
            let (x, y) = ((i as u32) % g.width, (i as u32) / g.width);
            visibility(x, y, &g.depth, g.normal[i], c)
        })
        .collect()
}

#[test]
fn mirror_floor_under_open_sky_is_visible_everywhere() {
    let proj = Projection::new(320, 240, 60.0);
    let g = floor_and_wall(&proj, 1.7, None);
    for bias in [0.0, 2.0] {
        let c = SsroConstants::new(
            &SsroParams {
                bias_deg: bias,
                step_px: 2.0,
                ..Default::default()
            },
            &proj,
        )
        .unwrap();
        let vis = run(&g, &c);
        let surface = vis.iter().filter(|v| **v != Visibility::NoSurface).count();
        assert!(surface > 30_000);
        assert!(
            vis.iter().all(|v| *v != Visibility::Occluded),
            "bias {bias}"
        );
    }
}

#[test]
fn mirror_floor_before_a_wall_is_occluded_exactly_in_the_analytic_band() {
    let proj = Projection::new(320, 240, 60.0);
    let (h, d, wall_h) = (1.5f32, 12.0f32, 2.5f32);
    let g = floor_and_wall(&proj, h, Some((d, wall_h)));
    // The reflection from a floor point at distance s meets the wall at height
    // h (d - s) / s, which is below the wall's top iff s >= d h / (h + wall_h).
    let s_star = d * h / (h + wall_h);
    // That distance's pixel row, and how far apart the samples are there.
    let row_star = (1.0 + h / (s_star * proj.ty)) * 0.5 * proj.height as f32;
    for step in [1.0f32, 4.0] {
        let c = SsroConstants::new(
            &SsroParams {
                bias_deg: 0.0,
                step_px: step,
                ..Default::default()
            },
            &proj,
        )
        .unwrap();
        let vis = run(&g, &c);
        let (mut floor, mut occluded, mut wrong) = (0, 0, 0);
        for (i, v) in vis.iter().enumerate() {
            if g.normal[i] != Vec3::Y {
                continue;
            }
            floor += 1;
            let want_occluded = g.depth[i] >= s_star;
            occluded += (*v == Visibility::Occluded) as u32;
            if (*v == Visibility::Occluded) != want_occluded {
                let row = (i as u32 / proj.width) as f32 + 0.5;
                // One step of error: the top wall sample can sit a step below the top.
                assert!(
                    (row - row_star).abs() <= step + 1.0,
                    "step {step}: row {row} wrong, band edge at row {row_star}"
                );
                wrong += 1;
            }
        }
        assert!(occluded > 1000, "the band exists: {occluded} of {floor}");
        assert!(
            wrong < proj.width * (step as u32 + 2),
            "step {step}: {wrong} wrong"
        );
    }
}

#[test]
fn a_convex_sphere_does_not_occlude_itself() {
    let proj = Projection::new(256, 256, 40.0);
    let (centre, radius) = (Vec3::new(0.3, -0.2, -6.0), 1.5f32);
    let mut g = GBuffer::empty(256, 256).unwrap();
    for y in 0..256 {
        for x in 0..256 {
            let dir = reconstruct(x, y, 1.0, &proj);
            // Solve |t dir - c|^2 = r^2 for the nearer root (t is linear depth here).
            let (a, b, cc) = (
                dir.dot(dir),
                -2.0 * dir.dot(centre),
                centre.dot(centre) - radius * radius,
            );
            let disc = b * b - 4.0 * a * cc;
            if disc < 0.0 {
                continue;
            }
            let t = (-b - disc.sqrt()) / (2.0 * a);
            let i = (y * 256 + x) as usize;
            g.depth[i] = t;
            g.normal[i] = (dir * t - centre).normalize();
            g.material[i] = 0;
        }
    }
    for (bias, step) in [(0.0, 1.0), (0.0, 4.0), (2.0, 12.0)] {
        let c = SsroConstants::new(
            &SsroParams {
                bias_deg: bias,
                step_px: step,
                ..Default::default()
            },
            &proj,
        )
        .unwrap();
        let vis = run(&g, &c);
        let surface = vis.iter().filter(|v| **v != Visibility::NoSurface).count();
        assert!(surface > 10_000);
        let occluded = vis.iter().filter(|v| **v == Visibility::Occluded).count();
        assert_eq!(occluded, 0, "bias {bias} step {step}");
    }
}

#[test]
fn a_sample_at_the_own_pixel_or_without_surface_never_blocks() {
    // One surface pixel at the left of row 8 whose march runs right, over empty pixels
    // (and, with a quarter-pixel step, over its own texel several times) to the border.
    let proj = Projection::new(16, 16, 45.0);
    let mut g = GBuffer::empty(16, 16).unwrap();
    let i0 = 8 * 16;
    g.depth[i0] = 5.0;
    g.normal[i0] = Vec3::new(0.7, 0.0, 0.7).normalize();
    let c = SsroConstants::new(
        &SsroParams {
            step_px: 0.25,
            ..Default::default()
        },
        &proj,
    )
    .unwrap();
    let p = reconstruct(0, 8, 5.0, &proj);
    assert!(
        march_direction(image_plane(p), g.normal[i0]).unwrap().x > 0.9,
        "marches right"
    );
    assert_eq!(
        visibility(0, 8, &g.depth, g.normal[i0], &c),
        Visibility::Visible
    );
    // A nearer wall one pixel to the right blocks.
    g.depth[i0 + 1] = 4.0;
    g.normal[i0 + 1] = Vec3::Z;
    assert_eq!(
        visibility(0, 8, &g.depth, g.normal[i0], &c),
        Visibility::Occluded
    );
    // The same wall beyond the radius does not.
    let near = SsroConstants::new(
        &SsroParams {
            step_px: 0.25,
            radius: 0.5,
            ..Default::default()
        },
        &proj,
    )
    .unwrap();
    assert_eq!(
        visibility(0, 8, &g.depth, g.normal[i0], &near),
        Visibility::Visible
    );
}

#[test]
fn the_march_limit_never_cuts_a_sample_that_could_lie_within_the_radius() {
    let proj = Projection::new(640, 480, 55.0);
    let mut rng = Lcg(9);
    let mut bounded = 0;
    for _ in 0..3000 {
        let radius = rng.range(0.05, 20.0);
        let step = rng.range(0.5, 16.0);
        let c = SsroConstants::new(
            &SsroParams {
                radius,
                step_px: step,
                max_samples: 4096,
                ..Default::default()
            },
            &proj,
        )
        .unwrap();
        let (x, y) = ((rng.next() * 640.0) as u32, (rng.next() * 480.0) as u32);
        let p = reconstruct(x, y, rng.range(0.5, 60.0), &proj);
        let ang = rng.range(0.0, std::f32::consts::TAU);
        let d = glam::Vec2::new(ang.cos(), ang.sin());
        let j = rng.range(1e-3, 1.0);
        let n = march_limit(p, proj.ray(x, y), d, j, &c);
        if n >= c.max_samples {
            continue;
        }
        bounded += 1;
        let s = glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
        // Every texel centre read after the limit is on a view ray that passes farther
        // than the radius from P, whatever its depth.
        for i in n..n + 200 {
            let q = s + (i as f32 + j) * step * d;
            let t = q.floor();
            if t.x < 0.0 || t.y < 0.0 || t.x >= 640.0 || t.y >= 480.0 {
                break;
            }
            let dir = reconstruct(t.x as u32, t.y as u32, 1.0, &proj).normalize();
            let along = p.dot(dir);
            let closest = if along > 0.0 {
                (p - dir * along).length()
            } else {
                p.length()
            };
            assert!(
                closest > radius,
                "sample {i} of {n}: ray passes {closest} from P, radius {radius}"
            );
        }
    }
    assert!(
        bounded > 1000,
        "the bound applies often enough to be tested: {bounded}"
    );
}

#[test]
fn a_thin_slab_lets_the_ray_pass_behind_it_and_a_thick_one_does_not() {
    // The set-up of `a_sample_at_the_own_pixel_or_without_surface_never_blocks`: a nearer
    // sample one pixel to the right blocks with the paper's infinitely deep samples.
    let proj = Projection::new(16, 16, 45.0);
    let mut g = GBuffer::empty(16, 16).unwrap();
    let i0 = 8 * 16;
    g.depth[i0] = 5.0;
    g.normal[i0] = Vec3::new(0.7, 0.0, 0.7).normalize();
    g.depth[i0 + 1] = 4.0;
    g.normal[i0 + 1] = Vec3::Z;
    let run = |thickness: f32, per_depth: f32| {
        let p = SsroParams {
            step_px: 0.25,
            thickness,
            thickness_per_depth: per_depth,
            ..Default::default()
        };
        visibility(
            0,
            8,
            &g.depth,
            g.normal[i0],
            &SsroConstants::new(&p, &proj).unwrap(),
        )
    };
    assert_eq!(
        run(f32::INFINITY, 0.0),
        Visibility::Occluded,
        "paper: infinitely deep"
    );
    assert_eq!(
        run(10.0, 0.0),
        Visibility::Occluded,
        "a slab deeper than the gap still blocks"
    );
    assert_eq!(
        run(1e-3, 0.0),
        Visibility::Visible,
        "the ray passes behind a thin slab"
    );
    assert_eq!(
        run(0.0, 1e-4),
        Visibility::Visible,
        "thickness per depth works alike"
    );
    assert!(
        SsroParams {
            thickness: 0.0,
            ..Default::default()
        }
        .validate()
        .is_err(),
        "zero thickness blocks nothing"
    );
}

#[test]
fn the_fade_edge_policy_occludes_rays_that_leave_the_image_early() {
    // A mirror wall turned 45 degrees about the vertical, straight ahead: its reflection
    // runs parallel to the image plane, so every march leaves the image at the right.
    let proj = Projection::new(160, 120, 60.0);
    let n = Vec3::new(1.0, 0.0, 1.0).normalize();
    let mut g = GBuffer::empty(160, 120).unwrap();
    for y in 0..120 {
        for x in 0..160 {
            let dir = reconstruct(x, y, 1.0, &proj);
            // The plane n . P = -6 (through (0, 0, -6 sqrt 2)) met at depth z: z n.dir = -6.
            let z = -6.0 / n.dot(dir);
            if z > 0.0 {
                let i = (y * 160 + x) as usize;
                g.depth[i] = z;
                g.normal[i] = n;
                g.material[i] = 0;
            }
        }
    }
    let count = |edge, radius| {
        let c = SsroConstants::new(
            &SsroParams {
                edge,
                radius,
                step_px: 2.0,
                ..Default::default()
            },
            &proj,
        )
        .unwrap();
        run(&g, &c)
            .iter()
            .filter(|v| **v == Visibility::Occluded)
            .count()
    };
    let wall = g.depth.iter().filter(|z| **z > 0.0).count();
    assert!(wall > 10_000);
    assert_eq!(
        count(ssro_core::EdgePolicy::Visible, f32::INFINITY),
        0,
        "a flat mirror blocks nothing"
    );
    // With an infinite radius every ray leaves the image too early: all occluded.
    assert_eq!(count(ssro_core::EdgePolicy::Fade, f32::INFINITY), wall);
    // With a finite radius, only those that leave within half of it: the right side.
    let some = count(ssro_core::EdgePolicy::Fade, 8.0);
    assert!(some > 100 && some < wall, "{some} of {wall}");
}

#[test]
fn exit_distance_measures_along_the_ray() {
    let proj = Projection::new(200, 100, 60.0);
    let mut rng = Lcg(11);
    for _ in 0..200 {
        let p = reconstruct(
            (rng.next() * 200.0) as u32,
            (rng.next() * 100.0) as u32,
            rng.range(1.0, 20.0),
            &proj,
        );
        let n = rng.unit();
        if n.dot((-p).normalize()) < 0.1 {
            continue;
        }
        let (r, Some(d)) = (reflection_dir(p, n), march_direction(image_plane(p), n)) else {
            continue;
        };
        // Walk l along the ray, project, and recover l from the screen distance.
        let l = rng.range(0.1, 3.0);
        if -(p + r * l).z < 0.5 {
            continue;
        }
        let t = (project(p + r * l, &proj) - project(p, &proj)).dot(d);
        let got = exit_distance(p, r, d, t, &proj);
        assert!((got - l).abs() < 2e-3 * l.max(1.0), "l {l}: got {got}");
    }
}

#[test]
fn the_clamp_edge_policy_continues_the_border_beyond_the_image() {
    // Open sky above a floor: the border is sky, nothing beyond it blocks.
    let proj = Projection::new(160, 120, 60.0);
    let g = floor_and_wall(&proj, 1.7, None);
    let c = SsroConstants::new(
        &SsroParams {
            edge: ssro_core::EdgePolicy::Clamp,
            step_px: 2.0,
            ..Default::default()
        },
        &proj,
    )
    .unwrap();
    assert!(run(&g, &c).iter().all(|v| *v != Visibility::Occluded));
    // A surface pixel marching right with a nearer wall in the border column: the first
    // sample lands beyond the image. The paper calls it visible; clamping to the border
    // continues the wall out there, which blocks.
    let proj = Projection::new(16, 16, 45.0);
    let mut g = GBuffer::empty(16, 16).unwrap();
    let (i0, border) = (8 * 16 + 13, 8 * 16 + 15);
    g.depth[i0] = 5.0;
    g.normal[i0] = Vec3::new(0.3, 0.0, 0.95).normalize();
    g.depth[border] = 3.0;
    g.normal[border] = Vec3::Z;
    let at = |edge| {
        let c = SsroConstants::new(
            &SsroParams {
                edge,
                step_px: 4.0,
                ..Default::default()
            },
            &proj,
        )
        .unwrap();
        visibility(13, 8, &g.depth, g.normal[i0], &c)
    };
    assert!(march_direction(proj.ray(13, 8), g.normal[i0]).unwrap().x > 0.9);
    assert_eq!(at(ssro_core::EdgePolicy::Visible), Visibility::Visible);
    assert_eq!(at(ssro_core::EdgePolicy::Clamp), Visibility::Occluded);
}
