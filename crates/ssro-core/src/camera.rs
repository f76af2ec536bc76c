//! The camera and the view conventions of DESIGN.md section 2, written once.
//!
//! View space is right-handed: camera at the origin looking down -Z, +Y up.
//! Images are `W x H` with `y` down and pixel centres at `(x + 0.5, y + 0.5)`.

use glam::{Mat3, Mat4, Vec3};

use crate::{Error, Result};

/// Largest accepted image side, in pixels. Larger images are almost always a typo
/// and would allocate gigabytes before failing anywhere else.
pub const MAX_RESOLUTION: u32 = 16384;

/// A perspective pinhole camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Eye position in world space.
    pub eye: Vec3,
    /// The point the camera looks at, in world space.
    pub target: Vec3,
    /// World-space up hint (need not be orthogonal to the view direction).
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
    /// Near plane distance (used by rasterizers; ray casting clips at it too).
    pub near: f32,
    /// Far plane distance.
    pub far: f32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            eye: Vec3::new(0.0, 1.0, 5.0),
            target: Vec3::ZERO,
            up: Vec3::Y,
            fov_y_deg: 45.0,
            near: 0.01,
            far: 1000.0,
            width: 1280,
            height: 1024,
        }
    }
}

/// Checks an image size against zero and [`MAX_RESOLUTION`].
pub fn validate_resolution(width: u32, height: u32) -> Result<()> {
    for (name, v) in [("width", width), ("height", height)] {
        if v == 0 || v > MAX_RESOLUTION {
            return Err(Error::param(
                name,
                format!("{v} is outside 1..={MAX_RESOLUTION}"),
            ));
        }
    }
    Ok(())
}

fn finite3(name: &'static str, v: Vec3) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::param(name, format!("{v} is not finite")))
    }
}

impl Camera {
    /// Rejects cameras that cannot produce an image: zero or huge resolution,
    /// eye on the target, up parallel to the view direction, a field of view
    /// outside (0, 180) degrees, or clip planes out of order.
    pub fn validate(&self) -> Result<()> {
        validate_resolution(self.width, self.height)?;
        finite3("eye", self.eye)?;
        finite3("target", self.target)?;
        finite3("up", self.up)?;
        let dir = self.target - self.eye;
        if dir.length_squared() <= f32::MIN_POSITIVE {
            return Err(Error::param("target", "the eye and the target coincide"));
        }
        if dir.normalize().cross(self.up.normalize_or_zero()).length() < 1e-6 {
            return Err(Error::param("up", "parallel to the view direction"));
        }
        if !(self.fov_y_deg > 0.0 && self.fov_y_deg < 180.0) {
            return Err(Error::param(
                "fov",
                format!("{} degrees is outside (0, 180)", self.fov_y_deg),
            ));
        }
        if !(self.near > 0.0 && self.far > self.near && self.far.is_finite()) {
            return Err(Error::param(
                "near/far",
                format!("need 0 < near < far, got {} and {}", self.near, self.far),
            ));
        }
        Ok(())
    }

    /// World-to-view matrix (right-handed, looking down -Z).
    pub fn view(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye, self.target, self.up)
    }

    /// Rotation from view space to world space (for normals and directions).
    pub fn view_to_world_rotation(&self) -> Mat3 {
        Mat3::from_mat4(self.view()).transpose()
    }

    /// The intrinsics the SSRO pass needs.
    pub fn projection(&self) -> Projection {
        Projection::new(self.width, self.height, self.fov_y_deg)
    }

    /// A wgpu-style perspective matrix with depth in [0, 1]: near maps to 0, far to 1.
    pub fn clip_from_view(&self) -> Mat4 {
        glam::camera::rh::proj::directx::perspective(
            self.fov_y_deg.to_radians(),
            self.width as f32 / self.height as f32,
            self.near,
            self.far,
        )
    }

    /// The same projection with reversed Z (near maps to 1, far to 0), which with a float
    /// depth buffer keeps nearly constant relative depth precision at every distance.
    pub fn clip_from_view_reversed_z(&self) -> Mat4 {
        glam::camera::rh::proj::directx::perspective(
            self.fov_y_deg.to_radians(),
            self.width as f32 / self.height as f32,
            self.far,
            self.near,
        )
    }
}

/// What the screen-space math needs to know of a camera: the image size and the
/// tangents of the half field of view (`ty = tan(fov/2)`, `tx = ty * W / H`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// `tan(fov_y / 2) * W / H`.
    pub tx: f32,
    /// `tan(fov_y / 2)`.
    pub ty: f32,
}

impl Projection {
    /// Intrinsics for an image of `width x height` and a vertical field of view in degrees.
    pub fn new(width: u32, height: u32, fov_y_deg: f32) -> Self {
        let ty = (fov_y_deg.to_radians() * 0.5).tan();
        Projection {
            width,
            height,
            tx: ty * width as f32 / height as f32,
            ty,
        }
    }

    /// Focal length in pixels, the same along both axes (square pixels).
    pub fn focal_px(&self) -> f32 {
        self.height as f32 / (2.0 * self.ty)
    }

    /// Rejects sizes and tangents that cannot describe an image.
    pub fn validate(&self) -> Result<()> {
        validate_resolution(self.width, self.height)?;
        if !(self.tx.is_finite() && self.ty.is_finite() && self.tx > 0.0 && self.ty > 0.0) {
            return Err(Error::param(
                "fov",
                format!(
                    "tangents tx={} ty={} must be finite and > 0",
                    self.tx, self.ty
                ),
            ));
        }
        Ok(())
    }
}
