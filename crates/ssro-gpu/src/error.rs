//! Errors of the GPU backend.

/// What can go wrong on the GPU side.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter matched (none at all, or none of the backends/name asked for).
    #[error("no GPU adapter found (backends {backends}{name}); available: {available}. On Linux without a GPU install Mesa's lavapipe (apt-get install mesa-vulkan-drivers) or try WGPU_BACKEND=gl")]
    NoAdapter {
        /// The backends searched.
        backends: String,
        /// `WGPU_ADAPTER_NAME`, if set.
        name: String,
        /// What adapters exist at all.
        available: String,
    },
    /// The adapter refused to make a device.
    #[error("cannot create a device on {adapter}: {message}")]
    Device {
        /// The adapter's name.
        adapter: String,
        /// wgpu's message.
        message: String,
    },
    /// wgpu rejected something (a texture of the wrong format, a shader, a buffer).
    #[error("wgpu validation failed in {stage}: {message}")]
    Validation {
        /// Which step.
        stage: &'static str,
        /// wgpu's message.
        message: String,
    },
    /// The device's limits cannot hold what was asked (a texture, a buffer): an error
    /// where wgpu would panic. A device with higher limits may; [`crate::GpuContext::new`]
    /// asks for the adapter's buffer size and texture dimensions.
    #[error("{what} needs {needed}, above the device's {limit} of {max}")]
    Limit {
        /// What was to be made.
        what: String,
        /// Its size, in the limit's units (texels a side, bytes).
        needed: u64,
        /// The `wgpu::Limits` field.
        limit: &'static str,
        /// That limit's value on the device.
        max: u64,
    },
    /// A read-back failed.
    #[error("read-back failed: {0}")]
    Readback(String),
    /// Bad input caught by the core crate's checks.
    #[error(transparent)]
    Core(#[from] ssro_core::Error),
}

/// Result with [`GpuError`].
pub type Result<T, E = GpuError> = std::result::Result<T, E>;

/// Runs `f` inside a validation error scope and turns a captured error into [`GpuError`].
pub(crate) fn scoped<T>(
    device: &wgpu::Device,
    stage: &'static str,
    f: impl FnOnce() -> T,
) -> Result<T> {
    let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let value = f();
    match pollster::block_on(scope.pop()) {
        None => Ok(value),
        Some(e) => Err(GpuError::Validation {
            stage,
            message: e.to_string(),
        }),
    }
}
