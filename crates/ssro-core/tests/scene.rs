//! Scenes, files and validation: glTF loading of the shared test data, corrupted files,
//! built-in content, parameter and G-buffer checks, the OpenEXR round trip.

use std::path::{Path, PathBuf};

use glam::Vec3;
use ssro_core::{builtin, shared_testdata_dir, Camera, EnvMap, Error, GBuffer, Scene, SsroParams};

fn testdata(name: &str) -> Option<PathBuf> {
    match shared_testdata_dir() {
        Some(d) => Some(d.join(name)),
        None => {
            eprintln!(
                "SKIPPED: shared test data not found (set SSRO_TESTDATA); {name} not checked"
            );
            None
        }
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("ssro-core-tests");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

/// Triangle counts and bounds from `shared/testdata/SOURCES.md`.
#[test]
fn shared_gltf_files_load_with_their_documented_counts_and_bounds() {
    let cases = [
        (
            "dragon.glb",
            100_000,
            [-7.047, 0.000, -3.151],
            [7.047, 9.940, 3.151],
            false,
        ),
        (
            "bunny.glb",
            69_451,
            [-0.0947, 0.0330, -0.0619],
            [0.0610, 0.1873, 0.0588],
            true,
        ),
        (
            "cathedral.glb",
            73_553,
            [-20.141, -15.312, -8.497],
            [20.141, 15.300, 8.497],
            true,
        ),
    ];
    for (file, tris, lo, hi, double_sided) in cases {
        let Some(path) = testdata(file) else { return };
        let scene = Scene::load_gltf(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(scene.triangle_count(), tris, "{file}");
        let (blo, bhi) = scene.bounds().unwrap();
        let tol = 2e-3 * (bhi - blo).max_element();
        assert!(
            (blo - Vec3::from_array(lo)).abs().max_element() < tol,
            "{file}: min {blo}"
        );
        assert!(
            (bhi - Vec3::from_array(hi)).abs().max_element() < tol,
            "{file}: max {bhi}"
        );
        let m = &scene.materials[scene.meshes[0].material as usize];
        assert_eq!(m.double_sided, double_sided, "{file}");
        for mesh in &scene.meshes {
            assert_eq!(mesh.normals.len(), mesh.positions.len());
            assert!(mesh.normals.iter().all(|n| (n.length() - 1.0).abs() < 1e-3));
        }
    }
}

#[test]
fn truncated_or_corrupted_gltf_is_an_error_not_a_panic() {
    let Some(path) = testdata("bunny.glb") else {
        return;
    };
    let bytes = std::fs::read(&path).unwrap();
    let mut cases: Vec<(String, Vec<u8>)> = vec![
        ("empty".into(), vec![]),
        ("header only".into(), bytes[..12].to_vec()),
        ("json chunk cut".into(), bytes[..200].to_vec()),
        ("half".into(), bytes[..bytes.len() / 2].to_vec()),
        (
            "last byte missing".into(),
            bytes[..bytes.len() - 1].to_vec(),
        ),
        ("not gltf".into(), b"hello, I am not a model".to_vec()),
    ];
    // Flip bytes across the JSON chunk: any change must be an error or a valid scene.
    for k in 0..40 {
        let mut b = bytes.clone();
        let at = 20 + k * 37 % 1500;
        b[at] ^= 0x5a;
        cases.push((format!("byte {at} flipped"), b));
    }
    let mut errors = 0;
    for (what, data) in cases {
        let p = scratch(&format!("broken-{}.glb", what.replace(' ', "_")));
        std::fs::write(&p, &data).unwrap();
        let r = std::panic::catch_unwind(|| Scene::load_gltf(&p));
        match r {
            Err(_) => panic!("{what}: loading panicked"),
            Ok(Err(e)) => {
                errors += 1;
                assert!(
                    e.to_string().contains("broken-"),
                    "{what}: error names the file: {e}"
                );
            }
            Ok(Ok(s)) => assert!(s.validate().is_ok(), "{what}: loaded an invalid scene"),
        }
    }
    assert!(errors >= 6, "every truncation is an error ({errors})");
}

#[test]
fn a_missing_file_is_an_io_error() {
    let e = Scene::load_gltf(Path::new("/nonexistent/model.glb")).unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e}");
    let e = EnvMap::load(Path::new("/nonexistent/sky.hdr")).unwrap_err();
    assert!(matches!(e, Error::Io { .. }), "{e}");
}

/// A minimal `.gltf` with an external buffer, no normals and a node transform.
#[test]
fn gltf_without_normals_gets_computed_normals_and_node_transforms() {
    let positions: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
    let bin: Vec<u8> = bytemuck_cast(&positions);
    std::fs::write(scratch("tri.bin"), &bin).unwrap();
    let json = r#"{
      "asset": {"version": "2.0"},
      "scene": 0,
      "scenes": [{"nodes": [0]}],
      "nodes": [{"children": [1], "translation": [0, 0, -2]}, {"mesh": 0, "scale": [2, 2, 2]}],
      "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
      "buffers": [{"uri": "tri.bin", "byteLength": 36}],
      "bufferViews": [{"buffer": 0, "byteLength": 36}],
      "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                     "min": [0, 0, 0], "max": [1, 1, 0]}]
    }"#;
    let path = scratch("tri.gltf");
    std::fs::write(&path, json).unwrap();
    let scene = Scene::load_gltf(&path).unwrap();
    assert_eq!(scene.triangle_count(), 1);
    let m = &scene.meshes[0];
    assert_eq!(m.positions[1], Vec3::new(2.0, 0.0, -2.0));
    assert!(
        (m.normals[0] - Vec3::Z).length() < 1e-6,
        "computed normal {}",
        m.normals[0]
    );
    // No material: glTF's default.
    assert_eq!(scene.materials[m.material as usize].metallic, 1.0);
}

/// A `.gltf` whose JSON parses but lies about its data (an index type that is no index
/// type, a stride shorter than an element, a buffer name that is not UTF-8, an empty
/// accessor): an error naming the file, where the reader would panic.
#[test]
fn gltf_json_that_lies_about_its_data_is_an_error_not_a_panic() {
    // A triangle: positions, normals (36 bytes each), three u16 indices (6 bytes, and 2
    // of padding).
    let mut bin = bytemuck_cast(&[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]);
    bin.extend(bytemuck_cast(&[[0.0, 0.0, 1.0]; 3]));
    bin.extend([0u8, 0, 1, 0, 2, 0, 0, 0]);
    std::fs::write(scratch("lies.bin"), &bin).unwrap();
    let template = r#"{
      "asset": {"version": "2.0"},
      "scenes": [{"nodes": [0]}],
      "nodes": [{"mesh": 0}],
      "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "NORMAL": 1}, "indices": 2}]}],
      "buffers": [{"uri": "URI", "byteLength": 80}],
      "bufferViews": [{"buffer": 0, "byteLength": 36, "byteStride": PSTRIDE},
                      {"buffer": 0, "byteOffset": 36, "byteLength": 36, "byteStride": NSTRIDE},
                      {"buffer": 0, "byteOffset": 72, "byteLength": 8}],
      "accessors": [{"bufferView": 0, "componentType": 5126, "count": PCOUNT, "type": "VEC3",
                     "min": [0, 0, 0], "max": [1, 1, 0]},
                    {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3"},
                    {"bufferView": 2, "componentType": ITYPE, "count": 3, "type": "SCALAR"}]
    }"#;
    let file = |subs: &[(&str, &str)]| {
        let defaults = [
            ("URI", "lies.bin"),
            ("PSTRIDE", "12"),
            ("NSTRIDE", "12"),
            ("PCOUNT", "3"),
            ("ITYPE", "5123"),
        ];
        let mut json = template.to_owned();
        for (key, default) in defaults {
            let value = subs
                .iter()
                .find(|(k, _)| *k == key)
                .map_or(default, |s| s.1);
            json = json.replace(key, value);
        }
        json
    };
    let load = |what: &str, json: &str| {
        let path = scratch(&format!("lies-{}.gltf", what.replace(' ', "_")));
        std::fs::write(&path, json).unwrap();
        std::panic::catch_unwind(|| Scene::load_gltf(&path))
            .unwrap_or_else(|_| panic!("{what}: loading panicked"))
    };
    // As written, the file loads: each case below fails for its one change.
    assert_eq!(load("as written", &file(&[])).unwrap().triangle_count(), 1);
    // Each: what it is, its one change to the template, what its error must say.
    type Case<'a> = (&'a str, &'a [(&'a str, &'a str)], &'a str);
    let cases: [Case; 6] = [
        ("float indices", &[("ITYPE", "5126")], "unsigned scalars"),
        (
            "signed byte indices",
            &[("ITYPE", "5120")],
            "unsigned scalars",
        ),
        (
            "a position stride of 4",
            &[("PSTRIDE", "4")],
            "a stride of 4",
        ),
        ("a normal stride of 8", &[("NSTRIDE", "8")], "a stride of 8"),
        ("a buffer name not UTF-8", &[("URI", "%FF.bin")], "UTF-8"),
        ("no positions", &[("PCOUNT", "0")], "no elements"),
    ];
    for (what, subs, says) in cases {
        match load(what, &file(subs)) {
            Err(e @ Error::Gltf { .. }) => {
                let e = e.to_string();
                assert!(e.contains("lies-") && e.contains(says), "{what}: {e}")
            }
            r => panic!("{what}: {:?}", r.map(|s| s.triangle_count())),
        }
    }
}

fn bytemuck_cast(p: &[[f32; 3]]) -> Vec<u8> {
    p.iter().flatten().flat_map(|f| f.to_le_bytes()).collect()
}

#[test]
fn builtin_scenes_are_valid_and_consistently_wound() {
    for name in builtin::SCENES {
        let b = builtin::scene(name).unwrap();
        b.scene.validate().unwrap();
        assert!(b.scene.camera.is_some(), "{name} has a camera");
        let cam = b.scene.default_camera(64, 48).unwrap();
        cam.validate().unwrap();
        for mesh in &b.scene.meshes {
            for t in mesh.indices.chunks_exact(3) {
                let [a, bb, c] = [t[0], t[1], t[2]].map(|i| i as usize);
                let geo = (mesh.positions[bb] - mesh.positions[a])
                    .cross(mesh.positions[c] - mesh.positions[a]);
                assert!(
                    geo.length() > 0.0,
                    "{name}/{}: degenerate triangle",
                    mesh.name
                );
                let vn = mesh.normals[a] + mesh.normals[bb] + mesh.normals[c];
                assert!(
                    geo.dot(vn) > 0.0,
                    "{name}/{}: winding disagrees with normals",
                    mesh.name
                );
            }
        }
    }
    let nave = builtin::scene("nave").unwrap().scene;
    assert!(nave.meshes.iter().any(|m| m.name == "thin column"));
    assert!(matches!(
        builtin::scene("nope"),
        Err(Error::UnknownBuiltin { .. })
    ));
}

#[test]
fn the_procedural_sky_has_a_sun_a_sky_and_a_ground() {
    let sky = builtin::environment("sky").unwrap();
    let up = sky.sample(Vec3::Y);
    let down = sky.sample(-Vec3::Y);
    assert!(up.z > up.x, "zenith is blue: {up}");
    assert!(down.max_element() < up.max_element() + 1.0 && down.min_element() > 0.05);
    let sun = Vec3::new(-0.45, 0.55, -0.70).normalize();
    assert!(sky.sample(sun).x > 10.0 * up.x, "the sun is bright");
    // A uniform environment gives exactly its radiance as irradiance (SH normalization).
    let grey = EnvMap::from_fn(64, 32, |_| Vec3::splat(0.5)).unwrap();
    let e = grey
        .irradiance_sh9()
        .irradiance(Vec3::new(0.3, 0.8, -0.2).normalize());
    assert!((e - Vec3::splat(0.5)).abs().max_element() < 5e-3, "{e}");
    // Light only from above: an up-facing normal receives it, a down-facing one nothing.
    let top = EnvMap::from_fn(128, 64, |d| Vec3::splat(if d.y > 0.0 { 1.0 } else { 0.0 })).unwrap();
    let sh = top.irradiance_sh9();
    assert!((sh.irradiance(Vec3::Y).x - 1.0).abs() < 0.1);
    assert!(sh.irradiance(-Vec3::Y).x < 0.1);
}

#[test]
fn the_environment_lookup_round_trips_directions() {
    use ssro_core::envmap::{env_dir, env_uv};
    for d in [
        Vec3::X,
        -Vec3::X,
        Vec3::Z,
        -Vec3::Z,
        Vec3::new(0.3, 0.5, -0.8).normalize(),
    ] {
        let back = env_dir(env_uv(d));
        assert!((back - d).length() < 1e-5, "{d} -> {back}");
    }
    assert!((env_uv(-Vec3::Z) - glam::Vec2::new(0.5, 0.5)).length() < 1e-6);
}

#[test]
fn shared_hdr_maps_load() {
    for file in ["venice_sunset_1k.hdr", "pedestrian_overpass_1k.hdr"] {
        let Some(path) = testdata(file) else { return };
        let env = EnvMap::load(&path).unwrap();
        assert_eq!((env.width, env.height), (1024, 512));
        let peak = env
            .texels
            .iter()
            .map(|t| t.max_element())
            .fold(0.0, f32::max);
        assert!(peak > 30.0, "{file}: HDR range kept, peak {peak}");
    }
}

#[test]
fn bad_parameters_are_rejected_not_clamped() {
    let ok = SsroParams::default();
    ok.validate().unwrap();
    let bad = [
        SsroParams { step_px: 0.0, ..ok },
        SsroParams {
            step_px: -1.0,
            ..ok
        },
        SsroParams {
            step_px: f32::NAN,
            ..ok
        },
        SsroParams {
            step_px: f32::INFINITY,
            ..ok
        },
        SsroParams {
            max_samples: 0,
            ..ok
        },
        SsroParams { radius: 0.0, ..ok },
        SsroParams {
            radius: f32::NAN,
            ..ok
        },
        SsroParams {
            bias_deg: -1.0,
            ..ok
        },
        SsroParams {
            bias_deg: 90.0,
            ..ok
        },
        SsroParams {
            dark: [f32::NAN, 0.0, 0.0],
            ..ok
        },
    ];
    for p in bad {
        assert!(
            matches!(p.validate(), Err(Error::InvalidParameter { .. })),
            "{p:?}"
        );
    }
    let cam = Camera::default();
    cam.validate().unwrap();
    for c in [
        Camera { width: 0, ..cam },
        Camera { height: 0, ..cam },
        Camera {
            width: 100_000,
            ..cam
        },
        Camera {
            fov_y_deg: 0.0,
            ..cam
        },
        Camera {
            fov_y_deg: 180.0,
            ..cam
        },
        Camera {
            target: cam.eye,
            ..cam
        },
        Camera {
            eye: Vec3::NAN,
            ..cam
        },
        Camera {
            up: Vec3::new(0.0, -1.0, -5.0),
            ..cam
        },
        Camera { near: 0.0, ..cam },
    ] {
        assert!(c.validate().is_err(), "{c:?}");
    }
}

#[test]
fn gbuffer_validation_rejects_nans_and_size_mismatches() {
    let mut g = GBuffer::empty(4, 4).unwrap();
    g.validate().unwrap();
    g.depth[3] = 2.0;
    assert!(g.validate().is_err(), "surface without a normal");
    g.normal[3] = Vec3::Z;
    g.validate().unwrap();
    g.normal[3] = Vec3::NAN;
    assert!(g.validate().is_err());
    g.normal[3] = Vec3::Z;
    g.depth[5] = f32::NAN;
    assert!(g.validate().is_err());
    g.depth[5] = 0.0;
    g.depth.pop();
    assert!(matches!(g.validate(), Err(Error::SizeMismatch(_))));
    // Written out, such a G-buffer is the same error, and no file.
    let path = scratch("short-depth.exr");
    let _ = std::fs::remove_file(&path);
    let short_normals = GBuffer {
        normal: vec![Vec3::Z; 3],
        ..GBuffer::empty(4, 4).unwrap()
    };
    assert!(matches!(
        g.write_depth_exr(&path),
        Err(Error::SizeMismatch(_))
    ));
    assert!(matches!(
        short_normals.write_normal_exr(&path),
        Err(Error::SizeMismatch(_))
    ));
    assert!(!path.exists());
    // An environment map filled by hand is checked as one made by `from_texels`.
    let env = EnvMap::from_fn(8, 4, |_| Vec3::ONE).unwrap();
    env.validate().unwrap();
    for bad in [
        EnvMap {
            width: 0,
            height: 0,
            texels: vec![],
        },
        EnvMap {
            texels: vec![Vec3::ONE; 31],
            ..env.clone()
        },
        EnvMap {
            texels: vec![Vec3::NAN; 32],
            ..env.clone()
        },
    ] {
        assert!(bad.validate().is_err(), "{}x{}", bad.width, bad.height);
    }
    assert!(GBuffer::empty(0, 4).is_err());
    assert!(GBuffer::empty(4, 1 << 20).is_err());
}

#[test]
fn gbuffer_round_trips_through_openexr_exactly() {
    let mut g = GBuffer::empty(7, 5).unwrap();
    for i in [0usize, 3, 11, 34] {
        g.depth[i] = 1.0 / 3.0 + i as f32 * 1.37;
        g.normal[i] = Vec3::new(0.1 * i as f32, 0.7, 0.2).normalize();
        g.material[i] = 0;
    }
    let (d, n) = (scratch("g-depth.exr"), scratch("g-normal.exr"));
    g.write_depth_exr(&d).unwrap();
    g.write_normal_exr(&n).unwrap();
    let back = GBuffer::read_exr(&d, &n).unwrap();
    assert_eq!(back.depth, g.depth, "bit-exact depth");
    for i in 0..g.len() {
        if g.has_surface(i) {
            assert_eq!(back.normal[i], g.normal[i]);
        }
    }
}

/// `files::write_whole`: a write that fails, even after writing part of the file, leaves
/// the old file as it was and no temporary one; one that succeeds replaces it.
#[test]
fn files_are_written_whole_or_not_at_all() {
    use ssro_core::files::{partial_path, write_whole};
    let path = scratch("whole.txt");
    std::fs::write(&path, "old").unwrap();
    let r: Result<(), std::io::Error> = write_whole(
        &path,
        |tmp| {
            std::fs::write(tmp, "half of the ne")?;
            Err(std::io::Error::other("the disk is full"))
        },
        |e| e,
    );
    assert!(r.is_err());
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "old");
    assert!(!partial_path(&path).exists(), "the temporary file is left");
    write_whole(&path, |tmp| std::fs::write(tmp, "new"), |e| e).unwrap();
    assert_eq!(std::fs::read_to_string(&path).unwrap(), "new");
    assert!(!partial_path(&path).exists());
    // A write that makes no file is an error, not a missing file under the name.
    let none = scratch("never.txt");
    let _ = std::fs::remove_file(&none);
    assert!(write_whole(&none, |_| Ok(()), |e| e).is_err());
    assert!(!none.exists());
}
