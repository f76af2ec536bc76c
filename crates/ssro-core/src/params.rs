//! SSRO parameters: the user-facing [`SsroParams`] and its flat GPU twin [`SsroConstants`].
//!
//! The split follows Bevy's SSAO: settings a person edits are kept apart from the
//! uniform a shader reads. [`SsroConstants`] holds only values derived once per frame
//! (the cosine and sine of the bias, the radius as a finite float), and both backends
//! read the same struct, so they start every pixel from the same numbers.

use bytemuck::{Pod, Zeroable};

use crate::camera::Projection;
use crate::{Error, Result};

/// Largest accepted number of samples per pixel.
pub const MAX_SAMPLES_LIMIT: u32 = 1 << 16;

/// Parameters of the screen-space reflection-occlusion test (DESIGN.md section 3).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SsroParams {
    /// Distance between two samples along the march, in pixels (the paper's
    /// "sample step": 12 for the dragon, 4 for the cathedral). Must be > 0.
    pub step_px: f32,
    /// Upper bound on the samples marched per pixel. The march also stops at the
    /// image border and at the first blocking sample.
    pub max_samples: u32,
    /// World-space occlusion radius `R`: a sample farther than this from the
    /// surface point does not block (DESIGN.md section 3.6). `f32::INFINITY`
    /// gives the paper's unbounded test.
    pub radius: f32,
    /// Angular bias in degrees against self-occlusion on tessellated curved
    /// surfaces: a sample blocks only if its angle to the normal is below
    /// `alpha - bias`. 0 is the paper's exact test.
    pub bias_deg: f32,
    /// Per-pixel start offset from the shared integer hash (the paper's
    /// "Monte Carlo" flavour). Off: every march starts one full step out.
    pub jitter: bool,
    /// Seed of the jitter hash.
    pub seed: u32,
    /// Linear RGB used where the reflection is occluded (the paper's DARK colour).
    pub dark: [f32; 3],
}

impl Default for SsroParams {
    fn default() -> Self {
        SsroParams {
            step_px: 4.0,
            max_samples: 256,
            radius: f32::INFINITY,
            bias_deg: 2.0,
            jitter: false,
            seed: 0,
            dark: [0.0, 0.0, 0.0],
        }
    }
}

impl SsroParams {
    /// Rejects values that have no meaning; nothing is clamped silently.
    pub fn validate(&self) -> Result<()> {
        if !(self.step_px.is_finite() && self.step_px > 0.0) {
            return Err(Error::param(
                "step",
                format!("{} must be a finite number of pixels > 0", self.step_px),
            ));
        }
        if self.max_samples == 0 || self.max_samples > MAX_SAMPLES_LIMIT {
            return Err(Error::param(
                "max_samples",
                format!("{} is outside 1..={MAX_SAMPLES_LIMIT}", self.max_samples),
            ));
        }
        if !(self.radius > 0.0) {
            return Err(Error::param(
                "radius",
                format!("{} must be > 0 (infinity allowed)", self.radius),
            ));
        }
        if !(self.bias_deg >= 0.0 && self.bias_deg < 90.0) {
            return Err(Error::param(
                "bias",
                format!("{} degrees is outside [0, 90)", self.bias_deg),
            ));
        }
        if !self.dark.iter().all(|c| c.is_finite() && *c >= 0.0) {
            return Err(Error::param(
                "dark",
                format!("{:?} must be finite and >= 0", self.dark),
            ));
        }
        Ok(())
    }
}

/// The per-frame constants of the SSRO pass, laid out for a WGSL uniform buffer
/// (`struct SsroConstants` in `shaders/common.wgsl`, same fields, same order).
///
/// Both backends' per-pixel code reads this struct, so the CPU backend checks the
/// very numbers the GPU receives.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SsroConstants {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// `tan(fov_y / 2) * W / H`.
    pub tx: f32,
    /// `tan(fov_y / 2)`.
    pub ty: f32,
    /// Sample step in pixels.
    pub step_px: f32,
    /// Samples marched at most.
    pub max_samples: u32,
    /// Occlusion radius; `f32::MAX` stands for infinity (WGSL does not promise infinities).
    pub radius: f32,
    /// `cos(bias)`.
    pub cos_bias: f32,
    /// `sin(bias)`.
    pub sin_bias: f32,
    /// 1 when the start offset is hashed per pixel, 0 for the plain method.
    pub jitter: u32,
    /// Seed of the jitter hash.
    pub seed: u32,
    /// `cos(m)`, `m = 1 / focal_px`: the angle one pixel subtends at most, the margin
    /// [`crate::ssro::march_limit`] adds so that the radius bound is conservative.
    pub cos_margin: f32,
    /// `sin(m)`.
    pub sin_margin: f32,
    /// Padding to the 16-byte alignment of `dark`.
    pub _pad0: u32,
    /// Padding.
    pub _pad1: u32,
    /// Padding.
    pub _pad2: u32,
    /// DARK colour in linear RGB; `w` is unused.
    pub dark: [f32; 4],
}

impl SsroConstants {
    /// Validates `params` and `proj` and derives the constants of one frame.
    pub fn new(params: &SsroParams, proj: &Projection) -> Result<Self> {
        params.validate()?;
        proj.validate()?;
        let bias = params.bias_deg.to_radians();
        let margin = 1.0 / proj.focal_px();
        Ok(SsroConstants {
            width: proj.width,
            height: proj.height,
            tx: proj.tx,
            ty: proj.ty,
            step_px: params.step_px,
            max_samples: params.max_samples,
            radius: params.radius.min(f32::MAX),
            cos_bias: bias.cos(),
            sin_bias: bias.sin(),
            jitter: params.jitter as u32,
            seed: params.seed,
            cos_margin: margin.cos(),
            sin_margin: margin.sin(),
            _pad0: 0,
            _pad1: 0,
            _pad2: 0,
            dark: [params.dark[0], params.dark[1], params.dark[2], 0.0],
        })
    }

    /// The intrinsics stored in these constants.
    pub fn projection(&self) -> Projection {
        Projection {
            width: self.width,
            height: self.height,
            tx: self.tx,
            ty: self.ty,
        }
    }
}
