// ssro.wgsl: the SSRO compute pass. Included after common.wgsl.
//
// Inputs are decoded per InputDecode: depth as linear (R32Float, 0 = no surface) or as a
// hardware depth buffer (Depth32Float, standard or reversed Z, finite or infinite far),
// normals in view or world space, signed or packed in [0, 1]. Output: R32Float storage,
// the Visibility code / 255 (1 visible, 0 occluded, 128/255 no surface).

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

@group(0) @binding(0) var<uniform> c: SsroConstants;
@group(0) @binding(1) var<uniform> input: InputDecode;
@group(0) @binding(2) var depth_tex: texture_2d<f32>;
@group(0) @binding(3) var normal_tex: texture_2d<f32>;
@group(0) @binding(4) var out_visibility: texture_storage_2d<r32float, write>;
// The second depth layer (linear, 0 = none); a 1x1 stand-in when c.layer2 is 0.
@group(0) @binding(5) var depth2_tex: texture_2d<f32>;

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

fn load_depth(x: u32, y: u32) -> f32 {
    let raw = textureLoad(depth_tex, vec2<u32>(x, y), 0).r;
    if (input.depth_mode == 1u) {
        return linearize_depth(raw, input);
    }
    return raw;
}

fn load_depth2(x: u32, y: u32) -> f32 {
    return textureLoad(depth2_tex, vec2<u32>(x, y), 0).r;
}

fn load_normal(x: u32, y: u32) -> vec3<f32> {
    var n = textureLoad(normal_tex, vec2<u32>(x, y), 0).xyz;
    if (input.normal_unorm != 0u) {
        n = n * 2.0 - 1.0;
    }
    if (input.normal_space == 1u) {
        let m = mat3x3<f32>(input.view_from_world[0].xyz, input.view_from_world[1].xyz, input.view_from_world[2].xyz);
        n = m * n;
    }
    return n;
}

@compute @workgroup_size(8, 8)
fn ssro_main(@builtin(global_invocation_id) id: vec3<u32>) {
    if (id.x >= c.width || id.y >= c.height) {
        return;
    }
    let code = visibility(id.x, id.y, load_normal(id.x, id.y), c);
    textureStore(out_visibility, id.xy, vec4<f32>(f32(code) / 255.0, 0.0, 0.0, 1.0));
}
