//! The CPU backend: G-buffer rays, back faces, the reference, and SSRO against it.

use glam::{Vec2, Vec3};
use ssro_core::builtin::{self, quad_y};
use ssro_core::ssro::Visibility;
use ssro_core::{Camera, Material, Mesh, Scene, SsroConstants, SsroParams};
use ssro_cpu::{reference_visibility, render_gbuffer, ssro_pass, SceneBvh};

fn material(double_sided: bool) -> Material {
    Material {
        double_sided,
        ..builtin::floor_material()
    }
}

/// A vertical wall facing +Z at `z`, from x0..x1 and y 0..h.
fn wall(z: f32, x0: f32, x1: f32, h: f32, m: u32) -> Mesh {
    Mesh {
        name: "wall".into(),
        positions: vec![
            Vec3::new(x0, 0.0, z),
            Vec3::new(x1, 0.0, z),
            Vec3::new(x1, h, z),
            Vec3::new(x0, h, z),
        ],
        normals: vec![Vec3::Z; 4],
        indices: vec![0, 1, 2, 0, 2, 3],
        material: m,
    }
}

fn camera(eye: Vec3, target: Vec3, w: u32, h: u32, fov: f32) -> Camera {
    Camera {
        eye,
        target,
        up: Vec3::Y,
        fov_y_deg: fov,
        near: 0.01,
        far: 1000.0,
        width: w,
        height: h,
    }
}

#[test]
fn gbuffer_depth_and_normals_of_a_floor_are_exact() {
    let mut scene = Scene::default();
    let m = scene.add_material(material(false));
    scene
        .meshes
        .push(quad_y("floor", Vec2::ZERO, 100.0, 0.0, m));
    let cam = camera(
        Vec3::new(0.0, 2.0, 0.0),
        Vec3::new(0.0, 1.0, -4.0),
        160,
        120,
        60.0,
    );
    let g = render_gbuffer(&SceneBvh::build(&scene).unwrap(), &cam, None).unwrap();
    let proj = cam.projection();
    let to_world = cam.view_to_world_rotation();
    let view = cam.view();
    let mut surface = 0;
    for y in 0..120 {
        for x in 0..160 {
            let i = (y * 160 + x) as usize;
            // Analytic: the world ray through the pixel centre meets y = 0.
            let dv = ssro_core::ssro::reconstruct(x, y, 1.0, &proj);
            let dw = to_world * dv;
            if dw.y >= -1e-3 {
                assert_eq!(g.depth[i], 0.0, "sky at {x},{y}");
                continue;
            }
            let z = 2.0 / -dw.y; // depth-1 direction scaled to reach the floor
            let hit = cam.eye + dw * z;
            if hit.x.abs() > 99.0 || hit.z.abs() > 99.0 {
                continue; // at or past the quad's edge
            }
            surface += 1;
            assert!(
                (g.depth[i] - z).abs() <= 1e-4 * z,
                "{x},{y}: {} vs {z}",
                g.depth[i]
            );
            let n = view.transform_vector3(Vec3::Y);
            assert!((g.normal[i] - n).length() < 1e-5);
            assert_eq!(g.material[i], m);
        }
    }
    assert!(surface > 5000);
}

#[test]
fn back_faces_of_double_sided_materials_get_reversed_normals() {
    for double_sided in [true, false] {
        let mut scene = Scene::default();
        let m = scene.add_material(material(double_sided));
        scene.meshes.push(wall(0.0, -5.0, 5.0, 5.0, m)); // faces +Z
                                                         // Seen from -Z, the camera sees its back.
        let cam = camera(
            Vec3::new(0.0, 2.5, -6.0),
            Vec3::new(0.0, 2.5, 0.0),
            32,
            32,
            40.0,
        );
        let g = render_gbuffer(&SceneBvh::build(&scene).unwrap(), &cam, None).unwrap();
        let i = 16 * 32 + 16;
        assert!(g.depth[i] > 0.0, "no back-face culling");
        // The eye looks down -Z in view space: a normal facing it has n.z > 0.
        let facing = g.normal[i].z > 0.9;
        assert_eq!(
            facing, double_sided,
            "double_sided {double_sided}: normal {}",
            g.normal[i]
        );
    }
}

#[test]
fn reference_matches_the_analytic_wall_reflection_band() {
    let (h, d, wall_h) = (1.5f32, 12.0f32, 2.5f32);
    let mut scene = Scene::default();
    let m = scene.add_material(material(true));
    scene
        .meshes
        .push(quad_y("floor", Vec2::new(0.0, -d * 0.5), d * 0.5, 0.0, m));
    scene.meshes.push(wall(-d, -50.0, 50.0, wall_h, m));
    let cam = camera(
        Vec3::new(0.0, h, 0.0),
        Vec3::new(0.0, h, -1.0),
        200,
        150,
        60.0,
    );
    let bvh = SceneBvh::build(&scene).unwrap();
    let g = render_gbuffer(&bvh, &cam, None).unwrap();
    let r = reference_visibility(&bvh, &g, &cam, f32::INFINITY, None).unwrap();
    let s_star = d * h / (h + wall_h);
    let floor_n = cam.view().transform_vector3(Vec3::Y);
    let (mut floor, mut occluded) = (0, 0);
    for i in 0..g.len() {
        if !g.has_surface(i) || (g.normal[i] - floor_n).length() > 1e-4 {
            continue;
        }
        let x = (i % 200) as f32 - 100.0;
        if x.abs() > 60.0 {
            continue; // the reflection must meet the finite wall, not pass its end
        }
        floor += 1;
        let z = g.depth[i];
        if (z - s_star).abs() < 0.02 * s_star {
            continue; // the boundary row
        }
        let occ = r.data[i] == Visibility::Occluded.code();
        occluded += occ as u32;
        assert_eq!(occ, z >= s_star, "floor depth {z}, band from {s_star}");
    }
    assert!(
        floor > 1000 && occluded > 100,
        "{floor} floor px, {occluded} occluded"
    );
}

#[test]
fn ssro_agrees_with_the_reference_where_the_height_field_holds() {
    let b = builtin::scene("boxes").unwrap();
    let cam = b.scene.default_camera(480, 384).unwrap();
    let bvh = SceneBvh::build(&b.scene).unwrap();
    let g = render_gbuffer(&bvh, &cam, None).unwrap();
    let params = SsroParams {
        step_px: 1.0,
        radius: b.radius,
        ..Default::default()
    };
    let vis = ssro_pass(&g, &SsroConstants::new(&params, &cam.projection()).unwrap()).unwrap();
    let r = reference_visibility(&bvh, &g, &cam, b.radius, None).unwrap();
    let a = vis.agreement(&r).unwrap();
    let occ = r.counts().occluded;
    eprintln!(
        "boxes: agreement {:.4}, reference occluded {occ}",
        a.fraction()
    );
    assert!(
        occ > 1000,
        "the scene has occlusion to get right ({occ} px)"
    );
    assert!(
        a.fraction() >= 0.99,
        "agreement {:.4} ({a:?})",
        a.fraction()
    );
}

#[test]
fn ssro_pass_rejects_constants_for_another_size() {
    let g = ssro_core::GBuffer::empty(8, 8).unwrap();
    let c = SsroConstants::new(
        &SsroParams::default(),
        &ssro_core::Projection::new(9, 8, 45.0),
    )
    .unwrap();
    assert!(matches!(
        ssro_pass(&g, &c),
        Err(ssro_core::Error::SizeMismatch(_))
    ));
}

#[test]
fn an_empty_scene_is_an_error() {
    assert!(SceneBvh::build(&Scene::default()).is_err());
}

/// The march of `ssro_core::ssro::visibility` without its radius bound: a test oracle.
fn unbounded(x: u32, y: u32, g: &ssro_core::GBuffer, c: &SsroConstants) -> Visibility {
    use ssro_core::ssro::*;
    let i = (y * g.width + x) as usize;
    let z = g.depth[i];
    if !(z > 0.0) {
        return Visibility::NoSurface;
    }
    let proj = c.projection();
    let p = reconstruct(x, y, z, &proj);
    let n = g.normal[i].normalize();
    let cos_t = match blocking_threshold(n.dot((-p).normalize()), c) {
        Threshold::Occluded => return Visibility::Occluded,
        Threshold::Visible => return Visibility::Visible,
        Threshold::Test(t) => t,
    };
    let Some(d) = march_direction(proj.ray(x, y), n) else {
        return Visibility::Visible;
    };
    let s = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
    let j = start_offset(x, y, c);
    for k in 0..c.max_samples {
        let t = (s + (k as f32 + j) * c.step_px * d).floor();
        if t.x < 0.0 || t.y < 0.0 || t.x >= g.width as f32 || t.y >= g.height as f32 {
            break;
        }
        let (tx, ty) = (t.x as u32, t.y as u32);
        let zi = g.depth[(ty * g.width + tx) as usize];
        if (tx, ty) == (x, y) || !(zi > 0.0) {
            continue;
        }
        if is_blocked(n, reconstruct(tx, ty, zi, &proj) - p, cos_t, c.radius) {
            return Visibility::Occluded;
        }
    }
    Visibility::Visible
}

#[test]
fn the_radius_bound_changes_no_result() {
    for (name, radius, jitter) in [
        ("nave", 2.0, false),
        ("knot", 1.0, true),
        ("nave", 6.0, true),
        ("boxes", 0.5, false),
    ] {
        let b = builtin::scene(name).unwrap();
        let cam = b.scene.default_camera(256, 200).unwrap();
        let g = render_gbuffer(&SceneBvh::build(&b.scene).unwrap(), &cam, None).unwrap();
        let params = SsroParams {
            radius,
            jitter,
            step_px: 1.5,
            ..Default::default()
        };
        let c = SsroConstants::new(&params, &cam.projection()).unwrap();
        let vis = ssro_pass(&g, &c).unwrap();
        let mut occluded = 0;
        for y in 0..g.height {
            for x in 0..g.width {
                let want = unbounded(x, y, &g, &c);
                occluded += (want == Visibility::Occluded) as u32;
                assert_eq!(
                    vis.data[(y * g.width + x) as usize],
                    want.code(),
                    "{name} r {radius}: pixel {x},{y}"
                );
            }
        }
        assert!(occluded > 100, "{name}: something to get right");
    }
}

/// The composite and the filter take a G-buffer and a visibility map that a user may
/// have built by hand (their fields are public): a short buffer, an empty image or a
/// camera of another size is an error, not a panic or a wrong image.
#[test]
fn composite_and_denoise_refuse_what_does_not_fit() {
    use ssro_core::ssro::{DenoiseParams, VisibilityMap};
    use ssro_core::{EnvMap, GBuffer};
    use ssro_cpu::{composite, denoise};
    let cam = camera(Vec3::new(0.0, 1.0, 5.0), Vec3::ZERO, 8, 8, 45.0);
    let env = EnvMap::from_fn(8, 4, |_| Vec3::ONE).unwrap();
    let sh = env.irradiance_sh9();
    let shade = |g: &GBuffer, v: &VisibilityMap, cam: &Camera| {
        composite(g, v, &[], cam, &env, &sh, Vec3::ZERO)
    };
    let params = DenoiseParams::default();
    let g = GBuffer::empty(8, 8).unwrap();
    let vis = VisibilityMap {
        width: 8,
        height: 8,
        data: vec![Visibility::NoSurface.code(); 64],
    };
    // What fits is taken: the checks below refuse only what does not.
    assert_eq!(shade(&g, &vis, &cam).unwrap().len(), 64);
    assert_eq!(denoise(&g, &vis, &params).unwrap().len(), 64);
    let short_vis = VisibilityMap {
        data: vec![Visibility::NoSurface.code(); 10],
        ..vis.clone()
    };
    let mut short_g = g.clone();
    short_g.material.truncate(3);
    let none = GBuffer {
        width: 0,
        height: 0,
        depth: vec![],
        normal: vec![],
        material: vec![],
        depth2: None,
    };
    let cases = [
        ("a short visibility map", &g, &short_vis),
        ("a short material buffer", &short_g, &vis),
        ("a 0x0 image", &none, &VisibilityMap::default()),
    ];
    for (what, g, v) in cases {
        assert!(shade(g, v, &cam).is_err(), "composite took {what}");
        assert!(denoise(g, v, &params).is_err(), "denoise took {what}");
    }
    let other = camera(Vec3::new(0.0, 1.0, 5.0), Vec3::ZERO, 9, 8, 45.0);
    assert!(matches!(
        shade(&g, &vis, &other),
        Err(ssro_core::Error::SizeMismatch(_))
    ));
    // An environment map of no texels, built by hand (every pixel here shows the sky).
    let empty = EnvMap {
        width: 0,
        height: 0,
        texels: vec![],
    };
    assert!(composite(&g, &vis, &[], &cam, &empty, &sh, Vec3::ZERO).is_err());
}

/// A step wider than the image is valid (finite and positive), and a march of it reads
/// its first sample alone: the pass gives the core's answer, with no overflow in the
/// size of its empty-space tiles (a panic in a debug build before).
#[test]
fn a_step_wider_than_the_image_marches_without_overflow() {
    let b = builtin::scene("knot").unwrap();
    let cam = b.scene.default_camera(32, 24).unwrap();
    let bvh = SceneBvh::build(&b.scene).unwrap();
    let g = render_gbuffer(&bvh, &cam, None).unwrap();
    for step_px in [1e9, f32::MAX] {
        let params = SsroParams {
            step_px,
            ..Default::default()
        };
        let c = SsroConstants::new(&params, &cam.projection()).unwrap();
        let v = ssro_pass(&g, &c).unwrap();
        for y in 0..g.height {
            for x in 0..g.width {
                let i = (y * g.width + x) as usize;
                let want = ssro_core::ssro::visibility(x, y, &g.depth, g.normal[i], &c);
                assert_eq!(v.data[i], want.code(), "step {step_px}, pixel ({x}, {y})");
            }
        }
    }
}

/// Positions far out (finite, but whose squares pass `f32::MAX`) are the scene's error,
/// where obvhs's build panicked (at 3e19 and 1e30); at the largest taken, 1e18, the
/// scene builds, renders and traces.
#[test]
fn positions_beyond_the_largest_coordinate_are_an_error_not_a_panic() {
    let scene_reaching = |big: f32| {
        let mut far = wall(-2.0, -1.0, 1.0, 1.0, 0);
        far.positions[2] = Vec3::new(big, big, -big);
        Scene {
            meshes: vec![far, wall(-4.0, -2.0, 2.0, 2.0, 0)],
            materials: vec![material(false)],
            ..Default::default()
        }
    };
    let cam = camera(
        Vec3::new(0.0, 0.5, 3.0),
        Vec3::new(0.0, 0.5, 0.0),
        16,
        16,
        45.0,
    );
    let bvh = SceneBvh::build(&scene_reaching(ssro_core::scene::MAX_COORDINATE)).unwrap();
    let g = render_gbuffer(&bvh, &cam, None).unwrap();
    reference_visibility(&bvh, &g, &cam, 10.0, ssro_cpu::Progress::None).unwrap();
    for big in [3e19, 1e30, f32::MAX] {
        let r = std::panic::catch_unwind(|| SceneBvh::build(&scene_reaching(big)).map(drop));
        match r {
            Ok(Err(e)) => assert!(e.to_string().contains("beyond"), "{big}: {e}"),
            Ok(Ok(())) => panic!("{big}: built"),
            Err(_) => panic!("{big}: the build panicked"),
        }
    }
}
