//! Headless device creation on any adapter.

use crate::{GBufferFormats, GpuError, Result};

/// A headless wgpu device and queue, and which adapter they run on.
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter chosen.
    pub adapter_info: wgpu::AdapterInfo,
    /// Optional features enabled on the device (timestamp queries, adapter-specific
    /// format features) where the adapter has them.
    pub features: wgpu::Features,
    /// How the G-buffer pass writes its float targets on this device
    /// ([`GBufferFormats::for_device`]).
    pub gbuffer_formats: GBufferFormats,
}

impl GpuContext {
    /// Finds an adapter and makes a device. `WGPU_BACKEND` (e.g. `vulkan`, `gl`) limits
    /// the backends searched and `WGPU_ADAPTER_NAME` picks an adapter by a substring of
    /// its name; otherwise the highest-performance adapter wins (a real GPU over Mesa's
    /// lavapipe/llvmpipe). No adapter is an error, not a panic.
    pub fn new() -> Result<Self> {
        let adapter = Self::adapter_from_env()?;
        // Timestamps for the benchmark; adapter-specific format features so that GL
        // adapters can render to float targets where their driver allows it.
        let features = adapter.features()
            & (wgpu::Features::TIMESTAMP_QUERY
                | wgpu::Features::TEXTURE_ADAPTER_SPECIFIC_FORMAT_FEATURES);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("ssro"),
            required_features: features,
            // The adapter's texture sizes and buffer size: a read-back of an 8K colour
            // frame (16 bytes a texel) passes the default 256 MiB.
            required_limits: wgpu::Limits {
                max_buffer_size: adapter.limits().max_buffer_size,
                ..wgpu::Limits::default().using_resolution(adapter.limits())
            },
            ..Default::default()
        }))
        .map_err(|e| GpuError::Device {
            adapter: adapter.get_info().name,
            message: e.to_string(),
        })?;
        Ok(Self::from_device(&adapter, device, queue))
    }

    /// The adapter [`GpuContext::new`] chooses, by the same rules, for making a device
    /// of your own (then [`GpuContext::from_device`]).
    pub fn adapter_from_env() -> Result<wgpu::Adapter> {
        let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        if std::env::var_os("WGPU_BACKEND").is_none() {
            desc.backends = wgpu::Backends::all();
        }
        let backends = desc.backends;
        let instance = wgpu::Instance::new(desc);
        let adapters = pollster::block_on(instance.enumerate_adapters(backends));
        let name = std::env::var("WGPU_ADAPTER_NAME")
            .ok()
            .map(|s| s.to_lowercase());
        let rank = |a: &wgpu::Adapter| match a.get_info().device_type {
            wgpu::DeviceType::DiscreteGpu => 0,
            wgpu::DeviceType::IntegratedGpu => 1,
            wgpu::DeviceType::VirtualGpu => 2,
            wgpu::DeviceType::Cpu => 3,
            wgpu::DeviceType::Other => 4,
        };
        let available = adapters
            .iter()
            .map(|a| {
                let i = a.get_info();
                format!("{} ({:?})", i.name, i.backend)
            })
            .collect::<Vec<_>>();
        let adapter = adapters
            .into_iter()
            .filter(|a| {
                name.as_ref()
                    .is_none_or(|n| a.get_info().name.to_lowercase().contains(n))
            })
            .min_by_key(|a| (rank(a), a.get_info().backend != wgpu::Backend::Vulkan))
            .ok_or_else(|| GpuError::NoAdapter {
                backends: format!("{backends:?}"),
                name: name
                    .as_ref()
                    .map(|n| format!(", WGPU_ADAPTER_NAME={n}"))
                    .unwrap_or_default(),
                available: if available.is_empty() {
                    "none".into()
                } else {
                    available.join(", ")
                },
            })?;
        Ok(adapter)
    }

    /// A context on **your** device (made from `adapter`; wgpu's devices and queues are
    /// handles, so pass clones) for what takes one: [`crate::Renderer`],
    /// [`crate::GpuMesh`], [`crate::CompositePass`], [`crate::GBufferTargets`]. It needs
    /// no optional feature: the G-buffer's formats are those the device can render to
    /// ([`GBufferFormats::for_device`]), and `features` says what the device enables.
    pub fn from_device(adapter: &wgpu::Adapter, device: wgpu::Device, queue: wgpu::Queue) -> Self {
        GpuContext {
            gbuffer_formats: GBufferFormats::for_device(adapter, &device),
            features: device.features(),
            adapter_info: adapter.get_info(),
            device,
            queue,
        }
    }

    /// `name (backend, device type)`, for reports.
    pub fn adapter_name(&self) -> String {
        let i = &self.adapter_info;
        format!("{} ({:?}, {:?})", i.name, i.backend, i.device_type)
    }

    /// Blocks until the GPU has finished all submitted work.
    pub fn wait(&self) -> Result<()> {
        wait_for(&self.device)
    }
}

/// Blocks until `device` has finished all submitted work.
pub(crate) fn wait_for(device: &wgpu::Device) -> Result<()> {
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map(|_| ())
        .map_err(|e| GpuError::Readback(e.to_string()))
}
