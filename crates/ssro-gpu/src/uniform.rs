//! A pass's uniform kept between frames: written again only when its value changes.

use bytemuck::Pod;
use wgpu::util::DeviceExt;

/// A uniform buffer and the value it holds.
pub(crate) struct KeptUniform<T: Pod> {
    buffer: wgpu::Buffer,
    value: T,
}

impl<T: Pod> KeptUniform<T> {
    /// Makes the buffer holding `value` (call inside the caller's validation scope).
    pub(crate) fn new(device: &wgpu::Device, label: &str, value: T) -> Self {
        let buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(label),
            contents: bytemuck::bytes_of(&value),
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        });
        KeptUniform { buffer, value }
    }

    /// Writes `value` with `Queue::write_buffer` where it differs from what the buffer
    /// holds, bit for bit: a frame that changes nothing writes nothing.
    pub(crate) fn set(&mut self, queue: &wgpu::Queue, value: T) {
        if bytemuck::bytes_of(&value) != bytemuck::bytes_of(&self.value) {
            queue.write_buffer(&self.buffer, 0, bytemuck::bytes_of(&value));
            self.value = value;
        }
    }

    /// The value the buffer holds.
    pub(crate) fn get(&self) -> &T {
        &self.value
    }

    /// The whole buffer, for a bind group entry.
    pub(crate) fn resource(&self) -> wgpu::BindingResource<'_> {
        self.buffer.as_entire_binding()
    }
}
