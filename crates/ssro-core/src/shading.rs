//! The composite of DESIGN.md section 4, per pixel:
//! `colour = (1 - F) * albedo * E(n) + F * (visible ? L_env(r) : DARK)`,
//! with Schlick's Fresnel on the material's F0, and the tone mapping of `color.png`.

use glam::Vec3;

/// Schlick's approximation of Fresnel reflectance for a cosine between normal and view.
#[inline]
pub fn fresnel_schlick(f0: Vec3, cos_theta: f32) -> Vec3 {
    let m = (1.0 - cos_theta.clamp(0.0, 1.0)).powi(5);
    f0 + (Vec3::ONE - f0) * m
}

/// Shades one surface pixel. `cos_nv` is `n.v`, `irradiance` is `E(n)` from
/// [`crate::envmap::Sh9::irradiance`], `reflected` is `L_env(r)` and is used only
/// where `visible`; `dark` otherwise.
#[inline]
pub fn shade_surface(
    albedo: Vec3,
    f0: Vec3,
    cos_nv: f32,
    irradiance: Vec3,
    reflected: Vec3,
    visible: bool,
    dark: Vec3,
) -> Vec3 {
    let f = fresnel_schlick(f0, cos_nv);
    let specular = if visible { reflected } else { dark };
    (Vec3::ONE - f) * albedo * irradiance + f * specular
}

/// Linear radiance to an 8-bit sRGB pixel: exposure, Reinhard per channel
/// `x / (1 + x)`, then the sRGB transfer curve. The same on every backend.
#[inline]
pub fn tonemap(linear: Vec3, exposure: f32) -> [u8; 3] {
    let c = (linear * exposure).max(Vec3::ZERO);
    let c = c / (Vec3::ONE + c);
    let enc = |x: f32| {
        let s = if x <= 0.003_130_8 {
            12.92 * x
        } else {
            1.055 * x.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0 + 0.5).clamp(0.0, 255.0) as u8
    };
    [enc(c.x), enc(c.y), enc(c.z)]
}
