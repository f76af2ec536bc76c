// embed.wgsl: the raster pass of `examples/embed.rs`, standing in for your renderer's own
// G-buffer pass. It writes a reversed-Z depth buffer (by the fixed-function depth test)
// and world-space normals into an Rgba16Float target.

struct Camera {
    clip_from_world: mat4x4<f32>,
}

@group(0) @binding(0) var<uniform> camera: Camera;

struct VsOut {
    @builtin(position) position: vec4<f32>,
    @location(0) normal: vec3<f32>,
}

@vertex
fn vs(@location(0) position: vec3<f32>, @location(1) normal: vec3<f32>) -> VsOut {
    var out: VsOut;
    out.position = camera.clip_from_world * vec4<f32>(position, 1.0);
    out.normal = normal;
    return out;
}

@fragment
fn fs(in: VsOut) -> @location(0) vec4<f32> {
    return vec4<f32>(normalize(in.normal), 0.0);
}
