// gbuffer_unpack.wgsl: where the adapter cannot render to 32-bit float targets
// (GBufferFormats::Bits in crates/ssro-gpu/src/gbuffer.rs, e.g. wgpu's GL backend on a
// desktop GL context), the G-buffer pass renders its floats' bits into integer targets,
// and these entry points copy them into the float textures the other passes read. A
// bitcast, nothing else: the values are those the float targets would hold.

// The bits, as rendered.
@group(0) @binding(0) var bits: texture_2d<u32>;
// One channel: linear depth (either layer).
@group(0) @binding(1) var r_out: texture_storage_2d<r32float, write>;
// Four channels: the normal.
@group(0) @binding(2) var rgba_out: texture_storage_2d<rgba32float, write>;

@compute @workgroup_size(8, 8)
fn gbuffer_unpack_r(@builtin(global_invocation_id) id: vec3<u32>) {
    if (any(id.xy >= textureDimensions(bits))) {
        return;
    }
    let b = textureLoad(bits, id.xy, 0);
    textureStore(r_out, id.xy, vec4<f32>(bitcast<f32>(b.r), 0.0, 0.0, 1.0));
}

@compute @workgroup_size(8, 8)
fn gbuffer_unpack_rgba(@builtin(global_invocation_id) id: vec3<u32>) {
    if (any(id.xy >= textureDimensions(bits))) {
        return;
    }
    textureStore(rgba_out, id.xy, bitcast<vec4<f32>>(textureLoad(bits, id.xy, 0)));
}
