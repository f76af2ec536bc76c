//! The scenes the suite checks: built-in always; the shared test data when
//! `../shared/testdata` (or `$SSRO_TESTDATA`) exists.

use std::path::Path;

use anyhow::{Context, Result};
use glam::Vec3;
use ssro_core::{builtin, Camera, EnvMap, Scene, SsroParams};

/// One scene, camera and parameter set.
#[derive(Clone, Debug)]
pub struct Case {
    /// Stable name, used for files and the baseline.
    pub name: &'static str,
    /// `builtin:NAME` or a file name inside the shared test data folder.
    pub scene: &'static str,
    /// Add a mirror floor under the bounds.
    pub floor: bool,
    /// `(eye, target, fov)`, or the scene's own camera.
    pub view: Option<([f32; 3], [f32; 3], f32)>,
    /// Occlusion radius.
    pub radius: f32,
    /// Sample step in pixels.
    pub step: f32,
    /// Override of the file's metallic factor (the shared models are dielectric).
    pub metallic: Option<f32>,
}

/// Image size the suite renders at: large enough for the paper's steps to mean what they
/// mean at 1280x1024, small enough for CI on two cores and lavapipe.
pub const WIDTH: u32 = 640;
/// See [`WIDTH`].
pub const HEIGHT: u32 = 512;

const BUILTIN: [Case; 3] = [
    Case {
        name: "nave",
        scene: "builtin:nave",
        floor: false,
        view: None,
        radius: 6.0,
        step: 4.0,
        metallic: None,
    },
    Case {
        name: "knot",
        scene: "builtin:knot",
        floor: false,
        view: None,
        radius: 4.0,
        step: 4.0,
        metallic: None,
    },
    Case {
        name: "boxes",
        scene: "builtin:boxes",
        floor: false,
        view: None,
        radius: f32::INFINITY,
        step: 4.0,
        metallic: None,
    },
];

const SHARED: [Case; 4] = [
    Case {
        name: "dragon",
        scene: "dragon.glb",
        floor: true,
        view: Some(([12.0, 9.0, 13.0], [0.0, 4.5, 0.0], 45.0)),
        radius: 4.0,
        step: 12.0,
        metallic: Some(1.0),
    },
    Case {
        name: "cathedral-nave",
        scene: "cathedral.glb",
        floor: false,
        view: Some(([-17.0, -12.5, 0.0], [10.0, -9.0, 0.0], 60.0)),
        radius: 8.0,
        step: 4.0,
        metallic: Some(1.0),
    },
    Case {
        name: "cathedral-rose",
        scene: "cathedral.glb",
        floor: false,
        view: Some(([15.0, -12.0, 0.0], [-19.0, -5.0, 0.0], 60.0)),
        radius: 8.0,
        step: 4.0,
        metallic: Some(1.0),
    },
    Case {
        name: "bunny",
        scene: "bunny.glb",
        floor: true,
        view: Some(([0.17, 0.18, 0.17], [-0.017, 0.105, 0.0], 45.0)),
        radius: 0.05,
        step: 4.0,
        metallic: Some(1.0),
    },
];

/// Every case that can run here: the built-in ones, plus the shared ones when the shared
/// test data exists (a message says when it does not).
pub fn cases() -> Vec<Case> {
    let mut v = BUILTIN.to_vec();
    if ssro_core::shared_testdata_dir().is_some() {
        v.extend(SHARED.iter().cloned());
    } else {
        eprintln!("note: shared test data not found (set SSRO_TESTDATA): built-in cases only");
    }
    v
}

/// Looks a case up by name.
pub fn case(name: &str) -> Option<Case> {
    BUILTIN
        .iter()
        .chain(SHARED.iter())
        .find(|c| c.name == name)
        .cloned()
}

/// A case made ready: scene, environment, camera, parameters.
pub struct Prepared {
    /// The scene.
    pub scene: Scene,
    /// The environment map.
    pub env: EnvMap,
    /// The camera at [`WIDTH`] x [`HEIGHT`].
    pub camera: Camera,
    /// SSRO parameters.
    pub params: SsroParams,
}

impl Case {
    /// Loads the scene and the environment and builds camera and parameters.
    pub fn prepare(&self, width: u32, height: u32) -> Result<Prepared> {
        let (mut scene, env) = match self.scene.strip_prefix("builtin:") {
            Some(name) => (builtin::scene(name)?.scene, builtin::environment("sky")?),
            None => {
                let dir = ssro_core::shared_testdata_dir().context("shared test data not found")?;
                let scene = Scene::load_gltf(&dir.join(self.scene))?;
                (
                    scene,
                    EnvMap::load(&dir.join(Path::new("venice_sunset_1k.hdr")))?,
                )
            }
        };
        if let Some(m) = self.metallic {
            scene.materials.iter_mut().for_each(|mat| mat.metallic = m);
        }
        if self.floor {
            scene.add_floor()?;
        }
        let mut camera = scene.default_camera(width, height)?;
        if let Some((eye, target, fov)) = self.view {
            let (lo, hi) = scene.bounds().context("empty scene")?;
            camera.eye = Vec3::from_array(eye);
            camera.target = Vec3::from_array(target);
            camera.fov_y_deg = fov;
            camera.up = Vec3::Y;
            camera.far = (camera.eye - (lo + hi) * 0.5).length() + (hi - lo).length();
            camera.near = (camera.far * 1e-5).max(1e-4);
        }
        camera.validate()?;
        let params = SsroParams {
            radius: self.radius,
            step_px: self.step,
            ..SsroParams::default()
        };
        params.validate()?;
        Ok(Prepared {
            scene,
            env,
            camera,
            params,
        })
    }
}
