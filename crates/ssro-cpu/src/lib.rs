//! # ssro-cpu
//!
//! The CPU backend of ssro, parallel with rayon:
//!
//! - [`SceneBvh`]: the scene's triangles in an obvhs CWBVH, built once and shared by
//!   the G-buffer pass and the ray-traced reference.
//! - [`render_gbuffer`]: linear depth, view-space normal and material per pixel, by
//!   casting one primary ray through the pixel centre (exact pixel-centre sampling,
//!   no back-face culling, back faces of double-sided materials get reversed normals).
//! - [`ssro_pass`]: screen-space reflection occlusion over any G-buffer, calling
//!   [`ssro_core::ssro::visibility`]'s march for a block of [`lanes::LANES`] pixels at
//!   a time (4 x 4 with AVX2 or AVX-512, else 2 x 4), in lockstep ([`lanes`], the same
//!   results bit for bit). Usable alone with your own depth and normals (below).
//! - [`composite`]: the shading of DESIGN.md section 4 into linear RGB.
//! - [`denoise`]: the edge-aware filter that turns jittered binary visibility into graded.
//! - [`reference_visibility`]: the ground truth, every surface pixel's reflection ray
//!   traced through the BVH with `tmax` = the occlusion radius, any hit.
//!
//! Work is split by bands of rows so that both cores stay busy; buffers are flat.
//! [`CpuSsro`] keeps its storage: after the first frame of a size it allocates nothing,
//! on any thread (`tests/allocations.rs` counts).
//!
//! `PERFORMANCE.md`, beside this crate's `Cargo.toml`, keeps the measurements behind the
//! SSRO pass's design and what was tried and dropped.
//!
//! # The SSRO pass on your own G-buffer
//!
//! Linear depth (0 = no surface) and view-space normals, one per pixel, row by row (the
//! README's example; here the set-up, hidden, is a floor seen from above it and a wall
//! behind it):
//!
//! ```
//! # use glam::Vec3;
//! # let (w, h, fov_y_deg) = (64, 48, 60.0_f32);
//! # // Pixel ray (qx, qy, -1) through each pixel's centre: only qy matters; the floor y = -1 below the
//! # // horizon, the wall z = -12 where the floor lies beyond it or the ray misses it.
//! # let tan = (fov_y_deg.to_radians() / 2.0).tan();
//! # let (mut my_linear_depth, mut my_view_normals) = (Vec::new(), Vec::new());
//! # for y in 0..h {
//! #     for _ in 0..w {
//! #         let qy = (1.0 - 2.0 * (y as f32 + 0.5) / h as f32) * tan;
//! #         let (z, n) = if qy < 0.0 && -1.0 / qy < 12.0 { (-1.0 / qy, Vec3::Y) } else { (12.0, Vec3::Z) };
//! #         my_linear_depth.push(z);
//! #         my_view_normals.push(n);
//! #     }
//! # }
//! use ssro_core::{SsroConstants, SsroParams, GBuffer, Projection};
//! let g = GBuffer::from_depth_normal(w, h, my_linear_depth, my_view_normals)?;
//! let c = SsroConstants::new(&SsroParams { step_px: 4.0, ..Default::default() },
//!                            &Projection::new(w, h, fov_y_deg))?;
//! let visibility = ssro_cpu::ssro_pass(&g, &c)?; // one Visibility code per pixel
//!
//! // Frame after frame: the pass keeps its tables, tiles and output, and after the first
//! // frame of a size allocates nothing (a test counts every allocation on every thread).
//! let mut pass = ssro_cpu::CpuSsro::new();
//! let mut out = ssro_core::ssro::VisibilityMap::default();
//! pass.run(&g, &c, &mut out)?;
//! # assert_eq!(out, visibility);
//! # let counts = out.counts();
//! # assert_eq!(counts.surface, u64::from(w * h));
//! # // The wall is seen head on and its reflection comes back to the eye; the floor's
//! # // rays rise towards the wall, which blocks those of the floor near it.
//! # assert!(counts.visible > 0 && counts.occluded > 0, "{counts:?}");
//! # Ok::<(), ssro_core::Error>(())
//! ```

mod bvh;
pub mod hiz;
pub mod lanes;
mod passes;

pub use bvh::SceneBvh;
pub use passes::{
    composite, denoise, reference_visibility, render_gbuffer, render_gbuffer_layers, ssro_pass,
    CpuSsro, Progress, PEEL_EPSILON,
};
