//! # ssro-gpu
//!
//! The GPU backend of ssro on wgpu. Four passes, each a WGSL file in the top-level
//! `shaders/`; the SSRO pass and the composite share `common.wgsl`, which mirrors
//! `ssro_core`'s per-pixel functions name for name:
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
//! - [`DenoisePass`] (`denoise.wgsl`): the edge-aware filter that grades jittered binary
//!   visibility, as `ssro_cpu::denoise` does, on a G-buffer of this crate's formats
//!   ([`UploadedGBuffer`]) or on your own depth and normals, decoded as the SSRO pass
//!   decodes them ([`DenoisePass::bind_inputs`], `decode.wgsl`).
//!
//! Native only, for now: making a pass or a binding blocks (`pollster`) on wgpu's error
//! scope, whose answer a browser's WebGPU gives only through its event loop (not tried
//! here).
//!
//! [`GpuContext`] makes a headless device on any adapter (honouring `WGPU_BACKEND` and
//! `WGPU_ADAPTER_NAME`), or wraps yours ([`GpuContext::from_device`]); [`Renderer`] runs
//! a whole frame and reads the results back, or records it every frame into your encoder
//! from a [`FrameBinding`] made once; [`upload_gbuffer`] and [`ssro_on_gbuffer`] feed a
//! CPU G-buffer to the GPU pass.
//!
//! # The SSRO pass in your renderer
//!
//! Your device and queue, your encoder, views of your depth and normal textures and of
//! a [`VISIBILITY_FORMAT`] storage texture for the output (the README's example; the
//! hidden lines only name them). `crates/ssro-gpu/examples/embed.rs` runs the whole of
//! it on a raster pass of its own.
//!
//! ```no_run
//! # use ssro_core::{Projection, SsroConstants, SsroParams};
//! # #[allow(clippy::too_many_arguments)]
//! # fn frame(
//! #     device: wgpu::Device,
//! #     queue: wgpu::Queue,
//! #     mut encoder: wgpu::CommandEncoder,
//! #     [depth_view, normal_view, vis_view]: [wgpu::TextureView; 3],
//! #     (w, h, fov_y_deg): (u32, u32, f32),
//! #     (near, far): (f32, f32),
//! #     view_from_world: glam::Mat3,
//! #     params: SsroParams,
//! # ) -> Result<(), Box<dyn std::error::Error>> {
//! let pass = ssro_gpu::SsroPass::new(&device)?;           // once; reused across frames and sizes
//! let constants = SsroConstants::new(&params, &Projection::new(w, h, fov_y_deg))?;
//! let decode = ssro_gpu::InputDecode::new(
//!     ssro_gpu::DepthInput::Hardware { near, far, reversed: true }, // or DepthInput::Linear
//!     ssro_gpu::NormalInput::World { view_from_world },              // or NormalInput::View
//!     false,                                                         // true: n*0.5+0.5 in unorm
//! )?;
//! let inputs = ssro_gpu::SsroInputs { depth: &depth_view, normal: &normal_view,
//!                                     output: &vis_view, depth2: None }; // or a second layer
//! let mut binding = pass.bind(&device, &inputs, &constants, &decode)?; // once per set of textures
//! // Every frame: write what changed (nothing, if nothing did), then record; this makes no
//! // wgpu resource.
//! pass.update(&device, &queue, &mut binding, &constants, &decode)?;
//! pass.dispatch(&mut encoder, &binding, None);                 // or Some(timestamp writes)
//! // Or, making the binding's uniforms and bind group for this call alone:
//! pass.record(&device, &mut encoder, &inputs, &constants, &decode)?;
//! # Ok(())
//! # }
//! ```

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
pub use denoise::{denoise_on_gbuffer, DenoiseBinding, DenoiseInputs, DenoisePass, DenoiseUniform};
pub use error::{GpuError, Result};
pub use gbuffer::{GBufferBinding, GBufferFormats, GBufferPass, GBufferTargets, GpuMesh};
pub use renderer::{BackToBack, Frame, FrameBinding, FrameTimings, Renderer};
pub use ssro::{
    ssro_on_gbuffer, upload_gbuffer, DepthInput, InputDecode, NormalInput, SsroBinding, SsroInputs,
    SsroPass, SPARSE_STRIDE, VISIBILITY_FORMAT,
};
pub use textures::{read_texture, read_texture_with, UploadedGBuffer};
