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
//!   a time (4 x 4 with AVX-512, else 2 x 4), in lockstep ([`lanes`], the same results
//!   bit for bit). Usable alone with your own depth and normals.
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

mod bvh;
pub mod hiz;
pub mod lanes;
mod passes;

pub use bvh::SceneBvh;
pub use passes::{
    composite, denoise, reference_visibility, render_gbuffer, render_gbuffer_layers, ssro_pass,
    CpuSsro, Progress, PEEL_EPSILON,
};
