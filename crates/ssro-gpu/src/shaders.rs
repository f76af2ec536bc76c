//! The WGSL sources, embedded from the top-level `shaders/` folder. WGSL has no
//! `#include`, so a module is its files one after another: the SSRO pass `common.wgsl`,
//! `decode.wgsl` and `ssro.wgsl`; the composite `common.wgsl` and its own; the filter
//! `decode.wgsl` and its own; the G-buffer raster needs none of the shared functions.

/// Conventions and per-pixel functions, mirroring `ssro_core`.
pub const COMMON: &str = include_str!("../../../shaders/common.wgsl");
/// The SSRO compute pass.
pub const SSRO: &str = include_str!("../../../shaders/ssro.wgsl");
/// `decode.wgsl`: a renderer's depth and normals decoded (`InputDecode`), shared by the
/// SSRO pass and the filter.
pub const DECODE: &str = include_str!("../../../shaders/decode.wgsl");
/// The G-buffer raster pass.
pub const GBUFFER: &str = include_str!("../../../shaders/gbuffer.wgsl");
/// Copies the bits of a G-buffer rendered into integer targets into its float textures.
pub const GBUFFER_UNPACK: &str = include_str!("../../../shaders/gbuffer_unpack.wgsl");
/// The composite compute pass.
pub const COMPOSITE: &str = include_str!("../../../shaders/composite.wgsl");
/// The edge-aware denoise pass.
pub const DENOISE: &str = include_str!("../../../shaders/denoise.wgsl");

/// Every pass as `(name, full module source)`.
pub fn modules() -> [(&'static str, String); 5] {
    [
        ("denoise", format!("{DECODE}\n{DENOISE}")),
        ("ssro", format!("{COMMON}\n{DECODE}\n{SSRO}")),
        ("gbuffer", GBUFFER.to_owned()),
        ("gbuffer_unpack", GBUFFER_UNPACK.to_owned()),
        ("composite", format!("{COMMON}\n{COMPOSITE}")),
    ]
}

/// The full module source of one pass.
pub fn module(name: &str) -> String {
    modules()
        .into_iter()
        .find(|(n, _)| *n == name)
        .map(|(_, s)| s)
        .unwrap_or_else(|| panic!("no shader module `{name}`"))
}

pub(crate) fn create(
    device: &wgpu::Device,
    name: &'static str,
) -> crate::Result<wgpu::ShaderModule> {
    let source = module(name);
    crate::error::scoped(device, name, || {
        device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(name),
            source: wgpu::ShaderSource::Wgsl(source.into()),
        })
    })
}
