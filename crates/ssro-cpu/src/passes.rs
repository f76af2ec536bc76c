//! The CPU passes: G-buffer, SSRO, composite and the ray-traced reference.

use glam::Vec3;
use rayon::prelude::*;

use ssro_core::envmap::{EnvMap, Sh9};
use ssro_core::gbuffer::NO_MATERIAL;
use ssro_core::shading::shade_surface;
use ssro_core::ssro::{self, reconstruct, VisibilityMap};
use ssro_core::{Camera, Error, GBuffer, Material, Result, SsroConstants, Visibility};

use crate::hiz::MinDepthTiles;
use crate::lanes::{visibility_band, DepthReads, F32s, Guesses, SkipTiles, Tally, BLOCK_W};
use crate::SceneBvh;

/// Bands of rows that one task of the SSRO pass computes in turn, so that each band's
/// probes start from the guesses of the band above ([`crate::lanes::Guesses`]): at most
/// this many, fewer where the frame would otherwise make fewer than four stripes for each
/// thread. The first band of each stripe has none from above: on the nave and the
/// cathedral, stripes of 2 bands took 7-8% more group steps than stripes of 8, and 32
/// hardly fewer.
pub const PROBE_BANDS: usize = 8;

/// Called from worker threads with a number of rows just finished (for a progress bar).
pub type Progress<'a> = Option<&'a (dyn Fn(u64) + Sync)>;

fn report(progress: Progress, rows: u64) {
    if let Some(p) = progress {
        p(rows);
    }
}

/// Renders the G-buffer of `camera`'s view by casting a primary ray through every pixel
/// centre. Depth is linear (distance along -Z), clipped to `[near, far]`; normals are in
/// view space.
pub fn render_gbuffer(bvh: &SceneBvh, camera: &Camera, progress: Progress) -> Result<GBuffer> {
    render_gbuffer_layers(bvh, camera, false, progress)
}

/// Relative distance past the first hit where the second layer's ray starts (the GPU's
/// depth peeling rejects fragments within the same relative depth).
pub const PEEL_EPSILON: f32 = 1e-4;

/// [`render_gbuffer`], and with `second_layer` also the next surface behind the first
/// along each pixel's ray (`GBuffer::depth2`): the ray continues past its first hit.
pub fn render_gbuffer_layers(
    bvh: &SceneBvh,
    camera: &Camera,
    second_layer: bool,
    progress: Progress,
) -> Result<GBuffer> {
    camera.validate()?;
    let mut g = GBuffer::empty(camera.width, camera.height)?;
    let proj = camera.projection();
    let view = camera.view();
    let to_world = camera.view_to_world_rotation();
    let w = camera.width as usize;
    let mut depth2 = vec![ssro::NO_SURFACE; g.len()];
    g.depth
        .par_chunks_mut(w)
        .zip(g.normal.par_chunks_mut(w))
        .zip(g.material.par_chunks_mut(w))
        .zip(depth2.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, (((depth, normal), material), d2))| {
            for x in 0..w {
                // View-space direction through the pixel centre at depth 1.
                let dv = reconstruct(x as u32, y as u32, 1.0, &proj);
                let len = dv.length();
                let dir = (to_world * dv) / len;
                // The ray parameter t relates to linear depth by z = t / len.
                let (tmin, tmax) = (camera.near * len, camera.far * len);
                if let Some(hit) = bvh.closest_hit(camera.eye, dir, tmin, tmax) {
                    depth[x] = hit.t / len;
                    normal[x] = view.transform_vector3(hit.normal).normalize();
                    material[x] = hit.material;
                    if second_layer {
                        let start = hit.t * (1.0 + PEEL_EPSILON);
                        if let Some(h2) = bvh.closest_hit(camera.eye, dir, start, tmax) {
                            d2[x] = h2.t / len;
                        }
                    }
                }
            }
            report(progress, 1);
        });
    if second_layer {
        g.depth2 = Some(depth2);
    }
    Ok(g)
}

/// The SSRO pass over a G-buffer: one [`Visibility`] per pixel.
///
/// Only `depth` and `normal` are read, so a user's own G-buffer works as well as one
/// from [`render_gbuffer`]. `constants` must describe the same image size. Allocates
/// its tables and output; for one frame after another use [`CpuSsro`], which does not.
pub fn ssro_pass(g: &GBuffer, constants: &SsroConstants) -> Result<VisibilityMap> {
    let mut out = VisibilityMap::default();
    CpuSsro::new().run(g, constants, &mut out)?;
    Ok(out)
}

/// The CPU SSRO pass with its per-frame storage kept between frames: the pixel-ray
/// tables and the min-depth tiles that let the march skip empty space. After the
/// first frame of a size, [`CpuSsro::run`] allocates nothing.
///
/// The results are those of [`ssro::visibility_with`] bit for bit: the tiles only
/// skip samples that provably cannot block ([`ssro::SkipPlane`]), and the probes
/// ([`crate::lanes::Guesses`]) only test some samples before the others.
#[derive(Clone, Debug, Default)]
pub struct CpuSsro {
    rays: Option<(ssro_core::Projection, ssro::RayTable)>,
    /// The tiles of the march's empty-space tests and of its long ones
    /// ([`crate::lanes::SkipTiles`]).
    hiz: MinDepthTiles,
    hiz_long: MinDepthTiles,
    /// Where each block column's lanes found their blockers in the band above, one row
    /// of [`Guesses`] for each stripe of bands (at most [`PROBE_BANDS`]).
    guesses: Vec<F32s>,
    /// Skip empty space with the tiles (on by default; off, with `probes` off, measures
    /// the plain march).
    pub skip_empty: bool,
    /// Probe each group of lanes before it marches, at the steps just past where its
    /// neighbours found their blockers ([`crate::lanes::Guesses`]; on by default).
    pub probes: bool,
    /// How the march reads its depths (the same results either way; by default the
    /// faster on this CPU as measured, [`DepthReads::for_this_cpu`]).
    pub depth_reads: DepthReads,
}

impl CpuSsro {
    /// A pass with empty storage, skipping empty space.
    pub fn new() -> Self {
        CpuSsro {
            skip_empty: true,
            probes: true,
            ..Default::default()
        }
    }

    /// Runs the pass on `g` into `out` (resized to the G-buffer if needed). On an error
    /// (a bad G-buffer or constants) `out` holds no meaningful result.
    pub fn run(
        &mut self,
        g: &GBuffer,
        constants: &SsroConstants,
        out: &mut VisibilityMap,
    ) -> Result<()> {
        self.run_tallied::<()>(g, constants, out)
    }

    /// [`CpuSsro::run`], also counting what the marches read: with
    /// `T =` [`crate::lanes::MarchWork`] the counts, with `T = ()` nothing (that is
    /// `run`). The output is the same either way.
    pub fn run_tallied<T: Tally>(
        &mut self,
        g: &GBuffer,
        constants: &SsroConstants,
        out: &mut VisibilityMap,
    ) -> Result<T> {
        // Sizes here; the per-pixel checks run with the rows, in parallel.
        g.validate_layout()?;
        if (g.width, g.height) != (constants.width, constants.height) {
            return Err(Error::SizeMismatch(format!(
                "G-buffer is {}x{} but the SSRO constants describe {}x{}",
                g.width, g.height, constants.width, constants.height
            )));
        }
        if constants.layer2 != 0 && g.depth2.is_none() {
            return Err(Error::param(
                "second_layer",
                "the G-buffer has no second depth layer",
            ));
        }
        let proj = constants.projection();
        // Pixel-ray tables: the same numbers as `reconstruct`, without its divisions.
        if self.rays.as_ref().is_none_or(|(p, _)| *p != proj) {
            self.rays = Some((proj, ssro::RayTable::new(&proj)));
        }
        let rays = &self.rays.as_ref().expect("just set").1;
        // The skip bounds a window of samples (`lanes::WINDOW`) by the tiles that hold
        // it; for steps so long that no tiles hold it, none are built.
        let hiz = match ssro::skip_tile_shift_for_step(constants.step_px) {
            Some(shift) if self.skip_empty => {
                self.hiz.build(&g.depth, g.width, g.height, shift);
                let long = ssro::skip_long_tile_shift_for_step(constants.step_px).map(|shift| {
                    self.hiz_long.build(&g.depth, g.width, g.height, shift);
                    &self.hiz_long
                });
                Some(SkipTiles {
                    window: &self.hiz,
                    long,
                })
            }
            _ => None,
        };
        let layers = ssro::DepthLayers::of(g);
        let w = g.width as usize;
        out.width = g.width;
        out.height = g.height;
        out.data.resize(g.len(), 0);
        let band = crate::lanes::BAND;
        // Stripes of bands, each a task whose bands run in turn, so that a band's probes
        // can take the guesses that the band above left.
        let bands = out.data.len().div_ceil(w * band);
        let per_stripe = (bands / (4 * rayon::current_num_threads())).clamp(1, PROBE_BANDS);
        let stripe = w * band * per_stripe;
        let columns = w.div_ceil(BLOCK_W);
        let stripes = out.data.len().div_ceil(stripe);
        // Sized for the frame whether or not it probes (the stripes zip with its rows);
        // after the first frame of a size, no allocation.
        self.guesses
            .resize(stripes * columns, F32s::splat(Guesses::NONE));
        let (depth_reads, probes, normals) = (self.depth_reads, self.probes, &g.normal);
        out.data
            .par_chunks_mut(stripe)
            .zip(self.guesses.par_chunks_mut(columns))
            .enumerate()
            .map(|(s, (rows, above))| {
                // Guesses from the last frame would not change a result, but would make
                // the work done depend on it.
                above.fill(F32s::splat(Guesses::NONE));
                let mut above = Some(above).filter(|_| probes);
                let mut t = T::default();
                for (k, rows) in rows.chunks_mut(w * band).enumerate() {
                    let y0 = ((s * per_stripe + k) * band) as u32;
                    let above = above.as_deref_mut();
                    // One instance of the band's code for each way of reading (a choice
                    // per step inside one would change how the march compiles).
                    let valid = match depth_reads {
                        DepthReads::Gather => visibility_band::<T, true>(
                            y0, layers, normals, constants, rays, hiz, rows, &mut t, above,
                        ),
                        DepthReads::Lanes => visibility_band::<T, false>(
                            y0, layers, normals, constants, rays, hiz, rows, &mut t, above,
                        ),
                    };
                    // The band checked its pixels as it read them; the message comes
                    // from the G-buffer's own check.
                    if !valid {
                        let first = y0 as usize * w;
                        g.validate_pixels(first..first + rows.len())?;
                    }
                }
                Ok(t)
            })
            .try_reduce(T::default, |a, b| Ok(a.merge(b)))
    }
}

/// Shades every pixel (DESIGN.md section 4) into linear RGB:
/// `(1 - F) * albedo * E(n) + F * (visible ? L_env(r) : dark)`; pixels without a surface
/// show the environment.
pub fn composite(
    g: &GBuffer,
    visibility: &VisibilityMap,
    materials: &[Material],
    camera: &Camera,
    env: &EnvMap,
    sh: &Sh9,
    dark: Vec3,
) -> Result<Vec<Vec3>> {
    g.validate_layout()?;
    visibility.validate_for(g.width, g.height, "the G-buffer")?;
    camera.validate()?;
    env.validate()?;
    // The camera places each pixel's ray: one of another size would shade the wrong one.
    if (camera.width, camera.height) != (g.width, g.height) {
        return Err(Error::SizeMismatch(format!(
            "camera {}x{} against the G-buffer {}x{}",
            camera.width, camera.height, g.width, g.height
        )));
    }
    let proj = camera.projection();
    let to_world = camera.view_to_world_rotation();
    let w = g.width as usize;
    // Borrowed, not cloned per pixel: a clone allocates the material's name.
    let fallback = Material::default();
    let mut out = vec![Vec3::ZERO; g.len()];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, px) in row.iter_mut().enumerate() {
            let i = y * w + x;
            let eye_dir = reconstruct(x as u32, y as u32, 1.0, &proj);
            if !g.has_surface(i) || g.material[i] == NO_MATERIAL {
                *px = env.sample((to_world * eye_dir).normalize());
                continue;
            }
            let m = materials.get(g.material[i] as usize).unwrap_or(&fallback);
            let p = reconstruct(x as u32, y as u32, g.depth[i], &proj);
            let n = g.normal[i].normalize();
            let r = ssro::reflection_dir(p, n);
            let cos_nv = n.dot((-p).normalize());
            let visible = visibility.data[i] == Visibility::Visible.code();
            let reflected = env.sample((to_world * r).normalize());
            let irradiance = sh.irradiance(to_world * n);
            *px = shade_surface(
                m.albedo(),
                m.f0(),
                cos_nv,
                irradiance,
                reflected,
                visible,
                dark,
            );
        }
    });
    Ok(out)
}

/// Relative offset of a reflection ray's origin along the normal, times linear depth:
/// big enough to leave the surface it starts on, small against any scene feature.
pub const REFERENCE_EPSILON: f32 = 1e-4;

/// Ray-traced reflection occlusion, the ground truth SSRO approximates: for every
/// surface pixel of `g` (which must be `camera`'s view of the scene in `bvh`), the true
/// mirror reflection ray leaves the surface point, offset along the normal by
/// `REFERENCE_EPSILON` times the depth, and is occluded iff it hits any triangle
/// within `radius` (infinity allowed).
pub fn reference_visibility(
    bvh: &SceneBvh,
    g: &GBuffer,
    camera: &Camera,
    radius: f32,
    progress: Progress,
) -> Result<VisibilityMap> {
    g.validate()?;
    camera.validate()?;
    if !(radius > 0.0) {
        return Err(Error::param("radius", format!("{radius} must be > 0")));
    }
    if (g.width, g.height) != (camera.width, camera.height) {
        return Err(Error::SizeMismatch(
            "G-buffer and camera sizes differ".into(),
        ));
    }
    let proj = camera.projection();
    let inv_view = camera.view().inverse();
    let to_world = camera.view_to_world_rotation();
    let w = g.width as usize;
    let mut data = vec![0u8; g.len()];
    data.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, out) in row.iter_mut().enumerate() {
            let i = y * w + x;
            let z = g.depth[i];
            if !(z > ssro::NO_SURFACE) {
                *out = Visibility::NoSurface.code();
                continue;
            }
            let p = reconstruct(x as u32, y as u32, z, &proj);
            let n = g.normal[i].normalize();
            let r = ssro::reflection_dir(p, n);
            let origin = inv_view.transform_point3(p) + to_world * n * (REFERENCE_EPSILON * z);
            let blocked = bvh.any_hit(origin, (to_world * r).normalize(), 0.0, radius);
            *out = if blocked {
                Visibility::Occluded
            } else {
                Visibility::Visible
            }
            .code();
        }
        report(progress, 1);
    });
    Ok(VisibilityMap {
        width: g.width,
        height: g.height,
        data,
    })
}

/// The edge-aware denoise of a binary visibility map into graded visibility in [0, 1]
/// ([`ssro::denoise_pixel`] per pixel; [`ssro::GRADED_NO_SURFACE`] where empty).
pub fn denoise(g: &GBuffer, vis: &VisibilityMap, params: &ssro::DenoiseParams) -> Result<Vec<f32>> {
    g.validate_layout()?;
    vis.validate_for(g.width, g.height, "the G-buffer")?;
    params.validate()?;
    let w = g.width as usize;
    let mut out = vec![0.0f32; g.len()];
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, o) in row.iter_mut().enumerate() {
            *o = ssro::denoise_pixel(x as u32, y as u32, &vis.data, g, params);
        }
    });
    Ok(out)
}
