//! The G-buffer: per-pixel linear depth and view-space normal (all the SSRO test reads),
//! plus a material index for the composite, and its exact OpenEXR form.

use std::path::Path;

use glam::Vec3;

use crate::ssro::NO_SURFACE;
use crate::{Error, Result};

type ExrError = exr::error::Error;

/// Material index stored where there is no surface.
pub const NO_MATERIAL: u32 = u32::MAX;

/// Per-pixel surface data of one view, row-major with `y` down.
#[derive(Clone, Debug, PartialEq)]
pub struct GBuffer {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear depth `z > 0` along -Z, [`NO_SURFACE`] (0.0) where empty.
    pub depth: Vec<f32>,
    /// Unit view-space normal facing the eye's side of the surface; zero where empty.
    pub normal: Vec<Vec3>,
    /// Index into the scene's materials, [`NO_MATERIAL`] where empty.
    pub material: Vec<u32>,
    /// Optional second depth layer: linear depth of the next surface behind the first
    /// along the pixel's view ray (for a closed object, its back), [`NO_SURFACE`] where
    /// there is none.
    pub depth2: Option<Vec<f32>>,
}

impl GBuffer {
    /// An empty G-buffer (no surface anywhere).
    pub fn empty(width: u32, height: u32) -> Result<Self> {
        crate::camera::validate_resolution(width, height)?;
        let n = width as usize * height as usize;
        Ok(GBuffer {
            width,
            height,
            depth: vec![NO_SURFACE; n],
            normal: vec![Vec3::ZERO; n],
            material: vec![NO_MATERIAL; n],
            depth2: None,
        })
    }

    /// A G-buffer from a user's own depth and normals (material indices all 0 where
    /// there is a surface), validated with [`GBuffer::validate`].
    pub fn from_depth_normal(
        width: u32,
        height: u32,
        depth: Vec<f32>,
        normal: Vec<Vec3>,
    ) -> Result<Self> {
        let material = depth
            .iter()
            .map(|&z| if z > NO_SURFACE { 0 } else { NO_MATERIAL })
            .collect();
        let g = GBuffer {
            width,
            height,
            depth,
            normal,
            material,
            depth2: None,
        };
        g.validate()?;
        Ok(g)
    }

    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// True for a zero-sized buffer (which [`GBuffer::validate`] rejects).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Whether pixel `i` holds a surface.
    #[inline]
    pub fn has_surface(&self, i: usize) -> bool {
        self.depth[i] > NO_SURFACE
    }

    /// Checks sizes, that depths are finite and >= 0, and that every surface pixel
    /// has a finite, non-zero normal. NaNs anywhere are errors.
    pub fn validate(&self) -> Result<()> {
        self.validate_layout()?;
        self.validate_pixels(0..self.len())
    }

    /// [`GBuffer::validate`] less the per-pixel checks of [`GBuffer::validate_pixels`]:
    /// resolution, buffer sizes, and the second depth layer where there is one.
    pub fn validate_layout(&self) -> Result<()> {
        crate::camera::validate_resolution(self.width, self.height)?;
        let n = self.len();
        if self.depth.len() != n || self.normal.len() != n || self.material.len() != n {
            return Err(Error::SizeMismatch(format!(
                "G-buffer {}x{} needs {n} pixels, got depth {}, normal {}, material {}",
                self.width,
                self.height,
                self.depth.len(),
                self.normal.len(),
                self.material.len()
            )));
        }
        if let Some(d2) = &self.depth2 {
            if d2.len() != n {
                return Err(Error::SizeMismatch(format!(
                    "second depth layer has {} pixels, need {n}",
                    d2.len()
                )));
            }
            if let Some(i) = (0..n).find(|&i| {
                !(d2[i].is_finite() && d2[i] >= 0.0) || (d2[i] > 0.0 && !(d2[i] >= self.depth[i]))
            }) {
                return Err(Error::param(
                    "depth2",
                    format!(
                        "pixel {i}: second layer {} in front of the first {} or invalid",
                        d2[i], self.depth[i]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// The check [`GBuffer::validate_pixels`] makes of one pixel of depth `z` and normal
    /// `n`: `z` finite and not negative, and where `z` is a surface, `n` finite with
    /// `n.length_squared() > 1e-12`. Exposed so that a pass can fold it into its own
    /// reads (as the CPU pass does) and ask `validate_pixels` for the message only
    /// where it fails.
    #[inline(always)]
    pub fn pixel_is_valid(z: f32, n: Vec3) -> bool {
        let l = n.length_squared();
        (z.is_finite() & (z >= 0.0)) & (!(z > NO_SURFACE) | (n.is_finite() & (l > 1e-12)))
    }

    /// The per-pixel half of [`GBuffer::validate`] over the pixel indices `range`: depth
    /// finite and not negative, and a finite, non-zero normal wherever there is a surface.
    /// Split out so that a pass can check its rows in parallel; the sizes must already
    /// have been checked (`validate` does both).
    pub fn validate_pixels(&self, range: std::ops::Range<usize>) -> Result<()> {
        let (depth, normal) = (&self.depth[range.clone()], &self.normal[range.clone()]);
        // Branch-free over the whole range (it vectorizes); the slow search for the
        // message only runs when something is wrong.
        let all = depth
            .iter()
            .zip(normal)
            .fold(true, |acc, (&z, &n)| acc & Self::pixel_is_valid(z, n));
        if all {
            return Ok(());
        }
        for (k, (&z, n)) in depth.iter().zip(normal).enumerate() {
            let i = range.start + k;
            if !(z.is_finite() && z >= 0.0) {
                return Err(Error::param("depth", format!("pixel {i} has depth {z}")));
            }
            if z > NO_SURFACE && !(n.is_finite() && n.length_squared() > 1e-12) {
                return Err(Error::param("normal", format!("pixel {i} has normal {n}")));
            }
        }
        Ok(())
    }

    /// Writes the linear depth as OpenEXR: one float channel `Z`, 0 where there is no
    /// surface, whole or not at all. With [`GBuffer::write_normal_exr`] these are the
    /// exact SSRO inputs.
    pub fn write_depth_exr(&self, path: &Path) -> crate::Result<()> {
        use exr::prelude::*;
        self.validate_layout()?;
        let w = self.width as usize;
        write_exr(path, |tmp| {
            let depth = SpecificChannels::build()
                .with_channel("Z")
                .with_pixel_fn(|p: Vec2<usize>| (self.depth[p.y() * w + p.x()],));
            Image::from_channels((w, self.height as usize), depth)
                .write()
                .to_file(tmp)
        })
    }

    /// Writes the view-space normals as OpenEXR float `R G B`, whole or not at all.
    pub fn write_normal_exr(&self, path: &Path) -> crate::Result<()> {
        self.validate_layout()?;
        let w = self.width as usize;
        write_exr(path, |tmp| {
            exr::prelude::write_rgb_file(tmp, w, self.height as usize, |x, y| {
                let n = self.normal[y * w + x];
                (n.x, n.y, n.z)
            })
        })
    }

    /// Reads back what [`GBuffer::write_depth_exr`] and [`GBuffer::write_normal_exr`] wrote (materials are not stored: 0 on
    /// every surface pixel).
    pub fn read_exr(depth_path: &Path, normal_path: &Path) -> crate::Result<Self> {
        use exr::prelude::*;
        let io = |path: &Path, e: ExrError| exr_error(path, "read", e);
        let depth_img = read()
            .no_deep_data()
            .largest_resolution_level()
            .specific_channels()
            .required("Z")
            .collect_pixels(
                |res: Vec2<usize>, _| (res, vec![0.0f32; res.area()]),
                |(res, px): &mut (Vec2<usize>, Vec<f32>), p: Vec2<usize>, (z,): (f32,)| {
                    px[p.y() * res.x() + p.x()] = z
                },
            )
            .first_valid_layer()
            .all_attributes()
            .from_file(depth_path)
            .map_err(|e| io(depth_path, e))?;
        let (res, depth) = depth_img.layer_data.channel_data.pixels;
        let normal_img = read_first_rgba_layer_from_file(
            normal_path,
            |res: Vec2<usize>, _| (res, vec![Vec3::ZERO; res.area()]),
            |(res, px): &mut (Vec2<usize>, Vec<Vec3>),
             p: Vec2<usize>,
             (r, g, b, _a): (f32, f32, f32, f32)| {
                px[p.y() * res.x() + p.x()] = Vec3::new(r, g, b)
            },
        )
        .map_err(|e| io(normal_path, e))?;
        let (nres, normal) = normal_img.layer_data.channel_data.pixels;
        if nres != res {
            return Err(crate::Error::SizeMismatch(format!(
                "depth is {}x{} but normals are {}x{}",
                res.x(),
                res.y(),
                nres.x(),
                nres.y()
            )));
        }
        Self::from_depth_normal(res.x() as u32, res.y() as u32, depth, normal)
    }
}

/// An OpenEXR file written whole or not at all ([`crate::files::write_whole`]).
fn write_exr(path: &Path, write: impl FnOnce(&Path) -> Result<(), ExrError>) -> crate::Result<()> {
    crate::files::write_whole(
        path,
        |tmp| write(tmp).map_err(|e| exr_error(path, "write", e)),
        |e| Error::Image {
            path: path.to_owned(),
            message: format!("cannot write: {e}"),
        },
    )
}

fn exr_error(path: &Path, what: &str, e: ExrError) -> Error {
    Error::Image {
        path: path.to_owned(),
        message: format!("cannot {what} OpenEXR: {e}"),
    }
}
