//! What the subcommands share: scene and environment flags, loading by name or path,
//! progress bars, and files written whole or not at all.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;
use glam::Vec3;
use indicatif::{ProgressBar, ProgressStyle};

use ssro_core::{builtin, Camera, EnvMap, Scene, SsroParams};

/// Scene, environment, camera and SSRO flags shared by every subcommand that renders.
#[derive(Args, Clone, Debug)]
pub struct SceneArgs {
    /// `builtin:nave|knot|boxes` or a glTF 2.0 file (.glb/.gltf).
    #[arg(long, default_value = "builtin:nave")]
    pub scene: String,
    /// `builtin:sky` or an equirectangular image (.hdr, .exr, .png, .jpg).
    #[arg(long, default_value = "builtin:sky")]
    pub env: String,
    /// Image width in pixels.
    #[arg(long, default_value_t = 1280)]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 1024)]
    pub height: u32,
    /// Eye position `x,y,z` (default: the scene's camera, or a framing of its bounds).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub eye: Option<Vec3>,
    /// Look-at target `x,y,z`.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    pub target: Option<Vec3>,
    /// Vertical field of view in degrees.
    #[arg(long)]
    pub fov: Option<f32>,
    /// Sample step in pixels (the paper: 12 for the dragon, 4 for the cathedral).
    #[arg(long, default_value_t = SsroParams::default().step_px)]
    pub step: f32,
    /// Maximum samples per pixel.
    #[arg(long, default_value_t = SsroParams::default().max_samples)]
    pub max_samples: u32,
    /// World-space occlusion radius (default: the built-in scene's, else infinite).
    #[arg(long)]
    pub radius: Option<f32>,
    /// Angular bias in degrees against self-occlusion.
    #[arg(long, default_value_t = SsroParams::default().bias_deg)]
    pub bias: f32,
    /// Hash the start offset per pixel (the paper's Monte Carlo flavour).
    #[arg(long)]
    pub jitter: bool,
    /// Seed of the jitter hash.
    #[arg(long, default_value_t = 0)]
    pub seed: u32,
    /// Thickness of every depth sample in world units (default: infinite, the paper's).
    #[arg(long)]
    pub thickness: Option<f32>,
    /// Part of the thickness proportional to depth (e.g. 0.1: a tenth of the depth).
    #[arg(long, default_value_t = 0.0)]
    pub thickness_per_depth: f32,
    /// What a ray that leaves the image means: visible (the paper), fade or clamp.
    #[arg(long, value_enum, default_value = "visible")]
    pub edge: EdgeArg,
    /// Use a second depth layer (the next surface behind the first) as the back of every
    /// depth sample.
    #[arg(long)]
    pub second_layer: bool,
    /// Add a large mirror floor under the scene's bounds (for models without one).
    #[arg(long)]
    pub floor: bool,
    /// Override the metallic factor of every material loaded from the scene file
    /// (the shared models are dielectric; 1 makes them mirrors, as in the paper).
    #[arg(long)]
    pub metallic: Option<f32>,
    /// Exposure applied before tone mapping `color.png`.
    #[arg(long, default_value_t = 1.0)]
    pub exposure: f32,
}

/// `--edge` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum EdgeArg {
    /// Visible, as in the paper.
    Visible,
    /// Occluded when leaving the image with over half the radius ahead.
    Fade,
    /// The border's depth continues beyond the image.
    Clamp,
}

fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Vec<&str> = s.split(',').collect();
    if parts.len() != 3 {
        return Err(format!("expected x,y,z, got `{s}`"));
    }
    let mut v = [0.0f32; 3];
    for (o, p) in v.iter_mut().zip(parts) {
        *o = p
            .trim()
            .parse()
            .map_err(|_| format!("`{p}` is not a number in `{s}`"))?;
        if !o.is_finite() {
            return Err(format!("`{p}` is not finite"));
        }
    }
    Ok(Vec3::from_array(v))
}

/// A scene ready to render, with where it came from.
pub struct Loaded {
    pub scene: Scene,
    pub env: EnvMap,
    pub camera: Camera,
    pub params: SsroParams,
    pub exposure: f32,
}

impl SceneArgs {
    /// Loads scene and environment, builds camera and parameters, and validates all of
    /// it before any work starts (so bad input leaves no files behind).
    pub fn load(&self) -> Result<Loaded> {
        let (mut scene, builtin_radius) = match self.scene.strip_prefix("builtin:") {
            Some(name) => {
                let b = builtin::scene(name)?;
                (b.scene, Some(b.radius))
            }
            None => (
                Scene::load_gltf(Path::new(&self.scene))
                    .with_context(|| format!("loading scene {}", self.scene))?,
                None,
            ),
        };
        if let Some(m) = self.metallic {
            if !(0.0..=1.0).contains(&m) {
                bail!("invalid parameter `metallic`: {m} is outside [0, 1]");
            }
            for mat in &mut scene.materials {
                mat.metallic = m;
            }
        }
        if self.floor {
            scene.add_floor()?;
        }
        let env = match self.env.strip_prefix("builtin:") {
            Some(name) => builtin::environment(name)?,
            None => EnvMap::load(Path::new(&self.env))
                .with_context(|| format!("loading environment {}", self.env))?,
        };
        let mut camera = scene.default_camera(self.width, self.height)?;
        if let Some(fov) = self.fov {
            camera.fov_y_deg = fov;
        }
        if let Some(eye) = self.eye {
            camera.eye = eye;
        }
        if let Some(target) = self.target {
            camera.target = target;
        }
        if self.eye.is_some() || self.target.is_some() {
            // Clip planes from the bounds as seen from the new eye.
            let (lo, hi) = scene.bounds().expect("validated non-empty");
            let far = (camera.eye - (lo + hi) * 0.5).length() + (hi - lo).length();
            camera.far = far;
            camera.near = (far * 1e-5).max(1e-4);
            camera.up = Vec3::Y;
        }
        camera.validate()?;
        let params = SsroParams {
            step_px: self.step,
            max_samples: self.max_samples,
            radius: self.radius.or(builtin_radius).unwrap_or(f32::INFINITY),
            bias_deg: self.bias,
            jitter: self.jitter,
            seed: self.seed,
            thickness: match self.thickness {
                Some(t) => t,
                None if self.thickness_per_depth > 0.0 => 0.0,
                None => f32::INFINITY,
            },
            thickness_per_depth: self.thickness_per_depth,
            second_layer: self.second_layer,
            edge: match self.edge {
                EdgeArg::Visible => ssro_core::EdgePolicy::Visible,
                EdgeArg::Fade => ssro_core::EdgePolicy::Fade,
                EdgeArg::Clamp => ssro_core::EdgePolicy::Clamp,
            },
            ..SsroParams::default()
        };
        params.validate()?;
        if !(self.exposure.is_finite() && self.exposure > 0.0) {
            bail!(
                "invalid parameter `exposure`: {} must be > 0",
                self.exposure
            );
        }
        Ok(Loaded {
            scene,
            env,
            camera,
            params,
            exposure: self.exposure,
        })
    }
}

/// A progress bar over `len` rows for one stage.
pub fn bar(len: u64, stage: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    pb.set_style(
        ProgressStyle::with_template("{prefix:>12} [{bar:40}] {pos}/{len} rows {elapsed_precise}")
            .expect("static template")
            .progress_chars("=> "),
    );
    pb.set_prefix(stage.to_owned());
    pb
}

/// Runs a stage, returning its result and wall time in milliseconds.
pub fn timed<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let t = Instant::now();
    let r = f();
    (r, t.elapsed().as_secs_f64() * 1e3)
}

/// Writes files whole or not at all (`ssro_core::files::write_whole`): each is written
/// to a hidden temporary name in the same directory, flushed, and renamed into place
/// only once complete.
pub struct OutDir {
    dir: PathBuf,
}

impl OutDir {
    pub fn create(dir: &Path) -> Result<Self> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        Ok(OutDir {
            dir: dir.to_owned(),
        })
    }

    /// Calls `write` with a temporary path, then renames it to `name` (which may name a
    /// subdirectory).
    pub fn write(&self, name: &str, write: impl FnOnce(&Path) -> Result<()>) -> Result<PathBuf> {
        let final_path = self.dir.join(name);
        let parent = final_path.parent().unwrap_or(&self.dir).to_owned();
        std::fs::create_dir_all(&parent)
            .with_context(|| format!("creating {}", parent.display()))?;
        let named = || format!("writing {}", final_path.display());
        ssro_core::files::write_whole(
            &final_path,
            |tmp| write(tmp).with_context(named),
            |e| anyhow::Error::new(e).context(named()),
        )?;
        Ok(final_path)
    }

    /// Removes `name` where an earlier run left it and this one will not write it (or
    /// writes it last, as the mark of a finished run), so that the directory never
    /// shows another run's file as this one's.
    pub fn remove_stale(&self, name: &str) -> Result<()> {
        let path = self.dir.join(name);
        match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => {
                Err(e).with_context(|| format!("removing {}", path.display()))
            }
            _ => Ok(()),
        }
    }

    pub fn png_rgb(&self, name: &str, w: u32, h: u32, rgb: Vec<u8>) -> Result<PathBuf> {
        self.write(name, |p| {
            image::RgbImage::from_raw(w, h, rgb)
                .context("image buffer size")?
                .save_with_format(p, image::ImageFormat::Png)
                .with_context(|| format!("writing {name}"))
        })
    }

    pub fn png_gray(&self, name: &str, w: u32, h: u32, grey: Vec<u8>) -> Result<PathBuf> {
        self.write(name, |p| {
            image::GrayImage::from_raw(w, h, grey)
                .context("image buffer size")?
                .save_with_format(p, image::ImageFormat::Png)
                .with_context(|| format!("writing {name}"))
        })
    }

    pub fn json(&self, name: &str, value: &serde_json::Value) -> Result<PathBuf> {
        self.write(name, |p| {
            std::fs::write(p, serde_json::to_string_pretty(value)? + "\n")
                .with_context(|| format!("writing {name}"))
        })
    }
}
