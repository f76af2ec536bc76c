//! Equirectangular environment maps: loading, lookup by world direction, and the
//! 9 spherical-harmonic coefficients of their diffuse irradiance.
//!
//! Mapping (world space, +Y up): a direction `d` maps to
//! `u = 0.5 + atan2(d.x, -d.z) / 2pi`, `v = acos(d.y) / pi`, so the image centre
//! looks down -Z and the top row is the zenith.

use std::f32::consts::PI;
use std::path::Path;

use glam::{Vec2, Vec3};

use crate::{Error, Result};

/// A linear-RGB equirectangular environment map.
#[derive(Clone, Debug)]
pub struct EnvMap {
    /// Width in texels (longitude).
    pub width: u32,
    /// Height in texels (latitude, top row = zenith).
    pub height: u32,
    /// Row-major linear RGB radiance.
    pub texels: Vec<Vec3>,
}

/// Equirectangular texture coordinates in [0, 1]^2 of a unit world direction.
#[inline]
pub fn env_uv(dir: Vec3) -> Vec2 {
    let u = 0.5 + dir.x.atan2(-dir.z) * (0.5 / PI);
    let v = dir.y.clamp(-1.0, 1.0).acos() * (1.0 / PI);
    Vec2::new(u, v)
}

/// The unit world direction at equirectangular coordinates `(u, v)`; inverse of [`env_uv`].
#[inline]
pub fn env_dir(uv: Vec2) -> Vec3 {
    let phi = (uv.x - 0.5) * 2.0 * PI;
    let theta = uv.y * PI;
    Vec3::new(
        theta.sin() * phi.sin(),
        theta.cos(),
        -theta.sin() * phi.cos(),
    )
}

/// Converts an sRGB-encoded channel in [0, 1] to linear.
#[inline]
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

impl EnvMap {
    /// Builds a map of `width x height` texels from a radiance function of direction.
    pub fn from_fn(width: u32, height: u32, f: impl Fn(Vec3) -> Vec3) -> Result<Self> {
        crate::camera::validate_resolution(width, height)?;
        let mut texels = Vec::with_capacity((width * height) as usize);
        for y in 0..height {
            for x in 0..width {
                let uv = Vec2::new(
                    (x as f32 + 0.5) / width as f32,
                    (y as f32 + 0.5) / height as f32,
                );
                texels.push(f(env_dir(uv)));
            }
        }
        Self::from_texels(width, height, texels)
    }

    /// Wraps existing texels, checking size and that every value is finite and >= 0.
    pub fn from_texels(width: u32, height: u32, texels: Vec<Vec3>) -> Result<Self> {
        let map = EnvMap {
            width,
            height,
            texels,
        };
        map.validate()?;
        Ok(map)
    }

    /// [`EnvMap::from_texels`]'s checks, for a map whose public fields were filled by
    /// hand: a size of at least one texel, one texel per pixel, each finite and >= 0.
    pub fn validate(&self) -> Result<()> {
        let (width, height, texels) = (self.width, self.height, &self.texels);
        crate::camera::validate_resolution(width, height)?;
        if texels.len() != (width as usize) * (height as usize) {
            return Err(Error::SizeMismatch(format!(
                "environment map {width}x{height} needs {} texels, got {}",
                width as usize * height as usize,
                texels.len()
            )));
        }
        if let Some(bad) = texels
            .iter()
            .position(|t| !(t.is_finite() && t.min_element() >= 0.0))
        {
            return Err(Error::param(
                "environment",
                format!("texel {bad} is {} (must be finite and >= 0)", texels[bad]),
            ));
        }
        Ok(())
    }

    /// Loads an equirectangular image: Radiance `.hdr` and OpenEXR as linear radiance,
    /// PNG/JPEG and other 8-bit formats as sRGB converted to linear.
    pub fn load(path: &Path) -> Result<Self> {
        let err = |message: String| Error::Image {
            path: path.to_owned(),
            message,
        };
        let bytes = std::fs::read(path).map_err(|source| Error::Io {
            path: path.to_owned(),
            source,
        })?;
        let img = image::ImageReader::new(std::io::Cursor::new(&bytes))
            .with_guessed_format()
            .map_err(|e| err(e.to_string()))?
            .decode()
            .map_err(|e| err(format!("cannot decode environment map: {e}")))?;
        let (w, h) = (img.width(), img.height());
        let float_source = matches!(
            img,
            image::DynamicImage::ImageRgb32F(_) | image::DynamicImage::ImageRgba32F(_)
        );
        let rgb = img.to_rgb32f();
        let texels = rgb
            .pixels()
            .map(|p| {
                let c = Vec3::from_array(p.0);
                if float_source {
                    c
                } else {
                    Vec3::new(
                        srgb_to_linear(c.x),
                        srgb_to_linear(c.y),
                        srgb_to_linear(c.z),
                    )
                }
            })
            .collect();
        Self::from_texels(w, h, texels).map_err(|e| err(e.to_string()))
    }

    /// Texel at integer coordinates, wrapping in longitude and clamping in latitude.
    #[inline]
    fn texel(&self, x: i64, y: i64) -> Vec3 {
        let x = x.rem_euclid(self.width as i64) as usize;
        let y = y.clamp(0, self.height as i64 - 1) as usize;
        self.texels[y * self.width as usize + x]
    }

    /// Bilinear lookup by unit world direction (the same filtering a GPU sampler
    /// does with repeat in `u` and clamp-to-edge in `v`).
    pub fn sample(&self, dir: Vec3) -> Vec3 {
        let uv = env_uv(dir);
        let fx = uv.x * self.width as f32 - 0.5;
        let fy = uv.y * self.height as f32 - 0.5;
        let (x0, y0) = (fx.floor(), fy.floor());
        let (ax, ay) = (fx - x0, fy - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let top = self.texel(x0, y0).lerp(self.texel(x0 + 1, y0), ax);
        let bottom = self.texel(x0, y0 + 1).lerp(self.texel(x0 + 1, y0 + 1), ax);
        top.lerp(bottom, ay)
    }

    /// The 9 spherical-harmonic coefficients of the diffuse irradiance, integrated over
    /// every texel with its solid angle.
    pub fn irradiance_sh9(&self) -> Sh9 {
        let mut acc = [glam::DVec3::ZERO; 9];
        let (w, h) = (self.width as f64, self.height as f64);
        for y in 0..self.height {
            let theta = (y as f64 + 0.5) / h * std::f64::consts::PI;
            let d_omega =
                (2.0 * std::f64::consts::PI / w) * (std::f64::consts::PI / h) * theta.sin();
            for x in 0..self.width {
                let uv = Vec2::new((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
                let basis = sh9_basis(env_dir(uv));
                let l = self.texels[(y * self.width + x) as usize].as_dvec3() * d_omega;
                for (a, b) in acc.iter_mut().zip(basis) {
                    *a += l * b as f64;
                }
            }
        }
        // Convolve with the clamped cosine (Ramamoorthi & Hanrahan 2001) and divide by pi,
        // so that a uniform sky of radiance L gives E = L.
        let band = [
            1.0,
            2.0 / 3.0,
            2.0 / 3.0,
            2.0 / 3.0,
            0.25,
            0.25,
            0.25,
            0.25,
            0.25,
        ];
        let mut coeffs = [Vec3::ZERO; 9];
        for i in 0..9 {
            coeffs[i] = (acc[i] * band[i]).as_vec3();
        }
        Sh9 { coeffs }
    }
}

/// The 9 real spherical-harmonic basis functions (bands 0..=2) at a unit direction.
#[inline]
pub fn sh9_basis(d: Vec3) -> [f32; 9] {
    [
        0.282_095,
        0.488_603 * d.y,
        0.488_603 * d.z,
        0.488_603 * d.x,
        1.092_548 * d.x * d.y,
        1.092_548 * d.y * d.z,
        0.315_392 * (3.0 * d.z * d.z - 1.0),
        1.092_548 * d.x * d.z,
        0.546_274 * (d.x * d.x - d.y * d.y),
    ]
}

/// Diffuse irradiance of an environment as 9 SH coefficients, already convolved with the
/// cosine lobe and divided by pi: [`Sh9::irradiance`] of a uniform sky of radiance `L` is `L`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sh9 {
    /// Linear RGB coefficients in the order of [`sh9_basis`].
    pub coeffs: [Vec3; 9],
}

impl Sh9 {
    /// Diffuse irradiance (over pi) arriving at a surface with unit world normal `n`.
    #[inline]
    pub fn irradiance(&self, n: Vec3) -> Vec3 {
        let e = self
            .coeffs
            .iter()
            .zip(sh9_basis(n))
            .fold(Vec3::ZERO, |e, (c, b)| e + *c * b);
        e.max(Vec3::ZERO)
    }

    /// The coefficients as 9 `vec4<f32>` for a GPU uniform (`w` unused).
    pub fn to_gpu(&self) -> [[f32; 4]; 9] {
        self.coeffs.map(|c| [c.x, c.y, c.z, 0.0])
    }
}
