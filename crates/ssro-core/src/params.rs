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
    /// gives the paper's unbounded test (written `"inf"` in JSON).
    #[serde(with = "maybe_infinite")]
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
    /// Thickness of every depth sample, in world units: a sample blocks only if the
    /// reflection ray passes behind its surface but not behind `z + thickness +
    /// thickness_per_depth * z` (each sample is a slab, not the paper's infinitely deep
    /// height field). `f32::INFINITY` (the default) is the paper's model.
    #[serde(with = "maybe_infinite")]
    pub thickness: f32,
    /// Part of the thickness proportional to the sample's linear depth (0 by default).
    pub thickness_per_depth: f32,
    /// What a march that leaves the image before its radius is used up means.
    pub edge: EdgePolicy,
    /// Use the G-buffer's second depth layer, where it has one, as the back of each
    /// sample's surface (rays pass behind closed objects). Off by default.
    pub second_layer: bool,
}

/// What a march that leaves the image means: the screen cannot say what lies beyond it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EdgePolicy {
    /// Visible, as in the paper: nothing on screen blocked the ray.
    #[default]
    Visible,
    /// Occluded when the ray leaves the image with more than half of its radius still
    /// ahead (measured along the ray in world units); visible otherwise. With an infinite
    /// radius every ray that leaves the image is occluded.
    Fade,
    /// The height field goes on beyond the image with the depth of the nearest border
    /// texel: a ray leaving under an open sky stays visible, one leaving toward a wall
    /// cut by the border is blocked by it. The march continues to its limit.
    Clamp,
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
            thickness: f32::INFINITY,
            thickness_per_depth: 0.0,
            edge: EdgePolicy::Visible,
            second_layer: false,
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
        if !(self.thickness >= 0.0) {
            return Err(Error::param(
                "thickness",
                format!("{} must be >= 0 (infinity allowed)", self.thickness),
            ));
        }
        if !(self.thickness_per_depth >= 0.0 && self.thickness_per_depth.is_finite()) {
            return Err(Error::param(
                "thickness_per_depth",
                format!("{} must be finite and >= 0", self.thickness_per_depth),
            ));
        }
        if self.thickness == 0.0 && self.thickness_per_depth == 0.0 {
            return Err(Error::param(
                "thickness",
                "a zero thickness with no part per depth blocks nothing",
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
    /// Sample thickness; `f32::MAX` for the paper's infinite height field.
    pub thickness: f32,
    /// Thickness per unit of linear depth.
    pub thickness_per_depth: f32,
    /// 0: [`EdgePolicy::Visible`], 1: [`EdgePolicy::Fade`], 2: [`EdgePolicy::Clamp`].
    pub edge: u32,
    /// DARK colour in linear RGB; `w` is unused.
    pub dark: [f32; 4],
    /// 1 when the second depth layer is used.
    pub layer2: u32,
    /// Padding to a 16-byte multiple.
    pub _pad0: u32,
    /// Padding.
    pub _pad1: u32,
    /// Padding.
    pub _pad2: u32,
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
            thickness: params.thickness.min(f32::MAX),
            thickness_per_depth: params.thickness_per_depth,
            edge: params.edge as u32,
            dark: [params.dark[0], params.dark[1], params.dark[2], 0.0],
            layer2: params.second_layer as u32,
            _pad0: 0,
            _pad1: 0,
            _pad2: 0,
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

/// JSON has no infinity: an infinite `f32` is written as the string `"inf"` and read back
/// from it (or from `null`, which is what a plain serializer would have written).
mod maybe_infinite {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f32, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f32(*v)
        } else if *v > 0.0 {
            s.serialize_str("inf")
        } else {
            Err(serde::ser::Error::custom(format!("{v} cannot be written")))
        }
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Repr {
        Number(f32),
        Text(String),
        Null(()),
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
        match Repr::deserialize(d)? {
            Repr::Number(v) => Ok(v),
            Repr::Text(t) if t == "inf" || t == "infinity" => Ok(f32::INFINITY),
            Repr::Null(()) => Ok(f32::INFINITY),
            Repr::Text(t) => Err(serde::de::Error::custom(format!(
                "`{t}` is not a number or \"inf\""
            ))),
        }
    }
}
