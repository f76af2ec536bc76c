// decode.wgsl: a renderer's own depth and normals, as ssro_gpu::InputDecode describes
// them, decoded into linear depth (NO_SURFACE where empty) and a view-space normal.
// Included before ssro.wgsl and denoise.wgsl, which each define NO_SURFACE (0.0).
//
// Depth: linear (R32Float and the like, 0 = no surface) or a hardware depth buffer
// (Depth32Float and the like, standard or reversed Z, finite or infinite far). Normals:
// view or world space, signed or packed in [0, 1].

// Same layout as ssro_gpu::InputDecode (96 bytes).
struct InputDecode {
    // 0: linear depth, 1: hardware depth.
    depth_mode: u32,
    // 1: reversed Z (near = 1, far = 0).
    reversed_z: u32,
    near: f32,
    // 0.0 for an infinite far plane.
    far: f32,
    // 0: view-space normals, 1: world-space normals (rotated by view_from_world).
    normal_space: u32,
    // 1: normals stored as n * 0.5 + 0.5 in a unorm format.
    normal_unorm: u32,
    _pad0: u32,
    _pad1: u32,
    // Columns of the world-to-view rotation (w unused).
    view_from_world: mat3x4<f32>,
    _pad2: vec4<f32>,
}

// Linear depth from a hardware depth value; NO_SURFACE at the cleared far plane.
fn linearize_depth(d: f32, dec: InputDecode) -> f32 {
    let n = dec.near;
    let f = dec.far;
    if (dec.reversed_z != 0u) {
        if (!(d > 0.0)) {
            return NO_SURFACE;
        }
        if (f == 0.0) {
            return n / d;
        }
        return f * n / (n + d * (f - n));
    }
    if (!(d < 1.0)) {
        return NO_SURFACE;
    }
    if (f == 0.0) {
        return n / (1.0 - d);
    }
    return f * n / (f - d * (f - n));
}

// A texel of the depth texture as linear depth.
fn decode_depth(raw: f32, dec: InputDecode) -> f32 {
    if (dec.depth_mode == 1u) {
        return linearize_depth(raw, dec);
    }
    return raw;
}

// A texel of the normal texture as a view-space normal (not normalized).
fn decode_normal(raw: vec3<f32>, dec: InputDecode) -> vec3<f32> {
    var n = raw;
    if (dec.normal_unorm != 0u) {
        n = n * 2.0 - 1.0;
    }
    if (dec.normal_space == 1u) {
        let m = mat3x3<f32>(dec.view_from_world[0].xyz, dec.view_from_world[1].xyz, dec.view_from_world[2].xyz);
        n = m * n;
    }
    return n;
}
