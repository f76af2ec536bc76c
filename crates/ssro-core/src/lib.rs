//! # ssro-core
//!
//! The single definition of screen-space reflection occlusion (SSRO, Zhao & Yang,
//! "Real-Time Horizon-Based Reflection Occlusion") shared by every backend of this
//! workspace: the view conventions, the per-pixel visibility math, its parameters and
//! their GPU uniform twin, and the scene types (camera, glTF meshes and materials,
//! environment maps, G-buffer) the backends consume.
//!
//! The CPU backend (`ssro-cpu`) calls the functions in [`ssro`] directly; the WGSL
//! shaders mirror them function for function, with the same names.

pub mod builtin;
pub mod camera;
pub mod envmap;
mod error;
pub mod files;
pub mod gbuffer;
pub mod params;
pub mod scene;
pub mod shading;
pub mod ssro;

pub use camera::{Camera, Projection};
pub use envmap::{EnvMap, Sh9};
pub use error::{Error, Result};
pub use gbuffer::GBuffer;
pub use params::{EdgePolicy, SsroConstants, SsroParams};
pub use scene::{Material, Mesh, Scene, SceneCamera};
pub use ssro::Visibility;

/// Where the shared test data (`../shared/testdata` beside the checkout) lives:
/// `$SSRO_TESTDATA` if set, else `<workspace>/../shared/testdata`. `None` if that
/// folder does not exist.
pub fn shared_testdata_dir() -> Option<std::path::PathBuf> {
    let dir = match std::env::var_os("SSRO_TESTDATA") {
        Some(d) => std::path::PathBuf::from(d),
        None => std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/testdata"),
    };
    dir.is_dir().then_some(dir)
}
