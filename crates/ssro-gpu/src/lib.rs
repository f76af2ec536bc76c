//! # ssro-gpu
//!
//! The GPU backend of ssro on wgpu. Three passes, each a WGSL file in the top-level
//! `shaders/` sharing `common.wgsl`, which mirrors `ssro_core`'s per-pixel functions
//! name for name:
//!
//! - [`GBufferPass`] (`gbuffer.wgsl`): rasterizes a scene into linear depth, view-space
//!   normal and material index at pixel centres, without back-face culling. Where the
//!   adapter cannot render to 32-bit float targets (wgpu's GL backend), it renders their
//!   bits and `gbuffer_unpack.wgsl` copies them into the float textures
//!   ([`GBufferFormats::Bits`]).
//! - [`SsroPass`] (`ssro.wgsl`): the SSRO compute pass. Made once from **your**
//!   `wgpu::Device`, it records into **your** `CommandEncoder`, reading your depth
//!   (linear, or a hardware `Depth32Float` buffer) and normals (view or world space) and
//!   writing visibility into a texture you own. See [`SsroPass::record`], or, to make
//!   nothing per frame, [`SsroPass::bind`] once and [`SsroPass::dispatch`]. It skips empty
//!   space with min-depth tiles, as the CPU pass does, with the same results.
//! - [`CompositePass`] (`composite.wgsl`): the shading of DESIGN.md section 4.
//!
//! [`GpuContext`] makes a headless device on any adapter (honouring `WGPU_BACKEND` and
//! `WGPU_ADAPTER_NAME`), or wraps yours ([`GpuContext::from_device`]); [`Renderer`] runs
//! a whole frame and reads the results back, or records it every frame into your encoder
//! from a [`FrameBinding`] made once; [`upload_gbuffer`] and [`ssro_on_gbuffer`] feed a
//! CPU G-buffer to the GPU pass.

mod composite;
mod context;
mod denoise;
mod error;
mod gbuffer;
mod layout;
mod renderer;
pub mod shaders;
mod ssro;
pub mod testing;
mod textures;
mod uniform;

pub use composite::{CompositeBinding, CompositeInputs, CompositePass};
pub use context::GpuContext;
pub use denoise::{denoise_on_gbuffer, DenoiseBinding, DenoisePass, DenoiseUniform};
pub use error::{GpuError, Result};
pub use gbuffer::{GBufferBinding, GBufferFormats, GBufferPass, GBufferTargets, GpuMesh};
pub use renderer::{BackToBack, Frame, FrameBinding, FrameTimings, Renderer};
pub use ssro::{
    ssro_on_gbuffer, upload_gbuffer, DepthInput, InputDecode, NormalInput, SsroBinding, SsroInputs,
    SsroPass, SPARSE_STRIDE, VISIBILITY_FORMAT,
};
pub use textures::{read_texture, read_texture_with, UploadedGBuffer};
